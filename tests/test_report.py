"""The laboratory report (inslab.report): HTML and PDF in English and Russian, quick studies
(the PDF's typesetting: tests/test_report_pdf.py)."""
import html
import re

import pytest

from inslab.report import QUESTIONS, build_report, control_questions, section_headings
from inslab.studies import STUDIES, report_studies


from _report_cache import full_report, have_pdf_engine


def _plain(html_text: str) -> str:
    """The text of an HTML page: tags removed (a number's integer and fraction parts sit in two
    spans, for the alignment on the separator), entities decoded."""
    return html.unescape(re.sub(r"<[^>]+>", "", html_text))


@pytest.fixture(scope="module", params=["en", "ru"])
def report(request):
    lang = request.param
    return lang, full_report(lang)


def test_both_files_written(report):
    lang, paths = report
    assert paths["html"].name == "report.html" and paths["html"].stat().st_size > 100_000
    if have_pdf_engine():
        assert paths["pdf"].name == "report.pdf" and paths["pdf"].exists()
    else:
        assert paths["pdf"] is None and "Chromium" in paths["pdf_missing"]
    for name in report_studies():
        assert paths[name].is_dir()
        assert (paths[name] / f"{name}.json").exists(), name  # every chapter, the I-21 one too


def test_html_sections_questions_images(report):
    lang, paths = report
    text = paths["html"].read_text(encoding="utf-8")
    plain = html.unescape(text)
    for h in section_headings(lang):
        assert h in plain, h
    qs = control_questions(lang)
    assert len(qs) == 12
    for q in qs:
        assert q in plain, q
    # self-contained: every figure embedded, no file references
    n_img = len(re.findall(r'<img src="data:image/png;base64,[A-Za-z0-9+/=]{200,}"', text))
    n_fig = sum(len(list(paths[name].glob("*.png"))) for name in report_studies())
    assert n_img == n_fig and n_img >= 15
    assert 'src="http' not in text and '<link' not in text
    assert f'<html lang="{lang}">' in text
    if lang == "ru":
        assert "Цель работы" in plain and "Выводы по работе" in plain


def test_pdf_is_a_pdf_with_many_pages(report):
    lang, paths = report
    if not have_pdf_engine():
        pytest.skip("no Chromium")
    data = paths["pdf"].read_bytes()
    assert data.startswith(b"%PDF")
    pages = len(re.findall(rb"/Type\s*/Page(?!s)", data))
    # title + goal/system + one section per study (figures, tables) + questions/conclusions
    assert pages > 20
    assert data.rstrip().endswith(b"%%EOF")


def test_questions_answered_in_both_languages():
    for lang in ("en", "ru"):
        assert len(QUESTIONS[lang]) == 12
        for q, a in QUESTIONS[lang]:
            assert q.endswith("?") and len(a) > 80


def test_report_subset_and_unavailable_study(tmp_path, monkeypatch):
    import inslab.studies.i21 as i21

    # an optional model that is absent is the one failure the report states instead of failing
    monkeypatch.setattr(i21, "_geo", lambda: (None, "absent"))
    paths = build_report(None, tmp_path, lang="en", quick=True, studies=["gravity", "i21"])
    plain = html.unescape(paths["html"].read_text(encoding="utf-8"))
    assert "the I-21 model is not available" in plain
    for h in section_headings("en", ["gravity", "i21"]):
        assert h in plain
    if have_pdf_engine():
        assert paths["pdf"].read_bytes().startswith(b"%PDF")
    with pytest.raises(ValueError):
        build_report(None, tmp_path, lang="fr", quick=True)
    with pytest.raises(ValueError):
        build_report(None, tmp_path, quick=True, studies=["nope"])


def test_a_failing_study_fails_the_report(tmp_path, monkeypatch):
    """Any exception of a study other than StudyUnavailable propagates: the report must not
    be written around a broken study."""
    from dataclasses import replace

    import inslab.studies._base as base

    def broken(scenario, ctx):
        raise FloatingPointError("the gravity study diverged")

    monkeypatch.setitem(base.STUDIES, "gravity", replace(STUDIES["gravity"], runner=broken))
    with pytest.raises(FloatingPointError, match="diverged"):
        build_report(None, tmp_path, lang="en", quick=True, studies=["gravity"])
    assert not (tmp_path / "report.html").exists()


def test_report_numbers_are_the_studies_numbers(tmp_path):
    """The numbers the report prints come from the studies, in the units it names: every
    conclusion of each study verbatim, every cell of the tables at 4 significant digits, and
    the report's own Coriolis remark in km (the coriolis study's parked radial_max_m / 1000)."""
    from inslab.studies._common import num

    paths = build_report(None, tmp_path, lang="en", quick=True, studies=["gravity", "coriolis"], pdf=False)
    plain = _plain(paths["html"].read_text(encoding="utf-8"))
    res = {name: STUDIES[name].run(None, tmp_path / f"again_{name}", quick=True) for name in ("gravity", "coriolis")}
    for name, r in res.items():
        for c in r.conclusions_en:
            assert c in plain, c
        for tname, cols in r.tables.items():
            for col, values in cols.items():
                for v in values:
                    if isinstance(v, float):
                        assert num(v, 4, "en") in plain, (tname, col, v)
    c = res["coriolis"].tables["coriolis_cases"]
    km = c["radial_max_m"][c["speed_mps"].index(0.0)] / 1000.0
    assert km > 10.0
    assert f"Without it the position error reaches {num(km, 3, 'en')} km even parked" in plain
