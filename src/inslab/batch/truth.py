"""The truth and ideal solution shared by every member of a batch (computed once per process,
cached), and the members' real computers integrated on it."""
from __future__ import annotations

import hashlib
import json
import time
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from inslab._kernels import twin as _k
from inslab.scenario import Scenario
from inslab.simulation import CHUNK_STEPS as _SIM_CHUNK
from inslab.simulation import (
    ERROR_COLUMNS,
    DirectStates,
    initial_states,
    output_columns,
    prepare_run,
    run_direct,
    system_of,
)
from inslab.batch.tasks import _numba_threads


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
