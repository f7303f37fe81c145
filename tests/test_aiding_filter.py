"""The aided filter's machinery against independent references (docs/aiding.md).

- without measurements its covariance is the covariance analysis's (inslab.errormodel.covariance:
  parked exact exponentials; moving its own RK4 propagation, a different discretisation);
- with no measurements or infinite sigmas the aided solution is the free one bit for bit;
- closed and open loop give the same estimation error on the linear model;
- the RTS smoother's covariance is never above the filter's and its Monte Carlo errors are smaller;
- the true ground velocity of the measurement models is the direct run's.
"""
from __future__ import annotations

import numpy as np
import pytest

from inslab.aiding import build_aiding
from inslab.aiding.filter import covariance_pass, estimate, simulate_linear
from inslab.aiding.measurements import streams
from inslab.aiding.smoother import smooth
from inslab.aiding.system import aided_system, build_track
from inslab.errormodel.models import COLUMNS, ROWS

PRIOR = {"tilt": "1 arcmin", "azimuth": "20 arcmin", "gyro_drift": "0.01 deg/h", "accel_bias": "50 ug",
         "velocity": "0.3 m/s"}
NOISE = {"gyro_arw": "0.005 deg/h**0.5", "gyro_bias_instability": "0.005 deg/h", "gyro_correlation_time": "1 h",
         "accel_vrw": "20 ug/Hz**0.5"}
LEGS = {"kind": "legs", "initial_speed": "200 m/s", "legs": [
    {"duration": "5 min"}, {"duration": "3 min", "turn": "90 deg", "speed": "250 m/s"}, {"duration": "12 min"}]}


def _load(d):
    from inslab.config import load_scenario

    return load_scenario(d)


@pytest.mark.parametrize("kind", ["orthodromic", "geographic"])
@pytest.mark.parametrize("moving", [False, True])
def test_prediction_equals_covariance_analysis(kind, moving):
    """No aids: the filter's 2 sigma of every column against inslab.errormodel.covariance.
    Parked: both are exact exponentials on the interval (1e-6 relative: round-off of the
    products over 360 steps). Moving: the covariance's RK4 (10 s steps) vs the filter's
    segment-midpoint exponentials: second-order schemes, 2e-3 relative (their step error
    (h w)^2 with the Schuler and turn rates, w h <= 0.04)."""
    from inslab.errormodel.covariance import covariance

    d = {"run": {"duration": "20 min" if moving else "1 h", "step": "0.5 s", "output_interval": "10 s",
                 "integrator": "rk4"}, "noise": NOISE, "system": {"kind": kind}}
    if moving:
        d["motion"] = LEGS
    sc = _load(d)
    ai = build_aiding({"prior": PRIOR, "estimate": ["gyro_drift", "accel_bias"]})
    system = aided_system(sc, ai)
    track = build_track(sc, system, 10.0)
    cov = covariance_pass(system, track, streams(system, track, ai))
    ref = covariance(sc, ai.prior)
    rtol = 2e-3 if moving else 1e-6
    for c in COLUMNS:
        a = 2.0 * np.sqrt(cov.out_var[:, ROWS.index(c)])
        b = ref.two_sigma(c)
        scale = np.max(b)
        assert np.max(np.abs(a - b)) <= rtol * scale + 1e-12, (c, np.max(np.abs(a - b)) / scale)


def _flight_run(aiding):
    import inslab

    sc = _load({"run": {"duration": "20 min", "step": "0.5 s", "output_interval": "10 s", "integrator": "rk4"},
                "motion": LEGS, "errors": {"tilt": ["1 arcmin", "-0.5 arcmin"], "azimuth": "10 arcmin",
                                           "gyro_drift": ["0.01 deg/h", "0.005 deg/h", "0.01 deg/h"]}})
    return sc, inslab.simulate(sc)


def test_no_measurements_or_infinite_sigma_is_the_free_solution_bit_for_bit():
    from inslab.aiding.run import aided_solution

    sc, res = _flight_run(None)
    from dataclasses import replace

    finite = build_aiding({"prior": PRIOR, "doppler": {"interval": "10 s", "sigma": "0.1 m/s"},
                           "position_fix": {"interval": "1 min", "sigma": "30 m"}})
    cases = [build_aiding({"prior": PRIOR}),
             replace(finite, doppler=replace(finite.doppler, sigma=np.inf),
                     position_fix=replace(finite.position_fix, sigma=np.inf))]
    for ai in cases:
        out = aided_solution(sc, res, ai)
        for c in COLUMNS:
            assert np.array_equal(out.columns[f"{c}.aided"], np.asarray(res.columns[c])), c
            assert np.array_equal(out.columns[c], np.asarray(res.columns[c]))
        assert out.cov.updates == 0
    # a finite sigma does change it (the comparison above can fail)
    ai = build_aiding({"prior": PRIOR, "position_fix": {"interval": "1 min", "sigma": "30 m"}})
    out = aided_solution(sc, res, ai)
    assert not np.array_equal(out.columns["err_north_m.aided"], np.asarray(res.columns["err_north_m"]))


