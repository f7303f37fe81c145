"""Direct modelling vs the linear error equations vs the closed forms, for the 13 factors;
plus the closed-form checks and the refined (second-order) equations. Writes
docs/error-model.md and docs/img/error-model/*.png.

Run: python3 examples/error_model_report.py [--quick] [--outdir DIR]

--quick: shorter runs (parked 6 h, cruise 1 h, fewer magnitudes), written to
out/error-model-quick/ unless --outdir is given: a smoke test of the script (< 30 s).
The full run takes about a minute.

Direct runs use the rk4 scheme with a 1 s step (2 s in --quick): the rectangle scheme's own
method error (its Schuler oscillation grows as exp(n nu^2 tau^2 / 2), ~7 % in 24 h at 1 s)
would otherwise mask the comparison of the models.
"""
from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

from inslab.errormodel import refined as Rf
from inslab.errormodel.comparison import QUANTITIES, compare, unit_of
from inslab.errors import ErrorFactors
from inslab.io import write_text
from inslab.scenario import EarthSettings, Leg, Motion, RunSettings, Scenario, StartPoint

ROOT = Path(__file__).resolve().parents[1]
AM = math.radians(1.0 / 60.0)       # 1 arcmin [rad]
DH = math.radians(1.0) / 3600.0     # 1 deg/h [rad/s]
G0 = 9.80665
SPHERE = EarthSettings("sphere", 6371e3, G0)
#: absolute floors below which a direct peak is "zero" (the ratio is not shown)
FLOOR = {"m": 0.01, "m/s": 1e-5, "arcmin": 1e-3}
SHORT = {"err_north_m": "north", "err_east_m": "east", "err_vn_mps": "v_N", "err_ve_mps": "v_E",
         "err_track_arcmin": "track", "alpha_x_arcmin": "α_x", "alpha_y_arcmin": "α_y",
         "alpha_z_arcmin": "α_z"}
LABEL = {"err_north_m": "north position error", "err_east_m": "east position error",
         "err_vn_mps": "north velocity error", "err_ve_mps": "east velocity error",
         "err_track_arcmin": "track angle error", "alpha_x_arcmin": "platform angle α_x",
         "alpha_y_arcmin": "platform angle α_y", "alpha_z_arcmin": "platform angle α_z"}

#: (number, slug, description, errors, "parked" | "cruise"); two-component factors get
#: x = value, y = -0.6 value (both channels at once, as in tests/test_errormodel.py)
FACTORS = [
    ("1", "tilt", "tilt α_x(0) = 1′, α_y(0) = −0.6′", ErrorFactors(tilt=(AM, -0.6 * AM)), "parked"),
    ("2", "azimuth", "azimuth α_z(0) = 5′", ErrorFactors(azimuth=5 * AM), "parked"),
    ("2b", "track_input", "track input δχ(0) = 5′", ErrorFactors(track_input=5 * AM), "parked"),
    ("3", "velocity", "velocity δV = (0.1, −0.06) m/s", ErrorFactors(velocity=(0.1, -0.06)), "parked"),
    ("4", "position", "position δφ = 1′, δλ = −0.6′", ErrorFactors(position=(AM, -0.6 * AM)), "parked"),
    ("5", "gyro_drift_xy", "horizontal drift (0.01, −0.006) °/h",
     ErrorFactors(gyro_drift=(0.01 * DH, -0.006 * DH, 0.0)), "parked"),
    ("6", "gyro_drift_z", "azimuth drift 0.05 °/h", ErrorFactors(gyro_drift=(0.0, 0.0, 0.05 * DH)), "parked"),
    ("7", "accel_bias", "accelerometer bias (1, −0.6)·10⁻⁴ g",
     ErrorFactors(accel_bias=(1e-4 * G0, -0.6e-4 * G0)), "parked"),
    ("8", "integrator1_offset", "integrator-1 offset (1, −0.6)·10⁻⁴ g",
     ErrorFactors(integrator1_offset=(1e-4 * G0, -0.6e-4 * G0)), "parked"),
    ("9", "integrator2_offset", "integrator-2 offset (0.01, −0.006) °/h",
     ErrorFactors(integrator2_offset=(0.01 * DH, -0.006 * DH)), "parked"),
    ("10", "accel_scale", "accelerometer scale (100, −60) ppm", ErrorFactors(accel_scale=(1e-4, -0.6e-4)), "cruise"),
    ("11", "integrator1_gain", "integrator-1 gain (100, −60) ppm",
     ErrorFactors(integrator1_gain=(1e-4, -0.6e-4)), "cruise"),
    ("12", "integrator2_gain", "integrator-2 gain (100, −60) ppm",
     ErrorFactors(integrator2_gain=(1e-4, -0.6e-4)), "cruise"),
    ("13", "correction_gain", "correction gain (100, −60, 80) ppm",
     ErrorFactors(correction_gain=(1e-4, -0.6e-4, 0.8e-4)), "parked"),
]

