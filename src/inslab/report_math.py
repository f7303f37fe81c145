"""The report's mathematics, written once as LaTeX and rendered as MathML at build time.

:data:`EQUATIONS` holds the LaTeX of every displayed equation of the report (the equations of
ideal and real operation, the closed forms, the definitions of the 802M figures) by key, in
:data:`GROUPS` order; the linear error equations are not typed here but taken from the SymPy
derivation (:func:`inslab.errormodel.symbolic.error_equations_latex`) through a cache
(``templates/error_equations.json``, stamped with a hash of the derivation's source; a stale
stamp derives afresh, ~20 s). :func:`mathml` turns LaTeX into MathML Core (``latex2mathml``,
pure Python, so the report needs no network), which Chromium renders in the HTML and the PDF.
:func:`rich` renders a sentence with inline ``$...$`` math and ``{eq:key}`` references.

Symbols: V [m/s] absolute velocity in the trihedron ξηζ, ω [rad/s] its absolute rate, U [rad/s]
Earth rate, u_ij direction cosines, R_E [m] radius, α, β, ψ [rad] platform and computer angles.
"""
from __future__ import annotations

import hashlib
import json
import re
from functools import lru_cache
from pathlib import Path

_CACHE = Path(__file__).with_name("templates") / "error_equations.json"

