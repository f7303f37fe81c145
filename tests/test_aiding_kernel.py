"""The aided filter's fast paths against independent references (docs/aiding.md, "Speed").

- the stacked matrix exponential (:mod:`inslab.aiding._expm`) against closed forms (rotation
  generators: Rodrigues' formula; a nilpotent block; a diagonal) and scipy's expm;
- the stacked Van Loan discretisation of the track against the covariance analysis's own
  per-matrix :func:`inslab.errormodel.covariance.van_loan`;
- the numba covariance pass on the full state (26 factors, the Doppler scale, shaping states;
  constants the transition moves and ones it does not; streams of different H sparsity)
  against the dense NumPy twin, for both systems;
- the members' estimates and the predictions formed on demand against a dense NumPy loop;
- the block structure the kernels rely on is checked, and a broken one refused.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

from inslab.aiding import build_aiding
from inslab.aiding._expm import expm_stack
from inslab.aiding.filter import covariance_pass, estimate, kernel_order
from inslab.aiding.measurements import simulate, streams
from inslab.aiding.system import aided_system, build_track
from inslab.errors import FACTORS

ALL_PRIOR = {"tilt": "1 arcmin", "azimuth": "10 arcmin", "track_input": "1 arcmin", "velocity": "0.3 m/s",
             "position": "0.1 arcmin", "gyro_drift": "0.01 deg/h", "accel_bias": "50 ug",
             "integrator1_offset": "10 ug", "integrator2_offset": "0.001 deg/h", "accel_scale": "100 ppm",
             "integrator1_gain": "100 ppm", "integrator2_gain": "100 ppm", "correction_gain": "100 ppm"}
NOISE = {"gyro_arw": "0.005 deg/h**0.5", "gyro_bias_instability": "0.005 deg/h", "gyro_correlation_time": "1 h",
         "accel_vrw": "20 ug/Hz**0.5"}
LEGS = {"kind": "legs", "initial_speed": "200 m/s", "legs": [
    {"duration": "4 min"}, {"duration": "3 min", "turn": "90 deg", "speed": "250 m/s"}, {"duration": "8 min"}]}


def _skew(w):
    x, y, z = w
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def test_expm_stack_closed_forms():
    """e^(theta [u x]) = I + sin(theta) [u x] + (1 - cos(theta)) [u x]^2 (Rodrigues) for angles
    up to 30 rad (norms far above theta_13: several squarings), e^[[0, t], [0, 0]] = [[1, t],
    [0, 1]] and a diagonal's exponential, to 1e-13 absolute on entries of size <= 1 (a few
    ulps per squaring: 2^-52 x ~10 squarings x the 3 x 3 sums); zero and empty stacks."""
    rng = np.random.default_rng(3)
    u = rng.standard_normal((200, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    theta = np.r_[np.geomspace(1e-8, 30.0, 199), 0.0]
    K = np.stack([_skew(v) for v in u])
    A = theta[:, None, None] * K
    ref = np.eye(3) + np.sin(theta)[:, None, None] * K + (1.0 - np.cos(theta))[:, None, None] * (K @ K)
    assert np.max(np.abs(expm_stack(A) - ref)) < 1e-13
    t = np.array([0.0, 1e-3, 1.0, 1e3, 1e6])
    N = np.zeros((t.size, 2, 2))
    N[:, 0, 1] = t
    E = expm_stack(N)
    np.testing.assert_array_equal(E[:, [0, 1], [0, 1]], 1.0)
    np.testing.assert_allclose(E[:, 0, 1], t, rtol=1e-14)
    assert np.all(E[:, 1, 0] == 0.0)
    d = np.linspace(-20.0, 5.0, 7)
    np.testing.assert_allclose(expm_stack(np.diag(d)[None])[0], np.diag(np.exp(d)), rtol=1e-13, atol=0.0)
    np.testing.assert_array_equal(expm_stack(np.zeros((2, 4, 4))), np.broadcast_to(np.eye(4), (2, 4, 4)))
    assert expm_stack(np.zeros((0, 3, 3))).shape == (0, 3, 3)
    with pytest.raises(ValueError, match="square"):
        expm_stack(np.zeros((2, 3, 4)))


def test_expm_stack_equals_scipy_and_reuses_repeats():
    """Random 16 x 16 generators (1-norms 0.01 .. 300) against scipy.linalg.expm: 1e-12 of the
    result's largest entry (both are Higham's [13/13] Padé with squaring; the rounding of the
    squarings grows with the norm). A stack with repeated matrices gives each its own
    exponential, the same bits as the stack without the repeats."""
    rng = np.random.default_rng(5)
    A = rng.standard_normal((60, 16, 16)) * np.geomspace(1e-3, 30.0, 60)[:, None, None] / 4.0
    X = expm_stack(A)
    for a, x in zip(A, X):
        y = expm(a)
        assert np.max(np.abs(x - y)) <= 1e-12 * np.max(np.abs(y))
    idx = np.array([3, 3, 0, 7, 3, 0, 59])
    np.testing.assert_array_equal(expm_stack(A[idx]), expm_stack(A[[0, 3, 7, 59]])[[1, 1, 0, 2, 1, 0, 3]])


def _full(kind="orthodromic", moving=True, noise=True, grid=10.0, **aids):
    from inslab.config import load_scenario

    d = {"run": {"duration": "15 min", "step": "0.5 s", "output_interval": f"{grid:g} s", "integrator": "rk4"},
         "system": {"kind": kind}}
    if noise:
        d["noise"] = NOISE
    if moving:
        d["motion"] = LEGS
    sc = load_scenario(d)
    aids = aids or {"doppler": {"interval": "10 s", "sigma": "0.2 m/s", "scale_sigma": "500 ppm"},
                    "position_fix": {"interval": "3 min", "sigma": "50 m"}}
    ai = build_aiding({"prior": ALL_PRIOR, "estimate": list(FACTORS), **aids})
    system = aided_system(sc, ai)
    track = build_track(sc, system, grid)
    return sc, ai, system, track, streams(system, track, ai)


@pytest.mark.parametrize("kind", ["orthodromic", "geographic"])
def test_stacked_discretisation_equals_per_segment(kind):
    """The discretisation of every segment at once (A from the stacked continuous(), Phi by
    the stacked exponential, Qd by the stacked Van Loan) against one segment at a time: A as
    continuous() of that time alone (the same bits), Phi as scipy's expm of the whole nz x nz
    A dt (no block formula), Qd as the covariance analysis's van_loan on the dynamic block:
    1e-12 of the largest entry; Qd zero on the constants."""
    from inslab.aiding.system import _discretise
    from inslab.errormodel.covariance import van_loan

    sc, _, system, track, _ = _full(kind)
    model = system.model
    ref = model.reference_trajectory(sc, 5.0)
    at = ref.at(np.arange(0, len(ref), 9))
    Fm, Bm = model.F(at), model.B(at)
    A, Qc = system.continuous(Fm, Bm)
    assert A.shape[0] > 15 and np.any(Qc)
    for s in range(A.shape[0]):
        a1, q1 = system.continuous(Fm[s], Bm[s])
        np.testing.assert_array_equal(A[s], a1)
        np.testing.assert_array_equal(Qc, q1)
    dt = 10.0
    Phi, Qd = _discretise(system, A, Qc, dt)
    dyn = system.noisy()
    for s in range(A.shape[0]):
        ref_phi = expm(A[s] * dt)
        assert np.max(np.abs(Phi[s] - ref_phi)) <= 1e-12 * np.max(np.abs(ref_phi)), s
        _, q = van_loan(A[s][np.ix_(dyn, dyn)], Qc[np.ix_(dyn, dyn)], dt)
        assert np.max(np.abs(Qd[s][np.ix_(dyn, dyn)] - q)) <= 1e-12 * np.max(np.abs(q)), s
    con = np.setdiff1d(np.arange(system.nz), dyn)
    assert np.all(Qd[:, con] == 0.0) and np.all(Qd[:, :, con] == 0.0)


@pytest.mark.parametrize("kind,moving", [("orthodromic", True), ("geographic", True), ("orthodromic", False)])
def test_full_state_kernel_equals_numpy_twin(kind, moving):
    """The whole state (the 26 factors, the Doppler scale, 3 shaping states): the numba pass
    and the dense NumPy twin give the same P before and after the updates, P_dx, the gains and
    S: 1e-10 of each state's scale (summation orders differ; the 2 x 2 Cholesky solves are the
    same formula). The kernel's order puts the constants the transition moves first: both
    kinds of constant are present."""
    _, _, system, track, sl = _full(kind, moving)
    perm, nd, ng = kernel_order(system, track)
    assert len(system.shaping) == 3 and nd == system.n + 3 and 0 < ng < system.nz - nd   # moved and unmoved constants
    assert sorted(perm) == list(range(system.nz)) and list(perm[:system.n]) == list(range(system.n))
    a = covariance_pass(system, track, sl, keep=True, engine="numba")
    b = covariance_pass(system, track, sl, keep=True, engine="numpy")
    assert a.updates == b.updates > 0 and a.Hc.shape[-1] >= 2
    d = np.sqrt(np.max(b.P_post_diag, axis=0))
    d = np.where(d > 0, d, 1.0)
    D = np.outer(d, d)
    assert np.max(np.abs(a.P_post - b.P_post) / D) < 1e-10
    assert np.max(np.abs(a.P_pred - b.P_pred) / D) < 1e-10
    assert np.max(np.abs(a.P_dx - b.P_post[:, :system.n, :system.n]) / D[:system.n, :system.n]) < 1e-10
    np.testing.assert_array_equal(a.P_dx, a.P_post[:, :system.n, :system.n])
    np.testing.assert_array_equal(a.P_post_diag, np.diagonal(a.P_post, axis1=1, axis2=2))
    for j in range(len(sl)):
        on = a.active[j]
        Kb = b.K[j, on]
        assert np.max(np.abs(a.K[j, on] - Kb)) <= 1e-9 * np.max(np.abs(Kb))
        np.testing.assert_allclose(a.S[j, on], b.S[j, on], rtol=1e-10, atol=1e-12 * np.max(np.abs(b.S[j, on])))
    # the streams' H stored on their columns: the dense H is the streams' own
    np.testing.assert_array_equal(a.H, np.stack([s.H for s in sl]))
    for k in np.flatnonzero(a.active[0])[:5]:
        np.testing.assert_array_equal(a.gains[k][0][2], sl[0].H[k])
    # keep=False: the same diagonal and P_dx, no full P kept
    c = covariance_pass(system, track, sl)
    assert c.P_post is None and c.P_pred is None
    np.testing.assert_array_equal(c.P_dx, a.P_dx)
    np.testing.assert_array_equal(c.K, a.K)


def _dense_estimates(track, cov, sl, z):
    """The members' filter written densely in NumPy: x = Phi x, x += K (z - H x)."""
    m = next(iter(z.values())).shape[0]
    n_t, nz = track.t.size, cov.P0.shape[0]
    x = np.zeros((m, nz))
    xp, xf = np.empty((m, n_t, nz)), np.empty((m, n_t, nz))
    for k in range(n_t):
        if k > 0:
            x = x @ track.Phi[k - 1].T
        xp[:, k] = x
        for j, s in enumerate(sl):
            if cov.active[j, k]:
                nu = z[s.kind.name][:, k] - x @ s.H[k].T
                x = x + nu @ cov.K[j, k].T
        xf[:, k] = x
    return xp, xf


