"""The configuration contract: units, keys, defaults and error messages (docs/config.md)."""
from __future__ import annotations

import math
from pathlib import Path

import pytest

from inslab.config import (
    DEFAULT_SCENARIO_PATH,
    ConfigError,
    load_default,
    load_scenario,
)
from inslab.earth import KRASOVSKY, PZ90, STANDARD_GRAVITY, WGS84
from inslab.errors import FACTORS, ErrorFactors
from inslab.scenario import ComputerModel, EarthSettings, Leg, Scenario
from inslab.units import format_quantity, from_si, parse_quantity

DEG = math.pi / 180.0
ARCMIN = DEG / 60.0
DEG_PER_H = DEG / 3600.0
UG = 1e-6 * STANDARD_GRAVITY


def close(a, b, rel=1e-12, abs_=0.0):
    return math.isclose(a, b, rel_tol=rel, abs_tol=abs_)


# ------------------------------------------------------------------------------------------
# units
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("text, dim, si", [
    ("1 h", "time", 3600.0),
    ("0.1 s", "time", 0.1),
    ("10 min", "time", 600.0),
    ("55.75 deg", "angle", 55.75 * DEG),
    ("5 arcmin", "angle", 5 * ARCMIN),
    ("30 arcsec", "angle", 0.5 * ARCMIN),
    ("1e-3 rad", "angle", 1e-3),
    ("-2 deg", "angle", -2 * DEG),
    ("0.01 deg/h", "angular_rate", 4.8481368e-8),
    ("1e-7 rad/s", "angular_rate", 1e-7),
    ("250 m/s", "speed", 250.0),
    ("900 km/h", "speed", 250.0),
    ("9.80665 m/s^2", "acceleration", 9.80665),
    ("0.001 m/s**2", "acceleration", 0.001),
    ("100 ug", "acceleration", 9.80665e-4),
    ("100 µg", "acceleration", 9.80665e-4),   # micro sign
    ("100 μg", "acceleration", 9.80665e-4),   # Greek mu
    ("1e-4 g", "acceleration", 9.80665e-4),
    ("0.1 mg", "acceleration", 9.80665e-4),
    ("1 g", "acceleration", STANDARD_GRAVITY),
    ("100 ppm", "ratio", 1e-4),
    ("0.01 %", "ratio", 1e-4),
    ("1e-4", "ratio", 1e-4),
    (1e-4, "ratio", 1e-4),
    (0, "ratio", 0.0),
    ("6371 km", "length", 6371e3),
    ("200 m", "length", 200.0),
])
def test_parse_quantity(text, dim, si):
    got = parse_quantity(text, dim, "k")
    assert isinstance(got, float)
    assert close(got, si, rel=1e-8 if si == 4.8481368e-8 else 1e-12)


def test_deg_per_hour_exact():
    assert close(parse_quantity("0.01 deg/h", "angular_rate", "k"), 0.01 * DEG_PER_H)


@pytest.mark.parametrize("text, dim, got", [
    ("5 m", "acceleration", "got a length"),
    ("5 ppm", "angle", "got a ratio"),
    ("5 arcmin", "ratio", "got an angle"),
    ("1 Hz", "angular_rate", "got a frequency"),
    ("1 kg", "speed", "got a mass"),
    ("5", "angle", "number without units"),
    (5, "time", "number without units"),
    (2.5, "acceleration", "number without units"),
    (True, "ratio", "boolean"),
    ("abc", "time", "does not start with a number"),
    ("m/s", "speed", "does not start with a number"),
    ("5 furlongz", "length", "unknown unit"),
    ("1e999 m", "length", "finite"),
])
def test_parse_quantity_errors(text, dim, got):
    with pytest.raises(ConfigError) as ei:
        parse_quantity(text, dim, "errors.x[0]")
    msg = str(ei.value)
    assert msg.startswith("errors.x[0] = ")
    assert got in msg
    assert ei.value.key == "errors.x[0]"
    assert ei.value.value == text


def test_error_message_format():
    with pytest.raises(ConfigError) as ei:
        load_scenario({"errors": {"accel_bias": ["0 ug", "5 m"]}})
    assert str(ei.value) == ('errors.accel_bias[1] = "5 m": expected an acceleration '
                             '(e.g. "100 ug", "1e-4 g", "0.001 m/s^2"), got a length')
    e = ei.value
    assert (e.key, e.value, e.got) == ("errors.accel_bias[1]", "5 m", "a length")
    assert e.expected.startswith("an acceleration")
    assert isinstance(e, ValueError)


