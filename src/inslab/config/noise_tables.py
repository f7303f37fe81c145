"""Validation of the ``[noise]``, ``[alignment]`` and ``[attitude]`` tables."""
from __future__ import annotations

import math
from typing import Any

from inslab._exceptions import ConfigError, show_value
from inslab.scenario import AlignmentSettings, AttitudeOutput, NoiseSettings, StartPoint
from inslab.units import expected_text, parse_quantity
from inslab.config.bounds import MULTIPLE_RTOL
from inslab.config.schema import _AlignmentIn, _AttitudeIn, _NoiseIn
from inslab.config.messages import _suggest, _type_noun
from inslab.config.values import _name, _positive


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


def _noise_quantity(value, key: str, expected: str, si_unit: str, angle_power: int | None,
                    g_power: int, angle_hint: str) -> float:
    """One noise figure written with its unit, in ``si_unit``: a gyro figure must carry radians
    to the ``angle_power`` (None: an accelerometer figure), and in an accelerometer figure a mass
    to the ``g_power`` means g_n to that power (``"20 ug/Hz**0.5"``, ``"400 ug**2/Hz"``)."""
    import pint

    from inslab.earth import STANDARD_GRAVITY
    from inslab.units import _finite, _parse_text, ureg

    if isinstance(value, bool) or not isinstance(value, str):
        raise ConfigError(key, value, expected + " written as a string", got=_type_noun(value))
    q = _parse_text(value, key, "ratio")
    if not isinstance(q, ureg.Quantity):
        raise ConfigError(key, value, expected, got="a number without units (add the unit)")
    base = q.to_base_units()
    if angle_power is not None and dict(base.unit_items()).get("radian", 0) != angle_power:
        raise ConfigError(key, value, expected, got=angle_hint)
    if angle_power is None and base.dimensionality.get("[mass]", 0) == g_power:
        q = q / ureg.gram ** g_power * (STANDARD_GRAVITY * ureg.meter / ureg.second ** 2) ** g_power
    try:
        si = q.to(si_unit).magnitude
    except pint.DimensionalityError:
        raise ConfigError(key, value, expected, got=f"a quantity of dimension {base.dimensionality}") from None
    x = _finite(si, key, value, expected)  # finite, and not a non-zero value that underflowed in SI
    if x < 0:
        raise ConfigError(key, value, expected, got="a negative value")
    return x


def _density(value, kind: str, si_unit: str, examples: str, key: str) -> float:
    """A random-walk density (``"0.002 deg/h**0.5"``, ``"20 ug/Hz**0.5"``) in SI; gyro
    densities must carry an angle unit, and a mass in an accelerometer density means g_n."""
    expected = f"a non-negative {_NOISE_NOUNS[kind].split(' ', 1)[1]} (e.g. {examples})"
    return _noise_quantity(value, key, expected, si_unit, None if kind == "velocity_random_walk" else 1, 1,
                           "a value without an angle unit (write e.g. deg/h**0.5)")


#: the datasheet forms of ``[noise]`` (docs/config.md, docs/stochastic.md "Datasheet figures"):
#: key -> (per-axis count, kind, SI unit of the PSD or None, examples, the model key it gives)
DATASHEET_KEYS = {
    "gyro_arw_psd": (3, "angle_random_walk", "radian ** 2 / second", '"1e-6 (deg/h)**2/Hz"', "gyro_arw"),
    "accel_vrw_psd": (2, "velocity_random_walk", "meter ** 2 / second ** 3", '"400 ug**2/Hz"', "accel_vrw"),
    "gyro_bias_instability_floor": (3, "angular_rate", None, None, "gyro_bias_instability"),
    "accel_bias_instability_floor": (2, "acceleration", None, None, "accel_bias_instability"),
}
#: the averaging time at which each floor is read (it sets the Gauss-Markov correlation time)
FLOOR_TIME_KEYS = {"gyro_bias_instability_floor": "gyro_floor_time",
                   "accel_bias_instability_floor": "accel_floor_time"}


def _psd(value, kind: str, si_unit: str, examples: str, key: str) -> float:
    """A white-noise PSD (``"1e-6 (deg/h)**2/Hz"``, ``"400 ug**2/Hz"``) in SI [unit^2/Hz]; gyro
    PSDs must carry angle^2, and a mass in an accelerometer PSD means g_n."""
    noun = "gyro rate" if kind == "angle_random_walk" else "acceleration"
    expected = f"a non-negative {noun} PSD (e.g. {examples})"
    return _noise_quantity(value, key, expected, si_unit, 2 if kind == "angle_random_walk" else None, 2,
                           "a value without an angle squared (write e.g. (deg/h)**2/Hz)")


