"""The lab in a real browser (Chromium driven by playwright) against `inslab lab` on a free
loopback port: set a factor and run, the plotted values equal the API's numbers; a bad value
shows the CLI's message; the Russian page is Russian; task 1 of the manual done in the page;
downloads. Screenshots of the main views are saved under tests/artifacts/ (INSLAB_ARTIFACTS
overrides); INSLAB_UPDATE_SCREENSHOT=1 also rewrites docs/img/lab.png. The factor-change redraw
time is measured and recorded (tests/artifacts/lab_timing.json), not asserted.
"""
import copy
import json
import os
import statistics
from pathlib import Path

import numpy as np
import pytest

playwright_api = pytest.importorskip("playwright.sync_api")
httpx = pytest.importorskip("httpx")

from conftest import CHROMIUM, CHROMIUM_ARGS, start_lab, stop_lab, watched_page  # noqa: E402,F401 (re-exported)
from inslab.config import ConfigError, load_scenario  # noqa: E402
from inslab.lab import service as S  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
ARTIFACTS = Path(os.environ.get("INSLAB_ARTIFACTS", ROOT / "tests" / "artifacts"))
WAIT_MS = 60_000  # every wait in the page is bounded by this

if os.environ.get("INSLAB_REQUIRE_BROWSER") == "1" and not Path(CHROMIUM).exists():
    # CI installs Chromium (.ci/run): there a missing browser is a failure, not a skip
    raise RuntimeError(f"INSLAB_REQUIRE_BROWSER=1 but there is no Chromium at {CHROMIUM}")
pytestmark = pytest.mark.skipif(not Path(CHROMIUM).exists(), reason=f"no Chromium at {CHROMIUM}")


@pytest.fixture
def page(browser, server):
    with watched_page(browser, server, WAIT_MS, schemes=("data:", "blob:"), accept_downloads=True) as pg:
        yield pg


def shot(pg, name):
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    path = ARTIFACTS / name
    pg.screenshot(path=str(path), full_page=False)
    return path


def open_lab(pg, server, query="lang=en"):
    pg.goto(f"{server}/?{query}")
    pg.wait_for_function("document.body.dataset.ready === '1' && document.body.dataset.state === 'done'")


def run_id(pg):
    return pg.evaluate("document.body.dataset.runId")


def wait_run(pg, old, state="done"):
    pg.wait_for_function(f"document.body.dataset.runId !== '{old}' && document.body.dataset.state === '{state}'")


def traces(pg, plot):
    return pg.evaluate(f"""() => Object.fromEntries(document.getElementById('{plot}').data
        .filter(t => t.meta).map(t => [t.meta, {{x: Array.from(t.x), y: Array.from(t.y)}}]))""")


def as_array(values):
    return np.array([np.nan if v is None else v for v in values], dtype=float)


def api(server, path, body):
    r = httpx.post(server + path, json=body, timeout=60)
    assert r.status_code == 200, r.text
    return r


