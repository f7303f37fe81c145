"""Aided modes: a Kalman filter on the platform INS's own linear error model (docs/aiding.md).

- :mod:`.settings` -- the ``[aiding]`` table (pydantic) and :class:`AidingSettings` (SI);
- :mod:`.system` -- the filter's augmented state and its discretisation (:func:`aided_system`,
  :func:`build_track`);
- :mod:`.measurements` -- position fixes, Doppler ground velocity, zero-velocity updates:
  their rows of H, their schedule and their simulation from the truth;
- :mod:`.filter` -- the Kalman filter (Joseph form), open and closed loop, the linear twin;
- :mod:`.feedback` -- what the closed loop corrects, state by state;
- :mod:`.smoother` -- the Rauch-Tung-Striebel smoother;
- :mod:`.run` -- the aided solution of a scenario's direct run (``inslab run`` with ``[aiding]``);
- :mod:`.montecarlo` -- the filter's consistency over a Monte Carlo set (``inslab montecarlo``).
"""
from __future__ import annotations

from inslab.aiding.settings import AidingIn, AidingSettings, FEEDBACK_MODES, build_aiding

__all__ = ["AidingIn", "AidingSettings", "FEEDBACK_MODES", "build_aiding"]
