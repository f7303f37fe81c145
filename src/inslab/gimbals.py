"""Gimbals and attitude output: the vehicle's roll, pitch and heading read off a 3-gimbal
platform (docs/model.md, "Gimbals and attitude output").

Frames (all right-handed, every matrix C_AB takes B components to A components, its columns
are B's axes in A):

- R, the platform's *reference* frame, the frame the platform is meant to hold: the
  orthodromic system's tracking trihedron (x = xi along the great circle, y = eta to its
  left, z = zeta up); for the geographic system (platform x east, y north, z up) the frame
  (north, west, up) = (y, -x, z), so that in both the reference x is the axis headings are
  counted from and the heading's reference azimuth is chi~ (the computer's track) or 0
  (north);
- P, the platform: R rotated by the platform angles alpha (a rotation vector; C_RP = I +
  [alpha x] to first order, the package's convention, docs/model.md). A geographic system's
  alpha (about east, north, up) is (alpha_y, -alpha_x, alpha_z) in R (:func:`reference_alpha`);
- B, the airframe: x forward along the longitudinal axis, y the left wing, z up (at zero
  attitude B = R).

Gimbal order and signs (written once here and in docs/model.md): the outer, roll gimbal turns
about the airframe's longitudinal axis x_B, the inner, pitch gimbal about the outer gimbal's
lateral axis, the azimuth gimbal about the platform's vertical z_P. The body-to-platform
rotation C = C_PB = C_RP^T C_RB is decomposed in that order,

    C_PB = Rz(-A) Ry(-P) Rx(R),

Rk(a) the right-hand rotation by a about axis k, with the aeronautical signs: roll R positive
right wing down, pitch P positive nose up, azimuth A clockwise seen from above from the
platform's reference axis x_P. So R = atan2(C21, C22), P = atan2(C20, hypot(C21, C22)),
A = atan2(-C10, C00) (0-based indices), exact for any angles away from the lock |P| = 90 deg,
where the roll and azimuth axes line up (:data:`GIMBAL_LOCK_MARGIN`). The true attitude is the
same decomposition of C_RB (:func:`motion.vehicle_attitude`: bank of a coordinated turn,
flight-path pitch, heading theta from xi; the geographic reference azimuth is
psi = chi + theta, chi the true trihedron's track).

Output: roll = R, pitch = P, heading = chi~ + A (orthodromic) or 0 + A (geographic), each
plus its channel's pick-off error (:class:`inslab.scenario.AttitudeOutput`: the analogue
channel carries the synchro/SKT resolver error e_a, the digital one e_a + e_d, its converter
digitising the same pick-off's signal). The errors are output - true with the package's
convention (true = the ideal computer: the heading error takes delta chi = err_track), to
first order :func:`error_jacobian`:

    err_roll    = -(cos A alpha_x - sin A alpha_y) / cos P
    err_pitch   =   sin A alpha_x + cos A alpha_y
    err_heading = alpha_z + delta chi - tan P (cos A alpha_x - sin A alpha_y)

in the reference frame's alpha (orthodromic: the platform angles themselves), independent of
the roll. Level (P = 0): err_roll = -alpha.x_B, err_pitch = alpha.y_B (y_B the left wing), the
heading error the system's H = delta chi + alpha_z; a pitched vehicle couples the tilt about
its longitudinal axis into heading by tan P.

Pure NumPy functions, vectorised over time (and members); angles in radians unless a name
says ``_deg`` / ``_arcmin``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from inslab import frames

__all__ = [
    "ATTITUDE_COLUMNS", "OUTPUT_ERROR_COLUMNS", "GIMBAL_LOCK_MARGIN", "GimbalAngles", "VehicleAttitude",
    "rotation_x", "rotation_y", "rotation_z", "rotation_from_vector", "body_rotation", "gimbal_angles",
    "reference_alpha", "read_gimbals", "true_attitude", "true_track", "channel_pickoffs",
    "channel_pickoff_sigmas", "exact_output_errors", "error_jacobian", "output_errors",
    "attitude_columns", "gimbal_lock_warning", "draw_pickoffs", "add_pickoffs",
]

RAD2DEG = 180.0 / math.pi
RAD2ARCMIN = 60.0 * RAD2DEG
#: within this of |pitch| = 90 deg the roll and azimuth gimbal axes come close to one line
#: (gimbal lock): the roll error grows as 1/cos P and the tilt's share of the heading error as
#: tan P (x 5.8 at 80 deg), so a run whose pitch comes within it carries a validity warning
GIMBAL_LOCK_MARGIN = math.radians(10.0)
#: the systems whose platform the gimbals know (``[system] kind``)
SYSTEMS = ("orthodromic", "geographic")

#: the output errors, analogue then digital channel [arcmin]
OUTPUT_ERROR_COLUMNS = (
    "err_roll_arcmin", "err_pitch_arcmin", "err_heading_output_arcmin",
    "err_roll_digital_arcmin", "err_pitch_digital_arcmin", "err_heading_output_digital_arcmin",
)
#: the columns :func:`attitude_columns` adds to a run's output (after the system's own)
ATTITUDE_COLUMNS = ("roll_deg", "pitch_deg", "heading_deg", "gimbal_roll_deg", "gimbal_pitch_deg",
                    "gimbal_azimuth_deg") + OUTPUT_ERROR_COLUMNS
#: samples (members x rows) per block of the exact output errors of a run or a batch: bounds
#: the temporaries (a few 3 x 3 matrices a sample) to some 10 MB whatever the run's length
BLOCK_SAMPLES = 1 << 14


@dataclass(frozen=True)
class GimbalAngles:
    """Roll R, pitch P and azimuth A of the gimbals [rad] (arrays), signs of the module
    docstring: R in (-pi, pi], P in [-pi/2, pi/2], A in (-pi, pi]."""

    roll: np.ndarray
    pitch: np.ndarray
    azimuth: np.ndarray


@dataclass(frozen=True)
class VehicleAttitude:
    """The true attitude [rad] (arrays over time): ``roll`` (bank, right wing down), ``pitch``
    (nose up), ``azimuth`` the heading from the platform's reference axis (theta from xi for
    the orthodromic system, psi from north for the geographic one) and ``heading`` psi =
    chi + theta from true north, clockwise."""

    roll: np.ndarray
    pitch: np.ndarray
    azimuth: np.ndarray
    heading: np.ndarray


def _check_system(system: str) -> str:
    if system not in SYSTEMS:
        raise ValueError(f"system: expected one of {', '.join(SYSTEMS)}, got {system!r}")
    return system


def _rotation(a, i: int, j: int) -> np.ndarray:
    """Right-hand rotation by ``a`` about the axis that is neither i nor j (i -> j)."""
    a = np.asarray(a, dtype=float)
    c, s = np.cos(a), np.sin(a)
    out = np.zeros(a.shape + (3, 3))
    out[..., 3 - i - j, 3 - i - j] = 1.0
    out[..., i, i] = c
    out[..., j, j] = c
    out[..., j, i] = s
    out[..., i, j] = -s
    return out


def rotation_x(a) -> np.ndarray:
    """Rx(a) (..., 3, 3): right-hand rotation about x (y toward z)."""
    return _rotation(a, 1, 2)


def rotation_y(a) -> np.ndarray:
    """Ry(a) (..., 3, 3): right-hand rotation about y (z toward x)."""
    return _rotation(a, 2, 0)


def rotation_z(a) -> np.ndarray:
    """Rz(a) (..., 3, 3): right-hand rotation about z (x toward y)."""
    return _rotation(a, 0, 1)


def rotation_from_vector(v) -> np.ndarray:
    """The rotation matrix (..., 3, 3) of rotation vectors ``v`` (..., 3) [rad] (Rodrigues;
    I + [v x] to first order)."""
    v = np.asarray(v, dtype=float)
    th2 = np.sum(v * v, axis=-1)
    th = np.sqrt(th2)
    small = th2 < 1e-8
    safe = np.where(small, 1.0, th)
    # sin(th)/th and (1 - cos th)/th^2, by their series below 1e-4 rad (error < 1e-17)
    a = np.where(small, 1.0 - th2 / 6.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - th2 / 24.0, (1.0 - np.cos(safe)) / (safe * safe))
    k = np.zeros(v.shape[:-1] + (3, 3))
    k[..., 0, 1], k[..., 0, 2], k[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    k[..., 1, 0], k[..., 2, 0], k[..., 2, 1] = v[..., 2], -v[..., 1], v[..., 0]
    return np.eye(3) + a[..., None, None] * k + b[..., None, None] * (k @ k)


def body_rotation(roll, pitch, azimuth) -> np.ndarray:
    """C (..., 3, 3) = Rz(-azimuth) Ry(-pitch) Rx(roll): the airframe's axes in the frame its
    angles are counted in (module docstring)."""
    return rotation_z(-np.asarray(azimuth, dtype=float)) @ rotation_y(-np.asarray(pitch, dtype=float)) \
        @ rotation_x(roll)


def gimbal_angles(c) -> GimbalAngles:
    """Decompose C_PB (..., 3, 3) into the gimbal angles of C = Rz(-A) Ry(-P) Rx(R)."""
    c = np.asarray(c, dtype=float)
    return GimbalAngles(np.arctan2(c[..., 2, 1], c[..., 2, 2]),
                        np.arctan2(c[..., 2, 0], np.hypot(c[..., 2, 1], c[..., 2, 2])),
                        np.arctan2(-c[..., 1, 0], c[..., 0, 0]))


def reference_alpha(alpha, system: str = "orthodromic") -> np.ndarray:
    """The platform angles (..., 3) of ``system`` in the reference frame R: the orthodromic
    alpha as it is; the geographic (east, north, up) alpha as (north, west, up) =
    (alpha_y, -alpha_x, alpha_z)."""
    alpha = np.asarray(alpha, dtype=float)
    if _check_system(system) == "orthodromic":
        return alpha
    return np.stack([alpha[..., 1], -alpha[..., 0], alpha[..., 2]], axis=-1)


def read_gimbals(roll, pitch, azimuth, alpha, system: str = "orthodromic") -> GimbalAngles:
    """The gimbal angles of an airframe at (roll, pitch, azimuth) relative to the reference
    frame on a platform misaligned by ``alpha`` (..., 3) [rad] (``system``'s components; a
    rotation vector: the exact platform model's, or the small angles taken as one):
    C_PB = R(alpha)^T C_RB. The attitude broadcasts against alpha's leading axes."""
    c_rp = rotation_from_vector(reference_alpha(alpha, system))
    return gimbal_angles(np.swapaxes(c_rp, -1, -2) @ body_rotation(roll, pitch, azimuth))


def true_track(states) -> np.ndarray:
    """The true trihedron's track chi(t) [rad] of a run's raw states
    (:class:`inslab.mechanization.common.DirectStates`: the truth's cosines, shared rows 1..6)."""
    sh = states.shared
    return frames.angles_from_columns(sh[:, 1:4], sh[:, 4:7])[2]


def true_attitude(plan, t, track, system: str = "orthodromic", gravity: float | None = None) -> VehicleAttitude:
    """The vehicle's true attitude at times ``t`` [s] along ``plan`` (:func:`inslab.motion.
    vehicle_attitude`), with the true trihedron's track ``track`` [rad] (n_out,) for the
    heading psi = chi + theta; ``gravity`` the g of the coordinated turn's bank (None:
    standard gravity)."""
    from inslab.motion import vehicle_attitude

    bank, pitch, theta = vehicle_attitude(plan, t, gravity)
    heading = np.asarray(track, dtype=float) + theta
    azimuth = theta if _check_system(system) == "orthodromic" else heading
    return VehicleAttitude(bank, pitch, azimuth, heading)


def channel_pickoffs(attitude) -> np.ndarray:
    """(2, 3) [rad]: the pick-off errors of the (roll, pitch, heading) outputs of the analogue
    channel (e_a, row 0) and of the digital one (e_a + e_d, row 1) of an
    :class:`inslab.scenario.AttitudeOutput` (None: zeros)."""
    if attitude is None:
        return np.zeros((2, 3))
    p = np.array([attitude.roll_pickoff, attitude.pitch_pickoff, attitude.heading_pickoff], dtype=float).T
    return np.stack([p[0], p[0] + p[1]])


def channel_pickoff_sigmas(sigmas) -> np.ndarray:
    """(2, 3) [rad]: the 1-sigma of the analogue (sigma_a) and digital (sqrt(sigma_a^2 +
    sigma_d^2), independent errors) pick-off errors of (roll, pitch, heading) from an
    :class:`inslab.scenario.AttitudeOutput` of sigmas (:func:`inslab.config.load_attitude_sigmas`)."""
    s = np.array([sigmas.roll_pickoff, sigmas.pitch_pickoff, sigmas.heading_pickoff], dtype=float).T
    return np.stack([s[0], np.hypot(s[0], s[1])])


def exact_output_errors(att: VehicleAttitude, alpha, track_error=0.0, attitude=None,
                        system: str = "orthodromic") -> tuple[GimbalAngles, dict[str, np.ndarray]]:
    """The gimbal angles and the output errors [rad] (keys :data:`OUTPUT_ERROR_COLUMNS`
    without the unit: ``err_roll``, ..., ``err_heading_output_digital``) of a platform at
    ``alpha`` (..., 3) with the computer's track error ``track_error`` (delta chi, ...) [rad]
    (the orthodromic system; the geographic computer has no track, give 0), plus the pick-off
    errors of ``attitude``; exact: output - true, wrapped to (-pi, pi]."""
    g = read_gimbals(att.roll, att.pitch, att.azimuth, alpha, system)
    dchi = np.asarray(track_error, dtype=float) if system == "orthodromic" else 0.0
    base = (frames.wrap_pi(g.roll - att.roll), g.pitch - att.pitch, frames.wrap_pi(dchi + g.azimuth - att.azimuth))
    pick = channel_pickoffs(attitude)
    out = {}
    for row, suffix in enumerate(("", "_digital")):
        for i, name in enumerate(("err_roll", "err_pitch", "err_heading_output")):
            out[name + suffix] = base[i] + pick[row, i]
    return g, out


def _exact_blocked(att: VehicleAttitude, alpha, dchi, attitude, system: str):
    """:func:`exact_output_errors` of ``alpha`` (m, n, 3) and ``dchi`` (m, n) on the attitude
    (n,), in blocks of at most :data:`BLOCK_SAMPLES` samples; (GimbalAngles, errors), each (m, n)."""
    m, n = alpha.shape[:2]
    gim = [np.empty((m, n)) for _ in range(3)]
    err: dict[str, np.ndarray] = {}
    bt = max(1, min(n, BLOCK_SAMPLES))
    bm = max(1, BLOCK_SAMPLES // bt)
    for i0 in range(0, n, bt):
        rows = slice(i0, i0 + bt)
        a = VehicleAttitude(*(np.broadcast_to(x, (n,))[rows] for x in (att.roll, att.pitch, att.azimuth, att.heading)))
        for m0 in range(0, m, bm):
            mem = slice(m0, m0 + bm)
            g, e = exact_output_errors(a, alpha[mem, rows], dchi[mem, rows], attitude, system)
            for k, x in enumerate((g.roll, g.pitch, g.azimuth)):
                gim[k][mem, rows] = x
            for name, x in e.items():
                err.setdefault(name, np.empty((m, n)))[mem, rows] = x
    return GimbalAngles(*gim), err


def error_jacobian(roll, pitch, azimuth, system: str = "orthodromic") -> np.ndarray:
    """The first-order map J (..., 3, 4) of (alpha_x, alpha_y, alpha_z, delta chi) [rad] (the
    ``system``'s own platform angles and the computer's track error) to the (roll, pitch,
    heading) output errors [rad] at the attitude (roll, pitch, azimuth) (azimuth: theta from xi
    for the orthodromic system, psi from north for the geographic one; the roll does not enter
    at first order); the output error is J @ (alpha, delta chi) + the pick-off errors
    (:func:`channel_pickoffs`). Rows: roll, pitch, heading. The geographic system's delta chi
    column is zero (its computer has no track)."""
    roll, pitch, azimuth = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (roll, pitch, azimuth)))
    ca, sa = np.cos(azimuth), np.sin(azimuth)
    cp, tp = np.cos(pitch), np.tan(pitch)
    j = np.zeros(roll.shape + (3, 4))
    # reference-frame alpha (x, y, z) -> errors
    j[..., 0, 0], j[..., 0, 1] = -ca / cp, sa / cp
    j[..., 1, 0], j[..., 1, 1] = sa, ca
    j[..., 2, 0], j[..., 2, 1], j[..., 2, 2] = -tp * ca, tp * sa, 1.0
    if _check_system(system) == "orthodromic":
        j[..., 2, 3] = 1.0
        return j
    # geographic alpha (E, N, U) -> reference (N, W, U) = (alpha_y, -alpha_x, alpha_z)
    geo = np.zeros_like(j)
    geo[..., 0], geo[..., 1], geo[..., 2] = -j[..., 1], j[..., 0], j[..., 2]
    return geo


