"""The ``[aiding]`` table: what corrects the INS in service, validated (docs/aiding.md, docs/config.md).

A pydantic model of the raw, unit-bearing table (:class:`AidingIn`) and a builder
(:func:`build_aiding`) returning :class:`AidingSettings`, a frozen dataclass in SI units.
Every mistake is a :class:`inslab.config.ConfigError` naming the key (``aiding.doppler.sigma``)
and what is expected (exit code 2 on the command line).

Keys::

    [aiding]
    feedback = "closed_loop"      # closed_loop | open_loop (FEEDBACK_MODES)
    estimate = ["gyro_drift", "accel_bias"]   # factors the filter estimates (keys of [errors])
    seed = 1                      # the measurement-noise seed (default: noise.seed)
    [aiding.prior]                # 1-sigma of the filter's prior, per factor key (like a sigma file)
    tilt = "1 arcmin"
    [aiding.position_fix]         # radio / visual / satellite fixes
    interval = "10 min"
    sigma = "100 m"
    start = "10 min"
    outages = [["2 h", "3 h"]]
    [aiding.doppler]              # ground velocity (also start, outages)
    interval = "1 s"
    sigma = "0.1 m/s"
    scale_sigma = "1000 ppm"
    [aiding.zupt]                 # zero velocity while parked
    interval = "10 s"
    sigma = "0.01 m/s"

Every interval and start must be a whole multiple of the run's output interval (the filter's grid).

Neither linear error model has a vertical channel (the altitude is the truth's, docs/model.md),
so no altitude aid is needed or accepted.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Optional

from pydantic import BaseModel, ConfigDict, StrictStr, ValidationError

from inslab._exceptions import ConfigError
from inslab.errors import FACTORS, ErrorFactors
from inslab.units import parse_quantity

#: ``aiding.feedback`` names -> whether the estimates are fed back after each update
FEEDBACK_MODES: dict[str, bool] = {"closed_loop": True, "open_loop": False}
#: the measurement tables of ``[aiding]`` (names of :data:`inslab.aiding.measurements.KINDS`)
MEASUREMENT_KEYS = ("position_fix", "doppler", "zupt")
#: the factors estimated when ``aiding.estimate`` is not given
DEFAULT_ESTIMATE = ("gyro_drift", "accel_bias")
#: a spawn-key tag of the measurement noise: member i uses SeedSequence(seed, spawn_key=(i, TAG))
AIDING_SPAWN_TAG = 0x61696421  # "aid!"


class _In(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, protected_namespaces=())


class _FixIn(_In):
    interval: Any = None
    sigma: Any = None
    start: Any = None
    outages: Any = None


class _DopplerIn(_In):
    interval: Any = None
    sigma: Any = None
    scale_sigma: Any = None
    start: Any = None
    outages: Any = None


class _ZuptIn(_In):
    interval: Any = None
    sigma: Any = None
    start: Any = None
    outages: Any = None


class AidingIn(_In):
    """The raw ``[aiding]`` table (quantities as written)."""

    feedback: Optional[StrictStr] = None
    estimate: Optional[list[StrictStr]] = None
    seed: Optional[int] = None
    prior: Optional[dict[str, Any]] = None
    position_fix: Optional[_FixIn] = None
    doppler: Optional[_DopplerIn] = None
    zupt: Optional[_ZuptIn] = None


@dataclass(frozen=True)
class Schedule:
    """One measurement stream: every ``interval`` [s] from ``start`` [s], except inside the
    ``outages`` ((t0, t1) [s], t0 <= t < t1); ``sigma`` the 1-sigma of each component [SI]."""

    interval: float
    sigma: float
    start: float = 0.0
    outages: tuple = ()

    def active(self, t) -> "Any":
        """True where a measurement is taken at times ``t`` [s] (an array, whole multiples of
        the interval from the start, 1e-6 relative tolerance)."""
        import numpy as np

        t = np.asarray(t, dtype=float)
        k = (t - self.start) / self.interval
        on = (t >= self.start - 1e-9 * self.interval) & (np.abs(k - np.round(k)) < 1e-6)
        for t0, t1 in self.outages:
            on &= ~((t >= t0) & (t < t1))
        return on


@dataclass(frozen=True)
class DopplerSchedule(Schedule):
    """A Doppler ground-velocity meter: ``scale_sigma`` the 1-sigma of its scale error k
    (it reads v (1 + k) + noise) [-]; the filter estimates k when it is not zero."""

    scale_sigma: float = 0.0


@dataclass(frozen=True)
class AidingSettings:
    """``[aiding]`` in SI units (docs/aiding.md).

    feedback: a key of :data:`FEEDBACK_MODES`; estimate: factor keys the filter carries as
    states; prior: the filter's prior 1-sigma of the factors [SI, packed layout of
    :mod:`inslab.errors`]; seed: the measurement-noise seed (None: the scenario's noise seed);
    position_fix, doppler, zupt: the streams (None: not used).
    """

    feedback: str = "closed_loop"
    estimate: tuple = DEFAULT_ESTIMATE
    prior: ErrorFactors = field(default_factory=ErrorFactors)
    seed: int | None = None
    position_fix: Schedule | None = None
    doppler: DopplerSchedule | None = None
    zupt: Schedule | None = None

    @property
    def closed_loop(self) -> bool:
        return FEEDBACK_MODES[self.feedback]

    def streams(self) -> dict:
        """The active measurement streams by name (:data:`MEASUREMENT_KEYS` order)."""
        return {k: getattr(self, k) for k in MEASUREMENT_KEYS if getattr(self, k) is not None}


def _positive(value, dimension: str, key: str, *, allow_zero: bool = False) -> float:
    x = parse_quantity(value, dimension, key)
    if not math.isfinite(x):
        raise ConfigError(key, value, f"a finite {dimension.replace('_', ' ')}")
    if x < 0 or (x == 0 and not allow_zero):
        raise ConfigError(key, value, f"a {'non-negative' if allow_zero else 'positive'} "
                                      f"{dimension.replace('_', ' ')}", got="a negative value" if x < 0 else "zero")
    return x


def _outages(raw, key: str) -> tuple:
    if raw is None:
        return ()
    if not isinstance(raw, (list, tuple)):
        raise ConfigError(key, raw, 'a list of [start, end] time pairs, e.g. [["2 h", "3 h"]]')
    out = []
    for i, pair in enumerate(raw):
        if not isinstance(pair, (list, tuple)) or len(pair) != 2:
            raise ConfigError(f"{key}[{i}]", pair, 'a [start, end] pair of times, e.g. ["2 h", "3 h"]')
        t0 = _positive(pair[0], "time", f"{key}[{i}][0]", allow_zero=True)
        t1 = _positive(pair[1], "time", f"{key}[{i}][1]", allow_zero=True)
        if t1 <= t0:
            raise ConfigError(f"{key}[{i}]", pair, "an end after the start")
        out.append((t0, t1))
    return tuple(out)


def _schedule(raw, key: str, speed: bool):
    if raw.interval is None:
        raise ConfigError(f"{key}.interval", expected="a time", message=f'missing required key "{key}.interval"')
    if raw.sigma is None:
        raise ConfigError(f"{key}.sigma", expected="a value", message=f'missing required key "{key}.sigma"')
    kw = dict(interval=_positive(raw.interval, "time", f"{key}.interval"),
              sigma=_positive(raw.sigma, "speed" if speed else "length", f"{key}.sigma"))
    if getattr(raw, "start", None) is not None:
        kw["start"] = _positive(raw.start, "time", f"{key}.start", allow_zero=True)
    if getattr(raw, "outages", None) is not None:
        kw["outages"] = _outages(raw.outages, f"{key}.outages")
    return kw


def _prior(raw: dict | None) -> ErrorFactors:
    if raw is None:
        return ErrorFactors()
    kw = {}
    for key, value in raw.items():
        dotted = f"aiding.prior.{key}"
        if key not in FACTORS:
            raise ConfigError(dotted, value, "a factor key of [errors]",
                              message=f'unknown key "{dotted}"; valid keys: ' + ", ".join(FACTORS))
        info = FACTORS[key]
        dim = "angle" if info.dimension == "angle_or_length" else info.dimension
        vals = list(value) if isinstance(value, (list, tuple)) else [value] * info.size
        if len(vals) != info.size:
            raise ConfigError(dotted, value, f"one value for every component or a list of exactly {info.size}",
                              got=f"{len(vals)} values")
        xs = []
        for i, v in enumerate(vals):
            k = dotted if not isinstance(value, (list, tuple)) else f"{dotted}[{i}]"
            xs.append(_positive(v, dim, k, allow_zero=True))
        kw[key] = xs[0] if info.size == 1 else tuple(xs)
    return ErrorFactors(**kw)


def build_aiding(raw, output_interval: float | None = None) -> AidingSettings:
    """``[aiding]`` (a dict as read from TOML, or an :class:`AidingIn`) -> :class:`AidingSettings`
    (SI); :class:`ConfigError` naming the key on any mistake. ``output_interval`` [s]: the run's
    (the filter's grid): every interval and start must be a whole multiple of it."""
    out = _build(raw)
    if output_interval is not None:
        for name, sched in out.streams().items():
            for what in ("interval", "start"):
                x = getattr(sched, what)
                k = x / output_interval
                if abs(k - round(k)) > 1e-9 * max(1.0, k):
                    raise ConfigError(f"aiding.{name}.{what}", f"{x:g} s", f"a whole multiple of the run's "
                                      f"output interval ({output_interval:g} s): the filter runs on the output grid")
    return out


def _build(raw) -> AidingSettings:
    if not isinstance(raw, AidingIn):
        if not isinstance(raw, dict):
            raise ConfigError("aiding", raw, "a table (a TOML section or an inline { ... } table)")
        try:
            raw = AidingIn.model_validate(raw)
        except ValidationError as exc:
            err = exc.errors()[0]
            key = "aiding." + ".".join(str(p) for p in err["loc"])
            if err["type"] == "extra_forbidden":
                parent = key.rsplit(".", 1)[0]
                raise ConfigError(key, err.get("input"), "a known key", message=(
                    f'unknown key "{key}"; valid keys of {parent}: ' + ", ".join(_fields_of(parent)))) from None
            what = _expected(err["type"])
            if key.startswith("aiding.estimate"):
                what = 'a list of factor keys of [errors], e.g. ["gyro_drift", "accel_bias"]'
            raise ConfigError(key, err.get("input"), what) from None
    kw: dict[str, Any] = {}
    if raw.feedback is not None:
        name = raw.feedback.strip().lower()
        if name not in FEEDBACK_MODES:
            raise ConfigError("aiding.feedback", raw.feedback, "one of " + ", ".join(f'"{m}"' for m in FEEDBACK_MODES))
        kw["feedback"] = name
    if raw.estimate is not None:
        for i, k in enumerate(raw.estimate):
            if k not in FACTORS:
                raise ConfigError(f"aiding.estimate[{i}]", k, "a factor key of [errors]: " + ", ".join(FACTORS))
        if len(set(raw.estimate)) != len(raw.estimate):
            raise ConfigError("aiding.estimate", raw.estimate, "each factor key once")
        kw["estimate"] = tuple(raw.estimate)
    if raw.seed is not None:
        if raw.seed < 0:
            raise ConfigError("aiding.seed", raw.seed, "a non-negative integer", got="a negative integer")
        kw["seed"] = raw.seed
    kw["prior"] = _prior(raw.prior)
    if raw.position_fix is not None:
        kw["position_fix"] = Schedule(**_schedule(raw.position_fix, "aiding.position_fix", False))
    if raw.doppler is not None:
        d = _schedule(raw.doppler, "aiding.doppler", True)
        if raw.doppler.scale_sigma is not None:
            d["scale_sigma"] = _positive(raw.doppler.scale_sigma, "ratio", "aiding.doppler.scale_sigma",
                                         allow_zero=True)
        kw["doppler"] = DopplerSchedule(**d)
    if raw.zupt is not None:
        kw["zupt"] = Schedule(**_schedule(raw.zupt, "aiding.zupt", True))
    return AidingSettings(**kw)


def _fields_of(dotted: str) -> list:
    model = AidingIn
    for part in dotted.split(".")[1:]:
        ann = model.model_fields[part].annotation
        model = next(a for a in getattr(ann, "__args__", (ann,)) if isinstance(a, type) and issubclass(a, BaseModel))
    return list(model.model_fields)


def _expected(kind: str) -> str:
    return {"string_type": "a string", "int_type": "an integer", "int_parsing": "an integer",
            "list_type": "a list", "model_type": "a table", "dict_type": "a table",
            "bool_type": "true or false"}.get(kind, "a valid value")



def _si(x: float, unit: str) -> str:
    return f"{x:.17g} {unit}"


def aiding_to_raw(a: AidingSettings) -> dict:
    """An :class:`AidingSettings` back in the ``[aiding]`` table's form (quantities as strings
    in SI units, every digit kept): :func:`build_aiding` of it gives ``a`` again (for writing a
    scenario back to TOML, e.g. the lab's)."""
    from inslab.errors import FACTOR_OFFSET

    si = {"angle": "rad", "angle_or_length": "rad", "angular_rate": "rad/s", "speed": "m/s",
          "acceleration": "m/s^2", "ratio": ""}
    out: dict = {"feedback": a.feedback, "estimate": list(a.estimate)}
    if a.seed is not None:
        out["seed"] = a.seed
    sig = a.prior.packed()
    prior = {}
    for key, info in FACTORS.items():
        v = sig[FACTOR_OFFSET[key]:FACTOR_OFFSET[key] + info.size]
        if any(v):
            u = si[info.dimension]
            vals = [f"{x:.17g}" if not u else _si(float(x), u) for x in v]
            prior[key] = vals[0] if info.size == 1 else vals
    if prior:
        out["prior"] = prior
    for name, s in a.streams().items():
        t = {"interval": _si(s.interval, "s"), "sigma": _si(s.sigma, "m" if name == "position_fix" else "m/s"),
             "start": _si(s.start, "s")}
        if s.outages:
            t["outages"] = [[_si(t0, "s"), _si(t1, "s")] for t0, t1 in s.outages]
        if name == "doppler":
            t["scale_sigma"] = f"{s.scale_sigma:.17g}"
        out[name] = t
    return out
