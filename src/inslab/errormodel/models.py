"""The registry of linear error models: ``[system] kind`` -> the system's error equations.

Each registered system (:data:`inslab.mechanization.systems.SYSTEMS`) has its own linear
error model, with its own error state, written in one module:

=================  =========================  =====  =================================
``[system] kind``  module                     state  closed forms (parked)
=================  =========================  =====  =================================
``orthodromic``    :mod:`.linear`             8      :mod:`.closed_forms`
``geographic``     :mod:`.geographic_linear`  7      :mod:`.geographic_closed_forms`
=================  =========================  =====  =================================

A :class:`LinearModel` bundles what the analyses need: F, B, the forcing f, G, d0 along a
reference; the reference at t = 0 and along the motion (both from the system's own direct
run); the output rows of the direct run's error columns; which state rows the gyro and
accelerometer noise enter; the closed forms. :func:`solve_linear` (the linear solution),
:func:`inslab.errormodel.covariance.covariance` and :func:`inslab.errormodel.comparison.compare`
dispatch through :func:`linear_model` rather than on the system's name.

The linear equations are the linearisation of both platform models (``[model] platform``
"small_angle" and "exact" agree to first order in the angles), so one model serves both.
(This module is layer 5, docs/architecture.md: it knows the systems only by their names.)
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from types import ModuleType
from typing import Callable

import numpy as np

from inslab.errormodel import geographic_linear as GL
from inslab.errormodel import linear_equations as L
from inslab.errormodel import linear_reference as LR
from inslab.errormodel._propagation import propagate_constant, propagate_rk4  # noqa: F401  (re-exported)
from inslab.motion import plan_motion
from inslab.scenario import Scenario

#: the error columns (those of the direct run of every system), in order
COLUMNS = L.ERROR_COLUMNS
#: derived rows (:data:`.linear_equations.DERIVED`) and all rows of the covariance result
DERIVED = L.DERIVED
ROWS = L.ROWS


def orthodromic_output_rows(ref: L.Reference) -> np.ndarray:
    """The rows (S + (11, 8)) giving :data:`ROWS` (their units) from the orthodromic dx: the
    linear model's H scaled to arcmin where the column is an angle, alpha, and the heading
    error err_track + alpha_z."""
    Hm = L.H(ref)
    S = ref.shape
    out = np.zeros(S + (len(ROWS), 8))
    rows = {"err_lat_arcmin": (0, L.RAD2ARCMIN), "err_lon_arcmin": (1, L.RAD2ARCMIN), "err_north_m": (5, 1.0),
            "err_east_m": (6, 1.0), "err_track_arcmin": (2, L.RAD2ARCMIN), "err_vn_mps": (3, 1.0),
            "err_ve_mps": (4, 1.0)}
    for c, name in enumerate(COLUMNS):
        if name in rows:
            r, k = rows[name]
            out[..., c, :] = k * Hm[..., r, :]
        else:  # alpha_x/y/z_arcmin
            out[..., c, 2 + "xyz".index(name[6])] = L.RAD2ARCMIN
    out[..., ROWS.index("err_heading_arcmin"), :] = (out[..., COLUMNS.index("err_track_arcmin"), :]
                                                     + out[..., COLUMNS.index("alpha_z_arcmin"), :])
    return out


def _orthodromic_constant(ref0: L.Reference, t: np.ndarray) -> L.Reference:
    n = len(t)
    return L.Reference(t=np.asarray(t, dtype=float), u=np.broadcast_to(ref0.u, (n, 3, 3)).copy(),
                       V=np.broadcast_to(ref0.V, (n, 2)).copy(), h=np.full(n, float(ref0.h)),
                       hdot=np.full(n, float(ref0.hdot)), a=np.broadcast_to(ref0.a, (n, 3)).copy(),
                       E_true=ref0.E_true, E_comp=ref0.E_comp)


def _orthodromic_closed(scenario, kind="auto"):
    from inslab.errormodel.closed_forms import closed_form

    return closed_form(scenario, kind)


def _geographic_closed(scenario, kind="auto"):
    from inslab.errormodel.geographic_closed_forms import closed_form

    return closed_form(scenario, kind)


@dataclass(frozen=True)
class LinearModel:
    """One system's linear error model.

    Attributes
    ----------
    name : str
        The system's registry name.
    state : tuple of str
        Names of the error-state components (SI).
    gyro_rows, accel_rows : tuple of int
        The state rows the gyro (x, y, z) and accelerometer (x, y) noise enter.
    F, B, forcing, initial_matrix, initial_offset : callable
        Of a reference: S + (n, n), S + (n, 26), S + (n,), S + (n, 26), S + (n,).
    reference_initial, reference_trajectory : callable
        The reference at t = 0 of a scenario / along its motion (``(scenario, interval)``).
    constant : callable
        ``(ref0, t)``: a one-time reference repeated at times t (the parked case).
    output_rows : callable
        Of a reference: S + (len(ROWS), n), the rows of :data:`ROWS` in their units.
    output_columns : callable
        ``(ref, x)``: the error columns (with their offsets) from states x.
    closed_form : callable
        ``(scenario, kind)``: a closed-form result with the error columns, or None.
    module : module
        Where the equations are written.
    """

    name: str
    state: tuple
    gyro_rows: tuple
    accel_rows: tuple
    F: Callable
    B: Callable
    forcing: Callable
    initial_matrix: Callable
    initial_offset: Callable
    reference_initial: Callable
    reference_trajectory: Callable
    constant: Callable
    output_rows: Callable
    output_columns: Callable
    closed_form: Callable
    module: ModuleType

    @property
    def n_state(self) -> int:
        return len(self.state)


ORTHODROMIC = LinearModel(
    "orthodromic", L.STATE, (2, 3, 4), (0, 1), L.F, L.B, L.forcing, L.initial_matrix, L.initial_offset,
    LR.reference_initial, LR.reference_trajectory, _orthodromic_constant, orthodromic_output_rows,
    LR.output_columns, _orthodromic_closed, L)

GEOGRAPHIC = LinearModel(
    "geographic", GL.STATE, (4, 5, 6), (2, 3), GL.F, GL.B, GL.forcing, GL.initial_matrix, GL.initial_offset,
    GL.reference_initial, GL.reference_trajectory, lambda ref0, t: ref0.constant(t), GL.output_rows,
    GL.output_columns, _geographic_closed, GL)

#: the linear error model of each system, by ``[system] kind``
LINEAR_MODELS: dict[str, LinearModel] = {m.name: m for m in (ORTHODROMIC, GEOGRAPHIC)}


def get_model(name: str) -> LinearModel:
    """The linear model of system ``name``; ValueError naming the registered ones otherwise."""
    try:
        return LINEAR_MODELS[name]
    except KeyError:
        raise ValueError(f"system.kind: no linear error model for system {name!r}; "
                         f"expected one of {', '.join(LINEAR_MODELS)}") from None


def linear_model(scenario: Scenario) -> LinearModel:
    """The linear model of the system a scenario asks for (``scenario.system.kind``)."""
    return get_model(scenario.system.kind)


# -- solving ---------------------------------------------------------------------------------
def solve_linear(scenario: Scenario, *, reference=None, method: str = "auto"):
    """Solve the linear error equations of a scenario's system along its truth trajectory.

    The system's model comes from the registry :data:`inslab.errormodel.models.LINEAR_MODELS`
    (``[system] kind``: :mod:`.linear`'s equations for "orthodromic",
    :mod:`.geographic_linear` for "geographic"); ``[model] platform`` may be either value
    (the linear equations linearise both platform models).

    Parameters
    ----------
    scenario : Scenario
    reference : Reference, optional
        A reference trajectory from the model's ``reference_trajectory`` (to share one between several
        error sets on the same motion); its interval must divide the output interval.
    method : {"auto", "expm", "rk4", "scheme"}
        "expm": the parked case, F constant: exact discretisation on the output interval.
        "rk4": fixed-step RK4 with F, B from the reference trajectory. "auto": expm when
        parked, rk4 otherwise. "scheme" (parked only): the error equations discretised by the
        direct run's own scheme and step (``run.integrator``, ``run.step``), which reproduces
        its method error too (the rectangle scheme's growth of the Schuler oscillation,
        ~exp(n nu^2 tau^2 / 2)); the continuous solutions ("expm", "rk4") do not have it.

    Returns
    -------
    LinearResult
        Columns ``t_s`` and :data:`ERROR_COLUMNS` at the same output times as
        :func:`inslab.simulation.simulate`.
    """
    model = linear_model(scenario)
    plan = plan_motion(scenario)
    if scenario.run.duration is None:
        scenario = scenario.replace(run=replace(scenario.run, duration=plan.duration))
    t_out = LR._output_grid(scenario, plan)
    e = scenario.errors.packed()
    m = model.n_state
    if method == "auto":
        method = "expm" if LR._is_parked(plan) else "rk4"
    if method in ("expm", "scheme"):
        if not LR._is_parked(plan):
            raise ValueError(f"solve_linear: method {method!r} needs a parked scenario (constant F)")
        ref0 = model.reference_initial(scenario)
        x0 = model.initial_matrix(ref0) @ e + model.initial_offset(ref0)
        g = model.B(ref0) @ e + model.forcing(ref0)
        n = len(t_out)
        if method == "expm":
            x = propagate_constant(model.F(ref0), g, x0, scenario.run.output_interval, n)
        else:
            from inslab.mechanization.schemes import get_method

            A = np.zeros((m + 1, m + 1))
            A[:m, :m] = model.F(ref0)
            A[:m, m] = g
            P = np.linalg.matrix_power(LR.scheme_propagator(A, scenario.run.step, get_method(scenario.run.integrator)),
                                       scenario.run.decimation)
            x = np.empty((n, m))
            xa = np.append(x0, 1.0)
            for k in range(n):
                x[k] = xa[:m]
                xa = P @ xa
        ref_out = model.constant(ref0, t_out)
    elif method == "rk4":
        ref = reference if reference is not None else model.reference_trajectory(scenario)
        dt = float(ref.t[1] - ref.t[0])
        step = int(round(scenario.run.output_interval / dt))
        if abs(step * dt - scenario.run.output_interval) > 1e-9 * max(1.0, dt):
            raise ValueError("solve_linear: the reference interval must divide the output interval")
        n_need = (len(t_out) - 1) * step + 1
        if len(ref) < n_need:
            raise ValueError("solve_linear: the reference trajectory is shorter than the run")
        ref = ref.at(slice(0, n_need))
        x0 = model.initial_matrix(ref.at(0)) @ e + model.initial_offset(ref.at(0))
        gs = model.B(ref) @ e + model.forcing(ref)
        refl = ref.left()
        if refl is ref:
            xs = propagate_rk4(model.F(ref), gs, x0, dt)
        else:
            xs = propagate_rk4(model.F(ref), gs, x0, dt, model.F(refl), model.B(refl) @ e + model.forcing(refl))
        x = xs[::step]
        ref_out = ref.at(slice(0, n_need, step))
    else:
        raise ValueError(f"solve_linear: unknown method {method!r}; expected auto, expm, rk4 or scheme")
    cols = model.output_columns(ref_out, x)
    cols["t_s"] = t_out
    return LR.LinearResult(scenario, cols, x, ref_out, method, model.name)
