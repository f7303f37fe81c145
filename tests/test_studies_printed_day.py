"""Task 4 (study ``day``): every number it prints against a value computed here from the physics.

The study is run (quick form: rk4, 5 s step, 24 h parked) at three latitudes — its default
55.75 N, 30 N and 35 S — so a wrong function of the latitude cannot pass by accident at one
of them. The closed forms are written here with the published WGS-84 constants
(tests/_printed.py), not imported from inslab:

* Schuler period 2 pi sqrt(sqrt(M N) / gamma), Foucault period 2 pi / (U |sin phi|), sidereal
  day 2 pi / U (the ``theory`` columns, to round-off);
* the measured periods: the free oscillation z = dN + i dE of an initial velocity error has
  the frequencies U sin phi +- sqrt(nu^2 + U^2 sin^2 phi), so its Schuler period is
  2 pi / sqrt(nu^2 + U^2 sin^2 phi) and its Foucault period 2 pi / (U |sin phi|);
* the error rows: the velocity error's free oscillation of amplitude dV / nu'; a tilt's
  2 R alpha; the 24-hour east error of a drift's component along the Earth's axis
  (x gyro, xi north: eps cos phi; azimuth gyro: eps sin phi), N cos(phi) eps_axis t; the
  y gyro (perpendicular to the axis) bounded;
* and each row equals a run of the direct model with the factor written here in SI.
"""
import math

import numpy as np
import pytest

from inslab.errors import ErrorFactors
from inslab.scenario import StartPoint
from inslab.simulation import simulate
from inslab.studies import STUDIES

from _printed import (ARCMIN, DEG_H, U_EARTH, assert_printed, meridian_radius, normal_gravity, normal_radius)

pytestmark = pytest.mark.slow

LATS = (55.75, 30.0, -35.0)
DAY = 86400.0


def _scenario(lat_deg):
    sc = STUDIES["day"].default_scenario(True)
    st = sc.start
    return sc.replace(start=StartPoint(math.radians(lat_deg), st.longitude, st.track, st.altitude))


@pytest.fixture(scope="module")
def day_runs(tmp_path_factory):
    cache = {}

    def get(lat_deg):
        if lat_deg not in cache:
            out = tmp_path_factory.mktemp(f"day_{lat_deg:g}")
            base = None if lat_deg == 55.75 else _scenario(lat_deg)
            cache[lat_deg] = STUDIES["day"].run(base, out, quick=True)
        return cache[lat_deg]

    return get


def _theory(lat_deg):
    phi = math.radians(lat_deg)
    r = math.sqrt(meridian_radius(phi) * normal_radius(phi))
    g = normal_gravity(phi)
    nu = math.sqrt(g / r)
    us = U_EARTH * abs(math.sin(phi))
    return {"phi": phi, "r": r, "g": g, "nu": nu, "us": us,
            "schuler_h": 2 * math.pi / nu / 3600.0, "foucault_h": 2 * math.pi / us / 3600.0,
            "earth_h": 2 * math.pi / U_EARTH / 3600.0,
            # the measured free oscillation: nu' = sqrt(nu^2 + U^2 sin^2 phi)
            "schuler_coupled_h": 2 * math.pi / math.sqrt(nu * nu + us * us) / 3600.0}


@pytest.mark.parametrize("lat_deg", LATS)
def test_day_theory_periods_at_two_latitudes(day_runs, lat_deg):
    """The ``theory`` columns are the closed forms (round-off: the same formula, own constants)."""
    res = day_runs(lat_deg)
    th = _theory(lat_deg)
    p = res.tables["day_periods"]
    assert p["theory_h"][0] == pytest.approx(th["schuler_h"], rel=1e-9)
    assert p["theory_h"][1] == pytest.approx(th["foucault_h"], rel=1e-9)
    assert p["theory_h"][2] == pytest.approx(th["earth_h"], rel=1e-9)
    for i in range(3):
        assert p["theory_min"][i] == pytest.approx(60.0 * p["theory_h"][i], rel=1e-12)
    assert res.data["schuler_radius_m"] == pytest.approx(th["r"], rel=1e-9)
    assert res.data["gravity_mps2"] == pytest.approx(th["g"], rel=1e-9)


