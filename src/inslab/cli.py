"""The ``inslab`` command line.

Every failure a user can cause ends in one message on stderr and an exit code, never a
traceback (docs/robustness.md): 2 for bad input (an unknown option, a bad value, a missing
file, an impossible scenario, a resource limit), 3 when the simulation stops being finite,
130 when interrupted (Ctrl-C), 1 for an internal error (a bug: set ``INSLAB_TRACEBACK=1`` to
see its traceback). :func:`run_cli` is that wrapper around the typer :data:`app`; new commands
get it for free. Outputs are staged in a temporary folder and moved into ``--out`` only when
the command succeeded (:func:`inslab.io.staged_dir`).

Common options (``--max-memory``, ``--max-steps``) belong to the ``inslab`` command itself but
may be written anywhere on the line (``inslab run big.toml --max-memory 16GiB``).
"""
from __future__ import annotations

import contextlib
import contextvars
import os
import sys
import time
from pathlib import Path
from typing import Optional

import typer

from inslab._exceptions import EXIT_CODES
from inslab.cli_common import (  # noqa: F401  (re-exported: inslab.cli.UsageError, ...)
    ANNOUNCE_SECONDS,
    EXIT_INTERNAL,
    EXIT_INTERRUPTED,
    EXIT_NUMERIC,
    EXIT_OK,
    EXIT_USAGE,
    TYPER_CLICK_EXCEPTION,
    LazyProgress,
    UsageError,
    _SCHEDULER_HELP,
    _WORKERS_HELP,
    _bytes_option,
    _console,
    _err_console,
    _say,
    announce,
    member_executor,
    parse_bytes,
    print_warnings,
    staged_output,
    study_progress,
)

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  help="Simulate a platform INS (orthodromic or geographic trihedron) and study its errors.")


@app.callback()
def _common(max_memory: Optional[str] = typer.Option(
                None, "--max-memory", callback=_bytes_option, metavar="SIZE",
                help="memory limit of a run's outputs, e.g. 16GiB (default: 4 GiB or half the "
                     "physical memory); may be written after the command"),
            max_steps: Optional[float] = typer.Option(
                None, "--max-steps", min=1.0, metavar="N",
                help="limit of integration steps x members of a run (default 1e10); may be "
                     "written after the command")):
    """Simulate a platform INS with an orthodromic trihedron and study its errors."""
    from inslab._kernels import target

    if target.env_error():
        raise UsageError(target.env_error())
    from inslab.simulation import _LIMITS, current_limits

    lim = current_limits()
    from dataclasses import replace

    _LIMITS.set(replace(lim, **{k: float(v) for k, v in (("max_memory", max_memory), ("max_steps", max_steps))
                                if v is not None}))


#: options of the ``inslab`` command itself that may be written anywhere on the line
COMMON_OPTIONS = ("--max-memory", "--max-steps")


def hoist_common_options(argv: list[str]) -> list[str]:
    """Move :data:`COMMON_OPTIONS` (with their values) to the front of ``argv``, where typer
    expects the options of the ``inslab`` command; nothing after ``--`` moves."""
    front, rest = [], []
    i = 0
    while i < len(argv):
        tok = argv[i]
        if tok == "--":
            rest.extend(argv[i:])
            break
        name = tok.split("=", 1)[0]
        if name in COMMON_OPTIONS:
            if "=" in tok or i + 1 >= len(argv):
                front.append(tok)
                i += 1
            else:
                front.extend(argv[i:i + 2])
                i += 2
            continue
        rest.append(tok)
        i += 1
    return front + rest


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


def _run_and_write(scenario, out: Path, label: str, plotter=None):
    from inslab.outputs import write_run
    from inslab.simulation import check_budget, simulate

    console = _console()
    announce(check_budget(scenario))
    # the plot worker (if any) is stopped before the staged folder is moved into place or removed
    with staged_output(out) as stage, (plotter if plotter is not None else contextlib.nullcontext()):
        bar = LazyProgress(label)
        try:
            t0 = time.perf_counter()
            result = simulate(scenario, progress=bar)
            elapsed = time.perf_counter() - t0
        finally:
            bar.close()
        write_run(result, stage, plotter=plotter)
        aided_line = None
        if getattr(scenario, "aiding", None) is not None:  # [aiding]: the filter's solution beside the free one
            from inslab.aiding.run import aided_outputs

            aided_line = aided_outputs(result, stage)[1]
    if result.alignment is not None:
        console.print(alignment_table(result.alignment))
    console.print(summary_table(result))
    if aided_line:
        console.print(aided_line)
    print_warnings(result.warnings, console)
    console.print(f"{result.scenario.system.kind} system: simulated {result.t_s[-1]:.0f} s in {elapsed:.2f} s; wrote {out}/"
                  f" (timeseries.csv, summary.json, plots/)")
    return result


