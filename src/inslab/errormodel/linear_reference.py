"""The orthodromic linear model's reference trajectory (from the system's own zero-error direct
run), its output columns and result, the output grid, and the direct scheme's propagator."""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from inslab._kernels import twin as _k
from inslab.errors import N_ERROR_PARAMS
from inslab.motion import plan_motion
from inslab.scenario import NoiseSettings, Scenario
from inslab.errormodel.linear_equations import (
    H,
    IA,
    IB,
    RAD2ARCMIN,
    Reference,
    _matvec,
    initial_matrix,
    initial_offset,
    output_offset,
)


def initial_state(scenario: Scenario, ref0: Reference | None = None) -> np.ndarray:
    """dx(0) (8) of a scenario: G e + d0 at the initial reference."""
    if ref0 is None:
        ref0 = reference_initial(scenario)
    return initial_matrix(ref0) @ scenario.errors.packed() + initial_offset(ref0)


# -- reference trajectories ------------------------------------------------------------------
def _is_parked(plan) -> bool:
    L = plan.legs
    return bool(np.all(L[:, 1] == 0.0) and np.all(L[:, 2] == 0.0) and np.all(L[:, 6] == 0.0))


def _leg_index(legs: np.ndarray, t: np.ndarray, side: str) -> np.ndarray:
    """Leg of each time: side "right" the leg that starts at or before t (the right limit at a
    leg boundary), "left" the leg of the times just before t (the left limit)."""
    i = np.searchsorted(legs[:, 0], t, side="right" if side == "right" else "left") - 1
    return np.clip(i, 0, legs.shape[0] - 1)


def truth_accelerations(u6: np.ndarray, t: np.ndarray, legs: np.ndarray, E: np.ndarray,
                        side: str = "right") -> tuple[np.ndarray, np.ndarray]:
    """True apparent accelerations a_xi, a_eta, a_zeta (n, 3) [m/s^2] and hdot (n,) [m/s].

    docs/model.md "The truth", evaluated by the kernel's own ``truth_signals`` (one formula
    for the direct run and the error model) from the true cosines ``u6`` (n, 6: columns 1, 2)
    at times ``t`` on the leg table ``legs``; ``side`` picks the limit at a leg boundary
    (see :func:`_leg_index`).
    """
    t = np.ascontiguousarray(np.asarray(t, dtype=float))
    i = _leg_index(legs, t, side).astype(np.int64)
    out = np.empty((t.size, 5))
    _k.truth_signals_at(np.ascontiguousarray(u6, dtype=float), t, np.ascontiguousarray(legs, dtype=float),
                        i, E, out)
    return out[:, :3].copy(), out[:, 3].copy()


def _reference_from_shared(scenario: Scenario, plan, shared: np.ndarray) -> Reference:
    from inslab.simulation import earth_vectors

    E_true, E_comp = earth_vectors(scenario)
    t = shared[:, 0].copy()
    ideal = shared[:, 10:18]
    c1, c2 = ideal[:, 0:3], ideal[:, 3:6]
    u = np.stack([c1, c2, np.cross(c1, c2)], -1)
    legs = np.asarray(plan.legs, dtype=float)
    acc, hd = truth_accelerations(shared[:, 1:7], t, legs, E_true, "right")
    acc_l, hd_l = truth_accelerations(shared[:, 1:7], t, legs, E_true, "left")
    same = np.array_equal(acc, acc_l) and np.array_equal(hd, hd_l)
    return Reference(t=t, u=u, V=ideal[:, 6:8].copy(), h=shared[:, 7].copy(), hdot=hd, a=acc,
                     E_true=E_true, E_comp=E_comp, a_left=None if same else acc_l,
                     hdot_left=None if same else hd_l)


def reference_initial(scenario: Scenario) -> Reference:
    """The reference at t = 0 (ideal initial state, true accelerations at t = 0)."""
    from inslab.simulation import earth_vectors, initial_states

    plan = plan_motion(scenario)
    E_true, E_comp = earth_vectors(scenario)
    truth, ideal, _ = initial_states(scenario, plan, np.zeros((1, N_ERROR_PARAMS)), E_true, E_comp)
    row = np.zeros((1, 18))
    row[0, 1:7] = truth
    row[0, 7] = scenario.start.altitude
    row[0, 10:18] = ideal
    return _reference_from_shared(scenario, plan, row).at(0)


