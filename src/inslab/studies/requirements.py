"""Task 2: requirements on the INS elements that meet a given accuracy specification.

A specification is a set of *figures*, each a limit on one output quantity over a time
window, all at the same confidence (2 sigma for the built-in 802M of docs/specification.md §8,
where the table of the definitions and their reasons is). How each figure of 802M maps to the
outputs (t the navigation time, from the end of the alignment):

==================  ================================================================================
figure              quantity (Monte Carlo: per member; covariance: the 2 sigma of the same quantity)
==================  ================================================================================
coordinates         radial position error |(dN, dE)| <= 3.7 km * max(t, 1 h)/1 h (2DRMS)
ground_speed        along-track ground-speed error W~ - W = |v + dv| - |v| (v the true ground
                    velocity; at rest, |v| < 1 m/s, |dv|) <= 4 m/s over the first hour; the
                    covariance's is u.dv, u = v/|v| (2DRMS of dv at rest)
vertical            deviation of the vertical sqrt(alpha_x^2 + alpha_y^2) <= 0.1 deg (2DRMS)
heading_drift       |H(t) - H(0)| <= 0.1 deg * max(t, 1 h)/1 h, H = d_chi + alpha_z the heading of the
                    platform's azimuth reference against true north (with [alignment] H(0) is not
                    zero and correlates with H(t): Var H(t) + Var H(0) - 2 Cov(H(t), H(0)))
parking_heading     |H(0)| <= 0.25 deg: the result of the alignment (double gyrocompassing)
attitude_output     roll, pitch, heading output errors of the gimbal model (J (alpha, d_chi)) plus
                    each channel's pick-off error, analogue (e_a) and digital (e_a + e_d): each of
                    the six channels <= 0.5 deg
==================  ================================================================================

The study (``run``): a flight of 8 h from Moscow (take-off, climb, cruise, descent, landing)
after double gyrocompassing; one budget for every error (:mod:`.budget`: the factor
components, the noise kinds, the pick-offs, allocated by a convex program against every figure
at every time of its window), beside the equal split; verified by a Monte Carlo of the whole
chain (each member aligned with its own factors and noise, then the flight, pick-offs drawn per
member) against the covariance's 2 sigma inside a chi-square band.

The old nonlinear search of each factor's allowable value alone (:func:`find_allowable`) and
its equal-share budget (:func:`budget`, 2 sigma_i = A_i / sqrt(N), navigating from the budget's
initial errors without an alignment) stay for their callers (the alignment study).

A user's specification is a TOML file (or dict)::

    name = "my INS"
    duration = "8 h"
    [figures.coordinates]
    quantity = "position"        # position | speed | velocity | tilt | heading | heading_drift | attitude
    limit = "3.7 km"
    growth = "per_hour"          # or "constant" (default)
    [figures.ground_speed]
    quantity = "speed"           # the along-track ground-speed error ("velocity": |dv|)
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
from inslab.errors import FACTORS, N_ERROR_PARAMS, ErrorFactors, flat_index  # noqa: F401
from inslab.scenario import NoiseSettings, Scenario
from inslab.studies._base import Context, Study, StudyResult, register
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
    r = evaluate(spec, b.t_s, figure_columns(sc, b.t_s, b.columns))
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
    :class:`ErrorFactors`, the searched components). The members navigate from the budget's
    initial errors: an ``[alignment]`` of ``sc`` is not simulated."""
    sc = sc.replace(alignment=None)
    comps = find_allowable(sc, spec, executor=executor)
    sig = np.zeros(N_ERROR_PARAMS)
    for c in comps:
        sig[c.j] = equal_share_sigma(c.x, spec, len(comps))
    return ErrorFactors.from_packed(sig), comps


#: members of the verification Monte Carlo (quick, full) and its seed
MEMBERS = (2000, 4000)
SEED = 802
#: the verification band: a correct implementation falls outside it with probability < ALPHA
ALPHA = 1e-4


def mc_band(members: int, comparisons: int, alpha: float = ALPHA) -> tuple[float, float]:
    """The band of (Monte Carlo 2σ) / (covariance 2σ) of one zero-mean scalar from ``members``
    members: sqrt of the central 1 - alpha/comparisons of chi-square(n)/n (a 2DRMS of two
    components has at least n degrees of freedom: its band is narrower, this one holds)."""
    from scipy.stats import chi2

    a = alpha / max(comparisons, 1)
    return (math.sqrt(chi2.ppf(a / 2, members) / members), math.sqrt(chi2.isf(a / 2, members) / members))


