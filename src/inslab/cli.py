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
                  help="Simulate a platform INS with an orthodromic trihedron and study its errors.")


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
        table.add_row(name, f"{s['final'][name]:+.5g}", f"{s['max_abs'][name]:.5g}")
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
    console.print(summary_table(result))
    console.print(f"simulated {result.t_s[-1]:.0f} s in {elapsed:.2f} s; wrote {paths['timeseries'].parent}/"
                  f" (timeseries.csv, summary.json, plots/)")
    return result


@app.command()
def run(config: Path = typer.Argument(..., help="scenario TOML file"),
        out: Path = typer.Option(Path("out"), "--out", "-o", help="output folder")):
    """Run the direct (ideal vs real) simulation of CONFIG and write its results to --out."""
    from inslab.config import load_scenario

    scenario = load_scenario(config)
    _run_and_write(scenario, out, f"simulating {config.name}")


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
    from inslab.errormodel.compare import compare as run_compare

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
