"""The named preparation (alignment) modes of the 802M sheet as presets of stages.

A mode is a sequence of :class:`Stage` s. A stage is either ``level`` (the horizontal loops
closed, the azimuth free) or ``gyrocompass`` (the levelling loops and the azimuth loop driven by
the east channel's torquing signal). A stage may run with the platform turned by 180 deg in
azimuth (``turned``; the first position of double gyrocompassing) and may be followed by the
turn. A mode with ``double`` set ends with the double-gyrocompassing correction: the azimuth
difference of the two positions gives the east-drift term, half of it is removed
(docs/alignment.md).

:data:`MODES` is the registry; :func:`resolve_mode` applies overrides. The durations add up to
the sheet's preparation times (emergency 1.5 min, accelerated 3 min, normal 10 or 15 min, double
gyrocompassing 25 min).
"""
from __future__ import annotations

from dataclasses import dataclass, fields, replace

import math

#: stage kinds
STAGE_KINDS = ("level", "gyrocompass")
#: models of the platform in alignment mode (``[alignment] model``)
MODELS = ("exact", "small_angle")
#: gyrocompassing needs |latitude| below this [rad] (the azimuth gains grow as 1/cos(phi))
MAX_GYROCOMPASS_LATITUDE = math.radians(89.0)


@dataclass(frozen=True)
class Stage:
    """One stage of an alignment mode (SI).

    name : str; kind : "level" | "gyrocompass"; duration [s];
    level_order : 2 | 3 (a gyrocompass stage always uses 3);
    level_time_constant [s], level_damping [-]: the levelling loops' design;
    azimuth_time_constant [s], azimuth_damping [-]: the azimuth loop's design (gyrocompass);
    turned : the platform (and the computer's reference) is turned by 180 deg in azimuth;
    turn_after : the platform is turned back by 180 deg at the end of the stage.
    """

    name: str
    kind: str
    duration: float
    level_order: int = 2
    level_time_constant: float = 10.0
    level_damping: float = 0.707
    azimuth_time_constant: float = 60.0
    azimuth_damping: float = 0.707
    turned: bool = False
    turn_after: bool = False


#: stage parameters a user may override (name -> physical dimension for the config layer)
STAGE_PARAMETERS = {
    "duration": "time",
    "level_order": "integer",
    "level_time_constant": "time",
    "level_damping": "number",
    "azimuth_time_constant": "time",
    "azimuth_damping": "number",
}


@dataclass(frozen=True)
class Mode:
    """A named alignment mode: its stages and whether it ends with the double-gyrocompassing
    correction."""

    name: str
    title_en: str
    title_ru: str
    stages: tuple
    double: bool = False

    @property
    def duration(self) -> float:
        """Total preparation time [s]."""
        return sum(s.duration for s in self.stages)

    @property
    def aligns_azimuth(self) -> bool:
        return any(s.kind == "gyrocompass" for s in self.stages)


def _mode(name, en, ru, stages, double=False) -> Mode:
    return Mode(name, en, ru, tuple(stages), double)


#: the registry of named modes (docs/alignment.md lists the time constants they achieve)
MODES: dict[str, Mode] = {m.name: m for m in (
    _mode("emergency", "emergency preparation, 1.5 min", "экстренная подготовка (ЭП), 1,5 мин", [
        Stage("level", "level", 90.0, 2, 8.0, 0.707)]),
    _mode("accelerated", "accelerated preparation, 3 min", "ускоренная подготовка (УП), 3 мин", [
        Stage("level", "level", 30.0, 2, 5.0, 0.707),
        Stage("gyrocompass", "gyrocompass", 150.0, 3, 6.0, 0.707, 30.0, 0.707)]),
    _mode("normal_10", "normal preparation, 10 min", "нормальная подготовка (НП 10), 10 мин", [
        Stage("level", "level", 60.0, 2, 8.0, 0.707),
        Stage("gyrocompass", "gyrocompass", 540.0, 3, 10.0, 0.707, 60.0, 0.707)]),
    _mode("normal_15", "normal preparation, 15 min", "нормальная подготовка (НП 15), 15 мин", [
        Stage("level", "level", 60.0, 2, 8.0, 0.707),
        Stage("gyrocompass", "gyrocompass", 840.0, 3, 15.0, 0.707, 90.0, 0.707)]),
    _mode("double_gyrocompassing", "double gyrocompassing, 25 min",
          "двойное гирокомпасирование (ГК), 25 мин", [
        Stage("level", "level", 60.0, 2, 8.0, 0.707, turned=True),
        Stage("gyrocompass_1", "gyrocompass", 660.0, 3, 10.0, 0.707, 60.0, 0.707, turned=True, turn_after=True),
        Stage("level_2", "level", 60.0, 2, 8.0, 0.707),
        Stage("gyrocompass_2", "gyrocompass", 720.0, 3, 10.0, 0.707, 60.0, 0.707)], double=True),
)}


def resolve_mode(name: str, overrides=None) -> Mode:
    """The mode ``name`` of :data:`MODES` with stage parameters overridden.

    ``overrides``: ``{stage_name: {parameter: value}}`` (SI; parameters of
    :data:`STAGE_PARAMETERS`), or the same as a tuple of pairs.
    """
    try:
        mode = MODES[name]
    except KeyError:
        raise ValueError(f"unknown alignment mode {name!r}; expected one of {', '.join(MODES)}") from None
    if not overrides:
        return mode
    ov = {k: dict(v) for k, v in (overrides.items() if isinstance(overrides, dict) else overrides)}
    names = [s.name for s in mode.stages]
    unknown = [k for k in ov if k not in names]
    if unknown:
        raise ValueError(f"mode {name!r} has no stage {unknown[0]!r}; its stages: {', '.join(names)}")
    stages = []
    valid = {f.name for f in fields(Stage)} & set(STAGE_PARAMETERS)
    for s in mode.stages:
        kw = ov.get(s.name, {})
        bad = [k for k in kw if k not in valid]
        if bad:
            raise ValueError(f"stage {s.name!r}: unknown parameter {bad[0]!r}; expected one of "
                             f"{', '.join(STAGE_PARAMETERS)}")
        stages.append(replace(s, **kw))
    return replace(mode, stages=tuple(stages))
