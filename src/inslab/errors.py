"""The 13 error factors of the laboratory manual (docs/specification.md §5).

Each factor is a config key of ``[errors]`` with a fixed number of components and a physical
dimension. Values inside are SI (rad, rad/s, m/s, m/s^2, dimensionless); the config layer
converts from the engineering units people write ("arcmin", "deg/h", "ug", "ppm").
Platform axes are x, y, z; computer (trihedron) axes are xi, eta. Every error is
computed - true. The models (``docs/model.md`` has the derivation of each):

==  =====================  ====  =========  ============================================
#   key                    n     SI unit    model
==  =====================  ====  =========  ============================================
1   tilt                   2     rad        alpha_x(0), alpha_y(0) of the platform
2   azimuth                1     rad        alpha_z(0) of the platform
2   track_input            1     rad        error of chi(0) given to the computer
3   velocity               2     m/s        dV_xi(0), dV_eta(0) of the computer
4   position               2     rad        dphi(0), dlambda(0): u~(0) from wrong phi, lambda
5   gyro_drift[0:2]        2     rad/s      constant drift of the x, y gyros
6   gyro_drift[2]          1     rad/s      constant drift of the azimuth (z) channel
7   accel_bias             2     m/s^2      added to the x, y accelerometer outputs
8   integrator1_offset     2     m/s^2      constant at the input of the velocity integrators
9   integrator2_offset     2     rad/s      constant at the input of the Poisson integrators
10  accel_scale            2     -          accelerometer output scaled by (1 + k)
11  integrator1_gain       2     -          velocity increment scaled by (1 + k)
12  integrator2_gain       2     -          rates omega'_xi, omega'_eta into the Poisson
                                            integration scaled by (1 + k)
13  correction_gain        3     -          platform torquing command omega~ scaled by (1 + k)
==  =====================  ====  =========  ============================================
"""
from __future__ import annotations

from dataclasses import dataclass, fields
from typing import NamedTuple

import numpy as np


class FactorInfo(NamedTuple):
    key: str
    size: int
    dimension: str  # "angle", "angular_rate", "speed", "acceleration", "ratio", "angle_or_length"
    si_unit: str
    display_unit: str
    manual_number: str
    title: str


#: the factor registry: config key -> description; order fixes the packed layout
FACTORS: dict[str, FactorInfo] = {
    f.key: f
    for f in [
        FactorInfo("tilt", 2, "angle", "rad", "arcmin", "1", "initial levelling errors alpha_x(0), alpha_y(0)"),
        FactorInfo("azimuth", 1, "angle", "rad", "arcmin", "2", "initial azimuth alignment error alpha_z(0)"),
        FactorInfo("track_input", 1, "angle", "rad", "arcmin", "2", "error of the initial track angle given to the computer"),
        FactorInfo("velocity", 2, "speed", "m/s", "m/s", "3", "initial velocity errors dV_xi(0), dV_eta(0)"),
        FactorInfo("position", 2, "angle_or_length", "rad", "arcmin", "4", "initial latitude and longitude errors"),
        FactorInfo("gyro_drift", 3, "angular_rate", "rad/s", "deg/h", "5, 6", "constant gyro drift rates x, y (horizontal), z (azimuth)"),
        FactorInfo("accel_bias", 2, "acceleration", "m/s^2", "ug", "7", "accelerometer zero offsets"),
        FactorInfo("integrator1_offset", 2, "acceleration", "m/s^2", "ug", "8", "zero offsets of the first (velocity) integrators"),
        FactorInfo("integrator2_offset", 2, "angular_rate", "rad/s", "deg/h", "9", "zero offsets of the second (Poisson) integrators"),
        FactorInfo("accel_scale", 2, "ratio", "1", "ppm", "10", "accelerometer scale-factor errors"),
        FactorInfo("integrator1_gain", 2, "ratio", "1", "ppm", "11", "transfer-coefficient errors of the first integrators"),
        FactorInfo("integrator2_gain", 2, "ratio", "1", "ppm", "12", "transfer-coefficient errors of the second integrators"),
        FactorInfo("correction_gain", 3, "ratio", "1", "ppm", "13", "transfer-coefficient errors of the correction loop x, y, z"),
    ]
}

