"""Validation of the ``[run]``, ``[earth]``, ``[start]``, ``[errors]``, ``[model]`` and ``[system]`` tables."""
from __future__ import annotations

import math
from typing import Any

from inslab._exceptions import ConfigError, show_value
from inslab.earth import earth_model
from inslab.errors import FACTORS, ErrorFactors
from inslab.scenario import ComputerModel, EarthSettings, RunSettings, StartPoint, SystemSettings
from inslab.units import expected_text, parse_any, parse_quantity
from inslab.config.bounds import (
    COMPUTER_EARTHS,
    EARTH_MODELS,
    EARTH_RADIUS_RANGE,
    GRAVITY_RANGE,
    INVERSE_RADII,
    MULTIPLE_RTOL,
    PLATFORM_MODELS,
    _UNTIL_ARRIVAL,
    _system_models,
    integrator_names,
    system_names,
)
from inslab.config.schema import _EarthIn, _ModelIn, _RunIn, _StartIn, _SystemIn
from inslab.config.values import (
    _altitude,
    _in_range,
    _latitude,
    _name,
    _positive,
    _unused,
    _wrap_pi,
)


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
