"""The laboratory studies (inslab.studies): the quick form by default (CI), the full form with
INSLAB_FULL=1 (``INSLAB_FULL=1 python3 -m pytest -m slow``).

Every study is run once per test session (module fixture) into a temporary folder; the tests
check the structure of what it wrote and at least one number against something computed
independently here (closed forms, formulas, or a fresh run of the direct model).
"""
import csv
import json
import math
import re

import numpy as np
import pytest

from inslab.earth import EARTH_RATE, WGS84
from inslab.errors import FACTORS, ErrorFactors
from inslab.scenario import Scenario
from inslab.simulation import simulate
from inslab.studies import STUDIES, Study, StudyResult
from inslab.units import parse_quantity

from conftest import FULL

pytestmark = pytest.mark.slow

U = EARTH_RATE
NAMES = ("factors", "requirements", "sphere", "day", "coriolis", "gravity", "i21", "refined")


def _geo_available():
    try:
        from inslab.mechanization.systems import SYSTEMS
        SYSTEMS["geographic"]
    except Exception:
        return False
    return True


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """name -> (StudyResult, outdir), computed on first use."""
    cache = {}

    def get(name):
        if name not in cache:
            out = tmp_path_factory.mktemp(name)
            cache[name] = (STUDIES[name].run(None, out, quick=not FULL), out)
        return cache[name]

    return get


# -- the registry ----------------------------------------------------------------------------
def test_registry_has_every_task():
    assert set(NAMES) <= set(STUDIES)
    tasks = sorted(t for st in STUDIES.values() for t in st.task)
    assert sorted(set(tasks)) == list(range(1, 10))  # every task; task 2 also has the noise budget
    for name, st in STUDIES.items():
        assert isinstance(st, Study) and st.name == name
        assert st.title_en and st.title_ru and st.summary_en and st.summary_ru
        for quick in (True, False):
            assert isinstance(st.default_scenario(quick), Scenario)


