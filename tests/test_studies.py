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
    assert tasks == list(range(1, 10))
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


# -- task 1 ------------------------------------------------------------------------------------
def test_factors(runs):
    res, out = runs("factors")
    doc = _check_outputs(res, out, "factors")
    t = res.tables["factors_errors"]
    assert len(t["number"]) == 14  # 13 factors + the track-angle input error (2b)
    # accelerometer bias and first-integrator offset are the same thing
    assert doc["accel_bias_vs_integrator1_offset_max_diff_m"] < 1e-6
    # scale factors and gains 10-12 do nothing at rest; the correction-loop gain does (k U)
    sp = doc["scale_gain_parked_max_m"]
    assert max(sp["10"], sp["11"], sp["12"]) < 1e-6 and sp["13"] > 100.0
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
        assert max(v for v in t["linear_rel_diff"] if v == v) < 0.05


# -- task 2 ------------------------------------------------------------------------------------
def _figures_802m(cols, t):
    """The 802M figures as fractions of their limits, computed here from the output columns."""
    am = math.radians(1 / 60)
    pos = np.hypot(cols["err_north_m"], cols["err_east_m"])
    spd = np.hypot(cols["err_vn_mps"], cols["err_ve_mps"])
    tilt = np.maximum(np.abs(cols["alpha_x_arcmin"]), np.abs(cols["alpha_y_arcmin"])) * am
    head = (cols["err_track_arcmin"] + cols["alpha_z_arcmin"]) * am
    grow = np.maximum(t, 3600.0) / 3600.0
    first = t <= 3600.0 + 1e-9
    return {
        "coordinates": np.max(pos / (3700.0 * grow)),
        "ground_speed": np.max(spd[first]) / 4.0,
        "vertical": np.max(tilt) / math.radians(0.1),
        "heading_drift": np.max(np.abs(head - head[0]) / (math.radians(0.1) * grow)),
        "parking_heading": abs(head[0]) / math.radians(0.25),
        "attitude_output": max(np.max(tilt), np.max(np.abs(head))) / math.radians(0.5),
    }


def test_requirements_structure_and_budget(runs):
    res, out = runs("requirements")
    doc = _check_outputs(res, out, "requirements")
    assert set(doc) >= {"spec", "allowable", "budget", "verification"}
    assert doc["spec"]["name"] == "802M"
    assert set(doc["spec"]["figures"]) == {"coordinates", "ground_speed", "vertical", "heading_drift",
                                           "parking_heading", "attitude_output"}
    expected = {k if FACTORS[k].size == 1 else f"{k}[{i}]" for k in FACTORS for i in range(FACTORS[k].size)}
    assert set(doc["allowable"]) == expected and set(doc["budget"]) == expected
    for key, a in doc["allowable"].items():
        base = key.split("[")[0]
        assert a["unit"] == FACTORS[base].display_unit == doc["budget"][key]["unit"]
        assert a["value"] > 0 and doc["budget"][key]["sigma"] > 0
        if a["limited_by"] is not None:
            assert 0.95 <= a["verified_ratio"] <= 1.0
    mc = doc["verification"]["monte_carlo"]
    assert mc["members"] == (2000 if FULL else 200) and mc["within_spec"] is True
    assert all(v <= 1.0 for v in mc["ratio_to_limit"].values())
    # equal share of variance: 2 sigma = A / sqrt(N)
    n = len(expected)
    a, b = doc["allowable"]["azimuth"], doc["budget"]["azimuth"]
    assert 2 * b["sigma"] == pytest.approx(a["value"] / math.sqrt(n), rel=1e-9)


