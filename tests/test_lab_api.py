"""The lab's JSON API (inslab.lab): same numbers as the library, the CLI's messages, bounds,
access control, never a 500 for anything a user can type, eight users at once."""
import copy
import json
import math
import threading
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("fastapi")
pytest.importorskip("httpx")

import httpx  # noqa: E402
from fastapi.testclient import TestClient  # noqa: E402
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

import inslab  # noqa: E402
from inslab.config import ConfigError, load_scenario  # noqa: E402
from inslab.errors import FACTORS  # noqa: E402
from inslab.lab import Limits, create_app, resolve_access  # noqa: E402
from inslab.lab import service as S  # noqa: E402
from inslab.lab.app import STATIC, plotly_js  # noqa: E402
from conftest import free_port  # noqa: E402

BASE = "http://127.0.0.1:8050"


@pytest.fixture(scope="module")
def client():
    with TestClient(create_app(warm=False), base_url=BASE) as c:
        yield c


def default():
    return copy.deepcopy(S.default_raw())


def as_array(values):
    return np.array([np.nan if v is None else v for v in values], dtype=float)


def cli_message(raw):
    try:
        load_scenario(raw)
    except ConfigError as exc:
        return str(exc), exc.key
    raise AssertionError("scenario unexpectedly valid")


# -- same numbers as the library -------------------------------------------------------------
def test_simulate_returns_the_library_numbers(client):
    raw = default()
    raw["errors"]["gyro_drift"][1] = "0.02 deg/h"
    r = client.post("/api/simulate", json=raw)
    assert r.status_code == 200, r.text
    doc = r.json()
    res = inslab.simulate(load_scenario(raw))
    assert set(doc["columns"]) == set(res.columns)
    for name, col in res.columns.items():
        # JSON carries floats with all their bits (repr), so the numbers are identical
        np.testing.assert_array_equal(as_array(doc["columns"][name]), col, err_msg=name)
    assert doc["summary"] == res.summary()
    assert doc["warnings"] == []
    assert doc["steps"] == 36000 and doc["rows"] == 361


def test_spec_lines_follow_the_802m_figures(client):
    """The 802M lines and ratios, recomputed here from the figures' definitions."""
    raw = default()
    raw["run"]["duration"] = "2 h"
    doc = client.post("/api/simulate", json=raw).json()
    c = {k: as_array(v) for k, v in doc["columns"].items()}
    t = c["t_s"]
    figs = {f["key"]: f for f in doc["spec"]["figures"]}
    radial = np.hypot(c["err_north_m"], c["err_east_m"])
    coord = as_array(figs["coordinates"]["limit"])
    np.testing.assert_allclose(coord, 3700.0 * np.maximum(t, 3600.0) / 3600.0, rtol=1e-12)
    np.testing.assert_allclose(figs["coordinates"]["ratio"], np.max(radial / coord), rtol=1e-12)
    speed = as_array(figs["ground_speed"]["limit"])
    assert np.all(speed[t <= 3600.0] == 4.0) and np.all(np.isnan(speed[t > 3600.0]))
    # ground speed: the scalar along-track error |v + dv| - |v| (docs/specification.md §8), here from
    # the run's true velocity columns; the vector norm of the error is never smaller
    gs = np.abs(np.hypot(c["vn_mps"] + c["err_vn_mps"], c["ve_mps"] + c["err_ve_mps"]) - np.hypot(c["vn_mps"], c["ve_mps"]))
    np.testing.assert_allclose(figs["ground_speed"]["ratio"], np.max(gs[t <= 3600.0]) / 4.0, rtol=1e-9)
    assert figs["ground_speed"]["ratio"] <= np.max(np.hypot(c["err_vn_mps"], c["err_ve_mps"])[t <= 3600.0]) / 4.0
    # vertical 0.1 deg = 6 arcmin on sqrt(alpha_x^2 + alpha_y^2), the deviation of the vertical
    np.testing.assert_allclose(as_array(figs["vertical"]["limit"]), 6.0, rtol=1e-12)
    tilt = np.hypot(c["alpha_x_arcmin"], c["alpha_y_arcmin"])
    np.testing.assert_allclose(figs["vertical"]["ratio"], np.max(tilt) / 6.0, rtol=1e-12)
    heading = c["err_track_arcmin"] + c["alpha_z_arcmin"]
    np.testing.assert_allclose(as_array(doc["spec"]["series"]["heading_arcmin"]), np.abs(heading), rtol=1e-12)
    np.testing.assert_allclose(as_array(doc["spec"]["series"]["heading_error_arcmin"]), heading, rtol=1e-12)
    assert figs["parking_heading"]["at_start"]
    np.testing.assert_allclose(figs["parking_heading"]["ratio"], abs(heading[0]) / 15.0, rtol=1e-12)


def test_compare_returns_the_library_numbers(client):
    from inslab.errormodel.comparison import compare

    raw = default()
    r = client.post("/api/compare", json=raw)
    assert r.status_code == 200, r.text
    doc = r.json()
    cmp = compare(load_scenario(raw))
    assert doc["closed_kind"] == cmp.closed_kind
    for name, col in cmp.columns.items():
        np.testing.assert_array_equal(as_array(doc["columns"][name]), col, err_msg=name)
    bad = client.post("/api/compare?kind=nonsense", json=raw)
    assert bad.status_code == 422 and "kind" in bad.json()["error"]


def test_montecarlo_returns_the_library_numbers(client):
    from inslab.batch import monte_carlo

    raw = default()
    sig = {"gyro_drift": ["0.01 deg/h", "0.01 deg/h", "0 deg/h"], "accel_bias": ["50 ug", "50 ug"]}
    r = client.post("/api/montecarlo", json={"scenario": raw, "sigmas": sig, "members": 20, "seed": 7})
    assert r.status_code == 200, r.text
    doc = r.json()
    b = monte_carlo(load_scenario(raw), load_scenario({"errors": sig}).errors, 20, 7)
    stats = b.stats()
    for name in stats:
        for k in ("mean", "std", "two_sigma"):
            np.testing.assert_array_equal(as_array(doc["stats"][name][k]), stats[name][k], err_msg=f"{name}.{k}")
        np.testing.assert_array_equal(as_array(doc["final"][name]), b.columns[name][:, -1])
    for members in (0, 1001):
        r = client.post("/api/montecarlo", json={"scenario": raw, "sigmas": sig, "members": members})
        assert r.status_code == 422 and "members" in r.json()["error"]
    r = client.post("/api/montecarlo", json={"scenario": raw, "sigmas": {}, "members": 5})
    assert r.status_code == 422 and "every sigma is zero" in r.json()["error"]


