"""Scenario model and YAML format: round trip, derived priority, geodetic frame, validation."""

import copy
import math
import random
import time
from dataclasses import replace
from pathlib import Path

import pytest

from uav_fleet_planner.core.scenario import (
    MAX_FILE_BYTES, MAX_SENSORS, HoverModel, ScenarioError, Sensor, Uav, derived_priority, load_scenario,
    save_scenario, scenario_from_dict, scenario_to_dict,
)

FIXTURES = Path(__file__).parent / "fixtures"


@pytest.fixture
def tiny_dict():
    return scenario_to_dict(load_scenario(FIXTURES / "tiny.yaml"))


def test_tiny_fields_and_defaults():
    sc = load_scenario(FIXTURES / "tiny.yaml")
    assert sc.name == "tiny" and len(sc.uavs) == 2 and len(sc.sensors) == 7
    u = sc.uav("uav_1")
    assert (u.start_x, u.start_y, u.speed_mps, u.endurance_s, u.reserve_s, u.t0_s) == (0, 0, 10, 600, 60, 20)
    assert u.budget_s == 540 and u.altitude_m == 30.0
    assert sc.sensor(1).rho == 90 and sc.sensor(7).alive is False
    assert [s.id for s in sc.alive_sensors] == [1, 2, 3, 4, 5, 6]
    assert sc.hover.hover_time([sc.sensor(1), sc.sensor(2)]) == pytest.approx(14.0)
    assert sc.hover.hover_time([sc.sensor(5)]) == pytest.approx(22.0)


def test_derived_priority_formula():
    sc = load_scenario(FIXTURES / "tiny.yaml")
    # d = 49/99, o = 0, e = 0, b = 1  ->  1 + 99 * (0.4 * 49/99 + 0.15)
    assert sc.sensor(5).rho == pytest.approx(1 + 0.4 * 49 + 0.15 * 99)
    # d = 1, o = min(500/100, 2)/2 = 1, e = 1, b = 0  ->  1 + 99 * 0.85
    assert sc.sensor(6).rho == pytest.approx(1 + 99 * 0.85)
    lowest = Sensor(0, 0, 0, data_priority=1, residual_energy=1, last_read_s=0, buffer_fill=0)
    highest = Sensor(0, 0, 0, data_priority=100, residual_energy=0, last_read_s=1e9, buffer_fill=1)
    assert derived_priority(lowest) == 1.0 and derived_priority(highest) == 100.0


def test_round_trip_through_yaml(tmp_path, tiny_dict):
    sc = scenario_from_dict(tiny_dict)
    save_scenario(sc, tmp_path / "s.yaml", header="a comment")
    text = (tmp_path / "s.yaml").read_text()
    assert text.startswith("# a comment\n")
    assert load_scenario(tmp_path / "s.yaml") == sc


def test_geodetic_round_trip():
    sc = load_scenario(FIXTURES / "tiny.yaml")
    lat, lon = sc.to_geodetic(0.0, 0.0)
    assert (lat, lon) == pytest.approx((sc.origin_lat, sc.origin_lon), abs=1e-9)
    lat, lon = sc.to_geodetic(1000.0, 1000.0)
    assert lat > sc.origin_lat and lon > sc.origin_lon  # north-east of the origin
    assert math.dist(sc.to_local(lat, lon), (1000.0, 1000.0)) < 1e-3
    # 1000 m north is about 0.009 degrees of latitude
    assert sc.to_geodetic(0.0, 1000.0)[0] - sc.origin_lat == pytest.approx(1000 / 111_000, rel=0.02)


def _error(d, source="s.yaml"):
    with pytest.raises(ScenarioError) as exc:
        scenario_from_dict(d, source=source)
    return str(exc.value)


