"""Covariance along a moving reference: the RK4 Lyapunov and sensitivity kernels (numba), the
groups of noise kernels, the start's cross terms (the parked propagation:
:mod:`.covariance_parked`)."""
from __future__ import annotations

import numpy as np
from numba import njit

from inslab.errormodel import models as M
from inslab.errors import N_ERROR_PARAMS, ErrorFactors
from inslab.scenario import Scenario
from inslab.errormodel.covariance_sources import (
    CovarianceStart,
    ROWS,
    _constant_variance,
    noise_groups,
)


#: largest RK4 step of the moving propagation [s] (the reference is sampled at half of it)
MAX_INTERVAL = 10.0
#: the covariance step is at most this fraction of the shortest correlation time
CORRELATION_STEP_FRACTION = 0.1


# -- propagation: moving ----------------------------------------------------------------------
@njit(cache=True, inline="always")
def _lyap(Fm, P, nz, na, rows, lam, q, nw, wrows, wq, out):
    """out = A P + P A^T + G Q G^T (P symmetric, nz x nz) for a noise group: A = [[F, E],
    [0, diag(lam)]] with E[rows[a], a] = 1 for the na states after dx (shaping or constant
    states, intensities q on their diagonal), and the white intensities wq on the diagonal at
    the dx rows wrows (nw of them). Uses A's structure: the product costs m x m x nz (m the
    size of dx, F's)."""
    m = Fm.shape[0]
    for i in range(m):
        for j in range(nz):
            acc = 0.0
            for k in range(m):
                acc += Fm[i, k] * P[k, j]
            out[i, j] = acc
    for a in range(na):
        for j in range(nz):
            out[m + a, j] = lam[a] * P[m + a, j]
    for a in range(na):
        r = rows[a]
        for j in range(nz):
            out[r, j] += P[m + a, j]
    for i in range(nz):
        for j in range(i, nz):
            v = out[i, j] + out[j, i]
            out[i, j] = v
            out[j, i] = v
    for a in range(na):
        out[m + a, m + a] += q[a]
    for b in range(nw):
        out[wrows[b], wrows[b]] += wq[b]


@njit(cache=True, inline="always")
def _sens(Fm, Bm, S, out):
    """out = F S + B (m x ne)."""
    m = Fm.shape[0]
    for i in range(m):
        for j in range(S.shape[1]):
            acc = Bm[i, j]
            for k in range(m):
                acc += Fm[i, k] * S[k, j]
            out[i, j] = acc


@njit(cache=True, inline="always")
def _stage(X, K, c, out):
    """out = X + c K (elementwise)."""
    for i in range(X.shape[0]):
        for j in range(X.shape[1]):
            out[i, j] = X[i, j] + c * K[i, j]


@njit(cache=True)
def propagate_moving(Fr, Fl, Br, Bl, h, stride, S0, nzs, shaping, nas, rows, lams, qs, P0s, every,
                     S_out, P_out):
    """Classical RK4 of the sensitivity S' = F S + B and of each noise group's covariance
    P' = A P + P A^T + G Q G^T along the reference samples.

    Fr, Fl (n, m, m), Br, Bl (n, m, ne): F and B at the samples (m the size of dx), right and left limits. One
    RK4 step of h [s] spans ``stride`` sample intervals: stride 2, the middle sample is the
    stage at h/2 (the mean of its two limits); stride 1, the stage at h/2 is the mean of the
    ends (as :func:`.linear.propagate_rk4`). The start uses the right limit, the end the left
    one. Groups: size nzs[g], shaping[g] (1: states, 0: white), nas[g] axes entering dx rows
    rows[g, :], rates lams[g, :], intensities qs[g, :], P(0) = P0s[g]. After every ``every``-th
    step r, S_out[r] = S and P_out[r, g] = the dx block of P_g. (Groups with both white inputs
    and states, e.g. the constant states an alignment hands over: :func:`propagate_moving_groups`.)
    """
    na = np.where(shaping != 0, nas, 0)
    propagate_moving_groups(Fr, Fl, Br, Bl, h, stride, S0, nzs, na, rows, lams, qs, nas - na, rows, qs, P0s,
                            every, S_out, P_out)


