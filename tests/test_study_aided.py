"""The study ``aided`` (src/inslab/studies/aided.py, docs/aiding.md "The study `aided`").

Independent checks: the free growth from the closed-form Schuler solution of a constant
accelerometer bias; the aided radial 2DRMS before each fix bounded by the fix sigma plus that
closed-form growth over one interval; the 2 sigma right after a fix not above 2 x the fix sigma;
the outage limit re-checked by filter runs at 0.9x and 1.1x of it (inside / outside 802M); the
1 s Doppler applied on a coarser grid against a true 1 s grid; the report's default list.
"""
from __future__ import annotations

import csv
import json
import math
import time

import numpy as np
import pytest

from inslab.errormodel.models import ROWS
from inslab.simulation import true_earth
from inslab.studies import STUDIES, report_studies
from inslab.studies import _common as C
from inslab.studies import aided as A

G0 = 9.80665  # m/s^2, 1 g of "ug"


def _schuler(sc):
    """nu [rad/s] from the normal gravity and the mean radius sqrt(M N) at the start."""
    ell = true_earth(sc)
    lat = sc.start.latitude
    g = float(ell.normal_gravity(lat, sc.start.altitude))
    r = math.sqrt(float(ell.prime_vertical_radius(lat)) * float(ell.meridian_radius(lat)))
    return math.sqrt(g / r)


def _parked():
    return C.parked(55.75, 37.62, 0.0, hours=2.0, step=1.0, out=60.0, integrator="rk4")


def _bias_growth(b, nu, t):
    """Radial 2DRMS of a constant bias of 1 sigma b [m/s^2] per axis, free from zero:
    2 sqrt(2) b / nu^2 (1 - cos nu t) [m] (the Schuler solution)."""
    return 2.0 * math.sqrt(2.0) * b / nu ** 2 * (1.0 - np.cos(nu * np.asarray(t)))


def test_free_growth_is_the_closed_form_schuler_solution():
    """Parked, only a 50 ug accelerometer bias (1 sigma per axis): the study's free radial 2DRMS
    is 2 sqrt(2) b / nu^2 (1 - cos nu t) within 1 % over the first hour, the scale of a fix
    interval (the Earth-rate cross-coupling perturbs at order (U sin phi / nu)^2 = 0.3 %; the
    radius sqrt(M N) vs M or N: 0.3 %; it accumulates later: 15 % of the peak after a Schuler
    period, so the check stops at 1 h)."""
    sc = _parked()
    ev = A.Evaluator(sc, budget={"accel_bias": "50 ug"}, estimate=["accel_bias"])
    cv = ev.curves(A.Case("free"))
    w = (cv["t"] > 0) & (cv["t"] <= 3600.0)
    cf = _bias_growth(50e-6 * G0, _schuler(sc), cv["t"][w])
    err = np.abs(cv["coordinates"][w] / cf - 1.0)
    print(f"free bias growth over 1 h: largest relative deviation {err.max():.2%}")
    assert err.max() < 0.01, err.max()


def test_before_each_fix_bounded_by_fix_sigma_plus_one_interval_of_free_growth():
    """Parked, bias only, fixes every 10 min at sigma 50 m: before every fix after the first hour
    (once the filter has the velocity and the bias) the radial 2DRMS is at most the fix's 2DRMS 2 sqrt(2) sigma plus the closed-form free growth over one interval
    (the bias estimate can only reduce the growth); the first interval is free (its value one
    step before the fix is the closed form at 9 min); the growth over 10 min is 1.7x the fix's 2DRMS."""
    sc = _parked()
    case = A.Case("position_fix", 600.0, 50.0)
    ev = A.Evaluator(sc, budget={"accel_bias": "50 ug"}, estimate=["accel_bias"])
    track, sl, cov = ev.covariance(case)
    r = 2.0 * np.sqrt(cov.out_var[:, ROWS.index("err_north_m")] + cov.out_var[:, ROWS.index("err_east_m")])
    fix = np.flatnonzero(sl[0].active)
    assert fix.size == 12
    growth = float(_bias_growth(50e-6 * G0, _schuler(sc), 600.0))
    bound = 2.0 * math.sqrt(2.0) * 50.0 + growth
    before = r[fix - 1][fix >= 60]           # after the first hour: velocity and bias estimated
    print(f"before fixes (1-2 h): max {before.max():.0f} m, bound {bound:.0f} m (growth {growth:.0f} m)")
    assert np.all(before <= bound), (before.max(), bound)
    assert r[fix[0] - 1] > 0.98 * float(_bias_growth(50e-6 * G0, _schuler(sc), 540.0))   # first interval: free
    assert growth > 1.5 * 2.0 * math.sqrt(2.0) * 50.0


