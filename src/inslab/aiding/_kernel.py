"""The filter's covariance pass and the members' estimates as numba kernels, using the state's
block structure and the measurements' sparsity; their reference is
:func:`inslab.aiding.filter.covariance_pass_numpy`, the plain dense formulas
(tests/test_aiding_filter.py holds them equal).

Inside the covariance kernel the states are ordered ``perm`` = [dynamic (dx, shaping); constant
(factors, Doppler scale)], the constants whose columns of the transition are non-zero on some
segment first (``ng`` of them). There the transition is Phi = [[F, Gam], [0, I]] (Gam zero
beyond its first ``ng`` columns) and Qd lives on the dynamic block:

    X = F P_dd + Gam P_cd,   P_dc+ = Y = F P_dc + Gam P_cc,
    P_dd+ = X F^T + Y Gam^T + Qd_dd,   P_cc+ = P_cc (untouched).

F, Gam and Qd_dd are gathered from the segment's matrices once per segment. A measurement
touches the few states of its H (``hcol``: a position fix 2 of them, a Doppler 6), so
H P costs 2 nh nz. The update is the Joseph form expanded,

    P+ = P - K H P - (K H P)^T + (K S) K^T

(equal to (I - K H) P (I - K H)^T + K R K^T for any K), on the upper triangle and mirrored;
K = P H^T S^-1 by the 2 x 2 Cholesky factor of S (no explicit inverse). The outputs are
scattered back into the system's own state order as they are written (no copies outside).
Every buffer is preallocated; the loops are explicit.
"""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def block_structure(Phis, Qds, dynamic):
    """Whether every segment's Phi has the constants' rows [0, I] and Qd is zero on the
    constants' rows and columns (``dynamic`` (nz,) bool); and which constants some Phi's
    dynamic rows read (moved (nz,) bool, False on the dynamic states)."""
    n_seg, nz, _ = Phis.shape
    moved = np.zeros(nz, dtype=np.bool_)
    for s in range(n_seg):
        for a in range(nz):
            for b in range(nz):
                phi = Phis[s, a, b]
                if dynamic[a]:
                    if not dynamic[b] and phi != 0.0:
                        moved[b] = True
                    if not dynamic[b] and Qds[s, a, b] != 0.0:
                        return False, moved
                else:
                    if phi != (1.0 if a == b else 0.0) or Qds[s, a, b] != 0.0:
                        return False, moved
    return True, moved


@njit(cache=True)
def _gather_segment(Phi, Qd, perm, nd, ng, F, G, Q):
    """F (nd, nd), Gam (nd, ng) and Qd_dd (nd, nd) of one segment in the kernel's order."""
    for i in range(nd):
        pi = perm[i]
        for p in range(nd):
            F[i, p] = Phi[pi, perm[p]]
            Q[i, p] = Qd[pi, perm[p]]
        for m in range(ng):
            G[i, m] = Phi[pi, perm[nd + m]]


@njit(cache=True)
def _predict(P, F, G, Q, nd, ng, X, Y):
    """P <- Phi P Phi^T + Qd by blocks (module docstring), in place; X (nd, nd), Y (nd, nc) work."""
    nz = P.shape[0]
    nc = nz - nd
    for i in range(nd):
        for b in range(nd):
            X[i, b] = 0.0
        for c in range(nc):
            Y[i, c] = 0.0
        for p in range(nd):
            f = F[i, p]
            for b in range(nd):
                X[i, b] += f * P[p, b]
            for c in range(nc):
                Y[i, c] += f * P[p, nd + c]
        for m in range(ng):
            g = G[i, m]
            row = nd + m
            for b in range(nd):
                X[i, b] += g * P[row, b]          # P_cd = P_dc^T
            for c in range(nc):
                Y[i, c] += g * P[row, nd + c]
    for i in range(nd):
        for b in range(i, nd):
            s1 = 0.0
            s2 = 0.0
            for p in range(nd):
                s1 += X[i, p] * F[b, p]
                s2 += X[b, p] * F[i, p]
            for m in range(ng):
                s1 += Y[i, m] * G[b, m]
                s2 += Y[b, m] * G[i, m]
            v = 0.5 * ((s1 + Q[i, b]) + (s2 + Q[b, i]))
            P[i, b] = v
            P[b, i] = v
    for i in range(nd):
        for c in range(nc):
            P[i, nd + c] = Y[i, c]
            P[nd + c, i] = Y[i, c]


