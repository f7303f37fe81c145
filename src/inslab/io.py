"""Atomic output writers: nothing already written is lost or left half-written.

Every file is written to a temporary file in the same folder and then renamed over the
target with :func:`os.replace` (atomic on POSIX and Windows). A whole output folder is
staged with :func:`staged_dir`: the command writes into a temporary sibling of ``--out``,
which is moved into place only when everything succeeded, so a failure or Ctrl-C leaves the
previous contents of ``--out`` as they were (docs/robustness.md).

The input tables' CSV rows and header cells are read here too (:func:`csv_rows`,
:func:`header_cell`: one reader for the track files and the static logs).
"""
from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import re
import shutil
import signal
import tempfile
import threading
from pathlib import Path

import numpy as np


@contextlib.contextmanager
def atomic_open(path, mode="w", **kw):
    """Open a temporary sibling of ``path`` for writing; rename it over ``path`` on success."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the file ordinary permissions
    try:
        with os.fdopen(fd, mode, **kw) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


#: suffix of the staging folders of :func:`staged_dir` (hidden: their names start with ".")
STAGING_SUFFIX = ".inslab-tmp"


@contextlib.contextmanager
def _signals_deferred():
    """Hold SIGINT and SIGTERM back (delivered on exit) in the main thread on POSIX."""
    can = (hasattr(signal, "pthread_sigmask") and threading.current_thread() is threading.main_thread())
    if not can:  # pragma: no cover - Windows or a worker thread
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _commit(stage: Path, out: Path) -> None:
    """Move the staged files into ``out``: one rename when ``out`` does not exist, else
    each file over its target (each atomic), with Ctrl-C held back until all are moved."""
    with _signals_deferred():
        if not out.exists():
            os.rename(stage, out)
            return
        for root, dirs, files in os.walk(stage):
            rel = Path(root).relative_to(stage)
            target_dir = out / rel
            target_dir.mkdir(parents=True, exist_ok=True)
            for name in files:
                os.replace(Path(root) / name, target_dir / name)


@contextlib.contextmanager
def staged_dir(out):
    """Stage the contents of output folder ``out``; yields the staging folder.

    Write everything into the yielded folder (a hidden temporary sibling of ``out``). When
    the block ends normally its files are moved into ``out`` (created if needed; other
    files already in ``out`` are kept, files of the same name replaced). When it raises,
    including KeyboardInterrupt, the staging folder is deleted and ``out`` is untouched.

    Raises
    ------
    NotADirectoryError
        ``out`` exists and is not a folder.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise NotADirectoryError(20, "exists and is not a folder", str(out))
    parent = out.absolute().parent
    parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=f".{out.absolute().name}.", suffix=STAGING_SUFFIX, dir=parent))
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(stage, 0o777 & ~umask)  # mkdtemp makes 0700; give the folder ordinary permissions
        yield stage
        _commit(stage, out)
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def write_text(path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (UTF-8)."""
    with atomic_open(path, "w", encoding="utf-8", newline="") as fh:
        fh.write(text)
    return Path(path)


def csv_text(columns: dict, fmt: str = "%.10g", *, header: bool = True, rows: bool = True) -> str:
    """The CSV text of a dict of equal-length 1-D arrays: the header row and/or the data rows
    (pieces of one table can be written one after another, e.g. by a streaming writer)."""
    names = list(columns)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    if header:
        w.writerow(names)
    if rows:
        data = np.column_stack([np.asarray(columns[n], dtype=float) for n in names]) + 0.0  # no "-0"
        for row in data:
            w.writerow(["" if math.isnan(v) else fmt % v for v in row])
    return buf.getvalue()


def write_csv(path, columns: dict, fmt: str = "%.10g") -> Path:
    """Write a dict of equal-length 1-D arrays as a CSV with a header row, atomically.

    NaN is written as an empty field (loads as missing in spreadsheets and pandas). The
    text is streamed to the file in blocks of rows, so memory does not grow with its size.
    """
    names = list(columns)
    n = len(np.asarray(columns[names[0]])) if names else 0
    with atomic_open(path, "w", encoding="utf-8", newline="") as fh:
        fh.write(csv_text(columns, fmt, rows=False))
        for r0 in range(0, n, CSV_BLOCK_ROWS):
            block = {k: np.asarray(v)[r0:r0 + CSV_BLOCK_ROWS] for k, v in columns.items()}
            fh.write(csv_text(block, fmt, header=False))
    return Path(path)


#: rows formatted at a time by :func:`write_csv`
CSV_BLOCK_ROWS = 4096


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def write_json(path, data) -> Path:
    """Write ``data`` as indented JSON atomically (NaN/inf become null)."""
    return write_text(path, json.dumps(_jsonable(data), indent=2, ensure_ascii=False) + "\n")


def save_figure(fig, path, dpi: int = 120) -> Path:
    """Save a matplotlib figure atomically as PNG."""
    with atomic_open(path, "wb") as fh:
        fig.savefig(fh, format="png", dpi=dpi)
    return Path(path)


#: a CSV header cell: a name and optionally its unit in brackets or parentheses, e.g.
#: ``altitude [ft]``, ``t (min)``
_HEADER_CELL = re.compile(r"^\s*(?P<name>[^\[(]*?)\s*(?:\[\s*(?P<bracket>[^\]]*?)\s*\]|\(\s*(?P<paren>[^)]*?)\s*\))?\s*$")


def csv_rows(path) -> list:
    """The rows of a UTF-8 CSV file without empty rows and comment lines (first cell starting
    with ``#``): the header row first (counted from it: row i is the i-th data row)."""
    with open(path, newline="", encoding="utf-8") as fh:
        return [r for r in csv.reader(fh) if r and not r[0].lstrip().startswith("#")]


def header_cell(cell: str):
    """(name, unit or None) of a header cell ``name [unit]`` or ``name (unit)`` (both
    stripped); None when the cell is not of that form."""
    m = _HEADER_CELL.match(cell)
    return (m.group("name"), m.group("bracket") or m.group("paren") or None) if m else None
