"""The report as a printed document (inslab.pdf, inslab.report_math, inslab.report.render).

The PDF is read back with poppler (pdftotext for the text and the word boxes, pdftoppm for
images of the pages) and the HTML in Chromium, independently of the code that wrote them:
full names and captions in the PDF's text, the formulas as MathML and, in the PDF, as laid-out
mathematics (math italic symbols, numerators stacked over denominators), the contents' page
numbers against the pages the headings are really on, the running header on every page, the
numbers of every table column aligned on the decimal separator, the Russian decimal comma, and
the error equations equal to the SymPy derivation's LaTeX.
"""
import html
import json
import os
import re
import shutil
import stat
import subprocess

import pytest

from _report_cache import full_report, have_pdf_engine, need_pdf_engine
from inslab import pdf as P
from inslab import report_math as RM
from inslab.report import FACTOR_LIST, STRINGS, section_headings

LANGS = ("en", "ru")
#: sizes of the full quick report (all studies) below which a check would say little
MIN_PAGES, MIN_NAMES, MIN_CAPTIONS, MIN_CELLS, MIN_COLUMNS = 30, 100, 30, 300, 50


def _run(cmd) -> str:
    return subprocess.run(cmd, check=True, capture_output=True, timeout=180).stdout.decode("utf-8")


def _pages(pdf) -> list[str]:
    """The text of each page (pdftotext, reading order)."""
    return _run(["pdftotext", "-enc", "UTF-8", str(pdf), "-"]).split("\f")[:-1]


def _band(pdf, top_pt: float, height_pt: float) -> list[str]:
    """The text of each page within a horizontal band [pt from the top edge] (pdftotext's crop box)."""
    return _run(["pdftotext", "-enc", "UTF-8", "-x", "0", "-y", str(top_pt), "-W", "600", "-H", str(height_pt),
                 str(pdf), "-"]).split("\f")[:-1]


#: the running header lies in the 20 mm top margin of the A4 page: 20 mm = 56.7 pt
HEADER_BAND, BODY_BAND = (0, 56), (57, 842 - 57)


def _squash(s: str) -> str:
    """Text without white space and hyphens (pdftotext joins a word hyphenated at a line's end)."""
    return re.sub(r"[\s\-]+", "", html.unescape(s))


def _strip(s: str) -> str:
    return html.unescape(re.sub(r"<[^>]+>", "", s))


def _where_it_differs(q: str, flat: str) -> str:
    """The first place where ``q`` stops matching ``flat``: q's text there and the PDF's."""
    k = max(i for i in range(len(q) + 1) if q[:i] in flat)
    j = flat.find(q[max(0, k - 30):k])
    return f"expected ...{q[max(0, k - 30):k + 30]}... PDF ...{flat[j:j + 60]}..."


def _in_order(ws: list[str], index: dict, gap: int = 40) -> bool:
    """The words ``ws`` occur in this order in the document's words (``index``: word -> positions),
    each at most ``gap`` words after the one before."""
    def from_(i, pos):
        if i == len(ws):
            return True
        return any(from_(i + 1, q) for q in index.get(ws[i], ()) if pos < q <= pos + gap)

    return any(from_(1, q) for q in index.get(ws[0], ()))


# -- inslab.pdf ------------------------------------------------------------------------------
def _fake_exe(path):
    path.write_text("#!/bin/sh\nexit 0\n")
    path.chmod(path.stat().st_mode | stat.S_IXUSR)
    return path


