"""Drop-out detection for the coordinator: which UAVs can no longer fly their routes.

A UAV drops out when its status has been silent for longer than the timeout, when it
reports FAILED or LOST, or when an expected UAV has not reported at all within the start-up
timeout; each drop-out is reported once. A UAV whose statuses all were refused (another UAV's
id on its topic, an unknown state) over that time is dropped with the refusal as its reason. A LANDED UAV is done, not dropped out (and may go
quiet). A UAV whose battery is below what the rest of its route needs is *short*, not
dropped: it still flies and needs a shorter route (reported at every check while it lasts).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Iterable, Sequence

from ..vehicle import VehicleState

#: States in which the rest of the route still has to be flown (the battery check applies).
FLYING_ROUTE = frozenset({VehicleState.TAKING_OFF, VehicleState.EN_ROUTE, VehicleState.COLLECTING})


@dataclass(frozen=True)
class Dropout:
    """A UAV that has dropped out of the mission (or, ``short``, needs a shorter route), and why."""

    uav_id: str
    reason: str
    short: bool = False


@dataclass(frozen=True)
class _Observation:
    state: VehicleState
    battery_s: float
    time: float
    need_s: float | None
    detail: str


class DropoutDetector:
    """Watches each UAV's latest status and reports each drop-out once.

    ``expected`` UAVs that send no status within ``startup_timeout_s`` of ``started`` drop
    out as never reported; ``dropped`` are UAVs already dropped (e.g. before a restart), and
    ``landed`` those already known to have landed (they need not report again).
    """

    def __init__(
        self,
        status_timeout_s: float,
        startup_timeout_s: float = math.inf,
        expected: Iterable[str] = (),
        started: float = 0.0,
        dropped: Iterable[str] = (),
        landed: Iterable[str] = (),
    ) -> None:
        self.status_timeout_s = status_timeout_s
        self.startup_timeout_s = startup_timeout_s
        self.started = started
        self._expected = set(expected) - set(landed)
        self._last: dict[str, _Observation] = {}
        self._dropped: set[str] = set(dropped)
        self._refused: dict[str, tuple[float, str]] = {}  # uav id -> (first, latest why) since its last status


    @property
    def dropped(self) -> frozenset[str]:
        """The UAVs reported as dropped out so far."""
        return frozenset(self._dropped)

    def observe(
        self,
        uav_id: str,
        state: VehicleState | int,
        battery_s: float,
        now: float,
        remaining_route_need_s: float | None,
        detail: str = "",
    ) -> None:
        """Record a status; ``remaining_route_need_s`` None skips the battery check.
        A status older than the latest one seen is ignored."""
        last = self._last.get(uav_id)
        if last is None or now >= last.time:
            self._last[uav_id] = _Observation(VehicleState(state), battery_s, now, remaining_route_need_s, detail)
        self._refused.pop(uav_id, None)

    def refused(self, uav_id: str, why: str, now: float) -> None:
        """A status of ``uav_id`` was refused at ``now``: it is no report, but says why it is silent."""
        first = self._refused.get(uav_id, (now, ""))[0]
        self._refused[uav_id] = (first, why)

    def silent(self) -> list[str]:
        """Expected UAVs not heard from yet, sorted."""
        return sorted(self._expected - set(self._last))

    def check(self, now: float) -> list[Dropout]:
        """The UAVs that dropped out since the last check, sorted by id."""
        found = []
        for uav_id in sorted(self._expected | set(self._last)):
            obs = self._last.get(uav_id)
            if uav_id in self._dropped or (obs is not None and obs.state == VehicleState.LANDED):
                continue
            refused = self._refused.get(uav_id)
            if obs is None:
                waited = now - self.started
                reason = "" if waited <= self.startup_timeout_s else (
                    f"every status refused for {waited:.1f} s: {refused[1]}" if refused
                    else f"never reported in {waited:.1f} s")
            else:
                reason = _reason(obs, now, self.status_timeout_s)
                if reason.startswith("status silent") and refused:
                    reason = f"every status refused for {now - obs.time:.1f} s: {refused[1]}"
            if reason:
                self._dropped.add(uav_id)
                found.append(Dropout(uav_id, reason))
            elif obs is not None and obs.need_s is not None and obs.battery_s < obs.need_s:
                found.append(Dropout(uav_id, f"battery {obs.battery_s:.0f} s below the {obs.need_s:.0f} s the rest "
                                             "of its route needs", short=True))
        return found


class LinkQuality:
    """Each UAV link's status arrivals over the last ``window_s`` wall seconds: their rate and
    the longest gap between them (the silence since the latest one included)."""

    def __init__(self, window_s: float = 10.0) -> None:
        self.window_s = window_s
        self._arrivals: dict[str, deque[float]] = {}

    def heard(self, uav_id: str, now: float) -> None:
        """A status from ``uav_id`` arrived at wall time ``now``."""
        self._arrivals.setdefault(uav_id, deque()).append(now)

    def quality(self, uav_id: str, now: float) -> tuple[float, float]:
        """Statuses per second from ``uav_id`` over the window, and the longest gap in it."""
        arrivals = self._arrivals.get(uav_id, deque())
        while len(arrivals) > 1 and now - arrivals[1] > self.window_s:  # keep the one before the window
            arrivals.popleft()
        walls = [*arrivals, now]
        return len(arrivals) / self.window_s, max((b - a for a, b in zip(walls, walls[1:])), default=0.0)


def _reason(obs: _Observation, now: float, timeout_s: float) -> str:
    """Why a UAV with latest status ``obs`` has dropped out at ``now`` ("" if it has not)."""
    if obs.state in (VehicleState.FAILED, VehicleState.LOST):
        return f"reported {obs.state.name}" + (f": {obs.detail}" if obs.detail else "")
    if now - obs.time > timeout_s:
        return f"status silent for {now - obs.time:.1f} s"
    return ""


def remaining_route_need(
    x: float,
    y: float,
    waypoints_left: Sequence[tuple[float, float, float]],
    dock_xy: tuple[float, float],
    speed: float,
    landing_s: float,
    reserve_s: float,
    hovering: bool = False,
) -> float:
    """Battery (s) a UAV at (x, y) needs to visit ``waypoints_left`` [(x, y, hover_s)], fly
    to the dock, land and keep its reserve. ``hovering``: the UAV is already in the first
    waypoint's hover, of which an unknown part is done, so none of it is counted."""
    total, px, py = 0.0, x, y
    for i, (wx, wy, hover_s) in enumerate(waypoints_left):
        total += math.hypot(wx - px, wy - py) / speed + (0.0 if hovering and i == 0 else hover_s)
        px, py = wx, wy
    return total + math.hypot(dock_xy[0] - px, dock_xy[1] - py) / speed + landing_s + reserve_s
