"""What every system's direct run shares: the packed Earth vectors, the step grid, the raw
state container and the initial ground velocity.

This module sits below :mod:`inslab.simulation` and beside the systems
(:mod:`inslab.mechanization.orthodromic`, :mod:`inslab.mechanization.geographic`); it imports
only the kernels' layout constants and the scenario layer (docs/architecture.md).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from inslab._kernels import geodesy as _g
from inslab._kernels import twin as _k
from inslab.earth import Ellipsoid, earth_model, sphere
from inslab.errors import N_ERROR_PARAMS
from inslab.mechanization.schemes import get_method
from inslab.motion import MotionPlan, plan_motion
from inslab.scenario import Scenario

if N_ERROR_PARAMS != _k.N_ERR:  # pragma: no cover - a layout bug, caught at import
    raise ImportError("inslab.errors and inslab._kernels.twin disagree on the error vector layout")

#: radians -> arc minutes and degrees (exact definitions)
RAD2ARCMIN = 180.0 * 60.0 / math.pi
RAD2DEG = 180.0 / math.pi

#: steps per kernel call (bounds the stage buffer and sets the progress granularity)
CHUNK_STEPS = 16384

#: ``[model] coriolis`` values -> kernel code
CORIOLIS_CODES = {True: _k.CORIOLIS_FULL, False: _k.CORIOLIS_NONE, "transport_only": _k.CORIOLIS_TRANSPORT_ONLY}


def pack_earth(ell: Ellipsoid, *, eps: float, gravity: float | None = None,
               coriolis: bool | str = True, gravity_projection: bool = True) -> np.ndarray:
    """The packed Earth vector of the kernels (layout in :mod:`inslab._kernels.twin`).

    ``coriolis``: True (the full W), False (no W) or "transport_only" (W without 2 U x v').
    """
    E = np.zeros(_k.E_SIZE)
    E[_k.E_A] = ell.a
    E[_k.E_E2] = ell.e2
    E[_k.E_EPS] = eps
    E[_k.E_F] = ell.f
    E[_k.E_GM] = ell.gm
    E[_k.E_U] = ell.omega
    if gravity is not None:
        E[_k.E_GKIND] = _g.GRAVITY_CONSTANT
        E[_k.E_GCONST] = gravity
    elif ell.is_sphere:
        E[_k.E_GKIND] = _g.GRAVITY_SPHERE
    else:
        E[_k.E_GKIND] = _g.GRAVITY_SOMIGLIANA
        E[_k.E_GAMMA_E] = ell.gamma_e
        E[_k.E_K] = ell.k_somigliana
        E[_k.E_M] = ell.m
    try:
        E[_k.E_CORIOLIS] = CORIOLIS_CODES[coriolis]
    except (KeyError, TypeError):
        raise ValueError(f"model.coriolis: expected true, false or 'transport_only', got {coriolis!r}") from None
    E[_k.E_GPROJ] = 1.0 if gravity_projection else 0.0
    return E


def true_earth(scenario: Scenario) -> Ellipsoid:
    """The Earth the vehicle moves on."""
    return earth_model(scenario.earth.model, scenario.earth.radius)


def computer_earth(scenario: Scenario) -> Ellipsoid:
    """The Earth model of the real computer (``[model] earth``)."""
    ell = true_earth(scenario)
    if scenario.model.earth == "same":
        return ell
    if scenario.model.earth == "sphere":
        r = scenario.model.sphere_radius
        return sphere(ell.mean_radius if r is None else r)
    raise ValueError(f"model.earth: expected 'same' or 'sphere', got {scenario.model.earth!r}")


def _eps(ell: Ellipsoid, form: str) -> float:
    forms = {"exact": ell.ep2, "first_order": ell.e2}
    try:
        return forms[form]
    except KeyError:
        raise ValueError(f"model.inverse_radii: expected one of {', '.join(forms)}, got {form!r}") from None


def earth_vectors(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """Packed Earth vectors of the truth/ideal computer and of the real computer."""
    ell = true_earth(scenario)
    E_true = pack_earth(ell, eps=ell.ep2, gravity=scenario.earth.gravity)
    ce = computer_earth(scenario)
    m = scenario.model
    E_comp = pack_earth(ce, eps=_eps(ce, m.inverse_radii), gravity=scenario.earth.gravity,
                        coriolis=m.coriolis, gravity_projection=m.gravity_projection)
    return E_true, E_comp


def initial_velocity(plan: MotionPlan) -> tuple[float, float]:
    """Ground velocity v'_xi, v'_eta at t = 0 [m/s]."""
    s0, th0 = plan.legs[0, 1], plan.legs[0, 3]
    return s0 * math.cos(th0), -s0 * math.sin(th0)


@dataclass(frozen=True)
class RunGrid:
    """What every direct run needs before its kernels: the scheme, the motion, the members'
    error vectors, the packed Earths and the step grid (tau [s], decimation, step and output
    counts)."""

    tab: object
    plan: MotionPlan
    errs: np.ndarray
    E_true: np.ndarray
    E_comp: np.ndarray
    tau: float
    decim: int
    n_steps: int
    n_out: int


def prepare_run(scenario: Scenario, member_errors=None) -> RunGrid:
    """Validate the members' error vectors (default: the scenario's own) and lay the grid."""
    run = scenario.run
    tab = get_method(run.integrator)
    plan = plan_motion(scenario)
    if member_errors is None:
        member_errors = scenario.errors.packed()[None, :]
    errs = np.ascontiguousarray(np.atleast_2d(np.asarray(member_errors, dtype=float)))
    if errs.shape[1] != N_ERROR_PARAMS:
        raise ValueError(f"member_errors: expected {N_ERROR_PARAMS} columns, got {errs.shape[1]}")
    decim = run.decimation
    if decim < 1:
        raise ValueError("run.output_interval must be a whole multiple >= 1 of run.step")
    E_true, E_comp = earth_vectors(scenario)
    n_steps = int(round(plan.duration / run.step))
    return RunGrid(tab, plan, errs, E_true, E_comp, run.step, decim, n_steps, n_steps // decim + 1)


@dataclass
class DirectStates:
    """Raw states at the output samples (the layout of each system: its ``SYSTEM.layout``).

    Attributes
    ----------
    shared : numpy.ndarray
        (n_out, 10 + n_ideal): t [s], truth u (6), h [m], v'_xi, v'_eta [m/s], ideal state.
    members : numpy.ndarray
        (members, n_out, n_real): the real states.
    plan : MotionPlan
    system : str
        Name of the system that produced them (:data:`inslab.mechanization.systems.SYSTEMS`).
    """

    shared: np.ndarray
    members: np.ndarray
    plan: MotionPlan
    system: str = "orthodromic"

    @property
    def t(self) -> np.ndarray:
        return self.shared[:, 0]
