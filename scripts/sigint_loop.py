"""Print how the node executables exit on Ctrl-C: a loop of whole-fleet runs, SIGINT at a random moment.

Each run starts the installed sim_clock, planner, one uav_proxy per UAV of the scenario and the
coordinator of the fleet description as separate processes (own state folder, ``new_mission``,
unsigned, the planner's first plan capped at 0.5 s), waits a random ``--min-wait`` to
``--max-wait`` wall seconds (default 0.5-8: start-up, first plan, mid-flight), sends SIGINT to all at once and waits for them;
one still running 20 s later gets a second SIGINT, and is killed 10 s after that. Odd runs start
the processes as a terminal does (SIGINT default), even runs as a bash script's background jobs
(``planner &``: SIGINT ignored at exec, which a node overrides once its handler is installed).
Prints, per start and node kind, the processes, those signalled within 0.1 s of their exec (the
interpreter's start-up, covered by the shebang's blocked signals), exits with code 0 on the first
signal, those that needed a second, other exit codes and runs whose stderr holds a Python traceback. Run it on
loopback: ``scripts/loopback.sh python scripts/sigint_loop.py --runs 40``.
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

from uav_fleet_planner.fleet.description import FleetArgs, fleet_nodes, fleet_scenario, fleet_scenario_file
from uav_fleet_planner.fleet.runner import command

ROOT = Path(__file__).resolve().parents[1]
LIB = ROOT / "install" / "uav_fleet_planner" / "lib" / "uav_fleet_planner"
SCENARIO = ROOT / "test" / "nodes" / "fixtures" / "mission_scenario.yaml"


def fleet_commands(scenario: Path, state_dir: str) -> list[tuple[str, list[str]]]:
    """(node kind, command) of every process of one fleet, in start order."""
    args = FleetArgs(scenario_file=str(scenario), time_scale=100.0, mission_id="sigint_loop", new_mission=True,
                     state_dir=state_dir, key_file="none", web_port=None, respawn=False,
                     node_parameters={"planner": {"time_limit_s": 0.5}})
    flown = fleet_scenario(args)
    return [(e.executable, command(e, LIB))
            for e in fleet_nodes(args, flown, fleet_scenario_file(args, flown, Path(state_dir)))]


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def one_run(scenario: Path, wait_s: float, sigint_ignored: bool) -> list[tuple[str, int, bool, int, float]]:
    """(node kind, exit code, traceback seen, SIGINTs sent, s from exec to SIGINT) of every process of one run."""
    with tempfile.TemporaryDirectory(prefix="sigint_loop_") as state_dir:
        procs, execs = [], []
        for kind, cmd in fleet_commands(scenario, state_dir):
            procs.append((kind, subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                                                 preexec_fn=_ignore_sigint if sigint_ignored else None)))
            execs.append(time.monotonic())  # Popen returns once the child has exec'd
        time.sleep(wait_s)
        since_exec = []
        for (_, p), started in zip(procs, execs):
            p.send_signal(signal.SIGINT)
            since_exec.append(time.monotonic() - started)
        results = []
        for (kind, p), after in zip(procs, since_exec):
            sent = 1
            try:
                _, err = p.communicate(timeout=20)
            except subprocess.TimeoutExpired:
                p.send_signal(signal.SIGINT)
                sent = 2
                try:
                    _, err = p.communicate(timeout=10)
                except subprocess.TimeoutExpired:
                    p.kill()
                    _, err = p.communicate()
            results.append((kind, p.returncode, "Traceback" in err, sent, after))
            if p.returncode != 0 or "Traceback" in err or sent > 1:
                print(f"  {kind}: exit {p.returncode}, signalled {after:.3f} s after its exec, {sent} SIGINT: "
                      f"{err.strip().splitlines()[-1:]}")
        return results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=30)
    parser.add_argument("--min-wait", type=float, default=0.5, help="earliest SIGINT, wall s after the start")
    parser.add_argument("--max-wait", type=float, default=8.0, help="latest SIGINT, wall s after the start")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--scenario", type=Path, default=SCENARIO)
    args = parser.parse_args()
    rng = random.Random(args.seed)
    runs, early, ok, second, bad_code, tracebacks = Counter(), Counter(), Counter(), Counter(), Counter(), Counter()
    started, load = time.monotonic(), os.getloadavg()[0]
    for n in range(args.runs):
        start = "SIGINT ignored" if n % 2 else "terminal"
        for kind, code, tb, sent, after in one_run(args.scenario, rng.uniform(args.min_wait, args.max_wait),
                                                   n % 2 == 1):
            key = (start, kind)
            runs[key] += 1
            early[key] += after < 0.1
            ok[key] += code == 0 and not tb and sent == 1
            second[key] += sent > 1
            bad_code[key] += code != 0
            tracebacks[key] += tb
        print(f"run {n + 1}/{args.runs} ({start}) done")
    print(f"\n{args.runs} runs in {time.monotonic() - started:.0f} s, load {load:.1f} at the start, "
          f"{os.getloadavg()[0]:.1f} at the end")
    print(f"{'start':<15} {'node':<12} {'processes':>9} {'< 0.1 s':>7} {'exit 0':>7} {'2nd SIGINT':>10} "
          f"{'exit != 0':>9} {'traceback':>9}")
    for start, kind in runs:
        key = (start, kind)
        print(f"{start:<15} {kind:<12} {runs[key]:>9} {early[key]:>7} {ok[key]:>7} {second[key]:>10} "
              f"{bad_code[key]:>9} {tracebacks[key]:>9}")


if __name__ == "__main__":
    main()
