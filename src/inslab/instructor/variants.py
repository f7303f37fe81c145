"""Variants: one assignment per student, reproducible from a seed.

A variant gives the factor of task 1 (a manual number of
:data:`inslab.studies._common.MANUAL_FACTORS`) at a multiple of its typical magnitude, the
latitude of the parking place, the speed of the Coriolis task, and the accuracy figure of
task 2 (one figure of the 802M sheet at a multiple of its limit). The ranges are
:data:`DEFAULT_RANGES` or an instructor's TOML file (:func:`load_ranges`). Variants of one class
are all different while the ranges allow it (:func:`draw_class` says when they do not).
"""
from __future__ import annotations

import itertools
import math
import tomllib
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from inslab.errors import FACTORS
from inslab.instructor import InstructorError
from inslab.studies import _common as C
from inslab.studies.requirements_spec import SPEC_802M, figure_ratio
from inslab.units import format_quantity, from_si

#: longitude of every variant's start [deg] (Moscow; it does not change any error)
LONGITUDE_DEG = 37.62


@dataclass(frozen=True)
class Figure:
    """An accuracy figure of task 2: the 802M figure ``spec_key`` of
    :data:`inslab.studies.requirements_spec.SPEC_802M` (its quantity, window and growth: the
    definitions the lab's 802M lines and the report use), under the key's name ``key``, with
    the sheet's titles. :meth:`ratio` is :func:`~inslab.studies.requirements_spec.figure_ratio`
    at the variant's limit."""

    key: str
    spec_key: str
    title_en: str
    title_ru: str

    @property
    def spec(self):
        """The 802M figure (:class:`inslab.studies.requirements_spec.Figure`)."""
        return next(f for f in SPEC_802M.figures if f.key == self.spec_key)

    @property
    def limit(self) -> float:
        """The 802M limit [SI: m per hour of operation, m/s, rad]."""
        return self.spec.limit

    @property
    def unit(self) -> str:
        """The display unit of the limit."""
        return self.spec.unit

    def ratio(self, t, cols, limit: float) -> float:
        """max over the figure's window of quantity(t) / allowed(t) [-] for a limit ``limit`` [SI]
        (``cols`` a run's columns: the errors and, for the ground speed, ``vn_mps``, ``ve_mps``)."""
        return float(figure_ratio(replace(self.spec, limit=float(limit)), np.asarray(t, dtype=float), cols))


#: the figures a variant may ask for (key -> Figure); the 802M figures (all 2σ)
FIGURES: dict[str, Figure] = {f.key: f for f in (
    Figure("coordinates", "coordinates", "coordinates: radial position error per hour of operation",
           "координаты: радиальная ошибка места за час работы"),
    Figure("speed_1h", "ground_speed", "ground speed error |v + δv| − |v| over the first hour (|δv| at rest)",
           "ошибка путевой скорости |v + δv| − |v| за первый час (|δv| на стоянке)"),
    Figure("vertical", "vertical", "vertical (attitude) hold: √(α_x² + α_y²)",
           "удержание вертикали: √(α_x² + α_y²)"),
)}
#: other names of the figures (the 802M keys of :data:`~inslab.studies.requirements_spec.SPEC_802M`),
#: accepted in a ranges file
FIGURE_ALIASES = {f.spec_key: f.key for f in FIGURES.values() if f.spec_key != f.key}


#: the manual's factors by number ("1", "2", "2b", ... "13")
MANUAL = {f.number: f for f in C.MANUAL_FACTORS}

#: the default ranges (every list may be replaced by an instructor's TOML file)
DEFAULT_RANGES: dict = {
    "factors": [f.number for f in C.MANUAL_FACTORS],
    "multipliers": [0.5, 1.0, 2.0, 3.0, 5.0],
    "latitudes": [30.0, 35.0, 40.0, 45.0, 50.0, 55.0, 60.0, 65.0, 70.0],
    "speeds": [150.0, 200.0, 250.0, 300.0],
    "figures": list(FIGURES),
    "limit_multipliers": [0.5, 1.0, 2.0],
    "languages": ["en"],
}

#: what each key of a ranges file holds (for the messages)
_RANGE_DOC = {
    "factors": "manual numbers of the factors of task 1 (\"1\" ... \"13\", \"2b\")",
    "multipliers": "multiples of each factor's typical magnitude (numbers, not 0)",
    "latitudes": "parking latitudes (\"55 deg\" or numbers in degrees, |φ| from 5 to 80 deg)",
    "speeds": "speeds of the Coriolis task (\"250 m/s\" or numbers in m/s, 50 to 1000 m/s)",
    "figures": "accuracy figures of task 2 (" + ", ".join(FIGURES) + ")",
    "limit_multipliers": "multiples of the 802M limit (numbers > 0)",
    "languages": "languages of the sheets (\"en\", \"ru\")",
}


