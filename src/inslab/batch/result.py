"""The in-memory batch: :class:`BatchResult` (every member's series) and :func:`run_batch`."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from inslab import stats as _st
from inslab.scenario import Scenario
from inslab.motion import plan_motion
from inslab.simulation import (
    ERROR_COLUMNS,
    check_columns,
    output_columns,
    prepare_run,
    run_direct,
    validity_warnings,
)
from inslab.batch.tasks import map_member_ranges, member_seconds, split_chunk
from inslab.batch.truth import batch_columns, navigation_start
from inslab.batch.tables import _stats_dict, factor_columns, member_table, stats_columns
from inslab.batch.chunks import _concat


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
