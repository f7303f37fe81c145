"""The linear error equations of the orthodromic INS (docs/specification.md §6), written by hand.

(The geographic system's are :mod:`.geographic_linear`; :func:`solve_linear` solves either,
through the registry :data:`inslab.errormodel.models.LINEAR_MODELS`.)

Obtained by variation of the equations of real operation (``docs/model.md``, continuous time)
about the ideal ones: real = ideal + small variation, products of small quantities dropped.
The derivation step by step is ``docs/theory/error-equations.md``; :mod:`.symbolic` repeats it
mechanically with SymPy and the tests check that both agree.

State (8), every component real - ideal:

====  ==========  ======  ====================================================================
idx   name        unit    meaning
====  ==========  ======  ====================================================================
0, 1  dV_xi/eta   m/s     errors of the computed absolute velocity components V~ - V
2-4   alpha x-z   rad     platform angles relative to the true (ideal) trihedron
5-7   beta x-z    rad     small rotation of the computed trihedron relative to the true one,
                          u~ = (I - [beta x]) u, components in the trihedron axes
====  ==========  ======  ====================================================================

The equations, with ``e`` the packed constant factor vector of :mod:`inslab.errors`::

    d(dx)/dt = F(ref) dx + B(ref) e + f(ref),   dx(0) = G(ref0) e + d0(ref0),
    y = H(ref) dx + y0(ref),

where ``f``, ``d0``, ``y0`` are not zero only when a ``[model]`` switch makes the computer's
model differ from the truth (sphere Earth, Coriolis or g' off, first-order inverse radii):
they are the differences of the computer's and the true formulas evaluated along the
reference trajectory. ``ref`` is a :class:`Reference` (the ideal state and the true
accelerations at a time, or along a trajectory: every function broadcasts over leading
dimensions).

Outputs ``y`` (:data:`OUTPUTS`): dphi, dlambda, dchi [rad], dv_N, dv_E [m/s], north and east
position errors [m].

This module is the orthodromic model's public face; the code lives in the modules below it
(so that the registry :mod:`.models` can import them without a circle):
:mod:`.linear_equations` (state, F, B, f, H, G), :mod:`.linear_reference` (the reference
trajectory, output columns, :class:`LinearResult`), :mod:`._propagation` (the mean's
propagation); :func:`solve_linear` is the registry's (:func:`inslab.errormodel.models.solve_linear`).
"""
from __future__ import annotations

from inslab._kernels import twin as _k  # noqa: F401
from inslab.errors import FACTOR_OFFSET, N_ERROR_PARAMS  # noqa: F401
from inslab.motion import plan_motion  # noqa: F401
from inslab.scenario import NoiseSettings, Scenario  # noqa: F401
from inslab.errormodel.linear_equations import (  # noqa: F401  (re-exported)
    STATE,
    N_STATE,
    IV,
    IA,
    IB,
    OUTPUTS,
    RAD2ARCMIN,
    ERROR_COLUMNS,
    Reference,
    cross_matrix,
    _Terms,
    _terms,
    _matvec,
    F,
    B,
    forcing,
    _nav_radii,
    _ground,
    H,
    output_offset,
    initial_matrix,
    initial_offset,
)
from inslab.errormodel.linear_reference import (  # noqa: F401  (re-exported)
    initial_state,
    _is_parked,
    _leg_index,
    truth_accelerations,
    _reference_from_shared,
    reference_initial,
    reference_interval,
    reference_trajectory,
    output_columns,
    LinearResult,
    _output_grid,
    scheme_propagator,
)
from inslab.errormodel._propagation import propagate_constant, propagate_rk4  # noqa: F401  (re-exported)
from inslab.errormodel.models import solve_linear  # noqa: F401  (re-exported)
