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
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from inslab._kernels import twin as _k
from inslab.errors import FACTOR_OFFSET, N_ERROR_PARAMS
from inslab.motion import plan_motion
from inslab.scenario import NoiseSettings, Scenario

#: names of the error-state components
STATE = ("dV_xi", "dV_eta", "alpha_x", "alpha_y", "alpha_z", "beta_x", "beta_y", "beta_z")
N_STATE = 8
IV = slice(0, 2)
IA = slice(2, 5)
IB = slice(5, 8)
#: names of the outputs of :func:`H`
OUTPUTS = ("dlat", "dlon", "dtrack", "dvn", "dve", "north_m", "east_m")

RAD2ARCMIN = 180.0 * 60.0 / math.pi

#: the error columns a :class:`LinearResult` has (the same as the direct Result's)
ERROR_COLUMNS = (
    "err_lat_arcmin", "err_lon_arcmin", "err_north_m", "err_east_m", "err_track_arcmin",
    "err_vn_mps", "err_ve_mps", "alpha_x_arcmin", "alpha_y_arcmin", "alpha_z_arcmin",
)


# -- the reference ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Reference:
    """The reference (ideal) state about which the equations are linearised.

    All arrays share the leading shape ``S`` (``()`` for one time, ``(n,)`` for a trajectory).

    Attributes
    ----------
    t : numpy.ndarray
        Time [s], shape S.
    u : numpy.ndarray
        Ideal direction cosines u_ij, shape S + (3, 3) (column j: Greenwich axis j in the
        trihedron axes; the position cosines are column 1).
    V : numpy.ndarray
        Ideal absolute horizontal velocity V_xi, V_eta [m/s], shape S + (2,).
    h, hdot : numpy.ndarray
        Altitude [m] and vertical velocity V_zeta [m/s], shape S.
    a : numpy.ndarray
        True apparent accelerations a_xi, a_eta, a_zeta [m/s^2], shape S + (3,).
    E_true, E_comp : numpy.ndarray
        Packed Earth vectors (:mod:`inslab._kernels.twin` layout) of the truth / ideal computer
        and of the real computer (its ``[model]``).
    a_left, hdot_left : numpy.ndarray or None
        The left limits of ``a`` and ``hdot`` at the samples (they jump at the start of a turn,
        an acceleration or a climb); ``a``, ``hdot`` are the right limits. None: continuous.
    """

    t: np.ndarray
    u: np.ndarray
    V: np.ndarray
    h: np.ndarray
    hdot: np.ndarray
    a: np.ndarray
    E_true: np.ndarray = field(repr=False)
    E_comp: np.ndarray = field(repr=False)
    a_left: np.ndarray | None = field(default=None, repr=False)
    hdot_left: np.ndarray | None = field(default=None, repr=False)

    @property
    def shape(self) -> tuple:
        return np.shape(self.t)

    def __len__(self) -> int:
        return 1 if self.shape == () else self.shape[0]

    def at(self, i) -> "Reference":
        """The reference at sample(s) ``i`` of a trajectory."""
        return replace(self, t=self.t[i], u=self.u[i], V=self.V[i], h=self.h[i],
                       hdot=self.hdot[i], a=self.a[i],
                       a_left=None if self.a_left is None else self.a_left[i],
                       hdot_left=None if self.hdot_left is None else self.hdot_left[i])

    def left(self) -> "Reference":
        """The reference with the left limits of the accelerations (itself when continuous)."""
        if self.a_left is None:
            return self
        return replace(self, a=self.a_left, hdot=self.hdot_left, a_left=None, hdot_left=None)

    @property
    def lat(self) -> np.ndarray:
        """Latitude phi [rad]."""
        u1 = self.u[..., :, 0]
        return np.arctan2(u1[..., 2], np.hypot(u1[..., 0], u1[..., 1]))

    @property
    def track(self) -> np.ndarray:
        """Track angle chi [rad]."""
        return np.arctan2(self.u[..., 1, 0], self.u[..., 0, 0])

    @property
    def omega(self) -> np.ndarray:
        """Absolute angular rate of the true (ideal) trihedron [rad/s], shape S + (3,)."""
        return _terms(self, self.E_true).om