@njit(cache=True)
def _joseph(P, h, cols, r, HP, Kt, KS, S):
    """One 2-component update of P (kernel order) in place, Joseph form expanded (module
    docstring); h (2, nh) the values of H on its columns ``cols``, r the noise variance.
    Leaves HP (2, nz), Kt = K^T (2, nz), KS = (K S)^T (2, nz) and S (2, 2) filled."""
    nz = P.shape[0]
    nh = cols.size
    for q in range(2):
        for b in range(nz):
            HP[q, b] = 0.0
        for a in range(nh):
            v = h[q, a]
            if v != 0.0:
                row = cols[a]
                for b in range(nz):
                    HP[q, b] += v * P[row, b]
    for q in range(2):
        for s in range(2):
            acc = 0.0
            for a in range(nh):
                acc += HP[q, cols[a]] * h[s, a]
            S[q, s] = acc
    S[0, 0] += r
    S[1, 1] += r
    off = 0.5 * (S[0, 1] + S[1, 0])
    S[0, 1] = off
    S[1, 0] = off
    # K^T = S^-1 H P by the Cholesky factor L = [[l00, 0], [l10, l11]] of S
    if not (S[0, 0] > 0.0 and S[0, 0] * S[1, 1] - S[0, 1] * S[1, 0] > 0.0):
        raise ValueError("covariance_pass: an innovation covariance S is not positive definite "
                         "(a measurement without noise of states without uncertainty)")
    l00 = np.sqrt(S[0, 0])
    l10 = S[1, 0] / l00
    l11 = np.sqrt(S[1, 1] - l10 * l10)
    for b in range(nz):
        u0 = HP[0, b] / l00
        u1 = (HP[1, b] - l10 * u0) / l11
        w1 = u1 / l11
        Kt[0, b] = (u0 - l10 * w1) / l00
        Kt[1, b] = w1
    for b in range(nz):
        KS[0, b] = Kt[0, b] * S[0, 0] + Kt[1, b] * S[1, 0]
        KS[1, b] = Kt[0, b] * S[0, 1] + Kt[1, b] * S[1, 1]
    for a in range(nz):
        ka0, ka1 = Kt[0, a], Kt[1, a]
        ha0, ha1 = HP[0, a], HP[1, a]
        sa0, sa1 = KS[0, a], KS[1, a]
        for b in range(a, nz):
            v = (P[a, b] - (ka0 * HP[0, b] + ka1 * HP[1, b]) - (Kt[0, b] * ha0 + Kt[1, b] * ha1)
                 + (sa0 * Kt[0, b] + sa1 * Kt[1, b]))
            P[a, b] = v
            P[b, a] = v


@njit(cache=True)
def covariance_kernel(P0, Phis, Qds, seg, perm, nd, ng, active, Hc, hcol, R, n, keep, Pp, Pf, diag, Pdx,
                      K_out, S_out):
    """The covariance pass (module docstring).

    P0 (nz, nz), Phis, Qds (n_seg, nz, nz) in the system's order, seg (n_t - 1,) the segment of
    each step; perm (nz,) the kernel's order (the first ``nd`` dynamic, dx first; then the ``ng``
    constants that the transition moves, then the rest); active (ns, n_t) bool; Hc (ns, n_t, 2,
    nh) the values of H on the kernel-order columns hcol (ns, nh); R (ns,) the streams'
    variances. Outputs, in the system's order: Pp, Pf (n_t, nz, nz) when keep, diag (n_t, nz),
    Pdx (n_t, n, n), K_out (ns, n_t, nz, 2), S_out (ns, n_t, 2, 2)."""
    nz = P0.shape[0]
    nc = nz - nd
    ns, n_t = active.shape
    P = np.empty((nz, nz))
    for a in range(nz):
        for b in range(nz):
            P[a, b] = P0[perm[a], perm[b]]
    F = np.zeros((nd, nd))
    G = np.zeros((nd, max(ng, 1)))
    Q = np.zeros((nd, nd))
    X = np.empty((nd, nd))
    Y = np.empty((nd, max(nc, 1)))
    HP = np.empty((2, nz))
    Kt = np.empty((2, nz))
    KS = np.empty((2, nz))
    S = np.empty((2, 2))
    last = -1
    for k in range(n_t):
        if k > 0:
            s = seg[k - 1]
            if s != last:
                _gather_segment(Phis[s], Qds[s], perm, nd, ng, F, G, Q)
                last = s
            _predict(P, F, G, Q, nd, ng, X, Y)
        if keep:
            for a in range(nz):
                for b in range(nz):
                    Pp[k, perm[a], perm[b]] = P[a, b]
        for j in range(ns):
            if active[j, k]:
                _joseph(P, Hc[j, k], hcol[j], R[j], HP, Kt, KS, S)
                for a in range(nz):
                    K_out[j, k, perm[a], 0] = Kt[0, a]
                    K_out[j, k, perm[a], 1] = Kt[1, a]
                for q in range(2):
                    for c in range(2):
                        S_out[j, k, q, c] = S[q, c]
        if keep:
            for a in range(nz):
                for b in range(nz):
                    Pf[k, perm[a], perm[b]] = P[a, b]
        for a in range(nz):
            diag[k, perm[a]] = P[a, a]
        for a in range(n):
            for b in range(n):
                Pdx[k, a, b] = P[a, b]