def verify(bud, members: int, seed: int = SEED, executor=None, progress=None) -> dict:
    """The Monte Carlo of the whole chain at the allocated σ: every member aligned with its own
    constants and noise stream (the allocated intensities), then the flight; its pick-offs drawn
    (e_a, e_d) and added to the output errors of the gimbal model. Per figure: the MC 2σ series,
    the covariance's (from the unit contributions at the allocation), the largest ratio of each
    to the limit, and the ratio MC/covariance at the covariance's critical time with its band."""
    from inslab import gimbals
    from inslab.studies import budget as B

    spec, srcs, sig = bud.spec, bud.sources, bud.allocation.sigma
    sc = B.budget_scenario(bud.scenario, srcs, sig)
    mc = monte_carlo(sc, B.constant_sigmas(srcs, sig), members, seed, executor=executor, progress=progress)
    draws = gimbals.draw_pickoffs(B.pickoff_sigmas(srcs, sig), members, seed + 1)
    cols = figure_columns(sc, mc.t_s, mc.columns, bud.truth, draws)
    t = mc.t_s
    cov2 = bud.contributions.two_sigma(sig)
    lo, hi = mc_band(members, len(spec.figures))
    out = {}
    for f in spec.figures:
        q2, rat = mc_ratio_series(f, t, cols)
        w = f.window(t)
        crat = cov2[f.key] / f.limit_at(t)
        j = int(np.flatnonzero(w)[np.argmax(crat[w])])
        agree = float(q2[j] / cov2[f.key][j]) if cov2[f.key][j] > 0 else float("nan")
        out[f.key] = {"mc_two_sigma": q2, "cov_two_sigma": cov2[f.key], "mc_ratio": float(np.nanmax(rat)),
                      "cov_ratio": float(np.max(crat[w])), "critical_time_s": float(t[j]),
                      "mc_over_cov": agree, "band": (lo, hi), "agrees": bool(lo <= agree <= hi)}
    return {"t_s": t, "figures": out, "members": members, "seed": seed, "band": (lo, hi)}


