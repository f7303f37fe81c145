"""The aided solution of a scenario's direct run (``inslab run`` with ``[aiding]``, docs/aiding.md).

The direct (nonlinear) model runs free; its error columns are the truth the aids measure
(:func:`inslab.aiding.measurements.simulate`, member 0 of the measurement seed); the filter on
the system's linear model estimates the errors, and the aided solution is the direct model's
errors with the filter's estimates subtracted (**open loop** in the direct run: the
``closed_loop`` feedback is not applied inside the nonlinear run in this version; on the linear
model both loops give the same estimation error, tested in tests/test_aiding_filter.py).

Files (:func:`write_aided`): ``aided.csv`` -- t_s, for every error column its free value
(``<col>``), its aided value (``<col>.aided``) and the filter's 2 sigma of the aided error
(``<col>.filter_two_sigma``), all in the column's unit; ``aided_states.csv`` -- t_s, every
estimated state beyond dx (the factors, shaping states, Doppler scale; SI) and its filter 2
sigma (``.filter_two_sigma``); ``innovations.csv`` -- t_s, per stream and component the
innovation (SI; empty where the stream does not measure) and its 2 sigma.
"""
from __future__ import annotations

from dataclasses import dataclass, field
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

    def summary(self) -> dict:
        """Final and max |.| of every aided column and its final filter 2 sigma."""
        out = {}
        for c in COLUMNS:
            a = self.columns[f"{c}.aided"]
            out[c] = {"final_free": float(self.columns[c][-1]), "final_aided": float(a[-1]),
                      "max_abs_aided": float(np.max(np.abs(a))),
                      "final_filter_two_sigma": float(self.columns[f"{c}.filter_two_sigma"][-1])}
        return out


def aided_solution(scenario, result, aiding=None) -> AidedResult:
    """The aided solution of ``result`` (a direct :class:`inslab.Result` of ``scenario``) on
    the run's output grid; ``aiding`` an :class:`~inslab.aiding.settings.AidingSettings`
    (default: the scenario's ``aiding``)."""
    if aiding is None:
        aiding = scenario.aiding
    dt = scenario.run.output_interval
    al = getattr(result, "alignment", None)
    if al is not None and getattr(scenario, "alignment", None) is None:
        # result.scenario is the navigation's (the alignment removed): the prior is the alignment's hand-off
        system = aided_system(scenario.replace(alignment=al.settings), aiding)
    else:
        system = aided_system(scenario, aiding)
    track = build_track(scenario.replace(run=scenario.run.__class__(
        duration=float(result.columns["t_s"][-1]), step=scenario.run.step, output_interval=dt,
        integrator=scenario.run.integrator)), system, dt)
    t = np.asarray(result.columns["t_s"], dtype=float)
    if track.t.size != t.size or np.max(np.abs(track.t - t)) > 1e-6 * dt:
        raise ValueError("aiding: the filter's grid does not match the run's output times")
    sl = MS.streams(system, track, aiding)
    cov = KF.covariance_pass(system, track, sl)
    seed = aiding.seed if aiding.seed is not None else scenario.noise.seed
    truth = {c: np.asarray(result.columns[c], dtype=float)[None] for c in COLUMNS}
    z, _ = MS.simulate(sl, truth, track.ground, aiding, 0 if seed is None else seed, [0])
    est = KF.estimate(system, track, cov, z, sl)
    n = system.n
    yhat = np.einsum("tci,ti->tc", track.out_rows, est.x_post[0, :, :n])
    cols = {"t_s": t}
    for c in COLUMNS:
        i = ROWS.index(c)
        cols[c] = truth[c][0]
        cols[f"{c}.aided"] = truth[c][0] - yhat[:, i]
        cols[f"{c}.filter_two_sigma"] = 2.0 * np.sqrt(cov.out_var[:, i])
    states = {"t_s": t}
    for j in range(n, system.nz):
        name = system.names[j]
        states[name] = est.x_post[0, :, j]
        states[f"{name}.filter_two_sigma"] = 2.0 * np.sqrt(np.clip(cov.P_post_diag[:, j], 0.0, None))
    innov = {"t_s": t}
    for j, s in enumerate(sl):
        sig = np.full((t.size, 2), np.nan)
        for k, gk in enumerate(cov.gains):
            for jj, _, _, S in gk:
                if jj == j:
                    sig[k] = 2.0 * np.sqrt(np.diag(S))
        for c, comp in enumerate(s.kind.components):
            innov[f"{s.kind.name}.{comp}"] = est.innovations[j][0, :, c]
            innov[f"{s.kind.name}.{comp}.two_sigma"] = sig[:, c]
    return AidedResult(cols, states, innov, system, cov)


def write_aided(aided: AidedResult, outdir) -> dict:
    """Write aided.csv, aided_states.csv and innovations.csv into ``outdir``; the paths by name."""
    from inslab import io

    outdir = Path(outdir)
    return {"aided": io.write_csv(outdir / "aided.csv", aided.columns),
            "aided_states": io.write_csv(outdir / "aided_states.csv", aided.states),
            "innovations": io.write_csv(outdir / "innovations.csv", aided.innovations)}


def aided_outputs(result, outdir) -> tuple[AidedResult, str]:
    """The command line's hook (``inslab run`` of a scenario with ``[aiding]``): the aided
    solution of ``result`` written into ``outdir`` (:func:`write_aided`), and one line saying
    what was written and the final aided radial error against its filter 2 sigma."""
    sc = result.scenario
    aided = aided_solution(sc, result)
    write_aided(aided, outdir)
    c = aided.columns
    r = float(np.hypot(c["err_north_m.aided"][-1], c["err_east_m.aided"][-1]))
    r0 = float(np.hypot(c["err_north_m"][-1], c["err_east_m"][-1]))
    two = float(np.hypot(c["err_north_m.filter_two_sigma"][-1], c["err_east_m.filter_two_sigma"][-1]))
    loop = "open loop" if not sc.aiding.closed_loop else "open loop in the direct run (closed loop: the linear model's)"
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


def filter_members(scenario, batch, aiding=None, seed: int | None = None, *, keep: bool = False) -> MemberFilter:
    """The filter over every member of a direct batch (an :class:`inslab.batch.BatchResult` of
    ``scenario`` or a member run that kept every member's series): member i measured with the
    noise stream i of ``seed`` (default: the aiding's seed, else the scenario's noise seed, else
    0); ``keep`` keeps the covariance pass's per-step matrices (the consistency statistics)."""
    if aiding is None:
        aiding = scenario.aiding
    dt = scenario.run.output_interval
    system = aided_system(scenario, aiding)
    t = np.asarray(batch.t_s, dtype=float)
    track = build_track(scenario.replace(run=scenario.run.__class__(
        duration=float(t[-1]), step=scenario.run.step, output_interval=dt,
        integrator=scenario.run.integrator)), system, dt)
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
