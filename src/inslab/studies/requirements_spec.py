"""The requirements study's specification: the accuracy figures (802M), their limits [SI], a
spec file's reading, each figure's columns and its ratio to the limit, the study's scenarios
(the 8 h flight after double gyrocompassing, the former cruise)."""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from inslab.scenario import Scenario
from inslab.studies import _common as C
from inslab.units import from_si, parse_quantity


TARGET_LO, TARGET_HI = 0.95, 1.0
TARGET = 0.975
MAX_ITER = 40

#: quantity name -> (column components, how they combine, physical dimension, display unit);
#: "norm": the vector's length per member (2DRMS over members), "max": the largest |component|
#: (each component's 2 sigma). docs/specification.md §8 gives each definition's reason.
QUANTITIES = {
    "position": (("err_north_m", "err_east_m"), "norm", "length", "km"),
    "speed": (("ground_speed",), "max", "speed", "m/s"),
    "velocity": (("err_vn_mps", "err_ve_mps"), "norm", "speed", "m/s"),
    "tilt": (("alpha_x", "alpha_y"), "norm", "angle", "deg"),
    "heading": (("heading",), "max", "angle", "deg"),
    "heading_drift": (("heading_change",), "max", "angle", "deg"),
    "attitude": (("err_roll", "err_pitch", "err_heading_output", "err_roll_digital", "err_pitch_digital",
                  "err_heading_output_digital"), "max", "angle", "deg"),
}
#: below this true ground speed [m/s] the track is undefined: the ground-speed error is |dv|
REST_SPEED = 1.0

#: largest value searched per dimension [SI]
CAPS = {"angle": math.radians(5.0), "angle_or_length": math.radians(1.0), "speed": 100.0,
        "acceleration": 0.1 * 9.80665, "angular_rate": 10.0 * C.DEG_H, "ratio": 0.1}


@dataclass(frozen=True)
class Figure:
    """One accuracy figure: ``quantity`` <= ``limit`` (SI) over a window."""

    key: str
    quantity: str
    limit: float
    unit: str
    growth: str = "constant"          # "constant" | "per_hour"
    t_from: float = 0.0
    t_to: float | None = None          # None: the end of the run; 0: only t = 0
    title_en: str = ""
    title_ru: str = ""
    mapping_en: str = ""
    mapping_ru: str = ""

    def limit_at(self, t: np.ndarray) -> np.ndarray:
        if self.growth == "per_hour":
            return self.limit * np.maximum(t, C.HOUR) / C.HOUR
        return np.full_like(np.asarray(t, dtype=float), self.limit)

    def window(self, t: np.ndarray) -> np.ndarray:
        end = t[-1] if self.t_to is None else self.t_to
        return (t >= self.t_from - 1e-9) & (t <= end + 1e-9)

    def as_dict(self) -> dict:
        return {"quantity": self.quantity, "limit": from_si(self.limit, self.unit), "unit": self.unit,
                "growth": self.growth, "from_s": self.t_from, "until_s": self.t_to,
                "title": self.title_en, "mapping": self.mapping_en}


@dataclass(frozen=True)
class Spec:
    name: str
    duration: float
    figures: tuple
    sigma: float = 2.0
    notes_en: tuple = ()
    notes_ru: tuple = ()

    def as_dict(self) -> dict:
        return {"name": self.name, "duration_h": self.duration / C.HOUR, "confidence": f"{self.sigma:g} sigma",
                "figures": {f.key: f.as_dict() for f in self.figures}, "notes": list(self.notes_en)}