def cross_matrix(c) -> np.ndarray:
    """[c x]: the skew matrix with [c x] v = c x v, for c of shape (..., 3)."""
    c = np.asarray(c, dtype=float)
    z = np.zeros(c.shape[:-1])
    return np.stack([np.stack([z, -c[..., 2], c[..., 1]], -1),
                     np.stack([c[..., 2], z, -c[..., 0]], -1),
                     np.stack([-c[..., 1], c[..., 0], z], -1)], -2)


class _Terms:
    """Quantities of one computer's model (Earth vector E) evaluated at the reference state.

    R: R_E, Rp: dR_E/du31, ix, iy, ixy: inverse radii; om: the absolute rate omega(V, u);
    dom_du (S, 3, 3): d omega / d(u11, u21, u31); dom_dV (S, 3, 2); W, g (S, 2): Coriolis and
    gravity-projection terms (zero when switched off in E).
    """

    def __init__(self, ref: Reference, E: np.ndarray):
        u1 = ref.u[..., :, 0]
        u11, u21, u31 = u1[..., 0], u1[..., 1], u1[..., 2]
        a, e2, eps, U = E[_k.E_A], E[_k.E_E2], E[_k.E_EPS], E[_k.E_U]
        h = np.asarray(ref.h, dtype=float)
        Vx, Vy = ref.V[..., 0], ref.V[..., 1]
        w2 = 1.0 - e2 * u31 * u31
        R = a / np.sqrt(w2) + h
        Rp = a * e2 * u31 / (w2 * np.sqrt(w2))
        ix = (1.0 + eps * u11 * u11) / R
        iy = (1.0 + eps * u21 * u21) / R
        ixy = eps * u11 * u21 / R
        omx = -Vy * iy - Vx * ixy
        omy = Vx * ix + Vy * ixy
        omz = U * u31
        self.U = U
        self.u1 = u1
        self.R, self.Rp = R, Rp
        self.ix, self.iy, self.ixy = ix, iy, ixy
        self.om = np.stack([omx, omy, omz], -1)
        zero = np.zeros_like(R)
        self.dom_du = np.stack([
            np.stack([-Vx * eps * u21 / R, (-2.0 * Vy * eps * u21 - Vx * eps * u11) / R, -omx * Rp / R], -1),
            np.stack([(2.0 * Vx * eps * u11 + Vy * eps * u21) / R, Vy * eps * u11 / R, -omy * Rp / R], -1),
            np.stack([zero, zero, zero + U], -1),
        ], -2)
        self.dom_dV = np.stack([
            np.stack([-ixy, -iy], -1),
            np.stack([ix, ixy], -1),
            np.stack([zero, zero], -1),
        ], -2)
        self.cW = float(E[_k.E_CORIOLIS] != _k.CORIOLIS_NONE)
        # coriolis = "transport_only": W without its Coriolis part 2 U x v' (docs/model.md step 5)
        self.cT = float(E[_k.E_CORIOLIS] == _k.CORIOLIS_TRANSPORT_ONLY)
        self.cg = float(E[_k.E_GPROJ] != 0.0)
        hd = np.asarray(ref.hdot, dtype=float)
        self.W = self.cW * np.stack([omy * hd - omz * Vy, omz * Vx - omx * hd], -1)
        if self.cT:
            vpx = Vx - U * R * u21
            vpy = Vy + U * R * u11
            self.W = self.W - 2.0 * U * np.stack([u21 * hd - u31 * vpy, u31 * vpx - u11 * hd], -1)
        self.g = self.cg * U * U * R[..., None] * np.stack([u11 * u31, u21 * u31], -1)
        self.rel = self.om - U * u1  # omega' (zeta component zero)
        self.E = E


