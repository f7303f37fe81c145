"""Covariance analysis of the linear error model: the 2-sigma envelope of every error column
and each error source's share of it, without Monte Carlo.

The linear error equations of the scenario's system (the registry
:data:`inslab.errormodel.models.LINEAR_MODELS`: orthodromic, :mod:`.linear`, state dx of 8:
dV_xi, dV_eta, alpha, beta; geographic, :mod:`.geographic_linear`, 7: dphi, dlambda, dv_E,
dv_N, alpha)

    dx' = F(t) dx + B(t) e + (noise inputs),   dx(0) = G e,   y = H(t) dx

are augmented with

- the 26 random constants e (:mod:`inslab.errors` layout, e ~ N(0, diag sigma^2), e' = 0):
  their effect is the sensitivity S(t) = d dx / d e (8 x 26), S' = F S + B, S(0) = G, and
  the covariance S diag(sigma^2) S^T;
- the random sensor errors of ``scenario.noise`` (:mod:`inslab.noise`), one group of states
  per kind: white rate / acceleration noise (angle and velocity random walk) entering the
  gyro-drift and accelerometer-bias columns of B directly; a first-order Gauss-Markov state
  per axis (s' = -s/T + w, PSD 2 sigma^2/T, s(0) ~ N(0, sigma^2)); a rate random walk state
  per axis (r' = w, PSD K^2, r(0) = 0).

The kinds are independent of each other and of the constants, so the covariance of dx is the
sum of one covariance per source, and the variance of each output column splits exactly into
the sources' shares (the error budget).

With ``[alignment]`` (docs/alignment.md, "Alignment covariance and the hand-off") the alignment
is analysed first (:mod:`inslab.alignment.covariance`) and navigation starts from the joint
state at its end (:func:`aligned_start`, a :class:`CovarianceStart`): G's platform-angle rows
are the alignment's sensitivity, each noise group's initial covariance is the joint one of
(dx, its shaping states, and for double gyrocompassing with ``compensate_drift`` three constant
states holding the subtracted east-drift estimate), and B becomes B (I + C) for the
compensation. ``initial_covariance`` adds a source ``"initial"``: a given covariance of dx(0).

Discretisation: parked (F, B constant), exactly on the output interval: the matrix exponential
of F with B appended, and Van Loan's exponential of [[-A, G Q G^T], [0, A^T]] dt for each noise
group (one expm per output interval), then every output time from powers of the transition by
repeated doubling (no step loop). Moving: along the reference trajectory of the direct run
(the same truth), the sensitivity and the covariance ODE P' = A P + P A^T + G Q G^T by the
classical RK4 method with steps of up to 10 s, the reference sampled at the steps' ends and
middles (:func:`propagate_moving`, a numba kernel;
:func:`propagate_moving_numpy` is its plain twin).
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from numba import njit
from scipy.linalg import expm

from inslab.errormodel import linear as L
from inslab.errormodel import models as M
from inslab.errors import FACTOR_OFFSET, FACTORS, N_ERROR_PARAMS, ErrorFactors
from inslab.motion import plan_motion
from inslab.scenario import NoiseSettings, Scenario

#: the error columns (those of the direct run), in order
COLUMNS = M.COLUMNS
#: derived rows whose variance the result also has (not written to covariance.csv): the
#: heading error of the requirements study [arcmin] (orthodromic err_track + alpha_z,
#: geographic alpha_z)
DERIVED = M.DERIVED
ROWS = M.ROWS
N_COL = len(ROWS)
RAD2ARCMIN = L.RAD2ARCMIN

#: largest RK4 step of the moving propagation [s] (the reference is sampled at half of it)
MAX_INTERVAL = 10.0
#: the covariance step is at most this fraction of the shortest correlation time
CORRELATION_STEP_FRACTION = 0.1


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


@dataclass
class CovarianceResult(VarianceTable):
    """The covariance analysis of a scenario.

    Attributes
    ----------
    scenario : Scenario
    sigmas : ErrorFactors
        The 1-sigma values of the random constants [SI] (with ``[alignment]`` the ``tilt`` and
        ``azimuth`` ones are zero: the alignment leaves the platform angles).
    t_s : numpy.ndarray
        (n_out,) the direct run's output times [s].
    variance : dict of str to dict of str to numpy.ndarray
        ``variance[source][column]`` (n_out,): the variance of an error column (:data:`ROWS`)
        due to one source, in the column's unit squared. Sources: factor keys of the constants with a
        non-zero sigma (``"gyro_drift"``, ...), then the active noise kinds (``"gyro_arw"``,
        ``"gyro_bias_instability"``, ``"gyro_rrw"``, ``"accel_vrw"``,
        ``"accel_bias_instability"``), then ``"initial"`` (``initial_covariance``).
    method : str
        "expm" (parked: exact on the output interval) or "rk4" (along the reference).
    sensitivity : numpy.ndarray
        (n_out, n, 26) S = d dx / d e at the output times, n the size of the system model's
        dx (8 orthodromic, 7 geographic); the columns of constants with a zero sigma are zero
        (not computed).
    noise_covariance : dict of str to numpy.ndarray
        Per noise kind (and ``"initial"``), the (n_out, n, n) covariance of dx it causes
        (moving method only; empty for "expm": :attr:`dx_covariance` has both).
    output_rows : numpy.ndarray
        (n_out, len(ROWS), n) the rows H(t) that give :data:`ROWS` (their units) from dx at
        the output times (:func:`output_matrix`), for combinations of rows the columns do not
        hold (:meth:`row_variance`).
    dx_covariance : dict of str to numpy.ndarray
        As :attr:`noise_covariance`, for both methods (the parked one from the powers of the
        transition).
    start_cross : dict of str to numpy.ndarray
        Per noise group, the (n_out, n, n) cross-covariance Cov(dx(t), dx(0)) = [Phi(t, 0)
        P0] of its joint state (dx, shaping and constant states) restricted to dx (zero without
        an initial covariance: the noise has not acted at t = 0): what Var(r(t) dx(t) - r0
        dx(0)) needs (:meth:`row_variance` with ``start_rows``).
    alignment : AlignmentCovariance or None
        With ``[alignment]``: the alignment's part (:class:`inslab.alignment.covariance.
        AlignmentCovariance`: its 2-sigma series ``t_s``, ``two_sigma(column)``, the parking
        heading's ``heading_two_sigma_arcmin`` and each source's share); the navigation's t = 0
        is the end of the alignment. None without.
    """

    scenario: Scenario
    sigmas: ErrorFactors
    t_s: np.ndarray
    variance: dict
    method: str
    sensitivity: np.ndarray = field(repr=False, default=None)
    noise_covariance: dict = field(repr=False, default_factory=dict)
    alignment: object = field(repr=False, default=None)
    output_rows: np.ndarray = field(repr=False, default=None)
    start_cross: dict = field(repr=False, default_factory=dict)
    dx_covariance: dict = field(repr=False, default_factory=dict)

    def row_sensitivity(self, rows, start_rows=None) -> np.ndarray:
        """(n_out, r, 26): d(rows(t) dx(t) - start_rows dx(0)) / d e of the random constants, for
        rows (n_out, r, n) or (r, n) on dx and optional start_rows (r, n) applied to dx(0)
        (the columns of constants with a zero sigma are zero, as :attr:`sensitivity`)."""
        R = np.broadcast_to(np.asarray(rows, dtype=float), (self.t_s.size,) + np.shape(rows)[-2:])
        out = np.einsum("trm,tmk->trk", R, self.sensitivity)
        if start_rows is not None:
            out = out - (np.asarray(start_rows, dtype=float) @ self.sensitivity[0])[None]
        return out

    def row_variance(self, rows, start_rows=None) -> dict:
        """Per source, the variance (n_out, r) of each combination rows(t) dx(t) (rows (n_out,
        r, n) or (r, n), the units they give), minus start_rows dx(0) when given (r, n):
        Var(a(t) - a0) = Var a(t) + Var a0 - 2 Cov(a(t), a0), the noise groups' cross term
        from :attr:`start_cross`. Sources as :attr:`variance`."""
        R = np.broadcast_to(np.asarray(rows, dtype=float), (self.t_s.size,) + np.shape(rows)[-2:])
        out = {}
        sig = self.sigmas.packed()
        HS = self.row_sensitivity(R, start_rows)
        for key, idx in constant_sources(self.sigmas).items():
            out[key] = np.sum((HS[:, :, idx] * sig[idx]) ** 2, axis=2)
        for name, P in self.dx_covariance.items():
            v = np.einsum("tri,tij,trj->tr", R, P, R)
            if start_rows is not None:
                R0 = np.asarray(start_rows, dtype=float)
                v = v + np.einsum("ri,ij,rj->r", R0, P[0], R0)[None]
                v = v - 2.0 * np.einsum("tri,tij,rj->tr", R, self.start_cross[name], R0)
            out[name] = np.clip(v, 0.0, None)
        return out

    def columns(self) -> dict[str, np.ndarray]:
        """``covariance.csv``: t_s, then ``<column>.std`` and ``<column>.two_sigma``."""
        return self.sigma_columns(COLUMNS)

    def budget_columns(self) -> dict[str, np.ndarray]:
        """``budget.csv``: t_s, then ``<column>.<source>`` = the source's share of the
        column's variance (0..1; the shares of a column add up to 1)."""
        out = {"t_s": self.t_s}
        for c in COLUMNS:
            for s in self.sources:
                out[f"{c}.{s}"] = self.share(s, c)
        return out

    def write(self, outdir) -> dict:
        """Write covariance.csv, budget.csv and plots/ (envelopes, budget) into ``outdir``; with
        an alignment also alignment_covariance.csv and plots/alignment_envelopes.png."""
        from pathlib import Path

        from inslab import io

        outdir = Path(outdir)
        paths = {"covariance": outdir / "covariance.csv", "budget": outdir / "budget.csv"}
        io.write_csv(paths["covariance"], self.columns())
        io.write_csv(paths["budget"], self.budget_columns())
        paths["plots"] = self.plot(outdir / "plots")
        if self.alignment is not None:
            paths["alignment"] = io.write_csv(outdir / "alignment_covariance.csv", self.alignment.columns())
            paths["alignment_plot"] = self.alignment.plot(outdir / "plots" / "alignment_envelopes.png")
        return paths

    def plot(self, outdir=None):
        """2-sigma envelopes of every column and the stacked budget (each source's share of
        the variance over time); PNGs into ``outdir`` when given. Returns the file paths
        (or the figures when ``outdir`` is None)."""
        return plot_covariance(self, outdir)


# -- plots -------------------------------------------------------------------------------------
#: panels of the envelope figure: title, columns, unit
ENVELOPE_PANELS = (
    ("position", ("err_north_m", "err_east_m"), "m"),
    ("velocity", ("err_vn_mps", "err_ve_mps"), "m/s"),
    ("platform angles", ("alpha_x_arcmin", "alpha_y_arcmin", "alpha_z_arcmin"), "arcmin"),
    ("track and coordinates", ("err_track_arcmin", "err_lat_arcmin", "err_lon_arcmin"), "arcmin"),
)
#: columns of the stacked budget figure
BUDGET_COLUMNS = ("err_north_m", "err_east_m", "err_vn_mps", "alpha_x_arcmin", "alpha_y_arcmin",
                  "alpha_z_arcmin")


def plot_covariance(res: "CovarianceResult", outdir=None):
    """Two figures: ``envelopes.png`` (+-2 sigma of the error columns against time) and
    ``budget.png`` (stacked shares of the sources in the variance of the main columns)."""
    from pathlib import Path

    from inslab.plot import _subplots, time_axis

    to_file = outdir is not None
    t, tlabel = time_axis(res.t_s)
    fig1, axes = _subplots(to_file, 2, 2, figsize=(11, 7), layout="constrained")
    for ax, (title, cols, unit) in zip(axes.ravel(), ENVELOPE_PANELS):
        for i, c in enumerate(cols):
            s2 = res.two_sigma(c)
            ax.plot(t, s2, color=f"C{i}", label=c)
            ax.plot(t, -s2, color=f"C{i}")
        ax.set_title(f"2σ envelope: {title}")
        ax.set_xlabel(tlabel)
        ax.set_ylabel(f"±2σ [{unit}]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    fig2, axes2 = _subplots(to_file, 2, 3, figsize=(13, 7), layout="constrained", sharex=True)
    src = res.sources
    for ax, c in zip(axes2.ravel(), BUDGET_COLUMNS):
        if src:
            ax.stackplot(t, *[res.share(s, c) for s in src], labels=src,
                         colors=[f"C{i % 10}" for i in range(len(src))])
        ax.set_title(c, fontsize=9)
        ax.set_ylim(0.0, 1.0)
        ax.set_xlabel(tlabel)
        ax.set_ylabel("share of the variance")
    if src:
        axes2.ravel()[0].legend(fontsize=7, loc="upper right")
    fig2.suptitle("error budget: each source's share of the variance")
    if not to_file:
        return [fig1, fig2]
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    paths = [outdir / "envelopes.png", outdir / "budget.png"]
    from inslab.io import save_figure

    for f, pth in zip((fig1, fig2), paths):
        save_figure(f, pth)
    return paths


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


def _parked(scenario: Scenario, sigmas: ErrorFactors, t_out: np.ndarray, model: M.LinearModel,
            start: "CovarianceStart", extras: dict | None = None):
    ref0 = model.reference_initial(scenario)
    Fm, Bm, G = model.F(ref0), start.input_matrix(model.B(ref0)), start.initial_matrix(model.initial_matrix(ref0))
    Hc = model.output_rows(ref0)
    dt = scenario.run.output_interval
    n = t_out.size
    m = model.n_state
    # constants: [dx; e]' = [[F, B], [0, 0]] [dx; e] -> one exponential
    A = np.zeros((m + N_ERROR_PARAMS, m + N_ERROR_PARAMS))
    A[:m, :m] = Fm
    A[:m, m:] = Bm
    E = expm(A * dt)
    Phi, Gam = E[:m, :m], E[:m, m:]
    W = _powers_apply(Hc, Phi, n)                    # H Phi^j
    # S_j = Phi^j G + sum_(i<j) Phi^i Gamma  ->  H S_j
    HS = _rows_times(W, G)
    HS[1:] += np.cumsum(_rows_times(W[:-1], Gam), axis=0)
    variance = _constant_variance(HS, sigmas)
    for grp in start.groups:
        Az, Qc = grp.continuous(Fm)
        Phz, Qd = van_loan(Az, Qc, dt)
        Hz = np.zeros((N_COL, grp.nz))
        Hz[:, :m] = Hc
        v = _series_variance(_powers_apply(Hz, Phz, n), grp.initial(), Qd)
        variance[grp.name] = {c: v[:, i] for i, c in enumerate(ROWS)}
        if extras is not None:
            # the full dx covariance and Cov(dx(t), dx(0)) = [Phi^j P0] on dx
            Wm = _powers_apply(np.eye(grp.nz)[:m], Phz, n)          # (n, m, nz): the dx rows of Phi^j
            P0 = grp.initial()
            X = _rows_times(Wm, _psd_factor(P0))
            P = np.einsum("tik,tjk->tij", X, X)
            Xq = _rows_times(Wm[:-1], _psd_factor(Qd))
            P[1:] += np.cumsum(np.einsum("tik,tjk->tij", Xq, Xq), axis=0)
            extras.setdefault("noise_covariance", {})[grp.name] = 0.5 * (P + P.transpose(0, 2, 1))
            extras.setdefault("cross", {})[grp.name] = _rows_times(Wm, P0[:, :m])
    # S at the output times (for the API)
    Pw = _powers_apply(np.eye(m), Phi, n)
    S = _rows_times(Pw, G)
    S[1:] += np.cumsum(_rows_times(Pw[:-1], Gam), axis=0)
    S[:, :, sigmas.packed() == 0.0] = 0.0   # as the moving method: only the random constants
    if extras is not None:
        extras["rows"] = np.broadcast_to(Hc, (n,) + Hc.shape).copy()
    return variance, S, {}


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
        v = np.einsum("tci,tij,tcj->tc", Hc, P, Hc)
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
        if not np.any(P0):
            out[grp.name] = res
            continue
        st_rows, st_lam, _ = grp.states()
        lam = np.asarray(st_lam, dtype=float)[:, None]
        rows = list(st_rows)

        def deriv(Fm, Y):
            d = np.empty_like(Y)
            d[:m] = Fm @ Y[:m]
            if rows:
                np.add.at(d, rows, Y[m:])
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


def aligned_start(scenario: Scenario, sigmas: ErrorFactors, model: M.LinearModel):
    """The alignment covariance of ``scenario`` (its ``[alignment]``) and the navigation start
    it hands over: (:class:`inslab.alignment.covariance.AlignmentCovariance`,
    :class:`CovarianceStart`).

    - constants: G's platform-angle rows are the alignment's sensitivity of alpha at its end;
    - double gyrocompassing with ``compensate_drift``: the navigation's gyro drift is
      d - d_E (sin chi, -cos chi, 0) (platform axes, chi the start track): C = -east d(d_E)/de
      for the constants; for each noise group three constant states (one per gyro axis,
      entering the gyro rows) holding -d_E east;
    - noise: each group's initial covariance is the joint one at the alignment's end: the
      platform-angle rows, the shaping states continuing (the same processes), the constant
      states, with every cross-covariance.
    """
    from inslab.alignment.covariance import alignment_covariance

    from inslab.alignment.run import platform_track

    # the alignment levels and gyrocompasses in the axes the platform holds (geographic: east, north)
    acov = alignment_covariance(scenario.replace(start=replace(scenario.start, track=platform_track(scenario))), sigmas)
    comp = acov.double and bool(getattr(scenario.alignment, "compensate_drift", True))
    rows, n = model.gyro_rows, model.n_state
    drift = None
    if comp:
        o = FACTOR_OFFSET["gyro_drift"]
        drift = np.zeros((N_ERROR_PARAMS, N_ERROR_PARAMS))
        drift[o:o + 3] = -np.outer(acov.east, acov.sensitivity[3])
    groups = []
    for grp in noise_groups(scenario.noise, model):
        g = replace(grp, const_rows=tuple(rows) if comp else ())
        ns = g.n_shaping
        J = np.zeros((g.nz, 4 + ns))          # the group's state from the alignment's end state
        J[list(rows), [0, 1, 2]] = 1.0
        J[n:n + ns, 4:] = np.eye(ns)
        if comp:
            J[n + ns:, 3] = -acov.east
        groups.append(replace(g, P0=J @ acov.end_covariance[grp.name] @ J.T))
    return acov, CovarianceStart(tuple(groups), acov.sensitivity[:3].copy(), drift, tuple(rows))


def _initial_covariance(P, model: M.LinearModel) -> np.ndarray | None:
    """``initial_covariance`` checked: an (n x n) finite symmetric positive semi-definite
    matrix (tolerances relative to sqrt(P_ii P_jj): the entries have mixed units)."""
    if P is None:
        return None
    n = model.n_state
    what = f"an ({n} x {n}) covariance of the navigation's initial error state dx(0) = ({', '.join(model.state)})"
    try:
        P = np.array(P, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"initial_covariance: expected {what}, got {type(P).__name__}") from None
    if P.shape != (n, n):
        raise ValueError(f"initial_covariance: expected {what}, got shape {P.shape}")
    if not np.all(np.isfinite(P)):
        raise ValueError(f"initial_covariance: expected {what} with finite entries")
    d = np.diag(P).copy()
    if np.any(d < 0.0):
        raise ValueError(f"initial_covariance: expected {what}: positive semi-definite, but the variance of "
                         f"{model.state[int(np.argmin(d))]} is negative ({d.min():g})")
    s = np.sqrt(d)
    scale = np.outer(s, s)
    if np.any(np.abs(P - P.T) > 1e-10 * scale + 1e-300):
        i, j = np.unravel_index(np.argmax(np.abs(P - P.T) - 1e-10 * scale), P.shape)
        raise ValueError(f"initial_covariance: expected {what}: symmetric, but entry [{i}, {j}] = {P[i, j]:g} "
                         f"and [{j}, {i}] = {P[j, i]:g}")
    on = s > 0.0
    if np.any(P[~on] != 0.0) or np.any(P[:, ~on] != 0.0):
        raise ValueError(f"initial_covariance: expected {what}: positive semi-definite, but a state with zero "
                         "variance has a non-zero covariance")
    w = np.linalg.eigvalsh(P[np.ix_(on, on)] / scale[np.ix_(on, on)]) if on.any() else np.zeros(1)
    if w.min() < -1e-9:
        raise ValueError(f"initial_covariance: expected {what}: positive semi-definite, but its correlation "
                         f"matrix has the eigenvalue {w.min():.3g}")
    return 0.5 * (P + P.T)


# -- the API -----------------------------------------------------------------------------------
def covariance(scenario, sigmas: ErrorFactors | None = None, *, method: str = "auto",
               reference=None, max_interval: float = MAX_INTERVAL, initial_covariance=None) -> CovarianceResult:
    """The covariance analysis of a scenario: the 1-sigma and 2-sigma of every error column of
    the direct run at its output times, and each source's share of the variance.

    Parameters
    ----------
    scenario : Scenario, dict, str or Path
        Anything :func:`inslab.load_scenario` accepts; its ``noise`` gives the random sensor
        errors, its ``errors`` only shift the mean (they do not change the covariance of the
        linear model). With ``[alignment]`` the analysis covers the alignment
        (:mod:`inslab.alignment.covariance`) and navigation starts from the joint state at its
        end (:func:`aligned_start`; the ``tilt`` and ``azimuth`` sigmas are then not used:
        the platform angles are what the alignment leaves).
    sigmas : ErrorFactors, optional
        1-sigma of the random constants [SI] (a ``--sigma-file``); default: none.
    method : {"auto", "expm", "rk4"}
        "expm" (parked only): exact on the output interval; "rk4": along the reference
        trajectory; "auto": expm when parked, else rk4.
    reference : Reference or GeoReference, optional
        A reference trajectory to reuse (``rk4``; the system model's ``reference_trajectory``:
        :func:`.linear.reference_trajectory`, :func:`.geographic_linear.reference_trajectory`).
    max_interval : float
        Largest RK4 step of the ``rk4`` propagation [s] (:func:`covariance_grid`).
    initial_covariance : array_like (n, n), optional
        A covariance of the navigation's initial error state dx(0) (the system model's state,
        n = 8 orthodromic, 7 geographic; SI): any symmetric positive semi-definite matrix, a
        source of its own, ``"initial"``, independent of the constants and the noise.

    Returns
    -------
    CovarianceResult
    """
    if not isinstance(scenario, Scenario):
        from inslab.config import load_scenario

        scenario = load_scenario(scenario)
    if sigmas is None:
        sigmas = ErrorFactors()
    model = M.linear_model(scenario)
    P_init = _initial_covariance(initial_covariance, model)
    plan = plan_motion(scenario)
    if scenario.run.duration is None:
        scenario = scenario.replace(run=replace(scenario.run, duration=plan.duration))
    aligned = None
    nav = scenario
    if scenario.alignment is not None:
        # the platform angles at t = 0 are what the alignment leaves (their sigmas are not used)
        sigmas = replace(sigmas, tilt=(0.0, 0.0), azimuth=0.0)
        aligned, start = aligned_start(scenario, sigmas, model)
        nav = scenario.replace(alignment=None)
    else:
        start = CovarianceStart(tuple(noise_groups(scenario.noise, model)))
    if P_init is not None:
        start = replace(start, groups=start.groups + (
            NoiseGroup("initial", (), False, (), (), (), model.n_state, P0=P_init),))
    t_out = L._output_grid(nav, plan)
    parked = L._is_parked(plan)
    if method == "auto":
        method = "expm" if parked else "rk4"
    extras: dict = {}
    if method == "expm":
        if not parked:
            raise ValueError("covariance: method 'expm' needs a parked scenario (constant F)")
        variance, S, ncov = _parked(nav, sigmas, t_out, model, start, extras)
    elif method == "rk4":
        variance, S, ncov = _moving(nav, sigmas, t_out, reference, max_interval, model, start, extras)
    else:
        raise ValueError(f"covariance: unknown method {method!r}; expected auto, expm or rk4")
    return CovarianceResult(scenario, sigmas, t_out, variance, method, S, ncov, aligned,
                            extras["rows"], extras.get("cross", {}), extras.get("noise_covariance", ncov))