def test_ground_velocity_is_the_direct_runs():
    sc, res = _flight_run(None)
    ai = build_aiding({"prior": PRIOR})
    system = aided_system(sc, ai)
    track = build_track(sc, system, 10.0)
    # the direct run's vn_mps, ve_mps are the truth's (its errors are in err_vn_mps, err_ve_mps)
    vn = np.asarray(res.columns["vn_mps"])
    ve = np.asarray(res.columns["ve_mps"])
    assert np.max(np.abs(track.ground[:, 0] - vn)) < 1e-6       # m/s: round-off of 250 m/s
    assert np.max(np.abs(track.ground[:, 1] - ve)) < 1e-6
    assert np.max(np.hypot(*track.ground.T)) > 249.0


def _setup(kind="orthodromic", moving=True, **extra):
    d = {"run": {"duration": "20 min", "step": "0.5 s", "output_interval": "10 s", "integrator": "rk4"},
         "noise": NOISE, "system": {"kind": kind}}
    if moving:
        d["motion"] = LEGS
    sc = _load(d)
    ai = build_aiding({"prior": PRIOR, "doppler": {"interval": "10 s", "sigma": "0.2 m/s", "scale_sigma": "500 ppm"},
                       "position_fix": {"interval": "4 min", "sigma": "50 m"}, **extra})
    system = aided_system(sc, ai)
    track = build_track(sc, system, 10.0)
    sl = streams(system, track, ai)
    return system, track, sl


@pytest.mark.parametrize("kind", ["orthodromic", "geographic"])
def test_closed_loop_equals_open_loop_estimation_error(kind):
    """The linear filter's estimation error does not depend on the feedback: the same members
    (seed) closed and open loop, to round-off (1e-9 of each state's prior scale)."""
    system, track, sl = _setup(kind)
    cov = covariance_pass(system, track, sl, keep=True)
    op = simulate_linear(system, track, cov, sl, 50, seed=3)
    cl = simulate_linear(system, track, cov, sl, 50, seed=3, closed_loop=True)
    scale = np.sqrt(np.max(cov.P_post_diag, axis=0))
    assert np.max(np.abs(op.error - cl.error) / scale) < 1e-9
    # the closed loop's truth is the residual error: small; the open loop's grows freely
    assert np.max(np.abs(cl.truth[:, -1, :system.n]) / scale[:system.n]) < np.max(
        np.abs(op.truth[:, -1, :system.n]) / scale[:system.n])
    # the innovations are the same too
    for j in op.est.innovations:
        np.testing.assert_allclose(cl.est.innovations[j], op.est.innovations[j], rtol=1e-7, atol=1e-9)


def test_smoother_covariance_below_filter_and_errors_smaller():
    """eig(P_f - P_s) >= -1e-9 (relative to the state scales) at every time, and over 400
    members the smoothed mean squared error of each dx component averaged over the run is
    below the filtered one (and both within 15 % of their covariances' traces: chi^2 of 400 x
    62 samples, far inside)."""
    system, track, sl = _setup()
    cov = covariance_pass(system, track, sl, keep=True)
    run = simulate_linear(system, track, cov, sl, 400, seed=8)
    sm = smooth(track, cov, run.est)
    d = np.sqrt(np.max(cov.P_post_diag, axis=0))
    D = 1.0 / np.where(d > 0, d, 1.0)
    for k in range(track.t.size):
        w = np.linalg.eigvalsh((cov.P_post[k] - sm.P[k]) * np.outer(D, D))
        assert w.min() >= -1e-9, (k, w.min())
    truth = run.error + run.est.x_post          # the true states
    e_f = np.mean((truth - run.est.x_post) ** 2, axis=(0, 1))
    e_s = np.mean((truth - sm.x) ** 2, axis=(0, 1))
    on = np.arange(system.n)
    assert np.all(e_s[on] < e_f[on])
    np.testing.assert_allclose(e_s[on], np.mean(np.diagonal(sm.P, axis1=1, axis2=2), axis=0)[on], rtol=0.15)
    np.testing.assert_allclose(e_f[on], np.mean(cov.P_post_diag, axis=0)[on], rtol=0.15)
    # the smoother's estimate at the last time is the filter's
    np.testing.assert_array_equal(sm.x[:, -1], run.est.x_post[:, -1])


