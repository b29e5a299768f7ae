"""Route pool and set-packing recombination on clumps of eight nodes with known answers."""

import numpy as np

from uav_fleet_planner.core.problem import Problem, check_routes
from uav_fleet_planner.core.search import evaluate as ev
from uav_fleet_planner.core.search.route_pool import RoutePool, vehicle_classes

CENTRES = np.array([[-100.0, 0.0], [100.0, 0.0], [100.0, 60.0]])
W, E, N = ([8 * c + i for i in range(8)] for c in range(3))


def clumps(start_xy=np.zeros((3, 2)), budget=1000.0) -> Problem:
    """Clumps west, east and north-east, eight nodes of prize 1 each."""
    offsets = np.array([[np.cos(a), np.sin(a)] for a in np.linspace(0, 2 * np.pi, 8, endpoint=False)])
    xy = np.vstack([c + 5 * offsets for c in CENTRES])
    return Problem(xy=xy, prize=np.ones(24), service=np.zeros(24), start_xy=start_xy, end_xy=[0, 0],
                   speed=1.0, budget=budget)


def test_uavs_alike_in_start_end_speed_budget_and_mask_share_a_class():
    assert vehicle_classes(ev.make_instance(clumps())).tolist() == [0, 0, 0]
    moved = clumps(start_xy=[[0, 0], [0, 0], [10, 0]])
    assert vehicle_classes(ev.make_instance(moved)).tolist() == [0, 0, 1]
    assert vehicle_classes(ev.make_instance(clumps(budget=[1000, 900, 1000]))).tolist() == [0, 1, 0]
    masked = np.ones((3, 24), dtype=bool)
    masked[0, W] = False
    assert vehicle_classes(ev.make_instance(clumps(), masked)).tolist() == [0, 1, 1]


def test_a_node_set_is_kept_once_with_its_shortest_order():
    inst = ev.make_instance(clumps())
    pool = RoutePool(inst)
    zigzag = [W[0], W[4], W[1], W[5], W[2], W[6], W[3], W[7]]
    pool.add(ev.state_from_routes(inst, [zigzag, [], []]))
    pool.add(ev.state_from_routes(inst, [[], W, E]))  # W in ring order: shorter
    assert len(pool.routes) == 2 and pool.new == 2
    time, order = pool.routes[(0, tuple(W))]
    assert order.tolist() == W and np.isclose(time, ev.state_from_routes(inst, [W, [], []])[2][0])


def test_past_its_visit_cap_the_pool_drops_the_routes_seen_longest_ago(monkeypatch):
    from uav_fleet_planner.core.search import route_pool

    monkeypatch.setattr(route_pool, "POOL_VISITS", 16)
    inst = ev.make_instance(clumps())
    pool = RoutePool(inst)
    pool.add(ev.state_from_routes(inst, [W, E, []]))
    pool.add(ev.state_from_routes(inst, [[], W, []]))  # W seen again: now the most recent
    pool.add(ev.state_from_routes(inst, [N, [], []]))
    assert [nodes for _, nodes in pool.routes] == [tuple(W), tuple(N)] and pool.visits == 16


def test_recombination_joins_routes_of_plans_that_never_met():
    problem = clumps()
    inst = ev.make_instance(problem)
    pool = RoutePool(inst)
    a = ev.state_from_routes(inst, [W, E[:4], []])  # 12
    b = ev.state_from_routes(inst, [[], E, N[:4]])  # 12
    pool.add(a)
    pool.add(b)
    packed = pool.recombine(12.0)
    routes = ev.routes_of(packed)
    assert sorted(map(sorted, routes)) == [W, E, N[:4]]  # W of a with E and N[:4] of b
    assert check_routes(problem, routes) == []
    assert pool.new == 0
    assert pool.recombine(20.0) is None  # nothing in the pool beats 20


def test_a_route_only_goes_to_a_uav_of_its_class():
    # UAV 0 starts west, 1 and 2 east; a budget of 260 s lets a UAV reach one clump only from the
    # dock at the origin, so the west route must stay with UAV 0.
    problem = clumps(start_xy=[[-100, 0], [100, 0], [100, 0]], budget=260.0)
    inst = ev.make_instance(problem)
    pool = RoutePool(inst)
    pool.add(ev.state_from_routes(inst, [W, [], []]))
    pool.add(ev.state_from_routes(inst, [[], E, N]))
    pool.add(ev.state_from_routes(inst, [[], N, E]))
    routes = ev.routes_of(pool.recombine(0.0))
    assert routes[0] == W and sorted(map(sorted, routes[1:])) == [E, N]
    assert check_routes(problem, routes) == []
