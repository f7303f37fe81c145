"""Closed-form solutions of the error equations for the parked case.

At rest on a spherical Earth (radius R, apparent vertical acceleration g = a_zeta, Earth rate
U, latitude phi, s = sin phi, c = (u11, u21, u31) the Earth's axis in the trihedron) the
linear error equations of :mod:`.linear` split exactly (``docs/theory/error-equations.md``)
into

- the platform error relative to the computed trihedron, psi = alpha - beta:

      psi' = eps - U c x psi,      eps = drift + kc o (U c) - b2   (effective drift),

  solved by psi(t) = E(t) psi0 + S(t) eps with E(t) = exp(-U t [c x]) (Rodrigues) and
  S(t) = integral_0^t E;
- the horizontal position error p = R (beta_eta, -beta_xi), z = p_xi + i p_eta:

      z'' + 2 i U s z' + nu^2 z = f(t),   nu^2 = g / R,
      f = (da_x + b1_x + U s R b2_xi) + i (da_y + b1_y + U s R b2_eta) + i g (psi_x + i psi_y),

  (the Foucault-coupled Schuler oscillator, free frequencies nu' -+ U s, nu' = sqrt(nu^2 + U^2 s^2));
- beta_zeta = const, alpha = psi + beta, and the velocity errors
  dV_xi = p_xi' - U s p_eta - U R u11 beta_zeta - R b2_eta,
  dV_eta = p_eta' + U s p_xi - U R u21 beta_zeta + R b2_xi.

Kinds (each drops what its name says; the outputs then follow through H of :mod:`.linear`):

``"schuler"``
    U = 0 in the dynamics: two independent Schuler channels, psi = psi0 + eps t:
    p = p0 cos nu t + (p0'/nu) sin nu t + (f0/nu^2)(1 - cos nu t) + (f1/nu^2)(t - sin nu t / nu)
    (accelerometer bias: dV = (da/nu) sin nu t, position (da/nu^2)(1 - cos nu t); horizontal
    drift: position R eps (t - sin nu t / nu); initial velocity: (dV/nu) sin nu t; tilt:
    R alpha (1 - cos nu t), signs by axis). Valid for t << 1/(U sin phi) (Foucault rotation
    U s t of the oscillation neglected) and t << 1/U. Factors: tilt, velocity, horizontal
    drifts, accelerometer bias, first-integrator offsets, x/y correction gains (whose
    Schuler-only response is not zero; the azimuth and the position/track errors, the
    azimuth drift and the second-integrator offsets act through the Earth rate only).
``"foucault"``
    The exact solution of the equations above (particular solution for the forcing terms
    const, t, e^(+-iUt) plus the two free Foucault-Schuler modes): exact for the linear
    model at rest on a sphere, every factor.
``"earth_rate"``
    The 24-hour solution: the free Schuler-Foucault oscillation dropped, z = f(t)/nu^2 (the
    platform stays level, alpha_x = alpha_y = 0, beta_h = -psi_h), psi exact. Neglects the
    free oscillation (relative size ~U/nu = 0.06 for drifts and an azimuth error) and O(U^2/nu^2).
    Factors: gyro drifts, initial azimuth, initial track, initial latitude/longitude errors,
    second-integrator offsets, correction gains.

On an ellipsoid the same formulas are used with R = R_E (the computer's radius at the start
point): the flattening terms (relative size e'^2 cos^2 phi ~ 0.2 %) are neglected, which shifts
the Schuler frequency and so the phase of the oscillation over many periods.

These kinds take their inputs (effective drift, forcing, initial state) and their outputs from
the matrices of :mod:`.linear`, so agreeing with its matrix exponential checks only the time
propagation. :func:`classical` is derived on its own: the textbook single-factor forms of the
two Schuler channels along xi and eta, written out from the physics with the ellipsoid's
normal-section radii in the direction of the track, without any matrix of :mod:`.linear`
(tests/test_closed_forms_independent.py checks it against the direct model and against the
"schuler" kind).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from inslab.errormodel import linear_equations as L
from inslab.errormodel import linear_reference as LR
from inslab.motion import plan_motion
from inslab.scenario import Scenario

KINDS = ("schuler", "foucault", "earth_rate")

#: factors (and components) each kind has a closed form for
_NOT_COVERED = {
    "schuler": {"azimuth": None, "track_input": None, "position": None, "gyro_drift": (2,),
                "correction_gain": (2,), "integrator2_offset": None},
    "foucault": {},
    "earth_rate": {"tilt": None, "velocity": None, "accel_bias": None, "integrator1_offset": None},
}


@dataclass
class ClosedFormResult:
    """A closed-form solution.

    Attributes
    ----------
    scenario : Scenario
    kind : str
        "schuler", "foucault" or "earth_rate".
    columns : dict of str to numpy.ndarray
        ``t_s`` and the error columns of :data:`inslab.errormodel.linear.ERROR_COLUMNS`.
    x : numpy.ndarray
        (n, 8) error state (:data:`inslab.errormodel.linear.STATE`).
    params : dict
        R [m], g [m/s^2], nu [rad/s], U [rad/s], latitude [rad].
    assumptions : str
    """

    scenario: Scenario
    kind: str
    columns: dict
    x: np.ndarray
    params: dict
    assumptions: str

    @property
    def t_s(self) -> np.ndarray:
        return self.columns["t_s"]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]


ASSUMPTIONS = {
    "schuler": "parked; sphere of radius R_E, g = a_zeta; Earth rate neglected in the error "
               "dynamics (single-channel Schuler oscillators, psi = psi0 + eps t); valid for "
               "t << 1/(U sin phi)",
    "foucault": "parked; sphere of radius R_E, g = a_zeta; exact solution of the linear error "
                "equations at rest (Foucault-coupled Schuler oscillator forced by the exact psi)",
    "earth_rate": "parked; sphere of radius R_E, g = a_zeta; free Schuler-Foucault oscillation "
                  "neglected (z = f/nu^2, platform level), psi exact: the 24-hour solution",
}


def covers(kind: str, errors) -> bool:
    """Whether ``kind`` has a closed form for every nonzero factor of ``errors``."""
    return covered_by(_NOT_COVERED[kind], errors)


def covered_by(excl: dict, errors) -> bool:
    """Whether no nonzero factor of ``errors`` is in ``excl`` ({factor: None (all components)
    or the indices of the components a closed form does not cover})."""
    for key in errors.nonzero():
        if key not in excl:
            continue
        comps = excl[key]
        v = np.atleast_1d(getattr(errors, key))
        if comps is None or np.any(v[list(comps)] != 0.0):
            return False
    return True


def psi_solution(t, psi0, eps, c, U):
    """psi(t) (n, 3) of psi' = eps - U c x psi, psi(0) = psi0 (c a unit vector)."""
    t = np.asarray(t, dtype=float)[:, None, None]
    C = L.cross_matrix(np.asarray(c, dtype=float))
    C2 = C @ C
    I = np.eye(3)
    if U == 0.0:
        return psi0[None, :] + t[:, :, 0] * eps[None, :]
    ut = U * t
    E = I - np.sin(ut) * C + (1.0 - np.cos(ut)) * C2
    Sm = t * I - (1.0 - np.cos(ut)) / U * C + (t - np.sin(ut) / U) * C2
    return np.einsum("nij,j->ni", E, psi0) + np.einsum("nij,j->ni", Sm, eps)


