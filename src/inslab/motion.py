"""The true motion: from a scenario's ``[motion]`` to the leg table the kernels integrate.

The motion relative to the Earth is prescribed as ground speed s(t), heading theta(t) of the
velocity relative to the orthodromic axis xi (clockwise seen from above), and altitude h(t),
each linear in time within a leg (docs/model.md "The truth"). The kinds:

- ``parked``: s = 0 for the whole run;
- ``cruise``: constant speed along the orthodrome (theta = 0) from the start point and track;
- ``route``: cruise along the geodesic from the start to ``destination``; the initial track
  and the distance come from GeographicLib (Karney 2013), the run lasts until arrival unless
  a duration is given (past the destination the vehicle keeps flying the same geodesic);
- ``legs``: a list of legs with a duration and any of a final speed, a turn, a climb rate;
- ``flight``: a flight profile (docs/model.md "Flight profile"): optional taxi, take-off roll,
  climb, cruise (straight, to a destination along the geodesic, or the user's legs), descent,
  landing roll, then parked. Each phase is one or a few legs of the same table, so every
  kernel and command runs it unchanged; :attr:`MotionPlan.phases` says where each phase is,
  :func:`vehicle_attitude` gives the vehicle's bank, pitch and heading along any plan.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import lru_cache
from typing import NamedTuple

import numpy as np

from inslab.scenario import EarthSettings, Leg, Motion, Scenario, StartPoint

#: columns of the leg table
LEG_COLUMNS = ("t0", "s0", "sdot", "th0", "thdot", "h0", "hdot")
#: the phases of a flight, in order (the taxi only when ``Motion.taxi_speed`` > 0); after the
#: last one the vehicle is parked for the rest of the run
FLIGHT_PHASES = ("taxi", "takeoff", "climb", "cruise", "descent", "landing")
#: Gauss-Legendre nodes of the ground-distance integrals of a flight to a destination: the
#: integrands (speed x N/(N + h), 1 + h/N) are polynomials of degree <= 2 in time times a
#: factor smooth on the scale of the Earth, so 16 nodes a leg (8 per cruise segment of at
#: most CRUISE_SEGMENT) are exact to round-off
_GL_LEG = np.polynomial.legendre.leggauss(16)
_GL_CRUISE = np.polynomial.legendre.leggauss(8)
CRUISE_SEGMENT = 200.0e3


@dataclass(frozen=True)
class Phase:
    """One phase of a flight (:data:`FLIGHT_PHASES`).

    Attributes
    ----------
    name : str
    start, end : float
        Times [s] from the start of navigation.
    distance : float
        Along-track distance flown, the integral of the ground speed s dt [m] (at the
        vehicle's altitude; on the ellipsoid it is N/(N + h) times that).
    speed, altitude : tuple of float
        Ground speed [m/s] and altitude [m] at the start and at the end of the phase.
    """

    name: str
    start: float
    end: float
    distance: float
    speed: tuple[float, float]
    altitude: tuple[float, float]

    @property
    def duration(self) -> float:
        return self.end - self.start


@dataclass(frozen=True)
class MotionPlan:
    """The motion as the kernels see it.

    Attributes
    ----------
    legs : numpy.ndarray
        (n_legs, 9) table: t0 [s], s0 [m/s], sdot [m/s^2], th0 [rad], thdot [rad/s], h0 [m],
        hdot [m/s], cos th0, sin th0. The last leg extends past the end of the run.
    track : float
        Initial track angle chi(0) of the trihedron [rad] (the route's geodesic azimuth).
    duration : float
        Duration of the run [s].
    distance : float or None
        Geodesic length [m] from the start to the destination (route, flight with a
        destination).
    phases : tuple of Phase
        The phases of a flight (empty for the other kinds).
    fit : inslab.track.fit.TrackFit or None
        A recorded track's fit (leg step, acceleration step, residuals at the points).
    """

    legs: np.ndarray
    track: float
    duration: float
    distance: float | None = None
    phases: tuple[Phase, ...] = ()
    fit: object | None = None

    def as_dict(self) -> dict[str, np.ndarray]:
        return {name: self.legs[:, i].copy() for i, name in enumerate(LEG_COLUMNS)}


def route_geodesic(lat0: float, lon0: float, lat1: float, lon1: float, earth) -> tuple[float, float]:
    """Initial azimuth [rad] and length [m] of the geodesic between two points [rad]."""
    from geographiclib.geodesic import Geodesic

    geod = Geodesic(earth.a, earth.f)
    g = geod.Inverse(np.degrees(lat0), np.degrees(lon0), np.degrees(lat1), np.degrees(lon1))
    return np.radians(g["azi1"]), g["s12"]


class FlightGeometry(NamedTuple):
    """A flight to a destination along the geodesic: initial azimuth ``track`` [rad],
    geodesic length ``distance`` [m], ground (ellipsoid) distances of the phases before the
    cruise (taxi, take-off, climb) ``before`` and after it (descent, landing) ``after`` [m], and
    the cruise's duration [s] that fills the rest (negative when the phases alone go past the
    destination)."""

    track: float
    distance: float
    before: float
    after: float
    cruise_duration: float


def legs_end(legs, speed: float, altitude: float) -> tuple[float, float]:
    """Speed [m/s] and altitude [m] at the end of ``legs`` flown from ``speed`` and ``altitude``."""
    for leg in legs:
        speed = speed if leg.speed is None else leg.speed
        altitude += leg.climb_rate * leg.duration
    return speed, altitude


def flight_legs(m: Motion, altitude: float, cruise_duration: float) -> tuple[tuple[str, tuple[Leg, ...]], ...]:
    """The legs of each phase of a flight (:data:`FLIGHT_PHASES`), from rest at ``altitude``
    [m]; the cruise is ``m.legs`` when there are any, else ``cruise_duration`` [s] straight on.
    Legs of zero duration are left out (a phase may have none)."""
    h_land = altitude if m.landing_altitude is None else m.landing_altitude
    phases = []
    if m.taxi_speed > 0.0:
        ramp = m.taxi_speed / m.taxi_acceleration
        phases.append(("taxi", (Leg(ramp, speed=m.taxi_speed), Leg(m.taxi_duration - 2.0 * ramp),
                                Leg(ramp, speed=0.0))))
    phases.append(("takeoff", (Leg(m.takeoff_speed / m.takeoff_acceleration, speed=m.takeoff_speed),)))
    phases.append(("climb", (Leg((m.cruise_altitude - altitude) / m.climb_rate, speed=m.cruise_speed,
                                 climb_rate=m.climb_rate),)))
    cruise = tuple(m.legs) if m.legs else (Leg(cruise_duration),)
    phases.append(("cruise", cruise))
    _, h = legs_end(cruise, m.cruise_speed, m.cruise_altitude)
    phases.append(("descent", (Leg((h - h_land) / m.descent_rate, speed=m.landing_speed,
                                   climb_rate=-m.descent_rate),)))
    phases.append(("landing", (Leg(m.landing_speed / m.landing_deceleration, speed=0.0),)))
    return tuple((name, tuple(leg for leg in legs if leg.duration > 0.0)) for name, legs in phases)


def _ground_distance(legs, s: float, h: float, sigma: float, lat_at, ell) -> float:
    """Distance [m] on the ellipsoid covered by straight legs flown from speed ``s`` and
    altitude ``h`` with the footprint at ``sigma`` along the geodesic: the integral of
    s N/(N + h) dt (the truth's cosines turn at s/(N + h); docs/model.md "Flight profile").
    N is taken where the along-track distance puts the footprint, which is h/N (< 2e-3) off:
    N then changes by < 1e-9 of itself."""
    x, w = _GL_LEG
    total = 0.0
    for leg in legs:
        d = leg.duration
        s1 = s if leg.speed is None else leg.speed
        sd = (s1 - s) / d
        t = 0.5 * d * (x + 1.0)
        st, ht = s + sd * t, h + leg.climb_rate * t
        n = ell.prime_vertical_radius(lat_at(sigma + total + s * t + 0.5 * sd * t * t))
        total += 0.5 * d * float(np.sum(w * st * n / (n + ht)))
        s, h = s1, h + leg.climb_rate * d
    return total


def _cruise_time(sigma1: float, sigma2: float, h: float, speed: float, lat_at, ell) -> float:
    """Time [s] to fly from ``sigma1`` to ``sigma2`` [m] along the geodesic at altitude ``h`` and
    ground speed ``speed``: the integral of (N + h)/(N speed) d sigma."""
    x, w = _GL_CRUISE
    edges = np.linspace(sigma1, sigma2, max(1, math.ceil((sigma2 - sigma1) / CRUISE_SEGMENT)) + 1)
    total = 0.0
    for lo, hi in zip(edges[:-1], edges[1:]):
        n = ell.prime_vertical_radius(lat_at(0.5 * (hi - lo) * (x + 1.0) + lo))
        total += 0.5 * (hi - lo) * float(np.sum(w * (1.0 + h / n)))
    return total / speed


def flight_geometry(m: Motion, start: StartPoint, earth: EarthSettings) -> FlightGeometry:
    """The geodesic to ``m.destination`` and how the flight's phases share it (see
    :class:`FlightGeometry`); the destination is reached at the end of the landing roll."""
    if m.destination is None:
        raise ValueError("motion.to: flight_geometry needs a destination")
    return _flight_geometry(replace(m, legs=()), start, earth)


@lru_cache(maxsize=64)
def _flight_geometry(m: Motion, start: StartPoint, earth: EarthSettings) -> FlightGeometry:
    from geographiclib.geodesic import Geodesic

    from inslab.earth import earth_model

    ell = earth_model(earth.model, earth.radius)
    geod = Geodesic(ell.a, ell.f)
    line = geod.InverseLine(math.degrees(start.latitude), math.degrees(start.longitude),
                            math.degrees(m.destination[0]), math.degrees(m.destination[1]))

    def lat_at(sigma):
        return np.radians([line.Position(float(x), Geodesic.LATITUDE)["lat2"] for x in np.ravel(sigma)])

    phases = dict(flight_legs(m, start.altitude, 0.0))
    before = _ground_distance(phases.get("taxi", ()) + phases["takeoff"] + phases["climb"], 0.0,
                              start.altitude, 0.0, lat_at, ell)
    after_legs = phases["descent"] + phases["landing"]
    after = 0.0
    for _ in range(2):  # where the descent starts: from the destination back by its own distance
        after = _ground_distance(after_legs, m.cruise_speed, m.cruise_altitude, line.s13 - after, lat_at, ell)
    rest = line.s13 - before - after
    cruise = (_cruise_time(before, line.s13 - after, m.cruise_altitude, m.cruise_speed, lat_at, ell)
              if rest > 0.0 else rest / m.cruise_speed)
    return FlightGeometry(math.radians(line.azi1), line.s13, before, after, float(cruise))


def plan_motion(scenario: Scenario) -> MotionPlan:
    """Build the leg table of a scenario (SI)."""
    from inslab.earth import earth_model

    m = scenario.motion
    st = scenario.start
    h0 = st.altitude
    duration = scenario.run.duration
    if m.kind == "parked":
        legs = [Leg(duration=np.inf, speed=0.0)]
        s0, track, distance = 0.0, st.track, None
    elif m.kind == "cruise":
        legs = [Leg(duration=np.inf)]
        s0, track, distance = m.speed, st.track, None
    elif m.kind == "route":
        if m.destination is None:
            raise ValueError("motion.to: a route needs a destination")
        earth = earth_model(scenario.earth.model, scenario.earth.radius)
        track, distance = route_geodesic(st.latitude, st.longitude, *m.destination, earth)
        if duration is None:
            duration = distance / m.speed
        legs = [Leg(duration=np.inf)]
        s0 = m.speed
    elif m.kind == "legs":
        if not m.legs:
            raise ValueError("motion.legs: a legs motion needs at least one leg")
        legs = list(m.legs)
        s0, track, distance = m.initial_speed, st.track, None
        if duration is None:
            duration = float(sum(l.duration for l in legs))
    elif m.kind == "flight":
        track, distance, cruise = st.track, None, m.cruise_duration
        if m.destination is not None:
            if m.legs:
                raise ValueError("motion.legs: a flight to a destination cruises straight along the geodesic")
            track, distance, _, _, cruise = flight_geometry(m, st, scenario.earth)
            if cruise < 0.0:
                raise ValueError("motion.to: the destination is nearer than the flight's phases other "
                                 "than the cruise go")
        named = flight_legs(m, h0, cruise)
        legs = [leg for _, phase in named for leg in phase]
        s0 = 0.0
        if duration is None:
            duration = float(sum(l.duration for l in legs))
    elif m.kind == "track":
        return _track_plan(scenario, duration)
    else:
        raise ValueError(f"motion.kind: unknown kind {m.kind!r}")
    if duration is None:
        duration = 3600.0
    rows = []
    t, s, th, h = 0.0, s0, 0.0, h0
    marks = [(t, s, h, 0.0)]  # time, speed, altitude, along-track distance before each leg and at the end
    for leg in legs:
        d = leg.duration
        finite = np.isfinite(d) and d > 0
        sdot = 0.0 if (leg.speed is None or not finite) else (leg.speed - s) / d
        thdot = leg.turn / d if finite else 0.0
        rows.append((t, s, sdot, th, thdot, h, leg.climb_rate))
        if finite:
            along = marks[-1][3] + (s + 0.5 * sdot * d) * d
            t += d
            s = s + sdot * d if leg.speed is None else leg.speed  # exactly the leg's end speed (a stop is 0)
            th += thdot * d
            h += leg.climb_rate * d
            marks.append((t, s, h, along))
    if np.isfinite(legs[-1].duration):
        # after the last leg: hold speed, heading and altitude
        rows.append((t, s, 0.0, th, 0.0, h, 0.0))
    table = np.array(rows, dtype=float)
    # cos and sin of each leg's initial heading: the kernels use them on straight legs
    table = np.column_stack([table, np.cos(table[:, 3]), np.sin(table[:, 3])])
    phases = []
    if m.kind == "flight":
        i = 0
        for name, phase in named:
            (ta, sa, ha, xa), (tb, sb, hb, xb) = (tuple(map(float, x)) for x in (marks[i], marks[i + len(phase)]))
            phases.append(Phase(name, ta, tb, xb - xa, (sa, sb), (ha, hb)))
            i += len(phase)
    return MotionPlan(table, float(track), float(duration), distance, tuple(phases))


def _track_plan(scenario: Scenario, duration: float | None) -> MotionPlan:
    """The fine legs of a recorded track (:mod:`inslab.track.fit`); the run lasts until the
    last point unless a duration is given (after it: speed, heading and altitude held)."""
    from inslab.earth import earth_model
    from inslab.track.fit import fit_track

    m = scenario.motion
    if not m.points:
        raise ValueError("motion.points: a track motion needs its points")
    ell = earth_model(scenario.earth.model, scenario.earth.radius)
    fit = fit_track(m.points, ell.a, ell.f, m.smoothing, scenario.run.step)
    table = np.column_stack([fit.legs, np.cos(fit.legs[:, 3]), np.sin(fit.legs[:, 3])])
    return MotionPlan(table, fit.track, fit.duration if duration is None else float(duration), None, (), fit)


class Profile(NamedTuple):
    """The prescribed motion at some times (arrays): ground speed s [m/s], heading theta of
    the velocity from the trihedron's xi axis [rad] (clockwise seen from above), altitude h
    [m], and their rates sdot [m/s^2], thetadot [rad/s], hdot [m/s]."""

    speed: np.ndarray
    heading: np.ndarray
    altitude: np.ndarray
    acceleration: np.ndarray
    turn_rate: np.ndarray
    climb_rate: np.ndarray


def profile(plan: MotionPlan, t) -> Profile:
    """The leg table evaluated at times ``t`` [s] (at a leg boundary: the leg that starts
    there)."""
    L = plan.legs
    t = np.asarray(t, dtype=float)
    i = np.clip(np.searchsorted(L[:, 0], t, side="right") - 1, 0, L.shape[0] - 1)
    dt = t - L[i, 0]
    return Profile(L[i, 1] + L[i, 2] * dt, L[i, 3] + L[i, 4] * dt, L[i, 5] + L[i, 6] * dt,
                   L[i, 2], L[i, 4], L[i, 6])


#: speed [m/s] below which the pitch is not the flight-path angle (:func:`vehicle_attitude`): a
#: walking pace, below the slowest flight of any plan kind; above it the pitch is exactly atan2(hdot, s)
PITCH_MIN_SPEED_MPS = 1.0


def vehicle_attitude(plan: MotionPlan, t, gravity: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The vehicle's bank, pitch and heading [rad] along a plan at times ``t`` [s], for a
    model of the gimbals (the truth needs none of them: the platform is stabilised).

    - bank of a coordinated turn, atan(s thetadot / g), positive right wing down (a positive
      turn is to the right), g the standard gravity 9.80665 m/s^2 unless ``gravity`` is given;
    - pitch: the flight-path angle atan(hdot / s) (zero angle of attack) above
      :data:`PITCH_MIN_SPEED_MPS`; below it atan(hdot / PITCH_MIN_SPEED_MPS), so that a vehicle at
      rest whose height drifts by millimetres (a recorded track's smoothed height) reads a pitch
      near 0, not +-90 deg (the flight-path angle of a vertical velocity); 0 at rest;
    - heading: theta, the velocity's direction from the trihedron's xi axis (clockwise); the
      azimuth is chi(t) + theta with the trihedron's track chi from the truth.
    """
    from inslab.earth import STANDARD_GRAVITY

    p = profile(plan, t)
    g = STANDARD_GRAVITY if gravity is None else gravity
    pitch = np.arctan2(p.climb_rate, np.maximum(p.speed, PITCH_MIN_SPEED_MPS))
    return np.arctan(p.speed * p.turn_rate / g), pitch, p.heading
