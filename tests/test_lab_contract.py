"""The lab's API keeps its contract (docs/lab.md, "The JSON API"; issue 25).

- **Property-based**: schemathesis reads ``/openapi.json`` of a real ``inslab lab`` server (a
  child process on 127.0.0.1, a free port) and sends every operation schema-valid and
  schema-invalid requests with *all* its checks: no 5xx, every status code and content type
  documented, every response body and header conforming to its schema, invalid data refused,
  valid data accepted, 405 with ``Allow`` for an unsupported method, ... Seeded
  (``derandomize``) and bounded (examples per operation, a deadline per request), so a run
  takes about a minute here. Every route the app has at run time is in the schema, so routers
  added later are checked too.
- **One source of truth**: the API's scenario model has exactly the keys of the TOML loader's
  models (and vice versa), every quantity key a dimension from the registries.
- **HTTP semantics**: 429 with ``Retry-After`` when busy, ``Allow`` on 405, 404 after ``DELETE``,
  413 above the body bound, a schema-valid request accepted (``{}`` and each operation's
  example), a Monte Carlo job with a negative member count refused.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import pytest

httpx = pytest.importorskip("httpx")
schemathesis = pytest.importorskip("schemathesis")

from conftest import child_env  # noqa: E402

#: examples per operation (INSLAB_CONTRACT_EXAMPLES raises it for a longer session)
EXAMPLES = int(os.environ.get("INSLAB_CONTRACT_EXAMPLES", "12"))


# the lab's child process: conftest's ``server`` (start_lab: its own process group, every wait bounded)


#: schemathesis' configuration: every check on; a schema-valid request may still be refused with
#: 422 by a rule JSON Schema cannot state (a magnitude in any unit, an output interval that is a
#: whole multiple of the step, the run-size bounds): the hook ``refused_only_by_the_loader``
#: (tests/lab_contract_hooks.py) makes sure such a 422 comes from the loader, never from the
#: API's own validation
CONFIG = """
[checks.positive_data_acceptance]
expected-statuses = ["2xx", "404", "422", "429"]
"""

#: the phases CI runs (about a minute here); INSLAB_CONTRACT_FULL=1 adds the coverage phase
#: (every boundary value of every field: several minutes)
PHASES = "examples,coverage,fuzzing,stateful" if os.environ.get("INSLAB_CONTRACT_FULL") else \
    "examples,fuzzing,stateful"


def test_every_operation_keeps_its_contract(server, tmp_path):
    """``schemathesis run`` against the live server: every operation of /openapi.json, positive
    and negative data, all checks, one worker, deterministic generation; exit 0 = nothing found."""
    cfg = tmp_path / "schemathesis.toml"
    cfg.write_text(CONFIG, encoding="utf-8")
    here = os.path.dirname(os.path.abspath(__file__))
    env = child_env()
    env.update(SCHEMATHESIS_HOOKS="lab_contract_hooks",
               PYTHONPATH=os.pathsep.join(x for x in (here, env.get("PYTHONPATH", "")) if x))
    exe = os.path.join(os.path.dirname(sys.executable), "schemathesis")
    cmd = [exe, "--config-file", str(cfg), "run", server + "/openapi.json", "--checks", "all",
           "--max-examples", str(EXAMPLES), "--generation-deterministic", "--workers", "1",
           "--request-timeout", "60", "--phases", PHASES, "--suppress-health-check", "all", "--no-color"]
    t0 = time.monotonic()
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=1500, cwd=tmp_path)
    took = time.monotonic() - t0
    out = p.stdout + p.stderr
    assert p.returncode == 0, f"schemathesis found failures ({took:.0f} s):\n" + out[-12000:]
    print(f"\nschemathesis: {PHASES}, {EXAMPLES} examples per operation, {took:.0f} s")


# -- the schema covers the app ------------------------------------------------------------------
def test_every_route_of_the_app_is_in_the_schema():
    """Routers added later (the instructor's pages, an Aided tab) are checked by the test above
    only if they are in the schema: every API route of the app at run time must be."""
    from fastapi.routing import APIRoute, iter_route_contexts

    from inslab.lab import create_app

    app = create_app(warm=False)
    doc = app.openapi()
    missing, seen = [], 0
    for ctx in iter_route_contexts(app.routes):  # included routers' routes too
        r = ctx.original_route
        if isinstance(r, APIRoute) and ctx.path.startswith("/api"):
            seen += 1
            for m in r.methods - {"HEAD"}:
                if m.lower() not in doc["paths"].get(ctx.path, {}):
                    missing.append(f"{m} {ctx.path}")
    assert seen >= 14 and not missing, (seen, missing)


def test_every_operation_documents_its_errors_and_content_types():
    from inslab.lab import create_app

    doc = create_app(warm=False).openapi()
    for path, ops in doc["paths"].items():
        if not path.startswith("/api/"):
            continue
        for method, op in ops.items():
            codes = set(op["responses"])
            assert {"200", "401", "403"} <= codes, (method, path, codes)
            if method == "post":
                assert {"413", "415", "422"} <= codes, (method, path, codes)
            for code in codes - {"200"}:
                content = op["responses"][code].get("content", {})
                assert list(content) == ["application/json"], (method, path, code, content)
                assert content["application/json"]["schema"]["$ref"].endswith("/ErrorResponse")
            if "429" in codes:
                assert "Retry-After" in op["responses"]["429"]["headers"]
    csv = doc["paths"]["/api/simulate/csv"]["post"]["responses"]["200"]["content"]
    assert "text/csv" in csv
    toml = doc["paths"]["/api/scenario/toml"]["post"]["responses"]["200"]["content"]
    assert "application/toml" in toml


# -- one source of truth --------------------------------------------------------------------------
def _api_keys(model, prefix=""):
    from inslab.lab.schema import _strip_optional, _submodel

    out = set()
    for name, field in model.model_fields.items():
        sub = _submodel(_strip_optional(field.annotation))
        if sub is not None and not name == "stages":
            out |= _api_keys(sub, f"{prefix}{name}.")
        else:
            out.add(prefix + name)
    return out


def test_the_api_scenario_has_exactly_the_loaders_keys():
    """Every key the TOML loader accepts in each table is a field of the API's scenario model and
    vice versa (a key added to the loader and not to the API, or the reverse, fails here)."""
    from inslab.lab import models as M
    from inslab.lab.schema import loader_keys

    assert _api_keys(M.Scenario) == set(loader_keys())
    assert set(M.Scenario.model_fields) == set(loader_keys_sections())


def loader_keys_sections():
    from inslab.config import _ScenarioIn

    return _ScenarioIn.model_fields


def test_every_quantity_key_has_a_dimension_from_the_registries():
    from inslab.lab.schema import loader_keys, quantity_keys, untyped_keys

    assert untyped_keys() == []
    loader = loader_keys()
    extra = [k for k in quantity_keys() if k not in loader and not k.startswith("alignment.stages.")]
    assert extra == []  # a quantity key the loader does not have


def test_the_schema_refuses_what_the_loader_refuses_and_nothing_else():
    """Each API constraint is one the loader applies: values the schema refuses get the loader's
    message (the CLI's) from the API, values it accepts are accepted by both."""
    from fastapi.testclient import TestClient

    from inslab.config import ConfigError, load_scenario
    from inslab.lab import create_app

    c = TestClient(create_app(warm=False), base_url="http://127.0.0.1")
    for body in ({"run": {"step": "x"}}, {"earth": {"model": "mars"}}, {"errors": {"tilt": ["1 arcmin"]}},
                 {"run": {"integrator": 4}}, {"noise": {"seed": -1}}, {"motion": {"legs": [{}]}}):
        with pytest.raises(ConfigError) as exc:
            load_scenario(body)
        r = c.post("/api/validate", json=body)
        assert r.status_code == 422 and r.json()["error"] == str(exc.value), (body, r.json())
    for body in ({"earth": {"model": " wgs84 ", "gravity": "Normal"}}, {"errors": {"accel_scale": [1e-4, "100 ppm"]}},
                 {"model": {"coriolis": "TRANSPORT_ONLY"}}, {"noise": {"gyro_arw": "0.002 deg/h**0.5"}}):
        load_scenario(body)
        r = c.post("/api/validate", json=body)
        assert r.status_code == 200, (body, r.json())


# -- HTTP semantics ---------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def client():
    from fastapi.testclient import TestClient

    from inslab.lab import Limits, create_app

    with TestClient(create_app(warm=False, limits=Limits(max_body_bytes=4096)), base_url="http://127.0.0.1") as c:
        yield c


def test_405_names_the_allowed_methods(client):
    r = client.delete("/api/simulate")
    assert r.status_code == 405 and r.headers["allow"] == "POST"
    assert "DELETE" in r.json()["error"] and "POST" in r.json()["error"]
    r = client.put("/api/jobs/abc")
    assert r.status_code == 405 and set(r.headers["allow"].replace(" ", "").split(",")) == {"GET", "HEAD", "DELETE"}


def test_413_above_the_body_bound(client):
    r = client.post("/api/validate", content=json.dumps({"run": {"duration": "1 h" + " " * 5000}}),
                    headers={"Content-Type": "application/json"})
    assert r.status_code == 413 and "4096 bytes" in r.json()["error"]


def test_a_deleted_job_is_404(client):
    st = client.post("/api/jobs?wait=5", json={"kind": "simulate", "scenario": {"run": {"duration": "1 min"}}}).json()
    assert client.get(f"/api/jobs/{st['id']}").status_code == 200
    gone = client.delete(f"/api/jobs/{st['id']}")
    assert gone.status_code == 200 and gone.json()["id"] == st["id"]
    for r in (client.get(f"/api/jobs/{st['id']}"), client.delete(f"/api/jobs/{st['id']}"),
              client.get(f"/api/jobs/{st['id']}/files/x.csv")):
        assert r.status_code == 404 and st["id"] in r.json()["error"]


def test_busy_is_429_with_retry_after():
    from fastapi.testclient import TestClient

    from inslab.lab import Limits, create_app

    app = create_app(warm=False, limits=Limits(max_pending=0))
    with TestClient(app, base_url="http://127.0.0.1") as c:
        r = c.post("/api/simulate", json={})
        assert r.status_code == 429 and int(r.headers["retry-after"]) >= 1 and "busy" in r.json()["error"]
        r = c.post("/api/jobs", json={"kind": "simulate"})
        assert r.status_code == 429 and int(r.headers["retry-after"]) >= 1


def test_one_process_job_at_a_time_is_429(client):
    first = client.post("/api/jobs", json={"kind": "study", "study": "gravity"})
    assert first.status_code == 200, first.text
    try:
        second = client.post("/api/jobs", json={"kind": "report", "studies": ["gravity"]})
        assert second.status_code == 429 and "one at a time" in second.json()["error"]
        assert int(second.headers["retry-after"]) >= 1
    finally:
        client.delete(f"/api/jobs/{first.json()['id']}")


def test_negative_members_are_refused(client):
    for body in ({"kind": "montecarlo", "sigmas": {"accel_bias": ["1 ug", "1 ug"]}, "members": -1088192},
                 {"kind": "report", "members": -1088192}):
        r = client.post("/api/jobs", json=body)
        assert r.status_code == 422, r.text
    r = client.post("/api/montecarlo", json={"sigmas": {"accel_bias": ["1 ug", "1 ug"]}, "members": -1088192})
    assert r.status_code == 422 and "members" in r.json()["error"]


def test_schema_valid_minimal_bodies_are_accepted(client):
    """``{}`` where the schema allows it, and the smallest body of each operation."""
    ok = {"/api/validate": {}, "/api/simulate": {"run": {"duration": "1 min"}},
          "/api/compare": {"run": {"duration": "1 min"}}, "/api/scenario/toml": {},
          "/api/align": {"alignment": {}}, "/api/scenario/parse": {"toml": ""},
          "/api/covariance": {"scenario": {"run": {"duration": "1 min"}, "noise": {"gyro_arw": "0.002 deg/h**0.5"}}},
          "/api/montecarlo": {"scenario": {"run": {"duration": "1 min"}}, "sigmas": {}, "members": 2}}
    for path, body in ok.items():
        r = client.post(path, json=body)
        if path == "/api/montecarlo":  # every sigma zero: the loader's refusal, not the schema's
            assert r.status_code == 422 and r.json()["key"] == "sigmas", r.text
            continue
        assert r.status_code == 200, (path, r.text)
