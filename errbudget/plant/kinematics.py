"""Vehicle motion, frozen kinematics and frames of the three-axis model (report 5.1).

The ``[motion]`` section (constant speed, course and height), the frozen
coefficients of the geographic frame G (x north, y east, z down) at the
model's latitude (:func:`geometry`, eqs. 5.11-5.12), the track's latitude over
time (:func:`model_at`) and the type-1 polar frame (:func:`polar_axes`). The
error model built on them is :mod:`errbudget.plant.threeaxis`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .. import units
from ..errors import InputError, ModelError, excerpt
from ..model.earth import meridian_radius, normal_gravity, prime_vertical_radius
from ..model.keytable import Key, check_keys
from ..model.parameters import SINGLE_AXIS, Model


#: Keys of the ``[motion]`` section: key -> (SI unit, meaning).
MOTION_KEYS: dict[str, Key] = {
    "speed": Key(("m/s",), "ground speed v, constant (>= 0)"),
    "course": Key(("rad",), "course from north towards east, constant"),
    "height": Key(("m",), "height above the reference radius, constant"),
}


@dataclass(frozen=True)
class Motion:
    """The vehicle's motion: constant speed, course and height.

    Attributes
    ----------
    speed : float
        Ground speed v, m/s (>= 0); 0 = at rest.
    course : float
        Course psi from north towards east, rad.
    height : float
        Height above ``earth.radius`` (sphere) or the ellipsoid, m.
    """

    speed: float = 0.0
    course: float = 0.0
    height: float = 0.0


def parse_unit_table(table: dict, keys: dict, where: str) -> dict[str, float]:
    """The SI values of a model-file table whose keys are ``keys`` (``name -> Key``, its first unit the SI one), such as
    ``[motion]`` and each ``[[legs]]`` entry; :class:`ModelError` naming ``where.KEY`` for an unknown key
    or a value of the wrong unit."""
    out = {}
    for key, raw in table.items():
        field = f"{where}.{key}"
        check_keys({key: raw}, keys, where)
        try:
            out[key] = units.parse(raw, keys[key].units[0], field=field)[0]
        except InputError as exc:
            raise ModelError(exc.message, field=field) from None
    return out


def parse_motion(table: dict, *, field_prefix: str = "motion") -> Motion:
    """Read a ``[motion]`` model-file section.

    Parameters
    ----------
    table : dict
        The raw TOML table, e.g. ``{"speed": "200 m/s", "course": "45 deg"}``;
        every key optional (defaults: at rest, course 0, height 0).
    field_prefix : str
        Dotted prefix used in error messages.

    Returns
    -------
    Motion

    Raises
    ------
    ModelError
        For an unknown key, a wrong unit or a negative speed, with
        ``field="motion.speed"`` etc.

    Examples
    --------
    >>> parse_motion({"speed": "100 m/s", "course": "90 deg"}).course  # doctest: +ELLIPSIS
    1.5707...
    """
    if not isinstance(table, dict):
        raise ModelError(f"expected a table [{field_prefix}], found {excerpt(table)}", field=field_prefix)
    out = parse_unit_table(table, MOTION_KEYS, field_prefix)
    if out.get("speed", 0.0) < 0:
        raise ModelError(f"expected a speed >= 0, found {table['speed']!r}", field=f"{field_prefix}.speed")
    return Motion(**out)


def motion_of(model: Model) -> Motion:
    """The model's ``[motion]``; with ``[[legs]]`` the first leg's (the voyage's start); at rest without either."""
    motion = model.extra.get("motion")
    if isinstance(motion, dict):
        return parse_motion(motion)
    legs = model.extra.get("legs")
    if motion is None and legs:
        return Motion(speed=legs[0].speed, course=legs[0].course, height=legs[0].height)
    return model.section("motion", Motion, Motion())


@dataclass(frozen=True)
class Geometry:
    """Frozen kinematic coefficients of the three-axis model (all SI).

    Attributes
    ----------
    latitude : float
        L, rad.
    r_north, r_east : float
        Radius of the north channel (meridian, ``R_M + h``) and of the east
        channel (prime vertical, ``R_N + h``), m; equal on a sphere.
    lat_rate, lon_rate : float
        L' and l' (relative to the Earth), rad/s.
    inertial_lon_rate : float
        Omega + l', rad/s.
    omega : numpy.ndarray
        Inertial rate of G in G (eq. 5.12), rad/s.
    accel : numpy.ndarray
        Inertial acceleration of the pivot in G (eq. 5.11), m/s^2.
    g_eff : float
        The vertical specific force the pendulum feels, m/s^2: ``g - a_z``
        (sphere), ``gamma(L, h) - (a_z - a_cz)`` (wgs84).
    normal_gravity : bool
        True for ``earth.model = "wgs84"``: gravity is the normal gravity
        (gravitation plus the centripetal acceleration ``a_c`` of the Earth's
        rotation, perpendicular to the ellipsoid), so ``accel`` excludes
        ``a_c`` and the control computer does not compensate it. False (the
        sphere): ``accel`` is the whole inertial acceleration, the
        centripetal part included.
    """

    latitude: float
    r_north: float
    r_east: float
    lat_rate: float
    lon_rate: float
    inertial_lon_rate: float
    omega: np.ndarray
    accel: np.ndarray
    g_eff: float
    normal_gravity: bool = False


def geometry(model: Model, motion: Motion | None = None) -> Geometry:
    """The frozen coefficients of ``model`` at its latitude and motion.

    On an ellipsoid of flattening ``e = earth.ellipticity`` and equatorial
    radius ``earth.radius`` the channel radii are the radii of curvature
    ``R_M = a(1-e2)/(1-e2 sin^2 L)^1.5`` and ``R_N = a/(1-e2 sin^2 L)^0.5``,
    ``e2 = 2e - e^2``; ``e = 0`` gives the sphere of radius ``earth.radius``.
    With ``earth.model = "wgs84"`` (a, f of WGS84) the gravity is the
    Somigliana normal gravity at the latitude and height, and the
    centripetal acceleration of the Earth's rotation, which it contains, is
    left out of ``accel`` (see :class:`Geometry`).

    Parameters
    ----------
    model : Model
        Uses ``earth`` (radius, gravity, rotation rate, latitude, ellipticity).
    motion : Motion, optional
        The vehicle motion; default ``model.extra["motion"]`` (at rest if absent).

    Returns
    -------
    Geometry

    Raises
    ------
    ModelError
        At a pole (|L| within 1e-6 rad of 90 deg), where north and east and
        the longitude error are undefined.
    """
    earth = model.earth
    motion = motion or motion_of(model)
    lat = earth.latitude
    if abs(math.cos(lat)) < 1e-6:
        raise ModelError(f"expected |latitude| < 90 deg, found {lat * units.factor('rad', 'deg')!r} deg", field="earth.latitude")
    f = earth.ellipticity
    e2 = 2.0 * f - f * f
    w = 1.0 - e2 * math.sin(lat) ** 2
    r_n = earth.radius * (1.0 - e2) / w**1.5 + motion.height    # meridian: north channel
    r_e = earth.radius / math.sqrt(w) + motion.height           # prime vertical: east channel
    v_n = motion.speed * math.cos(motion.course)
    v_e = motion.speed * math.sin(motion.course)
    lat_rate = v_n / r_n                                        # L'
    lon_rate = v_e / (r_e * math.cos(lat))                      # l'
    big = earth.rotation_rate + lon_rate                        # Omega + l'
    sl, cl = math.sin(lat), math.cos(lat)
    omega = np.array([big * cl, -lat_rate, -big * sl])          # eq. 5.12
    lon_acc = lon_rate * math.tan(lat) * lat_rate               # l'' on a rhumb line
    # eq. 5.11 with r' = r'' = 0, L'' = 0 (each channel with its own radius)
    accel = np.array([
        r_n * big**2 * sl * cl,
        r_e * lon_acc * cl - 2.0 * big * r_e * lat_rate * sl,
        r_n * lat_rate**2 + r_e * big**2 * cl**2,
    ])
    if earth.model != "wgs84":
        return Geometry(latitude=lat, r_north=r_n, r_east=r_e, lat_rate=lat_rate, lon_rate=lon_rate,
                        inertial_lon_rate=big, omega=omega, accel=accel, g_eff=earth.gravity - accel[2])
    # WGS84: normal gravity already contains the Earth-rate centripetal, so the pendulum feels
    # gamma n - (a - a_c): the NED mechanisation's f = v' + (2 Omega + l') x v terms, each velocity with
    # its own radius (v_N = R_M L', v_E = R_N l' cos L); at rest there is no horizontal specific force
    w2 = 2.0 * earth.rotation_rate + lon_rate                   # 2 Omega + l'
    accel = np.array([
        r_e * w2 * lon_rate * sl * cl,                          # (2 Omega + l') sin L v_E
        r_e * lon_acc * cl - r_e * lon_rate * sl * lat_rate - w2 * r_n * lat_rate * sl,
        r_n * lat_rate**2 + r_e * w2 * lon_rate * cl**2,        # v_N^2/R_M + (2 Omega + l') cos L v_E
    ])
    gamma = normal_gravity(lat, motion.height)
    return Geometry(latitude=lat, r_north=r_n, r_east=r_e, lat_rate=lat_rate, lon_rate=lon_rate,
                    inertial_lon_rate=big, omega=omega, accel=accel, g_eff=gamma - accel[2],
                    normal_gravity=True)


def wgs84_corrections(geo: Geometry, ex: np.ndarray, eu: np.ndarray, lat_index: int):
    """Changes to the three-axis X rows (``X = Xx x + Xu u``, rad/s^2) for ``earth.model = "wgs84"``.

    The sphere's control law compensates every north and east acceleration with
    one radius per channel (r_y = R_M north, r_x = R_N east) and includes the
    Earth-rate centripetal. On the ellipsoid with normal gravity the computer
    compensates the NED mechanisation's terms, each velocity with its own
    radius and no Omega^2 term::

        f_N = R_M L'' + (2 Omega + l') sin L v_E,          v_E = R_N l' cos L
        f_E = v_E' - (2 Omega + l') sin L v_N,             v_N = R_M L'

    Linearised (``delta L' = -e_y``, ``delta l' cos L = e_x + (Omega + l') sin L lat``):

    * ``X_y``: the compensation term ``d[(omega_x^2 - Omega^2 cos^2 L) tan L]``
      (so ``2 w_x tan L e_x + (w_x^2/cos^2 L - Omega^2 cos 2L) lat``) times
      ``R_N/R_M``, in place of ``d[omega_x^2 tan L]``;
    * ``X_x``: ``-(R_N - R_M)/R_N d[(2 Omega + l') sin L L']`` added.

    dR/dL terms are neglected (order e Omega^2 v/R; zero at rest).

    Parameters
    ----------
    geo : Geometry
        With ``normal_gravity`` True.
    ex, eu : numpy.ndarray, shape (3, n), (3, m)
        ``e = ex x + eu u`` (rad/s).
    lat_index : int
        Index of the state ``lat``.

    Returns
    -------
    dxx, dxu : numpy.ndarray, shape (2, n), (2, m)
        To add to the X rows (x, y).
    """
    lat = geo.latitude
    sl, cl, tl = math.sin(lat), math.cos(lat), math.tan(lat)
    big = geo.inertial_lon_rate
    wie = big - geo.lon_rate
    wx = geo.omega[0]
    w2 = 2.0 * wie + geo.lon_rate
    ratio = geo.r_east / geo.r_north
    k = (geo.r_east - geo.r_north) / geo.r_east
    dxx = np.zeros((2, ex.shape[1]))
    dxu = np.zeros((2, eu.shape[1]))
    # X_y: (R_N/R_M) d[(w_x^2 - Omega^2 cos^2 L) tan L] - d[w_x^2 tan L]
    dxx[1] = (ratio - 1.0) * 2.0 * wx * tl * ex[0]
    dxu[1] = (ratio - 1.0) * 2.0 * wx * tl * eu[0]
    dxx[1, lat_index] += (ratio - 1.0) * wx**2 / cl**2 - ratio * wie**2 * math.cos(2.0 * lat)
    # X_x: -k d[(2 Omega + l') sin L L'],  d = (2 Omega + l') sin L (-e_y) + L' cos L (2 Omega + l') lat + L' sin L dl'
    dxx[0] = -k * (-w2 * sl * ex[1] + geo.lat_rate * tl * ex[0])
    dxu[0] = -k * (-w2 * sl * eu[1] + geo.lat_rate * tl * eu[0])
    dxx[0, lat_index] += -k * geo.lat_rate * (w2 * cl + tl * big * sl)
    return dxx, dxu


def position_radii(model: Model) -> dict[str, float]:
    """Metres per radian of each position output: ``{output: radius}``, m.

    Three-axis models with ``earth.model = "wgs84"``: ``north`` uses the
    meridian radius R_M and ``east`` the prime-vertical radius R_N at the
    model's latitude (on the ellipsoid, h = 0). The sphere (and every
    single-axis model): ``earth.radius`` for each, as the report does.

    Examples
    --------
    >>> from errbudget.model.parameters import Model
    >>> position_radii(Model(name="m", mechanisation="type2-3axis"))
    {'north': 6400000.0, 'east': 6400000.0}
    """
    earth = model.earth
    if model.mechanisation in SINGLE_AXIS:
        return {"nav_error": earth.radius}
    if earth.model != "wgs84":
        return {"north": earth.radius, "east": earth.radius}
    return {"north": meridian_radius(earth.latitude, earth.radius, earth.ellipticity),
            "east": prime_vertical_radius(earth.latitude, earth.radius, earth.ellipticity)}


def model_at(model: Model, t: float) -> Model:
    """``model`` re-frozen at time ``t`` along its track (constant speed and course).

    The plant is time-invariant with its coefficients frozen at the latitude of the
    model; for a track with a north component, ``build_plant(model_at(model, t))``
    piecewise in t is the time-varying model (``tests/test_threeaxis_sim.py`` shows
    it matches the nonlinear simulation to 1e-5 where one frozen plant is off by
    ~10 % after 2 h at 100 m/s). The states keep their meaning between segments.

    Parameters
    ----------
    model : Model
        A three-axis model; ``model.extra["motion"]`` gives speed, course, height.
    t : float
        Time from the start, s (>= 0).

    Returns
    -------
    Model
        The same model with ``earth.latitude`` = L(t), from L' = v_N/(R_M(L) + h)
        (a loxodrome; exact on a sphere, RK4 in 64 steps on an ellipsoid).

    Raises
    ------
    ModelError
        If the track reaches a pole before ``t``.
    """
    motion = motion_of(model)
    earth = model.earth
    lat = track_latitude(earth, earth.latitude, motion.speed * math.cos(motion.course), motion.height, t)
    if abs(lat) >= math.pi / 2 - 1e-6:
        raise ModelError(f"the track reaches a pole before t = {t!r} s", field="motion")
    return replace(model, earth=replace(earth, latitude=lat))


def track_latitude(earth, latitude: float, v_north: float, height: float, t: float, *, steps: int = 64) -> float:
    """The latitude after ``t`` s on a rhumb line from ``latitude`` at north speed ``v_north``.

    ``L' = v_N/(R_M(L) + h)``: exact on a sphere (``L + v_N t/(r + h)``), RK4 in ``steps`` steps on an
    ellipsoid (64: relative error ~1e-13 of the increment over a day at ship speeds).

    Parameters
    ----------
    earth : Earth
        Radius a and ellipticity f.
    latitude : float
        Start latitude, rad.
    v_north : float
        North speed, m/s.
    height : float
        Height, m.
    t : float
        Time, s.
    steps : int
        RK4 steps on an ellipsoid.

    Returns
    -------
    float
        Latitude, rad (not checked against the poles).
    """
    e2 = 2.0 * earth.ellipticity - earth.ellipticity**2

    def rate(lat: float) -> float:
        return v_north / (earth.radius * (1.0 - e2) / (1.0 - e2 * math.sin(lat) ** 2) ** 1.5 + height)

    lat = latitude
    if e2 == 0.0 or v_north == 0.0:
        return lat + rate(lat) * t
    h = t / steps
    for _ in range(steps):
        k1 = rate(lat)
        k2 = rate(lat + h * k1 / 2)
        k3 = rate(lat + h * k2 / 2)
        k4 = rate(lat + h * k3)
        lat += h * (k1 + 2 * k2 + 2 * k3 + k4) / 6
    return lat


def polar_axes(latitude: float) -> np.ndarray:
    """Columns ``x_Π, y_Π, z_Π`` of the type-1 polar frame in G (x north, y east, z down).

    Parameters
    ----------
    latitude : float
        L, rad.

    Returns
    -------
    numpy.ndarray, shape (3, 3)
        ``[[-sin L, 0, cos L], [0, 1, 0], [-cos L, 0, -sin L]]``.
    """
    sl, cl = math.sin(latitude), math.cos(latitude)
    return np.array([[-sl, 0.0, cl], [0.0, 1.0, 0.0], [-cl, 0.0, -sl]])
