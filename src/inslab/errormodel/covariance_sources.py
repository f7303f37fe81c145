"""The sources of a covariance budget: the output rows, the noise groups of a scenario (which
state rows each noise kind drives), the constant factors, and the per-source variance table."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from inslab.errormodel import linear as L
from inslab.errormodel import models as M
from inslab.errors import FACTOR_OFFSET, FACTORS, ErrorFactors
from inslab.scenario import NoiseSettings


#: the error columns (those of the direct run), in order
COLUMNS = M.COLUMNS
#: derived rows whose variance the result also has (not written to covariance.csv): the
#: heading error of the requirements study [arcmin] (orthodromic err_track + alpha_z,
#: geographic alpha_z)
DERIVED = M.DERIVED
ROWS = M.ROWS
N_COL = len(ROWS)
RAD2ARCMIN = L.RAD2ARCMIN


# -- output rows -----------------------------------------------------------------------------
def output_matrix(ref) -> np.ndarray:
    """The rows (S + (11, n)) that give the error columns (:data:`ROWS`, their units) from dx
    of the reference's model (an orthodromic :class:`.linear.Reference` or a geographic
    :class:`.geographic_linear.GeoReference`)."""
    model = M.GEOGRAPHIC if hasattr(ref, "f") else M.ORTHODROMIC
    return model.output_rows(ref)


# -- the noise groups ------------------------------------------------------------------------
@dataclass(frozen=True)
class NoiseGroup:
    """One noise kind (or another source of random initial errors) as linear-model inputs.

    name: the source name (:data:`inslab.noise.KINDS`, or ``"initial"``); rows: the dx rows
    the axes enter (the model's ``gyro_rows``, ``accel_rows``: orthodromic gyro x, y, z ->
    alpha rows 2, 3, 4, accel x, y -> dV rows 0, 1; geographic alpha rows 4, 5, 6 and dv_E,
    dv_N rows 2, 3); shaping: False for white noise (q is its PSD on the rows directly), True
    for a state per axis with s' = lam s + w, PSD(w) = q; p0: initial variance of the shaping
    states; n: the size of dx. const_rows: the dx rows entered by further constant states
    (s' = 0), one per row, after the shaping states (the drift correction an alignment hands
    over, :mod:`inslab.alignment.covariance`); P0: the full initial covariance (nz x nz) of
    (dx, shaping states, constant states), or None for the stationary start diag(0, p0, 0).
    """

    name: str
    rows: tuple
    shaping: bool
    lam: tuple
    q: tuple
    p0: tuple
    n: int = 8
    const_rows: tuple = ()
    P0: np.ndarray | None = field(default=None, compare=False, repr=False)

    @property
    def n_shaping(self) -> int:
        """The number of shaping states (one per axis, or none for white noise)."""
        return len(self.rows) if self.shaping else 0

    @property
    def nz(self) -> int:
        return self.n + self.n_shaping + len(self.const_rows)

    def states(self) -> tuple[tuple, tuple, tuple]:
        """(dx rows, rates lam [1/s], intensities q) of the states after dx: the shaping
        states, then the constant ones."""
        k = self.n_shaping
        c = len(self.const_rows)
        return (tuple(self.rows[:k]) + tuple(self.const_rows), tuple(self.lam[:k]) + (0.0,) * c,
                tuple(self.q[:k]) + (0.0,) * c)

    def white(self) -> tuple[tuple, tuple]:
        """(dx rows, PSD) of the white inputs (empty for a group with shaping states)."""
        return ((), ()) if self.shaping else (tuple(self.rows), tuple(self.q))

    def continuous(self, Fm: np.ndarray):
        """A (nz x nz) with the constant F, and the noise intensity G Q G^T (nz x nz)."""
        nz, n = self.nz, self.n
        A = np.zeros((nz, nz))
        A[:n, :n] = Fm
        Qc = np.zeros((nz, nz))
        for i, (r, lam, q) in enumerate(zip(*self.states())):
            A[r, n + i] = 1.0
            A[n + i, n + i] = lam
            Qc[n + i, n + i] = q
        for r, q in zip(*self.white()):
            Qc[r, r] += q
        return A, Qc

    def initial(self) -> np.ndarray:
        """The initial covariance (nz x nz): ``P0``, or diag(0, p0, 0)."""
        if self.P0 is not None:
            return np.array(self.P0, dtype=float)
        P0 = np.zeros((self.nz, self.nz))
        for i in range(self.n_shaping):
            P0[self.n + i, self.n + i] = self.p0[i]
        return P0


def noise_groups(noise: NoiseSettings, model: M.LinearModel = M.ORTHODROMIC) -> list[NoiseGroup]:
    """The active noise kinds of ``noise`` as :class:`NoiseGroup` for the linear ``model``
    (kinds with all axes zero are left out; a zero axis of an active kind has a zero
    intensity)."""
    g = model.gyro_rows
    a = model.accel_rows
    n = model.n_state
    out = []
    if any(noise.gyro_arw):
        out.append(NoiseGroup("gyro_arw", g, False, (0.0,) * 3, tuple(x * x for x in noise.gyro_arw), (0.0,) * 3, n))
    if any(noise.gyro_bias_instability):
        s, T = noise.gyro_bias_instability, noise.gyro_correlation_time
        out.append(NoiseGroup("gyro_bias_instability", g, True, tuple(-1.0 / t for t in T),
                              tuple(2.0 * x * x / t for x, t in zip(s, T)), tuple(x * x for x in s), n))
    if any(noise.gyro_rrw):
        out.append(NoiseGroup("gyro_rrw", g, True, (0.0,) * 3, tuple(x * x for x in noise.gyro_rrw), (0.0,) * 3, n))
    if any(noise.accel_vrw):
        out.append(NoiseGroup("accel_vrw", a, False, (0.0,) * 2, tuple(x * x for x in noise.accel_vrw), (0.0,) * 2, n))
    if any(noise.accel_bias_instability):
        s, T = noise.accel_bias_instability, noise.accel_correlation_time
        out.append(NoiseGroup("accel_bias_instability", a, True, tuple(-1.0 / t for t in T),
                              tuple(2.0 * x * x / t for x, t in zip(s, T)), tuple(x * x for x in s), n))
    return out


def constant_sources(sigmas: ErrorFactors) -> dict[str, np.ndarray]:
    """Factor key -> the packed indices of its components with a non-zero sigma."""
    sig = sigmas.packed()
    out = {}
    for key, info in FACTORS.items():
        idx = np.arange(FACTOR_OFFSET[key], FACTOR_OFFSET[key] + info.size)
        idx = idx[sig[idx] != 0.0]
        if idx.size:
            out[key] = idx
    return out


# -- the result ------------------------------------------------------------------------------
class VarianceTable:
    """Sums and shares of per-source variances: ``variance[source][column]`` (n_out,) on the
    times ``t_s`` (:class:`CovarianceResult`, :class:`inslab.alignment.covariance.AlignmentCovariance`)."""

    variance: dict
    t_s: np.ndarray

    @property
    def sources(self) -> list[str]:
        return list(self.variance)

    def total_variance(self, column: str) -> np.ndarray:
        """Variance of one column over all sources (n_out,)."""
        return sum((v[column] for v in self.variance.values()), np.zeros(self.t_s.size))

    def std(self, column: str) -> np.ndarray:
        """1-sigma of a column (n_out,), the column's unit."""
        return np.sqrt(self.total_variance(column))

    def two_sigma(self, column: str) -> np.ndarray:
        return 2.0 * self.std(column)

    def share(self, source: str, column: str) -> np.ndarray:
        """The fraction (0..1) of a column's variance due to ``source`` (0 where it is 0)."""
        tot = self.total_variance(column)
        v = self.variance[source][column]
        return np.divide(v, tot, out=np.zeros_like(v), where=tot > 0)

    def sigma_columns(self, columns) -> dict[str, np.ndarray]:
        """t_s, then ``<column>.std`` and ``<column>.two_sigma`` of each of ``columns``."""
        out = {"t_s": self.t_s}
        for c in columns:
            s = self.std(c)
            out[f"{c}.std"] = s
            out[f"{c}.two_sigma"] = 2.0 * s
        return out


