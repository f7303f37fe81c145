"""Batched runs: many error members on one truth (sweeps over a factor, Monte Carlo sets).

All members share the truth motion and the ideal solution, which are computed once; the
members' real computers run on all cores (numba ``prange``).

Two forms:

- :func:`run_batch`, :func:`sweep`, :func:`monte_carlo` keep every member's time series in
  memory (a :class:`BatchResult`, O(members x output samples)): for studies that need them.
  Given a splitting executor (a Dask cluster) they run the members as tasks
  (:func:`map_member_ranges`, :func:`batch_columns`) and gather the columns in member order.
- :func:`run_members` streams members in chunks (tasks) through an executor (in-process, or a
  Dask cluster via :mod:`inslab.distributed`) and keeps only online statistics
  (:mod:`inslab.stats`), a few members' series for plots and the per-member table, written
  as it goes (CSV, or Parquet when large): memory does not grow with the member count.

Both give the same statistics bit for bit, whatever the chunking and wherever the chunks run,
because (1) a member's random draws depend only on the seed and its index
(:func:`member_seed_sequence`), (2) a member's integration does not depend on the other
members of its batch (the kernels' blocks are independent), and (3) the statistics merge in
a fixed order of fixed member blocks (:mod:`inslab.stats`).
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import re
import socket
import time
from collections import OrderedDict
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable

import numba
import numpy as np

from inslab import stats as _st
from inslab._kernels import twin as _k
from inslab.errors import FACTORS, N_ERROR_PARAMS, ErrorFactors, flat_index
from inslab.scenario import Scenario
from inslab.simulation import CHUNK_STEPS as _SIM_CHUNK
from inslab._exceptions import NumericalError
from inslab.motion import plan_motion
from inslab.simulation import (ERROR_COLUMNS, DirectStates, check_budget, check_columns, initial_states, likely_cause,
                               output_columns, prepare_run, run_direct, system_of, validity_warnings)


@dataclass
class BatchResult:
    """Results of a batch of members.

    Attributes
    ----------
    scenario : Scenario
        The common scenario (its own ``errors`` are the base every member starts from).
    member_errors : numpy.ndarray
        (members, n_err) packed error vectors [SI], :mod:`inslab.errors` layout.
    t_s : numpy.ndarray
        (n_out,) output times [s].
    columns : dict of str to numpy.ndarray
        Error columns (:data:`inslab.simulation.ERROR_COLUMNS`), each (members, n_out).
    labels : list of str
        One label per member (the swept value, or the member number).
    """

    scenario: Scenario
    member_errors: np.ndarray
    t_s: np.ndarray
    columns: dict
    labels: list = field(default_factory=list)

    @property
    def members(self) -> int:
        return self.member_errors.shape[0]

    @property
    def warnings(self) -> list[str]:
        """Where any member leaves the range of the model's linearisations
        (:func:`inslab.simulation.validity_warnings`)."""
        return validity_warnings(self.scenario, self.columns)

    def stats(self, quantile: str = "auto") -> dict[str, dict[str, np.ndarray]]:
        """Per error column over members, each (n_out,): ``mean``, ``std`` (ddof = 1 when
        more than one member), ``two_sigma`` (2 std), ``lo``/``hi`` = mean -/+ 2 std and
        ``q9545``, the empirical 95.45 % quantile of |.| (:mod:`inslab.stats`; the same bits
        as :func:`run_members` on the same members)."""
        x = np.concatenate([np.atleast_2d(self.columns[n]) for n in ERROR_COLUMNS], axis=1)
        mean, std = _st.moments(x)
        if _st.quantile_mode(self.members, quantile) == "exact":
            q = _st.exact_quantile(np.abs(x))
        else:
            h = _st.LogHistogram(self.members, x.shape[1])
            h.add_values(x)
            q = h.quantile()
        return _stats_dict(mean, std, q, len(self.t_s))

    def stats_columns(self) -> dict[str, np.ndarray]:
        """The statistics as flat CSV columns (:func:`stats_columns`)."""
        return stats_columns(self.t_s, self.stats())

    def member_table(self) -> dict[str, np.ndarray]:
        """Per member: its index, the factors that vary across members [SI], and the final
        and max |.| value of every error column."""
        varying = np.ptp(self.member_errors, axis=0) > 0
        return member_table(0, self.member_errors, self.columns, factor_columns(varying))


def run_batch(scenario: Scenario, member_errors, *, labels=None,
              progress: Callable[[int, int], None] | None = None, parallel: bool | None = None,
              noise_keys=None, executor=None) -> BatchResult:
    """Run one direct simulation per row of ``member_errors`` (members, n_err) [SI]; with
    ``scenario.noise`` on, member i's noise stream has key ``noise_keys[i]``
    (:func:`inslab.noise.member_keys`; default: members 0.. of ``scenario.noise.seed``).

    ``executor``: None or :class:`InProcess` runs all members at once here (numba on all
    cores); an executor that splits (:class:`inslab.distributed.DaskExecutor`) runs them as
    tasks of :func:`split_chunk` members (:func:`batch_columns`, the truth once per worker)
    and gathers their columns in member order: the same bits. ``progress(done, total)`` in
    members (in-process: members x the fraction of the steps done).
    """
    errs = np.atleast_2d(np.asarray(member_errors, dtype=float))
    n = errs.shape[0]
    if labels is None:
        labels = [str(i) for i in range(n)]
    if getattr(executor, "splits", False):
        g = prepare_run(scenario)
        if noise_keys is None and scenario.noise.enabled:
            from inslab.noise import member_keys

            noise_keys = member_keys(scenario.noise.seed, n)
        chunk = split_chunk(n, member_seconds(g.n_steps * g.tab.stages), executor.slots)
        parts = map_member_ranges(
            executor, batch_columns, n, chunk,
            lambda i0, i1: (scenario, np.ascontiguousarray(errs[i0:i1]),
                            None if noise_keys is None else np.ascontiguousarray(noise_keys[i0:i1]),
                            executor.numba_threads),
            progress)
        t_s = parts[0][0]
        columns = {name: _concat([p[1][name] for p in parts]) for name in ERROR_COLUMNS}
        check_columns(columns, t_s, scenario, plan_motion(scenario))
        return BatchResult(scenario, errs, t_s, columns, list(labels))
    steps = None if progress is None else (lambda k, total: progress(n * k // max(total, 1), n))
    nav, noise_states = navigation_start(scenario, errs, noise_keys)
    states = run_direct(scenario, nav, progress=steps, parallel=parallel, noise_keys=noise_keys,
                        noise_states=noise_states)
    cols = output_columns(scenario, states, member=None)
    columns = {name: np.atleast_2d(cols[name]) for name in ERROR_COLUMNS}
    check_columns(columns, states.t, scenario, states.plan)
    return BatchResult(scenario, errs, states.t.copy(), columns, list(labels))


def navigation_start(scenario: Scenario, errs, noise_keys=None):
    """(factors, noise states) the members navigate from: ``errs`` itself and None (the
    stationary noise start), or, when the scenario has an ``[alignment]`` table, what each
    member's own alignment with its factors and noise stream hands over
    (:func:`inslab.alignment.handoff.navigation_start`: end angles, the second position's
    compensated drifts, the noise states), as ``inslab run`` does for one run. The members'
    tables keep the drawn factors."""
    if scenario.alignment is None:
        return errs, None
    from inslab.alignment.handoff import navigation_start as start

    s = start(scenario, errs, noise_keys)
    return s.errors, s.noise_states


def batch_columns(scenario: Scenario, errs, noise_keys=None, numba_threads: int | None = None):
    """The error columns of members ``errs`` (m, n_err) [SI]: a task of a split
    :func:`run_batch` (a pure function). Returns (t_s (n_out,), {column: (m, n_out)}).

    On the cached truth of this process (:func:`shared_truth`, once per worker) when the
    system allows it (:func:`truth_is_shared`), else by :func:`inslab.simulation.run_direct`;
    either way each member's states, hence columns, are the bits of the in-process batch.
    """
    with _numba_threads(numba_threads):
        errs, noise_states = navigation_start(scenario, np.atleast_2d(np.asarray(errs, dtype=float)), noise_keys)
        if truth_is_shared(scenario):
            truth, _ = shared_truth(scenario)
            states = DirectStates(truth.shared, integrate_members(scenario, truth, errs, noise_keys, noise_states),
                                  truth.grid.plan, "orthodromic")
        else:
            states = run_direct(scenario, errs, parallel=True, noise_keys=noise_keys, noise_states=noise_states)
        cols = output_columns(scenario, states, member=None)
        return states.shared[:, 0].copy(), {name: np.array(np.atleast_2d(cols[name])) for name in ERROR_COLUMNS}


@contextmanager
def _numba_threads(n: int | None):
    """numba's thread count set to ``n`` (None: unchanged) for the block."""
    threads = numba.get_num_threads()
    if n is not None:
        numba.set_num_threads(max(1, min(int(n), numba.config.NUMBA_NUM_THREADS)))
    try:
        yield
    finally:
        numba.set_num_threads(threads)


