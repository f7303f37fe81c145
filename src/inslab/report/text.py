"""The report's words: the strings of both languages, the goal, the system's description (with
its equations referred to by key, see :mod:`inslab.report_math`), the factors, the 12 control
questions and their answers, and which conclusions make the overall ones."""
from __future__ import annotations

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
        "page": "page", "fig_ref": "Fig.", "figs_ref": "Figs.", "tab_ref": "Table", "tabs_ref": "Tables",
        "see": "See", "results": "Results", "unit": "unit", "equation": "Equation",
        "pdf_header": "Laboratory report: platform INS with an orthodromic trihedron",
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
        "fig_ref": "рис.", "figs_ref": "рис.", "tab_ref": "табл.", "tabs_ref": "табл.", "see": "См.",
        "results": "Результаты", "unit": "ед.", "equation": "Уравнение",
        "pdf_header": "Лабораторная работа: платформенная ИНС с ортодромическим трёхгранником",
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

#: the description of the system (section 2): ("p", text with $inline math$ and {eq:key}),
#: ("h3", subheading), ("eq", key of :data:`inslab.report_math.EQUATIONS`), ("errors", "")
#: (the derived error equations and their symbols)
SYSTEM_TEXT = {
    "en": [
        ("p", "The system gives the vehicle's orientation relative to the orthodrome, its coordinates and velocity. A "
              "gyro-stabilised platform carries two three-degree-of-freedom dynamically tuned gyros and two "
              "accelerometers; it is torqued so that its axes x, y, z follow the orthodromic trihedron ξ, η, ζ: ζ is "
              "the upward normal of the Earth ellipsoid, ξ and η are horizontal, ξ along the orthodrome at the track "
              "angle $\\chi$. The azimuth correction is the Earth-rate term $U\\sin\\varphi$ only; the transport term "
              "$V_E \\operatorname{tg}\\varphi/R$ is deliberately not applied, so the horizontal frame is "
              "parallel-transported along the path."),
        ("h3", "2.1. Equations of ideal operation"),
        ("p", "The direction cosines $u_{ij}$ between the trihedron and the Greenwich frame obey the Poisson "
              "equations {eq:poisson} (j = 1, 2, 3) driven by the relative rates {eq:relative}; six of the nine are "
              "integrated by rectangles, the other three follow from orthogonality. The platform command is the "
              "absolute rate {eq:rates} with the inverse radii of curvature {eq:radii}:"),
        ("eq", "poisson"), ("eq", "relative"), ("eq", "rates"), ("eq", "radii"),
        ("p", "The absolute velocity is integrated from the apparent accelerations {eq:velocity} with the "
              "transport/Coriolis correction $\\mathbf{W} = \\boldsymbol{\\omega}\\times\\mathbf{V}$ {eq:coriolis} "
              "and the horizontal projections of gravitational acceleration {eq:gravity}; the coordinates and the "
              "track angle follow from the cosines {eq:coordinates}, the ground velocity from the relative rates."),
        ("eq", "velocity"), ("eq", "coriolis"), ("eq", "gravity"), ("eq", "coordinates"),
        ("h3", "2.2. Equations of real operation"),
        ("p", "The computer runs the same equations on its own values (with a tilde) from the measured signals "
              "{eq:computer}; the platform is off the trihedron by small angles $\\alpha_x, \\alpha_y, \\alpha_z$, "
              "which obey {eq:platform}, so the accelerometers sense {eq:accelerometers}. Direct modelling "
              "integrates the ideal and the real equations side by side on the same true motion; their differences "
              "are the errors of the system."),
        ("eq", "platform"), ("eq", "accelerometers"), ("eq", "computer"),
        ("h3", "2.3. Error equations"),
        ("p", "The error equations are the linearisation of the real equations about the ideal ones, state "
              "$\\delta V_\\xi, \\delta V_\\eta$, the platform angles $\\boldsymbol{\\alpha}$ and the rotation "
              "$\\boldsymbol{\\beta}$ of the computed trihedron. They are derived mechanically with SymPy "
              "(inslab derive) and printed here as derived, for a spherical computer Earth ($e'^{2} = 0$) at "
              "$h = 0$ with every correction applied, equations {eq:err_dv_xi}–{eq:err_beta_z}:"),
        ("errors", ""),
        ("p", "The difference $\\boldsymbol{\\psi}$ of the two angles obeys {eq:psi}: at rest on a sphere the "
              "equations give the Schuler oscillation {eq:schuler}, its Foucault rotation and the 24-hour terms "
              "{eq:foucault}."),
        ("eq", "psi"),
        ("h3", "2.4. Closed forms"),
        ("p", "Neglecting the Earth's rotation, the position error of one channel from an initial tilt "
              "$\\alpha_0$, an accelerometer bias $\\Delta a$ and a gyro drift $\\omega_{\\mathrm{dr}}$ is "
              "{eq:closed_tilt}, {eq:closed_bias}, {eq:closed_drift}; the Earth's rotation adds the periods "
              "{eq:schuler} and {eq:foucault}."),
        ("eq", "schuler"), ("eq", "foucault"), ("eq", "closed_tilt"), ("eq", "closed_bias"), ("eq", "closed_drift"),
        ("h3", "2.5. The 802M accuracy figures"),
        ("p", "Each figure of product 802M (2σ) is read from the outputs as follows: the coordinates "
              "{eq:spec_coordinates}, the ground speed over the first hour {eq:spec_ground_speed}, the vertical "
              "{eq:spec_vertical}, the gyroscopic heading drift {eq:spec_heading_drift} and the parking heading "
              "after double gyrocompassing {eq:spec_parking}."),
        ("eq", "spec_coordinates"), ("eq", "spec_ground_speed"), ("eq", "spec_vertical"),
        ("eq", "spec_heading_drift"), ("eq", "spec_parking"),
        ("h3", "2.6. Alignment before navigation"),
        ("p", "Parked, the platform is levelled by closing the horizontal loops (accelerometer → integrators → gyro "
              "torquing, second or third order, gains from a time constant and a damping ratio) and gyrocompassed: "
              "the east channel's torquing signal, $U\\cos\\varphi\\,\\alpha_z$ at equilibrium, drives the azimuth "
              "loop until the platform stands in the meridian plus the stored track. Double gyrocompassing repeats "
              "it with the platform turned by 180° and removes the east-drift term from the difference. The "
              "preparation modes of the 802M sheet (emergency 1.5 min, accelerated 3, normal 10 or 15, double "
              "gyrocompassing 25 min) are simulated with the same factors; navigation starts from what the "
              "alignment leaves (the alignment chapter)."),
    ],
    "ru": [
        ("p", "Система выдаёт информацию об ориентации объекта относительно ортодромии, его координатах и скорости. "
              "На гиростабилизированной платформе (ГСП) расположены два трёхстепенных динамически настраиваемых "
              "гироскопа и два акселерометра; платформа управляется так, что её оси x, y, z следуют за "
              "ортодромическим сопровождающим трёхгранником ξ, η, ζ: ζ — восходящая нормаль к земному эллипсоиду, "
              "ξ и η горизонтальны, ξ направлена по ортодромии под путевым углом $\\chi$. Коррекция платформы в "
              "азимуте осуществляется только с угловой скоростью $U\\sin\\varphi$; коррекция "
              "$V_E \\operatorname{tg}\\varphi/R$ не вводится, так что горизонтальный трёхгранник переносится "
              "вдоль пути параллельно."),
        ("h3", "2.1. Уравнения идеальной работы"),
        ("p", "Направляющие косинусы $u_{ij}$ между сопровождающим трёхгранником и гринвичской системой координат "
              "находятся из кинематических уравнений Пуассона {eq:poisson} (j = 1, 2, 3) по относительным угловым "
              "скоростям {eq:relative}; шесть из девяти уравнений решаются методом прямоугольников, остальные три "
              "косинуса — из условий ортогональности. Управляющие сигналы ГСП — абсолютная угловая скорость "
              "{eq:rates} с обратными радиусами кривизны {eq:radii}:"),
        ("eq", "poisson"), ("eq", "relative"), ("eq", "rates"), ("eq", "radii"),
        ("p", "Абсолютная скорость вычисляется интегрированием кажущихся ускорений {eq:velocity} с поправками на "
              "переносные и кориолисовы ускорения $\\mathbf{W} = \\boldsymbol{\\omega}\\times\\mathbf{V}$ "
              "{eq:coriolis} и с горизонтальными проекциями гравитационного ускорения {eq:gravity}; широта, долгота "
              "и путевой угол находятся по направляющим косинусам {eq:coordinates}, путевая скорость — по "
              "относительным угловым скоростям."),
        ("eq", "velocity"), ("eq", "coriolis"), ("eq", "gravity"), ("eq", "coordinates"),
        ("h3", "2.2. Уравнения реальной работы"),
        ("p", "Вычислитель решает те же уравнения для приборных (вычисленных, со знаком волны) величин по "
              "измеренным сигналам {eq:computer}; платформа отклонена от трёхгранника на малые углы "
              "$\\alpha_x, \\alpha_y, \\alpha_z$, подчиняющиеся уравнению {eq:platform}, поэтому акселерометры "
              "измеряют {eq:accelerometers}. При «прямом» моделировании уравнения идеальной и реальной работы "
              "интегрируются совместно на одном и том же истинном движении; разности их решений и есть ошибки "
              "системы."),
        ("eq", "platform"), ("eq", "accelerometers"), ("eq", "computer"),
        ("h3", "2.3. Уравнения ошибок"),
        ("p", "Уравнения ошибок получены линеаризацией уравнений реальной работы относительно идеальной; переменные "
              "$\\delta V_\\xi, \\delta V_\\eta$, углы платформы $\\boldsymbol{\\alpha}$ и поворот "
              "$\\boldsymbol{\\beta}$ вычисленного трёхгранника. Они выведены механически с помощью SymPy "
              "(inslab derive) и приведены в том виде, в каком получены, для сферической модели Земли вычислителя "
              "($e'^{2} = 0$) при $h = 0$ со всеми поправками — уравнения {eq:err_dv_xi}–{eq:err_beta_z}:"),
        ("errors", ""),
        ("p", "Разность углов $\\boldsymbol{\\psi}$ удовлетворяет {eq:psi}: в покое на сфере уравнения дают "
              "колебания Шулера {eq:schuler}, их поворот Фуко и суточные составляющие {eq:foucault}."),
        ("eq", "psi"),
        ("h3", "2.4. Решения в замкнутом виде"),
        ("p", "Без учёта вращения Земли ошибка места одного канала от начального наклона $\\alpha_0$, смещения нуля "
              "акселерометра $\\Delta a$ и дрейфа гироскопа $\\omega_{\\mathrm{dr}}$ равна {eq:closed_tilt}, "
              "{eq:closed_bias}, {eq:closed_drift}; вращение Земли добавляет периоды {eq:schuler} и {eq:foucault}."),
        ("eq", "schuler"), ("eq", "foucault"), ("eq", "closed_tilt"), ("eq", "closed_bias"), ("eq", "closed_drift"),
        ("h3", "2.5. Точностные характеристики изделия 802М"),
        ("p", "Каждая характеристика изделия 802М (2σ) определяется по выходным сигналам так: координаты "
              "{eq:spec_coordinates}, путевая скорость в течение первого часа {eq:spec_ground_speed}, вертикаль "
              "{eq:spec_vertical}, уход гироскопического курса {eq:spec_heading_drift} и стояночный курс после "
              "двойного гирокомпасирования {eq:spec_parking}."),
        ("eq", "spec_coordinates"), ("eq", "spec_ground_speed"), ("eq", "spec_vertical"),
        ("eq", "spec_heading_drift"), ("eq", "spec_parking"),
        ("h3", "2.6. Выставка перед навигацией"),
        ("p", "На стоянке платформа горизонтируется замкнутыми горизонтальными контурами (акселерометр → "
              "интеграторы → датчики моментов гироскопов, второго или третьего порядка, коэффициенты по заданным "
              "постоянной времени и затуханию) и гирокомпасируется: сигнал коррекции восточного канала, в "
              "равновесии $U\\cos\\varphi\\,\\alpha_z$, управляет азимутальным контуром, пока платформа не "
              "установится в плоскость меридиана с учётом заданного путевого угла. Двойное гирокомпасирование "
              "повторяет это при развороте платформы на 180° и исключает по разности составляющую восточного "
              "дрейфа. Режимы подготовки 802М (ЭП 1,5 мин, УП 3, НП 10 или 15, ГК 25 мин) моделируются с теми же "
              "погрешностями; навигация начинается с того, что оставляет выставка (раздел о выставке)."),
    ],
}

