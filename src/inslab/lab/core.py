"""The lab service's base: :class:`LabError`, reading a scenario (the CLI's messages), sizing a
run against the bounds, JSON series (NaN as null). :mod:`inslab.lab.service` re-exports it."""
from __future__ import annotations

import functools
import json
import math
from typing import Any

import numpy as np

from inslab._exceptions import ConfigError
from inslab.lab.limits import Limits
from inslab.units import from_si


class LabError(Exception):
    """A request the lab cannot serve, with the message shown to the user.

    Parameters
    ----------
    message : str
    status : int
        HTTP status (422: bad input or a run too large; 404: no such job, file or task; 429:
        busy).
    key : str, optional
        The dotted config key at fault (``"errors.gyro_drift[1]"``), when there is one.
    retry_after : int, optional
        With 429: when to try again [s] (the ``Retry-After`` header).
    """

    def __init__(self, message: str, status: int = 422, key: str | None = None, retry_after: int | None = None):
        super().__init__(message)
        self.message = message
        self.status = status
        self.key = key
        self.retry_after = retry_after


# --------------------------------------------------------------------------------------------
# scenario in
# --------------------------------------------------------------------------------------------
def load(raw: Any, what: str = "scenario"):
    """A :class:`~inslab.scenario.Scenario` from the TOML-shaped ``raw`` dict.

    Raises :class:`LabError` (422) with the config's own message for anything wrong. The
    scenarios built are remembered (they are immutable): the page sends the same scenario to
    several endpoints (simulate, compare, CSV), and reading the quantities with pint is most
    of a short run's time.
    """
    if not isinstance(raw, dict):
        raise LabError(f"{what}: expected a JSON object with the TOML's sections (run, earth, start, motion, "
                       f"errors, model), got {_json_type(raw)}")
    motion = raw.get("motion")
    if isinstance(motion, dict) and motion.get("file") is not None:  # no server path from a request
        raise LabError("motion.file: the lab reads no file on the server; upload the track (POST /api/track) "
                       "and send its points as motion.waypoints", key="motion.file")
    try:
        text = json.dumps(raw, allow_nan=True)  # key order kept: messages show values as written
    except (TypeError, ValueError):  # not plain JSON data (only from Python callers): no cache
        return _load(raw)
    return _load_cached(text)


@functools.lru_cache(maxsize=128)
def _load_cached(text: str):
    return _load(json.loads(text))


def _load(raw: dict):
    from inslab.config import load_scenario

    try:
        return load_scenario(raw)
    except ConfigError as exc:
        raise LabError(str(exc), key=exc.key) from None


@functools.lru_cache(maxsize=None)
def _per_si(unit: str) -> float:
    """Display units per SI unit (``from_si(1, unit)``)."""
    return from_si(1.0, unit)


def _json_type(x) -> str:
    return {dict: "an object", list: "an array", str: "a string", bool: "a boolean", int: "a number",
            float: "a number", type(None): "null"}.get(type(x), type(x).__name__)


def run_size(scenario) -> tuple[int, int]:
    """(integration steps, output rows) of a scenario's run, without running it."""
    from inslab.simulation import prepare_run

    g = prepare_run(scenario)
    return g.n_steps, g.n_out