@app.command()
def run(config: Path = typer.Argument(..., help="scenario TOML file"),
        out: Path = typer.Option(Path("out"), "--out", "-o", help="output folder")):
    """Run the direct (ideal vs real) simulation of CONFIG and write its results to --out."""
    # the figures' process starts first: it imports matplotlib while this one loads and runs
    with _plot_worker() as plotter:
        from inslab.config import load_scenario

        scenario = load_scenario(config)
        _run_and_write(scenario, out, f"simulating {config.name}", plotter=plotter)


#: whether commands may start a plot worker (:mod:`inslab.plot_worker`): set by :func:`main`
#: called without argv (the console script's own process, where nothing but the command line is
#: imported yet: no threads to fork from) for that call only; never for callers of
#: :func:`run_cli`, :data:`app` or ``main(argv)`` (tests, scripts)
_PLOT_PROCESS = False


@contextlib.contextmanager
def _plot_worker():
    """A started :class:`~inslab.plot_worker.PlotWorker` (None where :data:`_PLOT_PROCESS` is
    off or it cannot start), closed on the way out whatever happened."""
    plotter = None
    if _PLOT_PROCESS:
        from inslab.plot_worker import PlotWorker

        plotter = PlotWorker.start()
    try:
        yield plotter
    finally:
        if plotter is not None:
            plotter.close()


def alignment_table(res):
    """A rich table of the platform angles at the end of each alignment stage."""
    from rich.table import Table

    noise = "" if res.noise is None else f", one realisation of the sensor noise (seed {res.noise.seed})"
    table = Table(title=f"alignment: {res.mode.title_en} ({res.settings.model} model){noise}, platform angles [arcmin]")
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
    with staged_output(out) as stage:
        res.write(stage)
    console = _console()
    console.print(alignment_table(res))
    console.print(f"wrote {out}/ (alignment.csv, summary.json, plots/alignment.png)")


@app.command()
def demo(out: Path = typer.Option(Path("inslab-demo"), "--out", "-o", help="output folder")):
    """Run the built-in default scenario (1 h parked at Moscow with typical errors)."""
    with _plot_worker() as plotter:  # as in `inslab run`
        from inslab.config import load_default

        _run_and_write(load_default(), out, "simulating the default scenario", plotter=plotter)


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
    with staged_output(out) as stage:
        cmp = run_compare(scenario)
        cmp.write(stage)
    from rich.table import Table

    table = Table(title="max |method - direct| / max |direct|")
    table.add_column("quantity")
    table.add_column("linear", justify="right")
    table.add_column("closed", justify="right")
    for name, row in cmp.metrics().items():
        table.add_row(name, *(("—" if row.get(m) is None else f"{row[m]:.3g}") for m in ("linear", "closed")))
    _console().print(table)
    _console().print(f"wrote {out}/ (compare.csv, compare.json, plots/)")


@app.command()
def study(name: str = typer.Argument(..., help="study name: factors, requirements, sphere, day, coriolis, gravity, i21, refined, noise_budget, alignment"),
          config: Optional[Path] = typer.Argument(None, help="scenario TOML (default: the study's built-in scenario)"),
          out: Path = typer.Option(Path("out"), "--out", "-o", help="output folder"),
          quick: bool = typer.Option(False, "--quick", help="reduced form (seconds)"),
          lang: str = typer.Option("en", "--lang", help="language of the figures and conclusions: en or ru"),
          spec: Optional[str] = typer.Option(None, "--spec", help="requirements only: accuracy spec TOML, or 802M (default)"),
          workers: Optional[int] = typer.Option(None, "--workers", help=_WORKERS_HELP + "; for the large member runs"),
          scheduler: Optional[str] = typer.Option(None, "--scheduler", help=_SCHEDULER_HELP + "; for the large member runs")):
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
    with staged_output(out) as stage, member_executor(workers, scheduler) as executor:
        res = STUDIES[name].run(scenario, stage, quick=quick, lang=lang, executor=executor, progress=study_progress,
                                **options)
    console = _console()
    for line in (res.conclusions_ru if lang == "ru" else res.conclusions_en):
        console.print(f"• {line}")
    console.print(f"wrote {out}/ ({len(res.figures)} figures, {len(res.tables)} tables)")


