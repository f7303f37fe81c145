"""The laboratory report: every study run, then ``report.html`` and ``report.pdf``.

:func:`build_report` runs the studies of :data:`inslab.studies.STUDIES` (each into
``outdir/<study>/``) and writes a report structured as the laboratory work asks
(docs/specification.md §7): the goal of the work, the system, for each task its figures, tables
and conclusions, the answers to the 12 control questions, and overall conclusions. Both
languages come from one Jinja2 template (``templates/report.html.j2``) with the strings of
:data:`STRINGS`. The HTML is self-contained (figures embedded as base64 PNG); the PDF is made
with matplotlib's ``PdfPages`` (pages of text set with ``fig.text``, then the figures), so
it needs no system packages, and has the same sections. DejaVu Sans (shipped with
matplotlib) renders the Cyrillic text.
"""
from __future__ import annotations

import base64
import datetime as _dt
import math
from pathlib import Path

from inslab import io
from inslab.studies._base import StudyUnavailable

LANGS = ("en", "ru")
SECTION_IDS = ("goal", "system", "tasks", "questions", "conclusions")

# ------------------------------------------------------------------------------------------
# the strings of the report, one dict per language
# ------------------------------------------------------------------------------------------
STRINGS = {
    "en": {
        "title": "Study of the algorithm and the errors of a platform INS with an orthodromic trihedron",
        "generated": "Generated", "quick_note": "reduced (quick) form of the studies",
        "contents": "Contents", "factors_list": "The error factors studied",
        "task": "Task", "study": "study", "method": "What was done", "figure": "Figure", "table": "Table",
        "conclusions": "Conclusions", "unavailable": "Not available", "yes": "yes", "no": "no",
        "page": "page",
        "headings": {"goal": "1. Goal of the work", "system": "2. The system studied",
                     "questions": "Answers to the control questions", "conclusions": "Conclusions of the work"},
        "task_heading": "{num}. Task {task}: {title}",
    },
    "ru": {
        "title": "Исследование алгоритма и погрешностей платформенной ИНС с ортодромическим сопровождающим "
                 "трёхгранником",
        "generated": "Сформирован", "quick_note": "сокращённый (быстрый) вариант исследований",
        "contents": "Содержание", "factors_list": "Исследуемые возмущающие факторы",
        "task": "Задание", "study": "исследование", "method": "Что сделано", "figure": "Рис.", "table": "Таблица",
        "conclusions": "Выводы", "unavailable": "Недоступно", "yes": "да", "no": "нет", "page": "стр.",
        "headings": {"goal": "1. Цель работы", "system": "2. Исследуемая система",
                     "questions": "Ответы на контрольные вопросы", "conclusions": "Выводы по работе"},
        "task_heading": "{num}. Задание {task}: {title}",
    },
}

GOAL = {
    "en": ["To study the algorithm of one of the platform inertial navigation systems, its properties and "
           "characteristics, and the method of obtaining the error equations of an INS; to carry out the "
           "laboratory tasks numerically (direct modelling of the equations of ideal and real operation) and "
           "analytically (error equations and their closed-form solutions)."],
    "ru": ["Цель работы — изучение алгоритма одной из платформенных инерциальных систем, его свойств и "
           "характеристик, изучение методики получения уравнений ошибок ИНС; выполнение заданий лабораторной "
           "работы численно (прямое моделирование уравнений идеальной и реальной работы) и аналитически "
           "(уравнения ошибок и их решения в замкнутом виде)."],
}

