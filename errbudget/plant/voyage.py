"""Voyages: a three-axis model's track as legs, cut into segments of frozen coefficients.

A model file's ``[[legs]]`` (duration, speed, course, optional height) is a
sequence of rhumb lines from ``[earth] latitude``; a ``[motion]`` with a north
component is one leg without end. Along a leg the speed and course are
constant and the latitude changes, ``L' = v_N/(R_M(L) + h)``
(:func:`errbudget.plant.kinematics.track_latitude`). The error model is then
time-varying; it is taken piecewise constant in time: each leg is cut into
segments over which the latitude changes by at most ``latitude_step`` rad,
and each segment's plant is :func:`errbudget.plant.mechanisation.build_plant`
of the model frozen at the segment's *midpoint* latitude (a second-order
rule: halving the step divides the error by about four).

Between two segments the state keeps its meaning (c, s, lat, east are
continuous) except at a change of velocity between legs: the acceleration of
the turn acts through the attitude error. An impulsive ΔV (north, east) makes
the velocity error jump by ΔV × φ = c × ΔV (φ = −c, the indicated frame's
attitude error), i.e. ``δv_N += −c_z ΔV_E``, ``δv_E += c_z ΔV_N``; in the
model's rate states (``s_x ≈ δv_E/r_x``, ``s_y ≈ −δv_N/r_y``, through the
pendulum's apparent inertia) that is :func:`manoeuvre_jump`,
``s_k += m h ΔV_k c_z / (J_P + K_k (1 − δ))``, the integral of the
plant's own ``(a_k/r_k) c_z`` term of eq. 5.42 over the manoeuvre. It is a
linear map ``x⁺ = (I + J) x`` of the state at the leg boundary, so a mean goes
as ``(I + J) x`` and a covariance as ``(I + J) P (I + J)ᵀ``
(:mod:`errbudget.engine.voyage` applies it to the response columns and the
square-root factor).

The initial misalignment channels (``initial_tilt_*``) are steps realised as
``x = x~ + x0 u`` (:func:`errbudget.plant.threeaxis.tilt_states`); ``x0`` is the
state at t = 0, so every segment's plant realises the channel with the first
segment's ``x0`` (``B = A_k x0``, ``D = C x0``: :func:`segment_plant`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .. import units
from ..errors import InputError, ModelError
from ..model.keytable import Key
from ..model.parameters import THREE_AXIS, Model
from .kinematics import Motion, geometry, motion_of, parse_unit_table, track_latitude
from .lti import LinearPlant
from .mechanisation import build_plant
from .threeaxis import tilt_states

#: Keys of a ``[[legs]]`` entry.
LEG_KEYS: dict[str, Key] = {
    "duration": Key(("s",), "how long the leg lasts (required but on the last leg, which then has no end)"),
    "speed": Key(("m/s",), "ground speed v, constant on the leg (default 0: at rest)"),
    "course": Key(("rad",), "course from north towards east, constant on the leg (a rhumb line)"),
    "height": Key(("m",), "height above the reference radius or the ellipsoid, constant on the leg"),
}

#: Largest latitude change of one segment of frozen coefficients, rad (1e-4 rad = 0.34', 640 m of
#: northing): the midpoint rule's error falls as the step squared; over a day's three-leg voyage the peak
#: then agrees with the continuous reference to ~4e-7 and changes by ~3e-7 when the step is halved
#: (tests/test_voyage.py).
DEFAULT_LATITUDE_STEP = 1e-4

#: Longest segment of a last leg without end, s: its cut is in equal times (not in equal parts of a known
#: length), so that a value does not depend on the horizon; the cap keeps the frozen coefficients of the
#: segment a horizon falls in near the track (a slow north drift would otherwise put them at the midpoint of
#: a segment far longer than the horizon, latitude_step / 2 away at any speed however small).
OPEN_LEG_SEGMENT = 3600.0

#: Most segments a voyage is cut into (a bound on the work: 1e5 segments is ~10 min of budget).
MAX_SEGMENTS = 20_000


@dataclass(frozen=True)
class Leg:
    """One leg of a voyage: constant speed, course and height for ``duration`` s.

    Attributes
    ----------
    duration : float or None
        s (> 0); None for a last leg without end.
    speed : float
        Ground speed, m/s (>= 0).
    course : float
        rad from north towards east.
    height : float
        m.
    """

    duration: float | None
    speed: float = 0.0
    course: float = 0.0
    height: float = 0.0

    @property
    def motion(self) -> Motion:
        """The leg's speed, course and height as a :class:`~errbudget.plant.kinematics.Motion`."""
        return Motion(speed=self.speed, course=self.course, height=self.height)

    @property
    def velocity(self) -> np.ndarray:
        """(v_N, v_E), m/s."""
        return self.speed * np.array([math.cos(self.course), math.sin(self.course)])


