"""Helpers shared by the studies: scenarios, the 13 factors at their typical magnitudes,
derived error figures, number formatting in two languages, figures, optional modules."""
from __future__ import annotations

import importlib
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from inslab.earth import EARTH_RATE, STANDARD_GRAVITY
from inslab import lang as L
from inslab.errors import FACTORS, ErrorFactors
from inslab.scenario import ComputerModel, EarthSettings, Leg, Motion, RunSettings, Scenario, StartPoint

ARCMIN = math.radians(1.0 / 60.0)
DEG = math.radians(1.0)
DEG_H = math.radians(1.0) / 3600.0
UG = 1e-6 * STANDARD_GRAVITY
PPM = 1e-6
HOUR = 3600.0
U = EARTH_RATE
RAD2ARCMIN = 1.0 / ARCMIN


# -- scenarios -----------------------------------------------------------------------------
def run_settings(hours: float, step: float, out: float, integrator: str) -> RunSettings:
    return RunSettings(duration=hours * HOUR, step=step, output_interval=out, integrator=integrator)


def parked(lat_deg: float = 55.75, lon_deg: float = 37.62, track_deg: float = 0.0, *, hours: float = 1.0,
           step: float = 0.1, out: float = 10.0, integrator: str = "rectangle", alt: float = 0.0,
           errors: ErrorFactors | None = None, model: ComputerModel | None = None,
           earth: EarthSettings | None = None) -> Scenario:
    """Parked at (lat, lon), the trihedron's xi at ``track_deg`` from north."""
    return Scenario(run=run_settings(hours, step, out, integrator), earth=earth or EarthSettings(),
                    start=StartPoint(math.radians(lat_deg), math.radians(lon_deg), math.radians(track_deg), alt),
                    motion=Motion("parked"), errors=errors or ErrorFactors(), model=model or ComputerModel())


def cruise(lat_deg: float, lon_deg: float, track_deg: float, speed: float, **kw) -> Scenario:
    """Cruise along the orthodrome from (lat, lon) at initial track ``track_deg``."""
    sc = parked(lat_deg, lon_deg, track_deg, **kw)
    return sc.replace(motion=Motion("cruise", speed=speed))


def turns_legs(hours: float, speed: float = 250.0) -> tuple:
    """A zig-zag: 30 min straight, a 90 deg right turn in 5 min, 30 min straight, a 90 deg
    left turn in 5 min, ... with a speed change 250 -> 200 -> 250 m/s on the turns; level."""
    legs = []
    t = 0.0
    total = hours * HOUR
    k = 0
    while t < total:
        sign = 1.0 if k % 2 == 0 else -1.0
        legs.append(Leg(1800.0))
        legs.append(Leg(300.0, turn=sign * math.radians(90.0), speed=(speed - 50.0) if k % 2 == 0 else speed))
        t += 2100.0
        k += 1
    return tuple(legs)


def cruise_with_turns(hours: float, *, speed: float = 250.0, step: float = 1.0, out: float = 60.0,
                      integrator: str = "rk4", lat_deg: float = 55.75, lon_deg: float = 37.62,
                      track_deg: float = 45.0, alt: float = 10000.0) -> Scenario:
    """Level flight at 10 km from Moscow, track 45 deg, speed 250 m/s with zig-zag turns
    (:func:`turns_legs`): the scale-factor and gain errors need accelerations and rates."""
    return Scenario(run=run_settings(hours, step, out, integrator),
                    start=StartPoint(math.radians(lat_deg), math.radians(lon_deg), math.radians(track_deg), alt),
                    motion=Motion("legs", legs=turns_legs(hours, speed), initial_speed=speed))


def with_duration(sc: Scenario, seconds: float) -> Scenario:
    return sc.replace(run=replace(sc.run, duration=float(seconds)))


def describe(sc: Scenario) -> tuple[str, str]:
    """A one-line description of a scenario (en, ru)."""
    st = sc.start
    lat, lon, trk = math.degrees(st.latitude), math.degrees(st.longitude), math.degrees(st.track)
    m = sc.motion
    dur = sc.run.duration
    hours = "?" if dur is None else f"{dur / HOUR:g}"
    kinds_en = {"parked": "parked", "cruise": f"cruise at {m.speed:g} m/s along the orthodrome",
                "route": f"route at {m.speed:g} m/s", "legs": f"legs motion ({len(m.legs)} legs, "
                f"initial speed {m.initial_speed:g} m/s)",
                "flight": f"flight profile (take-off, climb, cruise at {m.cruise_speed:g} m/s and "
                f"{m.cruise_altitude:g} m, descent, landing)", "track": f"recorded track ({len(m.points)} points)"}
    kinds_ru = {"parked": "стоянка", "cruise": f"полёт по ортодромии со скоростью {m.speed:g} м/с",
                "route": f"маршрут со скоростью {m.speed:g} м/с", "legs": f"участки движения ({len(m.legs)}, "
                f"начальная скорость {m.initial_speed:g} м/с)",
                "flight": f"профиль полёта (взлёт, набор высоты, крейсерский полёт со скоростью {m.cruise_speed:g} м/с "
                f"на высоте {m.cruise_altitude:g} м, снижение, посадка)",
                "track": f"записанная траектория ({len(m.points)} точек)"}
    en = (f"{kinds_en[m.kind]}, start {lat:.2f}°, {lon:.2f}°, track {trk:g}°, altitude {st.altitude:g} m, "
          f"Earth {sc.earth.model}, {hours} h, step {sc.run.step:g} s ({sc.run.integrator})")
    ru = (f"{kinds_ru[m.kind]}, начальная точка {lat:.2f}°, {lon:.2f}°, путевой угол {trk:g}°, высота "
          f"{st.altitude:g} м, Земля {sc.earth.model}, {hours} ч, шаг {sc.run.step:g} с (метод "
          f"{L.cell(sc.run.integrator, 'ru')})")
    return en, ru


