"""Task 4: the errors over 24 hours, numeric against analytic; the three periods.

Parked for 24 h. Drifts (x, y gyros 0.01 deg/h, azimuth gyro 0.05 deg/h) and alignment errors
(tilts 1', azimuth 5') are run one at a time with the direct model and compared with the
closed forms of :mod:`inslab.errormodel.closed_forms` ("foucault": the exact solution of the
linear error equations at rest on a sphere; "earth_rate": the 24-hour solution without the
free Schuler oscillation), when that module is present.

The periods are measured from the data, not assumed: an initial velocity error (0.1 m/s
north) excites the free oscillation alone, z = dN + i dE = A e^{i w1 t} + B e^{i w2 t} with
w1,2 = U sin(phi) +- nu' (the Schuler oscillation whose plane turns clockwise, seen from above in
the northern hemisphere, at the Foucault rate);
a least-squares fit of complex exponentials (started from the FFT peaks) gives nu' = (w1 - w2)/2
and U sin(phi) = |w1 + w2|/2, so the Schuler period 2 pi/nu' and the Foucault period
2 pi/(U sin phi). A drift of the y gyro (perpendicular to the Earth's axis) makes psi turn with
the Earth: a fit of constant + e^{+-i w3 t} + the two Schuler modes to its position error,
started from a scan of periods 6-96 h (not from the Earth rate it is to measure), gives the
Earth period 2 pi / w3 (one sidereal day, 23.93 h).
"""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import least_squares

from inslab.errors import ErrorFactors
from inslab.mechanization.common import true_earth
from inslab.scenario import Motion
from inslab.simulation import simulate
from inslab.studies._base import Context, Study, StudyResult, register
from inslab.studies import _common as C

SIDEREAL_DAY = 2 * math.pi / C.U


def theory_periods(ell, lat: float, h: float = 0.0) -> dict:
    """The periods of the error equations at rest at latitude ``lat`` [rad], height ``h`` [m]
    on the Earth ``ell`` (an :class:`inslab.earth.Ellipsoid`): ``schuler_s`` = 2π √(R/g) with
    R = √((M + h)(N + h)) and g the normal gravity, ``foucault_s`` = 2π / (U |sin φ|) (inf on
    the equator) [s]; and that ``radius_m`` R [m] and ``gravity_mps2`` g [m/s²]."""
    m_r = float(ell.meridian_radius(lat)) + h
    n_r = float(ell.prime_vertical_radius(lat)) + h
    g = float(ell.normal_gravity(lat, h))
    r_mean = math.sqrt(m_r * n_r)
    return {"schuler_s": 2 * math.pi * math.sqrt(r_mean / g),
            "foucault_s": 2 * math.pi / (C.U * abs(math.sin(lat))) if math.sin(lat) != 0 else float("inf"),
            "radius_m": r_mean, "gravity_mps2": g}

#: the runs: name -> (title en, title ru, ErrorFactors)
RUNS = {
    "drift_x": ("x gyro drift 0.01 °/h", "дрейф гироскопа x 0,01 °/ч", ErrorFactors(gyro_drift=(0.01 * C.DEG_H, 0, 0))),
    "drift_y": ("y gyro drift 0.01 °/h", "дрейф гироскопа y 0,01 °/ч", ErrorFactors(gyro_drift=(0, 0.01 * C.DEG_H, 0))),
    "drift_z": ("azimuth gyro drift 0.05 °/h", "дрейф азимутального гироскопа 0,05 °/ч",
                ErrorFactors(gyro_drift=(0, 0, 0.05 * C.DEG_H))),
    "tilt_x": ("tilt α_x(0) = 1′", "наклон α_x(0) = 1′", ErrorFactors(tilt=(C.ARCMIN, 0))),
    "tilt_y": ("tilt α_y(0) = 1′", "наклон α_y(0) = 1′", ErrorFactors(tilt=(0, C.ARCMIN))),
    "azimuth": ("azimuth α_z(0) = 5′", "азимут α_z(0) = 5′", ErrorFactors(azimuth=5 * C.ARCMIN)),
    "velocity": ("velocity δV_ξ(0) = 0.1 m/s", "скорость δV_ξ(0) = 0,1 м/с", ErrorFactors(velocity=(0.1, 0))),
}
KINDS = ("foucault", "earth_rate")


