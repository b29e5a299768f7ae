#!/usr/bin/env bash
# `make test`: the whole pytest suite on loopback only (see scripts/loopback.sh), in parallel:
# UAV_TEST_WORKERS pytest-xdist workers (default 3: the suite mostly waits on graphs and
# subprocesses), each on its own ROS domain (test/conftest.py); the SITL tests share one xdist
# group and run one after another. `make test-fast` passes `--fast`: the ROS-free core only.
# Serially: `make test PYTEST_ARGS="-n 0"` (a later -n wins). Each phase ends with the 20 slowest
# tests and the 20 test files that used the most CPU seconds (`--cpu-top`, test/conftest.py).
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
# The tests marked `serial` (drop-out and stall windows of a few seconds in an in-process graph,
# which a run sharing the cores with the parallel suite can miss) run after it, one at a time
# (UAV_SERIAL_WORKERS=2 runs two at once: they mostly wait on real-time windows).
# Given no test paths, that run collects only the files that mark tests `serial`.
code=0
scripts/loopback.sh python -m pytest -n "$workers" --dist loadgroup -m "not serial" "${args[@]}" "$@" || code=$?
serial=0
where=()
paths=0
for a in "$@"; do [ -e "${a%%::*}" ] && paths=1; done
[ "$paths" = 0 ] && mapfile -t where < <(grep -rl --include='test_*.py' 'pytest.mark.serial' test | sort)
scripts/loopback.sh python -m pytest -n "${UAV_SERIAL_WORKERS:-1}" --dist loadgroup -m serial "${args[@]}" "$@" "${where[@]}" ||
  serial=$?  # a -n in PYTEST_ARGS comes later and wins
[ "$serial" = 5 ] && serial=0  # none of the selected tests is serial
[ "$code" = 0 ] && code=$serial
exit "$code"