def _check_outputs(res: StudyResult, out, name):
    assert res.name == name
    assert res.figures, "a study makes at least one figure"
    for p in res.figures:
        assert p.exists() and p.parent == out
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert p.name in res.captions
    for tname, cols in res.tables.items():
        path = out / f"{tname}.csv"
        with open(path, newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
        assert rows[0] == list(cols)
        assert len(rows) - 1 == len(next(iter(cols.values())))
    doc = json.loads((out / f"{name}.json").read_text(encoding="utf-8"))
    assert doc["study"] == name and doc["quick"] is (not FULL)
    assert doc["conclusions_en"] == res.conclusions_en
    assert res.conclusions_en and len(res.conclusions_en) == len(res.conclusions_ru)
    # the conclusions carry numbers from the run
    assert sum(bool(re.search(r"\d", c)) for c in res.conclusions_en) >= len(res.conclusions_en) - 1
    assert any(re.search(r"[а-яА-Я]", c) for c in res.conclusions_ru)
    return doc


#: a number and the unit printed right after it (longest units first; "m" not inside "mg")
_NUM_UNIT = re.compile(r"(?<![\w.])(-?\d+(?:\.(\d+))?(?:e([-+]?\d+))?)\s*"
                       r"(km|m/s²|m/s|mg|min|°/h|m|h|%|′)(?![\w/²])")


def assert_printed(texts, value, unit, what=""):
    """``value`` [in ``unit``] is printed somewhere in ``texts`` with ``unit`` after it, to the
    precision printed (half a unit of the last digit shown)."""
    found = []
    for text in texts:
        for m in _NUM_UNIT.finditer(text):
            if m.group(4) != unit:
                continue
            x = float(m.group(1))
            dec = len(m.group(2) or "") - int(m.group(3) or 0)
            found.append(x)
            if abs(x - value) <= 0.5 * 10.0 ** (-dec) * (1 + 1e-9) + 1e-12 * abs(value):
                return
    raise AssertionError(f"{what}: {value!r} {unit} is not printed; printed in {unit}: {found}")


# -- task 1 ------------------------------------------------------------------------------------
def test_factors(runs):
    res, out = runs("factors")
    doc = _check_outputs(res, out, "factors")
    t = res.tables["factors_errors"]
    assert len(t["number"]) == 14  # 13 factors + the track-angle input error (2b)
    # accelerometer bias and first-integrator offset are the same thing
    assert doc["accel_bias_vs_integrator1_offset_max_diff_m"] < 1e-6
    # scale factors and gains 10-12 do nothing at rest; the correction-loop gain does: at rest
    # the torquing commands are the Earth rate, so a gain k is a drift k U (cos phi, 0, sin phi)
    # (track 0); a fresh run with those drifts gives the same error to first order (1e-3)
    sp = doc["scale_gain_parked_max_m"]
    assert max(sp["10"], sp["11"], sp["12"]) < 1e-6
    from inslab.studies._common import MANUAL_FACTORS

    f13 = [f for f in MANUAL_FACTORS if f.number == "13"][0]
    k = np.asarray(f13.errors().correction_gain)
    base = STUDIES["factors"].default_scenario(not FULL)
    lat0 = base.start.latitude
    drift = (k[0] * U * math.cos(lat0), 0.0, k[2] * U * math.sin(lat0))
    eq = simulate(base.replace(errors=ErrorFactors(gyro_drift=drift)))
    assert sp["13"] == pytest.approx(float(np.max(np.hypot(eq["err_north_m"], eq["err_east_m"]))), rel=1e-3)
    # bias 1e-4 g on both axes: Schuler closed form sqrt(2) (da/nu^2)(1 - cos nu t) at 1 h
    lat = math.radians(55.75)
    g = float(WGS84.normal_gravity(lat))
    r = math.sqrt(float(WGS84.meridian_radius(lat)) * float(WGS84.prime_vertical_radius(lat)))
    nu = math.sqrt(g / r)
    da = 1e-4 * 9.80665
    closed = math.sqrt(2) * da / nu**2 * (1 - math.cos(nu * 3600.0))
    i7 = t["number"].index("7")
    assert t["radial_1h_km"][i7] * 1e3 == pytest.approx(closed, rel=0.05)
    if doc["errormodel_available"]:
        # no row may be dropped: a model that fails (NaN) for one factor must fail here.
        # Linear vs direct: second-order terms, measured <= 1.5 % of the peak
        assert all(math.isfinite(v) for v in t["linear_rel_diff"]), t["linear_rel_diff"]
        assert max(t["linear_rel_diff"]) < 0.05
        # closed forms exist exactly for the parked rows; they neglect the flattening, which
        # shifts the Schuler phase over 24 h (e'^2 cos^2 phi / 2 per period, 17 periods):
        # measured <= 6.1 % (factor 3), tolerance 10 %
        for i, motion in enumerate(t["motion"]):
            v = t["closed_rel_diff"][i]
            if motion == "parked":
                assert math.isfinite(v) and v < 0.1, (t["number"][i], v)
            else:
                assert math.isnan(v), (t["number"][i], v)
    # the conclusions print the table's numbers in the units they name
    cs = res.conclusions_en
    assert_printed(cs, max(t["radial_1h_km"]), "km", "largest 1-h error")
    assert_printed(cs, max(t["radial_24h_km"]), "km", "largest 24-h error")
    assert_printed(cs, min(t["radial_max_km"]) * 1e3, "m", "smallest error")
    assert_printed(cs, sp["13"], "m", "correction gain parked")
    assert_printed(cs, t["radial_max_km"][i7], "km", "bias peak")
    if doc["errormodel_available"]:
        assert_printed(cs, 100 * max(t["linear_rel_diff"]), "%", "linear vs direct")


# -- task 2 ------------------------------------------------------------------------------------
def test_requirements_structure_and_budget(runs):
    """The one budget for every error on the 8 h flight (quick: 2 h) after double
    gyrocompassing: every factor component but the alignment's tilt and azimuth, the noise kinds
    and the six pick-offs allocated; the covariance at the allocation meets every figure, the
    binding ones at their limit; the whole chain's Monte Carlo agrees with it inside the band
    (chi-square, 1e-4 over the 6 figures) and the equal split leaves every figure below."""
    res, out = runs("requirements")
    doc = _check_outputs(res, out, "requirements")
    assert set(doc) >= {"spec", "allocation", "verification", "binding", "solver"}
    assert doc["spec"]["name"] == "802M"
    assert set(doc["spec"]["figures"]) == {"coordinates", "ground_speed", "vertical", "heading_drift",
                                           "parking_heading", "attitude_output"}
    expected = {k if FACTORS[k].size == 1 else f"{k}[{i}]" for k in FACTORS for i in range(FACTORS[k].size)}
    expected -= {"tilt[0]", "tilt[1]", "azimuth"}
    expected |= {"gyro_arw", "gyro_bias_instability", "accel_vrw", "accel_bias_instability"}
    expected |= {f"{c}_pickoff_{k}" for c in ("roll", "pitch", "heading") for k in ("analogue", "digital")}
    assert set(doc["allocation"]) == expected
    for a in doc["allocation"].values():
        assert a["sigma"] > 0 and a["equal_split"] > 0
    assert doc["solver"]["success"] and doc["solver"]["kkt_residual"] < 1e-5
    assert doc["binding"]
    for k, r in doc["covariance_ratio"].items():
        assert r <= 1.0 + 1e-9
        # a fresh covariance run at the allocation gives the same ratios (linearity)
        assert doc["covariance_ratio_rerun"][k] == pytest.approx(r, rel=1e-6)
        assert doc["equal_split_ratio"][k] < 1.0
    for k in doc["binding"]:
        assert doc["covariance_ratio"][k] == pytest.approx(1.0, abs=1e-6)
    ver = doc["verification"]
    assert ver["members"] == (4000 if FULL else 2000) and ver["agrees"] is True and ver["within_spec"] is True
    t = res.tables["verification"]
    assert t["figure"] == list(doc["spec"]["figures"]) and all(t["within_band"])


def test_requirements_user_spec():
    from inslab.studies.requirements import load_spec

    spec = load_spec({"name": "mine", "duration": "2 h",
                      "figures": {"pos": {"quantity": "position", "limit": "2 km", "growth": "per_hour"},
                                  "v": {"quantity": "speed", "limit": "3 m/s", "until": "1 h"}}})
    assert spec.name == "mine" and spec.duration == 7200.0
    assert [f.key for f in spec.figures] == ["pos", "v"]
    assert spec.figures[0].limit == 2000.0 and spec.figures[1].t_to == 3600.0
    with pytest.raises(ValueError, match="quantity"):
        load_spec({"figures": {"x": {"quantity": "nope", "limit": "1 m"}}})


# -- task 3 ------------------------------------------------------------------------------------
def test_sphere(runs):
    res, out = runs("sphere")
    _check_outputs(res, out, "sphere")
    t = res.tables["sphere_cases"]
    n = len(t["motion"])
    assert n == 3 * 4 * 3
    tracks = {"N": 0.0, "E": 90.0, "NE": 45.0}
    for i in range(n):
        if t["motion"][i] == "parked":
            # parked, the computer's sphere cancels: V~ = U R~ (u21, -u11) built with its own radius,
            # V~/R~ = U u whatever R~, and W~ = U^2 R~ u11 u31 = g~'
            assert t["radial_max_m"][i] < 1e-6
            assert t["estimate_amp_m"][i] == 0.0
            continue
        lat, chi = math.radians(t["latitude_deg"][i]), math.radians(tracks[t["motion"][i]])
        rc = t["R_km"][i] * 1e3
        est = _sphere_estimate(lat, chi, rc, res.data["speed_mps"])
        assert t["estimate_amp_m"][i] == pytest.approx(est, rel=1e-9, abs=1e-9)
        if (t["latitude_deg"][i], t["motion"][i], t["radius"][i]) == (0.0, "E", "a"):
            # along the equator the orthodrome's radius is a: nothing to neglect
            assert t["radial_max_m"][i] < 1e-3
        elif t["latitude_deg"][i] == 0.0:
            # at the equator the Earth rate does not couple the channels (no Foucault term):
            # the peak is the estimate's amplitude, measured to 0.7 %; tolerance 2 %
            assert t["radial_max_m"][i] == pytest.approx(est, rel=0.02)
        else:
            # off the equator the estimate ignores the Earth-rate coupling, which changes the
            # peak by up to 70 % (measured ratio 0.99 .. 1.69)
            assert 0.9 * est < t["radial_max_m"][i] < 1.8 * est
    # the radii are what they say
    r1 = [t["R_km"][i] for i in range(n) if t["radius"][i] == "R1"][0]
    assert r1 * 1e3 == pytest.approx((2 * WGS84.a + WGS84.b) / 3)
    moving = [i for i in range(n) if t["motion"][i] != "parked"]
    cs = res.conclusions_en
    assert_printed(cs, max(t["radial_1h_m"][i] for i in moving), "m", "largest 1-h error")
    assert_printed(cs, max(t["speed_err_max_mps"][i] for i in moving), "m/s", "largest speed error")


def _sphere_estimate(lat, chi, r_comp, speed):
    """R~ |delta omega| / nu from the normal-section curvature of the ellipsoid in the
    direction chi (Euler: 1/R(chi) = cos^2 chi / M + sin^2 chi / N, torsion term
    (1/M - 1/N) sin chi cos chi), M and N from inslab.earth (tested against GeographicLib)."""
    m = float(WGS84.meridian_radius(lat))
    n = float(WGS84.prime_vertical_radius(lat))
    k_xi = math.cos(chi) ** 2 / m + math.sin(chi) ** 2 / n
    k_x = (1 / m - 1 / n) * math.sin(chi) * math.cos(chi)
    nu = math.sqrt(float(WGS84.normal_gravity(lat)) / r_comp)
    return r_comp * speed * math.hypot(1 / r_comp - k_xi, k_x) / nu


# -- task 4 ------------------------------------------------------------------------------------
def test_day_periods(runs):
    res, out = runs("day")
    doc = _check_outputs(res, out, "day")
    lat = math.radians(55.75)
    g = float(WGS84.normal_gravity(lat))
    r = math.sqrt(float(WGS84.meridian_radius(lat)) * float(WGS84.prime_vertical_radius(lat)))
    schuler = 2 * math.pi * math.sqrt(r / g)
    m = doc["measured"]
    assert m["schuler_s"] == pytest.approx(schuler, rel=0.02)
    assert abs(m["schuler_s"] / 60 - 84.4) < 0.02 * 84.4
    assert m["foucault_s"] == pytest.approx(2 * math.pi / (U * math.sin(lat)), rel=0.01)
    assert m["earth_s"] == pytest.approx(2 * math.pi / U, rel=0.01)
    rows = res.tables["day_errors"]
    assert len(rows["run"]) == 7
    if doc["closed_forms_available"]:
        # 'foucault' covers every factor at rest: no row may be NaN; it neglects the flattening
        # (measured <= 5.3 %, tolerance 10 %). 'earth_rate' has no form for the tilts and the
        # velocity error (the free oscillation is all they excite): NaN exactly there;
        # elsewhere it neglects the Schuler oscillation of relative size ~U/nu = 0.06 (measured
        # <= 5.8 %), tolerance 1.25 U/nu + 1 % as in tests/test_errormodel.py
        assert all(math.isfinite(v) and v < 0.1 for v in rows["foucault_rel_diff"]), rows["foucault_rel_diff"]
        nu = 2 * math.pi / schuler
        for name, v in zip(rows["run"], rows["earth_rate_rel_diff"]):
            if name.startswith(("tilt", "velocity")):
                assert math.isnan(v), name
            else:
                assert math.isfinite(v) and v < 1.25 * U / nu + 0.01, (name, v)
    p = res.tables["day_periods"]
    cs = res.conclusions_en
    assert_printed(cs, p["measured_min"][0], "min", "Schuler measured")
    assert_printed(cs, p["theory_min"][0], "min", "Schuler theory")
    assert p["theory_min"][0] == pytest.approx(schuler / 60, rel=1e-9)
    assert_printed(cs, p["measured_h"][1], "h", "Foucault measured")
    assert_printed(cs, p["measured_h"][2], "h", "Earth measured")
    assert p["theory_h"][2] == pytest.approx(2 * math.pi / U / 3600, rel=1e-12)
    ix = rows["run"].index(next(r for r in rows["run"] if r.startswith("x gyro")))
    assert_printed(cs, max(rows["peak_north_km"][ix], rows["peak_east_km"][ix]), "km", "x drift peak")


@pytest.mark.parametrize("period_h", [8.0, 10.0, 23.9345, 60.0])
def test_day_period_measurement_is_not_seeded_with_the_answer(period_h):
    """measure_periods on synthetic signals: Schuler modes at known w1, w2 (84.4 min, Foucault
    coupling of 55.75 N) and, in the drift run, a pair exp(+-i w3 t) at a period that is not
    the Earth's. A fit started from the Earth rate would report the sidereal day or fail; the
    measurement must return the planted period (to 1e-6: noiseless data, 24 h of it). Started
    from U, the fit ends at 15.5 h and 105 h for the 8 h and 10 h tones (measured)."""
    from inslab.studies.day import measure_periods

    t = np.arange(0, 86400.0, 60.0)
    nu = 2 * math.pi / (84.4 * 60)
    us = U * math.sin(math.radians(55.75))
    w1, w2 = us + nu, us - nu
    zv = 40 * np.exp(1j * w1 * t) - 35 * np.exp(1j * w2 * t)
    w3 = 2 * math.pi / (period_h * 3600.0)
    zd = 900 * np.exp(1j * w3 * t) - 700j * np.exp(-1j * w3 * t) + 200 + 30 * np.exp(1j * w1 * t) + 25j * np.exp(1j * w2 * t)
    m = measure_periods(t, zv, zd)
    assert m["earth_s"] == pytest.approx(period_h * 3600.0, rel=1e-6)
    assert m["schuler_s"] == pytest.approx(2 * math.pi / math.sqrt(nu**2), rel=1e-6)
    assert m["foucault_s"] == pytest.approx(2 * math.pi / us, rel=1e-6)


def test_day_frequency_fit_recovers_known_tones():
    from inslab.studies.day import fit_exponentials, fft_peaks

    t = np.arange(0, 86400.0, 60.0)
    w1, w2 = 1.3e-3, -1.1e-3
    z = 50 * np.exp(1j * w1 * t) + 20j * np.exp(1j * w2 * t) + 3.0
    pk, _, _ = fft_peaks(t, z, 2)
    om, _, rel = fit_exponentials(t, z, sorted(pk))
    assert sorted(om) == pytest.approx(sorted([w1, w2]), rel=1e-8)
    assert rel < 1e-8


# -- task 5 ------------------------------------------------------------------------------------
def test_coriolis(runs):
    res, out = runs("coriolis")
    _check_outputs(res, out, "coriolis")
    t = res.tables["coriolis_cases"]
    i0 = t["speed_mps"].index(0.0)
    lat = math.radians(55.75)
    # parked, W = U sin(phi) x the Earth-rotation velocity U R_E cos(phi)
    w = U * math.sin(lat) * U * float(WGS84.prime_vertical_radius(lat)) * math.cos(lat)
    assert t["W_mg"][i0] == pytest.approx(w / 9.80665e-3, rel=1e-6)
    # and its effect is that of an accelerometer bias |W|: peak 2|W|/nu^2 (nu^2 = g/sqrt(MN)),
    # measured to 0.4 %; tolerance 2 % (the Earth-rate coupling of the Schuler loop, ~U/nu
    # of the oscillating part, is mostly averaged out at the peak)
    r_g = math.sqrt(float(WGS84.meridian_radius(lat)) * float(WGS84.prime_vertical_radius(lat)))
    nu2 = float(WGS84.normal_gravity(lat)) / r_g
    assert t["radial_max_m"][i0] == pytest.approx(2 * w / nu2, rel=0.02)
    # in motion |W| = U sin(phi) |V| with the absolute velocity V = ground + U R_E cos(phi) east:
    # northbound |V| = sqrt(v^2 + (U N cos phi)^2), eastbound v + U N cos phi (exact at the start)
    ue = U * float(WGS84.prime_vertical_radius(lat)) * math.cos(lat)
    for i in range(len(t["variant"])):
        v = t["speed_mps"][i]
        if v == 0.0:
            continue
        vabs = math.hypot(v, ue) if t["direction"][i] == "N" else v + ue
        assert t["W_mg"][i] == pytest.approx(U * math.sin(lat) * vabs / 9.80665e-3, rel=1e-6)
        if t["variant"][i] == "all":
            # measured 0.98 .. 1.03 of 2|W|/nu^2 (northbound the latitude, hence W, changes)
            assert t["radial_max_m"][i] == pytest.approx(2 * U * math.sin(lat) * vabs / nu2, rel=0.05)
        else:
            # only 2 U x v' omitted: a bias 2 U sin(phi) v; eastbound to 2 %, northbound the
            # latitude changes by up to 16 deg within the hour (measured +1.6 .. +6.5 %): 10 %
            est = 2 * (2 * U * math.sin(lat) * v) / nu2
            tol = 0.02 if t["direction"][i] == "E" else 0.1
            assert t["radial_max_m"][i] == pytest.approx(est, rel=tol), (v, t["direction"][i])
    cs = res.conclusions_en
    assert_printed(cs, t["W_mg"][i0], "mg", "parked W")
    assert_printed(cs, t["radial_max_m"][i0] / 1e3, "km", "parked peak")
    assert_printed(cs, t["radial_1h_m"][i0] / 1e3, "km", "parked 1 h")
    allrows = [i for i, x in enumerate(t["variant"]) if x == "all"]
    worst = max(allrows, key=lambda i: t["radial_max_m"][i])
    assert_printed(cs, t["radial_max_m"][worst] / 1e3, "km", "largest")
    assert_printed(cs, t["W_mg"][worst], "mg", "largest W")
    assert set(t["speed_mps"]) == {0.0, 100.0, 250.0, 500.0}
    # omitting only the Coriolis part 2U x v' costs far less than omitting all of W when parked
    # (v' is then only the error velocity), and grows with speed
    part = [i for i, v in enumerate(t["variant"]) if v == "coriolis_part"]
    assert part
    p0 = [i for i in part if t["speed_mps"][i] == 0.0][0]
    assert t["radial_max_m"][p0] < 0.01 * t["radial_max_m"][i0]
    fast = max(part, key=lambda i: t["speed_mps"][i])
    assert t["radial_max_m"][fast] > t["radial_max_m"][p0]


# -- task 6 ------------------------------------------------------------------------------------
def test_gravity(runs):
    res, out = runs("gravity")
    _check_outputs(res, out, "gravity")
    t = res.tables["gravity_projection"]
    lat = math.radians(45.0)
    r = float(WGS84.prime_vertical_radius(lat))
    for i in range(len(t["latitude_deg"])):
        # g' is (minus) the horizontal part of the centrifugal acceleration U^2 r_perp of the
        # point r = R_E up (the model's radius), here from vectors in the Greenwich frame, not
        # from the direction cosines the study uses
        la, chi = math.radians(t["latitude_deg"][i]), math.radians(t["track_deg"][i])
        re_ = float(WGS84.prime_vertical_radius(la))
        up = np.array([math.cos(la), 0.0, math.sin(la)])
        north = np.array([-math.sin(la), 0.0, math.cos(la)])
        east = np.array([0.0, 1.0, 0.0])
        xi = math.cos(chi) * north + math.sin(chi) * east
        eta = math.sin(chi) * north - math.cos(chi) * east
        omega = np.array([0.0, 0.0, U])
        centrifugal = -np.cross(omega, np.cross(omega, re_ * up))
        assert t["g_xi_mg"][i] * 9.80665e-3 == pytest.approx(-centrifugal @ xi, abs=1e-12)
        assert t["g_eta_mg"][i] * 9.80665e-3 == pytest.approx(-centrifugal @ eta, abs=1e-12)
    e = res.tables["gravity_errors"]
    assert e["radial_max_m"][e["latitude_deg"].index(0.0)] < 1e-3       # g' = 0 on the equator
    # omitting g' is a bias |g'|: peak 2|g'|/nu^2 (nu^2 = g/sqrt(MN)); measured 0.99 .. 1.0,
    # tolerance 2 % (as for W in the coriolis study)
    for i, la_deg in enumerate(e["latitude_deg"]):
        la = math.radians(la_deg)
        gp = U**2 * float(WGS84.prime_vertical_radius(la)) * math.cos(la) * math.sin(la)
        nu2 = float(WGS84.normal_gravity(la)) / math.sqrt(float(WGS84.meridian_radius(la))
                                                          * float(WGS84.prime_vertical_radius(la)))
        assert e["g_abs_mg"][i] * 9.80665e-3 == pytest.approx(gp, rel=1e-9, abs=1e-15)
        if la_deg > 0.0:
            assert e["radial_max_m"][i] == pytest.approx(2 * gp / nu2, rel=0.02), la_deg
    # the equivalence runs differ by second-order terms only (measured 57 m of 22 km)
    assert max(e["bias_equivalence_diff_m"]) < 0.01 * max(e["radial_max_m"])
    i45 = e["latitude_deg"].index(45.0)
    cs = res.conclusions_en
    assert_printed(cs, max(t["g_abs_mg"]), "mg", "largest g'")
    assert_printed(cs, e["radial_max_m"][i45] / 1e3, "km", "peak at 45")
    assert_printed(cs, e["radial_1h_m"][i45] / 1e3, "km", "1 h at 45")
    assert_printed(cs, e["speed_err_max_mps"][i45], "m/s", "speed at 45")


# -- task 7 ------------------------------------------------------------------------------------
@pytest.mark.skipif(not _geo_available(), reason="the I-21 model (inslab.mechanization.geographic) is absent")
def test_i21(runs):
    res, out = runs("i21")
    _check_outputs(res, out, "i21")
    t = res.tables["i21_factors"]
    for i in range(len(t["case"])):
        case, num, ratio = t["case"][i], t["number"][i], t["geo_to_orth"][i]
        if case == "parked":
            if num in ("2b", "9"):
                continue  # no geographic meaning / maps only at the equator (noted in the table)
            if num in ("10", "11", "12"):
                # nothing to scale at rest: both zero (the ratio is undefined)
                assert t["pos_orth_km"][i] < 1e-9 and t["pos_geo_km"][i] < 1e-9 and math.isnan(ratio)
                continue
            # at rest both trihedra are fixed to the Earth and coincide up to the naming of the
            # axes: the same first-order errors (measured |ratio - 1| <= 4e-5)
            assert ratio == pytest.approx(1.0, abs=1e-3), num
        elif num in ("1", "2", "3", "4", "6"):
            # cruising east along the great circle the factors that do not depend on how the
            # platform axes turn against north (scalars, and the initial tilt / velocity whose
            # effect is set at the start) are the same physical error in both systems
            # (measured |ratio - 1| <= 1.5e-4); the vector factors acting all the time are not,
            # as the track turns by the meridian convergence (tests/test_geographic_motion.py
            # compares those in flights where the axes stay aligned)
            assert ratio == pytest.approx(1.0, abs=2e-3), num
        elif num == "2b":
            assert t["pos_geo_km"][i] == 0.0 and t["pos_orth_km"][i] > 1.0
    # the azimuth command of the geographic platform, U sin(phi) + V_E tg(phi)/(N + h), at the
    # route's vertex (V_E = v there), the vertex latitude from GeographicLib (Karney 2013);
    # output every 60 s samples it up to 7.5 km from the vertex: tg(phi) within 0.3 %
    from geographiclib.geodesic import Geodesic

    p = res.tables["i21_polar"]
    geod = Geodesic(WGS84.a, WGS84.f)
    lat0 = 70.0
    for i, vtx in enumerate(p["vertex_deg"]):
        dl = 2 * math.degrees(math.acos(math.tan(math.radians(lat0)) / math.tan(math.radians(vtx))))
        g = geod.Inverse(lat0, 0.0, lat0, dl)
        top = geod.Line(lat0, 0.0, g["azi1"]).Position(g["s12"] / 2)["lat2"]
        assert p["max_lat_deg"][i] == pytest.approx(top, abs=3e-3)
        la = math.radians(top)
        cmd = U * math.sin(la) + 250.0 * math.tan(la) / float(WGS84.prime_vertical_radius(la))
        assert p["max_azimuth_command_degph"][i] == pytest.approx(math.degrees(cmd) * 3600, rel=0.005), vtx
    cs = res.conclusions_en
    for i in range(len(p["vertex_deg"])):
        assert_printed(cs, p["max_azimuth_command_degph"][i], "°/h", "azimuth command")
        if p["errors"][i] == "typical":
            assert_printed(cs, p["pos_orth_km"][i], "km", "orthodromic position error")
            assert_printed(cs, p["pos_geo_km"][i], "km", "I-21 position error")
            assert_printed(cs, p["heading_geo_arcmin"][i], "′", "I-21 heading error")
    assert_printed(cs, math.degrees(U) * 3600, "°/h", "Earth rate")


def test_i21_unavailable_raises(monkeypatch, tmp_path):
    import inslab.studies.i21 as mod

    monkeypatch.setattr(mod, "_geo", lambda: (None, "absent"))
    with pytest.raises(RuntimeError, match="the I-21 model is not available"):
        STUDIES["i21"].run(None, tmp_path, quick=True)


# -- tasks 8, 9 --------------------------------------------------------------------------------
def test_refined(runs):
    res, out = runs("refined")
    doc = _check_outputs(res, out, "refined")
    rows = res.tables["refined_magnitudes"]
    rel = rows["linear_rel_diff"]
    assert len(rel) == 4 and all(b > a for a, b in zip(rel, rel[1:]))
    assert rel[0] < 0.01 < rel[-1]
    cs = res.conclusions_en
    for r in rel:
        assert_printed(cs, 100 * r, "%", "linear vs direct")
    if doc["refined_available"]:
        # the refined (second-order) equations beat the linear ones where linearisation fails
        assert all(math.isfinite(v) for v in rows["refined_rel_diff"]), rows["refined_rel_diff"]
        assert rows["refined_rel_diff"][-1] < 0.2 * rel[-1]
        assert_printed(cs, 100 * max(v for v in rows["refined_rel_diff"] if v > 0), "%", "refined vs direct")
    else:
        # second-order neglected terms: the difference grows in proportion to the magnitude
        assert 0.8 < doc["loglog_slope"] < 1.2
        assert "not available" in doc["what_was_done"]


# -- user scenario and language ----------------------------------------------------------------
def test_study_accepts_a_user_scenario_and_russian_figures(tmp_path):
    from inslab.config import load_scenario

    sc = load_scenario({"run": {"duration": "30 min", "step": "1 s", "output_interval": "30 s"},
                        "start": {"latitude": "30 deg", "longitude": "10 deg"}})
    res = STUDIES["gravity"].run(sc, tmp_path, quick=True, lang="ru")
    assert res.data["scenario"]["run"]["duration"] == 1800.0
    assert all(p.exists() for p in res.figures)
    with pytest.raises(ValueError):
        STUDIES["gravity"].run(sc, tmp_path, lang="de")
