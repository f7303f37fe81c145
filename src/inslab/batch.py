"""Batched runs: many error members on one truth (sweeps over a factor, Monte Carlo sets).

All members share the truth motion and the ideal solution, which are computed once; the
members' real computers run on all cores (numba ``prange``). Memory is
O(members x output samples).
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from inslab.errors import FACTORS, N_ERROR_PARAMS, ErrorFactors, flat_index
from inslab.scenario import Scenario
from inslab.simulation import ERROR_COLUMNS, check_budget, check_columns, output_columns, run_direct, validity_warnings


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

    def stats(self) -> dict[str, dict[str, np.ndarray]]:
        """Per error column over members, each (n_out,): ``mean``, ``std`` (ddof = 1 when
        more than one member), ``two_sigma`` (2 std) and ``lo``/``hi`` = mean -/+ 2 std."""
        out = {}
        ddof = 1 if self.members > 1 else 0
        for name in ERROR_COLUMNS:
            x = self.columns[name]
            mean = x.mean(axis=0)
            std = x.std(axis=0, ddof=ddof)
            out[name] = {"mean": mean, "std": std, "two_sigma": 2 * std, "lo": mean - 2 * std, "hi": mean + 2 * std}
        return out

    def stats_columns(self) -> dict[str, np.ndarray]:
        """The statistics as flat CSV columns: ``t_s``, ``<col>.mean``, ``<col>.std``, ``<col>.two_sigma``."""
        cols = {"t_s": self.t_s}
        for name, st in self.stats().items():
            for k in ("mean", "std", "two_sigma"):
                cols[f"{name}.{k}"] = st[k]
        return cols

    def member_table(self) -> dict[str, np.ndarray]:
        """Per member: its index, the factors that vary across members [SI], and the final
        and max |.| value of every error column."""
        cols = {"member": np.arange(self.members, dtype=float)}
        varying = np.ptp(self.member_errors, axis=0) > 0
        for key, info in FACTORS.items():
            for i in range(info.size):
                j = flat_index(key, None if info.size == 1 else i)
                if varying[j]:
                    name = key if info.size == 1 else f"{key}[{i}]"
                    cols[f"{name}_si"] = self.member_errors[:, j]
        for name in ERROR_COLUMNS:
            cols[f"{name}.final"] = self.columns[name][:, -1]
            cols[f"{name}.max_abs"] = np.max(np.abs(self.columns[name]), axis=1)
        return cols


def run_batch(scenario: Scenario, member_errors, *, labels=None,
              progress: Callable[[int, int], None] | None = None, parallel: bool | None = None) -> BatchResult:
    """Run one direct simulation per row of ``member_errors`` (members, n_err) [SI]."""
    errs = np.atleast_2d(np.asarray(member_errors, dtype=float))
    states = run_direct(scenario, errs, progress=progress, parallel=parallel)
    cols = output_columns(scenario, states, member=None)
    columns = {name: np.atleast_2d(cols[name]) for name in ERROR_COLUMNS}
    check_columns(columns, states.t, scenario, states.plan)
    if labels is None:
        labels = [str(i) for i in range(errs.shape[0])]
    return BatchResult(scenario, errs, states.t.copy(), columns, list(labels))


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


def sweep(scenario: Scenario, key: str, index: int | None, values_si, *, labels=None, progress=None) -> BatchResult:
    """One member per value of factor ``key[index]`` [SI]; other factors as in the scenario."""
    base = scenario.errors.packed()
    j = flat_index(key, index)
    values_si = np.asarray(values_si, dtype=float)
    check_budget(scenario, len(values_si))
    errs = np.repeat(base[None, :], len(values_si), axis=0)
    errs[:, j] = values_si
    return run_batch(scenario, errs, labels=labels, progress=progress)


def monte_carlo_errors(sigmas: ErrorFactors, members: int, seed: int | None = None) -> np.ndarray:
    """Random constant errors: every component N(0, sigma^2), drawn with a seeded
    :class:`numpy.random.Generator` (PCG64); a zero sigma gives zero."""
    if members < 1:
        raise ValueError(f"members must be >= 1, got {members}")
    if members * N_ERROR_PARAMS * 8.0 > 2**62:
        raise ValueError(f"members = {members}: too many to draw")
    rng = np.random.default_rng(seed)
    sig = sigmas.packed()
    return rng.standard_normal((members, N_ERROR_PARAMS)) * sig[None, :]


def monte_carlo(scenario: Scenario, sigmas: ErrorFactors, members: int, seed: int | None = None,
                *, progress=None) -> BatchResult:
    """A Monte Carlo set: the scenario's errors plus random constants of 1-sigma ``sigmas``.

    The run's budget (:func:`inslab.simulation.check_budget`) is checked before the members'
    errors are drawn."""
    check_budget(scenario, members)
    errs = scenario.errors.packed()[None, :] + monte_carlo_errors(sigmas, members, seed)
    return run_batch(scenario, errs, progress=progress)
