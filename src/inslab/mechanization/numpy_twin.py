"""Plain NumPy twin of the direct-modelling kernels ("ideal vs real"), the test oracle.

This module is an independent second implementation of every discrete equation of
``docs/model.md``: the truth (classical RK4 on the six integrated direction cosines, its
velocities, rates and apparent accelerations), and the ideal and real computers advanced
side by side with one explicit Runge-Kutta tableau. It is written in plain Python/NumPy,
step by step, for clarity and literal faithfulness to the page, not for speed: it is meant
for a few thousand steps and is what the numba kernels are compared with.

It uses nothing of :mod:`inslab._kernels` (nor :mod:`inslab.frames`): the direction-cosine
table of docs/specification.md §2, the radii, the inverse radii of the trihedron planes and
normal gravity are all written out again here. Only constants and dataclasses are taken from
:mod:`inslab.earth`, :mod:`inslab.scenario` and :mod:`inslab.errors`.

State layouts
-------------
truth ``u``: (u11, u21, u31, u12, u22, u32) — columns 1 and 2 of the matrix u_ij;
ideal ``x``: (u11, u21, u31, u12, u22, u32, V_xi, V_eta);
real ``x~``: (u~11, u~21, u~31, u~12, u~22, u~32, V~_xi, V~_eta, alpha_x, alpha_y, alpha_z).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from inslab.earth import EARTH_RATE, Ellipsoid, earth_model
from inslab.errors import ErrorFactors
from inslab.mechanization.numpy_grid import TABLEAUX, Tableau, step_grid  # noqa: F401  (re-exported)

__all__ = ["TwinStates", "run_twin", "TABLEAUX"]

#: keys of a motion-profile table (``legs`` argument of :func:`run_twin`)
LEG_KEYS = ("t0", "s0", "sdot", "th0", "thdot", "h0", "hdot")


# ----------------------------------------------------------------------------------------
# Results
# ----------------------------------------------------------------------------------------
@dataclass
class TwinStates:
    """States of the truth and of both computers at the output samples.

    Attributes
    ----------
    t : numpy.ndarray
        (n_out,) sample times [s]; row 0 is the initial state.
    truth_u : numpy.ndarray
        (n_out, 6) true cosines (u11, u21, u31, u12, u22, u32) [-].
    truth_h : numpy.ndarray
        (n_out,) true altitude h [m].
    truth_v : numpy.ndarray
        (n_out, 2) true ground velocity v'_xi, v'_eta in trihedron axes [m/s].
    ideal : numpy.ndarray
        (n_out, 8) ideal computer (u11, u21, u31, u12, u22, u32 [-], V_xi, V_eta [m/s]).
    real : numpy.ndarray
        (n_out, 11) real computer (u~ 6 [-], V~_xi, V~_eta [m/s],
        alpha_x, alpha_y, alpha_z [rad]).
    """

    t: np.ndarray
    truth_u: np.ndarray
    truth_h: np.ndarray
    truth_v: np.ndarray
    ideal: np.ndarray
    real: np.ndarray


# ----------------------------------------------------------------------------------------
# Geometry and Earth formulas, written out from docs/model.md and docs/specification.md §2
# ----------------------------------------------------------------------------------------
def cosines_from_angles(lat: float, lon: float, track: float) -> np.ndarray:
    """Columns 1 and 2 of u_ij from phi, lambda, chi [rad] (docs/specification.md §2 table).

    Returns
    -------
    numpy.ndarray
        (6,) (u11, u21, u31, u12, u22, u32) [-].
    """
    sp, cp = math.sin(lat), math.cos(lat)
    sl, cl = math.sin(lon), math.cos(lon)
    sc, cc = math.sin(track), math.cos(track)
    u11 = cp * cc
    u21 = cp * sc
    u31 = sp
    u12 = -cl * sc + sl * cc * sp
    u22 = cl * cc + sl * sc * sp
    u32 = -cp * sl
    return np.array([u11, u21, u31, u12, u22, u32])


def _poisson(u6: np.ndarray, r_xi: float, r_eta: float, r_zeta: float) -> np.ndarray:
    """Poisson right-hand side for columns j = 1, 2 with rates (r_xi, r_eta, r_zeta) [rad/s].

    du1j = r_zeta u2j - r_eta u3j, du2j = r_xi u3j - r_zeta u1j, du3j = r_eta u1j - r_xi u2j.
    Returns (6,) derivatives [1/s].
    """
    out = np.empty(6)
    for j in (0, 3):
        u1, u2, u3 = u6[j], u6[j + 1], u6[j + 2]
        out[j] = r_zeta * u2 - r_eta * u3
        out[j + 1] = r_xi * u3 - r_zeta * u1
        out[j + 2] = r_eta * u1 - r_xi * u2
    return out


def _prime_vertical(a: float, e2: float, sin_lat: float) -> float:
    """N = a / sqrt(1 - e^2 sin^2 phi) [m]."""
    return a / math.sqrt(1.0 - e2 * sin_lat * sin_lat)


def _inverse_radii(u11: float, u21: float, r_e: float, eps: float) -> tuple[float, float, float]:
    """(1/R_xi, 1/R_eta, 1/R_xieta) [1/m] of the trihedron planes.

    1/R_xi = (1 + eps u11^2)/R_E, 1/R_eta = (1 + eps u21^2)/R_E, 1/R_xieta = eps u11 u21/R_E.
    """
    return (1.0 + eps * u11 * u11) / r_e, (1.0 + eps * u21 * u21) / r_e, eps * u11 * u21 / r_e


def _rates_from_velocity(vx: float, ve: float, inv_rx: float, inv_re: float, inv_rxe: float):
    """(w_xi, w_eta) [rad/s] from a horizontal velocity (vx, ve) [m/s] and inverse radii.

    w_xi = -v_eta/R_eta - v_xi/R_xieta, w_eta = v_xi/R_xi + v_eta/R_xieta.
    """
    return -ve * inv_re - vx * inv_rxe, vx * inv_rx + ve * inv_rxe


class _Gravity:
    """The truth's gravity gamma(sin phi, h) [m/s^2]: constant, Somigliana or sphere."""

    def __init__(self, ell: Ellipsoid, constant: float | None):
        self.ell = ell
        self.constant = constant
        if constant is None and not ell.is_sphere:
            # attribute constants of the ellipsoid (derived once)
            self.gamma_e = ell.gamma_e
            self.k = ell.k_somigliana
            self.m = ell.m

    def __call__(self, sin_lat: float, h: float) -> float:
        if self.constant is not None:
            return float(self.constant)
        ell = self.ell
        s2 = sin_lat * sin_lat
        if ell.is_sphere:
            # GM/r^2 - U^2 r cos^2 phi, r = R + h
            r = ell.a + h
            return ell.gm / (r * r) - EARTH_RATE * EARTH_RATE * r * (1.0 - s2)
        # Somigliana (TR8350.2 (4-1)) with the free-air term (4-3)
        g0 = self.gamma_e * (1.0 + self.k * s2) / math.sqrt(1.0 - ell.e2 * s2)
        a, f = ell.a, ell.f
        return g0 * (1.0 - 2.0 * h / a * (1.0 + f + self.m - 2.0 * f * s2) + 3.0 * h * h / (a * a))


