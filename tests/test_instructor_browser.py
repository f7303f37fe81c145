"""The class page in Chromium (playwright): the instructor sees the overview and exports the CSV;
a student's token opens that student's variant, checks answers of a task (a mistake named, in
Russian), and gets 403 on another student's variant and on the answer key."""
from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

playwright_api = pytest.importorskip("playwright.sync_api")
httpx = pytest.importorskip("httpx")

from conftest import start_lab, stop_lab  # noqa: E402
from inslab.instructor import sheets, store  # noqa: E402
from inslab.instructor.variants import DEFAULT_RANGES, draw_class  # noqa: E402

CHROMIUM = os.environ.get("INSLAB_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = ["--no-sandbox", "--headless", "--disable-gpu", "--disable-dev-shm-usage", "--no-first-run"]
WAIT_MS = 60_000  # every wait in the page is bounded by this
pytestmark = pytest.mark.skipif(not Path(CHROMIUM).exists(), reason=f"no Chromium at {CHROMIUM}")


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    """A class of 4 and `inslab lab --class DIR` serving it on a free loopback port."""
    d = tmp_path_factory.mktemp("browser-class")
    done = sheets.build_class(d, draw_class(4, 21), seed=21, ranges=DEFAULT_RANGES, secret=store.new_secret(),
                              pdf=False)
    proc, base = start_lab("--class", str(d))  # child_env(): no INSLAB_CLASS_DIR, the folder comes from --class
    try:
        yield base, done["tokens"], done["key"]
    finally:
        stop_lab(proc)


@pytest.fixture(scope="module")
def browser():
    with playwright_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        yield b
        b.close()


@pytest.fixture
def page(browser, lab):
    ctx = browser.new_context(accept_downloads=True)
    pg = ctx.new_page()
    pg.set_default_timeout(WAIT_MS)
    pg.errors = []
    pg.on("pageerror", lambda e: pg.errors.append(str(e)))
    yield pg
    assert pg.errors == [], f"script errors: {pg.errors}"
    ctx.close()


def _status(pg, path, token):
    return pg.evaluate("async ([p, t]) => (await fetch(p, {headers: {'X-Class-Token': t}})).status", [path, token])


def test_a_student_sees_only_their_variant_and_checks_answers(page, lab):
    base, tokens, key = lab
    t = tokens["s02"]
    page.goto(f"{base}/class?lang=ru&class_token={t}")
    page.wait_for_selector("#cls-student:not([hidden])")
    assert page.text_content("#cls-sid") == "s02"
    assert "class_token" not in page.url  # the token leaves the address bar
    k = key["s02"]
    box = page.locator('.cls-task[data-task="1"]')
    box.locator('[data-answer="schuler_period"]').fill(f"{k['schuler_period']['value']:.4g}".replace(".", ","))
    box.locator('[data-answer="foucault_period"]').fill(f"{k['foucault_period']['value'] * 60:.5g}")  # minutes
    box.locator('button[data-action="check"]').click()
    page.wait_for_selector('[data-verdict="foucault_period"][data-ok]')
    assert page.get_attribute('[data-verdict="schuler_period"]', "data-ok") == "1"
    assert page.get_attribute('[data-verdict="foucault_period"]', "data-ok") == "0"
    assert "минуты вместо часов" in page.text_content('[data-verdict="foucault_period"]')
    # the sheet of the variant, in the page
    page.click('button[data-action="sheet"]')
    page.wait_for_selector("#cls-sheet:not([hidden])")
    assert "s02" in page.frame_locator("#cls-sheet").locator("h1").text_content()
    # another student's variant, the key and the overview are closed to this token
    assert _status(page, "/api/class/variants/s02", t) == 200
    assert _status(page, "/api/class/variants/s01", t) == 403
    assert _status(page, "/api/class/variants/s03/sheet", t) == 403
    assert _status(page, "/api/class/key", t) == 403
    assert _status(page, "/api/class/variants", t) == 403
    assert page.is_hidden("#cls-instructor")


def test_the_instructor_sees_the_overview_and_exports_csv(page, lab):
    base, tokens, key = lab
    # s03 checks one right and one wrong answer (-x: a sign)
    r = httpx.post(f"{base}/api/class/variants/s03/check", headers={"X-Class-Token": tokens["s03"]}, timeout=30,
                   json={"answers": {"error_1h": f"{key['s03']['error_1h']['value']:.4g} km",
                                     "max_error": f"{-key['s03']['max_error']['value']:.4g} km"}})
    assert r.status_code == 200, r.text
    page.goto(f"{base}/class?class_token={tokens['instructor']}")
    page.wait_for_selector("#cls-overview tbody tr[data-student]")
    rows = page.locator("#cls-overview tbody tr[data-student]")
    assert rows.count() == 4
    assert page.locator('tr[data-student="s03"] td[data-col="checked"]').text_content() == "2"
    assert page.locator('tr[data-student="s03"] td[data-col="right"]').text_content() == "1"
    assert page.locator('tr[data-student="s01"] td[data-col="checked"]').text_content() == "0"
    with page.expect_download() as dl:
        page.click('button[data-action="csv"]')
    text = Path(dl.value.path()).read_text(encoding="utf-8")
    assert text.splitlines()[0].startswith("student,factor,value") and len(text.splitlines()) == 5
    page.click('button[data-action="key"]')
    page.wait_for_selector("#cls-key:not([hidden])")
    assert set(json.loads(page.text_content("#cls-key"))) == {"s01", "s02", "s03", "s04"}
    assert _status(page, "/api/class/key", tokens["instructor"]) == 200
    assert _status(page, "/api/class/key", "0" * 32) == 401
    # draw the class again from the page: the seed's variants, the same four students and tokens
    before = page.text_content("#cls-note")
    page.fill("#cls-gen-students", "4")
    page.fill("#cls-gen-seed", "5")
    page.click('button[data-action="generate"]')
    # a redraw computes the class's answer keys (direct, linear and refined runs): with numba's
    # caches cold (a fresh install) and both cores busy that takes over a minute
    page.wait_for_function("document.getElementById('cls-note').textContent.includes('seed 5')", timeout=300_000)
    assert "seed 21" in before
    want = draw_class(4, 5).variants
    got = [page.locator(f'tr[data-student="{v.student}"] td').nth(1).text_content() for v in want]
    assert got == [v.factor for v in want]


def test_a_wrong_token_asks_for_one(page, lab):
    base, tokens, _ = lab
    page.goto(f"{base}/class?class_token=nonsense")
    page.wait_for_selector("#cls-login:not([hidden])")
    assert "class token required" in page.text_content("#cls-error")
    page.fill("#cls-token-input", tokens["s04"])
    page.click('button[data-action="login"]')
    page.wait_for_selector("#cls-student:not([hidden])")
    assert page.text_content("#cls-sid") == "s04"


def _task_page(pg, base, study, lang, token):
    """The lab's main page with a task open and the class token entered in its form."""
    pg.goto(f"{base}/?lang={lang}&task={study}")
    pg.wait_for_selector('body[data-ready="1"]')
    form = pg.locator('#task-guide [data-role="class-check"]')
    form.wait_for()
    form.locator('[data-cc="token"]').fill(token)
    form.locator('[data-cc="load"]').click()
    pg.wait_for_selector('#task-guide [data-role="class-check"][data-student]')
    return form


@pytest.mark.parametrize("lang, study, q, wrong, words", [
    ("en", "sphere", "sphere_error_1h", 1000.0, "1000 times too large"),   # metres in the km field
    ("ru", "refined", "linear_gap", 0.5, "вдвое меньше верного"),          # half
    ("ru", "i21", "i21_azimuth_rate", 2 * 3.141592653589793, "в 2π раз больше"),
    ("en", "factors", "schuler_period", 60.0, "minutes given for hours"),
])
def test_a_student_checks_an_answer_from_a_task_page(page, lab, lang, study, q, wrong, words):
    base, tokens, _ = lab
    sid = "s03"
    form = _task_page(page, base, study, lang, tokens[sid])
    # the key as it is now (another test draws the class again)
    key = page.evaluate("async (t) => (await (await fetch('api/class/key', {headers: {'X-Class-Token': t}}))"
                        ".json()).key", tokens["instructor"])
    assert form.get_attribute("data-student") == sid
    if study == "refined":  # the variant's azimuth error is stated: the multiplier × 1°
        mult = page.evaluate("window.inslabClassCheck.variant.multiplier")
        assert f"ψ = {abs(mult):g}°".replace(".", ",") in form.locator(".cc-variant").text_content()
    assert page.get_attribute('[data-role="class-link"]', "href") == f"class?lang={lang}"
    value = key[sid][q]["value"]
    row = form.locator(f'[data-cc-q="{q}"]')
    row.fill(f"{value:.4g}".replace(".", "," if lang == "ru" else "."))
    form.locator('[data-cc="check"]').click()
    page.wait_for_function("document.querySelector('#task-guide [data-cc=\"status\"]').dataset.state")
    cell = form.locator(f'[data-cc-verdict="{q}"]')
    assert cell.get_attribute("data-ok") == "1", form.locator('[data-cc="status"]').text_content() + cell.text_content()
    assert ("верно" if lang == "ru" else "right") in cell.text_content()
    row.fill(f"{value * wrong:.5g}")
    form.locator('[data-cc="check"]').click()
    bad = form.locator(f'[data-cc-verdict="{q}"][data-ok="0"]')
    bad.wait_for()
    assert words in bad.text_content(), bad.text_content()
    # only the open task's quantities are asked for
    shown = {el.get_attribute("data-cc-q") for el in form.locator("[data-cc-q]").all()}
    tasks = {"sphere": {3}, "refined": {8, 9}, "i21": {7}, "factors": {1}}[study]
    assert shown == {k for k, e in key[sid].items() if e["task"] in tasks}
    # the check is stored for the instructor's overview
    rows = page.evaluate("async (t) => (await (await fetch('api/class/variants', {headers: {'X-Class-Token': t}}))"
                         ".json()).rows", tokens["instructor"])
    assert next(r for r in rows if r["student"] == sid)["results"][q] is False


def test_a_task_page_with_a_wrong_or_instructor_token(page, lab):
    base, tokens, _ = lab
    page.goto(f"{base}/?task=gravity")
    page.wait_for_selector('body[data-ready="1"]')
    form = page.locator('#task-guide [data-role="class-check"]')
    form.locator('[data-cc="token"]').fill("0" * 32)
    form.locator('[data-cc="load"]').click()
    page.wait_for_selector('[data-cc="status"][data-state="error"]')
    assert "class token" in form.locator('[data-cc="status"]').text_content()
    assert form.locator('[data-cc="check"]').is_hidden()
    form.locator('[data-cc="token"]').fill(tokens["instructor"])
    form.locator('[data-cc="load"]').click()
    page.wait_for_function("document.querySelector('[data-cc=\"status\"]').textContent.includes('instructor')")
