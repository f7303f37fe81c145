"""The report speaks one language: the Russian report has none of the factor registry's English
words, the English report no Russian at all; the registry carries both languages."""
import html
import re

import pytest

from inslab import lang as L
from inslab.errors import FACTOR_COMPONENTS, FACTOR_TITLES_RU, FACTORS
from _report_cache import full_report


def _registry_words(language: str) -> set[str]:
    """Words (>= 4 letters) of the factor registry in one language: the titles, the component
    names and, for English, the config keys themselves (they are identifiers, not Russian)."""
    texts = []
    for key, info in FACTORS.items():
        if language == "en":
            texts += [info.title, key] + [en for en, _ in FACTOR_COMPONENTS[key]]
        else:
            texts += [FACTOR_TITLES_RU[key]] + [ru for _, ru in FACTOR_COMPONENTS[key]]
    words = set()
    for t in texts:
        if language == "en":
            words.update(w.lower() for w in re.findall(r"[A-Za-z][A-Za-z0-9_]{3,}", t))
        else:
            words.update(w.lower() for w in re.findall(r"[А-Яа-яЁё]{4,}", t))
    # symbols written the same in both languages (alpha_x, delta...) are not words of a language
    return {w for w in words if not re.fullmatch(r"(alpha|delta|dlambda|dphi|omega|chi|dv)(_\w+)?", w)}


def _visible_text(path) -> str:
    s = path.read_text(encoding="utf-8")
    s = re.sub(r"<img[^>]*>", " ", s)  # base64 figures
    s = re.sub(r"<(style|script|annotation)\b.*?</\1>", " ", s, flags=re.S)  # annotation: a formula's LaTeX
    s = re.sub(r"<[^>]+>", " ", s)
    return html.unescape(s)


@pytest.fixture(scope="module", params=["en", "ru"])
def rendered(request):
    lang = request.param
    return lang, _visible_text(full_report(lang)["html"])


def test_registry_has_both_languages():
    for key, info in FACTORS.items():
        assert re.search(r"[А-Яа-я]", FACTOR_TITLES_RU[key]), key
        assert len(FACTOR_COMPONENTS[key]) == info.size, key
        for i in range(info.size):
            name = key if info.size == 1 else f"{key}[{i}]"
            ru = L.cell(name, "ru")
            assert re.search(r"[А-Яа-я]", ru) and not re.search(r"[a-z]{4,}", ru), name
    assert L.unit("deg/h", "ru") == "°/ч" and L.unit("arcmin", "ru") == "угл. мин"
    assert L.cell("gyro_drift[2]", "en") == "gyro_drift[2]"  # English cells are left as data


def test_report_has_no_words_of_the_other_language(rendered):
    lang, text = rendered
    if lang == "ru":
        found = sorted(w for w in _registry_words("en") if re.search(rf"(?i)(?<![A-Za-z0-9_]){re.escape(w)}(?![A-Za-z0-9_])", text))
        assert not found, f"English factor words in the Russian report: {found}"
        # the Russian words of the registry do appear (the test is not vacuous)
        assert sum(w in text.lower() for w in _registry_words("ru")) > 20
    else:
        found = sorted(w for w in _registry_words("ru") if w in text.lower())
        assert not found, f"Russian factor words in the English report: {found}"
        cyr = re.findall(r".{0,30}[А-Яа-яЁё]+.{0,30}", text)
        assert not cyr, f"Russian text in the English report: {cyr[:5]}"
        assert sum(1 for w in _registry_words("en") if w in text.lower()) > 20