def test_find_chromium_order_and_messages(tmp_path, monkeypatch):
    exe = _fake_exe(tmp_path / "mybrowser")
    monkeypatch.setenv("INSLAB_CHROMIUM", str(exe))
    assert P.find_chromium() == str(exe)  # 1. the environment variable, a path
    monkeypatch.setenv("PATH", str(tmp_path))
    monkeypatch.setenv("INSLAB_CHROMIUM", "mybrowser")
    assert P.find_chromium() == str(exe)  # ... or a name on PATH
    monkeypatch.setenv("INSLAB_CHROMIUM", "/no/such/browser")
    with pytest.raises(P.PdfEngineMissing) as e:
        P.find_chromium()
    assert "INSLAB_CHROMIUM='/no/such/browser'" in str(e.value) and e.value.exit_code == 2
    monkeypatch.delenv("INSLAB_CHROMIUM")
    # 2. the candidates in order: an absolute path, then names on PATH
    _fake_exe(tmp_path / "chromium-browser")
    _fake_exe(tmp_path / "google-chrome")
    monkeypatch.setattr(P, "CANDIDATES", ("/no/such/chromium", "chromium", "chromium-browser", "google-chrome"))
    assert P.find_chromium() == str(tmp_path / "chromium-browser")
    monkeypatch.setattr(P, "CANDIDATES", ("/no/such/chromium", "no-such-chromium"))
    with pytest.raises(P.PdfEngineMissing) as e:
        P.find_chromium()
    msg = str(e.value)
    assert "needs a Chromium browser" in msg and "apt-get install chromium" in msg and "INSLAB_CHROMIUM" in msg
    monkeypatch.undo()
    assert P.CANDIDATES == ("/usr/bin/chromium", "chromium", "chromium-browser", "google-chrome")


def test_html_to_pdf_header_pages_atomic(tmp_path):
    need_pdf_engine()
    src = tmp_path / "doc.html"
    src.write_text('<!DOCTYPE html><html><head><meta charset="utf-8"><title>T</title>'
                   '<style>@page { size: A4; margin: 25mm 20mm; } .p { break-before: page; }</style></head><body>'
                   '<p>first page</p><p class="p">second page <math><mfrac><mi>a</mi><mi>b</mi></mfrac></math></p>'
                   '<p class="p">third page</p></body></html>', encoding="utf-8")
    out = tmp_path / "doc.pdf"
    out.write_bytes(b"old")
    hdr = ('<div style="font-size:9px;width:100%;text-align:center">HDR <span class="pageNumber"></span>'
           ' of <span class="totalPages"></span></div>')
    assert P.html_to_pdf(src, out, title="My title", header_html=hdr, timeout_s=120) == out
    pages = _pages(out)
    assert len(pages) == 3
    for k, text in enumerate(pages, 1):
        assert f"HDR {k} of 3" in text and f"{k}/3" in _squash(text)  # the header and the default footer
    assert "second page" in pages[1]
    info = _run(["pdfinfo", str(out)])
    assert "Title:" in info and "My title" in info and "(A4)" in info
    assert sorted(p.name for p in tmp_path.iterdir()) == ["doc.html", "doc.pdf"]  # no temporary left
    with pytest.raises(FileNotFoundError):
        P.html_to_pdf(tmp_path / "nope.html", out)


def test_no_chromium_nothing_written(tmp_path, monkeypatch):
    src = tmp_path / "doc.html"
    src.write_text("<p>x</p>", encoding="utf-8")
    monkeypatch.setenv("INSLAB_CHROMIUM", str(tmp_path / "absent"))
    with pytest.raises(P.PdfEngineMissing):
        P.html_to_pdf(src, tmp_path / "doc.pdf")
    assert not (tmp_path / "doc.pdf").exists()


@pytest.fixture
def one_study(monkeypatch):
    """The report of one quick study (gravity) only, for the command line's tests."""
    import inslab.studies as S

    monkeypatch.setattr(S, "STUDIES", {"gravity": S.STUDIES["gravity"]})
    monkeypatch.setattr(S, "report_studies", lambda: ["gravity"])  # the report's default list


@pytest.mark.parametrize("flag, code", [(None, 0), ("--pdf", 2), ("--no-pdf", 0)])
def test_report_command_without_chromium(tmp_path, monkeypatch, capsys, one_study, flag, code):
    """No Chromium: report.html is written either way; by default a warning naming what is
    missing and how to get it (exit 0); --pdf asked for it: an error (exit 2); --no-pdf: silent."""
    from inslab.cli import run_cli

    monkeypatch.setenv("INSLAB_CHROMIUM", str(tmp_path / "absent-chromium"))
    out = tmp_path / "rep"
    args = ["report", "--quick", "--out", str(out)] + ([flag] if flag else [])
    assert run_cli(args) == code
    std = capsys.readouterr()
    err = std.err
    assert (out / "report.html").exists() and not (out / "report.pdf").exists()
    assert "Traceback" not in err + std.out
    if flag == "--no-pdf":
        assert "warning" not in err and "error" not in err
        return
    assert str(tmp_path / "absent-chromium") in err and "INSLAB_CHROMIUM" in err
    if flag == "--pdf":
        assert "error: --pdf: report.pdf not written: " in err and err.count("error:") == 1 and code == 2
    else:
        assert "warning: report.pdf not written" in err and "--no-pdf" in err


