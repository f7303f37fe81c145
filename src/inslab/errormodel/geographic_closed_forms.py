"""Closed-form solutions of the geographic (I-21 type) system's errors, parked.

The classical analysis of a north-pointing platform at rest (``docs/theory/i21.md``,
"Closed forms at rest"), written out from the physics of the geographic channels, not from
the matrices of :mod:`.geographic_linear`. On a sphere of radius R with apparent vertical
acceleration g, Earth rate U, latitude phi (s = sin phi, c = cos phi), ENU axes:

- the computed geographic trihedron is turned from the true one by
  dtheta = (-dphi, dlambda c, dlambda s); the platform's error relative to it,
  psi = alpha - dtheta, obeys

      psi' = eps - Omega x psi,   Omega = U (0, c, s),
      eps = drift + k_c o Omega + (b2_phi, -c b2_lambda, -s b2_lambda)

  (the platform is torqued at the computed rate, which follows the computed position: the
  position error cancels out of psi; the second-integrator offsets are the only navigation
  errors that tilt the computed frame without moving the platform); psi is the Earth-rate
  (24 h) rotation of psi0 plus the integral of eps (:func:`.closed_forms.psi_solution`);
- the horizontal position error p = (p_E, p_N) = R (dlambda c, dphi) and w = p_N - i p_E:
  the accelerometers sense the tilt alpha = psi + dtheta (alpha_x = psi_x - p_N / R,
  alpha_y = psi_y + p_E / R) and the Coriolis term of the computed velocity, so

      w'' + 2 i U s w' + nu^2 w = g (psi_x + i psi_y) + (a_N - i a_E) + 2 U s R (c b2_lambda + i b2_phi),

  nu^2 = g / R, a = accelerometer bias + first-integrator offset (east, north): the
  Foucault-coupled Schuler oscillator, frequencies nu' -+ U s, nu' = sqrt(nu^2 + U^2 s^2);
- dv_N = p_N' - R b2_phi, dv_E = p_E' - R c b2_lambda, alpha = psi + dtheta;
- initial: w(0) = R (dphi0 - i c dlambda0), w'(0) = (dv_N0 + R b2_phi) - i (dv_E0 + R c b2_lambda),
  psi0 = (tilt_x + dphi0, tilt_y - c dlambda0, azimuth - s dlambda0).

At rest the scale-factor and gain errors of the accelerometers and of both integrators
multiply zero signals: they have no first-order effect.

Kinds (as the orthodromic :mod:`.closed_forms`):

``"foucault"``
    The exact solution of the equations above, every factor.
``"schuler"``
    The Earth rate dropped in the dynamics (psi = psi0 + eps t, w'' + nu^2 w = forcing):
    single-channel Schuler oscillations, valid for t << 1/(U s). Not for the factors that act
    through the Earth rate only (azimuth, position, azimuth drift and correction gain,
    second-integrator offsets).
``"earth_rate"``
    The 24-hour solution: the free Schuler-Foucault oscillation dropped (w = forcing / nu^2),
    psi exact. For the gyro drifts, azimuth, position, second-integrator offsets and
    correction gains.

On an ellipsoid R is the Gaussian radius sqrt(M N) + h at the start (the flattening terms, of
relative size e'^2 cos^2 phi ~ 0.2 %, are neglected).
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from inslab.errormodel import closed_forms as CF
from inslab.errormodel import geographic_linear as GL
from inslab.errormodel import linear_reference as LR
from inslab.motion import plan_motion
from inslab.scenario import Scenario

KINDS = CF.KINDS

_NOT_COVERED = {
    "schuler": {"azimuth": None, "position": None, "gyro_drift": (2,), "correction_gain": (2,),
                "integrator2_offset": None},
    "foucault": {},
    "earth_rate": {"tilt": None, "velocity": None, "accel_bias": None, "integrator1_offset": None},
}

ASSUMPTIONS = {
    "schuler": "geographic system parked; sphere of radius R (Gaussian radius at the start), g = f_U; "
               "Earth rate neglected in the error dynamics (Schuler oscillators, psi = psi0 + eps t); "
               "valid for t << 1/(U sin phi)",
    "foucault": "geographic system parked; sphere of radius R (Gaussian radius at the start), g = f_U; "
                "exact solution of the linear error equations at rest (Foucault-coupled Schuler "
                "oscillator forced by the exact psi)",
    "earth_rate": "geographic system parked; sphere of radius R (Gaussian radius at the start), g = f_U; "
                  "free Schuler-Foucault oscillation neglected (w = forcing / nu^2), psi exact: the "
                  "24-hour solution",
}


def covers(kind: str, errors) -> bool:
    """Whether ``kind`` has a closed form for every nonzero factor of ``errors``."""
    return CF.covered_by(_NOT_COVERED[kind], errors)


class _Parked:
    """The parked geographic problem: psi, w, and the error state from them."""

    def __init__(self, scenario: Scenario):
        ref0 = GL.reference_initial(scenario)
        self.ref0 = ref0
        e = scenario.errors
        lat, h = float(ref0.lat), float(ref0.h)
        from inslab.mechanization.common import computer_earth

        ell = computer_earth(scenario)     # the radii the computer's Schuler loop closes with
        self.R = math.sqrt(float(ell.meridian_radius(lat)) * float(ell.prime_vertical_radius(lat))) + h
        self.g = float(ref0.f[2])          # the truth's apparent vertical acceleration
        self.U = float(ell.omega)
        self.lat = lat
        s, c = math.sin(lat), math.cos(lat)
        self.s, self.c = s, c
        self.axis = np.array([0.0, c, s])  # the Earth's axis in E, N, U
        U, R = self.U, self.R
        b2_lam, b2_phi = e.integrator2_offset
        self.b2_lam, self.b2_phi = b2_lam, b2_phi
        Omega = U * self.axis
        self.eps = (np.asarray(e.gyro_drift, dtype=float) + np.asarray(e.correction_gain) * Omega
                    + np.array([b2_phi, -c * b2_lam, -s * b2_lam]))
        aE = e.accel_bias[0] + e.integrator1_offset[0]
        aN = e.accel_bias[1] + e.integrator1_offset[1]
        self.A = (aN - 1j * aE) + 2.0 * U * s * R * (c * b2_lam + 1j * b2_phi)
        dphi0, dlam0 = e.position
        dvE0, dvN0 = e.velocity
        self.psi0 = np.array([e.tilt[0] + dphi0, e.tilt[1] - c * dlam0, e.azimuth - s * dlam0])
        self.w0 = R * (dphi0 - 1j * c * dlam0)
        self.wd0 = (dvN0 + R * b2_phi) - 1j * (dvE0 + R * c * b2_lam)
        self.nu = math.sqrt(self.g / R)

    def state(self, w, wd, psi):
        """The error state (n, 7) (:data:`.geographic_linear.STATE`) from w, w' and psi."""
        R, c, s = self.R, self.c, self.s
        pN, pE = w.real, -w.imag
        vN, vE = wd.real, -wd.imag
        x = np.empty((len(w), 7))
        x[:, 0] = pN / R
        x[:, 1] = pE / (R * c)
        x[:, 2] = vE - R * c * self.b2_lam
        x[:, 3] = vN - R * self.b2_phi
        x[:, 4] = psi[:, 0] - pN / R
        x[:, 5] = psi[:, 1] + pE / R
        x[:, 6] = psi[:, 2] + pE * (s / c) / R
        return x

    def schuler(self, t):
        psi = CF.psi_solution(t, self.psi0, self.eps, self.axis, 0.0)
        f0 = self.A - 2.0 * self.U * self.s * self.R * (self.c * self.b2_lam + 1j * self.b2_phi) \
            + self.g * CF._w(self.psi0)
        f1 = self.g * CF._w(self.eps)
        w, wd = CF.schuler_oscillator(t, self.w0, self.wd0, f0, f1, self.nu)
        return self.state(w, wd, psi)

    def _forcing(self):
        return CF.harmonic_forcing(self.A, self.g, self.psi0, self.eps, self.axis, self.U)

    def foucault(self, t):
        psi = CF.psi_solution(t, self.psi0, self.eps, self.axis, self.U)
        w, wd = CF.foucault_oscillator(t, self.w0, self.wd0, *self._forcing(), self.U, self.s, self.nu)
        return self.state(w, wd, psi)

    def earth_rate(self, t):
        psi = CF.psi_solution(t, self.psi0, self.eps, self.axis, self.U)
        w, wd = CF.quasi_static(t, *self._forcing(), self.U, self.nu)
        return self.state(w, wd, psi)


