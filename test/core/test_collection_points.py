"""Collection points by affinity propagation: near sensors merge, far ones don't, all covered once."""

import math
from pathlib import Path

import numpy as np
import pytest

from uav_fleet_planner.core.collection_points import collection_points
from uav_fleet_planner.core.default_scenario import default_scenario
from uav_fleet_planner.core.scenario import Sensor, load_scenario

FIXTURES = Path(__file__).parent / "fixtures"


def test_tiny_known_answer():
    sc = load_scenario(FIXTURES / "tiny.yaml")
    cps = collection_points(sc, seed=0)
    assert [cp.sensor_ids for cp in cps] == [(1, 2), (3, 4), (5,), (6,)]  # 7 is dead: no CP
    assert [cp.id for cp in cps] == [0, 1, 2, 3]
    assert cps[0].hover_s == 14.0 and cps[0].priority == 170.0
    assert (cps[2].x, cps[2].y, cps[2].hover_s) == (100.0, 900.0, 22.0)


def _check_cover(sc, cps):
    ids = [i for cp in cps for i in cp.sensor_ids]
    assert sorted(ids) == sorted(s.id for s in sc.alive_sensors)  # every alive sensor exactly once
    for cp in cps:
        for i in cp.sensor_ids:
            s = sc.sensor(i)
            assert math.dist((s.x, s.y), (cp.x, cp.y)) <= sc.link_range_m + 1e-9


def test_a_chain_longer_than_the_link_range_is_split():
    sc = load_scenario(FIXTURES / "tiny.yaml")
    chain = tuple(Sensor(10 + i, 300.0 + 30.0 * i, 500.0) for i in range(10))  # 270 m long, range 50
    sc = type(sc)(**{**sc.__dict__, "sensors": chain})
    cps = collection_points(sc, seed=0)
    _check_cover(sc, cps)
    assert 3 <= len(cps) <= 6  # merged (not 10 singletons) but not into one CP


def test_default_scenario_cover_and_seed():
    sc = default_scenario()
    cps = collection_points(sc, seed=3)
    _check_cover(sc, cps)
    assert len(cps) < len(sc.sensors)
    hover = sum(cp.hover_s for cp in cps)
    assert hover == pytest.approx(sc.hover.hover_time(sc.sensors))
    again = collection_points(sc, seed=3)
    assert again == cps
    sizes = np.bincount([len(cp.sensor_ids) for cp in cps])
    assert sizes[1] > 0 and sizes[2:].sum() > 0


def test_large_component_is_tiled_and_still_covered(monkeypatch):
    """A component above AP_MAX_SENSORS is clustered in tiles; every sensor stays in range of its CP."""
    from uav_fleet_planner.core import collection_points as cp_module

    sc = default_scenario(0)
    whole = collection_points(sc, seed=0)
    monkeypatch.setattr(cp_module, "AP_MAX_SENSORS", 16)
    tiled = collection_points(sc, seed=0)
    _check_cover(sc, tiled)
    assert [c.sensor_ids for c in tiled] != [c.sensor_ids for c in whole]  # the tiles did change the CPs


def test_past_deadline_clusters_greedily_and_covers_everything():
    """With no time left every tile is clustered by the greedy cover, which is still a valid cover."""
    import time

    sc = default_scenario(0)
    greedy = collection_points(sc, seed=0, deadline=time.perf_counter() - 1.0)
    _check_cover(sc, greedy)
    assert len(greedy) <= len(sc.alive_sensors)
