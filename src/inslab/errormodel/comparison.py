"""Direct modelling vs the linear error equations vs the closed forms, on one scenario.

:func:`compare` runs the three on the same scenario (the same output times) and returns a
:class:`Comparison`; :meth:`Comparison.write` saves ``compare.csv``, ``compare.json`` and
``plots/compare_<name>.png``.
"""
from __future__ import annotations

import json
import math
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from inslab.scenario import Scenario

#: the compared quantities
QUANTITIES = ("err_north_m", "err_east_m", "err_vn_mps", "err_ve_mps", "err_track_arcmin",
              "alpha_x_arcmin", "alpha_y_arcmin", "alpha_z_arcmin")
METHODS = ("direct", "linear", "closed")

_LABELS = {
    "err_north_m": "north position error", "err_east_m": "east position error",
    "err_vn_mps": "north velocity error", "err_ve_mps": "east velocity error",
    "err_track_arcmin": "track angle error", "alpha_x_arcmin": "platform angle alpha_x",
    "alpha_y_arcmin": "platform angle alpha_y", "alpha_z_arcmin": "platform angle alpha_z",
}


def unit_of(name: str) -> str:
    """The unit of a column from its name's suffix."""
    for suf, unit in (("_mps", "m/s"), ("_arcmin", "arcmin"), ("_m", "m"), ("_s", "s")):
        if name.endswith(suf):
            return unit
    return ""


@dataclass
class Comparison:
    """The three solutions of one scenario.

    Attributes
    ----------
    scenario : Scenario
    columns : dict of str to numpy.ndarray
        ``t_s`` and ``<name>.direct``, ``<name>.linear``, ``<name>.closed`` for each of
        :data:`QUANTITIES` (``.closed`` is NaN where there is no closed form).
    closed_kind : str or None
        The kind of closed form used (None: none applies).
    info : dict
        Notes (linear method, closed-form assumptions).
    """

    scenario: Scenario
    columns: dict
    closed_kind: str | None = None
    info: dict = field(default_factory=dict)

    def metrics(self) -> dict:
        """``{quantity: {"linear": r, "closed": r}}`` with r = max|method - direct| /
        max|direct| (NaN when there is no closed form or the direct peak is zero)."""
        out = {}
        for q in QUANTITIES:
            d = self.columns[f"{q}.direct"]
            peak = float(np.max(np.abs(d))) if d.size else 0.0
            row = {}
            for m in ("linear", "closed"):
                v = self.columns[f"{q}.{m}"]
                if peak == 0.0 or not np.all(np.isfinite(v)):
                    row[m] = float("nan")
                else:
                    row[m] = float(np.max(np.abs(v - d)) / peak)
            out[q] = row
        return out

    def write(self, outdir) -> list[Path]:
        """Write ``compare.csv``, ``compare.json`` and ``plots/compare_<name>.png`` into
        ``outdir`` (each file atomically: a temporary file in the same folder, then
        ``os.replace``). Returns the paths written."""
        outdir = Path(outdir)
        outdir.mkdir(parents=True, exist_ok=True)
        written = []
        names = ["t_s"] + [f"{q}.{m}" for q in QUANTITIES for m in METHODS]
        data = np.column_stack([np.asarray(self.columns[n], dtype=float) for n in names])
        import io

        buf = io.StringIO()
        np.savetxt(buf, data, delimiter=",", header=",".join(names), comments="", fmt="%.10g")
        written.append(_atomic_write_text(outdir / "compare.csv", buf.getvalue()))
        summary = {
            "closed_kind": self.closed_kind,
            "metrics": _json_safe(self.metrics()),
            "metric": "max|method - direct| / max|direct| over the run",
            "peaks_direct": {q: float(np.max(np.abs(self.columns[f"{q}.direct"]))) for q in QUANTITIES},
            "units": {q: unit_of(q) for q in QUANTITIES},
            "info": _json_safe(self.info),
            "scenario": _json_safe(self.scenario.to_dict()),
        }
        written.append(_atomic_write_text(outdir / "compare.json", json.dumps(summary, indent=2, allow_nan=False)))
        plots = outdir / "plots"
        plots.mkdir(exist_ok=True)
        for q in QUANTITIES:
            written.append(self._plot(q, plots / f"compare_{q}.png"))
        return written

    def _plot(self, q: str, path: Path) -> Path:
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        t = np.asarray(self.columns["t_s"]) / 3600.0
        unit = unit_of(q)
        fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(8, 6),
                                       gridspec_kw={"height_ratios": [2, 1]})
        d = self.columns[f"{q}.direct"]
        ax1.plot(t, d, label="direct", lw=1.6)
        ax1.plot(t, self.columns[f"{q}.linear"], "--", label="linear", lw=1.2)
        c = self.columns[f"{q}.closed"]
        has_closed = np.any(np.isfinite(c))
        if has_closed:
            ax1.plot(t, c, ":", label=f"closed ({self.closed_kind})", lw=1.2)
        ax1.set_ylabel(f"{_LABELS.get(q, q)} [{unit}]")
        ax1.legend(loc="best")
        ax1.grid(True, alpha=0.3)
        ax2.plot(t, self.columns[f"{q}.linear"] - d, label="linear - direct")
        if has_closed:
            ax2.plot(t, c - d, label="closed - direct")
        ax2.set_ylabel(f"difference [{unit}]")
        ax2.set_xlabel("t [h]")
        ax2.legend(loc="best")
        ax2.grid(True, alpha=0.3)
        fig.tight_layout()
        fd, tmp = tempfile.mkstemp(suffix=".png", prefix=".tmp_", dir=path.parent)
        os.close(fd)
        try:
            fig.savefig(tmp, dpi=110, format="png")
            os.chmod(tmp, _file_mode())
            os.replace(tmp, path)
        finally:
            plt.close(fig)
            if os.path.exists(tmp):
                os.unlink(tmp)
        return path


