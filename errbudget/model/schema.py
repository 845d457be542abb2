"""The model-file schema: every key of every fixed section, its unit, range and meaning.

:data:`SCHEMA` (the fixed sections), :data:`SOURCE_KEYS` (one ``[[sources]]``
entry) and the limits on a source's magnitude are stated here once; the loader
(:mod:`errbudget.model.modelfile`), the sweep keys (:mod:`errbudget.model.keys`)
and the documentation test read them from here. Defaults live in the
dataclasses of :mod:`errbudget.model.parameters`.
"""

from __future__ import annotations

import math
from dataclasses import fields

from .. import units
from ..errors import ModelError, excerpt
from ..plant.mechanisation import ACTS_ON_UNITS
from .earth import EARTH_MODELS
from .keytable import Key
from .parameters import SOURCE_KINDS, Earth, Gyro, Pendulum, Platform, Tuning


_DEG = units.factor("deg", "rad")
#: Largest |latitude|, rad (89 deg). The three-axis equations carry tan L (the
#: azimuth loop, the east velocity's transport rate v tan L / r): at 89 deg
#: tan L = 57 and the linear error model still holds for the small errors it
#: describes; closer to the pole the azimuth error grows without bound.
MAX_LATITUDE = 89.0 * _DEG

#: Every key of every fixed section: section -> key -> Key. Defaults live in
#: the dataclasses of :mod:`errbudget.model.parameters`.
SCHEMA: dict[str, dict[str, Key]] = {
    "earth": {
        "radius": Key(("m",), "distance r from the Earth's centre to the pivot", positive=True,
                      minimum=1e5, maximum=1e8),
        "gravity": Key(("m/s**2",), "acceleration of gravity g", positive=True, minimum=0.1, maximum=100.0),
        "rotation_rate": Key(("rad/s",), "Earth rotation rate omega_IE", nonnegative=True, minimum=0.0,
                             maximum=1e-3),
        "latitude": Key(("rad",), "latitude L (three-axis models; single-axis models do not use it)",
                        minimum=-MAX_LATITUDE, maximum=MAX_LATITUDE, display=("deg", _DEG)),
        "ellipticity": Key(("",), "ellipticity e of the Earth (three-axis models, report 5.4)", nonnegative=True,
                           minimum=0.0, maximum=0.1),
        "model": Key((), "Earth model: 'sphere' (the report's: radius, gravity, ellipticity as given) or 'wgs84' "
                     "(the ellipsoid and its Somigliana normal gravity; radius, gravity, ellipticity derived)",
                     choices=EARTH_MODELS),
    },
    "pendulum": {
        "unbalance": Key(("kg*m",), "unbalance m h (or give mass and displacement)", positive=True,
                         minimum=1e-6, maximum=1e3),
        "mass": Key(("kg",), "pendulum mass m", positive=True, minimum=1e-3, maximum=1e4),
        "displacement": Key(("m",), "distance h from pivot to centre of mass", positive=True,
                            minimum=1e-9, maximum=10.0),
        "moment_of_inertia": Key(("kg*m**2",), "J_P about the pivot (or give radius_of_gyration and mass)",
                                 nonnegative=True, minimum=0.0, maximum=1e4),
        "radius_of_gyration": Key(("m",), "radius of gyration about the pivot, J_P = m K^2", nonnegative=True,
                                  minimum=0.0, maximum=10.0),
    },
    "tuning": {
        "mistuning": Key(("",), "delta: A = (m r h - J_P)(1 - delta) (report 4.21, Example 1)",
                         minimum=-1.0, maximum=1.0, exclusive=True),
        "lag": Key(("s",), "T: A = (m r h - J_P)/(1 + p T) (report 4.21, Example 2)", nonnegative=True,
                   minimum=1e-3, maximum=100.0, zero_ok=True),
    },
    "gyro": {
        "angular_momentum": Key(("kg*m**2/s",), "rotor angular momentum H", positive=True,
                                minimum=1e-5, maximum=10.0),
        "float_inertia": Key(("kg*m**2",), "float inertia aJ about the output axis", positive=True,
                             minimum=1e-20, maximum=1.0),   # down to the idealised fast float of scheme (i)
        "float_damping": Key(("N*m*s/rad", "N*m*s"), "viscous damping c of the float", nonnegative=True,
                             minimum=0.0, maximum=1e2),
        "float_spring": Key(("N*m/rad", "N*m"), "float spring k (type 2 scheme i; default H^2/(m r h - J_P))",
                            positive=True, minimum=1e-20, maximum=1e3),
        "coupling": Key((), "type 2 tuning scheme of report 3.33", choices=("i", "ii", "iii")),
    },
    "platform": {
        "bandwidth": Key(("rad/s",), "beta of the space-reference loop (type 1)", positive=True,
                         minimum=0.1, maximum=1e4),
        "damping": Key(("",), "zeta of the space-reference loop (type 1)", positive=True, minimum=0.05, maximum=10.0),
        "gimbal_inertia": Key(("kg*m**2",), "gimbal inertia bJ (type 1)", positive=True, minimum=1e-6, maximum=1e3),
    },
}