def test_estimate_matches_simulate_linear_open_loop():
    """The members' filter (:func:`estimate`) on measurements of a truth reproduces the
    estimates of the linear twin given the same measurements (the same gains)."""
    system, track, sl = _setup(moving=False)
    cov = covariance_pass(system, track, sl, keep=True)
    run = simulate_linear(system, track, cov, sl, 5, seed=4)
    from inslab.aiding.measurements import member_noise

    z = {}
    truth = run.truth
    for j, s in enumerate(sl):
        eps = np.stack([member_noise(4, i, track.t.size)[1][s.kind.name] for i in range(5)])
        z[s.kind.name] = np.einsum("tci,mti->mtc", s.H, truth) + s.sigma * eps
    est = estimate(system, track, cov, z, sl)
    np.testing.assert_allclose(est.x_post, run.est.x_post, rtol=1e-9, atol=1e-12 * np.max(np.abs(run.est.x_post)))


def test_doppler_scale_estimated_from_the_direct_run():
    """The Doppler's scale error k (1000 ppm 1 sigma, a different k per member of the measurement
    stream) measured on one direct run of the 20 min flight with turns at 250 m/s: the filter's
    k estimate error over 200 members normalised by its sigma is N(0, 1) (sum of squares inside
    chi^2(200) at 1 - 1e-5; the mean of the errors inside +-4.4 sigma / sqrt(200)); and the
    final k sigma is well below the prior (the speed makes k observable)."""
    from scipy.stats import chi2

    from inslab.aiding.measurements import simulate

    sc, res = _flight_run(None)
    ai = build_aiding({"prior": {"tilt": "1 arcmin", "azimuth": "20 arcmin", "gyro_drift": "0.01 deg/h"},
                       "doppler": {"interval": "10 s", "sigma": "0.1 m/s", "scale_sigma": "1000 ppm"},
                       "position_fix": {"interval": "2 min", "sigma": "20 m"}})
    system = aided_system(sc, ai)
    track = build_track(sc, system, 10.0)
    sl = streams(system, track, ai)
    cov = covariance_pass(system, track, sl)
    truth = {c: np.broadcast_to(np.asarray(res.columns[c]), (200, track.t.size)) for c in COLUMNS}
    z, k_true = simulate(sl, truth, track.ground, ai, 21, np.arange(200))
    est = estimate(system, track, cov, z, sl)
    ks = system.scale_index
    sk = np.sqrt(cov.P_post_diag[-1, ks])
    e = (est.x_post[:, -1, ks] - k_true) / sk
    assert chi2.ppf(5e-6, 200) < np.sum(e ** 2) < chi2.ppf(1 - 5e-6, 200)
    assert abs(np.mean(e)) < 4.4 / np.sqrt(200)
    assert sk < 0.3e-3


@pytest.mark.parametrize("moving", [False, True])
def test_numba_kernel_equals_numpy_twin(moving):
    """The numba covariance pass and its NumPy twin: the same covariances and gains (1e-10 of
    each state's scale: different BLAS summation orders and the 2 x 2 solve vs Cholesky)."""
    system, track, sl = _setup(moving=moving)
    a = covariance_pass(system, track, sl, keep=True, engine="numba")
    b = covariance_pass(system, track, sl, keep=True, engine="numpy")
    d = np.sqrt(np.max(b.P_post_diag, axis=0))
    d = np.where(d > 0, d, 1.0)
    D = np.outer(d, d)
    assert np.max(np.abs(a.P_post - b.P_post) / D) < 1e-10
    assert np.max(np.abs(a.P_pred - b.P_pred) / D) < 1e-10
    assert [len(g) for g in a.gains] == [len(g) for g in b.gains]
    for ga, gb in zip(a.gains, b.gains):
        for (ja, Ka, _, Sa), (jb, Kb, _, Sb) in zip(ga, gb):
            assert ja == jb
            np.testing.assert_allclose(Ka, Kb, rtol=1e-8, atol=1e-12 * np.max(np.abs(Kb)))
            np.testing.assert_allclose(Sa, Sb, rtol=1e-10, atol=1e-12 * np.max(np.abs(Sb)))
    with pytest.raises(ValueError, match="engine"):
        covariance_pass(system, track, sl, engine="fortran")


@pytest.mark.parametrize("kind", ["orthodromic", "geographic"])
def test_every_state_has_a_documented_feedback(kind):
    from inslab.aiding.feedback import correction
    from inslab.errors import FACTORS

    sc = _load({"noise": NOISE, "system": {"kind": kind}})
    ai = build_aiding({"prior": {k: ("1 deg/h" if FACTORS[k].dimension == "angular_rate" else
                                     "1 arcmin" if FACTORS[k].dimension in ("angle", "angle_or_length") else
                                     "1 m/s" if FACTORS[k].dimension == "speed" else
                                     "10 ug" if FACTORS[k].dimension == "acceleration" else "100 ppm")
                                 for k in FACTORS},
                       "estimate": list(FACTORS), "doppler": {"interval": "10 s", "sigma": "1 m/s", "scale_sigma": "1e-3"}})
    system = aided_system(sc, ai)
    assert system.factor_idx.size == 26 and system.names[-1] == "doppler_scale"
    for name in system.names:
        assert correction(name)
    with pytest.raises(KeyError, match="no feedback"):
        correction("nonsense")
