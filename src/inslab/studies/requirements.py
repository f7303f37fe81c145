"""Task 2: requirements on the INS elements that meet a given accuracy specification.

A specification is a set of *figures*, each a limit on one output quantity of the direct
model over a time window, all at the same confidence (2 sigma for the built-in 802M of
docs/specification.md §8). How each figure of 802M maps to the outputs:

==================  ================================================================================
figure              output and criterion
==================  ================================================================================
coordinates         radial position error |(dN, dE)| <= 3.7 km * max(t, 1 h)/1 h over the run
                    ("3.7 km per hour of operation"; the first hour is allowed 3.7 km)
ground_speed        ground-velocity error |(dv_N, dv_E)| <= 4 m/s over the first hour
vertical            platform tilts max(|alpha_x|, |alpha_y|) <= 0.1 deg over the run
heading_drift       change of the heading error H(t) - H(0) <= 0.1 deg * max(t, 1 h)/1 h, where
                    H = d_chi + alpha_z is the system's heading error (computed track error plus the
                    platform azimuth angle)
parking_heading     |H(0)| <= 0.25 deg (the result of alignment: limits the initial azimuth and
                    track-angle errors; a second Monte Carlo puts the simulated double gyrocompassing in front)
attitude_output     max(|alpha_x|, |alpha_y|, |H|) <= 0.5 deg over the run (roll, pitch, heading output)
==================  ================================================================================

For each factor component (``gyro_drift[0]``, ``azimuth``, ...) the study finds the largest
value that alone keeps every figure within its limit over the specification's duration: a run
at the typical magnitude of task 1, then secant/bisection steps on the nonlinear direct model
(both signs) until the limiting figure is between 95 % and 100 % of its limit, then a final
verification run. An error budget follows: every component an independent zero-mean random
constant with an equal share of the variance of every figure, 2 sigma_i = A_i / sqrt(N). It
is verified by a Monte Carlo run of the direct model (2 sigma of the members: 2 x RMS, for
the position and speed figures of the horizontal vector, 2DRMS) and by a deterministic
worst-sign run.

A user's specification is a TOML file (or dict)::

    name = "my INS"
    duration = "8 h"
    [figures.coordinates]
    quantity = "position"        # position | speed | tilt | heading | heading_drift | attitude
    limit = "3.7 km"
    growth = "per_hour"          # or "constant" (default)
    [figures.ground_speed]
    quantity = "speed"
    limit = "4 m/s"
    until = "1 h"                # window end (default: the whole run); "from" sets its start
    [figures.parking_heading]
    quantity = "heading"
    limit = "0.25 deg"
    at_start = true              # only at t = 0
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from inslab.batch import monte_carlo, run_batch
from inslab import lang as L
from inslab.errors import FACTORS, N_ERROR_PARAMS, ErrorFactors, flat_index
from inslab.studies._base import Context, Study, StudyResult, register
from inslab.studies import _common as C
from inslab.units import from_si, parse_quantity

TARGET_LO, TARGET_HI = 0.95, 1.0
TARGET = 0.975
MAX_ITER = 40

#: quantity name -> (column components, how they combine, physical dimension, display unit)
QUANTITIES = {
    "position": (("err_north_m", "err_east_m"), "norm", "length", "km"),
    "speed": (("err_vn_mps", "err_ve_mps"), "norm", "speed", "m/s"),
    "tilt": (("alpha_x", "alpha_y"), "max", "angle", "deg"),
    "heading": (("heading",), "max", "angle", "deg"),
    "heading_drift": (("heading_change",), "max", "angle", "deg"),
    "attitude": (("alpha_x", "alpha_y", "heading"), "max", "angle", "deg"),
}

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
               mapping_en="ground-velocity error |(δv_N, δv_E)| ≤ 4 m/s over the first hour",
               mapping_ru="ошибка путевой скорости |(δv_N, δv_E)| ≤ 4 м/с в течение первого часа"),
        Figure("vertical", "tilt", math.radians(0.1), "deg",
               title_en="vertical hold: 0.1°", title_ru="выдерживание вертикали: 0,1°",
               mapping_en="max(|α_x|, |α_y|) ≤ 0.1° over the run",
               mapping_ru="max(|α_x|, |α_y|) ≤ 0,1° на всём интервале"),
        Figure("heading_drift", "heading_drift", math.radians(0.1), "deg", "per_hour",
               title_en="gyroscopic heading drift: 0.1 °/h", title_ru="уход гироскопического курса: 0,1 °/ч",
               mapping_en="|H(t) − H(0)| ≤ 0.1°·max(t, 1 h)/1 h, H = δχ + α_z the heading error",
               mapping_ru="|H(t) − H(0)| ≤ 0,1°·max(t, 1 ч)/1 ч, H = δχ + α_z — ошибка курса"),
        Figure("parking_heading", "heading", math.radians(0.25), "deg", t_to=0.0,
               title_en="parking heading by double gyrocompassing (|φ| ≤ 70°): 0.25°",
               title_ru="стояночный курс двойным гирокомпасированием (|φ| ≤ 70°): 0,25°",
               mapping_en="|H(0)| ≤ 0.25°: the alignment result, a limit on the initial azimuth and track errors",
               mapping_ru="|H(0)| ≤ 0,25°: результат выставки, ограничение начальных ошибок по азимуту и путевому углу"),
        Figure("attitude_output", "attitude", math.radians(0.5), "deg",
               title_en="roll, pitch, heading output: 0.5°", title_ru="выдача крена, тангажа, курса: 0,5°",
               mapping_en="max(|α_x|, |α_y|, |H|) ≤ 0.5° over the run",
               mapping_ru="max(|α_x|, |α_y|, |H|) ≤ 0,5° на всём интервале"),
    ),
    notes_en=("all figures 2σ; continuous operation 8 h: the figures are checked over 8 h",
              "the budget's initial heading error stands for the alignment; the study then repeats the Monte Carlo "
              "with the simulated double gyrocompassing in front of the navigation"),
    notes_ru=("все характеристики соответствуют 2σ; время непрерывной работы 8 ч: проверка на интервале 8 ч",
              "начальная ошибка курса бюджета заменяет выставку; затем расчёт Монте-Карло повторяется с моделируемым "
              "двойным гирокомпасированием перед навигацией"),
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
    """The SI component arrays (members, n_out) of a quantity."""
    names, _, _, _ = QUANTITIES[quantity]
    heading = None
    out = []
    for n in names:
        if n in ("heading", "heading_change"):
            if heading is None:
                heading = (np.asarray(cols["err_track_arcmin"]) + np.asarray(cols["alpha_z_arcmin"])) * C.ARCMIN
            out.append(heading - heading[..., :1] if n == "heading_change" else heading)
        elif n in ("alpha_x", "alpha_y"):
            out.append(np.asarray(cols[f"{n}_arcmin"]) * C.ARCMIN)
        else:
            out.append(np.asarray(cols[n]))
    return out


def figure_ratio(fig: Figure, t: np.ndarray, cols: dict) -> np.ndarray:
    """max over the window of quantity/limit, one value per member."""
    comps = components(cols, fig.quantity)
    combine = QUANTITIES[fig.quantity][1]
    if combine == "norm":
        q = np.sqrt(sum(c * c for c in comps))
    else:
        q = np.max(np.abs(np.stack(comps)), axis=0)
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


# -- the search ----------------------------------------------------------------------------
@dataclass(eq=False)
class _Search:
    key: str
    index: int | None
    j: int
    cap: float
    x: float
    lo: float = 0.0
    hi: float = math.inf
    hist: list = field(default_factory=list)
    done: bool = False
    unlimited: bool = False


def _batch_ratios(sc, spec, comps, xs, executor=None):
    """Ratios (figures, len(comps), 2 signs) of single-component members at values xs."""
    errs = np.zeros((2 * len(comps), N_ERROR_PARAMS))
    for k, (c, x) in enumerate(zip(comps, xs)):
        errs[2 * k, c.j] = x
        errs[2 * k + 1, c.j] = -x
    b = run_batch(sc, errs, executor=executor)
    r = evaluate(spec, b.t_s, b.columns)
    return r.reshape(len(spec.figures), len(comps), 2), b


def find_allowable(sc, spec: Spec, keys=None, executor=None):
    """Per component: the allowable value [SI] and the search history (``executor``: where
    the batches run, :func:`inslab.batch.run_batch`)."""
    if keys is None:
        keys = C.component_keys()
    comps = []
    for key, idx in keys:
        j = flat_index(key, idx)
        dim = FACTORS[key].dimension
        comps.append(_Search(key, idx, j, CAPS[dim], C.component_typical(key, idx)))
    active = list(comps)
    for _ in range(MAX_ITER):
        if not active:
            break
        r, _ = _batch_ratios(sc, spec, active, [c.x for c in active], executor)
        worst = r.max(axis=2).max(axis=0)  # per component
        nxt = []
        for c, w in zip(active, worst):
            c.hist.append((c.x, float(w)))
            if TARGET_LO <= w <= TARGET_HI:
                c.done = True
                continue
            if w <= TARGET_HI and c.x >= c.cap * (1 - 1e-12):
                c.done = c.unlimited = True
                continue
            if w < TARGET_LO:
                c.lo = max(c.lo, c.x)
            else:
                c.hi = min(c.hi, c.x)
            if w <= 0.0 or not math.isfinite(w):
                guess = c.x * 10.0 if w <= 0.0 else c.x / 10.0
            else:
                p = 1.0
                if len(c.hist) >= 2:
                    (x0, r0), (x1, r1) = c.hist[-2], c.hist[-1]
                    if x0 != x1 and r0 > 0 and r1 > 0:
                        pp = math.log(r1 / r0) / math.log(x1 / x0)
                        if math.isfinite(pp) and 0.2 < pp < 5.0:
                            p = pp
                guess = c.x * (TARGET / w) ** (1.0 / p)
            if not (c.lo < guess < c.hi):
                guess = math.sqrt(c.lo * c.hi) if (c.lo > 0 and math.isfinite(c.hi)) else (
                    c.x * 4.0 if w < TARGET_LO else c.x / 4.0)
            c.x = min(guess, c.cap)
            nxt.append(c)
        active = nxt
    return comps


def equal_share_sigma(allowable: float, spec: Spec, n: int) -> float:
    """1-sigma of a component in the equal-share budget: spec.sigma * sigma_i = A_i / sqrt(n)."""
    return allowable / (spec.sigma * math.sqrt(n))


def budget(sc, spec: Spec, executor=None) -> tuple[ErrorFactors, list]:
    """The equal-share error budget of ``spec`` on scenario ``sc``: (1-sigma values as
    :class:`ErrorFactors`, the searched components)."""
    comps = find_allowable(sc, spec, executor=executor)
    sig = np.zeros(N_ERROR_PARAMS)
    for c in comps:
        sig[c.j] = equal_share_sigma(c.x, spec, len(comps))
    return ErrorFactors.from_packed(sig), comps


def run(base, ctx: Context) -> StudyResult:
    spec = load_spec(ctx.options.get("spec"))
    res = StudyResult("requirements")
    sc = C.with_duration(base.replace(errors=ErrorFactors()), spec.duration)
    aligning = sc  # keeps [alignment]: the settings of the simulated alignment (_verify_with_alignment)
    sc = sc.replace(alignment=None)  # the batches navigate from the budget's initial errors, not aligning
    quick = ctx.quick
    d_en, d_ru = C.describe(sc)
    res.method(f"Scenario: {d_en}; the scenario's own errors are not used (each factor is set by the study).",
               f"Сценарий: {d_ru}; собственные погрешности сценария не используются (факторы задаёт исследование).")
    res.method(f"Specification {spec.name} ({spec.sigma:g}σ), checked over {C.en(spec.duration / C.HOUR)} h. "
               "Mapping of the figures to the outputs: " + "; ".join(f"{f.key}: {f.mapping_en}" for f in spec.figures)
               + ".",
               f"Требования {spec.name} ({spec.sigma:g}σ), проверка на интервале {C.ru(spec.duration / C.HOUR)} ч. "
               "Соответствие характеристик выходам модели: " +
               "; ".join(f"{L.cell(f.key, 'ru')}: {f.mapping_ru}" for f in spec.figures) + ".")
    for a, b in zip(spec.notes_en, spec.notes_ru):
        res.method(a[0].upper() + a[1:] + ".", b[0].upper() + b[1:] + ".")
    res.method("Allowable value of a factor: the largest value which, alone and of either sign, keeps every figure "
               "within its limit: a run at the typical magnitude of task 1, then secant/bisection steps on the "
               f"nonlinear direct model until the limiting figure is at {TARGET_LO:.0%}–{TARGET_HI:.0%} of its "
               "limit, and a final verification run.",
               "Допустимое значение фактора — наибольшее значение, при котором он один (любого знака) удерживает "
               "все характеристики в пределах норм: расчёт при типовом значении из задания 1, затем шаги метода "
               f"секущих/деления пополам по нелинейной модели до {TARGET_LO:.0%}–{TARGET_HI:.0%} нормы по "
               "определяющей характеристике и проверочный расчёт.".replace("%", " %"))
    ex = ctx.executor
    comps = find_allowable(sc, spec, executor=ex)
    # verification run of every allowable value
    r, bver = _batch_ratios(sc, spec, comps, [c.x for c in comps], ex)
    per_fig = r.max(axis=2)  # (figures, comps)
    allowable, rows = {}, {k: [] for k in ("factor", "unit", "typical", "allowable", "allowable_to_typical",
                                           "limited_by", "verified_ratio", "iterations")}
    keys_limited = []
    for k, c in enumerate(comps):
        name = C.component_name(c.key, c.index)
        unit = FACTORS[c.key].display_unit
        ver = float(per_fig[:, k].max())
        lim = None if c.unlimited else spec.figures[int(np.argmax(per_fig[:, k]))].key
        val = from_si(c.x, unit)
        allowable[name] = {"value": val, "unit": unit, "limited_by": lim, "verified_ratio": ver,
                           "typical": from_si(C.component_typical(c.key, c.index), unit),
                           "unlimited_up_to_cap": c.unlimited, "iterations": len(c.hist),
                           "ratios_by_figure": {f.key: float(per_fig[i, k]) for i, f in enumerate(spec.figures)}}
        rows["factor"].append(name)
        rows["unit"].append(unit)
        rows["typical"].append(allowable[name]["typical"])
        rows["allowable"].append(val)
        rows["allowable_to_typical"].append(val / allowable[name]["typical"])
        rows["limited_by"].append(lim or f"none up to {C.en(val)} {unit}")
        rows["verified_ratio"].append(ver)
        rows["iterations"].append(len(c.hist))
        keys_limited.append(c)
    res.add_table("allowable", rows, f"Allowable value of each factor alone ({spec.name})",
                  f"Допустимые значения каждого фактора в отдельности ({spec.name})",
                  {"factor": "фактор", "unit": "ед.", "typical": "типовое", "allowable": "допустимое",
                   "allowable_to_typical": "допустимое/типовое", "limited_by": "ограничивает",
                   "verified_ratio": "доля нормы (проверка)", "iterations": "итераций"})
    # budget: equal share of variance
    n = len(comps)
    sig_vec = np.zeros(N_ERROR_PARAMS)
    budget, brows = {}, {k: [] for k in ("factor", "unit", "sigma", "two_sigma", "allowable", "share_of_variance")}
    for c in comps:
        s = equal_share_sigma(c.x, spec, n)
        sig_vec[c.j] = s
        name = C.component_name(c.key, c.index)
        unit = FACTORS[c.key].display_unit
        budget[name] = {"sigma": from_si(s, unit), "unit": unit}
        brows["factor"].append(name)
        brows["unit"].append(unit)
        brows["sigma"].append(from_si(s, unit))
        brows["two_sigma"].append(from_si(spec.sigma * s, unit))
        brows["allowable"].append(from_si(c.x, unit))
        brows["share_of_variance"].append(1.0 / n)
    res.add_table("budget", brows, f"Error budget: all factors at once, equal share of variance (1/{n} each)",
                  f"Бюджет погрешностей: все факторы одновременно, равные доли дисперсии (по 1/{n})",
                  {"factor": "фактор", "unit": "ед.", "sigma": "σ", "two_sigma": "2σ", "allowable": "допустимое",
                   "share_of_variance": "доля дисперсии"})
    sigmas = ErrorFactors.from_packed(sig_vec)
    members = 200 if quick else 2000
    seed = 802
    with ctx.members_progress("requirements: Monte Carlo of the budget", members) as bar:
        mc = monte_carlo(sc, sigmas, members, seed, executor=ex, progress=bar)
    t = mc.t_s
    mc_ratio, mc_series = {}, {}
    for f in spec.figures:
        q2, rat = mc_ratio_series(f, t, mc.columns)
        mc_ratio[f.key] = float(np.nanmax(rat))
        mc_series[f.key] = (q2, rat)
    # linear prediction of the 2-sigma ratio: RSS of the verification ratios scaled by 2 sigma / A
    pred = {f.key: float(math.sqrt(np.sum((per_fig[i] * spec.sigma * sig_vec[[c.j for c in comps]] /
                                            np.array([c.x for c in comps])) ** 2)))
            for i, f in enumerate(spec.figures)}
    worst = _worst_sign(sc, spec, comps, bver, sig_vec, mc_series, t, ex)
    vrows = {k: [] for k in ("figure", "limit", "unit", "mc_two_sigma_ratio", "linear_rss_ratio",
                             "worst_sign_ratio", "worst_sign_linear_ratio", "within_spec")}
    for f in spec.figures:
        vrows["figure"].append(f.key)
        vrows["limit"].append(from_si(f.limit, f.unit))
        vrows["unit"].append(f.unit + ("/h" if f.growth == "per_hour" else ""))
        vrows["mc_two_sigma_ratio"].append(mc_ratio[f.key])
        vrows["linear_rss_ratio"].append(pred[f.key])
        vrows["worst_sign_ratio"].append(worst[f.key]["ratio"])
        vrows["worst_sign_linear_ratio"].append(worst[f.key]["linear"])
        vrows["within_spec"].append(bool(mc_ratio[f.key] <= 1.0))
    res.add_table("verification", vrows, f"Verification of the budget: Monte Carlo ({members} members, seed {seed}) "
                  "and the deterministic worst-sign run, as fractions of each limit",
                  f"Проверка бюджета: метод Монте-Карло ({members} реализаций, начальное число генератора {seed}) и детерминированный "
                  "расчёт с наихудшими знаками, в долях нормы",
                  {"figure": "характеристика", "limit": "норма", "unit": "ед.",
                   "mc_two_sigma_ratio": "2σ Монте-Карло / норма", "linear_rss_ratio": "линейная оценка (корень из суммы квадратов)",
                   "worst_sign_ratio": "наихудшие знаки", "worst_sign_linear_ratio": "наихудшие знаки (линейно)",
                   "within_spec": "в норме"})
    verification = {
        "allocation": f"equal share of variance: {spec.sigma:g} sigma_i = A_i / sqrt(N), N = {n}",
        "monte_carlo": {"members": members, "seed": seed, "two_sigma_definition":
                        "2 x RMS over members (2DRMS for the horizontal vectors)",
                        "ratio_to_limit": mc_ratio, "within_spec": all(v <= 1.0 for v in mc_ratio.values())},
        "linear_rss_prediction": pred,
        "worst_sign": worst,
        "allowable_verification": {C.component_name(c.key, c.index): allowable[C.component_name(c.key, c.index)]
                                   ["verified_ratio"] for c in comps},
    }
    res.data = {"spec": spec.as_dict(), "allowable": allowable, "budget": budget, "verification": verification,
                "scenario": sc.to_dict()}
    _figures(res, ctx, spec, comps, allowable, t, mc_series, mc)
    _conclude(res, spec, comps, allowable, mc_ratio, pred, worst, n, members)
    for f in spec.figures:
        if f.t_to is None or f.t_to <= 0.0:
            continue
        q2, _ = mc_series[f.key]
        outside = ~f.window(t)
        if not np.any(outside):
            continue
        r_out = float(np.max(q2[outside] / f.limit_at(t[outside])))
        verification.setdefault("outside_window", {})[f.key] = r_out
        u = from_si(1.0, f.unit)
        res.conclude(
            f"Figure {f.key} applies until {C.en(f.t_to / C.HOUR)} h only; later in the run its 2σ reaches "
            f"{C.en(r_out * f.limit * u)} {f.unit} ({C.en(100 * r_out)}% of its limit), which the specification does "
            "not constrain.",
            f"Характеристика {L.cell(f.key, 'ru')} задана только до {C.ru(f.t_to / C.HOUR)} ч; далее её 2σ достигает "
            f"{C.ru(r_out * f.limit * u)} {L.unit(f.unit, 'ru')} ({C.ru(100 * r_out)} % нормы) — требованиями это не ограничено.")
    _verify_with_alignment(res, sc, spec, sigmas, members, seed, verification, ctx, aligning)
    return res


def _verify_with_alignment(res, sc, spec, sigmas, members, seed, verification, ctx, aligning):
    """The Monte Carlo again, the initial tilt and azimuth of every member now what a simulated
    double gyrocompassing leaves with that member's own sensor factors (inslab.studies.alignment),
    with the ``[alignment]`` settings of ``aligning`` (``sc`` itself navigates without one)."""
    from inslab.batch import monte_carlo_errors
    from inslab.studies.alignment import with_alignment

    errs = sc.errors.packed()[None, :] + monte_carlo_errors(sigmas, members, seed)
    with ctx.members_progress("requirements: alignment of the members", members) as bar:
        errs, heading = with_alignment(aligning, errs, seed + 1, executor=ctx.executor, progress=bar)
    with ctx.members_progress("requirements: Monte Carlo after alignment", members) as bar:
        b = run_batch(sc, errs, executor=ctx.executor, progress=bar)
    ratio = {f.key: float(np.nanmax(mc_ratio_series(f, b.t_s, b.columns)[1])) for f in spec.figures}
    verification["monte_carlo_with_alignment"] = {
        "members": members, "seed": seed, "alignment": "double_gyrocompassing (simulated, inslab.alignment)",
        "ratio_to_limit": ratio, "within_spec": all(v <= 1.0 for v in ratio.values()),
        "alignment_heading_two_sigma_deg": float(np.degrees(2.0 * np.sqrt(np.mean(heading ** 2))))}
    res.add_table("verification_aligned", {"figure": list(ratio), "mc_two_sigma_ratio": list(ratio.values()),
                                           "within_spec": [bool(v <= 1.0) for v in ratio.values()]},
                  "Verification with the simulated alignment in front of the navigation (double gyrocompassing "
                  "with each member's own factors instead of the budget's initial tilt and azimuth)",
                  "Проверка с моделируемой выставкой перед навигацией (двойное гирокомпасирование с собственными "
                  "погрешностями каждой реализации вместо начальных наклонов и азимута из бюджета)",
                  {"figure": "характеристика", "mc_two_sigma_ratio": "2σ Монте-Карло / норма", "within_spec": "в норме"})
    h2 = verification["monte_carlo_with_alignment"]["alignment_heading_two_sigma_deg"]
    ok = all(v <= 1.0 for v in ratio.values())
    worst = max(ratio, key=ratio.get)
    res.conclude(
        f"With the simulated double gyrocompassing in front of the navigation (each member aligned with its own "
        f"factors: heading error 2σ {C.en(h2)}° after alignment) the Monte Carlo gives "
        + ", ".join(f"{k} {C.en(100 * v)}%" for k, v in ratio.items()) + " of the limits: "
        + ("the specification is met." if ok else f"figure {worst} is exceeded."),
        f"С моделируемым двойным гирокомпасированием перед навигацией (каждая реализация выставляется со своими "
        f"погрешностями: ошибка курса 2σ после выставки {C.ru(h2)}°) метод Монте-Карло даёт "
        + ", ".join(f"{L.cell(k, 'ru')} {C.ru(100 * v)} %" for k, v in ratio.items()) + " норм: "
        + ("требования выполнены." if ok else f"характеристика {L.cell(worst, 'ru')} превышена."))


def _worst_sign(sc, spec, comps, bver, sig_vec, mc_series, t, executor=None):
    """All factors at +-2 sigma with the signs that add up for each figure at its critical time."""
    # verification batch: member 2k is component k at +A_k
    t_ver = bver.t_s
    out = {}
    errs, meta = [], []
    for i, f in enumerate(spec.figures):
        rat = mc_series[f.key][1]
        if np.all(np.isnan(rat)):
            continue
        tstar = float(t[int(np.nanargmax(rat))])
        m = int(np.argmin(np.abs(t_ver - tstar)))
        comps_t = components(bver.columns, f.quantity)
        lim = float(f.limit_at(np.array([tstar]))[0])
        for a, ser in enumerate(comps_t):
            e = np.zeros(N_ERROR_PARAMS)
            lin = 0.0
            for k, c in enumerate(comps):
                val = ser[2 * k, m]  # at +A_k
                s = 1.0 if val >= 0 else -1.0
                two_sig = spec.sigma * sig_vec[c.j]
                e[c.j] = s * two_sig
                lin += abs(val) * two_sig / c.x
            errs.append(e)
            meta.append((f, a, tstar, lin / lim))
    if not errs:
        return {f.key: {"ratio": float("nan"), "linear": float("nan")} for f in spec.figures}
    b = run_batch(sc, np.array(errs), executor=executor)
    for k, (f, a, tstar, lin) in enumerate(meta):
        ratio = float(figure_ratio(f, b.t_s, {n: v[k:k + 1] for n, v in b.columns.items()})[0])
        cur = out.get(f.key)
        if cur is None or ratio > cur["ratio"]:
            out[f.key] = {"ratio": ratio, "linear": float(lin), "critical_time_h": tstar / C.HOUR,
                          "component": QUANTITIES[f.quantity][0][a]}
    for f in spec.figures:
        out.setdefault(f.key, {"ratio": float("nan"), "linear": float("nan")})
    return out


def _figures(res, ctx, spec, comps, allowable, t, mc_series, mc):
    plt = C.plt()
    names = [C.component_name(c.key, c.index) for c in comps]
    vals = [allowable[n]["value"] / allowable[n]["typical"] for n in names]
    lims = [allowable[n]["limited_by"] or "none" for n in names]
    keys = [f.key for f in spec.figures] + ["none"]
    colors = {k: f"C{i}" for i, k in enumerate(keys)}
    fig, ax = plt.subplots(figsize=(10, 5.2), layout="constrained")
    y = np.arange(len(names))
    ax.barh(y, vals, color=[colors[l] for l in lims])
    ax.set_yticks(y, [L.cell(nm, ctx.lang) for nm in names], fontsize=7)
    ax.invert_yaxis()
    ax.set_xscale("log")
    ax.axvline(1.0, color="k", lw=0.8)
    ax.set_xlabel(ctx.t("allowable value / typical value of task 1 (log scale)",
                        "допустимое значение / типовое значение задания 1 (лог. шкала)"))
    ax.set_title(ctx.t(f"Allowable value of each factor alone, specification {spec.name}",
                       f"Допустимое значение каждого фактора в отдельности, требования {spec.name}"))
    for k in keys:
        if k in lims:
            ax.bar(0, 0, color=colors[k], label=ctx.t("limited by ", "ограничивает: ") + L.cell(k, ctx.lang))
    ax.legend(fontsize=7, loc="lower right")
    ax.grid(True, axis="x", alpha=0.3)
    for yi, (n, v) in enumerate(zip(names, vals)):
        a = allowable[n]
        ax.text(v, yi, f" {C.num(a['value'], 3, ctx.lang)} {L.unit(a['unit'], ctx.lang)}", va="center", fontsize=6.5)
    p = C.save(fig, ctx.outdir, "requirements_allowable.png")
    res.add_figure(p, "Allowable value of each factor component alone relative to its typical value; the colour names "
                      "the figure that limits it.",
                   "Допустимое значение каждой составляющей фактора относительно типового; цвет — ограничивающая "
                   "характеристика.")
    # Monte Carlo 2-sigma against the limits
    nf = len(spec.figures)
    ncol = 2
    nrow = math.ceil(nf / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(10, 2.6 * nrow + 0.6), layout="constrained", sharex=True,
                             squeeze=False)  # 2-D also for a spec of one or two figures
    th = t / C.HOUR
    for ax, f in zip(axes.flat, spec.figures):
        q2, rat = mc_series[f.key]
        scale = from_si(1.0, f.unit)
        w = f.window(t)
        ax.plot(th, q2 * scale, color="0.7", lw=1.0, label=ctx.t("2σ outside the figure's window",
                                                                  "2σ вне интервала характеристики"))
        q2w = np.where(w, q2 * scale, np.nan)
        if f.t_to == 0.0:
            ax.plot([0], [q2[0] * scale], "o", color="C0", label=ctx.t("Monte Carlo 2σ", "2σ Монте-Карло"))
        else:
            ax.plot(th, q2w, color="C0", lw=1.5, label=ctx.t("Monte Carlo 2σ", "2σ Монте-Карло"))
        lim = f.limit_at(t) * scale
        if f.t_to == 0.0:
            ax.plot([0], [lim[0]], "rv", label=ctx.t("limit (t = 0)", "норма (t = 0)"))
        else:
            ax.plot(th[w], lim[w], color="C3", ls="--", lw=1.3, label=ctx.t("limit", "норма"))
        ax.set_title(ctx.t(f"{f.key}: {f.title_en}", f.title_ru), fontsize=8)
        ax.set_ylabel(f"[{L.unit(f.unit, ctx.lang)}]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    for ax in axes.flat[nf:]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel(ctx.t("time [h]", "время [ч]"))
    fig.suptitle(ctx.t(f"Budget verification: Monte Carlo ({mc.members} members) 2σ against the {spec.name} limits",
                       f"Проверка бюджета: 2σ по Монте-Карло ({mc.members} реализаций) и нормы {spec.name}"),
                 fontsize=10)
    p = C.save(fig, ctx.outdir, "requirements_montecarlo.png")
    res.add_figure(p, "Monte Carlo 2σ of each figure's quantity with all factors at their budget values, against the "
                      "limit; grey: the same quantity outside the time window in which the figure applies (e.g. the "
                      "ground-speed figure holds over the first hour).",
                   "2σ по Монте-Карло для каждой характеристики при всех факторах на уровне бюджета и норма; серым — "
                   "та же величина вне интервала, на котором задана характеристика (например, путевая скорость — "
                   "в течение первого часа).")


def _conclude(res, spec, comps, allowable, mc_ratio, pred, worst, n, members):
    names = [C.component_name(c.key, c.index) for c in comps]
    txt_en = "; ".join(f"{nm} {C.en(allowable[nm]['value'])} {allowable[nm]['unit']}" for nm in names)
    txt_ru = "; ".join(f"{L.cell(nm, 'ru')} {C.ru(allowable[nm]['value'])} {L.unit(allowable[nm]['unit'], 'ru')}"
                       for nm in names)
    res.conclude(f"Allowable values of the factors alone ({spec.name}): {txt_en}.",
                 f"Допустимые значения факторов в отдельности ({spec.name}): {txt_ru}.")
    vr = [allowable[nm]["verified_ratio"] for nm in names if not allowable[nm]["unlimited_up_to_cap"]]
    if vr:
        res.conclude(f"Each allowable value, run alone, gives {C.en(100 * min(vr))}–{C.en(100 * max(vr))}% of its "
                     "limiting figure (verification runs).",
                     f"Каждое допустимое значение в отдельном расчёте даёт {C.ru(100 * min(vr))}–"
                     f"{C.ru(100 * max(vr))} % нормы по определяющей характеристике (проверочные расчёты).")
    counts = {}
    for nm in names:
        lb = allowable[nm]["limited_by"] or "none"
        counts[lb] = counts.get(lb, 0) + 1
    res.conclude("The figures that limit the factors: " + ", ".join(f"{k} ({v})" for k, v in counts.items()) + ".",
                 "Ограничивающие характеристики: " + ", ".join(f"{L.cell(k, 'ru')} ({v})" for k, v in counts.items()) + ".")
    ratios = {nm: allowable[nm]["value"] / allowable[nm]["typical"] for nm in names}
    tn = min(names, key=lambda nm: ratios[nm])
    ln = max(names, key=lambda nm: ratios[nm])
    res.conclude(f"Against the typical magnitudes of task 1 the tightest requirement is on {tn} (allowable "
                 f"{C.en(ratios[tn])} × typical), the loosest on {ln} ({C.en(ratios[ln])} × typical).",
                 f"По сравнению с типовыми значениями задания 1 самое жёсткое требование — к {L.cell(tn, 'ru')} (допустимое "
                 f"{C.ru(ratios[tn])} × типового), самое мягкое — к {L.cell(ln, 'ru')} ({C.ru(ratios[ln])} × типового).")
    worst_mc = max(mc_ratio, key=mc_ratio.get)
    ok = all(v <= 1.0 for v in mc_ratio.values())
    res.conclude(
        f"Budget with an equal share of variance (2σ_i = A_i/√{n}): the Monte Carlo run of the nonlinear model "
        f"({members} members) gives 2σ of " + ", ".join(f"{k} {C.en(100 * v)}%" for k, v in mc_ratio.items()) +
        " of the limits (linear RSS prediction: " + ", ".join(f"{C.en(100 * pred[k])}%" for k in mc_ratio) + "); "
        + (f"the whole specification is met, the closest figure being {worst_mc}." if ok else
           f"figure {worst_mc} is exceeded ({C.en(100 * mc_ratio[worst_mc])}%)."),
        f"Бюджет с равными долями дисперсии (2σ_i = A_i/√{n}): расчёт методом Монте-Карло по нелинейной модели "
        f"({members} реализаций) даёт 2σ, равные " + ", ".join(f"{L.cell(k, 'ru')} {C.ru(100 * v)} %" for k, v in mc_ratio.items())
        + " норм (линейная оценка (корень из суммы квадратов): " + ", ".join(f"{C.ru(100 * pred[k])} %" for k in mc_ratio) + "); "
        + (f"требования выполнены полностью, ближе всего к норме {L.cell(worst_mc, 'ru')}." if ok else
           f"характеристика {L.cell(worst_mc, 'ru')} превышена ({C.ru(100 * mc_ratio[worst_mc])} %)."))
    ws = {k: v for k, v in worst.items() if math.isfinite(v.get("ratio", float("nan")))}
    if ws:
        wk = max(ws, key=lambda k: ws[k]["ratio"])
        dev = max(abs(v["ratio"] / v["linear"] - 1.0) for v in ws.values() if v["linear"] > 0)
        res.conclude(
            f"Deterministic worst-sign run (all factors at 2σ with the signs that add up at each figure's critical "
            f"time): the largest is {wk} at {C.en(100 * ws[wk]['ratio'])}% of its limit; it agrees with the linear "
            f"sum of the single-factor responses to {C.en(100 * dev, 2)}%. Such a coincidence of all {n} signs is a "
            f"worst case, not a 2σ event (the RSS budget bounds it by √{n} = {C.en(math.sqrt(n))} × limit); a "
            f"worst-case (arithmetic) budget would need 2σ_i = A_i/{n}.",
            f"Детерминированный расчёт с наихудшими знаками (все факторы на уровне 2σ со знаками, складывающимися в "
            f"критический момент каждой характеристики): наибольшая доля — {L.cell(wk, 'ru')}, {C.ru(100 * ws[wk]['ratio'])} % "
            f"нормы; совпадает с линейной суммой откликов на отдельные факторы с точностью {C.ru(100 * dev, 2)} %. "
            f"Совпадение знаков всех {n} факторов — наихудший случай, а не событие уровня 2σ (бюджет по сумме квадратов "
            f"ограничивает его величиной √{n} = {C.ru(math.sqrt(n))} нормы); для гарантированного (арифметического) "
            f"бюджета потребовалось бы 2σ_i = A_i/{n}.")


def default_scenario(quick: bool):
    """8 h (the 802M continuous operation) of level flight at 10 km, 250 m/s from Moscow with
    zig-zag turns (every factor, scale factors and gains too, acts), WGS-84, rk4 with step 1 s
    (quick: 5 s), output every 30 s (quick: 60 s)."""
    return C.cruise_with_turns(8.0, step=5.0 if quick else 1.0, out=60.0 if quick else 30.0)


STUDY = register(Study(
    name="requirements", task=(2,),
    title_en="Requirements on the INS elements for a given accuracy",
    title_ru="Требования к элементам ИНС по заданной точности",
    summary_en="For an accuracy specification (built-in 802M, or the user's TOML): the allowable value of each "
               "factor alone, an error budget for all factors at once, verified by Monte Carlo and a worst-sign run.",
    summary_ru="Для заданных характеристик точности (встроенные 802М или TOML пользователя): допустимое значение "
               "каждого фактора в отдельности и бюджет погрешностей для всех факторов вместе с проверкой методом "
               "Монте-Карло и расчётом с наихудшими знаками.",
    make_default=default_scenario, runner=run))
