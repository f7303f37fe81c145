"""A scenario out of the lab: SI back to the TOML's structure (:func:`scenario_to_raw`), TOML text
(:func:`to_toml`), and TOML text in (:func:`scenario_from_toml`). :mod:`inslab.lab.service`
re-exports it."""
from __future__ import annotations

import io as _stdio
import json
import math
import tomllib
from typing import Any

from inslab.errors import FACTORS
from inslab.lab.core import LabError, _json_type, load
from inslab.units import format_quantity

#: significant digits of the quantities written back from SI (relative error < 1e-12)
DIGITS = 13


def _q(x: float, unit: str) -> str:
    return format_quantity(x, unit, DIGITS)


def _time(x: float) -> str:
    """A time as written by a person: whole hours in h, whole minutes in min, else s."""
    for unit, size in (("h", 3600.0), ("min", 60.0)):
        if x >= size and abs(x / size - round(x / size)) < 1e-12:
            return _q(x, unit)
    return _q(x, "s")


def _flight_raw(m) -> dict:
    """The ``flight`` keys of a :class:`~inslab.scenario.Motion` (the taxi only when there is
    one, the landing altitude only when set, the cruise duration only for a straight cruise)."""
    units = {"taxi_speed": "m/s", "taxi_duration": None, "taxi_acceleration": "m/s^2", "takeoff_speed": "m/s",
             "takeoff_acceleration": "m/s^2", "climb_rate": "m/s", "cruise_altitude": "m", "cruise_speed": "m/s",
             "cruise_duration": None, "descent_rate": "m/s", "landing_speed": "m/s", "landing_deceleration": "m/s^2",
             "landing_altitude": "m"}
    out = {}
    for key, unit in units.items():
        v = getattr(m, key)
        if (key.startswith("taxi_") and not m.taxi_speed) or v is None or \
                (key == "cruise_duration" and (m.destination is not None or m.legs)):
            continue
        out[key] = _time(v) if unit is None else _q(v, unit)
    return out


def scenario_to_raw(sc) -> dict:
    """A :class:`~inslab.scenario.Scenario` in the TOML's structure (quantities as strings
    with units, 13 significant digits); :func:`inslab.load_scenario` reads it back."""
    run = {"duration": None if sc.run.duration is None else _time(sc.run.duration),
           "step": _time(sc.run.step), "output_interval": _time(sc.run.output_interval),
           "integrator": sc.run.integrator}
    run = {k: v for k, v in run.items() if v is not None}
    earth: dict = {"model": sc.earth.model}
    if sc.earth.model == "sphere":
        earth["radius"] = _q(sc.earth.radius, "m")
    earth["gravity"] = "normal" if sc.earth.gravity is None else _q(sc.earth.gravity, "m/s^2")
    st = sc.start
    start = {"latitude": _q(st.latitude, "deg"), "longitude": _q(st.longitude, "deg"),
             "track": _q(st.track, "deg"), "altitude": _q(st.altitude, "m")}
    m = sc.motion
    motion: dict = {"kind": m.kind}
    if m.kind in ("cruise", "route"):
        motion["speed"] = _q(m.speed, "m/s")
    if m.kind in ("route", "flight") and m.destination is not None:
        motion["to"] = {"latitude": _q(m.destination[0], "deg"), "longitude": _q(m.destination[1], "deg")}
    if m.kind == "legs":
        motion["initial_speed"] = _q(m.initial_speed, "m/s")
    if m.kind == "flight":
        motion.update(_flight_raw(m))
    if m.kind == "legs" or (m.kind == "flight" and m.legs):
        legs = []
        for leg in m.legs:
            d = {"duration": _time(leg.duration)}
            if leg.speed is not None:
                d["speed"] = _q(leg.speed, "m/s")
            if leg.turn:
                d["turn"] = _q(leg.turn, "deg")
            if leg.climb_rate:
                d["climb_rate"] = _q(leg.climb_rate, "m/s")
            legs.append(d)
        motion["legs"] = legs
    if m.kind == "track":  # the points as waypoints; the start is the track's own (docs/config.md)
        gap = max(b[0] - a[0] for a, b in zip(m.points, m.points[1:]))
        motion.update(waypoints=[[_q(t, "s"), _q(la, "deg"), _q(lo, "deg"), _q(h, "m")] for t, la, lo, h in m.points],
                      smoothing=m.smoothing, max_gap=_q(gap * (1.0 + 1e-9), "s"))
        start = {}
    errors = {}
    for key, info in FACTORS.items():
        v = getattr(sc.errors, key)
        unit = info.display_unit
        errors[key] = _q(v, unit) if info.size == 1 else [_q(x, unit) for x in v]
    cm = sc.model
    model: dict = {"earth": cm.earth}
    if cm.earth == "sphere":
        model["sphere_radius"] = "mean" if cm.sphere_radius is None else _q(cm.sphere_radius, "m")
    model.update({"coriolis": cm.coriolis, "gravity_projection": cm.gravity_projection,
                  "inverse_radii": cm.inverse_radii})
    raw = {"run": run, "earth": earth, "start": start, "motion": motion, "errors": errors, "model": model}
    if hasattr(cm, "platform"):
        model["platform"] = cm.platform
    if hasattr(sc, "system"):
        raw["system"] = {"kind": sc.system.kind}
    if getattr(sc, "alignment", None) is not None:
        raw["alignment"] = _alignment_raw(sc.alignment)
        for key in ("tilt", "azimuth"):   # the alignment sets them ([errors] may not hold them)
            raw["errors"].pop(key, None)
    return raw