#: offset of each factor in the packed error vector
FACTOR_OFFSET: dict[str, int] = {}
_o = 0
for _k, _f in FACTORS.items():
    FACTOR_OFFSET[_k] = _o
    _o += _f.size
#: length of the packed error vector
N_ERROR_PARAMS = _o
del _o, _k, _f


def _zeros(n):
    return tuple([0.0] * n)


@dataclass(frozen=True)
class ErrorFactors:
    """Constant error factors, SI units. All zero by default (the ideal instrument).

    Attributes (units in brackets): tilt [rad] (2), azimuth [rad], track_input [rad],
    velocity [m/s] (2), position [rad] (2: dphi, dlambda), gyro_drift [rad/s] (3: x, y, z),
    accel_bias [m/s^2] (2), integrator1_offset [m/s^2] (2), integrator2_offset [rad/s] (2),
    accel_scale [-] (2), integrator1_gain [-] (2), integrator2_gain [-] (2),
    correction_gain [-] (3).
    """

    tilt: tuple[float, float] = _zeros(2)
    azimuth: float = 0.0
    track_input: float = 0.0
    velocity: tuple[float, float] = _zeros(2)
    position: tuple[float, float] = _zeros(2)
    gyro_drift: tuple[float, float, float] = _zeros(3)
    accel_bias: tuple[float, float] = _zeros(2)
    integrator1_offset: tuple[float, float] = _zeros(2)
    integrator2_offset: tuple[float, float] = _zeros(2)
    accel_scale: tuple[float, float] = _zeros(2)
    integrator1_gain: tuple[float, float] = _zeros(2)
    integrator2_gain: tuple[float, float] = _zeros(2)
    correction_gain: tuple[float, float, float] = _zeros(3)

    def __post_init__(self):
        for f in fields(self):
            info = FACTORS[f.name]
            v = getattr(self, f.name)
            arr = np.atleast_1d(np.asarray(v, dtype=float))
            if arr.shape != (info.size,):
                raise ValueError(f"errors.{f.name}: expected {info.size} value(s), got {v!r}")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"errors.{f.name}: values must be finite, got {v!r}")
            object.__setattr__(self, f.name, float(arr[0]) if info.size == 1 else tuple(map(float, arr)))

    def packed(self) -> np.ndarray:
        """The factors as one float64 vector in :data:`FACTORS` order [SI]."""
        out = np.empty(N_ERROR_PARAMS)
        for key, info in FACTORS.items():
            o = FACTOR_OFFSET[key]
            out[o:o + info.size] = np.atleast_1d(getattr(self, key))
        return out

    @classmethod
    def from_packed(cls, vec) -> "ErrorFactors":
        vec = np.asarray(vec, dtype=float)
        kw = {}
        for key, info in FACTORS.items():
            o = FACTOR_OFFSET[key]
            kw[key] = vec[o] if info.size == 1 else tuple(vec[o:o + info.size])
        return cls(**kw)

    def with_component(self, key: str, index: int | None, value: float) -> "ErrorFactors":
        """A copy with one component (``index``, or the scalar when None) replaced [SI]."""
        vec = self.packed()
        vec[flat_index(key, index)] = value
        return ErrorFactors.from_packed(vec)

    def nonzero(self) -> list[str]:
        """Keys of the factors that are not all zero."""
        return [k for k in FACTORS if np.any(np.atleast_1d(getattr(self, k)) != 0.0)]


def flat_index(key: str, index: int | None) -> int:
    """Position of ``key[index]`` in the packed vector (``index`` None for scalars)."""
    if key not in FACTORS:
        raise KeyError(key)
    info = FACTORS[key]
    if index is None:
        if info.size != 1:
            raise IndexError(f"errors.{key} has {info.size} components: give an index")
        index = 0
    if not 0 <= index < info.size:
        raise IndexError(f"errors.{key}[{index}]: index must be 0..{info.size - 1}")
    return FACTOR_OFFSET[key] + index
