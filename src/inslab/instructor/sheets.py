"""The one-page sheet of a variant (HTML, EN and RU; PDF through :mod:`inslab.pdf`) and the
making of a whole class folder (:func:`build_class`)."""
from __future__ import annotations

import functools
import math
import time
from pathlib import Path

from inslab import lang as L
from inslab.instructor import store
from inslab.instructor.answers import QUANTITIES, TASKS, answer_key
from inslab.instructor.answers_more import refined_azimuth
from inslab.instructor.variants import FIGURES, ClassDraw, Variant

TEXT = {
    "en": {"title": "Laboratory work «Algorithm and errors of an INS»: variant", "variant": "Your variant",
           "intro": "Study the factor below with inslab (the scenario file is scenario.toml next to this sheet) and "
                    "report the quantities of each task in the units shown.",
           "factor": "Factor (task 1)", "latitude": "Latitude of the parking place", "motion": "Motion",
           "speed": "Speed of the Coriolis task (flying east)", "mps": "m/s",
           "figure": "Accuracy figure to meet (task 2)", "scenario": "Scenario",
           "parked": "parked 24 h (rk4, step 1 s)", "moving": "zig-zag flight 4 h at 250 m/s, 10 km (rk4, step 1 s)",
           "report": "Report", "report_what": "What to report (answers key and unit)", "report_text": "A report with plots and conclusions; your numbers can be checked in "
                                              "the lab (the class page) or with 'inslab check answers.toml':"},
    "ru": {"title": "Лабораторная работа «Исследование алгоритма и погрешностей ИНС»: вариант", "variant": "Ваш вариант",
           "intro": "Исследуйте указанный фактор в inslab (файл сценария scenario.toml рядом с этим листом) и "
                    "приведите величины каждого задания в указанных единицах.",
           "factor": "Фактор (задание 1)", "latitude": "Широта места стоянки", "motion": "Движение",
           "speed": "Скорость в задании о кориолисовых ускорениях (полёт на восток)", "mps": "м/с",
           "figure": "Показатель точности (задание 2)", "scenario": "Сценарий",
           "parked": "стоянка 24 ч (rk4, шаг 1 с)", "moving": "полёт зигзагом 4 ч, 250 м/с, 10 км (rk4, шаг 1 с)",
           "report": "Отчёт", "report_what": "Что привести (ключ ответа и единица)", "report_text": "Отчёт с графиками и выводами; ваши числа можно проверить в "
                                             "лаборатории (страница группы) или командой 'inslab check answers.toml':"},
}


@functools.lru_cache(maxsize=1)
def _env():
    """The sheets' jinja2 environment (one, cached: its templates are compiled once)."""
    import jinja2

    return jinja2.Environment(loader=jinja2.PackageLoader("inslab", "templates"),
                              autoescape=jinja2.select_autoescape(["html", "j2"]))


def sheet_context(v: Variant, lang: str) -> dict:
    """What the sheet shows, in ``lang``."""
    t = TEXT[lang]
    fig = FIGURES[v.figure]
    tasks = []
    for n, (ten, tru) in TASKS.items():
        qs = [{"key": q.key, "title": q.title(lang), "unit": L.unit(q.unit_for(v), lang),
               "code_unit": q.unit_for(v)}
              for q in QUANTITIES.values() if q.task == n]
        title = tru if lang == "ru" else ten
        if n == 8:  # the variant's own azimuth error of tasks 8-9
            psi = f"{math.degrees(refined_azimuth(v)):g}"
            title += ": ψ = " + (psi.replace(".", ",") if lang == "ru" else psi) + "°"
        tasks.append({"title": title, "quantities": qs})
    return {"lang": lang, "t": t, "v": v, "tasks": tasks,
            "factor_title": v.manual.title_ru if lang == "ru" else v.manual.title_en,
            "figure_title": fig.title_ru if lang == "ru" else fig.title_en,
            "motion": t["moving"] if v.moving else t["parked"],
            "factor_text": _localised(v.factor_text, lang), "limit_text": _localised(v.limit_text, lang)}


def _localised(text: str, lang: str) -> str:
    """``"2 m/s"`` -> ``"2 м/с"`` in Russian (decimal comma too)."""
    value, _, unit = text.partition(" ")
    if lang != "ru":
        return text
    return value.replace(".", ",") + (" " + L.unit(unit, lang) if unit else "")


def render_sheet(v: Variant, lang: str) -> str:
    """The sheet's HTML."""
    if lang not in TEXT:
        raise ValueError(f"lang: expected 'en' or 'ru', got {lang!r}")
    return _env().get_template("variant_sheet.html.j2").render(**sheet_context(v, lang))


def build_class(stage: Path, draw: ClassDraw, *, seed: int, ranges: dict, secret: str, pdf: bool = True,
                progress=None) -> dict:
    """Write a whole class into ``stage``: per student ``scenario.toml``, ``sheet_en.html``,
    ``sheet_ru.html`` and (``pdf``) ``sheet.pdf`` in the variant's language; the class files of
    :mod:`inslab.instructor.store`. Returns {"tokens", "note", "key"}. The PDFs are printed by
    one Chromium (:class:`inslab.pdf.Printer`)."""
    stage = Path(stage)
    key = {}
    for i, v in enumerate(draw.variants):
        d = stage / v.student
        d.mkdir(parents=True, exist_ok=True)
        (d / "scenario.toml").write_text(v.scenario_toml(), encoding="utf-8")
        for lang in TEXT:
            (d / f"sheet_{lang}.html").write_text(render_sheet(v, lang), encoding="utf-8")
        key[v.student] = answer_key(v)
        if progress is not None:
            progress(i + 1, len(draw.variants))
    if pdf:
        from inslab.pdf import Printer

        with Printer() as pr:
            for v in draw.variants:
                d = stage / v.student
                pr.print(d / f"sheet_{v.lang}.html", d / "sheet.pdf", title=f"{TEXT[v.lang]['title']} {v.student}")
    meta = {"seed": seed, "students": len(draw.variants), "ranges": ranges, "distinct": draw.distinct,
            "shared": draw.shared, "note": draw.note, "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
    tokens = store.write_class(stage, secret=secret, meta=meta, variants=draw.variants, key=key)
    return {"tokens": tokens, "note": draw.note, "key": key}