def member_seconds(cost_steps: int) -> float:
    """Estimated cost of one member of ``cost_steps`` = steps x stages on one core [s]
    (:data:`MEMBER_STEP_S`, :data:`MEMBER_OVERHEAD_S`)."""
    return max(cost_steps, 1) * MEMBER_STEP_S + MEMBER_OVERHEAD_S


def split_chunk(members: int, seconds_per_member: float, slots: int) -> int:
    """Members per task when a member set is split over ``slots`` worker threads: about 4
    tasks per slot, but each of >= :data:`MIN_TASK_S` by the estimate ``seconds_per_member``
    [s]; at most all the members (one task)."""
    floor = math.ceil(MIN_TASK_S / max(seconds_per_member, 1e-12))
    target = math.ceil(members / (4 * max(slots, 1)))
    return max(1, min(members, max(floor, target)))


def _ranged(fn, i0: int, i1: int, *args):
    return i0, i1, fn(*args)


def map_member_ranges(executor, fn, members: int, chunk: int, args_of, progress=None) -> list:
    """``fn(*args_of(i0, i1))`` for the member ranges [i0, i1) of ``chunk`` members (the
    last shorter), run as tasks on ``executor``; the results in member order.

    ``args_of(i0, i1)`` gives a task's arguments (its members' slices: small, shipped with
    the task); ``progress(members_done, members)`` after every task. A task must be a pure
    function of its arguments (a cluster may run it twice, after a lost worker).
    """
    ranges = [(i0, min(i0 + chunk, members)) for i0 in range(0, members, max(int(chunk), 1))]
    tasks = ((fn, i0, i1, *args_of(i0, i1)) for i0, i1 in ranges)
    out, done = {}, 0
    for i0, i1, res in executor.map_unordered(_ranged, tasks):
        out[i0] = res
        done += i1 - i0
        if progress is not None:
            progress(done, members)
    missing = [r for r in ranges if r[0] not in out]
    if missing:  # pragma: no cover - an executor that lost a task
        raise RuntimeError(f"members {missing[0][0]}.. of {members} never came back from the executor")
    return [out[i0] for i0, _ in ranges]


