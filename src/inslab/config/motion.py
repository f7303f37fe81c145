"""Validation of the ``[motion]`` table: parked, cruise, route, legs, flight and track
(the track kind's keys in :mod:`inslab.config.track`)."""
from __future__ import annotations

import math
from typing import Any

from inslab._exceptions import MISSING, ConfigError, show_value
from inslab.earth import earth_model
from inslab.scenario import EarthSettings, Leg, Motion, StartPoint
from inslab.units import parse_quantity
from inslab.config.bounds import (
    MAX_ACCELERATION,
    MAX_ROUTE_FRACTION,
    MIN_ROUTE_DISTANCE,
    MOTION_KINDS,
)
from inslab.config.schema import _MotionIn
from inslab.config.track import TRACK_KEYS, read_track_motion
from inslab.config.values import (
    _altitude,
    _check_altitude,
    _latitude,
    _name,
    _positive,
    _speed,
    _unused,
    _wrap_pi,
)


def _check_route(m_in: _MotionIn, start: StartPoint, earth: EarthSettings, dest) -> None:
    """A route's destination must be >= 1 m from the start and not (near-)antipodal."""
    from geographiclib.geodesic import Geodesic

    ell = earth_model(earth.model, earth.radius)
    geod = Geodesic(ell.a, ell.f)
    lat0, lon0 = math.degrees(start.latitude), math.degrees(start.longitude)
    lat1, lon1 = math.degrees(dest[0]), math.degrees(dest[1])
    s12 = geod.Inverse(lat0, lon0, lat1, lon1)["s12"]
    half_meridian = geod.Inverse(90.0, 0.0, -90.0, 0.0)["s12"]
    raw = m_in.to.model_dump()
    if s12 < MIN_ROUTE_DISTANCE:
        raise ConfigError("motion.to", raw, "a destination at least 1 m from the start",
                          message=(
            f"motion.to = {show_value(raw)}: expected a destination at least "
            f"{MIN_ROUTE_DISTANCE:g} m from the start point, got {s12:.3g} m"))
    if s12 > MAX_ROUTE_FRACTION * half_meridian:
        raise ConfigError("motion.to", raw, "a destination not (nearly) antipodal to the start",
                          message=(
            f"motion.to = {show_value(raw)}: expected a destination that is not (nearly) antipodal "
            f"to the start point, got a geodesic distance of {s12 / 1e3:.1f} km, more than "
            f"{MAX_ROUTE_FRACTION:g} x the half meridian ({half_meridian / 1e3:.1f} km) = "
            f"{MAX_ROUTE_FRACTION * half_meridian / 1e3:.1f} km; near the antipode the "
            f"geodesic's direction is ill-defined"))


def _build_motion(m: _MotionIn, start: StartPoint, earth: EarthSettings) -> Motion:
    kind = _name(m.kind, "motion.kind", MOTION_KINDS) if m.kind is not None else "parked"
    kw: dict[str, Any] = {"kind": kind}
    why = f'with motion.kind = "{kind}"'
    needs = f'motion.kind = "{kind}" needs'
    if kind in ("cruise", "route"):
        if m.speed is None:
            raise ConfigError("motion.speed", expected="a positive speed", message=(
                f'missing required key "motion.speed": {needs} a positive speed '
                f'(e.g. "250 m/s", "900 km/h")'))
        kw["speed"] = _speed(m.speed, "motion.speed", earth)
    else:
        _unused(m.speed, "motion.speed", why + ' (only with "cruise" and "route"' +
                ('; a flight\'s speed is motion.cruise_speed)' if kind == "flight" else ")"))
    if kind == "route" and m.to is None:
        raise ConfigError("motion.to", expected="a destination table", message=(
            f'missing required key "motion.to": {needs} a destination, e.g. '
            f'to = {{ latitude = "55.03 deg", longitude = "82.92 deg" }}'))
    if kind in ("route", "flight") and m.to is not None:
        dest = (_latitude(m.to.latitude, "motion.to.latitude"),
                _wrap_pi(parse_quantity(m.to.longitude, "angle", "motion.to.longitude")))
        _check_route(m, start, earth, dest)
        kw["destination"] = dest
    elif kind not in ("route", "flight"):
        _unused(m.to.model_dump() if m.to is not None else None, "motion.to",
                why + ' (only with "route" and "flight")')
    if kind == "legs" or (kind == "flight" and m.legs is not None):
        kw["legs"] = _read_legs(m.legs, needs, earth,
                                "; omit motion.legs for a straight cruise" if kind == "flight" else "")
    else:
        _unused([leg.model_dump() for leg in m.legs] if m.legs is not None else None,
                "motion.legs", why + ' (only with "legs" and "flight")')
    if kind == "legs":
        if m.initial_speed is not None:
            kw["initial_speed"] = _speed(m.initial_speed, "motion.initial_speed", earth,
                                         allow_zero=True)
        _check_legs(m.legs, kw["legs"], kw.get("initial_speed", 0.0), start.altitude)
    else:
        _unused(m.initial_speed, "motion.initial_speed", why + ' (only with "legs"' +
                ('; a flight starts at rest)' if kind == "flight" else ")"))
    if kind != "track":
        for name in TRACK_KEYS:
            _unused(getattr(m, name), f"motion.{name}", why + ' (only with "track")')
    if kind == "flight":
        kw.update(_read_flight(m, earth))
        motion = Motion(**kw)
        _check_flight(m, motion, start, earth)
        return motion
    for name in _FLIGHT_KEYS:
        _unused(getattr(m, name), f"motion.{name}", why + ' (only with "flight")')
    if kind == "track":
        kw.update(read_track_motion(m, earth))
    return Motion(**kw)


