"""Plots of the direct simulation: position, velocity and platform-angle errors against time.

Figures written to files are bare :class:`matplotlib.figure.Figure` objects (rendered by Agg,
no pyplot); without an output folder they are pyplot figures that can be shown. Time is in
hours (minutes for runs shorter than two hours), every axis has its unit.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np


def _plt():
    import matplotlib.pyplot as plt

    return plt


def _subplots(to_file: bool, *args, **kw):
    """A figure and its axes. For files only, a bare :class:`matplotlib.figure.Figure`
    (no pyplot, no GUI backend, faster start); otherwise pyplot's, so that it can be shown."""
    if to_file:
        from matplotlib.figure import Figure

        fig = Figure(figsize=kw.pop("figsize", None), layout=kw.pop("layout", None))
        return fig, fig.subplots(*args, **kw)
    return _plt().subplots(*args, **kw)


def time_axis(t_s):
    """Time values and label in a unit that suits the run length."""
    t_s = np.asarray(t_s)
    span = t_s[-1] - t_s[0] if t_s.size else 0.0
    if span >= 2 * 3600:
        return t_s / 3600.0, "time [h]"
    if span >= 120:
        return t_s / 60.0, "time [min]"
    return t_s, "time [s]"


PANELS = {
    "position": ("Position errors", [("err_north_m", "north", "C0"), ("err_east_m", "east", "C1")],
                 "position error [m]"),
    "velocity": ("Ground-speed errors", [("err_vn_mps", "north", "C0"), ("err_ve_mps", "east", "C1")],
                 "velocity error [m/s]"),
    "angles": ("Platform angles and track error",
               [("alpha_x_arcmin", "alpha x", "C0"), ("alpha_y_arcmin", "alpha y", "C1"),
                ("alpha_z_arcmin", "alpha z", "C2"), ("err_track_arcmin", "track error", "C3")],
               "angle [arcmin]"),
}


#: the run figures' axes box [fraction of the figure] (8 x 4.5 in)
RUN_MARGINS = {"left": 0.13, "right": 0.98, "bottom": 0.12, "top": 0.89}


def plot_errors(result, outdir=None, title: str | None = None):
    """Figures of the position, velocity and angle errors of a :class:`~inslab.Result`.

    Parameters
    ----------
    result : inslab.Result
    outdir : path, optional
        When given, each figure is saved as ``outdir/<name>.png`` (atomically).
    title : str, optional
        Suptitle prefix (default: the nonzero error factors).

    Returns
    -------
    dict of str to matplotlib.figure.Figure
    """
    if title is None:
        title = default_title(result)
    return plot_error_columns(result.t_s, result.columns, title, outdir)


def default_title(result) -> str:
    """The run figures' default suptitle prefix: the nonzero error factors of the result's scenario."""
    nz = result.scenario.errors.nonzero()
    return "errors from: " + (", ".join(nz) if nz else "no error factor")


#: the columns the run figures draw (:data:`PANELS`)
PANEL_COLUMNS = tuple(col for _, series, _ in PANELS.values() for col, _, _ in series)


def plot_error_columns(t_s, columns, title: str, outdir=None):
    """The figures of :func:`plot_errors` from the output times ``t_s`` [s] and a mapping
    ``columns`` holding at least :data:`PANEL_COLUMNS` (what a worker process that has no
    :class:`~inslab.Result` draws: :mod:`inslab.plot_worker`)."""
    from inslab.io import save_figure

    to_file = outdir is not None
    t, tlabel = time_axis(t_s)
    figs = {}
    for name, (heading, series, ylabel) in PANELS.items():
        # fixed margins, not the constrained layout (~0.1 s of each figure's ~0.3 s): the room
        # they leave fits 7-character tick labels and the title (tests/test_plot.py checks every
        # text inside the figure for tiny, huge and negative errors)
        fig, ax = _subplots(to_file, figsize=(8, 4.5))
        fig.subplots_adjust(**RUN_MARGINS)
        for col, label, color in series:
            y = np.asarray(columns[col])
            ax.plot(t, y, label=f"{label}  (final {y[-1]:+.4g})", color=color, lw=1.6)
        ax.axhline(0.0, color="0.6", lw=0.8)
        ax.set_xlabel(tlabel)
        ax.set_ylabel(ylabel)
        ax.set_title(f"{heading} — {title}", fontsize=10)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=9)
        ax.set_xlim(t[0], t[-1])
        figs[name] = fig
        if outdir is not None:
            save_figure(fig, Path(outdir) / f"{name}.png")
    return figs


BATCH_PANELS = (("err_north_m", "north position error [m]"), ("err_east_m", "east position error [m]"),
                ("err_vn_mps", "north velocity error [m/s]"), ("alpha_z_arcmin", "platform azimuth alpha_z [arcmin]"))


def plot_batch(batch, outdir=None, kind: str = "family", title: str = ""):
    """A 2x2 figure of a batch: ``family`` (one curve per member, labelled) or ``envelope``
    (mean and the mean -/+ 2 sigma band over members, with a few members in grey).

    Saved as ``outdir/<kind>.png`` when ``outdir`` is given. Returns the figure.
    """
    from inslab.io import save_figure

    to_file = outdir is not None
    t, tlabel = time_axis(batch.t_s)
    fig, axes = _subplots(to_file, 2, 2, figsize=(11, 7), layout="constrained", sharex=True)
    stats = batch.stats() if kind == "envelope" else None
    for ax, (col, ylabel) in zip(axes.flat, BATCH_PANELS):
        y = batch.columns[col]
        if kind == "family":
            import matplotlib

            cmap = matplotlib.colormaps["viridis"]
            n = y.shape[0]
            for i in range(n):
                ax.plot(t, y[i], color=cmap(i / max(n - 1, 1)), lw=1.4, label=batch.labels[i])
        else:
            for i in range(min(20, y.shape[0])):
                ax.plot(t, y[i], color="0.75", lw=0.6)
            st = stats[col]
            ax.fill_between(t, st["lo"], st["hi"], color="C0", alpha=0.25, label="mean ± 2σ")
            ax.plot(t, st["mean"], color="C0", lw=1.6, label="mean")
            ax.plot(t, st["two_sigma"], color="C3", lw=1.2, ls="--", label="2σ")
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel(tlabel)
    axes[0, 0].legend(fontsize=8, ncol=2 if kind == "family" else 1)
    fig.suptitle(title or (f"{batch.members} members"), fontsize=11)
    if to_file:
        save_figure(fig, Path(outdir) / f"{kind}.png")
    return fig
