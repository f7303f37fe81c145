"""Scenario configuration: a TOML file (or a dict of the same shape) to a :class:`Scenario`.

The structure (sections, keys, tables and lists) is checked by pydantic models with
``extra="forbid"``; the quantities are then read with pint (:mod:`inslab.units`) into SI
floats. Every problem is reported as one :class:`ConfigError` naming the dotted key, the value
as written and what was expected, e.g.::

    errors.accel_bias[1] = "5 m": expected an acceleration (e.g. "100 ug", "1e-4 g",
    "0.001 m/s^2"), got a length

``docs/config.md`` documents every key.
"""
from __future__ import annotations

import difflib
import math
import os
import tomllib
import typing
from pathlib import Path
from typing import Any, Optional

from pydantic import BaseModel, ConfigDict, StrictBool, StrictStr, ValidationError, create_model

from inslab._exceptions import MISSING, ConfigError, show_value
from inslab.earth import ELLIPSOIDS, earth_model
from inslab.errors import FACTORS, ErrorFactors
from inslab.scenario import (
    AlignmentSettings,
    AttitudeOutput,
    ComputerModel,
    EarthSettings,
    Leg,
    Motion,
    NoiseSettings,
    RunSettings,
    Scenario,
    StartPoint,
    SystemSettings,
)
from inslab.units import expected_text, parse_any, parse_quantity

__all__ = [
    "ConfigError",
    "load_scenario",
    "load_default",
    "DEFAULT_SCENARIO_PATH",
    "EARTH_MODELS",
    "MOTION_KINDS",
    "INVERSE_RADII",
    "COMPUTER_EARTHS",
    "integrator_names",
    "load_attitude_sigmas",
]

#: the built-in demo scenario shipped with the package
DEFAULT_SCENARIO_PATH = Path(__file__).with_name("data") / "default.toml"

#: accepted ``[earth] model`` names
EARTH_MODELS = (*ELLIPSOIDS, "sphere")
#: accepted ``[motion] kind`` names
MOTION_KINDS = ("parked", "cruise", "route", "legs", "flight")
#: kinds whose run lasts, without ``run.duration``, until the motion ends (arrival, landing)
_UNTIL_ARRIVAL = ("route", "flight")
#: accepted ``[model] inverse_radii`` names
INVERSE_RADII = ("exact", "first_order")
#: accepted ``[model] earth`` names
COMPUTER_EARTHS = ("same", "sphere")
#: accepted ``[model] platform`` names (inslab.mechanization.contract.PLATFORM_MODELS)
PLATFORM_MODELS = ("small_angle", "exact")
#: ``[system] kind`` names while inslab.mechanization.systems cannot be imported
_FALLBACK_SYSTEMS = ("orthodromic", "geographic")

#: a route destination closer than this to the start is an error [m]
MIN_ROUTE_DISTANCE = 1.0
#: a route longer than this fraction of the half meridian is (near-)antipodal: an error
MAX_ROUTE_FRACTION = 0.999
#: relative tolerance of "output interval is a whole multiple of the step"
MULTIPLE_RTOL = 1e-9
#: physical bounds (docs/robustness.md): altitude of the vehicle [m] -- from below the
#: deepest ocean floor (10.9 km, Challenger Deep) to the 100 km Karman line, above which
#: nothing flies on wings and the near-surface gravity model (free-air term linear in h)
#: is no longer the right one
MIN_ALTITUDE = -12.0e3
MAX_ALTITUDE = 100.0e3
#: largest along-track or lateral (turn) acceleration of a leg [m/s^2]: 10 g_n, beyond the
#: sustained load of any crewed vehicle (about 9 g) and the range of navigation-grade
#: accelerometers
MAX_ACCELERATION = 10.0 * 9.80665
#: a sphere standing for the Earth (earth.radius, model.sphere_radius) and a constant
#: gravity (earth.gravity) must be within 10 % of the Earth's: mean radius 6371.0 km (IUGG),
#: normal gravity 9.780-9.832 m/s^2 (WGS-84 equator-pole) -- the model's Schuler tuning and
#: error equations assume an Earth-sized body
EARTH_RADIUS_RANGE = (0.9 * 6371.0e3, 1.1 * 6371.0e3)
GRAVITY_RANGE = (0.9 * 9.780, 1.1 * 9.832)
#: latitudes up to this much past +-90 deg (rounding of the unit conversion) are clamped [rad]
_LAT_SLACK = 1e-12

_FALLBACK_INTEGRATORS = ("rectangle", "heun", "rk4")


def integrator_names() -> tuple[str, ...]:
    """Names accepted for ``[run] integrator``.

    Returns
    -------
    tuple of str
        The keys of :data:`inslab.mechanization.schemes.METHODS`, or ``("rectangle",
        "heun", "rk4")`` while that module does not exist.
    """
    try:
        from inslab.mechanization.schemes import METHODS
    except ModuleNotFoundError as exc:
        if exc.name not in ("inslab.mechanization", "inslab.mechanization.schemes"):
            raise
        return _FALLBACK_INTEGRATORS
    return tuple(METHODS)


def system_names() -> tuple[str, ...]:
    """Names accepted for ``[system] kind``: the keys of
    :data:`inslab.mechanization.systems.SYSTEMS`."""
    try:
        from inslab.mechanization.systems import SYSTEMS
    except ModuleNotFoundError as exc:
        if not (exc.name or "").startswith("inslab.mechanization"):
            raise
        return _FALLBACK_SYSTEMS
    return tuple(SYSTEMS)