def _psi_terms(psi0, eps, c, U):
    """psi(t) = K0 + K1 t + Kc cos Ut + Ks sin Ut."""
    C = L.cross_matrix(np.asarray(c, dtype=float))
    C2 = C @ C
    I = np.eye(3)
    K0 = (I + C2) @ psi0 - C @ eps / U
    K1 = (I + C2) @ eps
    Kc = -C2 @ psi0 + C @ eps / U
    Ks = -C @ psi0 - C2 @ eps / U
    return K0, K1, Kc, Ks


def _w(v):
    return v[0] + 1j * v[1]


def harmonic_forcing(A, coef, psi0, eps, c, U):
    """The forcing A + coef (psi_x + i psi_y) of the horizontal oscillator, psi the solution of
    psi' = eps - U c x psi, as F0 + F1 t + Fp e^(i U t) + Fm e^(-i U t) (A, coef complex)."""
    K0, K1, Kc, Ks = _psi_terms(psi0, eps, c, U)
    F0 = A + coef * _w(K0)
    F1 = coef * _w(K1)
    Fc = coef * _w(Kc)
    Fs = coef * _w(Ks)
    return F0, F1, 0.5 * (Fc - 1j * Fs), 0.5 * (Fc + 1j * Fs)


def foucault_oscillator(t, z0, zd0, F0, F1, Fp, Fm, U, s, nu):
    """z, z' (complex, (n,)) of the Foucault-coupled Schuler oscillator

        z'' + 2 i U s z' + nu^2 z = F0 + F1 t + Fp e^(i U t) + Fm e^(-i U t),  z(0) = z0, z'(0) = zd0:

    the particular solution of each forcing term plus the two free modes
    exp(i (-U s +- sqrt(nu^2 + U^2 s^2)) t)."""
    nu2 = nu * nu
    P = lambda mu: mu * mu + 2j * U * s * mu + nu2  # noqa: E731
    A1 = F1 / nu2
    A0 = (F0 - 2j * U * s * A1) / nu2
    Ap = Fp / P(1j * U)
    Am = Fm / P(-1j * U)
    ep, em = np.exp(1j * U * t), np.exp(-1j * U * t)
    zp = A0 + A1 * t + Ap * ep + Am * em
    zpd = A1 + 1j * U * (Ap * ep - Am * em)
    nup = math.sqrt(nu2 + (U * s) ** 2)
    m1, m2 = 1j * (-U * s + nup), 1j * (-U * s - nup)
    d0 = z0 - (A0 + Ap + Am)
    d1 = zd0 - (A1 + 1j * U * (Ap - Am))
    C1 = (d1 - m2 * d0) / (m1 - m2)
    C2 = d0 - C1
    e1, e2 = np.exp(m1 * t), np.exp(m2 * t)
    return zp + C1 * e1 + C2 * e2, zpd + m1 * C1 * e1 + m2 * C2 * e2


