"""Direct modelling of an INS "of the I-21 type": a platform INS with a geographic trihedron.

The platform follows the geographic (north-pointing) trihedron, axes x east, y north, z up
(ENU), with the full azimuth correction U sin(phi) + V_E tan(phi) / (N + h). The computer
integrates the ground velocity (v_E, v_N) and the geodetic coordinates
phi' = v_N / (M + h), lambda' = v_E / ((N + h) cos phi). The truth is the orthodromic
system's (same scenario, same leg table, same true cosines), its apparent acceleration
rotated into the geographic trihedron by the true track angle chi. The equations and the
mapping of the 13 error factors are in ``docs/theory/i21.md``.

Two platform models (``[model] platform``): ``"small_angle"`` (the default, platform angles
alpha) and ``"exact"`` (the platform's orientation as a unit quaternion relative to the
geographic trihedron, valid for any angle; docs/theory/i21.md, "Exact platform model"). Both
run in the same kernel, :func:`inslab._kernels.geographic.geo_chunk`, with the random sensor
errors of ``[noise]``.

It implements the system contract (:class:`inslab.mechanization.contract.System`) and is
registered as ``"geographic"``: ``[system] kind = "geographic"`` runs it through
:func:`inslab.simulation.simulate`, ``inslab run``, ``compare``, ``sweep`` and ``montecarlo``::

    res = inslab.simulate(scenario.replace(system=SystemSettings("geographic")))
    res["err_north_m"], res["alpha_z_arcmin"]

The columns keep the orthodromic names (:data:`inslab.mechanization.contract.COLUMNS`) so
that both systems can be compared side by side, plus :data:`EXTRA_COLUMNS`. Where a name
means something different here (``track_deg``, ``err_track_arcmin``, the platform angles'
axes), :data:`COLUMN_NOTES` says how.
"""
from __future__ import annotations

import math

import numpy as np

from inslab import _kernels, frames
from inslab._kernels import exact_platform as _kx
from inslab._kernels import geodesy as _g
from inslab._kernels import geographic as _kg
from inslab.errors import ErrorFactors, flat_index
from inslab.mechanization.common import (
    RAD2ARCMIN,
    RAD2DEG,
    DirectStates,
    earth_vectors,
    initial_velocity,
    true_earth,
)
from inslab.mechanization.contract import COLUMNS, System
from inslab.motion import MotionPlan
from inslab.scenario import Scenario

__all__ = [
    "GeographicSystem", "SYSTEM", "geographic_output_columns", "GeographicStates",
    "errors_from_orthodromic", "horizontal_position_error", "EXTRA_COLUMNS", "GEO_COLUMNS",
    "COLUMN_NOTES",
]

#: columns only the geographic Result has
EXTRA_COLUMNS = ("course_deg", "err_course_arcmin", "err_pos_m", "cmd_up_degph")
#: all columns of the geographic Result
GEO_COLUMNS = COLUMNS + EXTRA_COLUMNS
#: below this ideal ground speed the course over ground is undefined (NaN) [m/s]
COURSE_MIN_SPEED = 0.1

#: what the columns mean for the geographic system where that differs from the orthodromic one
COLUMN_NOTES = {
    "track_deg": "true track angle chi of the orthodrome being flown (truth trihedron); equals "
                 "the course over ground on legs with theta = 0",
    "err_track_arcmin": "heading error of the platform's azimuth reference = alpha_z (the "
                        "platform's north axis is alpha_z west of true north); the orthodromic "
                        "system's heading error is err_track + alpha_z. Exact platform model: the "
                        "angle from true north to the horizontal projection of the platform's "
                        "north axis (alpha_z to first order)",
    "vn_mps": "ideal ground velocity north (a state of the computer)",
    "ve_mps": "ideal ground velocity east (a state of the computer)",
    "alpha_x_arcmin": "platform angle about east (x); exact platform model: the east component "
                      "of the platform's rotation vector relative to the geographic trihedron",
    "alpha_y_arcmin": "platform angle about north (y); exact platform model: the rotation "
                      "vector's north component",
    "alpha_z_arcmin": "platform angle about up (z), positive counter-clockwise seen from above; "
                      "exact platform model: the rotation vector's up component",
    "course_deg": "ideal course over ground atan2(v_E, v_N); NaN below 0.1 m/s",
    "err_course_arcmin": "error of the course over ground; NaN below 0.1 m/s",
    "err_pos_m": "horizontal position error: distance between the real and ideal positions "
                 "(Earth-fixed chord; no singularity at the pole)",
    "cmd_up_degph": "azimuth platform command of the ideal computer U sin phi + v_E tan phi/(N+h)",
}