@pytest.mark.parametrize("si, unit, text", [
    (9.80665e-4, "ug", "100 ug"),
    (9.80665e-4, "mg", "0.1 mg"),
    (1e-4, "ppm", "100 ppm"),
    (1e-4, "%", "0.01 %"),
    (0.01 * DEG_PER_H, "deg/h", "0.01 deg/h"),
    (5 * ARCMIN, "arcmin", "5 arcmin"),
    (3700.0, "km", "3.7 km"),
    (3600.0, "h", "1 h"),
    (0.25, "", "0.25"),
])
def test_format_quantity(si, unit, text):
    assert format_quantity(si, unit) == text
    assert close(from_si(si, unit), float(text.split()[0]), rel=1e-12)


def test_format_parse_roundtrip():
    for key, info in FACTORS.items():
        dim = "angle" if info.dimension == "angle_or_length" else info.dimension
        si = 1.2345e-5
        text = format_quantity(si, info.display_unit, digits=17)
        assert close(parse_quantity(text, dim, key), si, rel=1e-12)


# ------------------------------------------------------------------------------------------
# defaults and sources
# ------------------------------------------------------------------------------------------
def test_empty_dict_is_default_scenario():
    sc = load_scenario({})
    assert sc == Scenario()
    assert sc.run.duration == 3600.0 and sc.run.step == 0.1 and sc.run.output_interval == 10.0
    assert sc.run.integrator == "rectangle"
    assert sc.earth == EarthSettings()
    assert sc.motion.kind == "parked"
    assert sc.errors == ErrorFactors()
    assert sc.model == ComputerModel()
    assert close(sc.start.latitude, 55.75 * DEG) and close(sc.start.longitude, 37.62 * DEG)
    assert close(sc.start.track, 45 * DEG)


def test_empty_sections_are_defaults():
    sc = load_scenario({k: {} for k in ("run", "earth", "start", "motion", "errors", "model")})
    assert sc == Scenario()


def test_scenario_passes_through():
    sc = Scenario()
    assert load_scenario(sc) is sc


def test_bad_source_type():
    with pytest.raises(TypeError):
        load_scenario(42)


def test_default_toml_loads():
    assert DEFAULT_SCENARIO_PATH.is_file()
    sc = load_default()
    assert sc == load_scenario(DEFAULT_SCENARIO_PATH) == load_scenario(str(DEFAULT_SCENARIO_PATH))
    assert sc.motion.kind == "parked"
    assert sc.earth.model == "WGS84" and sc.earth.gravity is None
    assert sc.run.duration == 3600.0
    assert close(sc.start.latitude, 55.75 * DEG) and close(sc.start.longitude, 37.62 * DEG)
    e = sc.errors
    assert all(close(a, b) for a, b in zip(e.gyro_drift, (0.01 * DEG_PER_H, 0.01 * DEG_PER_H,
                                                          0.05 * DEG_PER_H)))
    assert all(close(a, 100 * UG) for a in e.accel_bias)
    assert all(close(a, ARCMIN) for a in e.tilt)
    assert close(e.azimuth, 5 * ARCMIN)
    assert set(e.nonzero()) == {"tilt", "azimuth", "gyro_drift", "accel_bias"}


def test_toml_file(tmp_path: Path):
    p = tmp_path / "s.toml"
    p.write_text(
        '[run]\nduration = "30 min"\nstep = "0.01 s"\noutput_interval = "1 s"\n'
        'integrator = "rk4"\n'
        '[motion]\nkind = "cruise"\nspeed = "900 km/h"\n'
        '[errors]\naccel_scale = ["100 ppm", 1e-4]\n', encoding="utf-8")
    sc = load_scenario(p)
    assert sc.run.duration == 1800.0 and sc.run.step == 0.01 and sc.run.output_interval == 1.0
    assert sc.run.decimation == 100
    assert sc.run.integrator == "rk4"
    assert sc.motion.kind == "cruise" and close(sc.motion.speed, 250.0)
    assert all(close(x, 1e-4) for x in sc.errors.accel_scale)