@app.command()
def report(config: Optional[Path] = typer.Argument(None, help="scenario TOML (default: the studies' built-in scenarios)"),
           out: Path = typer.Option(Path("report"), "--out", "-o", help="output folder"),
           lang: str = typer.Option("en", "--lang", help="en or ru"),
           quick: bool = typer.Option(False, "--quick", help="reduced studies (about a minute)"),
           workers: Optional[int] = typer.Option(None, "--workers", help=_WORKERS_HELP + "; for the studies' large member runs"),
           scheduler: Optional[str] = typer.Option(None, "--scheduler", help=_SCHEDULER_HELP + "; for the studies' large member runs"),
           pdf: Optional[bool] = typer.Option(None, "--pdf/--no-pdf", help="report.pdf, printed by Chromium: --pdf "
                                              "requires it (exit 2 without Chromium, report.html still written), "
                                              "--no-pdf skips it; default: written when Chromium is found, "
                                              "else a warning")):
    """Run all studies and write the laboratory report (report.html and report.pdf)."""
    if lang not in ("en", "ru"):
        raise UsageError(f"--lang {lang!r}: expected 'en' or 'ru'")
    import warnings

    from inslab.report import PdfSkippedWarning, build_report

    scenario = None
    if config is not None:
        from inslab.config import load_scenario

        scenario = load_scenario(config)
    with staged_output(out) as stage, member_executor(workers, scheduler) as executor, warnings.catch_warnings():
        warnings.simplefilter("ignore", PdfSkippedWarning)  # said below, once, in plain words
        paths = build_report(scenario, stage, lang=lang, quick=quick, executor=executor, progress=study_progress,
                             pdf=False if pdf is False else None)
    names = [Path(paths[k]).name for k in ("html", "pdf") if paths.get(k)]
    _console().print(f"wrote {' and '.join(str(out / n) for n in names)}")
    if paths.get("pdf_missing"):
        if pdf:  # asked for explicitly: the HTML is there, the command failed
            raise UsageError(f"--pdf: report.pdf not written: {paths['pdf_missing']}")
        from rich.markup import escape

        _err_console().print(f"[yellow]warning:[/yellow] report.pdf not written: {escape(paths['pdf_missing'])} "
                             "(report.html is complete; --no-pdf silences this)", soft_wrap=True)


@app.command()
def lab(host: str = typer.Option("127.0.0.1", "--host", help="address to bind (not loopback: an access token is required)"),
        port: int = typer.Option(8050, "--port", min=1, max=65535, help="port to bind"),
        no_browser: bool = typer.Option(False, "--no-browser", help="do not open a browser"),
        lang: str = typer.Option("en", "--lang", help="language of the page: en or ru"),
        token: Optional[str] = typer.Option(None, "--token", help="access token (default: none on loopback, "
                                                                  "a generated one otherwise)"),
        class_dir: Optional[Path] = typer.Option(None, "--class", help="the class folder of `inslab variants` "
                                                 "served at /class (default: $INSLAB_CLASS_DIR or ./inslab-class)")):
    """Start the interactive lab (a local web page) and open it in the browser."""
    if lang not in ("en", "ru"):
        raise UsageError(f"--lang {lang!r}: expected 'en' or 'ru'")
    if class_dir is not None:
        from inslab.instructor import InstructorError
        from inslab.instructor.store import ClassFolder

        try:
            ClassFolder(class_dir)
        except InstructorError as exc:
            raise UsageError(f"--class {exc.message}") from None
        os.environ["INSLAB_CLASS_DIR"] = str(class_dir.resolve())  # read by the /class routes
    from inslab.lab import serve

    try:
        serve(host, port, token=token, lang=lang, open_browser=not no_browser,
              echo=lambda text: _console().print(text, markup=False, highlight=False))
    except ValueError as exc:
        raise UsageError(str(exc)) from None


from inslab.cli_instructor import register as _register_instructor  # noqa: E402  (variants, check)

_register_instructor(app)

from inslab.cli_allan import register as _register_allan  # noqa: E402  (allan)

_register_allan(app)

from inslab.cli_batch import register as _register_batch  # noqa: E402  (sweep, montecarlo, covariance)

_register_batch(app)


