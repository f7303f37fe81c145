"""The alignment study (inslab.studies.alignment): structure, and its numbers against closed forms
and statistics computed here. Quick form by default, full with INSLAB_FULL=1."""
import csv
import json
import math

import numpy as np
import pytest

from inslab.alignment import MODES
from inslab.alignment.closed_forms import double_gyrocompass_residual
from inslab.earth import EARTH_RATE, WGS84
from inslab.studies import STUDIES
from inslab.studies import alignment as A

from conftest import FULL

pytestmark = pytest.mark.slow
DEG = math.radians(1.0)
ARCMIN = DEG / 60.0


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("alignment")
    return STUDIES["alignment"].run(None, out, quick=not FULL), out


def test_outputs_and_registry(study):
    res, out = study
    st = STUDIES["alignment"]
    assert st.task == () and st.title_ru and st.summary_en
    assert [p.name for p in res.figures] == ["alignment_latitude.png"]
    assert res.figures[0].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    for tname, cols in res.tables.items():
        with open(out / f"{tname}.csv", newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
        assert rows[0] == list(cols) and len(rows) - 1 == len(next(iter(cols.values())))
    doc = json.loads((out / "alignment.json").read_text(encoding="utf-8"))
    assert doc["study"] == "alignment" and set(doc["two_sigma"]) == set(MODES)
    assert len(res.conclusions_en) == len(res.conclusions_ru) >= 5


def test_allowables_match_closed_forms(study):
    """The simulated (linear-response) allowables at 70 deg against U cos(phi) 0.25 deg,
    g 0.25 deg / tg(phi), 2 x 0.25 deg and 2 U cos(phi) 0.25 deg."""
    res, _ = study
    t = res.tables["alignment_allowable"]
    rows = {(m, q): (s, c) for m, q, s, c in zip(t["mode"], t["quantity"], t["allowable_simulated"],
                                                  t["allowable_closed_form"])}
    phi = math.radians(70.0)
    limit = math.radians(0.25)
    uc = EARTH_RATE * math.cos(phi)
    g = float(WGS84.normal_gravity(phi))
    deg_h = DEG / 3600.0
    want = {("normal_15", "residual east drift"): limit * uc / deg_h,
            ("normal_15", "east accelerometer bias"): limit * g / math.tan(phi) / 9.80665e-6,
            ("double_gyrocompassing", "turn error"): 0.5,
            ("double_gyrocompassing", "east drift change between positions"): 2 * limit * uc / deg_h}
    for key, w in want.items():
        sim, closed = rows[key]
        assert closed == pytest.approx(w, rel=1e-9)
        # the simulated response includes the loops' unsettled remainder and (exact model) second
        # order terms of a 1' / 0.001 deg/h input: < 0.1 % measured; 0.5 %
        assert sim == pytest.approx(w, rel=5e-3), key
    # double gyrocompassing cancels a constant east drift: its allowable is > 1000 x the single one
    assert rows[("double_gyrocompassing", "residual east drift")][0] > 1000 * rows[("normal_15", "residual east drift")][0]


def test_contributions_of_the_turn_and_drift_change_are_the_closed_forms(study):
    res, _ = study
    d = res.data["contributions_at_70deg_arcmin"]["double_gyrocompassing"]
    phi = math.radians(70.0)
    track = A.default_scenario(True).start.track
    # the turn error at +2 sigma gives half of it
    assert d["turn_error"] == pytest.approx(A.TURN_2S / 2 / ARCMIN, abs=2e-3)
    sig = res.data["sigma_1"]
    dd = A.DRIFT_CHANGE_FRACTION * 2 * sig["gyro_drift[0]"]
    want = double_gyrocompass_residual(phi, track, 0.0, (dd, 0.0, 0.0)) / ARCMIN
    assert d["drift_change[0]"] == pytest.approx(want, rel=5e-3, abs=2e-3)
    # a constant drift is cancelled by the double mode, not by the single one
    s = res.data["contributions_at_70deg_arcmin"]["normal_15"]
    assert abs(d["gyro_drift[0]"]) < 0.02 * abs(s["gyro_drift[0]"])


def test_monte_carlo_two_sigma_against_rss_of_single_inputs(study):
    """Where the response is linear (settled modes), the Monte Carlo 2 sigma equals the root sum
    of squares of the single-input responses at 2 sigma. With n members the estimate of 2 sigma
    has a relative standard deviation 1/sqrt(2 n) (5 % for 200): 25 % is 5 standard deviations
    (a correct implementation fails < 1e-6)."""
    res, _ = study
    lats = res.data["latitudes_deg"]
    i = lats.index(70.0)
    n = res.data["members_per_latitude"]
    tol = 5.0 / math.sqrt(2 * n)
    for mode in ("normal_15", "double_gyrocompassing"):
        mc = res.data["two_sigma"][mode]["azimuth_rad"][i] / ARCMIN
        rss = res.data["contributions_at_70deg_arcmin"][mode]["RSS"]
        assert mc == pytest.approx(rss, rel=tol), mode


def test_emergency_keeps_the_stored_heading(study):
    res, _ = study
    two = np.array(res.data["two_sigma"]["emergency"]["azimuth_rad"])
    # the heading 2 sigma is the 2 deg of the stored heading, within the sampling error
    tol = 5.0 / math.sqrt(2 * res.data["members_per_latitude"])
    assert np.all(np.abs(two / A.PRE_AZIMUTH_2S - 1.0) < tol)


def test_with_alignment_puts_the_alignment_end_state_into_the_members():
    """requirements' second Monte Carlo: each member's tilt and azimuth are what its own
    alignment leaves (compared here with a direct run_members of the same draws)."""
    from inslab.alignment.run import run_members
    from inslab.errors import N_ERROR_PARAMS, flat_index
    from inslab.scenario import AlignmentSettings

    sc = A.default_scenario(True)
    rng = np.random.default_rng(5)
    errs = rng.standard_normal((4, N_ERROR_PARAMS)) * 1e-6
    new, heading = A.with_alignment(sc, errs, seed=11)
    rng2 = np.random.default_rng(11)
    init = rng2.standard_normal((4, 3)) * np.array([A.PRE_TILT_2S, A.PRE_TILT_2S, A.PRE_AZIMUTH_2S]) / 2.0
    eps = rng2.standard_normal(4) * A.TURN_2S / 2.0
    o = flat_index("gyro_drift", 0)
    dd = rng2.standard_normal((4, 3)) * A.DRIFT_CHANGE_FRACTION * np.abs(errs[:, o:o + 3])
    st = AlignmentSettings(mode="double_gyrocompassing", step=sc.alignment.step,
                           output_interval=sc.alignment.output_interval)
    r = run_members(st, errs, sc.start.latitude, lon=sc.start.longitude, track=sc.start.track, initial=init,
                    turn_error=eps, drift_change=dd, decimation="stages")
    fin = r.alpha[:, -1]
    assert np.array_equal(new[:, flat_index("tilt", 0)], fin[:, 0])
    assert np.array_equal(new[:, flat_index("azimuth", None)], fin[:, 2])
    assert np.allclose(heading, fin[:, 2] + errs[:, flat_index("track_input", None)], rtol=0, atol=1e-15)
    # everything else untouched
    keep = [j for j in range(N_ERROR_PARAMS) if j not in (flat_index("tilt", 0), flat_index("tilt", 1),
                                                           flat_index("azimuth", None))]
    assert np.array_equal(new[:, keep], errs[:, keep])