SYSTEM_TEXT = {
    "en": [
        "The system gives the vehicle's orientation relative to the orthodrome, its coordinates and velocity. A "
        "gyro-stabilised platform carries two three-degree-of-freedom dynamically tuned gyros and two "
        "accelerometers; it is torqued so that its axes x, y, z follow the orthodromic trihedron ξ, η, ζ: ζ is "
        "the upward normal of the Earth ellipsoid, ξ and η are horizontal, ξ along the orthodrome at the track "
        "angle χ. The azimuth correction is the Earth-rate term U sin φ only; the transport term V_E tg φ/R is "
        "deliberately not applied, so the horizontal frame is parallel-transported along the path.",
        "Equations of ideal operation. The direction cosines u_ij between the trihedron and the Greenwich frame "
        "obey the Poisson equations driven by the relative rates ω' = ω − U u; six of the nine are integrated by "
        "rectangles, the other three follow from orthogonality. The platform command is the absolute rate "
        "ω_ξ = −V_η/R_η − V_ξ/R_ξη, ω_η = V_ξ/R_ξ + V_η/R_ξη, ω_ζ = U u31 with the inverse radii "
        "1/R_ξ = (1 + e'² u11²)/R_E, 1/R_η = (1 + e'² u21²)/R_E, 1/R_ξη = e'² u11 u21/R_E. The absolute "
        "velocity is integrated from the apparent accelerations with the transport/Coriolis correction "
        "W = ω × V and the horizontal projections of gravitational acceleration g' = U² R_E u31 (u11, u21). "
        "φ, λ, χ follow from the cosines; the ground velocity from the relative rates.",
        "Equations of real operation. The computer runs the same equations on its own values (with a tilde) "
        "from the measured signals; the platform is off the trihedron by small angles α_x, α_y, α_z, which obey "
        "dα/dt = Δω + ω_dr − ω × α, so the accelerometers sense ã_x = a_ξ + α_z a_η − α_y a_ζ + Δa_x, "
        "ã_y = −α_z a_ξ + a_η + α_x a_ζ + Δa_y. Direct modelling integrates the ideal and the real equations side "
        "by side on the same true motion; their differences are the errors of the system. The error equations "
        "are the linearisation of the real equations about the ideal ones (state δV, α and the rotation β of "
        "the computed trihedron; ψ = α − β obeys dψ/dt = ω_dr − ω × ψ); at rest on a sphere they give the Schuler "
        "oscillation (84.4 min), its Foucault rotation (2π/(U sin φ)) and the 24-hour terms.",
        "Alignment before navigation. Parked, the platform is levelled by closing the horizontal loops "
        "(accelerometer → integrators → gyro torquing, second or third order, gains from a time constant and a "
        "damping ratio) and gyrocompassed: the east channel's torquing signal, U cos φ α_z at equilibrium, drives the "
        "azimuth loop until the platform stands in the meridian plus the stored track. Double gyrocompassing repeats it "
        "with the platform turned by 180° and removes the east-drift term from the difference. The preparation modes of "
        "the 802M sheet (emergency 1.5 min, accelerated 3, normal 10 or 15, double gyrocompassing 25 min) are simulated "
        "with the same factors; navigation starts from what the alignment leaves (the alignment chapter).",
    ],
    "ru": [
        "Система выдаёт информацию об ориентации объекта относительно ортодромии, его координатах и скорости. На "
        "гиростабилизированной платформе (ГСП) расположены два трёхстепенных динамически настраиваемых гироскопа "
        "и два акселерометра; платформа управляется так, что её оси x, y, z следуют за ортодромическим "
        "сопровождающим трёхгранником ξ, η, ζ: ζ — восходящая нормаль к земному эллипсоиду, ξ и η горизонтальны, "
        "ξ направлена по ортодромии под путевым углом χ. Коррекция платформы в азимуте осуществляется только с "
        "угловой скоростью U sin φ; коррекция V_E tg φ/R не вводится, так что горизонтальный трёхгранник "
        "переносится вдоль пути параллельно.",
        "Уравнения идеальной работы. Направляющие косинусы u_ij между сопровождающим трёхгранником и гринвичской "
        "системой координат находятся из кинематических уравнений Пуассона по относительным угловым скоростям "
        "ω' = ω − U u; шесть из девяти уравнений решаются методом прямоугольников, остальные три косинуса — из "
        "условий ортогональности. Управляющие сигналы ГСП — абсолютная угловая скорость "
        "ω_ξ = −V_η/R_η − V_ξ/R_ξη, ω_η = V_ξ/R_ξ + V_η/R_ξη, ω_ζ = U u31, где 1/R_ξ = (1 + e'² u11²)/R_E, "
        "1/R_η = (1 + e'² u21²)/R_E, 1/R_ξη = e'² u11 u21/R_E. Абсолютная скорость вычисляется интегрированием "
        "кажущихся ускорений с поправками на переносные и кориолисовы ускорения W = ω × V и с горизонтальными "
        "проекциями гравитационного ускорения g' = U² R_E u31 (u11, u21). Широта, долгота и путевой угол "
        "находятся по направляющим косинусам, путевая скорость — по относительным угловым скоростям.",
        "Уравнения реальной работы. Вычислитель решает те же уравнения для приборных (вычисленных, со знаком "
        "волны) величин по измеренным сигналам; платформа отклонена от трёхгранника на малые углы α_x, α_y, α_z, "
        "подчиняющиеся уравнению dα/dt = Δω + ω_др − ω × α, поэтому акселерометры измеряют "
        "ã_x = a_ξ + α_z a_η − α_y a_ζ + Δa_x, ã_y = −α_z a_ξ + a_η + α_x a_ζ + Δa_y. При «прямом» моделировании "
        "уравнения идеальной и реальной работы интегрируются совместно на одном и том же истинном движении; "
        "разности их решений и есть ошибки системы. Уравнения ошибок получены линеаризацией уравнений реальной "
        "работы относительно идеальной (переменные δV, α и поворот β вычисленного трёхгранника; ψ = α − β "
        "удовлетворяет dψ/dt = ω_др − ω × ψ); в покое на сфере они дают колебания Шулера (84,4 мин), их поворот "
        "Фуко (2π/(U sin φ)) и суточные составляющие.",
        "Выставка перед навигацией. На стоянке платформа горизонтируется замкнутыми горизонтальными контурами "
        "(акселерометр → интеграторы → датчики моментов гироскопов, второго или третьего порядка, коэффициенты по "
        "заданным постоянной времени и затуханию) и гирокомпасируется: сигнал коррекции восточного канала, в равновесии "
        "U cos φ α_z, управляет азимутальным контуром, пока платформа не установится в плоскость меридиана с учётом "
        "заданного путевого угла. Двойное гирокомпасирование повторяет это при развороте платформы на 180° и исключает "
        "по разности составляющую восточного дрейфа. Режимы подготовки 802М (ЭП 1,5 мин, УП 3, НП 10 или 15, ГК 25 мин) "
        "моделируются с теми же погрешностями; навигация начинается с того, что оставляет выставка (раздел о выставке).",
    ],
}