# ------------------------------------------------------------------------------------------
# every key
# ------------------------------------------------------------------------------------------
def test_run_earth_start_model_keys():
    sc = load_scenario({
        "run": {"duration": "2 h", "step": "0.05 s", "output_interval": "1 min",
                "integrator": "heun"},
        "earth": {"model": "sphere", "radius": "6400 km", "gravity": "9.81 m/s^2"},
        "start": {"latitude": "-33.9 deg", "longitude": "18.4 deg", "track": "-30 deg",
                  "altitude": "10 km"},
        "model": {"earth": "sphere", "sphere_radius": "6371 km", "coriolis": False,
                  "gravity_projection": False, "inverse_radii": "first_order"},
    })
    assert (sc.run.duration, sc.run.step, sc.run.output_interval, sc.run.integrator) == (
        7200.0, 0.05, 60.0, "heun")
    assert sc.run.decimation == 1200
    assert (sc.earth.model, sc.earth.radius, sc.earth.gravity) == ("sphere", 6400e3, 9.81)
    assert close(sc.start.latitude, -33.9 * DEG) and close(sc.start.longitude, 18.4 * DEG)
    assert close(sc.start.track, -30 * DEG) and sc.start.altitude == 10e3
    assert sc.model == ComputerModel("sphere", 6371e3, False, False, "first_order")


@pytest.mark.parametrize("name, ell", [("WGS84", WGS84), ("PZ90", PZ90),
                                       ("Krasovsky", KRASOVSKY), ("krasovsky", KRASOVSKY),
                                       ("wgs84", WGS84)])
def test_earth_models(name, ell):
    assert load_scenario({"earth": {"model": name}}).earth.model == ell.name


def test_gravity_in_g_and_normal():
    assert load_scenario({"earth": {"gravity": "1 g"}}).earth.gravity == STANDARD_GRAVITY
    assert load_scenario({"earth": {"gravity": "normal"}}).earth.gravity is None


def test_sphere_radius_mean():
    sc = load_scenario({"model": {"earth": "sphere", "sphere_radius": "mean"}})
    assert sc.model.earth == "sphere" and sc.model.sphere_radius is None


def test_longitude_and_track_wrap():
    sc = load_scenario({"start": {"longitude": "370 deg", "track": "270 deg"}})
    assert close(sc.start.longitude, 10 * DEG, rel=1e-9)
    assert close(sc.start.track, -90 * DEG, rel=1e-9)
    assert load_scenario({"start": {"longitude": "-180 deg"}}).start.longitude == math.pi


def test_pole_latitude_allowed():
    assert load_scenario({"start": {"latitude": "90 deg"}}).start.latitude == math.pi / 2
    assert load_scenario({"start": {"latitude": "-5400 arcmin"}}).start.latitude == -math.pi / 2


def test_all_error_factors():
    raw = {
        "tilt": ["1 arcmin", "-2 arcmin"],
        "azimuth": "5 arcmin",
        "track_input": "0.1 deg",
        "velocity": ["0.1 m/s", "-0.2 m/s"],
        "position": ["1 arcmin", "0.5 arcmin"],
        "gyro_drift": ["0.01 deg/h", "0.02 deg/h", "0.05 deg/h"],
        "accel_bias": ["100 ug", "1e-4 g"],
        "integrator1_offset": ["0.1 mg", "100 µg"],
        "integrator2_offset": ["0.01 deg/h", "1e-7 rad/s"],
        "accel_scale": ["100 ppm", "0.01 %"],
        "integrator1_gain": ["1 ppm", 2e-6],
        "integrator2_gain": ["1e-5", "-10 ppm"],
        "correction_gain": ["100 ppm", "200 ppm", "300 ppm"],
    }
    assert set(raw) == set(FACTORS)
    e = load_scenario({"errors": raw}).errors
    expect = {
        "tilt": (ARCMIN, -2 * ARCMIN),
        "azimuth": 5 * ARCMIN,
        "track_input": 0.1 * DEG,
        "velocity": (0.1, -0.2),
        "position": (ARCMIN, 0.5 * ARCMIN),
        "gyro_drift": (0.01 * DEG_PER_H, 0.02 * DEG_PER_H, 0.05 * DEG_PER_H),
        "accel_bias": (9.80665e-4, 9.80665e-4),
        "integrator1_offset": (9.80665e-4, 9.80665e-4),
        "integrator2_offset": (0.01 * DEG_PER_H, 1e-7),
        "accel_scale": (1e-4, 1e-4),
        "integrator1_gain": (1e-6, 2e-6),
        "integrator2_gain": (1e-5, -1e-5),
        "correction_gain": (1e-4, 2e-4, 3e-4),
    }
    for key, want in expect.items():
        got = getattr(e, key)
        if isinstance(want, tuple):
            assert len(got) == len(want) == FACTORS[key].size, key
            assert all(close(a, b) for a, b in zip(got, want)), (key, got, want)
        else:
            assert close(got, want), (key, got, want)


