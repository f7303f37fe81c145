"""The lab's Aided tab API (``POST /api/aided``, ``GET /api/aided/default``; docs/lab.md, issue 23).

Independent paths: the API's JSON against :func:`inslab.aiding.run.aided_solution` called on
the library's own direct run; the free columns against ``POST /api/simulate``; the 802M lines
and ratios recomputed here from the figures' definitions (docs/specification.md section 8) with
NumPy; the filter's band against an invariant of every Kalman update (after a fix of sigma s of a
directly measured component, its 2 sigma is at most 2 s); closed vs open loop (the same gains,
aided errors apart only by the nonlinear terms, well inside the band).
"""
from __future__ import annotations

import copy
import math
import time

import numpy as np
import pytest

pytest.importorskip("fastapi")
pytest.importorskip("httpx")
from fastapi.testclient import TestClient  # noqa: E402

import inslab  # noqa: E402
from inslab._exceptions import ConfigError  # noqa: E402
from inslab.aiding.run import aided_solution, closed_loop_solution  # noqa: E402
from inslab.config import load_scenario  # noqa: E402
from inslab.errormodel.models import COLUMNS  # noqa: E402
from inslab.lab import service as S  # noqa: E402
from inslab.lab.aided import DEFAULT_SCENARIO  # noqa: E402
from inslab.lab.app import create_app  # noqa: E402

BASE = "http://127.0.0.1:8050"


@pytest.fixture(scope="module")
def client():
    with TestClient(create_app(warm=False), base_url=BASE) as c:
        yield c


def default():
    return copy.deepcopy(DEFAULT_SCENARIO)


def parked_zupt_doppler():
    """The Lab tab's default (1 h parked at Moscow) with ZUPT, a Doppler with a scale error and fixes."""
    raw = copy.deepcopy(S.default_raw())
    raw["aiding"] = {"feedback": "open_loop", "estimate": ["gyro_drift", "accel_bias"], "seed": 3,
                     "prior": {"tilt": "1 arcmin", "azimuth": "10 arcmin", "gyro_drift": "0.01 deg/h",
                               "accel_bias": "100 ug"},
                     "zupt": {"interval": "30 s", "sigma": "0.005 m/s"},
                     "doppler": {"interval": "60 s", "sigma": "0.1 m/s", "scale_sigma": "500 ppm"},
                     "position_fix": {"interval": "10 min", "sigma": "30 m", "start": "10 min",
                                      "outages": [["20 min", "40 min"]]}}
    return raw


def _arr(series):
    return np.array([np.nan if v is None else v for v in series], dtype=float)


def _same(api_series, lib):
    """JSON floats keep every bit (repr); NaN travels as null."""
    a, b = _arr(api_series), np.asarray(lib, dtype=float)
    assert a.shape == b.shape
    assert np.array_equal(a, b, equal_nan=True)


def closed_loop_cruise():
    raw = default()
    raw["aiding"]["feedback"] = "closed_loop"
    return raw


@pytest.mark.parametrize("make", [default, closed_loop_cruise, parked_zupt_doppler],
                         ids=["cruise-fixes", "cruise-fixes-closed-loop", "parked-zupt-doppler-fixes"])
def test_the_numbers_are_aided_solution_s(client, make):
    raw = make()
    r = client.post("/api/aided", json=raw)
    assert r.status_code == 200, r.text[:300]
    d = r.json()
    sc = load_scenario(raw)
    free = inslab.simulate(sc)
    lib = closed_loop_solution(free) if sc.aiding.closed_loop else aided_solution(sc, free)
    for part, ours in (("columns", lib.columns), ("states", lib.states), ("innovations", lib.innovations)):
        assert set(d[part]) == set(ours), part
        for k, v in ours.items():
            _same(d[part][k], v)
    for n in COLUMNS:  # the table's final values are the columns' last
        assert d["final"][n] == {"free": lib.columns[n][-1], "aided": lib.columns[f"{n}.aided"][-1],
                                 "two_sigma": lib.columns[f"{n}.filter_two_sigma"][-1]}
    assert d["updates"] == lib.cov.updates > 0
    assert d["streams"] == list(sc.aiding.streams())
    assert d["units"]["err_north_m"] == "m" and d["units"]["alpha_z_arcmin"] == "arcmin"
    assert d["units"]["err_vn_mps"] == "m/s"


