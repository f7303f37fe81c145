"""Engineering units at the boundary: text such as ``"0.01 deg/h"`` to SI floats and back.

Everything inside :mod:`inslab` is SI (rad, rad/s, m/s, m/s^2, m, s, dimensionless). People
write scenarios in the units of the trade: arcmin, deg/h, ug, ppm, km. This module holds the
package's single :class:`pint.UnitRegistry` (:data:`ureg`) and converts between the two.

The "g" rule
------------
In pint, ``g`` is the gram. In an inertial-navigation scenario ``"1e-4 g"`` or ``"100 ug"``
means a fraction of standard gravity, so **where an acceleration is expected, a value whose
dimension is mass is re-read as multiples of g_n = 9.80665 m/s^2**
(:data:`inslab.earth.STANDARD_GRAVITY`): ``"100 ug"``, ``"100 µg"``, ``"0.1 mg"`` and
``"1e-4 g"`` all mean 9.80665e-4 m/s^2. Everywhere else a mass is simply the wrong dimension.

Angles
------
pint treats angles as dimensionless. This module tells them apart by their units: a value
whose SI form carries radians (deg, arcmin, arcsec, rad, mrad, rev, ...) is an angle, one
without (ppm, %, a bare number) is a ratio. An angular rate must likewise carry an angle
unit (``"0.01 deg/h"``, ``"1e-7 rad/s"``); ``"1 Hz"`` is a frequency, not an angular rate.
"""
from __future__ import annotations

import math
import re
from typing import NamedTuple

from inslab._exceptions import ConfigError
from inslab._pint import import_pint, make_registry
from inslab.earth import STANDARD_GRAVITY

__all__ = [
    "ureg",
    "Q_",
    "DIMENSIONS",
    "ConfigError",
    "parse_quantity",
    "quantity_kind",
    "from_si",
    "format_quantity",
]

pint = import_pint()  # without its optional-module probes (inslab._pint)
#: the package's unit registry (use it for every pint quantity inside inslab); its parsed
#: definitions come from a disk cache when they can (:func:`inslab._pint.make_registry`)
ureg = make_registry()
#: quantity constructor of :data:`ureg`
Q_ = ureg.Quantity


class _Dimension(NamedTuple):
    si_unit: str          # pint unit of the SI magnitude returned
    noun: str             # "an acceleration"
    examples: str         # '"100 ug", "1e-4 g", "0.001 m/s^2"'


#: dimension name -> (SI unit, noun, examples); the names accepted by :func:`parse_quantity`
DIMENSIONS: dict[str, _Dimension] = {
    "angle": _Dimension("radian", "an angle", '"5 arcmin", "0.1 deg", "1e-3 rad"'),
    "angular_rate": _Dimension("radian / second", "an angular rate",
                               '"0.01 deg/h", "1e-7 rad/s"'),
    "speed": _Dimension("meter / second", "a speed", '"250 m/s", "900 km/h", "0.1 m/s"'),
    "acceleration": _Dimension("meter / second ** 2", "an acceleration",
                               '"100 ug", "1e-4 g", "0.001 m/s^2"'),
    "length": _Dimension("meter", "a length", '"200 m", "6371 km"'),
    "time": _Dimension("second", "a time", '"0.1 s", "10 min", "1 h"'),
    "ratio": _Dimension("dimensionless", "a ratio", '"100 ppm", "0.01 %", 1e-4'),
}

#: nouns for what a value turned out to be, beyond :data:`DIMENSIONS`
_OTHER_KINDS = {
    "mass": "a mass",
    "frequency": "a frequency (1/time without an angle unit)",
    "number": "a number without units",
}

_NUMBER_START = re.compile(r"^\s*[+-]?(\d|\.\d)")
_ANGLE_BASES = ("radian",)


def expected_text(dimension: str) -> str:
    """The ``expected ...`` phrase of a dimension, e.g. ``'a time (e.g. "0.1 s", "1 h")'``."""
    d = DIMENSIONS[dimension]
    return f"{d.noun} (e.g. {d.examples})"


def _kind_noun(kind: str) -> str:
    if kind in DIMENSIONS:
        return DIMENSIONS[kind].noun
    if kind in _OTHER_KINDS:
        return _OTHER_KINDS[kind]
    return kind


