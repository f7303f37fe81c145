"""The refined error equations: the right-hand side in jets along the ideal solution, its
Taylor coefficients in the factors, the exact initial states and output columns."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from inslab._kernels import geodesy as _g
from inslab._kernels import twin as _k
from inslab.errormodel import linear as L
from inslab.errors import N_ERROR_PARAMS
from inslab.motion import plan_motion
from inslab.scenario import Scenario
from inslab.errormodel.refined_jets import (
    Jet,
    _O,
    _cross,
    _rotate,
    _rotation_coefficients,
    _sqrt,
    rotation_matrix,
    rotation_vector,
)


# -- the nonlinear error equations -------------------------------------------------------------
@dataclass(frozen=True)
class _Ideal:
    """The ideal (true) quantities along the reference: absolute and relative rates, V-dot."""

    om: tuple
    rel: tuple
    vdot: tuple


def _ideal(ref: L.Reference) -> _Ideal:
    tt = L._terms(ref, ref.E_true)
    vd = ref.a[..., :2] - tt.W + tt.g
    return _Ideal(tuple(tt.om[..., i] for i in range(3)), tuple(tt.rel[..., i] for i in range(3)),
                  (vd[..., 0], vd[..., 1]))


def error_rhs(ref: L.Reference, x, e, *, exact: bool = True, ideal: _Ideal | None = None):
    """The error equations' right-hand side Phi(ref, dx, e): real minus ideal, nothing dropped.

    Parameters
    ----------
    ref : Reference
        The reference (one time or a trajectory: its arrays broadcast with the components).
    x : sequence of 8
        dV_xi, dV_eta, alpha_x, alpha_y, alpha_z, beta_x, beta_y, beta_z: numbers, arrays (e.g.
        one value per member) or :class:`Jet` objects.
    e : sequence of 26
        The packed factor vector (:mod:`inslab.errors` layout), entries as ``x``'s.
    exact : bool
        True: the rotation C = exp(-[beta x]) and J(beta) by their exact functions (floats);
        False: by their series (jets; exact up to the jets' order).

    Returns
    -------
    tuple of 8
        d(dx)/dt, components like the inputs.
    """
    if ideal is None:
        ideal = _ideal(ref)
    E = ref.E_comp
    a_c, e2, eps, U = E[_k.E_A], E[_k.E_E2], E[_k.E_EPS], E[_k.E_U]
    cor = E[_k.E_CORIOLIS]
    cw = 1.0 if cor != _k.CORIOLIS_NONE else 0.0
    ct = 1.0 if cor == _k.CORIOLIS_TRANSPORT_ONLY else 0.0
    cg = 1.0 if E[_k.E_GPROJ] != 0.0 else 0.0
    u1 = (ref.u[..., 0, 0], ref.u[..., 1, 0], ref.u[..., 2, 0])
    h = np.asarray(ref.h, dtype=float)
    hd = np.asarray(ref.hdot, dtype=float)
    ax, ay, az = ref.a[..., 0], ref.a[..., 1], ref.a[..., 2]
    Vx, Vy = ref.V[..., 0], ref.V[..., 1]
    dVx, dVy, alx, aly, alz, bx, by, bz = x
    beta = (bx, by, bz)
    coef = _rotation_coefficients(beta, exact)
    # the computer's position cosines and velocity
    t11, t21, t31 = _rotate(beta, u1, coef)
    Tx, Ty = Vx + dVx, Vy + dVy
    R = a_c / _sqrt(1.0 - e2 * t31 * t31) + h
    ix = (1.0 + eps * t11 * t11) / R
    iy = (1.0 + eps * t21 * t21) / R
    ixy = eps * t11 * t21 / R
    wx = -Ty * iy - Tx * ixy
    wy = Tx * ix + Ty * ixy
    wz = U * t31
    f = lambda key, i=0: e[_O[key] + i]  # noqa: E731
    rx = (1.0 + f("integrator2_gain", 0)) * (wx - U * t11) + f("integrator2_offset", 0)
    ry = (1.0 + f("integrator2_gain", 1)) * (wy - U * t21) + f("integrator2_offset", 1)
    # rho_zeta = wz - U t31 = 0 identically
    mx = (1.0 + f("accel_scale", 0)) * (ax + alz * ay - aly * az) + f("accel_bias", 0)
    my = (1.0 + f("accel_scale", 1)) * (-alz * ax + ay + alx * az) + f("accel_bias", 1)
    vpx = Tx - U * R * t21
    vpy = Ty + U * R * t11
    Wx = cw * (wy * hd - wz * Ty) - ct * (2.0 * U * (t21 * hd - t31 * vpy))
    Wy = cw * (wz * Tx - wx * hd) - ct * (2.0 * U * (t31 * vpx - t11 * hd))
    gx = cg * (U * U * R * t11 * t31)
    gy = cg * (U * U * R * t21 * t31)
    dvx = (1.0 + f("integrator1_gain", 0)) * (mx - Wx + gx + f("integrator1_offset", 0)) - ideal.vdot[0]
    dvy = (1.0 + f("integrator1_gain", 1)) * (my - Wy + gy + f("integrator1_offset", 1)) - ideal.vdot[1]
    # platform: alpha' = Omega - omega + drift - omega x alpha (exactly linear in alpha)
    om = ideal.om
    al = (alx, aly, alz)
    oxa = _cross(om, al)
    w = (wx, wy, wz)
    dal = tuple((1.0 + f("correction_gain", i)) * w[i] - om[i] + f("gyro_drift", i) - oxa[i] for i in range(3))
    # beta' = J(beta) (rho~ - C omega')
    Com = _rotate(beta, ideal.rel, coef)
    wv = (rx - Com[0], ry - Com[1], 0.0 - Com[2])
    bw = _cross(beta, wv)
    bbw = _cross(beta, bw)
    c = coef[3]
    dbe = tuple(wv[i] + 0.5 * bw[i] + c * bbw[i] for i in range(3))
    return (dvx, dvy) + dal + dbe


# -- Taylor coefficients along the reference ---------------------------------------------------
@dataclass
class Taylor:
    """Phi = f0 + J z + sum over pairs P[p] z_j z_k (pairs (j, k), j <= k), z = (dx, e_active).

    f0 (S, 8); J (S, 8, nz); P (S, n_pairs, 8); pairs (n_pairs, 2) int; active: the packed
    factor indices in z after the 8 state components."""

    f0: np.ndarray
    J: np.ndarray
    P: np.ndarray
    pairs: np.ndarray
    active: np.ndarray

    def at(self, i) -> "Taylor":
        return Taylor(self.f0[i], self.J[i], self.P[i], self.pairs, self.active)

    def patch(self, idx, other: "Taylor") -> "Taylor":
        """A copy with the samples ``idx`` replaced by ``other``'s (same pairs)."""
        f0, J, P = self.f0.copy(), self.J.copy(), self.P.copy()
        f0[idx], J[idx], P[idx] = other.f0, other.J, other.P
        return Taylor(f0, J, P, self.pairs, self.active)

    def mean(self, other: "Taylor") -> "Taylor":
        return Taylor(0.5 * (self.f0 + other.f0), 0.5 * (self.J + other.J), 0.5 * (self.P + other.P),
                      self.pairs, self.active)

    def __call__(self, k, z):
        """Phi at sample k for z (m, nz) -> (m, 8)."""
        out = self.f0[k] + z @ self.J[k].T
        if self.pairs.size:
            zz = z[:, self.pairs[:, 0]] * z[:, self.pairs[:, 1]]
            out = out + zz @ self.P[k]
        return out


def _jet_eval(ref, ideal, order, direction, active):
    """The jet coefficients (order + 1 arrays, each (S, 8)) of Phi(ref, s d) along d (nz)."""
    zero = [0.0] * (order + 1)

    def jet(v):
        c = list(zero)
        c[1] = float(v)
        return Jet(c)

    x = [jet(direction[j]) for j in range(8)]
    e = [0.0] * N_ERROR_PARAMS
    for m, idx in enumerate(active):
        e[idx] = jet(direction[8 + m])
    out = error_rhs(ref, x, e, exact=False, ideal=ideal)
    S = ref.shape
    return [np.stack([np.broadcast_to(np.asarray(o.c[k] if isinstance(o, Jet) else (o if k == 0 else 0.0),
                                                 dtype=float), S) for o in out], -1)
            for k in range(order + 1)]


def taylor_coefficients(ref: L.Reference, active, order: int = 2) -> Taylor:
    """The Taylor coefficients f0, J (and for order 2 the quadratic form) of the error
    equations at the reference ``ref`` (one time or a trajectory), for the state and the
    packed factor components ``active``."""
    active = np.asarray(active, dtype=int)
    nz = 8 + len(active)
    ideal = _ideal(ref)
    S = ref.shape
    basis = np.eye(nz)
    c1 = []
    c2 = []
    f0 = None
    for j in range(nz):
        cs = _jet_eval(ref, ideal, order, basis[j], active)
        f0 = cs[0]
        c1.append(cs[1])
        if order >= 2:
            c2.append(cs[2])
    J = np.stack(c1, -1)                                   # (S, 8, nz)
    pairs, P = [], []
    if order >= 2:
        for j in range(nz):
            # the diagonal: c2 along e_j is (1/2) H_jj, the coefficient of z_j^2
            if np.any(c2[j] != 0.0):
                pairs.append((j, j))
                P.append(c2[j])
            for k in range(j + 1, nz):
                cs = _jet_eval(ref, ideal, order, basis[j] + basis[k], active)
                m = cs[2] - c2[j] - c2[k]                  # H_jk: the coefficient of z_j z_k
                if np.any(np.abs(m) > 0.0):
                    pairs.append((j, k))
                    P.append(m)
    if P:
        Pm = np.stack(P, -2)                               # (S, n_pairs, 8)
    else:
        Pm = np.zeros(S + (0, 8))
    return Taylor(f0, J, Pm, np.asarray(pairs, dtype=int).reshape(-1, 2), active)


# -- initial conditions and outputs ----------------------------------------------------------
def exact_initial_states(scenario: Scenario, E: np.ndarray) -> np.ndarray:
    """dx(0) (m, 8) without linearisation: dV(0) = V~(0) - V(0), alpha(0), beta(0) the
    rotation vector of u~(0) u(0)^T (u~(0) from phi + dphi, lambda + dlambda, chi + dchi)."""
    from inslab.simulation import earth_vectors, initial_states

    plan = plan_motion(scenario)
    E_true, E_comp = earth_vectors(scenario)
    _, ideal, real = initial_states(scenario, plan, np.atleast_2d(E), E_true, E_comp)

    def full(c):
        c1, c2 = c[..., 0:3], c[..., 3:6]
        return np.stack([c1, c2, np.cross(c1, c2)], -1)

    u0 = full(ideal)
    ut = full(real)
    C = ut @ u0.T
    x0 = np.empty((real.shape[0], 8))
    x0[:, 0:2] = real[:, 6:8] - ideal[6:8]
    x0[:, 2:5] = real[:, 8:11]
    x0[:, 5:8] = rotation_vector(C)
    return x0


def exact_output_columns(scenario: Scenario, ref: L.Reference, x: np.ndarray) -> dict:
    """The error columns (like the direct Result's) computed without linearisation from the
    error state x (n, 8) along the reference at the output times: u~ = exp(-[beta x]) u,
    V~ = V + dV, then the navigation formulas of each computer (docs/model.md "Outputs")."""
    from inslab import frames
    from inslab.simulation import navigation_outputs

    u = ref.u
    ut = rotation_matrix(x[:, 5:8]) @ u
    h = np.asarray(ref.h, dtype=float)

    def state8(uu, V):
        return np.concatenate([uu[:, :, 0], uu[:, :, 1], V], -1)

    ideal = state8(u, ref.V)
    real = state8(ut, ref.V + x[:, 0:2])
    lat, lon, trk, vn, ve = navigation_outputs(ideal, h, ref.E_true)
    rlat, rlon, rtrk, rvn, rve = navigation_outputs(real, h, ref.E_comp)
    a, e2 = ref.E_true[_k.E_A], ref.E_true[_k.E_E2]
    sl = np.sin(lat)
    m_r = _g.meridian_radius(a, e2, sl) + h
    n_r = (_g.prime_vertical_radius(a, e2, sl) + h) * np.cos(lat)
    dlat = rlat - lat
    dlon = frames.wrap_pi(rlon - lon)
    A = L.RAD2ARCMIN
    return {
        "t_s": np.asarray(ref.t, dtype=float),
        "err_lat_arcmin": dlat * A,
        "err_lon_arcmin": dlon * A,
        "err_north_m": dlat * m_r,
        "err_east_m": dlon * n_r,
        "err_track_arcmin": frames.wrap_pi(rtrk - trk) * A,
        "err_vn_mps": rvn - vn,
        "err_ve_mps": rve - ve,
        "alpha_x_arcmin": x[:, 2] * A,
        "alpha_y_arcmin": x[:, 3] * A,
        "alpha_z_arcmin": x[:, 4] * A,
    }