FACTOR_LIST = {
    "en": ["initial levelling errors α_x(0), α_y(0)", "initial azimuth alignment error α_z(0); separately, an "
           "error of the initial track angle given to the computer", "initial velocity errors δV_ξ(0), δV_η(0)",
           "initial latitude and longitude errors δφ(0), δλ(0)", "constant drift of the horizontal-channel gyros",
           "constant drift of the azimuth-channel gyro", "accelerometer zero offsets (bias)",
           "zero offsets of the first integrators (acceleration → velocity)",
           "zero offsets of the second integrators (angular rate → direction cosines)",
           "accelerometer scale-factor instability", "transfer-coefficient instability of the first integrators",
           "transfer-coefficient instability of the second integrators",
           "transfer-coefficient instability of the correction loop"],
    "ru": ["погрешности начального горизонтирования α_x(0), α_y(0)", "погрешность начальной выставки в азимуте "
           "α_z(0); отдельно — погрешность ввода начального путевого угла", "погрешности начальной выставки "
           "скоростей δV_ξ(0), δV_η(0)", "погрешности начальной выставки широты и долготы δφ(0), δλ(0)",
           "угловая скорость дрейфа гироскопов горизонтальных каналов",
           "угловая скорость дрейфа гироскопа азимутального канала", "смещение нуля акселерометров",
           "смещение нулей первых интеграторов (ускорение → скорость)",
           "смещение нулей вторых интеграторов (угловая скорость → направляющие косинусы)",
           "нестабильность масштабного коэффициента (коэффициента передачи) акселерометров",
           "нестабильность коэффициента передачи первых интеграторов",
           "нестабильность коэффициента передачи вторых интеграторов",
           "нестабильность коэффициента передачи контура коррекции"],
}

