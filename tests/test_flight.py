"""The ``flight`` motion kind (docs/config.md "[motion]", docs/model.md "Flight profile").

The phases are checked against closed forms written out here from the keys (not from
``plan_motion``): a phase at constant acceleration a from V0 to V1 lasts (V1 - V0)/a and covers
(V1^2 - V0^2)/(2a) (the take-off roll V^2/(2a)); a climb at rate c from h0 to h1 lasts
(h1 - h0)/c and covers its mean speed times that. The truth of a simulated flight (all factors
zero) is compared with them: its speed and altitude with the piecewise-linear profile, its
position with GeographicLib's geodesic (Karney 2013) at the ground distance the profile gives
(the truth's trihedron turns at s/(N + h), so the footprint covers s N/(N + h) dt on the
ellipsoid). The phase boundaries of that flight fall on the 0.5 s grid, where the kernels'
truth is exact up to its integration error (off the grid a step uses one leg's profile
throughout: docs/model.md "The truth").
"""
import csv
import json
import math

import numpy as np
import pytest
from geographiclib.geodesic import Geodesic
from scipy.integrate import quad

from conftest import run_cli, write_file
from inslab import frames
from inslab.config import ConfigError, load_scenario
from inslab.earth import WGS84
from inslab.motion import FLIGHT_PHASES, plan_motion, profile, vehicle_attitude
from inslab.scenario import Motion, RunSettings, Scenario
from inslab.simulation import simulate

G0 = 9.80665
STEP = 0.5


def _truth(result):
    """Truth latitude, longitude [deg], altitude [m] and ground speed [m/s] at the output rows."""
    sh = result.states.shared
    lat, lon, _ = frames.angles_from_columns(sh[:, 1:4], sh[:, 4:7])
    return np.degrees(lat), np.degrees(lon), sh[:, 7], np.hypot(sh[:, 8], sh[:, 9])


# -- the default flight: phases against closed forms --------------------------------------------
def test_default_phases_are_the_closed_forms():
    sc = load_scenario({"motion": {"kind": "flight"}})
    m = sc.motion
    assert sc.run.duration is None  # the run lasts the flight
    assert (m.takeoff_speed, m.takeoff_acceleration, m.climb_rate, m.cruise_altitude, m.cruise_speed,
            m.cruise_duration, m.descent_rate, m.landing_speed, m.landing_deceleration, m.taxi_speed) == \
        (75.0, 2.0, 10.0, 10.0e3, 230.0, 3600.0, 7.5, 70.0, 2.0, 0.0)
    plan = plan_motion(sc)
    ph = {p.name: p for p in plan.phases}
    assert [p.name for p in plan.phases] == [n for n in FLIGHT_PHASES if n != "taxi"]
    expected = {  # duration [s], distance [m], altitudes [m], speeds [m/s]
        "takeoff": (75.0 / 2.0, 75.0**2 / (2 * 2.0), (0.0, 0.0), (0.0, 75.0)),
        "climb": (10.0e3 / 10.0, (75.0 + 230.0) / 2 * 1000.0, (0.0, 10.0e3), (75.0, 230.0)),
        "cruise": (3600.0, 230.0 * 3600.0, (10.0e3, 10.0e3), (230.0, 230.0)),
        "descent": (10.0e3 / 7.5, (230.0 + 70.0) / 2 * 10.0e3 / 7.5, (10.0e3, 0.0), (230.0, 70.0)),
        "landing": (70.0 / 2.0, 70.0**2 / (2 * 2.0), (0.0, 0.0), (70.0, 0.0)),
    }
    for name, (dur, dist, alts, speeds) in expected.items():
        p = ph[name]
        assert p.duration == pytest.approx(dur, rel=1e-12), name
        assert p.distance == pytest.approx(dist, rel=1e-12), name
        assert p.altitude == pytest.approx(alts, abs=1e-9) and p.speed == pytest.approx(speeds, abs=1e-9), name
    assert ph["takeoff"].distance == pytest.approx(1406.25) and ph["climb"].duration == pytest.approx(1000.0)
    total = sum(e[0] for e in expected.values())
    assert plan.duration == pytest.approx(total, rel=1e-12) == 6005.0 + 5.0 / 6.0
    # the phases follow each other; after the landing the vehicle is parked
    for a, b in zip(plan.phases, plan.phases[1:]):
        assert a.end == b.start
    late = profile(plan, [total, total + 100.0])
    assert np.all(late.speed == 0.0) and np.all(late.acceleration == 0.0) and np.all(late.climb_rate == 0.0)