def schuler_oscillator(t, z0, zd0, f0, f1, nu):
    """z, z' of z'' + nu^2 z = f0 + f1 t, z(0) = z0, z'(0) = zd0 (no Earth rate)."""
    cs, sn = np.cos(nu * t), np.sin(nu * t)
    z = z0 * cs + zd0 / nu * sn + f0 / nu**2 * (1.0 - cs) + f1 / nu**2 * (t - sn / nu)
    zd = -z0 * nu * sn + zd0 * cs + f0 / nu * sn + f1 / nu**2 * (1.0 - cs)
    return z, zd


def quasi_static(t, F0, F1, Fp, Fm, U, nu):
    """z = f(t) / nu^2 and its derivative: the forced response with the free oscillation and
    the O(U^2 / nu^2) terms dropped (the 24-hour solution)."""
    ep, em = np.exp(1j * U * t), np.exp(-1j * U * t)
    return (F0 + F1 * t + Fp * ep + Fm * em) / nu**2, (F1 + 1j * U * (Fp * ep - Fm * em)) / nu**2


class _Parked:
    """The parked problem in (p, p', psi, beta_zeta) form."""

    def __init__(self, scenario: Scenario):
        ref0 = LR.reference_initial(scenario)
        e = scenario.errors.packed()
        self.ref0 = ref0
        c = L._terms(ref0, ref0.E_comp)
        self.R = float(c.R)
        self.g = float(ref0.a[2])
        self.U = float(ref0.E_true[L._k.E_U])
        self.c = np.asarray(ref0.u[:, 0], dtype=float)
        self.s = float(self.c[2])
        self.nu = math.sqrt(self.g / self.R)
        b = L.B(ref0) @ e + L.forcing(ref0)
        x0 = L.initial_matrix(ref0) @ e + L.initial_offset(ref0)
        self.eps = b[L.IA] - b[L.IB]
        self.b2 = b[L.IB][:2]
        self.facc = b[L.IV]
        self.psi0 = x0[L.IA] - x0[L.IB]
        self.bz = float(x0[7])
        R, U, s = self.R, self.U, self.s
        u11, u21 = self.c[0], self.c[1]
        p0 = np.array([R * x0[6], -R * x0[5]])
        pd0 = np.array([x0[0] + U * s * p0[1] + U * R * u11 * self.bz + R * self.b2[1],
                        x0[1] - U * s * p0[0] + U * R * u21 * self.bz - R * self.b2[0]])
        self.z0 = p0[0] + 1j * p0[1]
        self.zd0 = pd0[0] + 1j * pd0[1]

    def state(self, z, zd, psi):
        """The error state (n, 8) from z, z' (n,) and psi (n, 3)."""
        R, U, s = self.R, self.U, self.s
        u11, u21 = self.c[0], self.c[1]
        n = len(z)
        x = np.empty((n, 8))
        px, py = z.real, z.imag
        x[:, 5] = -py / R
        x[:, 6] = px / R
        x[:, 7] = self.bz
        x[:, 2:5] = psi + x[:, 5:8]
        x[:, 0] = zd.real - U * s * py - U * R * u11 * self.bz - R * self.b2[1]
        x[:, 1] = zd.imag + U * s * px - U * R * u21 * self.bz + R * self.b2[0]
        return x

    def schuler(self, t):
        nu, g = self.nu, self.g
        psi = psi_solution(t, self.psi0, self.eps, self.c, 0.0)
        f0 = self.facc[0] + 1j * self.facc[1] + 1j * g * _w(self.psi0)
        f1 = 1j * g * _w(self.eps)
        z, zd = schuler_oscillator(t, self.z0, self.zd0, f0, f1, nu)
        return self.state(z, zd, psi)

    def _forcing_terms(self):
        U, s, R, g = self.U, self.s, self.R, self.g
        Facc = (self.facc[0] + U * s * R * self.b2[0]) + 1j * (self.facc[1] + U * s * R * self.b2[1])
        return harmonic_forcing(Facc, 1j * g, self.psi0, self.eps, self.c, U)

    def foucault(self, t):
        U, s, nu = self.U, self.s, self.nu
        psi = psi_solution(t, self.psi0, self.eps, self.c, U)
        z, zd = foucault_oscillator(t, self.z0, self.zd0, *self._forcing_terms(), U, s, nu)
        return self.state(z, zd, psi)

    def earth_rate(self, t):
        U, nu = self.U, self.nu
        psi = psi_solution(t, self.psi0, self.eps, self.c, U)
        z, zd = quasi_static(t, *self._forcing_terms(), U, nu)
        return self.state(z, zd, psi)


