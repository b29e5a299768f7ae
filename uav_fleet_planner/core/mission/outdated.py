"""When a re-plan request re-plans: what makes the current plan out of date.

A request is answered with the current plan unless something it does not yet reflect has
happened, so that a caller cannot reshuffle routes mid-flight and have a sensor one UAV is
reading given to another.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Mapping

from ..plan import Plan
from ..scenario import Uav
from ..vehicle import TERMINAL_STATES, VehicleState
from .dropout import FLYING_ROUTE, remaining_route_need


@dataclass(frozen=True)
class RouteStatus:
    """The fields of a UAV's newest status that say how far it is along its route."""

    state: VehicleState
    plan_id: int
    current_waypoint: int
    x: float
    y: float
    battery_s: float
    sensors_collected: tuple[int, ...] = ()
    sensors_missed: tuple[int, ...] = ()


def why_replan(plan: Plan, uavs: Mapping[str, Uav], out: Iterable[str], collected: Iterable[int],
               statuses: Mapping[str, RouteStatus], updates_waiting: bool) -> str | None:
    """What makes ``plan`` out of date, or None: a UAV newly out (``out``, or FAILED, LOST or
    LANDED by its status), sensor updates waiting, a sensor ``collected`` by someone else still on
    a live UAV's route, a sensor of a live UAV's route that it failed to read under this plan, or
    a live UAV short of battery for the rest of its route."""
    collected = set(collected)
    terminal = {u for u, s in statuses.items() if s.state in TERMINAL_STATES}
    newly_out = (set(out) | terminal) - {u.uav_id for u in plan.uavs if not u.alive}
    if newly_out:
        return f"{', '.join(sorted(newly_out))} out"
    if updates_waiting:
        return "sensor updates"
    for u in (u for u in plan.uavs if u.alive):
        s = statuses.get(u.uav_id)
        current = s is not None and s.plan_id == plan.plan_id and s.current_waypoint >= 0
        left = u.stops[s.current_waypoint:] if current else u.stops
        taken = {i for st in left for i in st.sensor_ids} & collected - set(s.sensors_collected if s else ())
        if taken:
            return f"sensors {sorted(taken)[:5]} on {u.uav_id}'s route were collected by another UAV"
        missed = set(s.sensors_missed) & set(u.sensor_ids) - collected if s and s.plan_id == plan.plan_id else ()
        if missed:
            return f"{u.uav_id} could not read sensors {sorted(missed)[:5]} of its route"
        if current and s.state in FLYING_ROUTE:
            uav = uavs[u.uav_id]
            need = remaining_route_need(
                s.x, s.y, [(st.x, st.y, st.departure_s - st.arrival_s) for st in left],
                (u.dock_x, u.dock_y), uav.speed_mps, uav.t0_s / 2, uav.reserve_s,
                hovering=s.state == VehicleState.COLLECTING)
            if s.battery_s < need:
                return f"{u.uav_id} has {s.battery_s:.0f} s of battery for a route needing {need:.0f} s"
    return None