def test_taxi_and_run_duration():
    m = {"kind": "flight", "taxi_speed": "10 m/s", "taxi_duration": "3 min", "cruise_duration": "10 min"}
    plan = plan_motion(load_scenario({"motion": m}))
    taxi = plan.phases[0]
    ramp = 10.0 / 0.5  # the default taxi acceleration
    assert taxi.name == "taxi" and taxi.duration == pytest.approx(180.0)
    assert taxi.distance == pytest.approx(10.0 * (180.0 - ramp)) and taxi.speed == (0.0, 0.0)
    p = profile(plan, [ramp / 2, 90.0, 180.0 - ramp / 2])
    np.testing.assert_allclose(p.speed, [5.0, 10.0, 5.0])
    # a duration shorter than the flight cuts it; a longer one parks after the landing
    assert plan_motion(load_scenario({"run": {"duration": "10 min"}, "motion": m})).duration == 600.0
    assert plan_motion(load_scenario({"run": {"duration": "5 h"}, "motion": m})).duration == 18000.0


# -- the truth of a simulated flight ------------------------------------------------------------
LAT0, LON0, TRACK0, H0 = 50.0, 10.0, 30.0, 200.0
FLIGHT = {"kind": "flight", "taxi_speed": "8 m/s", "taxi_duration": "1 min", "taxi_acceleration": "0.5 m/s^2",
          "takeoff_speed": "60 m/s", "takeoff_acceleration": "2.5 m/s^2", "climb_rate": "8 m/s",
          "cruise_altitude": "2 km", "cruise_speed": "120 m/s", "cruise_duration": "2 min",
          "descent_rate": "6 m/s", "landing_speed": "55 m/s", "landing_deceleration": "2.5 m/s^2",
          "landing_altitude": "500 m"}
#: the same flight written out as pieces (duration, speed from, speed to, altitude from, to)
PIECES = [(8 / 0.5, 0, 8, H0, H0), (60 - 2 * 8 / 0.5, 8, 8, H0, H0), (8 / 0.5, 8, 0, H0, H0),
          (60 / 2.5, 0, 60, H0, H0), ((2000 - H0) / 8, 60, 120, H0, 2000), (120, 120, 120, 2000, 2000),
          ((2000 - 500) / 6, 120, 55, 2000, 500), (55 / 2.5, 55, 0, 500, 500)]
T_FLIGHT = sum(p[0] for p in PIECES)  # 701 s
PARKED = 30.0


def _closed_form(t):
    """Speed, altitude and along-track distance of PIECES at times t (parked after the last)."""
    t = np.asarray(t, dtype=float)
    s, h, x = np.zeros_like(t), np.full_like(t, PIECES[-1][4]), np.zeros_like(t)
    t0 = 0.0
    for d, s_a, s_b, h_a, h_b in PIECES:
        tau = np.clip(t - t0, 0.0, d)
        inside = (t >= t0) & (t < t0 + d)
        s = np.where(inside, s_a + (s_b - s_a) * tau / d, s)
        h = np.where(inside, h_a + (h_b - h_a) * tau / d, h)
        x = x + s_a * tau + 0.5 * (s_b - s_a) / d * tau**2
        t0 += d
    return s, h, x


def _ground_distance(t_end):
    """The footprint's distance on the ellipsoid, integral of s N/(N + h) dt (N at the start:
    over the flight's 60 km it changes by 3e-5 of itself, 0.5 mm on the distance)."""
    n0 = float(WGS84.prime_vertical_radius(math.radians(LAT0)))
    out, t0 = 0.0, 0.0
    for d, s_a, s_b, h_a, h_b in PIECES:
        if t_end <= t0:
            break
        f = lambda tau: (s_a + (s_b - s_a) * tau / d) * n0 / (n0 + h_a + (h_b - h_a) * tau / d)
        out += quad(f, 0.0, min(d, t_end - t0), epsabs=1e-9, epsrel=1e-13)[0]
        t0 += d
    return out


@pytest.fixture(scope="module")
def flight():
    sc = load_scenario({"run": {"duration": f"{T_FLIGHT + PARKED:g} s", "step": f"{STEP} s", "output_interval": "1 s",
                                "integrator": "rk4"},
                        "start": {"latitude": f"{LAT0} deg", "longitude": f"{LON0} deg", "track": f"{TRACK0} deg",
                                  "altitude": f"{H0} m"},
                        "motion": FLIGHT})
    return sc, simulate(sc)


