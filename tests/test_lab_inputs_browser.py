"""The Log & track tab in a real browser (Chromium driven by playwright) against `inslab lab`:
upload a small static log -> the plotted Allan deviation and fitted model are the API's
numbers, the snippet is the API's; upload a small track -> the Lab tab runs motion.kind =
"track" and the plotted truth passes through the track's points."""
import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_lab_browser import (CHROMIUM, CHROMIUM_ARGS, WAIT_MS, api, open_lab, playwright_api,  # noqa: E402
                              pytestmark, run_id, traces, wait_run)
from test_lab_inputs import track_csv, white_log  # noqa: E402

__all__ = ["pytestmark"]


@pytest.fixture(scope="module")
def page(server):
    with playwright_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        pg = b.new_page(viewport={"width": 1440, "height": 1000})
        pg.set_default_timeout(WAIT_MS)
        errors = []
        pg.on("pageerror", lambda e: errors.append(str(e)))
        yield pg
        b.close()
        assert errors == [], f"script errors: {errors}"


def test_upload_a_log_plots_the_api_allan_deviation(page, server, tmp_path):
    _y, text = white_log(5)
    f = tmp_path / "static.csv"
    f.write_text(text)
    open_lab(page, server)
    page.click('[data-view="inputs"]')
    page.set_input_files("#allan-file", str(f))
    page.click('[data-up="allan"]')
    page.wait_for_function("document.body.dataset.allan === 'done'")
    want = api(server, "/api/allan", {"csv": text}).json()
    got = traces(page, "plot-allan")
    np.testing.assert_allclose(got["adev:gx"]["x"], want["tau_s"], rtol=1e-12)
    np.testing.assert_allclose(got["adev:gx"]["y"], want["axes"][0]["adev"], rtol=1e-12)
    np.testing.assert_allclose(got["model:gx"]["y"], want["axes"][0]["model"], rtol=1e-12)
    assert page.inner_text("#allan-snippet").strip() == want["noise_toml"].strip()
    assert "gyro_arw" in page.inner_text("#allan-snippet")


def test_upload_a_bad_log_shows_the_message(page, server, tmp_path):
    f = tmp_path / "short.csv"
    f.write_text("t,gx [deg/h]\n0,1\n0.1,2\n")
    page.set_input_files("#allan-file", str(f))
    page.click('[data-up="allan"]')
    page.wait_for_function("document.body.dataset.allan === 'error'")
    assert "csv: too short" in page.inner_text("#allan-error")


def test_upload_a_track_and_run_it(page, server, tmp_path):
    rows, text = track_csv()
    f = tmp_path / "flight.csv"
    f.write_text(text)
    page.set_input_files("#track-file", str(f))
    page.evaluate("""() => { document.querySelector('[data-key="run.step"]').value = '0.1 s';
        document.querySelector('[data-key="run.output_interval"]').value = '10 s'; }""")  # output at the points' times
    old = run_id(page)
    page.click('[data-up="track"]')
    page.wait_for_function("document.body.dataset.track === 'done'")
    assert "13" in page.inner_text("#track-status")
    page.click('[data-up="to-lab"]')
    wait_run(page, old)
    sc = page.evaluate("window.inslabLab.lastScenario")
    assert sc["motion"]["kind"] == "track" and len(sc["motion"]["waypoints"]) == len(rows)
    assert "latitude" not in sc.get("start", {})
    tr = traces(page, "plot-track")["track"]
    lon, lat = np.array(tr["x"]), np.array(tr["y"])
    for _t, la, lo, _h in rows:  # the drawn truth passes within 1 m of every point (a run step of the
        # lab's default; measured drift 0.3 m in 600 s, tests/test_lab_inputs.py)
        d = np.hypot(np.radians(lat - la) * 6.3856e6, np.radians(lon - lo) * 6.3944e6 * math.cos(math.radians(la)))
        assert d.min() < 1.0, (la, lo, d.min())
