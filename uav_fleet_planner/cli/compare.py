"""``uav-fleet compare``: the non-collaborative and collaborative planner side by side (Table 1)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .plan import add_search_arguments, load, plan_with_progress, settings_from
from ..core.default_scenario import DEFAULT_SCENARIO_PATH
from ..core.metrics import PAPER_TABLE1, table1, table1_csv, table1_markdown
from ..core.plan import plan_to_json
from ..core.search.settings import Mode

#: The columns of Table 1, in the paper's order.
MODES = (Mode.NON_COLLABORATIVE, Mode.COLLABORATIVE)


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``compare`` sub-command."""
    p = subparsers.add_parser("compare", help="compare non-collaborative and collaborative planning",
                              description=__doc__.splitlines()[0])
    p.add_argument("scenario", nargs="?", type=Path, default=DEFAULT_SCENARIO_PATH,
                   help="scenario YAML (default: the shipped mount_dandenong_128.yaml)")
    add_search_arguments(p)
    p.add_argument("--out-dir", type=Path, default=Path("out/compare"),
                   help="where table1.csv, table1.md, the plans and the figures (groups.png, routes.png, "
                   "convergence.png: Figs. 8-9) go (default out/compare)")
    p.add_argument("--no-paper", action="store_true", help="leave out the paper's columns")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run both modes, print Table 1 and write it as CSV and Markdown; exit code 2 on bad input."""
    scenario = load(args.scenario)
    if scenario is None:
        return 2
    try:
        settings = [settings_from(args, mode) for mode in MODES]
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    plans = [plan_with_progress(scenario, s) for s in settings]
    items, labels = list(plans), list(MODES)
    if not args.no_paper:
        items += [PAPER_TABLE1[m] for m in MODES]
        labels += [f"paper {m}" for m in MODES]
    print(f"{scenario.name}: {args.algorithm}, seed {args.seed}")
    print(table1(*items, labels=labels))
    out = args.out_dir
    out.mkdir(parents=True, exist_ok=True)
    (out / "table1.csv").write_text(table1_csv(*items, labels=labels))
    (out / "table1.md").write_text(table1_markdown(*items, labels=labels))
    for plan in plans:
        (out / f"plan_{plan.mode}.json").write_text(plan_to_json(plan))
    from ..core.plotting import (SERIES, group_labels, plot_convergence, plot_routes, plot_sensor_groups, save_figure,
                                 series_colours)

    save_figure(out / "groups.png", lambda ax: plot_sensor_groups(ax, scenario, group_labels(scenario, plans[0])))
    save_figure(out / "routes.png", *[lambda ax, p=p: plot_routes(ax, scenario, p) for p in plans])
    save_figure(out / "convergence.png", *[lambda ax, p=p, w=w: plot_convergence(ax, p.history, w, p.mode,
                                                                                    series_colours(scenario, p))
                                           for w in SERIES for p in plans], columns=len(plans))
    print(f"Table 1, plans and figures written to {out}/")
    return 0