CRUISE_LEGS = (Leg(1800.0), Leg(600.0, turn=math.radians(90.0)), Leg(1800.0, climb_rate=2.0),
               Leg(600.0, turn=-math.radians(90.0), speed=200.0), Leg(2400.0))


def scenarios(quick: bool):
    step = 2.0 if quick else 1.0
    parked = Scenario(run=RunSettings(6 * 3600.0 if quick else 86400.0, step, 120.0 if quick else 60.0, "rk4"),
                      start=StartPoint(math.radians(55.75), math.radians(37.62), math.radians(45.0), 0.0))
    cruise = Scenario(run=RunSettings(3600.0 if quick else 7200.0, step, 10.0, "rk4"),
                      start=StartPoint(math.radians(55.75), math.radians(37.62), math.radians(45.0), 1000.0),
                      motion=Motion("legs", legs=CRUISE_LEGS, initial_speed=250.0))
    return parked, cruise


def fmt_pct(r):
    if r is None or not np.isfinite(r):
        return "—"
    p = 100.0 * r
    if p < 0.001:
        return "<0.001"
    return f"{p:.3f}" if p < 1 else f"{p:.2f}"


def ratios(cmp, method, quantities=QUANTITIES):
    """{q: max|method - direct| / max|direct|} (None where the direct peak is below the floor)."""
    out = {}
    for q in quantities:
        d = cmp.columns[f"{q}.direct"]
        v = cmp.columns[f"{q}.{method}"]
        peak = float(np.max(np.abs(d)))
        if peak <= FLOOR[unit_of(q)] or not np.all(np.isfinite(v)):
            out[q] = None
        else:
            out[q] = float(np.max(np.abs(v - d)) / peak)
    return out


def main_quantity(cmp):
    return max(("err_north_m", "err_east_m"), key=lambda q: float(np.max(np.abs(cmp.columns[f"{q}.direct"]))))


def save_small(fig, path):
    """Save at 90 dpi, then reduce to a 64-colour palette (a third of the size, same look)."""
    import matplotlib.pyplot as plt

    fig.savefig(path, dpi=90)
    plt.close(fig)
    try:
        from PIL import Image
    except ImportError:  # pragma: no cover - pillow comes with matplotlib
        return
    with Image.open(path) as im:
        small = im.convert("RGB").quantize(colors=64)
    small.save(path, optimize=True)


def crossing(mags, rel, level=0.01):
    """The magnitude where rel (increasing with the magnitude) passes level, by log-log
    interpolation; None when it stays below, "<min" when it is above at the smallest."""
    m = np.asarray(mags, dtype=float)
    r = np.maximum(np.asarray(rel, dtype=float), 1e-12)
    if r[0] >= level:
        return float("-inf")
    for i in range(1, len(m)):
        if r[i] >= level:
            f = (math.log(level) - math.log(r[i - 1])) / (math.log(r[i]) - math.log(r[i - 1]))
            return math.exp(math.log(m[i - 1]) + f * (math.log(m[i]) - math.log(m[i - 1])))
    return None