#: the manual's 12 control questions (section 4) and their answers
QUESTIONS = {
    "ru": [
        ("Чем уравнения реальной работы отличаются от уравнений идеальной работы?",
         "Уравнения идеальной работы описывают систему с идеальными элементами и точными начальными условиями. "
         "Уравнения реальной работы записываются для приборных (вычисленных) величин и учитывают возмущающие "
         "факторы: отклонения платформы от сопровождающего трёхгранника на углы α_x, α_y, α_z (и уравнения для "
         "них, dα/dt = Δω + ω_др − ω × α, которых нет в идеальных уравнениях), ошибки акселерометров (смещения нуля, "
         "масштабные коэффициенты), дрейфы гироскопов, ошибки интеграторов и контура коррекции, ошибки начальной "
         "выставки. Разности решений реальных и идеальных уравнений — ошибки системы."),
        ("Как получают уравнения идеальной работы?",
         "Из кинематики сопровождающего трёхгранника и основного уравнения инерциальной навигации: угловое "
         "положение трёхгранника относительно Земли описывается направляющими косинусами, удовлетворяющими "
         "уравнениям Пуассона с относительной угловой скоростью ω' = ω − U u; абсолютная угловая скорость "
         "трёхгранника выражается через абсолютную скорость и радиусы кривизны эллипсоида; скорость — "
         "интегрированием кажущегося ускорения с поправками на переносные и кориолисовы ускорения W и с "
         "проекциями гравитационного ускорения g'. Все элементы считаются идеальными; уравнения решаются "
         "численно методом прямоугольников."),
        ("Как в системе используют гироскопы?",
         "Два трёхстепенных (динамически настраиваемых) гироскопа на ГСП служат чувствительными элементами "
         "системы стабилизации: к ним прикладываются управляющие моменты, пропорциональные вычисленной "
         "абсолютной угловой скорости ω~ сопровождающего трёхгранника, и платформа отрабатывает поворот так, что "
         "её оси x, y, z остаются параллельными осям ξ, η, ζ. Дрейф гироскопа ω_др поворачивает платформу "
         "относительно трёхгранника и является источником ошибок (факторы 5, 6)."),
        ("Как в системе используют акселерометры?",
         "Два акселерометра по осям x, y платформы измеряют горизонтальные составляющие кажущегося ускорения "
         "a_ξ, a_η. Вычислитель интегрирует их (с поправками W и g') в составляющие абсолютной скорости V_ξ, V_η, "
         "по которым формируются управляющие сигналы ГСП и, через уравнения Пуассона, координаты. Наклон "
         "платформы α даёт в их сигналах проекцию ускорения силы тяжести, что замыкает контур Шулера."),
        ("Что такое «кажущееся ускорение»?",
         "Разность абсолютного ускорения объекта и ускорения силы притяжения (гравитационного ускорения); это "
         "то, что измеряет акселерометр (удельная сила). На неподвижном основании горизонтальные составляющие "
         "кажущегося ускорения равны нулю, а вертикальная равна нормальной силе тяжести γ, направленной вверх."),
        ("Какую задачу решает преобразователь координат?",
         "Он преобразует угловые скорости сопровождающего трёхгранника в его угловое положение относительно "
         "гринвичской системы координат — решает уравнения Пуассона для направляющих косинусов u_ij — и "
         "вычисляет по ним географические координаты φ, λ и путевой угол χ; по относительным угловым скоростям он "
         "же даёт северную и восточную составляющие путевой скорости."),
        ("Как платформу располагают на объекте?",
         "ГСП устанавливается на объекте в кардановом подвесе, развязывающем её от угловых движений объекта; её "
         "оси удерживаются по осям сопровождающего трёхгранника (x по ξ вдоль ортодромии, y по η, z по вертикали) "
         "независимо от ориентации объекта, а углы крена, тангажа и курса снимаются с датчиков углов осей "
         "подвеса."),
        ("Зачем в системе нужны интеграторы?",
         "Первые интеграторы интегрируют кажущиеся ускорения (с поправками) в составляющие скорости; вторые — "
         "угловые скорости в направляющие косинусы, т. е. в координаты и путевой угол. Их смещения нулей и "
         "нестабильность коэффициентов передачи — факторы 8, 9, 11, 12; смещение первого интегратора "
         "эквивалентно смещению нуля акселерометра."),
        ("Как компенсируется влияние переносных и кориолисовых ускорений?",
         "Вычислитель формирует поправку W_ξ = ω_η V_ζ − ω_ζ V_η, W_η = ω_ζ V_ξ − ω_ξ V_ζ по вычисленным "
         "абсолютной угловой скорости и абсолютной скорости и вычитает её из сигналов акселерометров перед "
         "интегрированием; горизонтальные проекции гравитационного ускорения g' добавляются отдельно. {coriolis}"),
        ("Как используют уравнения Пуассона?",
         "Уравнения Пуассона du/dt = −ω' × u для столбцов матрицы направляющих косинусов по относительной угловой "
         "скорости трёхгранника интегрируются вычислителем (шесть из девяти — методом прямоугольников, остальные "
         "три — из ортогональности); по косинусам находятся φ = arctg(u31/√(1 − u31²)), λ = −arctg(u32/u33), "
         "χ = arctg(u21/u11). Те же уравнения, проинтегрированные точно, задают истинное движение."),
        ("Какие возмущающие факторы не учтены в приведённых реальных уравнениях работы?",
         "В уравнениях методических указаний учтены только ошибки ориентации платформы, постоянные ошибки "
         "акселерометров и постоянные дрейфы гироскопов. Не учтены: смещения нулей и нестабильность "
         "коэффициентов передачи интеграторов и контура коррекции, масштабные коэффициенты акселерометров (они "
         "добавлены в этой работе), а также переменные и случайные дрейфы и шумы, дрейфы, зависящие от "
         "ускорения, неортогональность и перекосы осей чувствительности, температурные погрешности, аномалии "
         "силы тяжести и уклонения отвесной линии, вертикальный канал, вибрации и ошибки дискретизации."),
        ("Какой сопровождающий трёхгранник используется в этой системе? Как направлены его оси?",
         "Ортодромический трёхгранник ξηζ: ось ζ — по восходящей нормали к земному эллипсоиду, оси ξ и η — в "
         "горизонтальной плоскости, ξ — по направлению ортодромии под путевым углом χ к северу, η — влево от неё "
         "(η = sin χ·N − cos χ·E). По азимуту трёхгранник корректируется только с угловой скоростью U sin φ, без "
         "V_E tg φ/R, т. е. переносится параллельно (трёхгранник «свободного азимута»)."),
    ],
    "en": [
        ("How do the equations of real operation differ from the equations of ideal operation?",
         "The ideal equations describe the system with perfect elements and exact initial conditions. The real "
         "equations are written for the instrument (computed) values and include the disturbing factors: the "
         "platform's deviation from the tracking trihedron by angles α_x, α_y, α_z (with their own equations "
         "dα/dt = Δω + ω_dr − ω × α, absent from the ideal ones), accelerometer errors (bias, scale factor), gyro "
         "drifts, errors of the integrators and of the correction loop, initial alignment errors. The differences "
         "of the real and ideal solutions are the errors of the system."),
        ("How are the equations of ideal operation obtained?",
         "From the kinematics of the tracking trihedron and the basic equation of inertial navigation: the "
         "trihedron's angular position relative to the Earth is described by direction cosines obeying the "
         "Poisson equations with the relative rate ω' = ω − U u; the trihedron's absolute rate is expressed "
         "through the absolute velocity and the radii of curvature of the ellipsoid; the velocity is the integral "
         "of the apparent acceleration corrected for the transport and Coriolis accelerations W and for the "
         "projections g' of gravitational acceleration. All elements are assumed perfect; the equations are solved "
         "numerically by the rectangle method."),
        ("How are the gyroscopes used in the system?",
         "Two three-degree-of-freedom (dynamically tuned) gyros on the platform are the sensors of its "
         "stabilisation loop: they are torqued by commands proportional to the computed absolute rate ω~ of the "
         "tracking trihedron and the platform follows, so its axes x, y, z stay parallel to ξ, η, ζ. A gyro's "
         "drift ω_dr turns the platform relative to the trihedron and is a source of errors (factors 5, 6)."),
        ("How are the accelerometers used in the system?",
         "Two accelerometers along the platform axes x, y measure the horizontal components a_ξ, a_η of the "
         "apparent acceleration. The computer integrates them (with the corrections W and g') into the absolute "
         "velocity V_ξ, V_η, which gives the platform commands and, through the Poisson equations, the "
         "coordinates. A platform tilt α adds a component of gravity to their outputs, which closes the Schuler "
         "loop."),
        ("What is the \"apparent acceleration\"?",
         "The difference between the vehicle's absolute acceleration and the gravitational acceleration: what an "
         "accelerometer measures (specific force). At rest its horizontal components are zero and the vertical "
         "one equals the normal gravity γ, pointing up."),
        ("What task does the coordinate converter solve?",
         "It turns the angular rates of the tracking trihedron into its angular position relative to the Greenwich "
         "frame — it solves the Poisson equations for the direction cosines u_ij — and computes from them the "
         "geographic coordinates φ, λ and the track angle χ; from the relative rates it also gives the north and "
         "east ground-velocity components."),
        ("How is the platform placed on the vehicle?",
         "The gyro-stabilised platform is mounted in gimbals that isolate it from the vehicle's angular motion; its "
         "axes are held along the tracking trihedron (x along ξ, the orthodrome, y along η, z vertical) whatever "
         "the vehicle's attitude, and roll, pitch and heading are read from the gimbal angle pick-offs."),
        ("Why does the system need integrators?",
         "The first integrators integrate the (corrected) apparent accelerations into velocities; the second ones "
         "integrate angular rates into direction cosines, i.e. coordinates and track angle. Their zero offsets and "
         "transfer-coefficient errors are factors 8, 9, 11, 12; the first integrator's offset is equivalent to an "
         "accelerometer bias."),
        ("How is the effect of the transport and Coriolis accelerations compensated?",
         "The computer forms the correction W_ξ = ω_η V_ζ − ω_ζ V_η, W_η = ω_ζ V_ξ − ω_ξ V_ζ from its computed "
         "absolute rate and absolute velocity and subtracts it from the accelerometer signals before integration; "
         "the horizontal projections g' of gravitational acceleration are added separately. {coriolis}"),
        ("How are the Poisson equations used?",
         "The Poisson equations du/dt = −ω' × u for the columns of the direction-cosine matrix, driven by the "
         "trihedron's relative rate, are integrated by the computer (six of nine by rectangles, the other three "
         "from orthogonality); φ = arctg(u31/√(1 − u31²)), λ = −arctg(u32/u33), χ = arctg(u21/u11) follow from "
         "the cosines. The same equations, integrated accurately, give the true motion."),
        ("Which disturbing factors are not included in the given equations of real operation?",
         "The manual's equations include only the platform misalignment, constant accelerometer errors and "
         "constant gyro drifts. Not included: the zero offsets and transfer-coefficient errors of the integrators "
         "and of the correction loop, the accelerometer scale factors (added in this work), and also time-varying "
         "and random drifts and noise, acceleration-sensitive drifts, non-orthogonality and misalignment of the "
         "sensitive axes, temperature errors, gravity anomalies and deflections of the vertical, the vertical "
         "channel, vibration and discretisation errors."),
        ("Which tracking trihedron is used in this system, and how are its axes directed?",
         "The orthodromic trihedron ξηζ: ζ along the upward normal of the Earth ellipsoid, ξ and η horizontal, ξ "
         "along the orthodrome at the track angle χ from north, η to its left (η = sin χ·N − cos χ·E). In azimuth "
         "it is corrected only at U sin φ, without V_E tg φ/R, so it is parallel-transported (a wander-azimuth "
         "frame)."),
    ],
}

