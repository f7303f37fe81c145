"""The filter's covariance pass as a numba kernel, using the state's block structure; its
reference is :func:`inslab.aiding.filter.covariance_pass_numpy`, the plain dense formulas
(tests/test_aiding_filter.py holds them equal).

The states come ordered [dynamic (dx, shaping); constant (factors, Doppler scale)], where the
transition is Phi = [[Phi_dd, Gam], [0, I]] and Qd lives on the dynamic block:

    X = Phi_dd P_dd + Gam P_cd,   P_dc+ = Phi_dd P_dc + Gam P_cc,
    P_dd+ = X Phi_dd^T + P_dc+ Gam^T + Qd_dd,   P_cc+ = P_cc.

The update is the Joseph form expanded, P+ = P - K H P - (K H P)^T + K S K^T (equal to
(I - K H) P (I - K H)^T + K R K^T for any K); the 2 x 2 innovation covariance is solved by
numpy.linalg.solve (LAPACK through numba), no explicit inverse.
"""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def covariance_kernel(P0, Phis, Qds, seg, active, H, R, n, nd, keep, Pp, Pf, diag, Pdx, K_out, S_out):
    """P0 (nz, nz); Phis, Qds (n_seg, nz, nz) with seg (n_t - 1,) the segment of each step;
    the first ``nd`` states dynamic, the rest constant; active (ns, n_t) bool, H (ns, n_t, 2,
    nz), R (ns,) variances of the streams; outputs: Pp, Pf (n_t or 1, nz, nz) when keep, diag
    (n_t, nz), Pdx (n_t, n, n), K_out (ns, n_t, nz, 2), S_out (ns, n_t, 2, 2)."""
    nz = P0.shape[0]
    ns, n_t = active.shape
    P = P0.copy()
    for k in range(n_t):
        if k > 0:
            Phi = Phis[seg[k - 1]]
            Pdd = np.ascontiguousarray(P[:nd, :nd])
            Pdc = np.ascontiguousarray(P[:nd, nd:])
            Pcd = np.ascontiguousarray(P[nd:, :nd])
            Pcc = np.ascontiguousarray(P[nd:, nd:])
            Fdd = np.ascontiguousarray(Phi[:nd, :nd])
            Gam = np.ascontiguousarray(Phi[:nd, nd:])
            X = Fdd @ Pdd + Gam @ Pcd
            Ydc = Fdd @ Pdc + Gam @ Pcc
            Ndd = X @ Fdd.T + Ydc @ Gam.T + Qds[seg[k - 1]][:nd, :nd]
            P[:nd, :nd] = 0.5 * (Ndd + Ndd.T)
            P[:nd, nd:] = Ydc
            P[nd:, :nd] = Ydc.T
        if keep:
            Pp[k] = P
        for j in range(ns):
            if active[j, k]:
                Hk = np.ascontiguousarray(H[j, k])
                HP = Hk @ P
                S = HP @ Hk.T
                S[0, 0] += R[j]
                S[1, 1] += R[j]
                S = 0.5 * (S + S.T)
                K = np.linalg.solve(S, HP).T
                KHP = K @ HP
                P = P - KHP - KHP.T + K @ S @ K.T
                P = 0.5 * (P + P.T)
                K_out[j, k] = K
                S_out[j, k] = S
        if keep:
            Pf[k] = P
        for i in range(nz):
            diag[k, i] = P[i, i]
        Pdx[k] = P[:n, :n]


@njit(cache=True)
def estimate_kernel(Phis, seg, active, H, K, Z, xp, xf, innov):
    """Members' estimates: x_k = Phi x_(k-1), then x += K (z - H x) for each active stream;
    Phis (n_seg, nz, nz), seg (n_t - 1,); active (ns, n_t); H (ns, n_t, 2, nz); K (ns, n_t,
    nz, 2); Z (ns, m, n_t, 2) the measurements; outputs xp, xf (m, n_t, nz), innov (ns, m,
    n_t, 2)."""
    ns, m, n_t, _ = Z.shape
    nz = Phis.shape[1]
    x = np.zeros((m, nz))
    for k in range(n_t):
        if k > 0:
            x = x @ Phis[seg[k - 1]].T
        xp[:, k] = x
        for j in range(ns):
            if active[j, k]:
                Hk = np.ascontiguousarray(H[j, k])
                nu = np.ascontiguousarray(Z[j, :, k]) - x @ Hk.T
                innov[j, :, k] = nu
                x = x + nu @ np.ascontiguousarray(K[j, k]).T
        xf[:, k] = x