def _column_alpha(columns: dict) -> np.ndarray:
    """The platform angles (..., 3) [rad] of output columns ``alpha_{x,y,z}_arcmin``."""
    return np.stack([np.asarray(columns[f"alpha_{c}_arcmin"], dtype=float) for c in "xyz"], axis=-1) / RAD2ARCMIN


def output_errors(columns: dict, plan, attitude=None, *, t_s=None, track=None, system: str = "orthodromic",
                  gravity: float | None = None) -> dict[str, np.ndarray]:
    """The output-error columns :data:`OUTPUT_ERROR_COLUMNS` [arcmin] of every member, for the
    Monte Carlo of a study.

    Parameters
    ----------
    columns : dict
        Error columns (as :attr:`inslab.batch.BatchResult.columns`), each (members, n_out) or
        (n_out,): ``alpha_x_arcmin``, ``alpha_y_arcmin``, ``alpha_z_arcmin`` and, for the
        orthodromic system, ``err_track_arcmin``.
    plan : MotionPlan
        The run's motion (:func:`inslab.motion.plan_motion`).
    attitude : AttitudeOutput, optional
        Pick-off errors (``Scenario.attitude``); None: none.
    t_s : array_like, optional
        (n_out,) output times [s]; default ``columns["t_s"]``.
    track : array_like, optional
        (n_out,) the true trihedron's track [rad] (:func:`true_track`); needed by the
        geographic system (its gimbals read psi = chi + theta); the orthodromic gimbals read
        theta, and chi does not enter.
    system : str
        ``"orthodromic"`` or ``"geographic"`` (``Scenario.system.kind``).
    gravity : float, optional
        g of the coordinated turn's bank (None: standard gravity).

    Returns
    -------
    dict of str to numpy.ndarray
        Each of the shape of ``columns["alpha_x_arcmin"]``.
    """
    _check_system(system)
    if t_s is None:
        if "t_s" not in columns:
            raise ValueError("output_errors: give t_s (the columns have no t_s)")
        t_s = columns["t_s"]
    t_s = np.asarray(t_s, dtype=float)
    if track is None:
        if system == "geographic":
            raise ValueError("output_errors: the geographic system needs the true track (track=true_track(states))")
        track = np.zeros_like(t_s)
    att = true_attitude(plan, t_s, track, system, gravity)
    alpha = _column_alpha(columns)
    shape = alpha.shape[:-1]
    dchi = (np.broadcast_to(np.asarray(columns["err_track_arcmin"], dtype=float), shape) / RAD2ARCMIN
            if system == "orthodromic" else np.zeros(shape))
    _, err = _exact_blocked(att, alpha.reshape(-1, t_s.size, 3), dchi.reshape(-1, t_s.size), attitude, system)
    return {name: (err[name[:-len("_arcmin")]] * RAD2ARCMIN).reshape(shape) for name in OUTPUT_ERROR_COLUMNS}


