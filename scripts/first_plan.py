"""Print how long the installed planner takes from process start to its first plan.

Starts ``install/.../planner`` ``--runs`` times (each with a new state directory, so each plans
plan 0 from nothing), reads its log, and prints per run the time from the process's start to its
first log line and to ``plan 0 (...)``, the plan's summary, and the exit code after one SIGINT.
Arguments after ``--`` go to the planner after ``--ros-args`` (e.g. ``--params-file ...``).
Run it on loopback from the repository root:
``scripts/loopback.sh python scripts/first_plan.py --runs 3 -- --params-file config/planner.yaml``.
"""

from __future__ import annotations

import argparse
import os
import signal
import statistics
import subprocess
import tempfile
import time

PLANNER = "install/uav_fleet_planner/lib/uav_fleet_planner/planner"


def first_plan(ros_args: list[str]) -> tuple[float, float, str, int]:
    """One run: seconds to the first log line, seconds to plan 0, its log line, exit code after SIGINT."""
    with tempfile.TemporaryDirectory() as state:
        env = dict(os.environ, UAV_FLEET_STATE_DIR=state, PYTHONUNBUFFERED="1")
        start = time.monotonic()
        proc = subprocess.Popen([PLANNER, "--ros-args", *ros_args], stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True, env=env)
        first = plan = None
        summary = "no plan 0 (the planner ended first)"
        for line in proc.stdout:
            now = time.monotonic() - start
            first = now if first is None else first
            if ": plan 0 (" in line:
                plan, summary = now, line.split(": plan 0 ", 1)[1].strip()
                break
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=30)
        return first or float("nan"), plan or float("nan"), summary, proc.returncode


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3, help="planner starts (default 3)")
    parser.add_argument("ros_args", nargs="*", help="after --: the planner's --ros-args arguments")
    args = parser.parse_args()
    print(f"load {os.getloadavg()[0]:.2f}")
    times = []
    for run in range(args.runs):
        first, plan, summary, code = first_plan(args.ros_args)
        times.append(plan)
        print(f"run {run}: first log {first:.2f} s, plan 0 {plan:.2f} s after start, exit {code}: plan 0 {summary}")
    print(f"median {statistics.median(times):.2f} s, max {max(times):.2f} s; load {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
