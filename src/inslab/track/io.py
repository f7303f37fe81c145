"""Reading a recorded track: CSV, GPX and KML files (:func:`inslab.io.csv_rows` and ``xml.etree``).

Every reader returns a (n, 4) array of time [s] from the first point, latitude [rad], longitude
[rad] (unwrapped, no jump of 2 pi between neighbours) and altitude [m]. Every user mistake is a
:class:`inslab._exceptions.ConfigError` naming the key (``motion.file``) and, where there is one,
the row.

CSV: a header row naming the columns ``time``, ``latitude`` (or ``lat``), ``longitude`` (or
``lon``), ``altitude`` (or ``alt``, ``h``), each optionally with a unit in brackets or
parentheses, e.g. ``time [s], latitude [deg], longitude [deg], altitude [ft]``; without a unit
time is in s, angles in deg, altitude in m. Times are numbers or ISO 8601 date-times.
GPX: ``trkpt`` (or ``rtept``/``wpt``) with ``lat``/``lon`` attributes [deg], ``ele`` [m], ``time``.
KML: ``gx:Track`` with ``when`` and ``gx:coord`` (lon lat alt [deg, deg, m]).
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from inslab._exceptions import ConfigError
from inslab.io import csv_rows, header_cell
from inslab.units import parse_quantity

KEY = "motion.file"
#: the CSV columns, their accepted names and dimension; default units [time, lat, lon, alt]
_COLUMNS = (("time", ("time", "t"), "time", "s"),
            ("latitude", ("latitude", "lat"), "angle", "deg"),
            ("longitude", ("longitude", "lon", "lng"), "angle", "deg"),
            ("altitude", ("altitude", "alt", "h", "height", "ele", "elevation"), "length", "m"))


def _time_value(text: str, where: str, path) -> float | datetime:
    text = text.strip()
    try:
        return float(text)
    except ValueError:
        pass
    try:
        d = datetime.fromisoformat(text.replace("Z", "+00:00"))
    except ValueError:
        raise ConfigError(KEY, str(path), message=(
            f"{KEY} = {str(path)!r}: {where}: expected a time (a number or an ISO 8601 date-time), "
            f"got {text!r}")) from None
    return d if d.tzinfo else d.replace(tzinfo=timezone.utc)


def _seconds(values, path) -> np.ndarray:
    """Times (numbers or datetimes, not mixed) as seconds from the first one."""
    if all(isinstance(v, float) for v in values):
        t = np.array(values, dtype=float)
    elif all(isinstance(v, datetime) for v in values):
        t = np.array([(v - values[0]).total_seconds() for v in values])
    else:
        raise ConfigError(KEY, str(path), message=(
            f"{KEY} = {str(path)!r}: expected times that are all numbers or all ISO 8601 date-times"))
    return t - t[0]


def _scale(unit: str, dim: str, column: str, path) -> float:
    try:
        return parse_quantity(f"1 {unit}", dim, f"{KEY} column {column!r}")
    except ConfigError:
        raise ConfigError(KEY, str(path), message=(
            f"{KEY} = {str(path)!r}: the unit {unit!r} of the column {column!r} is not a unit of "
            f"{dim}")) from None


def read_csv(path: Path) -> np.ndarray:
    """The points of a CSV track (module docstring) as (n, 4) SI."""
    rows = csv_rows(path)
    if not rows:
        raise ConfigError(KEY, str(path), message=f"{KEY} = {str(path)!r}: the file has no header row")
    found = {}
    for j, cell in enumerate(rows[0]):
        cell = header_cell(cell)
        name = cell[0].lower() if cell else None
        for col, names, dim, unit in _COLUMNS:
            if name in names:
                found[col] = (j, dim, cell[1] or unit)
    missing = [c[0] for c in _COLUMNS if c[0] not in found]
    if missing:
        raise ConfigError(KEY, str(path), message=(
            f"{KEY} = {str(path)!r}: expected a header row naming the columns time, latitude, longitude, "
            f"altitude (units optional, e.g. 'altitude [ft]'), got {rows[0]!r}; missing {', '.join(missing)}"))
    scales = {c: _scale(u, d, c, path) for c, (j, d, u) in found.items()}
    times, data = [], []
    for i, row in enumerate(rows[1:], start=1):
        where = f"row {i} (line {i + 1} counting the header)"
        if len(row) < len(rows[0]):
            raise ConfigError(KEY, str(path), message=(
                f"{KEY} = {str(path)!r}: {where}: expected {len(rows[0])} values, got {len(row)}"))
        times.append(_time_value(row[found["time"][0]], where, path))
        vals = []
        for col in ("latitude", "longitude", "altitude"):
            try:
                vals.append(float(row[found[col][0]]) * scales[col])
            except ValueError:
                raise ConfigError(KEY, str(path), message=(
                    f"{KEY} = {str(path)!r}: {where}: expected a number for {col}, "
                    f"got {row[found[col][0]]!r}")) from None
        data.append(vals)
    t = _seconds(times, path) if times else np.zeros(0)
    if times and isinstance(times[0], float):
        t = t * scales["time"]
    return _assemble(t, np.array(data, dtype=float).reshape(-1, 3))


def _local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1]


def read_gpx(path: Path) -> np.ndarray:
    """The points of a GPX track (``trkpt``, else ``rtept``, else ``wpt``) as (n, 4) SI."""
    root = _parse_xml(path)
    for kind in ("trkpt", "rtept", "wpt"):
        pts = [e for e in root.iter() if _local(e.tag) == kind]
        if pts:
            break
    times, data = [], []
    for i, p in enumerate(pts):
        child = {_local(c.tag): (c.text or "") for c in p}
        where = f"point {i} (<{kind}> number {i + 1})"
        if "time" not in child:
            raise ConfigError(KEY, str(path), message=f"{KEY} = {str(path)!r}: {where} has no <time>")
        try:
            lat, lon = float(p.get("lat")), float(p.get("lon"))
            ele = float(child.get("ele", "0") or 0.0)
        except (TypeError, ValueError):
            raise ConfigError(KEY, str(path), message=(
                f"{KEY} = {str(path)!r}: {where}: expected numeric lat, lon attributes and <ele>")) from None
        times.append(_time_value(child["time"], where, path))
        data.append((math.radians(lat), math.radians(lon), ele))
    return _assemble(_seconds(times, path) if times else np.zeros(0), np.array(data).reshape(-1, 3))


def read_kml(path: Path) -> np.ndarray:
    """The points of a KML ``gx:Track`` (``when`` and ``gx:coord`` elements) as (n, 4) SI."""
    root = _parse_xml(path)
    whens = [e.text or "" for e in root.iter() if _local(e.tag) == "when"]
    coords = [e.text or "" for e in root.iter() if _local(e.tag) == "coord"]
    if len(whens) != len(coords):
        raise ConfigError(KEY, str(path), message=(
            f"{KEY} = {str(path)!r}: expected a gx:Track with as many <when> as <gx:coord> elements, "
            f"got {len(whens)} and {len(coords)} (a LineString has no times: use a gx:Track)"))
    times, data = [], []
    for i, (w, c) in enumerate(zip(whens, coords)):
        where = f"point {i} (<gx:coord> number {i + 1})"
        parts = c.split()
        try:
            lon, lat = float(parts[0]), float(parts[1])
            alt = float(parts[2]) if len(parts) > 2 else 0.0
        except (IndexError, ValueError):
            raise ConfigError(KEY, str(path), message=(
                f"{KEY} = {str(path)!r}: {where}: expected 'longitude latitude altitude', got {c!r}")) from None
        times.append(_time_value(w, where, path))
        data.append((math.radians(lat), math.radians(lon), alt))
    return _assemble(_seconds(times, path) if times else np.zeros(0), np.array(data).reshape(-1, 3))


def _parse_xml(path: Path):
    try:
        return ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise ConfigError(KEY, str(path), message=f"{KEY} = {str(path)!r}: not well-formed XML: {exc}") from None


def _assemble(t: np.ndarray, llh: np.ndarray) -> np.ndarray:
    """(n, 4) points of times [s] and (n, 3) latitude, longitude, altitude, the longitude unwrapped."""
    pts = np.column_stack([t, llh]) if len(t) else np.zeros((0, 4))
    if len(pts):
        pts[:, 2] = np.unwrap(pts[:, 2])
    return pts


#: readers by file suffix (a registry: a new format is one entry)
READERS = {".csv": read_csv, ".txt": read_csv, ".gpx": read_gpx, ".kml": read_kml}


def read_track(path) -> np.ndarray:
    """The points of a track file, chosen by its suffix (:data:`READERS`), as (n, 4) SI."""
    path = Path(path)
    reader = READERS.get(path.suffix.lower())
    if reader is None:
        raise ConfigError(KEY, str(path), f"a file ending in {', '.join(READERS)}", got=repr(path.suffix))
    try:
        return reader(path)
    except FileNotFoundError:
        raise ConfigError(KEY, str(path), message=f"{KEY} = {str(path)!r}: file not found") from None
    except IsADirectoryError:
        raise ConfigError(KEY, str(path), message=f"{KEY} = {str(path)!r}: a directory, not a file") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(KEY, str(path), message=f"{KEY} = {str(path)!r}: not UTF-8 text: {exc}") from None
    except OSError as exc:
        raise ConfigError(KEY, str(path), message=f"{KEY} = {str(path)!r}: cannot read: {exc.strerror or exc}") from None


def check_times(pts: np.ndarray, max_gap: float, key: str, value) -> None:
    """At least 4 points, times strictly increasing and no gap longer than ``max_gap`` [s];
    a ConfigError naming the first offending row (0-based, in file order) otherwise."""
    if len(pts) < 4:
        raise ConfigError(key, value, "a track of at least 4 points (a cubic spline needs them)",
                          got=f"{len(pts)} point(s)")
    dt = np.diff(pts[:, 0])
    bad = np.flatnonzero(dt <= 0.0)
    if bad.size:
        i = int(bad[0]) + 1
        raise ConfigError(key, value, message=(
            f"{key}: row {i}: expected times that increase strictly, got {pts[i, 0]:.6g} s after "
            f"{pts[i - 1, 0]:.6g} s (row {i - 1}), counted from the first point"))
    gap = np.flatnonzero(dt > max_gap)
    if gap.size:
        i = int(gap[0]) + 1
        raise ConfigError(key, value, message=(
            f"{key}: row {i}: expected no gap longer than motion.max_gap = {max_gap:g} s, got "
            f"{dt[i - 1]:.6g} s between rows {i - 1} and {i}; raise motion.max_gap or fill the gap"))
