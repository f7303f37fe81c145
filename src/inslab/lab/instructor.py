"""The lab's class pages: the instructor's overview and a student's own variant and checks.

Routes (all need a class token: header ``X-Class-Token``, or ``?class_token=``):

=================================================  =========================================================
``GET  /class``                                    the class page (static ``instructor.html``)
``GET  /api/class/me``                             who the token is (instructor or a student) and the quantities
``GET  /api/class/variants``                       instructor: every variant with its checks (overview)
``GET  /api/class/overview.csv``                   instructor: the overview as CSV
``GET  /api/class/key``                            instructor: the answer key
``POST /api/class/generate``                       instructor: draw the class again (students, seed)
``GET  /api/class/variants/{student}``             that student or the instructor: the variant
``GET  /api/class/variants/{student}/sheet``       the same: the sheet (HTML, ``?lang=``)
``POST /api/class/variants/{student}/check``       the same: check answers, stored in ``class.sqlite``
=================================================  =========================================================

The class folder is ``app.state.class_dir`` when set, else ``$INSLAB_CLASS_DIR``, else
``./inslab-class``. A missing or unknown token gets 401, a student's token on another's variant
or on an instructor's route 403.
"""
from __future__ import annotations

import asyncio
import os
from pathlib import Path
from typing import Literal, Optional, Union

from fastapi import APIRouter, Body, Header, Query, Request
from fastapi.responses import HTMLResponse, PlainTextResponse
from pydantic import BaseModel, Field

from inslab.lab import service as S
from inslab.lab.models import _Strict

STATIC = Path(__file__).with_name("static")
STUDENT_ID = r"^s[0-9]{2,3}$"


# the class routes' own answers; contract._complete_openapi adds the rest to every /api operation
# (401, 403; 413, 415 and 422 for a POST, 422 where there is a parameter) and the error body of each
def _e(description: str) -> dict:
    return {"description": description}


_401 = {401: _e("no class token, or not a token of this class")}
_403 = {403: _e("a student's token on another student's variant or on the instructor's pages")}
_404 = {404: _e("no class folder, or no such student")}
_422 = {422: _e("a bad request: unknown answer key, a value that is not a number, a bad parameter")}
_ALL = {**_401, **_403, **_404, **_422}


class QuantityInfo(BaseModel):
    key: str
    task: int
    title: str
    unit: str = Field(description="unit of the answer (pint spelling; a bare number is taken in it)")
    rel_tol: float


class TaskInfo(BaseModel):
    number: int
    title: str


class MeResponse(BaseModel):
    role: Literal["instructor", "student"]
    student: Optional[str] = None
    students: int
    note: str
    tasks: list[TaskInfo]


class VariantInfo(BaseModel):
    student: str
    factor: str
    factor_title: str
    factor_value: str = Field(description="the factor's value with its unit")
    multiplier: float
    latitude_deg: float
    speed_mps: float
    figure: str
    figure_title: str
    limit: str = Field(description="the figure's limit with its unit")
    moving: bool
    lang: Literal["en", "ru"]
    scenario: dict = Field(description="the scenario in the TOML's structure")
    quantities: list[QuantityInfo]


class OverviewRow(BaseModel):
    student: str
    factor: str
    value: str
    latitude_deg: float
    speed_mps: float
    figure: str
    limit: str
    lang: str
    checked: int
    right: int
    results: dict[str, bool] = Field(description="quantity -> the latest check was right")


class OverviewResponse(BaseModel):
    seed: int
    students: int
    note: str
    rows: list[OverviewRow]


class KeyEntry(BaseModel):
    si: float
    unit: str
    value: float
    rel_tol: float
    task: int


class KeyResponse(BaseModel):
    key: dict[str, dict[str, KeyEntry]]


class CheckRequest(_Strict):
    answers: dict[str, Union[str, float]] = Field(description="quantity -> the answer (\"84.4 min\", or a number "
                                                                "in the quantity's unit)",
                                                  examples=[{"schuler_period": "84.4 min"}])
    lang: Literal["en", "ru"] = "en"


class VerdictModel(BaseModel):
    quantity: str
    answer: str
    answer_si: Optional[float]
    expected_si: Optional[float] = Field(None, description="the key (instructor only)")
    unit: str
    ok: bool
    mistake: Optional[str]
    reason: str


class CheckResponse(BaseModel):
    student: str
    right: int
    total: int
    verdicts: list[VerdictModel]


class GenerateRequest(_Strict):
    students: int = Field(..., ge=1, le=60)
    seed: int = Field(..., ge=0, le=2**31 - 1)
    lang: Optional[Literal["en", "ru"]] = None