# -- the report's mathematics ----------------------------------------------------------------
def test_split_lines_join_back():
    for key in list(RM.EQUATIONS) + list(RM.ERROR_KEYS):
        tex = RM.latex(key)
        parts = RM.lines(tex)
        assert "".join(parts) == tex, key
        for p in parts[1:]:
            assert p.lstrip()[0] in "+-", (key, p)  # broken only before a top-level sign
    assert len(RM.lines(RM.latex("err_dv_xi"))) > 1  # the long ones are broken


def test_error_equations_are_the_derivations():
    """The report's error equations (the HTML's equations (2.12)-(2.19)) are the derivation's
    sympy.latex, derived afresh here, not a copy; the cache carries the current stamp."""
    from inslab.errormodel.symbolic import error_equations_latex

    derived = [f"{lhs} = {rhs}" for lhs, rhs in error_equations_latex()]
    cache = json.loads((RM._CACHE).read_text(encoding="utf-8"))
    assert cache["stamp"] == RM._derivation_stamp(), "run inslab.report_math.write_error_equation_cache()"
    text = full_report("en")["html"].read_text(encoding="utf-8")
    for key, tex in zip(RM.ERROR_KEYS, derived):
        m = re.search(rf'<div class="equation" id="eq-{key}" data-tex="([^"]*)">(.*?)<span class="eqno">', text, re.S)
        assert m, key
        assert html.unescape(m.group(1)) == tex, key
        parts = [html.unescape(a) for a in re.findall(r'<annotation encoding="application/x-tex">(.*?)</annotation>',
                                                       m.group(2), re.S)]
        assert _squash("".join(parts)) == _squash(tex), key  # the lines shown are that equation
        assert m.group(2).count("<math") == len(parts) >= 1
    assert "\\omega_{\\mathrm{dr}\\,x}" in derived[2] and "a_\\zeta \\alpha_x" in derived[1]


@pytest.mark.parametrize("lang", LANGS)
def test_html_formulas_are_mathml_and_numbered(lang):
    text = full_report(lang)["html"].read_text(encoding="utf-8")
    keys = [k for k in RM.EQUATIONS] + list(RM.ERROR_KEYS)
    found = re.findall(r'<div class="equation" id="eq-(\w+)" data-tex="([^"]*)">.*?<span class="eqno">\(([\d.]+)\)',
                       text, re.S)
    assert sorted(k for k, _, _ in found) == sorted(keys)
    assert [n for _, _, n in found] == [f"2.{i}" for i in range(1, len(found) + 1)]  # in order, per section
    for key, tex, _ in found:
        assert html.unescape(tex) == RM.latex(key, lang)
    for tag in ("<mfrac>", "<msqrt>", "<msub>", "<msup>", "<mover>"):
        assert tag in text, tag
    assert text.count("<math") >= 50
    # the plain-text formulas of before are gone from section 2; references point at equations
    system = text[text.index('id="system"'):text.index('id="task-')]
    assert "V_η/R_η" not in system and "ω_ξ = " not in system
    refs = re.findall(r'<a class="eqref" href="#eq-(\w+)">\(([\d.]+)\)</a>', text)
    assert len(refs) > 30 and all(dict((k, n) for k, _, n in found)[k] == n for k, n in refs)
    if lang == "ru":
        assert "<mn>84,4</mn>" in text and "<mn>84.4</mn>" not in text and "др" in text
    # the answers to the control questions state their formulas as MathML: the ones of section 2
    # with the very LaTeX of the displayed equation, none retyped as plain text
    answers = text[text.index('id="questions"'):text.index('id="conclusions"')]
    dds = re.findall(r"<dd>(.*?)</dd>", answers, re.S)
    assert len(dds) == 12
    shown = {k: html.unescape(tex) for k, tex, _ in found}
    for key in ("coriolis", "coordinates"):
        assert sum(f"<annotation encoding=\"application/x-tex\">{html.escape(shown[key], quote=False)}</annotation>"
                   in d for d in dds) == 1, key
    tex = [html.unescape(a) for d in dds for a in re.findall(r'<annotation encoding="application/x-tex">(.*?)</annotation>', d)]
    assert len(tex) >= 6 and all("<math" in dds[i] for i in (8, 9, 11))
    plain = _strip(re.sub(r"<math.*?</math>", "", answers, flags=re.S))
    for retyped in ("W_ξ =", "arctg(", "du/dt", "sin χ·N", "tg φ/R", "U sin φ", "{math:", "$"):
        assert retyped not in plain, retyped