# ----------------------------------------------------------------------------------------
# The prescribed motion
# ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _MotionSample:
    """Motion at one time: ground velocity, its derivative [m/s, m/s^2], altitude [m], rate [m/s]."""

    v_xi: float
    v_eta: float
    vdot_xi: float
    vdot_eta: float
    h: float
    hdot: float


class _Legs:
    """Piecewise motion: leg i applies for t0[i] <= t < t0[i+1]; the last leg never ends."""

    def __init__(self, legs: dict):
        missing = [k for k in LEG_KEYS if k not in legs]
        if missing:
            raise ValueError(f"legs: missing keys {missing}")
        arrs = {k: np.atleast_1d(np.asarray(legs[k], dtype=float)) for k in LEG_KEYS}
        n = arrs["t0"].shape
        if len(n) != 1 or n[0] == 0 or any(v.shape != n for v in arrs.values()):
            raise ValueError("legs: all columns must be 1-D arrays of one nonzero length")
        if arrs["t0"][0] != 0.0 or np.any(np.diff(arrs["t0"]) <= 0.0):
            raise ValueError("legs: t0 must start at 0 and increase strictly")
        self.__dict__.update(arrs)
        self.pinned: int | None = None

    def index(self, t: float) -> int:
        """Index of the leg containing t."""
        return max(int(np.searchsorted(self.t0, t, side="right")) - 1, 0)

    def __call__(self, t: float) -> _MotionSample:
        # within a step every evaluation uses the leg of the step's midpoint (``pinned``):
        # at a boundary on the grid that is the left limit (docs/model.md, "The truth")
        i = self.index(t) if self.pinned is None else self.pinned
        dt = t - self.t0[i]
        s = self.s0[i] + self.sdot[i] * dt
        th = self.th0[i] + self.thdot[i] * dt
        sdot, thdot = self.sdot[i], self.thdot[i]
        c, sn = math.cos(th), math.sin(th)
        return _MotionSample(
            v_xi=s * c,
            v_eta=-s * sn,
            vdot_xi=sdot * c - s * thdot * sn,
            vdot_eta=-sdot * sn - s * thdot * c,
            h=self.h0[i] + self.hdot[i] * dt,
            hdot=float(self.hdot[i]),
        )