#: (study, conclusion index) pairs that make the overall conclusions, in task order
OVERALL = (("factors", 0), ("factors", 2), ("requirements", 0), ("sphere", 0), ("sphere", 2), ("day", 0),
           ("day", 3), ("coriolis", 0), ("gravity", 1), ("i21", -1), ("refined", 1), ("refined", 2),
           ("alignment", 0))


def section_headings(lang: str = "en", studies=None) -> list[str]:
    """The headings of the report's sections, in order (for checks)."""
    from inslab.studies import STUDIES

    s = STRINGS[lang]
    names = list(STUDIES) if studies is None else list(studies)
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


def _table_view(res, tname, lang):
    from inslab import lang as L

    cols = res.tables[tname]
    names = list(cols)
    header = [res.column_ru.get(c, L.cell(c, "ru")) if lang == "ru" else c for c in names]
    n = len(cols[names[0]]) if names else 0
    rows = []
    for i in range(n):
        row = []
        for c in names:
            v, text = _fmt_cell(cols[c][i], lang)
            if text and lang == "ru":
                v = _cell_ru(v, getattr(res, "cells_ru", None))
            row.append({"v": v, "text": text})
        rows.append(row)
    t_en, t_ru = res.table_titles.get(tname, (tname, tname))
    return {"name": tname, "title": t_ru if lang == "ru" else t_en, "header": header, "rows": rows}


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


