"""The second campaign network: generated from its seed, shipped as it is generated."""

import numpy as np

from uav_fleet_planner.core.campaign.mixed_network import (FAR_SENSORS, MIXED_NETWORK_PATH, READ_CYCLES_S,
                                                           mixed_network, write_mixed_network)
from uav_fleet_planner.core.default_scenario import DEFAULT_SCENARIO_PATH, write_default_scenario
from uav_fleet_planner.core.scenario import load_scenario, scenario_to_dict


def test_the_shipped_file_is_the_generator_output():
    """The scenario file under config/scenarios is ``mixed_network()``; another seed differs."""
    shipped = load_scenario(MIXED_NETWORK_PATH)
    assert scenario_to_dict(shipped) == scenario_to_dict(mixed_network())
    assert mixed_network(seed=1) != shipped and mixed_network(seed=1) == mixed_network(seed=1)


def test_both_shipped_networks_are_written_as_shipped_header_included(tmp_path):
    """Each writer writes its shipped file to the byte, its header naming the writer and seed."""
    for write, shipped, call in ((write_mixed_network, MIXED_NETWORK_PATH, "write_mixed_network(seed=300)"),
                                 (write_default_scenario, DEFAULT_SCENARIO_PATH, "write_default_scenario(seed=128)")):
        out = tmp_path / shipped.name
        write(out)
        assert out.read_text() == shipped.read_text()
        assert f"{call}; do not edit by hand." in out.read_text().splitlines()[1]


def test_it_mixes_cycles_and_buffers_and_has_a_far_cluster_a_uav_can_reach():
    """300 sensors, 6 UAVs, every read cycle and several buffer sizes; the far cluster lies
    beyond every other sensor and a UAV can fly out to it, read one sensor and come back."""
    sc = mixed_network()
    assert len(sc.sensors) == 300 and len(sc.uavs) == 6
    assert {s.read_cycle_s for s in sc.sensors} == set(READ_CYCLES_S)
    assert len({s.buffer_bytes for s in sc.sensors}) >= 3
    dist = np.array([np.hypot(s.x - sc.dock_x, s.y - sc.dock_y) for s in sc.sensors])
    far, near = dist[-FAR_SENSORS:], dist[:-FAR_SENSORS]
    assert far.min() > near.max()
    uav = sc.uavs[0]
    worst = max(sc.sensors[-FAR_SENSORS:], key=lambda s: np.hypot(s.x - sc.dock_x, s.y - sc.dock_y))
    flight = 2 * (np.hypot(worst.x - sc.dock_x, worst.y - sc.dock_y) - sc.link_range_m) / uav.speed_mps
    assert uav.t0_s + flight + sc.hover.hover_time([worst]) <= uav.budget_s