def parse_legs(raw, *, field_prefix: str = "legs") -> tuple[Leg, ...]:
    """Read a model file's ``[[legs]]`` array.

    Parameters
    ----------
    raw : list of dict
        E.g. ``[{"duration": "6 h", "speed": "15 kn", "course": "45 deg"}, ...]``.
    field_prefix : str
        Prefix of the field names in error messages.

    Returns
    -------
    tuple of Leg

    Raises
    ------
    ModelError
        Naming ``legs[i].key``: not an array of tables, an unknown key, a wrong unit, a
        negative speed, a duration <= 0 or missing (but on the last leg).

    Examples
    --------
    >>> legs = parse_legs([{"duration": "2 h", "speed": "10 m/s"}, {"course": "90 deg"}])
    >>> legs[0].duration, legs[1].duration
    (7200.0, None)
    """
    if not isinstance(raw, list) or not raw:
        raise ModelError(f"expected a non-empty array of tables [[{field_prefix}]], found {raw!r}",
                         field=field_prefix)
    out = []
    for i, entry in enumerate(raw):
        where = f"{field_prefix}[{i}]"
        if not isinstance(entry, dict):
            raise ModelError(f"expected a table [[{field_prefix}]], found {entry!r}", field=where)
        values = parse_unit_table(entry, LEG_KEYS, where)
        last = i == len(raw) - 1
        if "duration" not in values and not last:
            raise ModelError("missing key 'duration'; expected a duration such as \"6 h\" on every leg but the last",
                             field=f"{where}.duration")
        duration = values.pop("duration", None)
        if duration is not None and not (math.isfinite(duration) and duration > 0):
            raise ModelError(f"expected a duration > 0 s, found {entry['duration']!r}", field=f"{where}.duration")
        if not values.get("speed", 0.0) >= 0:
            raise ModelError(f"expected a speed >= 0, found {entry['speed']!r}", field=f"{where}.speed")
        out.append(Leg(duration=duration, **values))
    return tuple(out)


def legs_of(model: Model) -> tuple[Leg, ...] | None:
    """The voyage of ``model``: its ``[[legs]]``; a ``[motion]`` whose latitude changes as one leg; else None.

    None means the coefficients are constant (at rest, or along a parallel, for ever: a ``[motion]`` or
    one ``[[legs]]`` entry without a duration): the plant of
    :func:`errbudget.plant.mechanisation.build_plant` is exact for all time, and the budget is that of
    the time-invariant model, bit for bit.
    """
    if model.mechanisation not in THREE_AXIS:
        return None
    legs = model.extra.get("legs")
    if legs and (len(legs) > 1 or legs[0].duration is not None or moves_north(legs[0])):
        return tuple(legs)
    motion = motion_of(model)                 # [motion], or the one leg without end
    if moves_north(motion):
        return (Leg(duration=None, speed=motion.speed, course=motion.course, height=motion.height),)
    return None


def moves_north(motion) -> bool:
    """Whether a motion (or leg) changes the latitude: ``|v_N| > 1e-12 v`` (course 90 deg, cos = 6e-17, does not)."""
    return abs(motion.speed * math.cos(motion.course)) > 1e-12 * motion.speed