def _terms(ref: Reference, E) -> _Terms:
    return _Terms(ref, E)


def _matvec(M, v):
    return np.einsum("...ij,...j->...i", M, v)


# -- F, B, f ----------------------------------------------------------------------------------
def F(ref: Reference) -> np.ndarray:
    """The 8x8 dynamics matrix d(d x dot)/d(dx) at the reference, shape S + (8, 8).

    Rows/columns in :data:`STATE` order. The computer's model (``ref.E_comp``) gives the
    Jacobians of the real equations; the platform's own kinematics use the ideal rate. In
    beta' = d rho - omega_bar' x beta the relative rate omega_bar' is the mean of the
    computer's and the ideal one at the reference (what the mechanical variation of the
    matrix Poisson equations gives, :mod:`.symbolic`); they differ only when a ``[model]``
    switch is on, and then only by a second-order amount.
    """
    S = ref.shape
    c = _terms(ref, ref.E_comp)
    tt = _terms(ref, ref.E_true)
    U = c.U
    D = cross_matrix(c.u1)                       # d(u11, u21, u31) = D beta
    Ob = c.dom_du @ D                            # d omega~ / d beta
    OV = c.dom_dV                                # d omega~ / d dV
    om_t = tt.om                                 # ideal absolute rate (platform equation)
    # beta kinematics: beta' = d rho - omega_bar' x beta, d rho = d omega - U D beta; omega_bar'
    # the mean of the computer's and the ideal relative rate (the same when the models agree)
    rel_bar = 0.5 * (c.rel + tt.rel)
    Fm = np.zeros(S + (8, 8))
    Fm[..., IB, IV] = OV
    Fm[..., IB, IB] = Ob - U * D - cross_matrix(rel_bar)
    Fm[..., IA, IV] = OV
    Fm[..., IA, IB] = Ob
    Fm[..., IA, IA] = -cross_matrix(om_t)
    # velocity: measured accelerations (platform tilt), Coriolis W~ and gravity projection g'~
    ax, ay, az = ref.a[..., 0], ref.a[..., 1], ref.a[..., 2]
    Fm[..., 0, 3] = -az
    Fm[..., 0, 4] = ay
    Fm[..., 1, 2] = az
    Fm[..., 1, 4] = -ax
    hd = np.asarray(ref.hdot, dtype=float)
    Vx, Vy = ref.V[..., 0], ref.V[..., 1]
    omz = c.om[..., 2]
    # W_xi = om_eta hdot - om_zeta V_eta,  W_eta = om_zeta V_xi - om_xi hdot
    dW_dV = np.empty(S + (2, 2))
    dW_dV[..., 0, :] = hd[..., None] * OV[..., 1, :] - Vy[..., None] * OV[..., 2, :]
    dW_dV[..., 0, 1] -= omz
    dW_dV[..., 1, :] = Vx[..., None] * OV[..., 2, :] - hd[..., None] * OV[..., 0, :]
    dW_dV[..., 1, 0] += omz
    dW_db = np.empty(S + (2, 3))
    dW_db[..., 0, :] = hd[..., None] * Ob[..., 1, :] - Vy[..., None] * Ob[..., 2, :]
    dW_db[..., 1, :] = Vx[..., None] * Ob[..., 2, :] - hd[..., None] * Ob[..., 0, :]
    # g'_xi = U^2 R_E u11 u31, g'_eta = U^2 R_E u21 u31
    u11, u21, u31 = c.u1[..., 0], c.u1[..., 1], c.u1[..., 2]
    R, Rp = c.R, c.Rp
    zero = np.zeros_like(R)
    dg_du = U * U * np.stack([
        np.stack([R * u31, zero, Rp * u11 * u31 + R * u11], -1),
        np.stack([zero, R * u31, Rp * u21 * u31 + R * u21], -1),
    ], -2)
    Fm[..., IV, IV] = -c.cW * dW_dV
    Fm[..., IV, IB] = -c.cW * dW_db + c.cg * (dg_du @ D)
    if c.cT:
        # the removed Coriolis part -2 U (u21 hdot - u31 v'_eta, u31 v'_xi - u11 hdot) of W~,
        # v' = V~ - U R~_E (u~21, -u~11): its variation with dV and beta
        vpx = Vx - U * R * u21
        vpy = Vy + U * R * u11
        dT_dV = np.zeros(S + (2, 2))
        dT_dV[..., 0, 1] = 2.0 * U * u31
        dT_dV[..., 1, 0] = -2.0 * U * u31
        dT_du = 2.0 * U * np.stack([
            np.stack([U * R * u31, -hd + zero, vpy + U * Rp * u11 * u31], -1),
            np.stack([hd + zero, U * R * u31, -(vpx - U * Rp * u21 * u31)], -1),
        ], -2)
        Fm[..., IV, IV] -= dT_dV
        Fm[..., IV, IB] -= dT_du @ D
    return Fm


