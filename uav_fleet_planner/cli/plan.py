"""``uav-fleet plan``: plan a mission for a scenario file (default: the paper's setting)."""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
import time
from contextlib import contextmanager
from pathlib import Path

from ..core.default_scenario import DEFAULT_SCENARIO_PATH
from ..core.metrics import table1
from ..core.pipeline import PlannerSettings, plan_mission
from ..core.search.settings import Algorithm, Mode, SearchSettings
from ..core.plan import Plan, plan_to_json
from ..core.scenario import Scenario, ScenarioError, load_scenario

#: The defaults every option takes.
DEFAULTS = SearchSettings()


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``plan`` sub-command."""
    p = subparsers.add_parser("plan", help="plan a data-collection mission", description=__doc__.splitlines()[0])
    p.add_argument("scenario", nargs="?", type=Path, default=DEFAULT_SCENARIO_PATH,
                   help="scenario YAML (default: the shipped mount_dandenong_128.yaml)")
    p.add_argument("--mode", choices=list(Mode), type=Mode, default=DEFAULTS.mode)
    add_search_arguments(p)
    p.add_argument("--out", type=Path, help="write the plan as JSON here")
    p.add_argument("--figure", type=Path, help="draw the routes (Figs. 6-7) into this image")
    p.set_defaults(func=run)


def add_search_arguments(p: argparse.ArgumentParser) -> None:
    """The options ``plan`` and ``compare`` share."""
    p.add_argument("--algorithm", choices=list(Algorithm), type=Algorithm, default=DEFAULTS.algorithm)
    p.add_argument("--seed", type=int, default=DEFAULTS.seed)
    p.add_argument("--time-limit", type=float, default=DEFAULTS.time_limit,
                   help="wall-clock seconds per plan, collection points and grouping included")
    p.add_argument("--generations", type=int, default=DEFAULTS.generations)
    p.add_argument("--population", type=int, default=DEFAULTS.population)


def settings_from(args: argparse.Namespace, mode: str) -> PlannerSettings:
    """Planner settings from the parsed options."""
    return PlannerSettings(SearchSettings(algorithm=args.algorithm, mode=mode, population=args.population,
                                          generations=args.generations, seed=args.seed,
                                          time_limit=args.time_limit))


def load(path: Path) -> Scenario | None:
    """The scenario at ``path``, or None after printing why it cannot be used."""
    try:
        return load_scenario(path)
    except ScenarioError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return None


def output_problem(path: Path | None, option: str) -> str | None:
    """Why ``path`` cannot be written (its folder is missing or not writable, or it is a
    folder), or None; checked before planning so that no plan is lost."""
    if path is None:
        return None
    folder = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        return f"{option}: {path} is a folder, not a file"
    if not folder.is_dir():
        return f"{option}: folder {folder} does not exist"
    if not os.access(folder, os.W_OK):
        return f"{option}: folder {folder} is not writable"
    return None


@contextmanager
def sigint_seen():
    """Yield a list that records every SIGINT, the default Ctrl-C handler staying in force.

    The compiled search reads its clock through a Python callback, where a KeyboardInterrupt
    may be lost (once in CI a plan still ran 60 s after its Ctrl-C, stderr empty), so the
    caller raises it again between generations when the list is not empty. Outside the main
    thread, or under a SIGINT handler of the caller's own, nothing is installed."""
    seen: list[int] = []
    if threading.current_thread() is not threading.main_thread() or \
            signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        yield seen
        return

    def record(signum, frame) -> None:
        seen.append(signum)
        signal.default_int_handler(signum, frame)

    signal.signal(signal.SIGINT, record)
    try:
        yield seen
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)


def plan_with_progress(scenario: Scenario, settings: PlannerSettings, timings: dict | None = None) -> Plan:
    """:func:`plan_mission` with a tqdm bar over the generations (shown on a terminal only);
    ``timings`` receives ``first_feasible_s`` (generation 0) and ``total_s`` from the call. A
    Ctrl-C raises KeyboardInterrupt, at the latest at the next generation."""
    from tqdm import tqdm

    started = time.perf_counter()
    times = {} if timings is None else timings
    with sigint_seen() as seen, tqdm(total=settings.search.generations, desc=str(settings.search.mode),
                                     unit="gen", disable=None, leave=False) as bar:
        def progress(generation: int, cost: float) -> None:
            if seen:  # a Ctrl-C the compiled search lost
                raise KeyboardInterrupt
            times.setdefault("first_feasible_s", time.perf_counter() - started)
            bar.update(generation - bar.n)
            bar.set_postfix(cost=f"{cost:.4g}", refresh=False)

        plan = plan_mission(scenario, settings, progress=progress)
    times["total_s"] = time.perf_counter() - started
    return plan


def run(args: argparse.Namespace) -> int:
    """Plan, print Table 1, write the JSON and figure; exit code 2 for a bad scenario or option."""
    scenario = load(args.scenario)
    if scenario is None:
        return 2
    try:
        settings = settings_from(args, args.mode)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for path, option in ((args.out, "--out"), (args.figure, "--figure")):
        problem = output_problem(path, option)
        if problem:
            print(f"error: {problem}", file=sys.stderr)
            return 2
    if settings.search.time_limit is not None:  # the limit is the planning's, not the kernels' loading
        from ..core.search import warm_up

        started = time.perf_counter()
        warm_up()
        print(f"compiled kernels loaded in {time.perf_counter() - started:.2f} s (before the time limit starts)")
    timings: dict = {}
    plan = plan_with_progress(scenario, settings, timings)
    first = timings.get("first_feasible_s")
    print(f"{scenario.name}: {args.mode} {args.algorithm}, seed {args.seed}; first feasible plan after "
          f"{'-' if first is None else f'{first:.3f}'} s, plan after {timings['total_s']:.3f} s "
          f"({max(len(plan.history) - 1, 0)} generations)")
    if plan.note:
        print(f"note: {plan.note}")
    print(table1(plan))
    if args.out:
        args.out.write_text(plan_to_json(plan))
        print(f"plan written to {args.out}")
    if args.figure:
        from ..core.plotting import plot_routes, save_figure

        save_figure(args.figure, lambda ax: plot_routes(ax, scenario, plan))
        print(f"routes drawn in {args.figure}")
    return 0
