"""UploadOutcomes: each read or miss is handed to the proxy once, from a backend's own
``.uploads`` or from what its statuses say, and survives a restart through its data."""

from __future__ import annotations

from types import SimpleNamespace

from uav_fleet_planner.backends.outcomes import Upload, UploadOutcomes
from uav_fleet_planner.core.vehicle import VehicleState, VehicleStatus


def _status(collected: list[int], missed: dict[int, str]) -> VehicleStatus:
    return VehicleStatus("uav_1", VehicleState.EN_ROUTE, 0.0, 0.0, 10.0, 0.0, 0.0, 500.0, 50.0, 1,
                         collected=collected, missed=missed)


def test_statuses_give_each_read_and_miss_once_with_its_size() -> None:
    """A backend whose ``.uploads`` is None (MAVLink): cumulative statuses turn into one Upload per
    sensor read (bytes from ``sizes``, 0 when unknown) and per (sensor, reason) missed."""
    outcomes = UploadOutcomes({1: 1000.0})
    backend = SimpleNamespace(uploads=None, reads=None)
    first = outcomes.new(backend, _status([1], {2: "sensor 2 dead"}), 5.0)
    assert first == [Upload(5.0, 1, True, 1000.0, 0.0), Upload(5.0, 2, False, 0.0, 0.0, "sensor 2 dead")]
    assert outcomes.new(backend, _status([1], {2: "sensor 2 dead"}), 6.0) == []
    later = outcomes.new(backend, _status([1, 7], {2: "sensor 2 dead"}), 7.0)
    assert later == [Upload(7.0, 7, True, 0.0, 0.0)]


def test_a_backends_own_uploads_are_handed_over_in_order_and_resume_after_a_restart() -> None:
    """The sim keeps ``.uploads``: only the new ones come out; restored from its data, a fresh
    UploadOutcomes does not repeat what was handed over before."""
    backend = SimpleNamespace(uploads=[Upload(1.0, 1, True, 10.0, 2.0)], reads=None)
    outcomes = UploadOutcomes({})
    assert outcomes.new(backend, _status([], {}), 1.0) == backend.uploads
    backend.uploads.append(Upload(2.0, 2, False, 0.0, 1.0, "out of range"))
    again = UploadOutcomes({})
    again.restore(outcomes.to_data())
    assert again.new(backend, _status([], {}), 2.0) == [backend.uploads[1]]


def test_a_new_sortie_reads_the_same_sensors_afresh_and_a_restart_keeps_the_sortie() -> None:
    """Statuses count one sortie's reads: a status of the next sortie hands over its reads and
    misses again, even of sensors read (or missed for the same reason) in the one before."""
    outcomes = UploadOutcomes({1: 1000.0})
    backend = SimpleNamespace(uploads=None, reads=None)
    assert len(outcomes.new(backend, _status([1], {2: "landed"}), 5.0)) == 2
    nxt = _status([1], {2: "landed"})
    nxt.sortie = 1
    again = UploadOutcomes({})
    again.restore(outcomes.to_data())
    assert again.new(backend, nxt, 9.0) == [Upload(9.0, 1, True, 0.0, 0.0), Upload(9.0, 2, False, 0.0, 0.0, "landed")]
    restarted = UploadOutcomes({})
    restarted.restore(again.to_data())
    assert restarted.sortie == 1 and restarted.new(backend, nxt, 10.0) == []