def _overall(results, lang):
    out = []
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
        out.append(prefix + cs[i])
    for name, (st, res, err) in results.items():
        if res is None:
            task = ", ".join(str(t) for t in st.task)
            if not st.task:
                task = st.title_ru if lang == "ru" else st.title_en
            out.append((f"Задание {task}: не выполнено — {err}." if lang == "ru"
                        else f"Task {task}: not done — {err}."))
    return out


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


def _context(results, lang, quick):
    import inslab

    s = STRINGS[lang]
    sections = [{"id": "goal", "heading": s["headings"]["goal"]},
                {"id": "system", "heading": s["headings"]["system"]}]
    studies, fig_no, tab_no = [], 0, 0
    for k, (name, (st, res, err)) in enumerate(results.items()):
        heading = _task_heading(lang, k + 3, st)
        sections.append({"id": f"task-{name}", "heading": heading})
        entry = {"name": name, "heading": heading, "task": ", ".join(str(t) for t in st.task),
                 "summary": st.summary_ru if lang == "ru" else st.summary_en, "error": err,
                 "figures": [], "tables": [], "methods": [], "conclusions": []}
        if res is not None:
            entry["methods"] = res.methods_ru if lang == "ru" else res.methods_en
            entry["conclusions"] = res.conclusions_ru if lang == "ru" else res.conclusions_en
            for p in res.figures:
                fig_no += 1
                cap = res.captions.get(Path(p).name, ("", ""))
                entry["figures"].append({"number": fig_no, "path": Path(p), "caption": cap[1] if lang == "ru" else cap[0],
                                         "b64": base64.b64encode(Path(p).read_bytes()).decode("ascii")})
            for tname in res.tables:
                tab_no += 1
                tv = _table_view(res, tname, lang)
                tv["number"] = tab_no
                entry["tables"].append(tv)
        studies.append(entry)
    n = len(results) + 3
    headings = {"goal": s["headings"]["goal"], "system": s["headings"]["system"],
                "questions": f"{n}. {s['headings']['questions']}",
                "conclusions": f"{n + 1}. {s['headings']['conclusions']}"}
    sections += [{"id": "questions", "heading": headings["questions"]},
                 {"id": "conclusions", "heading": headings["conclusions"]}]
    note = _coriolis_note(results, lang)
    questions = [{"q": q, "a": a.replace("{coriolis}", note).strip()} for q, a in QUESTIONS[lang]]
    return {
        "lang": lang, "s": s, "headings": headings, "sections": sections, "quick": quick,
        "generated": _dt.datetime.now().strftime("%Y-%m-%d %H:%M"), "version": inslab.__version__,
        "text": {"goal": GOAL[lang], "system": SYSTEM_TEXT[lang]},
        "factor_list": [{"num": i + 1, "text": t} for i, t in enumerate(FACTOR_LIST[lang])],
        "studies": studies, "questions": questions, "overall": _overall(results, lang),
    }


def render_html(ctx: dict) -> str:
    """The report's HTML from the template."""
    import jinja2

    env = jinja2.Environment(loader=jinja2.PackageLoader("inslab", "templates"),
                             autoescape=jinja2.select_autoescape(["html", "j2"]), trim_blocks=False,
                             lstrip_blocks=False, keep_trailing_newline=True)
    return env.get_template("report.html.j2").render(**ctx)


