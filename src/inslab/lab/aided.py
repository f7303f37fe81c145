"""The lab's "Aided" tab (issue 23): free vs aided errors and the filter's 2 sigma bands.

Routes (an :class:`fastapi.APIRouter` that :func:`inslab.lab.app.create_app` includes):

=========================  ===============================================================================
``GET  /api/aided/default`` the tab's default scenario: 2 h cruise at 250 m/s from Moscow, a degraded INS,
                            position fixes every 10 min at 50 m (:data:`DEFAULT_SCENARIO`)
``POST /api/aided``         a scenario with an ``[aiding]`` table -> for every error column its free value,
                            its aided value and the filter's 2 sigma (what ``inslab run`` writes to
                            ``aided.csv``), the estimated states, the innovations, the 802M figures
=========================  ===============================================================================

The numbers are those of the library, what ``inslab run`` writes: the free direct run
:func:`inslab.simulate` of the scenario, then its aided solution (docs/aiding.md): with
``feedback = "open_loop"`` :func:`inslab.aiding.run.aided_solution` (the direct model's errors
minus the filter's estimates), with ``"closed_loop"`` :func:`inslab.aiding.run.closed_loop_solution`
(the run made again with the feedback inside it). The ``[aiding]`` table of the request is typed here from the
aiding loader's own model (:class:`inslab.aiding.settings.AidingIn`) and read by its builder, so
a bad value gets the CLI's message naming the key (``aiding.position_fix.interval``), 422.
"""
from __future__ import annotations

import contextlib
import json
import typing
import warnings
from typing import Any, Optional, Union

import numpy as np
from fastapi import APIRouter, Body, Request
from fastapi.responses import Response
from pydantic import BaseModel, Field, create_model

from inslab.lab import models as M
from inslab.lab import schema as _schema
from inslab.lab import service as S
from inslab.lab.contract import _RUN, _rechecks, _responses
from inslab.lab.limits import DEFAULT_LIMITS, Limits

#: the tab's default: a degraded INS (the study ``aided``'s budget, inslab.studies.aided.BUDGET) on a
#: 2 h cruise, fixes every 10 min at 50 m per axis, open loop (the direct errors minus the
#: estimates; the tab's feedback control switches to the closed loop); about 0.3 s of computing
DEFAULT_SCENARIO: dict = {
    "run": {"duration": "2 h", "step": "1 s", "output_interval": "60 s"},
    "start": {"latitude": "55.75 deg", "longitude": "37.62 deg", "track": "90 deg"},
    "motion": {"kind": "cruise", "speed": "250 m/s"},
    "errors": {"tilt": ["0.2 arcmin", "-0.2 arcmin"], "azimuth": "3 arcmin",
               "gyro_drift": ["0.05 deg/h", "-0.05 deg/h", "0.05 deg/h"], "accel_bias": ["50 ug", "-50 ug"]},
    "aiding": {"feedback": "open_loop", "estimate": ["gyro_drift", "accel_bias"], "seed": 1,
               "prior": {"tilt": "0.2 arcmin", "azimuth": "3 arcmin", "gyro_drift": "0.05 deg/h",
                         "accel_bias": "50 ug"},
               "position_fix": {"interval": "10 min", "sigma": "50 m", "start": "10 min"}},
}

#: the 802M quantities the aided columns give (the attitude output needs the gimbals' columns)
QUANTITIES = ("position", "speed", "tilt", "heading", "heading_drift")
#: the figures the filter's covariance bounds as a 2DRMS: quantity -> its two error columns (the
#: same pairs as the study ``aided``)
FILTER_PAIRS = {"position": ("err_north_m", "err_east_m"), "tilt": ("alpha_x_arcmin", "alpha_y_arcmin")}
def _unit_of(column: str) -> str:
    from inslab.errormodel.comparison import unit_of

    return unit_of(column)


#: the largest filter matrices kept (segments x states^2, Phi and Qd each: 4e6 = 32 MB apiece)
MAX_FILTER_ENTRIES = 4_000_000


# --------------------------------------------------------------------------------------------
# the [aiding] table's schema, from the loader's model
# --------------------------------------------------------------------------------------------
#: the dimension of each quantity key of a measurement table (the builder's, aiding.settings._schedule)
STREAM_DIMENSIONS = {"interval": "time", "start": "time", "scale_sigma": "ratio",
                     "sigma": {"position_fix": "length", "doppler": "speed", "zupt": "speed"}}


