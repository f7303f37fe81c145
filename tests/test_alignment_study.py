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
    assert [p.name for p in res.figures] == ["alignment_latitude.png", "alignment_time_constants.png"]
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in res.figures)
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
    # the drift change: what the bias instability gives between the two estimates (780 s apart),
    # 2 sigma sqrt(2 (1 - exp(-780 s / T))), computed here from the study's noise
    nz = res.data["noise"]
    dd = 2 * nz["gyro_bias_instability_deg_h"] * DEG / 3600.0 * math.sqrt(2 * (1 - math.exp(-780.0 / nz["correlation_time_s"])))
    want = double_gyrocompass_residual(phi, track, 0.0, (dd, 0.0, 0.0)) / ARCMIN
    assert d["drift_change[0]"] == pytest.approx(want, rel=5e-3, abs=2e-3)
    # a constant drift is cancelled by the double mode, not by the single one
    s = res.data["contributions_at_70deg_arcmin"]["normal_15"]
    assert abs(d["gyro_drift[0]"]) < 0.02 * abs(s["gyro_drift[0]"])


def test_monte_carlo_two_sigma_against_the_covariance(study):
    """With the sensors' noise, the Monte Carlo of the direct model (each member's noise from its
    own stream) against the covariance of the linearised alignment, at every latitude of the
    settled modes. With n members the estimate of 2 sigma has a relative standard deviation
    1/sqrt(2 n) (5 % for 200): 5 standard deviations (a correct implementation fails < 1e-5 over
    the 12 comparisons). At 70 deg the noise carries most of the variance (the test would fail
    with the noise dropped from either side)."""
    res, _ = study
    lats = res.data["latitudes_deg"]
    n = res.data["members_per_latitude"]
    tol = 5.0 / math.sqrt(2 * n)
    for mode in ("normal_15", "double_gyrocompassing"):
        cov = res.data["covariance_two_sigma"][mode]
        for i, lat in enumerate(lats):
            if lat > 70.0:
                continue
            mc = res.data["two_sigma"][mode]["azimuth_rad"][i]
            assert mc == pytest.approx(cov["total"][i], rel=tol), (mode, lat)
            if lat == 70.0:   # the noise carries most of the variance there (dropping it fails)
                assert cov["noise"][i] ** 2 > 0.5 * cov["total"][i] ** 2


def test_noise_allowables_give_the_limit(study):
    """The allowable gyro noise at 70 deg: a covariance run at the allowable value alone gives
    0.25 deg (the linear model's variance is proportional to the noise's square; checked here
    by a run at that value, not by the scaling), and beside the rest of the budget the total
    is 0.25 deg."""
    from inslab.errors import ErrorFactors
    from inslab.scenario import NoiseSettings

    res, _ = study
    a = res.data["noise_allowable_at_70deg"]["double_gyrocompassing"]["gyro_arw"]
    base = A.default_scenario(True)
    st = A._settings(base, "double_gyrocompassing")
    noise = NoiseSettings(gyro_arw=(a["alone"] * DEG / 60.0,) * 3)
    h = A.heading_budget(base, st, math.radians(70.0), ErrorFactors().packed(), noise)
    assert math.degrees(h["noise"]) == pytest.approx(0.25, rel=1e-6)
    assert h["constants"] == 0.0 and h["total"] >= h["noise"]


def test_optimum_azimuth_time_constant_is_a_minimum(study):
    """The time constant found minimises the heading 2 sigma at 70 deg: the objective there is
    below the preset's and not above its value 25 % to either side (within the search's
    tolerance, 0.1 in log T: 1 % of the objective near the flat minimum)."""
    from inslab.scenario import NoiseSettings

    res, _ = study
    nzd = res.data["noise"]
    noise = NoiseSettings(gyro_arw=(nzd["gyro_arw_deg_sqrt_h"] * DEG / 60.0,) * 3,
                          gyro_bias_instability=(nzd["gyro_bias_instability_deg_h"] * DEG / 3600.0,) * 3,
                          gyro_correlation_time=(nzd["correlation_time_s"],) * 3)
    base = A.default_scenario(True)
    s1 = np.zeros(len(A._component_sigmas(A.ErrorFactors()).tolist()))
    from inslab.errors import flat_index as fi

    for name, v in res.data["sigma_1"].items():
        key, _, idx = name.partition("[")
        s1[fi(key, int(idx[:-1]) if idx else None)] = v
    o = res.data["optimum_azimuth_time_constant"]["double_gyrocompassing"]
    st = A._settings(base, "double_gyrocompassing")
    lat = math.radians(70.0)

    def f(T):
        return math.degrees(A.heading_budget(base, A._with_azimuth_time_constant(st, T), lat, s1, noise)["total"])

    best = f(o["optimum_s"])
    assert best == pytest.approx(o["optimum_heading_2sigma_deg"], rel=1e-9)
    assert best < o["preset_heading_2sigma_deg"]
    assert best <= 1.01 * f(1.25 * o["optimum_s"]) and best <= 1.01 * f(0.8 * o["optimum_s"])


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
    st = AlignmentSettings(mode="double_gyrocompassing", step=sc.alignment.step,
                           output_interval=sc.alignment.output_interval)
    r = run_members(st, errs, sc.start.latitude, lon=sc.start.longitude, track=sc.start.track, initial=init,
                    turn_error=eps, decimation="stages")
    fin = r.alpha[:, -1]
    assert np.array_equal(new[:, flat_index("tilt", 0)], fin[:, 0])
    assert np.array_equal(new[:, flat_index("azimuth", None)], fin[:, 2])
    assert np.allclose(heading, fin[:, 2] + errs[:, flat_index("track_input", None)], rtol=0, atol=1e-15)
    # everything else untouched
    keep = [j for j in range(N_ERROR_PARAMS) if j not in (flat_index("tilt", 0), flat_index("tilt", 1),
                                                           flat_index("azimuth", None))]
    assert np.array_equal(new[:, keep], errs[:, keep])
