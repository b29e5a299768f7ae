"""Reading order: the buffer about to overflow is read first."""

import numpy as np

from uav_fleet_planner.core.campaign.order import order_for_overflow
from uav_fleet_planner.core.problem import Problem


def test_route_is_reversed_to_read_the_urgent_sensor_first():
    """Two stops on a loop from the dock: flying the loop the other way costs nothing and reads
    the sensor that overflows after 20 s before it overflows."""
    p = Problem(xy=[(0, 100), (100, 100)], prize=[1, 1], service=[0, 0], start_xy=[(0, 0)], end_xy=(0, 0),
                speed=[10.0], budget=[100.0], fixed_time=[0.0])
    node_of, onset, rates = np.array([0, 1]), np.array([np.inf, 15.0]), np.array([0.0, 10.0])
    assert order_for_overflow(p, [[0, 1]], node_of, onset, rates) == [[1, 0]]


def test_an_idle_uav_takes_over_a_stop_read_too_late():
    """UAV 0 has both stops, each about to overflow, and in either order reads one too late; the
    idle UAV 1 (same dock) takes one over and nothing is lost."""
    p = Problem(xy=[(0, 100), (0, 200)], prize=[1, 1], service=[50, 50], start_xy=[(0, 0), (0, 0)],
                end_xy=(0, 0), speed=[10.0, 10.0], budget=[200.0, 200.0], fixed_time=[0.0, 0.0])
    node_of, onset, rates = np.array([0, 1]), np.array([15.0, 25.0]), np.array([10.0, 10.0])
    routes = order_for_overflow(p, [[0, 1], []], node_of, onset, rates)
    assert sorted(routes) == [[0], [1]]
    assert all(p.route_duration(k, r) <= p.budget[k] for k, r in enumerate(routes))


def test_a_buffer_read_too_early_overflows_before_its_next_read():
    """The same loop, nothing overflows before the reads, but sensor 1 read before 25 s would
    fill up again before its next read: it is read last."""
    p = Problem(xy=[(0, 100), (100, 100)], prize=[1, 1], service=[0, 0], start_xy=[(0, 0)], end_xy=(0, 0),
                speed=[10.0], budget=[100.0], fixed_time=[0.0])
    node_of, onset, rates = np.array([0, 1]), np.array([np.inf, np.inf]), np.array([0.0, 10.0])
    late = np.array([-np.inf, 25.0])
    assert order_for_overflow(p, [[1, 0]], node_of, onset, rates, late) == [[0, 1]]
    assert order_for_overflow(p, [[1, 0]], node_of, onset, rates) == [[1, 0]]


def test_a_dying_sensor_is_read_last_but_before_it_dies():
    """Sensor 1 dies at 25 s: read first (at 14.1 s) it strands what it makes until then, read
    last (at 20 s) less; read after its death it would lose its whole buffer, so with death at
    15 s it is read first."""
    p = Problem(xy=[(0, 100), (100, 100)], prize=[1, 1], service=[0, 0], start_xy=[(0, 0)], end_xy=(0, 0),
                speed=[10.0], budget=[100.0], fixed_time=[0.0])
    node_of, onset, rates = np.array([0, 1]), np.array([np.inf, np.inf]), np.array([0.0, 10.0])
    held = np.array([0.0, 1e6])
    assert order_for_overflow(p, [[1, 0]], node_of, onset, rates, death=np.array([np.inf, 25.0]), held=held) \
        == [[0, 1]]
    assert order_for_overflow(p, [[0, 1]], node_of, onset, rates, death=np.array([np.inf, 15.0]), held=held) \
        == [[1, 0]]


def test_idle_battery_reads_spare_stops_without_delaying_the_landing():
    """UAV 0 flies to a far stop; idle UAV 1 takes the near spare stop (it lands before UAV 0),
    not the one that would land it after UAV 0."""
    p = Problem(xy=[(0, 300), (0, 50), (0, -400)], prize=[1, 0, 0], service=[0, 0, 0], start_xy=[(0, 0), (0, 0)],
                end_xy=(0, 0), speed=[10.0, 10.0], budget=[200.0, 200.0], fixed_time=[0.0, 0.0])
    node_of, onset, rates = np.array([0, 1, 2]), np.full(3, np.inf), np.zeros(3)
    routes = order_for_overflow(p, [[0], []], node_of, onset, rates, spare=[2, 1])
    assert routes == [[0], [1]]