@pytest.mark.parametrize("kind", ["orthodromic", "geographic"])
def test_estimates_and_predictions_equal_dense_loop(kind):
    """Members' estimates (the numba kernel) on measurements of random truths against the
    dense NumPy loop, and the predictions formed on demand (Estimates.x_pred) against the same
    loop's: 1e-9 of each state's largest estimate (summation order; the gains are the same)."""
    sc, ai, system, track, sl = _full(kind)
    cov = covariance_pass(system, track, sl)
    rng = np.random.default_rng(9)
    m = 7
    truth = {c: rng.standard_normal((m, track.t.size)) * s for c, s in
             (("err_north_m", 300.0), ("err_east_m", 300.0), ("err_vn_mps", 0.5), ("err_ve_mps", 0.5))}
    z, _ = simulate(sl, truth, track.ground, ai, 4, np.arange(m))
    est = estimate(system, track, cov, z, sl)
    xp, xf = _dense_estimates(track, cov, sl, z)
    scale = np.max(np.abs(xf), axis=(0, 1))
    scale = np.where(scale > 0, scale, 1.0)
    assert np.max(np.abs(est.x_post - xf) / scale) < 1e-9
    assert np.max(np.abs(est.x_pred - xp) / scale) < 1e-9
    np.testing.assert_array_equal(est.x_pred[:, 0], 0.0)
    # the innovations are z - H x_pred at the first update of every stream
    for j, s in enumerate(sl):
        k = int(np.flatnonzero(cov.active[j])[1])
        nu = z[s.kind.name][:, k] - np.einsum("ci,mi->mc", s.H[k], xp[:, k])
        np.testing.assert_allclose(est.innovations[j][:, k], nu, rtol=1e-9, atol=1e-12 * np.max(np.abs(nu)))
        assert np.all(np.isnan(est.innovations[j][:, ~cov.active[j]]))


