"""inslab: simulation and error analysis of a platform INS with an orthodromic trihedron.

Conventions (written once, used everywhere)
-------------------------------------------
- SI units and radians inside; engineering units (deg, arcmin, deg/h, ug, ppm, km) only in
  configs (parsed with pint) and in output column names (``err_lat_arcmin``).
- Frames: Greenwich xi_G (polar axis), eta_G, zeta_G (equator, lambda = 0); the orthodromic
  trihedron xi, eta, zeta (zeta up, xi along the great circle, eta to its left); platform
  axes x, y, z. ``u[i, j]`` (``mat_tg``) is the cosine between trihedron axis i and
  Greenwich axis j (docs/specification.md §2).
- Every error is computed - true; in direct modelling real - ideal.
- Kernels (``inslab._kernels``) see plain float64 arrays; each has a NumPy twin
  (:mod:`inslab.mechanization.numpy_twin`) that the tests compare it with.

Quick use::

    import inslab
    scenario = inslab.load_scenario({"errors": {"accel_bias": ["100 ug", "0 ug"]}})
    result = inslab.simulate(scenario)
    result["err_north_m"][-1]
"""
from __future__ import annotations

__version__ = "0.1.0"

from inslab._kernels import target as _target  # noqa: E402  (before any numba kernel is compiled)

_target.configure()

__all__ = ["load_scenario", "simulate", "Result", "Scenario", "ErrorFactors", "covariance", "__version__"]


def __getattr__(name):  # lazy: `import inslab` stays light
    if name == "load_scenario":
        from inslab.config import load_scenario

        return load_scenario
    if name in ("simulate", "Result"):
        from inslab import simulation

        return getattr(simulation, name)
    if name == "Scenario":
        from inslab.scenario import Scenario

        return Scenario
    if name == "covariance":
        from inslab.errormodel.covariance import covariance

        return covariance
    if name == "ErrorFactors":
        from inslab.errors import ErrorFactors

        return ErrorFactors
    raise AttributeError(f"module 'inslab' has no attribute {name!r}")