def test_set_a_factor_run_and_the_plots_show_the_api_numbers(page, server):
    open_lab(page, server)
    page.uncheck('[data-action="live"]')
    page.fill('[data-key="errors.gyro_drift[1]"]', "0.02 deg/h")
    old = run_id(page)
    page.click('[data-action="run"]')
    wait_run(page, old)
    raw = copy.deepcopy(S.default_raw())
    raw["errors"]["gyro_drift"][1] = "0.02 deg/h"
    doc = api(server, "/api/simulate", raw).json()
    cols = doc["columns"]
    t = as_array(cols["t_s"])
    for plot, names in (("plot-position", ("err_north_m", "err_east_m")), ("plot-velocity", ("err_vn_mps", "err_ve_mps")),
                        ("plot-angles", ("alpha_x_arcmin", "alpha_y_arcmin", "alpha_z_arcmin"))):
        tr = traces(page, plot)
        for n in names:
            # the page plots the API's numbers themselves: equal to the last bit
            np.testing.assert_array_equal(as_array(tr[f"{n}.direct"]["y"]), as_array(cols[n]), err_msg=n)
            # 1 h run: the time axis is in minutes
            np.testing.assert_allclose(as_array(tr[f"{n}.direct"]["x"]) * 60.0, t, rtol=1e-12, atol=1e-9)
    pos = traces(page, "plot-position")
    limit = next(f for f in doc["spec"]["figures"] if f["key"] == "coordinates")["limit"]
    np.testing.assert_array_equal(as_array(pos["limit.coordinates"]["y"]), as_array(limit))
    final = page.get_attribute('#summary-table tr[data-column="err_north_m"] td:nth-child(2)', "data-value")
    assert float(final) == doc["summary"]["final"]["err_north_m"]
    assert page.evaluate("window.inslabLab.lastScenario.errors.gyro_drift[1]") == "0.02 deg/h"
    shot(page, "lab-main.png")
    old = run_id(page)
    page.check('[data-action="overlay"]')  # direct vs linear vs closed form
    wait_run(page, old)
    assert "err_north_m.linear" in traces(page, "plot-position")
    shot(page, "lab-overlay.png")
    if os.environ.get("INSLAB_UPDATE_SCREENSHOT") == "1":
        page.screenshot(path=str(ROOT / "docs" / "img" / "lab.png"))


def test_factor_change_redraw_time_is_recorded(page, server):
    """Live mode: change a factor, the plots redraw (debounce + run + draw). Measured, not asserted."""
    open_lab(page, server)
    times = []
    for k, value in enumerate(("0.03 deg/h", "0.04 deg/h", "0.05 deg/h", "0.06 deg/h", "0.07 deg/h", "0.08 deg/h")):
        old = run_id(page)
        page.fill('[data-key="errors.gyro_drift[0]"]', value)
        wait_run(page, old)
        rec = page.evaluate("window.inslabLab.redraws[window.inslabLab.redraws.length - 1]")
        if k:  # the first redraw after load includes plotly's first layout of the figures
            times.append(rec)
    med = {key: statistics.median(r[key] for r in times) for key in ("change_to_redraw_ms", "compute_ms", "draw_ms")}
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    (ARTIFACTS / "lab_timing.json").write_text(json.dumps({"median": med, "runs": times, "debounce_ms": 300,
                                                           "load": os.getloadavg()}, indent=2))
    print(f"\nfactor change -> redraw (1 h parked at 0.1 s, live, 300 ms debounce included): "
          f"median {med['change_to_redraw_ms']:.0f} ms (run {med['compute_ms']:.0f} ms, draw {med['draw_ms']:.0f} ms)")


def test_a_bad_value_shows_the_cli_message(page, server):
    open_lab(page, server)
    old = run_id(page)
    page.fill('[data-key="errors.accel_bias[1]"]', "5 m")
    wait_run(page, old, state="error")
    raw = copy.deepcopy(S.default_raw())
    raw["errors"]["accel_bias"][1] = "5 m"
    with pytest.raises(ConfigError) as exc:
        load_scenario(raw)
    assert page.inner_text("#error").strip() == str(exc.value)
    assert "invalid" in page.get_attribute('[data-key="errors.accel_bias[1]"]', "class")
    shot(page, "lab-error.png")
    old = run_id(page)
    page.fill('[data-key="errors.accel_bias[1]"]', "100 ug")  # fixed: the message goes, the run is drawn
    wait_run(page, old)
    assert page.is_hidden("#error")


def test_the_russian_page_is_russian(page, server):
    open_lab(page, server, "lang=ru")
    strings = page.evaluate("window.INSLAB_I18N")
    assert page.get_attribute("html", "lang") == "ru"
    assert page.inner_text('[data-action="run"]') == strings["ru"]["run"] == "Расчёт"
    for key, text in page.evaluate("""Array.from(document.querySelectorAll('[data-i18n]'))
            .map(e => [e.dataset.i18n, e.textContent])"""):
        assert text == strings["ru"][key], key
        if strings["en"][key] != strings["ru"][key]:  # "API", "max |·|" are the same in both
            assert text != strings["en"][key], key
    titles = page.evaluate("""['plot-position', 'plot-velocity', 'plot-angles']
        .map(id => document.getElementById(id).layout.title.text)""")
    assert titles == [strings["ru"]["pos_title"], strings["ru"]["vel_title"], strings["ru"]["ang_title"]]
    factor_titles = page.eval_on_selector_all("#factors .ftitle", "els => els.map(e => e.textContent)")
    assert len(factor_titles) == 13 and all(any("а" <= c <= "я" for c in s.lower()) for s in factor_titles)
    page.click('[data-view="tasks"]')
    first = page.inner_text("#task-list li h3")
    assert first.startswith("Задание 1")
    shot(page, "lab-ru-tasks.png")
    page.click('[data-view="lab"]')
    shot(page, "lab-ru.png")