# -- access --------------------------------------------------------------------------------
def class_dir(request: Request) -> Path:
    d = getattr(request.app.state, "class_dir", None)
    return Path(d if d is not None else os.environ.get("INSLAB_CLASS_DIR", "inslab-class"))


def _folder(request: Request):
    from inslab.instructor import InstructorError
    from inslab.instructor.store import ClassFolder

    try:
        return ClassFolder(class_dir(request))
    except InstructorError:
        raise S.LabError("no class here: start the lab where 'inslab variants --out inslab-class' wrote the class, or "
                         "set INSLAB_CLASS_DIR to its folder", status=404) from None


def _who(request: Request, header: Optional[str], query: Optional[str], *, student: str | None = None,
         instructor: bool = False):
    folder = _folder(request)
    role = folder.role(header or query)
    if role is None:
        raise S.LabError("class token required: open the class page with the token you were given "
                         "(/class?class_token=...) or send the header X-Class-Token", status=401)
    kind, sid = role
    if kind != "instructor" and (instructor or (student is not None and student != sid)):
        raise S.LabError("this token does not give access here: a student's token opens only that student's "
                         "variant", status=403)
    if student is not None and student not in folder.variants:
        raise S.LabError(f"no student {student!r} in this class", status=404)
    return folder, kind, sid


_TOKEN = Header(None, alias="X-Class-Token", description="the class token (instructor's or a student's)")
_QTOKEN = Query(None, max_length=64, description="the class token, as a query parameter (links, the page)")


def _quantities(v, lang: str) -> list[QuantityInfo]:
    from inslab.instructor.answers import QUANTITIES

    return [QuantityInfo(key=q.key, task=q.task, title=q.title(lang), unit=q.unit_for(v), rel_tol=q.rel_tol)
            for q in QUANTITIES.values()]


def _variant_info(v, lang: str) -> VariantInfo:
    from inslab.instructor.variants import FIGURES

    f = FIGURES[v.figure]
    return VariantInfo(student=v.student, factor=v.factor,
                       factor_title=v.manual.title_ru if lang == "ru" else v.manual.title_en,
                       factor_value=v.factor_text, multiplier=v.multiplier, latitude_deg=v.latitude_deg,
                       speed_mps=v.speed_mps, figure=v.figure, figure_title=f.title_ru if lang == "ru" else f.title_en,
                       limit=v.limit_text, moving=v.moving, lang=v.lang, scenario=v.scenario_raw(),
                       quantities=_quantities(v, lang))


def _overview(folder) -> OverviewResponse:
    return OverviewResponse(seed=folder.meta["seed"], students=len(folder.variants), note=folder.meta["note"],
                            rows=[OverviewRow(**r) for r in folder.overview()])


