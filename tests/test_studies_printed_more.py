"""Issue 29, the printed cells that were still without an independent check: the ``factors``
study's speed error at 1 h, tilt and 24-h heading columns and its cruise rows (factors 10-13),
and the ``sphere`` study's per-case north and east errors.

Independent values:

* a run of :func:`inslab.simulate` on a scenario written here as a TOML-like dict with units
  (the factor at the manual's magnitude in its own unit, the cruise's legs written out from
  the study's description, the computer's sphere radius from the published WGS-84 constants of
  ``tests/_printed.py``), at HALF the study's step, the column read at the printed time: the
  table must agree to the integration error (measured, below) — a wrong row, column, time,
  unit or factor in the study shows;
* closed forms of the parked free oscillation, at 55.75 N and 30 N: |delta v|(1 h) of a tilt
  sqrt(2) g alpha / nu |sin nu t|, of a velocity error 0.1 sqrt(2) |cos nu t|, of a bias
  sqrt(2) (a / nu) |sin nu t|; the largest tilt of a 1' tilt on both axes sqrt(2) x 1' (the
  Foucault turn takes the Schuler oscillation of both axes onto one within the day) and of a
  bias a on both axes (1 + sqrt(2)) a / g (the constant -a/g plus the turned oscillation);
* an invariant: along the equator towards E the error stays on the equator (north error 0).
"""
import math

import numpy as np
import pytest

import inslab

from _printed import quick_study_runs, A_WGS84, ARCMIN, F_WGS84, G_N, meridian_radius, normal_gravity, normal_radius

pytestmark = pytest.mark.slow
HOUR = 3600.0
S2 = math.sqrt(2.0)

#: the factors of task 1 at the manual's magnitudes, written in their units (docs/config.md)
FACTOR_ERRORS = {
    "1": {"tilt": ["1 arcmin", "1 arcmin"]},
    "2": {"azimuth": "5 arcmin"},
    "2b": {"track_input": "5 arcmin"},
    "3": {"velocity": ["0.1 m/s", "0.1 m/s"]},
    "4": {"position": ["1 arcmin", "1 arcmin"]},
    "5": {"gyro_drift": ["0.01 deg/h", "0.01 deg/h", "0 deg/h"]},
    "6": {"gyro_drift": ["0 deg/h", "0 deg/h", "0.05 deg/h"]},
    "7": {"accel_bias": ["100 ug", "100 ug"]},
    "8": {"integrator1_offset": ["100 ug", "100 ug"]},
    "9": {"integrator2_offset": ["0.01 deg/h", "0.01 deg/h"]},
    "10": {"accel_scale": ["100 ppm", "100 ppm"]},
    "11": {"integrator1_gain": ["100 ppm", "100 ppm"]},
    "12": {"integrator2_gain": ["100 ppm", "100 ppm"]},
    "13": {"correction_gain": ["100 ppm", "100 ppm", "100 ppm"]},
}
CRUISE = ("10", "11", "12", "13")


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    return quick_study_runs(tmp_path_factory)


def _cruise_legs(hours):
    """The study's cruise: 30 min straight, 90 deg right in 5 min slowing to 200 m/s, 30 min
    straight, 90 deg left in 5 min back to 250 m/s, ... until the horizon."""
    legs, t, k = [], 0.0, 0
    while t < hours * HOUR:
        right = k % 2 == 0
        legs.append({"duration": "1800 s"})
        legs.append({"duration": "300 s", "turn": "90 deg" if right else "-90 deg",
                     "speed": "200 m/s" if right else "250 m/s"})
        t += 2100.0
        k += 1
    return legs


def _factor_run(lat_deg, number):
    """A direct run of factor ``number`` alone over 24 h (rk4, step 2.5 s = half the quick
    study's, output 120 s), parked at (lat, 37.62 E) track 0, or (10-13) on the cruise with
    turns from 55.75 N 37.62 E, track 45 deg, 10 km, 250 m/s."""
    run = {"duration": "24 h", "step": "2.5 s", "output_interval": "120 s", "integrator": "rk4"}
    if number in CRUISE:
        start = {"latitude": "55.75 deg", "longitude": "37.62 deg", "track": "45 deg", "altitude": "10000 m"}
        motion = {"kind": "legs", "initial_speed": "250 m/s", "legs": _cruise_legs(24.0)}
    else:
        start = {"latitude": f"{lat_deg} deg", "longitude": "37.62 deg", "track": "0 deg"}
        motion = {"kind": "parked"}
    r = inslab.simulate(inslab.load_scenario({"run": run, "start": start, "motion": motion,
                                              "errors": FACTOR_ERRORS[number]}))
    return r.t_s, r.columns


