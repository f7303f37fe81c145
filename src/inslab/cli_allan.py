"""``inslab allan LOG --out DIR``: the Allan deviation of a static log, the fit of its noise terms
and a ``[noise]`` snippet (docs/stochastic.md, "Noise from a static log").

:func:`register` adds the command to :data:`inslab.cli.app` (this module never imports
``inslab.cli``: no import circle); user mistakes are :class:`~inslab._exceptions.ConfigError`,
which :func:`inslab.cli.run_cli` turns into one message and exit code 2.
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Optional

import typer

from inslab.cli_common import _console, staged_output

#: display unit of each fitted term, per sensor: (unit as written in outputs and TOML, pint
#: expression of it in SI with the rate unit of the sensor; "ugn" is micro g_n)
DISPLAY = {
    "gyro": {"quantisation": "arcsec", "random_walk": "deg/h**0.5", "bias_instability": "deg/h",
             "rate_random_walk": "deg/h**1.5", "rate_ramp": "deg/h**2"},
    "accel": {"quantisation": "m/s", "random_walk": "ug/Hz**0.5", "bias_instability": "ug",
              "rate_random_walk": "ug/s**0.5", "rate_ramp": "ug/s"},
}
#: the SI unit of each term per unit of the rate (allan_fit.TERMS)
TERM_SI = {"quantisation": "s", "random_walk": "s**0.5", "bias_instability": "1",
           "rate_random_walk": "s**-0.5", "rate_ramp": "s**-1"}
_RATE_SI = {"gyro": "rad/s", "accel": "m/s**2"}
_REG = None


def _registry():
    global _REG
    if _REG is None:
        import pint

        from inslab.earth import STANDARD_GRAVITY

        _REG = pint.UnitRegistry()
        _REG.define(f"ugn = {STANDARD_GRAVITY * 1e-6!r} * m / s**2")
    return _REG


def to_display(value: float, sensor: str, term: str) -> float:
    """A fitted coefficient [SI] in its display unit (:data:`DISPLAY`)."""
    reg = _registry()
    unit = DISPLAY[sensor][term].replace("ug", "ugn")
    return float(reg.Quantity(value, f"({_RATE_SI[sensor]}) * ({TERM_SI[term]})").to(unit).magnitude)


def rate_display(sensor: str) -> tuple[str, float]:
    """(display unit, SI per display unit) of the sensor's rate (deg/h, ug)."""
    reg = _registry()
    unit = {"gyro": "deg/h", "accel": "ug"}[sensor]
    return unit, float(reg.Quantity(1.0, unit.replace("ug", "ugn")).to(_RATE_SI[sensor]).magnitude)


