"""Propagation helpers shared by the covariance of navigation and of alignment: matrix powers
applied to row blocks, Van Loan's discretisation of a white-noise input, the variance of a
sampled series, the solution of x' = F x + g by one matrix exponential (F constant) or by RK4
(F sampled) -- plain NumPy/SciPy, no model, any state size."""
from __future__ import annotations

import numpy as np
from scipy.linalg import expm



# -- propagation: parked -----------------------------------------------------------------------
def _powers_apply(H0: np.ndarray, Phi: np.ndarray, n: int) -> np.ndarray:
    """W[j] = H0 Phi^j for j = 0..n-1 (n, r, m) by repeated doubling: log2(n) products, each
    one matrix product of the stacked rows."""
    r, m = H0.shape
    W = np.empty((n, r, m))
    W[0] = H0
    have = 1
    P = Phi.copy()
    while have < n:
        k = min(have, n - have)
        W[have:have + k] = (W[:k].reshape(k * r, m) @ P).reshape(k, r, m)
        have += k
        if have < n:
            P = P @ P
    return W


def _rows_times(W: np.ndarray, M: np.ndarray) -> np.ndarray:
    """W (n, r, m) @ M (m, k) as one matrix product -> (n, r, k)."""
    n, r, m = W.shape
    return (W.reshape(n * r, m) @ M).reshape(n, r, M.shape[1])


def van_loan(A: np.ndarray, Qc: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Phi = e^(A dt) and Qd = int_0^dt e^(A s) Qc e^(A^T s) ds by Van Loan's method (1978):
    the exponential of [[-A, Qc], [0, A^T]] dt is [[., Phi^-1 Qd], [0, Phi^T]]."""
    n = A.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = -A
    M[:n, n:] = Qc
    M[n:, n:] = A.T
    E = expm(M * dt)
    Phi = E[n:, n:].T
    Qd = Phi @ E[:n, n:]
    return Phi, 0.5 * (Qd + Qd.T)


def _psd_factor(P: np.ndarray) -> np.ndarray:
    """L with L L^T = P for a symmetric positive semi-definite P (eigen-decomposition)."""
    w, V = np.linalg.eigh(0.5 * (P + P.T))
    return V * np.sqrt(np.clip(w, 0.0, None))


def _series_variance(W: np.ndarray, P0: np.ndarray, Qd: np.ndarray) -> np.ndarray:
    """The variances (n, r) of the rows H at n equal steps of a time-invariant linear system:
    var_j = diag(H Phi^j P0 Phi^jT H^T + sum_(i<j) H Phi^i Qd Phi^iT H^T), from W[j] = H Phi^j
    (n, r, m) (:func:`_powers_apply`), P0 the initial covariance and Qd the discrete noise
    covariance of one step (m x m)."""
    v = np.sum(_rows_times(W, _psd_factor(P0)) ** 2, axis=2)
    inc = np.sum(_rows_times(W[:-1], _psd_factor(Qd)) ** 2, axis=2)
    v[1:] += np.cumsum(inc, axis=0)
    return v


# -- the mean: x' = F x + g ------------------------------------------------------------------
def propagate_constant(Fm: np.ndarray, g: np.ndarray, x0: np.ndarray, dt: float, n: int) -> np.ndarray:
    """x at 0, dt, ..., (n-1) dt of x' = F x + g (F, g constant): one matrix exponential of the
    augmented matrix [F g; 0 0] dt, then repeated matrix-vector products."""
    m = Fm.shape[0]
    A = np.zeros((m + 1, m + 1))
    A[:m, :m] = Fm
    A[:m, m] = g
    Phi = expm(A * dt)
    P, q = Phi[:m, :m], Phi[:m, m]
    x = np.empty((n, m))
    x[0] = x0
    for k in range(1, n):
        x[k] = P @ x[k - 1] + q
    return x


def propagate_rk4(Fs: np.ndarray, gs: np.ndarray, x0: np.ndarray, dt: float,
                  Fs_left: np.ndarray | None = None, gs_left: np.ndarray | None = None) -> np.ndarray:
    """x at the reference samples of x' = F(t) x + g(t) by the classical RK4 method with the
    step of the samples; F, g at the half steps are the means of their neighbours. ``Fs``,
    ``gs`` are the right limits at the samples, ``Fs_left``, ``gs_left`` the left limits (used
    at the end of each step, so that a jump on a sample is not smeared over a step)."""
    n, m = Fs.shape[0], Fs.shape[1]
    if Fs_left is None:
        Fs_left, gs_left = Fs, gs
    x = np.empty((n, m))
    x[0] = x0
    xk = np.array(x0, dtype=float)
    for k in range(n - 1):
        F0, F1 = Fs[k], Fs_left[k + 1]
        g0, g1 = gs[k], gs_left[k + 1]
        Fh = 0.5 * (F0 + F1)
        gh = 0.5 * (g0 + g1)
        k1 = F0 @ xk + g0
        k2 = Fh @ (xk + 0.5 * dt * k1) + gh
        k3 = Fh @ (xk + 0.5 * dt * k2) + gh
        k4 = F1 @ (xk + dt * k3) + g1
        xk = xk + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        x[k + 1] = xk
    return x