_FACTOR_RE = re.compile(r"^\s*([a-z0-9_]+)\s*(?:\[\s*(\d+)\s*\])?\s*$")


def parse_factor(spec: str) -> tuple[str, int | None]:
    """``"gyro_drift[1]"`` -> ("gyro_drift", 1); ``"azimuth"`` -> ("azimuth", None).

    Raises ValueError naming the valid keys when the key or index is wrong.
    """
    m = _FACTOR_RE.match(spec)
    if not m:
        raise ValueError(f"--factor {spec!r}: expected KEY or KEY[INDEX], e.g. gyro_drift[1]")
    key, idx = m.group(1), m.group(2)
    if key not in FACTORS:
        import difflib

        near = difflib.get_close_matches(key, list(FACTORS), n=1)
        hint = f"; did you mean {near[0]!r}?" if near else f"; expected one of {', '.join(FACTORS)}"
        raise ValueError(f"--factor {spec!r}: unknown factor {key!r}{hint}")
    size = FACTORS[key].size
    index = None if idx is None else int(idx)
    if size > 1 and index is None:
        raise ValueError(f"--factor {spec!r}: {key} has {size} components, give one as {key}[0]..{key}[{size - 1}]")
    if size == 1 and index not in (None, 0):
        raise ValueError(f"--factor {spec!r}: {key} is a single value; write {key}")
    if index is not None and not 0 <= index < size:
        raise ValueError(f"--factor {spec!r}: index must be 0..{size - 1}")
    return key, index