@pytest.mark.parametrize("edit, message", [
    (lambda d: d["sensors"][3].update(x=float("nan")), "s.yaml: sensors[3].x: not a finite number (nan)"),
    (lambda d: d["sensors"][2].update(y=float("inf")), "s.yaml: sensors[2].y: not a finite number (inf)"),
    (lambda d: d["sensors"][1].update(id=1), "s.yaml: sensors[1].id: duplicate id 1 (also sensors[0])"),
    (lambda d: d["uavs"][1].update(id="uav_1"), "s.yaml: uavs[1].id: duplicate id 'uav_1'"),
    (lambda d: d["sensors"][0].update(x=1200.0), "s.yaml: sensors[0].x: outside the map bounds"),
    (lambda d: d["uavs"][0]["start"].update(y=-5.0), "s.yaml: uavs[0].start.y: outside the map bounds"),
    (lambda d: d["dock"].update(x=2000.0), "s.yaml: dock.x: outside the map bounds"),
    (lambda d: d["uavs"][0].update(endurance_s=0.0), "s.yaml: uavs[0].endurance_s: must be > 0"),
    (lambda d: d["uavs"][0].update(reserve_s=600.0), "s.yaml: uavs[0].reserve_s: must be < endurance_s"),
    (lambda d: d["uavs"][1].update(speed_mps=-1.0), "s.yaml: uavs[1].speed_mps: must be > 0"),
    (lambda d: d.update(uavs=[]), "s.yaml: uavs: at least one UAV is required"),
    (lambda d: d["sensors"][0].update(colour="red"), "s.yaml: sensors[0].colour: unknown field"),
    (lambda d: d.update(extra=1), "s.yaml: extra: unknown field"),
    (lambda d: d["sensors"][0].update(id="one"), "s.yaml: sensors[0].id: expected an integer, got str 'one'"),
    (lambda d: d["sensors"][0].update(alive="yes"), "s.yaml: sensors[0].alive: expected true or false"),
    (lambda d: d["sensors"][0].update(x="12"), "s.yaml: sensors[0].x: expected a number, got str '12'"),
    (lambda d: d["sensors"][0].update(priority=150), "s.yaml: sensors[0].priority: must be <= 100"),
    (lambda d: d["sensors"][0].update(buffer_fill=1.5), "s.yaml: sensors[0].buffer_fill: must be <= 1"),
    (lambda d: d["sensors"][0].pop("y"), "s.yaml: sensors[0].y: required field is missing"),
    (lambda d: d["uavs"][0].pop("id"), "s.yaml: uavs[0].id: required field is missing"),
    (lambda d: d.pop("origin"), "s.yaml: origin: required field is missing"),
    (lambda d: d.update(sensors={"a": 1}), "s.yaml: sensors: expected a list, got dict"),
    (lambda d: d["bounds"].update(x_max=-1.0), "s.yaml: bounds.x_max: must be > x_min"),
    (lambda d: d.update(link_range_m=0), "s.yaml: link_range_m: must be > 0"),
])
def test_validation_names_file_and_field(tiny_dict, edit, message):
    d = copy.deepcopy(tiny_dict)
    edit(d)
    assert _error(d).startswith(message)


def test_top_level_must_be_a_mapping():
    assert _error([1, 2]) == "s.yaml: <top level>: expected a mapping, got list"


def test_malformed_files_name_the_file():
    with pytest.raises(ScenarioError, match=r"bad_nan\.yaml: sensors\[3\]\.x: not a finite number \(nan\)"):
        load_scenario(FIXTURES / "bad_nan.yaml")
    with pytest.raises(ScenarioError, match=r"bad_unknown_key\.yaml: uavs\[0\]\.sped_mps: unknown field"):
        load_scenario(FIXTURES / "bad_unknown_key.yaml")
    with pytest.raises(ScenarioError, match=r"bad_duplicate_sensor\.yaml: sensors\[1\]\.id: duplicate id 1"):
        load_scenario(FIXTURES / "bad_duplicate_sensor.yaml")
    with pytest.raises(ScenarioError, match=r"bad_syntax\.yaml: line 3, column \d+: invalid YAML"):
        load_scenario(FIXTURES / "bad_syntax.yaml")
    duplicate = r"bad_duplicate_key\.yaml: line 8, column 29: invalid YAML: duplicate key 'x'"
    with pytest.raises(ScenarioError, match=duplicate):
        load_scenario(FIXTURES / "bad_duplicate_key.yaml")
    with pytest.raises(ScenarioError, match=r"missing\.yaml: cannot read"):
        load_scenario(FIXTURES / "missing.yaml")


def test_shipped_default_scenario_is_the_generators_output():
    from uav_fleet_planner.core.default_scenario import DEFAULT_SCENARIO_PATH, default_scenario

    shipped = load_scenario(DEFAULT_SCENARIO_PATH)
    assert scenario_to_dict(shipped) == scenario_to_dict(default_scenario())
    assert shipped == default_scenario()


