"""The aided solution of a scenario's direct run (``inslab run`` with ``[aiding]``, docs/aiding.md).

Two loops (``aiding.feedback``):

- **open loop** (:func:`aided_solution`): the direct (nonlinear) model runs free; its error
  columns are the truth the aids measure (:func:`inslab.aiding.measurements.simulate`, member 0
  of the measurement seed); the filter on the system's linear model estimates the errors, and
  the aided solution is the direct model's errors with the filter's estimates subtracted;
- **closed loop** (:func:`closed_loop_solution`): the direct run is made again with the
  feedback inside it (:mod:`inslab.aiding.closed_loop`: after every update the estimate resets
  the computer's position and velocity, torques the platform and compensates the factors, and
  the filter restarts from zero); the aided solution is that run's own error columns.

In both the free columns are the free run's (``timeseries.csv``).

Files (:func:`write_aided`): ``aided.csv`` -- t_s, for every error column its free value
(``<col>``), its aided value (``<col>.aided``) and the filter's 2 sigma of the aided error
(``<col>.filter_two_sigma``), all in the column's unit; ``aided_states.csv`` -- t_s, every
estimated state beyond dx (the factors, shaping states, Doppler scale; SI) and its filter 2
sigma (``.filter_two_sigma``); ``innovations.csv`` -- t_s, per stream and component the
innovation (SI; empty where the stream does not measure) and its 2 sigma.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import NamedTuple

import numpy as np

from inslab.aiding import filter as KF
from inslab.aiding import measurements as MS
from inslab.aiding.system import aided_system, build_track
from inslab.errormodel.models import COLUMNS, ROWS


@dataclass
class AidedResult:
    """The aided run: ``columns`` (aided.csv), ``states`` (aided_states.csv), ``innovations``
    (innovations.csv), each a dict of equal-length arrays; ``system``, ``cov`` the filter."""

    columns: dict
    states: dict
    innovations: dict
    system: object = field(repr=False)
    cov: object = field(repr=False)


def aided_solution(scenario, result, aiding=None) -> AidedResult:
    """The open-loop aided solution of ``result`` (a direct :class:`inslab.Result` of
    ``scenario``) on the run's output grid; ``aiding`` an :class:`~inslab.aiding.settings.AidingSettings`
    (default: the scenario's ``aiding``)."""
    if aiding is None:
        aiding = scenario.aiding
    system = None
    al = getattr(result, "alignment", None)
    if al is not None and getattr(scenario, "alignment", None) is None:
        # result.scenario is the navigation's (the alignment removed): the prior is the alignment's hand-off
        system = aided_system(scenario.replace(alignment=al.settings), aiding)
    f = filter_members(scenario, result, aiding, system=system)
    free = {c: f.truth[c][0] for c in COLUMNS}
    aided = {c: f.truth[c][0] - f.yhat[0, :, ROWS.index(c)] for c in COLUMNS}
    return _aided_result(f.t, free, aided, f.est.x_post[0, :, f.system.n:], f.system, f.cov, f.streams,
                         f.est.innovations)


def _aided_result(t, free: dict, aided: dict, x, system, cov, streams, innovations) -> AidedResult:
    """The :class:`AidedResult` of member 0: ``free``/``aided`` error column -> (n_t,), ``x``
    (n_t, nz - n) the estimate of the states beyond dx, each beside the filter's 2 sigma."""
    cols = {"t_s": t}
    for c in COLUMNS:
        cols[c] = free[c]
        cols[f"{c}.aided"] = aided[c]
        cols[f"{c}.filter_two_sigma"] = 2.0 * np.sqrt(cov.out_var[:, ROWS.index(c)])
    states = {"t_s": t}
    for j in range(system.n, system.nz):
        name = system.names[j]
        states[name] = x[:, j - system.n]
        states[f"{name}.filter_two_sigma"] = 2.0 * np.sqrt(np.clip(cov.P_post_diag[:, j], 0.0, None))
    return AidedResult(cols, states, _innovation_columns(t, streams, cov, innovations), system, cov)


def write_aided(aided: AidedResult, outdir) -> dict:
    """Write aided.csv, aided_states.csv and innovations.csv into ``outdir``; the paths by name."""
    from inslab import io

    outdir = Path(outdir)
    return {"aided": io.write_csv(outdir / "aided.csv", aided.columns),
            "aided_states": io.write_csv(outdir / "aided_states.csv", aided.states),
            "innovations": io.write_csv(outdir / "innovations.csv", aided.innovations)}


def closed_loop_solution(result, aiding=None) -> AidedResult:
    """The closed-loop aided solution beside the free run ``result`` (an :class:`inslab.Result`
    of a scenario with ``[aiding]``; ``aiding`` default: its scenario's): the navigation run
    made again with the feedback inside (:class:`inslab.aiding.closed_loop.ClosedLoop`), from
    the same start (with ``[alignment]``: the result's hand-off, its noise states included).
    ``<col>`` the free run's column, ``<col>.aided`` the closed-loop run's, the states beyond dx
    their whole estimate (:meth:`~inslab.aiding.closed_loop.ClosedLoop.total_estimate`)."""
    from inslab.aiding.closed_loop import rerun_closed_loop

    run = rerun_closed_loop(result, aiding)
    loop = run.loop
    free = {c: np.asarray(result.columns[c], dtype=float) for c in COLUMNS}
    aided = {c: np.asarray(run.columns[c], dtype=float) for c in COLUMNS}
    return _aided_result(np.asarray(result.t_s, dtype=float), free, aided, loop.total_estimate()[0], loop.system,
                         loop.cov, loop.streams, loop.innovations)


def _innovation_columns(t, sl, cov, innovations) -> dict:
    """innovations.csv's columns: per stream component the innovation of member 0 and its 2 sigma."""
    innov = {"t_s": t}
    for j, s in enumerate(sl):
        sig = np.full((t.size, 2), np.nan)
        on = cov.active[j]
        sig[on] = 2.0 * np.sqrt(np.diagonal(cov.S[j, on], axis1=1, axis2=2))
        for c, comp in enumerate(s.kind.components):
            innov[f"{s.kind.name}.{comp}"] = innovations[j][0, :, c]
            innov[f"{s.kind.name}.{comp}.two_sigma"] = sig[:, c]
    return innov


def aided_outputs(result, outdir) -> tuple[AidedResult, str]:
    """The command line's hook (``inslab run`` of a scenario with ``[aiding]``): the aided
    solution of ``result`` (closed loop: :func:`closed_loop_solution`, open loop:
    :func:`aided_solution`) written into ``outdir`` (:func:`write_aided`), and one line saying
    what was written and the final aided radial error against its filter 2 sigma."""
    sc = result.scenario
    aided = closed_loop_solution(result) if sc.aiding.closed_loop else aided_solution(sc, result)
    write_aided(aided, outdir)
    c = aided.columns
    r = float(np.hypot(c["err_north_m.aided"][-1], c["err_east_m.aided"][-1]))
    r0 = float(np.hypot(c["err_north_m"][-1], c["err_east_m"][-1]))
    two = float(np.hypot(c["err_north_m.filter_two_sigma"][-1], c["err_east_m.filter_two_sigma"][-1]))
    loop = "closed loop in the direct run" if sc.aiding.closed_loop else "open loop"
    line = (f"aided ({aided.cov.updates} updates, {loop}): final radial error {r:.1f} m (free {r0:.1f} m), "
            f"filter 2 sigma {two:.1f} m; wrote aided.csv, aided_states.csv, innovations.csv")
    return aided, line


@dataclass
class AidedMembers:
    """Aided errors of many members: ``aided[col]`` (members, n_t) the direct model's errors
    minus the filter's estimates (open loop), ``two_sigma[col]`` (n_t,) the filter's 2 sigma
    (the same for every member: the gains do not depend on the measurements)."""

    t_s: np.ndarray
    aided: dict
    two_sigma: dict
    cov: object = field(repr=False)

    def coverage(self, column: str, skip: int = 0) -> float:
        """The fraction of samples (after the first ``skip``) inside the filter's 2 sigma."""
        return float(np.mean(np.abs(self.aided[column][:, skip:]) <= self.two_sigma[column][skip:]))


class MemberFilter(NamedTuple):
    """One filter run over every member of a direct batch (:func:`filter_members`)."""

    system: object       #: the aided system (:func:`inslab.aiding.system.aided_system`)
    track: object        #: the filter's track on the run's output grid
    t: np.ndarray        #: output times [s]
    streams: list        #: the measurement streams (:func:`inslab.aiding.measurements.streams`)
    cov: object          #: the covariance pass (:func:`inslab.aiding.filter.covariance_pass`)
    est: object          #: the members' estimates (:func:`inslab.aiding.filter.estimate`)
    truth: dict          #: error column -> (members, n_t): the direct model's errors
    yhat: np.ndarray     #: (members, n_t, len(ROWS)): the estimated output rows


def filter_members(scenario, batch, aiding=None, seed: int | None = None, *, keep: bool = False,
                   system=None) -> MemberFilter:
    """The filter over every member of a direct batch (an :class:`inslab.batch.BatchResult` of
    ``scenario``, a member run that kept every member's series, or one :class:`inslab.Result`):
    member i measured with the noise stream i of ``seed`` (default: the aiding's seed, else the
    scenario's noise seed, else 0); ``keep`` keeps the covariance pass's per-step matrices (the
    consistency statistics); ``system`` the aided system (default: :func:`aided_system` of
    ``scenario``; :func:`aided_solution` gives the alignment's hand-off)."""
    if aiding is None:
        aiding = scenario.aiding
    dt = scenario.run.output_interval
    if system is None:
        system = aided_system(scenario, aiding)
    t = np.asarray(batch.t_s, dtype=float)
    track = build_track(scenario.replace(run=replace(scenario.run, duration=float(t[-1]))), system, dt)
    if track.t.size != t.size or np.max(np.abs(track.t - t)) > 1e-6 * dt:
        raise ValueError("aiding: the filter's grid does not match the run's output times")
    sl = MS.streams(system, track, aiding)
    cov = KF.covariance_pass(system, track, sl, keep=keep)
    if seed is None:
        seed = aiding.seed if aiding.seed is not None else (scenario.noise.seed or 0)
    truth = {c: np.atleast_2d(np.asarray(batch.columns[c], dtype=float)) for c in COLUMNS}
    m = truth[COLUMNS[0]].shape[0]
    z, _ = MS.simulate(sl, truth, track.ground, aiding, seed, np.arange(m))
    est = KF.estimate(system, track, cov, z, sl)
    yhat = np.einsum("tci,mti->mtc", track.out_rows, est.x_post[:, :, :system.n])
    return MemberFilter(system, track, t, sl, cov, est, truth, yhat)


def aided_members(scenario, batch, aiding=None, seed: int | None = None) -> AidedMembers:
    """The aided solution of every member of a direct batch (an :class:`inslab.batch.BatchResult`
    of ``scenario``, e.g. :func:`inslab.batch.monte_carlo`): member i measured with the noise
    stream i of ``seed`` (default: the aiding's seed, else the scenario's noise seed, else 0)."""
    f = filter_members(scenario, batch, aiding, seed)
    aided = {c: f.truth[c] - f.yhat[:, :, ROWS.index(c)] for c in COLUMNS}
    two = {c: 2.0 * np.sqrt(f.cov.out_var[:, ROWS.index(c)]) for c in COLUMNS}
    return AidedMembers(f.t, aided, two, f.cov)
