"""The true motion: from a scenario's ``[motion]`` to the leg table the kernels integrate.

The motion relative to the Earth is prescribed as ground speed s(t), heading theta(t) of the
velocity relative to the orthodromic axis xi (clockwise seen from above), and altitude h(t),
each linear in time within a leg (docs/model.md "The truth"). The kinds:

- ``parked``: s = 0 for the whole run;
- ``cruise``: constant speed along the orthodrome (theta = 0) from the start point and track;
- ``route``: cruise along the geodesic from the start to ``destination``; the initial track
  and the distance come from GeographicLib (Karney 2013), the run lasts until arrival unless
  a duration is given (past the destination the vehicle keeps flying the same geodesic);
- ``legs``: a list of legs with a duration and any of a final speed, a turn, a climb rate.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from inslab.scenario import Leg, Scenario

#: columns of the leg table
LEG_COLUMNS = ("t0", "s0", "sdot", "th0", "thdot", "h0", "hdot")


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
        Route length [m] (route only).
    """

    legs: np.ndarray
    track: float
    duration: float
    distance: float | None = None

    def as_dict(self) -> dict[str, np.ndarray]:
        return {name: self.legs[:, i].copy() for i, name in enumerate(LEG_COLUMNS)}


def route_geodesic(lat0: float, lon0: float, lat1: float, lon1: float, earth) -> tuple[float, float]:
    """Initial azimuth [rad] and length [m] of the geodesic between two points [rad]."""
    from geographiclib.geodesic import Geodesic

    geod = Geodesic(earth.a, earth.f)
    g = geod.Inverse(np.degrees(lat0), np.degrees(lon0), np.degrees(lat1), np.degrees(lon1))
    return np.radians(g["azi1"]), g["s12"]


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
    else:
        raise ValueError(f"motion.kind: unknown kind {m.kind!r}")
    if duration is None:
        duration = 3600.0
    rows = []
    t, s, th, h = 0.0, s0, 0.0, h0
    for leg in legs:
        d = leg.duration
        finite = np.isfinite(d) and d > 0
        sdot = 0.0 if (leg.speed is None or not finite) else (leg.speed - s) / d
        thdot = leg.turn / d if finite else 0.0
        rows.append((t, s, sdot, th, thdot, h, leg.climb_rate))
        if finite:
            t += d
            s += sdot * d
            th += thdot * d
            h += leg.climb_rate * d
    if np.isfinite(legs[-1].duration):
        # after the last leg: hold speed, heading and altitude
        rows.append((t, s, 0.0, th, 0.0, h, 0.0))
    table = np.array(rows, dtype=float)
    # cos and sin of each leg's initial heading: the kernels use them on straight legs
    table = np.column_stack([table, np.cos(table[:, 3]), np.sin(table[:, 3])])
    return MotionPlan(table, float(track), float(duration), distance)