# -- the 13 factors at their typical magnitudes (task 1) -----------------------------------
@dataclass(frozen=True)
class ManualFactor:
    """One factor of the manual's list with its typical magnitude."""

    number: str               # manual number ("1", "2", "2b", ...)
    key: str                  # errors.FACTORS key
    components: tuple         # indices set (None for scalars)
    value_si: float           # typical magnitude [SI]
    text: str                 # the magnitude as written
    title_en: str
    title_ru: str
    needs_motion: bool = False

    def errors(self, scale: float = 1.0) -> ErrorFactors:
        e = ErrorFactors()
        for i in self.components:
            e = e.with_component(self.key, i, self.value_si * scale)
        return e

    def text_in(self, lang: str) -> str:
        """The magnitude as written, its unit in the language ("0.1 m/s" -> "0.1 м/с")."""
        value, _, u = self.text.partition(" ")
        return f"{value} {L.unit(u, lang)}" if u else self.text

    @property
    def label(self) -> str:
        return f"{self.number}. {self.key}" + ("" if self.components == (None,) else
                                               "[" + ",".join(str(i) for i in self.components) + "]")


MANUAL_FACTORS: tuple[ManualFactor, ...] = (
    ManualFactor("1", "tilt", (0, 1), ARCMIN, "1′", "initial levelling errors α_x(0), α_y(0)",
                 "погрешности начального горизонтирования α_x(0), α_y(0)"),
    ManualFactor("2", "azimuth", (None,), 5 * ARCMIN, "5′", "initial azimuth alignment error α_z(0)",
                 "погрешность начальной выставки в азимуте α_z(0)"),
    ManualFactor("2b", "track_input", (None,), 5 * ARCMIN, "5′", "error of the initial track angle given to the computer",
                 "погрешность ввода начального путевого угла"),
    ManualFactor("3", "velocity", (0, 1), 0.1, "0.1 m/s", "initial velocity errors δV_ξ(0), δV_η(0)",
                 "погрешности начальной выставки скоростей δV_ξ(0), δV_η(0)"),
    ManualFactor("4", "position", (0, 1), ARCMIN, "1′", "initial latitude and longitude errors",
                 "погрешности начальной выставки широты и долготы"),
    ManualFactor("5", "gyro_drift", (0, 1), 0.01 * DEG_H, "0.01 °/h", "drift of the horizontal-channel gyros",
                 "дрейф гироскопов горизонтальных каналов"),
    ManualFactor("6", "gyro_drift", (2,), 0.05 * DEG_H, "0.05 °/h", "drift of the azimuth-channel gyro",
                 "дрейф гироскопа азимутального канала"),
    ManualFactor("7", "accel_bias", (0, 1), 1e-4 * STANDARD_GRAVITY, "1e-4 g", "accelerometer zero offsets",
                 "смещения нуля акселерометров"),
    ManualFactor("8", "integrator1_offset", (0, 1), 1e-4 * STANDARD_GRAVITY, "1e-4 g",
                 "zero offsets of the first integrators", "смещения нулей первых интеграторов"),
    ManualFactor("9", "integrator2_offset", (0, 1), 0.01 * DEG_H, "0.01 °/h",
                 "zero offsets of the second integrators", "смещения нулей вторых интеграторов"),
    ManualFactor("10", "accel_scale", (0, 1), 100 * PPM, "100 ppm", "accelerometer scale-factor instability",
                 "нестабильность масштабного коэффициента акселерометров", True),
    ManualFactor("11", "integrator1_gain", (0, 1), 100 * PPM, "100 ppm",
                 "transfer-coefficient instability of the first integrators",
                 "нестабильность коэффициента передачи первых интеграторов", True),
    ManualFactor("12", "integrator2_gain", (0, 1), 100 * PPM, "100 ppm",
                 "transfer-coefficient instability of the second integrators",
                 "нестабильность коэффициента передачи вторых интеграторов", True),
    ManualFactor("13", "correction_gain", (0, 1, 2), 100 * PPM, "100 ppm",
                 "transfer-coefficient instability of the correction loop",
                 "нестабильность коэффициента передачи контура коррекции", True),
)