def B(ref: Reference) -> np.ndarray:
    """The 8 x n_err input matrix: d(dx)/dt per unit of each packed factor, shape S + (8, 26).

    Gains and scale factors multiply the reference signals they scale (accelerations, rates),
    so their columns vary along the trajectory; factors 1-4 (initial errors) have zero columns
    (they enter through :func:`initial_matrix`).
    """
    S = ref.shape
    c = _terms(ref, ref.E_comp)
    Bm = np.zeros(S + (8, N_ERROR_PARAMS))
    o = FACTOR_OFFSET
    for i in range(3):
        Bm[..., 2 + i, o["gyro_drift"] + i] = 1.0                 # alpha' += drift
        Bm[..., 2 + i, o["correction_gain"] + i] = c.om[..., i]   # alpha' += kc omega~
    vdot = ref.a[..., :2] - c.W + c.g                             # what the velocity integrators integrate
    for i in range(2):
        Bm[..., i, o["accel_bias"] + i] = 1.0
        Bm[..., i, o["integrator1_offset"] + i] = 1.0
        Bm[..., i, o["accel_scale"] + i] = ref.a[..., i]
        Bm[..., i, o["integrator1_gain"] + i] = vdot[..., i]
        Bm[..., 5 + i, o["integrator2_offset"] + i] = 1.0         # beta' += b2
        Bm[..., 5 + i, o["integrator2_gain"] + i] = c.rel[..., i]  # beta' += k2 omega~'
    return Bm


def forcing(ref: Reference) -> np.ndarray:
    """The model-difference forcing f (8): the computer's right-hand side minus the true one,
    both at the reference state with zero factors; zero unless a ``[model]`` switch is on."""
    c = _terms(ref, ref.E_comp)
    tt = _terms(ref, ref.E_true)
    f = np.zeros(ref.shape + (8,))
    f[..., IV] = -(c.W - tt.W) + (c.g - tt.g)
    f[..., IA] = c.om - tt.om
    f[..., IB] = c.rel - tt.rel
    return f


# -- outputs ---------------------------------------------------------------------------------
def _nav_radii(E, lat, h):
    sl = np.sin(lat)
    a, e2 = E[_k.E_A], E[_k.E_E2]
    w2 = 1.0 - e2 * sl * sl
    M = a * (1.0 - e2) / (w2 * np.sqrt(w2))
    N = a / np.sqrt(w2)
    dM = 3.0 * a * (1.0 - e2) * e2 * sl * np.cos(lat) / (w2 * w2 * np.sqrt(w2))
    dN = a * e2 * sl * np.cos(lat) / (w2 * np.sqrt(w2))
    return M + h, N + h, dM, dN


def _ground(rel, chi):
    """omega'_N, omega'_E from omega'_xi, omega'_eta."""
    cc, sc = np.cos(chi), np.sin(chi)
    return rel[..., 0] * cc + rel[..., 1] * sc, rel[..., 0] * sc - rel[..., 1] * cc


