"""Error equations of the INS: linear model, symbolic derivation, closed forms, comparison.

- :mod:`.linear` — the linear error equations F, B, H along a reference trajectory and
  :func:`solve_linear`;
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

__all__ = [
    "ERROR_COLUMNS", "OUTPUTS", "STATE", "B", "F", "H", "LinearResult", "Reference", "forcing",
    "initial_matrix", "initial_offset", "initial_state", "output_offset", "reference_initial",
    "reference_trajectory", "solve_linear", "closed_form", "ClosedFormResult", "compare",
    "Comparison", "derive", "derive_markdown",
]


def __getattr__(name):  # lazy: sympy only when asked for
    if name in ("derive", "derive_markdown"):
        from inslab.errormodel import symbolic

        return getattr(symbolic, name)
    raise AttributeError(f"module 'inslab.errormodel' has no attribute {name!r}")
