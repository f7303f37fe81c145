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

#: Russian titles of the factors (the laboratory work's names), by key
FACTOR_TITLES_RU: dict[str, str] = {
    "tilt": "погрешности начального горизонтирования α_x(0), α_y(0)",
    "azimuth": "погрешность начальной выставки в азимуте α_z(0)",
    "track_input": "погрешность ввода начального путевого угла в вычислитель",
    "velocity": "погрешности начальной выставки скоростей δV_ξ(0), δV_η(0)",
    "position": "погрешности начальной выставки широты и долготы",
    "gyro_drift": "постоянные скорости дрейфа гироскопов x, y (горизонтальные каналы), z (азимутальный канал)",
    "accel_bias": "смещения нуля акселерометров",
    "integrator1_offset": "смещения нулей первых интеграторов (ускорение → скорость)",
    "integrator2_offset": "смещения нулей вторых интеграторов (угловая скорость → направляющие косинусы)",
    "accel_scale": "нестабильность масштабных коэффициентов акселерометров",
    "integrator1_gain": "нестабильность коэффициентов передачи первых интеграторов",
    "integrator2_gain": "нестабильность коэффициентов передачи вторых интеграторов",
    "correction_gain": "нестабильность коэффициентов передачи контура коррекции x, y, z",
}

#: short names of every component, (English, Russian) by key, one pair per component
FACTOR_COMPONENTS: dict[str, tuple[tuple[str, str], ...]] = {
    "tilt": (("tilt α_x(0)", "наклон α_x(0)"), ("tilt α_y(0)", "наклон α_y(0)")),
    "azimuth": (("azimuth α_z(0)", "азимут α_z(0)"),),
    "track_input": (("track input χ(0)", "ввод путевого угла χ(0)"),),
    "velocity": (("velocity δV_ξ(0)", "скорость δV_ξ(0)"), ("velocity δV_η(0)", "скорость δV_η(0)")),
    "position": (("latitude δφ(0)", "широта δφ(0)"), ("longitude δλ(0)", "долгота δλ(0)")),
    "gyro_drift": (("gyro drift x", "дрейф гироскопа x"), ("gyro drift y", "дрейф гироскопа y"),
                   ("gyro drift z", "дрейф гироскопа z")),
    "accel_bias": (("accelerometer bias x", "смещение нуля акселерометра x"),
                   ("accelerometer bias y", "смещение нуля акселерометра y")),
    "integrator1_offset": (("integrator-1 offset ξ", "смещение нуля 1-го интегратора ξ"),
                           ("integrator-1 offset η", "смещение нуля 1-го интегратора η")),
    "integrator2_offset": (("integrator-2 offset ξ", "смещение нуля 2-го интегратора ξ"),
                           ("integrator-2 offset η", "смещение нуля 2-го интегратора η")),
    "accel_scale": (("accelerometer scale x", "масштабный коэффициент акселерометра x"),
                    ("accelerometer scale y", "масштабный коэффициент акселерометра y")),
    "integrator1_gain": (("integrator-1 gain ξ", "коэффициент передачи 1-го интегратора ξ"),
                         ("integrator-1 gain η", "коэффициент передачи 1-го интегратора η")),
    "integrator2_gain": (("integrator-2 gain ξ", "коэффициент передачи 2-го интегратора ξ"),
                         ("integrator-2 gain η", "коэффициент передачи 2-го интегратора η")),
    "correction_gain": (("correction gain x", "коэффициент передачи контура коррекции x"),
                        ("correction gain y", "коэффициент передачи контура коррекции y"),
                        ("correction gain z", "коэффициент передачи контура коррекции z")),
}


def factor_title(key: str, lang: str = "en") -> str:
    """The title of factor ``key`` in English or Russian."""
    return FACTOR_TITLES_RU[key] if lang == "ru" else FACTORS[key].title


def component_title(key: str, index: int | None, lang: str = "en") -> str:
    """The short name of one component (``index`` None for a scalar factor), en or ru."""
    comps = FACTOR_COMPONENTS[key]
    return comps[0 if index is None else index][1 if lang == "ru" else 0]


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