def H(ref: Reference) -> np.ndarray:
    """The 7x8 output matrix (:data:`OUTPUTS` from :data:`STATE`), shape S + (7, 8).

    dphi = -beta_E, dlambda = beta_N / cos phi, dchi = beta_N tg phi - beta_zeta (beta_N, beta_E
    the north and east components of beta); the speeds from the variation of
    v_N = -omega'_E (M + h), v_E = omega'_N (N + h) of the computed phi~, chi~, omega~'.
    """
    S = ref.shape
    c = _terms(ref, ref.E_comp)
    U = c.U
    u11, u21, u31 = c.u1[..., 0], c.u1[..., 1], c.u1[..., 2]
    cphi2 = u11 * u11 + u21 * u21
    cphi = np.sqrt(cphi2)
    cchi, schi = u11 / cphi, u21 / cphi
    lat = np.arctan2(u31, cphi)
    chi = np.arctan2(u21, u11)
    h = np.asarray(ref.h, dtype=float)
    Hm = np.zeros(S + (7, 8))
    # beta_N = cchi b_x + schi b_y, beta_E = schi b_x - cchi b_y
    Hm[..., 0, 5] = -schi
    Hm[..., 0, 6] = cchi
    Hm[..., 1, 5] = cchi / cphi
    Hm[..., 1, 6] = schi / cphi
    Hm[..., 2, 5] = cchi * u31 / cphi
    Hm[..., 2, 6] = schi * u31 / cphi
    Hm[..., 2, 7] = -1.0
    # relative rates: d omega' = d omega - U d u1 (xi, eta rows)
    D = cross_matrix(c.u1)
    dR = np.zeros(S + (2, 8))
    dR[..., :, IV] = c.dom_dV[..., :2, :]
    dR[..., :, IB] = (c.dom_du @ D - U * D)[..., :2, :]
    wN, wE = _ground(c.rel, chi)
    dwN = cchi[..., None] * dR[..., 0, :] + schi[..., None] * dR[..., 1, :] - wE[..., None] * Hm[..., 2, :]
    dwE = schi[..., None] * dR[..., 0, :] - cchi[..., None] * dR[..., 1, :] + wN[..., None] * Hm[..., 2, :]
    Mh, Nh, dM, dN = _nav_radii(ref.E_comp, lat, h)
    Hm[..., 3, :] = -Mh[..., None] * dwE - (wE * dM)[..., None] * Hm[..., 0, :]
    Hm[..., 4, :] = Nh[..., None] * dwN + (wN * dN)[..., None] * Hm[..., 0, :]
    Mt, Nt, _, _ = _nav_radii(ref.E_true, lat, h)
    Hm[..., 5, :] = Mt[..., None] * Hm[..., 0, :]
    Hm[..., 6, :] = (Nt * cphi)[..., None] * Hm[..., 1, :]
    return Hm


def output_offset(ref: Reference) -> np.ndarray:
    """y0 (7): outputs of the real computer minus the ideal one at the reference state with
    zero errors (the speeds differ when the computer's Earth model differs)."""
    c = _terms(ref, ref.E_comp)
    tt = _terms(ref, ref.E_true)
    lat, chi = ref.lat, ref.track
    h = np.asarray(ref.h, dtype=float)
    Mc, Nc, _, _ = _nav_radii(ref.E_comp, lat, h)
    Mt, Nt, _, _ = _nav_radii(ref.E_true, lat, h)
    wNc, wEc = _ground(c.rel, chi)
    wNt, wEt = _ground(tt.rel, chi)
    y0 = np.zeros(ref.shape + (7,))
    y0[..., 3] = -wEc * Mc + wEt * Mt
    y0[..., 4] = wNc * Nc - wNt * Nt
    return y0