# --------------------------------------------------------------------------------------------
# structure: pydantic models of the raw (unit-bearing) input
# --------------------------------------------------------------------------------------------
class _Section(BaseModel):
    """Base of the raw-input models: unknown keys are errors, quantities stay as written."""

    model_config = ConfigDict(extra="forbid", frozen=True, protected_namespaces=())


class _RunIn(_Section):
    duration: Any = None
    step: Any = None
    output_interval: Any = None
    integrator: Optional[StrictStr] = None


class _EarthIn(_Section):
    model: Optional[StrictStr] = None
    radius: Any = None
    gravity: Any = None


class _StartIn(_Section):
    latitude: Any = None
    longitude: Any = None
    track: Any = None
    altitude: Any = None


class _PointIn(_Section):
    latitude: Any
    longitude: Any


class _LegIn(_Section):
    duration: Any
    speed: Any = None
    turn: Any = None
    climb_rate: Any = None


class _MotionIn(_Section):
    kind: Optional[StrictStr] = None
    speed: Any = None
    to: Optional[_PointIn] = None
    initial_speed: Any = None
    legs: Optional[list[_LegIn]] = None
    taxi_speed: Any = None
    taxi_duration: Any = None
    taxi_acceleration: Any = None
    takeoff_speed: Any = None
    takeoff_acceleration: Any = None
    climb_rate: Any = None
    cruise_altitude: Any = None
    cruise_speed: Any = None
    cruise_duration: Any = None
    descent_rate: Any = None
    landing_speed: Any = None
    landing_deceleration: Any = None
    landing_altitude: Any = None


_ErrorsIn = create_model(
    "_ErrorsIn", __base__=_Section, **{key: (Any, None) for key in FACTORS}
)


class _ModelIn(_Section):
    earth: Optional[StrictStr] = None
    sphere_radius: Any = None
    coriolis: Optional[StrictBool | StrictStr] = None
    gravity_projection: Optional[StrictBool] = None
    inverse_radii: Optional[StrictStr] = None
    platform: Optional[StrictStr] = None


class _SystemIn(_Section):
    kind: Optional[StrictStr] = None


class _NoiseIn(_Section):
    gyro_arw: Any = None
    gyro_bias_instability: Any = None
    gyro_correlation_time: Any = None
    gyro_rrw: Any = None
    accel_vrw: Any = None
    accel_bias_instability: Any = None
    accel_correlation_time: Any = None
    seed: Optional[int] = None


class _SwayIn(_Section):
    amplitude: Any = None
    period: Any = None
    lever: Any = None


class _AlignmentIn(_Section):
    mode: Optional[StrictStr] = None
    model: Optional[StrictStr] = None
    step: Any = None
    output_interval: Any = None
    initial_tilt: Any = None
    initial_azimuth: Any = None
    turn_error: Any = None
    drift_change: Any = None
    compensate_drift: Optional[StrictBool] = None
    sway: Optional[_SwayIn] = None
    stages: Optional[dict[str, Any]] = None


class _AttitudeIn(_Section):
    roll_pickoff: Any = None
    pitch_pickoff: Any = None
    heading_pickoff: Any = None


class _ScenarioIn(_Section):
    run: _RunIn = _RunIn()
    earth: _EarthIn = _EarthIn()
    start: _StartIn = _StartIn()
    motion: _MotionIn = _MotionIn()
    errors: _ErrorsIn = _ErrorsIn()
    model: _ModelIn = _ModelIn()
    noise: _NoiseIn = _NoiseIn()
    system: _SystemIn = _SystemIn()
    alignment: Optional[_AlignmentIn] = None
    attitude: _AttitudeIn = _AttitudeIn()


# --------------------------------------------------------------------------------------------
# pydantic errors -> ConfigError
# --------------------------------------------------------------------------------------------
def _dotted(loc) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else str(part)
    return out


def _model_of(annotation):
    """The pydantic model inside ``Optional[list[M]]``-like annotations, else None."""
    while True:
        if isinstance(annotation, type) and issubclass(annotation, BaseModel):
            return annotation
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        if not args:
            return None
        annotation = args[0]


def _parent_model(loc):
    cls = _ScenarioIn
    for part in loc:
        if isinstance(part, int):
            continue
        field = cls.model_fields.get(part) if cls is not None else None
        cls = _model_of(field.annotation) if field is not None else None
        if cls is None:
            return None
    return cls


def _suggest(name: str, choices) -> str:
    choices = list(choices)
    close = difflib.get_close_matches(str(name), choices, n=1, cutoff=0.6)
    return close[0] if close else ""


_TYPE_NOUNS = {str: "a string", int: "an integer", float: "a number", bool: "a boolean",
               list: "a list", tuple: "a list", dict: "a table"}


def _type_noun(value) -> str:
    return _TYPE_NOUNS.get(type(value), f"a {type(value).__name__}")