#: what a value beyond double precision is called in messages
_TOO_LARGE = "a number too large for double precision (beyond 1.8e308)"
_TOO_SMALL = "a non-zero number too small for double precision (it underflows to 0; write 0 for zero)"
_LEADING_NUMBER = re.compile(r"^\s*[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")


def _float_token(value):
    """A number token of pint's expression evaluator as a float (an int token as well), so that
    arithmetic on the literals is float arithmetic: ``10**400`` overflows at once (OverflowError)
    instead of building a huge integer, and ``9**9**9`` cannot hang the parser."""
    if isinstance(value, int) and not isinstance(value, bool):
        return float(value)   # OverflowError for an integer literal beyond 1.8e308
    return value


def _evaluate(clean: str):
    """pint's :meth:`~pint.UnitRegistry.parse_expression` with every number literal a float."""
    from pint.pint_eval import build_eval_tree, tokenizer
    from pint.util import string_preprocessor

    for pre in ureg.preprocessors:
        clean = pre(clean)
    tree = build_eval_tree(tokenizer(string_preprocessor(clean)))
    result = tree.evaluate(lambda tok: _float_token(ureg._eval_token(tok)))
    return result if isinstance(result, ureg.Quantity) else ureg.Quantity(result)


def _underflowed(si: float, text) -> bool:
    """True when ``text`` starts with a non-zero number but its SI value is exactly 0 (a value
    such as ``"1e-400 s"`` below the smallest double)."""
    if si != 0.0 or not isinstance(text, str):
        return False
    m = _LEADING_NUMBER.match(text.replace("\u2212", "-"))
    return bool(m) and any(c in "123456789" for c in m.group(1))


def _parse_text(text, key: str, dimension: str):
    """Text to a pint Quantity (or a plain number for a unitless string)."""
    if not isinstance(text, str):
        raise ConfigError(key, text, expected_text(dimension) + " written as a string",
                          got=f"a {type(text).__name__}")
    clean = text.replace("\u2212", "-").strip()   # a typographic minus sign
    if not _NUMBER_START.match(clean):
        raise ConfigError(key, text, expected_text(dimension),
                          got="text that does not start with a number")
    try:
        q = _evaluate(clean)
    except OverflowError:
        raise ConfigError(key, text, "a finite " + expected_text(dimension).split(" ", 1)[1],
                          got=_TOO_LARGE) from None
    except pint.UndefinedUnitError as exc:
        names = ", ".join(f'"{u}"' for u in getattr(exc, "unit_names", ()) or ())
        raise ConfigError(key, text, expected_text(dimension),
                          got=f"an unknown unit {names}".rstrip()) from None
    except Exception as exc:  # pint's tokenizer raises many kinds of errors
        raise ConfigError(key, text, expected_text(dimension),
                          got=f"text pint cannot read ({type(exc).__name__}: {exc})") from None
    magnitude = q.magnitude if isinstance(q, ureg.Quantity) else q
    if isinstance(magnitude, float) and _underflowed(magnitude, text):  # "1e-400 s", "10**-400 m"
        raise ConfigError(key, text, expected_text(dimension), got=_TOO_SMALL)
    return q


def quantity_kind(q) -> str:
    """The kind of a parsed value.

    Parameters
    ----------
    q : pint.Quantity or float
        A value from :data:`ureg`.

    Returns
    -------
    str
        One of the :data:`DIMENSIONS` names, ``"mass"``, ``"frequency"``, ``"number"`` (a
        plain number, no units at all) or a description such as
        ``"a quantity of dimension [length] * [radian]"``.
    """
    if not isinstance(q, ureg.Quantity) or not dict(q.unit_items()):
        return "number"
    base = q.to_base_units()
    units = dict(base.unit_items())
    angle_power = sum(units.get(b, 0) for b in _ANGLE_BASES)
    dims = dict(base.dimensionality)
    if angle_power == 0:
        table = {
            (): "ratio",
            (("[length]", 1),): "length",
            (("[time]", 1),): "time",
            (("[length]", 1), ("[time]", -1)): "speed",
            (("[length]", 1), ("[time]", -2)): "acceleration",
            (("[mass]", 1),): "mass",
            (("[time]", -1),): "frequency",
        }
    elif angle_power == 1:
        table = {(): "angle", (("[time]", -1),): "angular_rate"}
    else:
        table = {}
    sig = tuple(sorted((k, float(v)) for k, v in dims.items() if v != 0))
    for pattern, kind in table.items():
        if tuple(sorted((k, float(v)) for k, v in pattern)) == sig:
            return kind
    dim_text = " * ".join(f"{k}^{v:g}" if v != 1 else k for k, v in sig) or "1"
    if angle_power:
        dim_text += f" * [angle]^{angle_power:g}" if angle_power != 1 else " * [angle]"
    return f"a quantity of dimension {dim_text}"