@njit(cache=True)
def propagate_moving_groups(Fr, Fl, Br, Bl, h, stride, S0, nzs, nas, rows, lams, qs, nws, wrows, wqs, P0s,
                            every, S_out, P_out):
    """:func:`propagate_moving` for general groups: group g has nas[g] states after dx (state
    a enters dx row rows[g, a], rate lams[g, a], intensity qs[g, a]: shaping states, or
    constant ones with rate and intensity 0) and nws[g] white inputs (dx row wrows[g, b], PSD
    wqs[g, b]); P(0) = P0s[g, :nzs[g], :nzs[g]], any symmetric positive semi-definite matrix."""
    n = Fr.shape[0]
    ng = nzs.shape[0]
    ne = Br.shape[2]
    nmax = P0s.shape[1]
    m = Fr.shape[1]
    S = S0.copy()
    Ps = P0s.copy()
    Fh = np.empty((m, m))
    Bh = np.empty((m, ne))
    k1 = np.empty((m, ne))
    k2 = np.empty((m, ne))
    k3 = np.empty((m, ne))
    k4 = np.empty((m, ne))
    tmp = np.empty((m, ne))
    q1 = np.empty((nmax, nmax))
    q2 = np.empty((nmax, nmax))
    q3 = np.empty((nmax, nmax))
    q4 = np.empty((nmax, nmax))
    pt = np.empty((nmax, nmax))
    for g in range(ng):
        P_out[0, g] = Ps[g, :m, :m]
    S_out[0] = S
    n_steps = (n - 1) // stride
    for k in range(n_steps):
        i0 = k * stride
        i1 = i0 + stride
        F0 = Fr[i0]
        F1 = Fl[i1]
        B0 = Br[i0]
        B1 = Bl[i1]
        im = i0 + 1 if stride == 2 else i0
        jm = i0 + 1 if stride == 2 else i1
        for i in range(m):
            for j in range(m):
                Fh[i, j] = 0.5 * (Fr[im, i, j] + Fl[jm, i, j])
            for j in range(ne):
                Bh[i, j] = 0.5 * (Br[im, i, j] + Bl[jm, i, j])
        # sensitivity
        _sens(F0, B0, S, k1)
        _stage(S, k1, 0.5 * h, tmp)
        _sens(Fh, Bh, tmp, k2)
        _stage(S, k2, 0.5 * h, tmp)
        _sens(Fh, Bh, tmp, k3)
        _stage(S, k3, h, tmp)
        _sens(F1, B1, tmp, k4)
        for i in range(m):
            for j in range(ne):
                S[i, j] += h / 6.0 * (k1[i, j] + 2.0 * k2[i, j] + 2.0 * k3[i, j] + k4[i, j])
        # covariances
        for g in range(ng):
            nz = nzs[g]
            na = nas[g]
            nw = nws[g]
            Pg = Ps[g, :nz, :nz]
            a = q1[:nz, :nz]
            b = q2[:nz, :nz]
            c = q3[:nz, :nz]
            d = q4[:nz, :nz]
            p = pt[:nz, :nz]
            _lyap(F0, Pg, nz, na, rows[g], lams[g], qs[g], nw, wrows[g], wqs[g], a)
            _stage(Pg, a, 0.5 * h, p)
            _lyap(Fh, p, nz, na, rows[g], lams[g], qs[g], nw, wrows[g], wqs[g], b)
            _stage(Pg, b, 0.5 * h, p)
            _lyap(Fh, p, nz, na, rows[g], lams[g], qs[g], nw, wrows[g], wqs[g], c)
            _stage(Pg, c, h, p)
            _lyap(F1, p, nz, na, rows[g], lams[g], qs[g], nw, wrows[g], wqs[g], d)
            for i in range(nz):
                for j in range(nz):
                    Pg[i, j] += h / 6.0 * (a[i, j] + 2.0 * b[i, j] + 2.0 * c[i, j] + d[i, j])
        if (k + 1) % every == 0:
            r = (k + 1) // every
            S_out[r] = S
            for g in range(ng):
                P_out[r, g] = Ps[g, :m, :m]


