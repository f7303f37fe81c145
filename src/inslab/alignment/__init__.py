"""Alignment of the parked platform before navigation: levelling, gyrocompassing and double
gyrocompassing, the preparation modes of the 802M sheet (docs/alignment.md).

- :data:`MODES` — the named modes (``emergency``, ``accelerated``, ``normal_10``,
  ``normal_15``, ``double_gyrocompassing``), each a preset of :class:`Stage` s;
- :func:`align` — run a scenario's ``[alignment]``; :func:`run_members` — many members at once;
- :mod:`inslab.alignment.design` — loop gains from a time constant and a damping ratio;
- :mod:`inslab.alignment.linear` — the state-space model of each stage;
- :mod:`inslab.alignment.closed_forms` — steady states in closed form;
- :mod:`inslab.alignment._kernel` (numba) and :mod:`inslab.alignment.numpy_twin` (its oracle).
"""
from __future__ import annotations

from inslab.alignment.modes import MODES, STAGE_PARAMETERS, Mode, Stage, resolve_mode

__all__ = ["MODES", "STAGE_PARAMETERS", "Mode", "Stage", "resolve_mode", "align", "run_members",
           "AlignmentResult", "navigation_scenario"]


def __getattr__(name):  # lazy: the config layer imports MODES without numba
    if name in ("align", "run_members", "AlignmentResult", "MemberRun"):
        from inslab.alignment import run

        return getattr(run, name)
    if name == "navigation_scenario":
        from inslab.alignment.handoff import navigation_scenario

        return navigation_scenario
    raise AttributeError(f"module 'inslab.alignment' has no attribute {name!r}")