# ------------------------------------------------------------------------------------------
# the PDF: pages of text set with fig.text, the figures as images
# ------------------------------------------------------------------------------------------
class _PdfWriter:
    W, H = 8.27, 11.69          # A4 [in]
    M = 0.75                    # margin [in]
    SANS = "DejaVu Sans"
    MONO = "DejaVu Sans Mono"

    def __init__(self, fh, title: str, lang: str):
        from inslab.studies._common import plt

        self.plt = plt()
        from matplotlib.backends.backend_pdf import PdfPages
        from matplotlib.backends.backend_agg import RendererAgg
        from matplotlib.font_manager import FontProperties

        self.pdf = PdfPages(fh, metadata={"Title": title, "Creator": "inslab"})
        self.renderer = RendererAgg(100, 100, 72)
        self.FP = FontProperties
        self.fig = None
        self.y = 0.0
        self.page = 0
        self.lang = lang
        self._wcache = {}

    # -- measurement --------------------------------------------------------------------
    def _width(self, text, size, weight="normal"):
        key = (text, size, weight)
        w = self._wcache.get(key)
        if w is None:
            fp = self.FP(family=self.SANS, size=size, weight=weight)
            w, _, _ = self.renderer.get_text_width_height_descent(text, fp, ismath=False)
            w = w / 72.0
            self._wcache[key] = w
        return w

    def _wrap(self, text, size, width, weight="normal"):
        words = text.split(" ")
        lines, cur = [], ""
        for wd in words:
            trial = wd if not cur else cur + " " + wd
            if self._width(trial, size, weight) <= width or not cur:
                cur = trial
            else:
                lines.append(cur)
                cur = wd
        if cur:
            lines.append(cur)
        return lines

    # -- pages --------------------------------------------------------------------------
    def _flush(self):
        if self.fig is not None:
            self.pdf.savefig(self.fig)
            self.plt.close(self.fig)
            self.fig = None

    def new_page(self):
        self._flush()
        self.page += 1
        self.fig = self.plt.figure(figsize=(self.W, self.H))
        self.fig.text(0.5, 0.4 / self.H, f"{STRINGS[self.lang]['page']} {self.page}", ha="center", fontsize=8,
                      color="0.4", family=self.SANS)
        self.y = self.H - self.M

    def _need(self, h):
        if self.fig is None or self.y - h < self.M:
            self.new_page()

    def _line(self, x, text, size, weight="normal", family=None, color="k"):
        self.fig.text(x / self.W, self.y / self.H, text, fontsize=size, weight=weight, family=family or self.SANS,
                      va="top", ha="left", color=color)

    def heading(self, text, level=1):
        size = {0: 17, 1: 14, 2: 11.5}[level]
        width = self.W - 2 * self.M
        lines = self._wrap(text, size, width, "bold")
        lh = size * 1.35 / 72
        self._need(lh * len(lines) + 0.5)
        self.y -= 0.12 if level else 0.0
        for ln in lines:
            self._line(self.M, ln, size, "bold")
            self.y -= lh
        self.y -= 0.06

    def para(self, text, size=9.0, indent=0.0, bullet=None, color="k"):
        width = self.W - 2 * self.M - indent
        lines = self._wrap(text, size, width)
        lh = size * 1.32 / 72
        for k, ln in enumerate(lines):
            self._need(lh)
            if k == 0 and bullet:
                self._line(self.M + indent - 0.08 - self._width(bullet, size), bullet, size, color=color)
            self._line(self.M + indent, ln, size, color=color)
            self.y -= lh
        self.y -= 0.05

    def image(self, path, caption):
        img = self.plt.imread(str(path))
        h_px, w_px = img.shape[:2]
        width = self.W - 2 * self.M
        height = width * h_px / w_px
        cap_lines = self._wrap(caption, 8, width)
        cap_h = len(cap_lines) * 8 * 1.3 / 72 + 0.1
        max_h = self.H - 2 * self.M - cap_h - 0.2
        if height > max_h:
            width *= max_h / height
            height = max_h
        self._need(height + cap_h + 0.1)
        x0 = self.M + (self.W - 2 * self.M - width) / 2
        ax = self.fig.add_axes([x0 / self.W, (self.y - height) / self.H, width / self.W, height / self.H])
        ax.imshow(img, interpolation="antialiased")
        ax.axis("off")
        self.y -= height + 0.05
        for ln in cap_lines:
            self._line(self.M, ln, 8, color="0.25")
            self.y -= 8 * 1.3 / 72
        self.y -= 0.12

    def table(self, title, header, rows):
        """A table as monospaced text, split into blocks of columns that fit the page width."""
        size = 6.3
        cw = size * 0.602 / 72  # DejaVu Sans Mono advance [in]
        max_chars = int((self.W - 2 * self.M) / cw)
        cells = [[c["v"] for c in r] for r in rows]
        textcol = [any(r[j]["text"] for r in rows) for j in range(len(header))]
        cap = 34

        def clip(s):
            return s if len(s) <= cap else s[:cap - 1] + "…"

        header = [clip(h) for h in header]
        cells = [[clip(c) for c in r] for r in cells]
        widths = [max([len(header[j])] + [len(r[j]) for r in cells]) for j in range(len(header))]
        blocks, cur, used = [], [0], widths[0] + 2
        for j in range(1, len(header)):
            if used + widths[j] + 2 > max_chars and len(cur) > 1:
                blocks.append(cur)
                cur, used = [0], widths[0] + 2
            cur.append(j)
            used += widths[j] + 2
        blocks.append(cur)
        lh = size * 1.3 / 72
        self.para(title, 8.5, color="0.1")
        for blk in blocks:
            def fmt(vals):
                return "  ".join(vals[j].ljust(widths[j]) if (j == blk[0] or textcol[j]) else vals[j].rjust(widths[j])
                                 for j in blk)

            def head():
                self._line(self.M, fmt(header), size, "bold", self.MONO)
                self.y -= lh
                self._line(self.M, "-" * min(max_chars, sum(widths[j] + 2 for j in blk)), size, family=self.MONO)
                self.y -= lh

            self._need(lh * 4)
            head()
            for r in cells:
                if self.y - lh < self.M:
                    self.new_page()
                    head()
                self._line(self.M, fmt(r), size, family=self.MONO)
                self.y -= lh
            self.y -= 0.08
        self.y -= 0.06

    def close(self):
        self._flush()
        self.pdf.close()