@dataclass(frozen=True)
class Variant:
    """One student's assignment (angles in degrees and speeds in m/s as drawn; SI through the
    properties)."""

    student: str
    factor: str               # manual number
    multiplier: float         # of the typical magnitude [-]
    latitude_deg: float       # [deg]
    speed_mps: float          # [m/s], the Coriolis task
    figure: str               # key of FIGURES
    limit_multiplier: float   # of the 802M limit [-]
    lang: str = "en"

    @property
    def manual(self) -> C.ManualFactor:
        return MANUAL[self.factor]

    @property
    def factor_value(self) -> float:
        """The factor's value [SI] (every component the manual lists gets it)."""
        return self.manual.value_si * self.multiplier

    @property
    def factor_unit(self) -> str:
        """The display unit of the factor (the registry's)."""
        return FACTORS[self.manual.key].display_unit

    @property
    def factor_dimension(self) -> str:
        dim = FACTORS[self.manual.key].dimension
        return "angle" if dim == "angle_or_length" else dim

    @property
    def factor_text(self) -> str:
        """The value as written in the scenario (``"200 ug"``)."""
        return format_quantity(self.factor_value, self.factor_unit)

    @property
    def latitude(self) -> float:
        """[rad]"""
        return math.radians(self.latitude_deg)

    @property
    def limit(self) -> float:
        """The figure's limit [SI]."""
        return FIGURES[self.figure].limit * self.limit_multiplier

    @property
    def limit_text(self) -> str:
        f = FIGURES[self.figure]
        return f"{from_si(self.limit, f.unit):g} {f.unit}"

    @property
    def moving(self) -> bool:
        """Factors 10-13 need accelerations and rates: the zig-zag flight instead of parking."""
        return self.manual.needs_motion

    def identity(self) -> tuple:
        """What makes two variants the same (the language does not)."""
        return (self.factor, self.multiplier, self.latitude_deg, self.speed_mps, self.figure, self.limit_multiplier)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "Variant":
        return cls(**{k: d[k] for k in cls.__dataclass_fields__})

    # -- the scenario of tasks 1 and 2 --------------------------------------------------------
    def scenario(self):
        """The :class:`~inslab.scenario.Scenario` of tasks 1 and 2: 24 h parked at the variant's
        latitude (rk4, 1 s, output every minute), or 4 h of the zig-zag flight for factors
        10-13, with only the variant's factor."""
        m = self.manual
        errors = m.errors(self.multiplier)
        if self.moving:
            sc = C.cruise_with_turns(4.0, lat_deg=self.latitude_deg, lon_deg=LONGITUDE_DEG)
        else:
            sc = C.parked(self.latitude_deg, LONGITUDE_DEG, 0.0, hours=24.0, step=1.0, out=60.0, integrator="rk4")
        return sc.replace(errors=errors)

    def scenario_raw(self) -> dict:
        """The scenario in the TOML's structure (``inslab.load_scenario`` reads it)."""
        from inslab.lab.scenario_io import scenario_to_raw

        sc = self.scenario()
        raw = scenario_to_raw(sc)
        keep = sc.errors.nonzero()
        raw["errors"] = {k: v for k, v in raw.get("errors", {}).items() if k in keep}
        return raw

    def scenario_toml(self) -> str:
        """The scenario as a TOML file, with a comment naming the student and the factor."""
        from inslab.lab.scenario_io import to_toml

        head = (f"# inslab variant {self.student}: factor {self.factor} ({self.manual.title_en}) = {self.factor_text}, "
                f"latitude {self.latitude_deg:g} deg\n# run it: inslab run scenario.toml --out results/\n")
        return head + to_toml(self.scenario_raw())


# -- ranges ----------------------------------------------------------------------------------
def _number_list(key, values, unit_dim: str | None, lo: float | None, hi: float | None, nonzero=False):
    from inslab._exceptions import ConfigError
    from inslab.units import parse_quantity

    out = []
    for i, v in enumerate(values):
        where = f"ranges.{key}[{i}]"
        if isinstance(v, bool) or not isinstance(v, (int, float, str)):
            raise InstructorError(f"{where} = {v!r}: expected {_RANGE_DOC[key]}")
        if isinstance(v, str) and unit_dim is not None:
            try:
                si = parse_quantity(v, unit_dim, where)
            except ConfigError as exc:
                raise InstructorError(str(exc)) from None
            x = math.degrees(si) if unit_dim == "angle" else si
        elif isinstance(v, str):
            raise InstructorError(f"{where} = {v!r}: expected {_RANGE_DOC[key]}")
        else:
            x = float(v)
        if not math.isfinite(x) or (lo is not None and abs(x) < lo) or (hi is not None and abs(x) > hi) \
                or (nonzero and x == 0):
            raise InstructorError(f"{where} = {v!r}: expected {_RANGE_DOC[key]}")
        out.append(x)
    return out


