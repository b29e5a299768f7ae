"""Where the fleet may fly: a geofence (the permitted area) and no-fly zones, and the shortest
paths that keep inside the one and out of the others.

All geometry is in the scenario's local ENU metres. A route keeps ``margin_m`` away from every
zone and from the fence: the zones are inflated by the margin (mitred, so a corner keeps at least
the margin too), the fence shrunk by it, and circles are flown around as the regular polygon
that encloses them (:data:`CIRCLE_SIDES` sides). Travel between two points is the straight line
when it stays in the free area, else the shortest path over the visibility graph of the inflated
polygons' vertices (:meth:`Airspace.detours`): the only places a shortest path turns.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from functools import cache, cached_property
from typing import Sequence

import numpy as np
import shapely
from shapely.geometry import Point, Polygon
from shapely.ops import nearest_points, unary_union
from shapely.validation import explain_validity

#: Sides of the polygon a no-fly circle is flown around as (it encloses the circle).
CIRCLE_SIDES = 16
#: Graph vertices sit this far outside the inflated zones (inside the shrunk fence), so a path
#: that turns at them never touches the area it avoids.
CLEARANCE_M = 0.5
#: Default distance (m) a route keeps from every zone and from the fence.
DEFAULT_MARGIN_M = 5.0
#: Legs tested between two looks at the deadline.
BATCH = 20_000
#: Edges per bounding box in the visibility test.
EDGE_RUN = 8
#: Row blocks of the min-plus products (bounds their temporary arrays).
ROWS = 16
PAIRS = 1024

XY = tuple[float, float]


def _finite_xy(name: str, points: Sequence[Sequence[float]]) -> tuple[XY, ...]:
    out = []
    for i, p in enumerate(points):
        if not isinstance(p, (list, tuple)) or len(p) != 2 or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                                  for v in p):
            raise ValueError(f"{name}[{i}]: expected two finite numbers, got {p!r}"[:120])
        out.append((float(p[0]), float(p[1])))
    return tuple(out)


def _check_ring(vertices: tuple[XY, ...]) -> Polygon:
    """The polygon of ``vertices``; ValueError ("polygon intersects itself") unless it is simple."""
    if len(vertices) and vertices[0] == vertices[-1]:
        vertices = vertices[:-1]
    if len(vertices) < 3:
        raise ValueError(f"polygon needs at least 3 vertices, got {len(vertices)}")
    poly = Polygon(vertices)
    if not poly.exterior.is_simple:
        raise ValueError("polygon intersects itself")
    if poly.area <= 0:
        raise ValueError("polygon has no area")
    if not poly.is_valid:
        raise ValueError(f"invalid polygon ({explain_validity(poly)})")
    return poly


@dataclass(frozen=True)
class NoFlyPolygon:
    """A no-fly zone bounded by ``vertices`` (local m, in order, not closed)."""

    vertices: tuple[XY, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "vertices", _finite_xy("polygon", self.vertices))
        _check_ring(self.vertices)

    @cached_property
    def shape(self) -> Polygon:
        """The zone itself."""
        return Polygon(self.vertices)

    @cached_property
    def flown_around(self) -> Polygon:
        """The polygon routes are planned around (the zone itself)."""
        return self.shape


@dataclass(frozen=True)
class NoFlyCircle:
    """A no-fly disc of ``radius_m`` around ``(x, y)`` (local m)."""

    x: float
    y: float
    radius_m: float

    def __post_init__(self) -> None:
        for key in ("x", "y", "radius_m"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"{key}: expected a finite number, got {v!r}")
        if self.radius_m <= 0:
            raise ValueError(f"radius_m: must be > 0 (got {self.radius_m:g})")

    @cached_property
    def shape(self) -> Polygon:
        """The disc (a fine polygon, for containment tests)."""
        return Point(self.x, self.y).buffer(self.radius_m, quad_segs=32)

    @cached_property
    def flown_around(self) -> Polygon:
        """The regular :data:`CIRCLE_SIDES`-gon that encloses the disc."""
        r = self.radius_m / math.cos(math.pi / CIRCLE_SIDES)
        a = 2 * math.pi * np.arange(CIRCLE_SIDES) / CIRCLE_SIDES
        return Polygon(np.column_stack([self.x + r * np.cos(a), self.y + r * np.sin(a)]))


Zone = NoFlyPolygon | NoFlyCircle


@dataclass(frozen=True)
class Airspace:
    """The permitted area ``geofence`` (None: everywhere), the ``no_fly`` zones and the margin.

    Raises ValueError ("geofence: polygon intersects itself") for a fence that is not a simple
    polygon or a negative margin; zones check themselves."""

    geofence: tuple[XY, ...] | None = None
    no_fly: tuple[Zone, ...] = ()
    margin_m: float = DEFAULT_MARGIN_M

    def __post_init__(self) -> None:
        if self.geofence is not None:
            object.__setattr__(self, "geofence", _finite_xy("geofence", self.geofence))
            try:
                _check_ring(self.geofence)
            except ValueError as exc:
                raise ValueError(f"geofence: {exc}") from None
        object.__setattr__(self, "no_fly", tuple(self.no_fly))
        for i, z in enumerate(self.no_fly):
            if not isinstance(z, (NoFlyPolygon, NoFlyCircle)):
                raise ValueError(f"no_fly[{i}]: expected a polygon or a circle, got {type(z).__name__}")
        m = self.margin_m
        if isinstance(m, bool) or not isinstance(m, (int, float)) or not math.isfinite(m) or m < 0:
            raise ValueError(f"margin_m: must be a finite number >= 0 (got {m!r})")
        if self.fence is not None and self._fence_inner.is_empty:
            raise ValueError(f"geofence: no room inside it once the margin ({m:g} m) is kept from its edge")

    @property
    def empty(self) -> bool:
        """No fence and no zone: every straight line is allowed."""
        return self.geofence is None and not self.no_fly

    @cached_property
    def fence(self) -> Polygon | None:
        """The permitted area as a polygon (None: no fence)."""
        return None if self.geofence is None else Polygon(self.geofence)

    def outlines(self, circle_sides: int = 32) -> list[tuple[str, list[XY]]]:
        """What to draw: ``("geofence", ring)`` and ``("no_fly", ring)`` per zone (a circle as a
        ``circle_sides``-gon), each ring its vertices in order, not closed."""
        out: list[tuple[str, list[XY]]] = [] if self.geofence is None else [("geofence", list(self.geofence))]
        for z in self.no_fly:
            if isinstance(z, NoFlyCircle):
                a = 2 * math.pi * np.arange(circle_sides) / circle_sides
                ring = list(zip((z.x + z.radius_m * np.cos(a)).tolist(), (z.y + z.radius_m * np.sin(a)).tolist()))
            else:
                ring = list(z.vertices)
            out.append(("no_fly", ring))
        return out

    def reasons(self, xy: np.ndarray) -> list[str | None]:
        """Why each point of ``xy`` may not be flown to (``"inside no_fly[2]"``, ``"outside the
        geofence"``; margins aside), or None where it may."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        out: list[str | None] = [None] * len(xy)
        pts = shapely.points(xy)
        bad = np.zeros(len(xy), dtype=bool)
        for i, z in enumerate(self.no_fly):
            hit = shapely.covers(z.shape, pts) & ~bad
            for k in np.flatnonzero(hit):
                out[k] = f"inside no_fly[{i}]"
            bad |= hit
        if self.fence is not None:
            for k in np.flatnonzero(~shapely.covers(self.fence, pts) & ~bad):
                out[k] = "outside the geofence"
        return out

    # ------------------------------------------------------------------ the free area

    @cached_property
    def _inflated(self) -> list[Polygon]:
        return [z.flown_around.buffer(self.margin_m, join_style="mitre") if self.margin_m else z.flown_around
                for z in self.no_fly]

    @cached_property
    def _fence_inner(self) -> Polygon | None:
        if self.fence is None:
            return None
        return self.fence.buffer(-self.margin_m, join_style="mitre") if self.margin_m else self.fence

    @cached_property
    def _barriers(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """What a straight leg may not cross: the edges of the inflated zones and of the shrunk
        fence ((E, 2, 2)), in runs of :data:`EDGE_RUN` with a circle around each (centres (R, 2),
        radii (R,)) and each run's first and last + 1 edge ((R, 2))."""
        rings = [r for z in self._inflated for r in _rings(z)]
        if self._fence_inner is not None:
            rings += _rings(self._fence_inner)
        edges, centres, radii, bounds = [], [], [], []
        for ring in rings:
            c = np.asarray(ring.coords, dtype=float)
            ring_edges = np.stack([c[:-1], c[1:]], axis=1)
            for lo in range(0, len(ring_edges), EDGE_RUN):
                run = ring_edges[lo:lo + EDGE_RUN]
                low, high = run.reshape(-1, 2).min(axis=0), run.reshape(-1, 2).max(axis=0)
                centres.append((low + high) / 2)
                radii.append(float(np.hypot(*(high - low)) / 2) * (1 + 1e-9) + 1e-9)
                first = sum(len(e) for e in edges)
                bounds.append((first, first + len(run)))
                edges.append(run)
        return (np.ascontiguousarray(np.concatenate(edges) if edges else np.zeros((0, 2, 2))),
                np.array(centres, dtype=float).reshape(-1, 2), np.array(radii, dtype=float),
                np.array(bounds, dtype=np.int64).reshape(-1, 2))

    @cached_property
    def _free(self) -> tuple[Polygon | None, Polygon]:
        """The area a route may be in (None: all but the zones) and the inflated zones' union."""
        zones = unary_union(self._inflated) if self._inflated else Polygon()
        return (None if self._fence_inner is None else self._fence_inner.difference(zones)), zones

    def is_free(self, x: float, y: float) -> bool:
        """``(x, y)`` is inside the shrunk fence and outside every inflated zone."""
        return bool(self.free_mask(np.array([[x, y]]))[0])

    def free_mask(self, xy: np.ndarray) -> np.ndarray:
        """(k,) bool: :meth:`is_free` of each point of ``xy``."""
        free, zones = self._free
        pts = shapely.points(np.asarray(xy, dtype=float).reshape(-1, 2))
        return shapely.contains(free, pts) if free is not None else ~shapely.covers(zones, pts)

    @cached_property
    def turn_points(self) -> np.ndarray:
        """(V, 2) vertices a shortest path may turn at: the zones' and the fence's corners,
        :data:`CLEARANCE_M` beyond the margin, that lie in the free area."""
        pts = []
        for z in self.no_fly:
            grown = z.flown_around.buffer(self.margin_m + CLEARANCE_M, join_style="mitre")
            pts += list(np.asarray(grown.exterior.coords)[:-1])
        if self.fence is not None:
            shrunk = self.fence.buffer(-(self.margin_m + CLEARANCE_M), join_style="mitre")
            for ring in _rings(shrunk):
                pts += list(np.asarray(ring.coords)[:-1])
        xy = np.array(pts, dtype=float).reshape(-1, 2)
        return xy[self.free_mask(xy)]

    def visible(self, a: np.ndarray, b: np.ndarray, deadline: float | None = None) -> np.ndarray:
        """(k,) bool: the straight leg ``a[i] -> b[i]`` keeps in the free area.

        Both ends are free points, so a leg leaves the free area exactly when it meets an edge of
        an inflated zone or of the shrunk fence (a leg along an edge's line counts as meeting it).
        Raises TimeoutError once ``deadline`` (perf_counter) has passed."""
        a = np.ascontiguousarray(np.asarray(a, dtype=float).reshape(-1, 2))
        b = np.ascontiguousarray(np.asarray(b, dtype=float).reshape(-1, 2))
        ok = np.ones(len(a), dtype=np.bool_)
        edges, centres, radii, bounds = self._barriers
        for lo in range(0, len(a), BATCH):
            if deadline is not None and time.perf_counter() > deadline:
                raise TimeoutError("the shortest paths around the no-fly zones were not done in time")
            ok[lo:lo + BATCH] = _compiled()(a[lo:lo + BATCH], b[lo:lo + BATCH], edges, centres, radii, bounds)
        return ok

    def exit_point(self, x: float, y: float) -> XY:
        """The nearest point of the free area (:data:`CLEARANCE_M` inside it) to ``(x, y)``."""
        free, zones = self._free
        region = free if free is not None else shapely.box(*zones.buffer(10 * CLEARANCE_M + 1).bounds).difference(zones)
        inner = region.buffer(-CLEARANCE_M, join_style="mitre")
        if inner.is_empty:
            inner = region
        q = nearest_points(inner, Point(x, y))[0]
        return float(q.x), float(q.y)

    def permitted_point(self, x: float, y: float, within: Sequence[XY], range_m: float) -> XY | None:
        """``(x, y)`` if free, else the nearest free point that is within ``range_m`` of every
        point of ``within`` (a collection point's sensors), or None when there is none."""
        if self.is_free(x, y):
            return x, y
        q = self.exit_point(x, y)
        if self.is_free(*q) and all(math.dist(q, s) <= range_m for s in within):
            return q
        return None

    def detours(self, points: np.ndarray, deadline: float | None = None) -> "Detours":
        """The shortest allowed paths between every pair of ``points`` ((N, 2) local m); raises
        TimeoutError when they are not done by ``deadline`` (perf_counter)."""
        return Detours(self, np.asarray(points, dtype=float).reshape(-1, 2), deadline)


@cache
def _compiled():
    """:func:`_visible` compiled (numba is imported on the first use, not with the scenario)."""
    from numba import njit

    return njit(cache=True)(_visible)


def _visible(a, b, edges, centres, radii, bounds):
    """(k,) bool: leg ``a[i] -> b[i]`` meets none of ``edges`` (only the runs whose circle it
    passes are tested; touching or running along an edge counts as meeting it)."""
    ok = np.ones(a.shape[0], dtype=np.bool_)
    for i in range(a.shape[0]):
        ax, ay = a[i, 0], a[i, 1]
        dx, dy = b[i, 0] - ax, b[i, 1] - ay
        length2 = max(dx * dx + dy * dy, 1e-300)
        for r in range(radii.shape[0]):
            cx, cy = centres[r, 0], centres[r, 1]
            t = min(1.0, max(0.0, ((cx - ax) * dx + (cy - ay) * dy) / length2))
            gx, gy = ax + t * dx - cx, ay + t * dy - cy
            if gx * gx + gy * gy > radii[r] * radii[r]:
                continue
            for e in range(bounds[r, 0], bounds[r, 1]):
                ex, ey = edges[e, 0, 0], edges[e, 0, 1]
                fx, fy = edges[e, 1, 0] - ex, edges[e, 1, 1] - ey
                o1 = dx * (ey - ay) - dy * (ex - ax)
                o2 = dx * (ey + fy - ay) - dy * (ex + fx - ax)
                o3 = fx * (ay - ey) - fy * (ax - ex)
                o4 = fx * (ay + dy - ey) - fy * (ax + dx - ex)
                if o1 * o2 <= 0.0 and o3 * o4 <= 0.0:
                    ok[i] = False
                    break
            if not ok[i]:
                break
    return ok


def warm_up() -> None:
    """Load the compiled visibility test (from numba's cache, or compile it)."""
    Airspace(None, (NoFlyCircle(0.5, 0.5, 0.1),)).visible(np.zeros((1, 2)), np.ones((1, 2)))


def _rings(poly) -> list:
    geoms = getattr(poly, "geoms", [poly])
    return [r for g in geoms if not g.is_empty for r in (g.exterior, *g.interiors)]


class Detours:
    """Shortest allowed path lengths between ``points`` (:attr:`matrix`, (N, N), inf when no
    path exists) and their turn points (:meth:`via`).

    A point in a margin (a UAV that drifted close to a zone, a dock by the fence) first flies
    straight to the nearest free point and plans on from there."""

    def __init__(self, airspace: Airspace, points: np.ndarray, deadline: float | None = None):
        # scipy on first use: the nodes that only read a scenario (uav_proxy, sim_clock, recorder,
        # web_view) do not load it
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import shortest_path
        from scipy.spatial.distance import cdist

        self.points = points
        n = len(points)
        exits = [None if ok else airspace.exit_point(*p) for p, ok in zip(points, airspace.free_mask(points))]
        self.exits = exits
        base = np.array([p if e is None else e for p, e in zip(points, exits)], dtype=float).reshape(-1, 2)
        lead = np.array([0.0 if e is None else math.dist(p, e) for p, e in zip(points, exits)])
        V = airspace.turn_points
        self.vertices = V
        m = len(V)
        # vertex graph: all-pairs shortest paths between turn points
        vi, vj = np.triu_indices(m, 1)
        vis = airspace.visible(V[vi], V[vj], deadline) if m else np.zeros(0, bool)
        w = np.hypot(*(V[vi[vis]] - V[vj[vis]]).T)
        graph = coo_matrix((w, (vi[vis], vj[vis])), shape=(m, m)).tocsr()
        G, self._pred = shortest_path(graph, method="D", directed=False, return_predecessors=True) if m else (
            np.zeros((0, 0)), np.zeros((0, 0), dtype=np.int32))
        # point -> vertex legs
        pi, pv = np.repeat(np.arange(n), m), np.tile(np.arange(m), n)
        A = np.full((n, m), np.inf)
        if n and m:
            ok = airspace.visible(base[pi], V[pv], deadline)
            A[pi[ok], pv[ok]] = np.hypot(*(base[pi[ok]] - V[pv[ok]]).T)
        # point -> (any vertex path) -> vertex b: H[i, b] = min_a A[i, a] + G[a, b]
        H = np.full((n, m), np.inf)
        self._H_arg = np.zeros((n, m), dtype=np.int32)
        for lo in range(0, n, ROWS):
            s = A[lo:lo + ROWS, :, None] + G[None, :, :]
            self._H_arg[lo:lo + ROWS] = s.argmin(axis=1)
            H[lo:lo + ROWS] = s.min(axis=1)
        # point -> point: straight when visible, else through the vertex graph
        D = cdist(base, base) if n else np.zeros((0, 0))
        self._last = np.full((n, n), -1, dtype=np.int32)  # the last vertex before j (-1: straight)
        ii, jj = np.triu_indices(n, 1)
        if len(ii):
            same = np.all(base[ii] == base[jj], axis=1)
            blocked = ~same
            blocked[blocked] = ~airspace.visible(base[ii[blocked]], base[jj[blocked]], deadline)
            bi, bj = ii[blocked], jj[blocked]
            best = np.full(len(bi), np.inf)
            arg = np.zeros(len(bi), dtype=np.int32)
            for lo in range(0, len(bi) if m else 0, PAIRS):
                s = H[bi[lo:lo + PAIRS]] + A[bj[lo:lo + PAIRS]]
                arg[lo:lo + PAIRS] = s.argmin(axis=1)
                best[lo:lo + PAIRS] = s.min(axis=1)
            D[bi, bj] = best
            D[bj, bi] = best
            self._last[bi, bj] = np.where(np.isfinite(best), arg, -1)
        self.matrix = D + lead[:, None] + lead[None, :]
        self.matrix[cdist(points, points) == 0] = 0.0  # a point and its copies (the dock's)

    def via(self, i: int, j: int) -> list[XY]:
        """The turn points (local m) of the path from ``points[i]`` to ``points[j]``, in order."""
        if i == j or np.array_equal(self.points[i], self.points[j]):
            return []
        lo, hi = (i, j) if i < j else (j, i)
        inner: list[XY] = []
        if self._last[lo, hi] >= 0:
            b = int(self._last[lo, hi])
            a = int(self._H_arg[lo, b])
            chain = [b]
            while chain[-1] != a:
                chain.append(int(self._pred[a, chain[-1]]))
            inner = [tuple(map(float, self.vertices[v])) for v in reversed(chain)]
        if i > j:
            inner.reverse()
        head = [self.exits[i]] if self.exits[i] is not None else []
        tail = [self.exits[j]] if self.exits[j] is not None else []
        return head + inner + tail
