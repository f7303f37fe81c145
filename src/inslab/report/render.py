"""The report's two outputs from one source: the HTML from the template, and the PDF as that same
HTML printed by headless Chromium (:func:`inslab.pdf.html_to_pdf`).

The PDF's table of contents carries page numbers: the document is printed once, the page of
each section is read from the PDF's outline (Chromium writes one bookmark per heading; pypdf
reads it), the numbers are written into the HTML and it is printed again (the numbers occupy a
fixed-width box, so the second pass does not move anything; it is checked, and repeated at most
twice more if it did). CSS ``target-counter()`` would do this in one pass but Chromium does not
implement it. The written ``report.html`` is the file that was printed (the page numbers are
hidden on screen).

The running header names the section (task) of each page. Chromium's header template is the same
on every page of one print, so the report is printed without one; a second, tiny document of
as many A4 pages holds only the headers (page k: the work's title, the heading of the section
page k belongs to, "page k / n") and is printed by the same browser; pypdf lays its page k over
the report's page k (:func:`stamp_headers`). The report's page objects are kept, so the outline
(bookmarks), the links and the contents' numbers are untouched, and the page numbers are global.
"""
from __future__ import annotations

import functools
import html as _html
import re
from pathlib import Path

from inslab import io


@functools.lru_cache(maxsize=1)
def _template():
    """The report's compiled template (one per process: a report renders it twice, the second
    time with the contents' page numbers)."""
    import jinja2

    env = jinja2.Environment(loader=jinja2.PackageLoader("inslab", "templates"),
                             autoescape=jinja2.select_autoescape(["html", "j2"]), trim_blocks=False,
                             lstrip_blocks=False, keep_trailing_newline=True)
    return env.get_template("report.html.j2")


def render_html(ctx: dict, toc_pages: dict | None = None) -> str:
    """The report's HTML from the template (``toc_pages``: section id -> page number, for print)."""
    return _template().render(**ctx, toc_pages=toc_pages or {})


def _norm(t: str) -> str:
    """A heading without white space: Chromium's bookmark titles lose the space at a line break."""
    return re.sub(r"\s+", "", _html.unescape(t))


def section_pages(pdf_path: Path, sections: list[dict]) -> dict[str, int]:
    """The page (1-based) of each section's heading in a printed report, from the PDF's outline.

    A heading not found in the outline is looked for in the pages' text (after the contents'
    own page); one found nowhere is left out.
    """
    from pypdf import PdfReader

    reader = PdfReader(str(pdf_path))
    by_title: dict[str, int] = {}

    def walk(items):
        for it in items:
            if isinstance(it, list):
                walk(it)
            else:
                try:
                    by_title.setdefault(_norm(it.title), reader.get_destination_page_number(it) + 1)
                except Exception:  # a bookmark without a page
                    pass

    walk(reader.outline)
    out, texts = {}, None
    for sec in sections:
        h = _norm(sec["heading"])
        if h in by_title:
            out[sec["id"]] = by_title[h]
            continue
        if texts is None:
            texts = [_norm(p.extract_text() or "") for p in reader.pages]
        start = max(out.values(), default=1)
        for k in range(start, len(texts)):
            if h in texts[k]:
                out[sec["id"]] = k + 1
                break
    return out


#: the running header's box on the page: A4 [mm], the left and right page margins of the template's
#: ``@page`` rule [mm], and its top edge and height inside the 20 mm top margin [mm]
_PAGE_MM, _SIDES_MM, _HEADER_MM = (210.0, 297.0), (20.0, 16.0), (7.0, 11.0)


def page_sections(pages: dict[str, int], sections: list[dict], n: int) -> list[dict | None]:
    """The section each of the ``n`` pages is headed with: the first section that starts on the page,
    else the one that goes on (the last one started before it); None on page 1 (the title and the
    contents)."""
    order = sorted(((pages[s["id"]], k) for k, s in enumerate(sections) if s["id"] in pages))
    out, cur = [], None
    for page in range(1, n + 1):
        here = [sections[k] for p, k in order if p == page]
        shown = here[0] if here else cur  # the first section that starts on the page, else the one going on
        cur = here[-1] if here else cur  # what goes on over the next pages: the last one started here
        out.append(shown if page > 1 else None)  # page 1: the title page with the contents
    return out