def test_a_stop_worth_more_than_it_costs_is_taken_in():
    """The search left node 1 out; its prize (1000 bytes) outweighs nothing lost by reading it on
    the way, so the order step takes it in; a node without prize stays out."""
    p = Problem(xy=[(0, 100), (0, 50), (50, 0)], prize=[1, 1000, 0], service=[0, 0, 0], start_xy=[(0, 0)],
                end_xy=(0, 0), speed=[10.0], budget=[100.0], fixed_time=[0.0])
    node_of, onset, rates = np.array([0, 1, 2]), np.full(3, np.inf), np.zeros(3)
    assert order_for_overflow(p, [[0]], node_of, onset, rates, prizes=p.prize) == [[1, 0]]



def test_a_stop_that_saves_bytes_is_kept_though_its_buffer_overflows_again_before_the_next_sortie():
    """Sensor 2 overflows 10 s after the launch and, read now, again before the next sortie; the
    read still saves most of what waiting would lose, so the look-ahead's first sortie reads it
    (the reading order weighs a stop by all that leaving it out loses, not by its prize alone)."""
    from uav_fleet_planner.core.campaign import CampaignSettings, Method, run_campaign
    from .conftest import make

    uav = {"id": "uav_1", "start": {"x": 500, "y": 500}, "speed_mps": 10, "endurance_s": 400, "t0_s": 20}
    pair = make(uavs=[uav], sensor_0={"x": 890, "buffer_fill": 0.5, "data_rate_Bps": 1},
                sensor_1={"buffer_fill": 0.99, "data_rate_Bps": 100})
    first = run_campaign(pair, CampaignSettings(horizon_s=300.0, generations=2, population=4), Method.LOOKAHEAD)
    assert 1 in {r.index for r in first.sorties[0].reads}


def test_the_oldest_data_is_read_first_where_that_loses_nothing():
    """Nothing overflows on the loop; sensor 1's data is old (a weight per second of delay to its
    read): the loop is flown the other way to read it first; without the weight it is not."""
    p = Problem(xy=[(0, 100), (100, 100)], prize=[1, 1], service=[0, 0], start_xy=[(0, 0)], end_xy=(0, 0),
                speed=[10.0], budget=[100.0], fixed_time=[0.0])
    node_of, onset, rates = np.array([0, 1]), np.full(2, np.inf), np.zeros(2)
    assert order_for_overflow(p, [[0, 1]], node_of, onset, rates) == [[0, 1]]
    assert order_for_overflow(p, [[0, 1]], node_of, onset, rates, aged=np.array([0.0, 1.0])) == [[1, 0]]


def test_a_node_without_prize_is_taken_in_for_its_old_data_where_the_battery_has_room():
    """Node 1 has no prize; with a weight on its data age the order step takes it in (the
    battery has room), without it leaves it out."""
    p = Problem(xy=[(0, 100), (0, 50)], prize=[1, 0], service=[0, 0], start_xy=[(0, 0)], end_xy=(0, 0),
                speed=[10.0], budget=[100.0], fixed_time=[0.0])
    node_of, onset, rates = np.array([0, 1]), np.full(2, np.inf), np.zeros(2)
    assert order_for_overflow(p, [[0]], node_of, onset, rates, prizes=p.prize) == [[0]]
    assert order_for_overflow(p, [[0]], node_of, onset, rates, prizes=p.prize, aged=np.array([0.0, 1.0])) \
        == [[1, 0]]


def test_an_urgent_stop_takes_the_place_of_a_cheap_one_on_a_full_route():
    """Sensor 0 overflows from the launch; UAV 0 reads it at 20 s. UAV 1, 10 s away, has no
    battery left beside its stop 2 (a prize of 1 byte): stop 2 leaves the routes so that UAV 1
    reads sensor 0 at 10 s, saving 100 bytes; with stop 2 worth more than that it stays, and
    without ``evict`` (after the first sortie) no stop leaves for another."""
    p = Problem(xy=[(0, 200), (0, 100), (0, 400)], prize=[1e6, 1e6, 1], service=[0, 100, 0],
                start_xy=[(0, 0), (0, 300)], end_xy=[(0, 0), (0, 300)], speed=[10.0, 10.0], budget=[140.0, 20.0],
                fixed_time=[0.0, 0.0])
    node_of, onset, rates = np.array([0, 1, 2]), np.array([0.0, np.inf, np.inf]), np.array([10.0, 0.0, 0.0])
    assert order_for_overflow(p, [[1, 0], [2]], node_of, onset, rates, prizes=p.prize, evict=True) == [[1], [0]]
    assert order_for_overflow(p, [[1, 0], [2]], node_of, onset, rates, prizes=p.prize) == [[0, 1], [2]]
    dear = np.array([1e6, 1e6, 150.0])
    assert order_for_overflow(p, [[1, 0], [2]], node_of, onset, rates, prizes=dear, evict=True) == [[0, 1], [2]]
