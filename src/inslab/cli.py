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


def _run_members_cli(scenario, source, out: Path, *, kind: str, title: str, description: str, labels, keep: int,
                     workers, scheduler, chunk, table: str):
    """Run members in-process (default), on a local cluster (--workers) or a scheduler
    (--scheduler); write members.csv|parquet, stats.csv and the plot; return the run."""
    import contextlib

    from inslab import io
    from inslab.batch import InProcess, run_members, table_format
    from inslab.distributed import MemberProgress
    from inslab.plot import plot_batch

    if workers is not None and scheduler is not None:
        raise UsageError("give either --scheduler tcp://HOST:PORT or --workers N, not both")
    if chunk is not None and chunk < 1:
        raise UsageError(f"--chunk {chunk}: expected a number of members >= 1")
    try:
        fmt = table_format(len(source), table)
    except ValueError:
        raise UsageError(f"--table {table!r}: expected auto, csv or parquet") from None
    console = _console()
    with contextlib.ExitStack() as stack:
        executor = InProcess()
        if workers is not None or scheduler is not None:
            from inslab.distributed import DaskExecutor, cluster_client, dashboard_link

            client = stack.enter_context(cluster_client(scheduler, workers))
            executor = DaskExecutor(client)
            link = dashboard_link(client)
            console.print(f"{executor.description}" + (f"; dashboard: {link}" if link else ""))
        bar = MemberProgress(description, len(source))
        try:
            run = run_members(scenario, source, executor=executor, chunk=chunk, table=out / "members", table_fmt=fmt,
                              keep=keep, labels=labels, progress=bar)
        finally:
            bar.close()
    io.write_csv(out / "stats.csv", run.stats_columns())
    plot_batch(run, out / "plots", kind=kind, title=title)
    console.print(f"{run.members} members in {run.seconds:.1f} s ({run.member_steps / run.seconds / 1e6:.1f} M "
                  f"member-steps/s, {len(run.tasks)} tasks of {run.chunk} members, {executor.description})")
    return run


_WORKERS_HELP = "run on a local Dask cluster of N worker processes (127.0.0.1)"
_SCHEDULER_HELP = "run on the Dask cluster of this scheduler, tcp://HOST:PORT"
_CHUNK_HELP = "members per task (rounded up to a multiple of 256; default: about 4 tasks per worker, >= 0.5 s each)"
_TABLE_HELP = "per-member table format: auto (CSV up to 100000 members, else Parquet), csv or parquet"


@app.command()
def sweep(config: Path = typer.Argument(..., help="scenario TOML file"),
          factor: str = typer.Option(..., "--factor", help="factor to vary, KEY or KEY[INDEX], e.g. gyro_drift[1]"),
          values: str = typer.Option(..., "--values", help='comma-separated values with units, e.g. "0 deg/h,0.01 deg/h"'),
          out: Path = typer.Option(Path("out"), "--out", "-o", help="output folder"),
          workers: Optional[int] = typer.Option(None, "--workers", help=_WORKERS_HELP),
          scheduler: Optional[str] = typer.Option(None, "--scheduler", help=_SCHEDULER_HELP),
          chunk: Optional[int] = typer.Option(None, "--chunk", help=_CHUNK_HELP),
          table: str = typer.Option("auto", "--table", help=_TABLE_HELP)):
    """Run one member per value of a factor on the same truth; write members.csv, stats.csv, plots/family.png."""
    from inslab.batch import sweep_members
    from inslab.config import load_scenario

    scenario = load_scenario(config)
    key, index, texts, vals = _factor_values(scenario, factor, values)
    source = sweep_members(scenario, key, index, vals)
    run = _run_members_cli(scenario, source, out, kind="family", title=f"sweep of {factor}",
                           description=f"sweeping {factor}", labels=[f"{factor} = {t}" for t in texts],
                           keep=min(len(texts), 200), workers=workers, scheduler=scheduler, chunk=chunk, table=table)
    _batch_table(run, f"sweep of {factor}")
    _console().print(f"wrote {out}/ ({run.table_path.name}, stats.csv, plots/family.png)")


