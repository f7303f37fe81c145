"""The lab's Aided tab in a real browser (Chromium driven by playwright) against ``inslab lab``
on a free loopback port (docs/lab.md, issue 23): the tab opens with its default (2 h cruise,
fixes every 10 min), the plotted free and aided errors, the +-2 sigma band and the 802M line
are ``POST /api/aided``'s numbers for the request the page sent; a control changed redraws the
plots with the new numbers; a bad value shows the CLI's message and marks its control; the Lab
tab's scenario with ZUPT; the Russian tab. Every wait is bounded. The tab's screenshot goes to
tests/artifacts/lab-aided.png (INSLAB_ARTIFACTS overrides); INSLAB_UPDATE_SCREENSHOT=1 also
writes docs/img/lab-aided.png.
"""
import copy
import os
from pathlib import Path

import numpy as np
import pytest

playwright_api = pytest.importorskip("playwright.sync_api")
httpx = pytest.importorskip("httpx")

from conftest import CHROMIUM, watched_page  # noqa: E402
from inslab._exceptions import ConfigError  # noqa: E402
from inslab.config import load_scenario  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
ARTIFACTS = Path(os.environ.get("INSLAB_ARTIFACTS", ROOT / "tests" / "artifacts"))
WAIT_MS = 60_000   # every wait in the page is bounded by this
COLD_MS = 300_000  # the first filter run may load (or compile) the numba kernels on a loaded host

pytestmark = pytest.mark.skipif(not Path(CHROMIUM).exists(), reason=f"no Chromium at {CHROMIUM}")


@pytest.fixture
def page(browser, server):
    with watched_page(browser, server, WAIT_MS) as pg:
        yield pg


def open_aided(pg, server, lang="en"):
    pg.goto(f"{server}/?lang={lang}")
    pg.wait_for_function("document.body.dataset.ready === '1' && document.body.dataset.state === 'done' && "
                         "document.getElementById('view-aided').dataset.ready === '1'", timeout=COLD_MS)
    pg.click('[data-view="aided"]')  # the first visit computes
    wait_aided(pg, "0", timeout=COLD_MS)


def aid_id(pg):
    return pg.evaluate("document.getElementById('view-aided').dataset.runId || '0'")


def wait_aided(pg, old, state="done", timeout=WAIT_MS):
    pg.wait_for_function(f"""(document.getElementById('view-aided').dataset.runId || '0') !== '{old}'
        && document.getElementById('view-aided').dataset.state === '{state}'""", timeout=timeout)


def traces(pg, plot):
    return pg.evaluate(f"""() => Object.fromEntries(document.getElementById('{plot}').data
        .filter(t => t.meta).map(t => [t.meta, {{x: Array.from(t.x), y: Array.from(t.y)}}]))""")


def as_array(values):
    return np.array([np.nan if v is None else v for v in values], dtype=float)


def api(server, body):
    r = httpx.post(server + "/api/aided", json=body, timeout=120)
    assert r.status_code == 200, r.text[:300]
    return r.json()


def check_plots(pg, doc):
    """Every plotted trace is the API's numbers: the bands +-2 sigma, the aided and the free
    errors, the radial errors (zeros left out on the log axis), the 802M lines."""
    c = doc["columns"]
    t = as_array(c["t_s"])
    k = 3600.0 if t[-1] > 7200.0 else 60.0
    for plot, names in (("plot-aid-position", ("err_north_m", "err_east_m")),
                        ("plot-aid-velocity", ("err_vn_mps", "err_ve_mps")),
                        ("plot-aid-angles", ("alpha_x_arcmin", "alpha_y_arcmin", "alpha_z_arcmin"))):
        tr = traces(pg, plot)
        for n in names:
            two = as_array(c[f"{n}.filter_two_sigma"])
            np.testing.assert_array_equal(as_array(tr[f"{n}.plus_two_sigma"]["y"]), two, err_msg=n)
            np.testing.assert_array_equal(as_array(tr[f"{n}.minus_two_sigma"]["y"]), -two, err_msg=n)
            np.testing.assert_array_equal(as_array(tr[f"{n}.aided"]["y"]), as_array(c[f"{n}.aided"]), err_msg=n)
            np.testing.assert_array_equal(as_array(tr[f"{n}.free"]["y"]), as_array(c[n]), err_msg=n)
            np.testing.assert_allclose(as_array(tr[f"{n}.aided"]["x"]) * k, t, rtol=1e-12, atol=1e-9)
    rad = traces(pg, "plot-aid-radial")
    for kind in ("free", "aided", "filter"):
        want = as_array(doc["spec"]["series"][kind]["radial_m"])
        want[want <= 0.0] = np.nan
        np.testing.assert_array_equal(as_array(rad[f"radial.{kind}"]["y"]), want, err_msg=kind)
    lim = {f["key"]: f for f in doc["spec"]["figures"]}
    np.testing.assert_array_equal(as_array(rad["limit.coordinates"]["y"]), as_array(lim["coordinates"]["limit"]))
    assert "limit.ground_speed" in traces(pg, "plot-aid-velocity")
    assert "limit.vertical" in traces(pg, "plot-aid-angles")
    ratio = pg.get_attribute('#aid-spec tr[data-figure="coordinates"] td:nth-child(3)', "data-value")
    assert float(ratio) == lim["coordinates"]["ratio_aided"]
    final = pg.get_attribute('#aid-final tr[data-column="err_east_m"] td:nth-child(3)', "data-value")
    assert float(final) == doc["final"]["err_east_m"]["aided"]