def plot_overlay(cmp, q, title, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.asarray(cmp.columns["t_s"]) / 3600.0
    unit = unit_of(q)
    d = cmp.columns[f"{q}.direct"]
    lin = cmp.columns[f"{q}.linear"]
    c = cmp.columns[f"{q}.closed"]
    has_closed = bool(np.any(np.isfinite(c)))
    fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(7.0, 4.6), gridspec_kw={"height_ratios": [2, 1]})
    a1.plot(t, d, lw=1.8, label="direct (rk4)")
    a1.plot(t, lin, "--", lw=1.2, label="linear")
    if has_closed:
        a1.plot(t, c, ":", lw=1.4, label=f"closed ({cmp.closed_kind})")
    a1.set_ylabel(f"{LABEL[q]} [{unit}]")
    a1.set_title(title, fontsize=10)
    a1.legend(loc="best", fontsize=8)
    a1.grid(True, alpha=0.3)
    a2.plot(t, lin - d, lw=1.0, label="linear − direct")
    if has_closed:
        a2.plot(t, c - d, lw=1.0, label="closed − direct")
    a2.set_ylabel(f"difference [{unit}]")
    a2.set_xlabel("t [h]")
    a2.legend(loc="best", fontsize=8)
    a2.grid(True, alpha=0.3)
    fig.tight_layout()
    save_small(fig, path)