@app.command()
def montecarlo(config: Path = typer.Argument(..., help="scenario TOML file"),
               members: int = typer.Option(1000, "--members", min=1, help="number of members"),
               sigma_file: Path = typer.Option(..., "--sigma-file", help="TOML with an [errors] table of 1-sigma values"),
               seed: Optional[int] = typer.Option(None, "--seed", min=0, help="seed of the random generator (default: fresh, printed)"),
               out: Path = typer.Option(Path("out"), "--out", "-o", help="output folder"),
               workers: Optional[int] = typer.Option(None, "--workers", help=_WORKERS_HELP),
               scheduler: Optional[str] = typer.Option(None, "--scheduler", help=_SCHEDULER_HELP),
               chunk: Optional[int] = typer.Option(None, "--chunk", help=_CHUNK_HELP),
               table: str = typer.Option("auto", "--table", help=_TABLE_HELP)):
    """Monte Carlo set of random constant errors N(0, sigma^2); writes members.csv, stats.csv, plots/envelope.png.

    Member i draws from SeedSequence(seed, spawn_key=(i,)): the results do not depend on
    where or in which chunks the members ran.
    """
    from inslab.batch import monte_carlo_members
    from inslab.config import load_scenario, load_sigmas

    scenario = load_scenario(config)
    sigmas = load_sigmas(sigma_file)
    if not sigmas.nonzero():
        raise UsageError(f"--sigma-file {sigma_file}: every sigma is zero; give at least one 1-sigma value")
    source = monte_carlo_members(scenario, sigmas, members, seed)
    run = _run_members_cli(scenario, source, out, kind="envelope",
                           title=f"Monte Carlo: {members} members, seed {source.seed}",
                           description=f"Monte Carlo, {members} members", labels=None, keep=20,
                           workers=workers, scheduler=scheduler, chunk=chunk, table=table)
    _batch_table(run, f"Monte Carlo, {members} members (2σ at the end and its maximum over time)")
    if seed is None:
        _console().print(f"seed {source.seed} (pass --seed {source.seed} to repeat this run)")
    _console().print(f"wrote {out}/ ({run.table_path.name}, stats.csv, plots/envelope.png)")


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


@app.command()
def lab(host: str = typer.Option("127.0.0.1", "--host", help="address to bind (not loopback: an access token is required)"),
        port: int = typer.Option(8050, "--port", min=1, max=65535, help="port to bind"),
        no_browser: bool = typer.Option(False, "--no-browser", help="do not open a browser"),
        lang: str = typer.Option("en", "--lang", help="language of the page: en or ru"),
        token: Optional[str] = typer.Option(None, "--token", help="access token (default: none on loopback, "
                                                                  "a generated one otherwise)")):
    """Start the interactive lab (a local web page) and open it in the browser."""
    if lang not in ("en", "ru"):
        raise UsageError(f"--lang {lang!r}: expected 'en' or 'ru'")
    from inslab.lab import serve

    try:
        serve(host, port, token=token, lang=lang, open_browser=not no_browser,
              echo=lambda text: _console().print(text, markup=False, highlight=False))
    except ValueError as exc:
        raise UsageError(str(exc)) from None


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
    table.add_column("95.45 % |.| (final)", justify="right")
    for name in ERROR_COLUMNS:
        s = st[name]
        table.add_row(name, f"{s['mean'][-1] + 0.0:+.5g}", f"{s['two_sigma'][-1]:.5g}", f"{np.max(s['two_sigma']):.5g}",
                      f"{s['q9545'][-1]:.5g}")
    _console().print(table)


def main(argv=None):
    """Entry point: run the app, turning input errors into one message and exit code 2."""
    from inslab import _kernels
    from inslab._exceptions import ConfigError

    # one line on the terminal when a numba kernel is about to be compiled (first run only)
    _kernels.set_compile_notice(lambda msg: print(msg, file=sys.stderr, flush=True))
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
