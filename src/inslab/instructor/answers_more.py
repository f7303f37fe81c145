"""The computations of the reported quantities of tasks 3, 7, 8 and 9 (the registry is
:data:`inslab.instructor.answers.QUANTITIES`).

- Task 3 (non-sphericity): |δr| after 1 h of a flight east along the orthodrome at the
  variant's speed from its latitude, no instrument errors, the computer's Earth a sphere of
  the mean radius R1 = (2a + b)/3 while the vehicle moves on the ellipsoid.
- Task 7 (the I-21 geographic system): the azimuth command of the geographic trihedron,
  U sin φ + V_E tg φ / (N + h), flying east at the variant's speed (the term that grows without
  bound near the pole, the reason for the orthodromic platform).
- Tasks 8-9 (refined error equations): 6 h parked at the variant's latitude with a large
  azimuth error ψ = multiplier × 1°; the largest horizontal distance between the direct model's
  position error and that of the linear error equations (task 8: what linearisation neglects,
  quadratic in ψ), and of the refined (second-order) equations (task 9: what is left after the
  refinement).
"""
from __future__ import annotations

import functools
import math
import numpy as np

from inslab.earth import EARTH_RATE
from inslab.instructor.variants import LONGITUDE_DEG
from inslab.mechanization.common import true_earth
from inslab.studies import _common as C

#: the azimuth error of tasks 8-9 per unit of the variant's multiplier [rad]
REFINED_AZIMUTH_PER_MULT = math.radians(1.0)
#: duration of the tasks 8-9 run [s]
REFINED_HOURS = 6.0


@functools.lru_cache(maxsize=64)
def _sphere_run(lat_deg: float, speed: float) -> float:
    from inslab.scenario import ComputerModel, Motion
    from inslab.simulation import simulate

    sc = C.parked(lat_deg, LONGITUDE_DEG, 90.0, hours=1.0, step=1.0, out=60.0, integrator="rk4")
    r_mean = true_earth(sc).mean_radius
    sc = sc.replace(motion=Motion("cruise", speed=speed), model=ComputerModel(earth="sphere", sphere_radius=r_mean))
    r = simulate(sc)
    return C.at_time(r.t_s, C.radial_m(r.columns), C.HOUR)


def sphere_error_1h(v) -> float:
    """|δr| at 1 h [m] flying east at the variant's speed with a spherical computer Earth (R1)."""
    return _sphere_run(v.latitude_deg, v.speed_mps)


def i21_azimuth_rate(v) -> float:
    """U sin φ + V tg φ / N [rad/s]: the geographic trihedron's azimuth command flying east at
    the variant's speed, N the prime-vertical radius of the true Earth at the latitude (h = 0)."""
    ell = true_earth(C.parked(v.latitude_deg, LONGITUDE_DEG))
    n = float(ell.prime_vertical_radius(v.latitude))
    return EARTH_RATE * math.sin(v.latitude) + v.speed_mps * math.tan(v.latitude) / n


def refined_azimuth(v) -> float:
    """The azimuth error of tasks 8-9 [rad]: multiplier × 1°."""
    return abs(v.multiplier) * REFINED_AZIMUTH_PER_MULT


def refined_scenario(v):
    """6 h parked at the variant's latitude (rk4, 1 s, output every minute) with only the azimuth
    error :func:`refined_azimuth`."""
    from inslab.errors import ErrorFactors

    sc = C.parked(v.latitude_deg, LONGITUDE_DEG, 0.0, hours=REFINED_HOURS, step=1.0, out=60.0, integrator="rk4")
    return sc.replace(errors=ErrorFactors(azimuth=refined_azimuth(v)))


@functools.lru_cache(maxsize=64)
def _refined_gaps(lat_deg: float, multiplier: float) -> tuple[float, float]:
    from types import SimpleNamespace

    from inslab.errormodel.models import solve_linear
    from inslab.errormodel.refined import solve_refined
    from inslab.simulation import simulate

    sc = refined_scenario(SimpleNamespace(latitude_deg=lat_deg, multiplier=multiplier))
    d = simulate(sc)
    dn, de = np.asarray(d["err_north_m"]), np.asarray(d["err_east_m"])
    out = []
    for cols in (solve_linear(sc).columns, solve_refined(sc, order=2).columns):
        n, e = np.asarray(cols["err_north_m"]), np.asarray(cols["err_east_m"])  # at the run's output times
        out.append(float(np.max(np.hypot(n - dn, e - de))))
    return out[0], out[1]


def linear_gap(v) -> float:
    """max over 6 h of |(δN, δE)_direct − (δN, δE)_linear| [m] (task 8)."""
    return _refined_gaps(v.latitude_deg, abs(v.multiplier))[0]


def refined_gap(v) -> float:
    """max over 6 h of |(δN, δE)_direct − (δN, δE)_refined| [m] (task 9, order 2)."""
    return _refined_gaps(v.latitude_deg, abs(v.multiplier))[1]


__all__ = ["i21_azimuth_rate", "linear_gap", "refined_azimuth", "refined_gap", "refined_scenario",
           "sphere_error_1h"]
