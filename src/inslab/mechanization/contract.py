"""The contract every simulated system implements (docs/architecture.md, "A system").

A *system* is one mechanization of the INS — a tracking trihedron, its equations of ideal
and of real operation, its kernels and their NumPy twin. :mod:`inslab.simulation` sequences
any system registered in :data:`inslab.mechanization.systems.SYSTEMS` through the same steps:

1. ``initial_states(scenario, grid)`` -> truth (6), ideal (n_ideal), real (members, n_real);
2. ``stepper(scenario, grid, truth, ideal, real, shared, members, parallel)`` -> a callable
   ``advance(k0, k1)`` that integrates steps k0..k1-1 in place and writes every decim-th
   step into ``shared`` (n_out, 10 + n_ideal) and ``members`` (members, n_out, n_real);
3. ``output_columns(scenario, states, member)`` -> the named output columns.

The truth (six direction cosines of the true orthodromic trihedron, the leg table) is the
same for every system; the shared output rows are t, truth u (6), h, v'_xi, v'_eta, then the
ideal state. A system declares its state layouts (``ideal_state``, ``real_state``), its
``columns`` and, for a column whose meaning differs from the orthodromic one,
``column_notes``. A new system (or an alignment mode) is one module with a subclass and one
entry in the registry.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Callable

import numpy as np

#: columns every system has, with the same meaning (navigation, errors, method error)
NAV_COLUMNS = ("lat_deg", "lon_deg", "track_deg", "alt_m", "vn_mps", "ve_mps")
ERROR_COLUMNS = (
    "err_lat_arcmin", "err_lon_arcmin", "err_north_m", "err_east_m", "err_track_arcmin",
    "err_vn_mps", "err_ve_mps", "alpha_x_arcmin", "alpha_y_arcmin", "alpha_z_arcmin",
)
METHOD_COLUMNS = ("method_north_m", "method_east_m", "method_vn_mps", "method_ve_mps")
COLUMNS = ("t_s",) + NAV_COLUMNS + ERROR_COLUMNS + METHOD_COLUMNS
#: the columns of the platform angles (the small-angle validity check reads them)
ALPHA_COLUMNS = ("alpha_x_arcmin", "alpha_y_arcmin", "alpha_z_arcmin")

#: the ``[model] platform`` values: the manual's small-angle equations, or the exact rotation
PLATFORM_MODELS = ("small_angle", "exact")


class System(ABC):
    """One simulated INS. Subclasses set the class attributes and implement the methods."""

    #: registry key (``[system] kind``)
    name: str = ""
    #: one-line description, English and Russian
    title: str = ""
    title_ru: str = ""
    #: names of the ideal state's components (SI)
    ideal_state: tuple[str, ...] = ()
    #: all output columns (a superset of :data:`COLUMNS`)
    columns: tuple[str, ...] = COLUMNS
    #: meaning of the columns that differ from the orthodromic system's
    column_notes: dict[str, str] = {}
    #: ``[model] platform`` values this system supports
    platform_models: tuple[str, ...] = ("small_angle",)
    #: the platform models whose kernels take the ``[noise]`` terms
    noise_platform_models: tuple[str, ...] = ("small_angle",)
    #: ``[model] coriolis`` values this system's computer models
    coriolis_models: tuple = (True, False, "transport_only")

    def platform_track(self, scenario) -> float:
        """The track chi [rad] of the trihedron (xi, eta, zeta up) whose axes the platform holds
        at the start: where the parked platform is aligned (levelling and gyrocompassing in those
        axes, :mod:`inslab.alignment`). The orthodromic platform follows the start track."""
        return scenario.start.track

    def real_state(self, scenario) -> tuple[str, ...]:
        """Names of the real state's components for this scenario (its platform model)."""
        raise NotImplementedError

    def check(self, scenario) -> None:
        """Raise ValueError if the scenario asks for something this system does not model."""
        pm = scenario.model.platform
        if pm not in self.platform_models:
            raise ValueError(f"model.platform = {pm!r} is not available for the {self.name} system "
                             f"(expected one of {', '.join(self.platform_models)})")
        cor = scenario.model.coriolis
        if cor not in self.coriolis_models:
            raise ValueError(f"model.coriolis = {cor!r} is not available for the {self.name} system "
                             f"(expected one of {', '.join(map(repr, self.coriolis_models))})")
        noise = getattr(scenario, "noise", None)
        if noise is not None and noise.enabled and pm not in self.noise_platform_models:
            raise ValueError(f"[noise] needs model.platform = one of {', '.join(self.noise_platform_models)} "
                             f"for the {self.name} system (got {pm!r})")

    @abstractmethod
    def initial_states(self, scenario, grid) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Truth (6), ideal (n_ideal) and real (members, n_real) states at t = 0."""

    @abstractmethod
    def stepper(self, scenario, grid, truth, ideal, real, shared, members, *,
                parallel: bool, noise=None) -> Callable[[int, int], None]:
        """A callable ``advance(k0, k1)`` integrating steps k0..k1-1 (states in place);
        ``noise`` the kernels' noise arguments (:func:`inslab.noise.run_noise`; None: from
        ``scenario.noise`` with the default member keys)."""

    @abstractmethod
    def output_columns(self, scenario, states, member: int | None = 0) -> dict[str, np.ndarray]:
        """The output columns of one member (``member=None``: the error columns of all
        members, shape (members, n_out); shared columns stay (n_out,))."""