def noise_snippet(sensor: str, names, fits) -> str:
    """The ``[noise]`` TOML of the fitted terms (datasheet forms: Allan floor + its time)."""
    from inslab.noise.allan_fit import TERMS

    axes = {"gyro": 3, "accel": 2}[sensor]
    pre = "gyro" if sensor == "gyro" else "accel"
    rw_key = "gyro_arw" if sensor == "gyro" else "accel_vrw"
    n = len(fits)
    ok = n in (1, axes) or n > axes
    use = fits[:axes] if n > axes else fits

    def vals(fn):
        texts = [fn(f) for f in use]
        return f'"{texts[0]}"' if len(texts) == 1 else "[" + ", ".join(f'"{x}"' for x in texts) + "]"

    lines = [f"# from inslab allan: columns {', '.join(names)}"
             + (f" (the first {axes} used: the platform has {axes} {pre} axes)" if n > axes else ""),
             "[noise]"]
    body = [
        f"{rw_key} = " + vals(lambda f: f"{to_display(f.values['random_walk'], sensor, 'random_walk'):.6g} "
                                        f"{DISPLAY[sensor]['random_walk']}"),
        f"{pre}_bias_instability_floor = " + vals(lambda f: f"{to_display(f.floor, sensor, 'bias_instability'):.6g} "
                                                           f"{DISPLAY[sensor]['bias_instability']}"),
        f"{pre}_floor_time = " + vals(lambda f: f"{f.floor_time:.6g} s"),
    ]
    if sensor == "gyro":
        body.append("gyro_rrw = " + vals(lambda f: f"{to_display(f.values['rate_random_walk'], sensor, 'rate_random_walk'):.6g} "
                                                   f"{DISPLAY[sensor]['rate_random_walk']}"))
    if not ok:
        body = ["# " + b for b in body]
        lines.append(f"# {n} columns: [noise] needs 1 or {axes} {pre} axes; edit the lists below")
    lines += body
    gm = ", ".join(f"{to_display(f.gm_sigma, sensor, 'bias_instability'):.4g} {DISPLAY[sensor]['bias_instability']}"
                   f" / {f.gm_time:.4g} s" for f in use)
    lines.append(f"# the floor as a Gauss-Markov process (sigma / correlation time): {gm}")
    for term in TERMS:
        if term in ("random_walk", "bias_instability") or (term == "rate_random_walk" and sensor == "gyro"):
            continue
        txt = ", ".join(f"{to_display(f.values[term], sensor, term):.4g}" for f in use)
        lines.append(f"# {term} (not in the [noise] model): {txt} {DISPLAY[sensor][term]}")
    return "\n".join(lines) + "\n"


def fit_axes(log, bootstrap: int, seed: int) -> list:
    """The Allan points and the fit of every axis of ``log`` (:func:`inslab.noise.allan_fit.fit_allan`,
    axis i with bootstrap seed ``seed + i``): a list of (points, fit)."""
    from inslab.noise.allan_fit import fit_allan

    return [fit_allan(log.rates[:, i], log.tau0, bootstrap=bootstrap, seed=seed + i) for i in range(len(log.names))]


def axis_terms(fit, sensor: str, num=float) -> dict:
    """The fitted terms of one axis in their display units (:data:`DISPLAY`):
    ``{term: {"unit", "value", "sigma", "lo95", "hi95", "determined"}}``, each number passed
    through ``num``; a term not determined has lo95 = 0 and hi95 its upper bound."""
    from inslab.noise.allan_fit import TERMS

    return {k: {"unit": DISPLAY[sensor][k], "value": num(to_display(fit.values[k], sensor, k)),
                "sigma": num(to_display(fit.sigma[k], sensor, k)),
                "lo95": num(to_display(fit.lo[k], sensor, k)), "hi95": num(to_display(fit.hi[k], sensor, k)),
                "determined": bool(fit.determined[k])}
            for k in TERMS}


def _plot(path: Path, log, results, unit: str, scale: float) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.5, 5.0), dpi=110)
    ax = fig.add_subplot(1, 1, 1)
    for name, (pts, fit) in zip(log.names, results):
        line = ax.errorbar(pts.tau, pts.adev / scale, yerr=[(pts.adev - pts.lo) / scale, (pts.hi - pts.adev) / scale],
                           fmt="o", ms=3, capsize=2, label=f"{name}")
        ax.plot(pts.tau, fit.curve(pts.tau) / scale, "-", color=line[0].get_color(), lw=1)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("averaging time tau [s]")
    ax.set_ylabel(f"Allan deviation [{unit}]")
    ax.set_title("Overlapping Allan deviation (95 % intervals) and the fitted IEEE model")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.savefig(path)


