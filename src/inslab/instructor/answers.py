"""The quantities a student reports, per task, and the answer key of a variant.

Each :class:`Quantity` is computed with inslab's own models (:func:`inslab.simulate`, the
Earth model of :mod:`inslab.earth`, the g' of the gravity study) and carries its relative
tolerance with the reason for it (docs/instructor.md lists them). :data:`QUANTITIES` is the
registry, in the order the sheets and the checker show them.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace
from typing import Callable

import numpy as np

from inslab.earth import EARTH_RATE
from inslab.instructor import answers_more as X
from inslab.instructor.variants import FIGURES, LONGITUDE_DEG, Variant
from inslab.mechanization.common import true_earth
from inslab.studies import _common as C
from inslab.studies.day import theory_periods

#: the tasks of the manual that have checked answers (number -> (en, ru))
TASKS = {
    1: ("Task 1: the factor of the variant, direct modelling (and task 4: 24 h)",
        "Задание 1: фактор варианта, прямое моделирование (и задание 4: 24 ч)"),
    2: ("Task 2: the requirement on the factor for the accuracy figure",
        "Задание 2: требование к фактору по показателю точности"),
    3: ("Task 3: the Earth's non-sphericity neglected (a spherical computer Earth)",
        "Задание 3: пренебрежение несферичностью Земли (сфера в вычислителе)"),
    5: ("Task 5: Coriolis accelerations", "Задание 5: кориолисовы ускорения"),
    6: ("Task 6: horizontal projections of gravitational acceleration g′",
        "Задание 6: горизонтальные проекции гравитационного ускорения g′"),
    7: ("Task 7: the I-21-type system (geographic trihedron)", "Задание 7: система типа И-21 (географический трёхгранник)"),
    8: ("Task 8: what the linear error equations neglect (azimuth error multiplier × 1°, 6 h parked)",
        "Задание 8: что отбрасывают линейные уравнения ошибок (ошибка по азимуту множитель × 1°, 6 ч стоянки)"),
    9: ("Task 9: the refined (second-order) error equations", "Задание 9: уточнённые уравнения ошибок (второго порядка)"),
}


@dataclass(frozen=True)
class Quantity:
    """A reported quantity: ``compute(variant)`` [SI], shown in ``unit`` (``None``: the
    variant's factor unit), accepted within ``rel_tol`` of the key."""

    key: str
    task: int
    title_en: str
    title_ru: str
    dimension: str | None     # units.DIMENSIONS name; None: the factor's dimension
    unit: str | None
    rel_tol: float
    why_en: str
    why_ru: str
    compute: Callable[[Variant], float]

    def unit_for(self, v: Variant) -> str:
        return v.factor_unit if self.unit is None else self.unit

    def dimension_for(self, v: Variant) -> str:
        return v.factor_dimension if self.dimension is None else self.dimension

    def title(self, lang: str) -> str:
        return self.title_ru if lang == "ru" else self.title_en


# -- the computations (cached per variant: the key of a class runs each simulation once) -------
@functools.lru_cache(maxsize=64)
def _task1_run(v: Variant):
    from inslab.simulation import simulate

    r = simulate(v.scenario())
    # the errors and the true ground velocity vn, ve (the 802M ground-speed figure)
    return r.t_s, {k: np.asarray(r[k]) for k in ("err_north_m", "err_east_m", "err_vn_mps", "err_ve_mps",
                                                  "alpha_x_arcmin", "alpha_y_arcmin", "vn_mps", "ve_mps")}


def _ellipsoid(v: Variant):
    return true_earth(v.scenario())


def schuler_period(v: Variant) -> float:
    """2π √(R/g) [s], R = √(M N) the Gaussian radius and g the normal gravity at the latitude
    (:func:`inslab.studies.day.theory_periods`, h = 0)."""
    return theory_periods(_ellipsoid(v), v.latitude)["schuler_s"]


def foucault_period(v: Variant) -> float:
    """2π / (U |sin φ|) [s] (:func:`inslab.studies.day.theory_periods`)."""
    return theory_periods(_ellipsoid(v), v.latitude)["foucault_s"]


def error_1h(v: Variant) -> float:
    """|δr| = √(δN² + δE²) at 1 h [m], from the variant's own run."""
    t, cols = _task1_run(v)
    return C.at_time(t, C.radial_m(cols), C.HOUR)


def max_error(v: Variant) -> float:
    """The largest |δr| over the variant's run [m] (24 h parked; 4 h of flight for 10-13)."""
    _, cols = _task1_run(v)
    return float(np.max(C.radial_m(cols)))


def allowable_value(v: Variant) -> float:
    """The largest value of the factor [SI] that meets the variant's figure over its run: the
    errors are linear in the factor to first order, so value / (largest quantity/limit); the
    scaled value is run again (at most 4 times) until quantity/limit is 1 within 1e-4, which
    takes in what is not linear (large scale-factor errors, the exact platform)."""
    fig = FIGURES[v.figure]
    t, cols = _task1_run(v)
    value = v.factor_value / fig.ratio(t, cols, v.limit)
    for _ in range(4):
        w = replace(v, multiplier=value / v.manual.value_si)
        t, cols = _task1_run(w)
        ratio = fig.ratio(t, cols, v.limit)
        if abs(ratio - 1.0) < 1e-4:
            break
        value /= ratio
    return value


def coriolis_acceleration(v: Variant) -> float:
    """|2 U × v| horizontal [m/s²] for the variant's ground speed: 2 U |sin φ| V."""
    return 2.0 * EARTH_RATE * abs(math.sin(v.latitude)) * v.speed_mps


@functools.lru_cache(maxsize=64)
def _coriolis_run(lat_deg: float, speed: float):
    from inslab.scenario import Motion
    from inslab.simulation import simulate

    sc = C.parked(lat_deg, LONGITUDE_DEG, 90.0, hours=1.0, step=1.0, out=60.0, integrator="rk4")
    sc = sc.replace(motion=Motion("cruise", speed=speed), model=replace(sc.model, coriolis="transport_only"))
    r = simulate(sc)
    return C.at_time(r.t_s, C.radial_m(r.columns), C.HOUR)


def coriolis_error_1h(v: Variant) -> float:
    """|δr| at 1 h [m] of a flight east along the orthodrome at the variant's speed when the
    computer omits the Coriolis part 2U × v' of W (``model.coriolis = "transport_only"``)."""
    return _coriolis_run(v.latitude_deg, v.speed_mps)


def g_horizontal(v: Variant) -> float:
    """|g′| = |(g′_ξ, g′_η)| [m/s²] at the latitude (the gravity study's direction cosines)."""
    from inslab.studies.gravity import g_projection

    gx, gy = g_projection(_ellipsoid(v), v.latitude, 0.0)
    return float(np.hypot(gx, gy))


@functools.lru_cache(maxsize=64)
def _gravity_run(lat_deg: float):
    from inslab.simulation import simulate

    sc = C.parked(lat_deg, LONGITUDE_DEG, 0.0, hours=1.0, step=1.0, out=60.0, integrator="rk4")
    r = simulate(sc.replace(model=replace(sc.model, gravity_projection=False)))
    return C.at_time(r.t_s, C.radial_m(r.columns), C.HOUR)


def g_error_1h(v: Variant) -> float:
    """|δr| at 1 h parked [m] when the computer neglects g′ (``model.gravity_projection = false``)."""
    return _gravity_run(v.latitude_deg)


_READ = ("read off a plot of the run: 5 % is a few pixels of a plot and well above the integration error "
         "(rk4 at 1 s, < 0.01 %)", "снимается с графика расчёта: 5 % — несколько пикселей графика, много больше "
         "погрешности интегрирования (rk4, 1 с, < 0,01 %)")

#: the registry of reported quantities
QUANTITIES: dict[str, Quantity] = {q.key: q for q in (
    Quantity("schuler_period", 1, "Schuler period", "период Шулера", "time", "min", 0.01,
             "2π√(R/g): the radius (M, N, √(MN) or the mean radius) changes it by < 0.4 % at 30–70°, the Foucault "
             "coupling moves the measured period by < 0.3 %", "2π√(R/g): выбор радиуса (M, N, √(MN) или средний) "
             "меняет его менее чем на 0,4 % на широтах 30–70°, связь с колебаниями Фуко — менее чем на 0,3 %",
             schuler_period),
    Quantity("foucault_period", 1, "Foucault period", "период Фуко", "time", "h", 0.02,
             "2π/(U sin φ), read from a 24 h run: 2 % is ±0.3–0.6 h on the plot", "2π/(U sin φ), по расчёту за 24 ч: "
             "2 % — ±0,3–0,6 ч на графике", foucault_period),
    Quantity("error_1h", 1, "position error |δr| after 1 h", "ошибка места |δr| через 1 ч", "length", "km", 0.05,
             *_READ, error_1h),
    Quantity("max_error", 1, "largest position error |δr| over the run (24 h amplitude)",
             "наибольшая ошибка места |δr| за время расчёта (амплитуда за 24 ч)", "length", "km", 0.05,
             *_READ, max_error),
    Quantity("allowable_value", 2, "allowable value of the factor for the figure",
             "допустимое значение фактора по показателю точности", None, None, 0.05,
             "the errors are linear in the factor (value × limit / largest error), read off a plot: 5 %",
             "ошибки линейны по фактору (значение × допуск / наибольшая ошибка), снимаются с графика: 5 %",
             allowable_value),
    Quantity("coriolis_acceleration", 5, "Coriolis acceleration 2U sin φ V", "кориолисово ускорение 2U sin φ V",
             "acceleration", "m/s^2", 0.01, "a closed form of the variant's numbers; 1 % covers rounding U and φ",
             "формула по данным варианта; 1 % покрывает округление U и φ", coriolis_acceleration),
    Quantity("coriolis_error_1h", 5, "position error after 1 h flying east when the Coriolis part is omitted",
             "ошибка места через 1 ч полёта на восток без кориолисовой части", "length", "km", 0.05,
             *_READ, coriolis_error_1h),
    Quantity("g_horizontal", 6, "horizontal projection of gravitational acceleration |g′|",
             "горизонтальная проекция гравитационного ускорения |g′|", "acceleration", "m/s^2", 0.01,
             "U² R cos φ sin φ: N against the mean radius changes it by < 0.5 %",
             "U² R cos φ sin φ: N вместо среднего радиуса меняет её менее чем на 0,5 %", g_horizontal),
    Quantity("g_error_1h", 6, "position error after 1 h parked when g′ is neglected",
             "ошибка места через 1 ч на стоянке без учёта g′", "length", "km", 0.05, *_READ, g_error_1h),
    Quantity("sphere_error_1h", 3, "position error after 1 h flying east when the computer's Earth is a sphere of "
             "radius R1 = (2a + b)/3", "ошибка места через 1 ч полёта на восток, когда в вычислителе сфера радиуса "
             "R1 = (2a + b)/3", "length", "km", 0.05,
             "read off a plot of the run: 5 % is a few pixels; halving the step (rk4, 1 s) changes it < 1e-6 %",
             "снимается с графика: 5 % — несколько пикселей; уменьшение шага вдвое (rk4, 1 с) меняет её < 1e-6 %",
             X.sphere_error_1h),
    Quantity("i21_azimuth_rate", 7, "azimuth command of the I-21 platform flying east: U sin φ + V tg φ / N",
             "азимутальная команда платформы И-21 при полёте на восток: U sin φ + V tg φ / N", "angular_rate",
             "deg/h", 0.01, "a formula of the variant's numbers: N against the mean radius changes it < 0.4 % at "
             "30–70°, rounding U and φ", "формула по данным варианта: N вместо среднего радиуса меняет её < 0,4 % на "
             "широтах 30–70°, округление U и φ", X.i21_azimuth_rate),
    Quantity("linear_gap", 8, "largest distance between the direct and the linear position errors over 6 h",
             "наибольшее расстояние между ошибками места прямого моделирования и линейных уравнений за 6 ч",
             "length", "km", 0.05, "read off a plot of the difference: 5 %; it grows as ψ², 2 % of ψ is 4 % of it",
             "снимается с графика разности: 5 %; она растёт как ψ², 2 % по ψ — это 4 %", X.linear_gap),
    Quantity("refined_gap", 9, "largest distance between the direct and the refined (2nd order) position errors "
             "over 6 h", "наибольшее расстояние между ошибками места прямого моделирования и уточнённых уравнений "
             "(2-го порядка) за 6 ч", "length", "m", 0.1,
             "a small difference read off a plot: 10 %; it grows as ψ³ (3 % of ψ is 9 %); the integration error of "
             "both (rk4, 1 s; 30 s) is < 1 % of it", "малая разность, снимаемая с графика: 10 %; растёт как ψ³ "
             "(3 % по ψ — 9 %); погрешность интегрирования обеих (rk4, 1 с; 30 с) < 1 % от неё", X.refined_gap),
)}


def answer_key(v: Variant) -> dict:
    """The key of one variant: ``{quantity: {"si", "unit", "value", "rel_tol", "task"}}``
    (``value`` in ``unit``)."""
    from inslab.units import from_si

    out = {}
    for q in QUANTITIES.values():
        si = float(q.compute(v))
        unit = q.unit_for(v)
        out[q.key] = {"si": si, "unit": unit, "value": from_si(si, unit), "rel_tol": q.rel_tol, "task": q.task}
    return out