def _axis_items(raw, dotted: str, size: int) -> list:
    """[(dotted key, value)] of a key given once (every axis) or as a list of ``size`` values."""
    if isinstance(raw, (list, tuple)):
        if len(raw) != size:
            raise ConfigError(dotted, list(raw), f"one value for every axis or a list of exactly {size}",
                              got=f"{len(raw)} value{'s' if len(raw) != 1 else ''}")
        return [(f"{dotted}[{i}]", v) for i, v in enumerate(raw)]
    return [(dotted, raw)] * size


def _conflict(a: str, b: str) -> ConfigError:
    return ConfigError(f"noise.{a}", message=f"noise.{a} and noise.{b} give the same parameter: keep one of them")


def _build_datasheet(n: _NoiseIn, kw: dict) -> None:
    """The datasheet forms: a PSD (with ``psd_sided``) for a random-walk coefficient, an Allan
    floor (with the time it is read at) for a Gauss-Markov sigma and T; into ``kw`` (SI)."""
    from inslab.noise.datasheet import PSD_SIDES, gm_from_floor, white_density

    sided = None
    if n.psd_sided is not None:
        sided = _name(n.psd_sided, "noise.psd_sided", tuple(PSD_SIDES))
    for key, (size, kind, si_unit, examples, target) in DATASHEET_KEYS.items():
        raw = getattr(n, key)
        if raw is None:
            continue
        dotted = f"noise.{key}"
        if getattr(n, target) is not None:
            raise _conflict(key, target)
        items = _axis_items(raw, dotted, size)
        if si_unit is not None:
            if sided is None:
                raise ConfigError("noise.psd_sided", message=(
                    f'{dotted} needs noise.psd_sided = "one" or "two": a one-sided PSD (over f >= 0) is '
                    "twice the two-sided one, so the factor is never guessed"))
            kw[target] = tuple(white_density(_psd(v, kind, si_unit, examples, k), sided) for k, v in items)
            continue
        floors = [_positive(v, kind, k, allow_zero=True) for k, v in items]
        tkey = FLOOR_TIME_KEYS[key]
        ckey = target.replace("bias_instability", "correlation_time")
        if getattr(n, tkey) is None:
            raise ConfigError(f"noise.{tkey}", message=(
                f"{dotted} needs noise.{tkey}: the averaging time at which the Allan floor is read "
                '(e.g. "100 s"); it sets the Gauss-Markov correlation time'))
        if getattr(n, ckey) is not None:
            raise _conflict(tkey, ckey)
        times = [_positive(v, "time", k) for k, v in _axis_items(getattr(n, tkey), f"noise.{tkey}", size)]
        pairs = [gm_from_floor(f, t) for f, t in zip(floors, times)]
        kw[target] = tuple(p[0] for p in pairs)
        kw[ckey] = tuple(p[1] for p in pairs)
    for key, tkey in FLOOR_TIME_KEYS.items():
        if getattr(n, tkey) is not None and getattr(n, key) is None:
            raise ConfigError(f"noise.{tkey}", getattr(n, tkey), message=(
                f"noise.{tkey} is the averaging time of noise.{key}, which is not given"))
    if sided is not None and n.gyro_arw_psd is None and n.accel_vrw_psd is None:
        raise ConfigError("noise.psd_sided", n.psd_sided, message=(
            "noise.psd_sided qualifies noise.gyro_arw_psd or noise.accel_vrw_psd, and neither is given"))


def _build_noise(n: _NoiseIn) -> NoiseSettings:
    """``[noise]``: each key a single value (every axis) or a list of one value per axis; the
    datasheet forms (:data:`DATASHEET_KEYS`) converted to the same SI model."""
    kw: dict[str, Any] = {}
    for key, (size, kind, si_unit, examples) in NOISE_KEYS.items():
        raw = getattr(n, key)
        if raw is None:
            continue
        vals = []
        for k, v in _axis_items(raw, f"noise.{key}", size):
            if si_unit is not None:
                vals.append(_density(v, kind, si_unit, examples, k))
            else:
                vals.append(_positive(v, kind, k, allow_zero=kind != "time"))
        kw[key] = tuple(vals)
    _build_datasheet(n, kw)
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
