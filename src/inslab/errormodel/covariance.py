"""Covariance analysis of the linear error model: the 2-sigma envelope of every error column
and each error source's share of it, without Monte Carlo.

The linear error equations of the scenario's system (the registry
:data:`inslab.errormodel.models.LINEAR_MODELS`: orthodromic, :mod:`.linear`, state dx of 8:
dV_xi, dV_eta, alpha, beta; geographic, :mod:`.geographic_linear`, 7: dphi, dlambda, dv_E,
dv_N, alpha)

    dx' = F(t) dx + B(t) e + (noise inputs),   dx(0) = G e,   y = H(t) dx

are augmented with

- the 26 random constants e (:mod:`inslab.errors` layout, e ~ N(0, diag sigma^2), e' = 0):
  their effect is the sensitivity S(t) = d dx / d e (8 x 26), S' = F S + B, S(0) = G, and
  the covariance S diag(sigma^2) S^T;
- the random sensor errors of ``scenario.noise`` (:mod:`inslab.noise`), one group of states
  per kind: white rate / acceleration noise (angle and velocity random walk) entering the
  gyro-drift and accelerometer-bias columns of B directly; a first-order Gauss-Markov state
  per axis (s' = -s/T + w, PSD 2 sigma^2/T, s(0) ~ N(0, sigma^2)); a rate random walk state
  per axis (r' = w, PSD K^2, r(0) = 0).

The kinds are independent of each other and of the constants, so the covariance of dx is the
sum of one covariance per source, and the variance of each output column splits exactly into
the sources' shares (the error budget).

With ``[alignment]`` (docs/alignment.md, "Alignment covariance and the hand-off") the alignment
is analysed first (:mod:`inslab.alignment.covariance`) and navigation starts from the joint
state at its end (:func:`aligned_start`, a :class:`CovarianceStart`): G's platform-angle rows
are the alignment's sensitivity, each noise group's initial covariance is the joint one of
(dx, its shaping states, and for double gyrocompassing with ``compensate_drift`` three constant
states holding the subtracted east-drift estimate), and B becomes B (I + C) for the
compensation. ``initial_covariance`` adds a source ``"initial"``: a given covariance of dx(0).

Discretisation: parked (F, B constant), exactly on the output interval: the matrix exponential
of F with B appended, and Van Loan's exponential of [[-A, G Q G^T], [0, A^T]] dt for each noise
group (one expm per output interval), then every output time by one step of the time-invariant
recursions S <- Phi S + Gamma, P <- Phi_z P Phi_z^T + Q_d in a numba kernel that forms only
the output rows' variances; S and the groups' dx covariances on first use
(:mod:`.covariance_parked`). Moving: along the reference trajectory of the direct run
(the same truth), the sensitivity and the covariance ODE P' = A P + P A^T + G Q G^T by the
classical RK4 method with steps of up to 10 s, the reference sampled at the steps' ends and
middles (:func:`propagate_moving`, a numba kernel;
:func:`propagate_moving_numpy` is its plain twin).
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from inslab.errormodel import linear as L
from inslab.errormodel import models as M
from inslab.errors import FACTOR_OFFSET, FACTORS, N_ERROR_PARAMS, ErrorFactors  # noqa: F401
from inslab.motion import plan_motion
from inslab.scenario import NoiseSettings, Scenario  # noqa: F401
from inslab.errormodel._propagation import (  # noqa: F401  (re-exported)
    _powers_apply,
    _rows_times,
    van_loan,
    _psd_factor,
    _series_variance,
)
from inslab.errormodel.covariance_sources import (  # noqa: F401  (re-exported)
    COLUMNS,
    DERIVED,
    ROWS,
    N_COL,
    RAD2ARCMIN,
    output_matrix,
    NoiseGroup,
    noise_groups,
    constant_sources,
    VarianceTable,
    _constant_variance,
    CovarianceStart,
)
from inslab.errormodel.covariance_result import (  # noqa: F401  (re-exported)
    CovarianceResult,
    Deferred,
    ENVELOPE_PANELS,
    BUDGET_COLUMNS,
    plot_covariance,
)
from inslab.errormodel.covariance_parked import (  # noqa: F401  (re-exported)
    ParkedSystem,
    _parked,
    parked_series,
)
from inslab.errormodel.covariance_moving import (  # noqa: F401  (re-exported)
    MAX_INTERVAL,
    CORRELATION_STEP_FRACTION,
    _lyap,
    _sens,
    _stage,
    propagate_moving,
    propagate_moving_groups,
    propagate_moving_numpy,
    covariance_grid,
    kernel_groups,
    _moving,
    start_cross_moving,
)


def aligned_start(scenario: Scenario, sigmas: ErrorFactors, model: M.LinearModel):
    """The alignment covariance of ``scenario`` (its ``[alignment]``) and the navigation start
    it hands over: (:class:`inslab.alignment.covariance.AlignmentCovariance`,
    :class:`CovarianceStart`).

    - constants: G's platform-angle rows are the alignment's sensitivity of alpha at its end;
    - double gyrocompassing with ``compensate_drift``: the navigation's gyro drift is
      d - d_E (sin chi, -cos chi, 0) (platform axes, chi the start track): C = -east d(d_E)/de
      for the constants; for each noise group three constant states (one per gyro axis,
      entering the gyro rows) holding -d_E east;
    - noise: each group's initial covariance is the joint one at the alignment's end: the
      platform-angle rows, the shaping states continuing (the same processes), the constant
      states, with every cross-covariance.
    """
    from inslab.alignment.covariance import alignment_covariance

    from inslab.alignment.run import platform_track

    # the alignment levels and gyrocompasses in the axes the platform holds (geographic: east, north)
    acov = alignment_covariance(scenario.replace(start=replace(scenario.start, track=platform_track(scenario))), sigmas)
    comp = acov.double and bool(getattr(scenario.alignment, "compensate_drift", True))
    rows, n = model.gyro_rows, model.n_state
    drift = None
    if comp:
        o = FACTOR_OFFSET["gyro_drift"]
        drift = np.zeros((N_ERROR_PARAMS, N_ERROR_PARAMS))
        drift[o:o + 3] = -np.outer(acov.east, acov.sensitivity[3])
    groups = []
    for grp in noise_groups(scenario.noise, model):
        g = replace(grp, const_rows=tuple(rows) if comp else ())
        ns = g.n_shaping
        J = np.zeros((g.nz, 4 + ns))          # the group's state from the alignment's end state
        J[list(rows), [0, 1, 2]] = 1.0
        J[n:n + ns, 4:] = np.eye(ns)
        if comp:
            J[n + ns:, 3] = -acov.east
        groups.append(replace(g, P0=J @ acov.end_covariance[grp.name] @ J.T))
    return acov, CovarianceStart(tuple(groups), acov.sensitivity[:3].copy(), drift, tuple(rows))


def _initial_covariance(P, model: M.LinearModel) -> np.ndarray | None:
    """``initial_covariance`` checked: an (n x n) finite symmetric positive semi-definite
    matrix (tolerances relative to sqrt(P_ii P_jj): the entries have mixed units)."""
    if P is None:
        return None
    n = model.n_state
    what = f"an ({n} x {n}) covariance of the navigation's initial error state dx(0) = ({', '.join(model.state)})"
    try:
        P = np.array(P, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"initial_covariance: expected {what}, got {type(P).__name__}") from None
    if P.shape != (n, n):
        raise ValueError(f"initial_covariance: expected {what}, got shape {P.shape}")
    if not np.all(np.isfinite(P)):
        raise ValueError(f"initial_covariance: expected {what} with finite entries")
    d = np.diag(P).copy()
    if np.any(d < 0.0):
        raise ValueError(f"initial_covariance: expected {what}: positive semi-definite, but the variance of "
                         f"{model.state[int(np.argmin(d))]} is negative ({d.min():g})")
    s = np.sqrt(d)
    scale = np.outer(s, s)
    if np.any(np.abs(P - P.T) > 1e-10 * scale + 1e-300):
        i, j = np.unravel_index(np.argmax(np.abs(P - P.T) - 1e-10 * scale), P.shape)
        raise ValueError(f"initial_covariance: expected {what}: symmetric, but entry [{i}, {j}] = {P[i, j]:g} "
                         f"and [{j}, {i}] = {P[j, i]:g}")
    on = s > 0.0
    if np.any(P[~on] != 0.0) or np.any(P[:, ~on] != 0.0):
        raise ValueError(f"initial_covariance: expected {what}: positive semi-definite, but a state with zero "
                         "variance has a non-zero covariance")
    w = np.linalg.eigvalsh(P[np.ix_(on, on)] / scale[np.ix_(on, on)]) if on.any() else np.zeros(1)
    if w.min() < -1e-9:
        raise ValueError(f"initial_covariance: expected {what}: positive semi-definite, but its correlation "
                         f"matrix has the eigenvalue {w.min():.3g}")
    return 0.5 * (P + P.T)


# -- the API -----------------------------------------------------------------------------------
def covariance(scenario, sigmas: ErrorFactors | None = None, *, method: str = "auto",
               reference=None, max_interval: float = MAX_INTERVAL, initial_covariance=None) -> CovarianceResult:
    """The covariance analysis of a scenario: the 1-sigma and 2-sigma of every error column of
    the direct run at its output times, and each source's share of the variance.

    Parameters
    ----------
    scenario : Scenario, dict, str or Path
        Anything :func:`inslab.load_scenario` accepts; its ``noise`` gives the random sensor
        errors, its ``errors`` only shift the mean (they do not change the covariance of the
        linear model). With ``[alignment]`` the analysis covers the alignment
        (:mod:`inslab.alignment.covariance`) and navigation starts from the joint state at its
        end (:func:`aligned_start`; the ``tilt`` and ``azimuth`` sigmas are then not used:
        the platform angles are what the alignment leaves).
    sigmas : ErrorFactors, optional
        1-sigma of the random constants [SI] (a ``--sigma-file``); default: none.
    method : {"auto", "expm", "rk4"}
        "expm" (parked only): exact on the output interval; "rk4": along the reference
        trajectory; "auto": expm when parked, else rk4.
    reference : Reference or GeoReference, optional
        A reference trajectory to reuse (``rk4``; the system model's ``reference_trajectory``:
        :func:`.linear.reference_trajectory`, :func:`.geographic_linear.reference_trajectory`).
    max_interval : float
        Largest RK4 step of the ``rk4`` propagation [s] (:func:`covariance_grid`).
    initial_covariance : array_like (n, n), optional
        A covariance of the navigation's initial error state dx(0) (the system model's state,
        n = 8 orthodromic, 7 geographic; SI): any symmetric positive semi-definite matrix, a
        source of its own, ``"initial"``, independent of the constants and the noise.

    Returns
    -------
    CovarianceResult
    """
    if not isinstance(scenario, Scenario):
        from inslab.config import load_scenario

        scenario = load_scenario(scenario)
    if sigmas is None:
        sigmas = ErrorFactors()
    model = M.linear_model(scenario)
    P_init = _initial_covariance(initial_covariance, model)
    plan = plan_motion(scenario)
    if scenario.run.duration is None:
        scenario = scenario.replace(run=replace(scenario.run, duration=plan.duration))
    aligned = None
    nav = scenario
    if scenario.alignment is not None:
        # the platform angles at t = 0 are what the alignment leaves (their sigmas are not used)
        sigmas = replace(sigmas, tilt=(0.0, 0.0), azimuth=0.0)
        aligned, start = aligned_start(scenario, sigmas, model)
        nav = scenario.replace(alignment=None)
    else:
        start = CovarianceStart(tuple(noise_groups(scenario.noise, model)))
    if P_init is not None:
        start = replace(start, groups=start.groups + (
            NoiseGroup("initial", (), False, (), (), (), model.n_state, P0=P_init),))
    t_out = L._output_grid(nav, plan)
    parked = L._is_parked(plan)
    if method == "auto":
        method = "expm" if parked else "rk4"
    extras: dict = {}
    if method == "expm":
        if not parked:
            raise ValueError("covariance: method 'expm' needs a parked scenario (constant F)")
        variance, S, ncov = _parked(nav, sigmas, t_out, model, start, extras)
    elif method == "rk4":
        variance, S, ncov = _moving(nav, sigmas, t_out, reference, max_interval, model, start, extras)
    else:
        raise ValueError(f"covariance: unknown method {method!r}; expected auto, expm or rk4")
    return CovarianceResult(scenario, sigmas, t_out, variance, method, S, ncov, aligned,
                            extras["rows"], extras.get("cross", {}), extras.get("noise_covariance", ncov))
