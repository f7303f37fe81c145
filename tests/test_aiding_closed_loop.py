"""Closed-loop aiding inside the nonlinear direct run (inslab.aiding.closed_loop, docs/aiding.md "Feedback").

Independent checks:

- the resets undo a known error of the real state exactly (the error built by the definitions of
  docs/theory/error-equations.md §1 and docs/theory/i21.md, not by the reset code);
- no update (no aids, every sigma infinite): the closed-loop run is the free run bit for bit;
- small errors, parked (the filter's transition exact): closed and open loop (the free run minus the
  estimate) differ by second-order terms only -- halving every error, prior and measurement sigma
  (which leaves the gains unchanged) divides the difference by 4 (3.8 to 4.2), and it is below the
  free errors' second-order scale; in flight the open loop also carries the filter's segment
  discretisation (first order, 2e-3), which shrinks with shorter segments;
- the fed-back factors and noise shaping states, summed and propagated, are the open loop's estimates;
- after an [alignment] the rerun keeps the hand-off (bit for bit with no update, the same filter);
- ``inslab run`` writes the loop asked for;
- a large azimuth error (5 deg, exact platform): the closed loop stays inside the filter's 2 sigma,
  the open loop's aided errors leave it;
- Monte Carlo (200 members drawn from the prior, sensor noise, Doppler scale error) over a flight
  with turns: the members' summed squared normalised aided errors against chi^2(200) at 4 times x
  7 columns, each two-sided at 1 - 1e-4/28 (the run fails < 1e-4 for a consistent filter).
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy import stats
from scipy.linalg import expm

from _aiding import PRIOR_AND_FIX, read_csv
from inslab import frames
from inslab.aiding import resets as RS
from inslab.aiding.closed_loop import closed_loop_members, simulate_closed_loop
from inslab.errormodel.models import ROWS
from inslab.mechanization.common import RAD2ARCMIN

LEGS = {"kind": "legs", "initial_speed": "200 m/s", "legs": [
    {"duration": "5 min"}, {"duration": "3 min", "turn": "90 deg", "speed": "250 m/s"}, {"duration": "7 min"},
    {"duration": "2 min", "turn": "-120 deg"}, {"duration": "13 min"}]}
PRIOR = {"tilt": "1 arcmin", "azimuth": "20 arcmin", "gyro_drift": "0.01 deg/h", "accel_bias": "50 ug"}
NOISE = {"gyro_arw": "0.005 deg/h**0.5", "gyro_bias_instability": "0.01 deg/h", "gyro_correlation_time": "20 min",
         "accel_bias_instability": "50 ug", "accel_correlation_time": "10 min", "seed": 3}
CHECKED = ("err_north_m", "err_east_m", "err_vn_mps", "err_ve_mps", "alpha_x_arcmin", "alpha_y_arcmin",
           "alpha_z_arcmin")
R_EARTH = 6.371e6


def _scenario(kind="orthodromic", platform="small_angle", duration="30 min", errors=None, aiding=None, noise=None,
              integrator="rk4"):
    from inslab.config import load_scenario

    d = {"run": {"duration": duration, "step": "0.5 s", "output_interval": "10 s", "integrator": integrator},
         "motion": LEGS, "system": {"kind": kind}, "model": {"platform": platform},
         "aiding": aiding if aiding is not None else {"prior": PRIOR, "seed": 5}}
    if errors:
        d["errors"] = errors
    if noise:
        d["noise"] = noise
    return load_scenario(d)


def _skew(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


# -- the resets on a known error --------------------------------------------------------------
def test_rotation_matrices_are_the_exponential_of_the_skew_matrix():
    """The resets' rotation (gimbals.rotation_from_vector) at the resets' angles."""
    from inslab.gimbals import rotation_from_vector

    rv = np.array([[1e-3, -2e-3, 5e-4], [0.3, 0.2, -1.1], [1e-10, 0.0, -3e-10], [0.0, 0.0, 0.0]])
    R = rotation_from_vector(rv)
    for i, v in enumerate(rv):
        np.testing.assert_allclose(R[i], expm(_skew(v)), rtol=0, atol=1e-15)


def test_orthodromic_reset_undoes_a_known_error():
    """u~ = exp(-[beta x]) u (so u~ u^T = I - [beta x] to first order, the error state's definition),
    V~ = V + dV, alpha: the reset with (dV, alpha, beta) returns u, V and zero angles (1e-15)."""
    u = frames.mat_tg(0.9, 0.6, 0.4)
    beta, dV, alpha = np.array([2e-4, -1e-4, 3e-3]), np.array([0.7, -0.2]), np.array([1e-4, -2e-4, 5e-3])
    ut = expm(-_skew(beta)) @ u
    np.testing.assert_allclose(ut @ u.T - np.eye(3), -_skew(beta), atol=1e-5)   # first order: beta^2
    V = np.array([210.0, -35.0])
    real = np.concatenate([ut[:, 0], ut[:, 1], V + dV, alpha])[None]
    RS.DX_RESETS["orthodromic", "small_angle"](real, np.concatenate([dV, alpha, beta])[None])
    np.testing.assert_allclose(real[0, :6], np.concatenate([u[:, 0], u[:, 1]]), atol=1e-15)
    np.testing.assert_allclose(real[0, 6:8], V, atol=1e-12)
    np.testing.assert_allclose(real[0, 8:], 0.0, atol=1e-18)


@pytest.mark.parametrize("kind,i0", [("orthodromic", 8), ("geographic", 4)])
def test_exact_platform_torquing(kind, i0):
    """The exact platform's quaternion with rotation vector alpha, torqued by -alpha, is the identity;
    torqued by -(alpha + d) its rotation vector is -d up to |alpha| |d| (second order)."""
    from inslab._kernels.exact_platform import quaternion_from_rotation_vector, rotation_vector_from_quaternion

    alpha = np.array([3e-3, -2e-3, 0.08])
    n = i0 + 4
    real = np.zeros((2, n))
    real[:, i0:] = quaternion_from_rotation_vector(alpha)
    dx = np.zeros((2, 8 if kind == "orthodromic" else 7))
    ia = slice(2, 5) if kind == "orthodromic" else slice(4, 7)
    d = np.array([1e-4, 2e-4, -3e-4])
    dx[0, ia], dx[1, ia] = alpha, alpha + d
    if kind == "orthodromic":
        real[:, 0:6] = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0]
    RS.DX_RESETS[kind, "exact"](real, dx)
    np.testing.assert_allclose(real[0, i0:], [1.0, 0.0, 0.0, 0.0], atol=1e-16)
    rv = rotation_vector_from_quaternion(real[1, i0:])
    assert np.max(np.abs(rv + d)) < np.linalg.norm(alpha) * np.linalg.norm(d)


def test_geographic_reset_undoes_a_known_error():
    x = np.array([0.9, 0.6, 120.0, -80.0])
    dx = np.array([1e-5, -2e-5, 0.3, -0.1, 1e-4, -2e-4, 4e-3])
    real = np.concatenate([x + dx[:4], dx[4:]])[None]
    RS.DX_RESETS["geographic", "small_angle"](real, dx[None])
    np.testing.assert_allclose(real[0, :4], x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(real[0, 4:], 0.0, atol=1e-18)


# -- no update: the free run ------------------------------------------------------------------
@pytest.mark.parametrize("kind,platform,integrator", [("orthodromic", "small_angle", "rk4"),
                                                      ("orthodromic", "small_angle", "rectangle"),
                                                      ("orthodromic", "exact", "rk4"),
                                                      ("geographic", "small_angle", "rk4"),
                                                      ("geographic", "exact", "rk4")])
def test_no_update_is_the_free_run_bit_for_bit(kind, platform, integrator):
    import inslab

    errors = {"tilt": ["1 arcmin", "-0.5 arcmin"], "azimuth": "10 arcmin", "gyro_drift": ["0.01 deg/h"] * 3}
    fixes = {"prior": PRIOR, "seed": 5, "position_fix": {"interval": "1 min", "sigma": "30 m"},
             "doppler": {"interval": "10 s", "sigma": "0.2 m/s"}}
    sc = _scenario(kind, platform, "10 min", errors, fixes, integrator=integrator)
    free = inslab.simulate(sc)
    ai = sc.aiding
    for case in (replace(ai, position_fix=None, doppler=None),
                 replace(ai, position_fix=replace(ai.position_fix, sigma=np.inf),
                         doppler=replace(ai.doppler, sigma=np.inf))):
        run = simulate_closed_loop(sc, case)
        assert run.loop.cov.updates == 0
        for c, v in free.columns.items():
            assert np.array_equal(np.asarray(run.columns[c]), np.asarray(v), equal_nan=True), c
    run = simulate_closed_loop(sc)              # with the fixes it does change (the check above can fail)
    assert run.loop.cov.updates > 0
    assert not np.array_equal(run.columns["err_north_m"], free.columns["err_north_m"])


def test_no_update_members_with_noise_bit_for_bit():
    """Several members with sensor noise (the blocked kernels, the carried noise state)."""
    from inslab.simulation import output_columns, run_direct

    sc = _scenario(duration="10 min", noise=NOISE, integrator="rectangle")
    errs = np.random.default_rng(1).standard_normal((5, 26)) * sc.aiding.prior.packed()
    free = output_columns(sc, run_direct(sc, errs.copy()), None)
    run = closed_loop_members(sc, errs, replace(sc.aiding, position_fix=None, doppler=None))
    for c in CHECKED:
        assert np.array_equal(run.columns[c], free[c]), c


# -- small errors: the open loop to second order ----------------------------------------------
def _scaled(kind, s, parked=False):
    """The scenario with every error, prior sigma and measurement sigma times s (the gains stay)."""
    u = {"tilt": ["1 arcmin", "-0.7 arcmin"], "azimuth": "15 arcmin",
         "gyro_drift": ["0.01 deg/h", "-0.008 deg/h", "0.01 deg/h"], "accel_bias": ["40 ug", "-30 ug"]}

    def times(q):
        v, unit = q.split(" ", 1)
        return f"{float(v) * s!r} {unit}"

    errors = {k: [times(x) for x in v] if isinstance(v, list) else times(v) for k, v in u.items()}
    prior = {k: times(v) for k, v in PRIOR.items()}
    ai = {"prior": prior, "seed": 5, "position_fix": {"interval": "2 min", "sigma": times("30 m")},
          "doppler": {"interval": "10 s", "sigma": times("0.2 m/s")}}
    sc = _scenario(kind, "small_angle", "30 min", errors, ai)
    if parked:
        from inslab.config import load_scenario

        sc = sc.replace(motion=load_scenario({}).motion)
    return sc


def _loop_difference(kind, s, parked=False):
    """max |closed - open| of the aided columns, and the free run, at scale s."""
    import inslab
    from inslab.aiding.run import aided_solution, closed_loop_solution

    sc = _scaled(kind, s, parked)
    free = inslab.simulate(sc)
    cl, op = closed_loop_solution(free), aided_solution(sc, free)
    return {c: float(np.max(np.abs(cl.columns[f"{c}.aided"] - op.columns[f"{c}.aided"]))) for c in CHECKED}, free


def _second_order_scale(free) -> dict:
    """The second-order terms' scale of the free errors: d^2 / R_E for the position [m] (d the peak
    position error), the Schuler rate times that for the velocity [m/s], (d / R_E + alpha)^2 for the
    platform angles [arcmin] (alpha the peak angle)."""
    d = max(float(np.max(np.abs(free.columns[c]))) for c in ("err_north_m", "err_east_m"))
    a = max(float(np.max(np.abs(free.columns[c]))) for c in CHECKED[4:]) / RAD2ARCMIN
    tol = {"err_north_m": d * d / R_EARTH, "err_east_m": d * d / R_EARTH,
           "err_vn_mps": 1.24e-3 * d * d / R_EARTH, "err_ve_mps": 1.24e-3 * d * d / R_EARTH}
    tol.update({c: (d / R_EARTH + a) ** 2 * RAD2ARCMIN for c in CHECKED[4:]})
    return tol


@pytest.mark.parametrize("kind", ["orthodromic", "geographic"])
def test_closed_loop_is_the_open_loop_to_second_order_parked(kind):
    """Parked the filter's transition is exact (one exponential of a constant A), so closed minus
    open loop (the free run minus the filter's estimate) is the nonlinear model's second-order
    terms alone: the same gains and measurement noise, and on the linear model both loops give the
    same error. Scaling every error, prior and sigma by 1/2 keeps the gains (P0 and R scale alike,
    no process noise) and halves the linear parts, so the difference drops by 4 (asserted 3.8 to
    4.2: the third-order remainder is ~ alpha ~ 1e-3 of it), and it is below the free errors'
    second-order scale (:func:`_second_order_scale`)."""
    d1, free = _loop_difference(kind, 1.0, parked=True)
    d2, _ = _loop_difference(kind, 0.5, parked=True)
    tol = _second_order_scale(free)
    for c in CHECKED:
        assert d1[c] <= tol[c], (c, d1[c], tol[c])
        assert 3.8 <= d1[c] / d2[c] <= 4.2, (c, d1[c] / d2[c], d1[c], d2[c])


@pytest.mark.parametrize("kind", ["orthodromic", "geographic"])
def test_closed_loop_is_the_open_loop_in_flight(kind, monkeypatch):
    """A flight with two turns: the open loop also carries the filter's discretisation error (A held
    over segments of 10 s, 2e-3 of the peak, tests/test_aiding_filter.py) acting on the whole free
    error, the closed loop only on the small residual. So the difference is at most 2e-3 of the
    free column's peak plus its second-order scale; and that first-order part is the
    discretisation's: with 2 s segments (a second-order scheme: 25x smaller) the north position's
    and the azimuth's differences drop by more than 5x."""
    import inslab
    import inslab.aiding.system as AS
    from inslab.aiding.run import aided_solution, closed_loop_solution

    d10, free = _loop_difference(kind, 1.0)
    tol = _second_order_scale(free)
    for c in CHECKED:
        lim = 2e-3 * float(np.max(np.abs(free.columns[c]))) + tol[c]
        assert d10[c] <= lim, (c, d10[c], lim)
    monkeypatch.setattr(AS, "SEGMENT", 2.0)
    sc = _scaled(kind, 1.0)
    sc = sc.replace(run=replace(sc.run, output_interval=2.0))
    f2 = inslab.simulate(sc)
    cl, op = closed_loop_solution(f2), aided_solution(sc, f2)
    for c in ("err_north_m", "alpha_z_arcmin"):
        d2 = float(np.max(np.abs(cl.columns[f"{c}.aided"] - op.columns[f"{c}.aided"])))
        assert d2 < d10[c] / 5.0, (c, d2, d10[c])


