"""Precedence-based k-means (eq. 5) splits the collection points into one SN-group per UAV.

Eq. 5 minimises, over groups ``g_i``, ``sum_i 1/(2|g_i|) sum_{j,l in g_i} ||D_jl (rho_j, rho_l)||^2``.
We weigh each pair by ``w_j w_l`` with ``w_j = 1 + strength * (rho_j - 1) / 99``; the pairwise sum
then equals ``sum_i mean_w(g_i) * sum_{j in g_i} w_j ||x_j - mu_i||^2`` (``mu_i`` the weighted
centroid), so a group's spread costs in proportion to its mean priority, and the groups holding
the highest-priority sensors come out smaller, leaving their UAV time to serve them all.
The objective is minimised Lloyd-style (assign each point to the group of least
``mean_w * ||x - mu||^2``, then move the centroids) from several k-means++ starts.
"""

from __future__ import annotations

import time
from typing import Sequence

import numpy as np
from scipy.optimize import linear_sum_assignment


def priority_kmeans(points_xy: np.ndarray, priority: np.ndarray, k: int, seed: int = 0,
                    strength: float = 1.0, n_init: int = 10, max_iter: int = 100,
                    deadline: float | None = None) -> np.ndarray:
    """Group labels ``0..k-1`` (one per point) minimising eq. 5; ``k`` is capped at the point count.
    With a ``deadline`` (perf_counter s) no k-means++ start begins after it, and the first stops
    its Lloyd iterations there (after at least one assignment)."""
    x = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    rho = np.asarray(priority, dtype=float).reshape(-1)
    if len(x) != len(rho):
        raise ValueError(f"priority_kmeans: {len(x)} points but {len(rho)} priorities")
    if k < 1:
        raise ValueError(f"priority_kmeans: k must be >= 1 (got {k})")
    k = min(k, len(x))
    if k == 0:
        return np.zeros(0, dtype=int)
    w = 1.0 + strength * (np.clip(rho, 1.0, 100.0) - 1.0) / 99.0
    rng = np.random.default_rng(seed)
    best, best_cost = None, np.inf
    for start in range(n_init):
        if start and deadline is not None and time.perf_counter() >= deadline:
            break
        labels = _lloyd(x, w, _kmeanspp(x, k, rng), max_iter, deadline)
        cost = eq5_cost(x, w, labels, k)
        if cost < best_cost - 1e-9:
            best, best_cost = labels, cost
    return _relabel(best, k)


def eq5_cost(x: np.ndarray, w: np.ndarray, labels: np.ndarray, k: int) -> float:
    """Value of eq. 5 for ``labels`` with point weights ``w``."""
    total = 0.0
    for i in range(k):
        m = labels == i
        if m.any():
            mu = np.average(x[m], axis=0, weights=w[m])
            total += w[m].mean() * float((w[m] * ((x[m] - mu) ** 2).sum(axis=1)).sum())
    return total


def _kmeanspp(x: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    centres = [x[rng.integers(len(x))]]
    d2 = ((x - centres[0]) ** 2).sum(-1)
    for _ in range(1, k):
        total = d2.sum()
        p = d2 / total if total > 0 else np.full(len(x), 1.0 / len(x))
        centres.append(x[rng.choice(len(x), p=p)])
        d2 = np.minimum(d2, ((x - centres[-1]) ** 2).sum(-1))
    return np.array(centres)


def _lloyd(x: np.ndarray, w: np.ndarray, centres: np.ndarray, max_iter: int,
           deadline: float | None = None) -> np.ndarray:
    k = len(centres)
    scale = np.ones(k)
    labels = np.full(len(x), -1)
    for it in range(max_iter):
        if it and deadline is not None and time.perf_counter() >= deadline:
            break
        d2 = ((x[:, None, :] - centres[None]) ** 2).sum(-1) * scale[None]
        new = d2.argmin(axis=1)
        for i in np.flatnonzero(np.bincount(new, minlength=k) == 0):
            # keep every group non-empty: take the point that fits its group worst
            fit = d2[np.arange(len(x)), new]
            fit[np.bincount(new, minlength=k)[new] < 2] = -1.0
            new[int(np.argmax(fit))] = i
        if np.array_equal(new, labels):
            break
        labels = new
        count = np.bincount(labels, minlength=k)
        weight = np.bincount(labels, weights=w, minlength=k)
        centres = np.stack([np.bincount(labels, weights=w * x[:, j], minlength=k) for j in (0, 1)], axis=1)
        centres /= weight[:, None]
        scale = weight / count
    return labels


def _relabel(labels: np.ndarray, k: int) -> np.ndarray:
    """Number the groups by first appearance, so equal partitions give equal labels."""
    order = {}
    for lab in labels:
        order.setdefault(int(lab), len(order))
    return np.array([order[int(lab)] for lab in labels], dtype=int)


def assign_groups(groups: Sequence[np.ndarray], starts: np.ndarray) -> list[int]:
    """Group index per UAV (``-1`` for a UAV left without one) minimising the summed distance
    from each UAV's start to its group's centroid (``groups[i]`` = member positions, (m, 2)).
    """
    starts = np.asarray(starts, dtype=float).reshape(-1, 2)
    centroids = np.array([np.asarray(g, dtype=float).reshape(-1, 2).mean(axis=0) for g in groups]).reshape(-1, 2)
    cost = np.hypot(*(starts[:, None, :] - centroids[None]).transpose(2, 0, 1))
    rows, cols = linear_sum_assignment(cost)
    out = [-1] * len(starts)
    for r, c in zip(rows, cols):
        out[int(r)] = int(c)
    return out