def _translate(exc: ValidationError) -> ConfigError:
    """One problem of a pydantic :class:`ValidationError` as a :class:`ConfigError`.

    Unknown keys are reported first (their message suggests the intended name, which also
    explains a "missing" error for the same table).
    """
    errors = exc.errors()
    err = next((e for e in errors if e["type"] == "extra_forbidden"), errors[0])
    loc = tuple(err["loc"])
    key = _dotted(loc)
    value = err.get("input", MISSING)
    kind = err["type"]
    if kind == "extra_forbidden":
        parent = _parent_model(loc[:-1])
        valid = list(parent.model_fields) if parent is not None else []
        prefix = _dotted(loc[:-1])
        what = "key" if prefix else "section"
        best = _suggest(loc[-1], valid)
        if best:
            hint = f'; did you mean "{prefix + "." + best if prefix else best}"?'
        elif valid:
            where = f"keys of {prefix}" if prefix else "sections"
            hint = f"; valid {where}: " + ", ".join(valid)
        else:
            hint = ""
        return ConfigError(key, value, f"a known {what}", message=f'unknown {what} "{key}"{hint}')
    if kind == "missing":
        return ConfigError(key, expected="a value", message=f'missing required key "{key}"')
    if kind in ("model_type", "model_attributes_type", "dict_type"):
        return ConfigError(key, value, "a table (a TOML section or an inline { ... } table)",
                           got=_type_noun(value))
    if kind == "list_type":
        return ConfigError(key, value, "a list of tables ([[" + key + "]] sections)",
                           got=_type_noun(value))
    if kind == "string_type":
        return ConfigError(key, value, "a string", got=_type_noun(value))
    if kind == "bool_type":
        return ConfigError(key, value, "true or false", got=_type_noun(value))
    return ConfigError(key, value, err.get("msg", "a valid value"))


# --------------------------------------------------------------------------------------------
# quantities and names
# --------------------------------------------------------------------------------------------
def _wrap_pi(x: float) -> float:
    """Wrap an angle to (-pi, pi] [rad] (values already in range are returned unchanged)."""
    y = math.remainder(x, 2.0 * math.pi)
    return math.pi if y == -math.pi else y


def _name(value: str, key: str, choices) -> str:
    """Match a name case-insensitively against ``choices``; return the canonical spelling."""
    for c in choices:
        if value.strip().lower() == str(c).lower():
            return c
    best = _suggest(value, choices)
    hint = f'; did you mean "{best}"?' if best else ""
    raise ConfigError(key, value, "one of " + ", ".join(f'"{c}"' for c in choices), hint=hint)


def _positive(value, dimension: str, key: str, *, allow_zero: bool = False) -> float:
    x = parse_quantity(value, dimension, key)
    if x < 0 or (x == 0 and not allow_zero):
        need = "non-negative" if allow_zero else "positive"
        noun = expected_text(dimension).split(" ", 1)[1]
        raise ConfigError(key, value, f"a {need} {noun}",
                          got="a negative value" if x < 0 else "zero")
    return x


def _latitude(value, key: str) -> float:
    lat = parse_quantity(value, "angle", key)
    if abs(lat) > math.pi / 2 + _LAT_SLACK:
        raise ConfigError(key, value, "a latitude between -90 deg and 90 deg",
                          got=f"{math.degrees(lat):.10g} deg")
    return max(-math.pi / 2, min(math.pi / 2, lat))


def _orbital_velocity(earth: EarthSettings) -> float:
    """sqrt(GM / a) of the true Earth [m/s] (7.9 km/s for WGS-84)."""
    ell = earth_model(earth.model, earth.radius)
    return math.sqrt(ell.gm / ell.a)


def _speed(value, key: str, earth: EarthSettings, *, allow_zero: bool = False) -> float:
    """A non-negative (or positive) speed below the orbital velocity [m/s]."""
    x = _positive(value, "speed", key, allow_zero=allow_zero)
    v_orb = _orbital_velocity(earth)
    if x >= v_orb:
        raise ConfigError(key, value, f"a speed below the orbital velocity sqrt(GM/a) = "
                                      f"{v_orb:.1f} m/s (above it no vehicle follows the Earth's "
                                      f"surface)", got=f"{x:.6g} m/s")
    return x


def _in_range(x: float, key: str, value, bounds, unit: str, what: str) -> float:
    lo, hi = bounds
    if not lo <= x <= hi:
        raise ConfigError(key, value, f"{what} between {lo:.6g} {unit} and {hi:.6g} {unit} "
                                      f"(within 10 % of the Earth's)", got=f"{x:.6g} {unit}")
    return x


def _altitude(value, key: str) -> float:
    h = parse_quantity(value, "length", key)
    _check_altitude(h, key, value)
    return h


def _check_altitude(h: float, key: str, value, what: str = "") -> None:
    if not MIN_ALTITUDE <= h <= MAX_ALTITUDE:
        raise ConfigError(key, value, f"an altitude between {MIN_ALTITUDE / 1e3:g} km (below the "
                                      f"deepest ocean floor) and {MAX_ALTITUDE / 1e3:g} km (the "
                                      f"Karman line){what}", got=f"{h:.6g} m")


def _unused(value, key: str, reason: str):
    if value is not None:
        raise ConfigError(key, value, f"no {key} {reason}", message=(
            f"{key} = {show_value(value)} is not used {reason}; remove it"))


