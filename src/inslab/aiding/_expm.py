"""The matrix exponential of a stack of small matrices at once (the filter's discretisation,
:func:`inslab.aiding.system._discretise`: one exponential per 10 s segment, thousands per
flight).

Scaling and squaring with the [13/13] Padé approximant (Higham 2005, "The scaling and squaring
method for the matrix exponential revisited", the algorithm of ``scipy.linalg.expm`` for a
1-norm above theta_13): each matrix is scaled by 2^-s with s the least integer >= 0 such that
its 1-norm is at most theta_13 = 5.37, the approximant R = (V - U)^-1 (V + U) is formed, and R
is squared s times. NumPy's stacked ``matmul`` and ``linalg.solve`` do the work for every
matrix in one call each (no Python loop over the matrices); matrices that repeat bit for bit
(parked segments of a flight) are exponentiated once.
"""
from __future__ import annotations

import numpy as np

#: the [13/13] Padé coefficients b_0 .. b_13, divided by b_0 (so V = I + ...: e^0 is I exactly)
_B = tuple(b / 64764752532480000.0 for b in (
    64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0, 129060195264000.0,
    10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0, 40840800.0, 960960.0, 16380.0, 182.0, 1.0))
#: the largest 1-norm for which the [13/13] approximant reaches double precision (Higham 2005)
THETA_13 = 5.371920351148152


def _expm_pade13(A: np.ndarray) -> np.ndarray:
    """e^A of a stack (n, m, m) by scaling and squaring with the [13/13] Padé approximant."""
    n, m, _ = A.shape
    norm = np.max(np.sum(np.abs(A), axis=1), axis=1)                  # the 1-norm of each matrix
    with np.errstate(divide="ignore"):
        s = np.maximum(0, np.ceil(np.log2(norm / THETA_13))).astype(np.int64)
    s[~np.isfinite(norm)] = 0
    A = A * np.ldexp(1.0, -s)[:, None, None]
    eye = np.eye(m)
    A2 = A @ A
    A4 = A2 @ A2
    A6 = A4 @ A2
    b = _B
    U = A @ (A6 @ (b[13] * A6 + b[11] * A4 + b[9] * A2) + b[7] * A6 + b[5] * A4 + b[3] * A2 + b[1] * eye)
    V = A6 @ (b[12] * A6 + b[10] * A4 + b[8] * A2) + b[6] * A6 + b[4] * A4 + b[2] * A2 + b[0] * eye
    X = np.linalg.solve(V - U, V + U)
    for k in range(int(s.max(initial=0))):
        on = s > k
        X[on] = X[on] @ X[on]
    return X


def expm_stack(A: np.ndarray) -> np.ndarray:
    """e^A of every matrix of the stack A (n, m, m) [dimensionless: A is the generator times the
    step]; matrices equal bit for bit are computed once."""
    A = np.asarray(A, dtype=float)
    if A.ndim != 3 or A.shape[1] != A.shape[2]:
        raise ValueError(f"expm_stack: a stack of square matrices (n, m, m) expected, got shape {A.shape}")
    if A.shape[0] == 0:
        return np.empty_like(A)
    flat = np.ascontiguousarray(A).reshape(A.shape[0], -1)
    uniq, first, inverse = np.unique(flat.view(np.dtype((np.void, flat.dtype.itemsize * flat.shape[1]))).ravel(),
                                     return_index=True, return_inverse=True)
    if uniq.size == A.shape[0]:
        return _expm_pade13(A)
    return _expm_pade13(A[first])[inverse.ravel()]