def test_broken_block_structure_is_refused():
    """The kernels rely on the constants' rows of Phi being [0, I]: a transition that moves a
    constant is refused with a message, not filtered wrongly."""
    from dataclasses import replace

    from inslab.aiding.system import Steps

    _, _, system, track, sl = _full(moving=False, noise=False)
    Phi = track.Phi.mats.copy()
    c = system.factor_slice.start
    Phi[:, c, 0] = 1e-9
    bad = replace(track, Phi=Steps(Phi, track.Phi.seg))
    with pytest.raises(ValueError, match=r"constant states' rows of the transition"):
        covariance_pass(system, bad, sl)
    covariance_pass(system, bad, sl, engine="numpy")            # the dense twin needs no structure


def test_nees_equals_direct_formula():
    """nees (times with the same uncertain states done together) against e^T P^-1 e by a
    direct solve per time and member: full-rank times; a time with a state of zero variance
    (left out, one dof less); a rank-2 time with errors in P's range (e = L a: e^T P^+ e =
    a^T a exactly); an all-zero time (no dof). 1e-9 relative (condition numbers below 1e3)."""
    from inslab.aiding.filter import nees

    rng = np.random.default_rng(17)
    nz, m = 5, 40
    Ls = [rng.standard_normal((nz, nz)) + 3.0 * np.eye(nz) for _ in range(4)]
    P = np.stack([L @ L.T for L in Ls] + [np.zeros((nz, nz)), np.zeros((nz, nz)), np.zeros((nz, nz))])
    P[4, 1:, 1:] = P[0, 1:, 1:]                                    # state 0 without variance
    L2 = rng.standard_normal((nz, 2))
    P[5] = L2 @ L2.T                                              # rank 2
    err = rng.standard_normal((m, P.shape[0], nz)) * 2.0
    a2 = rng.standard_normal((m, 2))
    err[:, 5] = a2 @ L2.T
    err[:, 4, 0] = 0.0
    out, dof = nees(err, P)
    np.testing.assert_array_equal(dof, [5, 5, 5, 5, 4, 2, 0])
    for k in range(4):
        ref = np.einsum("mi,mi->m", err[:, k], np.linalg.solve(P[k], err[:, k].T).T)
        np.testing.assert_allclose(out[:, k], ref, rtol=1e-9)
    ref4 = np.einsum("mi,mi->m", err[:, 4, 1:], np.linalg.solve(P[4, 1:, 1:], err[:, 4, 1:].T).T)
    np.testing.assert_allclose(out[:, 4], ref4, rtol=1e-9)
    np.testing.assert_allclose(out[:, 5], np.sum(a2 * a2, axis=1), rtol=1e-9)
    np.testing.assert_array_equal(out[:, 6], 0.0)
    # a subset of the states
    o2, d2 = nees(err, P, idx=[0, 2, 3])
    sub = np.ix_([0, 2, 3], [0, 2, 3])
    ref = np.einsum("mi,mi->m", err[:, 1][:, [0, 2, 3]], np.linalg.solve(P[1][sub], err[:, 1][:, [0, 2, 3]].T).T)
    np.testing.assert_allclose(o2[:, 1], ref, rtol=1e-9)
    assert d2[1] == 3