def test_csv_is_the_cli_timeseries(client, tmp_path):
    from inslab.cli import main

    raw = default()
    raw["errors"]["azimuth"] = "3 arcmin"
    r = client.post("/api/simulate/csv", json=raw)
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/csv")
    path = tmp_path / "s.toml"
    path.write_text(S.to_toml(raw), encoding="utf-8")
    with pytest.raises(SystemExit) as ex:
        main(["run", str(path), "--out", str(tmp_path / "out")])
    assert ex.value.code == 0
    assert r.text == (tmp_path / "out" / "timeseries.csv").read_text(encoding="utf-8")


# -- scenario in and out ----------------------------------------------------------------------
def test_toml_download_and_upload_round_trip(client):
    raw = default()
    raw["motion"] = {"kind": "legs", "initial_speed": "200 m/s",
                     "legs": [{"duration": "10 min"}, {"duration": "5 min", "turn": "90 deg", "speed": "250 m/s"}]}
    r = client.post("/api/scenario/toml", json=raw)
    assert r.status_code == 200, r.text
    assert tomllib.loads(r.text) == raw
    back = client.post("/api/scenario/parse", json={"toml": r.text})
    assert back.status_code == 200 and back.json()["scenario"] == raw
    bad = client.post("/api/scenario/parse", json={"toml": "[run\nstep = 1"})
    assert bad.status_code == 422 and bad.json()["error"].startswith("invalid TOML")


def _close(a, b):
    if isinstance(a, tuple) or isinstance(b, tuple):
        return len(a) == len(b) and all(_close(x, y) for x, y in zip(a, b))
    if isinstance(a, float) and isinstance(b, float):
        # 13 significant digits written: relative 1e-12, or 1e-15 absolute for zeros
        return math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-15)
    if hasattr(a, "__dataclass_fields__"):
        return all(_close(getattr(a, f), getattr(b, f)) for f in a.__dataclass_fields__)
    return a == b


@pytest.mark.parametrize("name", ["factors", "requirements", "sphere", "day", "coriolis", "gravity", "i21", "refined"])
def test_scenario_to_raw_reads_back(name):
    from inslab.lab.tasks import preset
    from inslab.studies import STUDIES

    sc = STUDIES[name].default_scenario(False)
    back = load_scenario(S.scenario_to_raw(sc))
    assert _close(back, sc)
    raw = preset(name)
    assert _close(load_scenario(S.scenario_to_raw(load_scenario(raw))), load_scenario(raw))


# -- the CLI's messages, and never a 500 ---------------------------------------------------------
BAD_SCENARIOS = [
    {"errors": {"accel_bias": ["100 ug", "5 m"]}},
    {"errors": {"gyro_drift": ["0.01 deg/h", "0.01 deg/h"]}},
    {"errors": {"gyro_drif": ["0.01 deg/h", "0.01 deg/h", "0 deg/h"]}},
    {"run": {"step": "-1 s"}},
    {"run": {"step": "0.3 s", "output_interval": "1 s"}},
    {"start": {"latitude": "95 deg"}},
    {"motion": {"kind": "cruise"}},
    {"motion": {"kind": "route", "speed": "250 m/s", "to": {"latitude": "55.75 deg", "longitude": "37.62 deg"}}},
    {"motion": {"kind": "legs", "legs": []}},
    {"earth": {"model": "wgs-84"}},
    {"model": {"coriolis": "sometimes"}},
    {"runs": {}},
    {"run": {"duration": [1, 2]}},
    {"run": 5},
    {"errors": {"tilt": "1 arcmin"}},
]


@pytest.mark.parametrize("raw", BAD_SCENARIOS, ids=range(len(BAD_SCENARIOS)))
def test_bad_scenario_gets_the_cli_message(client, raw):
    message, key = cli_message(raw)
    for path in ("/api/simulate", "/api/validate", "/api/compare", "/api/scenario/toml", "/api/simulate/csv",
                 "/api/align"):
        r = client.post(path, json=raw)
        assert r.status_code == 422, (path, r.text)
        assert r.json()["error"] == message
        assert r.json().get("key") == key


def test_bad_scenario_message_is_what_the_cli_prints(client, tmp_path, capsys):
    """The same message as `inslab run` (which prefixes the file's path)."""
    from inslab.cli import main

    raw = {"errors": {"accel_bias": ["100 ug", "5 m"]}}
    path = tmp_path / "bad.toml"
    path.write_text(S.to_toml(raw), encoding="utf-8")
    with pytest.raises(SystemExit) as ex:
        main(["run", str(path), "--out", str(tmp_path / "o")])
    assert ex.value.code == 2
    printed = capsys.readouterr().err.strip()
    api = client.post("/api/simulate", json=raw).json()["error"]
    assert printed == f"error: {path}: {api}"


RAW_BODIES = [b"", b"{", b"nul", b"[1, 2]", b'"text"', b"42", b"null", b"true", b'{"run": }', b"\xff\xfe",
              b'{"run": {"duration": NaN}}', b'{"run": {"duration": Infinity}}', b"{" * 5000,
              json.dumps({"errors": {"tilt": ["1e308 arcmin", "1e308 arcmin"]}}).encode(),
              json.dumps({"errors": {"tilt": ["80 deg", "80 deg"]}, "run": {"duration": "2 h"}}).encode(),
              json.dumps({"start": {"latitude": "90 deg"}, "motion": {"kind": "cruise", "speed": "250 m/s"}}).encode(),
              json.dumps({"run": {"duration": "1e400 s"}}).encode(),
              json.dumps({"run": {"step": "1e-300 s", "duration": "1 s"}}).encode(),
              json.dumps({"run": {"integrator": None}}).encode(),
              json.dumps({"motion": {"kind": "legs", "legs": [{"duration": "1 h", "turn": "1e9 deg"}]}}).encode(),
              json.dumps({"earth": {"model": "sphere", "radius": "1 m"}}).encode(),
              json.dumps({"earth": {"gravity": "1e-30 m/s^2"}}).encode(),
              json.dumps({"errors": {"position": ["1e7 m", "1e7 m"]}}).encode(),
              "{\"start\": {\"latitude\": \"55° 45′\"}}".encode(),
              json.dumps({"a" * 1000: {"b": [[[[]]]]}}).encode()]
POST_PATHS = ["/api/simulate", "/api/compare", "/api/validate", "/api/montecarlo", "/api/scenario/toml",
              "/api/scenario/parse", "/api/jobs", "/api/simulate/csv", "/api/align", "/api/covariance"]


@pytest.mark.parametrize("body", RAW_BODIES, ids=range(len(RAW_BODIES)))
def test_anything_typed_gets_an_answer_not_a_500(client, body):
    for path in POST_PATHS:
        r = client.post(path, content=body, headers={"Content-Type": "application/json"})
        assert r.status_code < 500, (path, body[:80], r.text)  # busy is 429
        if r.status_code >= 400:
            assert isinstance(r.json()["error"], str) and r.json()["error"], (path, r.text)


