"""Task 1 (study ``factors``) and tasks 8-9 (study ``refined``): the printed numbers against
closed forms written here and against fits recomputed here with NumPy.

Factors parked (track 0: xi north, eta west), each at the manual's magnitude on every component,
24 h, at the default 55.75 N and at 30 N; nu = sqrt(g / sqrt(MN)), nu' = sqrt(nu^2 + U^2 sin^2 phi):

* 3, velocity 0.1 m/s on both axes: speed error 0.1 sqrt(2) at t = 0, the free oscillation's
  peak 0.1 sqrt(2) / nu';
* 1, tilts 1' on both axes: R alpha sqrt(2) (1 - cos nu t): after 1 h and its peak 2 R alpha sqrt(2);
* 7 and 8, a constant 1e-4 g on both axes at the velocity integrator's input: peak
  2 a sqrt(2) / nu^2;
* 5, 6, 13: a drift's component along the Earth's axis turns psi about it without end: east
  error N cos(phi) eps_axis t at 24 h (5: the x gyro, north: eps cos phi; 6: the azimuth gyro,
  eps sin phi; 13: the correction gain k on the torquing commands U (cos phi, 0, sin phi) is
  a drift k U along the axis);
* 10, 11, 12 parked: nothing (their inputs are zero at rest).
"""
import math

import numpy as np
import pytest


from _printed import quick_study_runs, ARCMIN, DEG_H, G_N, U_EARTH, assert_number_in, assert_printed, meridian_radius, \
    normal_gravity, normal_radius

pytestmark = pytest.mark.slow
DAY = 86400.0


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    return quick_study_runs(tmp_path_factory)


@pytest.mark.parametrize("lat_deg", [None, 30.0])
def test_factor_cells_against_closed_forms(study, lat_deg):
    res = study("factors", lat_deg)
    t = res.tables["factors_errors"]
    phi = math.radians(55.75 if lat_deg is None else lat_deg)
    g = normal_gravity(phi)
    r = math.sqrt(meridian_radius(phi) * normal_radius(phi))
    n_r = normal_radius(phi)
    nu = math.sqrt(g / r)
    nu_p = math.sqrt(nu * nu + (U_EARTH * math.sin(phi)) ** 2)
    row = {n: i for i, n in enumerate(t["number"])}
    s2 = math.sqrt(2.0)
    # 3: the free oscillation; sampled every 120 s (cos(nu' 60 s): 3e-3) and the ellipsoid's two
    # Schuler rates (0.4 %) -> 1 %
    i = row["3"]
    assert t["speed_max_mps"][i] == pytest.approx(0.1 * s2, rel=1e-9)
    assert t["radial_max_km"][i] * 1e3 == pytest.approx(0.1 * s2 / nu_p, rel=0.01)
    # 1: Schuler with the Earth-rate terms of relative size U / nu (measured <= 1 %) -> 3 %
    i = row["1"]
    assert t["radial_1h_km"][i] * 1e3 == pytest.approx(r * ARCMIN * s2 * (1 - math.cos(nu * 3600.0)), rel=0.03)
    assert t["radial_max_km"][i] * 1e3 == pytest.approx(2 * r * ARCMIN * s2, rel=0.03)
    # 7, 8: the bias's peak (as the tilt's) -> 3 %
    a = 1e-4 * G_N
    for n in ("7", "8"):
        assert t["radial_max_km"][row[n]] * 1e3 == pytest.approx(2 * a * s2 / nu ** 2, rel=0.03), n
    # 5, 6 at 24 h: bounded terms ~ R eps / nu (Schuler, 0.25 km at 0.01 deg/h) and the 24-hour
    # terms back to ~0 after a sidereal day + 4 min (R eps / U x 0.0175 rad: 0.07 km) -> 0.5 km;
    # 6 is 5 x the drift: 1 % + 0.5 km
    e5 = n_r * math.cos(phi) * (0.01 * DEG_H * math.cos(phi)) * DAY
    assert t["radial_24h_km"][row["5"]] * 1e3 == pytest.approx(e5, abs=500.0)
    e6 = n_r * math.cos(phi) * (0.05 * DEG_H * math.sin(phi)) * DAY
    assert t["radial_24h_km"][row["6"]] * 1e3 == pytest.approx(e6, abs=0.01 * e6 + 500.0)
    # 13 parked: the drift k U along the axis, k = 100 ppm, at 24 h (the largest: it grows);
    # bounded terms R k ~ 0.64 km x 0.0175 and R k U / nu = 37 m -> 0.2 km
    m = res.tables["factors_motion"]
    j = m["number"].index("13")
    e13 = n_r * math.cos(phi) * 1e-4 * U_EARTH * DAY
    assert m["radial_max_parked_km"][j] * 1e3 == pytest.approx(e13, abs=200.0)
    for n in ("10", "11", "12"):
        assert m["radial_max_parked_km"][m["number"].index(n)] < 1e-9, n
    assert m["radial_max_cruise_km"] == [t["radial_max_km"][row[n]] for n in m["number"]]
    # 2b parked: an error of the track given to the computer is at rest nearly an azimuth error of
    # the same size (measured 2e-7 relative at 55.75 N, 2e-3 at 30 N) -> 1 %
    assert t["radial_max_km"][row["2b"]] == pytest.approx(t["radial_max_km"][row["2"]], rel=0.01)