def test_the_free_columns_are_the_direct_run_of_api_simulate(client):
    raw = default()
    d = client.post("/api/aided", json=raw).json()
    sim = client.post("/api/simulate", json=raw).json()
    assert d["rows"] == sim["rows"] and d["steps"] == sim["steps"]
    for n in ("t_s", *COLUMNS):
        assert d["columns"][n] == sim["columns"][n], n


def test_the_band_after_each_fix_is_within_twice_the_fix_sigma(client):
    """Any Kalman update of a directly measured component leaves its variance at most R: after a
    fix of sigma 50 m, 2 sigma of north and east is <= 100 m (to 1e-6 m of round-off). Between
    fixes it grows (the free drift), so the bound must not hold just before a fix."""
    raw = default()
    d = client.post("/api/aided", json=raw).json()
    c = d["columns"]
    t = np.array(c["t_s"])
    fix = (t >= 600.0) & (np.abs(np.round(t / 600.0) * 600.0 - t) < 1e-6)
    assert fix.sum() == 12
    for n in ("err_north_m", "err_east_m"):
        two = np.array(c[f"{n}.filter_two_sigma"])
        assert np.all(two[fix] <= 100.0 + 1e-6), n
        before = np.flatnonzero(fix)[1:] - 1
        assert np.all(two[before] > two[before + 1]), n       # each fix shrinks the band
        assert np.max(two[before]) > 100.0, n                 # and the band grows between fixes
        # the aided error is the direct run's error minus the estimate: inside a few 2 sigma
        # (one seeded realisation: deterministic; 2 x 2 sigma = 4 sigma at every sample)
        aided = np.array(c[f"{n}.aided"])
        assert np.all(np.abs(aided) <= 2.0 * two + 1e-6), n
        # and far below the free error at the end (12 km east after 2 h)
        assert abs(aided[-1]) < 0.05 * max(abs(c["err_east_m"][-1]), abs(c["err_north_m"][-1]))


def _radial(n, e):
    return np.hypot(_arr(n), _arr(e))


