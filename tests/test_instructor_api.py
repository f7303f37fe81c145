"""The lab's class routes (inslab.lab.instructor) through the ASGI app: who sees what, the
answer checks and their store, the CSV, drawing the class again."""
from __future__ import annotations

import csv
import io

import pytest

pytest.importorskip("httpx")
from fastapi.testclient import TestClient  # noqa: E402

from inslab.instructor import sheets, store  # noqa: E402
from inslab.instructor.checking import check_answers  # noqa: E402
from inslab.instructor.variants import DEFAULT_RANGES, draw_class  # noqa: E402
from inslab.lab import create_app  # noqa: E402

BASE = "http://127.0.0.1:8050"


@pytest.fixture(scope="module")
def klass(tmp_path_factory):
    d = tmp_path_factory.mktemp("class")
    done = sheets.build_class(d, draw_class(4, 9), seed=9, ranges=DEFAULT_RANGES, secret=store.new_secret(), pdf=False)
    return d, done["tokens"], done["key"]


@pytest.fixture(scope="module")
def client(klass):
    app = create_app(warm=False)
    app.state.class_dir = klass[0]
    with TestClient(app, base_url=BASE) as c:
        yield c


def h(token):
    return {"X-Class-Token": token}


def test_no_token_or_a_wrong_one_is_401(client, klass):
    for path in ("/api/class/me", "/api/class/variants", "/api/class/key", "/api/class/variants/s01"):
        r = client.get(path)
        assert r.status_code == 401 and "class token required" in r.json()["error"]
        assert client.get(path, headers=h("0" * 32)).status_code == 401


def test_the_instructor_sees_everything(client, klass):
    _, tokens, key = klass
    me = client.get("/api/class/me", headers=h(tokens["instructor"])).json()
    assert me["role"] == "instructor" and me["students"] == 4
    ov = client.get("/api/class/variants", headers=h(tokens["instructor"])).json()
    assert [r["student"] for r in ov["rows"]] == ["s01", "s02", "s03", "s04"] and ov["seed"] == 9
    k = client.get("/api/class/key", headers=h(tokens["instructor"])).json()["key"]
    assert k["s03"]["schuler_period"]["si"] == pytest.approx(key["s03"]["schuler_period"]["si"])
    assert client.get("/api/class/variants/s02", headers=h(tokens["instructor"])).status_code == 200
    assert client.get("/api/class/variants/s09", headers=h(tokens["instructor"])).status_code == 404


def test_a_student_sees_only_their_variant(client, klass):
    _, tokens, _ = klass
    t = tokens["s02"]
    me = client.get("/api/class/me", headers=h(t)).json()
    assert me == {**me, "role": "student", "student": "s02", "note": ""}
    v = client.get("/api/class/variants/s02?lang=ru", headers=h(t)).json()
    assert v["student"] == "s02" and v["scenario"]["errors"] and len(v["quantities"]) == 13
    sheet = client.get("/api/class/variants/s02/sheet?lang=ru", headers=h(t))
    assert sheet.status_code == 200 and "Ваш вариант" in sheet.text
    for path in ("/api/class/variants/s01", "/api/class/variants/s01/sheet", "/api/class/key",
                 "/api/class/variants", "/api/class/overview.csv"):
        r = client.get(path, headers=h(t))
        assert r.status_code == 403, path
        assert "only that student's variant" in r.json()["error"]
    r = client.post("/api/class/variants/s01/check", headers=h(t), json={"answers": {"error_1h": "1 km"}})
    assert r.status_code == 403
    assert client.post("/api/class/generate", headers=h(t), json={"students": 2, "seed": 1}).status_code == 403
    # the query form of the token works for links
    assert client.get(f"/api/class/variants/s02?class_token={t}").status_code == 200


def test_check_right_wrong_and_stored(client, klass):
    _, tokens, key = klass
    k = key["s03"]
    answers = {"schuler_period": f"{k['schuler_period']['value']:.5g} min",
               "foucault_period": f"{k['foucault_period']['value'] * 60:.5g}",        # minutes in the h field
               "coriolis_acceleration": f"{k['coriolis_acceleration']['value'] / 2:.4g} m/s^2"}
    r = client.post("/api/class/variants/s03/check", headers=h(tokens["s03"]), json={"answers": answers, "lang": "en"})
    assert r.status_code == 200, r.text
    res = r.json()
    by = {d["quantity"]: d for d in res["verdicts"]}
    assert res["right"] == 1 and res["total"] == 3
    assert by["schuler_period"]["ok"] and by["foucault_period"]["mistake"] == "minutes_for_hours"
    assert by["coriolis_acceleration"]["mistake"] == "half"
    assert by["schuler_period"]["expected_si"] is None  # a student does not get the key
    ov = client.get("/api/class/variants", headers=h(tokens["instructor"])).json()
    row = next(x for x in ov["rows"] if x["student"] == "s03")
    assert row["checked"] == 3 and row["right"] == 1 and row["results"]["foucault_period"] is False
    text = client.get("/api/class/overview.csv", headers=h(tokens["instructor"]))
    assert text.headers["content-type"].startswith("text/csv")
    rows = {r["student"]: r for r in csv.DictReader(io.StringIO(text.text))}
    assert rows["s03"]["schuler_period"] == "right" and rows["s03"]["foucault_period"] == "wrong"