def _magnitude_in(q, unit: str) -> float:
    """``q`` in ``unit``, dividing by the exact reciprocal of decimal sub-unit factors.

    pint multiplies by the conversion factor (``100 ppm`` -> ``100 * 1e-6`` =
    9.999999999999999e-05); for factors such as 1e-6 or 1e-2 dividing by their integer
    reciprocal gives the correctly rounded result (1e-4).
    """
    factor = float(Q_(1.0, q.units).to(unit).magnitude)
    mag = float(q.magnitude)
    if 0.0 < abs(factor) < 1.0:
        inv = 1.0 / factor
        r = round(inv)
        if r != 0 and abs(inv - r) <= 1e-9 * abs(inv):
            return mag / r
    return mag * factor


def _finite(x, key: str, text, expected: str, finite: str | None = None) -> float:
    """``x``, the SI value read from ``text``, as a finite float, else a ConfigError naming
    ``key``: beyond double precision, infinite or NaN (``finite``: what is expected then, default
    ``expected``), or zero where ``text`` writes a non-zero number (it underflowed: ``"1e-400 s"``
    as written, or ``"1e-320 ug**2/Hz"`` once in SI). :func:`parse_quantity` and the ``[noise]``
    figures (:func:`inslab.config.noise_tables._noise_quantity`) check their values with it."""
    try:
        x = float(x)
    except OverflowError:
        raise ConfigError(key, text, finite or expected, got=_TOO_LARGE) from None
    if not math.isfinite(x):
        raise ConfigError(key, text, finite or expected, got=f"{x}")
    if _underflowed(x, text):
        raise ConfigError(key, text, expected, got=_TOO_SMALL)
    return x


def parse_quantity(text, dimension: str, key: str) -> float:
    """Parse a value written with units and return its SI magnitude.

    Parameters
    ----------
    text : str, or int/float for ``"ratio"``
        The value as written, e.g. ``"0.01 deg/h"``, ``"100 ug"``, ``"100 ppm"``. A number
        without units (a Python number or a unitless string such as ``"1e-4"``) is accepted
        only for ``"ratio"``, where it is a plain fraction.
    dimension : str
        One of ``"angle"`` (-> rad), ``"angular_rate"`` (-> rad/s), ``"speed"`` (-> m/s),
        ``"acceleration"`` (-> m/s^2), ``"length"`` (-> m), ``"time"`` (-> s), ``"ratio"``
        (-> dimensionless).
    key : str
        Dotted path of the entry, used in error messages (``"errors.accel_bias[1]"``).

    Returns
    -------
    float
        The value in SI units; finite.

    Raises
    ------
    ConfigError
        The text is not a number with units, has the wrong dimension, or is not finite.

    Notes
    -----
    For ``"acceleration"`` a value of dimension mass is read as multiples of standard
    gravity (``"1e-4 g"``, ``"100 ug"``, ``"0.1 mg"`` -> 9.80665e-4 m/s^2); see the module
    docstring.

    Examples
    --------
    >>> parse_quantity("0.01 deg/h", "angular_rate", "errors.gyro_drift[0]")
    4.84813681109536e-08
    >>> parse_quantity("100 ug", "acceleration", "errors.accel_bias[0]")
    0.000980665
    >>> parse_quantity("100 ppm", "ratio", "errors.accel_scale[0]")
    0.0001
    """
    if dimension not in DIMENSIONS:
        raise ValueError(f"unknown dimension {dimension!r}; expected one of {', '.join(DIMENSIONS)}")
    expected = expected_text(dimension)
    finite = "a finite " + expected.split(" ", 1)[1]
    if isinstance(text, bool):
        raise ConfigError(key, text, expected, got="a boolean")
    if isinstance(text, (int, float)):
        if dimension == "ratio":
            return _finite(text, key, text, expected, finite)
        raise ConfigError(key, text, expected,
                          got="a number without units (write the value as a string with its "
                              "unit)")
    q = _parse_text(text, key, dimension)
    kind = quantity_kind(q)
    if kind == "number" and dimension == "ratio":
        return _finite(q, key, text, expected, finite)
    if kind == "number":
        raise ConfigError(key, text, expected,
                          got="a number without units (add the unit)")
    try:
        if kind == dimension:
            return _finite(_magnitude_in(q, DIMENSIONS[dimension].si_unit), key, text, expected, finite)
        if kind == "mass" and dimension == "acceleration":
            return _finite(_magnitude_in(q, "gram") * STANDARD_GRAVITY, key, text, expected, finite)
    except OverflowError:  # a conversion beyond double precision
        raise ConfigError(key, text, finite, got=_TOO_LARGE) from None
    raise ConfigError(key, text, expected_text(dimension), got=_kind_noun(kind))


