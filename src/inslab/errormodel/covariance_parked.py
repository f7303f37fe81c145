"""Covariance of a parked (time-invariant) scenario, exactly on the output interval.

F, B are constant, so one output interval Delta [s] has one transition for every source: the
matrix exponential of [[F, B], [0, 0]] Delta gives Phi and the constants' input Gamma; Van
Loan's exponential gives each noise group's Phi_z = [[Phi, Gz], [0, Dz]] and discrete noise
covariance Q_d. Every output is then one step of the recursions

    S <- Phi S + Gamma,    P <- Phi_z P Phi_z^T + Q_d,    X <- Phi_z X

(the sensitivity of the 26 constants' active columns; each group's joint covariance; its
cross-covariance with dx(0) when the start is correlated with dx) in one numba kernel
(:func:`parked_series`), written in the blocks of Phi_z: the left products by Phi of S and
of every group's dx-dx, dx-state and cross blocks are one product with long rows, Phi (Phi
P_xx)^T of all groups another, and the shaping states' blocks are small. At each output it
forms only what the budget needs: H S, squared and summed per factor key, and diag(H P_xx
H^T) per group (H's zero entries skipped), buffered in blocks of outputs.

S, the groups' dx covariances and the cross terms (n_out x m x 26 and n_out x m x m each)
are not stored on that run: :func:`_parked` hands them over as :class:`Deferred` values, and
the first use runs the same recursion once more, storing them. Per output this is about
10 000 multiply-adds for the 26 constants and the five noise kinds (13 states), against the
products of H Phi_z^j by repeated doubling, of their factors of P0 and Q_d and the full dx
covariances formed per output by NumPy before (``_propagation._powers_apply`` /
``_series_variance``, which the alignment's analysis still uses). The recursion is exact
(no factorisation of Q_d), so the results agree with the previous ones to their round-off
(tests/test_covariance_parked.py: against those doubling formulas, a dense step-by-step
NumPy propagation of a random system, and the deferred series).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit
from scipy.linalg import expm

from inslab.errormodel import models as M
from inslab.errors import N_ERROR_PARAMS, ErrorFactors
from inslab.scenario import Scenario
from inslab.errormodel._propagation import van_loan
from inslab.errormodel.covariance_sources import ROWS, CovarianceStart, constant_sources
from inslab.errormodel.covariance_result import Deferred


def nonzero_pattern(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(idx (r, c) int64, cnt (r,) int64): row i of A has its non-zero entries in the columns
    idx[i, :cnt[i]] (the kernels skip the zeros)."""
    nz = A != 0.0
    cnt = nz.sum(axis=1).astype(np.int64)
    idx = np.zeros(A.shape, dtype=np.int64)
    for i in range(A.shape[0]):
        c = np.flatnonzero(nz[i])
        idx[i, :c.size] = c
    return idx, cnt


#: outputs per block of the variances' buffer in :func:`parked_series`
NB = 64
#: dx as the kernel holds it: the model's states, then zero states (the sizes known when
#: compiling: the inner loops are unrolled; 8 = the orthodromic model, the largest)
M_PAD = 8