#: the LaTeX of each displayed equation; a dict value is per language (units, decimal comma)
EQUATIONS: dict[str, str | dict] = {
    # -- ideal operation -----------------------------------------------------------------------
    "poisson": r"\dot u_{1j} = \omega'_\zeta u_{2j} - \omega'_\eta u_{3j},\quad "
               r"\dot u_{2j} = \omega'_\xi u_{3j} - \omega'_\zeta u_{1j},\quad "
               r"\dot u_{3j} = \omega'_\eta u_{1j} - \omega'_\xi u_{2j}",
    "relative": r"\omega'_\xi = \omega_\xi - U u_{11},\quad \omega'_\eta = \omega_\eta - U u_{21},\quad "
                r"\omega'_\zeta = \omega_\zeta - U u_{31}",
    "rates": r"\omega_\xi = -\frac{V_\eta}{R_\eta} - \frac{V_\xi}{R_{\xi\eta}},\quad "
             r"\omega_\eta = \frac{V_\xi}{R_\xi} + \frac{V_\eta}{R_{\xi\eta}},\quad \omega_\zeta = U u_{31}",
    "radii": r"\frac{1}{R_\xi} = \frac{1 + e'^{2} u_{11}^{2}}{R_E},\quad "
             r"\frac{1}{R_\eta} = \frac{1 + e'^{2} u_{21}^{2}}{R_E},\quad "
             r"\frac{1}{R_{\xi\eta}} = \frac{e'^{2} u_{11} u_{21}}{R_E}",
    "velocity": r"\dot V_\xi = a_\xi - W_\xi + g'_\xi,\quad \dot V_\eta = a_\eta - W_\eta + g'_\eta",
    "coriolis": r"W_\xi = \omega_\eta V_\zeta - \omega_\zeta V_\eta,\quad W_\eta = \omega_\zeta V_\xi - \omega_\xi V_\zeta",
    "gravity": r"g'_\xi = U^{2} R_E u_{11} u_{31},\quad g'_\eta = U^{2} R_E u_{21} u_{31}",
    "coordinates": r"\varphi = \operatorname{arctg}\frac{u_{31}}{\sqrt{1 - u_{31}^{2}}},\quad "
                   r"\lambda = -\operatorname{arctg}\frac{u_{32}}{u_{33}},\quad "
                   r"\chi = \operatorname{arctg}\frac{u_{21}}{u_{11}}",
    # -- real operation ------------------------------------------------------------------------
    "platform": r"\dot{\boldsymbol{\alpha}} = \Delta\boldsymbol{\omega} + \boldsymbol{\omega}_{\mathrm{dr}}"
                r" - \boldsymbol{\omega}\times\boldsymbol{\alpha}",
    "accelerometers": r"\tilde a_x = a_\xi + \alpha_z a_\eta - \alpha_y a_\zeta + \Delta a_x,\quad "
                      r"\tilde a_y = -\alpha_z a_\xi + a_\eta + \alpha_x a_\zeta + \Delta a_y",
    "computer": r"\dot{\tilde V}_\xi = \tilde a_x - \tilde W_\xi + \tilde g'_\xi,\quad "
                r"\dot{\tilde V}_\eta = \tilde a_y - \tilde W_\eta + \tilde g'_\eta",
    # -- error equations (besides the derived ones) --------------------------------------------
    "psi": r"\boldsymbol{\psi} = \boldsymbol{\alpha} - \boldsymbol{\beta},\quad "
           r"\dot{\boldsymbol{\psi}} = \boldsymbol{\omega}_{\mathrm{dr}} - \boldsymbol{\omega}\times\boldsymbol{\psi}",
    # -- closed forms --------------------------------------------------------------------------
    "schuler": {"en": r"\nu_0 = \sqrt{\frac{g}{R}},\quad T_S = 2\pi\sqrt{\frac{R}{g}} \approx 84.4\ \text{min}",
                "ru": r"\nu_0 = \sqrt{\frac{g}{R}},\quad T_S = 2\pi\sqrt{\frac{R}{g}} \approx 84.4\ \text{мин}"},
    "foucault": {"en": r"T_F = \frac{2\pi}{U\sin\varphi},\quad T_E = \frac{2\pi}{U} \approx 23.93\ \text{h}",
                 "ru": r"T_F = \frac{2\pi}{U\sin\varphi},\quad T_E = \frac{2\pi}{U} \approx 23.93\ \text{ч}"},
    "closed_tilt": r"\Delta(t) = R\,\alpha_0\,(1 - \cos\nu_0 t)",
    "closed_bias": r"\Delta(t) = \frac{\Delta a}{\nu_0^{2}}\,(1 - \cos\nu_0 t)",
    "closed_drift": r"\Delta(t) = R\,\omega_{\mathrm{dr}}\left(t - \frac{\sin\nu_0 t}{\nu_0}\right)",
    # -- the 802M figures as read from the outputs (2σ) ----------------------------------------
    "spec_coordinates": {
        "en": r"\sqrt{\delta N^{2} + \delta E^{2}} \le 3.7\ \text{km}\cdot\frac{\max(t,\ 1\ \text{h})}{1\ \text{h}}",
        "ru": r"\sqrt{\delta N^{2} + \delta E^{2}} \le 3.7\ \text{км}\cdot\frac{\max(t,\ 1\ \text{ч})}{1\ \text{ч}}"},
    "spec_ground_speed": {
        "en": r"\tilde W - W = |\mathbf{v} + \delta\mathbf{v}| - |\mathbf{v}| \le 4\ \text{m/s},\quad t \le 1\ \text{h}",
        "ru": r"\tilde W - W = |\mathbf{v} + \delta\mathbf{v}| - |\mathbf{v}| \le 4\ \text{м/с},\quad t \le 1\ \text{ч}"},
    "spec_vertical": r"\sqrt{\alpha_x^{2} + \alpha_y^{2}} \le 0.1^{\circ}",
    "spec_heading_drift": {
        "en": r"|H(t) - H(0)| \le 0.1^{\circ}\cdot\frac{\max(t,\ 1\ \text{h})}{1\ \text{h}},\quad H = \delta\chi + \alpha_z",
        "ru": r"|H(t) - H(0)| \le 0.1^{\circ}\cdot\frac{\max(t,\ 1\ \text{ч})}{1\ \text{ч}},\quad H = \delta\chi + \alpha_z"},
    "spec_parking": r"|H| \le 0.25^{\circ},\quad |\varphi| \le 70^{\circ}",
}