def _json_safe(x):
    if isinstance(x, dict):
        return {str(k): _json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_json_safe(v) for v in x]
    if isinstance(x, (np.floating, float)):
        v = float(x)
        return v if math.isfinite(v) else None
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.ndarray):
        return _json_safe(x.tolist())
    return x


def _file_mode() -> int:
    """The mode of a new ordinary file under the current umask (mkstemp makes 0600)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def _atomic_write_text(path: Path, text: str) -> Path:
    fd, tmp = tempfile.mkstemp(prefix=".tmp_", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(text)
        os.chmod(tmp, _file_mode())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def compare(scenario, *, kind: str = "auto", linear_method: str = "auto") -> Comparison:
    """Run direct modelling, the linear error equations and (where one applies) a closed
    form on the same scenario.

    Parameters
    ----------
    scenario : Scenario, dict, str or Path
        Anything :func:`inslab.simulation.simulate` accepts.
    kind : str
        Closed-form kind of the system's closed forms (orthodromic
        :func:`inslab.errormodel.closed_forms.closed_form`, geographic
        :func:`inslab.errormodel.geographic_closed_forms.closed_form`).
    linear_method : str
        ``method`` of :func:`inslab.errormodel.linear.solve_linear`.

    The linear and closed-form models are those of the scenario's system (the registry
    :data:`inslab.errormodel.models.LINEAR_MODELS`); for either ``[model] platform`` (the
    linear equations linearise the small-angle and the exact platform alike; ``info["note"]``
    says so when the platform is exact).

    Returns
    -------
    Comparison
    """
    from inslab.errormodel.models import linear_model, solve_linear
    from inslab.simulation import simulate

    res = simulate(scenario)
    sc = res.scenario
    t = np.asarray(res.t_s)
    try:
        model = linear_model(sc)
    except ValueError as exc:
        # a system registered without a linear error model: only the direct run
        nan = np.full(t.shape, np.nan)
        cols = {"t_s": t}
        for q in QUANTITIES:
            cols[f"{q}.direct"] = np.asarray(res[q], dtype=float)
            cols[f"{q}.linear"] = nan
            cols[f"{q}.closed"] = nan
        return Comparison(sc, cols, None, {"linear_method": None, "note": f"{exc}; only the direct run is given"})
    lin = solve_linear(sc, method=linear_method)
    cf = model.closed_form(sc, kind)
    if len(lin.t_s) != len(t) or not np.allclose(lin.t_s, t):
        raise RuntimeError("compare: the linear solution's output times differ from the direct run's")
    cols = {"t_s": t}
    for q in QUANTITIES:
        cols[f"{q}.direct"] = np.asarray(res[q], dtype=float)
        cols[f"{q}.linear"] = np.asarray(lin[q], dtype=float)
        cols[f"{q}.closed"] = np.asarray(cf[q], dtype=float) if cf is not None else np.full(t.shape, np.nan)
    info = {"linear_method": lin.method, "system": sc.system.kind, "linear_model": model.module.__name__,
            "platform": sc.model.platform}
    if sc.model.platform != "small_angle":
        info["note"] = (f"model.platform = {sc.model.platform!r}: the linear and closed-form solutions are "
                        "the first-order error equations, the linearisation of both platform models (they "
                        "agree with the exact platform to first order in the angles); the direct run uses "
                        "the exact platform, so their difference is second order")
    if cf is not None:
        info["closed_assumptions"] = cf.assumptions
        info["closed_params"] = cf.params
    return Comparison(sc, cols, None if cf is None else cf.kind, info)
