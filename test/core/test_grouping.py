"""Precedence-based k-means (eq. 5) and the optimal group-to-UAV assignment."""

from itertools import permutations

import numpy as np
import pytest

from uav_fleet_planner.core.grouping import assign_groups, eq5_cost, priority_kmeans


def _grid(n=16):
    g = np.linspace(0.0, 1000.0, n)
    return np.array([(x, y) for x in g for y in g])


def test_top_priority_sensors_end_in_the_smallest_group():
    xy = _grid()
    rho = np.where((xy[:, 0] < 300) & (xy[:, 1] < 300), 100.0, 1.0)  # a high-priority corner
    labels = priority_kmeans(xy, rho, k=4, seed=0)
    sizes = np.bincount(labels, minlength=4)
    top = np.bincount(labels[rho == 100.0], minlength=4).argmax()
    assert sizes[top] == sizes.min()
    assert sizes[top] < 0.75 * len(xy) / 4  # clearly smaller than an even share
    plain = np.bincount(priority_kmeans(xy, rho, k=4, seed=0, strength=0.0), minlength=4)
    assert plain.min() > sizes[top]  # without priority weights the groups are even


def test_same_seed_same_labels_and_k_capped():
    rng = np.random.default_rng(1)
    xy, rho = rng.uniform(0, 1000, (60, 2)), rng.uniform(1, 100, 60)
    a, b = priority_kmeans(xy, rho, 4, seed=7), priority_kmeans(xy, rho, 4, seed=7)
    assert np.array_equal(a, b) and set(a.tolist()) == {0, 1, 2, 3}
    assert priority_kmeans(xy[:3], rho[:3], 5, seed=0).tolist() == [0, 1, 2]
    with pytest.raises(ValueError):
        priority_kmeans(xy, rho[:5], 4)


def test_eq5_cost_equals_the_pairwise_form():
    rng = np.random.default_rng(2)
    xy, w = rng.uniform(0, 10, (9, 2)), rng.uniform(1, 2, 9)
    labels = np.array([0, 0, 0, 1, 1, 1, 1, 2, 2])
    pairwise = 0.0
    for g in range(3):
        m = np.flatnonzero(labels == g)
        pairwise += sum(w[j] * w[l] * np.sum((xy[j] - xy[l]) ** 2) for j in m for l in m) / (2 * len(m))
    assert eq5_cost(xy, w, labels, 3) == pytest.approx(pairwise)


def test_assignment_is_optimal_by_enumeration():
    rng = np.random.default_rng(3)
    groups = [rng.uniform(0, 100, (5, 2)) + off for off in ((0, 0), (500, 0), (0, 500), (500, 500))]
    starts = rng.uniform(0, 600, (4, 2))
    centroids = [g.mean(axis=0) for g in groups]

    def cost(assign):
        return sum(np.hypot(*(starts[k] - centroids[g])) for k, g in enumerate(assign))

    best = min(permutations(range(4)), key=cost)
    got = assign_groups(groups, starts)
    assert cost(got) == pytest.approx(cost(best))
    assert sorted(got) == [0, 1, 2, 3]


def test_more_uavs_than_groups():
    groups = [np.array([[0.0, 0.0]]), np.array([[100.0, 0.0]])]
    starts = np.array([[90.0, 0.0], [5000.0, 5000.0], [1.0, 0.0]])
    assert assign_groups(groups, starts) == [1, -1, 0]
