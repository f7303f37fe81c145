"""Streaming runs: members in chunks through an executor (in-process or Dask), online
statistics merged in a fixed order, the per-member table written as it goes."""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from inslab import stats as _st
from inslab._kernels import twin as _k
from inslab.scenario import Scenario
from inslab._exceptions import NumericalError
from inslab.motion import plan_motion
from inslab.simulation import ERROR_COLUMNS, likely_cause, prepare_run, validity_warnings
from inslab.batch.tasks import (
    BATCH_BYTES,
    EXACT_TASKS_PER_SLOT,
    InProcess,
    default_chunk,
    round_chunk,
)
from inslab.batch.tables import MemberTableWriter, _stats_dict, stats_columns, table_format
from inslab.batch.chunks import ReducePlan, _concat, run_chunk


# -- the streaming run ---------------------------------------------------------------------
@dataclass
class MemberRun:
    """Result of :func:`run_members`: statistics of all members, a few members' series.

    Attributes
    ----------
    scenario : Scenario
    members : int
    t_s : numpy.ndarray
        (n_out,) output times [s].
    stats_by_column : dict
        Per error column: ``mean``, ``std``, ``two_sigma``, ``lo``, ``hi``, ``q9545`` (n_out,).
    quantile : str
        ``exact`` or ``sketch`` (:mod:`inslab.stats`).
    columns : dict
        Error columns of the first ``len(labels)`` members, each (kept, n_out) (for plots).
    labels : list of str
    table : dict or None
        The per-member table in memory (when no file was written).
    table_path : Path or None
    seed : int or None
        The Monte Carlo seed (resolved).
    chunk : int
        Members per task as run (a multiple of :data:`inslab.stats.STAT_BLOCK`).
    tasks : list of dict
        Per task: ``i0``, ``i1``, ``seconds``, ``truth_seconds``, ``host``, ``bytes``.
    seconds : float
        Wall time of the run [s].
    client_seconds : float
        Time the client spent merging results and writing the table [s] (the serial part).
    peak_abs : dict
        Per error column, the largest |value| over all members and times (its units).
    """

    scenario: Scenario
    members: int
    t_s: np.ndarray
    stats_by_column: dict
    quantile: str
    columns: dict
    labels: list
    table: dict | None
    table_path: Path | None
    seed: int | None
    chunk: int
    tasks: list
    seconds: float
    client_seconds: float = 0.0
    peak_abs: dict = field(default_factory=dict)

    def stats(self) -> dict:
        return self.stats_by_column

    @property
    def warnings(self) -> list[str]:
        """Where any member leaves the range of the model's linearisations
        (:func:`inslab.simulation.validity_warnings`, on the members' peak |.|)."""
        if not self.peak_abs:
            return []
        return validity_warnings(self.scenario, {c: np.array([v]) for c, v in self.peak_abs.items()})

    def stats_columns(self) -> dict[str, np.ndarray]:
        return stats_columns(self.t_s, self.stats_by_column)

    @property
    def member_steps(self) -> int:
        return self.members * int(round(self.t_s[-1] / self.scenario.run.step))


