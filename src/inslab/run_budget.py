"""A run's budget, before any work: the resource limits (memory of the outputs [bytes],
member-steps), their context, the estimate of a run's memory and time, the checks that
refuse a run over them with a message naming the option to change."""
from __future__ import annotations

import contextlib
import contextvars
import math
import os
from dataclasses import dataclass, replace

from inslab._exceptions import BudgetError
from inslab.mechanization.schemes import get_method
from inslab.motion import MotionPlan, plan_motion
from inslab.scenario import Scenario


# -- budget: what a run will cost, before any work ------------------------------------------
def _physical_memory() -> float | None:
    """Physical memory of the machine [bytes], or None where it cannot be read."""
    try:
        return float(os.sysconf("SC_PAGE_SIZE")) * float(os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, OSError, ValueError):  # pragma: no cover - non-POSIX
        return None


#: default memory limit of a run's outputs [bytes]: 4 GiB, or half the physical memory if
#: that is less (docs/robustness.md); the command line's ``--max-memory`` overrides it
DEFAULT_MAX_MEMORY = min(4.0 * 2**30, 0.5 * (_physical_memory() or 8.0 * 2**30))
#: default limit of member-steps (steps x members) of one run: about an hour of one core at
#: the slowest scheme (docs/performance.md); ``--max-steps`` overrides it
DEFAULT_MAX_STEPS = 1e10
#: memory per output row [bytes] = 8 x (ROW_SHARED_FLOATS + ROW_MEMBER_FLOATS x members):
#: the shared (18) and member (11) state rows plus the output columns and their
#: temporaries, measured with tracemalloc (peak 528 B/row for one member, 26.6 kB/row for
#: 100; the figures here round up), plus the 12 attitude-output columns of a run's member
#: (inslab.gimbals, computed in blocks of bounded size: 616 B/row for one member)
ROW_SHARED_FLOATS = 44
ROW_MEMBER_FLOATS = 34
#: throughput used for the time estimate [stage-steps/s]: the truth and the ideal computer
#: (once per run) and each member's real computer; conservative figures of this machine
#: class (a busy 2-core box: 2.4 M steps/s for one rectangle run, 66 M member-steps/s for a
#: batch of 100); the estimate only decides whether to announce the run and show a bar
SHARED_STAGE_RATE = 3e6
MEMBER_STAGE_RATE = 3e7
#: output rows per second when turning states into columns (one member)
OUTPUT_ROW_RATE = 1e6


@dataclass(frozen=True)
class Limits:
    """Resource limits checked before a run: ``max_memory`` [bytes] of its outputs and
    ``max_steps``, the number of member-steps (steps x members)."""

    max_memory: float = DEFAULT_MAX_MEMORY
    max_steps: float = DEFAULT_MAX_STEPS


_LIMITS: contextvars.ContextVar[Limits] = contextvars.ContextVar("inslab_limits", default=Limits())


def current_limits() -> Limits:
    """The limits in force (:func:`limits` sets them; defaults otherwise)."""
    return _LIMITS.get()


@contextlib.contextmanager
def limits(max_memory: float | None = None, max_steps: float | None = None):
    """Run the enclosed code with other resource limits (None keeps the current one).

    >>> with limits(max_memory=16 * 2**30):
    ...     pass  # simulate(...) may now use up to 16 GiB for its outputs
    """
    cur = _LIMITS.get()
    new = replace(cur, **{k: float(v) for k, v in (("max_memory", max_memory), ("max_steps", max_steps))
                           if v is not None})
    token = _LIMITS.set(new)
    try:
        yield new
    finally:
        _LIMITS.reset(token)