SPEC_802M = Spec(
    name="802M", duration=8 * C.HOUR, figures=(
        Figure("coordinates", "position", 3.7e3, "km", "per_hour",
               title_en="coordinates φ, λ: 3.7 km per hour of operation",
               title_ru="координаты φ, λ: 3,7 км за час работы",
               mapping_en="radial position error |(δN, δE)| ≤ 3.7 km·max(t, 1 h)/1 h over the run",
               mapping_ru="радиальная ошибка |(δN, δE)| ≤ 3,7 км·max(t, 1 ч)/1 ч на всём интервале"),
        Figure("ground_speed", "speed", 4.0, "m/s", t_to=C.HOUR,
               title_en="ground speed after 1 h of operation: 4.0 m/s",
               title_ru="путевая скорость за 1 ч работы: 4,0 м/с",
               mapping_en="along-track ground-speed error W̃ − W = |v + δv| − |v| ≤ 4 m/s over the first hour "
                          "(|δv| at rest)",
               mapping_ru="ошибка путевой скорости W̃ − W = |v + δv| − |v| ≤ 4 м/с в течение первого часа "
                          "(|δv| на стоянке)"),
        Figure("vertical", "tilt", math.radians(0.1), "deg",
               title_en="vertical hold: 0.1°", title_ru="выдерживание вертикали: 0,1°",
               mapping_en="deviation of the vertical √(α_x² + α_y²) ≤ 0.1° over the run",
               mapping_ru="отклонение вертикали √(α_x² + α_y²) ≤ 0,1° на всём интервале"),
        Figure("heading_drift", "heading_drift", math.radians(0.1), "deg", "per_hour",
               title_en="gyroscopic heading drift: 0.1 °/h", title_ru="уход гироскопического курса: 0,1 °/ч",
               mapping_en="|H(t) − H(0)| ≤ 0.1°·max(t, 1 h)/1 h, H = δχ + α_z the orthodromic heading error "
                          "(H(0) from the alignment, correlated with H(t))",
               mapping_ru="|H(t) − H(0)| ≤ 0,1°·max(t, 1 ч)/1 ч, H = δχ + α_z — ошибка ортодромического курса "
                          "(H(0) — результат выставки, коррелирован с H(t))"),
        Figure("parking_heading", "heading", math.radians(0.25), "deg", t_to=0.0,
               title_en="parking heading by double gyrocompassing (|φ| ≤ 70°): 0.25°",
               title_ru="стояночный курс двойным гирокомпасированием (|φ| ≤ 70°): 0,25°",
               mapping_en="|H(0)| ≤ 0.25°: the alignment result, a limit on the initial azimuth and track errors",
               mapping_ru="|H(0)| ≤ 0,25°: результат выставки, ограничение начальных ошибок по азимуту и путевому углу"),
        Figure("attitude_output", "attitude", math.radians(0.5), "deg",
               title_en="roll, pitch, heading output: 0.5°", title_ru="выдача крена, тангажа, курса: 0,5°",
               mapping_en="each output channel's error (gimbal model J·(α, δχ) plus its pick-off: analogue "
                          "e_a, digital e_a + e_d) ≤ 0.5° over the run",
               mapping_ru="ошибка каждого канала выдачи (модель карданова подвеса J·(α, δχ) плюс ошибка "
                          "датчика: аналоговый e_a, цифровой e_a + e_d) ≤ 0,5° на всём интервале"),
    ),
    notes_en=("all figures 2σ; continuous operation 8 h: the figures are checked over 8 h",
              "the navigation starts from the double gyrocompassing, which sets the platform's tilt and azimuth"),
    notes_ru=("все характеристики соответствуют 2σ; время непрерывной работы 8 ч: проверка на интервале 8 ч",
              "навигация начинается после двойного гирокомпасирования, которое задаёт наклоны и азимут платформы"),
)