def parse_any(text, key: str, allowed: tuple[str, ...]) -> tuple[float, str]:
    """Parse a value that may have one of several dimensions.

    Parameters
    ----------
    text : str
        The value with units.
    key : str
        Dotted path for error messages.
    allowed : tuple of str
        Accepted :data:`DIMENSIONS` names, e.g. ``("angle", "length")``.

    Returns
    -------
    value : float
        The SI magnitude.
    dimension : str
        Which of ``allowed`` it was.
    """
    expected = " or ".join(expected_text(d) for d in allowed)
    if isinstance(text, bool) or not isinstance(text, str):
        got = "a number without units" if isinstance(text, (int, float)) and not isinstance(
            text, bool) else f"a {type(text).__name__}"
        raise ConfigError(key, text, expected, got=got)
    q = _parse_text(text, key, allowed[0])
    kind = quantity_kind(q)
    if kind in allowed:
        return parse_quantity(text, kind, key), kind
    if kind == "mass" and "acceleration" in allowed:
        return parse_quantity(text, "acceleration", key), "acceleration"
    raise ConfigError(key, text, expected, got=_kind_noun(kind))


def from_si(si_value: float, unit: str) -> float:
    """Express an SI value in a display unit.

    Parameters
    ----------
    si_value : float
        The value in SI units (the SI unit is implied by ``unit``'s dimension: rad for
        "arcmin", rad/s for "deg/h", m/s^2 for "ug", ...).
    unit : str
        A pint unit such as ``"arcmin"``, ``"deg/h"``, ``"km"``, ``"ppm"``, ``"%"``; a mass
        unit (``"ug"``, ``"mg"``, ``"g"``) means multiples of standard gravity.

    Returns
    -------
    float
        The magnitude in ``unit``.
    """
    if unit in ("", "1"):
        return float(si_value)
    target = ureg.parse_units(unit)
    one = Q_(1.0, target)
    kind = quantity_kind(one)
    if kind == "mass":
        return float(Q_(si_value / STANDARD_GRAVITY, "gram").to(target).magnitude)
    base_units = one.to_base_units().units
    return float(Q_(si_value, base_units).to(target).magnitude)


def format_quantity(si_value: float, unit: str, digits: int = 6) -> str:
    """Format an SI value in a display unit, e.g. ``format_quantity(4.848e-8, "deg/h")``.

    Parameters
    ----------
    si_value : float
        The value in SI units.
    unit : str
        The display unit (see :func:`from_si`; ``"ug"`` etc. mean multiples of g_n).
    digits : int, optional
        Significant digits (``%g`` format), 6 by default.

    Returns
    -------
    str
        Text that :func:`parse_quantity` reads back, e.g. ``"0.01 deg/h"``, ``"100 ug"``.

    Examples
    --------
    >>> format_quantity(9.80665e-4, "ug")
    '100 ug'
    >>> format_quantity(1e-4, "ppm")
    '100 ppm'
    """
    mag = from_si(si_value, unit)
    text = f"{mag:.{digits}g}"
    return text if unit in ("", "1") else f"{text} {unit}"