# --------------------------------------------------------------------------------------------
# sections
# --------------------------------------------------------------------------------------------
def _build_run(r: _RunIn, kind: str) -> RunSettings:
    kw: dict[str, Any] = {}
    d = RunSettings()
    if r.step is not None:
        kw["step"] = _positive(r.step, "time", "run.step")
    step = kw.get("step", d.step)
    if r.duration is not None:
        duration = _positive(r.duration, "time", "run.duration")
        if duration < step * (1.0 - MULTIPLE_RTOL):
            raise ConfigError("run.duration", r.duration,
                              f"at least one step (run.step = {step:g} s)",
                              got=f"{duration:g} s")
        kw["duration"] = duration
    elif kind in _UNTIL_ARRIVAL:
        kw["duration"] = None
    if r.output_interval is not None:
        kw["output_interval"] = _positive(r.output_interval, "time", "run.output_interval")
    out = kw.get("output_interval", d.output_interval)
    n = round(out / step)
    if n < 1 or abs(out - n * step) > MULTIPLE_RTOL * out:
        key = "run.output_interval" if r.output_interval is not None else "run.step"
        value = r.output_interval if r.output_interval is not None else r.step
        raise ConfigError(key, value, "an output interval that is a whole multiple of the step",
                          message=(
            f"{key} = {show_value(value)}: expected the output interval ({out:g} s) to be a whole "
            f"multiple of the step ({step:g} s)"))
    if r.integrator is not None:
        kw["integrator"] = _name(r.integrator, "run.integrator", integrator_names())
    return RunSettings(**kw)


def _build_earth(e: _EarthIn) -> EarthSettings:
    kw: dict[str, Any] = {}
    model = _name(e.model, "earth.model", EARTH_MODELS) if e.model is not None else "WGS84"
    kw["model"] = model
    if e.radius is not None:
        if model != "sphere":
            _unused(e.radius, "earth.radius", f'with earth.model = "{model}" (only with "sphere")')
        kw["radius"] = _in_range(_positive(e.radius, "length", "earth.radius") / 1e3, "earth.radius",
                                 e.radius, [b / 1e3 for b in EARTH_RADIUS_RANGE], "km", "a radius") * 1e3
    if e.gravity is not None:
        if isinstance(e.gravity, str) and e.gravity.strip().lower() == "normal":
            kw["gravity"] = None
        else:
            try:
                kw["gravity"] = _positive(e.gravity, "acceleration", "earth.gravity")
                _in_range(kw["gravity"], "earth.gravity", e.gravity, GRAVITY_RANGE, "m/s^2",
                          "a gravity")
            except ConfigError as err:
                if "within 10 %" in err.expected:
                    raise
                raise ConfigError("earth.gravity", e.gravity,
                                  '"normal" or ' + err.expected.replace("an acceleration",
                                                                        "a positive acceleration",
                                                                        1),
                                  got=err.got) from None
    return EarthSettings(**kw)


def _build_start(s: _StartIn) -> StartPoint:
    kw: dict[str, Any] = {}
    if s.latitude is not None:
        kw["latitude"] = _latitude(s.latitude, "start.latitude")
    if s.longitude is not None:
        kw["longitude"] = _wrap_pi(parse_quantity(s.longitude, "angle", "start.longitude"))
    if s.track is not None:
        kw["track"] = _wrap_pi(parse_quantity(s.track, "angle", "start.track"))
    if s.altitude is not None:
        kw["altitude"] = _altitude(s.altitude, "start.altitude")
    return StartPoint(**kw)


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
    if kind == "flight":
        kw.update(_read_flight(m, earth))
        motion = Motion(**kw)
        _check_flight(m, motion, start, earth)
        return motion
    for name in _FLIGHT_KEYS:
        _unused(getattr(m, name), f"motion.{name}", why + ' (only with "flight")')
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


def _position_component(value, key: str, index: int, start: StartPoint,
                        earth: EarthSettings) -> float:
    x, dim = parse_any(value, key, ("angle", "length"))
    if dim == "angle":
        return x
    ell = earth_model(earth.model, earth.radius)
    lat, h = start.latitude, start.altitude
    if index == 0:
        return x / (float(ell.meridian_radius(lat)) + h)
    cos_lat = math.cos(lat)
    if abs(cos_lat) < 1e-12:
        raise ConfigError(key, value, "an angle (a longitude error given as a length needs a "
                                      "start point off the pole)", got="a length")
    return x / ((float(ell.prime_vertical_radius(lat)) + h) * cos_lat)


def _build_errors(e, start: StartPoint, earth: EarthSettings) -> ErrorFactors:
    kw: dict[str, Any] = {}
    for key, info in FACTORS.items():
        raw = getattr(e, key)
        if raw is None:
            continue
        dotted = f"errors.{key}"
        dims = ("angle", "length") if info.dimension == "angle_or_length" else (info.dimension,)
        noun = " or ".join(expected_text(d).split(" (", 1)[0] for d in dims)
        if info.size == 1:
            if isinstance(raw, (list, tuple)):
                raise ConfigError(dotted, list(raw), f"a single value: {noun}",
                                  got=f"a list of {len(raw)}")
            kw[key] = parse_quantity(raw, info.dimension, dotted)
            continue
        if not isinstance(raw, (list, tuple)):
            raise ConfigError(dotted, raw, f"a list of exactly {info.size} values", message=(
                f"{dotted} = {show_value(raw)}: expected a list of exactly {info.size} values "
                f"({noun}, one per axis), e.g. [{', '.join([show_value(raw)] * info.size)}]"))
        if len(raw) != info.size:
            raise ConfigError(dotted, list(raw),
                              f"a list of exactly {info.size} values ({noun})",
                              got=f"{len(raw)} value{'s' if len(raw) != 1 else ''}")
        vals = []
        for i, item in enumerate(raw):
            k = f"{dotted}[{i}]"
            if info.dimension == "angle_or_length":
                vals.append(_position_component(item, k, i, start, earth))
            else:
                vals.append(parse_quantity(item, info.dimension, k))
        kw[key] = tuple(vals)
    return ErrorFactors(**kw)


