"""What the ``inslab`` commands share: exit codes, consoles, progress, staged outputs, sizes,
the member executors and the options' help texts.

This module imports nothing of the commands (:mod:`inslab.cli` and the ``cli_*`` modules of
commands build on it; it never imports them back).
"""
from __future__ import annotations

import contextlib
import re
import sys
import time
from pathlib import Path
from typing import Optional

import typer

#: exit codes (docs/robustness.md)
EXIT_OK, EXIT_INTERNAL, EXIT_USAGE, EXIT_NUMERIC, EXIT_INTERRUPTED = 0, 1, 2, 3, 130


#: a run expected to take longer than this [s] is announced (its figures on stderr)
ANNOUNCE_SECONDS = 3.0


#: the base class of typer's usage errors. typer >= 0.29 carries its own copy of click
#: (``typer._click``) and no longer installs click; older ones re-export click's classes. Both
#: are found from a class typer exports, so this never imports click by name.
TYPER_CLICK_EXCEPTION = next(c for c in typer.BadParameter.__mro__ if c.__name__ == "ClickException")


class UsageError(Exception):
    """A bad command-line value (exit code 2)."""

    exit_code = EXIT_USAGE


def _console():
    from rich.console import Console

    return Console(stderr=False, highlight=False)


def _err_console():
    from rich.console import Console

    return Console(stderr=True, highlight=False)


def _say(text: str) -> None:
    """One line on stderr (plain text, no markup)."""
    print(text, file=sys.stderr, flush=True)


class LazyProgress:
    """A rich progress bar with an ETA, on stderr, only on a terminal, and only when the
    work takes more than ``delay`` seconds."""

    def __init__(self, description: str, delay: float = 1.0, console=None):
        self.description = description
        self.delay = delay
        self.start = time.perf_counter()
        self.console = console if console is not None else _err_console()
        self._progress = None
        self._task = None

    def __call__(self, done: int, total: int):
        if self._progress is None:
            if (not self.console.is_terminal or time.perf_counter() - self.start < self.delay
                    or done >= total):
                return
            from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

            self._progress = Progress(TextColumn("{task.description}"), BarColumn(),
                                      TextColumn("{task.percentage:>5.1f}%"), TimeRemainingColumn(),
                                      console=self.console, transient=True)
            self._progress.start()
            self._task = self._progress.add_task(self.description, total=total)
        self._progress.update(self._task, completed=done)

    def close(self):
        if self._progress is not None:
            self._progress.stop()


def announce(budget) -> None:
    """Print the figures of a run expected to take more than :data:`ANNOUNCE_SECONDS`."""
    if budget.seconds > ANNOUNCE_SECONDS:
        _say(f"this run: {budget.describe()}; Ctrl-C stops it and writes nothing")


def print_warnings(warnings, console=None) -> None:
    """The validity warnings of a result, one ``warning:`` line each, with the results on
    stdout (the text verbatim: rich markup such as ``[model]`` escaped)."""
    from rich.markup import escape

    console = console if console is not None else _console()
    for w in warnings:
        console.print(f"[yellow]warning:[/yellow] {escape(w)}")


@contextlib.contextmanager
def staged_output(out: Path):
    """:func:`inslab.io.staged_dir` for ``--out``, with a usage error for a bad path."""
    from inslab import io

    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {out}: expected a folder (new or existing), got an existing file")
    with io.staged_dir(out) as stage:
        yield stage


# -- common options ------------------------------------------------------------------------
_BYTE_UNITS = {"": 1, "b": 1, "k": 1e3, "kb": 1e3, "m": 1e6, "mb": 1e6, "g": 1e9, "gb": 1e9,
               "t": 1e12, "tb": 1e12, "p": 1e15, "pb": 1e15, "kib": 2**10, "mib": 2**20,
               "gib": 2**30, "tib": 2**40, "pib": 2**50}


_BYTES_RE = re.compile(r"^\s*([0-9]*\.?[0-9]+(?:[eE][+-]?[0-9]+)?)\s*([A-Za-z]*)\s*$")


def parse_bytes(text: str) -> float:
    """``"16GiB"``, ``"500 MB"``, ``"2e9"`` -> bytes; ValueError for anything else."""
    m = _BYTES_RE.match(str(text))
    unit = m.group(2).lower() if m else None
    if m is None or unit not in _BYTE_UNITS:
        raise ValueError(f"{text!r}: expected a size such as 16GiB, 500MB or 2e9 (bytes)")
    value = float(m.group(1)) * _BYTE_UNITS[unit]
    if not 0 < value < float("inf"):
        raise ValueError(f"{text!r}: expected a positive size such as 16GiB")
    return value


def _bytes_option(value: Optional[str]) -> Optional[float]:
    if value is None:
        return None
    try:
        return parse_bytes(value)
    except ValueError as exc:
        raise typer.BadParameter(str(exc)) from None


@contextlib.contextmanager
def member_executor(workers, scheduler, console=None):
    """Where member runs go: in-process (neither option), a local Dask cluster of
    ``workers`` processes on 127.0.0.1, or the cluster of ``scheduler``; prints the cluster
    and the link to its dashboard when it has one. Closes a local cluster at the end."""
    from inslab.batch import InProcess

    if workers is not None and scheduler is not None:
        raise UsageError("give either --scheduler tcp://HOST:PORT or --workers N, not both")
    if workers is None and scheduler is None:
        yield InProcess()
        return
    from inslab.distributed import DaskExecutor, cluster_client, dashboard_link

    console = console if console is not None else _console()
    with cluster_client(scheduler, workers) as client:
        executor = DaskExecutor(client)
        link = dashboard_link(client)
        console.print(f"{executor.description}" + (f"; dashboard: {link}" if link else "; no dashboard"))
        yield executor


def study_progress(description: str, members: int):
    """The progress bar of a study's member run (stderr, only on a terminal)."""
    from inslab.distributed import MemberProgress

    return MemberProgress(description, members, console=_err_console())


_WORKERS_HELP = "run on a local Dask cluster of N worker processes (127.0.0.1)"


_SCHEDULER_HELP = "run on the Dask cluster of this scheduler, tcp://HOST:PORT"


_CHUNK_HELP = "members per task (rounded up to a multiple of 256; default: about 4 tasks per worker, >= 0.5 s each)"


_TABLE_HELP = "per-member table format: auto (CSV up to 100000 members, else Parquet), csv or parquet"

