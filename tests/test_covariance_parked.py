"""The parked covariance's recursion kernel (src/inslab/errormodel/covariance_parked.py)
against independent computations:

- a random small time-invariant system (general block-triangular transitions, full initial
  covariances correlated with dx(0), sources of several columns) against the dense
  step-by-step NumPy propagation P <- Phi_z P Phi_z^T + Qd, S <- Phi S + Gamma;
- the real scenarios (orthodromic and geographic, 24 h parked at 10 s outputs with every
  noise kind; with an alignment hand-over: full P0, constant states, cross terms) against the
  previous implementation (powers of the transition by repeated doubling and factors of P0,
  Qd: ``_propagation._powers_apply`` / ``_series_variance``), copied here as the oracle;
- the deferred sensitivity / dx covariance / cross terms are what the variances came from.
"""
import math

import numpy as np
import pytest
from scipy.linalg import expm

from inslab.errormodel import covariance as cv
from inslab.errormodel import models as M
from inslab.errormodel._propagation import _powers_apply, _psd_factor, _rows_times, _series_variance, van_loan
from inslab.errormodel.covariance_parked import ParkedSystem
from inslab.errormodel.covariance_sources import N_COL, ROWS, _constant_variance
from inslab.errors import N_ERROR_PARAMS, ErrorFactors
from inslab.scenario import AlignmentSettings, NoiseSettings, RunSettings, Scenario, SystemSettings

from conftest import ARCMIN, DEG_H, UG

SIG = ErrorFactors(tilt=(1 * ARCMIN, 1 * ARCMIN), azimuth=5 * ARCMIN, track_input=2 * ARCMIN, velocity=(0.1, 0.1),
                   gyro_drift=(0.01 * DEG_H, 0.01 * DEG_H, 0.03 * DEG_H), accel_bias=(50 * UG, 50 * UG),
                   accel_scale=(100e-6, 100e-6), correction_gain=(1e-4, 1e-4, 1e-4))
NOISE = NoiseSettings(gyro_arw=(math.radians(0.002) / 60,) * 3, gyro_bias_instability=(0.005 * DEG_H,) * 3,
                      gyro_correlation_time=(1800.0,) * 3, gyro_rrw=(0.001 * DEG_H / 60,) * 3,
                      accel_vrw=(20 * UG,) * 2, accel_bias_instability=(20 * UG,) * 2,
                      accel_correlation_time=(600.0, 300.0))


def _random_system(rng, m=5, n=60):
    """A stable-ish random system: Phi near a rotation, 3 constant sources (1, 2, 3 columns; one
    column a multiple of another, one zero),
    groups with 0, 2 and 3 extra states, full Dz, full PSD P0 (correlated with dx(0)), Qd PSD."""
    A = 0.05 * rng.standard_normal((m, m))
    Phi = expm(A - A.T) + 0.02 * rng.standard_normal((m, m))
    na = 6
    Gam = rng.standard_normal((m, na))
    S0 = rng.standard_normal((m, na))
    S0[:, 4], Gam[:, 4] = -2.5 * S0[:, 1], -2.5 * Gam[:, 1]     # a multiple of another column
    S0[:, 5], Gam[:, 5] = 0.0, 0.0                               # a factor with no effect
    H = rng.standard_normal((4, m)) * (rng.random((4, m)) < 0.6)
    H[0] = 0.0
    H[0, 1] = 2.0                                   # a row reading one state
    sig = rng.uniform(0.5, 2.0, na)
    groups = []
    for e in (0, 2, 3):
        nz = m + e
        Phz = np.zeros((nz, nz))
        Phz[:m, :m] = Phi
        Phz[:m, m:] = rng.standard_normal((m, e))
        Phz[m:, m:] = 0.9 * np.eye(e) + 0.05 * rng.standard_normal((e, e))
        Phz[m:, :m] = 99.0                          # not read: the block is zero by construction
        L0 = rng.standard_normal((nz, nz))
        Lq = rng.standard_normal((nz, 2))
        groups.append((Phz, Lq @ Lq.T, L0 @ L0.T))
    return n, Phi, Gam, S0, H, sig, (1, 2, 3), groups