def default_scenario(quick: bool):
    """Parked at Moscow (55.75 N, 37.62 E), track 0 (xi north, eta west), WGS-84, 24 h, rk4
    with step 1 s (quick: 5 s), output every 60 s."""
    return C.parked(55.75, 37.62, 0.0, hours=24.0, step=5.0 if quick else 1.0, out=60.0, integrator="rk4")


# -- frequency measurement -----------------------------------------------------------------
def _design(t, omegas, const=True):
    cols = [np.exp(1j * w * t) for w in omegas]
    if const:
        cols.append(np.ones_like(t, dtype=complex))
    return np.column_stack(cols)


def fit_exponentials(t, z, omegas0, const=True):
    """Least-squares fit of z(t) = sum_k A_k exp(i w_k t) (+ const) over the frequencies w_k
    (the amplitudes solved linearly at each step). Returns (omegas, amplitudes, rms residual / rms z)."""
    t = np.asarray(t, dtype=float)
    z = np.asarray(z, dtype=complex)
    scale = np.array([w if abs(w) > 1e-9 else 1e-9 for w in omegas0], dtype=float)

    def resid(p):
        A = _design(t, p * scale, const)
        coef, *_ = np.linalg.lstsq(A, z, rcond=None)
        r = A @ coef - z
        return np.concatenate([r.real, r.imag])

    sol = least_squares(resid, np.ones(len(omegas0)), x_scale=1.0, xtol=1e-14, ftol=1e-14, gtol=1e-14)
    om = sol.x * scale
    A = _design(t, om, const)
    coef, *_ = np.linalg.lstsq(A, z, rcond=None)
    rel = float(np.sqrt(np.mean(np.abs(A @ coef - z) ** 2)) / np.sqrt(np.mean(np.abs(z) ** 2)))
    return om, coef, rel


def fft_peaks(t, z, n_peaks=2, pad=16):
    """Angular frequencies [rad/s] of the largest peaks of the windowed, zero-padded FFT of z."""
    dt = float(t[1] - t[0])
    n = len(z)
    w = np.hanning(n)
    zz = (z - np.mean(z)) * w
    N = pad * n
    spec = np.fft.fft(zz, N)
    freqs = np.fft.fftfreq(N, dt) * 2 * np.pi
    mag = np.abs(spec)
    order = np.argsort(mag)[::-1]
    peaks = []
    min_sep = 4 * 2 * np.pi / (n * dt)
    for k in order:
        if mag[k] <= 0:
            break
        if all(abs(freqs[k] - p) > min_sep for p in peaks):
            peaks.append(freqs[k])
        if len(peaks) == n_peaks:
            break
    return np.array(peaks), freqs, mag


#: periods [h] the Earth-period scan covers (log-spaced): far below and far above one day
SCAN_PERIODS_H = (6.0, 96.0)


def scan_pair_frequency(t, z, fixed, periods_h=SCAN_PERIODS_H, n=241):
    """Starting value [rad/s] for the frequency w of a pair exp(+-i w t): the w, on a
    log-spaced grid of periods ``periods_h`` [h], with the smallest residual of the linear
    least-squares fit of const + exp(+-i w t) + exp(i w_k t) (w_k in ``fixed``)."""
    t = np.asarray(t, dtype=float)
    z = np.asarray(z, dtype=complex)
    best, best_w = np.inf, None
    for period in np.geomspace(periods_h[0] * 3600.0, periods_h[1] * 3600.0, n):
        w = 2 * math.pi / period
        A = _design(t, [w, -w, *fixed], True)
        coef, *_ = np.linalg.lstsq(A, z, rcond=None)
        r = float(np.sum(np.abs(A @ coef - z) ** 2))
        if r < best:
            best, best_w = r, w
    return best_w


def measure_periods(t, zv, zd):
    """Schuler, Foucault and Earth periods [s] from the velocity-error run ``zv`` and the
    y-drift run ``zd`` (complex dN + i dE). Returns a dict with the fitted frequencies."""
    pk, _, _ = fft_peaks(t, zv, 2)
    om, _, rel_v = fit_exponentials(t, zv, sorted(pk), const=True)
    w1, w2 = max(om), min(om)
    nu_p = (w1 - w2) / 2.0
    us = abs(w1 + w2) / 2.0
    # Earth rate: const + exp(+-i w3 t) + the two Schuler modes (all frequencies free), the
    # fit started from the data (a scan of the residual), not from the Earth rate it measures
    w3_0 = scan_pair_frequency(t, zd, [w1, w2])
    om2, _, rel_d = fit_exponentials(t, zd, [w3_0, -w3_0, w1, w2], const=True)
    w3 = float(np.mean(np.abs(om2[:2])))
    return {"schuler_s": 2 * math.pi / nu_p, "foucault_s": 2 * math.pi / us if us > 0 else float("inf"),
            "earth_s": 2 * math.pi / w3, "w1": float(w1), "w2": float(w2), "w3_pair": [float(x) for x in om2[:2]],
            "fit_residual_velocity_run": rel_v, "fit_residual_drift_run": rel_d}