def test_position_as_length():
    lat = 55.75 * DEG
    h = 1000.0
    sc = load_scenario({"start": {"altitude": "1 km"},
                        "errors": {"position": ["200 m", "300 m"]}})
    M = float(WGS84.meridian_radius(lat))
    N = float(WGS84.prime_vertical_radius(lat))
    assert close(sc.errors.position[0], 200.0 / (M + h))
    assert close(sc.errors.position[1], 300.0 / ((N + h) * math.cos(lat)))


def test_position_length_on_sphere_and_mixed():
    sc = load_scenario({"earth": {"model": "sphere", "radius": "6371 km"},
                        "start": {"latitude": "60 deg"},
                        "errors": {"position": ["1 arcmin", "1 km"]}})
    assert close(sc.errors.position[0], ARCMIN)
    assert close(sc.errors.position[1], 1000.0 / (6371e3 * math.cos(60 * DEG)))


def test_cruise():
    m = load_scenario({"motion": {"kind": "cruise", "speed": "250 m/s"}}).motion
    assert (m.kind, m.speed, m.destination) == ("cruise", 250.0, None)


def test_route():
    sc = load_scenario({"motion": {"kind": "route", "speed": "250 m/s",
                                   "to": {"latitude": "55.03 deg", "longitude": "82.92 deg"}}})
    assert sc.motion.kind == "route" and sc.motion.speed == 250.0
    assert close(sc.motion.destination[0], 55.03 * DEG)
    assert close(sc.motion.destination[1], 82.92 * DEG)
    assert sc.run.duration is None                       # until arrival
    sc2 = load_scenario({"run": {"duration": "2 h"},
                         "motion": {"kind": "route", "speed": "250 m/s",
                                    "to": {"latitude": "55.03 deg", "longitude": "82.92 deg"}}})
    assert sc2.run.duration == 7200.0


def test_legs():
    m = load_scenario({"motion": {"kind": "legs", "initial_speed": "100 m/s", "legs": [
        {"duration": "10 min", "speed": "250 m/s", "turn": "90 deg", "climb_rate": "5 m/s"},
        {"duration": "1 h"},
        {"duration": "5 min", "speed": "0 m/s", "turn": "-30 deg", "climb_rate": "-10 m/s"},
    ]}}).motion
    assert m.kind == "legs" and m.initial_speed == 100.0
    assert m.legs[0] == Leg(600.0, 250.0, m.legs[0].turn, 5.0)
    assert close(m.legs[0].turn, math.pi / 2)
    assert m.legs[1] == Leg(3600.0)
    assert m.legs[2].speed == 0.0 and close(m.legs[2].turn, -30 * DEG)
    assert m.legs[2].climb_rate == -10.0


def test_legs_from_toml(tmp_path):
    p = tmp_path / "legs.toml"
    p.write_text('[motion]\nkind = "legs"\n[[motion.legs]]\nduration = "1 min"\n'
                 'speed = "50 m/s"\n[[motion.legs]]\nduration = "2 min"\nturn = "45 deg"\n',
                 encoding="utf-8")
    m = load_scenario(p).motion
    assert [leg.duration for leg in m.legs] == [60.0, 120.0]
    assert m.legs[0].speed == 50.0 and m.legs[1].speed is None


def test_integrator_names_from_schemes():
    from inslab.config import integrator_names
    names = integrator_names()
    assert {"rectangle", "heun", "rk4"} <= set(names)


def test_output_interval_float_multiple():
    sc = load_scenario({"run": {"step": "0.01 s", "output_interval": "0.3 s"}})
    assert sc.run.decimation == 30


