"""The result of a covariance analysis: the 2-sigma envelopes, the budget, its files and figure."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from inslab.errors import ErrorFactors
from inslab.scenario import Scenario
from inslab.errormodel.covariance_sources import COLUMNS, VarianceTable, constant_sources


class Deferred:
    """A value computed on first use: ``Deferred(f).value()`` is ``f()`` (called once),
    ``Deferred(other, key).value()`` is ``other.value()[key]``."""

    def __init__(self, source, key=None):
        self._source, self._key = source, key
        self._done, self._value = False, None

    def value(self):
        if not self._done:
            v = self._source.value() if isinstance(self._source, Deferred) else self._source()
            self._value = v if self._key is None else v[self._key]
            self._done = True
        return self._value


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
        (not computed). Parked ("expm"), this, :attr:`dx_covariance` and :attr:`start_cross`
        are computed on first use (one more run of the recursion that gave the variances).
    noise_covariance : dict of str to numpy.ndarray
        Per noise kind (and ``"initial"``), the (n_out, n, n) covariance of dx it causes
        (moving method only; empty for "expm": :attr:`dx_covariance` has both).
    output_rows : numpy.ndarray
        (n_out, len(ROWS), n) the rows H(t) that give :data:`ROWS` (their units) from dx at
        the output times (parked: a read-only broadcast of the constant rows)
        (:func:`output_matrix`), for combinations of rows the columns do not
        hold (:meth:`row_variance`).
    dx_covariance : dict of str to numpy.ndarray
        As :attr:`noise_covariance`, for both methods (the parked one from the recursion of
        :mod:`.covariance_parked`, on first use).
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
    # sensitivity, start_cross and dx_covariance (the properties below) may be given as a
    # Deferred: computed on first use (the parked method; the variances do not need them)
    _sensitivity: object = field(repr=False, default=None)
    noise_covariance: dict = field(repr=False, default_factory=dict)
    alignment: object = field(repr=False, default=None)
    output_rows: np.ndarray = field(repr=False, default=None)
    _start_cross: object = field(repr=False, default_factory=dict)
    _dx_covariance: object = field(repr=False, default_factory=dict)

    def _resolved(self, name: str):
        v = getattr(self, name)
        if isinstance(v, Deferred):
            v = v.value()
            setattr(self, name, v)
        return v

    @property
    def sensitivity(self) -> np.ndarray:
        return self._resolved("_sensitivity")

    @property
    def start_cross(self) -> dict:
        return self._resolved("_start_cross")

    @property
    def dx_covariance(self) -> dict:
        return self._resolved("_dx_covariance")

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