#: Keys of one ``[[sources]]`` entry (the range of ``value`` depends on the channel: :data:`SOURCE_LIMITS`).
SOURCE_KEYS: dict[str, Key] = {
    "name": Key((), "unique name of the source"),
    "acts_on": Key((), "input channel", choices=tuple(ACTS_ON_UNITS)),
    "kind": Key((), "statistical kind", choices=SOURCE_KINDS),
    "value": Key(("*",), "magnitude: sigma, root PSD, or the value (see docs/model-file.md)"),
    "correlation_time": Key(("s",), "tau of a gauss_markov source", positive=True,
                            minimum=1e-2, maximum=units.MAX_TIME),
    "axis": Key((), "axis of a three-axis source", choices=("x", "y", "z")),
    "force_axis": Key((), "specific-force axis of a three-axis gyro_g_drift (default z)", choices=("x", "y", "z")),
}

#: Largest magnitude of a source, SI, by channel unit (the error model is
#: linearised: beyond these the small-angle equations mean nothing). For a
#: ``white`` source the limit is this times sqrt(SOURCE_REFERENCE_TIME), for a
#: ``random_walk`` this divided by it; a float torque in N m is first divided
#: by H and then limited as a drift. ``m/s`` (a velocity step) is limited
#: relative to sqrt(r g) by :data:`MAX_SPEED_FRACTION`.
SOURCE_LIMITS: dict[str, tuple[float, str, float]] = {
    # channel SI unit: (limit SI, display unit, SI value of one display unit)
    "rad/s": (1e-4, "deg/h", units.factor("deg/h", "rad/s")),      # 20.6 deg/h: Schuler tilt drift/omega_s <= 0.08 rad
    "N*m": (1.0, "dyn*cm", units.factor("dyn*cm", "N*m")),                # 1e7 dyn cm
    "rad": (0.1, "deg", _DEG),                    # 5.7 deg: small angles
    # g-sensitive drift: the drift limit per standard gravity (20.6 deg/h/g0)
    "rad*s/m": (1e-4 / units.factor("g0", "m/s**2"), "deg/h/g0", units.factor("deg/h/g0", "rad*s/m")),
}
#: Reference time of the white and random-walk limits, s (1 h: a white source
#: at its limit gives the channel limit's effect after an hour).
SOURCE_REFERENCE_TIME = 3600.0
#: Largest speed (a velocity step or ``[motion] speed``) as a fraction of
#: sqrt(r g) (7900 m/s for the default Earth): the report's equations assume
#: v << sqrt(r g); 0.2 sqrt(r g) is 1580 m/s for the default Earth.
MAX_SPEED_FRACTION = 0.2
#: Largest ``[motion] height``, m (the pivot stays near the reference radius).
MAX_HEIGHT = 1e5

def check_value(key: Key, value: float, field: str, *, found=None) -> None:
    """Raise :class:`ModelError` unless ``value`` (SI) is finite, of the right sign and in ``key``'s range.

    Model files and sweeps (:mod:`errbudget.model.keys`) both check through here.
    """
    shown = value if found is None else found
    if not math.isfinite(value):
        raise ModelError(f"expected a finite value, found {excerpt(shown)}", field=field)
    if key.positive and not value > 0:
        raise ModelError(f"expected a positive value, found {excerpt(shown)}", field=field)
    if key.nonnegative and value < 0:
        raise ModelError(f"expected a value >= 0, found {excerpt(shown)}", field=field)
    key.check_range(value, field, found=shown)


def defaults() -> dict[str, dict[str, float | str | None]]:
    """The default of every :data:`SCHEMA` key, SI (for the documentation)."""
    classes = {"earth": Earth, "pendulum": Pendulum, "tuning": Tuning, "gyro": Gyro, "platform": Platform}
    out: dict[str, dict[str, float | str | None]] = {}
    for sec, cls in classes.items():
        inst = cls()
        names = {f.name for f in fields(cls)}
        out[sec] = {k: getattr(inst, k) if k in names else None for k in SCHEMA[sec]}
    out["earth"]["latitude"] = Earth().latitude / _DEG
    return out