# ------------------------------------------------------------------------------------------
# bad input: every case names the key and the offending value
# ------------------------------------------------------------------------------------------
ROUTE = {"kind": "route", "speed": "250 m/s"}
BAD = [
    # (data, key, fragments that must be in the message)
    ({"run": {"stpe": "1 s"}}, "run.stpe", ['unknown key "run.stpe"', 'did you mean "run.step"']),
    ({"rnu": {}}, "rnu", ['unknown section "rnu"', 'did you mean "run"']),
    ({"errors": {"gyro_drfit": ["0 deg/h"] * 3}}, "errors.gyro_drfit",
     ['did you mean "errors.gyro_drift"']),
    ({"motion": {"kind": "legs", "legs": [{"duration": "1 s", "trun": "5 deg"}]}},
     "motion.legs[0].trun", ['did you mean "motion.legs[0].turn"']),
    ({"errors": {"zzz": 1}}, "errors.zzz", ["valid keys of errors: tilt"]),
    ({"errors": {"accel_bias": ["1 ug", "5 m"]}}, "errors.accel_bias[1]", ['"5 m"', "a length"]),
    ({"errors": {"gyro_drift": ["1 deg", "0 deg/h", "0 deg/h"]}}, "errors.gyro_drift[0]",
     ['"1 deg"', "an angular rate", "got an angle"]),
    ({"errors": {"tilt": ["1 arcmin", "1 m/s"]}}, "errors.tilt[1]", ['"1 m/s"', "got a speed"]),
    ({"errors": {"accel_scale": ["1 deg", "0 ppm"]}}, "errors.accel_scale[0]", ['"1 deg"']),
    ({"errors": {"velocity": ["1 m", "0 m/s"]}}, "errors.velocity[0]", ['"1 m"']),
    ({"errors": {"position": ["1 s", "0 m"]}}, "errors.position[0]",
     ['"1 s"', "an angle", "a length", "got a time"]),
    ({"errors": {"accel_bias": "100 ug"}}, "errors.accel_bias",
     ['"100 ug"', "exactly 2 values"]),
    ({"errors": {"gyro_drift": ["1 deg/h", "1 deg/h"]}}, "errors.gyro_drift",
     ["exactly 3 values", "got 2 values"]),
    ({"errors": {"azimuth": ["1 arcmin"]}}, "errors.azimuth", ['["1 arcmin"]', "a single value"]),
    ({"errors": {"azimuth": 5}}, "errors.azimuth", ["= 5:", "without units"]),
    ({"errors": {"tilt": ["abc", "0 arcmin"]}}, "errors.tilt[0]", ['"abc"']),
    ({"start": {"latitude": "91 deg"}}, "start.latitude", ['"91 deg"', "between -90 deg and 90"]),
    ({"start": {"latitude": "-1.6 rad"}}, "start.latitude", ['"-1.6 rad"']),
    ({"start": {"altitude": "5 kg"}}, "start.altitude", ['"5 kg"', "got a mass"]),
    ({"start": {"track": 45}}, "start.track", ["= 45:", "without units"]),
    ({"run": {"step": "0 s"}}, "run.step", ['"0 s"', "positive"]),
    ({"run": {"step": "-0.1 s"}}, "run.step", ['"-0.1 s"', "positive"]),
    ({"run": {"duration": "0 h"}}, "run.duration", ['"0 h"', "positive"]),
    ({"run": {"duration": "1e999 s"}}, "run.duration", ['"1e999 s"', "finite"]),
    ({"run": {"duration": "nan s"}}, "run.duration", ['"nan s"']),
    ({"run": {"output_interval": "-10 s"}}, "run.output_interval", ['"-10 s"', "positive"]),
    ({"run": {"output_interval": "0.15 s"}}, "run.output_interval",
     ['"0.15 s"', "whole multiple of the step"]),
    ({"run": {"step": "0.3 s"}}, "run.step", ['"0.3 s"', "whole multiple of the step"]),
    ({"run": {"step": "20 s"}}, "run.step", ['"20 s"', "whole multiple"]),
    ({"run": {"duration": "0.01 s"}}, "run.duration", ['"0.01 s"', "at least one step"]),
    ({"run": {"step": "0.1 m"}}, "run.step", ['"0.1 m"', "a time", "got a length"]),
    ({"run": {"duration": 3600}}, "run.duration", ["= 3600:", "without units"]),
    ({"run": {"integrator": "euler2"}}, "run.integrator", ['"euler2"', '"rectangle"']),
    ({"run": {"integrator": 4}}, "run.integrator", ["= 4:", "a string"]),
    ({"earth": {"model": "WGS-84"}}, "earth.model", ['"WGS-84"', 'did you mean "WGS84"']),
    ({"earth": {"model": "sphere", "radius": "0 km"}}, "earth.radius", ['"0 km"', "positive"]),
    ({"earth": {"radius": "6371 km"}}, "earth.radius", ['"6371 km"', "only with \"sphere\""]),
    ({"earth": {"gravity": "9.8 m/s"}}, "earth.gravity", ['"9.8 m/s"', '"normal"', "speed"]),
    ({"earth": {"gravity": "-1 g"}}, "earth.gravity", ['"-1 g"', "positive"]),
    ({"motion": {"kind": "flying"}}, "motion.kind", ['"flying"', '"parked"', '"legs"']),
    ({"motion": {"kind": "cruise", "speed": "-250 m/s"}}, "motion.speed",
     ['"-250 m/s"', "negative"]),
    ({"motion": {"kind": "cruise", "speed": "0 m/s"}}, "motion.speed", ['"0 m/s"', "zero"]),
    ({"motion": {"kind": "cruise"}}, "motion.speed", ['missing required key "motion.speed"']),
    ({"motion": {"kind": "cruise", "speed": "250 m"}}, "motion.speed", ['"250 m"', "a length"]),
    ({"motion": {"speed": "250 m/s"}}, "motion.speed", ['"250 m/s"', "not used"]),
    ({"motion": {"kind": "route", "to": {"latitude": "0 deg", "longitude": "0 deg"}}},
     "motion.speed", ['missing required key "motion.speed"', '"route"']),
    ({"motion": ROUTE}, "motion.to", ['missing required key "motion.to"']),
    ({"motion": {**ROUTE, "to": {"latitude": "55.75 deg", "longitude": "37.62 deg"}}},
     "motion.to", ['"55.75 deg"', "at least 1 m from the start"]),
    ({"motion": {**ROUTE, "to": {"latitude": "-55.75 deg", "longitude": "-142.38 deg"}}},
     "motion.to", ['"-55.75 deg"', '"-142.38 deg"', "antipodal"]),
    ({"motion": {**ROUTE, "to": {"latitude": "-55.74 deg", "longitude": "-142.4 deg"}}},
     "motion.to", ['"-55.74 deg"', "antipodal"]),
    ({"motion": {**ROUTE, "to": {"latitude": "95 deg", "longitude": "0 deg"}}},
     "motion.to.latitude", ['"95 deg"', "between -90 deg and 90"]),
    ({"motion": {**ROUTE, "to": {"latitude": "55 deg"}}}, "motion.to.longitude",
     ['missing required key "motion.to.longitude"']),
    ({"motion": {**ROUTE, "to": {"latitude": "55 deg", "longitude": "80 m"}}},
     "motion.to.longitude", ['"80 m"', "got a length"]),
    ({"motion": {**ROUTE, "to": "Novosibirsk"}}, "motion.to", ['"Novosibirsk"', "a table"]),
    ({"motion": {"kind": "cruise", "speed": "1 m/s",
                 "to": {"latitude": "0 deg", "longitude": "0 deg"}}}, "motion.to",
     ["not used", '"0 deg"']),
    ({"motion": {"kind": "legs"}}, "motion.legs", ['missing required key "motion.legs"']),
    ({"motion": {"kind": "legs", "legs": []}}, "motion.legs", ["motion.legs = []"]),
    ({"motion": {"kind": "legs", "legs": {"duration": "1 s"}}}, "motion.legs",
     ['"1 s"', "a list of tables"]),
    ({"motion": {"kind": "legs", "legs": [{"speed": "1 m/s"}]}}, "motion.legs[0].duration",
     ['missing required key "motion.legs[0].duration"']),
    ({"motion": {"kind": "legs", "legs": [{"duration": "0 s"}]}}, "motion.legs[0].duration",
     ['"0 s"', "positive"]),
    ({"motion": {"kind": "legs", "legs": [{"duration": "1 s", "speed": "-1 m/s"}]}},
     "motion.legs[0].speed", ['"-1 m/s"', "negative"]),
    ({"motion": {"kind": "legs", "legs": [{"duration": "1 s"}, {"duration": "1 s",
                                                                "turn": "5 m"}]}},
     "motion.legs[1].turn", ['"5 m"', "an angle"]),
    ({"motion": {"kind": "legs", "legs": [{"duration": "1 s", "climb_rate": "5 m"}]}},
     "motion.legs[0].climb_rate", ['"5 m"', "a speed"]),
    ({"motion": {"kind": "legs", "initial_speed": "-3 m/s", "legs": [{"duration": "1 s"}]}},
     "motion.initial_speed", ['"-3 m/s"', "negative"]),
    ({"motion": {"initial_speed": "3 m/s"}}, "motion.initial_speed", ['"3 m/s"', "not used"]),
    ({"model": {"earth": "ellipsoid"}}, "model.earth", ['"ellipsoid"', '"same"', '"sphere"']),
    ({"model": {"inverse_radii": "second_order"}}, "model.inverse_radii",
     ['"second_order"', 'did you mean "first_order"']),
    ({"model": {"coriolis": "yes"}}, "model.coriolis", ['"yes"', 'true, false or "transport_only"']),
    ({"model": {"gravity_projection": 1}}, "model.gravity_projection", ["= 1:", "true or false"]),
    ({"model": {"earth": "sphere", "sphere_radius": "big"}}, "model.sphere_radius",
     ['"big"', '"mean"']),
    ({"model": {"sphere_radius": "6371 km"}}, "model.sphere_radius", ['"6371 km"', "not used"]),
    ({"run": "fast"}, "run", ['"fast"', "a table"]),
    ({"errors": ["1 ug"]}, "errors", ['["1 ug"]', "a table"]),
]