def plot_refinement(study, title, unit_label, scale, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    m = np.asarray(study["magnitudes"]) / scale
    fig, ax = plt.subplots(figsize=(6.0, 3.8))
    for mo, st in (("linear", "o-"), ("refined", "s-"), ("textbook", "^:")):
        if mo in study["worst"]:
            ax.loglog(m, 100.0 * np.maximum(study["worst"][mo], 1e-6), st, label=mo)
    ax.set_xlabel(unit_label)
    ax.set_ylabel("max |model − direct| / max |direct| [%]")
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_small(fig, path)


def until(study, t_end):
    """The worst relative difference (position and velocity columns) over t <= t_end."""
    t = study["t_s"]
    mask = t <= t_end + 1e-9
    out = {}
    qs = ("err_pos_m", "err_north_m", "err_east_m", "err_vn_mps", "err_ve_mps")
    for mo in ("linear", "refined"):
        w = []
        for i in range(len(study["magnitudes"])):
            r = []
            for q in qs:
                d = study["series"]["direct"][q][i][mask]
                v = study["series"][mo][q][i][mask]
                r.append(np.max(np.abs(v - d)) / np.max(np.abs(d)))
            w.append(float(max(r)))
        out[mo] = w
    return out


def closed_form_checks(quick):
    """The three closed forms on the scenarios of tests/test_errormodel.py (sphere, g const)."""
    step = 2.0 if quick else 1.0
    rows = []
    # Schuler-only, 1 h, equator
    sc = Scenario(run=RunSettings(3600.0, step, 10.0, "rk4"), earth=SPHERE, start=StartPoint(latitude=0.0, track=0.0))
    horiz = ("err_north_m", "err_east_m", "err_vn_mps", "err_ve_mps", "alpha_x_arcmin", "alpha_y_arcmin")
    sch = [f for f in FACTORS if f[1] in ("tilt", "velocity", "gyro_drift_xy", "accel_bias", "integrator1_offset")]
    sch.append(("13", "correction_gain_xy", "correction gain (100, −60, 0) ppm",
                ErrorFactors(correction_gain=(1e-4, -0.6e-4, 0.0)), "parked"))
    for num, _, desc, ef, _ in sch:
        c = compare(sc.replace(errors=ef), kind="schuler")
        rows.append(("Schuler only, 1 h, φ = 0", num, desc, ratios(c, "closed", horiz)))
    # Foucault-coupled, 12 h; 24-hour form, 24 h: sphere, 55.75 deg, track 45 deg
    base = Scenario(run=RunSettings(6 * 3600.0 if quick else 43200.0, step, 60.0, "rk4"), earth=SPHERE)
    fou = [f for f in FACTORS if f[4] == "parked" and f[1] != "gyro_drift_z"]
    fou.append(("6", "gyro_drift_z", "azimuth drift 0.02 °/h", ErrorFactors(gyro_drift=(0, 0, 0.02 * DH)), "parked"))
    label = "Foucault-coupled, 6 h" if quick else "Foucault-coupled, 12 h"
    for num, _, desc, ef, _ in fou:
        c = compare(base.replace(errors=ef), kind="foucault")
        rows.append((label, num, desc, ratios(c, "closed")))
    day = base.replace(run=RunSettings(6 * 3600.0 if quick else 86400.0, step, 60.0, "rk4"))
    er = [f for f in fou if f[1] in ("azimuth", "track_input", "position", "gyro_drift_xy", "gyro_drift_z",
                                     "integrator2_offset", "correction_gain")]
    label = "24-hour form, 6 h" if quick else "24-hour form, 24 h"
    for num, _, desc, ef, _ in er:
        c = compare(day.replace(errors=ef), kind="earth_rate")
        rows.append((label, num, desc, ratios(c, "closed", ("err_north_m", "err_east_m", "err_track_arcmin",
                                                             "alpha_z_arcmin"))))
    return rows


def run(quick: bool, outdir: Path):
    t0 = time.perf_counter()
    img = outdir / "img" / "error-model"
    img.mkdir(parents=True, exist_ok=True)
    parked, cruise = scenarios(quick)
    results = []
    for num, slug, desc, ef, kind in FACTORS:
        sc = (parked if kind == "parked" else cruise).replace(errors=ef)
        cmp = compare(sc)
        q = main_quantity(cmp)
        name = f"{int(''.join(ch for ch in num if ch.isdigit())):02d}{num[-1] if num[-1].isalpha() else ''}_{slug}.png"
        where = "parked 24 h" if kind == "parked" and not quick else ("parked 6 h" if kind == "parked" else
                                                                      ("cruise 2 h" if not quick else "cruise 1 h"))
        plot_overlay(cmp, q, f"factor {num}: {desc} ({where})", img / name)
        peak = float(np.max(np.abs(cmp.columns[f"{q}.direct"])))
        results.append((num, desc, kind, cmp, ratios(cmp, "linear"), ratios(cmp, "closed"), q, peak, name))
        print(f"factor {num:>3}: {desc}: linear worst "
              f"{fmt_pct(max((v for v in results[-1][4].values() if v is not None), default=None))} %")
    checks = closed_form_checks(quick)
    # refinement
    hours = 6.0 if quick else 24.0
    az_mags = [5 * AM, math.radians(1.0), math.radians(5.0)] if quick else \
        [5 * AM, 30 * AM, math.radians(1.0), math.radians(3.0), math.radians(5.0), math.radians(10.0)]
    dr_mags = [0.01 * DH, 0.1 * DH, 1.0 * DH] if quick else [x * DH for x in (0.01, 0.03, 0.05, 0.1, 0.3, 1.0)]
    st_az = Rf.refinement_study(parked.replace(errors=ErrorFactors()), "azimuth", 0, az_mags)
    st_dr = Rf.refinement_study(parked.replace(errors=ErrorFactors()), "gyro_drift", 2, dr_mags)
    tl_mags = [AM, 30 * AM, math.radians(2.0)] if quick else [AM, 10 * AM, 30 * AM, math.radians(1.0), math.radians(2.0)]
    sc_mags = [1e-4, 1e-2] if quick else [1e-4, 1e-3, 1e-2, 0.05]
    st_tl = Rf.refinement_study(cruise.replace(errors=ErrorFactors()), "tilt", 1, tl_mags)
    st_sc = Rf.refinement_study(cruise.replace(errors=ErrorFactors()), "accel_scale", 0, sc_mags)
    plot_refinement(st_az, f"azimuth error, parked {hours:g} h", "α_z(0) [arcmin]", AM, img / "refine_azimuth.png")
    plot_refinement(st_dr, f"azimuth drift, parked {hours:g} h", "ω_dr,z [°/h]", DH, img / "refine_azimuth_drift.png")
    durations = [1, 3, 6] if quick else [1, 3, 6, 12, 24]
    dur = {T: until(st_dr, T * 3600.0) for T in durations}
    elapsed = time.perf_counter() - t0
    text = render(quick, results, checks, st_az, st_dr, st_tl, st_sc, dur, hours, elapsed)
    write_text(outdir / "error-model.md", text)
    print(f"wrote {outdir / 'error-model.md'} and {len(list(img.glob('*.png')))} images in {elapsed:.1f} s")


def render(quick, results, checks, st_az, st_dr, st_tl, st_sc, dur, hours, elapsed):
    P = "6 h" if quick else "24 h"
    Cr = "1 h" if quick else "2 h"
    L = [
        "# The error model against direct modelling (generated)",
        "",
        "Generated by `python3 examples/error_model_report.py`" + (" --quick" if quick else "") +
        f" in {elapsed:.0f} s. The equations are derived in [theory/error-equations.md](theory/error-equations.md);",
        "the models are `inslab.errormodel.linear.solve_linear`, `inslab.errormodel.closed_forms.closed_form` and",
        "`inslab.errormodel.refined.solve_refined`, compared by `inslab.errormodel.comparison.compare`.",
        '',
        'Both systems have linear error models (the registry `inslab.errormodel.models.LINEAR_MODELS`): the tables below are the **orthodromic** system\'s; the geographic (I-21 type) system\'s model, its closed forms at rest and its checks against its own direct run are in [theory/i21.md](theory/i21.md) ("Linear error equations", "Closed forms at rest"). `solve_linear`, `compare`, `covariance` and `inslab compare` / `inslab covariance` pick the model of the scenario\'s `[system] kind`, for either `[model] platform` (the linear equations linearise the small-angle and the exact platform alike).',
        '',

        "Settings. Direct runs: the **rk4** scheme with a step of " + ("2 s" if quick else "1 s") +
        " (the rectangle scheme's own method error — its Schuler oscillation grows as",
        "exp(n ν² τ² / 2), about 7 % in 24 h at τ = 1 s — would otherwise mask the comparison;",
        "`solve_linear(..., method=\"scheme\")` reproduces it when wanted). Parked: WGS84, φ = 55.75°,",
        f"λ = 37.62°, χ = 45°, {P}, output every " + ("120" if quick else "60") + " s. Factors 10–12 (silent at rest) on",
        f"a {Cr} cruise with turns: 250 m/s, a 90° right turn, a 2 m/s climb, a 90° left turn slowing",
        "to 200 m/s, WGS84, start 55.75°, 1000 m, output every 10 s. Two-component factors have",
        "x = value, y = −0.6 · value.",
        "",
        "Metric: max |model − direct| / max |direct| over the run, per quantity, in per cent; “—”",
        "where the direct peak is below 0.01 m, 10⁻⁵ m/s or 10⁻³ arcmin (a quantity the factor",
        "does not excite) or where no closed form applies.",
        "",
        "## Linear model vs direct",
        "",
        "| # | factor | run | " + " | ".join(SHORT[q] for q in QUANTITIES) + " |",
        "|---|---|---|" + "---:|" * len(QUANTITIES),
    ]
    for num, desc, kind, cmp, lin, clo, q, peak, name in results:
        run = f"parked {P}" if kind == "parked" else f"cruise {Cr}"
        L.append(f"| {num} | {desc} | {run} | " + " | ".join(fmt_pct(lin[q]) for q in QUANTITIES) + " |")
    L += [
        "",
        "The linear model agrees to well under 1 % everywhere except the azimuth drift (factor 6):",
        "0.05 °/h for 24 h turns ψ_z to 1.2° = 0.021 rad, and the dropped second-order terms are",
        "~1.5 % of the peak, proportional to the drift; the refined equations below remove them.",
        "",
        "## Closed form (kind “foucault”, the complete parked solution) vs direct",
        "",
        "The closed forms assume a sphere of radius R_E (the computer's prime-vertical radius at the",
        "start) and g = a_ζ; on WGS84 they differ from the linear model by the flattening terms",
        "(relative size e′² cos² φ ≈ 0.2 %), which shift the Schuler frequency and so the phase of",
        "the oscillation over many periods. Cruise: no closed form.",
        "",
        "| # | factor | " + " | ".join(SHORT[q] for q in QUANTITIES) + " |",
        "|---|---|" + "---:|" * len(QUANTITIES),
    ]
    for num, desc, kind, cmp, lin, clo, q, peak, name in results:
        if kind != "parked":
            continue
        L.append(f"| {num} | {desc} | " + " | ".join(fmt_pct(clo[q]) for q in QUANTITIES) + " |")
    L += [
        "",
        "## Overlays",
        "",
        "One image per factor: the position channel with the larger direct peak; top panel direct,",
        "linear and closed form, bottom panel their differences from direct.",
        "",
        "| # | factor | quantity | direct peak | image |",
        "|---|---|---|---:|---|",
    ]
    for num, desc, kind, cmp, lin, clo, q, peak, name in results:
        L.append(f"| {num} | {desc} | {LABEL[q]} | {peak:.4g} {unit_of(q)} | "
                 f"[{name}](img/error-model/{name}) |")
    L += [""]
    for num, desc, kind, cmp, lin, clo, q, peak, name in results:
        L += [f"![factor {num}](img/error-model/{name})", ""]
    L += [
        "## The closed forms on their own conditions",
        "",
        "On the scenarios of `tests/test_errormodel.py`: sphere R = 6371 km, g = 9.80665 m/s², rk4.",
        "Schuler-only forms at the equator (their neglected Earth-rate coupling of ψ has relative",
        "size (U t)²/2 = 3.4 % at 1 h in the horizontal channels, zero for a bias and a velocity",
        "error); the Foucault-coupled form is the exact solution of the linear equations at rest",
        "(equal to the linear solution to round-off), so what is left is second order; the",
        "24-hour form drops the free Schuler–Foucault oscillation, of relative size ≈ U/ν = 0.059",
        "for drift-like forcing. Per cent of the direct peak:",
        "",
    ]
    groups = {}
    for g, num, desc, r in checks:
        groups.setdefault(g, []).append((num, desc, r))
    for g, rows in groups.items():
        qs = list(rows[0][2])
        L += [f"### {g}", "", "| # | factor | " + " | ".join(SHORT[q] for q in qs) + " | worst |",
              "|---|---|" + "---:|" * (len(qs) + 1)]
        for num, desc, r in rows:
            vals = [v for v in r.values() if v is not None]
            L.append(f"| {num} | {desc} | " + " | ".join(fmt_pct(r[q]) for q in qs) +
                     f" | {fmt_pct(max(vals) if vals else None)} |")
        L.append("")
    # refinement
    L += [
        "## Refined (second-order) error equations",
        "",
        "`inslab.errormodel.refined.refinement_study`: for growing magnitudes of one factor, the",
        "worst over the position and velocity columns (horizontal position, north, east, v_N, v_E)",
        "of max |model − direct| / max |direct|, per cent. *linear*: `solve_linear`; *refined*:",
        "`solve_refined(order=2)` (the linear equations plus every second-order term, exact initial",
        "conditions and outputs); *textbook*: the Foucault closed form (sphere, constant ν).",
        "",
    ]

    def table(study, title, unit, scale):
        models = [m for m in ("linear", "refined", "textbook") if m in study["worst"]]
        out = [f"### {title}", "", f"| magnitude [{unit}] | direct peak position [km] | "
               + " | ".join(models) + " |", "|---:|---:|" + "---:|" * len(models)]
        for i, m in enumerate(study["magnitudes"]):
            pk = study["peak"]["direct"]["err_pos_m"][i] / 1e3
            out.append(f"| {m / scale:.4g} | {pk:.4g} | " + " | ".join(fmt_pct(study["worst"][mo][i]) for mo in models)
                       + " |")
        return out + [""]

    L += table(st_az, f"Azimuth error α_z(0), parked {P}", "arcmin", AM)
    L += ["![refinement, azimuth](img/error-model/refine_azimuth.png)", ""]
    L += table(st_dr, f"Azimuth drift ω_dr,z, parked {P}", "°/h", DH)
    L += ["![refinement, azimuth drift](img/error-model/refine_azimuth_drift.png)", ""]
    L += ["### Azimuth drift: the same, over the first T hours", "",
          "| drift [°/h] | " + " | ".join(f"linear {T} h | refined {T} h" for T in dur) + " |",
          "|---:|" + "---:|---:|" * len(dur)]
    for i, m in enumerate(st_dr["magnitudes"]):
        L.append(f"| {m / DH:.3g} | " + " | ".join(f"{fmt_pct(dur[T]['linear'][i])} | {fmt_pct(dur[T]['refined'][i])}"
                                               for T in dur) + " |")
    L += [""]
    L += table(st_tl, f"Tilt α_y(0), cruise {Cr}", "arcmin", AM)
    L += table(st_sc, f"Accelerometer scale factor k_x, cruise {Cr}", "ppm", 1e-6)
    def cross(study, mo, scale, unit):
        c = crossing(study["magnitudes"], study["worst"][mo])
        if c is None:
            return f"above {study['magnitudes'][-1] / scale:.3g} {unit} (not reached)"
        if c == float("-inf"):
            return f"below {study['magnitudes'][0] / scale:.3g} {unit}"
        return f"{c / scale:.3g} {unit}"

    L += [
        "Where the models pass 1 % (log-log interpolation in the tables above):",
        "",
        "| factor | run | linear reaches 1 % at | refined reaches 1 % at |",
        "|---|---|---|---|",
        f"| azimuth error | parked {P} | {cross(st_az, 'linear', AM, '′')} | {cross(st_az, 'refined', AM, '′')} |",
        f"| azimuth drift | parked {P} | {cross(st_dr, 'linear', DH, '°/h')} | {cross(st_dr, 'refined', DH, '°/h')} |",
        f"| tilt | cruise {Cr} | {cross(st_tl, 'linear', AM, '′')} | {cross(st_tl, 'refined', AM, '′')} |",
        f"| accelerometer scale | cruise {Cr} | {cross(st_sc, 'linear', 1e-6, 'ppm')} | "
        f"{cross(st_sc, 'refined', 1e-6, 'ppm')} |",
        "",
        "Reading: the linear model's error grows in proportion to the factor (it is the dropped",
        "second-order term relative to the first-order response); the refined model's error grows",
        "as its square (the third-order terms). For a drift it also grows with the duration, since",
        "the angle it builds up, ψ_z = ω_dr,z t, is what the second-order terms multiply. At the",
        "typical magnitudes of the first table the linear model is within 1 % (factor 6, 0.05 °/h",
        "over 24 h, excepted: 1.5 %); the refinement matters for large initial azimuth errors (an",
        "emergency alignment), for azimuth drifts of a few hundredths of °/h and more over a day,",
        "and for gross tilt or scale errors. For the 802M figures (heading drift 0.1 °/h, 8 h of",
        "operation) the linear model is off by well under 1 %.",
        "",
    ]
    return "\n".join(L) + "\n"


def cli(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="shorter runs (smoke test), to out/error-model-quick/")
    ap.add_argument("--outdir", type=Path, default=None, help="where error-model.md and img/ go (default docs/)")
    a = ap.parse_args(argv)
    outdir = a.outdir or (ROOT / ("out/error-model-quick" if a.quick else "docs"))
    run(a.quick, outdir)


if __name__ == "__main__":
    cli()