def reference_interval(scenario: Scenario, max_interval: float = 1.0) -> float:
    """The reference sampling interval: the largest whole multiple of the step that divides
    the output interval and is at most ``max_interval`` (at least one step) [s]."""
    run = scenario.run
    dec = run.decimation
    best = 1
    for d in range(1, dec + 1):
        if dec % d == 0 and d * run.step <= max_interval + 1e-12:
            best = d
    return best * run.step


def reference_trajectory(scenario: Scenario, interval: float | None = None) -> Reference:
    """The reference along the scenario's motion: the ideal solution of a direct run with zero
    errors (same step and scheme), sampled every ``interval`` seconds (a whole multiple of the
    step dividing the output interval; default :func:`reference_interval`), with the true
    accelerations recomputed at each sample by the kernel's ``truth_signals``."""
    from inslab.scenario import ErrorFactors
    from inslab.simulation import run_direct

    if interval is None:
        interval = reference_interval(scenario)
    sc = scenario.replace(run=replace(scenario.run, output_interval=interval), errors=ErrorFactors(),
                          noise=NoiseSettings())
    st = run_direct(sc, np.zeros((1, N_ERROR_PARAMS)))
    return _reference_from_shared(sc, st.plan, st.shared)


# -- outputs to columns ----------------------------------------------------------------------
def output_columns(ref: Reference, x: np.ndarray) -> dict[str, np.ndarray]:
    """The error columns (units as named, like the direct Result's) from states x (n, 8)."""
    y = _matvec(H(ref), x) + output_offset(ref)
    return {
        "t_s": np.asarray(ref.t, dtype=float),
        "err_lat_arcmin": y[..., 0] * RAD2ARCMIN,
        "err_lon_arcmin": y[..., 1] * RAD2ARCMIN,
        "err_north_m": y[..., 5],
        "err_east_m": y[..., 6],
        "err_track_arcmin": y[..., 2] * RAD2ARCMIN,
        "err_vn_mps": y[..., 3],
        "err_ve_mps": y[..., 4],
        "alpha_x_arcmin": x[..., 2] * RAD2ARCMIN,
        "alpha_y_arcmin": x[..., 3] * RAD2ARCMIN,
        "alpha_z_arcmin": x[..., 4] * RAD2ARCMIN,
    }


@dataclass
class LinearResult:
    """The solution of the linear error equations.

    Attributes
    ----------
    scenario : Scenario
    columns : dict of str to numpy.ndarray
        ``t_s`` and :data:`ERROR_COLUMNS` at the direct run's output times, same units.
    x : numpy.ndarray
        (n_out, 8) error state (:data:`STATE`) [SI].
    reference : Reference
        The reference at the output times.
    method : str
        "expm" (constant F: exact discretisation) or "rk4" (fixed step along the trajectory).
    system : str
        The system whose error equations were solved (``x`` is that model's error state:
        :data:`STATE` for "orthodromic", :data:`.geographic_linear.STATE` for "geographic").
    """

    scenario: Scenario
    columns: dict
    x: np.ndarray
    reference: Reference
    method: str
    system: str = "orthodromic"

    @property
    def t_s(self) -> np.ndarray:
        return self.columns["t_s"]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    @property
    def beta(self) -> np.ndarray:
        """beta (n, 3) [rad]."""
        return self.x[:, IB]

    @property
    def psi(self) -> np.ndarray:
        """psi = alpha - beta (n, 3) [rad]."""
        return self.x[:, IA] - self.x[:, IB]


def _output_grid(scenario: Scenario, plan):
    run = scenario.run
    n_steps = int(round(plan.duration / run.step))
    n_out = n_steps // run.decimation + 1
    return np.arange(n_out) * run.decimation * run.step


def scheme_propagator(A: np.ndarray, tau: float, tableau) -> np.ndarray:
    """One step of an explicit Runge-Kutta ``tableau`` on x' = A x (A constant): the matrix
    R(tau A) = I + sum_j (b^T a^(j-1) 1) (tau A)^j, the scheme's stability polynomial.

    Applied to the augmented matrix [F g; 0 0] it is exactly what the direct simulation's
    scheme does to the (linearised) error equations at rest."""
    a = np.asarray(tableau.a, dtype=float)
    b = np.asarray(tableau.b, dtype=float)
    n = A.shape[0]
    R = np.eye(n)
    Z = np.eye(n)
    v = np.ones(len(b))
    for _ in range(len(b)):
        Z = Z @ (tau * A)
        R = R + float(b @ v) * Z
        v = a @ v
    return R