#: formulas stated in sentences (the answers to the control questions), inline, not displayed or
#: numbered: ``{math:key}`` in a sentence (:func:`rich`) is the MathML of this LaTeX or of an
#: :data:`EQUATIONS` one
INLINE: dict[str, str] = {
    "poisson_vector": r"\dot{\mathbf{u}} = -\boldsymbol{\omega}'\times\mathbf{u}",
    "eta_axis": r"\boldsymbol{\eta} = \sin\chi\,\mathbf{N} - \cos\chi\,\mathbf{E}",
    "azimuth_rate": r"U\sin\varphi",
    "azimuth_omitted": r"\frac{V_E\operatorname{tg}\varphi}{R}",
}

#: the keys of the derived error equations, in the derivation's state order
ERROR_KEYS = ("err_dv_xi", "err_dv_eta", "err_alpha_x", "err_alpha_y", "err_alpha_z", "err_beta_x", "err_beta_y",
              "err_beta_z")


def _derivation_stamp() -> str:
    """A hash of what the derived equations depend on: the derivation's source and the factor keys."""
    from inslab.errormodel import symbolic
    from inslab.errors import FACTORS

    h = hashlib.sha256(Path(symbolic.__file__).read_bytes())
    h.update(json.dumps([(k, v.size) for k, v in FACTORS.items()]).encode())
    return h.hexdigest()


def write_error_equation_cache(path: Path = _CACHE) -> Path:
    """Derive the error equations (~20 s) and write them with their stamp (run after editing
    :mod:`inslab.errormodel.symbolic`; ``tests/test_report_pdf.py`` checks the cache is current)."""
    from inslab import io
    from inslab.errormodel.symbolic import error_equations_latex

    data = {"stamp": _derivation_stamp(), "equations": [list(p) for p in error_equations_latex()]}
    return io.write_text(path, json.dumps(data, ensure_ascii=False, indent=1) + "\n")


@lru_cache(maxsize=None)
def error_equations() -> tuple[tuple[str, str], ...]:
    """The derived error equations ``(lhs, rhs)`` (LaTeX): the cache when its stamp is current,
    else derived afresh."""
    try:
        data = json.loads(_CACHE.read_text(encoding="utf-8"))
        if data.get("stamp") == _derivation_stamp():
            return tuple(tuple(p) for p in data["equations"])
    except (OSError, ValueError, KeyError):
        pass
    from inslab.errormodel.symbolic import error_equations_latex

    return tuple(error_equations_latex())


def latex(key: str, lang: str = "en") -> str:
    """The LaTeX source of equation ``key`` (an :data:`EQUATIONS` key or an :data:`ERROR_KEYS` one)."""
    if key in ERROR_KEYS:
        lhs, rhs = error_equations()[ERROR_KEYS.index(key)]
        return f"{lhs} = {rhs}"
    src = EQUATIONS[key]
    return src[lang] if isinstance(src, dict) else src


_RU_SUBSCRIPTS = ((r"\mathrm{dr}", r"\mathrm{др}"),)


@lru_cache(maxsize=4096)
def mathml(tex: str, display: bool = False, lang: str = "en") -> str:
    """MathML Core of a LaTeX formula (``display``: a block formula). In Russian the decimal point
    of a number becomes a comma and the subscript "dr" (drift) "др"."""
    from latex2mathml.converter import convert

    if lang == "ru":
        for a, b in _RU_SUBSCRIPTS:
            tex = tex.replace(a, b)
    out = convert(tex, display="block" if display else "inline")
    if lang == "ru":
        out = re.sub(r"<mn>(\d+)\.(\d+)</mn>", r"<mn>\1,\2</mn>", out)
    return out


_INLINE = re.compile(r"\$([^$]+)\$|\{eq:(\w+)\}|\{math:(\w+)\}")


def inline_latex(key: str, lang: str = "en") -> str:
    """The LaTeX of ``{math:key}``: an :data:`INLINE` formula, else an :data:`EQUATIONS` one."""
    if key in INLINE:
        return INLINE[key]
    if key in EQUATIONS:
        return latex(key, lang)
    raise KeyError(f"{{math:{key}}}: no such formula; expected a key of INLINE or EQUATIONS")