#: the symbols of the derived error equations (after them in section 2.3)
ERROR_LEGEND = {
    "en": "Here $\\omega_{\\mathrm{dr}\\,x,y,z}$ are the gyro drifts (factors 5, 6), $\\Delta a_{x,y}$ the accelerometer "
          "biases (7), $\\Delta_{1}$, $\\Delta_{2}$ the zero offsets of the first and second integrators (8, 9), "
          "$\\delta_{a}$ the accelerometer scale-factor errors (10), $\\delta_{1}$, $\\delta_{2}$, $\\delta_{c}$ the "
          "transfer-coefficient errors of the integrators and the correction loop (11–13) [dimensionless]; "
          "$a_\\xi, a_\\eta, a_\\zeta$ the apparent accelerations [m/s²]; $u_{ij}$, $V$ the reference values.",
    "ru": "Здесь $\\omega_{\\mathrm{dr}\\,x,y,z}$ — дрейфы гироскопов (факторы 5, 6), $\\Delta a_{x,y}$ — смещения нуля "
          "акселерометров (7), $\\Delta_{1}$, $\\Delta_{2}$ — смещения нулей первых и вторых интеграторов (8, 9), "
          "$\\delta_{a}$ — погрешности масштабных коэффициентов акселерометров (10), $\\delta_{1}$, $\\delta_{2}$, "
          "$\\delta_{c}$ — погрешности коэффициентов передачи интеграторов и контура коррекции (11–13) "
          "[безразмерные]; $a_\\xi, a_\\eta, a_\\zeta$ — кажущиеся ускорения [м/с²]; $u_{ij}$, $V$ — опорные значения.",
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
         "Вычислитель формирует поправку {math:coriolis} по вычисленным "
         "абсолютной угловой скорости и абсолютной скорости и вычитает её из сигналов акселерометров перед "
         "интегрированием; горизонтальные проекции гравитационного ускорения g' добавляются отдельно. {coriolis}"),
        ("Как используют уравнения Пуассона?",
         "Уравнения Пуассона {math:poisson_vector} для столбцов матрицы направляющих косинусов по относительной угловой "
         "скорости трёхгранника интегрируются вычислителем (шесть из девяти — методом прямоугольников, остальные "
         "три — из ортогональности); по косинусам находятся {math:coordinates}. "
         "Те же уравнения, проинтегрированные точно, задают истинное движение."),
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
         "({math:eta_axis}). По азимуту трёхгранник корректируется только с угловой скоростью {math:azimuth_rate}, без "
         "{math:azimuth_omitted}, т. е. переносится параллельно (трёхгранник «свободного азимута»)."),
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
         "The computer forms the correction {math:coriolis} from its computed "
         "absolute rate and absolute velocity and subtracts it from the accelerometer signals before integration; "
         "the horizontal projections g' of gravitational acceleration are added separately. {coriolis}"),
        ("How are the Poisson equations used?",
         "The Poisson equations {math:poisson_vector} for the columns of the direction-cosine matrix, driven by the "
         "trihedron's relative rate, are integrated by the computer (six of nine by rectangles, the other three "
         "from orthogonality); {math:coordinates} follow from "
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
         "along the orthodrome at the track angle χ from north, η to its left ({math:eta_axis}). In azimuth "
         "it is corrected only at {math:azimuth_rate}, without {math:azimuth_omitted}, so it is parallel-transported "
         "(a wander-azimuth "
         "frame)."),
    ],
}

#: control question (index) -> the equations of section 2 its answer rests on
QUESTION_EQUATIONS = {0: ("platform", "accelerometers", "computer"), 1: ("poisson", "relative", "rates", "radii",
                                                                         "velocity"),
                      2: ("platform",), 3: ("accelerometers", "velocity"), 5: ("poisson", "coordinates"),
                      8: ("coriolis", "gravity"), 9: ("poisson", "coordinates")}

#: (study, conclusion index) pairs that make the overall conclusions, in task order
OVERALL = (("factors", 0), ("factors", 2), ("requirements", 0), ("sphere", 0), ("sphere", 2), ("day", 0),
           ("day", 3), ("coriolis", 0), ("gravity", 1), ("i21", -1), ("refined", 1), ("refined", 2),
           ("alignment", 0))