def _read_legs(raw_legs, needs: str, earth: EarthSettings, hint: str = "") -> tuple[Leg, ...]:
    """The ``[[motion.legs]]`` tables (at least one) as :class:`Leg` (SI)."""
    if not raw_legs:
        need = "at least one [[motion.legs]] table with a duration"
        if raw_legs is None:
            raise ConfigError("motion.legs", expected=need, message=(
                f'missing required key "motion.legs": {needs} {need}'))
        raise ConfigError("motion.legs", [], need, message=f"motion.legs = []: {needs} {need}{hint}")
    legs = []
    for i, leg in enumerate(raw_legs):
        p = f"motion.legs[{i}]"
        legs.append(Leg(
            duration=_positive(leg.duration, "time", f"{p}.duration"),
            speed=(None if leg.speed is None
                   else _speed(leg.speed, f"{p}.speed", earth, allow_zero=True)),
            turn=0.0 if leg.turn is None else parse_quantity(leg.turn, "angle", f"{p}.turn"),
            climb_rate=(0.0 if leg.climb_rate is None
                        else parse_quantity(leg.climb_rate, "speed", f"{p}.climb_rate")),
        ))
    return tuple(legs)


#: the ``flight`` kind's keys of ``[motion]`` (each a field of :class:`Motion`) and their dimensions
_FLIGHT_KEYS = {"taxi_speed": "speed", "taxi_duration": "time", "taxi_acceleration": "acceleration",
                "takeoff_speed": "speed", "takeoff_acceleration": "acceleration", "climb_rate": "speed",
                "cruise_altitude": "length", "cruise_speed": "speed", "cruise_duration": "time",
                "descent_rate": "speed", "landing_speed": "speed", "landing_deceleration": "acceleration",
                "landing_altitude": "length"}


def _read_flight(m: _MotionIn, earth: EarthSettings) -> dict[str, float]:
    """The flight keys written in ``[motion]`` (SI), each within its own bounds: speeds and
    rates positive and below the orbital velocity, accelerations positive and at most
    :data:`MAX_ACCELERATION`, altitudes within the altitude bounds, times positive (the
    cruise's may be zero)."""
    kw = {}
    for name, dim in _FLIGHT_KEYS.items():
        value, key = getattr(m, name), f"motion.{name}"
        if value is None:
            continue
        if dim == "speed":
            x = _speed(value, key, earth)
        elif dim == "length":
            x = _altitude(value, key)
        else:
            x = _positive(value, dim, key, allow_zero=name == "cruise_duration")
        if dim == "acceleration" and x > MAX_ACCELERATION:
            raise ConfigError(key, value, f"an acceleration of at most {MAX_ACCELERATION:.4g} m/s^2 (10 g)",
                              got=f"{x:.4g} m/s^2")
        kw[name] = x
    for name in ("taxi_duration", "taxi_acceleration"):
        if name in kw and "taxi_speed" not in kw:
            _unused(getattr(m, name), f"motion.{name}", "without motion.taxi_speed (no taxi)")
    if "taxi_speed" in kw and "taxi_duration" not in kw:
        raise ConfigError("motion.taxi_duration", expected="a taxi duration", message=(
            'missing required key "motion.taxi_duration": a taxi (motion.taxi_speed) needs its duration '
            '(from the start to the stop before the take-off, e.g. "5 min")'))
    return kw


