"""Validation of the ``track`` kind of ``[motion]`` (a recorded trajectory: docs/config.md)."""
from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from inslab._exceptions import ConfigError
from inslab.config.bounds import DEFAULT_MAX_GAP, MAX_ACCELERATION, MAX_ALTITUDE, MIN_ALTITUDE
from inslab.config.values import _latitude, _orbital_velocity, _positive
from inslab.earth import earth_model
from inslab.scenario import EarthSettings, StartPoint
from inslab.units import parse_quantity

#: the keys only the track kind takes
TRACK_KEYS = ("file", "waypoints", "max_gap", "smoothing")


def _waypoints(raw) -> np.ndarray:
    """The scenario's waypoints as (n, 4) SI, times from the first one and the longitude
    unwrapped (as a track file's points: :func:`inslab.track.io._assemble`)."""
    from inslab.track.io import _assemble, _seconds

    rows = []
    for i, wp in enumerate(raw):
        key = f"motion.waypoints[{i}]"
        if not isinstance(wp, list) or len(wp) != 4:
            raise ConfigError(key, wp, 'a list [time, latitude, longitude, altitude] of quantities, e.g. '
                                       '["10 min", "55.8 deg", "37.9 deg", "3000 m"]')
        rows.append((parse_quantity(wp[0], "time", f"{key}[0]"), _latitude(wp[1], f"{key}[1]"),
                     parse_quantity(wp[2], "angle", f"{key}[2]"), parse_quantity(wp[3], "length", f"{key}[3]")))
    t = _seconds([r[0] for r in rows], "motion.waypoints") if rows else np.zeros(0)
    return _assemble(t, np.array([r[1:] for r in rows], dtype=float).reshape(-1, 3))


def read_track_motion(m, earth: EarthSettings) -> dict:
    """The track kind's fields of :class:`inslab.scenario.Motion` (points SI, smoothing), the
    points' times and the fitted motion's bounds checked (speed below the orbital velocity,
    along-track and lateral accelerations up to 10 g, altitude within the altitude bounds)."""
    from inslab.track.fit import fit_track, nearest_row
    from inslab.track.io import check_times, read_track

    if (m.file is None) == (m.waypoints is None):
        both = m.file is not None
        raise ConfigError("motion.file", m.file if both else None, message=(
            'motion.kind = "track" needs exactly one of motion.file (a CSV, GPX or KML track) and '
            'motion.waypoints ([[time, latitude, longitude, altitude], ...]), got '
            + ("both" if both else "neither")))
    key, value = ("motion.file", m.file) if m.file is not None else ("motion.waypoints", "[...]")
    pts = read_track(m.file) if m.file is not None else _waypoints(m.waypoints)
    max_gap = DEFAULT_MAX_GAP if m.max_gap is None else _positive(m.max_gap, "time", "motion.max_gap")
    check_times(pts, max_gap, key, value)
    for i, (t, lat, lon, h) in enumerate(pts):
        if abs(lat) > math.pi / 2 or not MIN_ALTITUDE <= h <= MAX_ALTITUDE or not math.isfinite(lon):
            raise ConfigError(key, value, message=(
                f"{key}: row {i}: expected a latitude within +-90 deg and an altitude between "
                f"{MIN_ALTITUDE / 1e3:g} and {MAX_ALTITUDE / 1e3:g} km, got {math.degrees(lat):.8g} deg, "
                f"{h:.6g} m"))
    smooth = (m.file is not None) if m.smoothing is None else bool(m.smoothing)
    ell = earth_model(earth.model, earth.radius)
    points = tuple(tuple(map(float, p)) for p in pts)
    fit = fit_track(points, ell.a, ell.f, smooth)
    checks = ((fit.max_speed, _orbital_velocity(earth), "a ground speed below the orbital velocity", "m/s"),
              (fit.max_along, MAX_ACCELERATION, "an along-track acceleration of at most 10 g", "m/s^2"),
              (fit.max_lateral, MAX_ACCELERATION, "a lateral (turn) acceleration of at most 10 g", "m/s^2"),
              (fit.max_altitude, MAX_ALTITUDE, "a fitted altitude of at most the Karman line", "m"))
    for (x, t), limit, what, unit in checks:
        if x > limit:
            raise ConfigError(key, value, message=(
                f"{key}: row {nearest_row(points, t)} (t = {t:.6g} s): expected {what} ({limit:.6g} {unit}) "
                f"along the spline through the points, got {x:.6g} {unit}; check the row's time and position"))
    if fit.min_altitude[0] < MIN_ALTITUDE:
        x, t = fit.min_altitude
        raise ConfigError(key, value, message=(
            f"{key}: row {nearest_row(points, t)} (t = {t:.6g} s): expected a fitted altitude of at least "
            f"{MIN_ALTITUDE:g} m, got {x:.6g} m"))
    return {"points": points, "smoothing": smooth}


def track_start(raw_start, motion, start: StartPoint, earth: EarthSettings) -> StartPoint:
    """The start of a track (its fitted first point and initial track azimuth); a
    ConfigError when ``[start]`` also writes one of them. Other kinds: ``start`` unchanged."""
    if motion.kind != "track":
        return start
    from inslab.track.fit import fit_track

    for name in ("latitude", "longitude", "track", "altitude"):
        v = getattr(raw_start, name)
        if v is not None:
            raise ConfigError(f"start.{name}", v, message=(
                f'start.{name} = {v!r} is not used with motion.kind = "track" (the start point, track '
                f'and altitude are the track\'s first point and direction); remove it'))
    ell = earth_model(earth.model, earth.radius)
    fit = fit_track(motion.points, ell.a, ell.f, motion.smoothing)
    lat, lon, h = fit.start
    lon = (lon + math.pi) % (2.0 * math.pi) - math.pi
    return replace(start, latitude=lat, longitude=lon, track=fit.track, altitude=h)


def resolve_file(data, base: Path):
    """``data`` with a relative ``motion.file`` made relative to ``base`` (the scenario's folder)."""
    motion = data.get("motion") if isinstance(data, dict) else None
    f = motion.get("file") if isinstance(motion, dict) else None
    if isinstance(f, str) and not Path(f).is_absolute():
        data = {**data, "motion": {**motion, "file": str(base / f)}}
    return data
