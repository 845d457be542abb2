"""The Earth models: the report's sphere, or the WGS84 ellipsoid with its normal gravity.

``[earth] model`` selects one of :data:`EARTH_MODELS`:

``"sphere"`` (the default; the report's)
    A body of radius ``earth.radius`` whose gravitation ``earth.gravity`` points
    to its centre; the centripetal acceleration of the Earth's rotation is an
    explicit, separate term (report eq. 5.11), so at rest the plumb line is
    off the geocentric vertical by about r Omega^2 sin L cos L / g (6' at 45 deg).
    ``earth.ellipticity`` > 0 gives the channels the radii of curvature of an
    ellipsoid (report 5.4) and changes nothing else.
``"wgs84"``
    The WGS84 ellipsoid (:data:`WGS84_A`, :data:`WGS84_F`, :data:`WGS84_GM`,
    :data:`WGS84_OMEGA`) and its normal gravity (Somigliana,
    :func:`normal_gravity`): gravitation plus the centripetal acceleration of
    the Earth's rotation, perpendicular to the ellipsoid, so at rest there is
    no horizontal specific force. ``earth.radius``, ``earth.gravity`` and
    ``earth.ellipticity`` are derived (a, gamma(L), f) and may not be given.

The functions are SI throughout: angles in rad, lengths in m, accelerations in
m/s^2.

References
----------
NIMA TR8350.2, *Department of Defense World Geodetic System 1984*, 3rd ed.
(2000), sections 3 and 4 (defining parameters, Somigliana's formula, the
normal gravity on the ellipsoid's equator and poles).
"""

from __future__ import annotations

import math

from ..errors import ModelError

#: Earth models ``[earth] model`` may name.
EARTH_MODELS = ("sphere", "wgs84")
#: ``[earth]`` keys that ``model = "wgs84"`` derives (giving them too is an error).
WGS84_DERIVED = ("radius", "gravity", "ellipticity")

#: WGS84 semi-major (equatorial) axis a, m (defining parameter).
WGS84_A = 6378137.0
#: WGS84 flattening f = (a - b)/a, dimensionless (defining parameter, 1/298.257223563).
WGS84_F = 1.0 / 298.257223563
#: WGS84 geocentric gravitational constant GM, m^3/s^2 (with the atmosphere; defining parameter).
WGS84_GM = 3.986004418e14
#: WGS84 angular velocity of the Earth omega_ie, rad/s (defining parameter).
WGS84_OMEGA = 7.292115e-5

#: Semi-minor (polar) axis b = a (1 - f), m.
WGS84_B = WGS84_A * (1.0 - WGS84_F)
#: First eccentricity squared e^2 = f (2 - f).
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)


def _equator_pole_gravity(a: float, b: float, gm: float, omega: float) -> tuple[float, float]:
    """Normal gravity on the equator and at the poles of a level ellipsoid, m/s^2 (TR8350.2 eqs. 4-1, 4-2).

    ``gamma_e = GM/(a b) (1 - m - m e' q0'/(6 q0))``, ``gamma_p = GM/a^2 (1 + m e' q0'/(3 q0))`` with
    ``m = omega^2 a^2 b / GM``, ``e' = sqrt(a^2 - b^2)/b``,
    ``q0 = ((1 + 3/e'^2) atan e' - 3/e')/2`` and ``q0' = 3 (1 + 1/e'^2)(1 - atan(e')/e') - 1``.
    """
    ep = math.sqrt(a * a - b * b) / b
    q0 = 0.5 * ((1.0 + 3.0 / ep**2) * math.atan(ep) - 3.0 / ep)
    q0p = 3.0 * (1.0 + 1.0 / ep**2) * (1.0 - math.atan(ep) / ep) - 1.0
    m = omega**2 * a**2 * b / gm
    gamma_e = gm / (a * b) * (1.0 - m - m * ep * q0p / (6.0 * q0))
    gamma_p = gm / a**2 * (1.0 + m * ep * q0p / (3.0 * q0))
    return gamma_e, gamma_p


#: Normal gravity on the equator gamma_e and at the poles gamma_p, m/s^2 (9.7803253359, 9.8321849378).
WGS84_GAMMA_E, WGS84_GAMMA_P = _equator_pole_gravity(WGS84_A, WGS84_B, WGS84_GM, WGS84_OMEGA)
#: ``m = omega^2 a^2 b / GM``, the ratio of centrifugal to gravitational acceleration on the equator.
WGS84_M = WGS84_OMEGA**2 * WGS84_A**2 * WGS84_B / WGS84_GM