def _legs(model: Model) -> tuple[Leg, ...]:
    """:func:`legs_of`, or the model's one leg for ever (its ``[motion]``, or at rest) when it has none."""
    legs = legs_of(model)
    if legs is not None:
        return legs
    if model.extra.get("legs"):
        return tuple(model.extra["legs"])
    motion = motion_of(model)
    return (Leg(duration=None, speed=motion.speed, course=motion.course, height=motion.height),)


def leg_ends(model: Model) -> tuple[float, ...]:
    """The times at which the legs of ``model`` end, s (the last leg's if it has a duration); () without legs."""
    legs = model.extra.get("legs") or ()
    ends, t = [], 0.0
    for leg in legs:
        if leg.duration is None:
            break
        t += leg.duration
        ends.append(t)
    return tuple(ends)


def check_legs(model: Model) -> None:
    """Refuse a voyage whose track reaches a pole, or a leg whose plant cannot be built (named ``legs[i]``).

    Each leg's plant is built at the leg's start latitude (what a model file's check can afford; the budget
    builds one per segment).

    Raises
    ------
    ModelError
    """
    legs = model.extra.get("legs")
    if not legs:
        return
    base = {k: v for k, v in model.extra.items() if k != "legs"}
    lat = model.earth.latitude
    for i, leg in enumerate(legs):
        at = replace(model, earth=replace(model.earth, latitude=lat), extra=base | {"motion": leg.motion})
        try:
            build_plant(at)
        except ModelError as exc:
            raise ModelError(f"leg {i} (from latitude {lat * units.factor('rad', 'deg'):.4f} deg): {exc.message}",
                             field=f"legs[{i}]") from None
        if leg.duration is None:
            break
        lat = track_latitude(model.earth, lat, float(leg.velocity[0]), leg.height, leg.duration)
        if abs(lat) >= math.pi / 2 - 1e-6:
            raise ModelError(f"the track reaches a pole on leg {i}; expected |latitude| < 90 deg along the voyage",
                             field=f"legs[{i}].duration")


@dataclass(frozen=True)
class Segment:
    """A piece of the voyage with frozen coefficients.

    Attributes
    ----------
    start, end : float
        s from the start of the voyage.
    leg : int
        Index of the leg it belongs to.
    model : Model
        The model frozen at the segment's midpoint latitude, ``[motion]`` = the leg's.
    latitude_start, latitude_end : float
        The track's latitude at ``start`` and ``end``, rad.
    """

    start: float
    end: float
    leg: int
    model: Model
    latitude_start: float
    latitude_end: float


