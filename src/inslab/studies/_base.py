"""The study registry, :class:`Study` and :class:`StudyResult`, and the common output writing."""
from __future__ import annotations

import contextlib
import csv
import io as _stdio
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from inslab import io
from inslab.scenario import Scenario


class StudyUnavailable(RuntimeError):
    """A study cannot run because an optional model it needs is absent (the report then says
    so in the study's section; any other exception of a study fails the report)."""


@dataclass
class StudyResult:
    """What a study produced.

    Attributes
    ----------
    name : str
        The study's name.
    figures : list of Path
        PNG files written into the output folder.
    tables : dict
        ``{table_name: {column: list}}``; each is also written as ``outdir/<table_name>.csv``.
    data : dict
        JSON-able results, written (with the conclusions) as ``outdir/<name>.json``.
    conclusions_en, conclusions_ru : list of str
        Conclusion sentences whose numbers come from the run.
    methods_en, methods_ru : list of str
        What was done and on which scenario (stated, not concluded).
    captions : dict
        ``{figure_file_name: (caption_en, caption_ru)}``.
    table_titles : dict
        ``{table_name: (title_en, title_ru)}``.
    column_ru : dict
        Russian headers of table columns, ``{column: header_ru}`` (missing: the column name).
    cells_ru : dict
        Russian renderings of this study's own text cells, ``{cell_text: text_ru}`` (factor
        keys, units and the common identifiers are rendered by :func:`inslab.lang.cell`).
    """

    name: str
    figures: list = field(default_factory=list)
    tables: dict = field(default_factory=dict)
    data: dict = field(default_factory=dict)
    conclusions_en: list = field(default_factory=list)
    conclusions_ru: list = field(default_factory=list)
    methods_en: list = field(default_factory=list)
    methods_ru: list = field(default_factory=list)
    captions: dict = field(default_factory=dict)
    table_titles: dict = field(default_factory=dict)
    column_ru: dict = field(default_factory=dict)
    cells_ru: dict = field(default_factory=dict)

    def conclude(self, en: str, ru: str) -> None:
        """Add one conclusion in both languages."""
        self.conclusions_en.append(en)
        self.conclusions_ru.append(ru)

    def method(self, en: str, ru: str) -> None:
        """Add one statement of method in both languages."""
        self.methods_en.append(en)
        self.methods_ru.append(ru)

    def add_table(self, name: str, columns: dict, title_en: str, title_ru: str,
                  column_ru: dict | None = None) -> None:
        """Add a table (columns of equal length; numbers or strings)."""
        lengths = {len(v) for v in columns.values()}
        if len(lengths) > 1:
            raise ValueError(f"table {name!r}: columns of different lengths {sorted(lengths)}")
        self.tables[name] = {k: [_plain(x) for x in v] for k, v in columns.items()}
        self.table_titles[name] = (title_en, title_ru)
        if column_ru:
            self.column_ru.update(column_ru)

    def add_figure(self, path: Path, caption_en: str, caption_ru: str) -> None:
        path = Path(path)
        self.figures.append(path)
        self.captions[path.name] = (caption_en, caption_ru)