@pytest.mark.parametrize("body, words", [
    ({"answers": {"shuler": "1 min"}}, "unknown answer key 'shuler'"),
    ({"answers": {"error_1h": "abc"}}, "answers.error_1h = 'abc'"),
    ({"answers": {}}, "at least one"),
    ({"answers": {"error_1h": "1 km"}, "lang": "de"}, "lang"),
    ({"answers": {"error_1h": "1 km"}, "extra": 1}, "extra"),
])
def test_bad_check_requests_are_422(client, klass, body, words):
    r = client.post("/api/class/variants/s01/check", headers=h(klass[1]["s01"]), json=body)
    assert r.status_code == 422 and words in r.json()["error"], r.text


def test_no_class_folder_is_404(tmp_path):
    app = create_app(warm=False)
    app.state.class_dir = tmp_path / "none"
    with TestClient(app, base_url=BASE) as c:
        r = c.get("/api/class/me", headers=h("x"))
        assert r.status_code == 404 and "no class here" in r.json()["error"]


def test_generate_draws_again_keeping_tokens_and_checks(tmp_path):
    done = sheets.build_class(tmp_path, draw_class(2, 1), seed=1, ranges=DEFAULT_RANGES,
                              secret=store.new_secret(), pdf=False)
    f0 = store.ClassFolder(tmp_path)
    k = f0.key()["s01"]
    f0.record("s01", check_answers(f0.variant("s01"), k, {"error_1h": f"{k['error_1h']['value']} km"}), "test")
    assert f0.overview()[0]["checked"] == 1
    app = create_app(warm=False)
    app.state.class_dir = tmp_path
    with TestClient(app, base_url=BASE) as c:
        r = c.post("/api/class/generate", headers=h(done["tokens"]["instructor"]), json={"students": 3, "seed": 5})
        assert r.status_code == 200, r.text
        assert r.json()["students"] == 3 and r.json()["seed"] == 5
        assert c.get("/api/class/variants/s03", headers=h(done["tokens"]["instructor"])).status_code == 200
        # the same secret: the old students' tokens still open their (new) variants
        assert c.get("/api/class/variants/s01", headers=h(done["tokens"]["s01"])).status_code == 200
        r = c.post("/api/class/generate", headers=h(done["tokens"]["instructor"]), json={"students": 0, "seed": 5})
        assert r.status_code == 422
    f1 = store.ClassFolder(tmp_path)
    assert [v.identity() for v in f1.variants.values()] == [v.identity() for v in draw_class(3, 5).variants]
    assert f1.overview()[0]["checked"] == 0  # the check was of s01's old variant
    assert (tmp_path / store.DB_FILE).exists()


def test_the_class_routes_are_in_the_schema_with_their_statuses(client):
    paths = client.get("/openapi.json").json()["paths"]
    for p in ("/api/class/me", "/api/class/variants", "/api/class/key", "/api/class/variants/{student}/check"):
        assert p in paths
    op = paths["/api/class/variants/{student}/check"]["post"]
    assert {"200", "401", "403", "404", "422"} <= set(op["responses"])


# -- schemathesis on the class routes, with a class present --------------------------------------
schemathesis = pytest.importorskip("schemathesis")
from hypothesis import HealthCheck, settings  # noqa: E402


def _class_schema(klass):
    from schemathesis.config import SchemathesisConfig

    app = create_app(warm=False, allowed_hosts=("testserver", "localhost", "127.0.0.1"))  # the ASGI client's host
    app.state.class_dir = klass[0]
    cfg = {"checks": {"positive_data_acceptance": {"expected-statuses": ["2xx", "401", "403", "404", "422"]}},
           "generation": {"max-examples": 8}}
    return schemathesis.openapi.from_asgi("/openapi.json", app, config=SchemathesisConfig.from_dict(cfg)) \
        .include(path_regex="^/api/class")


def test_the_class_routes_keep_their_contract(klass):
    """Every class route with schemathesis' checks (status codes, content types and bodies as the
    schema says), 8 derandomised examples each."""
    from hypothesis import given

    schema = _class_schema(klass)
    ops = [r.ok() for r in schema.get_all_operations()]
    assert len(ops) == 8
    for op in ops:
        @given(case=op.as_strategy())
        @settings(max_examples=8, derandomize=True, database=None, deadline=None,
                  suppress_health_check=list(HealthCheck))
        def run(case):
            case.call_and_validate()  # a generated token (or none)
            case.call_and_validate(headers={"X-Class-Token": klass[1]["s01"]})  # a student's: 2xx, 403, 404, 422

        run()
