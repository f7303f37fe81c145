"""Earth models against published values and GeographicLib."""
import math

import pytest
from geographiclib.geodesic import Geodesic

from inslab.earth import KRASOVSKY, PZ90, WGS84, earth_model, sphere


def test_wgs84_normal_gravity_matches_tr8350():
    # NIMA TR8350.2 Table 3.4: gamma_e = 9.7803253359, gamma_p = 9.8321849378 m/s^2,
    # k = 0.00193185265241, m = 0.00344978650684
    assert WGS84.gamma_e == pytest.approx(9.7803253359, abs=1e-9)
    assert WGS84.gamma_p == pytest.approx(9.8321849378, abs=1e-9)
    assert WGS84.k_somigliana == pytest.approx(0.00193185265241, abs=1e-12)
    assert WGS84.m == pytest.approx(0.00344978650684, abs=1e-12)


def test_normal_gravity_free_air_gradient():
    # free-air gradient about -3.086e-6 s^-2 (TR8350.2 eq. 4-3); 1 km up loses ~3.086 mm/s^2
    g0 = WGS84.normal_gravity(math.radians(45.0), 0.0)
    g1 = WGS84.normal_gravity(math.radians(45.0), 1000.0)
    assert (g0 - g1) == pytest.approx(3.086e-3, rel=2e-3)
    # Somigliana (TR8350.2 eq. 4-1) written out with the published constants, not the
    # ones inslab derives from (a, f, GM, U)
    s2 = math.sin(math.radians(45.0)) ** 2
    expected = 9.7803253359 * (1 + 0.00193185265241 * s2) / math.sqrt(1 - 0.00669437999014 * s2)
    assert g0 == pytest.approx(expected, abs=1e-9)


@pytest.mark.parametrize("ell", [WGS84, PZ90, KRASOVSKY])
def test_radii_against_geodesic_arcs(ell):
    """M and N against lengths of short geodesics (GeographicLib, Karney 2013)."""
    geod = Geodesic(ell.a, ell.f)
    for lat in (0.0, 30.0, 55.75, 80.0):
        d = 1e-4  # deg
        s_merid = geod.Inverse(lat - d, 0.0, lat + d, 0.0)["s12"]
        assert ell.meridian_radius(math.radians(lat)) == pytest.approx(s_merid / math.radians(2 * d), rel=1e-8)
        # a geodesic starting due east has the prime-vertical normal curvature
        line = geod.Line(lat, 0.0, 90.0)
        s = 200.0
        p = line.Position(s)
        # curvature from the angular change of the normal: the geodesic's central angle
        n_est = s / math.radians(p["lon2"]) / math.cos(math.radians(lat))
        assert ell.prime_vertical_radius(math.radians(lat)) == pytest.approx(n_est, rel=1e-6)


def test_named_models_and_sphere():
    assert earth_model("WGS84") is WGS84
    assert earth_model("PZ90").a == 6378136.0
    assert earth_model("Krasovsky").f == pytest.approx(1 / 298.3)
    s = earth_model("sphere", 6371e3)
    assert s.is_sphere and s.e2 == 0.0 and s.a == 6371e3
    assert s.prime_vertical_radius(1.0) == s.meridian_radius(1.0) == 6371e3
    # sphere gravity: GM/R^2 - U^2 R cos^2 phi
    assert s.normal_gravity(0.0) == pytest.approx(3.986004418e14 / 6371e3**2 - 7.292115e-5**2 * 6371e3)
    with pytest.raises(ValueError, match="unknown Earth model"):
        earth_model("GRS67")
    with pytest.raises(ValueError):
        sphere(-1.0)


def test_mean_radius():
    assert WGS84.mean_radius == pytest.approx(6371008.7714, abs=1e-3)  # IUGG R1