def test_the_802m_lines_and_ratios_from_their_definitions(client):
    """docs/specification.md section 8: coordinates 3.7 km per hour of operation (at least the
    first hour's); ground speed 4 m/s over the first hour (|v + dv| - |v|); vertical 0.1 deg on
    the tilt |(alpha_x, alpha_y)|; heading drift 0.1 deg/h on |H - H(0)|, H = d_chi + alpha_z."""
    raw = default()
    d = client.post("/api/aided", json=raw).json()
    c = d["columns"]
    t = np.array(c["t_s"])
    sim = client.post("/api/simulate", json=raw).json()["columns"]
    v_n, v_e = np.array(sim["vn_mps"]), np.array(sim["ve_mps"])
    fig = {f["key"]: f for f in d["spec"]["figures"]}
    assert set(fig) == {"coordinates", "ground_speed", "vertical", "heading_drift", "parking_heading"}
    hours = np.maximum(t, 3600.0) / 3600.0
    # coordinates [m]
    lim = 3700.0 * hours
    np.testing.assert_allclose(_arr(fig["coordinates"]["limit"]), lim, rtol=1e-12)
    for kind, (n, e) in {"free": ("err_north_m", "err_east_m"),
                         "aided": ("err_north_m.aided", "err_east_m.aided"),
                         "filter": ("err_north_m.filter_two_sigma", "err_east_m.filter_two_sigma")}.items():
        q = _radial(c[n], c[e])
        np.testing.assert_allclose(_arr(d["spec"]["series"][kind]["radial_m"]), q, rtol=1e-12, atol=1e-9)
        assert fig["coordinates"][f"ratio_{kind}"] == pytest.approx(np.max(q / lim), rel=1e-12)
    # the free INS fails the coordinates figure, the aided one meets it (the tab's point)
    assert fig["coordinates"]["ratio_free"] > 1.5 and fig["coordinates"]["ratio_filter"] < 0.5
    # ground speed [m/s] over [0, 1 h]
    w = t <= 3600.0
    lim = np.where(w, 4.0, np.nan)
    np.testing.assert_allclose(_arr(fig["ground_speed"]["limit"]), lim, rtol=1e-12)
    for kind, sfx in (("free", ""), ("aided", ".aided")):
        dv_n, dv_e = _arr(c["err_vn_mps" + sfx]), _arr(c["err_ve_mps" + sfx])
        q = np.abs(np.hypot(v_n + dv_n, v_e + dv_e) - np.hypot(v_n, v_e))
        assert fig["ground_speed"][f"ratio_{kind}"] == pytest.approx(np.max(q[w] / 4.0), rel=1e-9)
    assert fig["ground_speed"]["ratio_filter"] is None
    # vertical [arcmin]: 0.1 deg = 6 arcmin
    np.testing.assert_allclose(_arr(fig["vertical"]["limit"]), 6.0, rtol=1e-12)
    for kind, sfx in (("free", ""), ("aided", ".aided"), ("filter", ".filter_two_sigma")):
        q = _radial(c["alpha_x_arcmin" + sfx], c["alpha_y_arcmin" + sfx])
        assert fig["vertical"][f"ratio_{kind}"] == pytest.approx(np.max(q / 6.0), rel=1e-9)
    # heading drift [arcmin]: 6 arcmin per hour of operation about H(0)
    np.testing.assert_allclose(_arr(fig["heading_drift"]["limit"]), 6.0 * hours, rtol=1e-12)
    for kind, sfx in (("free", ""), ("aided", ".aided")):
        h = _arr(c["err_track_arcmin" + sfx]) + _arr(c["alpha_z_arcmin" + sfx])
        q = np.abs(h - h[0])
        assert fig["heading_drift"][f"ratio_{kind}"] == pytest.approx(np.max(q / (6.0 * hours)), rel=1e-9)
    # parking heading: 0.25 deg = 15 arcmin at t = 0 only
    assert fig["parking_heading"]["at_start"] is True
    assert fig["parking_heading"]["ratio_free"] == pytest.approx(3.0 / 15.0, rel=1e-9)  # |azimuth| = 3'
    lim = _arr(fig["parking_heading"]["limit"])
    assert lim[0] == pytest.approx(15.0, rel=1e-12) and np.all(np.isnan(lim[1:]))


def test_closed_and_open_loop_agree_inside_the_band(client):
    """The two loops use the same gains: the filter's 2 sigma is the same (1e-9 relative). Their
    aided errors differ only by the nonlinear part of the direct run's errors, which the linear
    filter does not model (on the linear model they are equal, docs/aiding.md): at most a tenth
    of each column's largest 2 sigma (measured: 3.5 % for alpha_z, under 1 % for the rest)."""
    raw = default()
    opened = client.post("/api/aided", json=raw).json()
    raw["aiding"]["feedback"] = "closed_loop"
    closed = client.post("/api/aided", json=raw).json()
    assert closed["feedback"] == "closed_loop" and opened["feedback"] == "open_loop"
    for n in COLUMNS:
        assert closed["columns"][n] == opened["columns"][n], n  # the same free run
        two = _arr(closed["columns"][f"{n}.filter_two_sigma"])
        np.testing.assert_allclose(two, _arr(opened["columns"][f"{n}.filter_two_sigma"]), rtol=1e-9, atol=0.0)
        a, b = _arr(closed["columns"][f"{n}.aided"]), _arr(opened["columns"][f"{n}.aided"])
        assert np.max(np.abs(a - b)) <= 0.1 * np.max(two), n
        assert np.max(np.abs(a - b)) > 0.0, n  # the closed loop is a run of its own


