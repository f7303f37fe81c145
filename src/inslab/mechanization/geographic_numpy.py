"""Plain NumPy twin of the I-21-type (geographic trihedron) kernel, the test oracle.

A second, step-by-step implementation of ``docs/theory/i21.md`` in plain Python/NumPy. The
truth is taken from :mod:`inslab.mechanization.numpy_twin` (the independent NumPy truth of the
orthodromic system, itself checked against the kernels); the geographic computers are
written out again here without any of :mod:`inslab._kernels`. Meant for a few thousand steps.

State layouts
-------------
ideal ``x``: (phi, lambda [rad], v_E, v_N [m/s]);
real ``x~``: (phi, lambda, v_E, v_N, alpha_x, alpha_y, alpha_z [rad]), axes x east, y north,
z up; with the exact platform model (``[model] platform = "exact"``) the platform is a
direction-cosine matrix C_PG (geographic -> platform components, 9 numbers row-major) in place
of alpha, integrated by the run's scheme and re-orthonormalised after every step by SciPy
(:class:`scipy.spatial.transform.Rotation`, the nearest rotation), where the kernel carries a
quaternion::

    measured specific force   f_P = C_PG f
    platform rate (P axes)    w = (1 + k_c) omega~ + omega_dr - C_PG omega
    kinematics                dC_PG/dt = -[w x] C_PG

The recorded real state is then (phi, lambda, v_E, v_N) and the rotation vector of the
platform relative to the geographic trihedron (SciPy's ``as_rotvec`` of C_GP = C_PG^T).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.spatial.transform import Rotation

from inslab.earth import EARTH_RATE, earth_model
from inslab.mechanization.numpy_twin import TwinStates, _Gravity, _Legs, _Truth, cosines_from_angles, step_grid

__all__ = ["GeoTwinStates", "run_geographic_twin"]


#: states at the output samples (the orthodromic twin's container): t (n,), truth_u (n, 6),
#: truth_h (n,), truth_v (n, 2), ideal (n, 4: phi, lambda, v_E, v_N), real (n, 7: + alpha)
GeoTwinStates = TwinStates


@dataclass(frozen=True)
class _Geo:
    """One geographic computer: Earth (a [m], e2), Coriolis switch, error factors (SI)."""

    a: float
    e2: float
    coriolis: bool
    ks: tuple = (0.0, 0.0)
    ba: tuple = (0.0, 0.0)
    k1: tuple = (0.0, 0.0)
    b1: tuple = (0.0, 0.0)
    k2: tuple = (0.0, 0.0)   # (lambda, phi) integrators
    b2: tuple = (0.0, 0.0)
    kc: tuple = (0.0, 0.0, 0.0)
    drift: tuple = (0.0, 0.0, 0.0)

    def radii(self, phi: float, h: float) -> tuple[float, float]:
        """(M + h, N + h) [m]."""
        w = 1.0 - self.e2 * math.sin(phi) ** 2
        return self.a * (1.0 - self.e2) / w ** 1.5 + h, self.a / math.sqrt(w) + h

    def rates(self, phi, vE, vN, h):
        """Transport rate rho (E, N, U) and Earth rate Omega (E, N, U) [rad/s]."""
        rm, rn = self.radii(phi, h)
        rho = np.array([-vN / rm, vE / rn, vE * math.tan(phi) / rn])
        Om = EARTH_RATE * np.array([0.0, math.cos(phi), math.sin(phi)])
        return rho, Om

    def rhs(self, x, f_enu, h, hdot, C_pg=None):
        """Navigation part: (d phi, d lambda, d v_E, d v_N) and the absolute rate omega~ (3).
        ``C_pg`` (3, 3): the exact platform's cosines (the accelerometers see C_pg f_enu)."""
        phi, _, vE, vN = x[0], x[1], x[2], x[3]
        rm, rn = self.radii(phi, h)
        rho, Om = self.rates(phi, vE, vN, h)
        dphi = (1.0 + self.k2[1]) * vN / rm + self.b2[1]
        dlam = (1.0 + self.k2[0]) * vE / (rn * math.cos(phi)) + self.b2[0]
        if C_pg is not None:
            meas = (1.0 + np.asarray(self.ks)) * (C_pg @ f_enu)[:2] + np.asarray(self.ba)
        elif len(x) > 4:
            al = np.asarray(x[4:7])
            # platform-to-trihedron cosines I - [alpha x] applied to the true f
            f_plat = f_enu - np.cross(al, f_enu)
            meas = (1.0 + np.asarray(self.ks)) * f_plat[:2] + np.asarray(self.ba)
        else:
            meas = f_enu[:2]
        v3 = np.array([vE, vN, hdot])
        cor = np.cross(2.0 * Om + rho, v3) if self.coriolis else np.zeros(3)
        dv = (1.0 + np.asarray(self.k1)) * (meas - cor[:2] + np.asarray(self.b1))
        return np.array([dphi, dlam, dv[0], dv[1]]), Om + rho

    def platform(self, omega_tilde, omega, alpha):
        """d alpha = (1 + kc) omega~ - omega + drift - omega x alpha."""
        return ((1.0 + np.asarray(self.kc)) * omega_tilde - omega + np.asarray(self.drift)
                - np.cross(omega, alpha))

    def exact_platform(self, omega_tilde, omega, C_pg):
        """dC_PG/dt = -[w x] C_PG, w = (1 + kc) omega~ + drift - C_PG omega (platform axes)."""
        w = (1.0 + np.asarray(self.kc)) * omega_tilde + np.asarray(self.drift) - C_pg @ omega
        skew = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
        return -skew @ C_pg