def run(base, ctx: Context) -> StudyResult:
    from inslab.studies import budget as B
    from inslab.errormodel.covariance import covariance

    spec = load_spec(ctx.options.get("spec"))
    res = StudyResult("requirements")
    sc = C.with_duration(base.replace(errors=ErrorFactors(), noise=NoiseSettings()), spec.duration)
    if sc.alignment is not None and sc.alignment.model != "small_angle":
        # the budget allots the accelerometer errors freely: members beyond the exact platform's
        # tilt limit of gyrocompassing (docs/alignment.md) would leave the linear budget's
        # domain; the members align with the small-angle model, whose linearisation the
        # covariance is (the exact model agrees with it below that limit)
        from dataclasses import replace as _replace

        sc = sc.replace(alignment=_replace(sc.alignment, model="small_angle"))
    quick = ctx.quick
    d_en, d_ru = C.describe(sc)
    al_en = (f"; alignment {sc.alignment.mode} ({sc.alignment.model} platform model, step {sc.alignment.step:g} s) "
             "before the navigation") if sc.alignment is not None else "; no alignment"
    al_ru = (f"; выставка {sc.alignment.mode} (модель платформы {sc.alignment.model}, шаг {sc.alignment.step:g} с) "
             "перед навигацией") if sc.alignment is not None else "; без выставки"
    res.method(f"Scenario: {d_en}{al_en}; the scenario's own errors and noise are not used (the study sets them).",
               f"Сценарий: {d_ru}{al_ru}; собственные погрешности и шумы сценария не используются (их задаёт "
               "исследование).")
    res.method(f"Specification {spec.name} ({spec.sigma:g}σ), checked over {C.en(spec.duration / C.HOUR)} h of "
               "navigation. Figures: " + "; ".join(f"{f.key}: {f.mapping_en}" for f in spec.figures) + ".",
               f"Требования {spec.name} ({spec.sigma:g}σ), проверка на интервале {C.ru(spec.duration / C.HOUR)} ч "
               "навигации. Характеристики: " + "; ".join(f"{L.cell(f.key, 'ru')}: {f.mapping_ru}"
                                                        for f in spec.figures) + ".")
    for a, b in zip(spec.notes_en, spec.notes_ru):
        res.method(a[0].upper() + a[1:] + ".", b[0].upper() + b[1:] + ".")
    res.method("One budget for every error (inslab.studies.budget): the factor components (with the alignment not "
               "the tilt and azimuth: it sets them), the noise kinds (gyro ARW, gyro bias instability T = 1 h, "
               "accelerometer VRW and bias instability, every axis alike) and the attitude pick-offs (analogue e_a "
               "and digital converter e_d per channel). One covariance run at reference values gives each source's "
               "unit contribution to every figure's variance at every time; the allocation maximises Σ log σ_i "
               "(the geometric mean of the allowed values, weights 1) subject to every figure's 2σ ≤ its limit at "
               "every time of its window (SLSQP, analytic gradients, KKT checked). The equal split (σ_i = alone-"
               "allowable/√K) is shown beside it.",
               "Единый бюджет для всех погрешностей (inslab.studies.budget): составляющие факторов (при выставке — "
               "без наклонов и азимута: их задаёт выставка), виды шумов (ARW гироскопов, нестабильность дрейфа "
               "T = 1 ч, VRW и нестабильность смещения акселерометров, все оси одинаково) и ошибки датчиков "
               "выдачи углов (аналоговый e_a и цифровой преобразователь e_d каждого канала). Один ковариационный "
               "расчёт при опорных значениях даёт единичный вклад каждого источника в дисперсию каждой "
               "характеристики в каждый момент; распределение максимизирует Σ log σ_i (среднее геометрическое "
               "допустимых значений, веса 1) при 2σ каждой характеристики ≤ нормы в каждый момент её интервала "
               "(SLSQP, аналитические градиенты, проверка условий ККТ). Для сравнения — равное распределение "
               "(σ_i = допустимое в отдельности/√K).")
    weights = ctx.options.get("weights")
    bud = B.solve(spec, sc, weights)
    al = bud.allocation
    srcs = bud.sources
    # a fresh covariance run at the allocation (the linearity of the unit contributions)
    sig = al.sigma
    cov = covariance(B.budget_scenario(sc, srcs, sig), B.constant_sigmas(srcs, sig))
    r_alloc = bud.contributions.ratios(sig)
    r_equal = bud.contributions.ratios(al.equal)
    members = MEMBERS[0] if quick else MEMBERS[1]
    with ctx.members_progress("requirements: Monte Carlo of the whole chain (alignment, flight)", members) as bar:
        ver = verify(bud, members, SEED, ctx.executor, bar)
    binding = bud.binding()
    # tables
    rows = {k: [] for k in ("source", "kind", "unit", "sigma", "two_sigma", "equal_split_sigma", "alone_two_sigma",
                            "to_equal_split", "at_cap")}
    for i, s in enumerate(srcs):
        rows["source"].append(s.name)
        rows["kind"].append(s.kind)
        rows["unit"].append(s.unit)
        rows["sigma"].append(sig[i] / s.scale)
        rows["two_sigma"].append(spec.sigma * sig[i] / s.scale)
        rows["equal_split_sigma"].append(al.equal[i] / s.scale)
        rows["alone_two_sigma"].append(spec.sigma * al.alone[i] / s.scale if np.isfinite(al.alone[i]) else float("inf"))
        rows["to_equal_split"].append(sig[i] / al.equal[i])
        rows["at_cap"].append(bool(al.capped[i]))
    res.add_table("allocation", rows, f"One budget for every error ({spec.name}): the allocated 1σ of every source "
                  "beside the equal split",
                  f"Единый бюджет погрешностей ({spec.name}): распределённые 1σ всех источников и равное распределение",
                  {"source": "источник", "kind": "вид", "unit": "ед.", "sigma": "σ", "two_sigma": "2σ",
                   "equal_split_sigma": "σ (равные доли)", "alone_two_sigma": "2σ в отдельности",
                   "to_equal_split": "σ / σ равных долей", "at_cap": "на пределе"})
    vrows = {k: [] for k in ("figure", "limit", "unit", "covariance_two_sigma", "mc_two_sigma", "cov_ratio",
                             "mc_ratio", "margin", "mc_over_cov", "within_band", "equal_split_ratio", "binding_sources")}
    for f in spec.figures:
        v = ver["figures"][f.key]
        j = int(np.argmin(np.abs(ver["t_s"] - v["critical_time_s"])))
        u = from_si(1.0, f.unit)
        vrows["figure"].append(f.key)
        vrows["limit"].append(from_si(f.limit, f.unit))
        vrows["unit"].append(f.unit + ("/h" if f.growth == "per_hour" else ""))
        vrows["covariance_two_sigma"].append(float(v["cov_two_sigma"][j] * u))
        vrows["mc_two_sigma"].append(float(v["mc_two_sigma"][j] * u))
        vrows["cov_ratio"].append(v["cov_ratio"])
        vrows["mc_ratio"].append(v["mc_ratio"])
        vrows["margin"].append(1.0 - v["mc_ratio"])
        vrows["mc_over_cov"].append(v["mc_over_cov"])
        vrows["within_band"].append(v["agrees"])
        vrows["equal_split_ratio"].append(r_equal[f.key])
        top = sorted(binding.get(f.key, {}).items(), key=lambda kv: -kv[1])[:4]
        vrows["binding_sources"].append(", ".join(f"{k} {100 * x:.0f}%" for k, x in top) if top else "—")
    lo, hi = ver["band"]
    res.add_table("verification", vrows,
                  f"The {spec.name} figures at the allocation: covariance and Monte Carlo ({members} members, seed "
                  f"{SEED}) 2σ at the covariance's critical time, largest ratio to the limit over the window, margin, "
                  f"MC/covariance (band [{lo:.3f}, {hi:.3f}]), the equal split's ratio, the binding sources' shares",
                  f"Характеристики {spec.name} при распределённом бюджете: 2σ по ковариации и Монте-Карло ({members} "
                  f"реализаций, начальное число {SEED}) в критический момент, наибольшее отношение к норме, запас, "
                  f"Монте-Карло/ковариация (полоса [{lo:.3f}, {hi:.3f}]), отношение при равных долях, доли "
                  "определяющих источников",
                  {"figure": "характеристика", "limit": "норма", "unit": "ед.", "covariance_two_sigma": "2σ ковариация",
                   "mc_two_sigma": "2σ Монте-Карло", "cov_ratio": "ковариация / норма", "mc_ratio": "Монте-Карло / норма",
                   "margin": "запас", "mc_over_cov": "Монте-Карло / ковариация", "within_band": "в полосе",
                   "equal_split_ratio": "равные доли / норма", "binding_sources": "определяющие источники"})
    res.data = {
        "spec": spec.as_dict(), "scenario": sc.to_dict(),
        "allocation": {s.name: {"sigma": float(sig[i] / s.scale), "unit": s.unit, "kind": s.kind,
                                "equal_split": float(al.equal[i] / s.scale), "at_cap": bool(al.capped[i]),
                                "feeds": bool(al.feeds[i])} for i, s in enumerate(srcs)},
        "solver": {"success": al.success, "message": al.message, "iterations": al.iterations,
                   "kkt_residual": al.kkt_residual, "active_constraints": int(al.active.size),
                   "weights": "1 each" if weights is None else dict(weights)},
        "binding": binding,
        "covariance_ratio": r_alloc, "equal_split_ratio": r_equal,
        "covariance_ratio_rerun": _rerun_ratios(spec, cov, bud),
        "verification": {"members": members, "seed": SEED, "alpha": ALPHA, "band": [lo, hi],
                         "figures": {k: {kk: vv for kk, vv in v.items() if kk not in ("mc_two_sigma", "cov_two_sigma")}
                                     for k, v in ver["figures"].items()},
                         "within_spec": all(v["mc_ratio"] <= hi for v in ver["figures"].values()),
                         "agrees": all(v["agrees"] for v in ver["figures"].values())},
    }
    _plots(res, ctx, spec, bud, ver, members)
    _conclusions(res, spec, bud, ver, r_alloc, r_equal, binding, members)
    return res


