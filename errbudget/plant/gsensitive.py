"""g-sensitive (mass-unbalance) gyro drift: the drift k·f of a gyro whose rotor is not balanced.

A source with ``acts_on = "gyro_g_drift"`` has a coefficient ``k`` in rad/s per
m/s² (model files: ``"0.01 deg/h/g0"``; kinds ``deterministic`` and
``random_constant``) and drifts its gyro at

.. math::  d = k\\, f_j

where ``f`` is the specific force (what an accelerometer reads: the inertial
acceleration minus gravitation, m/s²) and ``j`` the force axis:

* three-axis models: ``axis`` is the gyro (as for ``float_torque``) and
  ``force_axis`` (default ``"z"``) the component of ``f`` in the same frame the
  gyro axes are named in — type 2: x north, y east, z down, so that at rest
  ``f = (a_x, a_y, -(g - a_z))`` (:func:`specific_force`), ``f_z ≈ -g``;
  type 1: the polar frame Π (x equatorial, y east, z polar). ``[motion]`` is a
  constant velocity, so ``f`` is constant and the drift is a constant drift
  k·f_j on the gyro's ``float_torque`` channel (type 1's inertially fixed
  equatorial gyros: on ``float_torque_inertial``, and only with
  ``force_axis = "z"``, the polar axis, the one direction fixed both in the
  Earth and in inertial space; about any other axis the specific force an
  equatorial gyro sees turns once a day and the drift is not constant).
* single-axis models: ``f`` is the manoeuvre's acceleration along the
  direction of travel (the axis the pendulum swings in; gravity is
  perpendicular to it), i.e. the velocity-step profile: the deterministic
  ``velocity_step`` sources, together a step v at t = 0, whose acceleration is
  v·δ(t). The gyro's drift k v δ(t) turns it by the angle k v at t = 0: the
  channel is the float-torque path times p, times v (:func:`single_axis_channel`).

The coefficient is the source's; the specific force is the model's (its
``[motion]`` or its velocity steps), fixed when the plant is built.
"""

from __future__ import annotations

import numpy as np

from ..errors import ModelError
from ..model.parameters import Model
from .kinematics import geometry, polar_axes
from .lti import LinearPlant

#: The ``acts_on`` of a g-sensitive drift.
ACTS_ON = "gyro_g_drift"
#: Kinds a g-sensitive drift takes (its coefficient is a constant of the gyro).
KINDS = ("deterministic", "random_constant")
#: Axes of the specific force a three-axis g-sensitive drift may multiply.
FORCE_AXES = ("x", "y", "z")
#: Force axis of a three-axis g-sensitive drift when the model file gives none (the vertical / polar axis).
DEFAULT_FORCE_AXIS = "z"


def channel_name(axis: str | None, force_axis: str | None) -> str:
    """The plant input of a g-sensitive drift: ``gyro_g_drift`` (single axis) or ``gyro_g_drift_<axis>_<force>``."""
    return f"{ACTS_ON}_{axis}_{force_axis}" if axis else ACTS_ON


def force_component(force, source) -> float:
    """The specific-force component a three-axis g-sensitive drift multiplies: ``f_j``, m/s², j its
    ``force_axis`` (default :data:`DEFAULT_FORCE_AXIS`), from ``force`` (:func:`specific_force`)."""
    return float(force["xyz".index(source.force_axis or DEFAULT_FORCE_AXIS)])


def without_force(force, source) -> bool:
    """Whether the drift's force component is zero up to rounding (1e-12 of |f|: cos 90 deg is 6e-17):
    a g-sensitive drift on it drifts nothing at rest."""
    return abs(force_component(force, source)) <= 1e-12 * float(np.linalg.norm(force))


def manoeuvre_velocity(model: Model) -> float:
    """The single-axis velocity-step profile: the sum of the deterministic ``velocity_step`` values, m/s."""
    return float(sum(s.value for s in model.sources if s.acts_on == "velocity_step" and s.kind == "deterministic"))


def specific_force(model: Model) -> np.ndarray:
    """The specific force on a three-axis system, in the frame its gyro axes are named in, m/s².

    ``f_G = (a_x, a_y, a_z - g) = (a_x, a_y, -g_eff)`` in G (x north, y east,
    z down), with ``a`` the inertial acceleration of the pivot and ``g_eff`` the
    vertical specific force of :func:`errbudget.plant.kinematics.geometry` (at rest
    on the sphere, ``a`` is the centripetal acceleration); for ``type1-3axis``
    resolved in the polar frame Π, ``f_Π = Πᵀ f_G``.
    """

    geo = geometry(model)
    f_g = np.array([geo.accel[0], geo.accel[1], -geo.g_eff])
    if model.mechanisation == "type1-3axis":
        return polar_axes(geo.latitude).T @ f_g
    return f_g


