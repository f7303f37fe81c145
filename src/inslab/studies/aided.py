"""The aided modes against the 802M figures: free vs aided, and how long an outage of the fixes
the aided system rides through (docs/aiding.md, "The study `aided`").

Everything here comes from the Kalman filter's covariance on the system's linear error model
(:mod:`inslab.aiding`): the model is linear, so the filter's 2 sigma does not depend on the
measurements and no Monte Carlo is needed. The INS is a *degraded* one (its free errors exceed
802M within the run, :data:`BUDGET`), so that aiding matters.

Cases (:data:`AIDS` builds each one's ``[aiding]`` table): free; position fixes every 5, 10, 30
min with sigma 50 m and 500 m per axis; a Doppler ground-speed meter at 1 s, sigma 0.1 m/s, with a
scale error of 0.1 % and 0.3 % (1 sigma). Each is checked against three 802M figures
(:data:`inslab.studies.requirements_spec.SPEC_802M`): the radial position 2DRMS against 3.7 km
per hour of operation, the velocity 2DRMS against 4 m/s over the first hour, the tilt 2DRMS
against 0.1 deg. The outage: fixes stop at :func:`outage_start` for a length L; the longest L
with every figure met is found by bisection on whole grid steps (:func:`outage_limit`) and
verified by one more filter run at the found length.

The filter's grid is 10 s (quick: 60 s). A 1 s Doppler of sigma s is applied as one measurement
per grid step of sigma s sqrt(1 s / grid) (the mean of its readings), the same information for the slow error dynamics
(Schuler period 84 min; tested against a 1 s grid in tests/test_study_aided.py).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from inslab import lang as L
from inslab.aiding import build_aiding
from inslab.aiding.filter import covariance_pass
from inslab.aiding.measurements import streams
from inslab.aiding.system import aided_system, build_track
from inslab.errormodel.models import ROWS
from inslab.studies import _common as C
from inslab.studies._base import Context, Study, StudyResult, register
from inslab.studies.requirements_spec import SPEC_802M

#: the degraded INS: the filter's prior 1 sigma (and the factors' true spread) [as in [aiding.prior]]
BUDGET = {"tilt": "0.2 arcmin", "azimuth": "3 arcmin", "gyro_drift": "0.05 deg/h", "accel_bias": "50 ug"}
#: the budget's words in the Russian report
_BUDGET_RU = {"tilt": "наклон", "azimuth": "азимут", "gyro_drift": "дрейф гироскопов",
              "accel_bias": "смещение акселерометров"}


def _budget_ru(key: str, text: str) -> str:
    """One entry of :data:`BUDGET` in Russian words: "дрейф гироскопов 0,05 °/ч" (the value by
    :func:`inslab.lang.cell`, as the report's tables write it)."""
    return f"{_BUDGET_RU[key]} {L.cell(text, 'ru')}"


#: position-fix cases: (interval [s], sigma per axis [m])
FIXES = ((300.0, 50.0), (600.0, 50.0), (1800.0, 50.0), (300.0, 500.0), (600.0, 500.0), (1800.0, 500.0))
QUICK_FIXES = ((600.0, 50.0), (1800.0, 500.0))
#: Doppler cases: (interval [s], sigma [m/s], scale 1 sigma [-])
DOPPLERS = ((1.0, 0.1, 0.001), (1.0, 0.1, 0.003))
QUICK_DOPPLERS = ((1.0, 0.1, 0.003),)
#: the 802M figures checked, by key of SPEC_802M, and the covariance rows giving each one's 2DRMS [SI]
FIGURES = {"coordinates": (("err_north_m", "err_east_m"), 1.0),
           "ground_speed": (("err_vn_mps", "err_ve_mps"), 1.0),
           "vertical": (("alpha_x_arcmin", "alpha_y_arcmin"), C.ARCMIN)}
_SPEC = {f.key: f for f in SPEC_802M.figures}


@dataclass(frozen=True)
class Case:
    """One aiding case: ``aid`` a key of :data:`AIDS`; interval [s], sigma [SI], scale [-]."""

    aid: str
    interval: float = 0.0
    sigma: float = 0.0
    scale: float = 0.0

    @property
    def label(self) -> tuple[str, str]:
        return LABELS[self.aid](self)


def _free(case, grid, outage):
    return {}


def _fix(case, grid, outage):
    t = {"interval": f"{case.interval} s", "sigma": f"{case.sigma} m", "start": f"{case.interval} s"}
    if outage is not None and outage[1] > outage[0]:
        t["outages"] = [[f"{outage[0]} s", f"{outage[1]} s"]]
    return {"position_fix": t}


def _doppler(case, grid, outage):
    step = max(grid, case.interval)
    sig = case.sigma * math.sqrt(case.interval / step)          # the mean of step / interval readings
    t = {"interval": f"{step} s", "sigma": f"{sig} m/s", "start": f"{step} s", "scale_sigma": f"{case.scale}"}
    if outage is not None and outage[1] > outage[0]:
        t["outages"] = [[f"{outage[0]} s", f"{outage[1]} s"]]
    return {"doppler": t}


#: aid name -> builder(case, grid [s], outage (t0, t1) [s] or None) of its [aiding] measurement table
AIDS = {"free": _free, "position_fix": _fix, "doppler": _doppler}
LABELS = {
    "free": lambda c: ("free", "без коррекции"),
    "position_fix": lambda c: (f"fixes every {c.interval / 60:g} min, σ {c.sigma:g} m",
                               f"позиционные поправки каждые {_g(c.interval / 60)} мин, σ {_g(c.sigma)} м"),
    "doppler": lambda c: (f"Doppler {c.interval:g} s, σ {c.sigma:g} m/s, scale {100 * c.scale:g} %",
                          f"ДИСС {_g(c.interval)} с, σ {_g(c.sigma)} м/с, масштаб {_g(100 * c.scale)} %"),
}


def _g(x: float) -> str:
    """A short number with a decimal comma (Russian text)."""
    return f"{x:g}".replace(".", ",")


def default_scenario(quick: bool):
    """Cruise at 250 m/s along the orthodrome from Moscow (55.75 N, 37.62 E), initial track E
    (90 deg), WGS-84, 8 h (quick 4 h), filter grid 10 s (quick 60 s)."""
    return C.cruise(55.75, 37.62, 90.0, 250.0, hours=4.0 if quick else 8.0, step=1.0,
                    out=60.0 if quick else 10.0, integrator="rk4")


class Evaluator:
    """The filter's 2DRMS of every checked figure on one scenario; the (system, track) pair is
    built once per Doppler scale (it does not depend on the schedules)."""

    def __init__(self, scenario, budget: dict | None = None, estimate=("gyro_drift", "accel_bias")):
        self.sc = scenario
        self.grid = float(scenario.run.output_interval)
        self.budget = dict(BUDGET if budget is None else budget)
        self.estimate = list(estimate)
        self._tracks: dict = {}
        self.passes = 0

    def aiding(self, case: Case, outage=None):
        raw = {"prior": self.budget, "estimate": self.estimate, **AIDS[case.aid](case, self.grid, outage)}
        return build_aiding(raw, self.grid)

    def covariance(self, case: Case, outage=None):
        """(track, streams, filter covariance) of ``case`` with an outage (t0, t1) [s] of its aid."""
        ai = self.aiding(case, outage)
        key = case.scale if case.aid == "doppler" else 0.0
        if key not in self._tracks:
            system = aided_system(self.sc, ai)
            self._tracks[key] = (system, build_track(self.sc, system, self.grid))
        system, track = self._tracks[key]
        sl = streams(system, track, ai)
        self.passes += 1
        return track, sl, covariance_pass(system, track, sl)

    def curves(self, case: Case, outage=None) -> dict:
        """t [s] and the 2DRMS [SI] of every key of :data:`FIGURES`."""
        track, _, cov = self.covariance(case, outage)
        out = {"t": track.t}
        for key, (rows, unit) in FIGURES.items():
            var = sum(cov.out_var[:, ROWS.index(r)] for r in rows)
            out[key] = 2.0 * np.sqrt(np.clip(var, 0.0, None)) * unit
        return out


def ratios(curves: dict, clock: float = 0.0) -> dict:
    """Per checked figure the largest 2DRMS / limit over its window [-], the figure's time of
    operation counted from ``clock`` [s] (only t >= clock is checked)."""
    t = curves["t"]
    tau = t - clock
    on = tau >= -1e-9
    out = {}
    for key in FIGURES:
        fig = _SPEC[key]
        w = on & fig.window(tau)
        out[key] = float(np.max(curves[key][w] / fig.limit_at(tau[w])))
    return out


def worst(curves: dict, clock: float | None = None) -> float:
    """The largest ratio over the checked figures (<= 1: within 802M); with ``clock`` [s] (an
    outage's start) also with the time of operation counted from it: an outage is ridden
    through when the unaided stretch meets 802M as a fresh start would."""
    r = max(ratios(curves).values())
    return r if clock is None else max(r, max(ratios(curves, clock).values()))


def outage_start(scenario) -> float:
    """Where the outage of the fixes starts [s]: a quarter of the run, on a whole hour (a fix
    time of every case)."""
    return max(1.0, round(0.25 * scenario.run.duration / C.HOUR)) * C.HOUR


def outage_limit(ev: Evaluator, case: Case, t0: float) -> dict:
    """The longest outage [t0, t0 + k I) of ``case``'s fixes (I its interval, k fixes missed,
    t0 a fix time) with every figure met, also with the time of operation counted from the last
    fix before it (t0 - I), by bisection on k (the worst ratio grows with k). ``capped``: met
    even to the end of the run (the length is then a lower bound); ``within`` False: the fixes
    never meet 802M (length 0). The found length is verified by one more filter run at it
    (``verified_ratio``)."""
    step = case.interval
    end = float(ev.sc.run.duration)
    clock = t0 - step
    lo, hi = 0, int(math.ceil((end - t0) / step))
    f = lambda k: worst(ev.curves(case, (t0, t0 + k * step)), clock)      # noqa: E731
    it = 2
    if f(lo) > 1.0:
        lo, hi, within = 0, 0, False
    elif f(hi) <= 1.0:
        lo, within = hi, True
    else:
        within = True
        while hi - lo > 1:
            mid = (lo + hi) // 2
            it += 1
            if f(mid) <= 1.0:
                lo = mid
            else:
                hi = mid
    length = min(lo * step, end - t0)
    return {"length_s": length, "missed_fixes": lo, "capped": within and lo * step >= end - t0,
            "within": within, "verified_ratio": f(lo), "iterations": it}


def cases(quick: bool) -> list[Case]:
    return ([Case("free")] + [Case("position_fix", i, s) for i, s in (QUICK_FIXES if quick else FIXES)]
            + [Case("doppler", i, s, k) for i, s, k in (QUICK_DOPPLERS if quick else DOPPLERS)])


def run(base, ctx: Context) -> StudyResult:
    res = StudyResult("aided")
    d_en, d_ru = C.describe(base)
    ev = Evaluator(base)
    budget = ", ".join(f"{k} {v}" for k, v in BUDGET.items())
    budget_ru = ", ".join(_budget_ru(k, v) for k, v in BUDGET.items())
    res.method(f"Base scenario: {d_en}; the filter's grid is the output interval ({ev.grid:g} s). The INS is a "
               f"degraded one (1 σ: {budget}), estimated by the filter (gyro drift, accelerometer bias).",
               f"Базовый сценарий: {d_ru}; шаг фильтра равен интервалу вывода ({ev.grid:g} с). ИНС с ухудшенными "
               f"характеристиками (1 σ: {budget_ru}); фильтр оценивает дрейф гироскопов и смещение акселерометров.")
    res.method("The errors are the Kalman filter's 2DRMS (2 √(σ_N² + σ_E²) and likewise for velocity and tilt) on the "
               "linear error model: no Monte Carlo. They are checked against 802M: coordinates 3.7 km per hour of "
               "operation, velocity 4 m/s over the first hour, vertical 0.1°. A 1 s Doppler is applied once per grid "
               "step with σ·√(1 s / grid) (the mean of its readings).",
               "Ошибки — 2DRMS фильтра Калмана (2 √(σ_N² + σ_E²), так же для скорости и наклона) на линейной модели "
               "ошибок, без статистического моделирования. Проверка по 802M: координаты 3,7 км за час работы, "
               "скорость 4 м/с за первый час, вертикаль 0,1°. ДИСС с шагом 1 с учитывается раз в шаг фильтра "
               "с σ·√(1 с / шаг) (среднее его отсчётов).")
    rows = {k: [] for k in ("case", "aid", "interval_s", "sigma", "scale_pct", "radial_final_m", "radial_max_m",
                            "velocity_max_mps", "tilt_max_arcmin", "ratio_coordinates", "ratio_ground_speed",
                            "ratio_vertical", "within_802M", "outage_s", "outage_capped", "outage_verified_ratio")}
    cells_ru = {}
    series = {}
    t0 = outage_start(base)
    for case in cases(ctx.quick):
        cv = ev.curves(case)
        r = ratios(cv)
        lab_en, lab_ru = case.label
        cells_ru[lab_en] = lab_ru
        series[lab_en] = cv
        out = outage_limit(ev, case, t0) if case.aid == "position_fix" else None
        rows["case"].append(lab_en)
        rows["aid"].append(case.aid)
        rows["interval_s"].append(case.interval)
        rows["sigma"].append(case.sigma)
        rows["scale_pct"].append(100.0 * case.scale)
        rows["radial_final_m"].append(float(cv["coordinates"][-1]))
        rows["radial_max_m"].append(float(np.max(cv["coordinates"])))
        rows["velocity_max_mps"].append(float(np.max(cv["ground_speed"])))
        rows["tilt_max_arcmin"].append(float(np.max(cv["vertical"])) / C.ARCMIN)
        for key in FIGURES:
            rows[f"ratio_{key}"].append(r[key])
        rows["within_802M"].append(bool(max(r.values()) <= 1.0))
        rows["outage_s"].append(None if out is None else out["length_s"])
        rows["outage_capped"].append(None if out is None else out["capped"])
        rows["outage_verified_ratio"].append(None if out is None else out["verified_ratio"])
    res.cells_ru.update(cells_ru)
    ru = {"case": "вариант", "aid": "коррекция", "interval_s": "интервал, с", "sigma": "σ (м или м/с)",
          "scale_pct": "масштаб, %", "radial_final_m": "2DRMS r в конце, м", "radial_max_m": "max 2DRMS r, м",
          "velocity_max_mps": "max 2DRMS v, м/с", "tilt_max_arcmin": "max 2DRMS наклона, угл. мин",
          "ratio_coordinates": "доля нормы: координаты", "ratio_ground_speed": "доля нормы: скорость",
          "ratio_vertical": "доля нормы: вертикаль", "within_802M": "в норме 802M",
          "outage_s": "перерыв, с", "outage_capped": "до конца прогона",
          "outage_verified_ratio": "проверка: доля нормы"}
    # two tables, so that each fits the report's page width (16 columns do not)
    res.add_table("aided_cases", {k: rows[k] for k in _CASE_COLUMNS}, "Free vs aided: the filter's 2DRMS",
                  "Без коррекции и с коррекцией: 2DRMS фильтра", ru)
    res.add_table("aided_802m", {k: rows[k] for k in _VERDICT_COLUMNS},
                  "Free vs aided against 802M and the longest outage of the fixes",
                  "Без коррекции и с коррекцией по 802M и наибольший перерыв поправок", ru)
    _figure(res, ctx, series, t0, rows)
    _conclude(res, rows, t0, base)
    res.data = {"budget": BUDGET, "grid_s": ev.grid, "outage_start_s": t0, "filter_passes": ev.passes,
                "cases": rows, "scenario": base.to_dict()}
    return res


#: the columns of the two tables (aided_cases.csv, aided_802m.csv; aided.json holds both)
_CASE_COLUMNS = ("case", "aid", "interval_s", "sigma", "scale_pct", "radial_final_m", "radial_max_m",
                 "velocity_max_mps", "tilt_max_arcmin")
_VERDICT_COLUMNS = ("case", "ratio_coordinates", "ratio_ground_speed", "ratio_vertical", "within_802M", "outage_s",
                    "outage_capped", "outage_verified_ratio")


def _figure(res, ctx, series, t0, rows):
    plt = C.plt()
    fig, ax = plt.subplots(1, 1, figsize=(8.5, 5), layout="constrained")
    cmap = plt.get_cmap("viridis")
    labels = list(series)
    t = series[labels[0]]["t"]
    for k, lab in enumerate(labels):
        i = rows["case"].index(lab)
        name = lab if ctx.lang == "en" else res.cells_ru[lab]
        ax.semilogy(C.hours_axis(t), np.maximum(series[lab]["coordinates"], 1e-3) / 1e3, lw=1.2,
                    color="k" if rows["aid"][i] == "free" else cmap(k / max(len(labels) - 1, 1)), label=name)
    ax.semilogy(C.hours_axis(t), _SPEC["coordinates"].limit_at(t) / 1e3, "r--", lw=1.5, label=ctx.t("802M limit", "норма 802M"))
    ax.set_xlabel(ctx.t("time [h]", "время [ч]"))
    ax.set_ylabel(ctx.t("radial position 2DRMS [km]", "радиальная ошибка 2DRMS [км]"))
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig.suptitle(ctx.t("Free and aided INS against 802M (filter covariance)",
                       "ИНС без коррекции и с коррекцией по 802M (ковариация фильтра)"), fontsize=11)
    p = C.save(fig, ctx.outdir, "aided_radial.png")
    res.add_figure(p, "Radial position 2DRMS of the free and aided INS (Kalman filter covariance) and the 802M limit "
                      "3.7 km per hour of operation.",
                   "Радиальная ошибка 2DRMS ИНС без коррекции и с коррекцией (ковариация фильтра Калмана) и норма 802M "
                   "3,7 км за час работы.")


def _conclude(res, rows, t0, base):
    n = len(rows["case"])
    free = rows["aid"].index("free")
    res.conclude(
        f"Free, the degraded INS reaches a radial 2DRMS of {C.en(rows['radial_max_m'][free] / 1e3)} km, "
        f"{C.en(rows['ratio_coordinates'][free], 2)} of the 802M coordinates limit"
        f" ({'within' if rows['within_802M'][free] else 'outside'} 802M).",
        f"Без коррекции ИНС с ухудшенными характеристиками достигает радиальной ошибки 2DRMS "
        f"{C.ru(rows['radial_max_m'][free] / 1e3)} км, {C.ru(rows['ratio_coordinates'][free], 2)} нормы 802M по "
        f"координатам ({'в норме' if rows['within_802M'][free] else 'вне нормы'} 802M).")
    fixes = [i for i in range(n) if rows["aid"][i] == "position_fix"]
    ok = [i for i in fixes if rows["within_802M"][i]]
    worst_fix = max(fixes, key=lambda i: rows["radial_max_m"][i])
    res.conclude(
        f"Position fixes: {len(ok)} of {len(fixes)} cases meet 802M; the largest radial 2DRMS is "
        f"{C.en(rows['radial_max_m'][worst_fix])} m ({rows['case'][worst_fix]}).",
        f"Позиционные поправки: {len(ok)} из {len(fixes)} вариантов в норме 802M; наибольшая радиальная ошибка 2DRMS "
        f"{C.ru(rows['radial_max_m'][worst_fix])} м ({res.cells_ru[rows['case'][worst_fix]]}).")
    for i in fixes:
        L = rows["outage_s"][i]
        if not rows["within_802M"][i]:
            res.conclude(
                f"With {rows['case'][i]}, 802M is not met even without an outage (the worst figure at "
                f"{C.en(rows['outage_verified_ratio'][i], 3)} of its limit): no outage is ridden through (0 min).",
                f"С вариантом «{res.cells_ru[rows['case'][i]]}» нормы 802M не выполняются и без перерыва (худшая "
                f"характеристика — {C.ru(rows['outage_verified_ratio'][i], 3)} нормы): перерыв недопустим (0 мин).")
            continue
        more_en = " (to the end of the run: a lower bound)" if rows["outage_capped"][i] else ""
        more_ru = " (до конца прогона: оценка снизу)" if rows["outage_capped"][i] else ""
        res.conclude(
            f"With {rows['case'][i]}, an outage of the fixes from {t0 / C.HOUR:g} h is ridden through within 802M for "
            f"{C.en(L / 60.0)} min{more_en}; the filter run at that length gives "
            f"{C.en(rows['outage_verified_ratio'][i], 3)} of the tightest limit.",
            f"С вариантом «{res.cells_ru[rows['case'][i]]}» перерыв поправок с {t0 / C.HOUR:g} ч выдерживается в норме "
            f"802M {C.ru(L / 60.0)} мин{more_ru}; прогон фильтра с этим перерывом даёт "
            f"{C.ru(rows['outage_verified_ratio'][i], 3)} самой жёсткой нормы.")
    for i in (i for i in range(n) if rows["aid"][i] == "doppler"):
        res.conclude(
            f"{rows['case'][i]}: radial 2DRMS {C.en(rows['radial_final_m'][i] / 1e3)} km at the end, velocity 2DRMS at "
            f"most {C.en(rows['velocity_max_mps'][i])} m/s; {'within' if rows['within_802M'][i] else 'outside'} 802M "
            "(on the linear model the position is seen through the Earth-rate coupling of the velocity errors).",
            f"{res.cells_ru[rows['case'][i]]}: радиальная ошибка 2DRMS в конце {C.ru(rows['radial_final_m'][i] / 1e3)} км, "
            f"ошибка скорости 2DRMS не более {C.ru(rows['velocity_max_mps'][i])} м/с; "
            f"{'в норме' if rows['within_802M'][i] else 'вне нормы'} 802M (на линейной модели положение наблюдаемо через "
            "связь ошибок скорости с угловой скоростью Земли).")


STUDY = register(Study(
    name="aided", task=(),
    title_en="Aided modes: position fixes and Doppler against 802M",
    title_ru="Режимы коррекции: позиционные поправки и ДИСС по нормам 802M",
    summary_en="Kalman filter covariance of a degraded INS with position fixes (5/10/30 min, 50/500 m) or a Doppler "
               "(0.1/0.3 % scale) against 802M, and the longest outage of the fixes within 802M.",
    summary_ru="Ковариация фильтра Калмана ИНС с позиционными поправками (5/10/30 мин, 50/500 м) или ДИСС "
               "(масштаб 0,1/0,3 %) по нормам 802M и наибольший перерыв поправок в пределах нормы.",
    make_default=default_scenario, runner=run))