def load_spec(source) -> Spec:
    """A :class:`Spec` from a TOML file, a dict, a Spec, or ``"802M"``/None (the built-in)."""
    if source is None or (isinstance(source, str) and source.strip().upper() == "802M"):
        return SPEC_802M
    if isinstance(source, Spec):
        return source
    if isinstance(source, (str, Path)):
        with open(source, "rb") as fh:
            data = tomllib.load(fh)
        name_default = Path(source).stem
    elif isinstance(source, dict):
        data, name_default = source, "user"
    else:
        raise TypeError(f"spec: expected a TOML path, a dict, a Spec or '802M', got {type(source).__name__}")
    figs = []
    raw = data.get("figures", {})
    if not raw:
        raise ValueError("spec: no [figures.*] tables")
    for key, f in raw.items():
        q = f.get("quantity")
        if q not in QUANTITIES:
            raise ValueError(f"spec figures.{key}.quantity: expected one of {', '.join(QUANTITIES)}, got {q!r}")
        dim, unit = QUANTITIES[q][2], QUANTITIES[q][3]
        limit = parse_quantity(f["limit"], dim, f"figures.{key}.limit")
        growth = f.get("growth", "constant")
        if growth not in ("constant", "per_hour"):
            raise ValueError(f"spec figures.{key}.growth: expected 'constant' or 'per_hour', got {growth!r}")
        t_from = parse_quantity(f["from"], "time", f"figures.{key}.from") if "from" in f else 0.0
        t_to = 0.0 if f.get("at_start") else (parse_quantity(f["until"], "time", f"figures.{key}.until")
                                              if "until" in f else None)
        title = f.get("title", f"{key}: {f['limit']}")
        figs.append(Figure(key, q, limit, f.get("unit", unit), growth, t_from, t_to, title, title,
                           f"{q} ≤ {f['limit']}" + (" per hour" if growth == "per_hour" else ""),
                           f"{q} ≤ {f['limit']}" + (" за час" if growth == "per_hour" else "")))
    duration = parse_quantity(data.get("duration", "8 h"), "time", "duration")
    return Spec(str(data.get("name", name_default)), duration, tuple(figs), float(data.get("sigma", 2.0)))


# -- figure evaluation ----------------------------------------------------------------------
def components(cols: dict, quantity: str) -> list:
    """The SI component arrays (members, n_out) of a quantity (the definitions of
    docs/specification.md §8). The ground speed needs the true ground velocity ``vn_mps``,
    ``ve_mps`` in ``cols`` (a direct run's columns; :func:`figure_columns` adds them to a
    batch's), the attitude output the output-error columns (:func:`inslab.gimbals.output_errors`)."""
    names, _, _, _ = QUANTITIES[quantity]
    heading = None
    out = []
    for n in names:
        if n in ("heading", "heading_change"):
            if heading is None:
                heading = (np.asarray(cols["err_track_arcmin"]) + np.asarray(cols["alpha_z_arcmin"])) * C.ARCMIN
            out.append(heading - heading[..., :1] if n == "heading_change" else heading)
        elif n == "ground_speed":
            out.append(ground_speed_error(cols))
        elif n.startswith("alpha_") or n.startswith("err_roll") or n.startswith("err_pitch") \
                or n.startswith("err_heading_output"):
            if f"{n}_arcmin" not in cols:
                raise KeyError(f"the {quantity} figure needs the column {n}_arcmin (inslab.gimbals.output_errors)")
            out.append(np.asarray(cols[f"{n}_arcmin"]) * C.ARCMIN)
        else:
            out.append(np.asarray(cols[n]))
    return out


def ground_speed_error(cols: dict) -> np.ndarray:
    """W~ - W = |v + dv| - |v| [m/s]: the error of the scalar ground speed along the track (v
    the true ground velocity ``vn_mps``, ``ve_mps``, dv the error ``err_vn_mps``, ``err_ve_mps``);
    |dv| where |v| < :data:`REST_SPEED` (at rest the track is undefined)."""
    if "vn_mps" not in cols or "ve_mps" not in cols:
        raise KeyError("the ground-speed figure needs the true ground velocity columns vn_mps, ve_mps")
    vn, ve = np.asarray(cols["vn_mps"], dtype=float), np.asarray(cols["ve_mps"], dtype=float)
    dn, de = np.asarray(cols["err_vn_mps"], dtype=float), np.asarray(cols["err_ve_mps"], dtype=float)
    w = np.hypot(vn, ve)
    return np.where(w >= REST_SPEED, np.hypot(vn + dn, ve + de) - w, np.hypot(dn, de))