def check_ranges(raw: dict) -> dict:
    """Validate a ranges table (any subset of :data:`DEFAULT_RANGES`' keys) and return the full
    ranges, defaults filled in. Raises :class:`InstructorError` naming the key."""
    unknown = [k for k in raw if k not in DEFAULT_RANGES]
    if unknown:
        raise InstructorError(f"unknown key ranges.{unknown[0]}: expected some of {', '.join(DEFAULT_RANGES)}")
    r = {k: list(v) for k, v in DEFAULT_RANGES.items()}
    for key, values in raw.items():
        if not isinstance(values, list) or not values:
            raise InstructorError(f"ranges.{key}: expected a non-empty list of {_RANGE_DOC[key]}")
        r[key] = values
    for key in ("factors", "figures", "languages"):
        allowed = {"factors": list(MANUAL), "figures": list(FIGURES), "languages": ["en", "ru"]}[key]
        aliases = FIGURE_ALIASES if key == "figures" else {}
        for i, v in enumerate(r[key]):
            if str(v) not in allowed and str(v) not in aliases:
                raise InstructorError(f"ranges.{key}[{i}] = {v!r}: expected one of {', '.join(allowed)}")
        r[key] = [aliases.get(str(v), str(v)) for v in r[key]]
    r["multipliers"] = _number_list("multipliers", r["multipliers"], None, None, 1e3, nonzero=True)
    r["latitudes"] = _number_list("latitudes", r["latitudes"], "angle", 5.0, 80.0)
    r["speeds"] = _number_list("speeds", r["speeds"], "speed", 50.0, 1000.0)
    r["limit_multipliers"] = _number_list("limit_multipliers", r["limit_multipliers"], None, None, 1e3, nonzero=True)
    if any(x <= 0 for x in r["limit_multipliers"]):
        raise InstructorError(f"ranges.limit_multipliers: expected {_RANGE_DOC['limit_multipliers']}")
    for key in r:  # duplicates would only repeat variants
        r[key] = list(dict.fromkeys(r[key]))
    return r


def load_ranges(path) -> dict:
    """The ranges of an instructor's TOML file: a ``[ranges]`` table (docs/instructor.md)."""
    path = Path(path)
    if not path.is_file():
        raise InstructorError(f"--ranges {path}: no such file (expected a TOML file with a [ranges] table)")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InstructorError(f"--ranges {path}: invalid TOML: {exc}") from None
    extra = [k for k in data if k != "ranges"]
    if extra or "ranges" not in data or not isinstance(data["ranges"], dict):
        raise InstructorError(f"--ranges {path}: expected only a [ranges] table"
                              + (f", got {extra[0]!r}" if extra else ""))
    try:
        return check_ranges(data["ranges"])
    except InstructorError as exc:
        raise InstructorError(f"{path}: {exc.message}") from None


# -- drawing ---------------------------------------------------------------------------------
@dataclass
class ClassDraw:
    """The variants of a class and what the drawing had to say."""

    variants: list
    distinct: int                 # how many different variants the ranges allow
    shared: list = field(default_factory=list)   # groups of students with the same variant

    @property
    def note(self) -> str:
        if not self.shared:
            return f"all {len(self.variants)} variants are different ({self.distinct} possible with these ranges)"
        groups = "; ".join(", ".join(g) for g in self.shared[:5]) + ("; ..." if len(self.shared) > 5 else "")
        return (f"the ranges allow only {self.distinct} different variants for {len(self.variants)} students: "
                f"these share a variant: {groups}")


def student_id(i: int, n: int) -> str:
    """``s01``, ``s02``, ... (zero-padded to the class size)."""
    return f"s{i + 1:0{max(2, len(str(n)))}d}"


def draw_class(students: int, seed: int, ranges: dict | None = None, lang: str | None = None) -> ClassDraw:
    """One variant per student, from ``seed`` (``numpy.random.default_rng``).

    The factors go round in a shuffled order (each factor once before any twice); for each
    factor the other choices are a shuffled list of all their combinations, taken in turn,
    so no two students share a variant until the ranges run out. ``lang`` overrides the
    ranges' languages (which otherwise go round in turn).
    """
    if isinstance(students, bool) or not isinstance(students, int) or not 1 <= students <= 500:
        raise InstructorError(f"--students {students!r}: expected a whole number from 1 to 500")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InstructorError(f"--seed {seed!r}: expected a whole number >= 0")
    r = check_ranges({} if ranges is None else {k: v for k, v in ranges.items()})
    langs = [lang] if lang is not None else r["languages"]
    if langs[0] not in ("en", "ru"):
        raise InstructorError(f"--lang {langs[0]!r}: expected 'en' or 'ru'")
    rng = np.random.default_rng(seed)
    factors = [r["factors"][i] for i in rng.permutation(len(r["factors"]))]
    rest = list(itertools.product(r["multipliers"], r["latitudes"], r["speeds"], r["figures"], r["limit_multipliers"]))
    lists = {f: [rest[i] for i in rng.permutation(len(rest))] for f in factors}
    used = {f: 0 for f in factors}
    out = []
    for i in range(students):
        f = factors[i % len(factors)]
        combo = lists[f][used[f] % len(rest)]
        used[f] += 1
        mult, lat, speed, fig, lim = combo
        out.append(Variant(student_id(i, students), f, mult, lat, speed, fig, lim, langs[i % len(langs)]))
    groups: dict = {}
    for v in out:
        groups.setdefault(v.identity(), []).append(v.student)
    shared = [g for g in groups.values() if len(g) > 1]
    return ClassDraw(out, len(factors) * len(rest), shared)