def test_wrong_types_of_request_fields(client):
    cases = [("/api/montecarlo", {"sigmas": {"tilt": ["1 arcmin", "1 arcmin"]}, "members": "ten"}),
             ("/api/montecarlo", {"sigmas": {"tilt": ["1 arcmin", "1 arcmin"]}, "members": 2.5}),
             ("/api/montecarlo", {"sigmas": [1], "members": 3}),
             ("/api/montecarlo", {"sigmas": {"tilt": "x"}, "members": 3, "colour": "red"}),
             ("/api/jobs", {"kind": "explode"}),
             ("/api/jobs", {"kind": "study", "study": "nonexistent"}),
             ("/api/jobs", {"kind": "report", "studies": ["nope"]}),
             ("/api/jobs", {"kind": "report", "lang": "de"}),
             ("/api/scenario/parse", {"toml": 5}),
             ("/api/scenario/parse", {"text": "x"})]
    for path, body in cases:
        r = client.post(path, json=body)
        assert r.status_code == 422, (path, body, r.text)
        assert r.json()["error"]
    assert client.get("/api/jobs/doesnotexist").status_code == 404
    assert client.get("/api/jobs/x/files/..%2F..%2Fetc%2Fpasswd").status_code == 404
    assert client.get("/api/tasks/nonexistent/preset").status_code == 404
    assert client.get("/api/tasks/factors/preset?factor=99").status_code == 422
    assert client.get("/api/tasks?lang=de").status_code == 422
    assert client.get("/nothing-here").json()["error"]
    assert client.put("/api/simulate", json={}).status_code == 405


_json_leaf = st.one_of(st.none(), st.booleans(), st.integers(-10**30, 10**30), st.floats(allow_nan=False, allow_infinity=False),
                       st.text(max_size=30), st.sampled_from(["1 h", "0.1 s", "5 m", "100 ug", "deg", "", "1e999 s",
                                                              "-0 arcmin", "NaN deg/h", "parked", "legs"]))
_json_value = st.recursive(_json_leaf, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                               st.dictionaries(st.text(max_size=12), inner, max_size=4)),
                           max_leaves=12)
_keys = ["run.duration", "run.step", "run.output_interval", "run.integrator", "start.latitude", "start.track",
         "motion.kind", "motion.speed", "motion.to", "motion.legs", "earth.model", "earth.gravity", "model.coriolis",
         "model.earth", "model.sphere_radius"] + [f"errors.{k}" for k in FACTORS]


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(st.lists(st.tuples(st.sampled_from(_keys), _json_value), max_size=3))
def test_random_values_at_any_key_never_fail_the_server(client, pairs):
    raw = {}
    for key, value in pairs:
        section, name = key.split(".")
        if not isinstance(raw.setdefault(section, {}), dict):
            continue
        raw[section][name] = value
    r = client.post("/api/validate", json=raw)
    assert r.status_code in (200, 422), r.text
    if r.status_code == 422:
        assert r.json()["error"] == cli_message(raw)[0] or r.json()["error"].startswith("run too large")


# extreme but well-formed values: the run itself must fail cleanly (422), not the server
EXTREME = {
 "run.duration": ["1 s", "0.1 s", "10 min", "2 h", "1e-9 s"],
 "run.step": ["0.1 s", "1 s", "10 s", "100 s", "1e-3 s"],
 "run.output_interval": ["10 s", "100 s", "1 s", "1000 s"],
 "run.integrator": ["rectangle", "heun", "rk4"],
 "start.latitude": ["90 deg", "-90 deg", "89.9999 deg", "0 deg", "1e-12 deg"],
 "start.longitude": ["180 deg", "-180 deg", "1e6 deg"],
 "start.altitude": ["-6000 km", "1e7 m", "0 m", "-6371 km"],
 "motion.kind": ["parked", "cruise", "route", "legs"],
 "motion.speed": ["1e-9 m/s", "250 m/s", "1e6 m/s", "8000 m/s"],
 "motion.to": [{"latitude": "-55 deg", "longitude": "-142 deg"}, {"latitude": "90 deg", "longitude": "0 deg"}, {"latitude": "55.7500001 deg", "longitude": "37.62 deg"}],
 "motion.legs": [[{"duration": "1 h", "turn": "1e6 deg", "speed": "1e5 m/s"}], [{"duration": "1 s", "climb_rate": "1e6 m/s"}], [{"duration": "1e-6 s"}]],
 "earth.model": ["sphere", "PZ90", "Krasovsky"],
 "earth.radius": ["1 m", "1e12 m"],
 "earth.gravity": ["1e-30 m/s^2", "1e6 m/s^2", "normal"],
 "model.earth": ["sphere", "same"], "model.sphere_radius": ["1 m", "mean"],
 "errors.tilt": [["90 deg", "90 deg"], ["1e5 arcmin", "0 arcmin"], ["180 deg", "180 deg"]],
 "errors.gyro_drift": [["1e6 deg/h", "0 deg/h", "0 deg/h"], ["1 deg/s", "1 deg/s", "1 deg/s"]],
 "errors.accel_bias": [["1e9 ug", "0 ug"], ["100 g", "100 g"]],
 "errors.position": [["1e7 m", "1e7 m"], ["90 deg", "180 deg"]],
 "errors.velocity": [["1e6 m/s", "0 m/s"]],
 "errors.correction_gain": [["-1e6 ppm", "-1e6 ppm", "-1e6 ppm"], ["1e9 ppm", "0 ppm", "0 ppm"]],
 "errors.integrator1_gain": [["-1e6 ppm", "-1e6 ppm"]],
 "errors.accel_scale": [["1e12 ppm", "1e12 ppm"]],
}


def test_extreme_values_are_run_or_refused_never_a_500(client):
    import random

    rng = random.Random(20261215)
    keys = list(EXTREME)
    seen = set()
    for i in range(80):
        raw = {}
        for k in rng.sample(keys, rng.randint(1, 5)):
            section, name = k.split(".")
            raw.setdefault(section, {})[name] = rng.choice(EXTREME[k])
        for path in ("/api/simulate",) + (("/api/compare",) if i % 4 == 0 else ()):
            r = client.post(path, json=raw)
            assert r.status_code in (200, 422), (path, raw, r.text)
            seen.add(r.status_code)
            if r.status_code == 200 and path == "/api/simulate":  # a run that went through is finite
                assert all(v is not None and math.isfinite(v) for v in r.json()["columns"]["err_north_m"])
    assert seen == {200, 422}  # both kinds occur: the sample is not all rejects


# -- bounds -------------------------------------------------------------------------------------
def test_body_size_is_bounded():
    with TestClient(create_app(warm=False, limits=Limits(max_body_bytes=1000)), base_url=BASE) as c:
        r = c.post("/api/simulate", json={"run": {"duration": "1 h"}, "pad": "x" * 2000})
        assert r.status_code == 413 and "1000 bytes" in r.json()["error"]

        def chunks():  # no Content-Length: the bound still holds
            for _ in range(10):
                yield b" " * 200

        r = c.post("/api/simulate", content=chunks(), headers={"Content-Type": "application/json"})
        assert r.status_code == 413


