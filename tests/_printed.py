"""Helpers of tests/test_studies_printed_*.py: the constants the independent values are written
from (published, not imported from inslab), and the check that a number is printed.

WGS-84 (NIMA TR8350.2): a, f, the normal gravity of Somigliana's formula (gamma_e, k) and the
Earth rate U. Every closed form of these tests is evaluated with these constants, so a wrong
constant or a wrong function of the latitude inside inslab shows.
"""
from __future__ import annotations

import math
import re

#: WGS-84 semi-major axis [m], flattening [-], first eccentricity squared [-]
A_WGS84 = 6378137.0
F_WGS84 = 1.0 / 298.257223563
E2_WGS84 = F_WGS84 * (2.0 - F_WGS84)
#: normal gravity at the equator [m/s^2] and Somigliana's constant k [-] (TR8350.2, eq. 4-1)
GAMMA_E = 9.7803253359
K_SOMIGLIANA = 0.00193185265241
#: Earth rate [rad/s] (TR8350.2)
U_EARTH = 7.292115e-5
#: standard gravity [m/s^2] (the "g" of "1e-4 g")
G_N = 9.80665
DEG_H = math.pi / 180.0 / 3600.0   # [rad/s] per deg/h
ARCMIN = math.pi / 180.0 / 60.0    # [rad] per arcmin


def meridian_radius(lat: float) -> float:
    """M(phi) [m] of WGS-84 at geodetic latitude ``lat`` [rad]."""
    s2 = math.sin(lat) ** 2
    return A_WGS84 * (1.0 - E2_WGS84) / (1.0 - E2_WGS84 * s2) ** 1.5


def normal_radius(lat: float) -> float:
    """N(phi) [m], the prime-vertical radius of WGS-84."""
    return A_WGS84 / math.sqrt(1.0 - E2_WGS84 * math.sin(lat) ** 2)


def normal_gravity(lat: float) -> float:
    """Somigliana's normal gravity on the WGS-84 ellipsoid [m/s^2] at ``lat`` [rad]."""
    s2 = math.sin(lat) ** 2
    return GAMMA_E * (1.0 + K_SOMIGLIANA * s2) / math.sqrt(1.0 - E2_WGS84 * s2)


#: a number and the unit printed right after it (longest units first; "m" not inside "mg")
_NUM_UNIT = re.compile(r"(?<![\w.])(-?\d+(?:\.(\d+))?(?:e([-+]?\d+))?)\s*"
                       r"(km|m/s²|m/s|mg|min|°/h|°/√h|°|m|h|%|′|s)(?![\w/²√])")


_RANGE = re.compile(r"(-?\d+(?:\.\d+)?(?:e[-+]?\d+)?)–(-?\d+(?:\.\d+)?(?:e[-+]?\d+)?)\s*(\S+)")


def _ranges(text: str) -> str:
    """"0.28–5.3%" -> "0.28 %–5.3%": the unit of a range applies to both ends."""
    return _RANGE.sub(lambda m: f"{m.group(1)} {m.group(3)}–{m.group(2)} {m.group(3)}", text)


def printed(texts, unit):
    """Every (value, half a unit of its last digit) printed with ``unit`` after it in ``texts``
    (both ends of a range "a–b unit")."""
    out = []
    for text in map(_ranges, texts):
        for m in _NUM_UNIT.finditer(text):
            if m.group(4) == unit:
                dec = len(m.group(2) or "") - int(m.group(3) or 0)
                out.append((float(m.group(1)), 0.5 * 10.0 ** (-dec)))
    return out


def assert_printed(texts, value, unit, what=""):
    """``value`` [in ``unit``] is printed in ``texts`` with ``unit`` after it, to the precision
    printed (half a unit of the last digit shown)."""
    found = printed(texts, unit)
    for x, half in found:
        if abs(x - value) <= half * (1 + 1e-9) + 1e-12 * abs(value):
            return
    raise AssertionError(f"{what}: {value!r} {unit} is not printed; printed in {unit}: {[x for x, _ in found]}")


_NUMBER = re.compile(r"(?<![\w.])(-?\d+(?:\.(\d+))?(?:e([-+]?\d+))?)(?![\d])")


def assert_number_in(text: str, value: float, what: str = ""):
    """``value`` is one of the numbers written in ``text`` (any unit, ranges "a–b" included), to
    the precision written."""
    found = []
    for m in _NUMBER.finditer(text.replace("–", " ")):
        x = float(m.group(1))
        dec = len(m.group(2) or "") - int(m.group(3) or 0)
        found.append(x)
        if abs(x - value) <= 0.5 * 10.0 ** (-dec) * (1 + 1e-9) + 1e-12 * abs(value):
            return
    raise AssertionError(f"{what}: {value!r} is not written in {text!r} (numbers: {found})")


# -- the studies' quick runs, once per module ---------------------------------------------------
def study_at(name, lat_deg=None, track_deg=None):
    """The study's default scenario (quick form) started at another latitude and/or track [deg]."""
    from inslab.scenario import StartPoint
    from inslab.studies import STUDIES

    sc = STUDIES[name].default_scenario(True)
    st = sc.start
    lat = st.latitude if lat_deg is None else math.radians(lat_deg)
    trk = st.track if track_deg is None else math.radians(track_deg)
    return sc.replace(start=StartPoint(lat, st.longitude, trk, st.altitude))


def quick_study_runs(tmp_path_factory):
    """``get(name, lat_deg=None, track_deg=None)``: the study's quick run (its own scenario, or
    :func:`study_at` that latitude/track), run once per module and argument set."""
    from inslab.studies import STUDIES

    cache = {}

    def get(name, lat_deg=None, track_deg=None):
        key = (name, lat_deg, track_deg)
        if key not in cache:
            base = None if lat_deg is None and track_deg is None else study_at(name, lat_deg, track_deg)
            cache[key] = STUDIES[name].run(base, tmp_path_factory.mktemp(name), quick=True)
        return cache[key]

    return get