def sweep(scenario: Scenario, key: str, index: int | None, values_si, *, labels=None, progress=None,
          executor=None) -> BatchResult:
    """One member per value of factor ``key[index]`` [SI]; other factors as in the scenario."""
    base = scenario.errors.packed()
    j = flat_index(key, index)
    values_si = np.asarray(values_si, dtype=float)
    check_budget(scenario, len(values_si))
    errs = np.repeat(base[None, :], len(values_si), axis=0)
    errs[:, j] = values_si
    return run_batch(scenario, errs, labels=labels, progress=progress, executor=executor)


def member_seed_sequence(seed: int, index: int) -> np.random.SeedSequence:
    """The random source of Monte Carlo member ``index`` of a run seeded ``seed``.

    ``numpy.random.SeedSequence(seed, spawn_key=(index,))``: it depends on nothing else (not
    on the member count, the chunking or the worker), so every member draws the same numbers
    wherever it runs. The member's random *constant* errors are drawn from
    ``Generator(PCG64(member_seed_sequence(seed, index)))`` (:func:`member_generator`). Any
    other random stream of the member (sensor noise, ...) must be derived from the same
    sequence without reusing that one, e.g. ``member_seed_sequence(seed, index).spawn(n)``
    (children ``spawn_key = (index, 0..n-1)``) or ``.generate_state(words)``.
    """
    return np.random.SeedSequence(int(seed), spawn_key=(int(index),))


def member_generator(seed: int, index: int) -> np.random.Generator:
    """The generator of member ``index``'s random constant errors (:func:`member_seed_sequence`)."""
    return np.random.Generator(np.random.PCG64(member_seed_sequence(seed, index)))


def resolve_seed(seed: int | None) -> int:
    """``seed``, or fresh OS entropy (a large int, to be reported) when None."""
    if seed is None:
        return int(np.random.SeedSequence().entropy)
    seed = int(seed)
    if seed < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")
    return seed


def monte_carlo_errors(sigmas: ErrorFactors, members: int, seed: int | None = None, start: int = 0) -> np.ndarray:
    """Random constant errors of members ``start .. start + members - 1``: every component
    N(0, sigma^2), member i drawn from :func:`member_generator` (seed, i); a zero sigma gives
    zero. Rows do not depend on ``members`` or ``start``: row i here equals row 0 of
    ``monte_carlo_errors(sigmas, 1, seed, start + i)``."""
    if members < 1:
        raise ValueError(f"members must be >= 1, got {members}")
    if members * N_ERROR_PARAMS * 8.0 > 2**62:
        raise ValueError(f"members = {members}: too many to draw")
    seed = resolve_seed(seed)
    sig = np.asarray(sigmas.packed() if isinstance(sigmas, ErrorFactors) else sigmas, dtype=float)
    out = np.empty((members, N_ERROR_PARAMS))
    for i in range(members):
        out[i] = member_generator(seed, start + i).standard_normal(N_ERROR_PARAMS) * sig
    return out


def monte_carlo(scenario: Scenario, sigmas: ErrorFactors, members: int, seed: int | None = None,
                *, progress=None, executor=None) -> BatchResult:
    """A Monte Carlo set: the scenario's errors plus random constants of 1-sigma ``sigmas``;
    with ``scenario.noise`` on, each member also draws its own sensor noise, from ``seed`` and
    its index (:func:`inslab.noise.member_keys`: a child of :func:`member_seed_sequence`).
    ``executor``: where the members run (:func:`run_batch`).

    The run's budget (:func:`inslab.simulation.check_budget`) is checked before the members'
    errors are drawn."""
    check_budget(scenario, members)
    seed = resolve_seed(seed)  # one seed for the constants and the noise (None: fresh, once)
    errs = scenario.errors.packed()[None, :] + monte_carlo_errors(sigmas, members, seed)
    keys = None
    if scenario.noise.enabled:
        from inslab.noise import member_keys

        keys = member_keys(seed, members)
    return run_batch(scenario, errs, progress=progress, noise_keys=keys, executor=executor)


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