def rich(text: str, lang: str = "en", eq_numbers: dict | None = None) -> str:
    """HTML of a sentence: text escaped, ``$...$`` as inline MathML, ``{math:key}`` as the inline
    MathML of a formula of :data:`INLINE` or :data:`EQUATIONS` (its LaTeX annotated, as the
    displayed ones), ``{eq:key}`` as "(s.n)", the number of the displayed equation ``key`` (from
    ``eq_numbers``)."""
    import html

    out, pos = [], 0
    for m in _INLINE.finditer(text):
        out.append(html.escape(text[pos:m.start()], quote=False))
        if m.group(1) is not None:
            out.append(mathml(m.group(1), False, lang))
        elif m.group(3) is not None:
            tex = inline_latex(m.group(3), lang)
            out.append(_annotate(mathml(tex, False, lang), tex))
        else:
            num = (eq_numbers or {}).get(m.group(2))
            if num is None:
                raise KeyError(f"reference to an equation not in the report: {m.group(2)!r}")
            out.append(f'<a class="eqref" href="#eq-{m.group(2)}">({num})</a>')
        pos = m.end()
    out.append(html.escape(text[pos:], quote=False))
    return "".join(out)


def split_terms(tex: str) -> list[str]:
    """A sum cut before each top-level ``+`` / ``-`` (outside braces and ``\\left ... \\right``);
    ``"".join`` of the pieces is ``tex``."""
    pieces, depth, start, i = [], 0, 0, 0
    while i < len(tex):
        if tex.startswith(r"\left", i):
            depth += 1
            i += 5
            continue
        if tex.startswith(r"\right", i):
            depth -= 1
            i += 6
            continue
        c = tex[i]
        if c == "{":
            depth += 1
        elif c == "}":
            depth -= 1
        elif c in "+-" and depth == 0 and i > 0 and tex[i - 1] == " " and i - 1 > start:
            pieces.append(tex[start:i - 1])
            start = i - 1
        i += 1
    pieces.append(tex[start:])
    return pieces


def _glyphs(tex: str) -> float:
    """A rough width of a formula [characters]: commands as one glyph, fractions by their wider part."""
    t = re.sub(r"\\(left|right|quad|,|;)", "", tex)
    t = re.sub(r"\\[A-Za-z]+", "x", t)
    return len(re.sub(r"[{}^_\s]", "", t)) * 0.85


def lines(tex: str, width: float = 55.0) -> list[str]:
    """An equation ``lhs = a + b + ...`` broken into lines of at most ~``width`` glyphs at its
    top-level signs (a formula that fits stays one line); ``"".join`` of the lines is ``tex``."""
    if _glyphs(tex) <= width or " = " not in tex:
        return [tex]
    lhs, rhs = tex.split(" = ", 1)
    out, cur = [], lhs + " = "
    for p in split_terms(rhs):
        if _glyphs(cur + p) > width and _glyphs(cur) > _glyphs(lhs + " = ") + 1:
            out.append(cur)
            cur = p
        else:
            cur += p
    out.append(cur)
    return out


def equation_html(key: str, lang: str = "en") -> str:
    """The MathML of displayed equation ``key``: one ``<math display="block">`` per line (each with
    its LaTeX as an ``application/x-tex`` annotation); continuation lines are indented."""
    tex = latex(key, lang)
    parts = lines(tex)
    out = []
    for k, part in enumerate(parts):
        src = part.strip()
        if len(parts) == 1:
            ml = mathml(src, True, lang)
        else:  # lines of one equation: left-aligned inline formulas in display style
            ml = mathml(src, False, lang).replace("<math ", '<math displaystyle="true" ', 1)
        ml = _annotate(ml, src)
        out.append(f'<div class="eqline{" cont" if k else ""}">{ml}</div>')
    return "".join(out)


def _annotate(ml: str, tex: str) -> str:
    import html

    head, sep, rest = ml.partition(">")
    body = rest[: rest.rfind("</math>")]
    return (f'{head}><semantics><mrow>{body}</mrow><annotation encoding="application/x-tex">'
            f'{html.escape(tex, quote=False)}</annotation></semantics></math>')