def run_members(scenario: Scenario, source, *, executor=None, chunk: int | None = None, table=None,
                table_fmt: str = "auto", keep: int = 20, labels=None, quantile: str = "auto",
                progress: Callable[[int, int], None] | None = None) -> MemberRun:
    """Run every member of ``source`` in chunks and stream them into statistics.

    Parameters
    ----------
    scenario : Scenario
    source : MonteCarloMembers or ListedMembers
    executor : optional
        :class:`InProcess` (default) or :class:`inslab.distributed.DaskExecutor`.
    chunk : int, optional
        Members per task (rounded up to a multiple of :data:`inslab.stats.STAT_BLOCK`);
        default :func:`default_chunk`. Results do not depend on it.
    table : path, optional
        Write the per-member table here (suffix from the format); None keeps it in memory.
    table_fmt : ``auto`` | ``csv`` | ``parquet``
    keep : int
        Keep the series of the first ``keep`` members (plots).
    labels : list of str, optional
        Labels of the kept members (default: member numbers).
    quantile : ``auto`` | ``exact`` | ``sketch``
    progress : callable, optional
        ``progress(members_done, members_total)`` after every task.
    """
    t0 = time.perf_counter()
    executor = executor or InProcess()
    n = len(source)
    if n < 1:
        raise ValueError("no members to run")
    g = prepare_run(scenario)
    n_out = g.n_out
    nf = len(ERROR_COLUMNS) * n_out
    mode = _st.quantile_mode(n, quantile)
    if chunk is None:
        per_slot = EXACT_TASKS_PER_SLOT if (mode == "exact" and getattr(executor, "splits", False)) else 4
        chunk = default_chunk(n, g.n_steps * g.tab.stages, executor.slots, per_slot)
    else:
        chunk = round_chunk(chunk)
    per_member = n_out * (_k.N_REAL + 3 * len(ERROR_COLUMNS)) * 8
    batch = max(_st.STAT_BLOCK, (BATCH_BYTES // per_member) // _st.STAT_BLOCK * _st.STAT_BLOCK)
    keep = max(0, min(int(keep), n))
    plan = ReducePlan(n, mode, keep, source.factor_columns(), min(batch, chunk), executor.numba_threads)
    tasks = ((scenario, source.part(i0, min(i0 + chunk, n)), i0, min(i0 + chunk, n), plan)
             for i0 in range(0, n, chunk))
    moments = _st.OnlineMoments(nf)
    acc = _st.TopK(n, nf) if mode == "exact" else _st.LogHistogram(n, nf)
    writer = None if table is None else MemberTableWriter(table, table_format(n, table_fmt))
    mem_table = []
    pending, nxt, done, infos, t_s = {}, 0, 0, [], None
    kept = {c: [] for c in ERROR_COLUMNS}
    peak = {c: 0.0 for c in ERROR_COLUMNS}
    client_s = 0.0
    try:
        for res in executor.map_unordered(run_chunk, tasks):
            tc = time.perf_counter()
            if res.quant[0] == "exact":
                acc.add(res.quant[1])
            else:
                acc.add_sparse(res.quant[1], res.quant[2])
            nbytes = sum(a.nbytes for a in (res.counts, res.means, res.m2s, *res.quant[1:]))
            nbytes += sum(v.nbytes for v in res.table.values())
            infos.append({"i0": res.i0, "i1": res.i1, "seconds": res.seconds, "truth_seconds": res.truth_seconds,
                          "host": res.host, "bytes": nbytes})
            res.quant = None
            pending[res.i0] = res
            while nxt in pending:  # merge in member order: the statistics' bits do not depend on arrival
                r = pending.pop(nxt)
                t_s = r.t_s
                moments.add_blocks(r.counts, r.means, r.m2s)
                if writer is not None:
                    writer.write(r.table)
                else:
                    mem_table.append(r.table)
                if r.traj is not None:
                    for c in ERROR_COLUMNS:
                        kept[c].append(r.traj[c])
                for c in ERROR_COLUMNS:  # NaN propagates: a member that blew up is seen below
                    peak[c] = float(np.max(np.append(r.table[f"{c}.max_abs"], peak[c])))
                nxt = r.i1
            done += res.i1 - res.i0
            client_s += time.perf_counter() - tc
            if progress is not None:
                progress(done, n)
        if nxt != n:  # pragma: no cover - an executor that lost a task
            raise RuntimeError(f"members {nxt}.. of {n} never came back from the executor")
        bad = [c for c in ERROR_COLUMNS if not math.isfinite(peak[c])]
        if bad:
            raise NumericalError(f"output column {bad[0]} is not finite in at least one member. Likely cause: "
                                 f"{likely_cause(scenario, plan_motion(scenario))}. Nothing was written.",
                                 quantity=bad[0])
        q = acc.quantile()
        path = writer.close() if writer is not None else None
    except BaseException:
        if writer is not None:
            writer.abort()
        raise
    columns = {c: (_concat(v) if v else np.empty((0, n_out))) for c, v in kept.items()}
    tab = {k: _concat([t[k] for t in mem_table]) for k in mem_table[0]} if mem_table else None
    if labels is None:
        labels = [str(i) for i in range(keep)]
    return MemberRun(scenario, n, t_s, _stats_dict(moments.mean, moments.std(), q, n_out), mode, columns,
                     list(labels)[:keep], tab, path, getattr(source, "seed", None), chunk,
                     sorted(infos, key=lambda d: d["i0"]), time.perf_counter() - t0, client_s, peak)