def _stream_model(name: str, raw_model):
    fields: dict[str, Any] = {}
    for key in raw_model.model_fields:
        if key == "outages":
            pair = typing.Annotated[list[_schema.quantity_type("time")], Field(min_length=2, max_length=2)]
            tp = typing.Annotated[list[pair], Field(description='[start, end] pairs of times, e.g. [["2 h", "3 h"]]')]
        else:
            dim = STREAM_DIMENSIONS[key]
            tp = _schema.quantity_type(dim[name] if isinstance(dim, dict) else dim)
        fields[key] = (Optional[tp], None)
    title = "Aiding" + name.title().replace("_", "")
    return create_model(title, __base__=_schema._Closed, __doc__=f"The [aiding.{name}] table (docs/aiding.md).",
                        **fields)


def _prior_model():
    from inslab.errors import FACTORS

    fields: dict[str, Any] = {}
    for key, f in FACTORS.items():
        dim = "angle" if f.dimension == "angle_or_length" else f.dimension  # the builder's reading
        one = _schema.quantity_type(dim)
        many = typing.Annotated[list[one], Field(min_length=f.size, max_length=f.size)]
        fields[key] = (Optional[Union[one, many]], None)
    return create_model("AidingPrior", __base__=_schema._Closed,
                        __doc__="The filter's prior 1 sigma of the factors, keys of [errors] (one value for every "
                                "component, or the list).", **fields)


def _key_types() -> dict:
    """The types of ``[aiding]``'s own keys (its measurement tables are typed from their models)."""
    from inslab.aiding.settings import FEEDBACK_MODES
    from inslab.errors import FACTORS

    return {"feedback": _schema.name_type(tuple(FEEDBACK_MODES), "aiding.feedback"),
            "estimate": list[typing.Literal[tuple(FACTORS)]],  # type: ignore[misc]
            "seed": _schema.whole(0, None, "the measurement-noise seed (default: noise.seed)"),
            "prior": _prior_model()}


def aiding_model():
    """The pydantic model of the ``[aiding]`` table, generated from
    :class:`inslab.aiding.settings.AidingIn` (its keys, no other) with the builder's dimensions."""
    from inslab.aiding.settings import AidingIn

    own = _key_types()
    fields: dict[str, Any] = {}
    for key, field in AidingIn.model_fields.items():
        sub = _schema._submodel(field.annotation)
        if sub is None and key not in own:  # a key added to AidingIn: tests/test_lab_aided.py fails on it
            raise KeyError(f"aiding.{key}: no type in inslab.lab.aided._key_types")
        fields[key] = (Optional[_stream_model(key, sub) if sub is not None else own[key]], None)
    return create_model("AidingTable", __base__=_schema._Closed,
                        __doc__="The [aiding] table (docs/aiding.md): the filter and its measurements.", **fields)


AidingTable = aiding_model()
#: the body of POST /api/aided: a scenario whose [aiding] table is typed
AidedScenario = create_model("AidedScenario", __base__=M.Scenario,
                             aiding=(Optional[AidingTable], Field(None, description="the [aiding] table")))


class AidedFinal(BaseModel):
    free: Optional[float]
    aided: Optional[float]
    two_sigma: Optional[float] = Field(description="the filter's 2 sigma of the aided error")


class AidedFigure(BaseModel):
    key: str
    quantity: str
    series: str = Field(description="name in spec.series.free|aided|filter of the quantity this figure limits")
    unit: str
    plot: str
    title_en: str
    title_ru: str
    at_start: bool
    limit: M.Series = Field(description="the limit on the run's time grid (null outside the figure's window)")
    ratio_free: Optional[float] = Field(description="max over the window of the free quantity / limit")
    ratio_aided: Optional[float] = Field(description="max over the window of the aided quantity / limit")
    ratio_filter: Optional[float] = Field(description="max over the window of the filter's 2DRMS / limit "
                                                      "(position and tilt; else null)")


class AidedSpec(BaseModel):
    name: str
    series: dict[str, dict[str, M.Series]] = Field(description="free, aided: the figures' quantities; filter: "
                                                               "the 2DRMS of the position and tilt")
    figures: list[AidedFigure]


class AidedResponse(BaseModel):
    """The aided solution (``aided.csv``, ``aided_states.csv``, ``innovations.csv`` of ``inslab run``)."""

    columns: dict[str, M.Series] = Field(description="t_s, and for every error column <col> (free), <col>.aided, "
                                                     "<col>.filter_two_sigma, in the column's unit")
    states: dict[str, M.Series] = Field(description="t_s, the estimated states beyond dx (SI) and their "
                                                    ".filter_two_sigma")
    innovations: dict[str, M.Series] = Field(description="t_s, each stream component's innovation (SI, null where "
                                                         "it does not measure) and its .two_sigma")
    units: dict[str, str]
    final: dict[str, AidedFinal]
    spec: AidedSpec
    streams: list[str]
    updates: int
    feedback: str
    warnings: list[str]
    steps: int
    rows: int


