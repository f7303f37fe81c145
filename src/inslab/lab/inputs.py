"""The lab's real inputs (issue 24): a static sensor log and a recorded track, uploaded as text.

Routes (an :class:`fastapi.APIRouter` that :func:`inslab.lab.app.create_app` includes):

=======================  =========================================================================
``POST /api/allan``      a static log (CSV text) -> Allan deviation table, fitted terms with their
                         95 % intervals, the ``[noise]`` snippet (what ``inslab allan`` writes)
``POST /api/track``      a track file's text (CSV, GPX or KML) -> ``motion.waypoints`` for a
                         scenario with ``motion.kind = "track"`` (then ``POST /api/simulate``)
=======================  =========================================================================

Safety: no request names a path on the server. The uploaded text is written to a private
temporary folder under a fixed name and read there by the CLI's own readers
(:func:`inslab.noise.allan_log.read_log`, :func:`inslab.track.io.read_track`), so the rules and
the messages are the CLI's; the temporary path in a message is replaced by the request's field
name (``csv``, ``text``). A scenario's ``motion.file`` is refused by the service
(:func:`inslab.lab.core.load`): the track comes in as waypoints. The body bound of the lab
(``Limits.max_body_bytes``, 413) bounds the text; ``bootstrap`` is bounded so a fit stays short.
"""
from __future__ import annotations

import csv
import math
import tempfile
from pathlib import Path
from typing import Literal, Optional

from fastapi import APIRouter, Request
from pydantic import BaseModel, Field, StrictStr

from inslab.lab import service as S
from inslab.lab.contract import _POST, _RUN, _responses
from inslab.lab.core import _finite_or_none as _num
from inslab.lab.models import _Strict
from inslab.lab.schema import whole

#: the largest bootstrap of a fit in the lab (the CLI allows 5000; a request must stay short)
MAX_BOOTSTRAP = 500
#: the longest text accepted in a field [characters] (the body bound applies first)
MAX_TEXT = 4 * 1024 * 1024
#: the most axis columns of a log (each is one fit of about a second)
MAX_AXES = 6
#: what a reader may raise on text that is not a table (a NUL byte, a lone surrogate, ...)
_UNREADABLE = (UnicodeError, ValueError, OverflowError)
#: file name of an uploaded track, per format (inslab.track.io.READERS picks the reader by it)
TRACK_FORMATS = {"csv": "track.csv", "gpx": "track.gpx", "kml": "track.kml"}


class AllanRequest(_Strict):
    csv: StrictStr = Field(max_length=MAX_TEXT, description="the log as CSV text: a time column and one column per "
                                                            "axis, units in the header (gx [deg/h])")
    units: Optional[StrictStr] = Field(None, max_length=64, description="unit of every axis column whose header has "
                                                                        "none (deg/h, rad/s, deg, ug, m/s^2, m/s)")
    time_column: Optional[StrictStr] = Field(None, max_length=64, description="name of the time column "
                                                                              "(default: t, time or timestamp)")
    bootstrap: whole(20, MAX_BOOTSTRAP, "series of the parametric bootstrap") = 100  # type: ignore[valid-type]
    seed: whole(0, 2 ** 31 - 1, "seed of the bootstrap") = 0  # type: ignore[valid-type]


class AllanTerm(BaseModel):
    unit: str
    value: Optional[float]
    sigma: Optional[float]
    lo95: Optional[float]
    hi95: Optional[float]


class AllanAxis(BaseModel):
    name: str
    adev: list[Optional[float]] = Field(description="overlapping Allan deviation at tau [rate_unit]")
    lo95: list[Optional[float]]
    hi95: list[Optional[float]]
    edf: list[Optional[float]]
    model: list[Optional[float]] = Field(description="the fitted model's deviation at tau [rate_unit]")
    terms: dict[str, AllanTerm]
    floor: Optional[float] = Field(description="Allan deviation floor of the fit [rate_unit]")
    floor_time_s: Optional[float]


class AllanResponse(BaseModel):
    sensor: Literal["gyro", "accel"]
    samples: int
    sample_interval_s: float
    rate_unit: str
    tau_s: list[float]
    axes: list[AllanAxis]
    noise_toml: str = Field(description="the [noise] table of the fit (inslab allan's noise.toml)")


class TrackRequest(_Strict):
    text: StrictStr = Field(max_length=MAX_TEXT, description="the track file's text")
    format: Literal["csv", "gpx", "kml"] = Field("csv", description="the file's format (its suffix)")


class TrackResponse(BaseModel):
    waypoints: list[list[str]] = Field(description="motion.waypoints: [time, latitude, longitude, altitude]")
    points: int
    duration_s: float