def test_run_size_is_bounded_before_running(client):
    r = client.post("/api/simulate", json={"run": {"duration": "30 h", "step": "0.01 s"}})
    assert r.status_code == 422
    assert r.json()["error"].startswith("run too large: 10,800,000 integration steps")
    r = client.post("/api/simulate", json={"run": {"duration": "24 h", "step": "1 s", "output_interval": "1 s"}})
    assert r.status_code == 422 and "86,401 output rows" in r.json()["error"]
    r = client.post("/api/montecarlo", json={"scenario": {"run": {"duration": "20 h", "step": "0.1 s", "output_interval": "60 s"}},
                                             "sigmas": {"azimuth": "1 arcmin"}, "members": 1000})
    assert r.status_code == 422 and "member-steps" in r.json()["error"]


def test_post_must_be_json(client):
    r = client.post("/api/simulate", content=b"{}", headers={"Content-Type": "text/plain"})
    assert r.status_code == 415
    r = client.post("/api/simulate", data={"run": "x"})
    assert r.status_code == 415


# -- access --------------------------------------------------------------------------------------
def test_token_is_required_when_set():
    with TestClient(create_app(warm=False, token="s3cret", allowed_hosts=()), base_url="http://10.1.2.3:8050") as c:
        for path in ("/", "/api/health", "/static/lab.js", "/docs"):
            r = c.get(path)
            assert r.status_code == 401, path
            assert "token" in r.json()["error"]
        assert c.post("/api/simulate", json={}).status_code == 401
        assert c.get("/api/health", headers={"Authorization": "Bearer wrong"}).status_code == 401
        assert c.get("/api/health", headers={"Authorization": "Bearer s3cret"}).status_code == 200
        assert c.get("/api/health", headers={"X-Inslab-Token": "s3cret"}).status_code == 200
        r = c.get("/?token=s3cret")  # the printed address: sets a cookie for the page's own requests
        assert r.status_code == 200 and "inslab_token" in r.headers.get("set-cookie", "")
        assert c.get("/api/health").status_code == 200  # the cookie now


def test_without_token_only_loopback_host_names():
    with TestClient(create_app(warm=False), base_url="http://evil.example:8050") as c:
        r = c.get("/api/health")
        assert r.status_code == 403 and "loopback" in r.json()["error"]
    for base in ("http://localhost:8050", "http://127.0.0.1:8050", "http://[::1]:8050"):
        with TestClient(create_app(warm=False), base_url=base) as c:
            assert c.get("/api/health").status_code == 200, base


def test_resolve_access():
    assert resolve_access("127.0.0.1", None) == (None, False)
    assert resolve_access("localhost", None) == (None, False)
    assert resolve_access("::1", None) == (None, False)
    assert resolve_access("127.0.0.1", "abc") == ("abc", False)
    assert resolve_access("0.0.0.0", "abc") == ("abc", False)
    token, generated = resolve_access("0.0.0.0", None)
    assert generated and len(token) >= 20
    assert resolve_access("192.168.1.5", None)[1]
    assert resolve_access("0.0.0.0", None)[0] != token  # random
    with pytest.raises(ValueError):
        resolve_access("0.0.0.0", "  ")


def test_cli_lab_bad_option(capsys):
    from inslab.cli import main

    with pytest.raises(SystemExit) as ex:
        main(["lab", "--lang", "de", "--no-browser"])
    assert ex.value.code == 2
    assert "--lang 'de'" in capsys.readouterr().err


# -- the page and its files ------------------------------------------------------------------------
def test_page_and_static_files_are_served_offline(client):
    r = client.get("/")
    assert r.status_code == 200 and 'data-action="run"' in r.text
    assert client.get("/static/vendor/plotly.min.js").content == plotly_js().read_bytes()
    for name in ("lab.js", "lab.css", "i18n.js"):
        assert client.get(f"/static/{name}").status_code == 200
    # nothing is fetched from the network: no absolute URL in the page or its scripts
    for path in STATIC.iterdir():
        text = path.read_text(encoding="utf-8")
        assert "http://" not in text and "https://" not in text and "//cdn" not in text, path.name
    assert client.get("/docs").status_code == 200
    schema = client.get("/openapi.json").json()
    for p in ("/api/simulate", "/api/compare", "/api/montecarlo", "/api/health", "/api/jobs"):
        assert p in schema["paths"]


def test_meta_lists_every_factor_with_its_units(client):
    meta = client.get("/api/meta").json()
    assert [f["key"] for f in meta["factors"]] == list(FACTORS)
    for f in meta["factors"]:
        assert f["unit"] == FACTORS[f["key"]].display_unit and f["size"] == FACTORS[f["key"]].size
    assert meta["default_scenario"] == S.default_raw()
    assert len(meta["manual_factors"]) == 14  # the 13 factors, with 2b (track input) listed apart


def test_tasks_are_guided_pages(client):
    from inslab.report import QUESTIONS
    from inslab.studies import STUDIES

    for lang in ("en", "ru"):
        tasks = client.get(f"/api/tasks?lang={lang}").json()
        assert [t["study"] for t in tasks] == list(STUDIES)
        for t in tasks:
            assert t["title"] and t["goal"] and t["set"] and t["look"] and t["questions"], t["study"]
            for q in t["questions"]:
                assert q["q"] == QUESTIONS[lang][q["n"] - 1][0]
            if lang == "ru":
                assert any("а" <= ch <= "я" for ch in t["set"][0].lower())
    for t in tasks:
        raw = client.get(f"/api/tasks/{t['study']}/preset").json()
        r = client.post("/api/validate", json=raw)
        assert r.status_code == 200, (t["study"], r.text)
    for f in client.get("/api/meta").json()["manual_factors"]:
        raw = client.get(f"/api/tasks/factors/preset?factor={f['number']}").json()
        sc = load_scenario(raw)
        assert sc.errors.nonzero() == [f["key"]]
        assert (sc.motion.kind != "parked") == f["needs_motion"]


# -- jobs ---------------------------------------------------------------------------------------------
def _wait(c, job_id, timeout):
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        st = c.get(f"/api/jobs/{job_id}?wait=1").json()
        if st["state"] not in ("queued", "running"):
            return st
    raise AssertionError(f"job {job_id} still running after {timeout} s")


def test_simulate_job_gives_the_same_result(client):
    raw = default()
    raw["run"]["duration"] = "4 h"
    st = client.post("/api/jobs", json={"kind": "simulate", "scenario": raw}).json()
    st = _wait(client, st["id"], 60)
    assert st["state"] == "done" and st["progress"] == 1.0
    assert st["result"] == client.post("/api/simulate", json=raw).json()
    # a value the API's schema refuses (not a number): refused at once, with the CLI's message
    bad = client.post("/api/jobs?wait=2", json={"kind": "simulate", "scenario": {"run": {"step": "x"}}})
    assert bad.status_code == 422 and bad.json()["error"] == cli_message({"run": {"step": "x"}})[0]
    # schema-valid, refused by the loader (a length for a time): the job fails with the CLI's message
    bad = client.post("/api/jobs?wait=2", json={"kind": "simulate", "scenario": {"run": {"step": "1 m"}}}).json()
    bad = _wait(client, bad["id"], 30)
    assert bad["state"] == "failed" and bad["error"] == cli_message({"run": {"step": "1 m"}})[0]