def distinct_columns(A: np.ndarray, rtol: float = 1e-14) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(keep, ucol, alpha): the columns ``keep`` of A that are not multiples of an earlier one,
    and for every column c: A[:, c] = alpha[c] A[:, keep[ucol[c]]] (ucol[c] = -1 for a zero
    column). Multiples are recognised to ``rtol`` of the column's largest entry (the parked
    model's proportional columns are exact multiples: e.g. a gyro drift and the correction
    gain of its axis at rest)."""
    ncol = A.shape[1]
    keep, ucol, alpha = [], np.full(ncol, -1, dtype=np.int64), np.zeros(ncol)
    if ncol == 0:
        return np.zeros(0, dtype=np.int64), ucol, alpha
    imax = np.argmax(np.abs(A), axis=0)
    top = A[imax, np.arange(ncol)]                      # each column's largest entry, signed
    N = np.divide(A, top, out=np.zeros_like(A, dtype=float), where=top != 0.0)
    for col in range(ncol):
        if top[col] == 0.0:
            continue
        if keep:
            d = np.max(np.abs(N[:, keep] - N[:, col:col + 1]), axis=0)
            u = int(np.argmin(d))
            if d[u] <= rtol:
                ucol[col], alpha[col] = u, top[col] / A[imax[col], keep[u]]
                continue
        ucol[col], alpha[col] = len(keep), 1.0
        keep.append(col)
    return np.array(keep, dtype=np.int64), ucol, alpha


@njit(cache=True)
def parked_series(Phi, S0, Gam, ucol, alpha, H, hidx, hcnt, sig2, kstart, ns, Gz, Dz, Qxx, Qxs, Qss, P0xx,
                  P0xs, P0ss, cross, X0x, X0s, store, var_c, var_g, S_out, P_out, X_out):
    """Every output j = 0 .. n-1 of the time-invariant recursions (n = var_c.shape[2])

        S_(j+1) = Phi S_j + Gam                                        (m x nu, the constants)
        P_(j+1) = Phi_z P_j Phi_z^T + Q_d,  Phi_z = [[Phi, Gz], [0, Dz]] (each noise group)
        X_(j+1) = Phi_z X_j,  X_0 = P_0[:, :m]                          (its cross-covariance)

    with P, Q_d in blocks xx (m x m), xs (m x ns[g]), ss (ns[g] x ns[g]) and X in x (m x m),
    s (ns[g] x m). The left products by Phi of S and of every group's xx, xs and x blocks are one
    product of Phi with their columns side by side (long rows), and Phi (Phi P_xx)^T = Phi P_xx
    Phi^T for all groups another.

    S holds the nu distinct columns: constant c's column is alpha[c] S[:, ucol[c]] (ucol[c] = -1:
    a zero column; at rest several factors enter as multiples of one column, or not at all).
    Writes var_c[k, r, j] = sum over c in kstart[k] .. kstart[k + 1] - 1 of sig2[c] (H_r s_c)^2
    (the columns of constant source k),
    var_g[g, r, j] = H_r P_xx H_r^T (clipped at 0 against round-off; H_r's non-zero columns
    hidx[r, :hcnt[r]]) and, with ``store``, S_out[j] = S_j, P_out[g, j] = P_xx, X_out[g, j] =
    X_x (groups with ``cross``)."""
    n = var_g.shape[2]
    m = M_PAD
    nu = S0.shape[1]
    na = ucol.shape[0]
    nr = H.shape[0]
    ng = ns.shape[0]
    # columns of R: S (nu) | xx of each group | xs of each group | x of each group with cross
    ox = np.empty(ng, dtype=np.int64)
    osx = np.empty(ng, dtype=np.int64)
    oc = np.empty(ng, dtype=np.int64)
    w = nu
    for g in range(ng):
        ox[g] = w
        w += m
    for g in range(ng):
        osx[g] = w
        w += ns[g]
    for g in range(ng):
        oc[g] = w
        if cross[g]:
            w += m
    nc = w
    R = np.zeros((m, nc))
    U = np.empty((m, nc))
    for i in range(m):
        for c in range(nu):
            R[i, c] = S0[i, c]
        for g in range(ng):
            for b in range(m):
                R[i, ox[g] + b] = P0xx[g, i, b]
            for b in range(ns[g]):
                R[i, osx[g] + b] = P0xs[g, i, b]
            if cross[g]:
                for b in range(m):
                    R[i, oc[g] + b] = X0x[g, i, b]
    smax = Dz.shape[1]
    Pss = P0ss.copy()
    Xs = X0s.copy()
    ZT = np.empty((m, ng * m))
    V = np.empty((m, ng * m))
    ny = nu + ng * m
    Y = np.empty((nr, ny))
    nk = kstart.shape[0] - 1
    # the constants' non-zero columns as (source, distinct column, weight alpha^2 sigma^2)
    npw = 0
    for c in range(na):
        if ucol[c] >= 0:
            npw += 1
    pk = np.empty(npw, dtype=np.int64)
    pu = np.empty(npw, dtype=np.int64)
    pw = np.empty(npw)
    p = 0
    for kk in range(nk):
        for c in range(kstart[kk], kstart[kk + 1]):
            if ucol[c] >= 0:
                pk[p], pu[p], pw[p] = kk, ucol[c], alpha[c] * alpha[c] * sig2[c]
                p += 1
    Y2T = np.empty((nu, nr))
    Vc = np.empty((nk, nr))
    buf = np.empty(((nk + ng) * nr, NB))
    t = 0
    GPT = np.empty((smax, m))
    GzT = np.empty((ng, smax, m))
    for g in range(ng):
        for k in range(smax):
            for i in range(m):
                GzT[g, k, i] = Gz[g, i, k]
    YT = np.empty((smax, m))
    Mx = np.empty((m, m))
    Pn = np.empty((smax, smax))
    Pt = np.empty((smax, smax))
    Xn = np.empty((smax, m))
    for j in range(n):
        # the outputs at j: Y = H [S | P_xx of every group] (H's non-zero entries)
        for r in range(nr):
            for c in range(ny):
                Y[r, c] = 0.0
            for u in range(hcnt[r]):
                k = hidx[r, u]
                h = H[r, k]
                for c in range(ny):
                    Y[r, c] += h * R[k, c]
        # the constants: Y2T[u] = (H S[:, u])^2 (u a distinct column), then per weighted column p
        # of source pk[p] the row vector pw[p] Y2T[pu[p]] (pw = alpha^2 sigma^2), all rows at once
        for u in range(nu):
            for r in range(nr):
                y = Y[r, u]
                Y2T[u, r] = y * y
        for kk in range(nk):
            for r in range(nr):
                Vc[kk, r] = 0.0
        for p in range(npw):
            kk = pk[p]
            u = pu[p]
            w = pw[p]
            for r in range(nr):
                Vc[kk, r] += w * Y2T[u, r]
        for kk in range(nk):
            for r in range(nr):
                buf[kk * nr + r, t] = Vc[kk, r]
        # the groups: H_r P_xx H_r^T = sum_a Y[r, o + a] H[r, a], H dense (zeros and all)
        for r in range(nr):
            for g in range(ng):
                o = nu + g * m
                acc = 0.0
                for a in range(m):
                    acc += Y[r, o + a] * H[r, a]
                buf[(nk + g) * nr + r, t] = acc if acc > 0.0 else 0.0
        # the variances go out in blocks of NB outputs (contiguous rows: few pages per output)
        t += 1
        if t == NB or j == n - 1:
            j0 = j + 1 - t
            for kk in range(nk):
                for r in range(nr):
                    for u in range(t):
                        var_c[kk, r, j0 + u] = buf[kk * nr + r, u]
            for g in range(ng):
                for r in range(nr):
                    for u in range(t):
                        var_g[g, r, j0 + u] = buf[(nk + g) * nr + r, u]
            t = 0
        if store:
            for i in range(m):
                for c in range(na):
                    S_out[j, i, c] = alpha[c] * R[i, ucol[c]] if ucol[c] >= 0 else 0.0
                for g in range(ng):
                    for b in range(m):
                        P_out[g, j, i, b] = 0.5 * (R[i, ox[g] + b] + R[b, ox[g] + i])
                    if cross[g]:
                        for b in range(m):
                            X_out[g, j, i, b] = R[i, oc[g] + b]
        if j == n - 1:
            break
        # U = Phi R
        for i in range(m):
            for c in range(nc):
                U[i, c] = 0.0
            for k in range(m):
                f = Phi[i, k]
                if f != 0.0:
                    for c in range(nc):
                        U[i, c] += f * R[k, c]
        for i in range(m):
            for c in range(nu):
                R[i, c] = U[i, c] + Gam[i, c]
        # V = Phi (Phi P_xx)^T of every group
        for g in range(ng):
            o = ox[g]
            for a in range(m):
                for b in range(m):
                    ZT[b, g * m + a] = U[a, o + b]
        for i in range(m):
            for c in range(ng * m):
                V[i, c] = 0.0
            for k in range(m):
                f = Phi[i, k]
                if f != 0.0:
                    for c in range(ng * m):
                        V[i, c] += f * ZT[k, c]
        for g in range(ng):
            o, q, e = ox[g], osx[g], ns[g]
            # GPT = (Gz Pss)^T = Pss Gz^T (Pss symmetric), YT = (W + GP / 2)^T with W = Phi P_xs
            # (U's xs block): rows of length m
            for b in range(e):
                for i in range(m):
                    GPT[b, i] = 0.0
                for k in range(e):
                    f = Pss[g, b, k]
                    for i in range(m):
                        GPT[b, i] += f * GzT[g, k, i]
                for i in range(m):
                    YT[b, i] = U[i, q + b] + 0.5 * GPT[b, i]
            # P_xx = V + Gz Y^T + Y Gz^T + Qxx = Phi P_xx Phi^T + W Gz^T + Gz W^T + Gz Pss Gz^T + Qxx
            # (V is symmetric to round-off; the stored P_xx is symmetrised)
            for i in range(m):
                for b in range(m):
                    R[i, o + b] = V[i, g * m + b] + Qxx[g, i, b]
                for k in range(e):
                    f = Gz[g, i, k]
                    f2 = YT[k, i]
                    for b in range(m):
                        R[i, o + b] += f * YT[k, b] + f2 * GzT[g, k, b]
            # P_xs = (W + GP) Dz^T + Qxs: its column b is (W + GP) Dz[b, :]^T
            for b in range(e):
                for i in range(m):
                    Mx[0, i] = Qxs[g, i, b]
                for k in range(e):
                    f = Dz[g, b, k]
                    for i in range(m):
                        Mx[0, i] += f * (YT[k, i] + 0.5 * GPT[k, i])
                for i in range(m):
                    R[i, q + b] = Mx[0, i]
            # P_ss = Dz Pss Dz^T + Qss
            for a in range(e):
                for b in range(e):
                    acc = 0.0
                    for k in range(e):
                        acc += Pss[g, a, k] * Dz[g, b, k]
                    Pn[a, b] = acc
            for a in range(e):
                for b in range(e):
                    acc = Qss[g, a, b]
                    for k in range(e):
                        acc += Dz[g, a, k] * Pn[k, b]
                    Pt[a, b] = acc
            for a in range(e):
                for b in range(e):
                    Pss[g, a, b] = 0.5 * (Pt[a, b] + Pt[b, a])
            if cross[g]:
                c0 = oc[g]
                # X_x = Phi X_x + Gz X_s, X_s = Dz X_s
                for i in range(m):
                    for b in range(m):
                        acc = U[i, c0 + b]
                        for k in range(e):
                            acc += Gz[g, i, k] * Xs[g, k, b]
                        R[i, c0 + b] = acc
                for a in range(e):
                    for b in range(m):
                        acc = 0.0
                        for k in range(e):
                            acc += Dz[g, a, k] * Xs[g, k, b]
                        Xn[a, b] = acc
                for a in range(e):
                    for b in range(m):
                        Xs[g, a, b] = Xn[a, b]


def constants_transition(Fm: np.ndarray, Bm: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(Phi, Gamma): [dx; e]' = [[F, B], [0, 0]] [dx; e] over dt [s] by one exponential."""
    m, ne = Bm.shape
    A = np.zeros((m + ne, m + ne))
    A[:m, :m] = Fm
    A[:m, m:] = Bm
    E = expm(A * dt)
    return E[:m, :m], E[:m, m:]