def propagate_moving_numpy(Fr, Fl, Br, Bl, h, stride, S0, groups, every):
    """The plain NumPy twin of :func:`propagate_moving` (dense matrix algebra with each
    group's A and G Q G^T from :meth:`NoiseGroup.continuous`): the test oracle."""
    n, m = Fr.shape[0], Fr.shape[1]
    S = S0.copy()
    Ps = [g.initial() for g in groups]
    S_out = [S.copy()]
    P_out = [[P[:m, :m].copy() for P in Ps]]
    for k in range((n - 1) // stride):
        i0, i1 = k * stride, k * stride + stride
        im, jm = (i0 + 1, i0 + 1) if stride == 2 else (i0, i1)
        stages = [(Fr[i0], Br[i0]), (0.5 * (Fr[im] + Fl[jm]), 0.5 * (Br[im] + Bl[jm]))]
        stages = [stages[0], stages[1], stages[1], (Fl[i1], Bl[i1])]
        frac = [0.0, 0.5, 0.5, 1.0]
        K = []
        for i, (Fm, Bm) in enumerate(stages):
            K.append(Fm @ (S + frac[i] * h * K[-1] if i else S) + Bm)
        S = S + h / 6.0 * (K[0] + 2 * K[1] + 2 * K[2] + K[3])
        for g, grp in enumerate(groups):
            P = Ps[g]
            K = []
            for i, (Fm, _) in enumerate(stages):
                A, Qc = grp.continuous(Fm)
                Pi = P + frac[i] * h * K[-1] if i else P
                K.append(A @ Pi + Pi @ A.T + Qc)
            Ps[g] = P + h / 6.0 * (K[0] + 2 * K[1] + 2 * K[2] + K[3])
        if (k + 1) % every == 0:
            S_out.append(S.copy())
            P_out.append([P[:m, :m].copy() for P in Ps])
    return np.array(S_out), np.array(P_out).reshape(len(P_out), len(groups), m, m)


def covariance_grid(scenario: Scenario, max_interval: float = MAX_INTERVAL) -> tuple[float, int]:
    """The RK4 step h [s] of the moving propagation and its reference stride.

    h is the largest whole multiple of the run step that divides the output interval, is at
    most ``max_interval`` and at most a tenth of the shortest correlation time of an active
    Gauss-Markov process; when h/2 is also a multiple of the step the reference is sampled at
    h/2 (stride 2: the RK4 middle stage is a true sample), else at h (stride 1).
    """
    lim = max_interval
    for grp in noise_groups(scenario.noise):
        for lam, q in zip(grp.lam, grp.q):
            if lam < 0.0 and q > 0.0:
                lim = min(lim, CORRELATION_STEP_FRACTION / -lam)
    run = scenario.run
    dec = run.decimation
    best = (1, 1)
    for d in range(1, dec + 1):
        if dec % d == 0 and d * run.step <= lim + 1e-12:
            stride = 2 if d % 2 == 0 else 1
            if d > best[0] or (d == best[0] and stride > best[1]):
                best = (d, stride)
    return best[0] * run.step, best[1]


def kernel_groups(groups, m: int) -> tuple:
    """The group arguments of :func:`propagate_moving_groups` (nzs, nas, rows, lams, qs, nws,
    wrows, wqs, P0s) for :class:`NoiseGroup` s on a dx of size m."""
    ng = max(len(groups), 1)
    states = [g.states() for g in groups]
    whites = [g.white() for g in groups]
    amax = max([len(st[0]) for st in states] + [1])
    wmax = max([len(w[0]) for w in whites] + [1])
    nmax = max([g.nz for g in groups], default=m)
    nzs = np.array([g.nz for g in groups], dtype=np.int64)
    nas = np.array([len(st[0]) for st in states], dtype=np.int64)
    nws = np.array([len(w[0]) for w in whites], dtype=np.int64)
    rows, lams, qs = np.zeros((ng, amax), dtype=np.int64), np.zeros((ng, amax)), np.zeros((ng, amax))
    wrows, wqs = np.zeros((ng, wmax), dtype=np.int64), np.zeros((ng, wmax))
    P0s = np.zeros((ng, nmax, nmax))
    for g, grp in enumerate(groups):
        k, w = len(states[g][0]), len(whites[g][0])
        rows[g, :k], lams[g, :k], qs[g, :k] = states[g]
        wrows[g, :w], wqs[g, :w] = whites[g]
        P0s[g, :grp.nz, :grp.nz] = grp.initial()
    return nzs, nas, rows, lams, qs, nws, wrows, wqs, P0s


def _moving(scenario: Scenario, sigmas: ErrorFactors, t_out: np.ndarray, reference=None,
            max_interval: float = MAX_INTERVAL, model: M.LinearModel = M.ORTHODROMIC,
            start: "CovarianceStart | None" = None, extras: dict | None = None):
    h, stride = covariance_grid(scenario, max_interval)
    if start is None:
        start = CovarianceStart(tuple(noise_groups(scenario.noise, model)))
    if reference is None:
        reference = model.reference_trajectory(scenario, h / stride)
    ref = reference
    dt = float(ref.t[1] - ref.t[0])
    stride = int(round(h / dt))
    if stride not in (1, 2) or abs(stride * dt - h) > 1e-9 * h:
        raise ValueError(f"covariance: the reference interval must be {h:g} s or {h / 2:g} s, got {dt:g} s")
    every = int(round(scenario.run.output_interval / h))
    n_need = (t_out.size - 1) * every * stride + 1
    if len(ref) < n_need:
        raise ValueError("covariance: the reference trajectory is shorter than the run")
    ref = ref.at(slice(0, n_need))
    refl = ref.left()
    cols = np.flatnonzero(sigmas.packed() != 0.0)
    Fr = np.ascontiguousarray(model.F(ref))
    Fl = Fr if refl is ref else np.ascontiguousarray(model.F(refl))
    Br = np.ascontiguousarray(start.input_matrix(model.B(ref))[:, :, cols])
    Bl = Br if refl is ref else np.ascontiguousarray(start.input_matrix(model.B(refl))[:, :, cols])
    S0 = np.ascontiguousarray(start.initial_matrix(model.initial_matrix(ref.at(0)))[:, cols])
    groups = start.groups
    m = model.n_state
    ng = len(groups)
    n_out = t_out.size
    S_act = np.empty((n_out, m, cols.size))
    P_out = np.empty((n_out, max(ng, 1), m, m))
    propagate_moving_groups(Fr, Fl, Br, Bl, h, stride, S0, *kernel_groups(groups, m), every, S_act, P_out)
    S_out = np.zeros((n_out, m, N_ERROR_PARAMS))
    S_out[:, :, cols] = S_act
    ref_out = ref.at(slice(0, n_need, every * stride))
    Hc = model.output_rows(ref_out)                   # (n_out, 11, m)
    variance = _constant_variance(Hc @ S_out, sigmas)
    noise_cov = {}
    for g, grp in enumerate(groups):
        P = P_out[:, g]
        v = np.sum((Hc @ P) * Hc, axis=2)             # diag(H P H^T) per output (a batched product)
        variance[grp.name] = {c: np.clip(v[:, i], 0.0, None) for i, c in enumerate(ROWS)}
        noise_cov[grp.name] = P
    if extras is not None:
        extras["rows"] = Hc
        extras["cross"] = start_cross_moving(Fr, Fl, h, stride, groups, every, n_out)
    return variance, S_out, noise_cov


def start_cross_moving(Fr, Fl, h, stride, groups, every, n_out) -> dict:
    """Per noise group, Cov(dx(t), dx(0)) (n_out, m, m) at every ``every``-th RK4 step: X(t) =
    Phi(t, 0) P0[:, :m] of the group's joint state, X' = A(t) X (the noise after t = 0 does
    not correlate with the start), by the same classical RK4 stages on the reference samples
    as :func:`propagate_moving_groups` (F at the step's ends and the mean of the middle limits)."""
    m = Fr.shape[1]
    out = {}
    n_steps = (Fr.shape[0] - 1) // stride
    for grp in groups:
        P0 = grp.initial()
        X = P0[:, :m].copy()
        res = np.zeros((n_out, m, m))
        res[0] = X[:m]
        if not np.any(X):
            # X' = A X from X(0) = 0 stays 0 (the stationary start: dx(0) is not correlated)
            out[grp.name] = res
            continue
        st_rows, st_lam, _ = grp.states()
        lam = np.asarray(st_lam, dtype=float)[:, None]
        E = np.zeros((m, len(st_rows)))          # the states' entry into dx (a row may take several)
        for a, r in enumerate(st_rows):
            E[r, a] += 1.0

        def deriv(Fm, Y):
            d = np.empty_like(Y)
            d[:m] = Fm @ Y[:m] + E @ Y[m:]
            d[m:] = lam * Y[m:]
            return d

        for k in range(n_steps):
            i0, i1 = k * stride, k * stride + stride
            im, jm = (i0 + 1, i0 + 1) if stride == 2 else (i0, i1)
            Fh = 0.5 * (Fr[im] + Fl[jm])
            k1 = deriv(Fr[i0], X)
            k2 = deriv(Fh, X + 0.5 * h * k1)
            k3 = deriv(Fh, X + 0.5 * h * k2)
            k4 = deriv(Fl[i1], X + h * k3)
            X = X + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            if (k + 1) % every == 0:
                res[(k + 1) // every] = X[:m]
        out[grp.name] = res
    return out
