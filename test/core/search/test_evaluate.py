"""The search's instance arrays: the extended distance matrix and the neighbour lists."""

import time

import numpy as np
from scipy.spatial.distance import cdist

from uav_fleet_planner.core.problem import Problem
from uav_fleet_planner.core.search import evaluate as ev


def test_neighbour_lists_are_the_nearest_other_nodes_by_distance_then_index():
    rng = np.random.default_rng(4)
    xy = np.vstack([rng.integers(0, 6, (60, 2)), [[2, 2]] * 5]).astype(float)  # ties and coincident points
    near = ev.nearest(xy, 7)
    d = cdist(xy, xy)
    for i in range(len(xy)):
        others = sorted((d[i, j], j) for j in range(len(xy)) if j != i)
        assert i not in near[i]
        assert [d[i, j] for j in near[i]] == [x for x, _ in others[:7]]  # the 7 nearest distances
        assert list(near[i]) == sorted(near[i], key=lambda j: (d[i, j], j))
    assert ev.nearest(xy[:1], 0).shape == (1, 0)


def test_instance_distances_cover_nodes_starts_and_ends():
    p = Problem(xy=[[3, 4], [6, 8]], prize=[1, 1], service=[0, 0], start_xy=[[0, 0], [6, 0]],
                end_xy=[[0, 8], [6, 8]], speed=1.0, budget=50.0)
    D = ev.make_instance(p)[0]
    n, q = p.n, p.q
    assert D.shape == (n + 2 * q, n + 2 * q) and np.allclose(D, D.T)
    assert np.allclose(D[:n, :n], p.dist)
    assert np.allclose(D[n:n + q, :n], p.dist_start) and np.allclose(D[n + q:, :n], p.dist_end)
    assert np.allclose([D[n + k, n + q + k] for k in range(q)], p.dist_start_end)


def test_now_reads_the_clock_of_perf_counter():
    for _ in range(3):
        before = time.perf_counter()
        t = ev.now()
        assert before <= t <= time.perf_counter()


def tied_problem(seed: int, n: int = 30, q: int = 3) -> Problem:
    """Nodes on a small integer grid (equal insertion costs are common), two UAVs per depot."""
    rng = np.random.default_rng(seed)
    return Problem(xy=rng.integers(0, 5, (n, 2)).astype(float), prize=rng.integers(0, 4, n).astype(float),
                   service=rng.integers(0, 2, n).astype(float), start_xy=np.zeros((q, 2)), end_xy=[4.0, 4.0],
                   speed=rng.uniform(0.5, 2.0, q), budget=rng.uniform(10.0, 30.0, q))


def test_cheapest_insertion_after_an_insertion_equals_a_full_scan():
    for seed in range(20):
        p = tied_problem(seed)
        inst = ev.make_instance(p)
        rng = np.random.default_rng(seed)
        order = rng.permutation(p.n)
        state = ev.state_from_routes(inst, [list(order[k::4]) for k in range(p.q)])  # the 4th quarter abandoned
        free = order[p.q::4]
        for _ in range(10):
            k = int(rng.integers(p.q))
            before = {int(v): ev.best_insertion(inst, state, v, k) for v in free}
            u, free = free[0], free[1:]
            p_at = int(rng.integers(state[1][k] + 1))
            ev.insert_at(inst, state, u, k, p_at)
            for v in free:
                c, at = before[int(v)]
                assert ev.after_insertion(inst, state, v, k, p_at, c, at) == ev.best_insertion(inst, state, v, k)
            if not len(free):
                break


def greedy_reference(inst: tuple, state: tuple, bias: np.ndarray, power: float) -> int:
    """:func:`ev.insert_unvisited` written plainly: every insertion cost recomputed every step."""
    prize, allowed = inst[1], inst[6]
    q, n = allowed.shape
    count = 0
    while True:
        best, choice = -1.0, None
        for v in range(n):
            if state[3][v] >= 0 or prize[v] <= 0:
                continue
            for k in range(q):
                if not allowed[k, v]:
                    continue
                c, at = ev.best_insertion(inst, state, v, k)
                if c < np.inf and ev.fits(inst, state, k, c) and prize[v] * bias[v] / (c + 1e-6) ** power > best:
                    best, choice = prize[v] * bias[v] / (c + 1e-6) ** power, (v, k, at)
        if choice is None:
            return count
        ev.insert_at(inst, state, *choice)
        count += 1


def test_greedy_insertion_equals_recomputing_every_cost():
    for seed in range(20):
        p = tied_problem(seed)
        inst = ev.make_instance(p)
        rng = np.random.default_rng(seed)
        bias, power = 0.5 + rng.random(p.n), float(rng.choice([1.0, rng.random()]))
        a, b = ev.empty_state(p.n, p.q, inst), ev.empty_state(p.n, p.q, inst)
        assert ev.insert_unvisited(inst, a, bias, power, np.inf) == greedy_reference(inst, b, bias, power) > 0
        assert all((x == y).all() for x, y in zip(a, b))
