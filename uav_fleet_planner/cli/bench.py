"""``uav-fleet bench``: the planner against OR-Tools and PyVRP on the default scenario and TOP."""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
from pathlib import Path
from typing import Sequence

from ..bench.runner import (
    ROW_HEADER,
    SOLVERS,
    Instance,
    anytime_table,
    append_result,
    available_solvers,
    hard_instances,
    hard_table,
    read_results,
    row_cells,
    run_bench,
    single_thread,
    warm_up,
    summarize,
    summary_table,
    top_set_table,
    write_csv,
    write_markdown,
)
from ..bench.top import DEFAULT_TOP_DIR, TopFormatError, load_top
from ..core import table

#: Column widths of the rows printed while the bench runs.
STREAM_WIDTHS = (16, 8, 4, 8, 9, 8, 7, 0)
PIPELINE_WIDTHS = (24, 7, 4, 7, 6, 9, 6, 6, 7, 8, 7, 8, 0)


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``bench`` sub-command."""
    p = subparsers.add_parser(
        "bench",
        help="benchmark the planner against OR-Tools and PyVRP",
        description=__doc__.splitlines()[0] + " Every result is checked by check_routes; "
        "each solver runs with one thread and the same wall-clock budget.",
    )
    p.add_argument("--suite", choices=("default", "top", "scale", "anytime", "anytime1s", "limits", "replan", "airspace", "all"),
                   default="all",
                   help="default: the default scenario, one instance per seed; "
                   "top: Chao et al. TOP instances, every seed on each; "
                   "scale: every --scale-sizes, the whole memetic pipeline under --time-limit (time, peak "
                   "memory) and the other solvers on its collection points; "
                   "anytime: five scenario shapes and the default scenario at every --budgets; "
                   "anytime1s: the same shapes (or --shapes), memetic at 1 s and 0.5 s against pyvrp at 10 s "
                   "and 1 s side by side, with the memetic search's seconds per stage (default seeds 0,1,2); "
                   "limits: the whole pipeline on the shapes, the default scenario and the scale sizes at "
                   "every --limits, against limit + max(5 %%, 0.2 s); replan: a re-plan of every "
                   "--scale-sizes after a UAV failed mid-mission, under --time-limit (with --zones: also each "
                   "with that many no-fly zones) "
                   "airspace: the default scenario and every --scale-sizes with --zones no-fly zones and "
                   "without, the matrix's build time and a first plan under --time-limit, then every solver "
                   "on the zoned routing problems (the same detour distances) "
                   "(default: all = default + top)")
    p.add_argument("--zones", type=int, default=None,
                   help="no-fly zones of the airspace suite (default 20) and of the replan suite (default none)")
    p.add_argument("--limits", type=_floats, default=[0.1, 0.5, 1.0, 3.0],
                   help="time limits (s) of the limits suite (default 0.1,0.5,1,3)")
    p.add_argument("--pairs", type=_pairs, default=None,
                   help="MEMETIC:PYVRP seconds of the anytime1s suite (default 1:10,0.5:1)")
    p.add_argument("--budgets", type=_floats, default=[1.0, 3.0, 10.0, 30.0],
                   help="seconds per run of the anytime suite (default 1,3,10,30)")
    p.add_argument("--shapes", type=_names, default=None,
                   help="shapes of the anytime suite, from uniform,clustered,far_starts,mixed_fleet,far_dock,"
                   "default (default: all six)")
    p.add_argument("--scale-sizes", type=_sizes, default=[(2000, 20), (10000, 50)],
                   help="SENSORSxUAVS of the scale suite, e.g. 2000x20,10000x50 (the default)")
    pick = p.add_mutually_exclusive_group()
    pick.add_argument("--instances", type=_names, help="TOP instances, e.g. p4.2.a,p5.3.k")
    pick.add_argument("--sample", type=int, metavar="N",
                      help="N TOP instances spread evenly over --sets (default: every instance)")
    p.add_argument("--sets", type=_sets, default=None, help="TOP sets, e.g. 4,5,7, or all (default: all)")
    p.add_argument("--solvers", type=_names, default=list(SOLVERS),
                   help=f"comma-separated, from {','.join(SOLVERS)} (default: all)")
    p.add_argument("--time-limit", type=float, default=10.0, help="seconds per run (default 10)")
    p.add_argument("--seeds", type=_ints, default=None, help="default 0,1,2,3,4 (anytime1s: 0,1,2)")
    p.add_argument("--top-dir", type=Path, default=DEFAULT_TOP_DIR,
                   help="folder with instances/ and best_known.csv "
                   "(default: the copy shipped in uav_fleet_planner/bench/data/top)")
    p.add_argument("--results", type=Path,
                   help="results file (JSON lines): every run is appended as it ends, and runs already in "
                   "it (same instance, solver, seed and time limit) are not run again, so a bench resumes")
    p.add_argument("--peer-on-hard", metavar="SOLVER",
                   help="after the TOP runs, run SOLVER too on every instance above a 0.5 %% gap")
    p.add_argument("--csv", type=Path, help="write every row to this CSV file")
    p.add_argument("--markdown", type=Path, help="write the rows and summary as markdown")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the bench; returns the exit code (2 when an input is missing or malformed)."""
    if args.seeds is None:
        args.seeds = [0, 1, 2] if args.suite == "anytime1s" else [0, 1, 2, 3, 4]
    if args.suite == "anytime1s":
        return _anytime1s(args)
    try:
        solvers, messages = available_solvers(args.solvers)
    except ValueError as e:
        return _fail(str(e))
    for message in messages:
        print(message, file=sys.stderr)
    if not solvers:
        return _fail("no solver available")
    instances: list[Instance] = []
    if args.suite in ("default", "all"):
        try:
            instances += _default_instances(args.seeds)
        except ImportError as e:
            if args.suite == "default":
                return _fail(f"the default scenario is not available: {e}")
            print(f"default scenario not available ({e}); skipping the default suite", file=sys.stderr)
    if args.suite in ("scale", "limits", "replan"):
        return _pipelines(args, solvers)
    if args.suite == "airspace":
        return _airspace(args, solvers)
    if args.suite in ("top", "all"):
        try:
            tops = load_top(args.top_dir, args.instances, args.sample, args.sets)
        except (FileNotFoundError, TopFormatError) as e:
            return _fail(str(e))
        instances += [Instance.from_top(t) for t in tops]
    if args.suite == "anytime":
        try:
            instances += _anytime_instances(args.seeds, args.shapes)
        except ValueError as e:
            return _fail(str(e))
    if args.peer_on_hard and args.peer_on_hard not in SOLVERS:
        return _fail(f"--peer-on-hard: unknown solver {args.peer_on_hard!r}; choose from {', '.join(SOLVERS)}")
    done = read_results(str(args.results)) if args.results else []
    single_thread()
    warm_up(solvers)
    print(f"load average at start: {_load()}", flush=True)
    budgets = args.budgets if args.suite == "anytime" else [args.time_limit]
    rows = _run(instances, solvers, args.seeds, budgets, done, args.results)
    if args.peer_on_hard:
        peer, _ = available_solvers([args.peer_on_hard])
        hard = set(hard_instances(rows))
        extra = [i for i in instances if i.name in hard]
        if peer and extra:
            print(f"\n{args.peer_on_hard} on the {len(extra)} instances above a 0.5 % gap:", flush=True)
            warm_up(peer)
            rows += _run(extra, peer, args.seeds, budgets, done, args.results)
    print(f"\nload average at end: {_load()}")
    summaries = summarize(rows)
    print("\n" + table.text(*summary_table(summaries)))
    if any(r.suite == "top" for r in rows):
        print("\nTOP per set (gap of an instance = mean over its seeds):\n" + table.text(*top_set_table(rows)))
        header, cells = hard_table(rows)
        if cells:
            print("\nTOP instances above a 0.5 % gap:\n" + table.text(header, cells))
    if args.suite == "anytime":
        print("\nAnytime curve (median collected priority over the seeds):\n"
              + table.text(*anytime_table(rows)))
    if args.csv:
        write_csv(rows, str(args.csv))
    if args.markdown:
        write_markdown(rows, summaries, str(args.markdown))
    return 0


