"""Members of a batch: a sweep's factor values, a Monte Carlo's seeded draws (one stream per
member index), and the member sets the streaming runner reads."""
from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from inslab.errors import FACTORS, N_ERROR_PARAMS, ErrorFactors, flat_index
from inslab.scenario import Scenario
from inslab.simulation import check_budget
from inslab.batch.result import BatchResult, run_batch
from inslab.batch.tables import factor_columns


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
