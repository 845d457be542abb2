"""A source's magnitude: the units its ``value`` may have, reading it from a model file or a sweep
into SI, and its range (:data:`errbudget.model.schema.SOURCE_LIMITS`).

Part of reading a model file (:mod:`errbudget.model.modelfile`, which re-exports these names).
"""

from __future__ import annotations

import math

from .. import units
from ..errors import ModelError
from ..plant.mechanisation import ACTS_ON_UNITS
from .parameters import Model
from .schema import MAX_SPEED_FRACTION, SOURCE_LIMITS, SOURCE_REFERENCE_TIME


def file_unit(raw, expected, *, field: str) -> tuple[str, float] | None:
    """The unit of a quantity as written (``"52 deg"`` -> ``("deg", 0.01745…)``, its SI value), or None
    for a bare number or a value without a unit."""
    m = units.NUMBER_UNIT.match(raw) if isinstance(raw, str) else None
    if not m or not m["unit"]:
        return None
    return m["unit"], units.parse(f"1 {m['unit']}", expected, field=field)[0]


#: Units a channel's ``value`` may have besides its own (converted in :func:`source_value`).
ALTERNATIVE_UNITS = {"float_torque": ["N*m"], "float_torque_inertial": ["N*m"], "pendulum_torque": ["m/s**2"]}


def source_units(acts_on: str, kind: str) -> tuple[str, ...]:
    """SI units a source's ``value`` may have, given its channel and kind.

    A float torque may be a drift rate (rad/s) or a torque (N m, divided by H);
    a pendulum torque a torque (N m) or an accelerometer-equivalent bias (m/s²,
    multiplied by the pendulum's unbalance m h). White sources are root PSDs
    (channel unit · s^0.5), random walks channel unit / s^0.5.
    """
    base = [ACTS_ON_UNITS[acts_on]] + ALTERNATIVE_UNITS.get(acts_on, [])
    if kind == "white":
        return tuple(f"({u})*s**0.5" for u in base)
    if kind == "random_walk":
        return tuple(f"({u})/s**0.5" for u in base)
    return tuple(base)


def source_value(model: Model, acts_on: str, kind: str, raw, *, field: str) -> tuple[float, str, float]:
    """A source's ``value`` as written (``"50 dyn*cm"``) → SI, its unit as written, and the SI value of one unit.

    The one path by which a source magnitude is read, from a model file or a
    sweep: a float torque in N m is divided by the gyro's H (the drift m/H), a
    pendulum torque given as an acceleration b (m/s², ``"20 ug"``) is multiplied
    by the pendulum's unbalance m h (M = b m h), and the magnitude is checked by :func:`check_source_value`.

    Raises
    ------
    InputError
        For a wrong unit, a negative sigma or root PSD, or a magnitude out of range.
    """
    value, matched = units.parse(raw.strip() if isinstance(raw, str) else raw, source_units(acts_on, kind),
                                 field=field)
    unit_text, scale = file_unit(raw, matched, field=field) or ("", 1.0)
    if acts_on in ("float_torque", "float_torque_inertial") and "N*m" in matched:
        value /= model.gyro.angular_momentum          # drift rate = m / H
        scale /= model.gyro.angular_momentum
    if acts_on == "pendulum_torque" and "m/s**2" in matched:
        value *= model.pendulum.unbalance             # M = b m h: the torque an acceleration b puts on the pendulum
        scale *= model.pendulum.unbalance
    check_source_value(model, acts_on, kind, value, field=field, found=raw)
    return value, unit_text, scale


def source_limit(model: Model, acts_on: str, kind: str) -> tuple[float, str, float]:
    """Largest |value| of a source, SI, with a display unit and its SI scale (see :data:`SOURCE_LIMITS`)."""
    channel = ACTS_ON_UNITS[acts_on]
    if channel == "m/s":
        limit, unit, scale = MAX_SPEED_FRACTION * math.sqrt(model.earth.radius * model.earth.gravity), "m/s", 1.0
    else:
        limit, unit, scale = SOURCE_LIMITS[channel]
    root = math.sqrt(SOURCE_REFERENCE_TIME)
    if kind == "white":
        return limit * root, f"{unit}*sqrt(h)", scale * 60.0
    if kind == "random_walk":
        return limit / root, f"{unit}/sqrt(h)", scale / 60.0
    return limit, unit, scale


def check_source_value(model: Model, acts_on: str, kind: str, value: float, *, field: str, found=None) -> None:
    """Raise :class:`ModelError` unless a source magnitude (SI) is finite, >= 0 (but for deterministic) and in range."""
    shown = value if found is None else found
    if not math.isfinite(value):
        raise ModelError(f"expected a finite value, found {shown!r}", field=field)
    if kind != "deterministic" and value < 0:
        raise ModelError(f"expected a magnitude >= 0 (sigma or root PSD), found {shown!r}", field=field)
    limit, unit, scale = source_limit(model, acts_on, kind)
    if abs(value) > limit:
        if ACTS_ON_UNITS[acts_on] == "m/s":
            why = f"{MAX_SPEED_FRACTION:g} sqrt(r g): the equations assume v << sqrt(r g)"
        else:
            why = "the error model is linear" + (": a float torque m is the drift m/H"
                                                 if acts_on.startswith("float_torque") else "")
        raise ModelError(f"expected |value| <= {limit / scale:.3g} {unit} ({why}), found {shown!r}", field=field)
