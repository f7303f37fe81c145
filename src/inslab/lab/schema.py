"""The scenario's typed JSON schema, generated from the configuration's own tables.

One source of truth: the sections and keys are those of the TOML loader's pydantic models
(:data:`inslab.config._ScenarioIn` and the section models under it, ``extra="forbid"``), the
quantity keys' dimensions and sizes those of the registries the loader reads them with
(:data:`inslab.errors.FACTORS`, :data:`inslab.config.NOISE_KEYS`, :data:`inslab.config._FLIGHT_KEYS`,
:data:`inslab.config.ATTITUDE_KEYS`, :data:`inslab.config.noise_tables.DATASHEET_KEYS` and
:data:`~inslab.config.noise_tables.FLOOR_TIME_KEYS`, :data:`inslab.alignment.modes.STAGE_PARAMETERS`) plus the
table :data:`SCALAR_KEYS` of the plain sections' keys, and the names' choices those of the
registries the loader matches them against. So the API's description cannot drift from the
TOML: a key the loader accepts is a field here, and :func:`untyped_keys` names any quantity key
whose dimension this module does not know (``tests/test_lab_contract.py`` fails on one).

Every constraint here is one the loader applies as well (a quantity is a string that starts
with a number — a ratio may be a bare number —; a name one of the registry's, in any letter
case; list lengths), so the API refuses nothing the TOML accepts. What JSON Schema cannot say
(a value's magnitude in any unit, rules across keys such as an output interval that is a whole
multiple of the step, the run-size bounds) is checked by the loader and answered with HTTP 422
and the CLI's message naming the key.
"""
from __future__ import annotations

import functools
import typing
from typing import Any, Optional, Union

from pydantic import (AfterValidator, BaseModel, ConfigDict, Field, StrictBool, StrictFloat, StrictInt, StrictStr,
                      create_model)

#: what a quantity string must start with (the loader's own test, :data:`inslab.units._NUMBER_START`)
QUANTITY_PATTERN = r"^\s*[+\-\u2212]?(\d|\.\d)"

#: example units of each dimension (:data:`inslab.units.DIMENSIONS` and the noise densities)
DIMENSION_UNITS = {
    "angle": "deg", "angular_rate": "deg/h", "speed": "m/s", "acceleration": "ug", "length": "m",
    "time": "s", "ratio": "ppm", "angle_or_length": "arcmin", "angle_random_walk": "deg/h**0.5",
    "rate_random_walk": "deg/h**1.5", "velocity_random_walk": "ug/Hz**0.5",
    "angle_random_walk_psd": "(deg/h)**2/Hz", "velocity_random_walk_psd": "ug**2/Hz",
}

#: the plain sections' quantity keys: dotted key -> dimension (list keys: (dimension, length))
SCALAR_KEYS: dict[str, Any] = {
    "run.duration": "time", "run.step": "time", "run.output_interval": "time",
    "earth.radius": "length", "earth.gravity": "acceleration",
    "start.latitude": "angle", "start.longitude": "angle", "start.track": "angle", "start.altitude": "length",
    "motion.speed": "speed", "motion.initial_speed": "speed",
    "motion.to.latitude": "angle", "motion.to.longitude": "angle",
    "motion.legs.duration": "time", "motion.legs.speed": "speed", "motion.legs.turn": "angle",
    "motion.legs.climb_rate": "speed",
    "model.sphere_radius": "length",
    "alignment.step": "time", "alignment.output_interval": "time", "alignment.initial_tilt": ("angle", 2),
    "alignment.initial_azimuth": "angle", "alignment.turn_error": "angle",
    "alignment.drift_change": ("angular_rate", 3),
    "alignment.sway.amplitude": "angle", "alignment.sway.period": "time", "alignment.sway.lever": "length",
}

#: keys that take a word besides a quantity (the loader's spelling)
WORD_ALTERNATIVES = {"earth.gravity": "normal", "model.sphere_radius": "mean"}


def _exactly_whole(x: float) -> float:
    """Refuse a number with any fraction (pydantic's multiple_of has a tolerance: 2.6e-42 passes)."""
    if x != int(x):
        raise ValueError("expected a whole number")
    return x


#: a whole number, written 5 or 5.0 (JSON Schema's "integer" admits both; a number that is a
#: multiple of 1 says the same), exactly: no fraction at all
def whole(ge=None, le=None, description: str | None = None):
    """A whole number (see above) in [ge, le]."""
    return typing.Annotated[StrictFloat, Field(ge=ge, le=le, multiple_of=1, description=description),
                            AfterValidator(_exactly_whole)]


class QuantityKey(typing.NamedTuple):
    dimension: str
    size: Optional[int]     # None: one value; n: a list of exactly n
    per_axis: bool = False  # noise: one value for every axis, or the list