@pytest.mark.parametrize("interval,sigma", [(600.0, 50.0), (300.0, 500.0)])
def test_two_sigma_right_after_a_fix_is_not_above_twice_the_fix_sigma(interval, sigma):
    """The study's degraded INS, cruise: right after every fix the north and east 2 sigma are at
    most 2 sigma_fix (a fix of sigma s per axis cannot leave more than s per axis)."""
    sc = A.default_scenario(True)
    ev = A.Evaluator(sc)
    _, sl, cov = ev.covariance(A.Case("position_fix", interval, sigma))
    fix = np.flatnonzero(sl[0].active)
    assert fix.size >= 8
    for col in ("err_north_m", "err_east_m"):
        two = 2.0 * np.sqrt(cov.out_var[fix, ROWS.index(col)])
        assert np.all(two <= 2.0 * sigma), (col, two.max())


def _worst_802m(ev, case, outage, clock):
    """The 802M check written out here: radial 2DRMS <= 3.7 km max(tau, 1 h) / 1 h, velocity
    2DRMS <= 4 m/s for tau <= 1 h, tilt 2DRMS <= 0.1 deg, with tau = t (the mission) and
    tau = t - clock (t >= clock: the unaided stretch from the last fix); the largest ratio."""
    track, _, cov = ev.covariance(case, outage)
    v = cov.out_var
    t = track.t
    r = 2.0 * np.sqrt(v[:, ROWS.index("err_north_m")] + v[:, ROWS.index("err_east_m")])
    dv = 2.0 * np.sqrt(v[:, ROWS.index("err_vn_mps")] + v[:, ROWS.index("err_ve_mps")])
    tilt = 2.0 * np.sqrt(v[:, ROWS.index("alpha_x_arcmin")] + v[:, ROWS.index("alpha_y_arcmin")]) / 60.0  # deg
    out = 0.0
    for tau, on in ((t, t >= 0.0), (t - clock, t >= clock)):
        out = max(out, np.max(r[on] / (3.7e3 * np.maximum(tau[on], 3600.0) / 3600.0)),
                  np.max(dv[on & (tau <= 3600.0)] / 4.0), np.max(tilt[on] / 0.1))
    return float(out)


def test_outage_limit_is_inside_at_09_and_outside_at_11():
    """Quick scenario, fixes every 10 min at 50 m, outage from 1 h: the bisection's length L is
    finite (not the run's end) and a filter run with an outage of 0.9 L meets 802M (worst ratio
    <= 1), one of 1.1 L does not (> 1); the verification run at L itself meets it."""
    sc = A.default_scenario(True)
    ev = A.Evaluator(sc)
    case = A.Case("position_fix", 600.0, 50.0)
    t0 = A.outage_start(sc)
    out = A.outage_limit(ev, case, t0)
    L = out["length_s"]
    assert out["within"] and not out["capped"] and L >= 1200.0, out
    assert out["verified_ratio"] <= 1.0
    clock = t0 - case.interval
    inside = _worst_802m(ev, case, (t0, t0 + 0.9 * L), clock)
    outside = _worst_802m(ev, case, (t0, t0 + 1.1 * L), clock)
    print(f"outage L = {L / 60:.0f} min: ratio at 0.9 L {inside:.3f}, at 1.1 L {outside:.3f}")
    assert inside <= 1.0 < outside


def test_outage_of_a_case_outside_802m_is_zero():
    """Fixes every 30 min at 500 m do not meet 802M even without an outage: length 0, within False."""
    sc = A.default_scenario(True)
    ev = A.Evaluator(sc)
    out = A.outage_limit(ev, A.Case("position_fix", 1800.0, 500.0), A.outage_start(sc))
    assert out["length_s"] == 0.0 and not out["within"] and out["verified_ratio"] > 1.0


def test_one_second_doppler_on_a_coarser_grid_matches_a_one_second_grid():
    """The 1 s Doppler (sigma 0.1 m/s, scale 0.3 %) applied once per 10 s step with sigma
    0.1 / sqrt(10) gives the radial and velocity 2DRMS of a true 1 s grid within 3 % from 30 min
    on (the error dynamics are slow: Schuler period 84 min; the coarse grid differs first in the
    first minutes of convergence)."""
    case = A.Case("doppler", 1.0, 0.1, 0.003)
    res = {}
    for g in (1.0, 10.0):
        sc = C.cruise(55.75, 37.62, 90.0, 250.0, hours=1.0, step=0.5, out=g, integrator="rk4")
        cv = A.Evaluator(sc).curves(case)
        k = [int(np.argmin(np.abs(cv["t"] - x))) for x in (1800.0, 2700.0, 3600.0)]
        res[g] = np.array([[cv[f][i] for i in k] for f in ("coordinates", "ground_speed")])
    rel = np.abs(res[10.0] / res[1.0] - 1.0)
    assert rel.max() < 0.03, rel


