"""Typed request and response bodies of the lab's JSON API (they make its OpenAPI schema at
``/docs``).

A scenario travels as the TOML's structure (sections ``run``, ``earth``, ``start``,
``motion``, ``errors``, ``model``, ...; quantities as strings with units, e.g. ``"0.01 deg/h"``).
Its model is generated from the TOML loader's own models and registries
(:mod:`inslab.lab.schema`), so it names every key the loader accepts and no other; the values
are then read by :func:`inslab.config.load_scenario` itself (the CLI's messages). Bounds on
counts (members) are the default server's (:data:`inslab.lab.limits.DEFAULT_LIMITS`).
"""
from __future__ import annotations

from typing import Annotated, Any, Literal, Optional, Union

from pydantic import BaseModel, ConfigDict, Field, StrictBool, StrictStr

from inslab.lab import schema as _schema
from inslab.lab.limits import DEFAULT_LIMITS

Scenario = _schema.scenario_model("Scenario")
#: /api/align's body: the same model (the [alignment] table, or ?mode= to make one)
AlignScenario = Scenario
ErrorsTable = _schema.errors_model()
AttitudeTable = _schema.attitude_model()
ScenarioDict = dict[str, Any]
Series = list[Optional[float]]
# whole numbers (5 or 5.0, no fraction); the value used is the one sent
Seed = _schema.whole(0, None, "random seed (none: a fresh one)")
Members = _schema.whole(1, DEFAULT_LIMITS.max_members, "number of members (the server's bound)")


def _study_names() -> tuple:
    from inslab.studies import STUDIES

    return tuple(STUDIES)


StudyName = Literal[_study_names()]  # type: ignore[valid-type]


def _compare_kinds() -> tuple:
    from inslab.errormodel.closed_forms import KINDS

    return ("auto", *KINDS)


def _align_modes() -> tuple:
    from inslab.alignment.modes import MODES

    return tuple(MODES)


CompareKind = Literal[_compare_kinds()]  # type: ignore[valid-type]
AlignModeName = Literal[_align_modes()]  # type: ignore[valid-type]


class _Strict(BaseModel):
    """A request body: an unknown key is refused (``extra="forbid"``)."""

    model_config = ConfigDict(extra="forbid")


class SigmaFile(_Strict):
    """1-sigma values in the structure of a ``--sigma-file``: an ``[errors]`` table and an
    optional ``[attitude]`` table."""

    errors: ErrorsTable  # type: ignore[valid-type]
    attitude: Optional[AttitudeTable] = None  # type: ignore[valid-type]


class ErrorResponse(BaseModel):
    """Every refused request: the message (for a bad scenario, the one ``inslab`` prints) and
    the dotted config key at fault when there is one."""

    error: str
    key: Optional[str] = Field(None, description="the dotted config key or request field at fault")


class Summary(BaseModel):
    """``Result.summary()``: final and peak values of the error and method columns."""

    final: dict[str, float]
    max_abs: dict[str, float]
    system: Optional[str] = None
    warnings: list[str] = Field(default_factory=list)


class SpecFigure(BaseModel):
    key: str
    quantity: str
    series: str = Field(description="name in spec.series of the quantity this figure limits")
    unit: str
    plot: Literal["position", "velocity", "angles"]
    title_en: str
    title_ru: str
    mapping_en: str
    mapping_ru: str
    at_start: bool
    limit: Series = Field(description="the limit on the run's time grid (null outside the figure's window)")
    ratio: Optional[float] = Field(description="max over the window of quantity / limit (met when <= 1)")


class Spec(BaseModel):
    name: str
    sigma: float
    duration_s: float
    series: dict[str, Series]
    figures: list[SpecFigure]
    notes_en: list[str]
    notes_ru: list[str]


class SimulateResponse(BaseModel):
    """The direct simulation: every column of ``timeseries.csv`` (units in the names), the
    summary of ``summary.json``, warnings, and the 802M figures along the run."""

    columns: dict[str, Series]
    summary: Summary
    warnings: list[str]
    spec: Spec
    steps: int
    rows: int
    duration_s: float


class CompareResponse(BaseModel):
    """Direct vs linear error equations vs closed form (``inslab compare``)."""

    columns: dict[str, Series] = Field(description="t_s and <quantity>.direct|linear|closed")
    closed_kind: Optional[str]
    metrics: dict[str, dict[str, Optional[float]]]
    units: dict[str, str]
    info: dict[str, Any]
    warnings: list[str]


class MonteCarloRequest(_Strict):
    """A Monte Carlo set: the scenario's errors plus random constants N(0, sigma^2)."""

    scenario: Scenario = Field(default_factory=dict)  # type: ignore[valid-type]
    sigmas: ErrorsTable = Field(description="an [errors] table of 1-sigma values, as in a sigma file")  # type: ignore[valid-type]
    members: Members = 100
    seed: Optional[Seed] = None


class MonteCarloStats(BaseModel):
    mean: Series
    std: Series
    two_sigma: Series


class MonteCarloResponse(BaseModel):
    t_s: Series
    members: int
    seed: Optional[int]
    stats: dict[str, MonteCarloStats]
    final: dict[str, Series]
    warnings: list[str]


class CovarianceRequest(_Strict):
    """A covariance analysis of the linear error model (``inslab covariance``): the scenario
    (its ``noise`` table gives the random sensor errors) and the 1-sigma random constants."""

    scenario: Scenario = Field(default_factory=dict, description="the scenario in the TOML's structure, with an "  # type: ignore[valid-type]
                               "optional noise table (quantities as strings with units)")
    sigmas: Optional[Union[SigmaFile, ErrorsTable]] = Field(  # type: ignore[valid-type]
        None, description="1-sigma random constants as in a --sigma-file: {\"errors\": {...}} or the [errors] "
        "table itself (quantities as strings with units); none: only the noise")


