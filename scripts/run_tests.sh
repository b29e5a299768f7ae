#!/usr/bin/env bash
# `make test`: the whole pytest suite on loopback only (see scripts/loopback.sh), in parallel:
# the graph tests on UAV_TEST_WORKERS pytest-xdist workers (default 3: they mostly wait on graphs
# and subprocesses), each on its own ROS domain (test/conftest.py); the SITL tests share one xdist
# group and run one after another. Beside them, in a run of its own at a lower CPU priority, the
# ROS-free tests take the CPU the graph tests leave while they wait; after the graph tests the
# `serial` ones, two at a time, still beside the ROS-free run (its output follows theirs).
# `make test-fast` passes `--fast`: the ROS-free core only. One process per run:
# `make test PYTEST_ARGS="-n 0"`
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
# The ROS-free tests need no graph: on UAV_FREE_WORKERS (default 3: most wait on real-time flights
# and subprocesses) beside the graph tests and then the serial ones, niced (UAV_FREE_NICE, default
# 5) so that those have the CPU first when they want it.
mkdir -p log
free_log=log/test-ros-free.log
scripts/loopback.sh nice -n "${UAV_FREE_NICE:-5}" python -m pytest -n "${UAV_FREE_WORKERS:-3}" --dist loadgroup \
  -m "not ros and not serial" "${args[@]}" "$@" >"$free_log" 2>&1 &
free_pid=$!
code=0
scripts/loopback.sh python -m pytest -n "$workers" --dist loadgroup -m "ros and not serial" "${args[@]}" "$@" || code=$?
[ "$code" = 5 ] && code=0  # none of the selected tests is a graph test
# The tests marked `serial` (drop-out and stall windows of a few seconds in an in-process graph,
# which a run sharing the cores with the other graph tests can miss) run after them, two at a time
# (UAV_SERIAL_WORKERS, default 2: they mostly wait on real-time windows; 1 runs them one by one).
# Given no test paths, that run collects only the files that mark tests `serial`.
serial=0
where=()
paths=0
for a in "$@"; do [ -e "${a%%::*}" ] && paths=1; done
[ "$paths" = 0 ] && mapfile -t where < <(grep -rl --include='test_*.py' 'pytest.mark.serial' test | sort)
scripts/loopback.sh python -m pytest -n "${UAV_SERIAL_WORKERS:-2}" --dist loadgroup -m serial "${args[@]}" "$@" "${where[@]}" ||
  serial=$?  # a -n in PYTEST_ARGS comes later and wins
[ "$serial" = 5 ] && serial=0  # none of the selected tests is serial
free=0
wait "$free_pid" || free=$?
echo "run_tests: the ROS-free tests (run beside the graph and the serial tests; $free_log):"
cat "$free_log"
[ "$free" = 5 ] && free=0  # none of the selected tests is ROS-free
for c in "$serial" "$free"; do [ "$code" = 0 ] && code=$c; done
exit "$code"
