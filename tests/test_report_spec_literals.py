"""The 802M limits the report's formulas print (:data:`inslab.report_math.EQUATIONS`, written
as LaTeX literals: 3.7 km, 4 m/s, 0.1 deg, 0.1 deg per hour, 0.25 deg, |latitude| <= 70 deg) are
the figures the tool checks (:data:`inslab.studies.requirements_spec.SPEC_802M`, SI limits),
formatted here from SI: a limit changed in one place and not the other fails."""
from __future__ import annotations

import math
import re

import pytest

from inslab.report_math import EQUATIONS
from inslab.studies.requirements_spec import SPEC_802M

HOUR = 3600.0


def _figure(key):
    return next(f for f in SPEC_802M.figures if f.key == key)


def _number(x: float) -> str:
    """A limit as the formulas write it: up to 6 significant digits, no trailing zeros."""
    return f"{x:.6g}"


def _latex(key: str) -> list[str]:
    eq = EQUATIONS[key]
    return [eq] if isinstance(eq, str) else [eq["en"], eq["ru"]]


#: equation key -> (figure key, the figure's limit in the formula's unit, the LaTeX unit after the
#: number per language (None: any), per-hour growth)
CASES = {
    "spec_coordinates": ("coordinates", lambda f: f.limit / 1e3, (r"\ \text{km}", r"\ \text{км}"), True),
    "spec_ground_speed": ("ground_speed", lambda f: f.limit, (r"\ \text{m/s}", r"\ \text{м/с}"), False),
    "spec_vertical": ("vertical", lambda f: math.degrees(f.limit), (r"^{\circ}",), False),
    "spec_heading_drift": ("heading_drift", lambda f: math.degrees(f.limit), (r"^{\circ}",) * 2, True),
    "spec_parking": ("parking_heading", lambda f: math.degrees(f.limit), (r"^{\circ}",), False),
}


@pytest.mark.parametrize("eq_key", list(CASES))
def test_the_reports_802m_formula_prints_the_checked_limit(eq_key):
    fig_key, in_unit, units, per_hour = CASES[eq_key]
    f = _figure(fig_key)
    want = _number(in_unit(f))
    assert (f.growth == "per_hour") is per_hour, (fig_key, f.growth)
    for text, unit in zip(_latex(eq_key), units):
        limit = re.search(r"\\le\s*([0-9.]+)", text)
        assert limit is not None, text
        assert limit.group(1) == want, (eq_key, text, want)
        assert text[limit.end():].startswith(unit), (eq_key, text, unit)
        # a per-hour figure grows with max(t, 1 h) / 1 h in the formula, a constant one does not
        assert (r"\max(t," in text) is per_hour, (eq_key, text)


def test_the_ground_speed_formula_states_the_checked_window():
    """``t <= 1 h``: the figure's window ends at one hour."""
    assert _figure("ground_speed").t_to == HOUR
    for text in _latex("spec_ground_speed"):
        assert re.search(r"t \\le 1\\ \\text\{(h|ч)\}", text), text


def test_the_parking_formula_states_the_latitude_bound_of_the_figure():
    """``|phi| <= 70 deg`` in the parking-heading formula is the latitude bound of the parking
    heading figure (its titles) and the latitude the alignment study checks the figure up to."""
    from inslab.studies.alignment_members import LIMIT_LAT

    (text,) = _latex("spec_parking")
    m = re.search(r"\|\\varphi\|\s*\\le\s*([0-9.]+)\^\{\\circ\}", text)
    assert m is not None, text
    f = _figure("parking_heading")
    assert f.t_to == 0.0  # the alignment's result: at t = 0 only
    for title in (f.title_en, f.title_ru):
        assert f"|φ| ≤ {m.group(1)}°" in title, title
    assert m.group(1) == _number(LIMIT_LAT)