def test_task_1_in_the_browser(page, server):
    """Task 1: pick a factor, set it at its typical magnitude, run, compare the direct model with
    the linear equations and the closed form, read the control questions."""
    open_lab(page, server)
    page.click('[data-view="tasks"]')
    page.click('[data-action="open-task"][data-task="factors"]')
    assert page.is_visible("#task-guide")
    assert page.is_checked('[data-action="overlay"]')
    page.select_option('[data-role="task-factor"]', "5")
    old = run_id(page)
    page.click('[data-action="set-factor"]')
    wait_run(page, old)
    preset = httpx.get(f"{server}/api/tasks/factors/preset?factor=5", timeout=30).json()
    assert page.evaluate("window.inslabLab.lastScenario.errors.gyro_drift") == preset["errors"]["gyro_drift"]
    cmp = api(server, "/api/compare", preset).json()
    assert cmp["closed_kind"]
    pos = traces(page, "plot-position")
    for n in ("err_north_m", "err_east_m"):
        for m in ("direct", "linear", "closed"):
            np.testing.assert_array_equal(as_array(pos[f"{n}.{m}"]["y"]), as_array(cmp["columns"][f"{n}.{m}"]))
    rows = page.eval_on_selector_all("#compare-table tbody tr", "rs => rs.map(r => r.dataset.column)")
    assert "err_north_m" in rows
    assert page.eval_on_selector_all("#task-guide .t-questions details", "d => d.length") >= 3
    page.evaluate("window.scrollTo(0, 0)")
    shot(page, "lab-task1.png")


def test_route_on_the_graticule(page, server):
    open_lab(page, server)
    page.uncheck('[data-action="live"]')
    page.select_option('[data-key="motion.kind"]', '"route"')
    page.fill('[data-key="motion.speed"]', "250 m/s")
    page.fill('[data-key="motion.to.latitude"]', "55.03 deg")
    page.fill('[data-key="motion.to.longitude"]', "82.92 deg")
    page.fill('[data-key="run.output_interval"]', "60 s")
    page.fill('[data-key="run.step"]', "0.5 s")
    page.fill('[data-key="run.duration"]', "")  # a route without a duration runs until arrival
    old = run_id(page)
    page.click('[data-action="run"]')
    wait_run(page, old)
    tr = traces(page, "plot-track")
    assert tr["destination"]["x"] == [82.92] and tr["destination"]["y"] == [55.03]
    # the route ends at the destination (the ideal solution follows the truth to < 1 km)
    assert abs(tr["track"]["y"][-1] - 55.03) < 0.01 and abs(tr["track"]["x"][-1] - 82.92) < 0.01
    page.eval_on_selector("#plot-track", "e => e.scrollIntoView()")
    shot(page, "lab-route.png")


def test_downloads(page, server):
    open_lab(page, server)
    with page.expect_download() as dl:
        page.click('[data-action="download-csv"]')
    csv = Path(dl.value.path()).read_text(encoding="utf-8")
    raw = page.evaluate("window.inslabLab.lastScenario")
    assert csv == api(server, "/api/simulate/csv", raw).text
    with page.expect_download() as dl:
        page.click('[data-action="download-toml"]')
    assert dl.value.suggested_filename == "scenario.toml"
    import tomllib

    assert tomllib.loads(Path(dl.value.path()).read_text(encoding="utf-8")) == raw