def header_pages_html(ctx: dict, pages: dict[str, int], n: int) -> str:
    """An ``n``-page A4 document holding only the running headers, one page per report page.

    Page k carries the work's title, the heading of the section (task) page k belongs to, and
    "page k / n"; it is laid over page k of the printed report (:func:`stamp_headers`). Chromium's
    own header template is the same on every page of a print and cannot name the section.
    """
    s = ctx["s"]
    (w, h), (left, right), (top, height) = _PAGE_MM, _SIDES_MM, _HEADER_MM
    css = (f"@page {{ size: {w}mm {h}mm; margin: 0; }} html, body {{ margin: 0; padding: 0; }} "
           f".pg {{ position: relative; width: {w}mm; height: {h - 0.5}mm; overflow: hidden; break-after: page; }} "
           f".pg:last-child {{ break-after: auto; }} "
           f".hd {{ position: absolute; left: {left}mm; right: {right}mm; top: {top}mm; height: {height}mm; "
           "display: flex; align-items: flex-end; justify-content: space-between; gap: 4mm; "
           "font-family: 'DejaVu Sans', sans-serif; font-size: 7pt; line-height: 1.2; color: #555; "
           "border-bottom: 0.5px solid #aaa; padding-bottom: 1mm; box-sizing: border-box; } "
           ".hd .no { white-space: nowrap; }")
    body = []
    for k, sec in enumerate(page_sections(pages, ctx["sections"], n), 1):
        what = _html.escape(s["pdf_header"]) + (f" · {_html.escape(sec['heading'])}" if sec else "")
        body.append(f'<div class="pg"><div class="hd"><span>{what}</span>'
                    f'<span class="no">{_html.escape(s["page"])} {k} / {n}</span></div></div>')
    return (f'<!DOCTYPE html><html lang="{ctx["lang"]}"><head><meta charset="utf-8"><style>{css}</style></head>'
            f'<body>{"".join(body)}</body></html>')


def stamp_headers(report_pdf: Path, headers_pdf: Path, out_pdf: Path) -> None:
    """Lay page k of ``headers_pdf`` over page k of ``report_pdf`` and write ``out_pdf``.

    The report's page objects are kept (the headers are merged into them), so its outline
    (bookmarks), links and the contents' page numbers stay as they were.
    """
    from pypdf import PdfReader, PdfWriter

    heads = PdfReader(str(headers_pdf))
    writer = PdfWriter(clone_from=str(report_pdf))
    if len(heads.pages) != len(writer.pages):
        raise RuntimeError(f"running headers: {len(heads.pages)} header pages for {len(writer.pages)} report pages")
    for page, head in zip(writer.pages, heads.pages):
        page.merge_page(head, over=True)
    with io.atomic_open(out_pdf, "wb") as fh:
        writer.write(fh)


def write_html_and_pdf(ctx: dict, html_path: Path, pdf_path: Path, *, timeout_s: float = 240) -> dict[str, int]:
    """Write ``report.html`` and print it to ``report.pdf`` with the contents' page numbers filled.

    Returns the section pages. Raises :class:`inslab.pdf.PdfEngineMissing` when there is no
    Chromium (``report.html`` is written first, without page numbers).
    """
    from inslab.pdf import Printer

    io.write_text(html_path, render_html(ctx))
    tmp = pdf_path.with_name(f".{pdf_path.name}.pass.pdf")
    head_html = pdf_path.with_name(f".{pdf_path.name}.headers.html")
    head_pdf = pdf_path.with_name(f".{pdf_path.name}.headers.pdf")
    opts = {"title": ctx["s"]["title"], "header_html": "<span></span>", "footer_html": "<span></span>"}
    try:
        with Printer(timeout_s) as pr:
            pr.print(html_path, tmp, **opts)
            pages = section_pages(tmp, ctx["sections"])
            for _ in range(3):
                io.write_text(html_path, render_html(ctx, pages))
                pr.print(html_path, tmp, **opts)
                again = section_pages(tmp, ctx["sections"])
                if again == pages:
                    break
                pages = again
            from pypdf import PdfReader

            n = len(PdfReader(str(tmp)).pages)
            io.write_text(head_html, header_pages_html(ctx, pages, n))
            pr.print(head_html, head_pdf, **opts)
        stamp_headers(tmp, head_pdf, pdf_path)
    finally:
        for f in (tmp, head_html, head_pdf):
            f.unlink(missing_ok=True)
    return pages
