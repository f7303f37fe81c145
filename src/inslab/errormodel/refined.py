"""Refined error equations (the manual's tasks 8-9): the linear model plus its second-order terms.

The linear equations of :mod:`.linear` keep the first variation of the equations of real
operation. Here the variation is carried one order further. The error state is the same
(dV, alpha, beta), but beta is now defined exactly, as a rotation vector,

    u~ = C u,   C = exp(-[beta x]) = I - [beta x] + [beta x]^2 / 2 - ...

(to first order the ``u~ = (I - [beta x]) u`` of :mod:`.linear`), and its kinematics follow
from the matrix Poisson equations without dropping anything:

    d/dt C C^T = -[rho~ x] + [(C omega') x]
    =>  beta' = J(beta) (rho~ - C omega'),   J = I + [beta x]/2 + c(|beta|) [beta x]^2,

with c(theta) = (1 - (theta/2) cot(theta/2)) / theta^2 -> 1/12. The velocity and platform
equations are the real ones of ``docs/model.md`` minus the ideal ones, with every real
quantity (u~, V~, omega~, W~, g'~, the measured accelerations) evaluated at the reference plus
the error state: the exact nonlinear *error equations* d(dx)/dt = Phi(ref, dx, e).

``order`` selects what is kept of Phi (z = (dx, e), expansion about z = 0 along the reference):

- ``order=1``: Phi_0 + Phi_1 z: the linear model of :mod:`.linear` (a check; the same F, B, f);
- ``order=2``: Phi_0 + Phi_1 z + z^T Phi_2 z / 2: the refined equations (products alpha x beta,
  beta x beta, beta x dV, dV x dV, factor x state, factor x factor);
- ``order="full"``: Phi itself, all orders (the direct model rewritten as error equations;
  what is left against the direct run is only the integration and reference-sampling error).

The Taylor coefficients are computed by *exact* truncated power-series arithmetic (class
:class:`Jet`: every operation of the right-hand side carried out on polynomials in a
parameter s, truncated at s^order), which is the variation done mechanically: the s^1
coefficient along a direction z is the first variation, the s^2 coefficient half the second.
From them the quadratic form Phi_2 is assembled by polarisation, once per reference sample.

Initial conditions and outputs: for ``order >= 2`` and ``"full"`` they are exact (beta(0)
the rotation vector of u~(0) u(0)^T; the outputs phi~, lambda~, chi~, v~_N, v~_E computed from
u~ = C u, V~ = V + dV by the navigation formulas); for ``order=1`` the linear G and H of
:mod:`.linear` (``exact_maps`` overrides).

What the linear model already has (the ``simple model`` question of the task): the e'^2
(ellipsoid) parts of the radii varied with beta (through u~11, u~21, u~31 and R_E(u~31)), the
W and g' terms varied with beta and dV: all first-order terms are in :mod:`.linear`. The
refinement adds only the second-order terms. The textbook model (sphere, constant nu,
Schuler + Foucault) is :func:`inslab.errormodel.closed_forms.closed_form` (kind "foucault").

:func:`refinement_study` runs direct, linear, refined (and the textbook form when parked) for
growing magnitudes of one factor.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from inslab._kernels import geodesy as _g  # noqa: F401  (re-exported)
from inslab._kernels import twin as _k  # noqa: F401  (re-exported)
from inslab.errormodel import linear as L
from inslab.errors import FACTOR_OFFSET, FACTORS, N_ERROR_PARAMS, ErrorFactors  # noqa: F401
from inslab.motion import plan_motion
from inslab.scenario import Scenario
from inslab.errormodel.refined_jets import (  # noqa: F401  (re-exported)
    _O,
    Jet,
    _sqrt,
    _cross,
    _dot,
    _rotation_coefficients,
    _rotate,
    rotation_matrix,
    rotation_vector,
)
from inslab.errormodel.refined_equations import (  # noqa: F401  (re-exported)
    _Ideal,
    _ideal,
    error_rhs,
    Taylor,
    _jet_eval,
    taylor_coefficients,
    exact_initial_states,
    exact_output_columns,
)

__all__ = ["Jet", "RefinedResult", "error_rhs", "taylor_coefficients", "solve_refined",
           "refinement_study", "STUDY_QUANTITIES"]


# -- integration -------------------------------------------------------------------------------
def _rk4_taylor(T: Taylor, T_left: Taylor, x0, e, dt):
    """RK4 of x' = Phi(x, e) on the reference samples (Phi at half steps: the mean of the
    neighbours' coefficients; the left limits at the end of a step, so that a jump of the
    accelerations on a sample is not smeared over a step). x0 (m, 8), e (m, n_active)."""
    n = T.f0.shape[0]
    m = x0.shape[0]
    xs = np.empty((n, m, 8))
    xk = np.array(x0, dtype=float)
    xs[0] = xk
    Th = T.at(slice(0, n - 1)).mean(T_left.at(slice(1, n)))

    def phi(TT, kk, xv):
        return TT(kk, np.concatenate([xv, e], 1))

    for k in range(n - 1):
        k1 = phi(T, k, xk)
        k2 = phi(Th, k, xk + 0.5 * dt * k1)
        k3 = phi(Th, k, xk + 0.5 * dt * k2)
        k4 = phi(T_left, k + 1, xk + dt * k3)
        xk = xk + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        xs[k + 1] = xk
    return xs


def _rk4_const(T: Taylor, x0, e, dt, n):
    """RK4 with a constant Taylor model (parked), n samples spaced dt."""
    xs = np.empty((n, x0.shape[0], 8))
    xk = np.array(x0, dtype=float)
    xs[0] = xk
    T1 = Taylor(T.f0[None], T.J[None], T.P[None], T.pairs, T.active)
    phi = lambda xv: T1(0, np.concatenate([xv, e], 1))  # noqa: E731
    for k in range(n - 1):
        k1 = phi(xk)
        k2 = phi(xk + 0.5 * dt * k1)
        k3 = phi(xk + 0.5 * dt * k2)
        k4 = phi(xk + dt * k3)
        xk = xk + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        xs[k + 1] = xk
    return xs


def _ref_mean(r1: L.Reference, r2: L.Reference) -> L.Reference:
    return replace(r1, t=0.5 * (r1.t + r2.t), u=0.5 * (r1.u + r2.u), V=0.5 * (r1.V + r2.V),
                   h=0.5 * (r1.h + r2.h), hdot=0.5 * (r1.hdot + r2.hdot), a=0.5 * (r1.a + r2.a),
                   a_left=None, hdot_left=None)


def _rk4_full(ref: L.Reference, x0, E, dt, parked: bool, n: int):
    """RK4 of the exact nonlinear error equations. x0 (m, 8), E (m, 26) packed factors."""
    m = x0.shape[0]
    xs = np.empty((n, m, 8))
    xk = np.array(x0, dtype=float)
    xs[0] = xk
    e = [E[:, i] for i in range(N_ERROR_PARAMS)]

    def phi(r, idl, xv):
        return np.stack(error_rhs(r, [xv[:, i] for i in range(8)], e, exact=True, ideal=idl), -1)

    if parked:
        i0 = _ideal(ref)
        refs = [(ref, i0)] * 3
    left = ref.left() if not parked else None
    for k in range(n - 1):
        if not parked:
            r0, r1 = ref.at(k), left.at(k + 1)
            rh = _ref_mean(r0, r1)
            refs = [(r0, _ideal(r0)), (rh, _ideal(rh)), (r1, _ideal(r1))]
        (r0, i0), (rh, ih), (r1, i1) = refs
        k1 = phi(r0, i0, xk)
        k2 = phi(rh, ih, xk + 0.5 * dt * k1)
        k3 = phi(rh, ih, xk + 0.5 * dt * k2)
        k4 = phi(r1, i1, xk + dt * k3)
        xk = xk + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        xs[k + 1] = xk
    return xs


# -- the solver --------------------------------------------------------------------------------
@dataclass
class RefinedResult:
    """The solution of the refined error equations.

    Attributes
    ----------
    scenario : Scenario
    columns : dict of str to numpy.ndarray
        ``t_s`` and :data:`inslab.errormodel.linear.ERROR_COLUMNS` at the direct run's output
        times, same units.
    x : numpy.ndarray
        (n_out, 8) error state (beta the rotation vector).
    reference : Reference
        The reference at the output times.
    order : int or str
        1, 2 or "full".
    exact_maps : bool
        Whether initial conditions and outputs were computed without linearisation.
    step : float
        The integration step [s].
    """

    scenario: Scenario
    columns: dict
    x: np.ndarray
    reference: L.Reference
    order: object
    exact_maps: bool
    step: float

    @property
    def t_s(self) -> np.ndarray:
        return self.columns["t_s"]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]


def _active(E: np.ndarray) -> np.ndarray:
    return np.flatnonzero(np.any(np.atleast_2d(E) != 0.0, axis=0))


def _parked_step(output_interval: float, max_step: float = 30.0) -> tuple[float, int]:
    n_sub = max(1, int(math.ceil(output_interval / max_step - 1e-9)))
    return output_interval / n_sub, n_sub


def _solve_members(scenario: Scenario, E: np.ndarray, order, reference=None, exact_maps=None):
    """x (m, n_out, 8), the reference at the output times, the step, exact_maps."""
    if order not in (1, 2, "full"):
        raise ValueError(f"solve_refined: order must be 1, 2 or 'full', got {order!r}")
    if exact_maps is None:
        exact_maps = order != 1
    plan = plan_motion(scenario)
    if scenario.run.duration is None:
        scenario = scenario.replace(run=replace(scenario.run, duration=plan.duration))
    E = np.atleast_2d(np.asarray(E, dtype=float))
    t_out = L._output_grid(scenario, plan)
    n_out = len(t_out)
    if exact_maps:
        x0 = exact_initial_states(scenario, E)
    else:
        ref0 = L.reference_initial(scenario)
        x0 = E @ L.initial_matrix(ref0).T + L.initial_offset(ref0)
    active = _active(E)
    ea = E[:, active]
    if L._is_parked(plan):
        ref0 = L.reference_initial(scenario)
        dt, n_sub = _parked_step(scenario.run.output_interval)
        n = (n_out - 1) * n_sub + 1
        if order == "full":
            xs = _rk4_full(ref0, x0, E, dt, True, n)
        else:
            T = taylor_coefficients(ref0, active, order)
            xs = _rk4_const(T, x0, ea, dt, n)
        xs = xs[::n_sub]
        ref_out = L.Reference(t=t_out, u=np.broadcast_to(ref0.u, (n_out, 3, 3)).copy(),
                              V=np.broadcast_to(ref0.V, (n_out, 2)).copy(), h=np.full(n_out, float(ref0.h)),
                              hdot=np.full(n_out, float(ref0.hdot)), a=np.broadcast_to(ref0.a, (n_out, 3)).copy(),
                              E_true=ref0.E_true, E_comp=ref0.E_comp)
    else:
        ref = reference if reference is not None else L.reference_trajectory(scenario)
        dt = float(ref.t[1] - ref.t[0])
        step = int(round(scenario.run.output_interval / dt))
        if abs(step * dt - scenario.run.output_interval) > 1e-9 * max(1.0, dt):
            raise ValueError("solve_refined: the reference interval must divide the output interval")
        n_need = (n_out - 1) * step + 1
        if len(ref) < n_need:
            raise ValueError("solve_refined: the reference trajectory is shorter than the run")
        ref = ref.at(slice(0, n_need))
        if order == "full":
            xs = _rk4_full(ref, x0, E, dt, False, n_need)
        else:
            T = taylor_coefficients(ref, active, order)
            T_left = T
            if ref.a_left is not None:
                jump = np.flatnonzero(np.any(ref.a_left != ref.a, axis=-1) | (ref.hdot_left != ref.hdot))
                if jump.size:
                    T_left = T.patch(jump, taylor_coefficients(ref.left().at(jump), active, order))
            xs = _rk4_taylor(T, T_left, x0, ea, dt)
        xs = xs[::step]
        ref_out = ref.at(slice(0, n_need, step))
    return scenario, np.swapaxes(xs, 0, 1), ref_out, dt, exact_maps


def _columns(scenario, ref_out, x, exact_maps, t_out):
    cols = exact_output_columns(scenario, ref_out, x) if exact_maps else L.output_columns(ref_out, x)
    cols["t_s"] = t_out
    return cols


def solve_refined(scenario: Scenario, order=2, *, reference: L.Reference | None = None,
                  exact_maps: bool | None = None) -> RefinedResult:
    """Solve the refined (second-order) error equations of a scenario along its reference.

    Parameters
    ----------
    scenario : Scenario
    order : {1, 2, "full"}
        Terms kept of the error equations (module doc): 1 linear, 2 refined, "full" all.
    reference : Reference, optional
        A reference trajectory from :func:`inslab.errormodel.linear.reference_trajectory`
        (moving scenarios; shared between runs on the same motion).
    exact_maps : bool, optional
        Initial conditions and outputs without linearisation (default: when order != 1).

    Returns
    -------
    RefinedResult
        The same columns as :func:`inslab.errormodel.linear.solve_linear`, at the direct
        run's output times. Integration: RK4 on the reference samples (moving: the reference
        interval, at most 1 s) or with a step of at most 30 s (parked, constant reference).
    """
    sc, xs, ref_out, dt, em = _solve_members(scenario, scenario.errors.packed()[None], order,
                                             reference, exact_maps)
    x = xs[0]
    cols = _columns(sc, ref_out, x, em, np.asarray(ref_out.t, dtype=float))
    return RefinedResult(sc, cols, x, ref_out, order, em, dt)


# -- the study ---------------------------------------------------------------------------------
#: the quantities of :func:`refinement_study` ("err_pos_m": the horizontal position error
#: sqrt(north^2 + east^2))
STUDY_QUANTITIES = ("err_pos_m", "err_north_m", "err_east_m", "err_vn_mps", "err_ve_mps", "err_track_arcmin",
                    "alpha_x_arcmin", "alpha_y_arcmin", "alpha_z_arcmin")


def _with_factor(errors: ErrorFactors, key: str, index: int, value: float) -> ErrorFactors:
    info = FACTORS[key]
    if info.size == 1:
        return replace(errors, **{key: float(value)})
    v = list(getattr(errors, key))
    v[index] = float(value)
    return replace(errors, **{key: tuple(v)})


def _study_cols(cols):
    out = dict(cols)
    out["err_pos_m"] = np.hypot(cols["err_north_m"], cols["err_east_m"])
    return out


def refinement_study(scenario: Scenario, key: str, index: int = 0, magnitudes=(), *,
                     quantities=STUDY_QUANTITIES, include_full: bool = False,
                     include_textbook: bool = True) -> dict:
    """Direct vs linear vs refined (order 2) for growing magnitudes of one factor.

    Parameters
    ----------
    scenario : Scenario
        Motion, Earth, run settings; its own errors are the base (usually all zero) on which
        component ``index`` of factor ``key`` is set to each magnitude. Use the rk4 scheme (or
        a small step) so that the direct run's method error does not mask the comparison.
    key : str
        A factor key of :data:`inslab.errors.FACTORS` ("azimuth", "gyro_drift", ...).
    index : int
        The component (0 for one-component factors).
    magnitudes : sequence of float
        Values of the component [SI: rad, rad/s, m/s, m/s^2, -].
    include_full : bool
        Also solve the exact nonlinear error equations (order "full").
    include_textbook : bool
        Parked only: also the textbook closed form (sphere of radius R_E, constant nu:
        Schuler + Foucault, :func:`inslab.errormodel.closed_forms.closed_form`).

    Returns
    -------
    dict
        ``magnitudes`` (list), ``key``, ``index``, ``quantities``, ``models`` (the model names),
        ``peak[model][q]`` (list over magnitudes: max |error| over the run, in the column's
        unit), ``rel_diff[model][q]`` (list: max |model - direct| / max |direct|),
        ``worst[model]`` (list: the largest rel_diff over the position and velocity columns
        err_pos_m, err_north_m, err_east_m, err_vn_mps, err_ve_mps), ``t_s`` and ``series``
        (``series[model][q]``: (n_mag, n_out) arrays) for plots.
    """
    from inslab.errormodel.closed_forms import closed_form
    from inslab.simulation import output_columns, run_direct

    if key not in FACTORS:
        raise ValueError(f"refinement_study: unknown factor {key!r}")
    mags = [float(v) for v in magnitudes]
    if not mags:
        raise ValueError("refinement_study: give at least one magnitude")
    plan = plan_motion(scenario)
    if scenario.run.duration is None:
        scenario = scenario.replace(run=replace(scenario.run, duration=plan.duration))
    cases = [_with_factor(scenario.errors, key, index, v) for v in mags]
    E = np.array([c.packed() for c in cases])
    st = run_direct(scenario, E)
    series = {"direct": [_study_cols(output_columns(scenario, st, i)) for i in range(len(mags))]}
    parked = L._is_parked(plan)
    ref = None if parked else L.reference_trajectory(scenario)
    series["linear"] = [_study_cols(L.solve_linear(scenario.replace(errors=c), reference=ref).columns)
                        for c in cases]
    orders = [("refined", 2)] + ([("full", "full")] if include_full else [])
    for name, order in orders:
        sc, xs, ref_out, _, em = _solve_members(scenario, E, order, ref)
        t_out = np.asarray(ref_out.t, dtype=float)
        series[name] = [_study_cols(_columns(sc, ref_out, xs[i], em, t_out)) for i in range(len(mags))]
    if parked and include_textbook:
        tb = [closed_form(scenario.replace(errors=c), "foucault") for c in cases]
        if all(r is not None for r in tb):
            series["textbook"] = [_study_cols(r.columns) for r in tb]
    models = list(series)
    peak = {mo: {q: [float(np.max(np.abs(s[q]))) for s in series[mo]] for q in quantities} for mo in models}
    rel = {}
    for mo in models:
        if mo == "direct":
            continue
        rel[mo] = {}
        for q in quantities:
            r = []
            for s, d in zip(series[mo], series["direct"]):
                p = float(np.max(np.abs(d[q])))
                r.append(float(np.max(np.abs(s[q] - d[q])) / p) if p > 0 else float("nan"))
            rel[mo][q] = r
    main = [q for q in ("err_pos_m", "err_north_m", "err_east_m", "err_vn_mps", "err_ve_mps") if q in quantities]
    worst = {mo: [float(np.nanmax([rel[mo][q][i] for q in main])) if main else float("nan")
                  for i in range(len(mags))] for mo in rel}
    return {
        "key": key, "index": index, "magnitudes": mags, "quantities": list(quantities), "models": models,
        "peak": peak, "rel_diff": rel, "worst": worst,
        "t_s": np.asarray(series["direct"][0]["t_s"], dtype=float),
        "series": {mo: {q: np.array([s[q] for s in series[mo]]) for q in quantities} for mo in models},
    }