#: raw states of a geographic run: the orthodromic container with other column meanings —
#: ``shared`` (n_out, 14): t [s], truth u (6), h [m], v'_xi, v'_eta [m/s], ideal state
#: (phi, lambda [rad], v_E, v_N [m/s]); ``members`` (members, n_out, 7): real state (phi,
#: lambda [rad], v_E, v_N [m/s], alpha_x, alpha_y, alpha_z [rad]).
GeographicStates = DirectStates


def _initial_states(scenario: Scenario, plan: MotionPlan, errs: np.ndarray):
    """Truth (6), ideal (4) and real (members, 7) states at t = 0 (docs/theory/i21.md)."""
    st = scenario.start
    u = frames.mat_tg(st.latitude, st.longitude, plan.track)
    truth = np.concatenate([u[:, 0], u[:, 1]])
    vx, vy = initial_velocity(plan)
    c, s = math.cos(plan.track), math.sin(plan.track)
    ve = vx * s - vy * c
    vn = vx * c + vy * s
    ideal = np.array([st.latitude, st.longitude, ve, vn])
    ip = flat_index("position", 0)
    iv = flat_index("velocity", 0)
    it = flat_index("tilt", 0)
    ia = flat_index("azimuth", None)
    real = np.empty((errs.shape[0], _kg.N_GREAL))
    for m, e in enumerate(errs):
        # track_input (factor 2, second part) has no meaning here: the computer is given no
        # track angle (docs/theory/i21.md); it is ignored
        real[m] = (st.latitude + e[ip], st.longitude + e[ip + 1], ve + e[iv], vn + e[iv + 1],
                   e[it], e[it + 1], e[ia])
    return truth, ideal, real


def _ecef(ell, lat, lon, h):
    n = _g.prime_vertical_radius(ell.a, ell.e2, np.sin(lat))
    return np.stack([(n + h) * np.cos(lat) * np.cos(lon), (n + h) * np.cos(lat) * np.sin(lon),
                     (n * (1.0 - ell.e2) + h) * np.sin(lat)], axis=-1)


def horizontal_position_error(result) -> np.ndarray:
    """Distance between the real and the ideal positions [m] of any Result (either system).

    From ``lat_deg``, ``lon_deg`` and ``err_lat_arcmin``, ``err_lon_arcmin``, as the chord
    between the two points at the ideal altitude on the true Earth: frame independent and
    regular at the pole, unlike err_north_m / err_east_m.
    """
    c = result.columns
    ell = true_earth(result.scenario)
    lat = np.radians(c["lat_deg"])
    lon = np.radians(c["lon_deg"])
    rlat = lat + c["err_lat_arcmin"] / RAD2ARCMIN
    rlon = lon + c["err_lon_arcmin"] / RAD2ARCMIN
    d = _ecef(ell, rlat, rlon, c["alt_m"]) - _ecef(ell, lat, lon, c["alt_m"])
    return np.sqrt(np.sum(d * d, axis=-1))


