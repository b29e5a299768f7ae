"""The campaign's PyVRP model: time windows order the reads, and it runs as ``--methods pyvrp``."""

import pytest

from uav_fleet_planner.core.campaign import CampaignSettings, Method, run_campaign

from ..core.campaign.conftest import make

pytest.importorskip("pyvrp")

from uav_fleet_planner.bench.campaign import pyvrp_router  # noqa: E402

#: One UAV at 1 m/s between two buffers 400 m either side of the dock: sensor 2 overflows 700 s
#: after the launch, sensor 1 after 1000 s; reading one first delays the other by ~840 s.
RACE = make(uavs=[{"id": "uav_1", "start": {"x": 500, "y": 500}, "speed_mps": 1, "endurance_s": 2000, "t0_s": 20}],
            hover={"link_rate_Bps": 10_000, "hello_s": 2},
            sensor_0={"buffer_bytes": 400_000, "buffer_fill": 0.875, "data_rate_Bps": 50},
            sensor_1={"buffer_bytes": 400_000, "buffer_fill": 0.825, "data_rate_Bps": 100})
ONE_SORTIE = CampaignSettings(horizon_s=1500.0, recharge_s=100.0, generations=2, population=4, pyvrp_iterations=300)


def test_the_deadline_copies_read_the_earlier_overflow_first():
    """Both routes are as long; only the time windows tell that sensor 2 must come first, and
    then sensor 1 loses less (it overflows later) than sensor 2 would."""
    r = run_campaign(RACE, ONE_SORTIE, Method.PYVRP, router=pyvrp_router)
    assert r.sorties[0].plan.visited_sensors == [2, 1]
    read_1 = next(x for x in r.sorties[0].reads if x.index == 0)
    assert r.final.overflow[1] == 0.0
    assert r.final.overflow[0] == pytest.approx(50 * (read_1.time_s - 1000.0))


def test_the_method_needs_its_router():
    """Without the bench's router the core refuses the method, naming what it needs."""
    with pytest.raises(ValueError, match="pyvrp"):
        run_campaign(make(), ONE_SORTIE, Method.PYVRP)