def check_sources(model: Model) -> None:
    """Refuse g-sensitive drifts the model cannot represent exactly.

    Raises
    ------
    ModelError
        For a kind other than :data:`KINDS`; a single-axis g-sensitive drift
        without a deterministic velocity step (it has no acceleration to
        multiply); a type-1 equatorial gyro (axis x or y) with a force axis
        other than the polar axis z.
    """
    single = model.mechanisation in ("type1", "type2")
    for src in model.sources:
        if src.acts_on != ACTS_ON:
            continue
        where = f"sources.{src.name}"
        if src.kind not in KINDS:
            raise ModelError(f"a g-sensitive drift coefficient is a constant of the gyro: expected kind "
                             f"{' or '.join(repr(k) for k in KINDS)}, found {src.kind!r}", field=f"{where}.kind")
        if single and manoeuvre_velocity(model) == 0.0:
            raise ModelError("a single-axis g-sensitive drift multiplies the manoeuvre's acceleration: expected a "
                             "deterministic velocity_step source with a non-zero value (the velocity-step profile)",
                             field=f"{where}.acts_on")
        if (model.mechanisation == "type1-3axis" and src.axis in ("x", "y")
                and (src.force_axis or DEFAULT_FORCE_AXIS) != "z"):
            raise ModelError(f"a type-1 equatorial gyro is fixed in inertial space: the specific force along "
                             f"{src.force_axis!r} turns relative to it once a day, so its g-sensitive drift is not "
                             "constant; expected force_axis = 'z' (the polar axis)", field=f"{where}.force_axis")


def add_three_axis_channels(model: Model, plant: LinearPlant) -> LinearPlant:
    """``plant`` with the input columns of the model's three-axis g-sensitive drifts appended.

    The column of ``gyro_g_drift_<i>_<j>`` is ``f_j`` times the column of the
    gyro's drift channel (``float_torque_<i>``, or ``float_torque_inertial_<i>``
    for type 1's equatorial gyros): a unit coefficient drifts gyro ``i`` at
    ``f_j`` rad/s. Only the channels the sources use are added, so a model
    without g-sensitive drifts keeps its plant unchanged, and every other property of
    ``plant`` (its growth allowance, :meth:`LinearPlant.with_inputs`) is kept.
    """
    wanted = sorted({(s.axis, s.force_axis or DEFAULT_FORCE_AXIS) for s in model.sources if s.acts_on == ACTS_ON})
    if not wanted:
        return plant
    f = specific_force(model)
    type1 = model.mechanisation == "type1-3axis"
    b_cols, d_cols, a_cols, names = [], [], [], []
    for axis, force in wanted:
        drift = f"float_torque_inertial_{axis}" if type1 and axis in ("x", "y") else f"float_torque_{axis}"
        j = plant.channel(drift)
        scale = f["xyz".index(force)]
        b_cols.append(scale * plant.b[:, j])
        d_cols.append(scale * plant.d[:, j])
        if plant.angles:
            a_cols.append(scale * plant.angle_d[:, j])
        names.append(channel_name(axis, force))
    return plant.with_inputs(b_cols, d_cols, names, ("rad*s/m",) * len(names),
                             angle_columns=a_cols if plant.angles else None)


def row_drivers(model: Model) -> dict[str, tuple[str, ...]]:
    """The sources whose budget row is bilinear: ``{g-drift name: names of the sources it multiplies}``.

    A single-axis g-sensitive drift's row is ``k V`` times a fixed path, ``V`` the
    sum of the deterministic ``velocity_step`` values (:func:`manoeuvre_velocity`):
    it grows with the velocity steps as well as with its own coefficient. A
    three-axis one multiplies the ``[motion]``'s specific force, which no source
    changes, so it has no drivers. Whoever scales a source's magnitude (an
    allocation, a sweep of ``sources.NAME.value``) must scale these rows with the
    drivers too.

    Examples
    --------
    >>> from errbudget.model.parameters import Model, Source
    >>> m = Model(name="m", mechanisation="type2", sources=(
    ...     Source(name="step", acts_on="velocity_step", kind="deterministic", value=400.0),
    ...     Source(name="g", acts_on="gyro_g_drift", kind="random_constant", value=1e-8)))
    >>> row_drivers(m)
    {'g': ('step',)}
    """
    if model.mechanisation not in ("type1", "type2") or not uses_g_drift(model):
        return {}
    steps = tuple(s.name for s in model.sources if s.acts_on == "velocity_step" and s.kind == "deterministic")
    return {s.name: steps for s in model.sources if s.acts_on == ACTS_ON}


def uses_g_drift(model: Model) -> bool:
    """Whether any source of ``model`` is a g-sensitive drift."""
    return any(s.acts_on == ACTS_ON for s in model.sources)