def exact_platform_angles(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Platform angles of the exact platform model from its quaternions q (..., 4) (scalar
    first, R(q) = C_GP): the rotation vector (..., 3) [rad] of the platform relative to the
    geographic trihedron (its E, N, U components are alpha_x, alpha_y, alpha_z; they equal the
    small angles to first order), and the heading error [rad] of the platform's north axis y:
    the angle, counter-clockwise seen from above, from true north to the horizontal projection
    of y (= alpha_z to first order; exact for a pure azimuth error)."""
    from scipy.spatial.transform import Rotation  # lazy: SciPy only for the exact model (~0.2 s)

    q = np.asarray(q, dtype=float)
    rv = _kx.rotation_vector_from_quaternion(q)
    flat = q.reshape(-1, 4)
    # SciPy's quaternions are scalar last; as_matrix() is R(q) = C_GP, column 1 the y axis in ENU
    y_enu = Rotation.from_quat(flat[:, [1, 2, 3, 0]]).as_matrix()[:, :, 1]
    heading = np.arctan2(-y_enu[:, 0], y_enu[:, 1]).reshape(q.shape[:-1])
    return rv, heading


def geographic_output_columns(scenario: Scenario, states: GeographicStates, member: int | None = 0) -> dict:
    """The columns :data:`GEO_COLUMNS` of one member, engineering units as named
    (``member=None``: the member-dependent columns of all members, (members, n_out)).

    With the exact platform model (real state of width 8) the platform angles are the
    rotation vector and the heading error of :func:`exact_platform_angles`."""
    ell = true_earth(scenario)
    E_true, _ = earth_vectors(scenario)
    U = E_true[10]
    sh = states.shared
    t = sh[:, 0]
    h = sh[:, 7]
    lat, lon, ve, vn = (sh[:, 10 + i] for i in range(4))
    real = states.members if member is None else states.members[member]
    rlat, rlon, rve, rvn = (real[..., i] for i in range(4))
    if real.shape[-1] == _kg.N_GEXACT:
        alpha, heading = exact_platform_angles(real[..., 4:8])
    else:
        alpha = real[..., 4:7]
        heading = real[..., 6]
    tlat, tlon, ttrk = frames.angles_from_columns(sh[:, 1:4], sh[:, 4:7])
    vx, vy = sh[:, 8], sh[:, 9]
    tvn = vx * np.cos(ttrk) + vy * np.sin(ttrk)
    tve = vx * np.sin(ttrk) - vy * np.cos(ttrk)
    sl = np.sin(lat)
    m_r = _g.meridian_radius(ell.a, ell.e2, sl) + h
    n_r = _g.prime_vertical_radius(ell.a, ell.e2, sl) + h
    dlat = rlat - lat
    dlon = frames.wrap_pi(rlon - lon)
    speed = np.hypot(ve, vn)
    moving = speed >= COURSE_MIN_SPEED
    course = np.where(moving, np.mod(np.degrees(np.arctan2(ve, vn)), 360.0), np.nan)
    dcourse = np.where(moving, frames.wrap_pi(np.arctan2(rve, rvn) - np.arctan2(ve, vn)) * RAD2ARCMIN, np.nan)
    cmd_up = U * sl + ve * np.tan(lat) / n_r
    d = _ecef(ell, rlat, rlon, h) - _ecef(ell, lat, lon, h)
    return {
        "t_s": t,
        "lat_deg": lat * RAD2DEG,
        "lon_deg": frames.wrap_pi(lon) * RAD2DEG,
        "track_deg": np.mod(ttrk * RAD2DEG, 360.0),
        "alt_m": h,
        "vn_mps": vn,
        "ve_mps": ve,
        "err_lat_arcmin": dlat * RAD2ARCMIN,
        "err_lon_arcmin": dlon * RAD2ARCMIN,
        "err_north_m": dlat * m_r,
        "err_east_m": dlon * n_r * np.cos(lat),
        "err_track_arcmin": heading * RAD2ARCMIN,
        "err_vn_mps": rvn - vn,
        "err_ve_mps": rve - ve,
        "alpha_x_arcmin": alpha[..., 0] * RAD2ARCMIN,
        "alpha_y_arcmin": alpha[..., 1] * RAD2ARCMIN,
        "alpha_z_arcmin": alpha[..., 2] * RAD2ARCMIN,
        "method_north_m": (lat - tlat) * m_r,
        "method_east_m": frames.wrap_pi(lon - tlon) * n_r * np.cos(lat),
        "method_vn_mps": vn - tvn,
        "method_ve_mps": ve - tve,
        "course_deg": course,
        "err_course_arcmin": dcourse,
        "err_pos_m": np.sqrt(np.sum(d * d, axis=-1)),
        "cmd_up_degph": cmd_up * RAD2DEG * 3600.0,
    }


def errors_from_orthodromic(errors: ErrorFactors) -> ErrorFactors:
    """The factors in geographic axes equivalent to orthodromic ones when chi = 0.

    With chi = 0 the orthodromic axes are xi = north, eta = west, zeta = up, so the
    geographic x = east = -eta, y = north = xi, z = up = zeta. An (xi, eta) pair (a, b)
    becomes (east, north) = (-b, a) for the signed factors (tilt, velocity, horizontal
    drift, accelerometer bias, integrator-1 offset) and (b, a) for the gains (accelerometer
    scale, integrator-1 gain, correction gain x, y). Integrator 2 is kept as it is: the
    orthodromic omega'_xi = lambda' cos(phi) and omega'_eta = phi' feed the geographic
    (lambda, phi) integrators, so the gains are equivalent; the offsets only at the equator
    (b2_xi would be b2_lambda cos(phi)). Azimuth, position, the azimuth drift and gain are
    unchanged; track_input is dropped (no geographic meaning).
    """

    def signed(p):
        return (-p[1], p[0])

    def gain(p):
        return (p[1], p[0])

    return ErrorFactors(
        tilt=signed(errors.tilt), azimuth=errors.azimuth, track_input=0.0,
        velocity=signed(errors.velocity), position=errors.position,
        gyro_drift=signed(errors.gyro_drift[:2]) + (errors.gyro_drift[2],),
        accel_bias=signed(errors.accel_bias), integrator1_offset=signed(errors.integrator1_offset),
        integrator2_offset=errors.integrator2_offset, accel_scale=gain(errors.accel_scale),
        integrator1_gain=gain(errors.integrator1_gain), integrator2_gain=errors.integrator2_gain,
        correction_gain=gain(errors.correction_gain[:2]) + (errors.correction_gain[2],),
    )


class GeographicSystem(System):
    """The I-21 type: geographic trihedron (x east, y north, z up), azimuth command
    U sin(phi) + v_E tan(phi) / (N + h) (docs/theory/i21.md)."""

    name = "geographic"
    title = "platform INS of the I-21 type (geographic trihedron)"
    title_ru = "платформенная ИНС типа И-21 (географический сопровождающий трёхгранник)"
    ideal_state = ("phi_rad", "lambda_rad", "v_E_mps", "v_N_mps")
    columns = GEO_COLUMNS
    column_notes = COLUMN_NOTES
    platform_models = ("small_angle", "exact")
    #: both platform models' kernel (geo_chunk) takes the [noise] terms
    noise_platform_models = ("small_angle", "exact")

    def platform_track(self, scenario) -> float:
        """pi/2: the platform's axes are east, north, up (xi = east, eta = north for chi = 90 deg),
        whatever the vehicle's track."""
        return 0.5 * math.pi
    #: the computer's (2U + rho) x V has no separate "transport only" form here: the kernel, its
    #: twin and the linear model have the full term or none
    coriolis_models = (True, False)

    def real_state(self, scenario):
        if scenario.model.platform == "exact":
            return self.ideal_state + ("q0", "q1", "q2", "q3")
        return self.ideal_state + ("alpha_x_rad", "alpha_y_rad", "alpha_z_rad")

    def initial_states(self, scenario, grid):
        truth, ideal, real = _initial_states(scenario, grid.plan, grid.errs)
        if scenario.model.platform == "exact":
            # the rotation whose rotation vector is (alpha_x(0), alpha_y(0), alpha_z(0))
            q = _kx.quaternion_from_rotation_vector(real[:, 4:7])
            real = np.ascontiguousarray(np.concatenate([real[:, :4], q], axis=1))
        return truth, ideal, real

    def stepper(self, scenario, grid, truth, ideal, real, shared, members, *, parallel, noise=None):
        tab, plan, errs = grid.tab, grid.plan, grid.errs
        if noise is None:
            from inslab.noise import run_noise

            noise = run_noise(scenario, grid.tau, errs.shape[0])
        noise_p, noise_keys, noise_state = noise   # sensor axes x = east, y = north, z = up
        ta = np.ascontiguousarray(tab.a)
        tb = np.ascontiguousarray(tab.b)
        ileg = np.zeros(1, dtype=np.int64)
        _kernels.compile_notice([_kg.geo_chunk])

        def advance(k0, k1):
            _kg.geo_chunk(k0, k1, grid.tau, ta, tb, tab.stage_substep, tab.substeps, plan.legs,
                          grid.E_true, grid.E_comp, errs, truth, ileg, ideal, real, shared, members,
                          grid.decim, noise_p, noise_keys, noise_state)

        return advance

    def output_columns(self, scenario, states, member=0):
        return geographic_output_columns(scenario, states, member)


#: the registered instance
SYSTEM = GeographicSystem()