def _flight_bound(m: _MotionIn, ok: bool, *cases) -> None:
    """Unless ``ok``: a ConfigError for the first of ``cases`` ((key, expected, got), ...)
    whose key the scenario writes, else for the first (a default that another key puts out
    of bounds)."""
    if ok:
        return
    key, expected, got = next((c for c in cases if getattr(m, c[0]) is not None), cases[0])
    value = getattr(m, key)
    if value is None:
        got += " (the default)"
    raise ConfigError(f"motion.{key}", MISSING if value is None or key == "legs" else value, expected,
                      got=got)


def _check_flight(m: _MotionIn, f: Motion, start: StartPoint, earth: EarthSettings) -> None:
    """The bounds between a flight's keys (docs/config.md "[motion]"): the phases exist in
    order (a taxi that reaches its speed and stops, take-off and landing speeds below the
    cruise speed, a cruise above the start and landing altitudes, flight-path angles below
    45 deg, climb and descent accelerations of at most 10 g), the cruise keys do not
    contradict each other, and a destination lies beyond the phases other than the cruise."""
    from inslab.motion import flight_geometry, legs_end

    h0 = start.altitude
    h_land = h0 if f.landing_altitude is None else f.landing_altitude
    mps = "{:g} m/s".format
    if f.taxi_speed > 0.0:
        _flight_bound(m, f.taxi_speed < f.takeoff_speed,
                      ("taxi_speed", f"a taxi speed below the take-off speed ({mps(f.takeoff_speed)})",
                       mps(f.taxi_speed)),
                      ("takeoff_speed", f"a take-off speed above the taxi speed ({mps(f.taxi_speed)})",
                       mps(f.takeoff_speed)))
        ramps = 2.0 * f.taxi_speed / f.taxi_acceleration
        _flight_bound(m, f.taxi_duration >= ramps,
                      ("taxi_duration", f"a taxi long enough to reach the taxi speed and stop: at least "
                                        f"2 x taxi_speed / taxi_acceleration = {ramps:g} s", f"{f.taxi_duration:g} s"))
    _flight_bound(m, f.takeoff_speed < f.cruise_speed,
                  ("takeoff_speed", f"a take-off speed below the cruise speed ({mps(f.cruise_speed)})",
                   mps(f.takeoff_speed)),
                  ("cruise_speed", f"a cruise speed above the take-off speed ({mps(f.takeoff_speed)})",
                   mps(f.cruise_speed)))
    _flight_bound(m, f.cruise_altitude > h0,
                  ("cruise_altitude", f"a cruise altitude above the start altitude (start.altitude = {h0:g} m) "
                                      f"for the climb to reach", f"{f.cruise_altitude:g} m"))
    angle = "a flight-path angle below 45 deg"
    _flight_bound(m, f.climb_rate < f.takeoff_speed,
                  ("climb_rate", f"a climb rate below the take-off speed ({mps(f.takeoff_speed)}): {angle}",
                   mps(f.climb_rate)),
                  ("takeoff_speed", f"a take-off speed above the climb rate ({mps(f.climb_rate)}): {angle}",
                   mps(f.takeoff_speed)))
    ramp = "long enough for the speed change: the speed's rate of change at most " \
           f"{MAX_ACCELERATION:.4g} m/s^2 (10 g)"
    climb = (f.cruise_speed - f.takeoff_speed) * f.climb_rate / (f.cruise_altitude - h0)
    got = f"{climb:.4g} m/s^2 from {mps(f.takeoff_speed)} to {mps(f.cruise_speed)} in {f.cruise_altitude - h0:g} m"
    _flight_bound(m, climb <= MAX_ACCELERATION, ("climb_rate", f"a climb {ramp}", got),
                  ("cruise_altitude", f"a climb {ramp}", got))
    if m.legs is not None:
        if f.destination is not None:
            raise ConfigError("motion.legs", MISSING, message=(
                "motion.legs is not used with motion.to (a flight to a destination cruises straight along the "
                "geodesic); remove one of them"))
        _check_legs(m.legs, f.legs, f.cruise_speed, f.cruise_altitude)
    if m.cruise_duration is not None and (f.destination is not None or f.legs):
        other = "motion.to (the cruise fills the distance)" if f.destination is not None else \
            "motion.legs (the cruise is the legs)"
        _unused(m.cruise_duration, "motion.cruise_duration", f"with {other}")
    s_end, h_end = legs_end(f.legs, f.cruise_speed, f.cruise_altitude)
    at_end = " at the end of motion.legs" if f.legs else ""
    _flight_bound(m, f.landing_speed < s_end,
                  ("landing_speed", f"a landing speed below the cruise speed{at_end} ({mps(s_end)})",
                   mps(f.landing_speed)),
                  ("legs" if f.legs else "cruise_speed",
                   f"a cruise speed{at_end} above the landing speed ({mps(f.landing_speed)})", mps(s_end)))
    _flight_bound(m, h_end > h_land,
                  ("landing_altitude", f"a landing altitude below the cruise altitude{at_end} ({h_end:g} m)",
                   f"{h_land:g} m"),
                  ("legs" if f.legs else "cruise_altitude",
                   f"a cruise altitude{at_end} above the landing altitude ({h_land:g} m) for the descent",
                   f"{h_end:g} m"))
    _flight_bound(m, f.descent_rate < f.landing_speed,
                  ("descent_rate", f"a descent rate below the landing speed ({mps(f.landing_speed)}): {angle}",
                   mps(f.descent_rate)),
                  ("landing_speed", f"a landing speed above the descent rate ({mps(f.descent_rate)}): {angle}",
                   mps(f.landing_speed)))
    descent = (s_end - f.landing_speed) * f.descent_rate / (h_end - h_land)
    _flight_bound(m, descent <= MAX_ACCELERATION,
                  ("descent_rate", f"a descent {ramp}", f"{descent:.4g} m/s^2 from {mps(s_end)} to "
                                                        f"{mps(f.landing_speed)} in {h_end - h_land:g} m"))
    if f.destination is not None:
        g = flight_geometry(f, start, earth)
        if g.cruise_duration < 0.0:
            raw = m.to.model_dump()
            raise ConfigError("motion.to", raw, message=(
                f"motion.to = {show_value(raw)}: expected a destination farther than the flight's other phases "
                f"go on the ground (take-off, climb, descent and landing{', taxi' if f.taxi_speed else ''}: "
                f"{(g.before + g.after) / 1e3:.4g} km), got a geodesic distance of {g.distance / 1e3:.4g} km; "
                f"move it, or lower motion.cruise_altitude, raise the climb and descent rates"))


