"""The manual's tasks as guided pages of the lab: goal, what to set, what to look for, the
control questions, and a ready scenario for each.

The titles and summaries come from the study registry (:data:`inslab.studies.STUDIES`), the
control questions and their answers from :data:`inslab.report.QUESTIONS`, the typical factor
magnitudes of task 1 from :data:`inslab.studies._common.MANUAL_FACTORS`; this module only adds
the guidance text and the scenario each page loads (:func:`preset`).
"""
from __future__ import annotations

from dataclasses import dataclass

from inslab.errors import ErrorFactors
from inslab.lab.service import LabError, scenario_to_raw


@dataclass(frozen=True)
class Guide:
    """The guidance of one task page (both languages)."""

    study: str
    set_en: tuple
    set_ru: tuple
    look_en: tuple
    look_ru: tuple
    questions: tuple          # indices into inslab.report.QUESTIONS
    live: bool = True          # the page's own run shows the task (else: the study does)
    compare: bool = False      # the page switches the direct/linear/closed overlay on


GUIDES = {g.study: g for g in (
    Guide("factors",
          ("Choose one factor in the list and press “Set the factor”: the scenario becomes a 24 h run parked at "
           "Moscow (for the scale-factor and gain errors 10–13: 4 h of cruise with turns) with only that factor at its "
           "typical magnitude.",
           "Press Run (or change a value: the plots redraw). The overlay shows the direct modelling (solid), the "
           "linear error equations (dashed) and, parked, the closed form (dotted).",
           "Change the factor's value in the factor panel and watch the errors scale."),
          ("Выберите фактор в списке и нажмите «Задать фактор»: сценарий станет 24-часовой стоянкой в Москве "
           "(для ошибок масштабных коэффициентов и коэффициентов передачи 10–13 — 4 ч полёта с разворотами) только с "
           "этим фактором при типовом значении.",
           "Нажмите «Расчёт» (или измените значение — графики перерисуются). На графиках — прямое моделирование "
           "(сплошные), линейные уравнения ошибок (штрих) и, на стоянке, аналитическое решение (пунктир).",
           "Измените величину фактора на панели факторов и проследите, как меняются ошибки."),
          ("The Schuler oscillation (period about 84 min) in the position and velocity errors, and the slow 24 h "
           "(Earth-rate, Foucault) modulation.",
           "Which errors stay bounded and which grow (azimuth-channel drift, for example, makes the position "
           "error grow over the day).",
           "How closely the linear equations and the closed form follow the direct model (the table gives the "
           "largest relative difference).",
           "Factors 7 and 8 of the same size give the same errors; factors 10–12 need motion."),
          ("Колебания Шулера (период около 84 мин) в ошибках положения и скорости и медленную суточную "
           "(Фуко, угловая скорость Земли) модуляцию.",
           "Какие ошибки ограничены, а какие растут (например, дрейф азимутального гироскопа даёт ошибку "
           "положения, растущую в течение суток).",
           "Насколько линейные уравнения и аналитическое решение совпадают с прямым моделированием (в таблице — "
           "наибольшее относительное отличие).",
           "Факторы 7 и 8 одинаковой величины дают одинаковые ошибки; факторам 10–12 нужно движение."),
          (0, 2, 3, 7, 10), compare=True),
    Guide("requirements",
          ("Load the setup: double gyrocompassing, then 8 h (the 802M continuous operation) of flight — take-off, "
           "climb, cruise, descent, landing — with typical instrument errors.",
           "Change one factor at a time and find the largest value that keeps every 802M line (red, dashed) "
           "above the error curves; the table says which figures are met.",
           "Run the study for the allowable values and the one error budget (factors, noise, pick-offs) verified by "
          "Monte Carlo."),
          ("Загрузите сценарий: двойное гирокомпасирование, затем 8 ч (время непрерывной работы 802М) полёта — "
           "взлёт, набор высоты, крейсерский полёт, снижение, посадка — с типовыми ошибками приборов.",
           "Меняйте по одному фактору и найдите наибольшее значение, при котором кривые ошибок не выходят за "
           "линии 802М (красный штрих); в таблице указано, какие характеристики выполнены.",
           "Запустите исследование: допустимые значения и бюджет ошибок, проверенный методом Монте-Карло."),
          ("Which figure limits each factor first (coordinates 3.7 km per hour, ground speed 4 m/s in the first "
           "hour, vertical 0.1°, heading drift 0.1°/h).",),
          ("Какая характеристика первой ограничивает каждый фактор (координаты 3,7 км за час, путевая скорость "
           "4 м/с за первый час, вертикаль 0,1°, уход курса 0,1°/ч).",),
          (2, 3, 10)),
    Guide("sphere",
          ("Load the setup: the true Earth is WGS-84, the computer uses a sphere ([model] earth = sphere), no "
           "instrument errors.", "Run; then change the latitude and the sphere's radius."),
          ("Загрузите сценарий: истинная Земля — WGS-84, вычислитель использует сферу ([model] earth = sphere), "
           "ошибок приборов нет.", "Выполните расчёт; затем измените широту и радиус сферы."),
          ("The errors come only from the computer's Earth model: how large they are at the equator and at "
           "Moscow, and how the radius choice changes them.",),
          ("Ошибки вызваны только моделью Земли в вычислителе: их величина на экваторе и в Москве и влияние "
           "выбора радиуса.",),
          (1, 5, 11)),
    Guide("day",
          ("Load the setup: 24 h parked at Moscow with a horizontal gyro drift of 0.01 °/h.",
           "Run with the overlay on: direct, linear and closed form over the day."),
          ("Загрузите сценарий: 24 ч стоянки в Москве с дрейфом горизонтального гироскопа 0,01 °/ч.",
           "Выполните расчёт с наложением: прямое моделирование, линейные уравнения и аналитическое решение за "
           "сутки."),
          ("Three periods: Schuler (84 min), Foucault (the beat of the Schuler oscillation, 2π/(U sin φ)) and "
           "the Earth's day (24 h).",),
          ("Три периода: Шулера (84 мин), Фуко (биения колебаний Шулера, 2π/(U sin φ)) и суточный (24 ч).",),
          (9, 11), compare=True),
    Guide("coriolis",
          ("Load the setup: cruise east at 250 m/s for 1 h, the computer omits the transport and Coriolis "
           "correction ([model] coriolis = false).", "Run; then set coriolis back to true and compare."),
          ("Загрузите сценарий: полёт на восток со скоростью 250 м/с в течение 1 ч, вычислитель не учитывает "
           "переносные и кориолисовы ускорения ([model] coriolis = false).",
           "Выполните расчёт; затем верните coriolis = true и сравните."),
          ("How fast the errors grow without W, and how they depend on the speed and the latitude.",),
          ("Как быстро растут ошибки без W и как они зависят от скорости и широты.",),
          (8,)),
    Guide("gravity",
          ("Load the setup: parked at 45° latitude for 1 h, the computer omits the horizontal projections of "
           "gravitation ([model] gravity_projection = false).", "Run; then change the latitude."),
          ("Загрузите сценарий: стоянка на широте 45° в течение 1 ч, вычислитель не учитывает горизонтальные "
           "проекции гравитационного ускорения ([model] gravity_projection = false).",
           "Выполните расчёт; затем измените широту."),
          ("The projections are largest at mid latitudes (about 0.1 % of g at 45°) and vanish at the equator and "
           "the pole: so do the errors.",),
          ("Проекции наибольшие на средних широтах (около 0,1 % g на 45°) и равны нулю на экваторе и полюсе; так "
           "же ведут себя ошибки.",),
          (4, 6)),
    Guide("i21",
          ("This task compares two different systems: run the study (below); it simulates an INS of the I-21 "
           "type (geographic trihedron) on the same motion and factors.",),
          ("В этом задании сравниваются две разные системы: запустите исследование (ниже); оно моделирует ИНС "
           "типа И-21 (географический трёхгранник) на том же движении и с теми же факторами.",),
          ("Where the orthodromic system is better (near the pole the geographic trihedron's V_E tg φ / R "
           "correction grows without bound).",),
          ("Где ортодромическая система лучше (у полюса поправка V_E tg φ / R географического трёхгранника "
           "неограниченно растёт).",),
          (5, 11), live=False),
    Guide("refined",
          ("Load the setup: 6 h parked with a large azimuth error (2°), where the linear equations start to "
           "fail.", "Run with the overlay on, then raise the azimuth error further; run the study for the "
           "refined (second-order) equations."),
          ("Загрузите сценарий: 6 ч стоянки с большой ошибкой выставки по азимуту (2°), при которой линейные "
           "уравнения начинают расходиться с прямым моделированием.",
           "Выполните расчёт с наложением и увеличьте ошибку по азимуту; запустите исследование для уточнённых "
           "(второго порядка) уравнений."),
          ("The relative difference of the linear model from the direct one grows with the factor's size.",),
          ("Относительное отличие линейной модели от прямого моделирования растёт с величиной фактора.",),
          (0, 1), compare=True),
    Guide("alignment",
          ("Run the study (the page's own run is a navigation run): every 802M preparation mode is simulated on the "
           "parked platform at latitudes 0–80° with the factors of the error budget.",
           "To align a scenario of your own, add an [alignment] table (mode = \"double_gyrocompassing\", "
           "initial_azimuth, turn_error) and run it: navigation then starts from what the alignment leaves."),
          ("Запустите исследование (собственный расчёт страницы — навигационный): каждый режим подготовки 802М "
           "моделируется на стоянке на широтах 0–80° с погрешностями из бюджета.",
           "Чтобы выставить свой сценарий, добавьте таблицу [alignment] (mode = \"double_gyrocompassing\", "
           "initial_azimuth, turn_error) и запустите его: навигация начнётся с того, что оставит выставка."),
          ("The heading error after each mode against latitude and the 0.25° line: single gyrocompassing grows as "
           "1/cos φ, double gyrocompassing removes the east-drift term.",
           "Which factor limits each mode, and what drift, bias and turn error the 0.25° figure allows."),
          ("Ошибку курса после каждого режима в зависимости от широты и линию 0,25°: однократное "
           "гирокомпасирование ухудшается как 1/cos φ, двойное исключает составляющую восточного дрейфа.",
           "Какой фактор ограничивает каждый режим и какие дрейф, смещение нуля и ошибку разворота допускает норма 0,25°."),
          (2, 3, 6), live=False),
    Guide("noise_budget",
          ("Run the study (the page's own run has no sensor noise): the covariance of the linear error model gives the "
           "2σ of every output under gyro angle random walk and bias instability, along the requirements' cruise.",
           "To see one realisation of your own, add a [noise] table (gyro_arw = \"0.002 deg/h**0.5\", "
           "gyro_bias_instability, gyro_correlation_time) to a scenario and run it with inslab run."),
          ("Запустите исследование (собственный расчёт страницы — без шумов датчиков): ковариация линейной модели "
           "ошибок даёт 2σ каждого выхода при случайном блуждании угла гироскопа и нестабильности его дрейфа на "
           "маршруте исследования требований.",
           "Чтобы увидеть одну реализацию, добавьте в сценарий таблицу [noise] (gyro_arw = \"0.002 deg/h**0.5\", "
           "gyro_bias_instability, gyro_correlation_time) и запустите его командой inslab run."),
          ("The allowable angle random walk and bias instability, each alone and in the equal-share budget, and which "
           "802M figure limits them.",
           "The Monte Carlo check of the covariance 2σ."),
          ("Допустимые случайное блуждание угла и нестабильность дрейфа, каждую отдельно и в бюджете равных долей, и "
           "какая характеристика 802М их ограничивает.",
           "Проверку 2σ ковариационного анализа методом Монте-Карло."),
          (2, 10), live=False),
    Guide("aided",
          ("Run the study (the page's own run is a free navigation run): the Kalman filter's covariance of a degraded "
           "INS gives the 2DRMS errors free and with position fixes (every 5, 10, 30 min, σ 50 or 500 m) or a Doppler "
           "(1 s, σ 0.1 m/s, scale error 0.1 or 0.3 %), against the 802M figures.",
           "To aid a scenario of your own, add an [aiding] table (position_fix, doppler, zupt) and run it: inslab run "
           "writes aided.csv beside the free errors."),
          ("Запустите исследование (собственный расчёт страницы — навигация без коррекции): ковариация фильтра "
           "Калмана ИНС с ухудшенными характеристиками даёт ошибки 2DRMS без коррекции и с позиционными поправками "
           "(каждые 5, 10, 30 мин, σ 50 или 500 м) или ДИСС (1 с, σ 0,1 м/с, ошибка масштаба 0,1 или 0,3 %) по нормам 802М.",
           "Чтобы скорректировать свой сценарий, добавьте таблицу [aiding] (position_fix, doppler, zupt) и "
           "запустите его: inslab run запишет aided.csv рядом с ошибками без коррекции."),
          ("Which fix interval and accuracy keep the INS within 802M, and how long an outage of the fixes it then "
           "rides through.",),
          ("Какие интервал и точность поправок удерживают ИНС в нормах 802М и какой перерыв поправок она затем "
           "выдерживает.",),
          (2, 3, 10), live=False),
)}