def _to_enu(acc, u6):
    """Orthodromic (a_xi, a_eta, a_zeta) to (f_E, f_N, f_U) by the true track angle."""
    chi = math.atan2(u6[1], u6[0])
    a_xi, a_eta, a_zeta = acc
    return np.array([a_xi * math.sin(chi) - a_eta * math.cos(chi),
                     a_xi * math.cos(chi) + a_eta * math.sin(chi), a_zeta])


def run_geographic_twin(scenario, legs: dict, n_steps: int | None = None, noise_terms=None) -> GeoTwinStates:
    """Direct modelling of the ideal and real geographic computers (NumPy, step by step).

    ``legs`` is the motion table (:meth:`inslab.motion.MotionPlan.as_dict`), ``scenario``
    gives the step, decimation, integrator, Earths, start point (its ``track`` must be the
    plan's initial track) and the error factors (geographic axes). ``noise_terms`` (n_steps,
    5), optional: random drift x, y, z [rad/s] and bias x, y [m/s^2] held during each step
    (:func:`inslab.noise.sequence`).
    """
    tau, dec, n_steps, tab, n_sub, sub_index = step_grid(scenario, n_steps)
    ell = earth_model(scenario.earth.model, scenario.earth.radius)
    motion = _Legs(legs)
    truth = _Truth(ell, _Gravity(ell, scenario.earth.gravity), motion)
    mod = scenario.model
    if mod.earth == "same":
        ca, ce2 = ell.a, ell.e2
    else:
        ca = ell.mean_radius if mod.sphere_radius is None else float(mod.sphere_radius)
        ce2 = 0.0
    err = scenario.errors
    ideal_c = _Geo(ell.a, ell.e2, True)
    real_c = _Geo(ca, ce2, bool(mod.coriolis), ks=err.accel_scale, ba=err.accel_bias,
                  k1=err.integrator1_gain, b1=err.integrator1_offset, k2=err.integrator2_gain,
                  b2=err.integrator2_offset, kc=err.correction_gain, drift=err.gyro_drift)
    st = scenario.start
    m0 = motion(0.0)
    chi0 = st.track
    u = cosines_from_angles(st.latitude, st.longitude, chi0)
    vE0 = m0.v_xi * math.sin(chi0) - m0.v_eta * math.cos(chi0)
    vN0 = m0.v_xi * math.cos(chi0) + m0.v_eta * math.sin(chi0)
    x = np.array([st.latitude, st.longitude, vE0, vN0])
    xr = np.array([st.latitude + err.position[0], st.longitude + err.position[1],
                   vE0 + err.velocity[0], vN0 + err.velocity[1],
                   err.tilt[0], err.tilt[1], err.azimuth])
    exact = mod.platform == "exact"
    if exact:
        # C_PG(0) = C_GP(0)^T, C_GP(0) the rotation by the rotation vector (tilt, azimuth)
        C0 = Rotation.from_rotvec(xr[4:7]).as_matrix().T
        xr = np.concatenate([xr[:4], C0.ravel()])
    rows = list(range(0, n_steps + 1, dec))
    n = len(rows)
    res = GeoTwinStates(np.empty(n), np.empty((n, 6)), np.empty(n), np.empty((n, 2)),
                        np.empty((n, 4)), np.empty((n, 7)))

    def record(r, k):
        mk = motion(k * tau)
        res.t[r] = k * tau
        res.truth_u[r] = u
        res.truth_h[r] = mk.h
        res.truth_v[r] = (mk.v_xi, mk.v_eta)
        res.ideal[r] = x
        if exact:
            res.real[r, :4] = xr[:4]
            res.real[r, 4:] = Rotation.from_matrix(xr[4:13].reshape(3, 3).T).as_rotvec()
        else:
            res.real[r] = xr

    record(0, 0)
    r = 1
    for k in range(n_steps):
        motion.pinned = motion.index((k + 0.5) * tau)
        rc = real_c if noise_terms is None else replace(
            real_c, drift=tuple(np.add(err.gyro_drift, noise_terms[k, 0:3])),
            ba=tuple(np.add(err.accel_bias, noise_terms[k, 3:5])))
        grid = [u]
        for j in range(n_sub):
            grid.append(truth.rk4_step(grid[-1], (k + j / n_sub) * tau, tau / n_sub))
        Ki, Kr = [], []
        for i in range(tab.n_stages):
            xs, xrs = x.copy(), xr.copy()
            for j, aij in enumerate(tab.a[i]):
                xs = xs + tau * aij * Ki[j]
                xrs = xrs + tau * aij * Kr[j]
            ti = (k + tab.c[i]) * tau
            mi = motion(ti)
            ug = grid[sub_index[i]]
            f = _to_enu(truth.accelerations(ug, ti), ug)
            dxi, om = ideal_c.rhs(xs, f, mi.h, mi.hdot)
            if exact:
                C = xrs[4:13].reshape(3, 3)
                dxr, om_t = rc.rhs(xrs[:4], f, mi.h, mi.hdot, C_pg=C)
                dal = rc.exact_platform(om_t, om, C).ravel()
            else:
                dxr, om_t = rc.rhs(xrs, f, mi.h, mi.hdot)
                dal = rc.platform(om_t, om, xrs[4:7])
            Ki.append(dxi)
            Kr.append(np.concatenate([dxr, dal]))
        x = x + tau * sum(b * K for b, K in zip(tab.b, Ki))
        xr = xr + tau * sum(b * K for b, K in zip(tab.b, Kr))
        if exact:
            # the nearest rotation to the integrated matrix (SciPy: Markley's method)
            xr[4:13] = Rotation.from_matrix(xr[4:13].reshape(3, 3).T).as_matrix().T.ravel()
        u = grid[-1]
        motion.pinned = None
        if (k + 1) % dec == 0:
            record(r, k + 1)
            r += 1
    return res