def run(base, ctx: Context) -> StudyResult:
    res = StudyResult("day")
    sc0 = C.with_duration(base.replace(errors=ErrorFactors(), motion=Motion("parked")), 24 * C.HOUR)
    cf_fn, why = C.optional("inslab.errormodel.closed_forms", "closed_form")
    d_en, d_ru = C.describe(sc0)
    res.method(f"Scenario: {d_en}. Each factor alone: " + "; ".join(v[0] for v in RUNS.values()) + ".",
               f"Сценарий: {d_ru}. Каждый фактор отдельно: " + "; ".join(v[1] for v in RUNS.values()) + ".")
    if cf_fn is not None:
        res.method("Analytic solutions: the closed forms of the error equations at rest on a sphere of radius R_E — "
                   "'foucault' (exact for the linear model: Schuler oscillation, its Foucault rotation and the 24-hour "
                   "terms) and 'earth_rate' (the 24-hour solution without the free Schuler oscillation).",
                   "Аналитические решения: решения уравнений ошибок в покое на сфере радиуса R_E в замкнутом виде — "
                   "«Фуко» (точное для линейной модели: колебания Шулера, их поворот Фуко и суточные члены) и "
                   "«суточное» (суточное решение без свободных колебаний Шулера).")
    else:
        res.method(f"The closed forms (inslab.errormodel) are not available ({why}); only the direct model is run.",
                   f"Аналитические решения (inslab.errormodel) недоступны ({why}); выполнено только прямое "
                   "моделирование.")
    lat = sc0.start.latitude
    per = theory_periods(true_earth(sc0), lat, sc0.start.altitude)
    r_mean, g = per["radius_m"], per["gravity_mps2"]
    theory = {"schuler_s": per["schuler_s"], "foucault_s": per["foucault_s"],
              "earth_s": SIDEREAL_DAY, "sin_lat": math.sin(lat)}
    results = {}
    res.cells_ru.update({v[0]: v[1] for v in RUNS.values()})
    rows = {k: [] for k in ("run", "peak_north_km", "peak_east_km", "north_24h_km", "east_24h_km",
                            "foucault_rel_diff", "earth_rate_rel_diff")}
    for name, (ten, tru, err) in RUNS.items():
        sc = sc0.replace(errors=err)
        r = simulate(sc)
        cls = {}
        if cf_fn is not None:
            for kind in KINDS:
                try:
                    cf = cf_fn(sc, kind)
                except Exception:  # a kind that fails is reported as missing
                    cf = None
                cls[kind] = None if cf is None else cf.columns
        results[name] = (r.t_s, r.columns, cls)
        rows["run"].append(ten)
        rows["peak_north_km"].append(float(np.max(np.abs(r["err_north_m"]))) / 1e3)
        rows["peak_east_km"].append(float(np.max(np.abs(r["err_east_m"]))) / 1e3)
        rows["north_24h_km"].append(float(r["err_north_m"][-1]) / 1e3)
        rows["east_24h_km"].append(float(r["err_east_m"][-1]) / 1e3)
        for kind in KINDS:
            c = cls.get(kind)
            if c is None:
                rows[f"{kind}_rel_diff"].append(float("nan"))
            else:
                vals = []
                for q in ("err_north_m", "err_east_m"):
                    peak = float(np.max(np.abs(r[q])))
                    if peak > 0:
                        vals.append(float(np.max(np.abs(np.asarray(c[q]) - r[q]))) / peak)
                rows[f"{kind}_rel_diff"].append(max(vals) if vals else float("nan"))
    res.add_table("day_errors", rows, "Errors over 24 h parked: direct model and the difference of the analytic "
                  "solutions from it (max |analytic − direct| / max |direct|)",
                  "Ошибки за 24 ч на стоянке: прямое моделирование и отличие аналитических решений от него "
                  "(max |аналит. − прямое| / max |прямое|)",
                  {"run": "расчёт", "peak_north_km": "max |δN|, км", "peak_east_km": "max |δE|, км",
                   "north_24h_km": "δN(24 ч), км", "east_24h_km": "δE(24 ч), км",
                   "foucault_rel_diff": "«Фуко»: отн. отличие", "earth_rate_rel_diff": "«суточное»: отн. отличие"})
    t, cv, _ = results["velocity"]
    zv = np.asarray(cv["err_north_m"]) + 1j * np.asarray(cv["err_east_m"])
    _, cd, _ = results["drift_y"]
    zd = np.asarray(cd["err_north_m"]) + 1j * np.asarray(cd["err_east_m"])
    meas = measure_periods(t, zv, zd)
    prow = {"period": ["Schuler", "Foucault", "Earth (sidereal day)"],
            "theory_h": [theory["schuler_s"] / C.HOUR, theory["foucault_s"] / C.HOUR, theory["earth_s"] / C.HOUR],
            "measured_h": [meas["schuler_s"] / C.HOUR, meas["foucault_s"] / C.HOUR, meas["earth_s"] / C.HOUR]}
    prow["theory_min"] = [x * 60 for x in prow["theory_h"]]
    prow["measured_min"] = [x * 60 for x in prow["measured_h"]]
    prow["rel_diff"] = [m / th - 1.0 for m, th in zip(prow["measured_h"], prow["theory_h"])]
    res.add_table("day_periods", prow, "Periods measured from the error signals against theory",
                  "Периоды, измеренные по сигналам ошибок, и теоретические значения",
                  {"period": "период", "theory_h": "теория, ч", "measured_h": "измерено, ч", "theory_min": "теория, мин",
                   "measured_min": "измерено, мин", "rel_diff": "отн. отличие"})
    _figures(res, ctx, results, theory, meas, t, zv)
    _conclude(res, rows, prow, theory, meas, cf_fn is not None, lat, r_mean, g)
    res.data = {"theory": theory, "measured": meas, "errors": rows, "periods": prow,
                "schuler_radius_m": r_mean, "gravity_mps2": g, "closed_forms_available": cf_fn is not None,
                "closed_forms_unavailable_reason": why, "scenario": sc0.to_dict()}
    return res