@pytest.mark.parametrize("lat_deg", LATS)
def test_day_measured_periods_are_the_coupled_free_oscillation(day_runs, lat_deg):
    """The measured periods against the frequencies of the free oscillation. Tolerances: the
    ellipsoid's two Schuler frequencies (sqrt(g/M) and sqrt(g/N) differ by up to 0.35 %: a beat
    the fit of one pair absorbs, measured <= 0.01 % in the period) -> 0.05 %; the Foucault
    rate U sin phi from the sum of the two fitted frequencies, where that anisotropy
    (~3e-6 rad/s) enters at second order (measured <= 2.2e-8 rad/s, at 30 deg, where the
    Foucault period is twice the run) -> 7e-8 rad/s = 0.1 % of U; the Earth period from 24 h
    of the y-drift run -> 0.05 %."""
    res = day_runs(lat_deg)
    th = _theory(lat_deg)
    p = res.tables["day_periods"]
    assert p["measured_h"][0] == pytest.approx(th["schuler_coupled_h"], rel=5e-4)
    us_measured = 2 * math.pi / (p["measured_h"][1] * 3600.0)
    assert us_measured == pytest.approx(th["us"], abs=1e-3 * U_EARTH)
    assert p["measured_h"][2] == pytest.approx(th["earth_h"], rel=5e-4)
    for i in range(3):
        assert p["measured_min"][i] == pytest.approx(60.0 * p["measured_h"][i], rel=1e-12)
        assert p["rel_diff"][i] == pytest.approx(p["measured_h"][i] / p["theory_h"][i] - 1.0, abs=1e-12)


@pytest.mark.parametrize("lat_deg", LATS)
def test_day_conclusions_print_the_closed_forms(day_runs, lat_deg):
    res = day_runs(lat_deg)
    th = _theory(lat_deg)
    p = res.tables["day_periods"]
    cs = res.conclusions_en
    assert_printed(cs, p["measured_min"][0], "min", "measured Schuler")
    assert_printed(cs, 60 * th["schuler_h"], "min", "2 pi sqrt(R/g)")
    assert_printed(cs, th["r"] / 1e3, "km", "R = sqrt(MN)")
    assert_printed(cs, th["g"], "m/s²", "g")
    assert_printed(cs, 100 * p["rel_diff"][0], "%", "Schuler difference")
    # the prediction of the Foucault coupling, 1/sqrt(1 + (U sin phi / nu)^2) - 1
    coupled = 100 * (1 / math.sqrt(1 + (th["us"] / th["nu"]) ** 2) - 1)
    assert_printed(cs, coupled, "%", "Foucault coupling of the Schuler period")
    assert_printed(cs, th["foucault_h"], "h", "2 pi / (U sin phi)")
    assert_printed(cs, p["measured_h"][1], "h", "measured Foucault")
    assert_printed(cs, 100 * p["rel_diff"][1], "%", "Foucault difference")
    # the plane turns by 360 deg per Foucault period: 360 * 24 h / T_F within one day
    assert_printed(cs, 360 * 24 / p["measured_h"][1], "°", "turn per day")
    assert 360 * 24 / p["measured_h"][1] == pytest.approx(math.degrees(th["us"] * DAY), rel=1e-3)
    assert f"φ = {lat_deg:.2f}°" in cs[1]
    assert_printed(cs, th["earth_h"], "h", "sidereal day")
    assert_printed(cs, p["measured_h"][2], "h", "measured Earth period")
    assert_printed(cs, 100 * p["rel_diff"][2], "%", "Earth period difference")


def _row(rows, prefix):
    return next(i for i, r in enumerate(rows["run"]) if r.startswith(prefix))


@pytest.mark.parametrize("lat_deg", LATS)
def test_day_error_rows_against_closed_forms(day_runs, lat_deg):
    res = day_runs(lat_deg)
    th = _theory(lat_deg)
    rows = res.tables["day_errors"]
    phi = th["phi"]
    nu_p = math.sqrt(th["nu"] ** 2 + th["us"] ** 2)
    # velocity 0.1 m/s north: |z| = (dV / nu') |sin nu' t|, its plane turning at U sin phi; the
    # peak of each component is dV / nu' where the plane points along it (within the day at
    # these latitudes: the plane turns by >= 180 deg); sampled every 60 s (cos(nu' 30 s):
    # 7e-4) and the ellipsoid's two Schuler rates (0.4 %) -> 1 %. At the equator there
    # would be no east component.
    iv = _row(rows, "velocity")
    assert rows["peak_north_km"][iv] * 1e3 == pytest.approx(0.1 / nu_p, rel=0.01)
    assert rows["peak_east_km"][iv] * 1e3 == pytest.approx(0.1 / nu_p, rel=0.01)
    # a tilt of 1': the Schuler oscillation R alpha (1 - cos nu t) peaks at 2 R alpha; the
    # Earth-rate terms of relative size U / nu (6 %) add and subtract over the day (measured
    # -1.3 %) -> 4 %
    for prefix in ("tilt α_x", "tilt α_y"):
        i = _row(rows, prefix)
        peak = max(rows["peak_north_km"][i], rows["peak_east_km"][i]) * 1e3
        assert peak == pytest.approx(2 * th["r"] * ARCMIN, rel=0.04), prefix
    # drifts: the component along the Earth's axis turns psi about the axis without end, a
    # longitude error eps_axis t, i.e. an east error N cos(phi) eps_axis t at 24 h; the rest
    # is bounded (the 24-hour terms, back near zero after one sidereal day + 4 min, and the
    # Schuler oscillation R eps / nu: 0.25 km for 0.01 deg/h) -> 0.5 km for the x gyro;
    # 1 % + 0.5 km for the azimuth gyro (0.05 deg/h: 5 x the bounded terms)
    n_r = normal_radius(phi)
    ix = _row(rows, "x gyro")
    e24 = n_r * math.cos(phi) * (0.01 * DEG_H * math.cos(phi)) * DAY
    assert abs(rows["east_24h_km"][ix] * 1e3) == pytest.approx(e24, abs=500.0)
    iz = _row(rows, "azimuth gyro")
    e24z = n_r * math.cos(phi) * (0.05 * DEG_H * abs(math.sin(phi))) * DAY
    assert abs(rows["east_24h_km"][iz] * 1e3) == pytest.approx(e24z, abs=0.01 * e24z + 500.0)
    # the y gyro (xi north: eta west) is perpendicular to the axis: bounded, < 0.5 km at 24 h
    iy = _row(rows, "y gyro")
    assert math.hypot(rows["north_24h_km"][iy], rows["east_24h_km"][iy]) < 0.5
    # the azimuth gyro's conclusion: its largest error and its error at 24 h
    cs = res.conclusions_en
    assert_printed(cs, max(rows["peak_north_km"][ix], rows["peak_east_km"][ix]), "km", "x drift peak")
    assert_printed(cs, max(rows["peak_north_km"][iz], rows["peak_east_km"][iz]), "km", "azimuth drift peak")
    assert_printed(cs, math.hypot(rows["north_24h_km"][iz], rows["east_24h_km"][iz]), "km", "azimuth drift at 24 h")


