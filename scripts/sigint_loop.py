"""Print how the node executables exit on Ctrl-C: a loop of whole-fleet runs, SIGINT at a random moment.

Each run starts the installed sim_clock, planner, coordinator and one uav_proxy per UAV of the
scenario as separate processes (own state folder, ``new_mission``), waits a random 0.5-``--max-wait``
wall seconds (start-up, first plan, mid-flight), sends SIGINT to all at once and waits for them.
Prints, per node kind, the runs, exits with code 0, other codes and runs whose stderr holds a
Python traceback. Run it on loopback: ``scripts/loopback.sh python scripts/sigint_loop.py --runs 30``.
"""

from __future__ import annotations

import argparse
import os
import random
import signal
import subprocess
import tempfile
import time
from collections import Counter
from pathlib import Path

from uav_fleet_planner.core.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
LIB = ROOT / "install" / "uav_fleet_planner" / "lib" / "uav_fleet_planner"
SCENARIO = ROOT / "test" / "nodes" / "fixtures" / "mission_scenario.yaml"


def fleet_commands(scenario: Path, state_dir: str) -> list[tuple[str, list[str]]]:
    """(node kind, command) of every process of one fleet."""
    common = ["-p", f"scenario_file:={scenario}", "-p", f"state_dir:={state_dir}", "-p", "new_mission:=true"]
    sim = [*common, "-p", "use_sim_time:=true"]
    commands = [("sim_clock", [str(LIB / "sim_clock"), "--ros-args", *common, "-p", "time_scale:=100.0"]),
                ("planner", [str(LIB / "planner"), "--ros-args", *sim, "-p", "time_limit_s:=0.5"]),
                ("coordinator", [str(LIB / "coordinator"), "--ros-args", *sim])]
    commands += [("uav_proxy", [str(LIB / "uav_proxy"), "--ros-args", "-r", f"__ns:=/{u.id}", *sim])
                 for u in load_scenario(scenario).uavs]
    return commands


def one_run(scenario: Path, wait_s: float) -> list[tuple[str, int, bool]]:
    """(node kind, exit code, traceback seen) of every process of one run."""
    with tempfile.TemporaryDirectory(prefix="sigint_loop_") as state_dir:
        procs = [(kind, subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True))
                 for kind, cmd in fleet_commands(scenario, state_dir)]
        time.sleep(wait_s)
        for _, p in procs:
            p.send_signal(signal.SIGINT)
        results = []
        for kind, p in procs:
            try:
                _, err = p.communicate(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                _, err = p.communicate()
            results.append((kind, p.returncode, "Traceback" in err))
            if p.returncode != 0 or "Traceback" in err:
                print(f"  {kind}: exit {p.returncode} after {wait_s:.1f} s: {err.strip().splitlines()[-1:]}")
        return results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=30)
    parser.add_argument("--max-wait", type=float, default=8.0, help="latest SIGINT, wall s after the start")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--scenario", type=Path, default=SCENARIO)
    args = parser.parse_args()
    rng = random.Random(args.seed)
    runs, ok, bad_code, tracebacks = Counter(), Counter(), Counter(), Counter()
    started = time.monotonic()
    for n in range(args.runs):
        for kind, code, tb in one_run(args.scenario, rng.uniform(0.5, args.max_wait)):
            runs[kind] += 1
            ok[kind] += code == 0 and not tb
            bad_code[kind] += code != 0
            tracebacks[kind] += tb
        print(f"run {n + 1}/{args.runs} done")
    print(f"\n{args.runs} runs in {time.monotonic() - started:.0f} s, load {os.getloadavg()[0]:.1f}")
    print(f"{'node':<12} {'processes':>9} {'exit 0':>7} {'exit != 0':>9} {'traceback':>9}")
    for kind in runs:
        print(f"{kind:<12} {runs[kind]:>9} {ok[kind]:>7} {bad_code[kind]:>9} {tracebacks[kind]:>9}")


if __name__ == "__main__":
    main()