def test_flight_plan_matches_the_pieces(flight):
    sc, _ = flight
    plan = plan_motion(sc)
    assert T_FLIGHT == 701.0
    assert [p.name for p in plan.phases] == list(FLIGHT_PHASES)
    ends = np.cumsum([p[0] for p in PIECES])
    np.testing.assert_allclose([p.end for p in plan.phases], ends[[2, 3, 4, 5, 6, 7]], rtol=1e-14)
    assert plan.phases[1].distance == pytest.approx(60.0**2 / (2 * 2.5))  # take-off roll V^2/(2a)
    assert plan.phases[2].duration == pytest.approx((2000.0 - H0) / 8.0)  # climb (h_c - h_0)/c
    assert sum(p.distance for p in plan.phases) == pytest.approx(_closed_form([T_FLIGHT])[2][0], rel=1e-13)


def test_truth_follows_the_closed_forms(flight):
    sc, r = flight
    t = r.columns["t_s"]
    assert t[-1] == pytest.approx(T_FLIGHT + PARKED)
    lat, lon, alt, speed = _truth(r)
    s_cf, h_cf, _ = _closed_form(t)
    np.testing.assert_allclose(speed, s_cf, atol=1e-9)
    np.testing.assert_allclose(alt, h_cf, atol=1e-9)
    np.testing.assert_allclose(r.columns["alt_m"], h_cf, atol=1e-9)
    assert alt.max() == pytest.approx(2000.0) and alt[-1] == pytest.approx(500.0)
    # the position: GeographicLib's geodesic from the start along the start track
    miss = []
    for k in range(0, len(t), 20):
        g = Geodesic.WGS84.Direct(LAT0, LON0, TRACK0, _ground_distance(t[k]))
        miss.append(Geodesic.WGS84.Inverse(lat[k], lon[k], g["lat2"], g["lon2"])["s12"])
    assert max(miss) < 0.01, f"{max(miss):.3g} m off the geodesic"
    # parked after the landing: the position does not change
    after = t >= T_FLIGHT
    assert np.ptp(lat[after]) == 0.0 and np.ptp(lon[after]) == 0.0