def _check_legs(raw_legs, legs, initial_speed: float, altitude: float) -> None:
    """Physical bounds of a leg table: along-track and turn accelerations up to
    :data:`MAX_ACCELERATION`, altitude within [:data:`MIN_ALTITUDE`, :data:`MAX_ALTITUDE`]."""
    s, h = initial_speed, altitude
    for i, (raw, leg) in enumerate(zip(raw_legs, legs)):
        p = f"motion.legs[{i}]"
        d = leg.duration
        s1 = s if leg.speed is None else leg.speed
        along = abs(s1 - s) / d
        if along > MAX_ACCELERATION:
            raise ConfigError(f"{p}.speed", raw.speed, f"a speed change of at most "
                              f"{MAX_ACCELERATION:.4g} m/s^2 (10 g) x the leg's duration ({d:g} s)",
                              got=f"{along:.4g} m/s^2 from {s:.6g} m/s to {s1:.6g} m/s")
        lateral = max(s, s1) * abs(leg.turn) / d
        if lateral > MAX_ACCELERATION:
            raise ConfigError(f"{p}.turn", raw.turn, f"a turn whose lateral acceleration "
                              f"(speed x turn rate) is at most {MAX_ACCELERATION:.4g} m/s^2 (10 g)",
                              got=f"{lateral:.4g} m/s^2 at {max(s, s1):.6g} m/s over {d:g} s")
        h1 = h + leg.climb_rate * d
        _check_altitude(h1, f"{p}.climb_rate", raw.climb_rate,
                        what=f" at the end of the leg (it starts at {h:.6g} m)")
        s, h = s1, h1
