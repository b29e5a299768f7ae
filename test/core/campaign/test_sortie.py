"""One sortie's reads re-predicted at the UAV's arrival: a stop the longer hovers push past a budget."""

import numpy as np

from uav_fleet_planner.core.campaign import CampaignSettings
from uav_fleet_planner.core.campaign.network import NetworkState, SensorModel
from uav_fleet_planner.core.campaign.sortie import (CollectionPointCache, SortieInputs, _least_loss, expected_bytes,
                                                    place_cut_stops, sortie_scenario, timed_reads)
from uav_fleet_planner.core.pipeline import build_problem

from .conftest import make


def _inputs(scenario) -> SortieInputs:
    settings = CampaignSettings(horizon_s=900.0)
    model = SensorModel.from_scenario(scenario, settings)
    state = NetworkState.initial(scenario, max_age=model.max_age)
    sortie = sortie_scenario(scenario, state, from_dock=False)
    cps = CollectionPointCache(0).points(sortie, np.ones(model.n), expected_bytes(scenario, model, state, settings))
    return SortieInputs(sortie, cps, build_problem(sortie, cps), model, state, settings, 0.0, 0)


def test_a_stop_the_longer_hovers_push_past_a_budget_moves_to_a_uav_with_room():
    """UAV 1 would read both sensors; with sensor 2's buffer grown by its read the route outruns
    the battery, so the plain re-prediction cuts it; placed again it goes to the idle UAV 2, every
    route fits with the hovers at its reads and both sensors are read."""
    uav = {"start": {"x": 500, "y": 500}, "speed_mps": 10, "endurance_s": 250, "t0_s": 20}
    inputs = _inputs(make(uavs=[{"id": "uav_1", **uav}, {"id": "uav_2", **uav}]))
    node = {c.sensor_ids[0]: v for v, c in enumerate(inputs.cps)}
    routes = [[node[1], node[2]], []]
    assert timed_reads(inputs, routes)[1] == [[node[1]], []]
    placed = place_cut_stops(inputs, routes)
    assert placed == [[node[1]], [node[2]]]
    _, kept, reads = timed_reads(inputs, placed)
    assert kept == placed and sorted(r.index for r in reads) == [0, 1]


def test_of_two_orders_the_one_leaving_least_to_overflow_in_the_window_is_flown():
    """One UAV reaches one sensor per sortie: the routes reading sensor 2 (full 100 s after the
    launch) leave less to overflow within the battery than those reading sensor 1, in either
    order of the candidates; of two equal candidates the first is kept."""
    inputs = _inputs(make())
    node = {c.sensor_ids[0]: v for v, c in enumerate(inputs.cps)}
    urgent, other = [[node[2]]], [[node[1]]]
    assert _least_loss(inputs, [other, urgent]) == urgent
    assert _least_loss(inputs, [urgent, other]) == urgent
    assert _least_loss(inputs, [other, [list(other[0])]]) is other