def test_recursion_matches_dense_numpy_propagation():
    rng = np.random.default_rng(7)
    n, Phi, Gam, S0, H, sig, sizes, groups = _random_system(rng)
    ps = ParkedSystem.from_matrices(n, Phi, Gam, S0, H, sig, sizes, groups)
    assert ps.args[1].shape[1] == 4                 # the distinct columns propagated
    var_c, var_g, S_out, P_out, X_out = ps.run(store=True)
    m = Phi.shape[0]
    # dense oracle
    S = S0.copy()
    keys = np.repeat(np.arange(len(sizes)), sizes)
    Ps = [P0.copy() for _, _, P0 in groups]
    Xs = [P0[:, :m].copy() for _, _, P0 in groups]
    full = []
    for Phz, _, _ in groups:
        F = Phz.copy()
        F[m:, :m] = 0.0
        full.append(F)
    for j in range(n):
        HS = H @ S
        want_c = np.array([np.sum((HS[:, keys == k] * sig[keys == k]) ** 2, axis=1) for k in range(len(sizes))])
        # rtol 1e-11: n = 60 steps of round-off on O(1) numbers
        np.testing.assert_allclose(var_c[:, :, j], want_c, rtol=1e-11, atol=1e-12 * np.abs(want_c).max())
        np.testing.assert_allclose(S_out[j, :, :S.shape[1]], S, rtol=1e-11, atol=1e-12 * np.abs(S).max())
        for g, (Phz, Qd, _) in enumerate(groups):
            want = np.diag(H @ Ps[g][:m, :m] @ H.T)
            np.testing.assert_allclose(var_g[g, :, j], want, rtol=1e-10, atol=1e-12 * np.abs(want).max())
            np.testing.assert_allclose(P_out[g, j], Ps[g][:m, :m], rtol=1e-10, atol=1e-12 * np.abs(Ps[g]).max())
            np.testing.assert_allclose(X_out[g, j], Xs[g][:m], rtol=1e-10, atol=1e-12 * np.abs(Xs[g]).max())
        S = Phi @ S + Gam
        for g, (_, Qd, _) in enumerate(groups):
            Ps[g] = full[g] @ Ps[g] @ full[g].T + Qd
            Xs[g] = full[g] @ Xs[g]
    # without storing: the same variances
    vc2, vg2, *rest = ps.run(store=False)
    assert all(r is None for r in rest)
    np.testing.assert_array_equal(vc2, var_c)
    np.testing.assert_array_equal(vg2, var_g)


def _doubling_parked(scenario, sigmas, t_out, model, start):
    """The previous parked implementation (H Phi^j by repeated doubling, the variances from
    factors of P0 and Qd, cumulative sums): variance, S, dx covariance, cross per group."""
    ref0 = model.reference_initial(scenario)
    Fm, Bm, G = model.F(ref0), start.input_matrix(model.B(ref0)), start.initial_matrix(model.initial_matrix(ref0))
    Hc = model.output_rows(ref0)
    dt = scenario.run.output_interval
    n = t_out.size
    m = model.n_state
    A = np.zeros((m + N_ERROR_PARAMS, m + N_ERROR_PARAMS))
    A[:m, :m] = Fm
    A[:m, m:] = Bm
    E = expm(A * dt)
    Phi, Gam = E[:m, :m], E[:m, m:]
    W = _powers_apply(Hc, Phi, n)
    HS = _rows_times(W, G)
    HS[1:] += np.cumsum(_rows_times(W[:-1], Gam), axis=0)
    variance = _constant_variance(HS, sigmas)
    ncov, cross = {}, {}
    for grp in start.groups:
        Az, Qc = grp.continuous(Fm)
        Phz, Qd = van_loan(Az, Qc, dt)
        Hz = np.zeros((N_COL, grp.nz))
        Hz[:, :m] = Hc
        v = _series_variance(_powers_apply(Hz, Phz, n), grp.initial(), Qd)
        variance[grp.name] = {c: v[:, i] for i, c in enumerate(ROWS)}
        Wm = _powers_apply(np.eye(grp.nz)[:m], Phz, n)
        P0 = grp.initial()
        X = _rows_times(Wm, _psd_factor(P0))
        P = np.einsum("tik,tjk->tij", X, X)
        Xq = _rows_times(Wm[:-1], _psd_factor(Qd))
        P[1:] += np.cumsum(np.einsum("tik,tjk->tij", Xq, Xq), axis=0)
        ncov[grp.name] = 0.5 * (P + P.transpose(0, 2, 1))
        cross[grp.name] = _rows_times(Wm, P0[:, :m])
    Pw = _powers_apply(np.eye(m), Phi, n)
    S = _rows_times(Pw, G)
    S[1:] += np.cumsum(_rows_times(Pw[:-1], Gam), axis=0)
    S[:, :, sigmas.packed() == 0.0] = 0.0
    return variance, S, ncov, cross


