"""The three-axis error model over the rotating Earth (report section 5).

A linearised, time-invariant error-state model of the three-axis systems of
type 1 (pendulum slaved to an inertially stabilised three-gyro platform through
a polar-axis gimbal, Figure 2.21 and 5.21) and type 2 (rate gyros on the
pendulum, z loop an integrating drive, Figures 2.31 and 5.31), for a vehicle at
rest or moving at constant speed, course and height. The equations, their
derivation and the errata of section 5 are in ``docs/three-axis.md``.

Frames and signs
----------------
* Geographic frame G (report Fig. 5.11, eq. 5.12): x north, y east, z down.
  Its inertial angular velocity, in G, is
  ``omega = ((Omega + l') cos L, -L', -(Omega + l') sin L)``.
* Misalignment ``c = (c_x, c_y, c_z)``: the small Euler angles of the
  transformation from the indicated (pendulum) coordinates to G, report 5.41,
  i.e. ``v_G = (I - [c x]) v_B``. The pendulum is thus rotated by ``-c``
  relative to G; ``c_z`` is the *indicated minus true* heading.
* Position errors are *computed minus true*: ``lat = L_c - L``,
  ``lon = l_c - l``.
* Outputs (rad): ``north = lat``, ``east = lon cos L``, ``azimuth = c_z``.
* Gyro drift ``d`` (rad/s, the ``float_torque_*`` channels): a positive drift
  turns the stabilised member positively about the gyro's input axis (the
  gyro reads ``W - d``; a float torque ``m`` is ``d = m/H``), as in the
  report's eq. 3.24.
* Pendulum torque ``M`` (N m, ``pendulum_torque_x/y``): a disturbing torque on
  the pendulum about its x (north) or y (east) axis; a constant one tilts the
  pendulum by ``M/(m g h)`` (eq. 4.25), i.e. ``c = -M/(m g h)``.

Which gyro is which
-------------------
* ``type2-3axis``: the gyros sit on the pendulum, input axes x north, y east,
  z down (section 5.3); ``float_torque_x/y/z`` are their drifts.
* ``type1-3axis``: the gyros stabilise the space reference. Channels are
  resolved in the *polar frame* Π, which turns with the vehicle's meridian:
  ``z`` along the Earth's polar axis (towards the north pole), ``x`` in the
  equatorial plane in the vehicle's meridian, pointing away from the axis,
  ``y`` east. In G coordinates ``x_Π = (-sin L, 0, -cos L)``, ``y_Π = (0, 1, 0)``,
  ``z_Π = (cos L, 0, -sin L)``. The polar gyro (``z``) is fixed in Π. The
  physical equatorial gyros are fixed in inertial space and turn relative to
  Π at ``Omega + l'``: the ``float_torque_x/y`` channels are exact for white
  drifts with the same PSD on both equatorial gyros (and close for short
  Gauss-Markov ones); for a constant drift of an inertially fixed equatorial
  gyro use the channels ``float_torque_inertial_x/y`` (model files:
  ``acts_on = "float_torque_inertial"``; gyro axes aligned with Π at t = 0),
  which realise the rotation exactly for inputs constant from t = 0
  (``deterministic`` and ``random_constant`` sources only).
  :func:`check_sources` enforces this.

What the model contains
-----------------------
States ``c_x, c_y, c_z`` (rad), ``s_x, s_y`` (rad/s: pendulum angular-rate
error about x and y), ``lat`` and ``east = lon cos L`` (rad), with ``lag_x, lag_y`` (rad/s)
when the differentiator lag T > 0, and ``rot_1, rot_2`` (rad/s) for the
inertial channels of type 1. The Schuler pair, its Foucault splitting, the
24-hour (Earth-rate) mode and the longitude integrator are not put in: they
are eigenvalues of ``a`` that come out of the Coriolis, transport-rate and
gravity terms. The synthesised inertia is the single-axis one,
``A(p) = (m r h - J_P)(1 - delta)/(1 + pT)``, applied about x and y, with
``J_P`` kept (see ``docs/three-axis.md``). Type 1's gimbal torques
(``gimbal_torque_x/y/z``) pass through its space-reference loops,
``chi = M1/(bJ (p^2 + 2 zeta beta p + beta^2))`` (eq. 3.24, ``model.platform``,
states ``gimbal_angle_*``, ``gimbal_rate_*``); its gyro drifts bypass them (the
closed loop is 1 at every frequency that matters here: beta ~ 100 rad/s).
Coefficients are frozen at the initial latitude (see ``docs/three-axis.md``
for when that is valid).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ModelError
from ..memo import Memo
# The kinematics live in their own module; re-exported here, where callers have always found them.
from .kinematics import (  # noqa: F401
    MOTION_KEYS, Geometry, Motion, geometry, model_at, motion_of, parse_motion, polar_axes, wgs84_corrections)
from .channels import EQUATORIAL_PAIR_KINDS, THREE_AXIS_AXES
from .lti import LinearPlant
from ..model.parameters import Model

#: Mechanisations this module builds.
MECHANISATIONS = ("type1-3axis", "type2-3axis")
#: ``acts_on`` -> axes accepted in model files (the registry in :mod:`errbudget.plant.channels`).
ACTS_ON_AXES = THREE_AXIS_AXES
#: Source kinds each type-1 equatorial channel represents exactly (see :func:`check_sources`).
TYPE1_EQUATORIAL_KINDS = {"float_torque": ("white", "gauss_markov"),
                          "float_torque_inertial": ("deterministic", "random_constant")}
#: Largest (Omega + l') tau of a gauss_markov drift on a type-1 equatorial polar-frame channel.
TYPE1_MAX_GM_PHASE = 0.1
#: Outputs of every three-axis plant.
OUTPUTS = ("north", "east", "azimuth")


def _skew(v) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])



def check_sources(model: Model, geo: Geometry | None = None) -> None:
    """Refuse sources that the time-invariant plant cannot represent exactly.

    Type 1's equatorial gyros are fixed in inertial space and turn relative to
    the polar frame at ``Omega + l'``. Resolved in that frame a white drift that
    is the same on both gyros stays white with the same PSD (exact), and a
    Gauss-Markov drift is nearly unchanged while ``(Omega + l') tau`` is small;
    constants (and random walks) are not: a constant inertial drift seen from
    the Earth turns once a day, resonates with the 24-hour mode and grows,
    where an Earth-fixed constant would stay bounded. So, for ``type1-3axis``:

    * ``float_torque`` on ``x``/``y``: ``white``, or ``gauss_markov`` with
      ``(Omega + l') tau <= 0.1``;
    * ``float_torque_inertial`` on ``x``/``y``: ``deterministic`` or
      ``random_constant`` (the rotation is realised exactly for inputs constant
      from t = 0);
    * ``float_torque`` on ``z`` (the polar gyro): any kind.

    ``float_torque_inertial`` does not exist for ``type2-3axis``. ``initial_tilt``
    (the initial misalignment, a step) takes ``deterministic`` or
    ``random_constant``.

    Parameters
    ----------
    model : Model
        Its ``mechanisation`` and ``sources`` are checked.
    geo : Geometry, optional
        :func:`geometry` of the model (computed if not given).

    Raises
    ------
    ModelError
        Naming the source, e.g. ``field="sources.gyro bias x.kind"``.
    """
    geo = geo or geometry(model)
    type1 = model.mechanisation == "type1-3axis"
    for src in model.sources:
        where = f"sources.{src.name}"
        if src.acts_on == "initial_tilt" and src.kind not in ("deterministic", "random_constant"):
            raise ModelError(f"an initial misalignment is a step: expected kind 'deterministic' or "
                             f"'random_constant', found {src.kind!r}", field=f"{where}.kind")
        if src.acts_on == "float_torque_inertial" and not type1:
            raise ModelError("float_torque_inertial exists for type1-3axis only (the gyros of type 2 sit on "
                             "the pendulum); use acts_on = 'float_torque'", field=f"{where}.acts_on")
        if src.acts_on == "gimbal_torque" and not type1:
            raise ModelError("gimbal_torque exists for type1-3axis only (type 2 has no separate space reference; "
                             "a torque on its gimbals acts on the pendulum: use 'pendulum_torque')",
                             field=f"{where}.acts_on")
        if not type1 or src.acts_on not in TYPE1_EQUATORIAL_KINDS or src.axis not in ("x", "y"):
            continue
        allowed = TYPE1_EQUATORIAL_KINDS[src.acts_on]
        if src.kind not in allowed:
            other = "float_torque_inertial" if src.acts_on == "float_torque" else "float_torque"
            if src.kind in TYPE1_EQUATORIAL_KINDS[other]:
                hint = f"use acts_on = {other!r}"
            elif src.kind in EQUATORIAL_PAIR_KINDS:   # (a random walk: neither one-gyro channel; the pair is exact)
                hint = (f"a {src.kind} drift of one gyro seen from the Earth turns once a day; for the same drift "
                        "on both equatorial gyros use acts_on = 'float_torque_inertial', axis = 'xy'")
            else:
                hint = "no type-1 equatorial channel takes it"
            raise ModelError(
                f"a type-1 equatorial gyro is fixed in inertial space: {src.acts_on} on axis {src.axis} takes "
                f"kind {' or '.join(repr(k) for k in allowed)}, found {src.kind!r}; "
                f"{hint} (see docs/three-axis.md)", field=f"{where}.kind")
        if src.kind == "gauss_markov" and geo.inertial_lon_rate * (src.correlation_time or 0.0) > TYPE1_MAX_GM_PHASE:
            raise ModelError(
                f"a gauss_markov drift on a type-1 equatorial gyro needs (Omega + l') tau <= {TYPE1_MAX_GM_PHASE} "
                f"(tau <= {TYPE1_MAX_GM_PHASE / geo.inertial_lon_rate:.0f} s), found tau = {src.correlation_time!r} s: "
                "the gyro is fixed in inertial space, so one gyro's correlated drift seen from the Earth turns "
                "once a day and is no time-invariant process; for the same drift on both equatorial gyros use "
                "acts_on = 'float_torque_inertial', axis = 'xy' (exact for any tau)",
                field=f"{where}.correlation_time")


def tilt_states(states, omega) -> np.ndarray:
    """The states ``x0`` of the ``initial_tilt_x/y/z`` channels: the pendulum at rest in G with ``c(0)`` = a unit tilt.

    ``x0 = (c0, (c0 x omega)_xy, 0, ...)`` (``W - omega = c x omega``, eq. 5.41 with c' = 0; with a lag
    the lag states sit at the same rate), no position error.

    Parameters
    ----------
    states : sequence of str
        The plant's state names.
    omega : numpy.ndarray, shape (3,)
        Inertial rate of G at t = 0, rad/s (:attr:`Geometry.omega`).

    Returns
    -------
    numpy.ndarray, shape (n, 3)
        One column per tilt axis x, y, z (rad, rad/s).
    """
    ix = {s: i for i, s in enumerate(states)}
    out = np.zeros((len(ix), 3))
    w0, w1, w2 = (float(w) for w in np.asarray(omega, dtype=float))
    for k in range(3):
        u0, u1, u2 = (1.0 if j == k else 0.0 for j in range(3))
        out[ix["c_x"], k], out[ix["c_y"], k], out[ix["c_z"], k] = u0, u1, u2
        # W - omega = c x omega (5.41, c' = 0): the cross product's first two entries, written out (the same
        # products and differences np.cross forms, to the bit, without its 30 us of axis handling a call)
        rate0, rate1 = u1 * w2 - u2 * w1, u2 * w0 - u0 * w2
        out[ix["s_x"], k], out[ix["s_y"], k] = rate0, rate1
        if "lag_x" in ix:                                     # the lag filters at rest on the same rate
            out[ix["lag_x"], k], out[ix["lag_y"], k] = rate0, rate1
    return out


def build_plant(model: Model) -> LinearPlant:
    """The linear three-axis error model of ``model``.

    Parameters
    ----------
    model : Model
        ``mechanisation`` ``"type1-3axis"`` or ``"type2-3axis"``; uses
        ``earth``, ``pendulum``, ``tuning`` and ``model.extra["motion"]``
        (a :class:`Motion`; at rest if absent).

    Returns
    -------
    LinearPlant
        Inputs ``float_torque_x/y/z`` (rad/s), ``pendulum_torque_x/y`` (N m),
        ``initial_tilt_x/y/z`` (rad: the pendulum starts at rest in G with
        ``c(0)`` = the input, no position error; realised as a step with
        ``B = A x0``, ``D = C x0``) and, for type 1, ``float_torque_inertial_x/y``
        (rad/s) and ``gimbal_torque_x/y/z`` (N m, on the platform gimbals about the
        polar-frame axes; uses ``model.platform``); outputs ``north, east,
        azimuth`` (rad).

    Raises
    ------
    ModelError
        For another mechanisation, a pole latitude, a lag T > 0 with J_P = 0
        (the loop is then algebraic), a non-positive synthesised inertia, or a
        source the plant cannot represent (:func:`check_sources`).

    Notes
    -----
    With ``e = omega_m - omega`` the error of the geographic rate the control
    computer works with (type 2: the gyro outputs; type 1: the rates of the
    measured latitude and longitude) and ``W = omega_m + d`` the pendulum's
    rate, the model is (``docs/three-axis.md``)::

        c'    = -(e + d) - omega x c                                  (5.41)
        e_z   = -tan L e_x - (Omega + l') lat / cos L                 (5.43 / 5.22)
        lat'  = -e_y,   lon' = (e_x + (Omega + l') sin L lat) / cos L (5.12)
        east  = lon cos L:  east' = e_x + (Omega + l') sin L lat - L' tan L east
        J_P s_k' = -K_k (1 - delta) (e_k - lag_k)/T + m h r_k X_k + M_k,
        lag_k' = (e_k - lag_k)/T,                  s_k = e_k + d_k    (T > 0)
        (J_P + K_k (1 - delta)) s_k' = m h r_k X_k + M_k,
                                       s_k = e_k + gamma_k d_k        (T = 0)
        X_x = -tan L (w_y e_x + w_x e_y) - w_x w_y lat / cos^2 L + (g'/r_x) c_x + (a_x/r_x) c_z
        X_y =  2 w_x tan L e_x + w_x^2 lat / cos^2 L + (g'/r_y) c_y + (a_y/r_y) c_z   (5.42)

    with ``K_k = m h r_k - J_P``, ``gamma_k = J_P/(J_P + K_k(1-delta))``,
    ``r_x = R_N + h`` and ``r_y = R_M + h``. With ``earth.model = "wgs84"``
    gravity is the normal gravity, which contains the Earth-rate centripetal
    acceleration: ``a`` and ``g'`` exclude it (:func:`geometry`), and the
    control computer compensates the NED mechanisation's Coriolis and
    transport terms, each velocity with its own radius
    (:func:`wgs84_corrections` changes ``X_x``, ``X_y``).

    Examples
    --------
    >>> from errbudget.model.parameters import Model
    >>> plant = build_plant(Model(name="m", mechanisation="type2-3axis"))
    >>> plant.outputs
    ('north', 'east', 'azimuth')
    """
    if model.mechanisation not in MECHANISATIONS:
        raise ModelError(f"expected mechanisation {' or '.join(repr(m) for m in MECHANISATIONS)}, "
                         f"found {model.mechanisation!r}", field="mechanisation")
    geo = geometry(model)
    check_sources(model, geo)
    key = (model.mechanisation, model.earth, motion_of(model), model.pendulum, model.tuning, model.platform)
    plant = PLANTS.get(key)
    if plant is not None:
        return plant
    plant = _plant(model, geo)
    for array in (plant.a, plant.b, plant.c, plant.d, plant.angle_c, plant.angle_d):
        array.setflags(write=False)
    return PLANTS.put(key, plant)


#: Plants built lately (:func:`build_plant`), by what they depend on (the mechanisation, ``[earth]``, the
#: motion, ``[pendulum]``, ``[tuning]``, ``[platform]``; the sources are only checked), their arrays read-only:
#: a voyage's segments (one plant per latitude, hundreds of them) are asked for again by every budget of a
#: command, and by every magnitude an allocation tries.
PLANT_CACHE_SIZE = 4096
PLANTS = Memo(max_items=PLANT_CACHE_SIZE)


def _plant(model: Model, geo: Geometry) -> LinearPlant:
    """:func:`build_plant`'s matrices, of ``model`` and its :func:`geometry` ``geo`` (sources checked)."""
    lat = geo.latitude
    tl, cl, sl = math.tan(lat), math.cos(lat), math.sin(lat)
    wx, wy, _ = geo.omega
    big = geo.inertial_lon_rate
    mh = model.pendulum.unbalance
    jp = model.pendulum.moment_of_inertia
    delta = model.tuning.mistuning
    lag = model.tuning.lag
    type1 = model.mechanisation == "type1-3axis"
    if lag > 0 and jp <= 0:
        raise ModelError("a differentiator lag T > 0 needs J_P > 0 (with J_P = 0 the pendulum loop is algebraic)",
                         field="pendulum.moment_of_inertia")
    radii = {"x": geo.r_east, "y": geo.r_north}
    synth = {k: (mh * r - jp) * (1.0 - delta) for k, r in radii.items()}   # K_k (1 - delta)
    for k, a0 in synth.items():
        if jp + a0 <= 0:
            raise ModelError(f"apparent inertia J_P + A about {k} is {jp + a0!r} kg m^2; expected > 0",
                             field="tuning.mistuning")

    states = ["c_x", "c_y", "c_z", "s_x", "s_y", "lat", "east"]
    if lag > 0:
        states += ["lag_x", "lag_y"]
    inputs = ["float_torque_x", "float_torque_y", "float_torque_z", "pendulum_torque_x", "pendulum_torque_y",
              "initial_tilt_x", "initial_tilt_y", "initial_tilt_z"]
    input_units = ["rad/s", "rad/s", "rad/s", "N*m", "N*m", "rad", "rad", "rad"]
    if type1:
        states += ["rot_1", "rot_2"] + [f"gimbal_{q}_{k}" for k in "xyz" for q in ("angle", "rate")]
        inputs += ["float_torque_inertial_x", "float_torque_inertial_y",
                   "gimbal_torque_x", "gimbal_torque_y", "gimbal_torque_z"]
        input_units += ["rad/s", "rad/s", "N*m", "N*m", "N*m"]
    n, m = len(states), len(inputs)
    ix = {s: i for i, s in enumerate(states)}
    iu = {s: i for i, s in enumerate(inputs)}

    # d = Dx x + Du u: the drift in G (rad/s)
    dx = np.zeros((3, n))
    du = np.zeros((3, m))
    if type1:
        pi = polar_axes(lat)
        du[:, [iu["float_torque_x"], iu["float_torque_y"], iu["float_torque_z"]]] = pi
        # inertially fixed equatorial gyros: d_Π = p = u + rot, rot' = -w J (u + rot), J = [[0,-1],[1,0]]
        du[:, [iu["float_torque_inertial_x"], iu["float_torque_inertial_y"]]] = pi[:, :2]
        dx[:, [ix["rot_1"], ix["rot_2"]]] = pi[:, :2]
        # gimbal torques: platform angle chi = M1 / (bJ (p^2 + 2 zeta beta p + beta^2)) (eq. 3.24), its rate
        # chi' is a drift of the space reference; a constant M1 gives a constant, inertially fixed offset
        # M1/(bJ beta^2), which the psi dynamics keep fixed in inertial space (the transient lasts ~1/beta)
        dx[:, [ix[f"gimbal_rate_{k}"] for k in "xyz"]] = pi
    else:
        du[:, :3] = np.eye(3)

    # e = Ex x + Eu u (rad/s)
    ex = np.zeros((3, n))
    eu = np.zeros((3, m))
    for k, row in (("x", 0), ("y", 1)):
        kappa = 1.0 if lag > 0 else jp / (jp + synth[k])      # s_k = e_k + kappa d_k
        ex[row, ix[f"s_{k}"]] = 1.0
        ex[row] -= kappa * dx[row]
        eu[row] -= kappa * du[row]
    ex[2] = -tl * ex[0]
    eu[2] = -tl * eu[0]
    ex[2, ix["lat"]] += -big / cl                              # e_z = -tan L e_x - (Omega+l') lat / cos L

    a = np.zeros((n, n))
    b = np.zeros((n, m))
    c_idx = [ix["c_x"], ix["c_y"], ix["c_z"]]
    # c' = -(e + d) - omega x c                                   (5.41)
    a[np.ix_(c_idx, range(n))] -= ex + dx
    b[c_idx] -= eu + du
    a[np.ix_(c_idx, c_idx)] -= _skew(geo.omega)
    # lat' = -e_y;  lon' = (e_x + (Omega + l') sin L lat) / cos L  (5.12), kept as east = lon cos L
    a[ix["lat"]] = -ex[1]
    b[ix["lat"]] = -eu[1]
    # east = lon cos L:  east' = e_x + (Omega + l') sin L lat - L' tan L east
    a[ix["east"]] = ex[0]
    b[ix["east"]] = eu[0]
    a[ix["east"], ix["lat"]] += big * sl
    a[ix["east"], ix["east"]] -= geo.lat_rate * tl

    # X_k = Xx x + Xu u (rad/s^2)                                 (5.42, rederived)
    xx = np.zeros((2, n))
    xu = np.zeros((2, m))
    xx[0] = -tl * (wy * ex[0] + wx * ex[1])
    xu[0] = -tl * (wy * eu[0] + wx * eu[1])
    xx[0, ix["lat"]] += -wx * wy / cl**2
    xx[0, ix["c_x"]] += geo.g_eff / radii["x"]
    xx[0, ix["c_z"]] += geo.accel[0] / radii["x"]
    xx[1] = 2.0 * wx * tl * ex[0]
    xu[1] = 2.0 * wx * tl * eu[0]
    xx[1, ix["lat"]] += wx**2 / cl**2
    if geo.normal_gravity:   # wgs84: the NED mechanisation's compensation (each velocity its radius, no Omega^2)
        dxx, dxu = wgs84_corrections(geo, ex, eu, ix["lat"])
        xx += dxx
        xu += dxu
    xx[1, ix["c_y"]] += geo.g_eff / radii["y"]
    xx[1, ix["c_z"]] += geo.accel[1] / radii["y"]

    for row, k in enumerate(("x", "y")):
        r = radii[k]
        torque_x = mh * r * xx[row]                       # N m per state
        torque_u = mh * r * xu[row]
        torque_u[iu[f"pendulum_torque_{k}"]] += 1.0       # + M_k
        s = ix[f"s_{k}"]
        if lag > 0:
            lg = ix[f"lag_{k}"]
            # J_P s' = -K(1-delta)(e - lag)/T + m h r X + M;   lag' = (e - lag)/T
            a[s] = (torque_x - synth[k] / lag * ex[row]) / jp
            a[s, lg] += synth[k] / lag / jp
            b[s] = (torque_u - synth[k] / lag * eu[row]) / jp
            a[lg] = ex[row] / lag
            a[lg, lg] -= 1.0 / lag
            b[lg] = eu[row] / lag
        else:
            # (J_P + K(1-delta)) s' = m h r X + M
            a[s] = torque_x / (jp + synth[k])
            b[s] = torque_u / (jp + synth[k])

    if type1:
        plat = model.platform
        beta, zeta, bj = plat.bandwidth, plat.damping, plat.gimbal_inertia
        for k in "xyz":
            ga, gr = ix[f"gimbal_angle_{k}"], ix[f"gimbal_rate_{k}"]
            a[ga, gr] = 1.0                                   # chi' = rate
            a[gr, ga] = -beta**2                              # rate' = -beta^2 chi - 2 zeta beta rate + M1/bJ
            a[gr, gr] = -2.0 * zeta * beta
            b[gr, iu[f"gimbal_torque_{k}"]] = 1.0 / bj
        # rot' = -w J (u + rot): the inertially fixed gyros seen from the polar frame
        w = big
        r1, r2 = ix["rot_1"], ix["rot_2"]
        u1, u2 = iu["float_torque_inertial_x"], iu["float_torque_inertial_y"]
        a[r1, r2] = w
        a[r2, r1] = -w
        b[r1, u2] = w
        b[r2, u1] = -w

    cmat = np.zeros((3, n))
    cmat[0, ix["lat"]] = 1.0                                  # north = lat
    cmat[1, ix["east"]] = 1.0                                 # east = lon cos L
    cmat[2, ix["c_z"]] = 1.0                                  # azimuth = c_z
    dmat = np.zeros((3, m))
    # initial misalignment as a step input: the pendulum starts at rest in G with c(0) = c0 and
    # no position error, x0 = (c0, (c0 x omega)_xy, 0, ...); with x = x~ + x0 u (u = 1 from t = 0,
    # x~(0) = 0):  x~' = A x~ + (A x0) u,  y = C x~ + (C x0) u  reproduces e^{At} x0 exactly.
    x0s = tilt_states(states, geo.omega)
    # the angle states (tilts c_x, c_y, the heading c_z, type 1's gimbal angles), read as the outputs are
    angles = ["c_x", "c_y", "c_z"] + ([f"gimbal_angle_{k}" for k in "xyz"] if type1 else [])
    angle_c = np.zeros((len(angles), n))
    angle_c[range(len(angles)), [ix[name] for name in angles]] = 1.0
    angle_d = np.zeros((len(angles), m))
    for k, axis in enumerate("xyz"):
        col = iu[f"initial_tilt_{axis}"]
        b[:, col] = a @ x0s[:, k]
        dmat[:, col] = cmat @ x0s[:, k]
        angle_d[:, col] = angle_c @ x0s[:, k]
    # frozen along the track, tan L is a constant while the latitude moves: the east state's -L' tan L term
    # and the 24-hour pair's L' tan L / 2 growth are artefacts of that (docs/three-axis.md), not instabilities
    return LinearPlant(a=a, b=b, c=cmat, d=dmat, inputs=tuple(inputs), outputs=OUTPUTS,
                       states=tuple(states), input_units=tuple(input_units),
                       growth_allowance=abs(geo.lat_rate * tl), angles=tuple(angles), angle_c=angle_c,
                       angle_d=angle_d)
