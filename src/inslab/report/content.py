"""The report's content: the studies run, their tables as views (cells formatted per language,
numbers split at the decimal separator), the numbering of sections, equations, figures and
tables, and the context the template renders."""
from __future__ import annotations

import base64
import datetime as _dt
import math
from pathlib import Path

from inslab.studies._base import StudyUnavailable
from inslab.report.text import (ERROR_LEGEND, FACTOR_LIST, GOAL, OVERALL, QUESTION_EQUATIONS, QUESTIONS, STRINGS,
                                SYSTEM_TEXT)


def section_headings(lang: str = "en", studies=None) -> list[str]:
    """The headings of the report's sections, in order (for checks)."""
    from inslab.studies import STUDIES, report_studies

    s = STRINGS[lang]
    names = report_studies() if studies is None else list(studies)
    out = [s["headings"]["goal"], s["headings"]["system"]]
    for k, name in enumerate(names):
        st = STUDIES[name]
        out.append(_task_heading(lang, k + 3, st))
    n = len(names) + 3
    out.append(f"{n}. {s['headings']['questions']}")
    out.append(f"{n + 1}. {s['headings']['conclusions']}")
    return out


def control_questions(lang: str = "en") -> list[str]:
    """The 12 control questions of the manual."""
    return [q for q, _ in QUESTIONS[lang]]


def _task_heading(lang, num, st):
    title = st.title_ru if lang == "ru" else st.title_en
    if not st.task:  # a study beyond the manual's tasks (e.g. alignment)
        return f"{num}. {title}"
    task = ", ".join(str(t) for t in st.task)
    return STRINGS[lang]["task_heading"].format(num=num, task=task, title=title)


# ------------------------------------------------------------------------------------------
def _fmt_cell(v, lang):
    from inslab.studies._common import num

    s = STRINGS[lang]
    if v is None:
        return "—", False
    if isinstance(v, bool):
        return (s["yes"] if v else s["no"]), True
    if isinstance(v, int):
        return str(v), False
    if isinstance(v, float):
        if not math.isfinite(v):
            return "—", False
        return num(v, 4, lang), False
    return str(v), True


def _cell_ru(v: str, own: dict | None = None) -> str:
    """A text cell in Russian: the studies' tables hold identifiers (factor keys, case names,
    units, the manual factors' English titles) as data; the study's own ``cells_ru``, then
    :func:`inslab.lang.cell` render them."""
    from inslab import lang as L
    from inslab.studies._common import MANUAL_FACTORS

    titles = {f.title_en: f.title_ru for f in MANUAL_FACTORS}
    titles.update(own or {})
    return titles.get(v.strip(), L.cell(v, "ru"))


#: unit suffixes of the studies' column keys -> display unit (English; Russian via inslab.lang.unit)
UNIT_SUFFIXES = {"km": "km", "m": "m", "mps": "m/s", "arcmin": "arcmin", "arcsec": "arcsec", "deg": "deg",
                 "degph": "deg/h", "h": "h", "min": "min", "s": "s", "mg": "mg", "ug": "ug", "ppm": "ppm"}


def _split_header(key: str, shown: str, lang: str) -> tuple[str, str]:
    """(name, unit) of a column: the unit from the key's suffix (``radial_1h_km``) or, in Russian,
    from the header's tail after the last comma ("|δr|(1 ч), км")."""
    from inslab import lang as L

    if lang == "ru":
        head, sep, tail = shown.rpartition(", ")
        if sep and tail in set(L.UNITS_RU.values()) | set(L.UNITS_RU):
            return head, L.unit(tail, "ru")
        return shown, ""
    base, sep, suf = key.rpartition("_")
    if sep and base and suf in UNIT_SUFFIXES:
        return base.replace("_", " "), UNIT_SUFFIXES[suf]
    return key.replace("_", " "), ""


def _split_number(v: str, lang: str) -> tuple[str, str]:
    """A formatted number cut at its decimal separator: (integer part, separator and the rest)."""
    sep = "," if lang == "ru" else "."
    i = v.find(sep)
    if i < 0:
        m = v.find("e")
        return (v, "") if m < 0 else (v[:m], v[m:])
    return v[:i], v[i:]


