"""One chunk of members (a task): its integration and its statistics, reduced for merging."""
from __future__ import annotations

import os
import socket
import time
from dataclasses import dataclass

import numba
import numpy as np

from inslab import stats as _st
from inslab.scenario import Scenario
from inslab.simulation import ERROR_COLUMNS, DirectStates, output_columns, prepare_run, run_direct
from inslab.batch.truth import integrate_members, navigation_start, shared_truth, truth_is_shared
from inslab.batch.tables import member_table


@dataclass(frozen=True)
class ReducePlan:
    """What a task computes and sends back (same for every task of a run)."""

    n_total: int
    quantile: str
    keep: int
    factor_cols: tuple
    batch: int
    numba_threads: int | None = None


@dataclass
class ChunkResult:
    """The reduced result of members ``i0 .. i1 - 1`` (one task).

    ``counts``, ``means``, ``m2s``: block moments (:func:`inslab.stats.block_moments`);
    ``quant``: ``("exact", top-k values)`` or ``("sketch", flat indices, counts)``;
    ``table``: per-member rows; ``traj``: error columns of the members < ``keep``;
    ``seconds`` [s] wall time of the task, ``truth_seconds`` [s] of the truth if computed by
    it, ``host`` the worker ("host:pid").
    """

    i0: int
    i1: int
    t_s: np.ndarray
    counts: np.ndarray
    means: np.ndarray
    m2s: np.ndarray
    quant: tuple
    table: dict
    traj: dict | None
    seconds: float
    truth_seconds: float
    host: str


def _concat(parts: list) -> np.ndarray:
    return parts[0] if len(parts) == 1 else np.concatenate(parts)


def run_chunk(scenario: Scenario, source, i0: int, i1: int, plan: ReducePlan) -> ChunkResult:
    """Run members ``i0 .. i1 - 1`` of ``source`` and reduce them (a task; pure function)."""
    t0 = time.perf_counter()
    threads = numba.get_num_threads()
    if plan.numba_threads is not None:
        numba.set_num_threads(max(1, min(plan.numba_threads, numba.config.NUMBA_NUM_THREADS)))
    try:
        if truth_is_shared(scenario):
            truth, fresh = shared_truth(scenario)
        else:
            truth, fresh = None, False
        n_out = prepare_run(scenario).n_out
        nf = len(ERROR_COLUMNS) * n_out
        exact = plan.quantile == "exact"
        acc = _st.TopK(plan.n_total, nf) if exact else _st.LogHistogram(plan.n_total, nf)
        counts, means, m2s, tables, traj = [], [], [], [], {n: [] for n in ERROR_COLUMNS}
        for j0 in range(i0, i1, plan.batch):
            j1 = min(j0 + plan.batch, i1)
            errs = source.errors(j0, j1)
            # each member's own noise stream, from the seed and its index only
            keys = source.noise_keys(scenario, j0, j1) if scenario.noise.enabled else None
            nav, noise_states = navigation_start(scenario, errs, keys)
            if truth is None:
                states = run_direct(scenario, nav, parallel=True, noise_keys=keys, noise_states=noise_states)
            else:
                states = DirectStates(truth.shared, integrate_members(scenario, truth, nav, keys, noise_states),
                                      truth.grid.plan, "orthodromic")
            cols = output_columns(scenario, states, member=None)
            x = np.concatenate([np.atleast_2d(cols[n]) for n in ERROR_COLUMNS], axis=1)
            c, mu, q = _st.block_moments(x)
            counts.append(c)
            means.append(mu)
            m2s.append(q)
            if exact:
                acc.add(_st.abs_values(x))
            else:
                acc.add_values(x)
            tables.append(member_table(j0, errs, cols, plan.factor_cols))
            if j0 < plan.keep:
                for n in ERROR_COLUMNS:
                    traj[n].append(np.atleast_2d(cols[n])[:plan.keep - j0].copy())  # not a view of the batch
            t_s = states.shared[:, 0].copy()
            del states, cols, x
        if exact:
            quant = ("exact", acc.reduced())
        else:
            quant = ("sketch",) + acc.sparse()
        table = {k: _concat([t[k] for t in tables]) for k in tables[0]}
        kept = {n: _concat(v) for n, v in traj.items()} if traj[ERROR_COLUMNS[0]] else None
    finally:
        numba.set_num_threads(threads)
    return ChunkResult(i0, i1, t_s, _concat(counts), _concat(means), _concat(m2s), quant,
                       table, kept, time.perf_counter() - t0, truth.seconds if fresh else 0.0,
                       f"{socket.gethostname()}:{os.getpid()}")