def quantity_keys() -> dict[str, QuantityKey]:
    """Every quantity key of every table the loader reads (dotted; ``motion.legs.*`` for the
    legs' keys, ``alignment.stages.*.<name>`` for the stage parameters) with its dimension and
    list length, from the registries named in the module docstring."""
    from inslab.alignment.modes import STAGE_PARAMETERS
    from inslab.config import _FLIGHT_KEYS, ATTITUDE_KEYS, NOISE_KEYS
    from inslab.config.noise_tables import DATASHEET_KEYS, FLOOR_TIME_KEYS
    from inslab.errors import FACTORS

    out: dict[str, QuantityKey] = {}
    for key, dim in SCALAR_KEYS.items():
        out[key] = QuantityKey(dim[0], dim[1]) if isinstance(dim, tuple) else QuantityKey(dim, None)
    for key, dim in _FLIGHT_KEYS.items():
        out[f"motion.{key}"] = QuantityKey(dim, None)
    for key, f in FACTORS.items():
        out[f"errors.{key}"] = QuantityKey(f.dimension, None if f.size == 1 else f.size)
    for key, (size, kind, _si, _ex) in NOISE_KEYS.items():
        out[f"noise.{key}"] = QuantityKey(kind, size, per_axis=True)
    # the datasheet forms of [noise] (a PSD, an Allan floor read at a time)
    for key, (size, kind, si_unit, _ex, _target) in DATASHEET_KEYS.items():
        out[f"noise.{key}"] = QuantityKey(f"{kind}_psd" if si_unit else kind, size, per_axis=True)
        tkey = FLOOR_TIME_KEYS.get(key)
        if tkey:
            out[f"noise.{tkey}"] = QuantityKey("time", size, per_axis=True)
    out["motion.max_gap"] = QuantityKey("time", None)  # [motion] of kind "track" (inslab.config.track)
    for key in ATTITUDE_KEYS:
        out[f"attitude.{key}"] = QuantityKey("angle", 2)
    for key, kind in STAGE_PARAMETERS.items():
        if kind == "time":
            out[f"alignment.stages.*.{key}"] = QuantityKey("time", None)
    return out


def loader_keys() -> dict[str, Any]:
    """The leaf keys of the TOML loader's models (dotted, the legs as ``motion.legs.<key>``)
    -> the loader's annotation."""
    from inslab.config import _ScenarioIn

    out: dict[str, Any] = {}

    def walk(model, prefix):
        for name, field in model.model_fields.items():
            sub = _submodel(field.annotation)
            if sub is not None:
                walk(sub, f"{prefix}{name}.")
            else:
                out[prefix + name] = field.annotation
    walk(_ScenarioIn, "")
    return out


def untyped_keys() -> list[str]:
    """Loader keys taking a quantity (annotation ``Any``) that :func:`quantity_keys` does not
    know: each would be an untyped field of the API (a test fails on any)."""
    known = quantity_keys()
    return [k for k, ann in loader_keys().items() if ann is Any and k not in known and k != "alignment.stages"]


def _submodel(annotation):
    """The pydantic model inside ``Optional[list[M]]``-like annotations, else None."""
    while True:
        if isinstance(annotation, type) and issubclass(annotation, BaseModel):
            return annotation
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        if not args or typing.get_origin(annotation) is dict:
            return None
        annotation = args[0]


# --------------------------------------------------------------------------------------------
# types
# --------------------------------------------------------------------------------------------
def _caseless(word: str) -> str:
    return "".join(f"[{c.upper()}{c.lower()}]" if c.isalpha() else ("\\" + c if not c.isalnum() else c)
                   for c in word)


def name_type(choices, what: str):
    """A name matched as the loader matches it (case-insensitive, surrounding blanks ignored)."""
    choices = tuple(str(c) for c in choices)
    pattern = r"^\s*(" + "|".join(_caseless(c) for c in choices) + r")\s*$"
    return typing.Annotated[StrictStr, Field(pattern=pattern, description=f"{what}: one of " + ", ".join(
        choices) + " (any letter case)", examples=[choices[0]])]


def quantity_type(dimension: str, word: str | None = None):
    """One quantity: a string starting with a number, then its unit (a ratio: a bare number too)."""
    from inslab.units import DIMENSIONS

    unit = DIMENSION_UNITS.get(dimension, "")
    if dimension in DIMENSIONS:
        desc = f"{DIMENSIONS[dimension].noun}: a number and its unit (e.g. {DIMENSIONS[dimension].examples})"
    elif dimension == "angle_or_length":
        desc = 'an angle or a length: a number and its unit (e.g. "1 arcmin", "200 m")'
    else:
        desc = f"a {dimension.replace('_', ' ')}: a number and its unit (e.g. \"0.002 {unit}\")"
    text = typing.Annotated[StrictStr, Field(pattern=QUANTITY_PATTERN, examples=[f"1 {unit}".strip()])]
    options: list = [text]
    if dimension == "ratio":
        options.append(Union[StrictInt, StrictFloat])
    if word is not None:
        options.append(typing.Annotated[StrictStr, Field(pattern=r"^\s*" + _caseless(word) + r"\s*$")])
        desc += f', or "{word}"'
    tp = options[0] if len(options) == 1 else Union[tuple(options)]
    return typing.Annotated[tp, Field(description=desc)]