# -- member sources ------------------------------------------------------------------------
@dataclass(frozen=True)
class MonteCarloMembers:
    """Members ``base + N(0, sigma^2)`` per component, member i from :func:`member_generator`.

    ``base`` and ``sigma`` are packed (n_err,) vectors [SI]; ``seed`` an int >= 0.
    """

    base: tuple
    sigma: tuple
    seed: int
    count: int

    def __len__(self):
        return self.count

    def errors(self, i0: int, i1: int) -> np.ndarray:
        return np.asarray(self.base)[None, :] + monte_carlo_errors(np.asarray(self.sigma), i1 - i0, self.seed, i0)

    def part(self, i0: int, i1: int) -> "MonteCarloMembers":
        return self

    def noise_keys(self, scenario: Scenario, i0: int, i1: int) -> np.ndarray:
        """Noise-stream keys (i1 - i0, 2) of members i0 .. i1 - 1 (:func:`inslab.noise.member_keys`
        of the Monte Carlo seed: children of :func:`member_seed_sequence` (seed, i)), as in
        :func:`monte_carlo`."""
        from inslab.noise import member_keys

        return member_keys(self.seed, i1 - i0, i0)

    def factor_columns(self):
        return factor_columns(np.asarray(self.sigma) != 0.0)


@dataclass(frozen=True)
class ListedMembers:
    """Members given by their packed error vectors ``errs`` (n, n_err) [SI]; row 0 is member
    ``offset``. ``varying`` flags the factors listed in the member table."""

    errs: np.ndarray
    offset: int = 0
    varying: tuple | None = None

    def __len__(self):
        return self.errs.shape[0]

    def errors(self, i0: int, i1: int) -> np.ndarray:
        return self.errs[i0 - self.offset:i1 - self.offset]

    def part(self, i0: int, i1: int) -> "ListedMembers":
        return ListedMembers(np.ascontiguousarray(self.errs[i0 - self.offset:i1 - self.offset]), i0,
                             self.varying)

    def noise_keys(self, scenario: Scenario, i0: int, i1: int) -> np.ndarray:
        """Noise-stream keys of members i0 .. i1 - 1: members i0.. of ``scenario.noise.seed``
        (as :func:`run_batch` gives members 0.. by default)."""
        from inslab.noise import member_keys

        return member_keys(scenario.noise.seed, i1 - i0, i0)

    def factor_columns(self):
        v = np.ptp(self.errs, axis=0) > 0 if self.varying is None else np.asarray(self.varying)
        return factor_columns(v)


def monte_carlo_members(scenario: Scenario, sigmas: ErrorFactors, members: int, seed: int | None) -> MonteCarloMembers:
    """The Monte Carlo set of :func:`monte_carlo` as a streamable source (seed resolved)."""
    if members < 1:
        raise ValueError(f"members must be >= 1, got {members}")
    return MonteCarloMembers(tuple(scenario.errors.packed()), tuple(sigmas.packed()), resolve_seed(seed), int(members))


def sweep_members(scenario: Scenario, key: str, index: int | None, values_si) -> ListedMembers:
    """The members of :func:`sweep` as a streamable source (the swept factor in the table)."""
    base = scenario.errors.packed()
    j = flat_index(key, index)
    values_si = np.asarray(values_si, dtype=float)
    errs = np.repeat(base[None, :], len(values_si), axis=0)
    errs[:, j] = values_si
    varying = np.zeros(N_ERROR_PARAMS, dtype=bool)
    varying[j] = True
    return ListedMembers(errs, 0, tuple(varying))


# -- the shared truth, once per process ----------------------------------------------------
#: the full stage buffer (truth and ideal inputs of every step) is cached up to this size;
#: beyond, each task recomputes the truth chunk by chunk (cost: about one member)
STAGE_CACHE_BYTES = 256 * 2 ** 20
_TRUTH_CACHE: "OrderedDict[str, SharedTruth]" = OrderedDict()
_TRUTH_CACHE_SIZE = 2


