"""When a re-plan request re-plans: each thing that puts the current plan out of date, and none."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

from uav_fleet_planner.core.mission.outdated import RouteStatus, why_replan
from uav_fleet_planner.core.pipeline import PlannerSettings, plan_mission
from uav_fleet_planner.core.scenario import load_scenario
from uav_fleet_planner.core.search.settings import Algorithm, SearchSettings
from uav_fleet_planner.core.vehicle import VehicleState as S

TINY = load_scenario(str(Path(__file__).parents[1] / "fixtures" / "tiny.yaml"))
UAVS = {u.id: u for u in TINY.uavs}


@pytest.fixture(scope="module")
def plan():
    plan = plan_mission(TINY, PlannerSettings(SearchSettings(algorithm=Algorithm.PAPER, seed=3, population=8,
                                                             generations=10)))
    assert all(u.sensor_ids for u in plan.uavs)
    return plan


def flying(plan, uav_id: str, **fields) -> RouteStatus:
    """``uav_id`` at its start, on its way to waypoint 0 of ``plan`` with a full battery."""
    u = next(u for u in plan.uavs if u.uav_id == uav_id)
    base = dict(state=S.EN_ROUTE, plan_id=plan.plan_id, current_waypoint=0, x=u.start_x, y=u.start_y,
                battery_s=UAVS[uav_id].endurance_s)
    return RouteStatus(**{**base, **fields})


def sensor_of(plan, uav_id: str) -> int:
    return next(u for u in plan.uavs if u.uav_id == uav_id).sensor_ids[0]


def s1(p) -> int:
    return sensor_of(p, "uav_1")


def s2(p) -> int:
    return sensor_of(p, "uav_2")


CASES = {  # case: (plan -> (out, collected, statuses, updates waiting), the answer or plan -> the answer)
    "nothing new": (lambda p: ((), (), {}, False), None),
    "dropped by the request": (lambda p: (("uav_1",), (), {}, False), "uav_1 out"),
    "FAILED by its status": (lambda p: ((), (), {"uav_2": flying(p, "uav_2", state=S.FAILED)}, False), "uav_2 out"),
    "LANDED by its status": (lambda p: ((), (), {"uav_1": flying(p, "uav_1", state=S.LANDED)}, False), "uav_1 out"),
    "sensor updates waiting": (lambda p: ((), (), {}, True), "sensor updates"),
    "collected by another UAV": (
        lambda p: ((), (s1(p),), {}, False),
        lambda p: f"sensors [{s1(p)}] on uav_1's route were collected by another UAV"),
    "collected by the UAV itself": (
        lambda p: ((), (s1(p),), {"uav_1": flying(p, "uav_1", sensors_collected=(s1(p),))}, False), None),
    "missed under this plan": (
        lambda p: ((), (), {"uav_2": flying(p, "uav_2", sensors_missed=(s2(p),))}, False),
        lambda p: f"uav_2 could not read sensors [{s2(p)}] of its route"),
    "missed under an older plan": (
        lambda p: ((), (), {"uav_2": flying(p, "uav_2", plan_id=p.plan_id - 1, sensors_missed=(s2(p),))}, False),
        None),
    "short of battery": (lambda p: ((), (), {"uav_1": flying(p, "uav_1", battery_s=1.0)}, False), "battery"),
    "short of battery on the ground": (
        lambda p: ((), (), {"uav_1": flying(p, "uav_1", state=S.IDLE, battery_s=1.0)}, False), None),
}


@pytest.mark.parametrize("case", list(CASES))
def test_what_puts_the_plan_out_of_date(plan, case: str) -> None:
    make, expected = CASES[case]
    out, collected, statuses, waiting = make(plan)
    why = why_replan(plan, UAVS, out, collected, statuses, waiting)
    if expected is None or expected == "battery":
        assert (why is None) == (expected is None), why
        if expected == "battery":
            assert why.startswith("uav_1 has 1 s of battery for a route needing ")
    else:
        assert why == (expected(plan) if callable(expected) else expected)


def test_a_uav_already_dead_in_the_plan_is_not_newly_out(plan) -> None:
    dead = replace(plan, uavs=[replace(u, alive=u.uav_id != "uav_2") for u in plan.uavs])
    assert why_replan(dead, UAVS, ("uav_2",), (), {"uav_2": flying(plan, "uav_2", state=S.FAILED)}, False) is None
