"""The Kalman filter on the platform INS's linear error model (docs/aiding.md, "The filter").

The filter runs on the grid of a :class:`inslab.aiding.system.Track` (every ``dt``): at t_0 the
prior z ~ N(0, P0); at each t_k the prediction from t_(k-1) (Phi, Qd of the track), then the
updates of every active stream in :data:`inslab.aiding.measurements.KINDS` order (sequential
updates: the streams' noises are independent). Each update in Joseph form,

    S = H P H^T + R,   K = P H^T S^-1 (scipy.linalg.cho_factor / cho_solve),
    P+ = (I - K H) P (I - K H)^T + K R K^T,

and a stream with an infinite sigma is no update. The model is linear, so the covariances and
the gains do not depend on the measurements: :func:`covariance_pass` computes them once, and
:func:`estimate` / :func:`simulate_linear` apply them to any number of members at once.

Feedback (``aiding.feedback``, :mod:`inslab.aiding.feedback`): open loop keeps the INS free and
the estimate carries everything; closed loop subtracts the whole estimate after each update
(resets and compensations), and the estimate restarts from zero. On the linear model both give
the same estimation error (tested).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from scipy.linalg import cho_factor, cho_solve

from inslab.errormodel._propagation import _psd_factor


@dataclass
class FilterCovariance:
    """The covariance pass (what does not depend on the measurements).

    t: times [s]; P_post_diag (n_t, nz): variances after the updates [SI squared]; out_var
    (n_t, 11): the variances of the error columns (:data:`inslab.errormodel.models.ROWS`) after
    the updates [their SI units squared]; per stream j of the pass (its order): active (ns, n_t)
    where it updated (never for an infinite sigma), K (ns, n_t, nz, 2) the gains [SI], S (ns,
    n_t, 2, 2) the innovation covariances [the stream's SI unit squared]; the streams' H
    (:attr:`H`, (ns, n_t, 2, nz)) stored on its non-zero columns only: Hc (ns, n_t, 2, nh) on
    the state indices hcol (ns, nh) (a stream with fewer columns padded with zeros); P0; P_dx
    (n_t, n, n) the dx block after the updates; P_pred, P_post (n_t, nz, nz) with ``keep=True``
    (else None).
    """

    t: np.ndarray
    P_post_diag: np.ndarray
    out_var: np.ndarray
    active: np.ndarray
    K: np.ndarray = field(repr=False)
    Hc: np.ndarray = field(repr=False)
    hcol: np.ndarray = field(repr=False)
    S: np.ndarray = field(repr=False)
    P0: np.ndarray = field(repr=False)
    P_dx: np.ndarray = field(repr=False)
    P_pred: np.ndarray | None = field(default=None, repr=False)
    P_post: np.ndarray | None = field(default=None, repr=False)

    @property
    def updates(self) -> int:
        return int(self.active.sum())

    @cached_property
    def H(self) -> np.ndarray:
        """Every stream's H (ns, n_t, 2, nz), dense (built on first use)."""
        ns, n_t = self.active.shape
        H = np.zeros((ns, n_t, 2, self.P0.shape[0]))
        for j in range(ns):
            np.add.at(H[j], (slice(None), slice(None), self.hcol[j]), self.Hc[j])
        return H

    @cached_property
    def gains(self) -> list:
        """Per time k, the list of (stream index, K (nz, 2), H (2, nz), S (2, 2)) of its updates."""
        out = [[] for _ in range(self.t.size)]
        for j in range(self.active.shape[0]):
            for k in np.flatnonzero(self.active[j]):
                out[k].append((j, self.K[j, k], self.H[j, k], self.S[j, k]))
        return out


def _columns(stream_list, n_t, nz):
    """The streams' H on their non-zero columns: (active (ns, n_t), Hc (ns, n_t, 2, nh), hcol
    (ns, nh), R (ns,) the variances; 0 and never active for an infinite sigma)."""
    ns = len(stream_list)
    cols = [np.flatnonzero(np.any(s.H != 0.0, axis=(0, 1))) for s in stream_list]
    nh = max([c.size for c in cols] + [1])
    active = np.zeros((ns, n_t), dtype=np.bool_)
    Hc = np.zeros((ns, n_t, 2, nh))
    hcol = np.zeros((ns, nh), dtype=np.int64)
    R = np.zeros(ns)
    for j, (s, c) in enumerate(zip(stream_list, cols)):
        if np.isfinite(s.sigma):
            active[j] = s.active
            R[j] = s.sigma ** 2
        Hc[j, :, :, :c.size] = s.H[:, :, c]
        hcol[j, :c.size] = c
    return active, Hc, hcol, R


def _update(P: np.ndarray, H: np.ndarray, R: np.ndarray):
    S = H @ P @ H.T + R
    S = 0.5 * (S + S.T)
    PHt = P @ H.T
    K = cho_solve(cho_factor(S, check_finite=False), PHt.T, check_finite=False).T
    IKH = np.eye(P.shape[0]) - K @ H
    P = IKH @ P @ IKH.T + K @ R @ K.T
    return 0.5 * (P + P.T), K, S


def covariance_pass(system, track, stream_list, *, keep: bool = False, P0: np.ndarray | None = None,
                    engine: str = "numba") -> FilterCovariance:
    """The filter's covariances and gains along ``track`` with the streams ``stream_list``
    (``keep``: also every P before and after the updates, for the smoother; the NEES of dx
    needs only ``P_dx``, always kept); ``engine`` a key of :data:`ENGINES` ("numba":
    :mod:`inslab.aiding._kernel`, "numpy": the twin)."""
    try:
        fn = ENGINES[engine]
    except KeyError:
        raise ValueError(f"covariance_pass: engine {engine!r}; expected one of {', '.join(ENGINES)}") from None
    from inslab.aiding.system import one_blas_thread

    with one_blas_thread():
        return fn(system, track, stream_list, keep=keep, P0=P0)


def kernel_order(system, track) -> tuple[np.ndarray, int, int]:
    """The numba kernels' state order (:mod:`inslab.aiding._kernel`): (perm, nd, ng) with perm =
    [dynamic (dx first, then the shaping states); the constants whose columns of the
    transition are non-zero on some segment (ng); the other constants]. Checks the block
    structure the kernels rely on: the constants' rows of every Phi are [0, I] and Qd is zero
    on them."""
    from inslab.aiding._kernel import block_structure

    dyn = system.noisy()
    dynamic = np.zeros(system.nz, dtype=np.bool_)
    dynamic[dyn] = True
    ok, moved = block_structure(np.ascontiguousarray(track.Phi.mats), np.ascontiguousarray(track.Qd.mats), dynamic)
    if not ok:
        raise ValueError("covariance_pass: the constant states' rows of the transition are not [0, I]")
    con = np.flatnonzero(~dynamic)
    moved = moved[con]
    perm = np.r_[dyn, con[moved], con[~moved]].astype(np.int64)
    return perm, int(dyn.size), int(moved.sum())


def covariance_pass_numba(system, track, stream_list, *, keep: bool = False, P0: np.ndarray | None = None) -> FilterCovariance:
    """:func:`covariance_pass` by the numba kernel (:mod:`inslab.aiding._kernel`: the block
    structure of the constant states, the sparsity of H, the outputs written in the system's
    order)."""
    from inslab.aiding._kernel import covariance_kernel

    n, nz, n_t = system.n, system.nz, track.t.size
    P = system.initial_covariance(track.G) if P0 is None else np.array(P0, dtype=float)
    perm, nd, ng = kernel_order(system, track)
    inv = np.argsort(perm)
    active, Hc, hcol, R = _columns(stream_list, n_t, nz)
    ns = len(stream_list)
    m = n_t if keep else 0
    Pp, Pf = np.empty((m, nz, nz)), np.empty((m, nz, nz))
    diag, Pdx = np.empty((n_t, nz)), np.empty((n_t, n, n))
    K, S = np.zeros((ns, n_t, nz, 2)), np.zeros((ns, n_t, 2, 2))
    seg = np.ascontiguousarray(track.Phi.seg, dtype=np.int64)
    covariance_kernel(np.ascontiguousarray(P), np.ascontiguousarray(track.Phi.mats), np.ascontiguousarray(track.Qd.mats),
                      seg, perm, nd, ng, active, Hc, inv[hcol], R, n, keep, Pp, Pf, diag, Pdx, K, S)
    out_var = np.einsum("tci,tci->tc", track.out_rows @ Pdx, track.out_rows)
    return FilterCovariance(track.t, diag, np.clip(out_var, 0.0, None), active, K, Hc, hcol, S, P.copy(), Pdx,
                            Pp if keep else None, Pf if keep else None)


def covariance_pass_numpy(system, track, stream_list, *, keep: bool = False, P0: np.ndarray | None = None) -> FilterCovariance:
    """The plain NumPy twin of :func:`covariance_pass`: dense products on the streams' dense
    H, the Joseph form as written, scipy's Cholesky for the gain."""
    n, nz, n_t = system.n, system.nz, track.t.size
    P = system.initial_covariance(track.G) if P0 is None else np.array(P0, dtype=float)
    P0 = P.copy()
    active, Hc, hcol, R = _columns(stream_list, n_t, nz)
    ns = len(stream_list)
    K, S = np.zeros((ns, n_t, nz, 2)), np.zeros((ns, n_t, 2, 2))
    diag = np.empty((n_t, nz))
    Pp = np.empty((n_t, nz, nz)) if keep else None
    Pf = np.empty((n_t, nz, nz)) if keep else None
    Pdx = np.empty((n_t, n, n))
    for k in range(n_t):
        if k > 0:
            Phi = track.Phi[k - 1]
            P = Phi @ P @ Phi.T + track.Qd[k - 1]
            P = 0.5 * (P + P.T)
        if keep:
            Pp[k] = P
        for j in range(ns):
            if active[j, k]:
                P, K[j, k], S[j, k] = _update(P, stream_list[j].H[k], np.eye(2) * R[j])
        if keep:
            Pf[k] = P
        diag[k] = np.diag(P)
        Pdx[k] = P[:n, :n]
    rows = track.out_rows
    out_var = np.einsum("tci,tci->tc", rows @ Pdx, rows)
    return FilterCovariance(track.t, diag, np.clip(out_var, 0.0, None), active, K, Hc, hcol, S, P0, Pdx, Pp, Pf)


#: the engines of :func:`covariance_pass`
ENGINES = {"numba": covariance_pass_numba, "numpy": covariance_pass_numpy}


class Estimates:
    """The estimates of members (open loop: of the whole error; closed loop: of the error left
    since the last feedback).

    x_post (m, n_t, nz): after the updates [SI]; x_pred (m, n_t, nz): before them (when not
    given, computed from x_post on first use, by the prediction the filter made: Phi x_post
    of the step before, 0 at t_0; the same bits); innovations: {stream index: (m, n_t, 2)}
    (NaN where the stream is not active)."""

    def __init__(self, x_post: np.ndarray, x_pred: np.ndarray | None, innovations: dict, predict=None):
        self.x_post = x_post
        self._x_pred = x_pred
        self.innovations = innovations
        self._predict = predict

    @property
    def x_pred(self) -> np.ndarray:
        if self._x_pred is None:
            self._x_pred = self._predict(self.x_post)
        return self._x_pred


def estimate(system, track, cov: FilterCovariance, z: dict, stream_list) -> Estimates:
    """Open-loop estimates of members from their measurements ``z`` ({kind name: (m, n_t, 2)},
    :func:`inslab.aiding.measurements.simulate`); the gains of ``cov``. Only x_post is kept
    (m x n_t x nz doubles: 0.8 GB for 1000 members of 8 h at 10 s with 35 states); x_pred
    is formed from it when asked for (the smoother)."""
    from inslab.aiding.system import one_blas_thread

    with one_blas_thread():
        return _estimate(system, track, cov, z, stream_list)


def _estimate(system, track, cov, z, stream_list) -> Estimates:
    from inslab.aiding._kernel import estimate_kernel, predict_kernel

    m = next(iter(z.values())).shape[0] if z else 1
    n_t, nz = track.t.size, system.nz
    ns = len(stream_list)
    Z = np.zeros((ns, m, n_t, 2))
    for j, s in enumerate(stream_list):
        if cov.active[j].any():
            Z[j] = z[s.kind.name]
    xf = np.empty((m, n_t, nz))
    innov = np.full((ns, m, n_t, 2), np.nan)
    perm, nd, ng = kernel_order(system, track)
    Phis = np.ascontiguousarray(track.Phi.mats)
    seg = np.ascontiguousarray(track.Phi.seg, dtype=np.int64)
    estimate_kernel(Phis, seg, perm, nd, ng, cov.active, cov.Hc, cov.hcol, cov.K, Z, xf, innov)

    def predict(x_post):
        xp = np.empty_like(x_post)
        predict_kernel(Phis, seg, perm, nd, ng, x_post, xp)
        return xp

    return Estimates(xf, None, {j: innov[j] for j in range(ns)}, predict)


@dataclass
class LinearRun:
    """Members simulated on the filter's own discrete model with the filter running on them.

    truth (m, n_t, nz): the true error state (closed loop: after each feedback);
    est: :class:`Estimates`; error (m, n_t, nz): truth - estimate after the updates (the
    estimation error, both loops)."""

    truth: np.ndarray
    est: Estimates
    error: np.ndarray


def _measure(system, track, stream, k, x):
    """The true value of a stream's measurement from the true states x (m, nz) at time k, by
    its physical definition (the error columns of dx, minus k v_ground for a Doppler), not by
    the filter's H."""
    from inslab.errormodel.models import ROWS

    y = np.stack([x[:, :system.n] @ track.out_rows[k, ROWS.index(c)] for c in stream.kind.columns], -1)
    if stream.kind.scale and system.scale_index is not None:
        y = y - x[:, system.scale_index, None] * track.ground[k]
    return y


def simulate_linear(system, track, cov: FilterCovariance, stream_list, members: int, seed: int, *,
                    closed_loop: bool = False) -> LinearRun:
    """Members of the linear model's discrete dynamics, z_(k+1) = Phi z_k + w_k (w ~ N(0, Qd)),
    z_0 ~ N(0, P0), measured by the streams (:func:`_measure`) with the noise of :func:`inslab.aiding.measurements.member_noise`
    (members 0 .. members - 1 of ``seed``), the filter on them; closed loop: the estimate fed
    back (:func:`inslab.aiding.feedback.apply`) after each update. The process noise and the
    start are drawn from ``Generator(PCG64(SeedSequence(seed, spawn_key=(2**32,))))`` (a test
    twin: one stream for all members)."""
    from inslab.aiding import feedback as FB
    from inslab.aiding.measurements import member_noise

    n_t, nz = track.t.size, system.nz
    g = np.random.Generator(np.random.PCG64(np.random.SeedSequence(int(seed), spawn_key=(2**32,))))
    x = g.standard_normal((members, nz)) @ _psd_factor(cov.P0).T
    noise = [member_noise(seed, i, n_t) for i in range(members)]
    names = [s.kind.name for s in stream_list]
    eps = {nm: np.stack([nz_[1][nm] for nz_ in noise]) for nm in names}
    xh = np.zeros((members, nz))
    truth = np.empty((members, n_t, nz))
    xp = np.empty_like(truth)
    xf = np.empty_like(truth)
    err = np.empty_like(truth)
    innov = {j: np.full((members, n_t, 2), np.nan) for j in range(len(stream_list))}
    Lq = [_psd_factor(Q) for Q in track.Qd.mats]
    for k in range(n_t):
        if k > 0:
            x = x @ track.Phi[k - 1].T + g.standard_normal((members, nz)) @ Lq[track.Qd.seg[k - 1]].T
            xh = xh @ track.Phi[k - 1].T
        xp[:, k] = xh
        for j, K, H, _ in cov.gains[k]:
            s = stream_list[j]
            zk = _measure(system, track, s, k, x) + s.sigma * eps[names[j]][:, k]
            nu = zk - xh @ H.T
            innov[j][:, k] = nu
            xh = xh + nu @ K.T
        xf[:, k] = xh
        err[:, k] = x - xh
        if closed_loop and cov.gains[k]:
            x, xh = FB.apply(x, xh)
        truth[:, k] = x
    return LinearRun(truth, Estimates(xf, xp, innov), err)


def nees(error: np.ndarray, P: np.ndarray, idx=None, rtol: float = 1e-10) -> tuple[np.ndarray, np.ndarray]:
    """Normalised estimation error squared e^T P^+ e (m, n_t) of errors (m, n_t, nz) against
    covariances (n_t, nz, nz) on the states ``idx`` (default: all), and its degrees of freedom
    (n_t,): the rank of P (on the correlation scale, eigenvalues above ``rtol``; a state with
    no variance, e.g. beta at the start before any error built up, has none). The times that
    share the same states with variance are done together (one stacked eigh)."""
    if idx is not None:
        error = error[..., idx]
        P = P[:, idx][:, :, idx]
    n_t = P.shape[0]
    out = np.zeros(error.shape[:2])
    dof = np.zeros(n_t, dtype=np.int64)
    d = np.sqrt(np.clip(np.diagonal(P, axis1=1, axis2=2), 0.0, None))
    on = d > 0.0
    for pattern in np.unique(on, axis=0):
        if not pattern.any():                # nothing uncertain (e.g. no prior at t = 0): no dof
            continue
        ks = np.flatnonzero(np.all(on == pattern, axis=1))
        sel = np.flatnonzero(pattern)
        dk = d[ks][:, sel]                                               # (nk, r)
        Cm = P[ks][:, sel][:, :, sel] / (dk[:, :, None] * dk[:, None, :])
        w, V = np.linalg.eigh(0.5 * (Cm + np.transpose(Cm, (0, 2, 1))))
        keep = w > rtol * np.maximum(w.max(axis=1), 1.0)[:, None]
        y = np.einsum("mki,kij->mkj", error[:, ks][:, :, sel] / dk[None], V)
        out[:, ks] = np.sum(np.where(keep[None], y * y / np.where(keep, w, 1.0)[None], 0.0), axis=2)
        dof[ks] = keep.sum(axis=1)
    return out, dof
