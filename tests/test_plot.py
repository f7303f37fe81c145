"""The run's figures (inslab.plot.plot_errors) keep every text inside the figure with their
fixed margins (plot.RUN_MARGINS, chosen instead of matplotlib's constrained layout for speed):
tick labels, axis labels, the offset text and the title, for errors tiny, huge, negative and
of mixed sign, over short and long runs."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from inslab import plot


def _result(scale: float, duration_s: float):
    t = np.linspace(0.0, duration_s, 361)
    w = 2 * np.pi / 5067.0
    cols = {}
    for k, (name, _, _) in enumerate(s for _, series, _ in plot.PANELS.values() for s in series):
        cols[name] = scale * (np.sin(w * t + k) - 0.3 * k)
    errors = SimpleNamespace(nonzero=lambda: ["tilt", "azimuth", "gyro_drift", "accel_bias"])
    return SimpleNamespace(t_s=t, columns=cols, scenario=SimpleNamespace(errors=errors))


@pytest.mark.parametrize("scale", [1e-9, 2.5e-5, 3e-4, 1.0, -7.5e3, -4e5, 1e5, 2e9])
@pytest.mark.parametrize("duration_s", [90.0, 3600.0, 86400.0])
def test_every_text_of_the_run_figures_is_inside_the_figure(tmp_path, scale, duration_s):
    figs = plot.plot_errors(_result(scale, duration_s), tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["angles.png", "position.png", "velocity.png"]
    for name, fig in figs.items():
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        canvas = FigureCanvasAgg(fig)  # the bare Figure the files are drawn from
        canvas.draw()
        renderer = canvas.get_renderer()
        box = fig.bbox
        (ax,) = fig.axes
        texts = [ax.title, ax.xaxis.label, ax.yaxis.label, ax.yaxis.get_offset_text(), ax.xaxis.get_offset_text()]
        lo, hi = sorted(ax.get_ylim())
        yticks = [t for t, v in zip(ax.get_yticklabels(), ax.get_yticks()) if t.get_text() and lo <= v <= hi]
        lo, hi = sorted(ax.get_xlim())
        xticks = [t for t, v in zip(ax.get_xticklabels(), ax.get_xticks()) if t.get_text() and lo <= v <= hi]
        assert len(yticks) >= 3 and len(xticks) >= 3  # the drawn ones (matplotlib lists some outside the view)
        texts += yticks + xticks
        for t in texts:
            if not t.get_text():
                continue
            e = t.get_window_extent(renderer)
            # [px] a text may touch the edge, not cross it
            assert e.x0 >= box.x0 - 0.5 and e.x1 <= box.x1 + 0.5 and e.y0 >= box.y0 - 0.5 and e.y1 <= box.y1 + 0.5, \
                (name, t.get_text(), e.bounds, box.bounds)
        # and the tick labels do not run into the axis label
        ylab = ax.yaxis.label.get_window_extent(renderer)
        for t in yticks:
            assert t.get_window_extent(renderer).x0 >= ylab.x1 - 0.5, (name, t.get_text())
