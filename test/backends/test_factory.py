"""make_backend: the proxy's options to a backend, bad ones named in the error (never the key)."""

from __future__ import annotations

from pathlib import Path

import pytest

from uav_fleet_planner.backends.factory import make_backend
from uav_fleet_planner.backends.sim import Faults, SimBackend
from uav_fleet_planner.core.scenario import load_scenario

SCENARIO = load_scenario(Path(__file__).parents[1] / "nodes" / "fixtures" / "proxy_scenario.yaml")
UAV = SCENARIO.uav("uav_1")
SIM = {"fail_at_s": -1.0, "battery_fault_at_s": 30.0, "battery_fault_drop_pct": 20.0, "link_lost_at_s": 0.0}
MAV = {"connection": "udpin:127.0.0.1:9", "target_system": 1, "target_component": 1, "autopilot": "ardupilot",
       "heartbeat_timeout_s": 3.0, "connect_timeout_s": 0.1, "battery_capacity_s": -1.0, "signing_key": "",
       "turnaround_battery_pct": 80.0, "turnaround_timeout_s": 600.0}


def test_the_sim_backend_takes_the_scenarios_uav_and_the_faults_set() -> None:
    sim = make_backend("sim", SCENARIO, UAV, SIM)
    assert isinstance(sim, SimBackend) and sim.endurance_s == UAV.endurance_s and sim.speed == UAV.speed_mps
    assert sim.faults == Faults(fail_at_s=None, battery_fault_at_s=30.0, battery_fault_drop_pct=20.0,
                                link_lost_at_s=0.0)  # negative: off; 0 is a time
    assert all(s.id in sim.field for s in SCENARIO.sensors)


# (kind, options changed, error)
BAD = [
    ("gazebo", {}, "backend: 'gazebo' is not one of sim, mavlink"),
    ("mavlink", {"connection": ""}, "backend mavlink needs the parameter connection"),
    ("mavlink", {"autopilot": "inav", "signing_key": "s3cret"}, "mavlink backend: autopilot must be one of"),
    ("mavlink", {"turnaround_timeout_s": 0.0}, "mavlink backend: need 0 <= turnaround_battery_pct <= 100 and "
                                                "turnaround_timeout_s > 0, not 80 and 0"),
]


@pytest.mark.parametrize("kind, changed, error", BAD)
def test_a_bad_option_is_named(kind, changed, error) -> None:
    with pytest.raises(ValueError) as err:
        make_backend(kind, SCENARIO, UAV, {**SIM, **MAV, **changed})
    assert str(err.value).startswith(error) and "s3cret" not in str(err.value)


def test_the_mavlink_backend_falls_back_on_the_uavs_endurance() -> None:
    backend = make_backend("mavlink", SCENARIO, UAV, MAV)
    try:
        assert backend.battery.capacity_s == UAV.endurance_s and backend.uploads is None and backend.link_ok
        assert (backend.turnaround_battery_pct, backend.turnaround_timeout_s) == (80.0, 600.0)
    finally:
        backend.close()