def test_default_scenario_is_the_papers_setting():
    import numpy as np
    from scipy.stats import kstest

    from uav_fleet_planner.core.default_scenario import default_scenario

    sc = default_scenario()
    assert len(sc.sensors) == 128 and len(sc.uavs) == 4
    assert (sc.x_max - sc.x_min, sc.y_max - sc.y_min) == (3400.0, 3400.0)
    assert len({(u.start_x, u.start_y) for u in sc.uavs}) == 4 and all(u.endurance_s == 3600 for u in sc.uavs)
    assert (sc.origin_lat, sc.origin_lon) == pytest.approx((-37.827778, 145.3525), abs=1e-6)
    rho = np.array([s.rho for s in sc.sensors])
    assert all(s.priority is None for s in sc.sensors)  # rho comes from the inputs, not an override
    assert rho.min() >= 1 and rho.max() <= 100
    assert kstest((rho - 1) / 99, "uniform").pvalue > 0.05  # rho ~ U(1, 100)
    assert default_scenario(seed=7) != sc and default_scenario(seed=7) == default_scenario(seed=7)


@pytest.mark.parametrize("build, message", [
    (lambda: Sensor(-1, 0.0, 0.0), "id: must be an integer in [0, 4294967295] (uint32), got int -1"),
    (lambda: Sensor(2**40, 0.0, 0.0), "id: must be an integer in [0, 4294967295]"),
    (lambda: Sensor(1, float("nan"), 0.0), "x: not a finite number (nan)"),
    (lambda: Sensor(1, 0.0, 1e300), "y: more than 1e+07 m from the origin"),
    (lambda: Sensor(1, 0.0, 0.0, buffer_fill=2.0), "buffer_fill: must be <= 1"),
    (lambda: Uav("uav 1", 0.0, 0.0), "id: str 'uav 1' is not a valid ROS name"),
    (lambda: Uav("1uav", 0.0, 0.0), "id: str '1uav' is not a valid ROS name"),
    (lambda: Uav("uav__1", 0.0, 0.0), "id: str 'uav__1' is not a valid ROS name"),
    (lambda: Uav("uav_1", 0.0, 0.0, reserve_s=4000.0), "reserve_s: must be < endurance_s"),
    (lambda: HoverModel(link_rate_Bps=0.0), "link_rate_Bps: must be > 0"),
])
def test_data_classes_check_their_own_ranges(build, message):
    """Every way of building a Sensor/Uav/HoverModel is checked, not only the YAML reader."""
    with pytest.raises(ValueError) as exc:
        build()
    assert str(exc.value).startswith(message)


def test_scenario_checks_positions_against_its_bounds(tiny_dict):
    """A sensor outside the map is refused by the Scenario itself, naming its index."""
    sc = scenario_from_dict(tiny_dict)
    with pytest.raises(ValueError, match=r"^sensors\[7\]\.x: outside the map bounds"):
        replace(sc, sensors=sc.sensors + (Sensor(99, sc.x_max + 1.0, 0.0),))


@pytest.mark.parametrize("edit, message", [
    (lambda d: d["sensors"][2].update(id=-1), "s.yaml: sensors[2].id: must be an integer in [0, 4294967295]"),
    (lambda d: d["sensors"][2].update(id=2**40), "s.yaml: sensors[2].id: must be an integer in [0, 4294967295]"),
    (lambda d: d["uavs"][1].update(id="uav 1"), "s.yaml: uavs[1].id: str 'uav 1' is not a valid ROS name"),
    (lambda d: d["bounds"].update(x_max=1e300), "s.yaml: bounds.x_max: more than 1e+07 m from the origin"),
    (lambda d: d["sensors"][0].update(x=1e300), "s.yaml: sensors[0].x: more than 1e+07 m from the origin"),
])
def test_reader_prefixes_the_classes_errors_with_file_and_path(tiny_dict, edit, message):
    d = copy.deepcopy(tiny_dict)
    edit(d)
    assert _error(d).startswith(message)


def test_non_utf8_and_random_bytes_give_a_short_error_naming_the_file(tmp_path):
    """A stray byte names its line; 4 KB of noise gives one short line, not the noise itself."""
    text = (FIXTURES / "tiny.yaml").read_bytes()
    bad = tmp_path / "latin1.yaml"
    bad.write_bytes(text.replace(b"tiny", b"t\xefny", 1))
    line = text[:text.index(b"tiny")].count(b"\n") + 1
    with pytest.raises(ScenarioError, match=rf"latin1\.yaml: line {line}: byte 0xef is not UTF-8 text"):
        load_scenario(bad)
    rng = random.Random(4)
    for n in range(20):
        noise = tmp_path / f"noise{n}.yaml"
        noise.write_bytes(bytes(rng.randrange(256) for _ in range(4096)))
        with pytest.raises(ScenarioError) as exc:
            load_scenario(noise)
        assert str(exc.value).startswith(str(noise)) and len(str(exc.value)) < 300 and "\n" not in str(exc.value)
    printable = tmp_path / "printable.yaml"
    printable.write_text("".join(rng.choice("abcdefgh ") for _ in range(4096)))
    message = str(pytest.raises(ScenarioError, load_scenario, printable).value)
    assert message.startswith(f"{printable}: <top level>: expected a mapping, got str") and len(message) < 200