def typical_value(key: str) -> float:
    """The typical magnitude [SI] of a factor key (the task-1 values)."""
    for f in MANUAL_FACTORS:
        if f.key == key:
            return f.value_si
    raise KeyError(key)


def component_keys() -> list[tuple[str, int | None]]:
    """Every factor component as (key, index) in the packed order (index None for scalars)."""
    out = []
    for key, info in FACTORS.items():
        if info.size == 1:
            out.append((key, None))
        else:
            out.extend((key, i) for i in range(info.size))
    return out


def component_name(key: str, index: int | None) -> str:
    return key if index is None else f"{key}[{index}]"


def component_typical(key: str, index: int | None) -> float:
    """Typical magnitude of one component [SI] (gyro_drift[2] is the azimuth drift)."""
    if key == "gyro_drift" and index == 2:
        return 0.05 * DEG_H
    return typical_value(key)


# -- derived error figures ------------------------------------------------------------------
def radial_m(cols) -> np.ndarray:
    """Horizontal position error |(δN, δE)| [m]."""
    return np.hypot(cols["err_north_m"], cols["err_east_m"])


def speed_err_mps(cols) -> np.ndarray:
    """Horizontal ground-velocity error |(δv_N, δv_E)| [m/s]."""
    return np.hypot(cols["err_vn_mps"], cols["err_ve_mps"])


def heading_err_arcmin(cols) -> np.ndarray:
    """Heading error of the system [arcmin]: the computed track error plus the platform
    azimuth angle, δχ + α_z (the platform's x axis is α_z to the left of the true ξ while
    the computer takes it along its ξ of track χ~)."""
    return np.asarray(cols["err_track_arcmin"]) + np.asarray(cols["alpha_z_arcmin"])


def tilt_arcmin(cols) -> np.ndarray:
    """max(|α_x|, |α_y|) [arcmin]."""
    return np.maximum(np.abs(cols["alpha_x_arcmin"]), np.abs(cols["alpha_y_arcmin"]))


def at_time(t, y, t0) -> float:
    """y at time t0 (linear interpolation; NaN outside the record)."""
    t = np.asarray(t)
    if t0 < t[0] - 1e-9 or t0 > t[-1] + 1e-9:
        return float("nan")
    return float(np.interp(t0, t, y))


# -- text ----------------------------------------------------------------------------------
def num(x, digits: int = 3, lang: str = "en") -> str:
    """A number with ``digits`` significant digits, no exponent for ordinary sizes;
    decimal comma in Russian."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—"
    x = float(x)
    if x == 0:
        s = "0"
    else:
        mag = math.floor(math.log10(abs(x)))
        if -4 <= mag < 6:
            dec = max(digits - 1 - mag, 0)
            s = f"{x:.{dec}f}"
        else:
            s = f"{x:.{digits - 1}e}"
    return s.replace(".", ",") if lang == "ru" else s


def en(x, digits: int = 3) -> str:
    return num(x, digits, "en")


def ru(x, digits: int = 3) -> str:
    return num(x, digits, "ru")


def pct(x, lang: str = "en", digits: int = 3) -> str:
    return num(100.0 * x, digits, lang) + (" %" if lang == "ru" else "%")


# -- figures -------------------------------------------------------------------------------
def plt():
    from inslab.plot import _plt

    p = _plt()
    p.rcParams.update({"font.family": "DejaVu Sans", "axes.titlesize": 10, "axes.labelsize": 9,
                       "xtick.labelsize": 8, "ytick.labelsize": 8, "legend.fontsize": 8})
    return p


def save(fig, outdir: Path, name: str) -> Path:
    """Save a figure as ``outdir/name`` (PNG, atomically) and close it."""
    from inslab.io import save_figure

    path = Path(outdir) / name
    save_figure(fig, path, dpi=110)
    plt().close(fig)
    return path


def wrap(text: str, width: int = 48) -> str:
    """Wrap a figure title onto several lines."""
    import textwrap

    return "\n".join(textwrap.wrap(text, width)) or text


def hours_axis(t_s) -> np.ndarray:
    return np.asarray(t_s) / HOUR


# -- optional modules written by colleagues -------------------------------------------------
def optional(module: str, attr: str | None = None):
    """``(object, None)`` when ``module`` (and ``attr``) can be imported, else ``(None, reason)``."""
    try:
        mod = importlib.import_module(module)
    except Exception as exc:  # a missing or broken module: the study says which
        return None, f"{module}: {type(exc).__name__}: {exc}"
    if attr is None:
        return mod, None
    obj = getattr(mod, attr, None)
    if obj is None:
        return None, f"{module} has no {attr}"
    return obj, None