def _build_model(m: _ModelIn) -> ComputerModel:
    kw: dict[str, Any] = {}
    earth = _name(m.earth, "model.earth", COMPUTER_EARTHS) if m.earth is not None else "same"
    kw["earth"] = earth
    if m.sphere_radius is not None:
        if earth != "sphere":
            _unused(m.sphere_radius, "model.sphere_radius",
                    f'with model.earth = "{earth}" (only with "sphere")')
        if isinstance(m.sphere_radius, str) and m.sphere_radius.strip().lower() == "mean":
            kw["sphere_radius"] = None
        else:
            try:
                kw["sphere_radius"] = _positive(m.sphere_radius, "length", "model.sphere_radius")
                _in_range(kw["sphere_radius"] / 1e3, "model.sphere_radius", m.sphere_radius,
                          [b / 1e3 for b in EARTH_RADIUS_RANGE], "km", "a radius")
            except ConfigError as err:
                if "within 10 %" in err.expected:
                    raise
                raise ConfigError("model.sphere_radius", m.sphere_radius,
                                  '"mean" or a positive ' + err.expected.split(" ", 1)[1],
                                  got=err.got) from None
    if m.coriolis is not None:
        if isinstance(m.coriolis, str):
            if m.coriolis.strip().lower() != "transport_only":
                raise ConfigError("model.coriolis", m.coriolis,
                                  'true, false or "transport_only" (omit only the Coriolis part 2U x v)')
            kw["coriolis"] = "transport_only"
        else:
            kw["coriolis"] = m.coriolis
    if m.gravity_projection is not None:
        kw["gravity_projection"] = m.gravity_projection
    if m.inverse_radii is not None:
        kw["inverse_radii"] = _name(m.inverse_radii, "model.inverse_radii", INVERSE_RADII)
    if m.platform is not None:
        kw["platform"] = _name(m.platform, "model.platform", PLATFORM_MODELS)
    return ComputerModel(**kw)


#: the ``[noise]`` keys: (per-axis count, kind, SI unit, examples); kinds other than the
#: random-walk densities are :data:`inslab.units.DIMENSIONS` names
NOISE_KEYS = {
    "gyro_arw": (3, "angle_random_walk", "radian / second ** 0.5", '"0.002 deg/h**0.5", "0.1 deg/h/Hz**0.5"'),
    "gyro_bias_instability": (3, "angular_rate", None, None),
    "gyro_correlation_time": (3, "time", None, None),
    "gyro_rrw": (3, "rate_random_walk", "radian / second ** 1.5", '"0.001 deg/h**1.5", "0.01 deg/h/h**0.5"'),
    "accel_vrw": (2, "velocity_random_walk", "meter / second ** 1.5", '"20 ug/Hz**0.5", "0.01 m/s/h**0.5"'),
    "accel_bias_instability": (2, "acceleration", None, None),
    "accel_correlation_time": (2, "time", None, None),
}
_NOISE_NOUNS = {"angle_random_walk": "an angle random walk", "rate_random_walk": "a rate random walk",
                "velocity_random_walk": "a velocity random walk"}


def _density(value, kind: str, si_unit: str, examples: str, key: str) -> float:
    """A random-walk density (``"0.002 deg/h**0.5"``, ``"20 ug/Hz**0.5"``) in SI; gyro
    densities must carry an angle unit, and a mass in an accelerometer density means g_n."""
    import pint

    from inslab.earth import STANDARD_GRAVITY
    from inslab.units import _parse_text, ureg

    expected = f"a non-negative {_NOISE_NOUNS[kind].split(' ', 1)[1]} (e.g. {examples})"
    if isinstance(value, bool) or not isinstance(value, str):
        raise ConfigError(key, value, expected + " written as a string", got=_type_noun(value))
    q = _parse_text(value, key, "ratio")
    if not isinstance(q, ureg.Quantity):
        raise ConfigError(key, value, expected, got="a number without units (add the unit)")
    base = q.to_base_units()
    angle = dict(base.unit_items()).get("radian", 0)
    if kind != "velocity_random_walk" and angle != 1:
        raise ConfigError(key, value, expected, got="a value without an angle unit (write e.g. deg/h**0.5)")
    if kind == "velocity_random_walk" and base.dimensionality.get("[mass]", 0) == 1:
        q = q / ureg.gram * (STANDARD_GRAVITY * ureg.meter / ureg.second ** 2)
    try:
        x = float(q.to(si_unit).magnitude)
    except pint.DimensionalityError:
        raise ConfigError(key, value, expected, got=f"a quantity of dimension {base.dimensionality}") from None
    if not math.isfinite(x) or x < 0:
        raise ConfigError(key, value, expected, got="a negative value" if x < 0 else f"{x}")
    return x


def _build_noise(n: _NoiseIn) -> NoiseSettings:
    """``[noise]``: each key a single value (every axis) or a list of one value per axis."""
    kw: dict[str, Any] = {}
    for key, (size, kind, si_unit, examples) in NOISE_KEYS.items():
        raw = getattr(n, key)
        if raw is None:
            continue
        dotted = f"noise.{key}"
        if isinstance(raw, (list, tuple)):
            if len(raw) != size:
                raise ConfigError(dotted, list(raw), f"one value for every axis or a list of exactly {size}",
                                  got=f"{len(raw)} value{'s' if len(raw) != 1 else ''}")
            items = [(f"{dotted}[{i}]", v) for i, v in enumerate(raw)]
        else:
            items = [(dotted, raw)] * size
        vals = []
        for k, v in items:
            if si_unit is not None:
                vals.append(_density(v, kind, si_unit, examples, k))
            else:
                vals.append(_positive(v, kind, k, allow_zero=kind != "time"))
        kw[key] = tuple(vals)
    if n.seed is not None:
        if n.seed < 0:
            raise ConfigError("noise.seed", n.seed, "a non-negative integer", got="a negative integer")
        kw["seed"] = n.seed
    return NoiseSettings(**kw)