def _plain(x):
    if isinstance(x, (np.floating,)):
        return float(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


def _cell(x) -> str:
    if x is None:
        return ""
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    if isinstance(x, (float, np.floating)):
        v = float(x)
        return "" if not math.isfinite(v) else f"{v + 0.0:.10g}"
    return str(x)


def write_table(path, columns: dict) -> Path:
    """A table of mixed columns (numbers, strings) as CSV, atomically."""
    names = list(columns)
    n = len(next(iter(columns.values()))) if columns else 0
    buf = _stdio.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(names)
    for i in range(n):
        w.writerow([_cell(columns[c][i]) for c in names])
    return io.write_text(path, buf.getvalue())


@dataclass(frozen=True)
class Study:
    """One laboratory study.

    Attributes
    ----------
    name : str
    task : tuple of int
        The manual's task numbers (docs/specification.md §7).
    title_en, title_ru : str
    summary_en, summary_ru : str
        What the study does and its built-in scenario.
    make_default : callable
        ``make_default(quick) -> Scenario``: the built-in default scenario.
    runner : callable
        ``runner(scenario, ctx) -> StudyResult`` with ``ctx`` a :class:`Context`.
    in_report : bool
        Whether ``inslab report`` runs the study by default (:func:`report_studies`); a study
        beyond the manual (e.g. ``aided``) may stay out of the report and still be run by name.
    """

    name: str
    task: tuple
    title_en: str
    title_ru: str
    summary_en: str
    summary_ru: str
    make_default: Callable[[bool], Scenario] = field(repr=False)
    runner: Callable[..., StudyResult] = field(repr=False)
    in_report: bool = True

    def default_scenario(self, quick: bool = False) -> Scenario:
        """The study's built-in scenario (the reduced form with ``quick``)."""
        return self.make_default(quick)

    def run(self, scenario: Scenario | None = None, outdir=".", quick: bool = False, *,
            lang: str = "en", executor=None, progress=None, **options: Any) -> StudyResult:
        """Run the study and write its figures, tables (CSV) and ``<name>.json`` into ``outdir``.

        Parameters
        ----------
        scenario : Scenario, optional
            The user's scenario; None for the study's built-in one. How a study uses a
            user's scenario (its start point, Earth, step and computer model, usually) is
            stated in its ``methods``.
        outdir : path
            Output folder (created).
        quick : bool
            The reduced form (shorter runs, coarser steps, fewer members): seconds.
        lang : "en" or "ru"
            Language of the text inside the figures.
        executor : optional
            Where the study's large member runs go: None or :class:`inslab.batch.InProcess`
            (here), or :class:`inslab.distributed.DaskExecutor` (a Dask cluster); the results
            are the same bits.
        progress : callable, optional
            ``progress(description, members) -> bar``, a bar being ``bar(done, members)``
            with ``close()`` (:class:`inslab.distributed.MemberProgress`); None: no progress.
        **options
            Study-specific options (e.g. ``spec=`` for ``requirements``).
        """
        if lang not in ("en", "ru"):
            raise ValueError(f"lang: expected 'en' or 'ru', got {lang!r}")
        outdir = Path(outdir)
        outdir.mkdir(parents=True, exist_ok=True)
        user = scenario is not None
        if user and not isinstance(scenario, Scenario):
            from inslab.config import load_scenario

            scenario = load_scenario(scenario)
        base = scenario if user else self.default_scenario(quick)
        ctx = Context(outdir=outdir, quick=quick, lang=lang, user_scenario=user, options=options,
                      executor=executor, progress_factory=progress)
        res = self.runner(base, ctx)
        for tname, cols in res.tables.items():
            write_table(outdir / f"{tname}.csv", cols)
        doc = dict(res.data)
        doc.setdefault("study", self.name)
        doc.setdefault("task", list(self.task))
        doc.setdefault("quick", quick)
        doc.setdefault("figures", [p.name for p in res.figures])
        doc.setdefault("tables", {k: f"{k}.csv" for k in res.tables})
        doc.setdefault("methods_en", res.methods_en)
        doc.setdefault("methods_ru", res.methods_ru)
        doc.setdefault("conclusions_en", res.conclusions_en)
        doc.setdefault("conclusions_ru", res.conclusions_ru)
        io.write_json(outdir / f"{self.name}.json", doc)
        return res


@dataclass
class Context:
    """What a study's runner gets besides the scenario."""

    outdir: Path
    quick: bool
    lang: str = "en"
    user_scenario: bool = False
    options: dict = field(default_factory=dict)
    #: where the large member runs go (None: in-process; see :meth:`Study.run`)
    executor: Any = None
    #: ``progress_factory(description, members) -> bar`` (None: no progress bars)
    progress_factory: Callable[[str, int], Any] | None = None

    def t(self, en: str, ru: str) -> str:
        """Figure text in the context's language."""
        return ru if self.lang == "ru" else en

    @contextlib.contextmanager
    def members_progress(self, description: str, members: int):
        """A ``progress(done, members)`` callable for a run of ``members`` members (a no-op
        without a progress factory), closed at the end of the block."""
        if self.progress_factory is None or members < 1:
            yield None
            return
        bar = self.progress_factory(description, members)
        try:
            yield bar
        finally:
            bar.close()


#: the registry: study name -> Study
STUDIES: dict[str, Study] = {}


def report_studies() -> list[str]:
    """The names of the studies ``inslab report`` runs by default (those with ``in_report``)."""
    return [name for name, st in STUDIES.items() if st.in_report]


def register(study: Study) -> Study:
    """Add a study to :data:`STUDIES` (its name must be new)."""
    if study.name in STUDIES:
        raise ValueError(f"study {study.name!r} is already registered")
    STUDIES[study.name] = study
    return study