def _study(name: str):
    from inslab.studies import STUDIES

    if name not in STUDIES:
        raise LabError(f"unknown task {name!r}: expected one of {', '.join(STUDIES)}", status=404)
    return STUDIES[name]


def manual_factors() -> list[dict]:
    """Task 1's factors at their typical magnitudes (number, key, components, values as written)."""
    from inslab.studies._common import MANUAL_FACTORS

    out = []
    for f in MANUAL_FACTORS:
        raw = scenario_to_raw_errors(f.errors())
        out.append({"number": f.number, "key": f.key,
                    "components": [i for i in f.components if i is not None] if f.components != (None,) else [],
                    "text": f.text, "title_en": f.title_en, "title_ru": f.title_ru, "needs_motion": f.needs_motion,
                    "errors": {f.key: raw[f.key]}})
    return out


def scenario_to_raw_errors(errors: ErrorFactors) -> dict:
    """The ``[errors]`` table of a set of factors (quantities as strings with units)."""
    from inslab.scenario import Scenario

    return scenario_to_raw(Scenario(errors=errors))["errors"]


def preset(name: str, factor: str | None = None) -> dict:
    """The scenario a task page loads (TOML structure).

    ``factor``: for task 1, the manual's number of the factor to set (``"5"``, ``"2b"``).
    """
    import math

    from inslab.scenario import ComputerModel, Motion
    from inslab.studies import _common as C
    from inslab.studies._common import MANUAL_FACTORS

    st = _study(name)
    if name == "factors":
        number = factor or "5"
        f = next((f for f in MANUAL_FACTORS if f.number == number), None)
        if f is None:
            raise LabError(f"factor = {number!r}: expected one of " + ", ".join(f.number for f in MANUAL_FACTORS),
                           key="factor")
        sc = st.default_scenario(False)
        if f.needs_motion:  # 4 h of the zig-zag cruise keeps the three-way comparison interactive (< 1 s)
            sc = C.cruise_with_turns(4.0, step=sc.run.step, out=sc.run.output_interval, integrator=sc.run.integrator)
        return scenario_to_raw(sc.replace(errors=f.errors()))
    typical = ErrorFactors(tilt=(C.ARCMIN, C.ARCMIN), azimuth=5 * C.ARCMIN,
                           gyro_drift=(0.01 * C.DEG_H, 0.01 * C.DEG_H, 0.05 * C.DEG_H),
                           accel_bias=(100 * C.UG, 100 * C.UG))
    if name == "requirements":
        # the flight starts from its alignment: scenario_to_raw leaves [errors]' tilt and azimuth out
        sc = st.default_scenario(False).replace(errors=typical)
    elif name == "sphere":
        sc = st.default_scenario(False).replace(model=ComputerModel(earth="sphere"))
    elif name == "day":
        sc = st.default_scenario(False).replace(errors=ErrorFactors(gyro_drift=(0.01 * C.DEG_H, 0.0, 0.0)))
    elif name == "coriolis":
        sc = C.cruise(55.75, 37.62, 90.0, 250.0, hours=1.0, step=0.1, out=10.0)
        sc = sc.replace(model=ComputerModel(coriolis=False))
    elif name == "gravity":
        sc = st.default_scenario(False).replace(model=ComputerModel(gravity_projection=False))
    elif name == "refined":
        sc = st.default_scenario(False).replace(errors=ErrorFactors(azimuth=math.radians(2.0)))
    else:
        sc = st.default_scenario(False).replace(errors=typical)
    if sc.motion.kind == "parked":
        sc = sc.replace(motion=Motion("parked"))
    return scenario_to_raw(sc)


def tasks(lang: str = "en") -> list[dict]:
    """Every task page: study name, task numbers, title, goal, what to set, what to look for,
    the control questions with their answers, whether the page's own run shows it."""
    from inslab.report import QUESTIONS
    from inslab.studies import STUDIES

    ru = lang == "ru"
    qs = QUESTIONS["ru" if ru else "en"]
    out = []
    for name, st in STUDIES.items():
        g = GUIDES.get(name)
        out.append({
            "study": name, "task": list(st.task), "title": st.title_ru if ru else st.title_en,
            "goal": st.summary_ru if ru else st.summary_en,
            "set": list((g.set_ru if ru else g.set_en) if g else ()),
            "look": list((g.look_ru if ru else g.look_en) if g else ()),
            "questions": [{"n": i + 1, "q": qs[i][0], "a": qs[i][1].replace("{coriolis}", "").strip()}
                          for i in (g.questions if g else ())],
            "live": g.live if g else False, "compare": g.compare if g else False,
        })
    return out


__all__ = ["GUIDES", "Guide", "manual_factors", "preset", "tasks"]