def test_the_default_answers_in_a_couple_of_seconds(client):
    assert client.get("/api/aided/default").json() == DEFAULT_SCENARIO
    client.post("/api/aided", json=default())  # numba caches loaded
    t0 = time.perf_counter()
    r = client.post("/api/aided", json=default())
    took = time.perf_counter() - t0
    assert r.status_code == 200
    print(f"\nPOST /api/aided (default: 2 h cruise, fixes every 10 min): {took:.2f} s")
    # "a couple of seconds" on an idle core (measured 0.5 s); 20 s bounds a loaded 2-core host
    assert took < 20.0


def test_the_warm_up_runs_both_loops():
    """The server's start-up runs it (inslab.lab.app._warm) so that the tab's first request does
    not wait for the filter's kernels; it is the service itself on a tiny scenario."""
    from inslab.lab.aided import WARM_SCENARIO, aided, warm_aided_kernels

    warm_aided_kernels()
    d = aided(WARM_SCENARIO)
    assert d["rows"] == 3 and d["updates"] == 3 and d["streams"] == ["position_fix"]


def _refused(client, raw, key, *words):
    r = client.post("/api/aided", json=raw)
    assert r.status_code == 422, r.text[:300]
    body = r.json()
    assert body["key"] == key, body
    msg = body["error"]
    assert key in msg and "\n" not in msg and "Traceback" not in msg, msg
    for w in words:
        assert w in msg, msg
    return msg


def _with_aiding(aiding):
    raw = default()
    raw["aiding"] = aiding
    return raw


@pytest.mark.parametrize("interval, words", [
    ("7 s", ("whole multiple", "60 s")),           # not on the filter's grid (output interval 60 s)
    ("-5 min", ("positive",)),
    ("0 s", ("positive", "zero")),
    ("5 m", ("time", "length")),
    ("soon", ("time",)),
    (5, ("without units",)),
])
def test_a_bad_interval_is_a_422_naming_the_key(client, interval, words):
    raw = _with_aiding({"position_fix": {"interval": interval, "sigma": "50 m"}})
    msg = _refused(client, raw, "aiding.position_fix.interval", *words)
    # the same message as the loader's (what `inslab run` prints after the file name)
    with pytest.raises(ConfigError) as exc:
        load_scenario(raw)
    assert str(exc.value) == msg


def test_no_aids_is_a_422_naming_the_table(client):
    _refused(client, _with_aiding({"feedback": "open_loop", "prior": {"tilt": "1 arcmin"}}), "aiding",
             "no aids", "aiding.position_fix", "aiding.doppler", "aiding.zupt")
    raw = default()
    del raw["aiding"]
    _refused(client, raw, "aiding", "no [aiding] table")


@pytest.mark.parametrize("aiding, key", [
    ({"doppler": {"interval": "60 s", "sigma": "5 m"}}, "aiding.doppler.sigma"),        # a length, not a speed
    ({"doppler": {"interval": "60 s"}}, "aiding.doppler.sigma"),                         # missing
    ({"zupt": {"interval": "60 s", "sigma": "0.01 m/s", "every": 2}}, "aiding.zupt.every"),
    ({"position_fix": {"interval": "10 min", "sigma": "50 m"}, "estimate": ["gyro"]}, "aiding.estimate[0]"),
    ({"position_fix": {"interval": "10 min", "sigma": "50 m"}, "feedback": "sometimes"}, "aiding.feedback"),
    ({"position_fix": {"interval": "10 min", "sigma": "50 m", "outages": [["3 h", "2 h"]]}},
     "aiding.position_fix.outages[0]"),
])
def test_other_mistakes_get_the_loaders_message(client, aiding, key):
    raw = _with_aiding(aiding)
    msg = _refused(client, raw, key)
    with pytest.raises(ConfigError) as exc:
        load_scenario(raw)
    assert str(exc.value) == msg