def test_report_job_makes_a_pdf(client):
    r = client.post("/api/jobs", json={"kind": "report", "studies": ["coriolis"], "lang": "ru", "quick": True})
    assert r.status_code == 200, r.text
    st = _wait(client, r.json()["id"], 240)
    assert st["state"] == "done", st
    assert "report.pdf" in st["files"]
    pdf = client.get(f"/api/jobs/{st['id']}/files/report.pdf")
    assert pdf.status_code == 200 and pdf.content[:5] == b"%PDF-"
    assert client.get(f"/api/jobs/{st['id']}/files/params.json").status_code == 404


def test_one_study_process_at_a_time_and_cancel(client):
    first = client.post("/api/jobs", json={"kind": "study", "study": "gravity", "quick": True})
    assert first.status_code == 200, first.text
    second = client.post("/api/jobs", json={"kind": "report", "studies": ["gravity"]})
    assert second.status_code == 429 and "one at a time" in second.json()["error"]
    assert int(second.headers["retry-after"]) >= 1
    st = client.delete(f"/api/jobs/{first.json()['id']}").json()
    assert st["state"] == "cancelled"
    assert client.get(f"/api/jobs/{first.json()['id']}").status_code == 404  # deleted: gone
    again = client.post("/api/jobs", json={"kind": "study", "study": "gravity"})  # a cancelled job is not running
    assert again.status_code == 200
    client.delete(f"/api/jobs/{again.json()['id']}")


# -- eight users at once ----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def live_server():
    import uvicorn

    port = free_port()
    server = uvicorn.Server(uvicorn.Config(create_app(warm=False), host="127.0.0.1", port=port, log_level="warning"))
    th = threading.Thread(target=server.run, daemon=True)
    th.start()
    t_end = time.monotonic() + 30
    while not server.started:
        assert time.monotonic() < t_end, "server did not start"
        time.sleep(0.05)
    yield f"http://127.0.0.1:{port}"
    server.should_exit = True
    th.join(10)


def test_eight_concurrent_users_get_their_own_results(live_server):
    n = 8
    scenarios = []
    for k in range(n):
        raw = default()
        raw["errors"]["gyro_drift"] = [f"{0.005 * (k + 1)} deg/h", "0 deg/h", f"{0.01 * k} deg/h"]
        raw["errors"]["azimuth"] = f"{k} arcmin"
        scenarios.append(raw)
    barrier = threading.Barrier(n + 1)
    out = [None] * (n + 1)

    def user(k, raw, path="/api/simulate"):
        with httpx.Client(base_url=live_server, timeout=60) as c:
            barrier.wait(30)
            out[k] = c.post(path, json=raw)

    threads = [threading.Thread(target=user, args=(k, raw)) for k, raw in enumerate(scenarios)]
    threads.append(threading.Thread(target=user, args=(n, {"errors": {"tilt": "oops"}})))  # a bad one among them
    for th in threads:
        th.start()
    for th in threads:
        th.join(60)
    for k, raw in enumerate(scenarios):
        assert out[k] is not None and out[k].status_code == 200, out[k] and out[k].text
        mine = inslab.simulate(load_scenario(raw))
        for name in ("err_north_m", "err_east_m", "alpha_z_arcmin"):
            np.testing.assert_array_equal(as_array(out[k].json()["columns"][name]), mine[name], err_msg=f"user {k}")
    assert out[n].status_code == 422
    with httpx.Client(base_url=live_server, timeout=10) as c:  # the bad input did not stop the server
        assert c.get("/api/health").json()["status"] == "ok"


# -- packaging ---------------------------------------------------------------------------------------
@pytest.mark.slow
def test_a_wheel_ships_the_page(tmp_path):
    """A non-editable install gets the page's files (package data in pyproject.toml)."""
    import subprocess
    import sys
    import zipfile

    root = Path(__file__).resolve().parents[1]
    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", str(root), "--no-deps", "-q", "-w", str(tmp_path)],
                          capture_output=True, text=True, timeout=300)
    if proc.returncode != 0:
        text = proc.stdout + proc.stderr
        if any(s in text for s in ("No matching distribution", "Could not find a version", "NewConnectionError",
                                   "Temporary failure in name resolution")):
            pytest.skip("building a wheel needs setuptools from the package index, which is not reachable")
        raise AssertionError(text)
    names = zipfile.ZipFile(next(tmp_path.glob("inslab-*.whl"))).namelist()
    for f in STATIC.iterdir():
        assert f"inslab/lab/static/{f.name}" in names


def test_cli_lab_off_loopback_prints_a_token(monkeypatch, capsys):
    """`inslab lab --host 0.0.0.0` without --token generates one, prints it, and the app requires it
    (uvicorn is replaced by a stub: tests bind loopback only)."""
    import uvicorn

    from inslab.cli import main

    seen = {}

    def fake_run(app, host, port, **kw):
        seen.update(app=app, host=host, port=port)

    monkeypatch.setattr(uvicorn, "run", fake_run)
    with pytest.raises(SystemExit) as ex:
        main(["lab", "--host", "0.0.0.0", "--port", "8123", "--no-browser"])
    assert ex.value.code == 0
    out = capsys.readouterr().out
    token = seen["app"].state.token
    assert seen["host"] == "0.0.0.0" and seen["port"] == 8123 and token
    assert f"access token (required for every request): {token}" in out
    assert f"http://127.0.0.1:8123/?lang=en&token={token}" in out
    with TestClient(seen["app"], base_url="http://192.0.2.1:8123") as c:
        assert c.get("/api/health").status_code == 401
        assert c.get("/api/health", headers={"Authorization": f"Bearer {token}"}).status_code == 200
    seen.clear()
    with pytest.raises(SystemExit):
        main(["lab", "--no-browser"])
    assert seen["host"] == "127.0.0.1" and seen["app"].state.token is None


# -- alignment (POST /api/align) --------------------------------------------------------------
def aligned_raw(mode="normal_15"):
    raw = default()
    raw["errors"].pop("tilt", None)
    raw["errors"].pop("azimuth", None)
    raw["errors"]["gyro_drift"] = ["0.01 deg/h", "-0.02 deg/h", "0.05 deg/h"]
    raw["errors"]["accel_bias"] = ["50 ug", "-30 ug"]
    raw["alignment"] = {"mode": mode, "initial_tilt": ["30 arcmin", "-20 arcmin"], "initial_azimuth": "2 deg"}
    return raw


