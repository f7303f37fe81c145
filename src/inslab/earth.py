"""Earth models: reference ellipsoids, a sphere, radii of curvature and normal gravity.

All quantities are SI: lengths [m], angles [rad], rates [rad/s], accelerations [m/s^2].

Sources
-------
- WGS-84: NIMA TR8350.2, 3rd ed. (2000), Tables 3.1-3.4: a = 6378137 m,
  1/f = 298.257223563, GM = 3.986004418e14 m^3/s^2.
- PZ-90.11: "Parametry Zemli 1990" (PZ-90.11), Military Topographic Dept., Moscow 2014:
  a = 6378136 m, 1/f = 298.25784, GM = 3.986004418e14 m^3/s^2.
- Krasovsky 1940 (the ellipsoid of SK-42): a = 6378245 m, 1/f = 298.3. It defines no GM;
  the WGS-84 value is used (it only sets the level of normal gravity, to ~1e-6 relative).
- Earth rotation rate U = 7.292115e-5 rad/s (WGS-84 / PZ-90.11 / IERS conventional value).

Normal gravity on an ellipsoid is Somigliana's closed formula with the free-air term of
TR8350.2 eq. (4-3); its equatorial and polar values follow from (a, f, GM, U) by the
Pizzetti-Somigliana theory (Moritz, *Geodetic Reference System 1980*, Bull. Geod. 54, 1980),
which reproduces TR8350.2's gamma_e = 9.7803253359 and gamma_p = 9.8321849378 m/s^2.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from inslab._kernels import geodesy as _g

#: Earth rotation rate [rad/s] (WGS-84, PZ-90.11)
EARTH_RATE = 7.292115e-5
#: geocentric gravitational constant [m^3/s^2] (WGS-84, PZ-90.11)
GM_WGS84 = 3.986004418e14
#: standard gravity g_n [m/s^2] (CGPM 1901), used for "g" units and as a constant model
STANDARD_GRAVITY = 9.80665
#: default sphere radius [m]
DEFAULT_SPHERE_RADIUS = 6371.0e3


@dataclass(frozen=True)
class Ellipsoid:
    """A reference ellipsoid (or a sphere when ``f == 0``).

    Parameters
    ----------
    name : str
        Model name as used in configs.
    a : float
        Semi-major axis [m].
    f : float
        Flattening [-].
    gm : float
        Geocentric gravitational constant [m^3/s^2].
    omega : float
        Rotation rate [rad/s].
    source : str
        Where the constants come from.
    """

    name: str
    a: float
    f: float
    gm: float = GM_WGS84
    omega: float = EARTH_RATE
    source: str = ""
    _derived: dict = field(default_factory=dict, compare=False, repr=False)

    @property
    def b(self) -> float:
        """Semi-minor axis [m]."""
        return self.a * (1.0 - self.f)

    @property
    def e2(self) -> float:
        """First eccentricity squared e^2 [-]."""
        return self.f * (2.0 - self.f)

    @property
    def ep2(self) -> float:
        """Second eccentricity squared e'^2 = e^2 / (1 - e^2) [-]."""
        return self.e2 / (1.0 - self.e2)

    @property
    def is_sphere(self) -> bool:
        return self.f == 0.0

    @property
    def mean_radius(self) -> float:
        """Mean radius R1 = (2a + b)/3 [m] (IUGG)."""
        return (2.0 * self.a + self.b) / 3.0

    @property
    def m(self) -> float:
        """m = U^2 a^2 b / GM [-]."""
        return self.omega**2 * self.a**2 * self.b / self.gm

    def _somigliana(self) -> tuple[float, float]:
        if "g" not in self._derived:
            ep = math.sqrt(self.ep2)
            q0 = 0.5 * ((1.0 + 3.0 / ep**2) * math.atan(ep) - 3.0 / ep)
            q0p = 3.0 * (1.0 + 1.0 / ep**2) * (1.0 - math.atan(ep) / ep) - 1.0
            m = self.m
            ge = self.gm / (self.a * self.b) * (1.0 - m - m * ep * q0p / (6.0 * q0))
            gp = self.gm / self.a**2 * (1.0 + m * ep * q0p / (3.0 * q0))
            self._derived["g"] = (ge, gp)
        return self._derived["g"]

    @property
    def gamma_e(self) -> float:
        """Normal gravity at the equator [m/s^2]."""
        return self._somigliana()[0]

    @property
    def gamma_p(self) -> float:
        """Normal gravity at the poles [m/s^2]."""
        return self._somigliana()[1]

    @property
    def k_somigliana(self) -> float:
        """Somigliana's constant k = b gamma_p / (a gamma_e) - 1 [-]."""
        return self.b * self.gamma_p / (self.a * self.gamma_e) - 1.0

    # -- radii -------------------------------------------------------------------------
    def prime_vertical_radius(self, lat):
        """Radius of curvature in the prime vertical N(phi) [m]; ``lat`` [rad]."""
        return _g.prime_vertical_radius(self.a, self.e2, np.sin(lat))

    def meridian_radius(self, lat):
        """Meridian radius of curvature M(phi) [m]; ``lat`` [rad]."""
        return _g.meridian_radius(self.a, self.e2, np.sin(lat))

    def normal_gravity(self, lat, h=0.0):
        """Normal gravity gamma(phi, h) [m/s^2]; ``lat`` [rad], ``h`` [m].

        Somigliana with the free-air term on an ellipsoid; on a sphere the radial effective
        gravity GM/r^2 - U^2 r cos^2 phi.
        """
        if self.is_sphere:
            return _g.sphere_gravity(self.gm, self.a, self.omega, np.cos(lat), h)
        return _g.somigliana_gravity(
            self.a, self.f, self.e2, self.gamma_e, self.k_somigliana, self.m, np.sin(lat), h
        )


WGS84 = Ellipsoid("WGS84", 6378137.0, 1.0 / 298.257223563, source="NIMA TR8350.2 (2000)")
PZ90 = Ellipsoid("PZ90", 6378136.0, 1.0 / 298.25784, source="PZ-90.11 (2014)")
KRASOVSKY = Ellipsoid("Krasovsky", 6378245.0, 1.0 / 298.3, source="Krasovsky 1940 (SK-42); GM of WGS-84")


def sphere(radius: float = DEFAULT_SPHERE_RADIUS) -> Ellipsoid:
    """A spherical Earth of the given radius [m], WGS-84 GM and rotation rate."""
    if not (math.isfinite(radius) and radius > 0):
        raise ValueError(f"sphere radius must be positive and finite, got {radius!r} m")
    return Ellipsoid("sphere", float(radius), 0.0, source=f"sphere R = {radius:.1f} m")


#: named ellipsoids usable in configs (``[earth] model``)
ELLIPSOIDS = {"WGS84": WGS84, "PZ90": PZ90, "Krasovsky": KRASOVSKY}


def earth_model(name: str, radius: float | None = None) -> Ellipsoid:
    """The Earth model of a config name: ``WGS84 | PZ90 | Krasovsky | sphere``."""
    if name == "sphere":
        return sphere(DEFAULT_SPHERE_RADIUS if radius is None else radius)
    try:
        return ELLIPSOIDS[name]
    except KeyError:
        raise ValueError(f"unknown Earth model {name!r}; expected one of "
                         f"{', '.join([*ELLIPSOIDS, 'sphere'])}") from None