@dataclass
class SharedTruth:
    """Truth and ideal computer of a scenario, shared by all its members.

    ``shared`` (n_out, 18) output rows; ``stage_buf`` (n_steps, stages, 8) the per-step
    inputs of the member kernels (None when larger than :data:`STAGE_CACHE_BYTES`);
    ``truth0``/``ideal0`` the initial states; ``seconds`` [s] the time it took.
    """

    grid: object
    shared: np.ndarray
    stage_buf: np.ndarray | None
    truth0: np.ndarray
    ideal0: np.ndarray
    seconds: float


def scenario_key(scenario: Scenario) -> str:
    """A hash of the scenario's content (the key of the per-process truth cache)."""
    text = json.dumps(scenario.to_dict(), sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def _advance_truth(g, truth, ileg, ideal, stage_buf, shared, k0, k1):
    tab = g.tab
    _k.shared_chunk(k0, k1, g.tau, np.ascontiguousarray(tab.a), np.ascontiguousarray(tab.b), tab.stage_substep,
                    tab.substeps, g.plan.legs, g.E_true, truth, ileg, ideal, stage_buf, shared, g.decim)


def truth_is_shared(scenario: Scenario) -> bool:
    """Whether members can run on a cached truth: the orthodromic system with the
    small-angle platform (its kernels take the truth's per-step inputs from a buffer). Other
    systems run each kernel batch through :func:`inslab.simulation.run_direct` (truth and
    ideal recomputed per batch: about one member's cost)."""
    return system_of(scenario).name == "orthodromic" and scenario.model.platform == "small_angle"


def compute_truth(scenario: Scenario) -> SharedTruth:
    """Integrate truth and the ideal computer of ``scenario`` once (no cache)."""
    t0 = time.perf_counter()
    g = prepare_run(scenario)
    truth, ideal, _ = initial_states(scenario, g.plan, g.errs, g.E_true, g.E_comp)
    shared = np.empty((g.n_out, _k.N_SHARED_OUT))
    _k.write_shared_row(shared, 0, 0.0, truth, g.plan.legs, 0, ideal)
    n = max(g.n_steps, 1)
    full = n * g.tab.stages * _k.N_STAGE * 8 <= STAGE_CACHE_BYTES
    chunk = n if full else min(_SIM_CHUNK, n)
    buf = np.empty((chunk, g.tab.stages, _k.N_STAGE))
    tr, idl, ileg = truth.copy(), ideal.copy(), np.zeros(1, dtype=np.int64)
    for k0 in range(0, g.n_steps, chunk):
        _advance_truth(g, tr, ileg, idl, buf, shared, k0, min(k0 + chunk, g.n_steps))
    return SharedTruth(g, shared, buf if full else None, truth, ideal, time.perf_counter() - t0)


def shared_truth(scenario: Scenario) -> tuple[SharedTruth, bool]:
    """The truth of ``scenario`` from this process's cache (computed on first use).

    Returns (truth, computed_now). On a Dask worker the cache lives in the worker process,
    so each worker computes a scenario's truth once, whatever the number of tasks.
    """
    key = scenario_key(scenario)
    hit = _TRUTH_CACHE.get(key)
    if hit is not None:
        _TRUTH_CACHE.move_to_end(key)
        return hit, False
    truth = compute_truth(scenario)
    _TRUTH_CACHE[key] = truth
    while len(_TRUTH_CACHE) > _TRUTH_CACHE_SIZE:
        _TRUTH_CACHE.popitem(last=False)
    return truth, True


def integrate_members(scenario: Scenario, truth: SharedTruth, errs, noise_keys=None,
                      noise_states=None) -> np.ndarray:
    """Real computers of members ``errs`` (m, n_err) on a shared truth -> (m, n_out, 11).

    Same kernels and choice of kernel as :func:`inslab.simulation.run_direct`, so a member's
    states are the same bits as in any other batch (members do not interact). With
    ``scenario.noise`` on, member j's noise stream has key ``noise_keys[j]`` (as in
    :func:`inslab.simulation.run_direct`), starting from ``noise_states`` when given.
    """
    from inslab.noise import run_noise

    g = truth.grid
    errs = np.ascontiguousarray(np.atleast_2d(errs), dtype=float)
    _, _, real = initial_states(scenario, g.plan, errs, g.E_true, g.E_comp)
    noise_p, keys, noise_state = run_noise(scenario, g.tau, errs.shape[0], noise_keys, noise_states)
    members = np.empty((errs.shape[0], g.n_out, _k.N_REAL))
    members[:, 0, :] = real
    tab = g.tab
    ta, tb = np.ascontiguousarray(tab.a), np.ascontiguousarray(tab.b)

    def advance(k0, k1, buf):
        if tab.stages == 1:
            _k.members_chunk_rect(k0, k1, g.tau, buf, g.E_comp, errs, real, members, g.decim,
                                  noise_p, keys, noise_state)
        else:
            _k.members_chunk(k0, k1, g.tau, ta, tb, buf, g.E_comp, errs, real, members, g.decim,
                             noise_p, keys, noise_state)

    if truth.stage_buf is not None:
        if g.n_steps > 0:
            advance(0, g.n_steps, truth.stage_buf)
        return members
    chunk = min(_SIM_CHUNK, max(g.n_steps, 1))
    buf = np.empty((chunk, tab.stages, _k.N_STAGE))
    scratch = np.empty_like(truth.shared)
    tr, idl, ileg = truth.truth0.copy(), truth.ideal0.copy(), np.zeros(1, dtype=np.int64)
    for k0 in range(0, g.n_steps, chunk):
        k1 = min(k0 + chunk, g.n_steps)
        _advance_truth(g, tr, ileg, idl, buf, scratch, k0, k1)
        advance(k0, k1, buf)
    return members


# -- one task: a chunk of members reduced to statistics ------------------------------------
#: estimated cost of one member-step on one core [s] (rectangle scheme, bench/run.py); sets
#: the default chunk so that a task takes at least MIN_TASK_S
MEMBER_STEP_S = 8e-9
#: estimated per-member cost besides the steps [s] (its random draws, output columns, statistics)
MEMBER_OVERHEAD_S = 3e-5
MIN_TASK_S = 0.5
#: largest task [members]: a task's result (block moments, the sketch's non-zero bins, the
#: members' table rows: ~27 MB at 16384 members x 361 outputs, measured) stays in the client's
#: memory until merged, and a cluster keeps up to 2 x workers + 1 tasks in flight
#: (distributed.DaskExecutor.window); at 65536 members a 10^6-member run peaked at 511 MB
MAX_CHUNK = 16384
#: target memory of one kernel batch inside a task [bytes]
BATCH_BYTES = 64 * 2 ** 20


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


# -- executors -----------------------------------------------------------------------------
class InProcess:
    """Run the tasks one after another in this process (numba on all cores)."""

    numba_threads = None
    slots = 1
    description = "in-process"
    #: a member set runs whole, here (numba on all cores); a cluster's executor splits it
    splits = False

    def map_unordered(self, fn, tasks: Iterable[tuple]):
        for args in tasks:
            yield fn(*args)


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


#: tasks per worker thread of a cluster run with the exact quantile: each task's result holds
#: the k = 4.55 % x members largest |errors| of every output, whatever its size, so the
#: client's merging grows with the number of tasks (with the sketch: 4, as in-process)
EXACT_TASKS_PER_SLOT = 2


def default_chunk(members: int, cost_steps: int, slots: int, tasks_per_slot: int = 4) -> int:
    """Members per task: about ``tasks_per_slot`` tasks per slot, but each of >= MIN_TASK_S
    (estimated with MEMBER_STEP_S per member-step and MEMBER_OVERHEAD_S per member) and
    <= MAX_CHUNK members; rounded up to a multiple of STAT_BLOCK. ``cost_steps`` = steps x
    stages of the scheme."""
    floor = math.ceil(MIN_TASK_S / member_seconds(cost_steps))
    target = math.ceil(members / (tasks_per_slot * max(slots, 1)))
    return round_chunk(min(max(target, floor), MAX_CHUNK))


def round_chunk(chunk: int) -> int:
    """``chunk`` rounded up to a multiple of :data:`inslab.stats.STAT_BLOCK`."""
    if chunk < 1:
        raise ValueError(f"chunk must be >= 1 member, got {chunk}")
    b = _st.STAT_BLOCK
    return -(-int(chunk) // b) * b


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