@pytest.mark.parametrize("mode", ["normal_15", "double_gyrocompassing"])
def test_align_returns_the_library_numbers(client, mode):
    """Same numbers as inslab.alignment.run.align (what `inslab align` runs), to the last bit."""
    from inslab.alignment.run import COLUMNS, align

    raw = aligned_raw(mode)
    r = client.post("/api/align", json=raw)
    assert r.status_code == 200, r.text
    doc = r.json()
    res = align(load_scenario(raw))
    assert list(doc["columns"]) == list(COLUMNS) == list(res.columns)
    for name, col in res.columns.items():
        np.testing.assert_array_equal(as_array(doc["columns"][name]), col, err_msg=name)
    assert doc["final"] == res.final
    # the final angles are the last row of the angle columns (not a separate computation)
    for k in ("alpha_x_arcmin", "alpha_y_arcmin", "alpha_z_arcmin"):
        assert doc["final"][k] == doc["columns"][k][-1]
    assert doc["summary"] == json.loads(json.dumps(res.summary()))
    assert doc["summary"]["mode"] == mode and (doc["summary"]["double_gyrocompassing"] is not None) == res.mode.double
    assert doc["mode"]["name"] == mode and doc["mode"]["duration_s"] == res.mode.duration
    assert doc["warnings"] == []
    assert doc["rows"] == len(res.columns["t_s"]) and doc["steps"] == round(res.mode.duration / 0.1)


def test_align_with_noise_returns_the_covariance_band(client):
    """With [noise] the answer carries the +-2 sigma band of each angle: the noise-free alignment
    (the library's run without the noise) -+ the alignment covariance's 2 sigma (the library's
    alignment_covariance), to the last bit; without noise no band."""
    from inslab.alignment.covariance import alignment_covariance
    from inslab.alignment.run import align
    from inslab.scenario import NoiseSettings

    raw = aligned_raw("normal_10")
    assert client.post("/api/align", json=raw).json()["band"] is None
    raw["noise"] = {"gyro_arw": ["0.005 deg/h**0.5"] * 3, "gyro_bias_instability": ["0.005 deg/h"] * 3}
    r = client.post("/api/align", json=raw)
    assert r.status_code == 200, r.text
    doc = r.json()
    sc = load_scenario(raw)
    quiet = align(sc.replace(noise=NoiseSettings()))
    cov = alignment_covariance(sc)
    for c in ("alpha_x_arcmin", "alpha_y_arcmin", "alpha_z_arcmin"):
        b = doc["band"][c]
        np.testing.assert_array_equal(as_array(b["mean"]), quiet.columns[c], err_msg=c)
        np.testing.assert_array_equal(as_array(b["two_sigma"]), cov.two_sigma(c), err_msg=c)
        np.testing.assert_array_equal(as_array(b["hi"]), quiet.columns[c] + cov.two_sigma(c), err_msg=c)
        np.testing.assert_array_equal(as_array(b["lo"]), quiet.columns[c] - cov.two_sigma(c), err_msg=c)
    # the realisation differs from the noise-free run (the noise acted) and the summary says so
    assert doc["columns"]["alpha_z_arcmin"][-1] != quiet.columns["alpha_z_arcmin"][-1]
    assert doc["summary"]["noise"]["gyro_arw"][0] > 0


def test_align_mode_parameter_is_the_cli_mode_option(client):
    """?mode= overrides [alignment] mode like `inslab align --mode` (same numbers as the library
    run of the scenario with that mode written in its table); without a table it makes one."""
    from inslab.alignment.run import align

    raw = aligned_raw("normal_15")
    doc = client.post("/api/align?mode=emergency", json=raw).json()
    res = align(load_scenario(aligned_raw("emergency")))
    assert doc["summary"]["mode"] == "emergency"
    np.testing.assert_array_equal(as_array(doc["columns"]["alpha_y_arcmin"]), res.columns["alpha_y_arcmin"])
    bare = default()
    bare["errors"].pop("tilt", None)
    bare["errors"].pop("azimuth", None)
    r = client.post("/api/align?mode=accelerated", json=bare)
    assert r.status_code == 200, r.text
    assert r.json()["final"] == align(load_scenario({**bare, "alignment": {"mode": "accelerated"}})).final


def _cli_align_error(tmp_path, raw, *args):
    from inslab.cli import main

    path = tmp_path / "align.toml"
    path.write_text(S.to_toml(raw), encoding="utf-8")
    with pytest.raises(SystemExit) as ex:
        main(["align", str(path), "--out", str(tmp_path / "o"), *args])
    assert ex.value.code == 2
    return path


def test_align_bad_input_gets_the_cli_message(client, tmp_path, capsys):
    # an [alignment] table and an initial platform angle in [errors]
    raw = aligned_raw()
    raw["errors"]["tilt"] = ["1 arcmin", "1 arcmin"]
    # latitude above 89 deg for a gyrocompassing mode
    polar = aligned_raw()
    polar["start"]["latitude"] = "89.5 deg"
    # an unknown mode in the table
    named = aligned_raw("nomral_15")
    for bad in (raw, polar, named):
        message, key = cli_message(bad)
        r = client.post("/api/align", json=bad)
        assert r.status_code == 422 and r.json() == {"error": message, "key": key}
        path = _cli_align_error(tmp_path, bad)
        assert capsys.readouterr().err.strip() == f"error: {path}: {message}"
    assert "errors.tilt" in cli_message(raw)[0] and "89 deg" in cli_message(polar)[0]
    # the mode parameter: the message of `inslab align --mode`, naming the request's `mode` (no "--")
    good = aligned_raw()
    r = client.post("/api/align?mode=nomral_15", json=good)
    assert r.status_code == 422 and r.json()["key"] == "mode"
    _cli_align_error(tmp_path, good, "--mode", "nomral_15")
    assert capsys.readouterr().err.strip().replace("--mode", "mode") == "error: " + r.json()["error"]
    good["alignment"]["stages"] = {"level": {"duration": "60 s"}}
    r = client.post("/api/align?mode=emergency", json=good)
    assert r.status_code == 422 and "overrides stages" in r.json()["error"]
    _cli_align_error(tmp_path, good, "--mode", "emergency")
    assert capsys.readouterr().err.strip().replace("--mode", "mode") == "error: " + r.json()["error"]
    # the mode override to a gyrocompassing mode at 89.5 deg is refused too (a 422, not a 500)
    calm = aligned_raw("emergency")
    calm["start"]["latitude"] = "89.5 deg"
    assert client.post("/api/align", json=calm).status_code == 200
    r = client.post("/api/align?mode=normal_10", json=calm)
    assert r.status_code == 422 and "89 deg" in r.json()["error"]
    # no [alignment] table and no mode
    bare = default()
    bare["errors"].pop("tilt", None)
    bare["errors"].pop("azimuth", None)
    r = client.post("/api/align", json=bare)
    assert r.status_code == 422 and "no [alignment] table" in r.json()["error"]