def test_with_a_token_the_printed_address_opens_the_page(browser):
    """`inslab lab --token`: the page opened from the printed address (?token=...) works (its own
    requests carry the cookie it sets); without the token the server answers 401."""
    proc, base = start_lab("--token", "lab-test-token", token="lab-test-token")
    try:
        assert httpx.get(base + "/api/health", timeout=10).status_code == 401
        ctx = browser.new_context()
        pg = ctx.new_page()
        pg.set_default_timeout(WAIT_MS)
        pg.goto(f"{base}/?lang=en&token=lab-test-token")
        pg.wait_for_function("document.body.dataset.ready === '1' && document.body.dataset.state === 'done'")
        assert pg.evaluate("window.inslabLab.lastResult.rows") == 361
        ctx.close()
        other = browser.new_context()  # another browser without the token
        pg = other.new_page()
        resp = pg.goto(f"{base}/")
        assert resp.status == 401
        other.close()
    finally:
        stop_lab(proc)


def test_alignment_view_plots_the_api_numbers(page, server):
    """The Alignment tab: choose a mode, align; the three plotted angles are /api/align's numbers
    for the same scenario; a bad initial angle shows the CLI's message."""
    open_lab(page, server)
    page.click('[data-view="align"]')
    page.select_option("#align-mode", "double_gyrocompassing")
    page.click('[data-action="align"]')
    page.wait_for_function("document.getElementById('view-align').dataset.state === 'done'")
    raw = copy.deepcopy(S.default_raw())
    raw["errors"].pop("tilt", None)
    raw["errors"].pop("azimuth", None)
    sent = page.evaluate("window.inslabLab.lastAlign")
    assert sent["alignment"] == {"mode": "double_gyrocompassing", "initial_tilt": ["30 arcmin", "-20 arcmin"],
                                 "initial_azimuth": "2 deg"}
    assert "tilt" not in sent["errors"] and "azimuth" not in sent["errors"]
    doc = api(server, "/api/align", sent).json()
    # the page's scenario is the default one with its alignment (same factors, start point)
    assert load_scenario(sent).errors == load_scenario({**raw, "alignment": sent["alignment"]}).errors
    tr = traces(page, "plot-align")
    for n in ("alpha_x_arcmin", "alpha_y_arcmin", "alpha_z_arcmin"):
        np.testing.assert_array_equal(as_array(tr[n]["y"]), as_array(doc["columns"][n]), err_msg=n)
        np.testing.assert_allclose(as_array(tr[n]["x"]) * 60.0, as_array(doc["columns"]["t_s"]), rtol=1e-12, atol=1e-9)
    final = page.get_attribute('#align-final tr[data-column="alpha_z_arcmin"] td', "data-value")
    assert float(final) == doc["final"]["alpha_z_arcmin"]
    shot(page, "lab-alignment.png")
    page.fill('[data-akey="initial_azimuth"]', "2 m")
    page.click('[data-action="align"]')
    page.wait_for_function("document.getElementById('view-align').dataset.state === 'error'")
    bad = dict(sent, alignment={**sent["alignment"], "initial_azimuth": "2 m"})
    try:
        load_scenario(bad)
    except ConfigError as exc:
        message = str(exc)
    else:
        raise AssertionError("scenario unexpectedly valid")
    assert page.inner_text("#align-error") == message


