"""The ``inslab`` command line.

Bad input (a config that cannot be used, a bad option) prints one clear message and exits
with code 2; no traceback.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Optional

import typer

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  help="Simulate a platform INS (orthodromic or geographic trihedron) and study its errors.")


class UsageError(Exception):
    """A bad command-line value (exit code 2)."""


def _console():
    from rich.console import Console

    return Console(stderr=False, highlight=False)


class LazyProgress:
    """A rich progress bar that appears only when the work takes more than ``delay`` seconds."""

    def __init__(self, description: str, delay: float = 1.0):
        self.description = description
        self.delay = delay
        self.start = time.perf_counter()
        self._progress = None
        self._task = None

    def __call__(self, done: int, total: int):
        if self._progress is None:
            if time.perf_counter() - self.start < self.delay or done >= total:
                return
            from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

            self._progress = Progress(TextColumn("{task.description}"), BarColumn(),
                                      TextColumn("{task.percentage:>5.1f}%"), TimeRemainingColumn(),
                                      transient=True)
            self._progress.start()
            self._task = self._progress.add_task(self.description, total=total)
        self._progress.update(self._task, completed=done)

    def close(self):
        if self._progress is not None:
            self._progress.stop()


def summary_table(result):
    """A rich table of the final and peak errors of a run."""
    from rich.table import Table

    from inslab.simulation import ERROR_COLUMNS, METHOD_COLUMNS

    s = result.summary()
    table = Table(title="errors (real - ideal); method error of the ideal solution (ideal - truth)")
    table.add_column("quantity")
    table.add_column("final", justify="right")
    table.add_column("max |.|", justify="right")
    for name in ERROR_COLUMNS + METHOD_COLUMNS:
        table.add_row(name, f"{s['final'][name] + 0.0:+.5g}", f"{s['max_abs'][name]:.5g}")
    return table


def _run_and_write(scenario, out: Path, label: str):
    from inslab.outputs import write_run
    from inslab.simulation import simulate

    console = _console()
    bar = LazyProgress(label)
    try:
        t0 = time.perf_counter()
        result = simulate(scenario, progress=bar)
        elapsed = time.perf_counter() - t0
    finally:
        bar.close()
    paths = write_run(result, out)
    if result.alignment is not None:
        console.print(alignment_table(result.alignment))
    console.print(summary_table(result))
    from rich.markup import escape

    for w in getattr(result, "warnings", ()):
        console.print(f"[yellow]warning:[/yellow] {escape(w)}")
    console.print(f"{result.scenario.system.kind} system: simulated {result.t_s[-1]:.0f} s in {elapsed:.2f} s; wrote {paths['timeseries'].parent}/"
                  f" (timeseries.csv, summary.json, plots/)")
    return result


@app.command()
def run(config: Path = typer.Argument(..., help="scenario TOML file"),
        out: Path = typer.Option(Path("out"), "--out", "-o", help="output folder")):
    """Run the direct (ideal vs real) simulation of CONFIG and write its results to --out."""
    from inslab.config import load_scenario

    scenario = load_scenario(config)
    _run_and_write(scenario, out, f"simulating {config.name}")


def alignment_table(res):
    """A rich table of the platform angles at the end of each alignment stage."""
    from rich.table import Table

    table = Table(title=f"alignment: {res.mode.title_en} ({res.settings.model} model), platform angles [arcmin]")
    for c in ("stage", "end [s]", "alpha_x", "alpha_y", "alpha_z"):
        table.add_column(c, justify="left" if c == "stage" else "right")
    for rec in res.run.stages:
        e = res.stage_ends[rec.name]
        table.add_row(rec.name, f"{rec.t1:g}", *(f"{e[k] + 0.0:+.4f}" for k in ("alpha_x_arcmin", "alpha_y_arcmin",
                                                                             "alpha_z_arcmin")))
    if res.double is not None:
        table.add_row("correction", f"{res.mode.duration:g}",
                      *(f"{res.final[k] + 0.0:+.4f}" for k in ("alpha_x_arcmin", "alpha_y_arcmin", "alpha_z_arcmin")))
    return table


@app.command()
def align(config: Path = typer.Argument(..., help="scenario TOML file (its [alignment] table, start point, Earth, errors)"),
          out: Path = typer.Option(Path("out"), "--out", "-o", help="output folder"),
          mode: Optional[str] = typer.Option(None, "--mode", help="alignment mode (overrides [alignment] mode): "
                                             "emergency, accelerated, normal_10, normal_15, double_gyrocompassing")):
    """Align the parked platform (levelling, gyrocompassing); write alignment.csv, summary.json, plots/alignment.png."""
    from dataclasses import replace

    from inslab.alignment import MODES
    from inslab.alignment.run import align as run_align
    from inslab.config import load_scenario
    from inslab.scenario import AlignmentSettings

    scenario = load_scenario(config)
    st = scenario.alignment
    if mode is not None:
        if mode not in MODES:
            import difflib

            near = difflib.get_close_matches(mode, list(MODES), n=1)
            hint = f"; did you mean {near[0]!r}?" if near else ""
            raise UsageError(f"--mode {mode!r}: unknown alignment mode{hint} (expected one of {', '.join(MODES)})")
        if st is not None and st.stages and mode != st.mode:
            raise UsageError(f"--mode {mode!r}: the [alignment] table overrides stages of mode {st.mode!r}; "
                             "remove --mode or the stage overrides")
        st = replace(st or AlignmentSettings(), mode=mode)
    if st is None:
        raise UsageError(f"{config}: no [alignment] table; add one (e.g. [alignment] mode = \"normal_15\") "
                         "or give --mode")
    scenario = scenario.replace(alignment=st)
    try:
        res = run_align(scenario)
    except ValueError as exc:
        raise UsageError(f"{config}: {exc}") from None
    res.write(out)
    console = _console()
    console.print(alignment_table(res))
    console.print(f"wrote {out}/ (alignment.csv, summary.json, plots/alignment.png)")


@app.command()
def demo(out: Path = typer.Option(Path("inslab-demo"), "--out", "-o", help="output folder")):
    """Run the built-in default scenario (1 h parked at Moscow with typical errors)."""
    from inslab.config import load_default

    _run_and_write(load_default(), out, "simulating the default scenario")


@app.command()
def derive(out: Optional[Path] = typer.Option(None, "--out", "-o", help="write error-equations.md here")):
    """Derive the linear error equations symbolically (SymPy) and print the Jacobians."""
    from inslab.errormodel import symbolic

    text = symbolic.derive_markdown()
    if out is not None:
        from inslab.io import write_text

        write_text(out, text)
    _console().print(text, markup=False)


@app.command()
def compare(config: Path = typer.Argument(..., help="scenario TOML file"),
            out: Path = typer.Option(Path("out"), "--out", "-o", help="output folder")):
    """Direct simulation, linear error equations and closed form on the same scenario."""
    from inslab.config import load_scenario
    from inslab.errormodel.comparison import compare as run_compare

    scenario = load_scenario(config)
    cmp = run_compare(scenario)
    cmp.write(out)
    from rich.table import Table

    table = Table(title="max |method - direct| / max |direct|")
    table.add_column("quantity")
    table.add_column("linear", justify="right")
    table.add_column("closed", justify="right")
    for name, row in cmp.metrics().items():
        table.add_row(name, *(("—" if row.get(m) is None else f"{row[m]:.3g}") for m in ("linear", "closed")))
    _console().print(table)
    _console().print(f"wrote {out}/ (compare.csv, compare.json, plots/)")


def _factor_values(scenario, factor: str, values: str):
    from inslab.batch import parse_factor
    from inslab.config import parse_factor_value

    try:
        key, index = parse_factor(factor)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    texts = [v.strip() for v in values.split(",") if v.strip()]
    if not texts:
        raise UsageError(f"--values {values!r}: expected a comma-separated list such as "
                         f'"0 deg/h,0.01 deg/h"')
    return key, index, texts, [parse_factor_value(v, key, index, scenario) for v in texts]


def _write_batch(batch, out: Path, kind: str, title: str):
    from inslab import io
    from inslab.plot import plot_batch

    io.write_csv(out / "members.csv", batch.member_table())
    io.write_csv(out / "stats.csv", batch.stats_columns())
    plot_batch(batch, out / "plots", kind=kind, title=title)


@app.command()
def sweep(config: Path = typer.Argument(..., help="scenario TOML file"),
          factor: str = typer.Option(..., "--factor", help="factor to vary, KEY or KEY[INDEX], e.g. gyro_drift[1]"),
          values: str = typer.Option(..., "--values", help='comma-separated values with units, e.g. "0 deg/h,0.01 deg/h"'),
          out: Path = typer.Option(Path("out"), "--out", "-o", help="output folder")):
    """Run one member per value of a factor on the same truth; write members.csv, stats.csv, plots/family.png."""
    from inslab.batch import sweep as run_sweep
    from inslab.config import load_scenario

    scenario = load_scenario(config)
    key, index, texts, vals = _factor_values(scenario, factor, values)
    bar = LazyProgress(f"sweeping {factor}")
    try:
        batch = run_sweep(scenario, key, index, vals, labels=[f"{factor} = {t}" for t in texts], progress=bar)
    finally:
        bar.close()
    _write_batch(batch, out, "family", f"sweep of {factor}")
    _batch_table(batch, f"sweep of {factor}")
    _console().print(f"wrote {out}/ (members.csv, stats.csv, plots/family.png)")


@app.command()
def montecarlo(config: Path = typer.Argument(..., help="scenario TOML file"),
               members: int = typer.Option(1000, "--members", min=1, help="number of members"),
               sigma_file: Path = typer.Option(..., "--sigma-file", help="TOML with an [errors] table of 1-sigma values"),
               seed: Optional[int] = typer.Option(None, "--seed", help="seed of the random generator"),
               out: Path = typer.Option(Path("out"), "--out", "-o", help="output folder")):
    """Monte Carlo set of random constant errors N(0, sigma^2); writes members.csv, stats.csv, plots/envelope.png."""
    from inslab.batch import monte_carlo
    from inslab.config import load_scenario, load_sigmas

    scenario = load_scenario(config)
    sigmas = load_sigmas(sigma_file)
    if not sigmas.nonzero():
        raise UsageError(f"--sigma-file {sigma_file}: every sigma is zero; give at least one 1-sigma value")
    bar = LazyProgress(f"Monte Carlo, {members} members")
    try:
        batch = monte_carlo(scenario, sigmas, members, seed, progress=bar)
    finally:
        bar.close()
    _write_batch(batch, out, "envelope", f"Monte Carlo: {members} members, seed {seed}")
    _batch_table(batch, f"Monte Carlo, {members} members (2σ at the end and its maximum over time)")
    _console().print(f"wrote {out}/ (members.csv, stats.csv, plots/envelope.png)")


@app.command()
def study(name: str = typer.Argument(..., help="study name: factors, requirements, sphere, day, coriolis, gravity, i21, refined, alignment"),
          config: Optional[Path] = typer.Argument(None, help="scenario TOML (default: the study's built-in scenario)"),
          out: Path = typer.Option(Path("out"), "--out", "-o", help="output folder"),
          quick: bool = typer.Option(False, "--quick", help="reduced form (seconds)"),
          lang: str = typer.Option("en", "--lang", help="language of the figures and conclusions: en or ru"),
          spec: Optional[str] = typer.Option(None, "--spec", help="requirements only: accuracy spec TOML, or 802M (default)")):
    """Run one laboratory study (docs/specification.md §7) and write its figures, tables and conclusions."""
    from inslab.studies import STUDIES

    if name not in STUDIES:
        import difflib

        near = difflib.get_close_matches(name, list(STUDIES), n=1)
        hint = f"; did you mean {near[0]!r}?" if near else ""
        raise UsageError(f"unknown study {name!r}{hint} (expected one of {', '.join(STUDIES)})")
    scenario = None
    if config is not None:
        from inslab.config import load_scenario

        scenario = load_scenario(config)
    if lang not in ("en", "ru"):
        raise UsageError(f"--lang {lang!r}: expected 'en' or 'ru'")
    options = {}
    if spec is not None:
        if name != "requirements":
            raise UsageError(f"--spec {spec!r}: only the requirements study takes an accuracy specification")
        import tomllib

        from inslab.studies.requirements import load_spec

        try:
            options["spec"] = load_spec(spec)
        except (OSError, ValueError, KeyError, tomllib.TOMLDecodeError) as exc:
            raise UsageError(f"--spec {spec!r}: {exc}") from None
    res = STUDIES[name].run(scenario, out, quick=quick, lang=lang, **options)
    console = _console()
    for line in (res.conclusions_ru if lang == "ru" else res.conclusions_en):
        console.print(f"• {line}")
    console.print(f"wrote {out}/ ({len(res.figures)} figures, {len(res.tables)} tables)")


@app.command()
def report(config: Optional[Path] = typer.Argument(None, help="scenario TOML (default: the studies' built-in scenarios)"),
           out: Path = typer.Option(Path("report"), "--out", "-o", help="output folder"),
           lang: str = typer.Option("en", "--lang", help="en or ru"),
           quick: bool = typer.Option(False, "--quick", help="reduced studies (about a minute)")):
    """Run all studies and write the laboratory report (report.html and report.pdf)."""
    if lang not in ("en", "ru"):
        raise UsageError(f"--lang {lang!r}: expected 'en' or 'ru'")
    from inslab.report import build_report

    scenario = None
    if config is not None:
        from inslab.config import load_scenario

        scenario = load_scenario(config)
    paths = build_report(scenario, out, lang=lang, quick=quick)
    _console().print(f"wrote {paths.get('html')} and {paths.get('pdf')}")


def _batch_table(batch, title):
    import numpy as np
    from rich.table import Table

    from inslab.simulation import ERROR_COLUMNS

    st = batch.stats()
    table = Table(title=title)
    table.add_column("quantity")
    table.add_column("mean (final)", justify="right")
    table.add_column("2σ (final)", justify="right")
    table.add_column("max 2σ", justify="right")
    for name in ERROR_COLUMNS:
        s = st[name]
        table.add_row(name, f"{s['mean'][-1] + 0.0:+.5g}", f"{s['two_sigma'][-1]:.5g}", f"{np.max(s['two_sigma']):.5g}")
    _console().print(table)


def main(argv=None):
    """Entry point: run the app, turning input errors into one message and exit code 2."""
    from inslab._exceptions import ConfigError

    try:
        app(args=argv, standalone_mode=False)
    except (ConfigError, UsageError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)
    except typer.Exit as exc:
        sys.exit(exc.exit_code)
    except typer.Abort:
        print("aborted", file=sys.stderr)
        sys.exit(1)
    except Exception as exc:  # click usage errors
        import click

        if isinstance(exc, click.ClickException):
            exc.show()
            sys.exit(exc.exit_code)
        raise
    sys.exit(0)


if __name__ == "__main__":  # pragma: no cover
    main()