def make_router() -> APIRouter:
    """The class pages' router (``app.include_router(make_router())``)."""
    router = APIRouter()

    @router.get("/class", response_class=HTMLResponse, include_in_schema=False)
    async def page():
        return HTMLResponse((STATIC / "instructor.html").read_text(encoding="utf-8"))

    @router.get("/api/class/me", response_model=MeResponse, responses={**_401, **_404, **_422})
    async def me(request: Request, lang: Literal["en", "ru"] = Query("en"), x_class_token: Optional[str] = _TOKEN,
                 class_token: Optional[str] = _QTOKEN):
        """Who the token is: the instructor, or a student (and which)."""
        from inslab.instructor.answers import TASKS

        folder, kind, sid = _who(request, x_class_token, class_token)
        return MeResponse(role=kind, student=sid, students=len(folder.variants),
                          note=folder.meta["note"] if kind == "instructor" else "",
                          tasks=[TaskInfo(number=n, title=t[1] if lang == "ru" else t[0]) for n, t in TASKS.items()])

    @router.get("/api/class/variants", response_model=OverviewResponse, responses=_ALL)
    async def overview(request: Request, x_class_token: Optional[str] = _TOKEN, class_token: Optional[str] = _QTOKEN):
        """Instructor: every variant, which answers were checked and whether they were right."""
        folder, _, _ = _who(request, x_class_token, class_token, instructor=True)
        return await asyncio.to_thread(_overview, folder)

    @router.get("/api/class/overview.csv", response_class=PlainTextResponse, responses={
        200: {"content": {"text/csv": {}}, "description": "the overview, one row per student"}, **_ALL})
    async def overview_csv(request: Request, x_class_token: Optional[str] = _TOKEN,
                           class_token: Optional[str] = _QTOKEN):
        """Instructor: the overview as CSV (one column per quantity: right, wrong or empty)."""
        folder, _, _ = _who(request, x_class_token, class_token, instructor=True)
        text = await asyncio.to_thread(folder.overview_csv)
        return PlainTextResponse(text, media_type="text/csv",
                                 headers={"Content-Disposition": 'attachment; filename="class-overview.csv"'})

    @router.get("/api/class/key", response_model=KeyResponse, responses=_ALL)
    async def key(request: Request, x_class_token: Optional[str] = _TOKEN, class_token: Optional[str] = _QTOKEN):
        """Instructor: the answer key of every student."""
        folder, _, _ = _who(request, x_class_token, class_token, instructor=True)
        return KeyResponse(key=folder.key())

    @router.post("/api/class/generate", response_model=OverviewResponse, responses=_ALL)
    async def generate(request: Request, req: GenerateRequest = Body(...), x_class_token: Optional[str] = _TOKEN,
                       class_token: Optional[str] = _QTOKEN):
        """Instructor: draw the class again (the secret, hence the tokens, stay; the checks are kept)."""
        folder, _, _ = _who(request, x_class_token, class_token, instructor=True)
        return await asyncio.to_thread(_generate, folder, req)

    @router.get("/api/class/variants/{student}", response_model=VariantInfo, responses=_ALL)
    async def variant(request: Request, student: str, lang: Literal["en", "ru"] = Query("en"),
                      x_class_token: Optional[str] = _TOKEN, class_token: Optional[str] = _QTOKEN):
        """The variant of ``student`` (that student's token, or the instructor's)."""
        folder, _, _ = _who(request, x_class_token, class_token, student=student)
        return await asyncio.to_thread(_variant_info, folder.variants[student], lang)

    @router.get("/api/class/variants/{student}/sheet", response_class=HTMLResponse, responses={
        200: {"content": {"text/html": {}}, "description": "the one-page sheet"}, **_ALL})
    async def sheet(request: Request, student: str, lang: Optional[Literal["en", "ru"]] = Query(None),
                    x_class_token: Optional[str] = _TOKEN, class_token: Optional[str] = _QTOKEN):
        """The sheet of ``student`` (HTML; ``lang`` default: the variant's language)."""
        from inslab.instructor.sheets import render_sheet

        folder, _, _ = _who(request, x_class_token, class_token, student=student)
        v = folder.variants[student]
        return HTMLResponse(render_sheet(v, lang or v.lang))

    @router.post("/api/class/variants/{student}/check", response_model=CheckResponse, responses=_ALL)
    async def check(request: Request, student: str, req: CheckRequest = Body(...),
                    x_class_token: Optional[str] = _TOKEN, class_token: Optional[str] = _QTOKEN):
        """Check answers of ``student``: which are right, and the reason when one is not."""
        folder, kind, _ = _who(request, x_class_token, class_token, student=student)
        return await asyncio.to_thread(_check, folder, student, req, kind)

    return router


def _check(folder, student: str, req: CheckRequest, kind: str) -> CheckResponse:
    from inslab.instructor import InstructorError
    from inslab.instructor.checking import check_answers

    if not req.answers:
        raise S.LabError("answers: expected at least one quantity = value", key="answers")
    try:
        verdicts = check_answers(folder.variants[student], folder.key()[student], req.answers, req.lang)
    except InstructorError as exc:
        raise S.LabError(exc.message, status=422) from None
    folder.record(student, verdicts, "lab")
    out = [VerdictModel(quantity=d.quantity, answer=d.answer, answer_si=d.answer_si,
                        expected_si=d.expected_si if kind == "instructor" else None, unit=d.unit, ok=d.ok,
                        mistake=d.mistake, reason=d.reason) for d in verdicts]
    return CheckResponse(student=student, right=sum(d.ok for d in verdicts), total=len(verdicts), verdicts=out)


def _generate(folder, req: GenerateRequest) -> OverviewResponse:
    from inslab import io
    from inslab.instructor import InstructorError, sheets
    from inslab.instructor.store import ClassFolder
    from inslab.instructor.variants import check_ranges, draw_class

    try:
        ranges = check_ranges(folder.meta.get("ranges") or {})
        draw = draw_class(req.students, req.seed, ranges, req.lang)
    except InstructorError as exc:
        raise S.LabError(exc.message, status=422) from None
    with io.staged_dir(folder.path) as stage:
        sheets.build_class(stage, draw, seed=req.seed, ranges=ranges, secret=folder.secret, pdf=False)
    return _overview(ClassFolder(folder.path))