def allan(log_file: Path = typer.Argument(..., help="static log: CSV or Parquet, a time column and one column per "
                                                    "axis, units in the header (gx [deg/h])"),
          out: Path = typer.Option(..., "--out", "-o", help="folder to write"),
          units: Optional[str] = typer.Option(None, "--units", help="unit of every axis column whose header has none "
                                                                   "(deg/h, rad/s, deg, ug, m/s^2, m/s)"),
          time_column: Optional[str] = typer.Option(None, "--time-column", help="name of the time column "
                                                                                "(default: t, time or timestamp)"),
          bootstrap: int = typer.Option(200, "--bootstrap", help="series of the parametric bootstrap (20-5000)"),
          seed: int = typer.Option(0, "--seed", help="seed of the bootstrap")):
    """Allan deviation of a static log, fit of quantisation, random walk, bias instability, rate
    random walk and ramp; writes allan.csv, fit.json, allan.png, noise.toml."""
    from rich.markup import escape
    from rich.table import Table

    from inslab._exceptions import ConfigError
    from inslab.noise.allan_fit import TERMS
    from inslab.noise.allan_log import read_log

    if not 20 <= bootstrap <= 5000:
        raise ConfigError("--bootstrap", bootstrap, "a number of series from 20 to 5000")
    with staged_output(out) as stage:  # --out an existing file: exit 2 before the log is read
        stage = Path(stage)
        log = read_log(log_file, units=units, time_column=time_column)
        results = fit_axes(log, bootstrap, seed)
        unit, scale = rate_display(log.sensor)
        tau = results[0][0].tau
        cols = ["tau [s]"] + [f"{n}_{c} [{unit}]" for n in log.names for c in ("adev", "lo95", "hi95")] + \
               [f"{n}_edf" for n in log.names]
        rows = [[f"{t:.10g}"] + [f"{v / scale:.10g}" for p, _f in results for v in (p.adev[j], p.lo[j], p.hi[j])]
                + [f"{p.edf[j]:.6g}" for p, _f in results] for j, t in enumerate(tau)]
        (stage / "allan.csv").write_text("\n".join(",".join(r) for r in [cols] + rows) + "\n", encoding="utf-8")
        fit_json = {"sample_interval_s": log.tau0, "samples": int(log.rates.shape[0]), "sensor": log.sensor,
                    "bootstrap": bootstrap, "seed": seed, "interval": "95 %", "axes": {}}
        for name, (_p, f) in zip(log.names, results):
            fit_json["axes"][name] = {
                "terms": {k: {**t, "si": f.values[k]} for k, t in axis_terms(f, log.sensor).items()},
                "floor": {"unit": unit, "value": f.floor / scale, "tau_s": f.floor_time},
                "gauss_markov": {"unit": unit, "sigma": f.gm_sigma / scale, "correlation_time_s": f.gm_time}}
        (stage / "fit.json").write_text(json.dumps(fit_json, indent=2) + "\n", encoding="utf-8")
        (stage / "noise.toml").write_text(noise_snippet(log.sensor, log.names, [f for _p, f in results]),
                                          encoding="utf-8")
        _plot(stage / "allan.png", log, results, unit, scale)
    con = _console()
    table = Table(title=escape(f"{log_file.name}: {log.rates.shape[0]} samples every {log.tau0:g} s (95 % intervals; "
                               "a term not determined: its upper bound)"))
    table.add_column("term")
    for name in log.names:
        table.add_column(escape(name), justify="right")
    for k in TERMS:
        table.add_row(escape(f"{k} [{DISPLAY[log.sensor][k]}]"),
                      *[f"{to_display(f.values[k], log.sensor, k):.3g} ({to_display(f.lo[k], log.sensor, k):.3g}"
                        f"-{to_display(f.hi[k], log.sensor, k):.3g})" if f.determined[k] else
                        f"not determined (<= {to_display(f.hi[k], log.sensor, k):.3g})" for _p, f in results])
    table.add_row(escape(f"floor [{unit}] at tau [s]"), *[f"{f.floor / scale:.3g} at {f.floor_time:.3g}" for _p, f in results])
    con.print(table)
    con.print(f"wrote {out}/ (allan.csv, fit.json, allan.png, noise.toml)", markup=False, soft_wrap=True)
    if not all(math.isfinite(f.values["random_walk"]) for _p, f in results):
        raise ConfigError(None, message=f"{log_file}: the fit did not converge")


def register(app: typer.Typer) -> None:
    """Add ``allan`` to the ``inslab`` app."""
    app.command("allan")(allan)