class CovarianceResponse(BaseModel):
    """The 2-sigma envelopes and the error budget (``covariance.csv`` and ``budget.csv`` of
    ``inslab covariance``)."""

    columns: dict[str, Series] = Field(description="t_s, <column>.std and <column>.two_sigma for every error column "
                                       "(the column's unit)")
    budget: dict[str, dict[str, Series]] = Field(description="{column: {source: share}}: each source's share 0..1 of "
                                                 "the column's variance (they add up to 1)")
    sources: list[str] = Field(description="factor keys with a non-zero sigma, then the active noise kinds")
    method: Literal["expm", "rk4"]
    units: dict[str, str]
    warnings: list[str]
    steps: int
    rows: int
    samples: int = Field(description="reference samples of the propagation (0 when parked: matrix exponentials)")


class AlignFinal(BaseModel):
    """The platform angles at the end of the alignment [arcmin] and the system's heading error
    H = track_input + alpha_z [arcmin]."""

    alpha_x_arcmin: float
    alpha_y_arcmin: float
    alpha_z_arcmin: float
    heading_arcmin: float


class AlignStage(BaseModel):
    name: str
    kind: Literal["level", "gyrocompass"]
    duration_s: float
    level_order: int
    level_time_constant_s: float
    level_damping: float
    azimuth_time_constant_s: Optional[float]
    azimuth_damping: Optional[float]
    turned: bool
    turn_after: bool


class AlignSummary(BaseModel):
    """``AlignmentResult.summary()`` (the alignment's ``summary.json``)."""

    mode: str
    model: str
    duration_s: float
    settings: dict[str, Any]
    final: AlignFinal
    stage_ends: dict[str, dict[str, float]] = Field(description="platform angles [arcmin] at the end of each stage")
    double_gyrocompassing: Optional[dict[str, float]] = Field(
        description="the two positions' azimuths, their difference, the east-drift estimate (double mode only)")
    stages: list[AlignStage]
    noise: Optional[dict[str, Any]] = Field(
        None, description="the [noise] that acted during the alignment (SI; the result is one realisation), or null")


class AlignBand(BaseModel):
    """The +-2 sigma band of one angle column [arcmin]: the noise-free alignment (the mean of the
    linear model) -+ the 2 sigma of the alignment covariance with the noise."""

    mean: Series
    lo: Series
    hi: Series
    two_sigma: Series


class AlignMode(BaseModel):
    name: str
    title_en: str
    title_ru: str
    duration_s: float


class AlignResponse(BaseModel):
    """The alignment of the parked platform (``inslab align``): the columns of
    ``alignment.csv`` (t_s, stage, alpha_x/y/z_arcmin, the loop states v, w, i_z and the loop
    signals c_x/y/z, s_east [deg/h]), the final angles, the summary and warnings."""

    columns: dict[str, Series]
    final: AlignFinal
    summary: AlignSummary
    warnings: list[str]
    mode: AlignMode
    steps: int
    rows: int
    band: Optional[dict[str, AlignBand]] = Field(
        None, description="with [noise]: the +-2 sigma band (alignment covariance) of alpha_x/y/z_arcmin and "
        "heading_arcmin at the rows' times; null without noise")


class ValidateResponse(BaseModel):
    ok: bool
    steps: int
    rows: int


class ParseRequest(_Strict):
    toml: StrictStr = Field(description="the text of a scenario TOML file")


class ParseResponse(BaseModel):
    scenario: ScenarioDict = Field(description="the scenario read from the TOML text (the TOML's structure)")


class _Job(_Strict):
    scenario: Optional[Scenario] = Field(None, description="the scenario (none: the built-in default)")  # type: ignore[valid-type]


class SimulateJob(_Job):
    """A direct simulation with progress (the result of ``POST /api/simulate``)."""

    kind: Literal["simulate"]


class CompareJob(_Job):
    """The three-way comparison with progress (the result of ``POST /api/compare``)."""

    kind: Literal["compare"]


class MonteCarloJob(_Job):
    """A Monte Carlo set with progress (the result of ``POST /api/montecarlo``)."""

    kind: Literal["montecarlo"]
    sigmas: ErrorsTable = Field(description="an [errors] table of 1-sigma values")  # type: ignore[valid-type]
    members: Members = 100
    seed: Optional[Seed] = None


class StudyJob(_Job):
    """A laboratory task's study, run in a separate process (one study or report at a time)."""

    kind: Literal["study"]
    study: StudyName = Field(description="the study's name (inslab.studies.STUDIES)")  # type: ignore[valid-type]
    lang: Literal["en", "ru"] = "en"
    quick: StrictBool = True


class ReportJob(_Job):
    """The report of the studies (HTML and PDF), run in a separate process (one at a time)."""

    kind: Literal["report"]
    studies: Optional[Annotated[list[StudyName], Field(min_length=1)]] = Field(  # type: ignore[valid-type]
        None, description="the studies to include (default: all)")
    lang: Literal["en", "ru"] = "en"
    quick: StrictBool = True


JobRequest = Annotated[Union[SimulateJob, CompareJob, MonteCarloJob, StudyJob, ReportJob], Field(discriminator="kind")]


class JobStatus(BaseModel):
    id: str
    kind: str
    state: Literal["queued", "running", "done", "failed", "cancelled"]
    progress: float = Field(description="0..1")
    message: str = ""
    error: Optional[str] = None
    key: Optional[str] = None
    elapsed_s: float
    files: list[str] = Field(default_factory=list, description="GET /api/jobs/{id}/files/{name}")
    result: Optional[dict[str, Any]] = None


class Health(BaseModel):
    status: Literal["ok"]
    version: str
    running: int
    limits: dict[str, Any]
