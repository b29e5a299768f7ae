"""A campaign flown by a real fleet: the network between sorties, kept from what the fleet read.

The planner node holds one :class:`LiveCampaign`. At a launch it plans the sortie with the
look-ahead (:meth:`LiveCampaign.plan_sortie`); while the sortie flies it notes each plan's read
times (:meth:`LiveCampaign.note_plan`); when every UAV has landed it applies what the
coordinator's ledger says was collected, at the planned times, to the sensor model
(:meth:`LiveCampaign.sortie_done`), which gives the next launch: the landing plus
``recharge_s``. The whole state is JSON (:meth:`to_json`, :meth:`from_json`) so that it
survives a restart through the planner's mission store.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, fields, replace
from typing import Iterable

import numpy as np

from ..plan import Plan
from ..scenario import Scenario
from .network import NetworkState, SensorModel, grow, read
from .settings import CampaignSettings, Method
from .sortie import CollectionPointCache, method_prizes, plan_sortie, sortie_scenario


@dataclass(frozen=True)
class CampaignReport:
    """What ``fleet/campaign`` says: the sortie under way (or the next), its launch, losses so far."""

    sortie: int
    flying: bool
    launch_s: float  # of the sortie under way, else the next launch (inf once past the horizon)
    bytes_collected: float
    bytes_lost: float
    overflow_events: int
    sensors_dead: int
    finished: bool


@dataclass
class LiveCampaign:
    """The state of a campaign between and during sorties."""

    scenario: Scenario
    settings: CampaignSettings
    state: NetworkState  # at the launch of the current sortie, or at the last landing
    sortie: int = 0  # the sortie under way, or the next one
    flying: bool = False
    next_launch_s: float = 0.0
    read_times: dict[int, float] = field(default_factory=dict)  # sensor -> planned read time, this sortie

    @classmethod
    def start(cls, scenario: Scenario, settings: CampaignSettings) -> LiveCampaign:
        """A campaign whose first sortie launches at time 0."""
        return cls(scenario, settings, NetworkState.initial(scenario))

    @property
    def model(self) -> SensorModel:
        """The sensors' rates and drains."""
        return SensorModel.from_scenario(self.scenario, self.settings)

    @property
    def current(self) -> Scenario:
        """The network as it stood at the latest launch (or landing), UAVs on the dock after sortie 0."""
        return sortie_scenario(self.scenario, self.state, from_dock=self.sortie > 0)

    @property
    def finished(self) -> bool:
        """No sortie under way and the next launch would be past the horizon."""
        return not self.flying and self.next_launch_s >= self.settings.horizon_s

    def plan_sortie(self, now_s: float, plan_id: int, uav_ids: Iterable[str]) -> Plan:
        """Advance the network to ``now_s`` and plan the sortie with the UAVs ``uav_ids``."""
        model = self.model
        self.state = grow(model, self.state, max(now_s, self.state.time_s))
        keep = set(uav_ids)
        sortie = replace(self.current, uavs=tuple(u for u in self.current.uavs if u.id in keep))
        prizes = method_prizes(Method.LOOKAHEAD, sortie, sortie, model, self.state, self.settings)
        cps = CollectionPointCache(self.settings.seed).points(sortie, prizes)
        plan = plan_sortie(Method.LOOKAHEAD, sortie, cps, self.settings, self.sortie, self.state.time_s, model.rate,
                           plan_id=plan_id)
        self.flying, self.read_times = True, {}
        return plan

    def note_plan(self, plan: Plan, shift_s: float = 0.0) -> None:
        """Remember when ``plan`` (the sortie's first plan or a re-plan) reads each of its sensors;
        ``shift_s`` turns the plan's times into campaign time."""
        current = self.current
        for u in plan.uavs:
            for stop in u.stops:
                t = stop.arrival_s + shift_s
                for sid in stop.sensor_ids:
                    t += current.hover.hello_s + current.sensor(sid).data_bytes / current.hover.link_rate_Bps
                    self.read_times[sid] = t

    def sortie_done(self, collected: Iterable[int], landing_s: float) -> float:
        """Apply the reads of ``collected`` sensors and land at ``landing_s``; returns the next launch."""
        model, launch = self.model, self.state.time_s
        snapshot = {s.id: s.data_bytes for s in self.current.sensors}
        index = {s.id: i for i, s in enumerate(self.scenario.sensors)}
        state = self.state
        for t, sid in sorted((min(self.read_times.get(s, landing_s), landing_s), s) for s in collected):
            state, _ = read(grow(model, state, max(t, state.time_s)), index[sid], snapshot[sid], launch)
        self.state = grow(model, state, max(landing_s, state.time_s))
        self.sortie += 1
        self.flying, self.read_times = False, {}
        self.next_launch_s = landing_s + self.settings.recharge_s
        return self.next_launch_s

    def report(self) -> CampaignReport:
        """The figures ``/fleet/campaign`` publishes."""
        s = self.state
        return CampaignReport(self.sortie, self.flying, float("inf") if self.finished else self.next_launch_s,
                              float(s.collected.sum()), float(s.overflow.sum()), int(s.overflow_events.sum()),
                              int((~s.alive).sum()), self.finished)

    def to_json(self) -> str:
        """The campaign's state (not the scenario nor the settings) as JSON."""
        state = {f.name: (getattr(self.state, f.name).tolist() if f.name != "time_s" else self.state.time_s)
                 for f in fields(NetworkState)}
        return json.dumps({"state": state, "sortie": self.sortie, "flying": self.flying,
                           "next_launch_s": self.next_launch_s,
                           "read_times": {str(k): v for k, v in self.read_times.items()}})

    @classmethod
    def from_json(cls, scenario: Scenario, settings: CampaignSettings, text: str) -> LiveCampaign:
        """The campaign saved by :meth:`to_json`, on the same scenario and settings."""
        d, like = json.loads(text), NetworkState.initial(scenario)
        state = NetworkState(**{k: (float(v) if k == "time_s" else np.asarray(v, dtype=getattr(like, k).dtype))
                                for k, v in d["state"].items()})
        return cls(scenario, settings, state, int(d["sortie"]), bool(d["flying"]), float(d["next_launch_s"]),
                   {int(k): float(v) for k, v in d["read_times"].items()})