def test_align_run_size_is_bounded_before_running(client):
    # 10^6 s of levelling at 0.01 s: 10^8 steps (the lab's bound is 10^7)
    raw = aligned_raw("emergency")
    raw["alignment"].update({"step": "0.01 s", "output_interval": "1000 s",
                             "stages": {"level": {"duration": "1000000 s"}}})
    t0 = time.monotonic()
    r = client.post("/api/align", json=raw)
    assert r.status_code == 422 and r.json()["error"].startswith("alignment too large: 100,000,000 integration steps")
    assert time.monotonic() - t0 < 5.0  # refused before running (the run would take minutes)
    # the same alignment before navigation is bounded in /api/simulate and /api/validate too
    for path in ("/api/simulate", "/api/validate"):
        r = client.post(path, json=raw)
        assert r.status_code == 422 and "alignment too large" in r.json()["error"], path
    # 15 min output every step: 9001 rows at 0.1 s; at 0.02 s, 45 001 > 20 000
    raw = aligned_raw()
    raw["alignment"].update({"step": "0.02 s", "output_interval": "0.02 s"})
    r = client.post("/api/align", json=raw)
    assert r.status_code == 422 and "45,001 output rows" in r.json()["error"]


def test_meta_lists_the_alignment_modes(client):
    from inslab.alignment import MODES

    assert client.get("/api/meta").json()["choices"]["alignment.mode"] == list(MODES)


# -- covariance analysis (POST /api/covariance) ----------------------------------------------
NOISE = {"gyro_arw": "0.002 deg/h**0.5", "gyro_bias_instability": ["0.003 deg/h", "0.003 deg/h", "0.005 deg/h"],
         "gyro_correlation_time": "600 s", "accel_vrw": "20 ug/Hz**0.5", "accel_bias_instability": "30 ug"}
SIGMAS = {"tilt": ["1 arcmin", "1 arcmin"], "gyro_drift": ["0.01 deg/h", "0.01 deg/h", "0.02 deg/h"],
          "accel_bias": ["50 ug", "50 ug"]}


def covariance_raw(kind):
    raw = default()
    raw["noise"] = copy.deepcopy(NOISE)
    if kind == "cruise":
        raw["motion"] = {"kind": "cruise", "speed": "250 m/s"}
    return raw


def _sigma_file(tmp_path, table, name="sigmas.toml"):
    path = tmp_path / name
    path.write_text(S.to_toml(table), encoding="utf-8")
    return path


@pytest.mark.parametrize("kind", ["parked", "cruise"])
def test_covariance_returns_the_library_numbers(client, tmp_path, kind):
    """Same numbers as inslab.covariance of the same scenario with the sigma file read by the
    CLI's reader (load_sigmas), to the last bit; the budget is CovarianceResult.share."""
    from inslab.config import load_sigmas
    from inslab.errormodel.covariance import COLUMNS

    raw = covariance_raw(kind)
    r = client.post("/api/covariance", json={"scenario": raw, "sigmas": {"errors": SIGMAS}})
    assert r.status_code == 200, r.text
    doc = r.json()
    res = inslab.covariance(load_scenario(raw), load_sigmas(_sigma_file(tmp_path, {"errors": SIGMAS})))
    assert doc["method"] == res.method == ("expm" if kind == "parked" else "rk4")
    assert doc["sources"] == res.sources == ["tilt", "gyro_drift", "accel_bias", "gyro_arw", "gyro_bias_instability",
                                             "accel_vrw", "accel_bias_instability"]
    cols = res.columns()
    assert list(doc["columns"]) == list(cols)  # the columns of covariance.csv, in its order
    for name, col in cols.items():
        np.testing.assert_array_equal(as_array(doc["columns"][name]), col, err_msg=name)
    assert list(doc["budget"]) == list(COLUMNS)
    for c in COLUMNS:
        for s in res.sources:
            np.testing.assert_array_equal(as_array(doc["budget"][c][s]), res.share(s, c), err_msg=f"{c}.{s}")
    assert doc["units"]["err_north_m"] == "m" and doc["units"]["err_vn_mps"] == "m/s"
    assert doc["units"]["alpha_z_arcmin"] == "arcmin"
    assert doc["rows"] == 361 and doc["steps"] == 36000
    assert (doc["samples"] == 0) == (kind == "parked")
    # the [errors] table itself (as /api/montecarlo takes it) is the same request
    same = client.post("/api/covariance", json={"scenario": raw, "sigmas": SIGMAS}).json()
    assert same["columns"] == doc["columns"]


def test_covariance_of_one_constant_is_the_direct_response(client):
    """An independent check: with one random constant only, 1 sigma of a column is |the
    direct run's error| with that constant set at +1 sigma (the linear model is linear in the
    constant). Parked 1 h, gyro drift 0.02 deg/h: the direct run differs from the linear model
    by second-order terms (alpha ~ 1 arcmin: relative ~ alpha = 3e-4), hence 1e-3 of the peak."""
    raw = default()
    for key, info in FACTORS.items():
        raw["errors"][key] = f"0 {info.display_unit}" if info.size == 1 else [f"0 {info.display_unit}"] * info.size
    sig = {"gyro_drift": ["0 deg/h", "0.02 deg/h", "0 deg/h"]}
    doc = client.post("/api/covariance", json={"scenario": raw, "sigmas": sig}).json()
    raw["errors"]["gyro_drift"] = sig["gyro_drift"]
    direct = client.post("/api/simulate", json=raw).json()["columns"]
    for c in ("err_north_m", "err_east_m", "err_vn_mps", "alpha_x_arcmin", "alpha_z_arcmin"):
        std = as_array(doc["columns"][f"{c}.std"])
        d = np.abs(as_array(direct[c]))
        assert np.max(std) > 0
        np.testing.assert_allclose(std, d, rtol=0, atol=1e-3 * np.max(d), err_msg=c)
        np.testing.assert_array_equal(as_array(doc["columns"][f"{c}.two_sigma"]), 2.0 * std)
        np.testing.assert_array_equal(as_array(doc["budget"][c]["gyro_drift"])[1:], 1.0)


def _cli_covariance_error(tmp_path, raw, sigma_path=None):
    from inslab.cli import main

    path = tmp_path / "scenario.toml"
    path.write_text(S.to_toml(raw), encoding="utf-8")
    args = ["covariance", str(path), "--out", str(tmp_path / "o")]
    if sigma_path is not None:
        args += ["--sigma-file", str(sigma_path)]
    with pytest.raises(SystemExit) as ex:
        main(args)
    assert ex.value.code == 2
    return path