def segments(model: Model, until: float, *, latitude_step: float = DEFAULT_LATITUDE_STEP) -> tuple[Segment, ...]:
    """Cut the voyage of ``model`` up to ``until`` s into segments of at most ``latitude_step`` rad.

    The cut does not depend on ``until`` (a budget to 7 h and one to 9 h have the same segments up to
    7 h, and so the same values there): a leg with a duration is cut into equal times over
    its whole length, a last leg without one into equal times of ``latitude_step (a (1 - e²) + h)/|v_N|``
    (the latitude rate is at most ``|v_N|/(R_M + h)``, R_M >= a (1 - e²)), at most :data:`OPEN_LEG_SEGMENT`;
    the segment ``until`` falls in
    ends there, keeping its frozen coefficients (those of its whole length's midpoint). A leg without a
    north component is one segment (its coefficients are constant).

    Raises
    ------
    InputError
        If ``until`` is beyond the end of the last leg (``field="legs"``).
    ModelError
        If the track reaches a pole, or it would take more than :data:`MAX_SEGMENTS`.
    """
    legs = _legs(model)
    if not latitude_step > 0:
        raise InputError(f"expected a latitude step > 0 rad, found {latitude_step!r}", field="latitude_step")
    earth = model.earth
    field = "legs" if model.extra.get("legs") else "motion"
    base = {k2: v for k2, v in model.extra.items() if k2 != "legs"}
    e2 = 2.0 * earth.ellipticity - earth.ellipticity**2
    out: list[Segment] = []
    t, lat = 0.0, earth.latitude
    for i, leg in enumerate(legs):
        if t >= until:
            break
        v_n = float(leg.velocity[0]) if moves_north(leg) else 0.0
        if leg.duration is not None:
            length = leg.duration
            lat_end = track_latitude(earth, lat, v_n, leg.height, length)
            pieces = max(1, math.ceil(abs(lat_end - lat) / latitude_step)) if v_n else 1
            step = length / pieces
        else:
            length = until - t
            step = min(latitude_step * (earth.radius * (1.0 - e2) + leg.height) / abs(v_n),
                       OPEN_LEG_SEGMENT) if v_n else length
            pieces = max(1, math.ceil(length / step * (1.0 - 4.0 * np.finfo(float).eps)))
        reach = min(length, until - t)                  # the part of the leg up to `until`
        count = min(pieces, max(1, math.ceil(reach / step * (1.0 - 4.0 * np.finfo(float).eps))))
        if len(out) + count > MAX_SEGMENTS:
            raise ModelError(f"the voyage needs more than {MAX_SEGMENTS} segments of {latitude_step:g} rad "
                             "latitude; take a shorter horizon or fewer north miles", field=field)
        lb = lat
        for k in range(count):
            a = t + step * k
            b = t + length if k + 1 == pieces and leg.duration is not None else t + step * (k + 1)
            la = lb                                     # piece by piece (RK4 in 4 steps of < 1e-4 rad each)
            mid = track_latitude(earth, la, v_n, leg.height, 0.5 * (b - a), steps=2)
            cut = k + 1 == count and b > until          # the segment `until` falls in ends there
            if cut:
                b = until
            lb = track_latitude(earth, la, v_n, leg.height, b - a, steps=4)
            if max(abs(la), abs(lb), abs(mid)) >= math.pi / 2 - 1e-6:
                raise ModelError(f"the track reaches a pole on leg {i} before t = {b:g} s",
                                 field=f"{field}[{i}]" if field == "legs" else field)
            frozen = replace(model, earth=replace(earth, latitude=mid), extra=base | {"motion": leg.motion})
            out.append(Segment(start=a, end=b, leg=i, model=frozen, latitude_start=la, latitude_end=lb))
        t += length
        lat = lb
    if until > t * (1.0 + 4.0 * np.finfo(float).eps):
        raise InputError(f"expected times up to the end of the voyage ({t:g} s = {t / 3600.0:g} h, the sum of the "
                         f"legs' durations), found {until:g} s; give the last leg no duration to let it run on",
                         field="legs")
    return tuple(out)


def segment_plant(segment: Segment, tilt_x0: np.ndarray | None = None) -> LinearPlant:
    """The plant of one segment, its ``initial_tilt_*`` channels realised with the voyage's ``x0`` at t = 0.

    Parameters
    ----------
    segment : Segment
    tilt_x0 : numpy.ndarray, shape (n0, 3), optional
        :func:`~errbudget.plant.threeaxis.tilt_states` at the start of the voyage (``n0`` the base
        plant's states; states added after them are zero). Default: the segment's own (exact for the first).
    """
    plant = build_plant(segment.model)
    if tilt_x0 is None:
        return plant
    n = plant.a.shape[0]
    x0 = np.zeros((n, 3))
    x0[:tilt_x0.shape[0]] = tilt_x0
    b, d = plant.b.copy(), plant.d.copy()
    angle_d = plant.angle_d.copy() if plant.angles else None
    for k, axis in enumerate("xyz"):
        col = plant.channel(f"initial_tilt_{axis}")
        b[:, col] = plant.a @ x0[:, k]              # x = x~ + x0 u:  x~' = A_k x~ + (A_k x0) u
        d[:, col] = plant.c @ x0[:, k]
        if angle_d is not None:
            angle_d[:, col] = plant.angle_c @ x0[:, k]  # the angle states read as the outputs are
    return replace(plant, b=b, d=d, angle_d=angle_d)


