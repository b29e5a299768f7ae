"""The first-sortie bound: below every plan's first-sortie loss, an exact optimum's included."""

import copy
import itertools

import numpy as np
import pytest

from uav_fleet_planner.core.campaign import CampaignSettings, Method, run_campaign
from uav_fleet_planner.core.campaign.bound import STEP_S, first_sortie_bound
from uav_fleet_planner.core.campaign.network import NetworkState, SensorModel, grow, read
from uav_fleet_planner.core.campaign.run import first_window_s
from uav_fleet_planner.core.campaign.sortie import (CollectionPointCache, SortieInputs, expected_bytes,
                                                    sortie_scenario, timed_reads)
from uav_fleet_planner.core.pipeline import build_problem
from uav_fleet_planner.core.scenario import scenario_from_dict

from .conftest import TWO_SENSORS, make
from .test_run import CORE_METHODS, settings


def random_network(seed: int, sensors: int = 4, uavs: int = 2):
    """``sensors`` sensors spread over 1.2 km, most buffers full or nearly, fast links to fill;
    ``uavs`` UAVs at random starts with a 300 s battery."""
    rng = np.random.default_rng(seed)
    return scenario_from_dict({
        "name": f"bound_{seed}", "bounds": {"x_min": 0, "x_max": 1200, "y_min": 0, "y_max": 1200},
        "origin": {"lat": -37.8277778, "lon": 145.3525, "alt": 400}, "dock": {"x": 600, "y": 600},
        "link_range_m": 30, "hover": {"link_rate_Bps": 2000, "hello_s": 2},
        "uavs": [{"id": f"uav_{k}", "start": {"x": float(x), "y": float(y)}, "speed_mps": 10, "endurance_s": 300,
                  "t0_s": 10} for k, (x, y) in enumerate(rng.uniform(200, 1000, size=(uavs, 2)))],
        "sensors": [{"id": i + 1, "x": float(x), "y": float(y), "buffer_bytes": 60000,
                     "buffer_fill": float(rng.choice([1.0, 0.97, 0.8])), "data_rate_Bps": float(rng.choice([50, 200])),
                     "energy_drain_per_h": 0} for i, (x, y) in enumerate(rng.uniform(100, 1100, size=(sensors, 2)))],
    })


def least_first_sortie_loss(scenario, campaign: CampaignSettings) -> float:
    """The least overflow in the first sortie's window over every assignment and order of the
    collection points to the UAVs, each read timed as the campaign times it."""
    model = SensorModel.from_scenario(scenario, campaign)
    state = NetworkState.initial(scenario, max_age=model.max_age)
    sortie = sortie_scenario(scenario, state, from_dock=False)
    cps = CollectionPointCache(campaign.seed).points(sortie, np.zeros(model.n),
                                                     expected_bytes(scenario, model, state, campaign))
    inputs = SortieInputs(sortie, cps, build_problem(sortie, cps), model, state, campaign, 0.0, campaign.seed)
    end, q, best = first_window_s(scenario), len(scenario.uavs), np.inf
    for owner in itertools.product(range(-1, q), repeat=len(cps)):
        groups = [[v for v, k in enumerate(owner) if k == u] for u in range(q)]
        for routes in itertools.product(*(itertools.permutations(g) for g in groups)):
            _, _, reads = timed_reads(inputs, [list(r) for r in routes])
            s = state
            for r in (r for r in reads if r.time_s <= end):
                s, _ = read(grow(model, s, r.time_s), r.index)
            best = min(best, float(grow(model, s, end).overflow.sum()))
    return best


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_the_bound_is_below_the_exact_optimum_and_every_method(seed):
    """On small networks (every plan enumerated) the bound is at most the least first-sortie
    loss of any plan, and so of each method; it is not vacuous."""
    scenario = random_network(seed)
    campaign = settings(horizon_s=first_window_s(scenario))
    bound = first_sortie_bound(scenario, campaign)
    exact = least_first_sortie_loss(scenario, campaign)
    assert 0 < bound <= exact + 1e-6
    for method in CORE_METHODS:
        assert run_campaign(scenario, campaign, method).metrics.bytes_lost_first >= bound - 1e-6


def test_the_bound_counts_one_uav_reading_one_buffer_at_a_time():
    """Both buffers full at the start, one UAV between them: it reads one at its earliest
    (take-off 10 s, 35 s of flight to the link range, hello 2 s) and the other only after that
    upload (100 s), the flight across less both link ranges (70 s) and a hello, so each loses
    100 B/s until then (to a bin of the relaxation). With a 250 s battery the second read does
    not fit: that buffer loses all the window's 250 s."""
    full = make(sensor_0={"buffer_fill": 1.0, "data_rate_Bps": 100}, sensor_1={"buffer_fill": 1.0})
    short = first_sortie_bound(full, settings())
    assert short == pytest.approx(100 * 47 + 100 * 250)
    uav = {"id": "uav_1", "start": {"x": 500, "y": 500}, "speed_mps": 10, "endurance_s": 500, "t0_s": 20}
    long = make(uavs=[uav], sensor_0={"buffer_fill": 1.0, "data_rate_Bps": 100}, sensor_1={"buffer_fill": 1.0})
    bound = first_sortie_bound(long, settings())
    assert 100 * 47 + 100 * (47 + 100 + 70 + 2 - STEP_S) <= bound <= 100 * 47 + 100 * (47 + 100 + 70 + 2)
    for scenario, b in ((full, short), (long, bound)):
        for method in CORE_METHODS:
            assert run_campaign(scenario, settings(), method).metrics.bytes_lost_first >= b - 1e-6


def test_the_default_network_bound_is_below_every_core_method():
    """The shipped network, 3 UAVs: no method's first sortie loses less than the bound."""
    from uav_fleet_planner.core.campaign.fleet import fleet_of
    from uav_fleet_planner.core.default_scenario import DEFAULT_SCENARIO_PATH
    from uav_fleet_planner.core.scenario import load_scenario

    scenario = fleet_of(load_scenario(DEFAULT_SCENARIO_PATH), 3)
    campaign = CampaignSettings(horizon_s=first_window_s(scenario), generations=2, population=4)
    bound = first_sortie_bound(scenario, campaign)
    assert bound > 0
    for method in (Method.LOOKAHEAD, Method.OVERDUE):
        assert run_campaign(scenario, campaign, method).metrics.bytes_lost_first >= bound


def test_a_sensor_that_does_not_overflow_gives_no_shortcut_between_two_that_do():
    """A third sensor halfway between the two full buffers, empty and slow, so that it never
    overflows: whatever the UAV reads on the way, it still flies from one full buffer to the
    other, so the bound stays what it is without that sensor."""
    uav = {"id": "uav_1", "start": {"x": 500, "y": 500}, "speed_mps": 10, "endurance_s": 500, "t0_s": 20}
    full = {"buffer_fill": 1.0, "data_rate_Bps": 100}
    two = make(uavs=[uav], sensor_0=full, sensor_1={"buffer_fill": 1.0})
    idle = {"id": 3, "x": 500, "y": 520, "buffer_bytes": 100000, "buffer_fill": 0.0, "data_rate_Bps": 1,
            "energy_drain_per_h": 0}
    three = make(uavs=[uav], sensors=[*copy.deepcopy(TWO_SENSORS["sensors"]), idle], sensor_0=full,
                 sensor_1={"buffer_fill": 1.0})
    assert first_sortie_bound(three, settings()) == pytest.approx(first_sortie_bound(two, settings()))
