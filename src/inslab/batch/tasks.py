"""Tasks: the cost model of a member [s], member ranges run as tasks on an executor, the chunk
size, the in-process executor, numba's thread count."""
from __future__ import annotations

import math
from contextlib import contextmanager
from typing import Iterable

import numba

from inslab import stats as _st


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