def _run(instances: list[Instance], solvers: dict, seeds: list[int], budgets: list[float], done: list,
         results: Path | None) -> list:
    """Every run at every budget under a progress bar (on a terminal); each new row is printed
    and appended to ``results``, rows found in ``done`` are reused."""
    from tqdm import tqdm

    planned = {(i.name, s, seed, b) for b in budgets for i in instances
               for seed in (seeds if i.seeds is None else i.seeds) for s in solvers}
    reused = len(planned & {r.key for r in done})
    rows = []
    with tqdm(total=len(planned), initial=reused, unit="run", disable=None, leave=False, file=sys.stderr) as bar:
        def on_row(row) -> None:
            bar.write(_stream_line(row_cells(row)), file=sys.stdout)
            sys.stdout.flush()
            if results:
                append_result(str(results), row)
            bar.update()

        bar.write(_stream_line(ROW_HEADER), file=sys.stdout)
        if reused:
            bar.write(f"({reused} runs reused from {results})", file=sys.stdout)
        for budget in budgets:
            rows += run_bench(instances, solvers, seeds, budget, on_row=on_row, done=done)
    return rows


def _anytime_instances(seeds: list[int], shapes: list[str] | None = None) -> list[Instance]:
    """Every scenario shape (or those named in ``shapes``) and the default scenario for each seed,
    solved with that seed only; raises ValueError naming an unknown shape."""
    from ..bench.shapes import SHAPES
    from ..core.default_scenario import default_scenario

    makers = {**SHAPES, "default": default_scenario}
    unknown = [s for s in shapes or () if s not in makers]
    if unknown:
        raise ValueError(f"--shapes: unknown shape {unknown[0]!r}; choose from {', '.join(makers)}")
    return [Instance.from_scenario(make(seed), f"{name}-s{seed}", "anytime", name, seed)
            for name, make in makers.items() if shapes is None or name in shapes for seed in seeds]