def _rerun_ratios(spec, cov, bud) -> dict:
    """The figures' ratios from a fresh covariance run at the allocation (every source at its
    allocated value at once), pick-offs added: equal to the unit contributions' by linearity."""
    from inslab.studies import budget as B

    srcs, sig = bud.sources, bud.allocation.sigma
    pk = B.pickoff_sigmas(srcs, sig)
    out = {}
    t = cov.t_s
    for f in spec.figures:
        w = f.window(t)
        best = 0.0
        for comp in B.figure_components(f, cov, bud.truth):
            v = sum(np.sum(x, axis=1) for x in cov.row_variance(comp.rows, comp.start_rows).values())
            v = v + sum(pk[d, c] ** 2 for d, c in comp.pickoffs)
            best = max(best, float(np.max(spec.sigma * np.sqrt(v[w]) / f.limit_at(t[w]))))
        out[f.key] = best
    return out


def _plots(res, ctx, spec, bud, ver, members):
    plt = C.plt()
    al, srcs = bud.allocation, bud.sources
    fig, ax = plt.subplots(figsize=(10, 7.5), layout="constrained")
    y = np.arange(len(srcs))
    ratio = al.sigma / np.where(np.isfinite(al.alone), al.alone, al.sigma)
    eq = al.equal / np.where(np.isfinite(al.alone), al.alone, al.equal)
    ax.barh(y - 0.2, ratio, height=0.4, color=["0.6" if c else "C0" for c in al.capped],
            label=ctx.t("allocated (grey: at its cap)", "распределённое (серым — на пределе)"))
    ax.barh(y + 0.2, eq, height=0.4, color="C1", label=ctx.t("equal split", "равные доли"))
    ax.set_yticks(y, [s.name for s in srcs], fontsize=7)
    ax.invert_yaxis()
    ax.set_xscale("log")
    ax.set_xlabel(ctx.t("1σ / the source's largest 1σ alone", "1σ / наибольшее 1σ источника в отдельности"))
    ax.set_title(ctx.t(f"One budget for every error, {spec.name}", f"Единый бюджет погрешностей, {spec.name}"))
    ax.grid(True, axis="x", alpha=0.3)
    ax.legend(fontsize=8)
    p = C.save(fig, ctx.outdir, "requirements_allocation.png")
    res.add_figure(p, "Each source's allocated 1σ and its equal-split 1σ relative to the largest 1σ it may have alone "
                      "(the budget favours the sources that feed only loose figures).",
                   "Распределённое 1σ каждого источника и 1σ при равных долях относительно наибольшего 1σ в "
                   "отдельности (бюджет даёт больше источникам, влияющим только на нежёсткие характеристики).")
    nf = len(spec.figures)
    nrow = math.ceil(nf / 2)
    fig, axes = plt.subplots(nrow, 2, figsize=(10, 2.6 * nrow + 0.6), layout="constrained", sharex=True,
                             squeeze=False)
    t = ver["t_s"]
    th = t / C.HOUR
    for ax, f in zip(axes.flat, spec.figures):
        v = ver["figures"][f.key]
        sc_ = from_si(1.0, f.unit)
        w = f.window(t)
        if f.t_to == 0.0:
            ax.plot([0], [v["mc_two_sigma"][0] * sc_], "o", color="C0", label=ctx.t("Monte Carlo 2σ", "2σ Монте-Карло"))
            ax.plot([0], [v["cov_two_sigma"][0] * sc_], "x", color="C2", label=ctx.t("covariance 2σ", "2σ ковариация"))
            ax.plot([0], [f.limit * sc_], "rv", label=ctx.t("limit (t = 0)", "норма (t = 0)"))
        else:
            ax.plot(th, np.where(w, v["mc_two_sigma"], np.nan) * sc_, color="C0", lw=1.5,
                    label=ctx.t("Monte Carlo 2σ", "2σ Монте-Карло"))
            ax.plot(th, np.where(w, v["cov_two_sigma"], np.nan) * sc_, color="C2", lw=1.0, ls=":",
                    label=ctx.t("covariance 2σ", "2σ ковариация"))
            ax.plot(th[w], f.limit_at(t[w]) * sc_, color="C3", ls="--", lw=1.3, label=ctx.t("limit", "норма"))
        ax.set_title(ctx.t(f"{f.key}: {f.title_en}", f.title_ru), fontsize=8)
        ax.set_ylabel(f"[{L.unit(f.unit, ctx.lang)}]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    for ax in axes.flat[nf:]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel(ctx.t("navigation time [h]", "время навигации [ч]"))
    fig.suptitle(ctx.t(f"The budget's figures: Monte Carlo ({members} members) and covariance 2σ, {spec.name} limits",
                       f"Характеристики бюджета: 2σ по Монте-Карло ({members} реализаций) и ковариации, нормы "
                       f"{spec.name}"), fontsize=10)
    p = C.save(fig, ctx.outdir, "requirements_montecarlo.png")
    res.add_figure(p, "Each figure's 2σ at the allocated budget: the Monte Carlo of the whole chain (alignment with "
                      "noise, the flight, pick-offs) and the covariance, against the limit over the figure's window.",
                   "2σ каждой характеристики при распределённом бюджете: Монте-Карло всей цепочки (выставка с шумами, "
                   "полёт, ошибки датчиков) и ковариационный анализ, и норма на интервале характеристики.")


def _conclusions(res, spec, bud, ver, r_alloc, r_equal, binding, members):
    al, srcs = bud.allocation, bud.sources
    names = {s.name: i for i, s in enumerate(srcs)}

    def val(n, lang="en"):
        s = srcs[names[n]]
        f = C.en if lang == "en" else C.ru
        return (f"{n if lang == 'en' else L.cell(n, 'ru')} {f(al.sigma[names[n]] / s.scale)} "
                f"{s.unit if lang == 'en' else L.unit(s.unit, 'ru')}")

    main = [n for n in ("gyro_drift[0]", "gyro_drift[2]", "accel_bias[0]", "gyro_arw", "gyro_bias_instability",
                        "accel_bias_instability", "heading_pickoff_analogue", "heading_pickoff_digital") if n in names]
    bf = sorted(binding)
    res.conclude(f"{spec.name} allows at once (1σ): " + "; ".join(val(n) for n in main) + " (all sources: the "
                 "allocation table). Binding figures: " + (", ".join(bf) or "none") + f"; the KKT gradient balance "
                 f"holds to {al.kkt_residual:.1e}.",
                 f"{spec.name} допускает одновременно (1σ): " + "; ".join(val(n, "ru") for n in main) + " (все "
                 "источники — в таблице распределения). Определяющие характеристики: "
                 + (", ".join(L.cell(k, "ru") for k in bf) or "нет") + f"; баланс градиентов ККТ выполнен с "
                 f"точностью {al.kkt_residual:.1e}.")
    capped = [s.name for s, c, fd in zip(srcs, al.capped, al.feeds) if c]
    if capped:
        res.conclude("At their caps (they feed no figure, or too little to bind on this flight): " + ", ".join(capped)
                     + ".", "На пределе диапазона (не влияют на характеристики или влияют слишком слабо в этом полёте): "
                     + ", ".join(L.cell(n, "ru") for n in capped) + ".")
    ok = all(v["mc_ratio"] <= ver["band"][1] for v in ver["figures"].values())
    res.conclude(
        f"Monte Carlo of the whole chain ({members} members): " + ", ".join(
            f"{k} {C.en(100 * v['mc_ratio'])}% (covariance {C.en(100 * v['cov_ratio'])}%)"
            for k, v in ver["figures"].items()) + " of the limits; " + (
            "every figure within its limit inside the sampling band." if ok else "a figure exceeds the band."),
        f"Монте-Карло всей цепочки ({members} реализаций): " + ", ".join(
            f"{L.cell(k, 'ru')} {C.ru(100 * v['mc_ratio'])} % (ковариация {C.ru(100 * v['cov_ratio'])} %)"
            for k, v in ver["figures"].items()) + " норм; " + (
            "все характеристики в норме с учётом выборочной полосы." if ok else "характеристика выходит за полосу."))
    res.conclude("The equal split (the previous budget) uses " + ", ".join(
        f"{k} {C.en(100 * v)}%" for k, v in r_equal.items()) + " of the limits: it leaves every figure below its "
        "limit and so asks more of every source than needed.",
        "Равное распределение (прежний бюджет) использует " + ", ".join(
            f"{L.cell(k, 'ru')} {C.ru(100 * v)} %" for k, v in r_equal.items()) + " норм: все характеристики ниже "
        "норм, требования ко всем источникам жёстче необходимого.")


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


STUDY = register(Study(
    name="requirements", task=(2,),
    title_en="Requirements on the INS elements for a given accuracy",
    title_ru="Требования к элементам ИНС по заданной точности",
    summary_en="For an accuracy specification (built-in 802M, or the user's TOML), on a flight of 8 h after double "
               "gyrocompassing: one error budget for every source (factor components, sensor noise, attitude "
               "pick-offs) from a convex allocation on the covariance, beside the equal split, verified by a Monte "
               "Carlo of the whole chain.",
    summary_ru="Для заданных характеристик точности (встроенные 802М или TOML пользователя), в полёте 8 ч после "
               "двойного гирокомпасирования: единый бюджет всех источников погрешностей (составляющие факторов, "
               "шумы датчиков, датчики выдачи углов) по выпуклой задаче распределения на ковариации, рядом — равное "
               "распределение, с проверкой методом Монте-Карло всей цепочки.",
    make_default=default_scenario, runner=run))
