"""Writing a run's results: ``timeseries.csv``, ``summary.json`` and ``plots/*.png``."""
from __future__ import annotations

from pathlib import Path

from inslab import io


def summary_document(result) -> dict:
    """The content of ``summary.json``: final and max |.| of every error column, the validity
    ``warnings`` (:func:`inslab.simulation.validity_warnings`) and the scenario (SI)."""
    doc = result.summary()
    # where the run leaves the range of the model's linearisations (docs/robustness.md)
    doc["warnings"] = list(result.warnings)
    doc["scenario"] = result.scenario.to_dict()
    doc["units"] = "columns: units in their names; scenario: SI (m, s, rad, m/s, m/s^2, rad/s)"
    if getattr(result, "alignment", None) is not None:
        doc["alignment"] = result.alignment.summary()
    return doc


def write_run(result, outdir, plots: bool = True, plotter=None) -> dict[str, Path]:
    """Write the outputs of a :class:`~inslab.Result` into ``outdir`` (each file atomically).

    ``plotter``: an :class:`inslab.plot_worker.PlotWorker` that draws the three error figures
    in its own process while this one writes the tables (the figures are the same; where it
    cannot, they are drawn here). Returns the paths written, by name.
    """
    outdir = Path(outdir)
    in_child = False
    if plots and plotter is not None:
        from inslab.plot import default_title

        in_child = plotter.submit(result.t_s, result.columns, default_title(result), outdir / "plots")
    paths = {
        "timeseries": io.write_csv(outdir / "timeseries.csv", result.columns),
        "summary": io.write_json(outdir / "summary.json", summary_document(result)),
    }
    if getattr(result, "alignment", None) is not None:
        paths["alignment"] = io.write_csv(outdir / "alignment.csv", result.alignment.columns)
        if plots:
            from inslab.alignment.run import plot_alignment

            paths["plot_alignment"] = plot_alignment(result.alignment, outdir / "plots" / "alignment.png")
    if plots:
        if not (in_child and plotter.wait()):
            from inslab.plot import plot_errors

            plot_errors(result, outdir / "plots")
        for name in ("position", "velocity", "angles"):
            paths[f"plot_{name}"] = outdir / "plots" / f"{name}.png"
    return paths