def test_closed_loop_total_estimate_is_the_open_loop_estimate():
    """The factors' whole estimate (fed-back parts summed; aided_states.csv) equals the open loop's
    estimate of them to second order: within 2 % of the filter's 2 sigma (the closed-vs-open
    difference of the test above, relative)."""
    import inslab
    from inslab.aiding.run import aided_solution, closed_loop_solution

    sc = _scaled("orthodromic", 1.0)
    free = inslab.simulate(sc)
    cl, op = closed_loop_solution(free), aided_solution(sc, free)
    for name in ("gyro_drift_x", "gyro_drift_z", "accel_bias_x", "accel_bias_y"):
        two = cl.states[f"{name}.filter_two_sigma"]
        assert np.max(np.abs(cl.states[name] - op.states[name]) / two) < 0.02, name
        # and they estimate something: the open loop's estimate moves by more than that
        assert np.max(np.abs(op.states[name]) / two) > 0.05, name


# -- a large azimuth error --------------------------------------------------------------------
@pytest.mark.parametrize("kind", ["orthodromic", "geographic"])
def test_large_azimuth_error_closed_loop_stays_bounded(kind):
    """Azimuth 5 deg (prior 5 deg), exact platform, fixes every minute and a 10 s Doppler: after
    10 min the closed loop's aided errors are inside the filter's 2 sigma in >= 90 % of the samples
    of every column; the open loop (the filter's linear prediction of a free run whose errors are
    far outside the linear range: 300' azimuth, 50 m/s) leaves 2 sigma -- its velocity error is
    outside in most samples and peaks at > 5x the 2 sigma."""
    import inslab
    from inslab.aiding.run import aided_solution, closed_loop_solution

    prior = dict(PRIOR, azimuth="5 deg")
    ai = {"prior": prior, "seed": 5, "position_fix": {"interval": "1 min", "sigma": "30 m"},
          "doppler": {"interval": "10 s", "sigma": "0.2 m/s"}}
    errors = {"azimuth": "5 deg", "tilt": ["1 arcmin", "-1 arcmin"], "gyro_drift": ["0.01 deg/h", "-0.01 deg/h", "0.01 deg/h"],
              "accel_bias": ["50 ug", "-50 ug"]}
    sc = _scenario(kind, "exact", "30 min", errors, ai)
    free = inslab.simulate(sc)
    cl, op = closed_loop_solution(free), aided_solution(sc, free)
    late = free.t_s > 600.0
    assert np.max(np.abs(free.columns["err_vn_mps"])) > 20.0        # the free run is far from linear
    for c in CHECKED:
        two = cl.columns[f"{c}.filter_two_sigma"][late]
        assert np.mean(np.abs(cl.columns[f"{c}.aided"][late]) <= two) >= 0.9, c
    two = cl.columns["err_vn_mps.filter_two_sigma"][late]
    op_v = np.abs(op.columns["err_vn_mps.aided"][late])
    assert np.mean(op_v <= two) < 0.5
    assert np.max(op_v) > 5.0 * np.max(two)