def check_size(scenario, limits: Limits, members: int = 1) -> tuple[int, int]:
    """Refuse (LabError 422) a run above the limits; return (steps, rows)."""
    steps, rows = run_size(scenario)
    dur = steps * scenario.run.step
    if steps > limits.max_steps:
        raise LabError(f"run too large: {steps:,} integration steps ({dur:g} s at run.step = {scenario.run.step:g} s); "
                       f"the lab runs at most {limits.max_steps:,} steps: shorten run.duration or lengthen run.step")
    if rows > limits.max_rows:
        raise LabError(f"run too large: {rows:,} output rows (run.output_interval = {scenario.run.output_interval:g} s "
                       f"over {dur:g} s); the lab returns at most {limits.max_rows:,} rows: lengthen "
                       f"run.output_interval or shorten run.duration")
    if members > 1:
        if members * steps > limits.max_member_steps:
            raise LabError(f"Monte Carlo run too large: {members} members x {steps:,} steps = {members * steps:,}; "
                           f"the lab runs at most {limits.max_member_steps:,} member-steps: fewer members, a shorter "
                           f"run or a longer run.step")
        if members * rows > limits.max_member_rows:
            raise LabError(f"Monte Carlo run too large: {members} members x {rows:,} output rows = {members * rows:,}; "
                           f"the lab keeps at most {limits.max_member_rows:,}: fewer members or a longer "
                           f"run.output_interval")
    if getattr(scenario, "alignment", None) is not None:  # the alignment run before navigation, bounded too
        check_align_size(scenario, limits)
    return steps, rows


# --------------------------------------------------------------------------------------------
# JSON out
# --------------------------------------------------------------------------------------------
def series(a) -> list:
    """A float array as a JSON list (NaN and inf as null); floats keep every bit (repr)."""
    arr = np.asarray(a, dtype=float)
    out = arr.tolist()
    if not np.all(np.isfinite(arr)):
        out = [v if math.isfinite(v) else None for v in out]
    return out


def _finite_or_none(v):
    v = float(v)
    return v if math.isfinite(v) else None


def _check_finite(t, cols, names, hint="the errors are too large for the equations (reduce the error factors or "
                                       "run.step)"):
    bad = [n for n in names if not np.all(np.isfinite(cols[n]))]
    if bad:
        k = int(np.argmax(~np.isfinite(np.asarray(cols[bad[0]]))))
        raise LabError(f"numerical failure: {bad[0]} is not finite (NaN or inf) from t = {float(t[k]):g} s; {hint}")


def _run_warnings(caught) -> list[str]:
    seen = []
    for w in caught:
        text = f"{w.category.__name__}: {w.message}"
        if text not in seen:
            seen.append(text)
    return seen




def _jsonable(x):
    if isinstance(x, np.ndarray):
        return series(x)
    if isinstance(x, (np.floating, np.integer)):
        return _finite_or_none(x)
    return str(x)



# --------------------------------------------------------------------------------------------
# alignment
# --------------------------------------------------------------------------------------------
def align_size(scenario) -> tuple[int, int]:
    """(integration steps, output rows) of a scenario's ``[alignment]`` run, without running it
    (the stage plan of :func:`inslab.alignment.run.run_members`)."""
    from inslab.alignment.run import mode_of

    st = scenario.alignment
    mode = mode_of(st)
    steps = sum(int(round(s.duration / st.step)) for s in mode.stages)
    per = max(1, int(round(st.output_interval / st.step)))
    rows = 1 + sum(int(round(s.duration / st.step)) // per for s in mode.stages) + (1 if mode.double else 0)
    return steps, rows


def check_align_size(scenario, limits: Limits) -> tuple[int, int]:
    """Refuse (LabError 422) an alignment run above the lab's step and row bounds
    (``limits.max_steps``, ``limits.max_rows``, the same as a navigation run's); (steps, rows)."""
    steps, rows = align_size(scenario)
    st = scenario.alignment
    dur = steps * st.step
    if steps > limits.max_steps:
        raise LabError(f"alignment too large: {steps:,} integration steps ({dur:g} s at alignment.step = "
                       f"{st.step:g} s); the lab runs at most {limits.max_steps:,} steps: shorten the stages "
                       f"(alignment.stages.<stage>.duration) or lengthen alignment.step")
    if rows > limits.max_rows:
        raise LabError(f"alignment too large: {rows:,} output rows (alignment.output_interval = "
                       f"{st.output_interval:g} s over {dur:g} s); the lab returns at most {limits.max_rows:,} "
                       f"rows: lengthen alignment.output_interval or shorten the stages")
    return steps, rows


