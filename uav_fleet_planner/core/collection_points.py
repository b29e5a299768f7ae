"""Collection points (CPs): where a UAV hovers to read a bunch of nearby sensors at once.

As in the paper, sensors are merged by affinity propagation: the similarity of two sensors
is ``-distance**2``, pairs farther apart than the link (LoS) range are made very dissimilar,
and the preference (a sensor's wish to be its own exemplar) is ``-link_range**2``, so a sensor
joins an exemplar only if that is cheaper than hovering over it alone. A CP hovers over its
exemplar sensor; any member out of link range of it is split off and clustered again, so every
sensor of a CP is readable from the CP's hover position. Dead sensors get no CP.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy.sparse.csgraph import connected_components
from scipy.spatial.distance import cdist
from sklearn.cluster import AffinityPropagation
from sklearn.exceptions import ConvergenceWarning

from .scenario import Scenario, Sensor


@dataclass(frozen=True)
class CollectionPoint:
    """A hover position ``(x, y)`` reading ``sensor_ids`` in ``hover_s``; ``priority`` = summed rho."""

    id: int
    x: float
    y: float
    sensor_ids: tuple[int, ...]
    hover_s: float
    priority: float


def collection_points(scenario: Scenario, seed: int = 0, sensors: list[Sensor] | None = None) -> list[CollectionPoint]:
    """CPs covering every alive sensor of ``scenario`` (or of ``sensors``) exactly once, ids 0..m-1."""
    alive = [s for s in (scenario.sensors if sensors is None else sensors) if s.alive]
    if not alive:
        return []
    xy = np.array([(s.x, s.y) for s in alive])
    members = _cluster(xy, scenario.link_range_m, seed)
    members.sort(key=lambda m: min(alive[i].id for i in m[1]))
    cps = []
    for cp_id, (exemplar, idx) in enumerate(members):
        group = sorted((alive[i] for i in idx), key=lambda s: s.id)
        cps.append(CollectionPoint(
            id=cp_id, x=float(xy[exemplar, 0]), y=float(xy[exemplar, 1]),
            sensor_ids=tuple(s.id for s in group), hover_s=scenario.hover.hover_time(group),
            priority=float(sum(s.rho for s in group)),
        ))
    return cps


def _cluster(xy: np.ndarray, link_range: float, seed: int) -> list[tuple[int, list[int]]]:
    """(exemplar index, member indices) per CP; each connected component of the link graph apart."""
    d = cdist(xy, xy)
    n_comp, comp = connected_components(d <= link_range, directed=False)
    out: list[tuple[int, list[int]]] = []
    for c in range(n_comp):
        out.extend(_affinity(xy, d, np.flatnonzero(comp == c), link_range, seed))
    return out


def _affinity(xy: np.ndarray, d: np.ndarray, idx: np.ndarray, link_range: float,
              seed: int) -> list[tuple[int, list[int]]]:
    if len(idx) <= 2:  # one sensor, or two within range of each other: one CP over the first
        return [(int(idx[0]), [int(i) for i in idx])]
    sub = d[np.ix_(idx, idx)]
    far = sub > link_range
    similarity = -(sub**2)
    similarity[far] = -(sub[far] ** 2) - 1e3 * link_range**2
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        ap = AffinityPropagation(affinity="precomputed", preference=-(link_range**2), damping=0.7,
                                 max_iter=1000, convergence_iter=30, random_state=seed).fit(similarity)
    labels = ap.labels_
    if np.any(labels < 0) or len(ap.cluster_centers_indices_) == 0:
        labels, centres = np.arange(len(idx)), np.arange(len(idx))  # no convergence: one CP per sensor
    else:
        centres = ap.cluster_centers_indices_
    out: list[tuple[int, list[int]]] = []
    for label, centre in enumerate(centres):
        local = np.flatnonzero(labels == label)
        ok = local[sub[centre, local] <= link_range]
        out.append((int(idx[centre]), [int(i) for i in idx[ok]]))
        rest = np.setdiff1d(local, ok)
        if len(rest):
            out.extend(_cluster_subset(xy, idx[rest], link_range, seed))
    return out


def _cluster_subset(xy: np.ndarray, idx: np.ndarray, link_range: float, seed: int) -> list[tuple[int, list[int]]]:
    """Cluster the sensors ``idx`` again on their own (splitting a CP that broke the link range)."""
    return [(int(idx[e]), [int(idx[i]) for i in m]) for e, m in _cluster(xy[idx], link_range, seed)]