# -- Monte Carlo against the filter's covariance ----------------------------------------------
@pytest.mark.parametrize("kind", ["orthodromic", "geographic"])
def test_monte_carlo_closed_loop_is_consistent(kind):
    """200 members drawn from the prior (the filter's own: tilt, azimuth, drift, bias; sensor noise
    with Gauss-Markov drift and bias, a 500 ppm Doppler scale error), the closed loop inside each,
    over a flight with two turns: at 4 times (after the turns and at the end) and for 7 columns the
    sum over members of (aided error / filter sigma)^2 lies inside chi^2(200) at 1 - 1e-4 / 28
    two-sided (together < 1e-4 for a consistent filter). The share of member samples inside the
    filter's 2 sigma is >= 94 % per column (95 % expected; a seeded check)."""
    aiding = {"prior": PRIOR, "seed": 5, "estimate": ["gyro_drift", "accel_bias"],
              "position_fix": {"interval": "2 min", "sigma": "30 m"},
              "doppler": {"interval": "10 s", "sigma": "0.2 m/s", "scale_sigma": "500 ppm"}}
    sc = _scenario(kind, "small_angle", "30 min", None, aiding, NOISE)
    M = 200
    errs = np.random.default_rng(7).standard_normal((M, 26)) * sc.aiding.prior.packed()
    run = closed_loop_members(sc, errs)
    cov = run.loop.cov
    t = cov.t
    times = [np.searchsorted(t, x) for x in (600.0, 1000.0, 1400.0, 1800.0)]
    p = 1e-4 / (len(times) * len(CHECKED))
    lo, hi = stats.chi2.ppf(p / 2, M), stats.chi2.isf(p / 2, M)
    for c in CHECKED:
        sig = np.sqrt(cov.out_var[:, ROWS.index(c)])
        e = run.columns[c]
        for k in times:
            q = float(np.sum((e[:, k] / sig[k]) ** 2))
            assert lo <= q <= hi, (c, t[k], q / M)
        on = sig > 0
        assert np.mean(np.abs(e[:, on]) <= 2.0 * sig[on]) >= 0.94, c