def _quantity_list(raw, key: str, n: int, dimension: str) -> tuple:
    if not isinstance(raw, (list, tuple)) or len(raw) != n:
        raise ConfigError(key, raw, f"a list of exactly {n} values ({expected_text(dimension)})",
                          got=(f"{len(raw)} values" if isinstance(raw, (list, tuple)) else None))
    return tuple(parse_quantity(v, dimension, f"{key}[{i}]") for i, v in enumerate(raw))


def _build_alignment(a: _AlignmentIn, start: StartPoint, errors_in) -> AlignmentSettings:
    """``[alignment]`` (docs/config.md): the mode, its stage overrides and the misalignment
    before alignment."""
    from inslab.alignment.modes import MAX_GYROCOMPASS_LATITUDE, MODELS, MODES, STAGE_PARAMETERS, resolve_mode

    for key in ("tilt", "azimuth"):
        if getattr(errors_in, key) is not None:
            raise ConfigError(f"errors.{key}", getattr(errors_in, key), "no initial platform angle with [alignment]",
                              message=(f"errors.{key} = {show_value(getattr(errors_in, key))}: with an [alignment] "
                                       "table the navigation starts from the alignment's end state; give the "
                                       f"misalignment before alignment as alignment.initial_{key}"))
    kw: dict[str, Any] = {}
    d = AlignmentSettings()
    mode = _name(a.mode, "alignment.mode", tuple(MODES)) if a.mode is not None else d.mode
    kw["mode"] = mode
    if a.model is not None:
        kw["model"] = _name(a.model, "alignment.model", MODELS)
    if a.step is not None:
        kw["step"] = _positive(a.step, "time", "alignment.step")
    if a.output_interval is not None:
        kw["output_interval"] = _positive(a.output_interval, "time", "alignment.output_interval")
    step = kw.get("step", d.step)
    out = kw.get("output_interval", d.output_interval)
    n = round(out / step)
    if n < 1 or abs(out - n * step) > MULTIPLE_RTOL * out:
        key, value = (("alignment.output_interval", a.output_interval) if a.output_interval is not None
                      else ("alignment.step", a.step))
        raise ConfigError(key, value, "an output interval that is a whole multiple of the step", message=(
            f"{key} = {show_value(value)}: expected the alignment's output interval ({out:g} s) to be a whole "
            f"multiple of its step ({step:g} s)"))
    if a.initial_tilt is not None:
        kw["initial_tilt"] = _quantity_list(a.initial_tilt, "alignment.initial_tilt", 2, "angle")
    if a.initial_azimuth is not None:
        kw["initial_azimuth"] = parse_quantity(a.initial_azimuth, "angle", "alignment.initial_azimuth")
    if a.turn_error is not None:
        kw["turn_error"] = parse_quantity(a.turn_error, "angle", "alignment.turn_error")
    if a.drift_change is not None:
        kw["drift_change"] = _quantity_list(a.drift_change, "alignment.drift_change", 3, "angular_rate")
    if a.compensate_drift is not None:
        kw["compensate_drift"] = a.compensate_drift
    if a.sway is not None:
        if a.sway.amplitude is not None:
            kw["sway_amplitude"] = _positive(a.sway.amplitude, "angle", "alignment.sway.amplitude", allow_zero=True)
        if a.sway.period is not None:
            kw["sway_period"] = _positive(a.sway.period, "time", "alignment.sway.period")
        if a.sway.lever is not None:
            kw["sway_lever"] = _positive(a.sway.lever, "length", "alignment.sway.lever", allow_zero=True)
    stage_names = [s.name for s in MODES[mode].stages]
    overrides = []
    for sname, params in (a.stages or {}).items():
        key = f"alignment.stages.{sname}"
        if sname not in stage_names:
            best = _suggest(sname, stage_names)
            raise ConfigError(key, expected="a stage of the mode", message=(
                f'unknown stage "{key}": mode "{mode}" has the stages {", ".join(stage_names)}'
                + (f'; did you mean "{best}"?' if best else "")))
        if not isinstance(params, dict):
            raise ConfigError(key, params, "a table of stage parameters", got=_type_noun(params))
        vals = []
        for pname, raw in params.items():
            pkey = f"{key}.{pname}"
            if pname not in STAGE_PARAMETERS:
                best = _suggest(pname, STAGE_PARAMETERS)
                raise ConfigError(pkey, raw, "a stage parameter", message=(
                    f'unknown key "{pkey}"' + (f'; did you mean "{key}.{best}"?' if best else
                                               "; valid keys: " + ", ".join(STAGE_PARAMETERS))))
            kind = STAGE_PARAMETERS[pname]
            if pname == "level_order":
                if isinstance(raw, bool) or raw not in (2, 3):
                    raise ConfigError(pkey, raw, "2 or 3 (the order of the levelling loops)")
                v = int(raw)
            elif kind == "number":
                if isinstance(raw, bool) or not isinstance(raw, (int, float)) or not 0 < raw < 1:
                    raise ConfigError(pkey, raw, "a damping ratio between 0 and 1 (e.g. 0.707)")
                v = float(raw)
            else:
                v = _positive(raw, kind, pkey)
                if pname == "duration":
                    m = round(v / out)
                    if m < 1 or abs(v - m * out) > MULTIPLE_RTOL * v:
                        raise ConfigError(pkey, raw, f"a whole multiple of the alignment's output interval ({out:g} s)")
            vals.append((pname, v))
        overrides.append((sname, tuple(vals)))
    kw["stages"] = tuple(overrides)
    settings = AlignmentSettings(**kw)
    resolved = resolve_mode(mode, settings.stages)
    for s in resolved.stages:
        m = round(s.duration / out)
        if abs(s.duration - m * out) > MULTIPLE_RTOL * s.duration:
            raise ConfigError("alignment.output_interval", a.output_interval, message=(
                f"alignment.output_interval = {show_value(a.output_interval)}: expected a divisor of every stage "
                f"duration of mode \"{mode}\" (stage {s.name}: {s.duration:g} s)"))
    if resolved.aligns_azimuth and abs(start.latitude) > MAX_GYROCOMPASS_LATITUDE:
        raise ConfigError("start.latitude", f"{math.degrees(start.latitude):g} deg", message=(
            f"start.latitude = {math.degrees(start.latitude):g} deg: alignment mode \"{mode}\" gyrocompasses, "
            f"which needs |latitude| <= {math.degrees(MAX_GYROCOMPASS_LATITUDE):g} deg (the horizontal Earth rate "
            "vanishes at the poles)"))
    return settings