# -- the PDF ---------------------------------------------------------------------------------
@pytest.fixture(scope="module", params=LANGS)
def printed(request):
    need_pdf_engine()
    lang = request.param
    paths = full_report(lang)
    return lang, paths, paths["html"].read_text(encoding="utf-8"), _pages(paths["pdf"])


def test_pdf_full_names_and_captions(printed):
    lang, paths, text, pages = printed
    flat = _squash("".join(pages))
    assert "…" not in "".join(pages) and "…" not in _strip(text)
    missing = [n for n in FACTOR_LIST[lang] if _squash(n) not in flat]
    assert not missing, missing[:5]
    # a table cell's wrapped lines interleave with the neighbouring cells in the PDF's reading
    # order: its words must all be there, in order, each within a row's worth of words
    words = "".join(pages).split()
    index = {}
    for k, w in enumerate(words):
        index.setdefault(w, []).append(k)
    cells = sorted({_strip(c) for c in re.findall(r'<td class="text">(.*?)</td>', text, re.S)})
    assert len(cells) > MIN_NAMES
    missing = [c for c in cells if c.split() and not _in_order(c.split(), index)]
    assert not missing, missing[:5]
    s = STRINGS[lang]
    caps = [_strip(c) for c in re.findall(r"<figcaption>(.*?)</figcaption>", text, re.S)]
    caps += [_strip(c) for c in re.findall(r"<caption>(.*?)</caption>", text, re.S)]
    assert len(caps) > MIN_CAPTIONS
    assert all(c.startswith((s["figure"], s["table"])) for c in caps)
    missing = [c for c in caps if _squash(c) not in flat]
    assert not missing, [_where_it_differs(_squash(c), flat) for c in missing[:3]]
    # the units of the tables in their own header row, in the language
    units = re.findall(r"<th>([^<]+)</th>", "".join(re.findall(r'<tr class="units">(.*?)</tr>', text, re.S)))
    assert set(units) & ({"km", "m", "m/s", "arcmin"} if lang == "en" else {"км", "м", "м/с", "угл. мин"})
    assert not re.search(r"[А-Яа-я]", "".join(units)) if lang == "en" else not re.search(r"[a-z]{2}", "".join(units))