def format_bytes(n: float) -> str:
    """``47.6 TiB``-style text of a byte count (binary prefixes)."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"):
        if abs(n) < 1024.0 or unit == "EiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.3g} {unit}"
        n /= 1024.0
    return f"{n:.3g} EiB"  # pragma: no cover


def format_seconds(s: float) -> str:
    """``2.5 s``, ``3.1 min``, ``4.2 h``, ``12 days`` text of a duration [s]."""
    if s < 120:
        return f"{s:.2g} s"
    if s < 7200:
        return f"{s / 60:.2g} min"
    if s < 172800:
        return f"{s / 3600:.2g} h"
    return f"{s / 86400:.3g} days"


@dataclass(frozen=True)
class RunBudget:
    """What a direct run will cost, computed from the scenario alone (nothing allocated).

    Attributes
    ----------
    members : int
    n_steps : int
        Integration steps of the truth and of every computer.
    n_out : int
        Output rows (samples) of each member.
    bytes : float
        Estimated peak memory of the states and output columns [bytes].
    seconds : float
        Rough run time on this machine class [s] (announcement and progress bar only).
    step, output_interval, duration : float
        The grid [s].
    """

    members: int
    n_steps: int
    n_out: int
    bytes: float
    seconds: float
    step: float
    output_interval: float
    duration: float

    @property
    def member_steps(self) -> int:
        return self.n_steps * self.members

    def describe(self) -> str:
        """One line: steps, rows, memory and expected time."""
        who = f" x {self.members} members" if self.members > 1 else ""
        return (f"{self.n_steps:.4g} steps{who}, {self.n_out:.4g} output rows, "
                f"about {format_bytes(self.bytes)} of outputs, expected to take about "
                f"{format_seconds(self.seconds)}")

    def as_dict(self) -> dict:
        return {"members": self.members, "n_steps": self.n_steps, "n_out": self.n_out,
                "bytes": self.bytes, "seconds": self.seconds}


def run_budget(scenario: Scenario, members: int = 1, *, plan: MotionPlan | None = None,
               stages: int | None = None) -> RunBudget:
    """Steps, output rows, memory and expected time of a run of ``members`` members.

    Computed from the scenario's grid (duration / step, step x decimation) without
    allocating anything; :func:`check_budget` compares it with the limits.
    """
    run = scenario.run
    if plan is None:
        plan = plan_motion(scenario)
    if stages is None:
        stages = get_method(run.integrator).stages
    members = int(members)
    ratio = plan.duration / run.step
    n_steps = int(round(ratio)) if math.isfinite(ratio) else 2**63
    decim = max(run.decimation, 1)
    n_out = n_steps // decim + 1
    nbytes = 8.0 * n_out * (ROW_SHARED_FLOATS + ROW_MEMBER_FLOATS * members)
    seconds = (n_steps * stages / SHARED_STAGE_RATE + n_steps * members * stages / MEMBER_STAGE_RATE
               + n_out * members / OUTPUT_ROW_RATE)
    return RunBudget(members, n_steps, n_out, nbytes, seconds, run.step, run.output_interval, plan.duration)


def check_budget(scenario: Scenario, members: int = 1, *, plan: MotionPlan | None = None,
                 stages: int | None = None) -> RunBudget:
    """The :func:`run_budget` of a run, or :class:`~inslab._exceptions.BudgetError` when it
    exceeds :func:`current_limits` (the message names the figures and what to change)."""
    b = run_budget(scenario, members, plan=plan, stages=stages)
    lim = current_limits()
    grid = (f"run.duration = {b.duration:.6g} s, run.step = {b.step:.6g} s, "
            f"run.output_interval = {b.output_interval:.6g} s")
    who = f" for {b.members} members" if b.members > 1 else ""
    if b.bytes > lim.max_memory:
        raise BudgetError(
            f"this run needs about {format_bytes(b.bytes)} of memory for its outputs{who} "
            f"({b.n_out:.4g} output rows, {b.n_steps:.4g} steps; {grid}), more than the limit of "
            f"{format_bytes(lim.max_memory)}. Shorten run.duration or lengthen run.output_interval"
            f"{' or use fewer members' if b.members > 1 else ''}, or raise the limit with "
            f"--max-memory (e.g. --max-memory {_suggest_bytes(b.bytes)}).",
            dict(b.as_dict(), limit=lim.max_memory))
    if b.member_steps > lim.max_steps:
        raise BudgetError(
            f"this run needs {b.member_steps:.4g} integration steps{' (steps x members)' if b.members > 1 else ''}"
            f"{who} ({grid}), more than the limit of {lim.max_steps:.4g}; it would take about "
            f"{format_seconds(b.seconds)}. Shorten run.duration or lengthen run.step"
            f"{' or use fewer members' if b.members > 1 else ''}, or raise the limit with "
            f"--max-steps (e.g. --max-steps {10 ** math.ceil(math.log10(max(b.member_steps, 1))):.0e}).",
            dict(b.as_dict(), limit=lim.max_steps))
    return b


def check_member_steps(scenario: Scenario, members: int) -> RunBudget:
    """The budget of a *streamed* member run (:func:`inslab.batch.run_members`): its members
    are integrated in batches of bounded memory and reduced to statistics as they come, so
    the memory limit applies to one member's outputs and the step limit to all members'
    steps. Raises :class:`~inslab._exceptions.BudgetError` like :func:`check_budget`."""
    one = check_budget(scenario, 1)
    lim = current_limits()
    total = one.n_steps * int(members)
    if total > lim.max_steps:
        raise BudgetError(
            f"this run needs {total:.4g} integration steps (steps x members) for {members} members "
            f"(run.duration = {one.duration:.6g} s, run.step = {one.step:.6g} s), more than the limit of "
            f"{lim.max_steps:.4g}. Shorten run.duration, lengthen run.step or use fewer members, or raise "
            f"the limit with --max-steps (e.g. --max-steps {10 ** math.ceil(math.log10(max(total, 1))):.0e}).",
            dict(one.as_dict(), members=int(members), limit=lim.max_steps))
    return replace(one, members=int(members),
                   seconds=one.seconds + one.n_steps * (int(members) - 1) / MEMBER_STAGE_RATE)


def _suggest_bytes(n: float) -> str:
    """A round ``--max-memory`` value above ``n`` bytes, e.g. ``"12GiB"``."""
    for unit, size in (("GiB", 2**30), ("TiB", 2**40), ("PiB", 2**50)):
        if n * 1.1 < 1000 * size or unit == "PiB":
            return f"{math.ceil(n * 1.1 / size)}{unit}"
    return f"{n:.3g}"  # pragma: no cover