def _mark_periods(ax, theory, tmax_h, ctx, schuler_ticks=True):
    ts = theory["schuler_s"] / C.HOUR
    if schuler_ticks:
        for k in range(1, int(tmax_h / ts) + 1):
            ax.axvline(k * ts, color="0.8", lw=0.6, zorder=0)
    te = theory["earth_s"] / C.HOUR
    if te <= tmax_h * 1.001:
        ax.axvline(te, color="C2", lw=1.2, ls="--")
        ax.text(te, ax.get_ylim()[1], ctx.t("sidereal day ", "звёздные сутки "), color="C2", fontsize=7, va="top",
                ha="right")
    tf = theory["foucault_s"] / C.HOUR
    for mult, en, ru in ((1.0, "Foucault period", "период Фуко"), (0.5, "½ Foucault period", "½ периода Фуко")):
        if tf * mult <= tmax_h:
            ax.axvline(tf * mult, color="C4", lw=1.2, ls="-.")
            ax.text(tf * mult, ax.get_ylim()[0], " " + ctx.t(en, ru), color="C4", fontsize=7, va="bottom")
            break
    if schuler_ticks:
        ax.text(ts, ax.get_ylim()[1], ctx.t(" Schuler periods", " периоды Шулера"), color="0.45", fontsize=7,
                va="top")


