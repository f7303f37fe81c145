"""The report's two outputs from one source: the HTML from the template, and the PDF as that same
HTML printed by headless Chromium (:func:`inslab.pdf.html_to_pdf`).

The PDF's table of contents carries page numbers: the document is printed once, the page of
each section is read from the PDF's outline (Chromium writes one bookmark per heading; pypdf
reads it), the numbers are written into the HTML and it is printed again (the numbers occupy a
fixed-width box, so the second pass does not move anything; it is checked, and repeated at most
twice more if it did). CSS ``target-counter()`` would do this in one pass but Chromium does not
implement it. The written ``report.html`` is the file that was printed (the page numbers are
hidden on screen).
"""
from __future__ import annotations

import html as _html
import re
from pathlib import Path

from inslab import io


def render_html(ctx: dict, toc_pages: dict | None = None) -> str:
    """The report's HTML from the template (``toc_pages``: section id -> page number, for print)."""
    import jinja2

    env = jinja2.Environment(loader=jinja2.PackageLoader("inslab", "templates"),
                             autoescape=jinja2.select_autoescape(["html", "j2"]), trim_blocks=False,
                             lstrip_blocks=False, keep_trailing_newline=True)
    return env.get_template("report.html.j2").render(**ctx, toc_pages=toc_pages or {})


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


def _header(ctx) -> str:
    s = ctx["s"]
    style = "font-family:'DejaVu Sans',sans-serif;font-size:7.5pt;color:#555;width:100%;margin:0 16mm 0 20mm;" \
            "display:flex;justify-content:space-between;border-bottom:0.5px solid #aaa;padding-bottom:1mm;"
    return (f'<div style="{style}"><span>{_html.escape(s["pdf_header"])}</span>'
            f'<span>{_html.escape(s["page"])} <span class="pageNumber"></span> / <span class="totalPages"></span>'
            f'</span></div>')


def write_html_and_pdf(ctx: dict, html_path: Path, pdf_path: Path, *, timeout_s: float = 240) -> dict[str, int]:
    """Write ``report.html`` and print it to ``report.pdf`` with the contents' page numbers filled.

    Returns the section pages. Raises :class:`inslab.pdf.PdfEngineMissing` when there is no
    Chromium (``report.html`` is written first, without page numbers).
    """
    from inslab.pdf import Printer

    io.write_text(html_path, render_html(ctx))
    tmp = pdf_path.with_name(f".{pdf_path.name}.pass.pdf")
    opts = {"title": ctx["s"]["title"], "header_html": _header(ctx), "footer_html": "<span></span>"}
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
        tmp.replace(pdf_path)
    finally:
        tmp.unlink(missing_ok=True)
    return pages
