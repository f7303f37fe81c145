"""The bounds of the lab server: request size, run size, concurrency.

A run is sized from its scenario *before* it runs (:func:`inslab.simulation.prepare_run`
gives the step and output-row counts without integrating anything); a run above a bound is
refused with HTTP 422 and a message that names the bound and what to change.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Limits:
    """Bounds of one lab server (all counts, not times, so they do not depend on the machine).

    Attributes
    ----------
    max_body_bytes : int
        Largest request body [bytes]; larger requests get HTTP 413.
    max_steps : int
        Largest number of integration steps of one run (1e7: 24 h at 0.01 s is 8.64e6;
        about 0.3 s of kernel time at the measured 30 M steps/s).
    max_rows : int
        Largest number of output rows of one run (24 h at a 5 s output interval is 17 281).
    max_members : int
        Largest Monte Carlo set.
    max_member_steps : int
        Largest members x steps of one Monte Carlo run (5e8: about 1 s at the measured
        538 M member-steps/s on two cores).
    max_member_rows : int
        Largest members x output rows of one Monte Carlo run (the members' states are kept
        in memory: 11 float64 per row and member, 1e6 -> 88 MB).
    max_covariance_samples : int
        Largest number of reference samples of a covariance analysis of a moving scenario
        (each holds the error model's F and B, about 4 kB: 40 000 -> about 160 MB; 24 h at a
        5 s output interval is 34 561).
    workers : int
        Runs computed at the same time (threads of the compute pool).
    max_pending : int
        Runs admitted at once (running + waiting); more get HTTP 503 "busy".
    max_jobs : int
        Background jobs kept (the oldest finished ones are dropped first); with results of at
        most ``max_rows`` rows this bounds the memory they hold.
    job_timeout_s : float
        A study or report job still running after this long is stopped [s].
    """

    max_body_bytes: int = 256 * 1024
    max_steps: int = 10_000_000
    max_rows: int = 20_000
    max_members: int = 1000
    max_member_steps: int = 500_000_000
    max_member_rows: int = 1_000_000
    max_covariance_samples: int = 40_000
    workers: int = 2
    max_pending: int = 16
    max_jobs: int = 32
    job_timeout_s: float = 900.0


DEFAULT_LIMITS = Limits()
