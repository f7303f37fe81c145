"""Consistency statistics of the aided filter over a Monte Carlo set (``inslab montecarlo`` with
``[aiding]``, docs/aiding.md).

The truth is the direct (nonlinear) model's error columns of every member, run free and aided
**open loop** whatever ``feedback`` says (on the linear model the closed loop has the same
estimation error, tests/test_aiding_filter.py; one closed-loop run per member is
:func:`inslab.aiding.closed_loop.closed_loop_members`); member i is
measured with the aiding noise stream i (:func:`inslab.aiding.run.aided_members`, the same
gains for all members). Per output time:

- ``nees_per_dof``: the members' mean NEES of the aided error of :data:`NEES_COLUMNS` (the
  direct model's error minus the filter's estimate) against the filter's covariance of those
  columns (R P R^T, R the output rows), divided by its degrees of freedom ``nees_dof`` (the
  rank of that covariance: 0 at the start, where the position error is zero by definition);
  consistent: M * nees_per_dof * dof ~ chi^2(M dof);
- ``<kind>.nis_per_dof``: the members' mean normalised innovation squared nu^T S^-1 nu / 2 of
  each measurement kind (NaN where the kind does not update); M * 2 * value ~ chi^2(2 M);
- ``<col>.inside_two_sigma``: the fraction of members whose aided error is inside the filter's
  2 sigma of the column (0.9545 for a Gaussian); the count ~ Binomial(M, 0.9545).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

#: the error columns whose joint NEES is formed: independent rows for both systems (the
#: latitude/longitude columns repeat north/east in other units)
NEES_COLUMNS = ("err_north_m", "err_east_m", "err_vn_mps", "err_ve_mps",
                "alpha_x_arcmin", "alpha_y_arcmin", "alpha_z_arcmin")
#: the output times whose NEES is formed together (the members' errors of a block: M x 128 x 7 doubles)
NEES_BLOCK = 128
#: probability of a Gaussian inside +-2 sigma
INSIDE_TWO_SIGMA = 0.9544997361036416


@dataclass
class AidedConsistency:
    """``columns``: t_s, nees_per_dof, nees_dof, <kind>.nis_per_dof, <col>.inside_two_sigma
    (aided_stats.csv); ``members`` the member count."""

    columns: dict
    members: int

    def line(self) -> str:
        """One console line: the time-mean NEES/dof, NIS/dof per kind and 2 sigma coverage."""
        c = self.columns
        on = c["nees_dof"] > 0
        parts = [f"mean NEES/dof {np.mean(c['nees_per_dof'][on]):.3f}"]
        for k in c:
            if k.endswith(".nis_per_dof"):
                parts.append(f"{k.split('.')[0]} NIS/dof {np.nanmean(c[k]):.3f}")
        ins = [np.mean(c[k][on]) for k in c if k.endswith(".inside_two_sigma")]
        parts.append(f"inside the filter's 2σ {min(ins):.1%}–{max(ins):.1%} (Gaussian {100.0 * INSIDE_TWO_SIGMA:.1f} %)")
        return (f"aided filter over {self.members} members (open loop: on the linear model the closed loop's estimation "
                "error is the same): " + ", ".join(parts) + "; wrote aided_stats.csv")


def consistency(scenario, batch, aiding=None, seed: int | None = None) -> AidedConsistency:
    """The consistency statistics (module docstring) of the aided filter over ``batch`` (an
    :class:`inslab.batch.BatchResult` or a member run that kept every member's series)."""
    from inslab.aiding import filter as KF
    from inslab.aiding.run import filter_members
    from inslab.errormodel.models import COLUMNS, ROWS

    f = filter_members(scenario, batch, aiding, seed)
    system, track, t, sl, cov, est, truth, yhat = f
    m = truth[COLUMNS[0]].shape[0]
    cols = {"t_s": t}
    # NEES of the aided error of NEES_COLUMNS against R P R^T
    sel = [ROWS.index(c) for c in NEES_COLUMNS]
    R = track.out_rows[:, sel, :]                                     # (n_t, nc, n)
    C = R @ cov.P_dx @ np.transpose(R, (0, 2, 1))                    # (n_t, nc, nc)
    mean = np.empty(t.size)
    dof = np.empty(t.size, dtype=np.int64)
    for k0 in range(0, t.size, NEES_BLOCK):                         # blocks of times: small temporaries
        blk = slice(k0, min(k0 + NEES_BLOCK, t.size))
        err = np.stack([truth[c][:, blk] - yhat[:, blk, ROWS.index(c)] for c in NEES_COLUMNS], axis=-1)
        e, dof[blk] = KF.nees(err, C[blk])
        mean[blk] = e.mean(axis=0)
    cols["nees_per_dof"] = np.where(dof > 0, mean / np.maximum(dof, 1), np.nan)
    cols["nees_dof"] = dof.astype(float)
    # NIS per kind at its update times
    for j, s in enumerate(sl):
        nis = np.full(t.size, np.nan)
        ks = np.flatnonzero(cov.active[j])
        if ks.size:
            nu = np.transpose(est.innovations[j][:, ks], (1, 2, 0))     # (times, 2, m)
            nis[ks] = np.mean(np.sum(nu * np.linalg.solve(cov.S[j, ks], nu), axis=1), axis=1) / 2.0
        cols[f"{s.kind.name}.nis_per_dof"] = nis
    # coverage of the filter's 2 sigma per column
    for c in COLUMNS:
        i = ROWS.index(c)
        two = 2.0 * np.sqrt(cov.out_var[:, i])
        cols[f"{c}.inside_two_sigma"] = np.mean(np.abs(truth[c] - yhat[:, :, i]) <= two[None], axis=0)
    return AidedConsistency(cols, m)


def montecarlo_outputs(scenario, run, outdir, seed: int | None = None) -> tuple[AidedConsistency, str]:
    """The command line's hook (``inslab montecarlo`` of a scenario with ``[aiding]``): the
    statistics of :func:`consistency` over ``run`` (every member kept) written to
    ``outdir/aided_stats.csv``, and one line for the console."""
    from inslab import io

    res = consistency(scenario, run, seed=seed)
    io.write_csv(Path(outdir) / "aided_stats.csv", res.columns)
    return res, res.line()