@pytest.mark.parametrize("key", ["gyro_drift[1]", "accel_bias[0]", "azimuth", "velocity[0]"])
def test_requirements_allowable_value_alone_gives_95_to_100_percent(runs, key):
    """A fresh run of the allowable value alone (both signs), the figures computed here."""
    res, _ = runs("requirements")
    a = res.data["allowable"][key]
    name = key.split("[")[0]
    idx = int(key[key.index("[") + 1]) if "[" in key else None
    val = parse_quantity(f"{a['value']!r} {a['unit']}", FACTORS[name].dimension, key)
    sc = STUDIES["requirements"].default_scenario(True)
    worst = {}
    for sign in (1.0, -1.0):
        r = simulate(sc.replace(errors=ErrorFactors().with_component(name, idx, sign * val)))
        for f, v in _figures_802m(r.columns, r.t_s).items():
            worst[f] = max(worst.get(f, 0.0), v)
    limiting = max(worst, key=worst.get)
    assert limiting == a["limited_by"]
    assert 0.95 <= worst[limiting] <= 1.0 + 1e-9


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
    for i in range(n):
        if t["motion"][i] == "parked":
            # parked, the computer's sphere cancels: V~ = U R~ (u21, -u11) built with its own radius,
            # V~/R~ = U u whatever R~, and W~ = U^2 R~ u11 u31 = g~'
            assert t["radial_max_m"][i] < 1e-6
        elif (t["latitude_deg"][i], t["motion"][i], t["radius"][i]) == (0.0, "E", "a"):
            # along the equator the orthodrome's radius is a: nothing to neglect
            assert t["radial_max_m"][i] < 1e-3
        else:
            assert t["radial_max_m"][i] > 1.0
    # the radii are what they say
    r1 = [t["R_km"][i] for i in range(n) if t["radius"][i] == "R1"][0]
    assert r1 * 1e3 == pytest.approx((2 * WGS84.a + WGS84.b) / 3)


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
        assert max(v for v in rows["foucault_rel_diff"] if v == v) < 0.1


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
    assert t["radial_max_m"][i0] > 10e3
    # and its effect is that of an accelerometer bias |W|: peak 2|W|/nu^2
    assert t["radial_max_m"][i0] == pytest.approx(t["estimate_peak_m"][i0], rel=0.1)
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
        if t["latitude_deg"][i] != 45.0:
            continue
        chi = math.radians(t["track_deg"][i])
        gx = U**2 * r * math.cos(lat) * math.sin(lat) * math.cos(chi)
        gy = U**2 * r * math.cos(lat) * math.sin(lat) * math.sin(chi)
        assert t["g_xi_mg"][i] * 9.80665e-3 == pytest.approx(gx, abs=1e-12)
        assert t["g_eta_mg"][i] * 9.80665e-3 == pytest.approx(gy, abs=1e-12)
    e = res.tables["gravity_errors"]
    assert e["radial_max_m"][e["latitude_deg"].index(0.0)] < 1e-3       # g' = 0 on the equator
    assert e["radial_max_m"][e["latitude_deg"].index(45.0)] > 10e3
    assert max(e["bias_equivalence_diff_m"]) < 0.01 * max(e["radial_max_m"])


# -- task 7 ------------------------------------------------------------------------------------
@pytest.mark.skipif(not _geo_available(), reason="the I-21 model (inslab.mechanization.geographic) is absent")
def test_i21(runs):
    res, out = runs("i21")
    _check_outputs(res, out, "i21")
    t = res.tables["i21_factors"]
    for i in range(len(t["case"])):
        if t["case"][i] == "parked" and t["factor"][i] in ("tilt", "gyro_drift", "accel_bias"):
            # at rest both trihedra are fixed to the Earth and coincide up to the naming of axes
            assert t["geo_to_orth"][i] == pytest.approx(1.0, abs=0.01)
    p = res.tables["i21_polar"]
    cmd = {v: c for v, c in zip(p["vertex_deg"], p["max_azimuth_command_degph"])}
    assert cmd[89.0] > cmd[85.0] > 15.04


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
    if doc["refined_available"]:
        # the refined (second-order) equations beat the linear ones where linearisation fails
        assert rows["refined_rel_diff"][-1] < 0.2 * rel[-1]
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