def _alignment_raw(a) -> dict:
    """The ``[alignment]`` table of :func:`scenario_to_raw` (settings in SI -> quantities)."""
    from inslab.alignment.modes import STAGE_PARAMETERS

    out = {"mode": a.mode, "model": a.model, "step": _time(a.step), "output_interval": _time(a.output_interval),
           "initial_tilt": [_q(v, "arcmin") for v in a.initial_tilt], "initial_azimuth": _q(a.initial_azimuth, "arcmin"),
           "turn_error": _q(a.turn_error, "arcmin"), "drift_change": [_q(v, "deg/h") for v in a.drift_change],
           "compensate_drift": a.compensate_drift}
    if a.sway_amplitude:
        out["sway"] = {"amplitude": _q(a.sway_amplitude, "arcmin"), "period": _time(a.sway_period),
                       "lever": _q(a.sway_lever, "m")}
    if a.stages:
        out["stages"] = {name: {k: (_time(v) if STAGE_PARAMETERS[k] == "time" else v) for k, v in params}
                         for name, params in a.stages}
    return out


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise LabError(f"cannot write {v!r} in TOML")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)  # a TOML basic string
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_toml_key(k)} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise LabError(f"cannot write a {type(v).__name__} in TOML")


def _toml_key(k: str) -> str:
    k = str(k)
    return k if k and all(c.isalnum() or c in "_-" for c in k) and k.isascii() else json.dumps(k)


def to_toml(raw: dict) -> str:
    """The TOML text of a (valid) TOML-shaped scenario dict: one ``[section]`` per table,
    ``[[motion.legs]]`` for the legs."""
    buf = _stdio.StringIO()
    buf.write("# inslab scenario written by the interactive lab (inslab lab); keys: docs/config.md\n")
    for section, table in raw.items():
        if not isinstance(table, dict):
            buf.write(f"{_toml_key(section)} = {_toml_value(table)}\n")
            continue
        buf.write(f"\n[{_toml_key(section)}]\n")
        arrays = {}
        for key, v in table.items():
            if isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
                arrays[key] = v
                continue
            buf.write(f"{_toml_key(key)} = {_toml_value(v)}\n")
        for key, items in arrays.items():
            for item in items:
                buf.write(f"\n[[{_toml_key(section)}.{_toml_key(key)}]]\n")
                for k, x in item.items():
                    buf.write(f"{_toml_key(k)} = {_toml_value(x)}\n")
    return buf.getvalue()


def scenario_toml(raw: Any) -> str:
    """``POST /api/scenario/toml``: the scenario (validated first) as TOML text."""
    load(raw)
    return to_toml(raw)


def scenario_from_toml(text: Any) -> dict:
    """``POST /api/scenario/parse``: TOML text (an uploaded file's content) to the scenario dict
    (validated)."""
    if not isinstance(text, str):
        raise LabError(f"toml: expected a string with the TOML text, got {_json_type(text)}", key="toml")
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise LabError(f"invalid TOML: {exc}") from None
    load(raw)
    return raw


def default_raw() -> dict:
    """The built-in demo scenario as written in ``inslab/data/default.toml``."""
    from inslab.config import DEFAULT_SCENARIO_PATH

    with open(DEFAULT_SCENARIO_PATH, "rb") as fh:
        return tomllib.load(fh)