# -- the wrapper: every exception a user can cause -> one message + an exit code -------------
def _usage_message(exc) -> str:
    """One line for a typer/click usage error: the message and where to find help."""
    msg = exc.format_message()
    ctx = getattr(exc, "ctx", None)
    if ctx is not None:
        with contextlib.suppress(Exception):
            msg += f" (see '{ctx.command_path} --help')"
    return msg


def run_cli(argv=None) -> int:
    """Run the ``inslab`` app on ``argv`` (default ``sys.argv[1:]``) and return its exit code.

    Prints one ``error: ...`` message on stderr for every failure a user can cause, and
    never lets an exception escape (docs/robustness.md):

    ============================================================  ====
    typer usage errors (unknown option, bad or missing value)      2
    :class:`~inslab._exceptions.ConfigError`, :class:`UsageError`  2
    :class:`~inslab._exceptions.BudgetError` (resource limits)     2
    OSError (a file that cannot be read or written), MemoryError   2
    :class:`~inslab._exceptions.NumericalError`                    3
    KeyboardInterrupt (Ctrl-C, SIGINT)                             130
    anything else: an internal error                               1
    ============================================================  ====
    """
    from inslab import _kernels

    # one line on the terminal when a numba kernel is about to be compiled (first run only)
    _kernels.set_compile_notice(lambda msg: print(msg, file=sys.stderr, flush=True))
    args = hoist_common_options(list(sys.argv[1:] if argv is None else argv))
    try:
        # a copy of the context: the common options' limits do not leak past this call
        rv = contextvars.copy_context().run(app, args=args, prog_name="inslab", standalone_mode=False)
    except KeyboardInterrupt:
        rv = EXIT_INTERRUPTED
    except typer.Exit as exc:  # older typer raises it instead of returning the code
        rv = exc.exit_code
    except typer.Abort:  # older typer/click: Ctrl-C or end of input at a prompt
        rv = EXIT_INTERRUPTED
    except tuple(EXIT_CODES) + (UsageError,) as exc:
        _say(f"error: {exc}")
        return exc.exit_code
    except TYPER_CLICK_EXCEPTION as exc:
        if type(exc).__name__ == "NoArgsIsHelpError":  # `inslab` alone: the help is the answer
            print(exc.format_message())
            return EXIT_OK
        _say(f"error: {_usage_message(exc)}")
        return int(getattr(exc, "exit_code", EXIT_USAGE) or EXIT_USAGE)
    except MemoryError:
        _say("error: out of memory; shorten run.duration or lengthen run.output_interval "
             "(or use fewer members), or lower --max-memory so that the run is refused before it starts")
        return EXIT_USAGE
    except OSError as exc:
        where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
        _say(f"error: {where}{exc.strerror or exc}")
        return EXIT_USAGE
    except Exception as exc:  # a bug: say so, in one line unless asked for the traceback
        if os.environ.get("INSLAB_TRACEBACK"):
            import traceback

            traceback.print_exc()
        _say(f"error: internal error (a bug in inslab; please report it with the command line): "
             f"{type(exc).__name__}: {exc} (INSLAB_TRACEBACK=1 shows the traceback)")
        return EXIT_INTERNAL
    code = rv if isinstance(rv, int) and not isinstance(rv, bool) else EXIT_OK
    if code == EXIT_INTERRUPTED:
        _say("interrupted: nothing was written (the previous contents of --out are unchanged)")
    return code


def main(argv=None):
    """Entry point of the ``inslab`` console script: :func:`run_cli`, then exit with its code."""
    global _PLOT_PROCESS
    # the console script's own process only (argv None): callers that pass argv (tests, scripts)
    # run in processes whose threads a fork would copy; and only for this call
    before, _PLOT_PROCESS = _PLOT_PROCESS, argv is None
    try:
        code = run_cli(argv)
    except KeyboardInterrupt:  # a Ctrl-C between the wrapper's own lines
        code = EXIT_INTERRUPTED
    finally:
        _PLOT_PROCESS = before
    if code == EXIT_INTERRUPTED and argv is None:
        # CPython remembers a KeyboardInterrupt that left code run by exec() (dataclasses,
        # numba and typer build code that way) even when it was caught, and then ends the
        # process with SIGINT instead of the exit code; the staged outputs are already
        # removed, so leave at once with the documented code
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                stream.flush()
        os._exit(code)
    sys.exit(code)


if __name__ == "__main__":  # pragma: no cover
    main()