def _figures(res, ctx, results, theory, meas, t, zv):
    plt = C.plt()
    groups = (("day_drifts.png", ("drift_x", "drift_y", "drift_z"),
               ctx.t("Gyro drifts over 24 h", "Дрейфы гироскопов за 24 ч"),
               "Position errors over 24 h from the gyro drifts: direct (solid), closed form 'foucault' (dashed), "
               "'earth_rate' 24-hour solution (dotted); grey lines every Schuler period (84.4 min), green the sidereal "
               "day, violet the Foucault period (or its half).",
               "Ошибки положения за 24 ч от дрейфов гироскопов: прямое моделирование (сплошные), аналитическое "
               "решение «Фуко» (штрих), суточное решение «суточное» (пунктир); серые линии — через период "
               "Шулера (84,4 мин), зелёная — звёздные сутки, фиолетовая — период Фуко (или его половина)."),
              ("day_alignment.png", ("tilt_x", "tilt_y", "azimuth"),
               ctx.t("Alignment errors over 24 h", "Ошибки начальной выставки за 24 ч"),
               "Position errors over 24 h from the initial tilts and azimuth error: direct (solid), 'foucault' "
               "(dashed), 'earth_rate' (dotted, where it applies); the periods marked as in the drift figure.",
               "Ошибки положения за 24 ч от начальных наклонов и ошибки по азимуту: прямое моделирование "
               "(сплошные), «Фуко» (штрих), «суточное» (пунктир, где применимо); периоды отмечены так же."))
    for fname, names, title, cap_en, cap_ru in groups:
        fig, axes = plt.subplots(len(names), 1, figsize=(9, 8.5), layout="constrained", sharex=True)
        for ax, name in zip(axes, names):
            tt, cols, cls = results[name]
            th = tt / C.HOUR
            for q, color, lab in (("err_north_m", "C0", ctx.t("north", "север")),
                                  ("err_east_m", "C1", ctx.t("east", "восток"))):
                ax.plot(th, cols[q] / 1e3, color=color, lw=1.5, label=lab)
                if cls.get("foucault") is not None:
                    ax.plot(th, np.asarray(cls["foucault"][q]) / 1e3, color="k", lw=0.8, ls=(0, (4, 3)), alpha=0.8)
                if cls.get("earth_rate") is not None:
                    ax.plot(th, np.asarray(cls["earth_rate"][q]) / 1e3, color="C3", lw=1.0, ls=":")
            ax.set_title(ctx.t(RUNS[name][0], RUNS[name][1]))
            ax.set_ylabel(ctx.t("position error [km]", "ошибка [км]"))
            ax.grid(True, alpha=0.3)
            ax.set_xlim(0, th[-1])
            _mark_periods(ax, theory, th[-1], ctx)
        axes[0].plot([], [], color="k", ls=(0, (4, 3)), lw=0.8, label=ctx.t("closed form, Foucault-coupled", "аналит., с учётом Фуко"))
        axes[0].plot([], [], color="C3", ls=":", lw=1.0, label=ctx.t("closed form, 24-hour", "аналит., суточное"))
        axes[0].legend(ncol=4, fontsize=7, loc="lower left")
        axes[-1].set_xlabel(ctx.t("time [h]", "время [ч]"))
        fig.suptitle(title, fontsize=11)
        p = C.save(fig, ctx.outdir, fname)
        res.add_figure(p, cap_en, cap_ru)
    # periods: the free oscillation and its spectrum
    fig, axes = plt.subplots(2, 1, figsize=(9, 7.5), layout="constrained")
    th = t / C.HOUR
    ax = axes[0]
    ax.plot(th, zv.real, color="C0", lw=1.0, label=ctx.t("north", "север"))
    ax.plot(th, zv.imag, color="C1", lw=1.0, label=ctx.t("east", "восток"))
    ax.plot(th, np.abs(zv), color="k", lw=0.8, alpha=0.6, label="|δr|")
    ax.set_xlim(0, th[-1])
    ax.set_ylabel(ctx.t("position error [m]", "ошибка [м]"))
    ax.set_xlabel(ctx.t("time [h]", "время [ч]"))
    ax.set_title(C.wrap(ctx.t("Free oscillation after an initial velocity error of 0.1 m/s north: Schuler oscillation "
                              "whose plane turns at U sin φ", "Свободные колебания после начальной ошибки скорости "
                              "0,1 м/с на север: колебания Шулера с поворотом плоскости со скоростью U sin φ"), 100),
                 fontsize=9)
    ax.grid(True, alpha=0.3)
    _mark_periods(ax, theory, th[-1], ctx)
    ax.legend(fontsize=7, ncol=3, loc="upper right")
    ax = axes[1]
    _, freqs, mag = fft_peaks(t, zv, 2)
    cph = freqs / (2 * np.pi) * C.HOUR
    order = np.argsort(cph)
    ax.plot(cph[order], mag[order] / mag.max(), color="C0", lw=1.2)
    nu_p = 2 * math.pi / theory["schuler_s"]
    us = 2 * math.pi / theory["foucault_s"]
    us = math.copysign(us, theory["sin_lat"])
    for w, lab in ((us + nu_p, "U sin φ + ν"), (us - nu_p, "U sin φ − ν")):
        ax.axvline(w / (2 * np.pi) * C.HOUR, color="C3", ls="--", lw=1.0)
        ax.text(w / (2 * np.pi) * C.HOUR, 1.02, lab, color="C3", fontsize=7, ha="center")
    for w in (meas["w1"], meas["w2"]):
        ax.axvline(w / (2 * np.pi) * C.HOUR, color="k", ls=":", lw=1.0)
    ax.set_xlim(-1.2, 1.2)
    ax.set_ylim(0, 1.12)
    ax.set_xlabel(ctx.t("frequency [cycles/h] (sign: sense of rotation of δN + iδE)",
                        "частота [циклов/ч] (знак — направление вращения δN + iδE)"))
    ax.set_ylabel(ctx.t("|FFT| (normalised)", "|БПФ| (норм.)"))
    ax.set_title(C.wrap(ctx.t(f"Spectrum of δN + iδE: theory (red dashed), fitted (black dotted); measured Schuler "
                              f"period {meas['schuler_s'] / 60:.2f} min, Foucault period "
                              f"{meas['foucault_s'] / C.HOUR:.2f} h",
                              f"Спектр δN + iδE: теория (красный штрих), подбор (чёрный пунктир); измеренный период "
                              f"Шулера {C.ru(meas['schuler_s'] / 60, 4)} мин, период Фуко "
                              f"{C.ru(meas['foucault_s'] / C.HOUR, 4)} ч"), 100), fontsize=9)
    ax.grid(True, alpha=0.3)
    p = C.save(fig, ctx.outdir, "day_periods.png")
    res.add_figure(p, "The free Schuler oscillation excited by an initial velocity error, with the Foucault rotation of "
                      "its plane, and its spectrum; the two peaks at U sin φ ± ν give the Schuler and Foucault periods.",
                   "Свободные колебания Шулера, возбуждённые начальной ошибкой скорости, с поворотом Фуко их плоскости, "
                   "и их спектр; два пика на частотах U sin φ ± ν дают периоды Шулера и Фуко.")