# ----------------------------------------------------------------------------------------
# The truth (docs/model.md "The truth")
# ----------------------------------------------------------------------------------------
class _Truth:
    """True trihedron kinematics on the true Earth (eps = e'^2)."""

    def __init__(self, ell: Ellipsoid, gravity: _Gravity, motion: _Legs):
        self.a = ell.a
        self.e2 = ell.e2
        self.eps = 0.0 if ell.is_sphere else ell.ep2
        self.gravity = gravity
        self.motion = motion

    def _relative_rate(self, u6, m: _MotionSample):
        """(omega'_xi, omega'_eta) [rad/s] and R_E [m] at state u6 and motion m."""
        r_e = _prime_vertical(self.a, self.e2, u6[2]) + m.h
        irx, ire, irxe = _inverse_radii(u6[0], u6[1], r_e, self.eps)
        wx, we = _rates_from_velocity(m.v_xi, m.v_eta, irx, ire, irxe)
        return wx, we, r_e

    def udot(self, u6, t: float) -> np.ndarray:
        """Continuous Poisson equation u_dot [1/s] with omega'_zeta = 0."""
        wx, we, _ = self._relative_rate(u6, self.motion(t))
        return _poisson(u6, wx, we, 0.0)

    def rk4_step(self, u6, t: float, dt: float) -> np.ndarray:
        """One classical RK4 step of size dt [s] from time t [s]."""
        k1 = self.udot(u6, t)
        k2 = self.udot(u6 + 0.5 * dt * k1, t + 0.5 * dt)
        k3 = self.udot(u6 + 0.5 * dt * k2, t + 0.5 * dt)
        k4 = self.udot(u6 + dt * k3, t + dt)
        return u6 + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)

    def accelerations(self, u6, t: float) -> tuple[float, float, float]:
        """True apparent accelerations (a_xi, a_eta, a_zeta) [m/s^2] at a grid time t [s]."""
        m = self.motion(t)
        U = EARTH_RATE
        u11, u21, u31 = u6[0], u6[1], u6[2]
        wpx, wpe, r_e = self._relative_rate(u6, m)
        du = _poisson(u6, wpx, wpe, 0.0)
        du11, du21, du31 = du[0], du[1], du[2]
        # absolute velocity and rate
        V_xi = m.v_xi + U * r_e * u21
        V_eta = m.v_eta - U * r_e * u11
        V_zeta = m.hdot
        w_xi = wpx + U * u11
        w_eta = wpe + U * u21
        w_zeta = U * u31
        # dR_E/dt = a e^2 u31 u31_dot / (1 - e^2 u31^2)^(3/2) + h_dot
        r_e_dot = self.a * self.e2 * u31 * du31 / (1.0 - self.e2 * u31 * u31) ** 1.5 + m.hdot
        Vdot_xi = m.vdot_xi + U * (r_e_dot * u21 + r_e * du21)
        Vdot_eta = m.vdot_eta - U * (r_e_dot * u11 + r_e * du11)
        W_xi = w_eta * V_zeta - w_zeta * V_eta
        W_eta = w_zeta * V_xi - w_xi * V_zeta
        g_xi = U * U * r_e * u11 * u31
        g_eta = U * U * r_e * u21 * u31
        a_xi = Vdot_xi + W_xi - g_xi
        a_eta = Vdot_eta + W_eta - g_eta
        a_zeta = (self.gravity(u31, m.h) + U * U * r_e * (1.0 - u31 * u31)
                  + w_xi * V_eta - w_eta * V_xi)
        return a_xi, a_eta, a_zeta