#: the ``[attitude]`` keys: the pick-off errors (analogue, digital) of each output channel
ATTITUDE_KEYS = ("roll_pickoff", "pitch_pickoff", "heading_pickoff")


def _build_attitude(a: _AttitudeIn, *, sigmas: bool = False) -> AttitudeOutput:
    """``[attitude]`` (docs/config.md): each key a list of 2 angles [analogue, digital];
    ``sigmas``: 1-sigma values (a sigma file), which must not be negative."""
    kw: dict[str, Any] = {}
    for key in ATTITUDE_KEYS:
        raw = getattr(a, key)
        if raw is None:
            continue
        dotted = f"attitude.{key}"
        vals = _quantity_list(raw, dotted, 2, "angle")
        if sigmas:
            for i, (v, x) in enumerate(zip(raw, vals)):
                if x < 0:
                    raise ConfigError(f"{dotted}[{i}]", v, "a non-negative angle (a 1-sigma)",
                                      got="a negative value")
        kw[key] = vals
    return AttitudeOutput(**kw)


def _system_models(kind: str) -> tuple[tuple[str, ...], tuple[str, ...], tuple]:
    """(platform models, platform models taking [noise], ``[model] coriolis`` values) of the
    registered system ``kind`` (:class:`inslab.mechanization.contract.System`); the small-angle
    model and every coriolis value when the registry is not importable."""
    try:
        from inslab.mechanization.systems import SYSTEMS
    except ModuleNotFoundError as exc:
        if not (exc.name or "").startswith("inslab.mechanization"):
            raise
        return ("small_angle",), ("small_angle",), (True, False, "transport_only")
    s = SYSTEMS[kind]
    return tuple(s.platform_models), tuple(s.noise_platform_models), tuple(s.coriolis_models)


def _build_system(s: _SystemIn, model: ComputerModel) -> SystemSettings:
    kind = _name(s.kind, "system.kind", system_names()) if s.kind is not None else "orthodromic"
    models, _, cors = _system_models(kind)
    if model.platform not in models:
        raise ConfigError("model.platform", model.platform,
                          " or ".join(f'"{m}"' for m in models) + f' with system.kind = "{kind}"')
    if model.coriolis not in cors:
        shown = {True: "true", False: "false", "transport_only": '"transport_only"'}
        raise ConfigError("model.coriolis", model.coriolis,
                          " or ".join(shown.get(c, repr(c)) for c in cors) + f' with system.kind = "{kind}"')
    return SystemSettings(kind=kind)


def _build(data) -> Scenario:
    try:
        raw = _ScenarioIn.model_validate(data)
    except ValidationError as exc:
        raise _translate(exc) from None
    kind = (_name(raw.motion.kind, "motion.kind", MOTION_KINDS)
            if raw.motion.kind is not None else "parked")
    run = _build_run(raw.run, kind)
    earth = _build_earth(raw.earth)
    start = _build_start(raw.start)
    motion = _build_motion(raw.motion, start, earth)
    errors = _build_errors(raw.errors, start, earth)
    model = _build_model(raw.model)
    noise = _build_noise(raw.noise)
    system = _build_system(raw.system, model)
    if noise.enabled and model.platform not in _system_models(system.kind)[1]:
        raise ConfigError("model.platform", model.platform, '"small_angle" with a [noise] table (the exact '
                          f'platform kernel of the {system.kind} system has no noise terms)')
    alignment = (None if raw.alignment is None
                 else _build_alignment(raw.alignment, start, raw.errors))
    attitude = _build_attitude(raw.attitude)
    return Scenario(run=run, earth=earth, start=start, motion=motion, errors=errors,
                    model=model, noise=noise, system=system, alignment=alignment, attitude=attitude)


