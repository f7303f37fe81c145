"""The NumPy twins' integration schemes and step grid (their own, written independently of
:mod:`inslab.mechanization.schemes` and of the kernels): the explicit Runge-Kutta tableaux by
``[run] integrator`` name and the grid of a run (step, decimation, number of steps, the truth's
substeps). Used by :mod:`inslab.mechanization.numpy_twin`, :mod:`.exact_numpy` and
:mod:`.geographic_numpy`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction


# ----------------------------------------------------------------------------------------
# Runge-Kutta tableaux (registry, not if/elif on names)
# ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Tableau:
    """An explicit Runge-Kutta (Butcher) tableau.

    Attributes
    ----------
    c : tuple of float
        Stage nodes, fractions of the step [-].
    a : tuple of tuple of float
        Strictly lower-triangular stage coefficients a_ij [-].
    b : tuple of float
        Weights [-].
    """

    c: tuple
    a: tuple
    b: tuple

    @property
    def n_stages(self) -> int:
        """Number of stages."""
        return len(self.c)

    @property
    def truth_substeps(self) -> int:
        """Truth steps per computer step: 1 when every node is 0 or 1, 2 with half steps.

        The truth grid must contain every stage time t_k + c_i tau; this is the least
        common denominator of the nodes (``docs/model.md``: tau, or tau/2 for ``rk4``).
        """
        m = 1
        for ci in self.c:
            d = Fraction(ci).limit_denominator(1000).denominator
            m = m * d // math.gcd(m, d)
        return m


#: the mechanization schemes by ``[run] integrator`` name
TABLEAUX: dict[str, Tableau] = {
    "rectangle": Tableau(c=(0.0,), a=((),), b=(1.0,)),
    "heun": Tableau(c=(0.0, 1.0), a=((), (1.0,)), b=(0.5, 0.5)),
    "rk4": Tableau(
        c=(0.0, 0.5, 0.5, 1.0),
        a=((), (0.5,), (0.0, 0.5), (0.0, 0.0, 1.0)),
        b=(1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0),
    ),
}



def step_grid(scenario, n_steps: int | None = None):
    """The twins' step grid: (tau [s], decimation, n_steps, tableau, truth substeps per step,
    each stage's substep index) of ``scenario.run``; ``n_steps`` default round(duration / tau)
    (duration None: 3600 s)."""
    run = scenario.run
    tau = float(run.step)
    dec = int(run.decimation)
    if not (tau > 0 and dec >= 1):
        raise ValueError("run.step must be > 0 and output_interval a multiple >= 1 of it")
    if n_steps is None:
        duration = 3600.0 if run.duration is None else float(run.duration)
        n_steps = int(round(duration / tau))
    try:
        tab = TABLEAUX[run.integrator]
    except KeyError:
        raise ValueError(f"unknown integrator {run.integrator!r}; expected one of "
                         f"{', '.join(TABLEAUX)}") from None
    n_sub = tab.truth_substeps
    return tau, dec, n_steps, tab, n_sub, [int(round(ci * n_sub)) for ci in tab.c]