def _anytime1s(args: argparse.Namespace) -> int:
    """The anytime1s suite: memetic at each pair's short limit and PyVRP at its long one on the same
    instances and seeds, one after the other in this process, with the load average."""
    from ..bench.anytime import DIRECTION, PAIRS, StagedMemetic, pair_table, stage_table

    solvers, messages = available_solvers(["memetic", "pyvrp"])
    if messages:
        return _fail("; ".join(messages))
    try:
        instances = _anytime_instances(args.seeds, args.shapes)
    except ValueError as e:
        return _fail(str(e))
    memetic = StagedMemetic()
    done = read_results(str(args.results)) if args.results else []
    single_thread()
    warm_up(solvers)
    print(f"load average at start: {_load()}", flush=True)
    rows = []
    pairs = args.pairs or PAIRS
    for a, b in pairs:
        rows += _run(instances, {"memetic": memetic}, args.seeds, [a], done, args.results)
        rows += _run(instances, {"pyvrp": solvers["pyvrp"]}, args.seeds, [b], done, args.results)
    print(f"\nload average at end: {_load()}")
    print("\nMedian collected priority over the seeds, memetic at a short limit against pyvrp at a longer one:\n"
          + table.text(*pair_table(rows, pairs)) + f"\n{DIRECTION}")
    group_of = {i.problem.name: i.group for i in instances}
    for a, _ in pairs:
        header, cells = stage_table(memetic, group_of, a)
        if cells:
            print(f"\nMemetic search at {a:g} s, mean seconds per stage:\n" + table.text(header, cells))
    return 0


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg()) + " (1, 5, 15 min)"


def _default_instances(seeds: list[int]) -> list[Instance]:
    """The default scenario for each seed, solved with that seed only."""
    from ..core.default_scenario import default_scenario

    return [Instance.from_scenario(default_scenario(seed), f"default-s{seed}", "default", "default", seed)
            for seed in seeds]


