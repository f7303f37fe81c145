"""Statistics columns and per-member tables (CSV or Parquet, written as the members stream)."""
from __future__ import annotations

from contextlib import ExitStack
from pathlib import Path

import numpy as np

from inslab.errors import FACTORS, flat_index
from inslab.simulation import ERROR_COLUMNS


# -- shared pieces of both forms -----------------------------------------------------------
STAT_KEYS = ("mean", "std", "two_sigma", "q9545")


def _stats_dict(mean, std, q, n_out: int) -> dict[str, dict[str, np.ndarray]]:
    """Split flat (F,) statistics into per-column dicts (layout: column-major over ERROR_COLUMNS)."""
    out = {}
    for c, name in enumerate(ERROR_COLUMNS):
        sl = slice(c * n_out, (c + 1) * n_out)
        mu, sd = mean[sl], std[sl]
        out[name] = {"mean": mu, "std": sd, "two_sigma": 2 * sd, "lo": mu - 2 * sd, "hi": mu + 2 * sd,
                     "q9545": q[sl]}
    return out


def stats_columns(t_s, stats: dict) -> dict[str, np.ndarray]:
    """Flat CSV columns: ``t_s``, then per error column ``.mean``, ``.std``, ``.two_sigma``
    (2 std) and ``.q9545`` (empirical 95.45 % quantile of |.|), in the column's units."""
    cols = {"t_s": np.asarray(t_s)}
    for name, st in stats.items():
        for k in STAT_KEYS:
            cols[f"{name}.{k}"] = st[k]
    return cols


def factor_columns(varying) -> tuple[tuple[str, int], ...]:
    """(table column name, packed index) of the factors flagged in ``varying`` (n_err,)."""
    out = []
    for key, info in FACTORS.items():
        for i in range(info.size):
            j = flat_index(key, None if info.size == 1 else i)
            if varying[j]:
                name = key if info.size == 1 else f"{key}[{i}]"
                out.append((f"{name}_si", j))
    return tuple(out)


def member_table(i0: int, errs, columns, factor_cols) -> dict[str, np.ndarray]:
    """Per-member table rows of members ``i0 ..``: index, factors [SI], final and max |.|."""
    m = np.atleast_2d(errs).shape[0]
    cols = {"member": np.arange(i0, i0 + m, dtype=float)}
    # copies, not views: a view would keep the members' whole time series alive
    for name, j in factor_cols:
        cols[name] = errs[:, j].copy()
    for name in ERROR_COLUMNS:
        y = np.atleast_2d(columns[name])
        cols[f"{name}.final"] = y[:, -1].copy()
        cols[f"{name}.max_abs"] = np.max(np.abs(y), axis=1)
    return cols


# -- the per-member table writer ------------------------------------------------------------
#: members up to which the table is CSV (``auto``); beyond, Parquet
CSV_MEMBER_LIMIT = 100_000
#: rows per Parquet row group (fixed, so the file does not depend on the chunking)
PARQUET_ROW_GROUP = 16384
TABLE_FORMATS = ("auto", "csv", "parquet")


def table_format(members: int, fmt: str = "auto") -> str:
    """``csv`` or ``parquet`` for a table of ``members`` rows."""
    if fmt not in TABLE_FORMATS:
        raise ValueError(f"table format: expected one of {', '.join(TABLE_FORMATS)}, got {fmt!r}")
    if fmt == "auto":
        return "csv" if members <= CSV_MEMBER_LIMIT else "parquet"
    return fmt


class MemberTableWriter:
    """Writes the per-member table in member order, in pieces, atomically at :meth:`close`.

    ``path`` without suffix; ``fmt`` ``csv`` (same format as :func:`inslab.io.write_csv`) or
    ``parquet`` (float64 columns, ``member`` int64, row groups of :data:`PARQUET_ROW_GROUP`).
    """

    def __init__(self, path, fmt: str):
        from inslab import io

        self.fmt = fmt
        self.path = Path(path).with_suffix("." + fmt)
        self._stack = ExitStack()
        self._fh = self._stack.enter_context(io.atomic_open(self.path, "w" if fmt == "csv" else "wb",
                                                            **({"encoding": "utf-8", "newline": ""} if fmt == "csv" else {})))
        self._names = None
        self._pq = None
        self._buf = []
        self._rows = 0

    def write(self, cols: dict):
        from inslab import io

        if self._names is None:
            self._names = list(cols)
            if self.fmt == "csv":
                self._fh.write(io.csv_text(cols, header=True, rows=False))
        if self.fmt == "csv":
            self._fh.write(io.csv_text(cols, header=False))
            return
        self._buf.append(cols)
        self._rows += len(cols["member"])
        while self._rows >= PARQUET_ROW_GROUP:
            self._flush(PARQUET_ROW_GROUP)

    def _flush(self, rows):
        import pyarrow as pa
        import pyarrow.parquet as pq

        merged = {k: np.concatenate([b[k] for b in self._buf]) for k in self._names}
        head = {k: v[:rows] for k, v in merged.items()}
        arrays = [pa.array(head[k].astype(np.int64) if k == "member" else head[k]) for k in self._names]
        tbl = pa.Table.from_arrays(arrays, names=self._names)
        if self._pq is None:
            self._pq = pq.ParquetWriter(self._fh, tbl.schema, compression="zstd")
        self._pq.write_table(tbl, row_group_size=rows)
        rest = {k: v[rows:] for k, v in merged.items()}
        self._buf = [rest] if len(rest["member"]) else []
        self._rows = len(rest["member"])

    def close(self) -> Path:
        if self.fmt == "parquet":
            if self._rows:
                self._flush(self._rows)
            if self._pq is not None:
                self._pq.close()
        self._stack.close()
        return self.path

    def abort(self):
        """Drop the partial file (nothing is left at ``path``)."""
        exc = RuntimeError("member table aborted")
        try:
            self._stack.__exit__(RuntimeError, exc, None)
        except RuntimeError:
            pass