def test_quick_study_outputs_are_consistent(tmp_path):
    """The quick study runs within ~20 s and writes its table CSV, figure PNG and JSON; EN and
    RU conclusions pair up; 'within 802M' is every ratio <= 1; the free degraded INS is outside
    802M, some fix case inside; the coordinates ratio is at least radial_max / (3.7 km x T / 1 h)
    (the limit is largest at the end); every found outage verifies <= 1."""
    t = time.perf_counter()
    res = STUDIES["aided"].run(None, tmp_path, quick=True)
    dt = time.perf_counter() - t
    print(f"aided quick: {dt:.1f} s")
    assert dt < 60.0
    assert (tmp_path / "aided_cases.csv").is_file() and (tmp_path / "aided_radial.png").is_file()
    with open(tmp_path / "aided_cases.csv", newline="") as fh:
        table = list(csv.DictReader(fh))
    doc = json.loads((tmp_path / "aided.json").read_text())
    assert len(table) == len(doc["cases"]["case"]) == 4
    assert len(res.conclusions_en) == len(res.conclusions_ru) >= 4
    assert set(res.tables) == {"aided_cases", "aided_802m"}  # two tables: each fits the report's page
    assert (tmp_path / "aided_802m.csv").is_file()
    rows = {**res.tables["aided_cases"], **res.tables["aided_802m"]}
    assert list(rows) == list(doc["cases"])  # the json holds every column of both
    T = A.default_scenario(True).run.duration
    for i in range(len(rows["case"])):
        r = [rows[f"ratio_{k}"][i] for k in A.FIGURES]
        assert rows["within_802M"][i] == (max(r) <= 1.0)
        assert rows["ratio_coordinates"][i] >= rows["radial_max_m"][i] / (3.7e3 * T / 3600.0) * (1 - 1e-12)
        if rows["outage_s"][i] and rows["outage_s"][i] > 0:
            assert rows["outage_verified_ratio"][i] <= 1.0
    free = rows["aid"].index("free")
    assert not rows["within_802M"][free]
    assert any(rows["within_802M"][i] for i in range(len(rows["aid"])) if rows["aid"][i] == "position_fix")
    assert all(c in res.cells_ru for c in rows["case"])


def test_in_the_report_by_default():
    """``aided`` is in STUDIES (the lab lists it) and in ``inslab report``'s default list, with
    its chapter heading in both languages."""
    from inslab.lab.models import _study_names
    from inslab.report.content import section_headings

    assert "aided" in _study_names()
    assert STUDIES["aided"].in_report is True
    assert "aided" in report_studies()
    for lang, title in (("en", STUDIES["aided"].title_en), ("ru", STUDIES["aided"].title_ru)):
        heads = section_headings(lang)
        assert any(title in h for h in heads), (lang, heads)
    assert STUDIES["alignment"].title_en in " ".join(section_headings("en"))


def test_conclusions_print_the_table(tmp_path):
    """Every number of the EN conclusions is a table cell in the unit it names (tests/_printed.py):
    the free radial 2DRMS [km] and its ratio, the worst fix case's radial 2DRMS [m], each fix
    case's outage [min] and its verified ratio, each Doppler case's final radial [km] and velocity
    [m/s]; the RU conclusions carry the same numbers with a decimal comma."""
    from _printed import assert_number_in, assert_printed

    res = STUDIES["aided"].run(None, tmp_path, quick=True)
    rows = {**res.tables["aided_cases"], **res.tables["aided_802m"]}
    en, ru = res.conclusions_en, res.conclusions_ru
    free = rows["aid"].index("free")
    assert_printed([en[0]], rows["radial_max_m"][free] / 1e3, "km", "free radial")
    assert_number_in(en[0], rows["ratio_coordinates"][free], "free ratio")
    fixes = [i for i in range(len(rows["aid"])) if rows["aid"][i] == "position_fix"]
    worst_fix = max(fixes, key=lambda i: rows["radial_max_m"][i])
    assert_printed([en[1]], rows["radial_max_m"][worst_fix], "m", "worst fix radial")
    for k, i in enumerate(fixes):
        assert_printed([en[2 + k]], rows["outage_s"][i] / 60.0, "min", "outage")
        assert_number_in(en[2 + k], rows["outage_verified_ratio"][i], "verified ratio")
    dopp = [i for i in range(len(rows["aid"])) if rows["aid"][i] == "doppler"]
    for k, i in enumerate(dopp):
        s = en[2 + len(fixes) + k]
        assert_printed([s], rows["radial_final_m"][i] / 1e3, "km", "Doppler radial")
        assert_printed([s], rows["velocity_max_mps"][i], "m/s", "Doppler velocity")
    for e, r in zip(en, ru):
        nums_en = [x.replace(".", ",") for x in __import__("re").findall(r"\d+\.\d+", e)]
        assert all(x in r for x in nums_en), (e, r)
