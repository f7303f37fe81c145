"""The linear error equations of the orthodromic INS (docs/specification.md §6,
docs/theory/error-equations.md): the state, the reference trajectory's samples, F, B, the
forcing f, the output rows H and the initial state [SI, rad]."""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import ClassVar

import numpy as np

from inslab._kernels import twin as _k
from inslab.errormodel.reference_base import TrajectoryReference
from inslab.errors import FACTOR_OFFSET, N_ERROR_PARAMS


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
#: derived rows whose variance the covariance result also has: the heading error of the
#: azimuth reference vs true north [arcmin] (orthodromic err_track + alpha_z; geographic alpha_z)
DERIVED = ("err_heading_arcmin",)
ROWS = ERROR_COLUMNS + DERIVED


# -- the reference ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Reference(TrajectoryReference):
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

    _SAMPLED: ClassVar[tuple[str, ...]] = ("t", "u", "V", "h", "hdot", "a")
    _LEFT: ClassVar[dict[str, str]] = {"a": "a_left", "hdot": "hdot_left"}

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
