"""Explicit Runge-Kutta schemes for the computers' equations, by name.

Every scheme is a Butcher tableau (A, b, c); the kernels are generic over it. Stage times must
lie on the grid of ``1/substeps`` of the step, because the truth is sampled there.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np


@dataclass(frozen=True)
class Tableau:
    """An explicit Runge-Kutta tableau.

    Attributes
    ----------
    name : str
    order : int
        Order of accuracy of the global error [-].
    a, b, c : numpy.ndarray
        Butcher coefficients: a (s, s) strictly lower triangular, b (s,), c (s,).
    description : str
    """

    name: str
    order: int
    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    description: str = ""

    @property
    def stages(self) -> int:
        return len(self.b)

    @cached_property  # a stepper asks at every chunk (a closed-loop run stops at every update)
    def substeps(self) -> int:
        """Smallest m such that every c_i * m is a whole number (truth sampling grid)."""
        for m in range(1, 9):
            if np.allclose(self.c * m, np.round(self.c * m)):
                return m
        raise ValueError(f"scheme {self.name}: stage times {self.c} are not on a fine grid")

    @cached_property
    def stage_substep(self) -> np.ndarray:
        """Index of each stage's time on the substep grid."""
        return np.round(self.c * self.substeps).astype(np.int64)  # cached: the kernels only read it


def _tab(name, order, a, b, c, description):
    return Tableau(name, order, np.array(a, float), np.array(b, float), np.array(c, float), description)


#: registry of the schemes selectable by ``[run] integrator``
METHODS: dict[str, Tableau] = {
    t.name: t
    for t in [
        _tab("rectangle", 1, [[0.0]], [1.0], [0.0],
             "first-order rectangle (Euler) scheme of the laboratory manual"),
        _tab("heun", 2, [[0, 0], [1, 0]], [0.5, 0.5], [0, 1],
             "second-order Heun (trapezoidal predictor-corrector) scheme"),
        _tab("rk4", 4, [[0, 0, 0, 0], [0.5, 0, 0, 0], [0, 0.5, 0, 0], [0, 0, 1, 0]],
             [1 / 6, 1 / 3, 1 / 3, 1 / 6], [0, 0.5, 0.5, 1],
             "classical fourth-order Runge-Kutta scheme"),
    ]
}


def get_method(name: str) -> Tableau:
    """The tableau registered under ``name``; ValueError naming the valid ones otherwise."""
    try:
        return METHODS[name]
    except KeyError:
        raise ValueError(f"unknown integrator {name!r}; expected one of {', '.join(METHODS)}") from None
