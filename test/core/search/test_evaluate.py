"""The search's instance arrays: the extended distance matrix and the neighbour lists."""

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