def test_noise_shaping_states_are_compensated():
    """Parked 1 h with Gauss-Markov gyro drift and accelerometer bias (the filter's shaping states),
    fixes every 2 min and ZUPTs: the filter's transition is exact parked, so closed and open loop
    differ by second-order terms only (below the free errors' second-order scale), the shaping
    states' whole estimate (fed-back parts decayed as the states do) is the open loop's estimate
    within 1 % of its 2 sigma, and the estimate is not negligible (> 0.3 of the 2 sigma)."""
    import inslab
    from inslab.aiding.run import aided_solution, closed_loop_solution

    noise = {"gyro_bias_instability": "0.02 deg/h", "gyro_correlation_time": "30 min",
             "accel_bias_instability": "100 ug", "accel_correlation_time": "30 min", "seed": 4}
    ai = {"prior": {"tilt": "1 arcmin", "azimuth": "10 arcmin"}, "seed": 5, "estimate": [],
          "position_fix": {"interval": "2 min", "sigma": "10 m"}, "zupt": {"interval": "10 s", "sigma": "0.005 m/s"}}
    sc = _scenario("orthodromic", "small_angle", "1 h", {"tilt": ["0.5 arcmin", "-0.5 arcmin"], "azimuth": "5 arcmin"},
                   ai, noise)
    from inslab.config import load_scenario

    sc = sc.replace(motion=load_scenario({}).motion)
    free = inslab.simulate(sc)
    cl, op = closed_loop_solution(free), aided_solution(sc, free)
    tol = _second_order_scale(free)
    for c in CHECKED:
        d = float(np.max(np.abs(cl.columns[f"{c}.aided"] - op.columns[f"{c}.aided"])))
        assert d <= tol[c], (c, d, tol[c])
    names = [n for n in cl.states if n.startswith(("gyro_bias_instability", "accel_bias_instability"))
             and not n.endswith("two_sigma")]
    assert len(names) == 5
    for n in names:
        two = cl.states[f"{n}.filter_two_sigma"]
        assert np.max(np.abs(cl.states[n] - op.states[n]) / two) < 0.01, n
    assert max(np.max(np.abs(op.states[n]) / cl.states[f"{n}.filter_two_sigma"]) for n in names) > 0.3