def figure_columns(sc, t, columns: dict, tr=None, pickoffs=None) -> dict:
    """A batch's error columns (members, n_out) with what the figures also need: the true
    ground velocity ``vn_mps``, ``ve_mps`` of the navigation (``tr``: a
    :class:`inslab.studies.budget.Truth`, computed when None) and the output-error columns of
    the gimbal model (:func:`inslab.gimbals.output_errors`), plus the members' pick-off errors
    ``pickoffs`` (members, 2, 3) [rad] (:func:`inslab.gimbals.draw_pickoffs`) when given."""
    from inslab import gimbals
    from inslab.motion import plan_motion
    from inslab.studies import budget as B

    nav = sc.replace(alignment=None)
    tr = B.truth(nav) if tr is None else tr
    cols = dict(columns)
    cols["vn_mps"], cols["ve_mps"] = tr.v[:, 0], tr.v[:, 1]
    oe = gimbals.output_errors(cols, plan_motion(nav), None, t_s=t, track=tr.track, system=tr.system,
                               gravity=sc.earth.gravity)
    if pickoffs is not None:
        oe = gimbals.add_pickoffs(oe, pickoffs)
    cols.update(oe)
    return cols


def quantity_value(cols: dict, quantity: str) -> np.ndarray:
    """The quantity's value [SI] per member and output (members, n_out) or (n_out,): the length
    of its components for a "norm" quantity, else the largest |component| (:data:`QUANTITIES`)."""
    comps = components(cols, quantity)
    if QUANTITIES[quantity][1] == "norm":
        return np.sqrt(sum(c * c for c in comps))
    return np.max(np.abs(np.stack(comps)), axis=0)


def figure_ratio(fig: Figure, t: np.ndarray, cols: dict) -> np.ndarray:
    """max over the window of quantity/limit, one value per member."""
    q = quantity_value(cols, fig.quantity)
    w = fig.window(t)
    return np.max(q[..., w] / fig.limit_at(t[w]), axis=-1)


def mc_ratio_series(fig: Figure, t: np.ndarray, cols: dict) -> tuple[np.ndarray, np.ndarray]:
    """2 sigma of the members (2 x RMS over members; 2DRMS for vectors) and its ratio to the limit,
    each (n_out,) (the ratio NaN outside the window)."""
    comps = components(cols, fig.quantity)
    combine = QUANTITIES[fig.quantity][1]
    ms = [np.mean(c * c, axis=0) for c in comps]
    if combine == "norm":
        q2 = 2.0 * np.sqrt(sum(ms))
    else:
        q2 = np.max(2.0 * np.sqrt(np.stack(ms)), axis=0)
    ratio = q2 / fig.limit_at(t)
    ratio = np.where(fig.window(t), ratio, np.nan)
    return q2, ratio


def evaluate(spec: Spec, t, cols) -> np.ndarray:
    """(figures, members) ratios."""
    return np.stack([figure_ratio(f, t, cols) for f in spec.figures])


# -- the study's scenarios ------------------------------------------------------------------
def default_scenario(quick: bool):
    """A flight from Moscow (55.75 N, 37.62 E, track 45 deg, WGS-84), the default flight profile
    (take-off, climb to 10 km, cruise at 230 m/s, descent, landing: docs/config.md "Flight
    profile") with the cruise lasting so that the flight takes the whole 8 h of the 802M
    operation (quick: 2 h), after double gyrocompassing at the start (``[alignment]``, the
    small-angle platform model, step 0.2 s; quick 0.5 s: with the exact model a few members of
    the verification diverged in the alignment, under investigation). rk4, step 1 s, output every 60 s (quick:
    step 2 s, output 60 s)."""
    from inslab.scenario import AlignmentSettings, Motion, StartPoint

    hours = 2.0 if quick else 8.0
    other = 6005.833333333333 - 3600.0          # the default flight's phases other than the cruise [s]
    step = 2.0 if quick else 1.0
    sc = Scenario(run=C.run_settings(hours, step, 60.0, "rk4"),
                  start=StartPoint(math.radians(55.75), math.radians(37.62), math.radians(45.0), 0.0),
                  motion=Motion("flight", cruise_duration=hours * C.HOUR - other))
    return sc.replace(alignment=AlignmentSettings(mode="double_gyrocompassing", model="small_angle",
                                                  step=0.5 if quick else 0.2, output_interval=30.0))


def cruise_scenario(quick: bool):
    """The previous default: 8 h of level flight at 10 km, 250 m/s from Moscow with zig-zag
    turns, rk4 with step 1 s (quick: 5 s), output every 30 s (quick: 60 s), no alignment."""
    return C.cruise_with_turns(8.0, step=5.0 if quick else 1.0, out=60.0 if quick else 30.0)