def attitude_columns(scenario, states, columns: dict) -> dict[str, np.ndarray]:
    """The :data:`ATTITUDE_COLUMNS` of one member's output ``columns`` (its alpha and
    err_track [arcmin]) on the run's raw ``states`` (the truth's track, the plan): the true
    attitude [deg] (heading from north in [0, 360)), the gimbal angles [deg] (azimuth in
    [0, 360)) and the output errors [arcmin] with ``scenario.attitude``'s pick-offs."""
    system = _check_system(getattr(states, "system", None) or scenario.system.kind)
    t = np.asarray(columns["t_s"], dtype=float)
    att = true_attitude(states.plan, t, true_track(states), system, scenario.earth.gravity)
    alpha = _column_alpha(columns)
    dchi = np.asarray(columns["err_track_arcmin"], dtype=float) / RAD2ARCMIN
    g, err = _exact_blocked(att, alpha[None], dchi[None], getattr(scenario, "attitude", None), system)
    cols = {
        "roll_deg": att.roll * RAD2DEG,
        "pitch_deg": att.pitch * RAD2DEG,
        "heading_deg": np.mod(att.heading * RAD2DEG, 360.0),
        "gimbal_roll_deg": g.roll[0] * RAD2DEG,
        "gimbal_pitch_deg": g.pitch[0] * RAD2DEG,
        "gimbal_azimuth_deg": np.mod(g.azimuth[0] * RAD2DEG, 360.0),
    }
    cols.update({name: err[name[:-len("_arcmin")]][0] * RAD2ARCMIN for name in OUTPUT_ERROR_COLUMNS})
    return cols


