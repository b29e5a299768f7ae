#!/usr/bin/env bash
# `make test`: the whole pytest suite on loopback only (see scripts/loopback.sh), in two phases.
# 1. The graph, SITL and slow tests on UAV_TEST_WORKERS pytest-xdist workers (default 3), each on
#    its own ROS domain (test/conftest.py); the SITL tests share one xdist group and run one after
#    another.
# 2. The tests marked `serial`, one at a time; beside them, niced so that it never takes a core they
#    need, one process runs the ROS-free core (they leave a core idle; its output follows theirs).
# `make test-fast` passes `--fast`: the ROS-free core only. Serially: `make test PYTEST_ARGS="-n 0"`
# (a later -n wins). Each run ends with the 20 slowest tests and the 20 test files that used the
# most CPU seconds (`--cpu-top`, test/conftest.py).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
workers=${UAV_TEST_WORKERS:-3}
args=(-ra --durations=20 --cpu-top=20)
fast=0
if [ "${1:-}" = --fast ]; then
  shift
  fast=1
  workers=${UAV_TEST_WORKERS:-2}
  args=(-q -m "not ros and not sitl and not slow" --durations=5)
fi
# The real ros2cli and ros2 launch (a test aid beside the clone, as in CI; a user's clone has none
# and those tests skip): installed here, before the loopback-only namespace, which has no route
# to the package index that setup.sh installs from.
ros2tools=../shared/ros2/setup.sh
if [ "$fast" = 0 ] && [ -x "$ros2tools" ]; then
  mkdir -p log
  "$ros2tools" "$PWD" >log/ros2tools.log 2>&1 ||
    echo "run_tests: $ros2tools failed (log/ros2tools.log); the ros2cli tests will say why" >&2
fi
if [ "$fast" = 1 ]; then
  exec scripts/loopback.sh python -m pytest -n "$workers" --dist loadgroup "${args[@]}" "$@"
fi
CORE="not ros and not sitl and not slow and not serial"
code=0
scripts/loopback.sh python -m pytest -n "$workers" --dist loadgroup -m "not serial and not ($CORE)" "${args[@]}" "$@" ||
  code=$?
# The serial tests (drop-out and stall windows of a few seconds in a graph, which a run sharing the
# cores with the graph tests can miss) beside the core, whose report is printed after theirs.
mkdir -p log
nice -n 10 scripts/loopback.sh python -m pytest -n 0 -m "$CORE" "${args[@]}" "$@" >log/test-core.log 2>&1 &
core_pid=$!
trap 'kill "$core_pid" 2>/dev/null || true' EXIT  # Ctrl-C: the core stops too
serial=0
scripts/loopback.sh python -m pytest -n 0 -m serial "${args[@]}" "$@" || serial=$?
core=0
wait "$core_pid" || core=$?
trap - EXIT
cat log/test-core.log
for phase in code serial core; do  # 5: none of the selected tests is in that phase
  [ "${!phase}" = 5 ] && printf -v "$phase" 0
done
[ "$code" = 0 ] && code=$serial
[ "$code" = 0 ] && code=$core
exit "$code"