def _aligned_scenario():
    return Scenario(run=RunSettings(2 * 3600.0, 0.1, 10.0), noise=NOISE,
                    alignment=AlignmentSettings(mode="double_gyrocompassing"))


CASES = {
    "orthodromic": lambda: Scenario(run=RunSettings(24 * 3600.0, 0.1, 10.0), noise=NOISE),
    "geographic": lambda: Scenario(run=RunSettings(24 * 3600.0, 0.1, 10.0), noise=NOISE,
                                   system=SystemSettings(kind="geographic")),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_covariance_equals_the_doubling_implementation(case):
    """Every source's variance of every column to 1e-9 of the column's largest variance (the
    two differ by round-off accumulated over 8641 outputs: <= 8e-13 measured; 1e-9 leaves room
    for other BLAS builds), S to 1e-9 of its largest entry; the dx covariances against the
    dense step-by-step recursion."""
    sc = CASES[case]()
    model = M.linear_model(sc)
    res = cv.covariance(sc, SIG)
    assert res.method == "expm" and res.t_s.size == 8641
    start = cv.CovarianceStart(tuple(cv.noise_groups(sc.noise, model)))
    var, S, ncov, cross = _doubling_parked(sc, SIG, res.t_s, model, start)
    assert list(res.variance) == list(var) and len(var) == 8 + 5
    for c in ROWS:
        scale = max(np.max(v[c]) for v in var.values())
        assert scale > 0
        for s in var:
            np.testing.assert_allclose(res.variance[s][c], var[s][c], rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(res.sensitivity, S, rtol=0, atol=1e-9 * np.abs(S).max())
    ref0 = model.reference_initial(sc)
    m = model.n_state
    for grp in start.groups:
        name = grp.name
        # the dense step-by-step recursion: 1e-10 of the largest entry (round-off of 8641 steps:
        # ~1e-12 measured against long double); the doubling's factors of Qd lose up to ~1e-8
        # of it (the geographic accel_vrw group: 6e-9 measured against long double), so 1e-7 there
        Phz, Qd = van_loan(*grp.continuous(model.F(ref0)), sc.run.output_interval)
        P = grp.initial()
        dense = np.empty((res.t_s.size, m, m))
        for j in range(res.t_s.size):
            dense[j] = P[:m, :m]
            P = Phz @ P @ Phz.T + Qd
        scale = np.abs(dense).max()
        np.testing.assert_allclose(res.dx_covariance[name], dense, rtol=0, atol=1e-10 * scale)
        np.testing.assert_allclose(ncov[name], dense, rtol=0, atol=1e-7 * scale)
        assert not np.any(res.start_cross[name]) and not np.any(cross[name])
    assert res.noise_covariance == {}
    assert res.output_rows.shape == (8641, N_COL, model.n_state)


def test_aligned_start_equals_the_doubling_implementation():
    """With a double-gyrocompassing hand-over: every group starts from a full joint P0 (dx
    correlated with its shaping and constant states), so the cross terms are not zero."""
    from inslab.errormodel.covariance import aligned_start

    sc = _aligned_scenario()
    model = M.linear_model(sc)
    res = cv.covariance(sc, SIG)
    sig = res.sigmas
    _, start = aligned_start(sc, sig, model)
    nav = sc.replace(alignment=None)
    var, S, ncov, cross = _doubling_parked(nav, sig, res.t_s, model, start)
    assert list(res.variance) == list(var)
    for c in ROWS:
        scale = max(np.max(v[c]) for v in var.values())
        for s in var:
            np.testing.assert_allclose(res.variance[s][c], var[s][c], rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(res.sensitivity, S, rtol=0, atol=1e-9 * np.abs(S).max())
    assert any(np.any(x) for x in cross.values())
    for name in ncov:
        np.testing.assert_allclose(res.dx_covariance[name], ncov[name], rtol=0, atol=1e-9 * np.abs(ncov[name]).max())
        np.testing.assert_allclose(res.start_cross[name], cross[name], rtol=0,
                                   atol=1e-9 * max(np.abs(cross[name]).max(), 1e-300))


def test_deferred_series_are_computed_once_on_use():
    sc = Scenario(run=RunSettings(3600.0, 0.1, 60.0), noise=NOISE)
    res = cv.covariance(sc, SIG)
    assert isinstance(res._sensitivity, cv.Deferred)
    S = res.sensitivity
    assert res.sensitivity is S and not isinstance(res._sensitivity, cv.Deferred)
    # the variances are H S diag(sigma^2) S^T H^T and H P H^T of what is deferred
    H = res.output_rows[0]
    sig = SIG.packed()
    tot = sum(np.einsum("rk,tkc->trc", H, S[:, :, idx]) ** 2 @ sig[idx] ** 2
              for idx in cv.constant_sources(SIG).values())
    want = sum(res.variance[k][c] for k in cv.constant_sources(SIG) for c in ["err_north_m"])
    np.testing.assert_allclose(tot[:, ROWS.index("err_north_m")], want, rtol=1e-12)
    for name, P in res.dx_covariance.items():
        v = np.einsum("ri,tij,rj->tr", H, P, H)
        for i, c in enumerate(ROWS):
            np.testing.assert_allclose(res.variance[name][c], np.clip(v[:, i], 0, None), rtol=1e-9,
                                       atol=1e-12 * np.abs(v[:, i]).max())


def test_start_cross_of_the_two_methods_agree():
    """Cov(dx(t), dx(0)) after an alignment hand-over (dx(0) correlated with the shaping and
    constant states): the parked recursion (exact on the output interval) against the RK4
    propagation along the reference (start_cross_moving), to 1e-6 of the largest entry (RK4 at
    h = 10 s: local error ~ (omega h)^5 ~ 3e-10 with omega the Schuler rate, over 720 steps);
    and the variances of both methods to 1e-6 of each column's largest."""
    sc = _aligned_scenario()
    a = cv.covariance(sc, SIG, method="expm")
    b = cv.covariance(sc, SIG, method="rk4")
    assert list(a.start_cross) == list(b.start_cross)
    nonzero = 0
    for name in a.start_cross:
        x, y = a.start_cross[name], b.start_cross[name]
        scale = np.abs(x).max()
        if scale == 0.0:
            assert not np.any(y)
            continue
        nonzero += 1
        np.testing.assert_allclose(y, x, rtol=0, atol=1e-6 * scale)
    assert nonzero >= 3
    for c in ROWS:
        scale = max(np.max(v[c]) for v in a.variance.values())
        for s in a.variance:
            np.testing.assert_allclose(b.variance[s][c], a.variance[s][c], rtol=0, atol=1e-6 * scale)