# ----------------------------------------------------------------------------------------
# The computers (docs/model.md "The computers: one right-hand side, two parameter sets")
# ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _ComputerParams:
    """Earth model, switches and error factors of one computer (SI).

    a [m], e2 [-], eps [-] (inverse-radii coefficient), coriolis, gravity_projection (bool);
    ks, ba [m/s^2], k1, b1 [m/s^2], k2, b2 [rad/s] (2 each, xi/x then eta/y); kc (3), drift
    [rad/s] (3, x y z).
    """

    a: float
    e2: float
    eps: float
    coriolis: bool | str
    gravity_projection: bool
    ks: tuple = (0.0, 0.0)
    ba: tuple = (0.0, 0.0)
    k1: tuple = (0.0, 0.0)
    b1: tuple = (0.0, 0.0)
    k2: tuple = (0.0, 0.0)
    b2: tuple = (0.0, 0.0)
    kc: tuple = (0.0, 0.0, 0.0)
    drift: tuple = (0.0, 0.0, 0.0)


def _computer_rhs(p: _ComputerParams, u6, V, alpha, acc, h: float, hdot: float):
    """Steps 1-6 of the computer right-hand side.

    Parameters
    ----------
    p : _ComputerParams
        The computer.
    u6 : numpy.ndarray
        (6,) integrated cosines [-].
    V : numpy.ndarray
        (2,) absolute horizontal velocity V_xi, V_eta [m/s].
    alpha : numpy.ndarray
        (3,) platform angles alpha_x, alpha_y, alpha_z [rad] (zeros for the ideal computer).
    acc : tuple of float
        True apparent accelerations a_xi, a_eta, a_zeta [m/s^2].
    h, hdot : float
        True altitude [m] and vertical rate [m/s].

    Returns
    -------
    du : numpy.ndarray
        (6,) cosine derivatives [1/s].
    dV : numpy.ndarray
        (2,) velocity derivatives [m/s^2].
    omega : numpy.ndarray
        (3,) computed absolute rate of the trihedron (omega_xi, omega_eta, omega_zeta) [rad/s].
    """
    U = EARTH_RATE
    u11, u21, u31 = u6[0], u6[1], u6[2]
    V_xi, V_eta = V[0], V[1]
    a_xi, a_eta, a_zeta = acc
    ax, ay, az = alpha[0], alpha[1], alpha[2]
    # 1. radii, absolute and relative rates
    r_e = _prime_vertical(p.a, p.e2, u31) + h
    irx, ire, irxe = _inverse_radii(u11, u21, r_e, p.eps)
    w_xi, w_eta = _rates_from_velocity(V_xi, V_eta, irx, ire, irxe)
    w_zeta = U * u31
    wp_xi, wp_eta, wp_zeta = w_xi - U * u11, w_eta - U * u21, w_zeta - U * u31
    # 2. rates into the Poisson integrators (factors 9, 12)
    rho_xi = (1.0 + p.k2[0]) * wp_xi + p.b2[0]
    rho_eta = (1.0 + p.k2[1]) * wp_eta + p.b2[1]
    rho_zeta = wp_zeta
    du = _poisson(u6, rho_xi, rho_eta, rho_zeta)
    # 4. measured accelerations (factors 7, 10)
    at_x = (1.0 + p.ks[0]) * (a_xi + az * a_eta - ay * a_zeta) + p.ba[0]
    at_y = (1.0 + p.ks[1]) * (-az * a_xi + a_eta + ax * a_zeta) + p.ba[1]
    # 5. Coriolis/transport and gravity projection
    if p.coriolis:
        W_xi = w_eta * hdot - w_zeta * V_eta
        W_eta = w_zeta * V_xi - w_xi * hdot
        if p.coriolis == "transport_only":
            # W without its Coriolis part 2 U x v', with v' = V - U R_E (u21, -u11), v'_zeta = hdot
            v_xi = V_xi - U * r_e * u21
            v_eta = V_eta + U * r_e * u11
            W_xi = W_xi - 2.0 * U * (u21 * hdot - u31 * v_eta)
            W_eta = W_eta - 2.0 * U * (u31 * v_xi - u11 * hdot)
    else:
        W_xi = W_eta = 0.0
    if p.gravity_projection:
        g_xi = U * U * r_e * u11 * u31
        g_eta = U * U * r_e * u21 * u31
    else:
        g_xi = g_eta = 0.0
    # 6. velocity integrators (factors 8, 11)
    dV = np.array([
        (1.0 + p.k1[0]) * (at_x - W_xi + g_xi + p.b1[0]),
        (1.0 + p.k1[1]) * (at_y - W_eta + g_eta + p.b1[1]),
    ])
    return du, dV, np.array([w_xi, w_eta, w_zeta])