def _cells(t, c):
    """The table's columns computed here from a run's columns (1 h: the sample at 3600 s)."""
    k1 = int(np.flatnonzero(np.isclose(t, HOUR))[0])
    rad = np.hypot(c["err_north_m"], c["err_east_m"])
    spd = np.hypot(c["err_vn_mps"], c["err_ve_mps"])
    tilt = np.maximum(np.abs(c["alpha_x_arcmin"]), np.abs(c["alpha_y_arcmin"]))
    head = np.asarray(c["err_track_arcmin"]) + np.asarray(c["alpha_z_arcmin"])
    return {"radial_1h_km": rad[k1] / 1e3, "radial_24h_km": rad[-1] / 1e3, "radial_max_km": rad.max() / 1e3,
            "speed_1h_mps": spd[k1], "speed_max_mps": spd.max(), "tilt_max_arcmin": tilt.max(),
            "heading_24h_arcmin": head[-1]}


#: agreement of the table (step 5 s) with the run at 2.5 s: rk4's error (nu h)^4 ~ 1e-9 of the
#: Schuler terms, the cruise's turns sampled at the step: measured <= 3e-8 relative, <= 3e-10 in
#: the cells' units, at 55.75 N; tolerance 1e-5 relative plus an absolute floor per unit (1 cm,
#: 1e-5 m/s, 1e-5') for the cells near zero
TOL_REL = 1e-5
TOL_ABS = {"km": 1e-5, "mps": 1e-5, "arcmin": 1e-5}


@pytest.fixture(scope="module")
def hand_runs():
    cache = {}

    def get(lat_deg, number):
        key = (None if number in CRUISE else lat_deg, number)
        if key not in cache:
            cache[key] = _cells(*_factor_run(lat_deg, number))
        return cache[key]

    return get


@pytest.mark.parametrize("lat_deg", [None, 30.0])
def test_factor_speed_tilt_heading_and_cruise_cells_equal_hand_runs(study, hand_runs, lat_deg):
    """Every cell of speed_1h, speed_max, tilt_max, heading_24h of every factor, and every cell
    of the cruise rows 10-13, against a direct run with the factor written here."""
    res = study("factors", lat_deg)
    t = res.tables["factors_errors"]
    lat = 55.75 if lat_deg is None else lat_deg
    cols = ["speed_1h_mps", "speed_max_mps", "tilt_max_arcmin", "heading_24h_arcmin"]
    allc = cols + ["radial_1h_km", "radial_24h_km", "radial_max_km"]
    for i, n in enumerate(t["number"]):
        want = hand_runs(lat, n)
        for q in (allc if n in CRUISE else cols):
            tol = TOL_ABS[q.rsplit("_", 1)[1]]
            assert t[q][i] == pytest.approx(want[q], rel=TOL_REL, abs=tol), (n, q)
        assert (t["motion"][i] == "cruise with turns") == (n in CRUISE), n
    m = res.tables["factors_motion"]
    for j, n in enumerate(m["number"]):
        assert m["radial_max_cruise_km"][j] == pytest.approx(hand_runs(lat, n)["radial_max_km"], rel=TOL_REL,
                                                             abs=1e-5), n


