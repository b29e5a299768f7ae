"""``uav-fleet campaign``: fly a day of sorties per method; table, smallest lossless fleet, figures.

The ``pyvrp`` method needs the bench extra (``pip install .[bench]``)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from ..core.table import text as text_table
from ..core.campaign import CampaignResult, CampaignSettings, Method, run_campaign
from ..core.campaign.fleet import fleet_of, smallest_fleet
from ..core.campaign.bound import first_sortie_bound
from ..core.campaign.run import first_window_s, stale_sensors
from ..core.campaign.sortie import Router
from ..core.default_scenario import DEFAULT_SCENARIO_PATH
from .plan import load

DEFAULTS = CampaignSettings()


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``campaign`` sub-command."""
    p = subparsers.add_parser("campaign", help="plan and simulate a campaign of sorties",
                              description=__doc__.splitlines()[0])
    p.add_argument("scenario", nargs="?", type=Path, default=DEFAULT_SCENARIO_PATH,
                   help="scenario YAML (default: the shipped mount_dandenong_128.yaml)")
    p.add_argument("--methods", default=None,
                   help="comma-separated: " + ", ".join(m.value for m in Method) + " (default: all; pyvrp when "
                   "the bench extra is installed)")
    p.add_argument("--uavs", type=int, default=None, help="fleet size (default: the scenario's)")
    p.add_argument("--horizon-h", type=float, default=DEFAULTS.horizon_s / 3600.0)
    p.add_argument("--recharge-s", type=float, default=DEFAULTS.recharge_s)
    p.add_argument("--fill-cycles", type=float, default=DEFAULTS.fill_cycles)
    p.add_argument("--energy-drain-per-h", type=float, default=DEFAULTS.energy_drain_per_h)
    p.add_argument("--max-age-cycles", type=float, default=DEFAULTS.max_age_cycles,
                   help="a sensor without max_age_s must be read within this many read cycles")
    p.add_argument("--lookahead-sorties", type=int, default=DEFAULTS.lookahead_sorties)
    p.add_argument("--generations", type=int, default=DEFAULTS.generations, help="search generations per sortie")
    p.add_argument("--population", type=int, default=DEFAULTS.population)
    p.add_argument("--seed", type=int, default=DEFAULTS.seed)
    p.add_argument("--pyvrp-iterations", type=int, default=DEFAULTS.pyvrp_iterations,
                   help="PyVRP iterations per sortie (method pyvrp)")
    p.add_argument("--max-uavs", type=int, default=8, help="largest fleet tried by the fleet search")
    p.add_argument("--no-fleet-search", action="store_true", help="skip the smallest-lossless-fleet search")
    p.add_argument("--out", type=Path, default=Path("out/campaign"), help="directory for the table and figures")
    p.set_defaults(func=run)


def table(results: list[CampaignResult]) -> str:
    """The per-method table (MB, hours, seconds)."""
    head = ("method", "sorties", "collected MB", "lost MB", "1st sortie MB", "after MB", "overflows",
            "stranded MB", "total loss MB", "dead", "age viol.", "worst age h", "mean age h", "flight h",
            "slowest sortie s")
    rows = [(r.method.value, str(m.sorties), _mb(m.bytes_collected), _mb(m.bytes_lost), _mb(m.bytes_lost_first),
             _mb(m.bytes_lost_after_first), str(m.overflow_events), _mb(m.bytes_stranded), _mb(m.total_loss),
             str(m.sensors_dead), str(m.age_violations), f"{m.worst_age_s / 3600:.2f}", f"{m.mean_age_s / 3600:.2f}",
             f"{m.flight_time_s / 3600:.1f}", f"{max((s.planning_s for s in r.sorties), default=0.0):.1f}")
            for r in results for m in [r.metrics]]
    return text_table(head, rows, align=">")


def _mb(value: float) -> str:
    return f"{value / 1e6:.1f}"


def ratios(results: list[CampaignResult], bound: float) -> str:
    """The look-ahead against the PyVRP model and the first-sortie bound (empty without both)."""
    by = {r.method: r.metrics for r in results}
    a, b = by.get(Method.LOOKAHEAD), by.get(Method.PYVRP)
    if a is None or b is None:
        return ""

    def ratio(x: float, y: float) -> str:
        return "0 / 0" if x == y == 0 else (f"{x / y:.2f}" if y else "inf")

    return ("look-ahead / pyvrp: total loss after the first sortie "
            f"{ratio(a.bytes_lost_after_first + a.bytes_stranded, b.bytes_lost_after_first + b.bytes_stranded)}, "
            f"over the campaign {ratio(a.total_loss, b.total_loss)}, worst age {ratio(a.worst_age_s, b.worst_age_s)}; "
            f"look-ahead's first sortie / bound {ratio(a.bytes_lost_first, bound)}")


def stale_lines(results: list[CampaignResult], most: int = 8) -> str:
    """For each method with age violations: which sensors, and why (grouped by reason)."""
    lines = []
    for r in results:
        by_reason: dict[str, list[int]] = {}
        for sid, why in stale_sensors(r).items():
            by_reason.setdefault(why, []).append(sid)
        for why, ids in sorted(by_reason.items()):
            shown = ", ".join(map(str, ids[:most])) + (f" and {len(ids) - most} more" if len(ids) > most else "")
            lines.append(f"  {r.method.value}: not kept fresh: sensors {shown}: {why}")
    return "\n".join(lines)