def _platform_rhs(p: _ComputerParams, omega_tilde, omega, alpha) -> np.ndarray:
    """Steps 3 and 7: platform angle rates d alpha [rad/s].

    Omega = (1 + kc) * omega~ (factor 13); d alpha = (Omega - omega) + drift - omega x alpha,
    with omega the ideal computer's absolute rate at the same stage.
    """
    Om = (1.0 + np.asarray(p.kc)) * omega_tilde
    wx, we, wz = omega
    ax, ay, az = alpha
    return np.array([
        Om[0] - wx + p.drift[0] - (we * az - wz * ay),
        Om[1] - we + p.drift[1] - (wz * ax - wx * az),
        Om[2] - wz + p.drift[2] - (wx * ay - we * ax),
    ])


def _ideal_rhs(p: _ComputerParams, x, acc, h, hdot):
    """Ideal derivative (8,) and its absolute rate omega (3,) [rad/s]."""
    du, dV, omega = _computer_rhs(p, x[0:6], x[6:8], np.zeros(3), acc, h, hdot)
    return np.concatenate([du, dV]), omega


def _real_rhs(p: _ComputerParams, xr, acc, h, hdot, omega_ideal):
    """Real derivative (11,) given the ideal absolute rate at the same stage."""
    alpha = xr[8:11]
    du, dV, omega_t = _computer_rhs(p, xr[0:6], xr[6:8], alpha, acc, h, hdot)
    dal = _platform_rhs(p, omega_t, omega_ideal, alpha)
    return np.concatenate([du, dV, dal])


