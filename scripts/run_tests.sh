#!/usr/bin/env bash
# `make test`: the whole pytest suite on loopback only (see scripts/loopback.sh), in parallel:
# UAV_TEST_WORKERS pytest-xdist workers (default 4: the suite mostly waits on graphs and
# subprocesses), each on its own ROS domain (test/conftest.py); the SITL tests share one xdist
# group and run one after another. `make test-fast` passes `--fast`: the ROS-free core only.
# Serially: `make test PYTEST_ARGS="-n 0"` (a later -n wins).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
workers=${UAV_TEST_WORKERS:-4}
args=(-ra --durations=20)
if [ "${1:-}" = --fast ]; then
  shift
  workers=${UAV_TEST_WORKERS:-2}
  args=(-q -m "not ros and not sitl and not slow" --durations=5)
fi
exec scripts/loopback.sh python -m pytest -n "$workers" --dist loadgroup "${args[@]}" "$@"