def test_alignment_view_draws_the_two_sigma_band_with_noise(page, server):
    """With a sensor noise set (the Covariance tab's noise panel), the Alignment tab draws the
    +-2 sigma band of each angle around the noise-free alignment: the band's lines are
    /api/align's band for the same scenario, and the realisation is drawn with it."""
    open_lab(page, server)
    page.click('[data-view="cov"]')
    page.fill('[data-key="noise.gyro_arw[0]"]', "0.005")
    page.fill('[data-key="noise.gyro_arw[1]"]', "0.005")
    page.click('[data-view="align"]')
    page.select_option("#align-mode", "normal_10")
    page.click('[data-action="align"]')
    page.wait_for_function("document.getElementById('view-align').dataset.state === 'done'", timeout=60000)
    sent = page.evaluate("window.inslabLab.lastAlign")
    assert sent["noise"]["gyro_arw"][:2] == ["0.005 deg/h**0.5", "0.005 deg/h**0.5"]
    doc = api(server, "/api/align", sent).json()
    assert doc["band"] is not None
    tr = traces(page, "plot-align")
    for n in ("alpha_x_arcmin", "alpha_y_arcmin", "alpha_z_arcmin"):
        for side in ("lo", "hi"):
            np.testing.assert_array_equal(as_array(tr[f"{n}.{side}"]["y"]), as_array(doc["band"][n][side]), err_msg=n)
        np.testing.assert_array_equal(as_array(tr[n]["y"]), as_array(doc["columns"][n]), err_msg=n)
    # the azimuth's band is open (the noise moves it), the realisation mostly inside it
    two = as_array(doc["band"]["alpha_z_arcmin"]["two_sigma"])
    assert two[-1] > 0.1
    shot(page, "lab-alignment-band.png")


def cov_id(pg):
    return pg.evaluate("document.getElementById('view-cov').dataset.runId || '0'")


def wait_cov(pg, old, state="done", timeout=WAIT_MS):
    pg.wait_for_function(f"""(document.getElementById('view-cov').dataset.runId || '0') !== '{old}'
        && document.getElementById('view-cov').dataset.state === '{state}'""", timeout=timeout)


# the first run with sensor noise may compile the direct run's noise kernel (an empty numba
# cache, as in CI: tens of seconds on a loaded 2-core machine); the runs share the lab's pool
COLD_MS = 300_000


