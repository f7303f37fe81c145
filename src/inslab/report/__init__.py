"""The laboratory report: every study run, then ``report.html`` and ``report.pdf`` from one source.

:func:`build_report` runs the studies of :data:`inslab.studies.STUDIES` (each into
``outdir/<study>/``) and writes a report structured as the laboratory work asks
(docs/specification.md §7): the goal of the work, the system with its equations (ideal and real
operation, the derived error equations, the closed forms, the 802M figures; numbered per
section, MathML from the LaTeX of :mod:`inslab.report_math`), for each task its figures, tables
and conclusions (numbered per section and referred to by number), the answers to the 12
control questions, and overall conclusions. Both languages come from one Jinja2 template
(``templates/report.html.j2``) with the strings of :mod:`inslab.report.text`. The HTML is
self-contained (figures embedded as base64 PNG, formulas as MathML); the PDF is the same HTML
printed by headless Chromium (:mod:`inslab.report.render`, :mod:`inslab.pdf`): A4, running
header with the work, the page's section (task) and the page number, tables broken across pages with their header
repeated, figures kept with their captions, the contents with page numbers.

The modules: :mod:`.text` (the words), :mod:`.content` (studies run, tables, numbering, the
template's context), :mod:`.render` (HTML, PDF).
"""
from __future__ import annotations

import warnings
from pathlib import Path

from inslab.report.content import (_coriolis_note, _context, _fmt_cell, _run_studies, _table_view,  # noqa: F401
                                   control_questions, section_headings)
from inslab.report.render import render_html, section_pages, write_html_and_pdf  # noqa: F401
from inslab.report.text import (FACTOR_LIST, GOAL, LANGS, OVERALL, QUESTIONS, SECTION_IDS, STRINGS,  # noqa: F401
                                SYSTEM_TEXT)


class PdfSkippedWarning(UserWarning):
    """The report's PDF was not written because Chromium (or playwright) is missing."""


def build_report(scenario=None, outdir="report", lang: str = "en", quick: bool = False,
                 studies=None, *, executor=None, progress=None, pdf: bool | None = None) -> dict:
    """Run the studies and write ``outdir/report.html`` and ``outdir/report.pdf``.

    Parameters
    ----------
    scenario : Scenario, optional
        The user's scenario, passed to every study (each states how it uses it); None: each
        study's built-in scenario.
    outdir : path
        Output folder; each study writes into ``outdir/<study>/``.
    lang : "en" or "ru"
    quick : bool
        The reduced form of every study (seconds each).
    studies : list of str, optional
        Names of the studies to run (default: all of :data:`inslab.studies.STUDIES`, in order).
    executor, progress : optional
        Where the studies' large member runs go and their progress bars
        (:meth:`inslab.studies.Study.run`).
    pdf : bool or None
        None (default): the PDF when Chromium is found, else a :class:`PdfSkippedWarning` (the
        HTML is written either way); True: the PDF is required (the HTML is written, then
        :class:`inslab.pdf.PdfEngineMissing` is raised without Chromium); False: no PDF.

    Returns
    -------
    dict
        ``{"html": path, "pdf": path or None, <study>: its output folder, ...}``, and
        ``"pdf_missing"``: the message (str) when the PDF was skipped for want of Chromium.
    """
    from inslab.pdf import PdfEngineMissing
    from inslab.studies import STUDIES, report_studies

    if lang not in LANGS:
        raise ValueError(f"lang: expected one of {', '.join(LANGS)}, got {lang!r}")
    names = report_studies() if studies is None else list(studies)
    unknown = [n for n in names if n not in STUDIES]
    if unknown:
        raise ValueError(f"unknown studies {unknown}; expected some of {', '.join(STUDIES)}")
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    results = _run_studies(scenario, outdir, lang, quick, names, executor, progress)
    ctx = _context(results, lang, quick)
    html_path, pdf_path = outdir / "report.html", outdir / "report.pdf"
    paths: dict = {"html": html_path, "pdf": None}
    if pdf is False:
        from inslab import io

        io.write_text(html_path, render_html(ctx))
    else:
        try:
            write_html_and_pdf(ctx, html_path, pdf_path)
            paths["pdf"] = pdf_path
        except PdfEngineMissing as exc:
            if pdf:
                raise
            paths["pdf_missing"] = str(exc)
            warnings.warn(PdfSkippedWarning(f"report.pdf not written: {exc}"), stacklevel=2)
    for name in names:
        paths[name] = outdir / name
    return paths