def normal_gravity(latitude: float, height: float = 0.0) -> float:
    """WGS84 normal gravity gamma at geodetic ``latitude`` and ``height``, m/s^2.

    Somigliana's closed formula on the ellipsoid (TR8350.2 eq. 4-1)::

        gamma(L) = gamma_e (1 + k sin^2 L) / sqrt(1 - e^2 sin^2 L),   k = b gamma_p / (a gamma_e) - 1

    and above it the second-order expansion in height (TR8350.2 eq. 4-3)::

        gamma(L, h) = gamma(L) (1 - 2 (1 + f + m - 2 f sin^2 L) h / a + 3 h^2 / a^2)

    The vector is perpendicular to the ellipsoid (it includes the centripetal
    acceleration of the Earth's rotation).

    Parameters
    ----------
    latitude : float
        Geodetic latitude L, rad.
    height : float
        Height above the ellipsoid h, m (default 0).

    Returns
    -------
    float
        gamma, m/s^2.

    Examples
    --------
    >>> round(normal_gravity(0.0), 9), round(normal_gravity(math.pi / 2), 9)
    (9.780325336, 9.832184938)
    """
    s2 = math.sin(latitude) ** 2
    k = WGS84_B * WGS84_GAMMA_P / (WGS84_A * WGS84_GAMMA_E) - 1.0
    gamma = WGS84_GAMMA_E * (1.0 + k * s2) / math.sqrt(1.0 - WGS84_E2 * s2)
    if height == 0.0:
        return gamma
    return gamma * (1.0 - 2.0 * (1.0 + WGS84_F + WGS84_M - 2.0 * WGS84_F * s2) * height / WGS84_A
                    + 3.0 * height**2 / WGS84_A**2)


def meridian_radius(latitude: float, a: float = WGS84_A, f: float = WGS84_F) -> float:
    """Meridian radius of curvature ``R_M = a (1 - e^2)/(1 - e^2 sin^2 L)^1.5``, m (``e^2 = 2f - f^2``).

    Parameters
    ----------
    latitude : float
        Geodetic latitude L, rad.
    a : float
        Equatorial radius, m (default WGS84).
    f : float
        Flattening (default WGS84; 0 gives the sphere R_M = a).
    """
    e2 = f * (2.0 - f)
    return a * (1.0 - e2) / (1.0 - e2 * math.sin(latitude) ** 2) ** 1.5


def prime_vertical_radius(latitude: float, a: float = WGS84_A, f: float = WGS84_F) -> float:
    """Prime-vertical radius of curvature ``R_N = a/(1 - e^2 sin^2 L)^0.5``, m (``e^2 = 2f - f^2``).

    Parameters
    ----------
    latitude : float
        Geodetic latitude L, rad.
    a : float
        Equatorial radius, m (default WGS84).
    f : float
        Flattening (default WGS84; 0 gives the sphere R_N = a).
    """
    e2 = f * (2.0 - f)
    return a / math.sqrt(1.0 - e2 * math.sin(latitude) ** 2)


def wgs84_values(latitude: float) -> dict[str, float]:
    """The ``[earth]`` values ``model = "wgs84"`` derives at ``latitude`` (rad): radius a, gravity gamma(L), ellipticity f."""
    return {"radius": WGS84_A, "gravity": normal_gravity(latitude), "ellipticity": WGS84_F}


def check_earth_section(values: dict) -> None:
    """Refuse an ``[earth]`` table that gives a value ``model = "wgs84"`` derives.

    Parameters
    ----------
    values : dict
        The parsed ``[earth]`` keys (SI).

    Raises
    ------
    ModelError
        ``field="earth.<key>"`` for the first of :data:`WGS84_DERIVED` that is given.
    """
    if values.get("model", "sphere") != "wgs84":
        return
    for key in WGS84_DERIVED:
        if key in values:
            raise ModelError(f"with model = 'wgs84' the {key} is derived from the WGS84 ellipsoid "
                             f"(a = {WGS84_A:.0f} m, f = 1/298.257223563, Somigliana gravity at the latitude); "
                             f"expected no {key} key, or model = 'sphere'", field=f"earth.{key}")