def _quantity_field(dotted: str, q: QuantityKey):
    one = quantity_type(q.dimension, WORD_ALTERNATIVES.get(dotted))
    if q.size is None:
        return one
    many = typing.Annotated[list[one], Field(min_length=q.size, max_length=q.size)]
    return Union[one, many] if q.per_axis else many


def _name_choices() -> dict[str, tuple]:
    """Name keys -> the registry the loader matches them against."""
    from inslab.alignment.modes import MODELS, MODES
    from inslab.config import (COMPUTER_EARTHS, EARTH_MODELS, INVERSE_RADII, MOTION_KINDS, PLATFORM_MODELS,
                               integrator_names, system_names)

    return {"run.integrator": integrator_names(), "earth.model": EARTH_MODELS, "motion.kind": MOTION_KINDS,
            "model.earth": COMPUTER_EARTHS, "model.inverse_radii": INVERSE_RADII, "model.platform": PLATFORM_MODELS,
            "system.kind": system_names(), "alignment.mode": tuple(MODES), "alignment.model": tuple(MODELS)}


class _Closed(BaseModel):
    model_config = ConfigDict(extra="forbid", protected_namespaces=())


def _stages_type():
    """``alignment.stages``: stage name -> its parameters (:data:`STAGE_PARAMETERS`)."""
    from inslab.alignment.modes import MODES, STAGE_PARAMETERS

    fields: dict[str, Any] = {}
    for key, kind in STAGE_PARAMETERS.items():
        if kind == "time":
            tp = quantity_type("time")
        elif key == "level_order":
            tp = whole(2, 3, "the order of the levelling loops")
        else:
            tp = typing.Annotated[Union[StrictInt, StrictFloat], Field(gt=0, lt=1, description="a damping ratio")]
        fields[key] = (Optional[tp], None)
    stage = create_model("AlignmentStage", __base__=_Closed, **fields)
    names = sorted({s.name for m in MODES.values() for s in m.stages})
    return Optional[dict[name_type(names, "a stage of the mode"), stage]]


def _convert(model, prefix: str, title: str, names: dict, quantities: dict):
    fields: dict[str, Any] = {}
    for name, field in model.model_fields.items():
        dotted = prefix + name
        sub = _submodel(field.annotation)
        if sub is not None:
            child = _convert(sub, dotted + ".", title + name.title().replace("_", ""), names, quantities)
            tp = list[child] if typing.get_origin(_strip_optional(field.annotation)) is list else child
        elif dotted in quantities:
            tp = _quantity_field(dotted, quantities[dotted])
        elif dotted in names:
            tp = name_type(names[dotted], dotted)
        elif dotted == "alignment.stages":
            tp = _stages_type()
        elif dotted == "model.coriolis":
            tp = Union[StrictBool, name_type(("transport_only",), dotted)]
        elif dotted == "noise.seed":
            tp = whole(0, None, "the noise's seed")
        else:  # a flag, or a key this module does not type (untyped_keys names it)
            tp = field.annotation
        if field.is_required():
            fields[name] = (tp, ...)
        else:
            fields[name] = (Optional[tp], None)
    return create_model(title, __base__=_Closed, __doc__=f"The [{prefix.rstrip('.') or 'scenario'}] table "
                        "(docs/config.md).", **fields)


def _strip_optional(annotation):
    args = [a for a in typing.get_args(annotation) if a is not type(None)]
    return args[0] if typing.get_origin(annotation) is Union and len(args) == 1 else annotation


@functools.lru_cache(maxsize=None)
def scenario_model(title: str = "Scenario"):
    """The pydantic model of a scenario in the TOML's structure, generated from the loader's
    models (see the module docstring)."""
    from inslab.config import _ScenarioIn

    model = _convert(_ScenarioIn, "", title, _name_choices(), quantity_keys())
    model.__doc__ = ("A scenario in the TOML's structure (docs/config.md): every section and key optional, "
                     "quantities as strings with units.")
    return model


@functools.lru_cache(maxsize=None)
def errors_model(title: str = "ErrorsTable"):
    """The ``[errors]`` table alone (a sigma file's table of 1-sigma values)."""
    sc = scenario_model()
    return _strip_optional(sc.model_fields["errors"].annotation)


@functools.lru_cache(maxsize=None)
def attitude_model():
    sc = scenario_model()
    return _strip_optional(sc.model_fields["attitude"].annotation)