def _computer_earth(scenario, true_ell: Ellipsoid) -> tuple[float, float, float]:
    """(a [m], e2 [-], eps [-]) of the real computer's Earth model."""
    mod = scenario.model
    if mod.earth == "same":
        a, e2 = true_ell.a, true_ell.e2
    elif mod.earth == "sphere":
        a = true_ell.mean_radius if mod.sphere_radius is None else float(mod.sphere_radius)
        e2 = 0.0
    else:
        raise ValueError(f"model.earth must be 'same' or 'sphere', got {mod.earth!r}")
    ep2 = e2 / (1.0 - e2)
    eps_by_name = {"exact": ep2, "first_order": e2}
    try:
        eps = eps_by_name[mod.inverse_radii]
    except KeyError:
        raise ValueError(f"model.inverse_radii must be one of {list(eps_by_name)}, "
                         f"got {mod.inverse_radii!r}") from None
    return a, e2, eps


# ----------------------------------------------------------------------------------------
# The run
# ----------------------------------------------------------------------------------------
def computer_params(scenario):
    """(true ellipsoid, ideal computer's parameters, real computer's parameters) of a scenario:
    the ideal computer on the true Earth with every term, the real one with the scenario's
    ``[model]`` and error factors."""
    true_ell = earth_model(scenario.earth.model, scenario.earth.radius)
    err: ErrorFactors = scenario.errors
    ideal_p = _ComputerParams(
        a=true_ell.a, e2=true_ell.e2, eps=(0.0 if true_ell.is_sphere else true_ell.ep2),
        coriolis=True, gravity_projection=True,
    )
    ca, ce2, ceps = _computer_earth(scenario, true_ell)
    real_p = _ComputerParams(
        a=ca, e2=ce2, eps=ceps,
        coriolis=(scenario.model.coriolis if scenario.model.coriolis == "transport_only"
                  else bool(scenario.model.coriolis)),
        gravity_projection=bool(scenario.model.gravity_projection),
        ks=tuple(err.accel_scale), ba=tuple(err.accel_bias),
        k1=tuple(err.integrator1_gain), b1=tuple(err.integrator1_offset),
        k2=tuple(err.integrator2_gain), b2=tuple(err.integrator2_offset),
        kc=tuple(err.correction_gain), drift=tuple(err.gyro_drift),
    )
    return true_ell, ideal_p, real_p