def voyage_tilt_states(model: Model, plant: LinearPlant) -> np.ndarray:
    """:func:`~errbudget.plant.threeaxis.tilt_states` of ``plant`` at the voyage's start (``model`` at t = 0)."""
    legs = _legs(model)
    first = replace(model, extra={k: v for k, v in model.extra.items() if k != "legs"} | {"motion": legs[0].motion})
    return tilt_states(plant.states, geometry(first).omega)


def manoeuvre_jump(model: Model, plant: LinearPlant, velocity_change) -> np.ndarray:
    """The increment ``J`` of the state at an impulsive change of velocity: ``x⁺ = (I + J) x``.

    The turn's acceleration acts through the azimuth error (ΔV × φ, the module docstring): with the
    pendulum's apparent inertia ``J_k = J_P + K_k (1 − δ)``, ``K_k = m h r_k − J_P``,

        s_x += m h ΔV_N c_z / J_x,    s_y += m h ΔV_E c_z / J_y

    (and, with a lag T > 0, the lag states by the same: the fast loop settles on the new rate
    within ~γT, γ = J_P/(m r h)).

    Parameters
    ----------
    model : Model
        Frozen at the boundary (its latitude gives the radii r_x = R_N + h, r_y = R_M + h).
    plant : LinearPlant
        Its state names are used.
    velocity_change : array_like, shape (2,)
        (ΔV_N, ΔV_E), m/s.

    Returns
    -------
    numpy.ndarray, shape (n, n)
    """
    geo = geometry(model)
    dv_n, dv_e = (float(v) for v in velocity_change)
    mh, jp, delta = model.pendulum.unbalance, model.pendulum.moment_of_inertia, model.tuning.mistuning
    ix = {s: i for i, s in enumerate(plant.states)}
    n = len(ix)
    jump = np.zeros((n, n))
    for k, r, dv in (("x", geo.r_east, dv_n), ("y", geo.r_north, dv_e)):
        inertia = jp + (mh * r - jp) * (1.0 - delta)
        jump[ix[f"s_{k}"], ix["c_z"]] = mh * dv / inertia       # delta v = c x Delta V, through the X_k term
        if f"lag_{k}" in ix:
            jump[ix[f"lag_{k}"], ix["c_z"]] = mh * dv / inertia
    return jump


@dataclass(frozen=True)
class VoyagePiece:
    """One segment with its plant and the jump applied at its end.

    Attributes
    ----------
    segment : Segment
    plant : LinearPlant
    jump : numpy.ndarray or None, shape (n, n)
        ``J`` of :func:`manoeuvre_jump` at the segment's end (None: no change of velocity there).
    """

    segment: Segment
    plant: LinearPlant
    jump: np.ndarray | None


def voyage_pieces(model: Model, until: float, *, latitude_step: float = DEFAULT_LATITUDE_STEP
                  ) -> tuple[VoyagePiece, ...]:
    """Every segment of the voyage up to ``until`` s with its plant and end jump (see :func:`segments`)."""
    segs = segments(model, until, latitude_step=latitude_step)
    legs = _legs(model)
    x0 = voyage_tilt_states(model, build_plant(segs[0].model))
    out = []
    for k, seg in enumerate(segs):
        plant = segment_plant(seg, x0)
        jump = None
        if k + 1 < len(segs) and segs[k + 1].leg != seg.leg:
            dv = legs[segs[k + 1].leg].velocity - legs[seg.leg].velocity
            if np.any(dv):
                at = replace(seg.model, earth=replace(seg.model.earth, latitude=seg.latitude_end))
                jump = manoeuvre_jump(at, plant, dv)
        out.append(VoyagePiece(segment=seg, plant=plant, jump=jump))
    return tuple(out)