@dataclass
class ParkedSystem:
    """A parked scenario discretised on the output interval: the arguments of
    :func:`parked_series` (its docstring names them) and what the results are called."""

    n: int
    m: int
    constants: tuple          # factor keys with a non-zero sigma, in order
    cols: np.ndarray          # their packed indices (na,)
    groups: tuple             # the noise groups' names
    args: tuple = field(repr=False)

    @classmethod
    def build(cls, scenario: Scenario, sigmas: ErrorFactors, n: int, model: M.LinearModel,
              start: CovarianceStart) -> "ParkedSystem":
        """The scenario's system at n outputs: F, B, G, H at the start, one output interval's
        exponentials (constants; Van Loan for each of ``start``'s noise groups)."""
        ref0 = model.reference_initial(scenario)
        Fm = model.F(ref0)
        Bm = start.input_matrix(model.B(ref0))
        G = start.initial_matrix(model.initial_matrix(ref0))
        dt = scenario.run.output_interval
        Phi, Gam = constants_transition(Fm, Bm, dt)
        sources = constant_sources(sigmas)
        cols = (np.concatenate(list(sources.values())) if sources else np.zeros(0)).astype(np.int64)
        sizes = [len(v) for v in sources.values()]
        groups = [van_loan(*grp.continuous(Fm), dt) + (grp.initial(),) for grp in start.groups]
        return cls.from_matrices(n, Phi, Gam[:, cols], G[:, cols], model.output_rows(ref0),
                                 sigmas.packed()[cols], sizes, groups, tuple(sources), cols,
                                 tuple(g.name for g in start.groups))

    @classmethod
    def from_matrices(cls, n: int, Phi, Gam, S0, H, sig, sizes, groups, constants=(), cols=None,
                      names=()) -> "ParkedSystem":
        """From the matrices: Phi (m x m), Gam and S0 (m x na) of the na constants' columns
        with 1-sigma ``sig`` (na,), in sources of ``sizes`` consecutive columns; the rows H
        (r x m); per noise group (Phz, Qd, P0) (nz x nz each, Phz = [[Phi, Gz], [0, Dz]]: the
        block below Phi is zero and is not read)."""
        m = Phi.shape[0]
        if m > M_PAD:
            raise ValueError(f"covariance: the parked kernel takes at most {M_PAD} error states, got {m}")
        mp = M_PAD                      # dx padded with zero states (they stay zero)
        na = S0.shape[1]
        Phi_p, S0_p, Gam_p = np.zeros((mp, mp)), np.zeros((mp, na)), np.zeros((mp, na))
        Phi_p[:m, :m], S0_p[:m], Gam_p[:m] = Phi, S0, Gam
        H = np.asarray(H, dtype=float)
        H_p = np.zeros((H.shape[0], mp))
        H_p[:, :m] = H
        hidx, hcnt = nonzero_pattern(H_p)
        kstart = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        ng = len(groups)
        ns = np.array([Phz.shape[0] - m for Phz, _, _ in groups], dtype=np.int64)
        smax = int(max(ns.max(initial=0), 1))
        Gz, Dz = np.zeros((ng, mp, smax)), np.zeros((ng, smax, smax))
        Qxx, Qxs, Qss = np.zeros((ng, mp, mp)), np.zeros((ng, mp, smax)), np.zeros((ng, smax, smax))
        P0xx, P0xs, P0ss = np.zeros((ng, mp, mp)), np.zeros((ng, mp, smax)), np.zeros((ng, smax, smax))
        X0x, X0s = np.zeros((ng, mp, mp)), np.zeros((ng, smax, mp))
        cross = np.zeros(ng, dtype=np.bool_)
        for g, (Phz, Qd, P0) in enumerate(groups):
            e = int(ns[g])
            Gz[g, :m, :e], Dz[g, :e, :e] = Phz[:m, m:], Phz[m:, m:]
            Qxx[g, :m, :m], Qxs[g, :m, :e], Qss[g, :e, :e] = 0.5 * (Qd[:m, :m] + Qd[:m, :m].T), Qd[:m, m:], Qd[m:, m:]
            P0xx[g, :m, :m], P0xs[g, :m, :e], P0ss[g, :e, :e] = P0[:m, :m], P0[:m, m:], P0[m:, m:]
            X0x[g, :m, :m], X0s[g, :e, :m] = P0[:m, :m], P0[m:, :m]
            cross[g] = bool(np.any(P0[:, :m] != 0.0))
        c = np.ascontiguousarray
        cols = np.arange(na, dtype=np.int64) if cols is None else np.asarray(cols, dtype=np.int64)
        sig2 = np.asarray(sig, dtype=float) ** 2
        keep, ucol, alpha = distinct_columns(np.vstack([S0, Gam]))
        args = (Phi_p, c(S0_p[:, keep]), c(Gam_p[:, keep]), ucol, alpha, H_p,
                hidx, hcnt, sig2, kstart, ns, Gz, Dz, Qxx, Qxs, Qss, P0xx, P0xs, P0ss, cross, X0x, X0s)
        return cls(n, m, tuple(constants) or tuple(f"c{k}" for k in range(len(sizes))), cols,
                   tuple(names) or tuple(f"g{k}" for k in range(ng)), args)

    def run(self, store: bool = False):
        """(var_c (n_constants, rows, n), var_g (n_groups, rows, n)) and, with ``store``, S (n,
        m, 26: zero columns for the constants without a sigma), the groups' P_xx (n_groups,
        n, m, m) and X_x (n_groups, n, m, m: zero for a start not correlated with dx(0));
        without, those three are None."""
        n, m, mp = self.n, self.m, M_PAD
        nr, ng = self.args[5].shape[0], len(self.groups)
        var_c = np.zeros((len(self.constants), nr, n))
        var_g = np.empty((ng, nr, n))
        k = n if store else 1
        S = np.empty((k, mp, self.cols.size))
        P = np.empty((ng, k, mp, mp))
        X = np.zeros((ng, k, mp, mp))
        parked_series(*self.args, store, var_c, var_g, S, P, X)
        if not store:
            return var_c, var_g, None, None, None
        S_full = np.zeros((n, m, max(N_ERROR_PARAMS, int(self.cols.max(initial=-1)) + 1)))
        S_full[:, :, self.cols] = S[:, :m]
        if m < mp:
            P, X = np.ascontiguousarray(P[:, :, :m, :m]), np.ascontiguousarray(X[:, :, :m, :m])
        return var_c, var_g, S_full, P, X

    def stored(self) -> dict:
        """The stored series by name: ``sensitivity`` (n, m, 26), ``dx_covariance`` and
        ``start_cross`` ({group: (n, m, m)})."""
        _, _, S, P, X = self.run(store=True)
        return {"sensitivity": S, "dx_covariance": dict(zip(self.groups, P)),
                "start_cross": dict(zip(self.groups, X))}


