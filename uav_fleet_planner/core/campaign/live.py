"""A campaign flown by a real fleet: the network between sorties, kept from what the fleet read.

The planner node holds one :class:`LiveCampaign`. At a launch it plans the sortie with the
look-ahead (:meth:`LiveCampaign.plan_sortie`); when every UAV has landed it applies the reads
the coordinator's ledger recorded — each at its actual time, with the bytes the UAV reported —
to the sensor model (:meth:`LiveCampaign.sortie_done`), which gives the next launch: the
landing plus ``recharge_s``. The whole state is JSON (:meth:`to_json`, :meth:`from_json`) so that it
survives a restart through the planner's mission store.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, fields, replace
from typing import Iterable

import numpy as np

from ..pipeline import build_problem
from ..plan import Plan
from ..scenario import Scenario
from .network import NetworkState, SensorModel, grow, read
from .run import stale_reasons
from .settings import CampaignSettings, Method
from .sortie import CollectionPointCache, SortieInputs, expected_bytes, method_prizes, plan_sortie, sortie_scenario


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
    age_violations: int
    sensors_stale: int  # data older than max_age now
    finished: bool


@dataclass(frozen=True)
class LedgerRead:
    """A read as the coordinator's ledger recorded it: sensor, campaign time, bytes uploaded
    (None: not reported; the read then takes the whole buffer)."""

    sensor_id: int
    time_s: float
    data_bytes: float | None


@dataclass
class LiveCampaign:
    """The state of a campaign between and during sorties."""

    scenario: Scenario
    settings: CampaignSettings
    state: NetworkState  # at the launch of the current sortie, or at the last landing
    sortie: int = 0  # the sortie under way, or the next one
    flying: bool = False
    next_launch_s: float = 0.0

    @classmethod
    def start(cls, scenario: Scenario, settings: CampaignSettings) -> LiveCampaign:
        """A campaign whose first sortie launches at time 0."""
        return cls(scenario, settings, NetworkState.initial(scenario, max_age=SensorModel.from_scenario(
            scenario, settings).max_age))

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
        model, settings = self.model, self.settings
        self.state = grow(model, self.state, max(now_s, self.state.time_s))
        keep = set(uav_ids)
        sortie = replace(self.current, uavs=tuple(u for u in self.current.uavs if u.id in keep))
        prizes = method_prizes(Method.LOOKAHEAD, sortie, sortie, model, self.state, settings)
        cps = CollectionPointCache(settings.seed).points(sortie, prizes,
                                                         expected_bytes(sortie, model, self.state, settings))
        inputs = SortieInputs(sortie, cps, build_problem(sortie, cps), model, self.state, settings,
                              self.state.time_s, settings.seed + self.sortie)
        plan, _ = plan_sortie(Method.LOOKAHEAD, inputs, self.sortie, plan_id=plan_id)
        self.flying = True
        return plan

    def sortie_done(self, reads: Iterable[LedgerRead], landing_s: float) -> float:
        """Apply the sortie's ``reads`` in time order (a read after the landing counts at the
        landing) and land at ``landing_s``; returns the next launch."""
        model, state = self.model, self.state
        index = {s.id: i for i, s in enumerate(self.scenario.sensors)}
        for r in sorted(reads, key=lambda r: (r.time_s, r.sensor_id)):
            t = min(max(r.time_s, state.time_s), max(landing_s, state.time_s))
            state, _ = read(grow(model, state, t), index[r.sensor_id], r.data_bytes)
        self.state = grow(model, state, max(landing_s, state.time_s))
        self.sortie += 1
        self.flying = False
        self.next_launch_s = landing_s + self.settings.recharge_s
        return self.next_launch_s

    def stale(self) -> dict[int, str]:
        """Sensor id -> why its data grew older than its max_age, for each that had a violation."""
        return stale_reasons(self.scenario, self.settings, self.state, self.sortie)

    def report(self) -> CampaignReport:
        """The figures ``/fleet/campaign`` publishes."""
        s = self.state
        return CampaignReport(self.sortie, self.flying, float("inf") if self.finished else self.next_launch_s,
                              float(s.collected.sum()), float(s.overflow.sum()), int(s.overflow_events.sum()),
                              int((~s.alive).sum()), int(s.age_violations.sum()), int(s.stale.sum()), self.finished)

    def to_json(self) -> str:
        """The campaign's state (not the scenario nor the settings) as JSON."""
        state = {f.name: (getattr(self.state, f.name).tolist() if f.name != "time_s" else self.state.time_s)
                 for f in fields(NetworkState)}
        return json.dumps({"state": state, "sortie": self.sortie, "flying": self.flying,
                           "next_launch_s": self.next_launch_s})

    @classmethod
    def from_json(cls, scenario: Scenario, settings: CampaignSettings, text: str) -> LiveCampaign:
        """The campaign saved by :meth:`to_json`, on the same scenario and settings."""
        d, like = json.loads(text), NetworkState.initial(scenario)
        state = NetworkState(**{k: (float(v) if k == "time_s" else np.asarray(v, dtype=getattr(like, k).dtype))
                                for k, v in d["state"].items()})
        return cls(scenario, settings, state, int(d["sortie"]), bool(d["flying"]), float(d["next_launch_s"]))