def _constant_variance(HS: np.ndarray, sigmas: ErrorFactors, rows: tuple = ROWS) -> dict:
    """Per factor key, the variance of every row: sum over its components of
    (H S e_i sigma_i)^2, from HS (n_out, len(rows), 26)."""
    variance = {}
    sig = sigmas.packed()
    for key, idx in constant_sources(sigmas).items():
        v = np.sum((HS[:, :, idx] * sig[idx]) ** 2, axis=2)
        variance[key] = {c: v[:, i] for i, c in enumerate(rows)}
    return variance


# -- where navigation starts -------------------------------------------------------------------
@dataclass(frozen=True)
class CovarianceStart:
    """What the navigation covariance starts from.

    groups : tuple of NoiseGroup
        The noise groups with their initial covariances (the stationary start of
        :func:`noise_groups`, or the joint state an alignment hands over) and, with
        ``initial_covariance``, the source ``"initial"``.
    alpha : (3, 26) or None
        d(platform angles at t = 0) / d e [rad per SI unit of each packed factor] (an
        alignment's end): replaces the rows ``rows`` of G.
    drift : (26, 26) or None
        C: the navigation runs on the factors (I + C) e (first order): the double-
        gyrocompassing drift compensation, B (I + C).
    rows : tuple of int
        The platform-angle rows of dx (the model's ``gyro_rows``).
    """

    groups: tuple = ()
    alpha: np.ndarray | None = field(default=None, repr=False)
    drift: np.ndarray | None = field(default=None, repr=False)
    rows: tuple = ()

    def initial_matrix(self, G: np.ndarray) -> np.ndarray:
        """G (n x 26) with the platform-angle rows of the alignment."""
        if self.alpha is None:
            return G
        G = np.array(G, dtype=float)
        G[..., list(self.rows), :] = self.alpha
        return G

    def input_matrix(self, Bm: np.ndarray) -> np.ndarray:
        """B (... x n x 26) times (I + C)."""
        return Bm if self.drift is None else Bm + Bm @ self.drift
