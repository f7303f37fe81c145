"""HTML to PDF with headless Chromium's print engine (driven through playwright).

One source, two outputs: a document is written once as HTML (with CSS ``@page`` and
``@media print`` rules for paper) and :func:`html_to_pdf` typesets that same file for print.
No layout is done here; Chromium does it (MathML Core, tables broken across pages with their
``thead`` repeated, ``break-inside: avoid`` figures), and adds the running header and footer
given as HTML templates (Chromium fills the elements of class ``pageNumber``, ``totalPages``,
``title``, ``date``).

The browser is found by :func:`find_chromium`: the environment variable ``INSLAB_CHROMIUM``
(a path or a command name), then ``/usr/bin/chromium``, then ``chromium``,
``chromium-browser``, ``google-chrome`` on ``PATH``. A machine without it raises
:class:`PdfEngineMissing` (exit code 2 on the command line) with a message naming what is
missing and how to get it.
"""
from __future__ import annotations

import os
import shutil
from pathlib import Path

#: where the browser is looked for, after ``$INSLAB_CHROMIUM``, in order
CANDIDATES = ("/usr/bin/chromium", "chromium", "chromium-browser", "google-chrome")
#: Chromium's command-line flags (``--no-sandbox``: containers and root shells have no user namespace)
CHROMIUM_ARGS = ("--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage")
HOW_TO_GET = ("install Chromium (Debian/Ubuntu: apt-get install chromium; other systems: any Chromium or "
              "Google Chrome) or set INSLAB_CHROMIUM to the browser's executable")
#: the default running footer: "page N / M", centred
DEFAULT_FOOTER = ('<div style="font-size:8px;width:100%;text-align:center;color:#555;">'
                  '<span class="pageNumber"></span> / <span class="totalPages"></span></div>')


class PdfEngineMissing(RuntimeError):
    """What a PDF needs (Chromium, or the ``playwright`` package that drives it) is absent.

    ``exit_code`` is 2 (a problem of the user's machine, not a bug).
    """

    exit_code = 2


def find_chromium() -> str:
    """The path of the Chromium (or Chrome) executable to print with.

    Returns
    -------
    str
        ``$INSLAB_CHROMIUM`` (a path, or a name looked up on ``PATH``) when it is set, else the
        first of :data:`CANDIDATES` that exists.

    Raises
    ------
    PdfEngineMissing
        ``$INSLAB_CHROMIUM`` names nothing executable, or none of the candidates is found.
    """
    env = os.environ.get("INSLAB_CHROMIUM", "").strip()
    if env:
        hit = env if (os.path.isfile(env) and os.access(env, os.X_OK)) else shutil.which(env)
        if not hit:
            raise PdfEngineMissing(f"INSLAB_CHROMIUM={env!r}: no such executable; expected the path of a Chromium "
                                   f"or Chrome browser (or unset it to search {', '.join(CANDIDATES)})")
        return hit
    for c in CANDIDATES:
        hit = c if (os.path.isabs(c) and os.path.isfile(c) and os.access(c, os.X_OK)) else shutil.which(c)
        if hit:
            return hit
    raise PdfEngineMissing(f"the PDF needs a Chromium browser and none was found ({', '.join(CANDIDATES)}); "
                           f"{HOW_TO_GET}")


def _playwright():
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        raise PdfEngineMissing("the PDF needs the Python package 'playwright' (it drives Chromium); "
                               "pip install playwright") from None
    return sync_playwright


class Printer:
    """One headless Chromium kept open for several prints (a context manager).

    >>> with Printer() as pr:                                  # doctest: +SKIP
    ...     pr.print(Path("a.html"), Path("a.pdf"))
    """

    def __init__(self, timeout_s: float = 120):
        self.timeout_ms = max(1.0, float(timeout_s)) * 1000.0
        self._pw = self._browser = None

    def __enter__(self) -> "Printer":
        exe = find_chromium()
        sync_playwright = _playwright()
        self._cm = sync_playwright()
        self._pw = self._cm.__enter__()
        try:
            self._browser = self._pw.chromium.launch(executable_path=exe, args=list(CHROMIUM_ARGS),
                                                     timeout=self.timeout_ms)
        except Exception as exc:  # a browser that is there but does not start
            self._cm.__exit__(None, None, None)
            raise PdfEngineMissing(f"Chromium ({exe}) did not start: {str(exc).splitlines()[0]}; "
                                   f"{HOW_TO_GET}") from None
        return self

    def __exit__(self, *exc) -> None:
        try:
            if self._browser is not None:
                self._browser.close()
        finally:
            self._cm.__exit__(*exc)

    def print(self, html_path: Path, pdf_path: Path, *, title: str = "", header_html: str | None = None,
              footer_html: str | None = None) -> Path:
        """Print one HTML file to ``pdf_path`` (atomically); the arguments as :func:`html_to_pdf`'s."""
        from inslab import io

        html_path, pdf_path = Path(html_path), Path(pdf_path)
        if not html_path.is_file():
            raise FileNotFoundError(2, "no such HTML file", str(html_path))
        page = self._browser.new_page()
        try:
            page.set_default_timeout(self.timeout_ms)
            page.goto(html_path.resolve().as_uri(), wait_until="load", timeout=self.timeout_ms)
            if title:
                page.evaluate("t => { document.title = t; }", title)
            data = page.pdf(print_background=True, prefer_css_page_size=True, display_header_footer=True,
                            header_template=header_html if header_html is not None else "<span></span>",
                            footer_template=footer_html if footer_html is not None else DEFAULT_FOOTER,
                            outline=True, tagged=True)
        finally:
            page.close()
        with io.atomic_open(pdf_path, "wb") as fh:
            fh.write(data)
        return pdf_path


def html_to_pdf(html_path: Path, pdf_path: Path, *, title: str = "", header_html: str | None = None,
                footer_html: str | None = None, timeout_s: float = 120) -> Path:
    """Print an HTML file to PDF with headless Chromium; the PDF is written atomically.

    Parameters
    ----------
    html_path : Path
        The document (opened as a ``file://`` URL, so relative links and images resolve).
    pdf_path : Path
        Where the PDF goes (a temporary sibling renamed over it on success).
    title : str
        The PDF's title (document metadata and the ``title`` class of the templates); default:
        the document's own ``<title>``.
    header_html, footer_html : str, optional
        Chromium header/footer templates (HTML with inline styles; elements of class
        ``pageNumber``, ``totalPages``, ``title``, ``date`` are filled per page). Default: no
        header, the footer :data:`DEFAULT_FOOTER` ("N / M").
    timeout_s : float
        Bound on starting the browser, loading and printing [s].

    Returns
    -------
    Path
        ``pdf_path``.

    Raises
    ------
    PdfEngineMissing
        No Chromium or no playwright (the message says what is missing and how to get it).
    FileNotFoundError
        ``html_path`` does not exist.
    """
    html_path = Path(html_path)
    if not html_path.is_file():
        raise FileNotFoundError(2, "no such HTML file", str(html_path))
    with Printer(timeout_s) as pr:
        return pr.print(html_path, pdf_path, title=title, header_html=header_html, footer_html=footer_html)