@pytest.mark.parametrize("lat_deg", [None, 30.0])
def test_factor_speed_and_tilt_cells_against_closed_forms(study, lat_deg):
    res = study("factors", lat_deg)
    t = res.tables["factors_errors"]
    row = {n: i for i, n in enumerate(t["number"])}
    phi = math.radians(55.75 if lat_deg is None else lat_deg)
    g = normal_gravity(phi)
    nu = math.sqrt(g / math.sqrt(meridian_radius(phi) * normal_radius(phi)))
    s = abs(math.sin(nu * HOUR))
    a = 1e-4 * G_N
    # |delta v| is the magnitude of the horizontal oscillation: the Foucault turn does not change
    # it; the Earth-rate terms of relative size U/nu and the ellipsoid's two Schuler rates (0.4 %)
    # leave <= 0.6 % (measured at 55.75 N) -> 2 %
    assert t["speed_1h_mps"][row["1"]] == pytest.approx(S2 * g * ARCMIN / nu * s, rel=0.02)
    for n in ("7", "8"):
        assert t["speed_1h_mps"][row[n]] == pytest.approx(S2 * a / nu * s, rel=0.02), n
    # the velocity error at 1 h, near a zero of cos nu t: the two Schuler rates' 0.4 % of nu t
    # (4.5 rad) is 0.02 rad of phase, 0.1 sqrt(2) x 0.02 = 3 mm/s
    assert t["speed_1h_mps"][row["3"]] == pytest.approx(S2 * 0.1 * abs(math.cos(nu * HOUR)), abs=3e-3)
    # the tilt's largest: sampled every 120 s (cos(nu 60 s) = 0.997) -> 1 %
    assert t["tilt_max_arcmin"][row["1"]] == pytest.approx(S2, rel=0.01)
    for n in ("7", "8"):
        assert t["tilt_max_arcmin"][row[n]] == pytest.approx((1 + S2) * a / g / ARCMIN, rel=0.01), n


# -- task 3: the sphere study's per-case north and east errors ---------------------------------
#: (latitude [deg], motion, radius) of the cases run here: every motion and radius at 45 deg, and
#: one case of each radius at 0 and 70 deg
SPHERE_CASES = ([(45.0, m, r) for m in ("N", "E", "NE") for r in ("R1", "a", "sqrt(MN)")]
                + [(0.0, "N", "R1"), (0.0, "NE", "sqrt(MN)"), (70.0, "E", "a"), (70.0, "NE", "sqrt(MN)"),
                   (70.0, "N", "R1")])
TRACKS = {"N": 0.0, "E": 90.0, "NE": 45.0}


def _sphere_radius(name, lat):
    b = A_WGS84 * (1 - F_WGS84)
    return {"R1": (2 * A_WGS84 + b) / 3, "a": A_WGS84,
            "sqrt(MN)": math.sqrt(meridian_radius(lat) * normal_radius(lat))}[name]


def test_sphere_north_east_cells_equal_hand_runs(study):
    res = study("sphere")
    t = res.tables["sphere_cases"]
    idx = {(t["latitude_deg"][i], t["motion"][i], t["radius"][i]): i for i in range(len(t["motion"]))}
    for lat, mname, rname in SPHERE_CASES:
        rr = _sphere_radius(rname, math.radians(lat))
        sc = inslab.load_scenario({
            "run": {"duration": "1 h", "step": "0.25 s", "output_interval": "30 s", "integrator": "rectangle"},
            "start": {"latitude": f"{lat} deg", "longitude": "37.62 deg", "track": f"{TRACKS[mname]} deg"},
            "motion": {"kind": "cruise", "speed": "250 m/s"},
            "model": {"earth": "sphere", "sphere_radius": f"{rr!r} m"}})
        r = inslab.simulate(sc)
        k = int(np.flatnonzero(np.isclose(r.t_s, HOUR))[0])
        i = idx[(lat, mname, rname)]
        # the study's step 0.5 s against 0.25 s (rectangle scheme, first order in the step):
        # measured <= 0.76 m, 0.07 % of the case's largest error; tolerance 0.2 % of it + 0.2 m
        tol = 0.002 * t["radial_max_m"][i] + 0.2
        assert t["err_north_1h_m"][i] == pytest.approx(r.columns["err_north_m"][k], abs=tol), (lat, mname, rname)
        assert t["err_east_1h_m"][i] == pytest.approx(r.columns["err_east_m"][k], abs=tol), (lat, mname, rname)
    for i in range(len(t["motion"])):
        if t["motion"][i] == "parked":
            # parked the computer's sphere cancels exactly (V~/R~ = U u whatever R~)
            assert abs(t["err_north_1h_m"][i]) < 1e-6 and abs(t["err_east_1h_m"][i]) < 1e-6
        elif t["latitude_deg"][i] == 0.0 and t["motion"][i] == "E":
            # along the equator the motion is symmetric about it: no north error at all
            assert abs(t["err_north_1h_m"][i]) < 1e-3, t["radius"][i]
            if t["radius"][i] != "a":
                assert abs(t["err_east_1h_m"][i]) > 10.0