def test_covariance_view_plots_the_api_numbers(page, server):
    """The Covariance tab: set a sensor-noise value, the envelopes are recomputed; the plotted
    +-2 sigma lines and the budget's stacked shares are /api/covariance's numbers for the same
    request, the direct run of the same scenario is drawn over them; a bad noise value shows
    the CLI's message and marks its input. The redraw time after a change is recorded."""
    open_lab(page, server)
    old = cov_id(page)
    page.click('[data-view="cov"]')  # the first visit computes the envelopes
    wait_cov(page, old)
    old = cov_id(page)
    page.fill('[data-key="noise.gyro_arw[0]"]', "0.003")  # a bare number: the unit shown (deg/h**0.5)
    wait_cov(page, old, timeout=COLD_MS)
    sent = page.evaluate("window.inslabLab.lastCovRequest")
    assert sent["scenario"]["noise"]["gyro_arw"] == ["0.003 deg/h**0.5", "0 deg/h**0.5", "0 deg/h**0.5"]
    assert sent["sigmas"] == {"errors": sent["scenario"]["errors"]}  # the Lab tab's factors as 1 sigma
    raw = copy.deepcopy(S.default_raw())
    assert load_scenario(sent["scenario"]).errors == load_scenario(raw).errors
    doc = api(server, "/api/covariance", sent).json()
    assert "gyro_arw" in doc["sources"] and "gyro_drift" in doc["sources"]
    t = as_array(doc["columns"]["t_s"])
    for plot, names in (("plot-cov-position", ("err_north_m", "err_east_m")),
                        ("plot-cov-velocity", ("err_vn_mps", "err_ve_mps")),
                        ("plot-cov-angles", ("alpha_x_arcmin", "alpha_y_arcmin", "alpha_z_arcmin"))):
        tr = traces(page, plot)
        for n in names:
            s2 = as_array(doc["columns"][f"{n}.two_sigma"])
            np.testing.assert_array_equal(as_array(tr[f"{n}.two_sigma"]["y"]), s2, err_msg=n)
            np.testing.assert_array_equal(as_array(tr[f"{n}.minus_two_sigma"]["y"]), -s2, err_msg=n)
            np.testing.assert_allclose(as_array(tr[f"{n}.two_sigma"]["x"]) * 60.0, t, rtol=1e-12, atol=1e-9)
    # the direct run of the same scenario (one realisation of the noise) over the envelopes
    page.wait_for_function("document.body.dataset.state === 'done' && "
                           "document.getElementById('plot-cov-position').data.some(t => t.meta === 'err_north_m.direct')",
                           timeout=COLD_MS)
    assert page.evaluate("JSON.stringify(window.inslabLab.lastScenario) === "
                         "JSON.stringify(window.inslabLab.lastCovRequest.scenario)")
    direct = page.evaluate("window.inslabLab.lastResult.columns")
    np.testing.assert_array_equal(as_array(traces(page, "plot-cov-position")["err_north_m.direct"]["y"]),
                                  as_array(direct["err_north_m"]))
    # the budget of a chosen column: each source's share, stacked
    page.select_option("#cov-column", "alpha_z_arcmin")
    bud = traces(page, "plot-cov-budget")
    assert sorted(bud) == sorted(f"budget.{s}" for s in doc["sources"])
    for s in doc["sources"]:
        np.testing.assert_array_equal(as_array(bud[f"budget.{s}"]["y"]), as_array(doc["budget"]["alpha_z_arcmin"][s]))
    final = page.get_attribute('#cov-table tr[data-column="err_north_m"] td:nth-child(2)', "data-value")
    assert float(final) == doc["columns"]["err_north_m.two_sigma"][-1]
    page.evaluate("window.scrollTo(0, 0)")
    shot(page, "lab-covariance.png")
    page.eval_on_selector("#plot-cov-budget", "e => e.scrollIntoView()")
    shot(page, "lab-covariance-budget.png")
    # more changes, for the redraw time (recorded, not asserted)
    settled = ("document.body.dataset.state === 'done' && JSON.stringify(window.inslabLab.lastScenario) === "
               "JSON.stringify(window.inslabLab.lastCovRequest.scenario)")
    for value in ("0.004", "0.005", "0.006", "0.007"):
        page.wait_for_function(settled)  # the direct run of the previous change drawn too, as a user would wait
        old = cov_id(page)
        page.fill('[data-key="noise.gyro_bias_instability[2]"]', value)
        wait_cov(page, old)
    times = page.evaluate("window.inslabLab.covTimes").copy()
    changes = [r for r in times[2:] if r["change_to_redraw_ms"] is not None]
    med = {key: statistics.median(r[key] for r in changes) for key in ("change_to_redraw_ms", "compute_ms", "draw_ms")}
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    (ARTIFACTS / "lab_covariance_timing.json").write_text(json.dumps({"median": med, "runs": times, "debounce_ms": 300,
                                                                      "load": os.getloadavg()}, indent=2))
    print(f"\nnoise change -> covariance redraw (1 h parked, live, 300 ms debounce included): median "
          f"{med['change_to_redraw_ms']:.0f} ms (request {med['compute_ms']:.0f} ms, draw {med['draw_ms']:.0f} ms)")
    # a bad value: the CLI's message, its input marked
    old = cov_id(page)
    page.fill('[data-key="noise.gyro_arw[1]"]', "3 m")
    wait_cov(page, old, state="error")
    bad = copy.deepcopy(page.evaluate("window.inslabLab.lastCovRequest"))
    bad["scenario"]["noise"]["gyro_arw"][1] = "3 m"
    with pytest.raises(ConfigError) as exc:
        load_scenario(bad["scenario"])
    assert page.inner_text("#cov-error").strip() == str(exc.value)
    assert "invalid" in page.get_attribute('[data-key="noise.gyro_arw[1]"]', "class")


def test_the_russian_covariance_view(page, server):
    open_lab(page, server, "lang=ru")
    old = cov_id(page)
    page.click('[data-view="cov"]')
    wait_cov(page, old)
    strings = page.evaluate("window.INSLAB_I18N")["ru"]
    assert page.inner_text('[data-view="cov"]') == strings["tab_cov"] == "Ковариационный анализ"
    assert page.evaluate("document.getElementById('plot-cov-position').layout.title.text") == strings["cov_pos_title"]
    titles = page.eval_on_selector_all("#noise-body .ntitle", "els => els.map(e => e.textContent)")
    assert len(titles) == 7 and all(any("а" <= ch <= "я" for ch in s.lower()) for s in titles)
    shot(page, "lab-ru-covariance.png")
