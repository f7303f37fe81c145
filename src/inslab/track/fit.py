"""Fitting a recorded track on the ellipsoid and turning it into the kernels' fine legs.

The points (time, latitude, longitude, altitude) are fitted by cubic splines of time in
scaled coordinates x = a (phi - phi0), y = a cos(phi0) (lambda - lambda0) [m] and h [m]
(an exact scaling of latitude and longitude, so the derivatives below are exact):
interpolating (SciPy ``CubicSpline``, not-a-knot: through every point) or smoothing
(``make_smoothing_spline``, its penalty chosen by generalised cross-validation; the residuals
at the points estimate the file's noise). From the splines

    V_N = (N + h)/(1 + e'^2 cos^2 phi) phi',  V_E = (N + h) cos(phi) lambda',
    s = |(V_N, V_E)|,  A = atan2(V_E, V_N)

(ground speed at the vehicle's altitude and true track, with the truth's radii at altitude:
docs/model.md "The Earth" -- the meridional radius (N + h)/(1 + e'^2 cos^2 phi) is M at h = 0,
22 m more than M + h at 10 km, which would put the truth 0.9 m off a 400 km flight). The platform's xi axis starts along
A(0) and, the trihedron having no vertical rate relative to the Earth (omega'_zeta = 0), its
azimuth chi turns as a geodesic's does: chi' = V_E tan(phi) / (N + h). The heading relative to
xi that the leg table wants is theta = A - chi. s, theta and h are sampled on a uniform grid of
step ``leg_step`` and joined linearly (the leg table: s, theta, h linear within a leg), so the
along-track and lateral accelerations are piecewise constant (continuous velocity,
acceleration with steps between legs) and the climb rate steps between legs. The leg step
is a whole multiple of the run's step (the kernels evaluate a step on the leg of its midpoint:
a leg boundary inside a step would cost the truth's integration its order), starting at
:data:`MAX_LEG_STEP` and halved down to the run's step until every acceleration step is below
:data:`ACCEL_STEP_BOUND`; the step reached is reported (:attr:`TrackFit.accel_step`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

#: the leg grid's step starts here [s] (rounded down to a whole multiple of the run's step) ...
MAX_LEG_STEP = 1.0
#: the bound on the acceleration's step between neighbouring legs [m/s^2] (about 10 mg: the
#: along-track and lateral accelerations are piecewise constant; the step is halved, down to the
#: run's step, until their jumps are below this)
ACCEL_STEP_BOUND = 0.1
#: below this ground speed [m/s] the track azimuth is ill-defined: held from the nearest
#: time the vehicle moves faster
MIN_TRACK_SPEED = 0.5


@dataclass(frozen=True)
class TrackFit:
    """A fitted track.

    Attributes
    ----------
    legs : numpy.ndarray
        (n, 7) t0 [s], s0 [m/s], sdot [m/s^2], th0 [rad], thdot [rad/s], h0 [m], hdot [m/s];
        the last row holds speed, heading and altitude after the last point.
    track : float
        Initial track azimuth A(0) [rad], the orthodrome's direction at the start.
    start : tuple of float
        Latitude [rad], longitude [rad], altitude [m] of the fit at t = 0.
    duration : float
        Time of the last point [s].
    leg_step : float
        Step of the leg grid [s].
    accel_step : float
        Largest step of the along-track or lateral (s thetadot) acceleration between
        neighbouring legs [m/s^2] (the climb rate is constant within a leg: the vertical
        velocity steps between legs, by at most the climb rate's change over a leg).
    residual_rms, residual_max : float
        Distance between the fit and the recorded points (3-D, geodesic horizontally) [m]:
        0 to round-off when interpolating, the estimate of the file's noise when smoothing.
    smoothed : bool
    max_speed, max_along, max_lateral, min_altitude, max_altitude : tuple (value, time)
        Extremes of the fitted motion [m/s, m/s^2, m/s^2, m, m] and the time [s] where each is.
    """

    legs: np.ndarray
    track: float
    start: tuple
    duration: float
    leg_step: float
    accel_step: float
    residual_rms: float
    residual_max: float
    smoothed: bool
    max_speed: tuple
    max_along: tuple
    max_lateral: tuple
    min_altitude: tuple
    max_altitude: tuple


class _Splines:
    """The three splines and the kinematics derived from them (module docstring)."""

    def __init__(self, pts: np.ndarray, a: float, e2: float, smooth: bool):
        from scipy.interpolate import CubicSpline, make_smoothing_spline

        self.a, self.e2 = a, e2
        t = pts[:, 0]
        self.lat0, self.lon0 = pts[0, 1], pts[0, 2]
        self.cos0 = math.cos(self.lat0)
        x = a * (pts[:, 1] - self.lat0)
        y = a * self.cos0 * (pts[:, 2] - self.lon0)
        fit = (lambda v: make_smoothing_spline(t, v)) if smooth else (lambda v: CubicSpline(t, v))
        self.x, self.y, self.h = fit(x), fit(y), fit(pts[:, 3])

    def llh(self, t):
        return (self.lat0 + self.x(t) / self.a, self.lon0 + self.y(t) / (self.a * self.cos0), self.h(t))

    def kinematics(self, t):
        """(s [m/s], A [rad, not unwrapped], chi' [rad/s], h [m], lat, lon) at ``t``."""
        lat, lon, h = self.llh(t)
        sl = np.sin(lat)
        w = 1.0 - self.e2 * sl * sl
        n = self.a / np.sqrt(w)
        # the truth's meridional radius at altitude: (N + h)/(1 + e'^2 cos^2 phi), which is M at
        # h = 0 (docs/model.md "The Earth": the inverse radii are (1 + e'^2 u11^2)/(N + h))
        cl = np.cos(lat)
        m_h = (n + h) / (1.0 + self.e2 / (1.0 - self.e2) * cl * cl)
        vn = m_h * self.x.derivative()(t) / self.a
        ve = (n + h) * np.cos(lat) * self.y.derivative()(t) / (self.a * self.cos0)
        return np.hypot(vn, ve), np.arctan2(ve, vn), ve * np.tan(lat) / (n + h), h, lat, lon


def _azimuth(s: np.ndarray, az: np.ndarray) -> np.ndarray:
    """The track azimuth unwrapped, held where the speed is below :data:`MIN_TRACK_SPEED`
    (taken at the faster samples, then unwrapped across the slow stretches)."""
    fast = s > MIN_TRACK_SPEED
    if not fast.any():
        return np.zeros_like(az)
    idx = np.flatnonzero(fast)
    near = idx[np.clip(np.searchsorted(idx, np.arange(len(s))), 0, len(idx) - 1)]
    return np.unwrap(az[near])


def _legs(sp: _Splines, duration: float, dt: float):
    """Legs of step ``dt`` [s] from 0 (the last one ends at ``duration``, shorter)."""
    n = max(1, math.ceil(duration / dt - 1e-9))
    t = np.minimum(np.arange(n + 1) * dt, duration)
    t[-1] = duration
    d = np.diff(t)
    mid = t[:-1] + 0.5 * d
    s, az, chid, h, _, _ = sp.kinematics(t)
    _, _, chid_mid, _, _, _ = sp.kinematics(mid)
    A = _azimuth(s, az)
    # chi by Simpson's rule per leg (chi' is smooth within a leg: error ~ dt^5 chi^(4))
    chi = A[0] + np.concatenate([[0.0], np.cumsum(d / 6.0 * (chid[:-1] + 4.0 * chid_mid + chid[1:]))])
    th = A - chi
    sdot, thdot, hdot = np.diff(s) / d, np.diff(th) / d, np.diff(h) / d
    rows = np.column_stack([t[:-1], s[:-1], sdot, th[:-1], thdot, h[:-1], hdot])
    hold = np.array([[t[-1], s[-1], 0.0, th[-1], 0.0, h[-1], 0.0]])
    lateral = s[:-1] * thdot
    accel_step = float(max(np.abs(np.diff(sdot)).max(), np.abs(np.diff(lateral)).max())) if n > 1 else 0.0
    return np.vstack([rows, hold]), accel_step, (t, s, A, h, sdot, lateral)


@lru_cache(maxsize=16)
def _fit(points: tuple, a: float, f: float, smooth: bool):
    """The part of :func:`fit_track` that does not depend on the run's step (the GCV smoothing
    splines take most of a fit's time and are fitted once for the load's check and the run's
    legs): (splines, duration [s], start (lat, lon, h), residual rms [m], residual max [m])."""
    from geographiclib.geodesic import Geodesic

    pts = np.asarray(points, dtype=float)
    sp = _Splines(pts, a, f * (2.0 - f), smooth)
    lat, lon, hf = sp.llh(pts[:, 0])
    geod = Geodesic(a, f)
    horiz = np.array([geod.Inverse(*np.degrees([la, lo, pa, po]))["s12"]
                      for la, lo, pa, po in zip(lat, lon, pts[:, 1], pts[:, 2])])
    res = np.hypot(horiz, hf - pts[:, 3])
    start = tuple(float(v) for v in sp.llh(0.0))
    return sp, float(pts[-1, 0]), start, float(np.sqrt(np.mean(res ** 2))), float(res.max())


@lru_cache(maxsize=16)
def fit_track(points: tuple, a: float, f: float, smooth: bool, step: float | None = None) -> TrackFit:
    """Fit ``points`` ((t [s], lat [rad], lon [rad], h [m]), ...; t from 0, increasing) on the
    ellipsoid of equatorial radius ``a`` [m] and flattening ``f`` and build the legs on a grid
    of whole multiples of the run's ``step`` [s] (None: :data:`MAX_LEG_STEP`, no halving;
    module docstring). The splines and residuals are shared by every step (:func:`_fit`)."""
    sp, duration, start, residual_rms, residual_max = _fit(points, a, f, smooth)
    base = MAX_LEG_STEP if step is None else step
    k = max(1, math.floor(MAX_LEG_STEP / base + 1e-9))
    while True:
        dt = k * base
        legs, accel_step, (t, s, A, h, sdot, lateral) = _legs(sp, duration, dt)
        if accel_step <= ACCEL_STEP_BOUND or k == 1 or step is None:
            break
        k //= 2
    # the azimuth at the grid's first point (held from the first faster sample when the
    # vehicle starts slower than MIN_TRACK_SPEED, so it is the grid's, not the splines')
    track = float(A[0])
    track = (track + math.pi) % (2.0 * math.pi) - math.pi

    def at(x, op):
        i = int(op(x))
        return float(x[i]), float(t[min(i, len(t) - 1)])

    return TrackFit(legs, track, start, duration, dt, accel_step, residual_rms, residual_max, smooth,
                    at(s, np.argmax), at(np.abs(sdot), np.argmax), at(np.abs(lateral), np.argmax),
                    at(h, np.argmin), at(h, np.argmax))


def nearest_row(points, time: float) -> int:
    """The index of the recorded point nearest in time to ``time`` [s]."""
    t = np.asarray(points, dtype=float)[:, 0]
    return int(np.argmin(np.abs(t - time)))