def run_twin(scenario, legs: dict, n_steps: int | None = None, noise_terms=None) -> TwinStates:
    """Direct modelling of the ideal and the real computer on one prescribed motion.

    Parameters
    ----------
    scenario : inslab.scenario.Scenario
        Run settings (step tau [s], output decimation, integrator name), true Earth, start
        point (phi0, lambda0, chi0 [rad], h is taken from ``legs``), error factors (SI) and
        the real computer's model. ``scenario.motion`` is not used: the motion is ``legs``.
    legs : dict of numpy.ndarray
        Motion profile, 1-D arrays of one length: ``t0`` leg start [s] (first 0),
        ``s0`` speed at leg start [m/s], ``sdot`` [m/s^2], ``th0`` heading theta at leg start
        [rad] (clockwise from xi), ``thdot`` [rad/s], ``h0`` [m], ``hdot`` [m/s]. Leg i applies
        for t0[i] <= t < t0[i+1]; the last leg never ends.
    n_steps : int, optional
        Number of steps; default round(duration / tau) (duration None: 3600 s).
    noise_terms : numpy.ndarray, optional
        (n_steps, 5) random sensor errors held during each step (``docs/stochastic.md``):
        added to the gyro drift x, y, z [rad/s] and the accelerometer bias x, y [m/s^2] of the
        real computer (e.g. :func:`inslab.noise.sequence`).

    Returns
    -------
    TwinStates
        Samples at steps 0, dec, 2 dec, ... <= n_steps.
    """
    tau, dec, n_steps, tab, n_sub, sub_index = step_grid(scenario, n_steps)

    # --- Earths and the truth
    true_ell, ideal_p, real_p = computer_params(scenario)
    gravity = _Gravity(true_ell, scenario.earth.gravity)
    motion = _Legs(legs)
    truth = _Truth(true_ell, gravity, motion)
    err: ErrorFactors = scenario.errors

    # --- initial conditions (factors 1-4)
    st = scenario.start
    U = EARTH_RATE
    m0 = motion(0.0)
    h0 = m0.h
    u_true = cosines_from_angles(st.latitude, st.longitude, st.track)
    r_e0 = _prime_vertical(ideal_p.a, ideal_p.e2, u_true[2]) + h0
    x = np.concatenate([u_true, [m0.v_xi + U * r_e0 * u_true[1], m0.v_eta - U * r_e0 * u_true[0]]])
    ur = cosines_from_angles(st.latitude + err.position[0], st.longitude + err.position[1],
                             st.track + err.track_input)
    rr_e0 = _prime_vertical(real_p.a, real_p.e2, ur[2]) + h0
    xr = np.concatenate([
        ur,
        [m0.v_xi + U * rr_e0 * ur[1] + err.velocity[0],
         m0.v_eta - U * rr_e0 * ur[0] + err.velocity[1]],
        [err.tilt[0], err.tilt[1], err.azimuth],
    ])

    # --- output buffers
    out_steps = list(range(0, n_steps + 1, dec))
    n_out = len(out_steps)
    res = TwinStates(
        t=np.empty(n_out), truth_u=np.empty((n_out, 6)), truth_h=np.empty(n_out),
        truth_v=np.empty((n_out, 2)), ideal=np.empty((n_out, 8)), real=np.empty((n_out, 11)),
    )

    def record(row: int, k: int):
        tk = k * tau
        mk = motion(tk)
        res.t[row] = tk
        res.truth_u[row] = u_true
        res.truth_h[row] = mk.h
        res.truth_v[row] = (mk.v_xi, mk.v_eta)
        res.ideal[row] = x
        res.real[row] = xr

    record(0, 0)
    row = 1
    dt_truth = tau / n_sub
    for k in range(n_steps):
        motion.pinned = motion.index((k + 0.5) * tau)
        if noise_terms is not None:  # this step's random drift and bias on top of the constants
            noisy_p = replace(real_p, drift=tuple(np.add(err.gyro_drift, noise_terms[k, 0:3])),
                              ba=tuple(np.add(err.accel_bias, noise_terms[k, 3:5])))
        # truth on its grid t_k + j tau / n_sub, j = 0..n_sub
        u_grid = [u_true]
        for j in range(n_sub):
            u_grid.append(truth.rk4_step(u_grid[-1], (k + j / n_sub) * tau, dt_truth))
        # computers: one explicit RK step with the same tableau
        K_ideal: list[np.ndarray] = []
        K_real: list[np.ndarray] = []
        for i in range(tab.n_stages):
            xs = x.copy()
            xrs = xr.copy()
            for j, aij in enumerate(tab.a[i]):
                if aij != 0.0:
                    xs = xs + tau * aij * K_ideal[j]
                    xrs = xrs + tau * aij * K_real[j]
            ti = (k + tab.c[i]) * tau
            mi = motion(ti)
            acc = truth.accelerations(u_grid[sub_index[i]], ti)
            kx, omega = _ideal_rhs(ideal_p, xs, acc, mi.h, mi.hdot)
            kxr = _real_rhs(real_p if noise_terms is None else noisy_p, xrs, acc, mi.h, mi.hdot, omega)
            K_ideal.append(kx)
            K_real.append(kxr)
        x = x + tau * sum(bi * Ki for bi, Ki in zip(tab.b, K_ideal))
        xr = xr + tau * sum(bi * Ki for bi, Ki in zip(tab.b, K_real))
        u_true = u_grid[-1]
        motion.pinned = None
        if (k + 1) % dec == 0:
            record(row, k + 1)
            row += 1
    return res
