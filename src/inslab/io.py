"""Atomic output writers: nothing already written is lost or left half-written.

Every file is written to a temporary file in the same folder and then renamed over the
target with :func:`os.replace` (atomic on POSIX and Windows).
"""
from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import tempfile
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

    NaN is written as an empty field (loads as missing in spreadsheets and pandas).
    """
    return write_text(path, csv_text(columns, fmt))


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