@pytest.mark.parametrize("lat_deg", [None, 30.0])
def test_factor_conclusions_print_the_table(study, lat_deg):
    res = study("factors", lat_deg)
    t = res.tables["factors_errors"]
    cs = res.conclusions_en
    i1 = int(np.argmax(t["radial_1h_km"]))
    i24 = int(np.argmax(t["radial_24h_km"]))
    imin = int(np.argmin(t["radial_max_km"]))
    assert f"factor {t['number'][i1]} " in cs[0] and f"factor {t['number'][i24]} " in cs[0]
    assert_printed(cs, t["radial_1h_km"][i1], "km", "largest 1-h error")
    assert_printed(cs, t["radial_24h_km"][i24], "km", "largest 24-h error")
    assert_printed(cs, 1e3 * t["radial_max_km"][imin], "m", "smallest error")
    # growing: largest error > 3 x the 1-h error
    grow = [n for n, mx, h1 in zip(t["number"], t["radial_max_km"], t["radial_1h_km"]) if mx > 3 * h1]
    assert "factors " + ", ".join(grow) + ";" in cs[1]
    m = res.tables["factors_motion"]
    assert_printed(cs, 1e3 * m["radial_max_parked_km"][m["number"].index("13")], "m", "gain 13 parked")
    assert_printed(cs, t["radial_max_km"][t["number"].index("7")], "km", "bias peak")
    assert_printed(cs, res.data["accel_bias_vs_integrator1_offset_max_diff_m"], "m", "7 vs 8")
    lin = [v for v in t["linear_rel_diff"] if math.isfinite(v)]
    assert_printed(cs, 100 * max(lin), "%", "linear largest")
    assert_printed(cs, 100 * float(np.median(lin)), "%", "linear median")
    clo = [v for v in t["closed_rel_diff"] if math.isfinite(v)]
    assert_printed(cs, 100 * min(clo), "%", "closed smallest")
    assert_printed(cs, 100 * max(clo), "%", "closed largest")


def test_refined_fits_recomputed_with_numpy(study):
    """The log-log slopes, the magnitudes where the linear equations reach 1 % and 10 % and the
    refined equations' gain, recomputed here from the table with numpy.polyfit."""
    res = study("refined")
    t = res.tables["refined_magnitudes"]
    cs = res.conclusions_en
    mag = np.asarray(t["magnitude"])
    lin = np.asarray(t["linear_rel_diff"])
    ref = np.asarray(t["refined_rel_diff"])
    slope, icpt = np.polyfit(np.log(mag), np.log(lin), 1)
    assert res.data["loglog_slope"] == pytest.approx(slope, rel=1e-9)
    # second-order terms dropped: the relative difference grows as the magnitude (slope ~1)
    assert 0.8 < slope < 1.2
    assert_number_in(cs[1], slope, "linear slope")
    for level in (0.01, 0.1):
        at = math.exp((math.log(level) - icpt) / slope)
        assert_number_in(cs[1], at, f"magnitude where the difference reaches {level}")
    for m, v in zip(mag, lin):
        assert_printed(cs, 100 * v, "%", f"linear at {m}")
    k = int(np.argmax(mag))
    assert_printed(cs, 100 * ref[k], "%", "refined at the largest magnitude")
    assert_number_in(cs[2], lin[k] / ref[k], "how many times better")
    slope2 = np.polyfit(np.log(mag), np.log(ref), 1)[0]
    # third order left: slope ~2
    assert 1.7 < slope2 < 2.3
    assert_number_in(cs[3], slope2, "refined slope")
    # the linear peak is the linear response: proportional to the magnitude (to round-off)
    np.testing.assert_allclose(np.asarray(t["peak_linear_km"]) / mag, t["peak_linear_km"][0] / mag[0], rtol=1e-6)
    # the difference of the peaks is at most the largest difference of the series
    assert np.all(np.abs(np.asarray(t["peak_direct_km"]) - t["peak_linear_km"]) <= lin * np.asarray(t["peak_direct_km"])
                  * (1 + 1e-9))
