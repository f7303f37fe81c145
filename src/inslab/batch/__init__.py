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

The package's modules, by job (everything is importable from ``inslab.batch`` itself):
:mod:`.tasks` (cost model, member ranges as tasks, chunk size, the in-process executor),
:mod:`.truth` (the shared truth, the members' integration on it), :mod:`.result`
(:class:`BatchResult`, :func:`run_batch`), :mod:`.members` (sweeps, Monte Carlo draws, member
sets), :mod:`.tables` (statistics columns, per-member tables), :mod:`.chunks` (one task's
chunk reduced to statistics), :mod:`.streaming` (:func:`run_members`).
"""
from __future__ import annotations

from inslab import stats as _st  # noqa: F401
from inslab._kernels import twin as _k  # noqa: F401
from inslab.simulation import CHUNK_STEPS as _SIM_CHUNK  # noqa: F401
from inslab.errors import (  # noqa: F401
    FACTORS,
    N_ERROR_PARAMS,
    ErrorFactors,
    flat_index,
)
from inslab.scenario import (  # noqa: F401
    Scenario,
)
from inslab._exceptions import (  # noqa: F401
    NumericalError,
)
from inslab.motion import (  # noqa: F401
    plan_motion,
)
from inslab.simulation import (  # noqa: F401
    ERROR_COLUMNS,
    DirectStates,
    check_budget,
    check_columns,
    initial_states,
    likely_cause,
    output_columns,
    prepare_run,
    run_direct,
    system_of,
    validity_warnings,
)
from inslab.batch.tasks import (  # noqa: F401
    _numba_threads,
    member_seconds,
    split_chunk,
    _ranged,
    map_member_ranges,
    MEMBER_STEP_S,
    MEMBER_OVERHEAD_S,
    MIN_TASK_S,
    MAX_CHUNK,
    BATCH_BYTES,
    InProcess,
    EXACT_TASKS_PER_SLOT,
    default_chunk,
    round_chunk,
)
from inslab.batch.truth import (  # noqa: F401
    navigation_start,
    batch_columns,
    STAGE_CACHE_BYTES,
    _TRUTH_CACHE,
    _TRUTH_CACHE_SIZE,
    SharedTruth,
    scenario_key,
    _advance_truth,
    truth_is_shared,
    compute_truth,
    shared_truth,
    integrate_members,
)
from inslab.batch.result import (  # noqa: F401
    BatchResult,
    run_batch,
)
from inslab.batch.members import (  # noqa: F401
    _FACTOR_RE,
    parse_factor,
    sweep,
    member_seed_sequence,
    member_generator,
    resolve_seed,
    monte_carlo_errors,
    monte_carlo,
    MonteCarloMembers,
    ListedMembers,
    monte_carlo_members,
    sweep_members,
)
from inslab.batch.tables import (  # noqa: F401
    STAT_KEYS,
    _stats_dict,
    stats_columns,
    factor_columns,
    member_table,
    CSV_MEMBER_LIMIT,
    PARQUET_ROW_GROUP,
    TABLE_FORMATS,
    table_format,
    MemberTableWriter,
)
from inslab.batch.chunks import (  # noqa: F401
    ReducePlan,
    ChunkResult,
    _concat,
    run_chunk,
)
from inslab.batch.streaming import (  # noqa: F401
    MemberRun,
    run_members,
)