def test_oversized_files_and_sensor_counts_are_refused_with_the_limit(tmp_path, tiny_dict):
    """The 50 MB file is refused by its size before parsing; a count above the limit by count."""
    big = tmp_path / "big.yaml"
    with big.open("wb") as f:
        f.truncate(MAX_FILE_BYTES + 1)
    started = time.perf_counter()
    with pytest.raises(ScenarioError, match=r"big\.yaml: 8\.0 MiB, larger than the limit of a scenario file, 8 MiB"):
        load_scenario(big)
    assert time.perf_counter() - started < 1.0
    d = copy.deepcopy(tiny_dict)
    d["sensors"] = [dict(d["sensors"][0], id=i) for i in range(MAX_SENSORS + 1)]
    assert _error(d) == f"s.yaml: sensors: {MAX_SENSORS + 1} sensors, more than the limit of {MAX_SENSORS}"


def test_to_geodetic_many_gives_to_geodetic_of_each_point() -> None:
    """The vectorised conversion (the network message's 1,000 sensors) equals the one-point one."""
    sc = load_scenario(FIXTURES / "tiny.yaml")
    points = [(s.x, s.y) for s in sc.sensors] + [(sc.x_max, sc.y_min)]
    assert sc.to_geodetic_many(points) == [sc.to_geodetic(x, y) for x, y in points]
    assert sc.to_geodetic_many(points[:1]) == [sc.to_geodetic(*points[0])]
    assert sc.to_geodetic_many([]) == []


@pytest.mark.parametrize("edit, message", [
    (lambda d: d["sensors"][0].update(alive=1), "s.yaml: sensors[0].alive: expected true or false, got int 1"),
    (lambda d: d["sensors"][0].update(id=True), "s.yaml: sensors[0].id: expected an integer, got bool True"),
    (lambda d: d["uavs"][0].update(speed_mps=True), "s.yaml: uavs[0].speed_mps: expected a number, got bool True"),
    (lambda d: d.update(name=""), "s.yaml: name: expected a non-empty string, got str ''"),
    (lambda d: d["sensors"][0].update(x=None), "s.yaml: sensors[0].x: required field is missing"),
    (lambda d: d.update(bounds=[0, 1]), "s.yaml: bounds: expected a mapping, got list"),
    (lambda d: d["uavs"][0].update(start="0,0"), "s.yaml: uavs[0].start: expected a mapping, got str '0,0'"),
    (lambda d: d["uavs"][0]["start"].update(z=1), "s.yaml: uavs[0].start.z: unknown field (expected one of: x, y)"),
    (lambda d: d["hover"].update(hello_s="2"), "s.yaml: hover.hello_s: expected a number, got str '2'"),
    (lambda d: d["hover"].update(link_rate_Bps=-1), "s.yaml: hover.link_rate_Bps: must be > 0 (got -1)"),
    (lambda d: d["origin"].update(lat=91), "s.yaml: origin.lat: must be <= 90 (got 91)"),
    (lambda d: d.update(no_fly=[{"circle": {"lat": 1, "radius_m": 3}}]),
     "s.yaml: no_fly[0].circle.lon: required field is missing"),
])
def test_the_reader_takes_values_as_they_are_and_names_the_path(tiny_dict, edit, message):
    """No value is converted (``1`` is not ``true``, ``"2"`` not a number), null is absent, and a
    nested field's error carries its whole path."""
    d = copy.deepcopy(tiny_dict)
    edit(d)
    assert _error(d).startswith(message)


def test_null_and_absent_optional_fields_take_the_class_defaults(tiny_dict):
    """An optional field given as null reads as its default, the same as leaving it out."""
    d = copy.deepcopy(tiny_dict)
    d["sensors"][0].update(priority=None, read_cycle_s=None)
    d["uavs"][0].pop("altitude_m")
    d["hover"] = None
    sc = scenario_from_dict(d)
    assert sc.sensors[0].priority is None and sc.sensors[0].read_cycle_s == Sensor.read_cycle_s
    assert sc.uavs[0].altitude_m == Uav.altitude_m and sc.hover == HoverModel()