def gimbal_lock_warning(columns: dict) -> str | None:
    """A warning when the pitch gimbal (``gimbal_pitch_deg``, else the vehicle's
    ``pitch_deg``) comes within :data:`GIMBAL_LOCK_MARGIN` of +-90 deg; None otherwise or
    without those columns."""
    name = next((n for n in ("gimbal_pitch_deg", "pitch_deg") if n in columns), None)
    if name is None:
        return None
    p = np.abs(np.asarray(columns[name], dtype=float))
    if not p.size or not np.isfinite(p).any():
        return None
    peak = float(np.nanmax(p))
    limit = 90.0 - math.degrees(GIMBAL_LOCK_MARGIN)
    if peak < limit:
        return None
    return (f"the pitch gimbal reaches {peak:.3g} deg, within {math.degrees(GIMBAL_LOCK_MARGIN):g} deg of "
            f"90 deg: the 3-gimbal platform nears gimbal lock (its roll and azimuth axes line up), so the "
            f"roll and heading outputs lose their meaning (their errors grow as 1/cos(pitch) and tan(pitch))")


def draw_pickoffs(sigmas, members: int, seed: int) -> np.ndarray:
    """Per-member pick-off errors (members, 2, 3) [rad] for a Monte Carlo: row 0 the analogue
    pick-off e_a ~ N(0, sigmas[0]^2), row 1 the digital converter e_d ~ N(0, sigmas[1]^2) of
    (roll, pitch, heading); ``sigmas`` (2, 3) [rad] (e_a and e_d, not the digital channel's
    total); constant over the run, independent of the navigation errors (their own stream
    ``seed``)."""
    s = np.asarray(sigmas, dtype=float).reshape(2, 3)
    return np.random.default_rng(seed).standard_normal((members, 2, 3)) * s[None]


def add_pickoffs(errors: dict, draws) -> dict:
    """The output-error columns of :func:`output_errors` (members, n_out) [arcmin] plus the
    members' pick-off errors ``draws`` (members, 2, 3) [rad] of :func:`draw_pickoffs`: the
    analogue channel carries e_a, the digital one e_a + e_d."""
    d = np.asarray(draws, dtype=float) * RAD2ARCMIN
    out = dict(errors)
    for i, name in enumerate(("err_roll", "err_pitch", "err_heading_output")):
        out[f"{name}_arcmin"] = np.asarray(errors[f"{name}_arcmin"]) + d[:, 0, i, None]
        out[f"{name}_digital_arcmin"] = np.asarray(errors[f"{name}_digital_arcmin"]) + (d[:, 0, i] + d[:, 1, i])[:, None]
    return out
