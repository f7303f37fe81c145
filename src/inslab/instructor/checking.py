"""A student's numbers checked against the answer key.

An answer is a string with a unit (``"84.4 min"``, ``"1.1 km"``) or a bare number, taken in the
unit the sheet shows for that quantity. It is right when it is within the quantity's relative
tolerance of the key; otherwise the ratio answer/key is compared with the typical mistakes of
:data:`MISTAKES` (a wrong unit, a factor of 2 or 2π, a sign) and the nearest one within
:data:`MISTAKE_TOL` (or the quantity's tolerance, when smaller) is named.
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import asdict, dataclass
from pathlib import Path

from inslab._exceptions import ConfigError
from inslab.instructor import InstructorError
from inslab.instructor.answers import QUANTITIES
from inslab.instructor.variants import Variant
from inslab.units import DIMENSIONS, expected_text, from_si, parse_quantity


@dataclass(frozen=True)
class Mistake:
    """A typical mistake: the answer is ``ratio`` times the key; ``dimensions`` where it can
    happen (None: any)."""

    key: str
    ratio: float
    en: str
    ru: str
    dimensions: tuple | None = None


_T, _A = ("time",), ("angle", "angular_rate")
#: the typical mistakes, tried in this order
MISTAKES: tuple[Mistake, ...] = (
    Mistake("sign", -1.0, "the sign is wrong", "неверный знак"),
    Mistake("minutes_for_hours", 60.0, "60 times too large: minutes given for hours (or seconds for minutes)",
            "в 60 раз больше: минуты вместо часов (или секунды вместо минут)", _T),
    Mistake("hours_for_minutes", 1 / 60.0, "60 times too small: hours given for minutes (or minutes for seconds)",
            "в 60 раз меньше: часы вместо минут (или минуты вместо секунд)", _T),
    Mistake("seconds_for_hours", 3600.0, "3600 times too large: seconds given for hours",
            "в 3600 раз больше: секунды вместо часов", _T),
    Mistake("hours_for_seconds", 1 / 3600.0, "3600 times too small: hours given for seconds",
            "в 3600 раз меньше: часы вместо секунд", _T),
    Mistake("degrees_for_radians", 180.0 / math.pi, "57.3 times too large: degrees given for radians",
            "в 57,3 раза больше: градусы вместо радиан", _A),
    Mistake("radians_for_degrees", math.pi / 180.0, "57.3 times too small: radians given for degrees",
            "в 57,3 раза меньше: радианы вместо градусов", _A),
    Mistake("arcmin_for_degrees", 60.0, "60 times too large: arcminutes given for degrees",
            "в 60 раз больше: угловые минуты вместо градусов", _A),
    Mistake("degrees_for_arcmin", 1 / 60.0, "60 times too small: degrees given for arcminutes",
            "в 60 раз меньше: градусы вместо угловых минут", _A),
    Mistake("m_for_km", 1000.0, "1000 times too large: a unit 1000 times too small (m for km, µg for mg)",
            "в 1000 раз больше: единица в 1000 раз меньше нужной (м вместо км, мкg вместо мg)"),
    Mistake("km_for_m", 1e-3, "1000 times too small: a unit 1000 times too large (km for m, mg for µg)",
            "в 1000 раз меньше: единица в 1000 раз больше нужной (км вместо м, мg вместо мкg)"),
    Mistake("two_pi", 2 * math.pi, "2π times too large: an angular frequency taken for a frequency, or "
            "radians for turns", "в 2π раз больше: круговая частота вместо частоты, или радианы вместо оборотов"),
    Mistake("over_two_pi", 1 / (2 * math.pi), "2π times too small: a frequency taken for an angular frequency",
            "в 2π раз меньше: частота вместо круговой частоты"),
    Mistake("twice", 2.0, "twice the right value (a factor of 2: a peak-to-peak for an amplitude, 2U for U, ...)",
            "вдвое больше верного (множитель 2: размах вместо амплитуды, 2U вместо U, ...)"),
    Mistake("half", 0.5, "half the right value (a factor of 2: an amplitude for a peak-to-peak, U for 2U, ...)",
            "вдвое меньше верного (множитель 2: амплитуда вместо размаха, U вместо 2U, ...)"),
)


#: how close answer/key must be to a mistake's ratio to name it [-] (57.3 and 60 are 4.7 % apart)
MISTAKE_TOL = 0.02


@dataclass(frozen=True)
class Verdict:
    """The check of one answer."""

    quantity: str
    answer: str              # as written
    answer_si: float | None  # None when the unit is of the wrong kind
    expected_si: float
    unit: str
    expected: float          # in unit
    ok: bool
    mistake: str | None      # a MISTAKES key, "wrong_unit_kind", "off" or None
    reason: str              # empty when ok

    def to_dict(self) -> dict:
        return asdict(self)


def parse_answer(text, q, v: Variant) -> tuple[float | None, str | None]:
    """(SI value, None) of an answer; (None, reason) when its unit is of the wrong kind.
    Raises :class:`InstructorError` for text that is no number at all."""
    dim, unit = q.dimension_for(v), q.unit_for(v)
    where = f"answers.{q.key}"
    if isinstance(text, bool):
        raise InstructorError(f"{where} = {text!r}: expected a number with a unit (e.g. \"1.5 {unit}\")")
    if isinstance(text, (int, float)):
        x = float(text)
    else:
        s = str(text).strip().replace(",", ".") if str(text).count(",") == 1 and "." not in str(text) else str(text).strip()
        try:
            x = float(s)
        except ValueError:
            x = None
        if x is None:
            try:
                return parse_quantity(s, dim, where), None
            except ConfigError:
                kinds = [d for d in DIMENSIONS if d not in (dim, "ratio") and _parses(s, d)]
                if kinds:
                    return None, (f"the unit is of the wrong kind: expected {expected_text(dim)}, got "
                                  f"{DIMENSIONS[kinds[0]].noun}")
                raise InstructorError(f"{where} = {text!r}: expected a number with a unit (e.g. \"1.5 {unit}\"), "
                                      f"or a bare number in {unit}") from None
    if not math.isfinite(x):
        raise InstructorError(f"{where} = {text!r}: expected a finite number")
    return parse_quantity(f"{x!r} {unit}", dim, where) if unit not in ("", "1") else x, None


def _parses(s: str, dim: str) -> bool:
    try:
        parse_quantity(s, dim, "answer")
        return True
    except ConfigError:
        return False


def _ru(mistake: Mistake, lang: str) -> str:
    return mistake.ru if lang == "ru" else mistake.en


def check_one(q, v: Variant, text, key_entry: dict, lang: str = "en") -> Verdict:
    """Check one answer ``text`` to quantity ``q`` against ``key_entry`` (of
    :func:`~inslab.instructor.answers.answer_key`)."""
    expected, unit, tol = float(key_entry["si"]), key_entry["unit"], float(key_entry["rel_tol"])
    shown = from_si(expected, unit)
    si, why = parse_answer(text, q, v)
    common = dict(quantity=q.key, answer=str(text), expected_si=expected, unit=unit, expected=shown)
    if si is None:
        return Verdict(answer_si=None, ok=False, mistake="wrong_unit_kind", reason=why, **common)
    if expected == 0.0:
        ok = abs(si) <= 1e-12
        return Verdict(answer_si=si, ok=ok, mistake=None if ok else "off", reason="" if ok else
                       ("ожидался ноль" if lang == "ru" else "zero was expected"), **common)
    r = si / expected
    if abs(r - 1.0) <= tol:
        return Verdict(answer_si=si, ok=True, mistake=None, reason="", **common)
    dim = q.dimension_for(v)
    near = [(abs(math.log(r / m.ratio)), m) for m in MISTAKES
            if (m.dimensions is None or dim in m.dimensions) and r / m.ratio > 0
            and abs(r / m.ratio - 1.0) <= min(tol, MISTAKE_TOL)]
    if near:
        m = min(near, key=lambda p: p[0])[1]
        return Verdict(answer_si=si, ok=False, mistake=m.key, reason=_ru(m, lang), **common)
    pct = 100.0 * (r - 1.0)
    reason = (f"на {abs(pct):.3g} % {'больше' if pct > 0 else 'меньше'} верного (допуск {100 * tol:g} %)"
              if lang == "ru" else f"{abs(pct):.3g} % {'above' if pct > 0 else 'below'} the right value "
                                   f"(tolerance {100 * tol:g} %)")
    return Verdict(answer_si=si, ok=False, mistake="off", reason=reason, **common)


def check_answers(v: Variant, key: dict, answers: dict, lang: str = "en") -> list[Verdict]:
    """Check every answer of ``answers`` (quantity key -> text); an unknown quantity is a user
    mistake (:class:`InstructorError`)."""
    if not isinstance(answers, dict):
        raise InstructorError("answers: expected a table of quantity = value")
    unknown = [k for k in answers if k not in QUANTITIES]
    if unknown:
        raise InstructorError(f"unknown answer key {unknown[0]!r}: expected some of {', '.join(QUANTITIES)}")
    return [check_one(QUANTITIES[k], v, answers[k], key[k], lang) for k in QUANTITIES if k in answers]


def load_answers(path) -> tuple[str | None, dict]:
    """(variant or None, answers) of an answers TOML file: optional ``variant = "s03"`` and an
    ``[answers]`` table."""
    path = Path(path)
    if not path.is_file():
        raise InstructorError(f"{path}: no such answers file (expected a TOML file with an [answers] table)")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InstructorError(f"{path}: invalid TOML: {exc}") from None
    extra = [k for k in data if k not in ("variant", "answers")]
    if extra:
        raise InstructorError(f"{path}: unknown key {extra[0]!r}: expected 'variant' and an [answers] table")
    answers = data.get("answers")
    if not isinstance(answers, dict) or not answers:
        raise InstructorError(f"{path}: expected a non-empty [answers] table (quantity = \"value unit\")")
    variant = data.get("variant")
    if variant is not None and not isinstance(variant, str):
        raise InstructorError(f"{path}: variant = {variant!r}: expected a student id such as \"s03\"")
    return variant, answers