def closed_form(scenario: Scenario, kind: str = "auto") -> CF.ClosedFormResult | None:
    """The closed-form error solution of a parked geographic scenario.

    Parameters
    ----------
    scenario : Scenario
    kind : {"auto", "schuler", "foucault", "earth_rate"}
        "auto" is "foucault".

    Returns
    -------
    ClosedFormResult or None
        ``x`` the geographic error state (n, 7); columns ``t_s`` and the error columns. None
        when the vehicle moves, the computer leaves out the Coriolis term, or ``kind`` has no
        form for one of the nonzero factors.
    """
    if kind == "auto":
        kind = "foucault"
    if kind not in KINDS:
        raise ValueError(f"closed_form: unknown kind {kind!r}; expected auto or one of {', '.join(KINDS)}")
    plan = plan_motion(scenario)
    if not LR._is_parked(plan):
        return None
    if scenario.model.coriolis is False:
        return None
    if not covers(kind, scenario.errors):
        return None
    if scenario.run.duration is None:
        scenario = scenario.replace(run=replace(scenario.run, duration=plan.duration))
    t = LR._output_grid(scenario, plan)
    pk = _Parked(scenario)
    x = getattr(pk, kind)(t)
    cols = GL.output_columns(pk.ref0.constant(t), x)
    cols["t_s"] = t
    params = {"R": pk.R, "g": pk.g, "nu": pk.nu, "U": pk.U, "latitude": pk.lat}
    return CF.ClosedFormResult(scenario, kind, cols, x, params, ASSUMPTIONS[kind])