def _reword(exc, tmp: str, field: str) -> S.LabError:
    """The reader's message with the temporary path replaced by the request's field name."""
    msg = str(exc).replace(f"motion.file = {tmp!r}", field).replace(repr(tmp), field).replace(tmp, field)
    return S.LabError(msg, key=field)


def _write(tmp: str, name: str, text: str, field: str) -> Path:
    path = Path(tmp) / name
    try:
        path.write_text(text, encoding="utf-8")
    except UnicodeError:
        raise S.LabError(f"{field}: not text (a character that is not Unicode)", key=field) from None
    return path


def _unreadable(exc, field: str, what: str) -> S.LabError:
    return S.LabError(f"{field}: not readable as {what} ({type(exc).__name__})", key=field)


def allan_service(req: AllanRequest) -> dict:
    """``POST /api/allan``: what ``inslab allan`` computes, as a dict (:class:`AllanResponse`)."""
    from inslab._exceptions import ConfigError
    from inslab.cli_allan import axis_terms, fit_axes, noise_snippet, rate_display
    from inslab.noise.allan_log import read_log

    with tempfile.TemporaryDirectory(prefix="inslab-lab-allan-") as tmp:
        path = _write(tmp, "log.csv", req.csv, "csv")
        try:
            log = read_log(path, units=req.units, time_column=req.time_column)
        except ConfigError as exc:
            raise _reword(exc, str(path), "csv") from None
        except (csv.Error, *_UNREADABLE) as exc:
            raise _unreadable(exc, "csv", "a CSV log") from None
    if len(log.names) > MAX_AXES:
        raise S.LabError(f"csv: {len(log.names)} axis columns; expected at most {MAX_AXES} in the lab "
                         "(inslab allan takes more)", key="csv")
    bootstrap, seed = int(req.bootstrap), int(req.seed)
    results = fit_axes(log, bootstrap, seed)
    if not all(math.isfinite(f.values["random_walk"]) for _p, f in results):
        raise S.LabError("csv: the fit did not converge", key="csv")
    unit, scale = rate_display(log.sensor)
    axes = []
    for name, (p, f) in zip(log.names, results):
        terms = axis_terms(f, log.sensor, num=_num)
        axes.append({"name": name, "adev": [_num(v / scale) for v in p.adev], "lo95": [_num(v / scale) for v in p.lo],
                     "hi95": [_num(v / scale) for v in p.hi], "edf": [_num(v) for v in p.edf],
                     "model": [_num(v / scale) for v in f.curve(p.tau)], "terms": terms,
                     "floor": _num(f.floor / scale), "floor_time_s": _num(f.floor_time)})
    return {"sensor": log.sensor, "samples": int(log.rates.shape[0]), "sample_interval_s": float(log.tau0),
            "rate_unit": unit, "tau_s": [float(t) for t in results[0][0].tau], "axes": axes,
            "noise_toml": noise_snippet(log.sensor, log.names, [f for _p, f in results])}


def track_service(req: TrackRequest) -> dict:
    """``POST /api/track``: the points of an uploaded track as ``motion.waypoints`` (quantity
    strings: time [s], latitude and longitude [deg] to 1e-10 deg ~ 0.01 mm, altitude [m] to 1 mm)."""
    from inslab._exceptions import ConfigError
    from inslab.config.bounds import DEFAULT_MAX_GAP
    from inslab.track.io import check_times, read_track

    with tempfile.TemporaryDirectory(prefix="inslab-lab-track-") as tmp:
        path = _write(tmp, TRACK_FORMATS[req.format], req.text, "text")
        try:
            pts = read_track(path)
            check_times(pts, DEFAULT_MAX_GAP, "text", "[...]")
        except ConfigError as exc:
            raise _reword(exc, str(path), "text") from None
        except (csv.Error, *_UNREADABLE) as exc:
            raise _unreadable(exc, "text", f"a {req.format.upper()} track") from None
    wps = [[f"{t:.6f} s", f"{math.degrees(la):.10f} deg", f"{math.degrees(lo):.10f} deg", f"{h:.3f} m"]
           for t, la, lo, h in pts]
    return {"waypoints": wps, "points": len(wps), "duration_s": float(pts[-1, 0] - pts[0, 0])}


def make_router() -> APIRouter:
    """The routes of this module (the app's compute pool runs the fit: ``app.state.compute``)."""
    router = APIRouter()

    @router.post("/api/allan", response_model=AllanResponse, responses=_responses(*_RUN))
    async def allan(request: Request, req: AllanRequest):
        """Allan deviation of a static log and the fit of its noise terms (``inslab allan``)."""
        return await request.app.state.compute.run(allan_service, req)

    @router.post("/api/track", response_model=TrackResponse, responses=_responses(*_POST))
    async def track(req: TrackRequest):
        """A recorded track's points as ``motion.waypoints`` (CSV, GPX or KML text)."""
        import asyncio

        return await asyncio.to_thread(track_service, req)

    return router