def test_a_filter_above_the_bound_is_refused_before_it_runs(client):
    raw = default()
    raw["run"] = {"duration": "24 h", "step": "1 s", "output_interval": "10 s"}
    more = {"integrator1_offset": "10 ug", "integrator2_offset": "0.01 deg/h", "accel_scale": "100 ppm",
            "integrator1_gain": "100 ppm", "integrator2_gain": "100 ppm", "correction_gain": "100 ppm"}
    raw["aiding"]["estimate"] += list(more)     # 8 + 26 states, 8640 segments: 1e7 entries
    raw["aiding"]["prior"].update(more)
    t0 = time.perf_counter()
    r = client.post("/api/aided", json=raw)
    assert r.status_code == 422 and "aided filter too large" in r.json()["error"], r.text[:300]
    assert time.perf_counter() - t0 < 30.0  # refused from the sizes, not after a 24 h run


def test_the_openapi_body_has_the_aiding_loaders_keys(client):
    """One source of truth: the [aiding] table of the schema has exactly the keys of the aiding
    loader's model (inslab.aiding.settings.AidingIn and its measurement tables)."""
    from inslab.aiding.settings import AidingIn
    from inslab.lab.schema import _submodel

    doc = client.get("/openapi.json").json()
    op = doc["paths"]["/api/aided"]["post"]
    assert op["requestBody"]["content"]["application/json"]["schema"]["$ref"].endswith("/AidedScenario")
    assert {"200", "413", "415", "422", "429"} <= set(op["responses"])
    comp = doc["components"]["schemas"]
    assert set(comp["AidingTable"]["properties"]) == set(AidingIn.model_fields)
    assert comp["AidingTable"]["additionalProperties"] is False
    for name, field in AidingIn.model_fields.items():
        sub = _submodel(field.annotation)
        if sub is not None:
            title = "Aiding" + name.title().replace("_", "")
            assert set(comp[title]["properties"]) == set(sub.model_fields), name
    # the rest of the body is the scenario of every other operation
    scen = set(comp["Scenario"]["properties"])
    assert set(comp["AidedScenario"]["properties"]) == scen
    assert "doppler_scale" in client.post("/api/aided", json=parked_zupt_doppler()).json()["states"]


def test_a_prior_scalar_for_a_vector_factor_is_accepted(client):
    """The schema refuses nothing the loader accepts: a prior of one value for all the
    components, or the list of exactly all of them."""
    raw = default()
    raw["aiding"]["prior"]["gyro_drift"] = ["0.05 deg/h", "0.05 deg/h", "0.02 deg/h"]
    raw["aiding"]["prior"]["accel_bias"] = "50 ug"
    assert client.post("/api/aided", json=raw).status_code == 200
    raw["aiding"]["prior"]["accel_bias"] = ["50 ug"]
    r = client.post("/api/aided", json=raw)
    assert r.status_code == 422 and r.json()["key"].startswith("aiding.prior.accel_bias"), r.text[:300]


def test_numbers_stay_finite_in_json(client):
    d = client.post("/api/aided", json=parked_zupt_doppler()).json()
    inn = d["innovations"]
    # the fixes do not measure inside the outage (20-40 min) nor before their start (10 min)
    t = np.array(inn["t_s"])
    v = _arr(inn["position_fix.north_m"])
    assert np.all(np.isnan(v[(t >= 1200.0) & (t < 2400.0)])) and np.all(np.isnan(v[t < 600.0]))
    assert np.isfinite(v[t == 600.0]).all() and np.isfinite(v[t == 2400.0]).all()
    assert math.isfinite(d["final"]["alpha_z_arcmin"]["two_sigma"])