def test_alignment_hand_off_is_kept_by_the_closed_loop():
    """After an [alignment] (normal 15 min, sensor noise): with no update the closed-loop rerun is
    the free navigation run bit for bit (the same start and the alignment's noise states carried
    on), and with fixes its filter is the open loop's (the prior from the alignment's hand-off:
    the same 2 sigma to round-off) and the aided position stays inside it in >= 90 % of the samples
    after the first 10 min."""
    import inslab
    from inslab.aiding.run import aided_solution, closed_loop_solution
    from inslab.config import load_scenario

    sc = load_scenario({"run": {"duration": "30 min", "step": "0.1 s", "output_interval": "30 s", "integrator": "rk4"},
                        "start": {"latitude": "45 deg"}, "alignment": {"mode": "normal_15"},
                        "noise": {"gyro_arw": "0.005 deg/h**0.5", "gyro_bias_instability": "0.005 deg/h",
                                  "gyro_correlation_time": "1 h", "seed": 2},
                        "errors": {"gyro_drift": ["0.01 deg/h", "-0.01 deg/h", "0.01 deg/h"], "accel_bias": ["50 ug", "-30 ug"]},
                        "aiding": {"estimate": ["gyro_drift", "accel_bias"],
                                   "prior": {"gyro_drift": "0.01 deg/h", "accel_bias": "50 ug"},
                                   "position_fix": {"interval": "2 min", "sigma": "30 m"}}})
    free = inslab.simulate(sc)
    none = closed_loop_solution(free, replace(sc.aiding, position_fix=None))
    assert none.cov.updates == 0
    for c in CHECKED:
        assert np.array_equal(none.columns[f"{c}.aided"], np.asarray(free.columns[c])), c
    cl, op = closed_loop_solution(free), aided_solution(free.scenario, free)
    np.testing.assert_allclose(cl.cov.out_var, op.cov.out_var, rtol=1e-12, atol=0)
    late = free.t_s >= 600.0
    for c in ("err_north_m", "err_east_m"):
        two = cl.columns[f"{c}.filter_two_sigma"][late]
        assert np.mean(np.abs(cl.columns[f"{c}.aided"][late]) <= two) >= 0.9, c


