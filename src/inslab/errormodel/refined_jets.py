"""Jets: truncated multivariate power series in the error factors (the refined model's
arithmetic), and the rotation matrix and vector of a jet-valued rotation [rad]."""
from __future__ import annotations

import numpy as np

from inslab.errors import FACTOR_OFFSET


_O = FACTOR_OFFSET


# -- truncated power series ------------------------------------------------------------------
class Jet:
    """A truncated power series c0 + c1 s + ... + cN s^N in one parameter s.

    Coefficients are floats or NumPy arrays (they broadcast). The arithmetic is exact up to
    s^N: products and quotients drop the higher powers. Supports +, -, *, / with numbers,
    arrays and jets of the same order, and :func:`_sqrt`.
    """

    __slots__ = ("c",)
    __array_ufunc__ = None  # numpy arrays defer to Jet's reflected operators

    def __init__(self, c):
        self.c = list(c)

    @property
    def order(self) -> int:
        return len(self.c) - 1

    def _lift(self, o):
        if isinstance(o, Jet):
            return o.c
        return [o] + [0.0] * self.order

    def __add__(self, o):
        b = self._lift(o)
        return Jet([x + y for x, y in zip(self.c, b)])

    __radd__ = __add__

    def __sub__(self, o):
        b = self._lift(o)
        return Jet([x - y for x, y in zip(self.c, b)])

    def __rsub__(self, o):
        b = self._lift(o)
        return Jet([y - x for x, y in zip(self.c, b)])

    def __neg__(self):
        return Jet([-x for x in self.c])

    def __mul__(self, o):
        if not isinstance(o, Jet):
            return Jet([x * o for x in self.c])
        a, b = self.c, o.c
        n = len(a)
        return Jet([sum(a[i] * b[k - i] for i in range(k + 1)) for k in range(n)])

    __rmul__ = __mul__

    def inv(self):
        b = self.c
        r = [1.0 / b[0]]
        for k in range(1, len(b)):
            r.append(-sum(b[j] * r[k - j] for j in range(1, k + 1)) * r[0])
        return Jet(r)

    def __truediv__(self, o):
        if not isinstance(o, Jet):
            return Jet([x / o for x in self.c])
        return self * o.inv()

    def __rtruediv__(self, o):
        return self.inv() * o


def _sqrt(x):
    if not isinstance(x, Jet):
        return np.sqrt(x)
    b = x.c
    r0 = np.sqrt(b[0])
    r = [r0]
    for k in range(1, len(b)):
        r.append((b[k] - sum(r[j] * r[k - j] for j in range(1, k))) / (2.0 * r0))
    return Jet(r)


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _rotation_coefficients(beta, exact):
    """(cos th, sin th / th, (1 - cos th) / th^2, c(th)) of th = |beta| (see the module doc).

    exact False (jets): their Taylor series in th^2 to the order that can matter in a product
    truncated at s^2 (th^2 is O(s^2)); exact True: the functions, with small-angle guards."""
    th2 = _dot(beta, beta)
    if not exact:
        return 1.0 - 0.5 * th2, 1.0 - th2 / 6.0, 0.5 - th2 / 24.0, 1.0 / 12.0 + th2 / 720.0
    th2 = np.asarray(th2, dtype=float)
    th = np.sqrt(th2)
    small = th < 1e-4
    ths = np.where(small, 1.0, th)
    cs = np.cos(th)
    a = np.where(small, 1.0 - th2 / 6.0, np.sin(ths) / ths)
    b = np.where(small, 0.5 - th2 / 24.0, (1.0 - np.cos(ths)) / (ths * ths))
    c = np.where(small, 1.0 / 12.0 + th2 / 720.0,
                 (1.0 - 0.5 * ths / np.tan(0.5 * np.minimum(ths, 6.0))) / (ths * ths))
    return cs, a, b, c


def _rotate(beta, v, coef):
    """C v with C = exp(-[beta x]): v cos th - (sin th / th) beta x v + ((1 - cos th)/th^2) beta (beta . v)."""
    cs, a, b, _ = coef
    bxv = _cross(beta, v)
    bv = _dot(beta, v)
    return tuple(v[i] * cs - a * bxv[i] + b * beta[i] * bv for i in range(3))


def rotation_matrix(beta) -> np.ndarray:
    """C = exp(-[beta x]) for beta of shape (..., 3) (Rodrigues)."""
    beta = np.asarray(beta, dtype=float)
    b = tuple(beta[..., i] for i in range(3))
    coef = _rotation_coefficients(b, True)
    cols = []
    for j in range(3):
        e = tuple(np.full(beta.shape[:-1], 1.0 if i == j else 0.0) for i in range(3))
        cols.append(np.stack(_rotate(b, e, coef), -1))
    return np.stack(cols, -1)


def rotation_vector(C) -> np.ndarray:
    """beta with C = exp(-[beta x]) (the inverse of :func:`rotation_matrix`), C (..., 3, 3)."""
    C = np.asarray(C, dtype=float)
    s = 0.5 * np.stack([C[..., 2, 1] - C[..., 1, 2], C[..., 0, 2] - C[..., 2, 0],
                        C[..., 1, 0] - C[..., 0, 1]], -1)      # sin th k', C = exp([th k' x])
    cth = 0.5 * (np.trace(C, axis1=-2, axis2=-1) - 1.0)
    sn = np.linalg.norm(s, axis=-1)
    th = np.arctan2(sn, cth)
    f = np.where(sn < 1e-12, 1.0, th / np.where(sn < 1e-12, 1.0, sn))
    return -s * f[..., None]
