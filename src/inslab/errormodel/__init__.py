"""Error equations of the INS: linear model, symbolic derivation, closed forms, comparison.

- :mod:`.linear` — the orthodromic system's linear error equations F, B, H along a reference
  trajectory and :func:`solve_linear` (any registered system);
- :mod:`.geographic_linear` — the geographic (I-21 type) system's linear error equations,
  :mod:`.geographic_symbolic` their SymPy derivation, :mod:`.geographic_closed_forms` its
  parked closed forms;
- :mod:`.models` — the registry :data:`LINEAR_MODELS` (``[system] kind`` -> the system's
  linear model) through which :func:`solve_linear`, covariance and :func:`compare` dispatch;
- :mod:`.symbolic` — the same equations derived mechanically with SymPy (:func:`derive`);
- :mod:`.closed_forms` — analytical solutions for the parked case (:func:`closed_form`);
- :mod:`.comparison` — direct vs linear vs closed form on one scenario (:func:`compare`);
- :mod:`.refined` — the refined (second-order and exact) error equations of tasks 8-9
  (:func:`inslab.errormodel.refined.solve_refined`, :func:`~inslab.errormodel.refined.refinement_study`).

The derivation is written out in ``docs/theory/error-equations.md``.

"""
from __future__ import annotations

from inslab.errormodel.linear import (
    ERROR_COLUMNS,
    OUTPUTS,
    STATE,
    B,
    F,
    H,
    LinearResult,
    Reference,
    forcing,
    initial_matrix,
    initial_offset,
    initial_state,
    output_offset,
    reference_initial,
    reference_trajectory,
    solve_linear,
)
from inslab.errormodel.closed_forms import ClosedFormResult, closed_form
from inslab.errormodel.comparison import Comparison, compare
from inslab.errormodel.models import LINEAR_MODELS, LinearModel, linear_model

__all__ = [
    "ERROR_COLUMNS", "OUTPUTS", "STATE", "B", "F", "H", "LinearResult", "Reference", "forcing",
    "initial_matrix", "initial_offset", "initial_state", "output_offset", "reference_initial",
    "reference_trajectory", "solve_linear", "closed_form", "ClosedFormResult", "compare",
    "Comparison", "derive", "derive_markdown", "LINEAR_MODELS", "LinearModel", "linear_model",
]


def __getattr__(name):  # lazy: sympy only when asked for
    if name in ("derive", "derive_markdown"):
        from inslab.errormodel import symbolic

        return getattr(symbolic, name)
    raise AttributeError(f"module 'inslab.errormodel' has no attribute {name!r}")