@njit(cache=True)
def _segment_rows(Phis, perm, nd, src):
    """W (n_seg, nd, na): per segment the rows of Phi for the dynamic states on the states
    ``src`` (na,) they read."""
    n_seg = Phis.shape[0]
    W = np.empty((n_seg, nd, src.size))
    for s in range(n_seg):
        for i in range(nd):
            for a in range(src.size):
                W[s, i, a] = Phis[s, perm[i], src[a]]
    return W


@njit(cache=True)
def _member_predict(W, src, perm, nd, xin, xout, t):
    """One member's prediction: xout[dynamic] = W xin[src] (W (nd, na); xin and xout (nz,),
    may be the same array; the constants of xout are left as they are); t (nd,) work."""
    for i in range(nd):
        acc = 0.0
        for a in range(src.size):
            acc += W[i, a] * xin[src[a]]
        t[i] = acc
    for i in range(nd):
        xout[perm[i]] = t[i]


@njit(cache=True)
def estimate_kernel(Phis, seg, perm, nd, ng, active, Hc, hcol, K, Z, xf, innov):
    """Members' estimates (open loop): x_k = Phi x_(k-1), then x += K (z - H x) for each active
    stream, one member after the other (its outputs are written in order). Phis (n_seg, nz,
    nz), seg (n_t - 1,); perm, nd, ng as :func:`covariance_kernel` (the prediction moves only
    the dynamic states, from the dynamic and the first ng constant ones); active (ns, n_t);
    Hc (ns, n_t, 2, nh) on the system-order columns hcol (ns, nh); K (ns, n_t, nz, 2); Z (ns,
    m, n_t, 2) the measurements. Outputs: xf (m, n_t, nz), innov (ns, m, n_t, 2)."""
    ns, m, n_t, _ = Z.shape
    nz = Phis.shape[1]
    nh = hcol.shape[1]
    src = perm[:nd + ng].copy()     # the states the prediction reads
    W = _segment_rows(Phis, perm, nd, src)
    x = np.zeros(nz)
    t = np.empty(nd)
    for r in range(m):
        for b in range(nz):
            x[b] = 0.0
        for k in range(n_t):
            if k > 0:
                _member_predict(W[seg[k - 1]], src, perm, nd, x, x, t)
            for j in range(ns):
                if active[j, k]:
                    nu0 = Z[j, r, k, 0]
                    nu1 = Z[j, r, k, 1]
                    for a in range(nh):
                        xa = x[hcol[j, a]]
                        nu0 -= Hc[j, k, 0, a] * xa
                        nu1 -= Hc[j, k, 1, a] * xa
                    innov[j, r, k, 0] = nu0
                    innov[j, r, k, 1] = nu1
                    for b in range(nz):
                        x[b] += K[j, k, b, 0] * nu0 + K[j, k, b, 1] * nu1
            for b in range(nz):
                xf[r, k, b] = x[b]


@njit(cache=True)
def predict_kernel(Phis, seg, perm, nd, ng, xf, xp):
    """The predictions xp (m, n_t, nz) the filter made from its estimates xf (m, n_t, nz): 0
    at t_0, then Phi xf of the step before, by the arithmetic of :func:`estimate_kernel` (the
    same bits)."""
    m, n_t, nz = xf.shape
    src = perm[:nd + ng].copy()
    W = _segment_rows(Phis, perm, nd, src)
    t = np.empty(nd)
    for r in range(m):
        for b in range(nz):
            xp[r, 0, b] = 0.0
        for k in range(1, n_t):
            for b in range(nz):
                xp[r, k, b] = xf[r, k - 1, b]
            _member_predict(W[seg[k - 1]], src, perm, nd, xf[r, k - 1], xp[r, k], t)