_RUN = """
[run]
duration = "20 min"
step = "0.5 s"
output_interval = "10 s"
integrator = "rk4"

[errors]
tilt = ["1 arcmin", "-0.5 arcmin"]
azimuth = "20 arcmin"
gyro_drift = ["0.01 deg/h", "-0.01 deg/h", "0.01 deg/h"]

[aiding]
feedback = "{feedback}"
seed = 4
""" + PRIOR_AND_FIX


@pytest.mark.parametrize("feedback", ["closed_loop", "open_loop"])
def test_run_writes_the_loop_asked_for(tmp_path, capsys, feedback):
    """``inslab run``: aided.csv's aided columns are the closed-loop run's (closed loop) or the
    free run minus the estimates (open loop), to the CSV's digits, and the console says which."""
    import inslab
    from conftest import run_cli, write_file
    from inslab.aiding.run import aided_solution

    cfg = write_file(tmp_path, _RUN.replace("{feedback}", feedback))
    code, stdout, err = run_cli(["run", str(cfg), "--out", str(tmp_path / "res")], capsys)
    assert code == 0, err
    got = read_csv(tmp_path / "res" / "aided.csv")
    sc = inslab.load_scenario(cfg)
    if feedback == "closed_loop":
        assert "closed loop in the direct run" in " ".join(stdout.split())
        want = simulate_closed_loop(sc).columns
    else:
        assert "open loop" in stdout and "closed loop" not in stdout
        out = aided_solution(sc, inslab.simulate(sc)).columns
        want = {c: out[f"{c}.aided"] for c in CHECKED}
    for c in CHECKED:
        np.testing.assert_allclose(got[f"{c}.aided"], want[c], rtol=1e-9, atol=1e-9 * np.max(np.abs(want[c])))