def _coupled(theory) -> float:
    """Relative change of the Schuler period by the Foucault coupling, 1/sqrt(1 + (U s/nu)^2) - 1."""
    nu = 2 * math.pi / theory["schuler_s"]
    us = 2 * math.pi / theory["foucault_s"]
    return 1.0 / math.sqrt(1.0 + (us / nu) ** 2) - 1.0


def _conclude(res, rows, prow, theory, meas, have_cf, lat, r_mean, g):
    s, f, e = (prow["measured_h"][i] for i in range(3))
    res.conclude(
        f"Measured Schuler period {C.en(s * 60, 4)} min against 2π√(R/g) = {C.en(prow['theory_min'][0], 4)} min "
        f"(R = √(MN) = {C.en(r_mean / 1e3, 6)} km, g = {C.en(g, 6)} m/s²), a difference of "
        f"{C.en(100 * prow['rel_diff'][0], 2)}%; the Foucault coupling raises the free frequency to "
        f"√(ν² + U² sin² φ), which predicts {C.en(100 * _coupled(theory), 2)}%.",
        f"Измеренный период Шулера {C.ru(s * 60, 4)} мин, теоретический 2π√(R/g) = {C.ru(prow['theory_min'][0], 4)} "
        f"мин (R = √(MN) = {C.ru(r_mean / 1e3, 6)} км, g = {C.ru(g, 6)} м/с²), отличие "
        f"{C.ru(100 * prow['rel_diff'][0], 2)} %; связь через вращение Фуко повышает частоту свободных колебаний до "
        f"√(ν² + U² sin² φ), что даёт {C.ru(100 * _coupled(theory), 2)} %.")
    res.conclude(
        f"Measured Foucault period {C.en(f, 4)} h against 2π/(U sin φ) = {C.en(prow['theory_h'][1], 4)} h at "
        f"φ = {math.degrees(lat):.2f}° ({C.en(100 * prow['rel_diff'][1], 2)}%): the plane of the Schuler oscillation "
        f"turns by 360° in that time, so within one day it turns by {C.en(360 * 24 / f, 3)}°.",
        f"Измеренный период Фуко {C.ru(f, 4)} ч, теоретический 2π/(U sin φ) = {C.ru(prow['theory_h'][1], 4)} ч на "
        f"широте {C.ru(math.degrees(lat), 4)}° ({C.ru(100 * prow['rel_diff'][1], 2)} %): плоскость колебаний Шулера "
        f"поворачивается на 360° за это время, за сутки — на {C.ru(360 * 24 / f, 3)}°.")
    res.conclude(
        f"Measured Earth period {C.en(e, 4)} h against the sidereal day 2π/U = {C.en(prow['theory_h'][2], 4)} h "
        f"({C.en(100 * prow['rel_diff'][2], 2)}%), from the y-gyro drift run, whose ψ turns with the Earth.",
        f"Измеренный суточный период {C.ru(e, 4)} ч, звёздные сутки 2π/U = {C.ru(prow['theory_h'][2], 4)} ч "
        f"({C.ru(100 * prow['rel_diff'][2], 2)} %), по расчёту с дрейфом гироскопа y, угол ψ которого вращается "
        "вместе с Землёй.")
    names = rows["run"]
    iz = 2
    ix = 0
    res.conclude(
        f"Over a day the horizontal drifts give bounded 24-hour errors (x drift: at most "
        f"{C.en(max(rows['peak_north_km'][ix], rows['peak_east_km'][ix]))} km), while the azimuth drift grows "
        f"(largest {C.en(max(rows['peak_north_km'][iz], rows['peak_east_km'][iz]))} km, "
        f"{C.en(math.hypot(rows['north_24h_km'][iz], rows['east_24h_km'][iz]))} km at 24 h): its component along the "
        "Earth's axis is not modulated by the Earth's rotation.",
        f"За сутки горизонтальные дрейфы дают ограниченные суточные ошибки (дрейф x: не более "
        f"{C.ru(max(rows['peak_north_km'][ix], rows['peak_east_km'][ix]))} км), а ошибка от дрейфа азимутального "
        f"гироскопа растёт (наибольшая {C.ru(max(rows['peak_north_km'][iz], rows['peak_east_km'][iz]))} км, "
        f"{C.ru(math.hypot(rows['north_24h_km'][iz], rows['east_24h_km'][iz]))} км через 24 ч): его составляющая "
        "вдоль оси Земли вращением Земли не модулируется.")
    if have_cf:
        fo = [(names[i], v) for i, v in enumerate(rows["foucault_rel_diff"]) if math.isfinite(v)]
        er = [(names[i], v) for i, v in enumerate(rows["earth_rate_rel_diff"]) if math.isfinite(v)]
        if fo:
            w = max(fo, key=lambda x: x[1])
            res.conclude(
                f"Numeric against analytic: the exact closed form ('foucault') follows the direct model over 24 h to "
                f"{C.en(100 * min(v for _, v in fo), 2)}–{C.en(100 * w[1], 2)}% of the peak (largest for {w[0]}; the "
                "closed form neglects the flattening).",
                f"Численное и аналитическое решения: точное аналитическое решение («Фуко») следует прямому "
                f"моделированию за 24 ч с точностью {C.ru(100 * min(v for _, v in fo), 2)}–{C.ru(100 * w[1], 2)} % "
                f"от максимума (наибольшее отличие — {res.cells_ru.get(w[0], w[0])}; аналитическое решение не учитывает сжатие Земли).")
        if er:
            res.conclude(
                "The 24-hour solution without the Schuler oscillation ('earth_rate') differs by "
                f"{C.en(100 * min(v for _, v in er), 2)}–{C.en(100 * max(v for _, v in er), 2)}% of the peak: it is "
                "the mean about which the Schuler oscillation of relative size ~U/ν swings.",
                "Суточное решение без колебаний Шулера («суточное») отличается на "
                f"{C.ru(100 * min(v for _, v in er), 2)}–{C.ru(100 * max(v for _, v in er), 2)} % от максимума: это "
                "среднее, около которого происходят колебания Шулера относительной величины ~U/ν.")


STUDY = register(Study(
    name="day", task=(4,),
    title_en="Errors over 24 hours: numeric against analytic", title_ru="Погрешности ИНС в течение суток: "
    "численное и аналитическое исследование",
    summary_en="24 h parked: drifts and alignment errors, direct model against the closed forms; the Schuler, "
               "Foucault and Earth periods measured from the error signals.",
    summary_ru="24 ч на стоянке: дрейфы и ошибки выставки, прямое моделирование и аналитические решения; периоды "
               "Шулера, Фуко и суточный, измеренные по сигналам ошибок.",
    make_default=default_scenario, runner=run))