def render_pdf(ctx: dict, path: Path) -> Path:
    """The report's PDF (same sections as the HTML), written atomically."""
    s = ctx["s"]
    with io.atomic_open(path, "wb") as fh:
        w = _PdfWriter(fh, s["title"], ctx["lang"])
        w.new_page()
        w.y -= 1.2
        w.heading(s["title"], 0)
        w.para(f"{s['generated']}: {ctx['generated']} · inslab {ctx['version']}" +
               (f" · {s['quick_note']}" if ctx["quick"] else ""), 9, color="0.35")
        w.y -= 0.2
        w.heading(s["contents"], 1)
        for sec in ctx["sections"]:
            w.para(sec["heading"], 9.5)
        w.new_page()
        w.heading(ctx["headings"]["goal"], 1)
        for p in ctx["text"]["goal"]:
            w.para(p)
        w.heading(ctx["headings"]["system"], 1)
        for p in ctx["text"]["system"]:
            w.para(p)
        w.heading(s["factors_list"], 2)
        for f in ctx["factor_list"]:
            w.para(f["text"], indent=0.3, bullet=f"{f['num']}.")
        for st in ctx["studies"]:
            w.new_page()
            w.heading(st["heading"], 1)
            if st["task"]:
                meta = f"{s['task']} {st['task']} · {s['study']} {st['name']} · "
            else:  # a study beyond the manual's tasks: its identifier only in the English report
                meta = "" if ctx["lang"] == "ru" else f"{s['study']} {st['name']} · "
            w.para(meta + st["summary"], 8.5, color="0.35")
            if st["error"]:
                w.para(f"{s['unavailable']}: {st['error']}", 9.5, color="C1")
                continue
            w.heading(s["method"], 2)
            for m in st["methods"]:
                w.para(m, 8.8)
            w.heading(s["conclusions"], 2)
            for c in st["conclusions"]:
                w.para(c, 9, indent=0.22, bullet="•")
            for fig in st["figures"]:
                w.image(fig["path"], f"{s['figure']} {fig['number']}. {fig['caption']}")
            for tb in st["tables"]:
                w.table(f"{s['table']} {tb['number']}. {tb['title']}", tb["header"], tb["rows"])
        w.new_page()
        w.heading(ctx["headings"]["questions"], 1)
        for k, q in enumerate(ctx["questions"]):
            w.para(f"{k + 1}. {q['q']}", 9.5, color="0.05")
            w.para(q["a"], 9, indent=0.3)
        w.heading(ctx["headings"]["conclusions"], 1)
        for k, c in enumerate(ctx["overall"]):
            w.para(c, 9, indent=0.3, bullet=f"{k + 1}.")
        w.close()
    return Path(path)


# ------------------------------------------------------------------------------------------
def build_report(scenario=None, outdir="report", lang: str = "en", quick: bool = False,
                 studies=None, *, executor=None, progress=None) -> dict[str, Path]:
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

    Returns
    -------
    dict
        ``{"html": path, "pdf": path, <study>: its output folder, ...}``.
    """
    from inslab.studies import STUDIES

    if lang not in LANGS:
        raise ValueError(f"lang: expected one of {', '.join(LANGS)}, got {lang!r}")
    names = list(STUDIES) if studies is None else list(studies)
    unknown = [n for n in names if n not in STUDIES]
    if unknown:
        raise ValueError(f"unknown studies {unknown}; expected some of {', '.join(STUDIES)}")
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    results = _run_studies(scenario, outdir, lang, quick, names, executor, progress)
    ctx = _context(results, lang, quick)
    paths: dict[str, Path] = {"html": io.write_text(outdir / "report.html", render_html(ctx))}
    paths["pdf"] = render_pdf(ctx, outdir / "report.pdf")
    for name in names:
        paths[name] = outdir / name
    return paths