def _table_view(res, tname, lang):
    from inslab import lang as L

    cols = res.tables[tname]
    names = list(cols)
    shown = [res.column_ru.get(c, L.cell(c, "ru")) if lang == "ru" else c for c in names]
    header = [dict(zip(("name", "unit"), _split_header(k, h, lang))) for k, h in zip(names, shown)]
    n = len(cols[names[0]]) if names else 0
    rows = []
    for i in range(n):
        row = []
        for c in names:
            v, text = _fmt_cell(cols[c][i], lang)
            if text and lang == "ru":
                v = _cell_ru(v, getattr(res, "cells_ru", None))
            ip, fp = ("", "") if text else _split_number(v, lang)
            row.append({"v": v, "text": text, "i": ip, "f": fp})
        rows.append(row)
    # the width of the fraction part per column [characters], so that the separators line up
    frac = [max([len(r[j]["f"]) for r in rows if not r[j]["text"]] or [0]) for j in range(len(names))]
    t_en, t_ru = res.table_titles.get(tname, (tname, tname))
    return {"name": tname, "title": t_ru if lang == "ru" else t_en, "header": header, "rows": rows,
            "frac": frac, "units": any(h["unit"] for h in header)}


def _run_studies(scenario, outdir: Path, lang, quick, names, executor=None, progress=None):
    from inslab.studies import STUDIES

    results = {}
    for name in names:
        st = STUDIES[name]
        try:
            results[name] = (st, st.run(scenario, outdir / name, quick=quick, lang=lang, executor=executor,
                                        progress=progress), None)
        except StudyUnavailable as exc:  # an optional model is absent: the section says so
            results[name] = (st, None, f"{exc}")
        # any other failure of a study fails the report (a report must not hide a broken study)
    return results


def _overall(results, lang, refs=None):
    """The overall conclusions: the chosen conclusion of each study (:data:`OVERALL`), with the
    numbers of the section, figures and tables it rests on (``refs``: study -> "§5: Fig. 5.1 ...")."""
    out = []
    refs = refs or {}
    for name, idx in OVERALL:
        st, res, err = results.get(name, (None, None, "not run"))
        if res is None:
            continue
        cs = res.conclusions_ru if lang == "ru" else res.conclusions_en
        if not cs:
            continue
        i = idx if -len(cs) <= idx < len(cs) else len(cs) - 1
        task = ", ".join(str(t) for t in st.task)
        prefix = f"Задание {task}: " if lang == "ru" else f"Task {task}: "
        if not st.task:
            prefix = f"{st.title_ru}: " if lang == "ru" else f"{st.title_en}: "
        ref = f" ({refs[name]})" if refs.get(name) else ""
        out.append(prefix + cs[i] + ref)
    for name, (st, res, err) in results.items():
        if res is None:
            task = ", ".join(str(t) for t in st.task)
            if not st.task:
                task = st.title_ru if lang == "ru" else st.title_en
            out.append((f"Задание {task}: не выполнено — {err}." if lang == "ru"
                        else f"Task {task}: not done — {err}."))
    return out


def _span(label_one: str, label_many: str, nums: list[str]) -> str:
    """"Fig. 5.1" / "Figs. 5.1–5.3" for consecutive numbers of one section."""
    if not nums:
        return ""
    return f"{label_one} {nums[0]}" if len(nums) == 1 else f"{label_many} {nums[0]}–{nums[-1]}"


def _refs(sec: int, figures: list, tables: list, lang: str) -> str:
    s = STRINGS[lang]
    parts = [p for p in (_span(s["fig_ref"], s["figs_ref"], [f["number"] for f in figures]),
                         _span(s["tab_ref"], s["tabs_ref"], [t["number"] for t in tables])) if p]
    return f"§{sec}" + (": " + ", ".join(parts) if parts else "")


def _coriolis_note(results, lang):
    st, res, err = results.get("coriolis", (None, None, None))
    if res is None or not res.conclusions_en:
        return ""
    d = res.data.get("cases", {})
    try:
        i = d["speed_mps"].index(0.0)
        km = d["radial_max_m"][i] / 1e3
    except (KeyError, ValueError):
        return ""
    from inslab.studies._common import num

    if lang == "ru":
        return (f"Без этой поправки ошибка места уже на стоянке достигает {num(km, 3, 'ru')} км "
                "(исследование coriolis).")
    return f"Without it the position error reaches {num(km, 3, 'en')} km even parked (the coriolis study)."