def test_pdf_header_on_every_page_and_contents_pages(printed):
    lang, paths, text, pages = printed
    s = STRINGS[lang]
    n = len(pages)
    assert n > MIN_PAGES
    heads_txt, body = _band(paths["pdf"], *HEADER_BAND), _band(paths["pdf"], *BODY_BAND)
    assert len(heads_txt) == len(body) == n
    for k, p in enumerate(heads_txt, 1):  # in the header band: the work's title and "page k / n"
        assert _squash(s["pdf_header"]) in _squash(p), k
        assert _squash(f"{s['page']} {k} / {n}") in _squash(p), (k, p)
        assert _squash(f"{s['page']} {k} / {n}") not in _squash(body[k - 1]), k
    # the contents (page 1): every section with a page number; each heading really is there
    heads = section_headings(lang)
    sq = {h: _squash(h) for h in heads}
    toc, acc = {}, ""
    lines = _run(["pdftotext", "-layout", "-f", "1", "-l", "2", str(paths["pdf"]), "-"]).splitlines()
    for ln in lines:  # an entry: its heading (perhaps over several lines), then its page number
        acc += _squash(ln)
        hit = next((h for h in heads if h not in toc and acc.startswith(sq[h]) and acc[len(sq[h]):].isdigit()), None)
        if hit:
            toc[hit], acc = int(acc[len(sq[hit]):]), ""
        elif not any(q.startswith(acc) for q in sq.values()):
            acc = _squash(ln) if any(q.startswith(_squash(ln)) for q in sq.values()) else ""
    assert list(toc) == heads, f"contents: pages for {list(toc)} of {heads}"
    assert list(toc.values()) == sorted(toc.values())
    first = _squash(pages[0])
    end = first.find(sq[heads[-1]] + str(toc[heads[-1]]))
    assert end >= 0
    after_toc = first[end + len(sq[heads[-1]]):]
    first_body = _squash(body[0])
    after_toc_body = first_body[first_body.find(sq[heads[-1]] + str(toc[heads[-1]])) + len(sq[heads[-1]]):]
    start, last = {}, {}
    for h, page in toc.items():
        where = [k + 1 for k, p in enumerate(body) if sq[h] in (after_toc_body if k == 0 else _squash(p))]
        assert where and where[0] == page, (h, page, where)
        start.setdefault(page, h)  # the first section that starts on the page
        last[page] = h  # the last one: it goes on over the pages after it
    # the running header names the page's section: the first one starting on it, else the one going
    # on (none on page 1, the title and the contents); a task's number and title with it
    going_on = None
    for k in range(1, n + 1):
        current = start.get(k, going_on)
        going_on = last.get(k, going_on)
        hd = _squash(heads_txt[k - 1])
        if k == 1:
            assert not any(sq[h] in hd for h in heads), (k, heads_txt[0])
            continue
        assert sq[current] in hd, (k, current, heads_txt[k - 1])
        assert not any(sq[h] in hd for h in heads if h != current and not sq[current].startswith(sq[h])), k
    tasks = [h for h in heads if re.match(r"\d+\. (Task|Задание)", h)]
    assert len(tasks) >= 5 and all(any(sq[h] in _squash(x) for x in heads_txt) for h in tasks)


def test_pdf_formulas_are_typeset(printed):
    """Math italic symbols, and the fractions of (2.3) laid out: each V over its R, same column."""
    lang, paths, text, pages = printed
    sec2 = "".join(pages[:4])
    assert "\U0001D714" in sec2 and "\U0001D711" in sec2  # mathematical italic ω and φ
    assert "√" in sec2 and "×" in sec2
    box = _run(["pdftotext", "-bbox", "-f", "1", "-l", "3", str(paths["pdf"]), "-"])
    words = [(float(a), float(b), float(c), float(d), w) for a, b, c, d, w in
             re.findall(r'<word xMin="([\d.]+)" yMin="([\d.]+)" xMax="([\d.]+)" yMax="([\d.]+)">(.*?)</word>', box)]
    vs = [w for w in words if w[4].startswith("\U0001D449")]  # 𝑉
    rs = [w for w in words if w[4].startswith("\U0001D445")]  # 𝑅
    stacked = [(v, r) for v in vs for r in rs
               if abs((v[0] + v[2]) / 2 - (r[0] + r[2]) / 2) < 2.0 and 0 <= r[1] - v[3] < 4.0]
    assert len(stacked) >= 4, stacked  # the four fractions V/R of the absolute rate (2.3), at least
    # the answers' formulas typeset too: math italic W (of W_ξ, (2.6)) and arctg on the answers' pages
    from inslab.report import control_questions

    q0 = _squash(control_questions(lang)[0])
    k0 = next(k for k, p in enumerate(pages) if k > 0 and q0 in _squash(p))
    answers = "".join(pages[k0:])
    assert "\U0001D44A" in answers and "arctg" in answers and "\U0001D712" in answers  # 𝑊, arctg, 𝜒