def test_bank_pitch_and_heading():
    m = {"kind": "flight", "cruise_altitude": "3 km", "legs": [{"duration": "2 min", "turn": "90 deg"},
                                                             {"duration": "1 min"}]}
    plan = plan_motion(load_scenario({"motion": m}))
    cruise = next(p for p in plan.phases if p.name == "cruise")
    t = np.array([10.0, 37.5 + 100.0, cruise.start + 60.0, cruise.start + 150.0, cruise.end + 10.0])
    bank, pitch, heading = vehicle_attitude(plan, t)
    rate = math.radians(90.0) / 120.0
    s_climb = 75.0 + (230.0 - 75.0) * 100.0 / 300.0
    np.testing.assert_allclose(bank, [0.0, 0.0, math.atan(230.0 * rate / G0), 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(pitch, [0.0, math.atan(10.0 / s_climb), 0.0, 0.0,
                                       -math.atan(7.5 / (230.0 - (230.0 - 70.0) * 10.0 / 400.0))], rtol=1e-12)
    np.testing.assert_allclose(heading, [0.0, 0.0, math.radians(45.0), math.radians(90.0), math.radians(90.0)],
                               rtol=1e-12)


# -- to a destination ---------------------------------------------------------------------------
@pytest.mark.parametrize("extra", [{}, {"taxi_speed": "10 m/s", "taxi_duration": "2 min", "cruise_altitude": "8 km",
                                        "landing_altitude": "600 m"}])
def test_destination_is_reached_within_a_metre(extra):
    dest = (55.03, 44.5)
    sc = load_scenario({"run": {"step": f"{STEP} s", "output_interval": f"{STEP} s"},
                        "start": {"altitude": "150 m" if extra else "0 m"},
                        "motion": {"kind": "flight", "to": {"latitude": f"{dest[0]} deg", "longitude": f"{dest[1]} deg"},
                                   **extra}})
    assert sc.run.duration is None
    plan = plan_motion(sc)
    g = Geodesic.WGS84.Inverse(55.75, 37.62, *dest)
    assert plan.track == pytest.approx(math.radians(g["azi1"]), abs=1e-12)
    assert plan.distance == pytest.approx(g["s12"], rel=1e-12)
    r = simulate(sc)
    t = r.columns["t_s"]
    assert abs(t[-1] - plan.duration) <= STEP / 2 and r.scenario.run.duration == plan.duration
    lat, lon, alt, speed = _truth(r)
    miss = Geodesic.WGS84.Inverse(lat[-1], lon[-1], *dest)["s12"]
    assert miss < 1.0, f"landed {miss:.3g} m from the destination"
    assert alt[-1] == pytest.approx(600.0 if extra else 0.0) and speed[-1] < 2.0 * STEP


# -- bad values: one message per key, naming it --------------------------------------------------
F = {"kind": "flight"}
BAD = [
    # speeds
    ({**F, "takeoff_speed": "-75 m/s"}, "motion.takeoff_speed", ['"-75 m/s"', "positive speed"]),
    ({**F, "takeoff_speed": "250 m/s"}, "motion.takeoff_speed", ["below the cruise speed (230 m/s)"]),
    ({**F, "cruise_speed": "60 m/s"}, "motion.cruise_speed", ["above the take-off speed (75 m/s)"]),
    ({**F, "cruise_speed": "9 km/s"}, "motion.cruise_speed", ["below the orbital velocity"]),
    ({**F, "cruise_speed": "230 m"}, "motion.cruise_speed", ['"230 m"', "got a length"]),
    ({**F, "landing_speed": "240 m/s"}, "motion.landing_speed", ["below the cruise speed (230 m/s)"]),
    ({**F, "legs": [{"duration": "1 h", "speed": "60 m/s"}]}, "motion.legs",
     ["cruise speed at the end of motion.legs above the landing speed (70 m/s)"]),
    ({**F, "speed": "230 m/s"}, "motion.speed", ["not used", "motion.cruise_speed"]),
    ({**F, "initial_speed": "0 m/s"}, "motion.initial_speed", ["not used", "starts at rest"]),
    # rates
    ({**F, "climb_rate": "0 m/s"}, "motion.climb_rate", ['"0 m/s"', "positive", "got zero"]),
    ({**F, "climb_rate": "80 m/s"}, "motion.climb_rate", ["below the take-off speed", "45 deg"]),
    ({**F, "descent_rate": "-7 m/s"}, "motion.descent_rate", ["positive", "negative"]),
    ({**F, "descent_rate": "70 m/s"}, "motion.descent_rate", ["below the landing speed (70 m/s)"]),
    ({**F, "descent_rate": "50 m/s", "landing_altitude": "9990 m"}, "motion.descent_rate",
     ["a descent long enough for the speed change", "10 g"]),
    # accelerations
    ({**F, "takeoff_acceleration": "0 m/s^2"}, "motion.takeoff_acceleration", ["positive acceleration"]),
    ({**F, "takeoff_acceleration": "11 g"}, "motion.takeoff_acceleration", ["at most 98.07 m/s^2 (10 g)"]),
    ({**F, "landing_deceleration": "2 m/s"}, "motion.landing_deceleration", ["an acceleration", "got a speed"]),
    ({**F, "taxi_acceleration": "0.5 m/s^2"}, "motion.taxi_acceleration", ["not used without motion.taxi_speed"]),
    # altitudes
    ({**F, "cruise_altitude": "0 m"}, "motion.cruise_altitude", ["above the start altitude", "climb"]),
    ({**F, "cruise_altitude": "120 km"}, "motion.cruise_altitude", ["Karman line"]),
    ({**F, "cruise_altitude": "2 m"}, "motion.cruise_altitude", ["a climb long enough for the speed change"]),
    ({**F, "landing_altitude": "11 km"}, "motion.landing_altitude", ["below the cruise altitude (10000 m)"]),
    ({**F, "legs": [{"duration": "1 h", "climb_rate": "-3 m/s"}]}, "motion.legs",
     ["above the landing altitude (0 m)"]),
    # times
    ({**F, "taxi_speed": "10 m/s"}, "motion.taxi_duration", ['missing required key "motion.taxi_duration"']),
    ({**F, "taxi_speed": "10 m/s", "taxi_duration": "30 s"}, "motion.taxi_duration", ["at least", "= 40 s"]),
    ({**F, "taxi_speed": "80 m/s", "taxi_duration": "30 min"}, "motion.taxi_speed", ["below the take-off speed"]),
    ({**F, "cruise_duration": "-1 h"}, "motion.cruise_duration", ["non-negative time"]),
    ({**F, "cruise_duration": "1 h", "to": {"latitude": "55 deg", "longitude": "50 deg"}}, "motion.cruise_duration",
     ["not used with motion.to"]),
    ({**F, "cruise_duration": "1 h", "legs": [{"duration": "1 h"}]}, "motion.cruise_duration",
     ["not used with motion.legs"]),
    # the destination and the legs
    ({**F, "to": {"latitude": "55.5 deg", "longitude": "39 deg"}}, "motion.to",
     ["a destination farther than the flight's other phases", "354.8 km"]),
    ({**F, "to": {"latitude": "55.75 deg", "longitude": "37.62 deg"}}, "motion.to", ["at least 1 m from the start"]),
    ({**F, "to": {"latitude": "-55.75 deg", "longitude": "-142.38 deg"}}, "motion.to", ["antipodal"]),
    ({**F, "to": {"latitude": "55 deg", "longitude": "50 deg"}, "legs": [{"duration": "1 h"}]}, "motion.legs",
     ["not used with motion.to"]),
    ({**F, "legs": []}, "motion.legs", ["motion.legs = []", "straight cruise"]),
    ({"kind": "cruise", "speed": "230 m/s", "cruise_altitude": "10 km"}, "motion.cruise_altitude",
     ['not used with motion.kind = "cruise"', '(only with "flight")']),
]


@pytest.mark.parametrize("motion,key,fragments", BAD, ids=[f"{b[1]}-{i}" for i, b in enumerate(BAD)])
def test_bad_values_name_the_key(motion, key, fragments):
    with pytest.raises(ConfigError) as exc:
        load_scenario({"motion": motion})
    assert exc.value.key == key, str(exc.value)
    for f in fragments:
        assert f in str(exc.value), (f, str(exc.value))


def test_bad_value_exits_2_through_the_cli(tmp_path, capsys):
    cfg = write_file(tmp_path, '[motion]\nkind = "flight"\nlanding_speed = "300 m/s"\n')
    code, _, err = run_cli(["run", str(cfg), "--out", str(tmp_path / "out")], capsys)
    assert code == 2 and "motion.landing_speed" in err and "Traceback" not in err


# -- the commands ---------------------------------------------------------------------------------
@pytest.mark.parametrize("system", ["orthodromic", "geographic"])
def test_default_flight_through_inslab_run(tmp_path, capsys, system):
    cfg = write_file(tmp_path, f'[run]\nstep = "{STEP} s"\n\n[motion]\nkind = "flight"\n\n[system]\nkind = "{system}"\n'
                               '\n[errors]\nazimuth = "5 arcmin"\n')
    out = tmp_path / "out"
    code, stdout, _ = run_cli(["run", str(cfg), "--out", str(out)], capsys)
    assert code == 0 and system in stdout
    with open(out / "timeseries.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    col = {n: np.array([float(r[n]) for r in rows]) for n in ("t_s", "alt_m", "err_east_m")}
    assert col["t_s"][-1] == 6000.0  # the flight lasts 6005.8 s; output every 10 s
    assert col["alt_m"].max() == pytest.approx(10.0e3) and col["alt_m"][-1] == 0.0
    assert np.all(np.isfinite(col["err_east_m"])) and np.abs(col["err_east_m"]).max() > 0.0
    summ = json.loads((out / "summary.json").read_text())
    assert summ["scenario"]["motion"]["kind"] == "flight"
    assert summ["scenario"]["run"]["duration"] == pytest.approx(6005.0 + 5.0 / 6.0)


def test_linear_model_and_covariance_agree_with_direct_modelling():
    """The parking heading H couples into velocity at take-off: dV = V H at the end of the
    roll; the linear error equations and the covariance follow the direct run."""
    from inslab import covariance
    from inslab.errormodel.comparison import compare
    from inslab.errors import ErrorFactors

    H = math.radians(15.0 / 60.0)
    sc = load_scenario({"run": {"step": f"{STEP} s", "output_interval": f"{STEP} s"},
                        "motion": {"kind": "flight", "cruise_altitude": "3 km", "cruise_duration": "2 min"},
                        "errors": {"azimuth": "15 arcmin"}})
    c = compare(sc)
    for q, m in c.metrics().items():
        assert m["linear"] < 1e-2, (q, m)
    cols = c.columns
    k = int(np.searchsorted(cols["t_s"], 75.0 / 2.0))
    dv = math.hypot(cols["err_vn_mps.direct"][k], cols["err_ve_mps.direct"][k])
    assert dv == pytest.approx(75.0 * H, rel=0.01)
    cov = covariance(sc.replace(errors=ErrorFactors()), ErrorFactors(azimuth=H))
    assert cov.method == "rk4"
    std = cov.sigma_columns(["err_east_m"])["err_east_m.std"]
    east = cols["err_east_m.direct"]
    assert std[-1] == pytest.approx(abs(east[-1]), rel=1e-3) and abs(east[-1]) > 100.0