def test_covariance_bad_input_gets_the_cli_message(client, tmp_path, capsys):
    good = covariance_raw("parked")
    # a bad scenario (a noise density without an angle unit; a noise table with the exact platform)
    bad_noise = covariance_raw("parked")
    bad_noise["noise"]["gyro_arw"] = ["0.002 deg/h**0.5", "3 m", "0.002 deg/h**0.5"]
    exact = covariance_raw("parked")
    exact["model"]["platform"] = "exact"
    for bad in (bad_noise, exact):
        message, key = cli_message(bad)
        r = client.post("/api/covariance", json={"scenario": bad, "sigmas": SIGMAS})
        assert r.status_code == 422 and r.json() == {"error": message, "key": key}
        path = _cli_covariance_error(tmp_path, bad)
        assert capsys.readouterr().err.strip() == f"error: {path}: {message}"
    assert "noise.gyro_arw[1]" in cli_message(bad_noise)[0]
    # a bad sigma: `inslab covariance --sigma-file` prints the same message after the sigma file's name
    for table in ({"errors": {"gyro_drift": ["0.01 deg/h", "0.01 m", "0 deg/h"]}},
                  {"errors": {"accel_bias": ["50 ug", "50 ug", "50 ug"]}},
                  {"errors": {"gyro_drfit": ["0.01 deg/h", "0.01 deg/h", "0 deg/h"]}},
                  {"errors": {"tilt": ["1 arcmin", "1 arcmin"]}, "run": {"duration": "1 h"}}):
        sig_path = _sigma_file(tmp_path, table)
        _cli_covariance_error(tmp_path, good, sig_path)
        printed = capsys.readouterr().err.strip()
        r = client.post("/api/covariance", json={"scenario": good, "sigmas": table})
        assert r.status_code == 422, r.text
        assert printed == f"error: {sig_path}: {r.json()['error']}"
    # nothing random: the CLI's refusal, naming the request's fields instead of the files
    quiet = default()
    r = client.post("/api/covariance", json={"scenario": quiet, "sigmas": {"gyro_drift": ["0 deg/h"] * 3}})
    assert r.status_code == 422 and r.json()["key"] == "sigmas"
    _cli_covariance_error(tmp_path, quiet)
    assert capsys.readouterr().err.strip().startswith("error: nothing random: ")
    assert r.json()["error"].startswith("nothing random: the scenario has no [noise] table")
    # wrong types of the request's own fields
    for body, where in (({"scenario": good, "sigmas": 5}, "sigmas"), ({"scenario": [1]}, "scenario"),
                        ({"scenario": good, "members": 5}, "members")):
        r = client.post("/api/covariance", json=body)
        assert r.status_code == 422 and where in r.json()["error"], r.text


def test_covariance_size_is_bounded_before_running(client):
    # cruise 24 h with a 5 s gyro correlation time: the propagation step is 0.5 s (a tenth of it),
    # 172 801 reference samples (the lab propagates 40 000); 8 641 output rows, 864 000 steps: in bounds
    raw = covariance_raw("cruise")
    raw["run"]["duration"] = "24 h"
    raw["noise"]["gyro_correlation_time"] = "5 s"
    t0 = time.monotonic()
    r = client.post("/api/covariance", json={"scenario": raw})
    assert r.status_code == 422 and r.json()["error"].startswith("covariance too large: 172,801 reference samples")
    assert time.monotonic() - t0 < 5.0
    # the run bounds of /api/simulate hold too (the moving reference is a direct run)
    raw["run"].update({"duration": "48 h", "step": "0.01 s", "output_interval": "100 s"})
    r = client.post("/api/covariance", json={"scenario": raw})
    assert r.status_code == 422 and "integration steps" in r.json()["error"]


def test_openapi_lists_the_covariance_endpoint(client):
    doc = client.get("/openapi.json").json()
    op = doc["paths"]["/api/covariance"]["post"]
    assert op["requestBody"]["content"]["application/json"]["schema"]["$ref"].endswith("/CovarianceRequest")
    assert op["responses"]["200"]["content"]["application/json"]["schema"]["$ref"].endswith("/CovarianceResponse")
    assert "422" in op["responses"]
    props = doc["components"]["schemas"]["CovarianceResponse"]["properties"]
    assert {"columns", "budget", "sources", "method", "units", "warnings"} <= set(props)


COV_EXTREME = {
    "noise.gyro_arw": ["1e9 deg/h**0.5", "1e-30 deg/h**0.5", "0 deg/h**0.5"],
    "noise.gyro_bias_instability": ["1e9 deg/h", "0.003 deg/h"],
    "noise.gyro_correlation_time": ["1e-9 s", "1e30 s", "0.05 s"],
    "noise.gyro_rrw": ["1e9 deg/h**1.5"],
    "noise.accel_vrw": ["1e9 ug/Hz**0.5", "20 ug/Hz**0.5"],
    "noise.accel_bias_instability": ["1e12 ug"],
    "noise.accel_correlation_time": ["1e-9 s", "1e30 s"],
    "motion": [{"kind": "parked"}, {"kind": "cruise", "speed": "1e-9 m/s"}, {"kind": "cruise", "speed": "8000 m/s"},
               {"kind": "legs", "legs": [{"duration": "10 min", "turn": "1e6 deg", "speed": "300 m/s"}]}],
    "start.latitude": ["90 deg", "-89.9999 deg", "0 deg"],
    "sigmas.gyro_drift": [["1e6 deg/h", "0 deg/h", "0 deg/h"], ["1e-300 deg/h", "0 deg/h", "0 deg/h"]],
    "sigmas.tilt": [["180 deg", "180 deg"], ["1 arcmin", "1 arcmin"]],
}


def test_covariance_extreme_values_are_run_or_refused_never_a_500(client):
    """Well-formed but extreme noise, motion and sigmas: a 200 with finite numbers or a 422
    (the CLI's message, a bound, or a numerical failure), never a 500."""
    import random

    rng = random.Random(20261215)
    keys = list(COV_EXTREME)
    for _ in range(40):
        raw = {"run": {"duration": "10 min", "step": "0.1 s", "output_interval": "10 s"}}
        sig = {}
        for key in rng.sample(keys, 3):
            value = rng.choice(COV_EXTREME[key])
            if key == "motion":
                raw["motion"] = value
            elif key.startswith("sigmas."):
                sig[key.split(".")[1]] = value
            else:
                section, name = key.split(".")
                raw.setdefault(section, {})[name] = value
        r = client.post("/api/covariance", json={"scenario": raw, "sigmas": {"errors": sig}})
        assert r.status_code in (200, 422), (raw, sig, r.text)
        if r.status_code == 200:
            two = [v for k, col in r.json()["columns"].items() for v in col]
            assert all(v is not None and math.isfinite(v) for v in two), (raw, sig)
        else:
            assert r.json()["error"], (raw, sig)
    # a correlation time far below the propagation step: RK4 is unstable, a 422 that says so
    raw = {"run": {"duration": "10 min", "step": "0.1 s", "output_interval": "10 s"},
           "motion": {"kind": "cruise", "speed": "200 m/s"},
           "noise": {"gyro_bias_instability": "0.003 deg/h", "gyro_correlation_time": "1e-9 s"}}
    r = client.post("/api/covariance", json={"scenario": raw})
    assert r.status_code == 422 and r.json()["error"].startswith("numerical failure: ")
    assert "correlation time" in r.json()["error"]