def test_the_tab_draws_the_api_numbers_and_redraws_on_a_change(page, server):
    open_aided(page, server)
    sent = page.evaluate("window.inslabAided.lastBody")
    default = httpx.get(server + "/api/aided/default", timeout=30).json()
    assert sent == default  # the tab's default is the server's
    doc = api(server, sent)
    check_plots(page, doc)
    assert doc["spec"]["figures"][0]["ratio_free"] > 1.0 > doc["spec"]["figures"][0]["ratio_filter"]
    before = as_array(traces(page, "plot-aid-position")["err_north_m.plus_two_sigma"]["y"])
    # a control changed: fixes every 30 min (a bare number is taken in the unit shown, min)
    old = aid_id(page)
    page.fill('[data-aidkey="aiding.position_fix.interval"]', "30")
    wait_aided(page, old)
    sent = page.evaluate("window.inslabAided.lastBody")
    assert sent["aiding"]["position_fix"]["interval"] == "30 min"
    doc = api(server, sent)
    check_plots(page, doc)
    after = as_array(traces(page, "plot-aid-position")["err_north_m.plus_two_sigma"]["y"])
    assert np.nanmax(after) > 1.5 * np.nanmax(before)  # fewer fixes: a wider band
    assert doc["updates"] == 4
    page.fill('[data-aidkey="aiding.position_fix.interval"]', "10 min")
    wait_aided(page, aid_id(page))
    page.evaluate("window.scrollTo(0, 0)")
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / "lab-aided.png"))
    if os.environ.get("INSLAB_UPDATE_SCREENSHOT") == "1":
        page.screenshot(path=str(ROOT / "docs" / "img" / "lab-aided.png"))
    times = page.evaluate("window.inslabAided.times")
    print(f"\nAided tab: change -> redraw {times[1]['change_to_redraw_ms']:.0f} ms (request "
          f"{times[1]['compute_ms']:.0f} ms, draw {times[1]['draw_ms']:.0f} ms)")


def test_a_bad_value_shows_the_cli_message_and_marks_the_control(page, server):
    open_aided(page, server)
    old = aid_id(page)
    page.fill('[data-aidkey="aiding.position_fix.interval"]', "7 s")
    wait_aided(page, old, state="error")
    bad = copy.deepcopy(page.evaluate("window.inslabAided.lastBody"))
    bad["aiding"]["position_fix"]["interval"] = "7 s"
    with pytest.raises(ConfigError) as exc:
        load_scenario(bad)
    assert page.inner_text("#aid-error").strip() == str(exc.value)
    assert "invalid" in page.get_attribute('[data-aidkey="aiding.position_fix.interval"]', "class")
    # switched off, the fixes leave no aid at all: the "no aids" message, naming the table
    old = aid_id(page)
    page.uncheck('[data-aid-on="position_fix"]')
    wait_aided(page, old, state="error")
    assert "no aids" in page.inner_text("#aid-error")


def test_the_lab_tabs_scenario_with_zupt(page, server):
    """The Lab tab's default (1 h parked) with its factors as the prior, ZUPT every 60 s."""
    open_aided(page, server)
    page.uncheck('[data-aid-on="position_fix"]')
    page.check('[data-aid-on="zupt"]')
    old = aid_id(page)
    page.select_option("#aid-source", "lab")
    wait_aided(page, old)
    sent = page.evaluate("window.inslabAided.lastBody")
    lab = page.evaluate("window.inslabLab.lastScenario")
    assert {k: v for k, v in sent.items() if k != "aiding"} == lab
    assert set(sent["aiding"]) == {"seed", "estimate", "prior", "feedback", "zupt"}
    sc = load_scenario(sent)
    # the prior is |factor| for every non-zero factor of the Lab tab; the factors 5-13 estimated
    for key, value in vars(sc.errors).items():
        assert np.allclose(np.abs(value), getattr(sc.aiding.prior, key)), key
    assert set(sc.aiding.estimate) == {k for k in ("gyro_drift", "accel_bias", "integrator1_offset",
                                                   "integrator2_offset", "accel_scale", "integrator1_gain",
                                                   "integrator2_gain", "correction_gain")
                                       if np.any(getattr(sc.errors, k))}
    doc = api(server, sent)
    assert doc["streams"] == ["zupt"] and doc["updates"] == 61  # t = 0, 60 s, ..., 1 h
    check_plots(page, doc)


def test_the_russian_tab(page, server):
    open_aided(page, server, "ru")
    strings = page.evaluate("window.INSLAB_I18N")
    assert page.inner_text('[data-view="aided"]') == strings["ru"]["tab_aided"] == "Коррекция"
    titles = page.evaluate("""['plot-aid-radial', 'plot-aid-position', 'plot-aid-velocity', 'plot-aid-angles']
        .map(id => document.getElementById(id).layout.title.text)""")
    keys = ("aid_radial_title", "aid_pos_title", "aid_vel_title", "aid_ang_title")
    assert titles == [strings["ru"][k] for k in keys]
    for el in page.eval_on_selector_all("#view-aided [data-i18n]", "els => els.map(e => [e.dataset.i18n, e.textContent])"):
        assert el[1] == strings["ru"][el[0]], el
    names = page.evaluate("document.getElementById('plot-aid-position').data.map(t => t.name)")
    assert any("с коррекцией" in n for n in names)
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / "lab-aided-ru.png"))
