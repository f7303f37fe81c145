"""Words of the outputs in English and Russian: units, the factors' names (from the factor
registry :mod:`inslab.errors`) and the identifiers that the studies' tables hold as data.

The studies' tables keep language-neutral identifiers (factor keys such as ``gyro_drift[2]``,
case names such as ``parked``) and write them to CSV as they are; the report renders a cell in
Russian with :func:`cell`, a unit with :func:`unit`.
"""
from __future__ import annotations

import re

from inslab.errors import FACTOR_COMPONENTS, FACTOR_TITLES_RU, FACTORS, component_title

#: display units -> Russian
UNITS_RU = {
    "deg": "°", "°": "°", "deg/h": "°/ч", "°/h": "°/ч", "arcmin": "угл. мин", "arcsec": "угл. с",
    "m/s": "м/с", "km/h": "км/ч", "m": "м", "km": "км", "s": "с", "min": "мин", "h": "ч",
    "ppm": "млн⁻¹", "ug": "мкg", "µg": "мкg", "mg": "мg", "g": "g", "m/s^2": "м/с²", "m/s²": "м/с²",
    "rad": "рад", "rad/s": "рад/с", "%": "%", "-": "—", "1": "—",
}

#: identifiers and short English phrases the studies put into table cells -> Russian
TERMS_RU = {
    "parked": "стоянка", "cruise": "полёт", "cruise_E": "полёт на восток", "cruise with turns": "полёт с разворотами",
    "route": "маршрут", "legs": "участки движения", "flight": "профиль полёта", "constant": "постоянный фактор", "none": "нет", "typical": "типовые", "all": "все",
    "coriolis_part": "кориолисова часть", "transport_only": "только переносная часть", "full": "полная",
    "N": "С", "E": "В", "NE": "СВ", "S": "Ю", "W": "З",
    "coordinates": "координаты", "ground_speed": "путевая скорость", "vertical": "вертикаль",
    "heading_drift": "уход гироскопического курса", "parking_heading": "стояночный курс",
    "attitude_output": "углы крена, тангажа, курса",
    "Schuler": "Шулера", "Foucault": "Фуко", "Earth (sidereal day)": "Земли (звёздные сутки)",
    "foucault": "Фуко", "earth_rate": "суточное", "schuler": "Шулера",
    "ignored by the geographic system": "геогр. система не использует",
    "maps exactly only at the equator": "соответствие точно только на экваторе",
    "not mapped at chi = 90 deg (zero in the I-21 run)": "не пересчитывается при χ = 90° (ноль в расчёте И-21)",
    "sqrt(MN)": "√(MN)", "rectangle": "прямоугольников", "heun": "Хойна", "rk4": "Рунге–Кутты 4-го порядка",
    "direct": "прямое", "linear": "линейное", "refined": "уточнённое", "closed": "аналитическое",
    "yes": "да", "no": "нет", "True": "да", "False": "нет",
    # the alignment study (modes, inputs, quantities)
    "emergency": "ЭП (экстренная)", "accelerated": "УП (ускоренная)", "normal_10": "НП 10", "normal_15": "НП 15",
    "double_gyrocompassing": "ГК (двойное гирокомпасирование)", "initial_tilt": "наклоны до выставки",
    "initial_azimuth": "азимут до выставки", "turn_error": "ошибка разворота на 180°", "turn error": "ошибка разворота на 180°",
    "drift_change[0]": "изменение дрейфа x между положениями", "drift_change[1]": "изменение дрейфа y между положениями",
    "RSS": "среднеквадратичная сумма", "exact": "точная", "small_angle": "малых углов", "residual east drift": "остаточный восточный дрейф",
    "east accelerometer bias": "восточное смещение нуля акселерометра",
    "east drift change between positions": "изменение восточного дрейфа между положениями",
}

_COMPONENT = re.compile(r"^([a-z0-9_]+)(?:\[(\d+)\])?$")


def unit(u: str, lang: str = "en") -> str:
    """A display unit in the language (unknown units unchanged)."""
    return UNITS_RU.get(u, u) if lang == "ru" else u


def factor_name(key: str, index: int | None = None, lang: str = "en") -> str:
    """A factor (index None: the whole factor) or one of its components, by name."""
    if index is None and FACTORS[key].size > 1:
        return FACTOR_TITLES_RU[key] if lang == "ru" else FACTORS[key].title
    return component_title(key, index, lang)


def _factor_ru(text: str):
    m = _COMPONENT.match(text)
    if not m or m.group(1) not in FACTORS:
        return None
    key, idx = m.group(1), m.group(2)
    if idx is None:
        return FACTOR_TITLES_RU[key] if FACTORS[key].size > 1 else component_title(key, None, "ru")
    i = int(idx)
    return component_title(key, i, "ru") if i < len(FACTOR_COMPONENTS[key]) else None


def _english_titles() -> dict[str, str]:
    out = {info.title: FACTOR_TITLES_RU[k] for k, info in FACTORS.items()}
    for k, comps in FACTOR_COMPONENTS.items():
        out.update({en: ru for en, ru in comps})
    return out


def cell(text: str, lang: str = "en") -> str:
    """A table cell's text in the language: factor keys and components, factor titles, units
    and the known identifiers (:data:`TERMS_RU`) are translated; anything else is kept."""
    if lang != "ru" or not isinstance(text, str):
        return text
    t = text.strip()
    for table in (TERMS_RU, UNITS_RU):
        if t in table:
            return table[t]
    f = _factor_ru(t)
    if f is not None:
        return f
    m = re.match(r"^([-+]?[0-9][0-9.eE+-]*) (\S+)$", t)
    if m and m.group(2) in UNITS_RU:  # a magnitude as written, "100 ppm"
        return f"{m.group(1).replace('.', ',')} {UNITS_RU[m.group(2)]}"
    parts = t.split(", ")
    if len(parts) > 1 and all(re.match(r"^\S+ [0-9.]+%$", p) for p in parts):  # "name 12%, name 4%"
        return ", ".join(f"{cell(p.rsplit(' ', 1)[0], 'ru')} {p.rsplit(' ', 1)[1][:-1]} %" for p in parts)
    m = re.match(r"^(\S+) ([0-9.]+)%$", t)
    if m:
        return f"{cell(m.group(1), 'ru')} {m.group(2)} %"
    m = re.match(r"^none up to (\S+) (\S+)$", t)
    if m:  # requirements: no figure limits the factor within the searched range
        return f"нет (до {m.group(1).replace('.', ',')} {unit(m.group(2), 'ru')})"
    return _english_titles().get(t, text)
