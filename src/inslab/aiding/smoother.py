"""The Rauch-Tung-Striebel fixed-interval smoother over an open-loop filter run (docs/aiding.md).

Backwards from the last time, with the filter's P_k (after the updates), the prediction
P_(k+1|k) = Phi_k P_k Phi_k^T + Qd_k and the transition Phi_k:

    C_k = P_k Phi_k^T P_(k+1|k)^-1              (scipy.linalg.cho_factor / cho_solve),
    x^s_k = x_k + C_k (x^s_(k+1) - x_(k+1|k)),
    P^s_k = P_k + C_k (P^s_(k+1) - P_(k+1|k)) C_k^T.

A singular P_(k+1|k) (a state with no uncertainty left, e.g. a factor with a zero prior) is
solved in the least-squares sense (numpy.linalg.lstsq), which is the limit of the same formula.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import LinAlgError, cho_factor, cho_solve


@dataclass
class Smoothed:
    """x (m, n_t, nz) the smoothed estimates of members; P (n_t, nz, nz) their covariance."""

    x: np.ndarray
    P: np.ndarray


def _gain(Pf: np.ndarray, Phi: np.ndarray, Pp_next: np.ndarray) -> np.ndarray:
    B = Phi @ Pf  # = (P_k Phi^T)^T
    try:
        return cho_solve(cho_factor(Pp_next), B).T
    except LinAlgError:
        return np.linalg.lstsq(Pp_next, B, rcond=None)[0].T


def smooth(track, cov, est) -> Smoothed:
    """The RTS smoother of an open-loop filter run: ``cov`` a
    :class:`~inslab.aiding.filter.FilterCovariance` with ``keep=True``, ``est`` its
    :class:`~inslab.aiding.filter.Estimates` (``x_post``, ``x_pred``)."""
    if cov.P_post is None:
        raise ValueError("smooth: the filter's covariance pass must keep its covariances (keep=True)")
    Pf, Pp = cov.P_post, cov.P_pred
    n_t = Pf.shape[0]
    xs = np.array(est.x_post, dtype=float)
    Ps = np.array(Pf, dtype=float)
    for k in range(n_t - 2, -1, -1):
        Ck = _gain(Pf[k], track.Phi[k], Pp[k + 1])
        xs[:, k] = est.x_post[:, k] + (xs[:, k + 1] - est.x_pred[:, k + 1]) @ Ck.T
        P = Pf[k] + Ck @ (Ps[k + 1] - Pp[k + 1]) @ Ck.T
        Ps[k] = 0.5 * (P + P.T)
    return Smoothed(xs, Ps)
