"""Print the memetic planner's collected priority on one anytime-suite instance over several search seeds.

The anytime suite (``uav-fleet bench --suite anytime``) solves instance ``<shape>-s<seed>`` with
search seed ``seed`` only, so one lucky or unlucky draw decides a median. This keeps the
instance fixed (same scenario, same collection points) and varies the search seed, to tell a real
change of the search from noise:

    scripts/loopback.sh python scripts/search_seeds.py clustered 0 10 --search-seeds 0,1,2,3,4

Prints one line per search seed (collected priority, generations; with ``--trace`` also the time
of every new best plan), then the mean, median, min and max, and the load.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

from uav_fleet_planner.bench.shapes import SHAPES
from uav_fleet_planner.core.collection_points import collection_points
from uav_fleet_planner.core.default_scenario import default_scenario
from uav_fleet_planner.core.pipeline import build_problem
from uav_fleet_planner.core.search import SearchSettings, solve, warm_up


def main() -> None:
    makers = {**SHAPES, "default": default_scenario}
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("shape", choices=makers)
    p.add_argument("seed", type=int, help="instance seed (the anytime suite's <shape>-s<seed>)")
    p.add_argument("budget", type=float, help="seconds per run")
    p.add_argument("--search-seeds", default="0,1,2,3,4", help="comma-separated (default 0,1,2,3,4)")
    p.add_argument("--trace", action="store_true", help="print the time of every new best plan")
    args = p.parse_args()
    scenario = makers[args.shape](args.seed)
    problem = build_problem(scenario, collection_points(scenario, seed=args.seed))
    warm_up()
    print(f"load {os.getloadavg()[0]:.2f}")
    scores = []
    for seed in (int(s) for s in args.search_seeds.split(",")):
        t0, marks = time.perf_counter(), []
        settings = SearchSettings(algorithm="memetic", mode="collaborative", generations=None, seed=seed,
                                  time_limit=args.budget)
        result = solve(problem, settings, progress=lambda g, cost: marks.append((time.perf_counter() - t0, g, cost)))
        if args.trace:
            for t, g, cost in (m for i, m in enumerate(marks) if i == 0 or m[2] < marks[i - 1][2] - 1e-9):
                print(f"   {t:6.2f} s  generation {g:4d}  cost {cost:.2f}")
        scores.append(problem.total_prize(result.routes))
        print(f"{args.shape}-s{args.seed} search seed {seed}, {args.budget:g} s: {scores[-1]:.2f} "
              f"({result.generations} generations)", flush=True)
    print(f"mean {statistics.mean(scores):.2f} median {statistics.median(scores):.2f} "
          f"min {min(scores):.2f} max {max(scores):.2f}; load {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