def _parked(scenario: Scenario, sigmas: ErrorFactors, t_out: np.ndarray, model: M.LinearModel,
            start: "CovarianceStart", extras: dict | None = None):
    """The parked propagation: (variance, S, {}) with S (n, m, 26) deferred (a :class:`Deferred`:
    computed on first use, by the same recursion storing what the variances do not need) and,
    into ``extras``, the rows (a read-only broadcast), each noise group's dx covariance and its
    cross-covariance with dx(0) (both deferred)."""
    n = t_out.size
    system = ParkedSystem.build(scenario, sigmas, n, model, start)
    var_c, var_g, _, _, _ = system.run(store=False)
    variance = {}
    for k, name in enumerate(system.constants):
        variance[name] = {c: var_c[k, i] for i, c in enumerate(ROWS)}
    for g, name in enumerate(system.groups):
        variance[name] = {c: var_g[g, i] for i, c in enumerate(ROWS)}
    stored = Deferred(system.stored)
    if extras is not None:
        extras["noise_covariance"] = Deferred(stored, "dx_covariance")
        extras["cross"] = Deferred(stored, "start_cross")
        H = system.args[5][:, :system.m]
        extras["rows"] = np.broadcast_to(H, (n,) + H.shape)
    return variance, Deferred(stored, "sensitivity"), {}
