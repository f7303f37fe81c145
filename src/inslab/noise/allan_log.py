"""Static sensor logs for ``inslab allan``: a time column and one column per axis (CSV or Parquet).

Header ``time [s], gx [deg/h], gy [deg/h], gz [deg/h]``: the unit of each column in square
brackets or parentheses (``gx (deg/h)``; :func:`inslab.io.header_cell`, as a track file's), or
one unit for every axis column by ``--units``. The unit says what the column holds
(:data:`COLUMN_KINDS`): a rate (``deg/h``, ``rad/s``; ``ug``, ``m/s^2``) or an increment
over the sample (``deg``, ``arcsec``; ``m/s``), which is divided by the sample interval.
Every problem is a :class:`~inslab._exceptions.ConfigError` naming the file and what is wrong
(exit code 2 in the CLI).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from inslab._exceptions import ConfigError
from inslab.io import csv_rows, header_cell

#: dimension of a column's unit (:data:`inslab.units.DIMENSIONS`) -> (sensor, what it holds)
COLUMN_KINDS = {
    "angular_rate": ("gyro", "rate"),
    "angle": ("gyro", "increment"),
    "acceleration": ("accel", "rate"),
    "speed": ("accel", "increment"),
}
#: SI unit of the rate of each sensor, and its display unit in the outputs
SENSOR_UNITS = {"gyro": ("rad/s", "deg/h"), "accel": ("m/s^2", "ug")}
#: the fewest samples a log may have (16 octave clusters at the first averaging time)
MIN_SAMPLES = 64
#: the largest departure of a sample interval from the median one [relative]
UNIFORM_RTOL = 0.01
_TIME_NAMES = ("t", "time", "timestamp")


@dataclass
class StaticLog:
    """A static log in SI: tau0 the sample interval [s]; names of the axis columns; rates
    (n, axes) [rad/s or m/s^2]; sensor "gyro" or "accel"; units as written, per column."""

    tau0: float
    names: list
    rates: np.ndarray
    sensor: str
    units: list


def _fail(path, text: str) -> ConfigError:
    return ConfigError(None, message=f"{path}: {text}")


def _column_unit(path, column: str, unit: str) -> tuple[str, str, float]:
    """(sensor, kind, SI factor) of an axis column's unit."""
    from inslab.units import parse_quantity

    for dim, (sensor, kind) in COLUMN_KINDS.items():
        try:
            return sensor, kind, parse_quantity(f"1 {unit}", dim, column)
        except ConfigError:
            continue
    raise _fail(path, f'column "{column}": unknown unit "{unit}"; expected an angular rate (deg/h, rad/s), '
                      "an angle increment (deg, arcsec, rad), an acceleration (ug, m/s^2) or a velocity "
                      "increment (m/s)")


def _table(path: Path):
    """(header, columns as float arrays) of a CSV or Parquet file."""
    suffix = path.suffix.lower()
    if suffix == ".parquet":
        import pyarrow.parquet as pq

        try:
            t = pq.read_table(path)
        except OSError:
            raise
        except Exception as exc:
            raise _fail(path, f"not a readable Parquet file ({exc})") from None
        header = list(t.column_names)
        cols = []
        for name in header:
            try:
                cols.append(np.asarray(t.column(name).to_numpy(zero_copy_only=False), dtype=float))
            except (TypeError, ValueError):
                raise _fail(path, f'column "{name}" is not numeric') from None
        return header, cols
    if suffix not in (".csv", ".txt"):
        raise _fail(path, f'unknown file type "{suffix}"; expected .csv or .parquet')
    rows = csv_rows(path)
    if not rows:
        raise _fail(path, "empty file; expected a header line and rows of numbers")
    header = [h.strip() for h in rows[0]]
    data = np.empty((len(rows) - 1, len(header)))
    for i, r in enumerate(rows[1:], start=2):
        if len(r) != len(header):
            raise _fail(path, f"line {i} has {len(r)} fields, the header {len(header)}")
        try:
            data[i - 2] = [float(x) for x in r]
        except ValueError:
            raise _fail(path, f"line {i}: a field that is not a number ({','.join(r)[:60]})") from None
    return header, list(data.T)


def read_log(path, units: str | None = None, time_column: str | None = None) -> StaticLog:
    """Read a static log (module docstring); ``units`` the unit of every axis column (when the
    header has none), ``time_column`` the time column's name (default: t, time or timestamp)."""
    path = Path(path)
    if not path.is_file():
        raise _fail(path, "no such file")
    header, cols = _table(path)
    parsed = [header_cell(h) for h in header]
    names = [c[0] if c else h for c, h in zip(parsed, header)]
    hunits = [c[1] if c else None for c in parsed]
    want = (time_column,) if time_column else _TIME_NAMES
    it = next((i for i, n in enumerate(names) if n.lower() in want), None)
    if it is None:
        raise _fail(path, f"no time column; expected one named {' or '.join(want)} (header: {', '.join(header)})")
    axes = [i for i in range(len(names)) if i != it]
    if not axes:
        raise _fail(path, "no sensor columns; expected a time column and one column per axis")
    from inslab.units import parse_quantity

    t_scale = parse_quantity(f"1 {hunits[it]}", "time", names[it]) if hunits[it] else 1.0
    t = cols[it] * t_scale
    n = t.size
    if n < MIN_SAMPLES:
        raise _fail(path, f"too short: {n} samples; expected at least {MIN_SAMPLES}")
    for i in [it] + axes:
        bad = np.flatnonzero(~np.isfinite(cols[i]))
        if bad.size:
            raise _fail(path, f'column "{header[i]}", row {bad[0] + 1}: not a finite number')
    dt = np.diff(t)
    if np.any(dt <= 0):
        k = int(np.flatnonzero(dt <= 0)[0])
        raise _fail(path, f"time is not increasing at row {k + 2} ({t[k + 1]:g} s after {t[k]:g} s)")
    tau0 = float(np.median(dt))
    off = np.abs(dt - tau0) > UNIFORM_RTOL * tau0
    if np.any(off):
        k = int(np.flatnonzero(off)[0])
        raise _fail(path, f"not uniformly sampled: the interval before row {k + 2} is {dt[k]:g} s, the median "
                          f"{tau0:g} s (a gap or a jitter above {UNIFORM_RTOL:.0%}); expected a uniform log")
    sensors, rates, written = set(), [], []
    for i in axes:
        unit = hunits[i] or units
        if not unit:
            raise _fail(path, f'column "{header[i]}" has no unit; write it in the header (e.g. "{names[i]} '
                              '[deg/h]") or give --units')
        sensor, kind, factor = _column_unit(path, header[i], unit)
        sensors.add(sensor)
        rates.append(cols[i] * factor / (tau0 if kind == "increment" else 1.0))
        written.append(unit)
    if len(sensors) > 1:
        raise _fail(path, "gyro and accelerometer columns in one log; expected one sensor kind per file")
    return StaticLog(tau0, [names[i] for i in axes], np.stack(rates, axis=1), sensors.pop(), written)