def _read_toml(path: Path) -> dict:
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except FileNotFoundError:
        raise ConfigError(None, str(path), message=f"scenario file not found: {path}") from None
    except IsADirectoryError:
        raise ConfigError(None, str(path),
                          message=f"scenario path is a directory, not a file: {path}") from None
    except OSError as exc:
        raise ConfigError(None, str(path), message=(
            f"cannot read scenario file {path}: {exc.strerror or exc}")) from None
    except UnicodeDecodeError as exc:
        raise ConfigError(None, str(path),
                          message=f"scenario file {path} is not UTF-8 text: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(None, str(path), message=f"invalid TOML in {path}: {exc}") from None


# --------------------------------------------------------------------------------------------
# public
# --------------------------------------------------------------------------------------------
def load_scenario(source) -> Scenario:
    """Build a :class:`~inslab.scenario.Scenario` from a TOML file, a dict or a Scenario.

    Parameters
    ----------
    source : str, os.PathLike, dict or Scenario
        A path to a TOML file; a dict with the same structure (sections ``run``, ``earth``,
        ``start``, ``motion``, ``errors``, ``model``, ``alignment``, ``attitude``; quantities as strings with units); or a
        ready :class:`Scenario`, returned as is. Every section and key is optional; missing
        ones take the defaults of :mod:`inslab.scenario` (``docs/config.md``).

    Returns
    -------
    Scenario
        The scenario in SI units and radians.

    Raises
    ------
    ConfigError
        For any problem: a missing or unreadable file, invalid TOML, an unknown section or key
        (with the nearest valid name), a value of the wrong type or dimension, a value out of
        range, an inconsistent combination. The error's ``key`` is the dotted path of the
        entry (``"errors.accel_bias[1]"``), ``value`` the value as written; errors from a file
        also carry ``path`` and start with it.
    TypeError
        ``source`` is none of the accepted types.

    Examples
    --------
    >>> sc = load_scenario({"motion": {"kind": "cruise", "speed": "250 m/s"},
    ...                     "errors": {"accel_bias": ["100 ug", "0 ug"]}})
    >>> sc.errors.accel_bias
    (0.000980665, 0.0)
    """
    if isinstance(source, Scenario):
        return source
    if isinstance(source, dict):
        return _build(source)
    if isinstance(source, (str, os.PathLike)):
        path = Path(source)
        data = _read_toml(path)
        try:
            return _build(data)
        except ConfigError as err:
            raise err.with_path(path) from None
    raise TypeError(f"load_scenario: expected a path, a dict or a Scenario, got "
                    f"{type(source).__name__}")


def load_default() -> Scenario:
    """The built-in demo scenario (``inslab/data/default.toml``).

    A platform INS parked in Moscow (55.75 N, 37.62 E, track 45 deg) for 1 h, WGS-84, with
    typical mid-grade errors: tilt 1 arcmin, azimuth 5 arcmin, gyro drift 0.01/0.01/0.05
    deg/h, accelerometer bias 100 ug.

    Returns
    -------
    Scenario
    """
    return load_scenario(DEFAULT_SCENARIO_PATH)


def parse_factor_value(text, key: str, index: int | None, scenario: Scenario) -> float:
    """One component of an error factor, as written in a config (``"0.01 deg/h"``), in SI.

    Position components may be lengths, converted at the scenario's start point on its true
    Earth exactly as in ``[errors] position``. Raises :class:`ConfigError` naming
    ``errors.KEY[INDEX]``.
    """
    info = FACTORS[key]
    dotted = f"errors.{key}" if index is None else f"errors.{key}[{index}]"
    if info.dimension == "angle_or_length":
        return _position_component(text, dotted, index or 0, scenario.start, scenario.earth)
    return parse_quantity(text, info.dimension, dotted)


#: the tables a sigma file may hold
SIGMA_TABLES = ("errors", "attitude")


def _sigma_file(path) -> tuple[Path, dict]:
    """The path and TOML data of a sigma file, whose tables are :data:`SIGMA_TABLES`."""
    path = Path(path)
    data = _read_toml(path)
    extra = [k for k in data if k not in SIGMA_TABLES]
    if extra:
        raise ConfigError(extra[0], message=f"unknown table {extra[0]!r} in a sigma file: "
                          "expected only an [errors] and an [attitude] table", path=str(path))
    return path, data


def load_sigmas(path) -> ErrorFactors:
    """The ``[errors]`` table of a sigma file (Monte Carlo 1-sigma values), in SI.

    The file holds an ``[errors]`` table with the config's keys (any subset); each value is
    a 1-sigma. It may also hold an ``[attitude]`` table, the pick-offs' 1-sigma, which this
    function leaves to :func:`load_attitude_sigmas`. Other tables are not allowed.
    """
    path, data = _sigma_file(path)
    try:
        return load_scenario({"errors": data.get("errors", {})}).errors
    except ConfigError as exc:
        raise exc.with_path(path) from None


def load_attitude_sigmas(path) -> AttitudeOutput:
    """The ``[attitude]`` table of a sigma file: the 1-sigma [rad] of the pick-off errors
    (analogue, digital) of the roll, pitch and heading outputs, as an
    :class:`~inslab.scenario.AttitudeOutput` of sigmas (zeros where the file has none; see
    :func:`inslab.gimbals.channel_pickoff_sigmas` for each output channel's). Values must not be
    negative; the keys are those of a scenario's ``[attitude]`` (docs/config.md)."""
    path, data = _sigma_file(path)
    try:
        try:
            raw = _ScenarioIn.model_validate({"attitude": data.get("attitude", {})}).attitude
        except ValidationError as exc:
            raise _translate(exc) from None
        return _build_attitude(raw, sigmas=True)
    except ConfigError as exc:
        raise exc.with_path(path) from None
