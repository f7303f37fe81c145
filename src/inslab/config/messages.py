"""pydantic's validation errors translated into one :class:`~inslab._exceptions.ConfigError`
naming the key (with the nearest valid name) and what is expected."""
from __future__ import annotations

import difflib
import typing

from pydantic import BaseModel, ValidationError

from inslab._exceptions import MISSING, ConfigError
from inslab.config.schema import _ScenarioIn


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