# -- initial conditions ----------------------------------------------------------------------
def initial_matrix(ref0: Reference) -> np.ndarray:
    """G (8 x n_err): dx(0) per unit of each packed factor (factors 1-4), docs/model.md
    "Initial conditions".

    beta(0) = dlambda u_(.1) - dphi E - dchi_input zeta (E the east unit vector: u~ is built
    from phi + dphi, lambda + dlambda, chi + dchi), alpha(0) = (tilt_x, tilt_y, azimuth),
    dV(0) = dV_input + d[U R~_E(u~) (u~21, -u~11)] (the computer builds the Earth-rotation
    velocity from its own, wrong, position).
    """
    S = ref0.shape
    c = _terms(ref0, ref0.E_comp)
    U = c.U
    u11, u21, u31 = c.u1[..., 0], c.u1[..., 1], c.u1[..., 2]
    cphi = np.hypot(u11, u21)
    o = FACTOR_OFFSET
    G = np.zeros(S + (8, N_ERROR_PARAMS))
    G[..., 2, o["tilt"]] = 1.0
    G[..., 3, o["tilt"] + 1] = 1.0
    G[..., 4, o["azimuth"]] = 1.0
    G[..., 0, o["velocity"]] = 1.0
    G[..., 1, o["velocity"] + 1] = 1.0
    # beta from dphi, dlambda, dchi
    G[..., 5, o["position"]] = -u21 / cphi
    G[..., 6, o["position"]] = u11 / cphi
    G[..., 5, o["position"] + 1] = u11
    G[..., 6, o["position"] + 1] = u21
    G[..., 7, o["position"] + 1] = u31
    G[..., 7, o["track_input"]] = -1.0
    # Earth-rotation velocity U R_E (u21, -u11) of the computer at u~ = u + D beta
    D = cross_matrix(c.u1)
    R, Rp = c.R, c.Rp
    zero = np.zeros_like(R)
    dEV_du = U * np.stack([np.stack([zero, R, Rp * u21], -1),
                           np.stack([-R, zero, -Rp * u11], -1)], -2)
    G[..., IV, :] += (dEV_du @ D) @ G[..., IB, :]
    return G


def initial_offset(ref0: Reference) -> np.ndarray:
    """d0 (8): dx(0) with zero factors (the computer's Earth-rotation velocity with its own
    Earth model minus the true one)."""
    c = _terms(ref0, ref0.E_comp)
    tt = _terms(ref0, ref0.E_true)
    d0 = np.zeros(ref0.shape + (8,))
    ev = np.stack([c.u1[..., 1], -c.u1[..., 0]], -1)
    d0[..., IV] = c.U * (c.R - tt.R)[..., None] * ev
    return d0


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


def propagate_constant(Fm: np.ndarray, g: np.ndarray, x0: np.ndarray, dt: float, n: int) -> np.ndarray:
    """x at 0, dt, ..., (n-1) dt of x' = F x + g (F, g constant) (any state size:
    :func:`inslab.errormodel.models.propagate_constant`)."""
    from inslab.errormodel.models import propagate_constant as _pc

    return _pc(Fm, g, x0, dt, n)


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


def propagate_rk4(Fs: np.ndarray, gs: np.ndarray, x0: np.ndarray, dt: float,
                  Fs_left: np.ndarray | None = None, gs_left: np.ndarray | None = None) -> np.ndarray:
    """x at the reference samples of x' = F(t) x + g(t) by the classical RK4 method
    (:func:`inslab.errormodel.models.propagate_rk4`, any state size)."""
    from inslab.errormodel.models import propagate_rk4 as _pr

    return _pr(Fs, gs, x0, dt, Fs_left, gs_left)


def solve_linear(scenario: Scenario, *, reference: Reference | None = None,
                 method: str = "auto") -> LinearResult:
    """Solve the linear error equations of a scenario's system along its truth trajectory.

    The system's model comes from the registry :data:`inslab.errormodel.models.LINEAR_MODELS`
    (``[system] kind``: this module's equations for "orthodromic",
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
    from inslab.errormodel.models import solve_linear as _solve

    return _solve(scenario, reference=reference, method=method)