#: each row's factor written here in SI from its label
HAND = {
    "x gyro": ErrorFactors(gyro_drift=(0.01 * DEG_H, 0.0, 0.0)),
    "y gyro": ErrorFactors(gyro_drift=(0.0, 0.01 * DEG_H, 0.0)),
    "azimuth gyro": ErrorFactors(gyro_drift=(0.0, 0.0, 0.05 * DEG_H)),
    "tilt α_x": ErrorFactors(tilt=(ARCMIN, 0.0)),
    "tilt α_y": ErrorFactors(tilt=(0.0, ARCMIN)),
    "azimuth α_z": ErrorFactors(azimuth=5 * ARCMIN),
    "velocity": ErrorFactors(velocity=(0.1, 0.0)),
}


@pytest.mark.parametrize("lat_deg", [55.75, -35.0])
def test_day_error_rows_equal_runs_of_the_direct_model(day_runs, lat_deg):
    """Every cell of ``day_errors`` from a run with the factor its label names, given here in
    SI (to round-off: the same run), and the closed forms' differences recomputed from
    :func:`inslab.errormodel.closed_forms.closed_form` (itself checked against the matrix
    exponential in tests/test_closed_forms_independent.py)."""
    from inslab.errormodel.closed_forms import closed_form

    res = day_runs(lat_deg)
    rows = res.tables["day_errors"]
    sc0 = _scenario(lat_deg)
    assert len(rows["run"]) == len(HAND)
    for prefix, err in HAND.items():
        i = _row(rows, prefix)
        sc = sc0.replace(errors=err)
        r = simulate(sc)
        n, e = np.asarray(r["err_north_m"]), np.asarray(r["err_east_m"])
        assert rows["peak_north_km"][i] == pytest.approx(np.max(np.abs(n)) / 1e3, rel=1e-9, abs=1e-12)
        assert rows["peak_east_km"][i] == pytest.approx(np.max(np.abs(e)) / 1e3, rel=1e-9, abs=1e-12)
        assert rows["north_24h_km"][i] == pytest.approx(n[-1] / 1e3, rel=1e-9, abs=1e-12)
        assert rows["east_24h_km"][i] == pytest.approx(e[-1] / 1e3, rel=1e-9, abs=1e-12)
        for kind in ("foucault", "earth_rate"):
            try:
                cf = closed_form(sc, kind)
            except Exception:
                cf = None
            if cf is None:
                assert math.isnan(rows[f"{kind}_rel_diff"][i]), (prefix, kind)
                continue
            want = max(float(np.max(np.abs(np.asarray(cf.columns[q]) - r[q]))) / float(np.max(np.abs(r[q])))
                       for q in ("err_north_m", "err_east_m"))
            assert rows[f"{kind}_rel_diff"][i] == pytest.approx(want, rel=1e-9), (prefix, kind)
    # the range of the closed forms' differences is printed in %
    cs = res.conclusions_en
    fo = [v for v in rows["foucault_rel_diff"] if math.isfinite(v)]
    er = [v for v in rows["earth_rate_rel_diff"] if math.isfinite(v)]
    for v in (min(fo), max(fo), min(er), max(er)):
        assert_printed(cs, 100 * v, "%", "closed form against direct")