@pytest.mark.parametrize("data, key, fragments", BAD, ids=[b[1] for b in BAD])
def test_bad_input(data, key, fragments):
    with pytest.raises(ConfigError) as ei:
        load_scenario(data)
    err = ei.value
    msg = str(err)
    assert err.key == key, msg
    assert key in msg
    for frag in fragments:
        assert frag in msg, (frag, msg)


def test_no_pydantic_error_escapes():
    from pydantic import ValidationError
    weird = [
        {"run": None}, {"run": []}, {"motion": {"legs": ["x"]}}, {"motion": {"legs": [1, 2]}},
        {"motion": {"to": []}}, {"model": {"coriolis": None, "earth": ["a"]}},
        {"earth": {"model": 84}}, {"motion": {"kind": {"a": 1}}}, {1: 2},
    ]
    for data in weird:
        try:
            load_scenario(data)
        except ConfigError:
            pass
        except ValidationError as exc:  # pragma: no cover - the failure being tested
            pytest.fail(f"pydantic error escaped for {data!r}: {exc}")


def test_missing_file(tmp_path):
    p = tmp_path / "nope.toml"
    with pytest.raises(ConfigError) as ei:
        load_scenario(p)
    assert str(p) in str(ei.value) and "not found" in str(ei.value)


def test_directory_is_not_a_file(tmp_path):
    with pytest.raises(ConfigError) as ei:
        load_scenario(str(tmp_path))
    assert str(tmp_path) in str(ei.value)


def test_invalid_toml(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text('[run\nstep = "0.1 s"\n', encoding="utf-8")
    with pytest.raises(ConfigError) as ei:
        load_scenario(p)
    assert str(p) in str(ei.value) and "invalid TOML" in str(ei.value)


def test_not_utf8(tmp_path):
    p = tmp_path / "latin1.toml"
    p.write_bytes(b'[run]\nstep = "0.1 s" # \xe9\n')
    with pytest.raises(ConfigError) as ei:
        load_scenario(p)
    assert str(p) in str(ei.value)


def test_file_errors_carry_path(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text('[errors]\naccel_bias = ["1 ug", "5 m"]\n', encoding="utf-8")
    with pytest.raises(ConfigError) as ei:
        load_scenario(p)
    err = ei.value
    assert err.path == str(p) and err.key == "errors.accel_bias[1]" and err.value == "5 m"
    assert str(err).startswith(f"{p}: errors.accel_bias[1] = \"5 m\"")


def test_coriolis_transport_only():
    from inslab.config import load_scenario

    assert load_scenario({"model": {"coriolis": "transport_only"}}).model.coriolis == "transport_only"
    assert load_scenario({"model": {"coriolis": False}}).model.coriolis is False