def router_for(method: Method) -> Router | None:
    """The router the method needs (the PyVRP model for pyvrp); PeerUnavailable without its package."""
    if method is not Method.PYVRP:
        return None
    from ..bench.campaign import pyvrp_router
    from ..bench.peers import pyvrp_api

    pyvrp_api("MaxIterations")
    return pyvrp_router


def default_methods() -> list[Method]:
    """Every method; pyvrp only when its package is installed (a note on stderr otherwise)."""
    from ..bench.peers import PeerUnavailable

    try:
        router_for(Method.PYVRP)
        return list(Method)
    except PeerUnavailable as exc:
        print(f"note: method pyvrp skipped: {exc}", file=sys.stderr)
        return [m for m in Method if m is not Method.PYVRP]


def run(args: argparse.Namespace) -> int:
    """Run the campaigns; exit code 2 for a bad scenario or option."""
    from ..bench.peers import PeerUnavailable

    scenario = load(args.scenario)
    if scenario is None:
        return 2
    try:
        methods = [Method(m.strip()) for m in args.methods.split(",")] if args.methods else default_methods()
    except ValueError:
        print(f"error: --methods: {args.methods!r}: expected a comma-separated subset of "
              f"{', '.join(m.value for m in Method)}", file=sys.stderr)
        return 2
    try:
        settings = CampaignSettings(horizon_s=args.horizon_h * 3600.0, recharge_s=args.recharge_s,
                                    fill_cycles=args.fill_cycles, energy_drain_per_h=args.energy_drain_per_h,
                                    max_age_cycles=args.max_age_cycles, lookahead_sorties=args.lookahead_sorties,
                                    population=args.population, generations=args.generations, seed=args.seed,
                                    pyvrp_iterations=args.pyvrp_iterations)
        for name, value in (("--uavs", args.uavs), ("--max-uavs", args.max_uavs)):
            if value is not None and value < 1:
                raise ValueError(f"{name}: must be >= 1 (got {value})")
        fleet = fleet_of(scenario, args.uavs) if args.uavs is not None else scenario
        routers = {m: router_for(m) for m in methods}
    except (ValueError, PeerUnavailable) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    from tqdm import tqdm

    results = []
    started = time.perf_counter()
    for method in methods:
        with tqdm(total=round(settings.horizon_s / 3600, 2), desc=method.value, unit="h", disable=None,
                  leave=False) as bar:
            results.append(run_campaign(fleet, settings, method, router=routers[method],
                                        progress=lambda t: bar.update(round(t / 3600 - bar.n, 2))))
    elapsed = time.perf_counter() - started
    bound = first_sortie_bound(fleet, settings)
    text = (f"{scenario.name}: {len(fleet.uavs)} UAVs, {settings.horizon_s / 3600:g} h, recharge "
            f"{settings.recharge_s:g} s, buffers fill in {settings.fill_cycles:g} read cycles, sensors use "
            f"{settings.energy_drain_per_h:g} of their battery per hour, data older than "
            f"{settings.max_age_cycles:g} read cycles is an age violation, seed {settings.seed}; "
            f"all methods {elapsed:.1f} s\n" + table(results)
            + f"\nfirst-sortie window: {first_window_s(fleet) / 3600:.2f} h; no plan loses less than "
            f"{bound / 1e6:.1f} MB to overflow in it")
    for extra in (ratios(results, bound), stale_lines(results)):
        if extra:
            text += "\n" + extra
    print(text)
    if not args.no_fleet_search:
        started = time.perf_counter()
        lines = []
        for method in methods:
            with tqdm(desc=f"fleet {method.value}", unit="campaign", disable=None, leave=False) as bar:
                k = smallest_fleet(scenario, settings, method, args.max_uavs, progress=lambda _: bar.update(),
                                   router=routers[method])
            lines.append(f"  {method.value}: " + (f"{k} UAVs" if k else f"none up to {args.max_uavs} UAVs"))
        fleet_text = (f"smallest fleet that loses nothing after its first sortie "
                      f"({time.perf_counter() - started:.1f} s):\n" + "\n".join(lines))
        print(fleet_text)
        text += "\n" + fleet_text
    write_outputs(args.out, results, text)
    return 0


def write_outputs(out: Path, results: list[CampaignResult], text: str) -> None:
    """The table and the figures into ``out``."""
    from ..core.campaign.plotting import plot_buffer_levels, plot_bytes_lost, plot_sortie_routes
    from ..core.plotting import save_figure

    out.mkdir(parents=True, exist_ok=True)
    (out / "table.txt").write_text(text + "\n")
    save_figure(out / "bytes_lost.png", lambda ax: plot_bytes_lost(ax, results))
    for r in results:
        save_figure(out / f"buffer_levels_{r.method.value}.png", lambda ax, r=r: plot_buffer_levels(ax, r))
        save_figure(out / f"sorties_{r.method.value}.png",
                    *[lambda ax, r=r, i=i: plot_sortie_routes(ax, r, i) for i in range(len(r.sorties))], columns=4)
    print(f"table and figures written to {out}/")
