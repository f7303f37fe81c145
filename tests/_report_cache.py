"""One quick report per language per test session, shared by tests/test_report*.py (a full
quick report takes minutes here; building it once per language keeps the three files' cost
at that of one)."""
from __future__ import annotations

import atexit
import os
import shutil
import tempfile
from functools import lru_cache
from pathlib import Path

import pytest

_ROOT = Path(tempfile.mkdtemp(prefix="inslab_report_"))
atexit.register(shutil.rmtree, _ROOT, True)


def have_pdf_engine() -> bool:
    """Chromium and poppler's pdftotext/pdftoppm are there (INSLAB_REQUIRE_BROWSER=1: they must be)."""
    from inslab.pdf import PdfEngineMissing, find_chromium

    try:
        find_chromium()
        ok = shutil.which("pdftotext") is not None and shutil.which("pdftoppm") is not None
    except PdfEngineMissing:
        ok = False
    if not ok and os.environ.get("INSLAB_REQUIRE_BROWSER") == "1":
        raise RuntimeError("INSLAB_REQUIRE_BROWSER=1 but Chromium or poppler-utils (pdftotext) is missing")
    return ok


def need_pdf_engine():
    if not have_pdf_engine():
        pytest.skip("no Chromium or no poppler-utils")


@lru_cache(maxsize=None)
def full_report(lang: str) -> dict:
    """``build_report(None, <tmp>, lang=lang, quick=True)`` (all studies), built once."""
    from inslab.report import build_report

    return build_report(None, _ROOT / f"report_{lang}", lang=lang, quick=True)