def closed_form(scenario: Scenario, kind: str = "auto") -> ClosedFormResult | None:
    """The closed-form error solution of a parked scenario.

    Parameters
    ----------
    scenario : Scenario
    kind : {"auto", "schuler", "foucault", "earth_rate"}
        "auto" is "foucault" (the complete one; it has a form for every factor at rest).

    Returns
    -------
    ClosedFormResult or None
        None when the vehicle moves, when the computer's equations leave out W or g' (the
        structure of the equations changes), or when ``kind`` has no closed form for one of
        the scenario's nonzero factors. Columns at the direct run's output times.
    """
    if kind == "auto":
        kind = "foucault"
    if kind not in KINDS:
        raise ValueError(f"closed_form: unknown kind {kind!r}; expected auto or one of {', '.join(KINDS)}")
    plan = plan_motion(scenario)
    if not LR._is_parked(plan):
        return None
    if not (scenario.model.coriolis and scenario.model.gravity_projection):
        return None
    if not covers(kind, scenario.errors):
        return None
    if scenario.run.duration is None:
        scenario = scenario.replace(run=replace(scenario.run, duration=plan.duration))
    t = LR._output_grid(scenario, plan)
    pk = _Parked(scenario)
    x = getattr(pk, kind)(t)
    n = len(t)
    r0 = pk.ref0
    ref = L.Reference(t=t, u=np.broadcast_to(r0.u, (n, 3, 3)).copy(), V=np.broadcast_to(r0.V, (n, 2)).copy(),
                      h=np.full(n, float(r0.h)), hdot=np.full(n, float(r0.hdot)),
                      a=np.broadcast_to(r0.a, (n, 3)).copy(), E_true=r0.E_true, E_comp=r0.E_comp)
    cols = LR.output_columns(ref, x)
    cols["t_s"] = t
    params = {"R": pk.R, "g": pk.g, "nu": pk.nu, "U": pk.U, "latitude": math.asin(pk.s)}
    return ClosedFormResult(scenario, kind, cols, x, params, ASSUMPTIONS[kind])


