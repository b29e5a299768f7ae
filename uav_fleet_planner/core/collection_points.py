"""Collection points (CPs): where a UAV hovers to read a bunch of nearby sensors at once.

As in the paper, sensors are merged by affinity propagation: the similarity of two sensors
is ``-distance**2``, pairs farther apart than the link (LoS) range are made very dissimilar,
and the preference (a sensor's wish to be its own exemplar) is ``-link_range**2``, so a sensor
joins an exemplar only if that is cheaper than hovering over it alone. A CP hovers over its
exemplar sensor; any member out of link range of it is split off and clustered again, so every
sensor of a CP is readable from the CP's hover position. Dead sensors get no CP.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree
from scipy.spatial.distance import cdist

from .scenario import Scenario, Sensor

#: Most sensors affinity propagation clusters at once; larger components are tiled.
AP_MAX_SENSORS = 400
#: Assumed affinity-propagation seconds per similarity entry before one has been timed.
AP_SECONDS_PER_ENTRY = 3e-6


@dataclass(frozen=True)
class CollectionPoint:
    """A hover position ``(x, y)`` reading ``sensor_ids`` in ``hover_s``; ``priority`` = summed rho."""

    id: int
    x: float
    y: float
    sensor_ids: tuple[int, ...]
    hover_s: float
    priority: float


def collection_points(scenario: Scenario, seed: int = 0, sensors: list[Sensor] | None = None,
                      deadline: float | None = None) -> list[CollectionPoint]:
    """CPs covering every alive sensor of ``scenario`` (or of ``sensors``) exactly once, ids 0..m-1;
    with a ``deadline`` (perf_counter s) tiles that affinity propagation would not finish in time
    are clustered greedily, and once it has passed each remaining sensor is its own CP."""
    alive = [s for s in (scenario.sensors if sensors is None else sensors) if s.alive]
    if not alive:
        return []
    xy = np.array([(s.x, s.y) for s in alive])
    members = _Clusterer(xy, scenario.link_range_m, seed, deadline).run(np.arange(len(xy)))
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


class _Clusterer:
    """(exemplar index, member indices) per CP of the sensors at ``xy``."""

    def __init__(self, xy: np.ndarray, link_range: float, seed: int, deadline: float | None) -> None:
        self.xy, self.link_range, self.seed, self.deadline = xy, link_range, seed, deadline
        self.rate = AP_SECONDS_PER_ENTRY

    def run(self, idx: np.ndarray) -> list[tuple[int, list[int]]]:
        """CPs of the sensors ``idx``: each connected component of the link graph apart, tiled."""
        if len(idx) == 1:
            return self._tile(idx)
        pairs = cKDTree(self.xy[idx]).query_pairs(self.link_range, output_type="ndarray")
        graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(idx), len(idx)))
        _, comp = connected_components(graph, directed=False)
        order = np.argsort(comp, kind="stable")
        cuts = np.flatnonzero(np.diff(comp[order])) + 1
        out: list[tuple[int, list[int]]] = []
        for members in np.split(idx[order], cuts):
            for tile in _tiles(self.xy, members, AP_MAX_SENSORS):
                out.extend(self._tile(tile))
        return out

    def _tile(self, idx: np.ndarray) -> list[tuple[int, list[int]]]:
        if len(idx) <= 2:  # one sensor, or two linked ones (a component): one CP over the first
            return [(int(idx[0]), [int(i) for i in idx])]
        now = time.perf_counter()
        if self.deadline is not None and now >= self.deadline:  # time is up: one CP per sensor
            return [(int(i), [int(i)]) for i in idx]
        sub = cdist(self.xy[idx], self.xy[idx])
        if self.deadline is not None and now + self.rate * len(idx) ** 2 > self.deadline:
            return [(int(idx[e]), [int(idx[i]) for i in m]) for e, m in _leader(sub, self.link_range)]
        started = time.perf_counter()
        labels, centres = _affinity(sub, self.link_range, self.seed)
        self.rate = max(self.rate, (time.perf_counter() - started) / len(idx) ** 2)
        out: list[tuple[int, list[int]]] = []
        for label, centre in enumerate(centres):
            local = np.flatnonzero(labels == label)
            ok = local[sub[centre, local] <= self.link_range]
            out.append((int(idx[centre]), [int(i) for i in idx[ok]]))
            rest = np.setdiff1d(local, ok)
            if len(rest):  # members out of range of the exemplar: cluster them again
                out.extend(self.run(idx[rest]))
        return out


def _affinity(sub: np.ndarray, link_range: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Affinity propagation labels and exemplars (local indices) of the distance matrix ``sub``."""
    from sklearn.cluster import AffinityPropagation  # seconds to import: only where a tile is clustered
    from sklearn.exceptions import ConvergenceWarning

    far = sub > link_range
    similarity = -(sub**2)
    similarity[far] = -(sub[far] ** 2) - 1e3 * link_range**2
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        ap = AffinityPropagation(affinity="precomputed", preference=-(link_range**2), damping=0.7,
                                 max_iter=1000, convergence_iter=30, random_state=seed).fit(similarity)
    if np.any(ap.labels_ < 0) or len(ap.cluster_centers_indices_) == 0:
        return np.arange(len(sub)), np.arange(len(sub))  # no convergence: one CP per sensor
    return ap.labels_, ap.cluster_centers_indices_


def _leader(sub: np.ndarray, link_range: float) -> list[tuple[int, list[int]]]:
    """Greedy cover: the sensor with the most unassigned sensors in range becomes an exemplar."""
    near = sub <= link_range
    free = np.ones(len(sub), dtype=bool)
    out = []
    while free.any():
        e = int(np.argmax(np.where(free, (near & free).sum(axis=1), -1)))
        members = np.flatnonzero(near[e] & free)
        free[members] = False
        out.append((e, [int(i) for i in members]))
    return out


def _tiles(xy: np.ndarray, idx: np.ndarray, most: int) -> list[np.ndarray]:
    """``idx`` cut by median splits along the longer side until no tile has more than ``most``."""
    if len(idx) <= most:
        return [idx]
    pts = xy[idx]
    axis = int(np.argmax(np.ptp(pts, axis=0)))
    order = idx[np.argsort(pts[:, axis], kind="stable")]
    half = len(order) // 2
    return _tiles(xy, order[:half], most) + _tiles(xy, order[half:], most)