def test_consistency_nees_in_blocks_equals_one_block(monkeypatch):
    """The Monte Carlo's NEES formed over blocks of output times equals the one formed over
    all times at once, to round-off (1e-12 relative), and the dof too; the direct model's
    errors of 20 members over 41 output times, blocks of 5 times."""
    from inslab.aiding import montecarlo as MC
    from inslab.batch import monte_carlo
    from inslab.config import load_scenario

    sc = load_scenario({"run": {"duration": "20 min", "step": "0.5 s", "output_interval": "30 s", "integrator": "rk4"},
                        "start": {"latitude": "50 deg"}})
    ai = build_aiding({"prior": {"tilt": "1 arcmin", "azimuth": "20 arcmin", "gyro_drift": "0.01 deg/h"},
                       "position_fix": {"interval": "2 min", "sigma": "30 m"}})
    batch = monte_carlo(sc, ai.prior, 20, seed=3)
    one = MC.consistency(sc, batch, ai, seed=3).columns
    monkeypatch.setattr(MC, "NEES_BLOCK", 5)
    blocks = MC.consistency(sc, batch, ai, seed=3).columns
    assert one["t_s"].size == 41
    np.testing.assert_array_equal(blocks["nees_dof"], one["nees_dof"])
    np.testing.assert_allclose(blocks["nees_per_dof"], one["nees_per_dof"], rtol=1e-12)
    assert np.all(np.isfinite(one["nees_per_dof"][1:])) and np.all(one["nees_dof"][1:] >= 5), one["nees_dof"]


def test_singular_innovation_covariance_is_refused():
    """A fix without noise at t = 0, where the position error has no variance yet: S = 0. The
    kernel refuses it with a message (as the twin's Cholesky does), instead of NaN gains."""
    from dataclasses import replace

    from scipy.linalg import LinAlgError

    from inslab.config import load_scenario

    sc = load_scenario({"run": {"duration": "10 min", "output_interval": "10 s"}})
    ai = build_aiding({"prior": {"tilt": "1 arcmin", "azimuth": "10 arcmin"},
                       "position_fix": {"interval": "1 min", "sigma": "30 m"}})
    system = aided_system(sc, ai)
    track = build_track(sc, system, 10.0)
    fix = replace(streams(system, track, ai)[0], sigma=0.0)
    assert fix.kind.name == "position_fix" and fix.active[0]
    assert np.all(system.initial_covariance(track.G)[5:8, 5:8] == 0.0)     # beta: no variance at t = 0
    covariance_pass(system, track, [replace(fix, sigma=1.0)])              # with noise: S > 0
    with pytest.raises(ValueError, match="not positive definite"):
        covariance_pass(system, track, [fix])
    with pytest.raises(LinAlgError):
        covariance_pass(system, track, [fix], engine="numpy")
