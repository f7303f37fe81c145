"""The linear error equations of the geographic (I-21 type) system, written by hand.

The variation of the geographic computer's equations of real operation
(``docs/theory/i21.md``, "Equations of real operation") about the ideal ones: real = ideal +
small variation, products of small quantities dropped. The derivation is written out in
``docs/theory/i21.md`` ("Linear error equations"); :mod:`.geographic_symbolic` repeats it
mechanically with SymPy and the tests check that both agree.

State (7), every component real - ideal, in the order of the real computer's state
(:class:`inslab.mechanization.geographic.GeographicSystem`), so that dx is exactly the
difference of the direct run's raw states:

====  ============  ======  ============================================================
idx   name          unit    meaning
====  ============  ======  ============================================================
0, 1  dphi, dlam    rad     latitude and longitude errors of the computer
2, 3  dv_E, dv_N    m/s     errors of the computed ground velocity
4-6   alpha x-z     rad     platform angles about east, north, up relative to the ideal
                            geographic trihedron
====  ============  ======  ============================================================

The equations (``e`` the packed factor vector of :mod:`inslab.errors`)::

    d(dx)/dt = F(ref) dx + B(ref) e + f(ref),   dx(0) = G e,   columns = H(ref) dx,

``f`` not zero only when a ``[model]`` switch makes the computer's Earth or Coriolis term
differ from the truth's. ``ref`` is a :class:`GeoReference`: the ideal computer's state and
the true specific force in the geographic axes, at one time or along a trajectory (every
function broadcasts over leading dimensions). The output map H is exact (the direct run's
error columns are linear in the state differences), so the only approximation is in F, B.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import ClassVar

import numpy as np

from inslab._kernels import twin as _k
from inslab.errormodel import linear_equations as L
from inslab.errormodel.linear_equations import ERROR_COLUMNS as COLUMNS, ROWS
from inslab.errormodel import linear_reference as LR
from inslab.errormodel.reference_base import TrajectoryReference
from inslab.errors import FACTOR_OFFSET, N_ERROR_PARAMS
from inslab.motion import plan_motion
from inslab.scenario import NoiseSettings, Scenario

#: names of the error-state components
STATE = ("dphi", "dlambda", "dv_E", "dv_N", "alpha_x", "alpha_y", "alpha_z")
N_STATE = 7
IA = slice(4, 7)
RAD2ARCMIN = L.RAD2ARCMIN


@dataclass(frozen=True)
class GeoReference(TrajectoryReference):
    """The reference (ideal) state of the geographic computer and the true specific force.

    All arrays share the leading shape ``S`` (``()`` one time, ``(n,)`` a trajectory).

    Attributes
    ----------
    t : numpy.ndarray
        Time [s].
    x : numpy.ndarray
        Ideal state phi, lambda [rad], v_E, v_N [m/s], shape S + (4,).
    h, hdot : numpy.ndarray
        True altitude [m] and vertical velocity [m/s].
    f : numpy.ndarray
        True specific force f_E, f_N, f_U [m/s^2] (the truth's apparent acceleration rotated
        by the true track angle), shape S + (3,).
    E_true, E_comp : numpy.ndarray
        Packed Earth vectors of the truth / ideal computer and of the real computer.
    f_left, hdot_left : numpy.ndarray or None
        Left limits of ``f`` and ``hdot`` at the samples (None: continuous).
    """

    t: np.ndarray
    x: np.ndarray
    h: np.ndarray
    hdot: np.ndarray
    f: np.ndarray
    E_true: np.ndarray = field(repr=False)
    E_comp: np.ndarray = field(repr=False)
    f_left: np.ndarray | None = field(default=None, repr=False)
    hdot_left: np.ndarray | None = field(default=None, repr=False)

    _SAMPLED: ClassVar[tuple[str, ...]] = ("t", "x", "h", "hdot", "f")
    _LEFT: ClassVar[dict[str, str]] = {"f": "f_left", "hdot": "hdot_left"}

    def constant(self, t: np.ndarray) -> "GeoReference":
        """This one-time reference repeated at the times ``t`` (the parked case)."""
        n = len(t)
        return GeoReference(t=np.asarray(t, dtype=float), x=np.broadcast_to(self.x, (n, 4)).copy(),
                            h=np.full(n, float(self.h)), hdot=np.full(n, float(self.hdot)),
                            f=np.broadcast_to(self.f, (n, 3)).copy(), E_true=self.E_true, E_comp=self.E_comp)

    @property
    def lat(self) -> np.ndarray:
        return self.x[..., 0]


class _Terms:
    """One computer's quantities at the reference (Earth vector E): radii M + h, N + h and
    their derivatives dM/dphi, dN/dphi; the absolute rate omega (E, N, U); the Coriolis +
    transport term C (E, N); their Jacobians with respect to (dphi, dv_E, dv_N)."""

    def __init__(self, ref: GeoReference, E: np.ndarray):
        phi, vE, vN = ref.x[..., 0], ref.x[..., 2], ref.x[..., 3]
        h = np.asarray(ref.h, dtype=float)
        hd = np.asarray(ref.hdot, dtype=float)
        U = float(E[_k.E_U])
        Rm, Rn, Mp, Np = L._nav_radii(E, phi, h)
        s, c = np.sin(phi), np.cos(phi)
        tp = s / c
        zero = np.zeros_like(phi)
        self.U, self.Rm, self.Rn, self.Mp, self.Np, self.c, self.tp = U, Rm, Rn, Mp, Np, c, tp
        # rates: rho (transport) and omega = U + rho; w = 2 U + rho of the Coriolis term
        rE, rN, rU = -vN / Rm, vE / Rn, vE * tp / Rn
        self.om = np.stack([rE, U * c + rN, U * s + rU], -1)
        # d rho / d(dphi, dv_E, dv_N)
        drho = np.stack([
            np.stack([vN * Mp / (Rm * Rm), zero, -1.0 / Rm], -1),
            np.stack([-vE * Np / (Rn * Rn), 1.0 / Rn, zero], -1),
            np.stack([vE * (1.0 / (c * c * Rn) - tp * Np / (Rn * Rn)), tp / Rn, zero], -1),
        ], -2)
        dUe = np.stack([np.stack([zero, zero, zero], -1), np.stack([-U * s, zero, zero], -1),
                        np.stack([U * c, zero, zero], -1)], -2)   # d(U cos phi, U sin phi)
        self.dom = drho + dUe
        dw = drho + 2.0 * dUe
        wE, wN, wU = rE, 2.0 * U * c + rN, 2.0 * U * s + rU
        self.cW = float(E[_k.E_CORIOLIS] != _k.CORIOLIS_NONE)
        # C_E = w_N hdot - w_U v_N,  C_N = w_U v_E - w_E hdot
        self.C = self.cW * np.stack([wN * hd - wU * vN, wU * vE - wE * hd], -1)
        dC = np.empty(np.shape(phi) + (2, 3))
        dC[..., 0, :] = hd[..., None] * dw[..., 1, :] - vN[..., None] * dw[..., 2, :]
        dC[..., 0, 2] -= wU
        dC[..., 1, :] = vE[..., None] * dw[..., 2, :] - hd[..., None] * dw[..., 0, :]
        dC[..., 1, 1] += wU
        self.dC = self.cW * dC
        # the coordinate rates and their Jacobians
        self.nav = np.stack([vN / Rm, vE / (Rn * c)], -1)
        self.dnav = np.stack([
            np.stack([-vN * Mp / (Rm * Rm), zero, 1.0 / Rm], -1),
            np.stack([vE / (Rn * c) * (tp - Np / Rn), 1.0 / (Rn * c), zero], -1),
        ], -2)


# the columns (dphi, dv_E, dv_N) of the state the rates depend on
_NAV_COLS = [0, 2, 3]


def F(ref: GeoReference) -> np.ndarray:
    """The 7x7 dynamics matrix, shape S + (7, 7) (rows, columns in :data:`STATE` order).

    The computer's model (``ref.E_comp``) gives the Jacobians of the real equations; the
    platform's kinematics use the ideal rate (alpha' = ... - omega x alpha).
    """
    S = ref.shape
    c = _Terms(ref, ref.E_comp)
    om_t = _Terms(ref, ref.E_true).om
    fE, fN, fU = ref.f[..., 0], ref.f[..., 1], ref.f[..., 2]
    Fm = np.zeros(S + (7, 7))
    Fm[..., 0:2, _NAV_COLS] = c.dnav
    Fm[..., 2:4, _NAV_COLS] = -c.dC
    # measured specific force in platform axes: (f_E + az f_N - ay f_U, -az f_E + f_N + ax f_U)
    Fm[..., 2, 5] = -fU
    Fm[..., 2, 6] = fN
    Fm[..., 3, 4] = fU
    Fm[..., 3, 6] = -fE
    Fm[..., 4:7, _NAV_COLS] = c.dom
    Fm[..., 4:7, 4:7] = -L.cross_matrix(om_t)
    return Fm


def B(ref: GeoReference) -> np.ndarray:
    """The 7 x n_err input matrix, shape S + (7, 26) (packed order of :mod:`inslab.errors`;
    index 0 of a pair is the east / x channel, 1 the north / y channel)."""
    S = ref.shape
    c = _Terms(ref, ref.E_comp)
    o = FACTOR_OFFSET
    Bm = np.zeros(S + (7, N_ERROR_PARAMS))
    fh = ref.f[..., :2]
    vdot = fh - c.C
    for i in range(3):
        Bm[..., 4 + i, o["gyro_drift"] + i] = 1.0
        Bm[..., 4 + i, o["correction_gain"] + i] = c.om[..., i]
    for i in range(2):
        Bm[..., 2 + i, o["accel_bias"] + i] = 1.0
        Bm[..., 2 + i, o["integrator1_offset"] + i] = 1.0
        Bm[..., 2 + i, o["accel_scale"] + i] = fh[..., i]
        Bm[..., 2 + i, o["integrator1_gain"] + i] = vdot[..., i]
    # integrator 2: index 0 -> lambda (row 1), index 1 -> phi (row 0)
    Bm[..., 1, o["integrator2_offset"]] = 1.0
    Bm[..., 0, o["integrator2_offset"] + 1] = 1.0
    Bm[..., 1, o["integrator2_gain"]] = c.nav[..., 1]
    Bm[..., 0, o["integrator2_gain"] + 1] = c.nav[..., 0]
    return Bm


def forcing(ref: GeoReference) -> np.ndarray:
    """f (7): the real computer's right-hand side minus the ideal one at the reference with
    zero factors (zero unless ``[model] earth`` or ``coriolis`` differ from the truth)."""
    c = _Terms(ref, ref.E_comp)
    tt = _Terms(ref, ref.E_true)
    f = np.zeros(ref.shape + (7,))
    f[..., 0:2] = c.nav - tt.nav
    f[..., 2:4] = -(c.C - tt.C)
    f[..., 4:7] = c.om - tt.om
    return f


def initial_matrix(ref0: GeoReference) -> np.ndarray:
    """G (7 x n_err): the real computer starts at the ideal state plus the initial errors
    (docs/theory/i21.md; ``track_input`` has no meaning here and no column)."""
    o = FACTOR_OFFSET
    G = np.zeros(ref0.shape + (7, N_ERROR_PARAMS))
    G[..., 0, o["position"]] = 1.0
    G[..., 1, o["position"] + 1] = 1.0
    G[..., 2, o["velocity"]] = 1.0
    G[..., 3, o["velocity"] + 1] = 1.0
    G[..., 4, o["tilt"]] = 1.0
    G[..., 5, o["tilt"] + 1] = 1.0
    G[..., 6, o["azimuth"]] = 1.0
    return G


def initial_offset(ref0: GeoReference) -> np.ndarray:
    """d0 (7): zero (the geographic computer's initial state does not depend on its Earth
    model)."""
    return np.zeros(ref0.shape + (7,))


def output_rows(ref: GeoReference) -> np.ndarray:
    """The rows (S + (11, 7)) giving the error columns (:data:`.models.ROWS`: the direct run's
    error columns in their units, then the heading error) from dx. Exactly the direct
    output's formulas (:func:`inslab.mechanization.geographic.geographic_output_columns`),
    which are linear in the state differences: err_north = dphi (M + h), err_east =
    dlambda (N + h) cos phi on the true Earth, err_track = heading error = alpha_z."""
    S = ref.shape
    phi = ref.x[..., 0]
    Rm, Rn, _, _ = L._nav_radii(ref.E_true, phi, np.asarray(ref.h, dtype=float))
    out = np.zeros(S + (len(ROWS), 7))
    r = {n: i for i, n in enumerate(ROWS)}
    out[..., r["err_lat_arcmin"], 0] = RAD2ARCMIN
    out[..., r["err_lon_arcmin"], 1] = RAD2ARCMIN
    out[..., r["err_north_m"], 0] = Rm
    out[..., r["err_east_m"], 1] = Rn * np.cos(phi)
    out[..., r["err_track_arcmin"], 6] = RAD2ARCMIN
    out[..., r["err_vn_mps"], 3] = 1.0
    out[..., r["err_ve_mps"], 2] = 1.0
    for i, ax in enumerate("xyz"):
        out[..., r[f"alpha_{ax}_arcmin"], 4 + i] = RAD2ARCMIN
    out[..., r["err_heading_arcmin"], 6] = RAD2ARCMIN
    return out


def output_columns(ref: GeoReference, x: np.ndarray) -> dict[str, np.ndarray]:
    """The error columns (units as named) from states x (S + (7,))."""
    y = L._matvec(output_rows(ref), x)
    cols = {"t_s": np.asarray(ref.t, dtype=float)}
    for i, name in enumerate(COLUMNS):
        cols[name] = y[..., i]
    return cols


# -- reference trajectories ------------------------------------------------------------------
def specific_force_enu(a: np.ndarray, u6: np.ndarray) -> np.ndarray:
    """The true apparent acceleration (n, 3) a_xi, a_eta, a_zeta rotated into east, north, up
    by the true track angle of the true cosines u6 (n, 6) (docs/theory/i21.md, "Frame")."""
    u11, u21 = u6[:, 0], u6[:, 1]
    r = np.hypot(u11, u21)
    cc, sc = u11 / r, u21 / r
    return np.stack([a[:, 0] * sc - a[:, 1] * cc, a[:, 0] * cc + a[:, 1] * sc, a[:, 2]], -1)


def _reference_from_shared(scenario: Scenario, plan, shared: np.ndarray) -> GeoReference:
    from inslab.mechanization.common import earth_vectors

    E_true, E_comp = earth_vectors(scenario)
    t = shared[:, 0].copy()
    u6 = shared[:, 1:7]
    legs = np.asarray(plan.legs, dtype=float)
    acc, hd = LR.truth_accelerations(u6, t, legs, E_true, "right")
    acc_l, hd_l = LR.truth_accelerations(u6, t, legs, E_true, "left")
    same = np.array_equal(acc, acc_l) and np.array_equal(hd, hd_l)
    return GeoReference(t=t, x=shared[:, 10:14].copy(), h=shared[:, 7].copy(), hdot=hd,
                        f=specific_force_enu(acc, u6), E_true=E_true, E_comp=E_comp,
                        f_left=None if same else specific_force_enu(acc_l, u6),
                        hdot_left=None if same else hd_l)


def reference_initial(scenario: Scenario) -> GeoReference:
    """The reference at t = 0: the geographic system's own initial states with zero errors."""
    from inslab.mechanization import geographic

    plan = plan_motion(scenario)
    truth, ideal, _ = geographic._initial_states(scenario, plan, np.zeros((1, N_ERROR_PARAMS)))
    row = np.zeros((1, 14))
    row[0, 1:7] = truth
    row[0, 7] = scenario.start.altitude
    row[0, 10:14] = ideal
    return _reference_from_shared(scenario, plan, row).at(0)


def reference_trajectory(scenario: Scenario, interval: float | None = None) -> GeoReference:
    """The reference along the motion: the ideal geographic computer of a direct run with zero
    errors (same step and scheme), every ``interval`` seconds (default
    :func:`.linear.reference_interval`), the true specific force recomputed at each sample by
    the kernel's ``truth_signals``."""
    from inslab.scenario import ErrorFactors
    from inslab.simulation import run_direct

    if interval is None:
        interval = LR.reference_interval(scenario)
    sc = scenario.replace(run=replace(scenario.run, output_interval=interval), errors=ErrorFactors(),
                          noise=NoiseSettings())
    st = run_direct(sc, np.zeros((1, N_ERROR_PARAMS)))
    return _reference_from_shared(sc, st.plan, st.shared)


def schuler_frequency(ref0: GeoReference) -> float:
    """sqrt(g / sqrt(M N)) at the reference [rad/s] (for the docs and tests)."""
    Rm, Rn, _, _ = L._nav_radii(ref0.E_true, ref0.lat, ref0.h)
    return math.sqrt(float(ref0.f[..., 2]) / math.sqrt(float(Rm * Rn)))