def _pipelines(args: argparse.Namespace, solvers: dict) -> int:
    """The scale and limits suites: whole-pipeline runs (and, for scale, the peers on the same
    collection points), with the load average."""
    from ..bench.airspace import with_zones
    from ..bench.pipeline import PIPELINE_HEADER, pipeline_cells, run_pipelines, run_replan, verdict
    from ..bench.scale import large_scenario
    from ..bench.shapes import SHAPES
    from ..core.default_scenario import default_scenario

    single_thread()
    warm_up(solvers)
    print(f"load average at start: {_load()}", flush=True)
    sizes = sorted(args.scale_sizes)  # small to large: the process's peak memory is the largest's
    rows = []
    for seed in args.seeds:
        scale = [large_scenario(n, q, seed) for n, q in sizes]
        if args.suite == "limits":
            scenarios, limits = [*(make(seed) for make in SHAPES.values()), default_scenario(seed), *scale], args.limits
        else:
            scenarios, limits = scale if "memetic" in solvers else [], [args.time_limit]
        print(_stream_line(PIPELINE_HEADER, PIPELINE_WIDTHS), flush=True)
        show = lambda r: print(_stream_line(pipeline_cells(r), PIPELINE_WIDTHS), flush=True)  # noqa: E731
        if args.suite == "replan":
            zoned = [dataclasses.replace(with_zones(sc, args.zones, seed), name=f"{sc.name} {args.zones} zones")
                     for sc in scale] if args.zones else []
            for sc in [*scale, *zoned]:
                rows.append(run_replan(sc, args.time_limit, seed))
                show(rows[-1])
            continue
        rows += run_pipelines(scenarios, limits, seed, on_row=show)
        peers = {k: v for k, v in solvers.items() if k != "memetic"}
        if args.suite == "scale" and peers:
            instances = [_scale_instance(sc, seed) for sc in scale]
            print(_stream_line(ROW_HEADER), flush=True)
            run_bench(instances, peers, [seed], args.time_limit,
                      on_row=lambda row: print(_stream_line(row_cells(row)), flush=True))
    print(f"\nload average at end: {_load()}")
    text, code = verdict(rows)
    print(text)
    return code


def _airspace(args: argparse.Namespace, solvers: dict) -> int:
    """The airspace suite: each scenario with and without ``--zones`` zones, then every solver on
    the zoned scenario's routing problem (the same detour distances), with the load average."""
    from ..bench.airspace import HEADER, airspace_rows, with_zones
    from ..bench.scale import large_scenario
    from ..core.airspace import warm_up as airspace_warm_up
    from ..core.default_scenario import default_scenario

    single_thread()
    warm_up(solvers)
    airspace_warm_up()
    print(f"load average at start: {_load()}", flush=True)
    widths = (20, 6, 6, 9, 7, 8, 13, 0)
    zones = 20 if args.zones is None else args.zones
    rows = []
    for seed in args.seeds:
        scenarios = [default_scenario(seed), *(large_scenario(n, q, seed) for n, q in sorted(args.scale_sizes))]
        print(_stream_line(HEADER, widths), flush=True)
        for sc in scenarios:
            for row in airspace_rows(sc, zones, seed, args.time_limit):
                print(_stream_line(row.cells(), widths), flush=True)
        if len(solvers) > 1:
            print(_stream_line(ROW_HEADER), flush=True)
            rows += run_bench([_scale_instance(with_zones(sc, zones, seed), seed) for sc in scenarios],
                              solvers, [seed], args.time_limit,
                              on_row=lambda row: print(_stream_line(row_cells(row)), flush=True))
    print(f"\nload average at end: {_load()}")
    if rows:
        print("\n" + table.text(*summary_table(summarize(rows))))
    return 0


def _scale_instance(scenario, seed: int) -> Instance:
    """The routing problem of a scale scenario's collection points, for the peers."""
    return Instance.from_scenario(scenario, f"{scenario.name}-s{seed}", "scale", "scale", seed)


def _stream_line(cells: Sequence[str], widths: Sequence[int] = STREAM_WIDTHS) -> str:
    return "  ".join(c.ljust(w) for c, w in zip(cells, widths)).rstrip()


def _fail(message: str) -> int:
    print(f"uav-fleet bench: error: {message}", file=sys.stderr)
    return 2


def _names(text: str) -> list[str]:
    return [t.strip() for t in text.split(",") if t.strip()]


def _floats(text: str) -> list[float]:
    try:
        return [float(t) for t in _names(text)]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None


def _pairs(text: str) -> list[tuple[float, float]]:
    try:
        pairs = [(float(a), float(b)) for a, b in (t.split(":") for t in _names(text))]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected MEMETIC:PYVRP seconds,..., e.g. 1:10,0.5:1, got {text!r}") from None
    if not pairs or any(not (a > 0 and b > 0) for a, b in pairs):
        raise argparse.ArgumentTypeError(f"every MEMETIC:PYVRP time must be > 0, got {text!r}")
    return pairs


def _sizes(text: str) -> list[tuple[int, int]]:
    try:
        return [(int(a), int(b)) for a, b in (t.lower().split("x") for t in _names(text))]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected SENSORSxUAVS,..., e.g. 2000x20, got {text!r}") from None


def _sets(text: str) -> list[int] | None:
    return None if text.strip() == "all" else _ints(text)


def _ints(text: str) -> list[int]:
    try:
        return [int(t) for t in _names(text)]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers, got {text!r}") from None