def _system_blocks(lang: str) -> tuple[list, dict]:
    """Section 2 as blocks for the template, its displayed equations numbered (2.1), (2.2), ...
    in order; returns the blocks and {equation key: "2.n"}."""
    from inslab import report_math as RM

    numbers, k = {}, 0
    for kind, arg in SYSTEM_TEXT[lang]:
        for key in (RM.ERROR_KEYS if kind == "errors" else (arg,) if kind == "eq" else ()):
            k += 1
            numbers[key] = f"2.{k}"
    blocks = []
    for kind, arg in SYSTEM_TEXT[lang]:
        if kind == "p":
            blocks.append({"kind": "p", "html": RM.rich(arg, lang, numbers)})
        elif kind == "h3":
            blocks.append({"kind": "h3", "text": arg})
        else:
            keys = RM.ERROR_KEYS if kind == "errors" else (arg,)
            for key in keys:
                tex = RM.latex(key, lang)
                blocks.append({"kind": "eq", "id": key, "num": numbers[key], "tex": tex,
                               "multi": len(RM.lines(tex)) > 1, "html": RM.equation_html(key, lang)})
            if kind == "errors":
                blocks.append({"kind": "p", "html": RM.rich(ERROR_LEGEND[lang], lang, numbers)})
    return blocks, numbers


def _context(results, lang, quick):
    import inslab
    from inslab import report_math as RM

    s = STRINGS[lang]
    sections = [{"id": "goal", "heading": s["headings"]["goal"]},
                {"id": "system", "heading": s["headings"]["system"]}]
    system, eq_numbers = _system_blocks(lang)
    studies, refs = [], {}
    for k, (name, (st, res, err)) in enumerate(results.items()):
        sec = k + 3
        heading = _task_heading(lang, sec, st)
        sections.append({"id": f"task-{name}", "heading": heading})
        entry = {"name": name, "heading": heading, "task": ", ".join(str(t) for t in st.task),
                 "summary": st.summary_ru if lang == "ru" else st.summary_en, "error": err,
                 "figures": [], "tables": [], "methods": [], "conclusions": [], "refs": ""}
        if res is not None:
            entry["methods"] = res.methods_ru if lang == "ru" else res.methods_en
            entry["conclusions"] = res.conclusions_ru if lang == "ru" else res.conclusions_en
            for j, p in enumerate(res.figures):
                cap = res.captions.get(Path(p).name, ("", ""))
                entry["figures"].append({"number": f"{sec}.{j + 1}", "path": Path(p),
                                         "caption": cap[1] if lang == "ru" else cap[0],
                                         "b64": base64.b64encode(Path(p).read_bytes()).decode("ascii")})
            for j, tname in enumerate(res.tables):
                tv = _table_view(res, tname, lang)
                tv["number"] = f"{sec}.{j + 1}"
                entry["tables"].append(tv)
            refs[name] = entry["refs"] = _refs(sec, entry["figures"], entry["tables"], lang)
        studies.append(entry)
    n = len(results) + 3
    headings = {"goal": s["headings"]["goal"], "system": s["headings"]["system"],
                "questions": f"{n}. {s['headings']['questions']}",
                "conclusions": f"{n + 1}. {s['headings']['conclusions']}"}
    sections += [{"id": "questions", "heading": headings["questions"]},
                 {"id": "conclusions", "heading": headings["conclusions"]}]
    note = _coriolis_note(results, lang)
    questions = []
    for i, (q, a) in enumerate(QUESTIONS[lang]):
        a = a.replace("{coriolis}", note).strip()
        eqs = QUESTION_EQUATIONS.get(i, ())
        see = (" " + s["see"] + " " + ", ".join("{eq:%s}" % e for e in eqs) + ".") if eqs else ""
        questions.append({"q": q, "a": RM.rich(a, lang, eq_numbers), "see": RM.rich(see, lang, eq_numbers) if see else ""})
    return {
        "lang": lang, "s": s, "headings": headings, "sections": sections, "quick": quick,
        "generated": _dt.datetime.now().strftime("%Y-%m-%d %H:%M"), "version": inslab.__version__,
        "text": {"goal": GOAL[lang]}, "system": system, "eq_numbers": eq_numbers,
        "factor_list": [{"num": i + 1, "text": t} for i, t in enumerate(FACTOR_LIST[lang])],
        "studies": studies, "questions": questions, "overall": _overall(results, lang, refs),
    }