# --------------------------------------------------------------------------------------------
# the computation
# --------------------------------------------------------------------------------------------
def filter_size(scenario, system) -> int:
    """The filter's stored matrix entries (segments x states^2) of a scenario: one segment parked,
    else one per 10 s (at least one output interval) of the run (inslab.aiding.system.build_track)."""
    from inslab.aiding.system import SEGMENT, is_parked
    from inslab.motion import plan_motion

    dt = scenario.run.output_interval
    plan = plan_motion(scenario)
    duration = scenario.run.duration if scenario.run.duration is not None else plan.duration
    n_t = int(round(duration / dt)) + 1
    n_seg = 1 if is_parked(plan) else -(-(n_t - 1) // max(1, int(SEGMENT // dt)))
    return n_seg * system.nz * system.nz


def _figures(t, free: dict, aided: dict, two: dict) -> dict:
    """The 802M figures of :data:`QUANTITIES` along the run for the free and the aided errors, and
    the filter's 2DRMS of :data:`FILTER_PAIRS` (the definitions of :mod:`inslab.studies.requirements`)."""
    from inslab.studies import requirements as R

    series: dict = {"free": {}, "aided": {}, "filter": {}}
    si: dict = {"free": {}, "aided": {}, "filter": {}}
    for q in QUANTITIES:
        name, unit, _ = S._FIGURE_SERIES[q]
        for kind, cols in (("free", free), ("aided", aided)):
            v = R.quantity_value(cols, q)
            si[kind][q] = v
            series[kind][name] = S.series(v * S._per_si(unit))
        if q in FILTER_PAIRS:
            a, b = (np.asarray(two[c]) / S._per_si(_unit_of(c)) for c in FILTER_PAIRS[q])
            v = np.hypot(a, b)
            si["filter"][q] = v
            series["filter"][name] = S.series(v * S._per_si(unit))
    figures = []
    for f in R.SPEC_802M.figures:
        if f.quantity not in QUANTITIES:
            continue
        name, unit, plot = S._FIGURE_SERIES[f.quantity]
        w = f.window(t)
        lim = f.limit_at(t)
        ratio = {k: (S._finite_or_none(np.max(si[k][f.quantity][w] / lim[w])) if f.quantity in si[k] else None)
                 for k in ("free", "aided", "filter")}
        figures.append({"key": f.key, "quantity": f.quantity, "series": name, "unit": unit, "plot": plot,
                        "title_en": f.title_en, "title_ru": f.title_ru, "at_start": f.t_to == 0.0,
                        "limit": S.series(np.where(w, lim, np.nan) * S._per_si(unit)),
                        "ratio_free": ratio["free"], "ratio_aided": ratio["aided"], "ratio_filter": ratio["filter"]})
    return {"name": R.SPEC_802M.name, "series": series, "figures": figures}


@contextlib.contextmanager
def _refusals():
    """The filter's refusals as the lab's (422): a ConfigError with its key, else ``aiding: ...``."""
    from inslab._exceptions import ConfigError

    try:
        yield
    except ConfigError as exc:
        raise S.LabError(str(exc), key=exc.key) from None
    except (ValueError, NotImplementedError) as exc:
        raise S.LabError(f"aiding: {exc}") from None


def aided(raw: Any, limits: Limits = DEFAULT_LIMITS) -> dict:
    """``POST /api/aided``: the direct run of a scenario with an ``[aiding]`` table and its aided
    solution (open loop :func:`inslab.aiding.run.aided_solution`, closed loop
    :func:`inslab.aiding.run.closed_loop_solution`), as a dict (:class:`AidedResponse`).

    Refuses (:class:`~inslab.lab.core.LabError`, 422): the CLI's message for a bad value (naming
    the key), no ``[aiding]`` table or no measurement table in it (key ``aiding``), a run above
    the lab's bounds (steps, rows; the filter's matrices: :data:`MAX_FILTER_ENTRIES`), values
    that do not stay finite.
    """
    from inslab import simulate
    from inslab.aiding.run import aided_solution
    from inslab.aiding.settings import MEASUREMENT_KEYS
    from inslab.aiding.system import aided_system
    from inslab.errormodel.models import COLUMNS

    sc = S.load(raw)
    if sc.aiding is None:
        raise S.LabError('no [aiding] table: add one with a measurement table, e.g. "aiding": {"position_fix": '
                         '{"interval": "10 min", "sigma": "50 m"}}', key="aiding")
    if not sc.aiding.streams():
        raise S.LabError("no aids: the [aiding] table has none of the measurement tables "
                         + ", ".join(f"aiding.{k}" for k in MEASUREMENT_KEYS) + "; add one", key="aiding")
    steps, rows = S.check_size(sc, limits)
    with _refusals():
        system = aided_system(sc, sc.aiding)
    entries = filter_size(sc, system)
    if entries > MAX_FILTER_ENTRIES:
        raise S.LabError(f"aided filter too large: {entries:,} matrix entries ({system.nz} states, one transition "
                         f"per {max(sc.run.output_interval, 10.0):g} s); the lab keeps at most "
                         f"{MAX_FILTER_ENTRIES:,}: shorten run.duration, lengthen run.output_interval or estimate "
                         "fewer factors (aiding.estimate)")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = simulate(sc)
        S._check_finite(result.t_s, result.columns, COLUMNS)
        with _refusals():
            if sc.aiding.closed_loop:  # the run made again with the feedback inside (as `inslab run` does)
                from inslab.aiding.run import closed_loop_solution

                a = closed_loop_solution(result)
            else:
                a = aided_solution(sc, result)
    c = a.columns
    S._check_finite(c["t_s"], c, [f"{n}.{k}" for n in COLUMNS for k in ("aided", "filter_two_sigma")],
                    "the filter's covariance or the errors are too large for the linear error model")
    t = np.asarray(c["t_s"])
    free = dict(result.columns)
    aided_cols = {n: c[f"{n}.aided"] for n in COLUMNS}
    aided_cols.update(vn_mps=result.columns["vn_mps"], ve_mps=result.columns["ve_mps"])
    two = {n: c[f"{n}.filter_two_sigma"] for n in COLUMNS}
    final = {n: {"free": S._finite_or_none(c[n][-1]), "aided": S._finite_or_none(c[f"{n}.aided"][-1]),
                 "two_sigma": S._finite_or_none(c[f"{n}.filter_two_sigma"][-1])} for n in COLUMNS}
    return {"columns": {k: S.series(v) for k, v in c.items()},
            "states": {k: S.series(v) for k, v in a.states.items()},
            "innovations": {k: S.series(v) for k, v in a.innovations.items()},
            "units": {n: _unit_of(n) for n in COLUMNS}, "final": final, "spec": _figures(t, free, aided_cols, two),
            "streams": list(sc.aiding.streams()), "updates": int(a.cov.updates), "feedback": sc.aiding.feedback,
            "warnings": S._run_warnings(caught),
            "steps": steps, "rows": rows}


#: a tiny aided run (2 min cruising, a fix every minute): loads or compiles the filter's kernels
WARM_SCENARIO: dict = {"run": {"duration": "2 min", "step": "1 s", "output_interval": "60 s"},
                       "motion": {"kind": "cruise", "speed": "250 m/s"},
                       "aiding": {"prior": {"gyro_drift": "0.01 deg/h"}, "feedback": "open_loop",
                                  "position_fix": {"interval": "60 s", "sigma": "50 m"}}}


def warm_aided_kernels() -> None:
    """Load (or compile, with an empty numba cache: tens of seconds on a loaded host) the
    filter's kernels of both loops, so that the tab's first request answers in its usual time."""
    for loop in ("open_loop", "closed_loop"):
        raw = {**WARM_SCENARIO, "aiding": {**WARM_SCENARIO["aiding"], "feedback": loop}}
        aided(raw)


# --------------------------------------------------------------------------------------------
# the routes
# --------------------------------------------------------------------------------------------
_AIDED_BODY = Body(..., description="the scenario in the TOML's structure, with an [aiding] table",
                   examples=[DEFAULT_SCENARIO])


def make_router() -> APIRouter:
    """The routes of this module (the app's compute pool runs the filter: ``app.state.compute``)."""
    router = APIRouter()

    @router.get("/api/aided/default", response_model=M.ScenarioDict, responses=_responses())
    async def aided_default():
        """The Aided tab's default scenario (a degraded INS, 2 h cruise, fixes every 10 min)."""
        return DEFAULT_SCENARIO

    @router.post("/api/aided", response_model=AidedResponse, responses=_responses(*_RUN))
    @_rechecks(scenario_body=True)
    async def aided_route(request: Request, scenario: AidedScenario = _AIDED_BODY):  # type: ignore[valid-type]
        """Free vs aided errors (``inslab run`` with ``[aiding]``): every error column's free value,
        aided value and the filter's 2 sigma, the estimated states, the innovations, the 802M figures."""
        app = request.app
        doc = await app.state.compute.run(aided, await request.json(), app.state.limits)
        # written without pydantic re-validation (the columns are long), as the app's other routes
        return Response(json.dumps(doc, ensure_ascii=False, allow_nan=False, separators=(",", ":")),
                        media_type="application/json")

    return router