def test_table_numbers_aligned_on_the_separator(printed):
    """In print layout every numeric column's decimal separators share one x (Chromium's own
    boxes), and the Russian tables write a decimal comma."""
    lang, paths, text, pages = printed
    from playwright.sync_api import sync_playwright

    cells = re.findall(r'<td class="num"><span class="i">(.*?)</span><span class="f"[^>]*>(.*?)</span></td>', text)
    assert len(cells) > MIN_CELLS
    bad = [i + f for i, f in cells if not re.fullmatch(r"(−|-)?(\d+|—|inf)" + ("(,\\d+)?" if lang == "ru" else r"(\.\d+)?")
                                                        + r"(e[+-]\d+)?", i + f)]
    assert not bad, bad[:5]
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=P.find_chromium(), args=list(P.CHROMIUM_ARGS), timeout=120_000)
        try:
            # the print layout's width: A4 less the @page margins, 210 - 20 - 16 mm = 174 mm [px at 96/in]
            width = round(174 / 25.4 * 96)
            page = b.new_page(viewport={"width": width, "height": 1000})
            page.emulate_media(media="print")
            page.goto(paths["html"].resolve().as_uri(), wait_until="load", timeout=120_000)
            # the x of each number's decimal separator, measured on the characters themselves (a
            # range over the separator; an integer's implied separator is the right of its last digit)
            spread = page.evaluate("""(sep) => {
                function sepX(td) {
                    const w = document.createTreeWalker(td, NodeFilter.SHOW_TEXT);
                    let last = null, n;
                    while ((n = w.nextNode())) {
                        for (let i = 0; i < n.data.length; i++) {
                            const c = n.data[i];
                            if (c === 'e') return last === null ? null : last.right;
                            const r = document.createRange(); r.setStart(n, i); r.setEnd(n, i + 1);
                            if (c === sep) return r.getBoundingClientRect().left;
                            if (c >= '0' && c <= '9') last = r.getBoundingClientRect();
                        }
                    }
                    return last === null ? null : last.right;
                }
                let worst = 0, n = 0;
                for (const t of document.querySelectorAll('table.data')) {
                    const cols = {};
                    for (const tr of t.tBodies[0].rows) {
                        [...tr.cells].forEach((td, j) => {
                            if (!td.classList.contains('num')) return;
                            const x = sepX(td);
                            if (x !== null) (cols[j] = cols[j] || []).push(x);
                        });
                    }
                    for (const xs of Object.values(cols)) {
                        if (xs.length < 2) continue;
                        n += 1; worst = Math.max(worst, Math.max(...xs) - Math.min(...xs));
                    }
                }
                const wide = [...document.querySelectorAll('table.data')].map(t => t.getBoundingClientRect().right);
                return [worst, n, Math.max(...wide), document.body.getBoundingClientRect().right];
            }""", "," if lang == "ru" else ".")
            # every word of a header cell (a run of letters and digits) on one line: the boxes of its
            # characters share one top (a word broken inside, "duratio|n", has two)
            split, nwords = page.evaluate("""() => {
                const bad = []; let n = 0;
                for (const th of document.querySelectorAll('table.data th')) {
                    const w = document.createTreeWalker(th, NodeFilter.SHOW_TEXT);
                    let t;
                    while ((t = w.nextNode())) {
                        for (const m of t.data.matchAll(/[\\p{L}\\p{N}]+/gu)) {
                            const r = document.createRange();
                            r.setStart(t, m.index); r.setEnd(t, m.index + m[0].length);
                            const tops = new Set([...r.getClientRects()].map(q => Math.round(q.top)));
                            n += 1;
                            if (tops.size > 1) bad.push(th.textContent);
                        }
                    }
                }
                return [bad, n];
            }""")
        finally:
            b.close()
    assert nwords > MIN_COLUMNS and not split, split[:5]  # no table header broken inside a word
    worst, ncols, right, body = spread
    assert ncols > MIN_COLUMNS
    assert right <= body + 0.5, (right, body)  # [px]: no table wider than the page (it would be cut)
    assert worst < 0.5, worst  # [px]: the separators of a column on one vertical line


def test_pdf_pages_render_a4(printed, tmp_path):
    """pdftoppm renders the contents page and the first equation page: A4 proportions, ink on them."""
    import matplotlib.image as mpimg

    lang, paths, text, pages = printed
    eq_page = next(k for k, p in enumerate(pages, 1) if "(2.3)" in p)
    for k in (1, eq_page):
        _run(["pdftoppm", "-r", "40", "-png", "-f", str(k), "-l", str(k), "-singlefile", str(paths["pdf"]),
              str(tmp_path / f"p{k}")])
        img = mpimg.imread(tmp_path / f"p{k}.png")
        h, w = img.shape[:2]
        assert abs(h / w - 297 / 210) < 0.01
        ink = (img[..., :3].mean(axis=2) < 0.5).mean()
        assert 0.01 < ink < 0.5, (k, ink)