# -- the classical single-factor forms, derived on their own ----------------------------------
#: factors the classical forms cover (every other factor must be zero)
CLASSICAL_FACTORS = ("tilt", "azimuth", "velocity", "gyro_drift", "accel_bias", "integrator1_offset",
                     "correction_gain")

CLASSICAL_ASSUMPTIONS = (
    "parked on the scenario's Earth (ellipsoid or sphere), any track chi; two single-channel Schuler "
    "oscillators along xi and eta with the normal-section radii 1/R_xi = cos^2 chi/M + sin^2 chi/N, "
    "1/R_eta = sin^2 chi/M + cos^2 chi/N (Euler) and g = normal gravity; the Earth rate enters only "
    "through the constant effective drifts of an azimuth error (-U u21 alpha_z, U u11 alpha_z) and of "
    "the correction-loop gains (k U u11, k U u21); neglected: the other Earth-rate couplings "
    "(relative size U t and U sin(phi)/nu) and the cross curvature 1/R_xieta (<= e'^2 cos^2 phi / 2)")


def classical(scenario: Scenario) -> ClosedFormResult | None:
    """The textbook single-channel error solutions of a parked INS, written out from the
    physics of the two horizontal channels, independently of :mod:`.linear` (no matrix of
    that module is used).

    Channel along xi (platform x, azimuth chi), position error s_xi [m] along xi: the x
    accelerometer senses -g alpha_y + da_x (+ the first-integrator offset), the platform is
    torqued about eta at s_xi'/R_xi, so with psi_y = alpha_y - s_xi/R_xi = alpha_y(0) + eps_y t

        s_xi'' + nu_xi^2 s_xi = da_x - g psi_y,   nu_xi^2 = g / R_xi,

    s_xi = (da_x - g alpha_y0)/nu^2 (1 - cos nu t) + dV_xi0/nu sin nu t - g eps_y/nu^2 (t - sin(nu t)/nu).
    Channel along eta (platform y, to the left of xi): the y accelerometer senses +g alpha_x,
    the platform turns about xi at -s_eta'/R_eta, psi_x = alpha_x + s_eta/R_eta:

        s_eta = (da_y + g alpha_x0)/nu^2 (1 - cos nu t) + dV_eta0/nu sin nu t + g eps_x/nu^2 (t - sin(nu t)/nu).

    North and east from xi = cos chi N + sin chi E, eta = sin chi N - cos chi E. The effective
    drifts: the gyro drifts, the correction-loop gain k on the Earth-rate command (k U u11,
    k U u21 with u11 = cos phi cos chi, u21 = cos phi sin chi), and an azimuth error alpha_z,
    which turns the Earth rate into a horizontal rate error U (-u21, u11) alpha_z.

    Returns None unless the vehicle is parked, the computer's model is the true Earth's and
    only :data:`CLASSICAL_FACTORS` are nonzero. Columns: ``t_s`` and the error columns
    err_north_m, err_east_m, err_vn_mps, err_ve_mps, alpha_x_arcmin, alpha_y_arcmin.
    """
    from inslab.earth import EARTH_RATE, earth_model

    plan = plan_motion(scenario)
    if not LR._is_parked(plan):
        return None
    m = scenario.model
    if not (m.coriolis is True and m.gravity_projection and m.earth == "same" and m.inverse_radii == "exact"):
        return None
    e = scenario.errors
    if any(k not in CLASSICAL_FACTORS for k in e.nonzero()) or e.gyro_drift[2] != 0.0 \
            or e.correction_gain[2] != 0.0:
        return None
    ell = earth_model(scenario.earth.model, scenario.earth.radius)
    st = scenario.start
    lat, chi, h = st.latitude, st.track, st.altitude
    mr = float(ell.meridian_radius(lat)) + h
    nr = float(ell.prime_vertical_radius(lat)) + h
    cc, sc = math.cos(chi), math.sin(chi)
    r_xi = 1.0 / (cc * cc / mr + sc * sc / nr)
    r_eta = 1.0 / (sc * sc / mr + cc * cc / nr)
    g = float(scenario.earth.gravity) if scenario.earth.gravity is not None else float(ell.normal_gravity(lat, h))
    U = EARTH_RATE
    u11, u21 = math.cos(lat) * cc, math.cos(lat) * sc
    eps_x = e.gyro_drift[0] + e.correction_gain[0] * U * u11 - U * u21 * e.azimuth
    eps_y = e.gyro_drift[1] + e.correction_gain[1] * U * u21 + U * u11 * e.azimuth
    da_x = e.accel_bias[0] + e.integrator1_offset[0]
    da_y = e.accel_bias[1] + e.integrator1_offset[1]
    run = scenario.run
    duration = plan.duration
    n_out = int(round(duration / run.step)) // run.decimation + 1
    t = np.arange(n_out) * run.decimation * run.step

    def channel(f0, v0, eps_g, radius):
        """s, s' of s'' + nu^2 s = f0 + eps_g t (eps_g the forcing's rate), s(0) = 0, s'(0) = v0."""
        nu = math.sqrt(g / radius)
        cs, sn = np.cos(nu * t), np.sin(nu * t)
        s = f0 / nu**2 * (1.0 - cs) + v0 / nu * sn + eps_g / nu**2 * (t - sn / nu)
        sd = f0 / nu * sn + v0 * cs + eps_g / nu**2 * (1.0 - cs)
        return s, sd

    s_xi, v_xi = channel(da_x - g * e.tilt[1], e.velocity[0], -g * eps_y, r_xi)
    s_eta, v_eta = channel(da_y + g * e.tilt[0], e.velocity[1], g * eps_x, r_eta)
    alpha_y = e.tilt[1] + eps_y * t + s_xi / r_xi
    alpha_x = e.tilt[0] + eps_x * t - s_eta / r_eta
    cols = {
        "t_s": t,
        "err_north_m": s_xi * cc + s_eta * sc,
        "err_east_m": s_xi * sc - s_eta * cc,
        "err_vn_mps": v_xi * cc + v_eta * sc,
        "err_ve_mps": v_xi * sc - v_eta * cc,
        "alpha_x_arcmin": alpha_x * L.RAD2ARCMIN,
        "alpha_y_arcmin": alpha_y * L.RAD2ARCMIN,
    }
    params = {"R_xi": r_xi, "R_eta": r_eta, "g": g, "nu_xi": math.sqrt(g / r_xi), "nu_eta": math.sqrt(g / r_eta),
              "U": U, "latitude": lat, "track": chi}
    return ClosedFormResult(scenario, "classical", cols, np.empty((n_out, 0)), params, CLASSICAL_ASSUMPTIONS)
