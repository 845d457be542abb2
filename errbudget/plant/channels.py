"""The channel registry: which ``acts_on`` inputs each mechanisation has, their axes and SI units.

The one table the model-file loader, the sweep keys and the plant builders
read. A single-axis channel takes no axis; a three-axis one names its axes.

=================  ==============================================================
``acts_on``        meaning (SI unit in :data:`ACTS_ON_UNITS`)
=================  ==============================================================
float_torque       gyro drift, rad/s (or a float torque in N m, divided by H)
float_torque_inertial  type1-3axis: drift of an inertially fixed equatorial gyro
pendulum_torque    disturbing torque on the pendulum, N m
gimbal_torque      torque on a platform gimbal (type 1), N m
resolver           resolver error (single-axis type 1), rad
velocity_step      velocity step (single axis), m/s
initial_tilt       initial misalignment, rad
gyro_g_drift       g-sensitive gyro drift coefficient, rad/s per m/s^2 (rad s/m):
                   the drift k f_j (:mod:`errbudget.plant.gsensitive`)
=================  ==============================================================
"""

from __future__ import annotations

#: SI unit of each ``acts_on`` (shared by every mechanisation).
ACTS_ON_UNITS = {
    "float_torque": "rad/s",
    "float_torque_inertial": "rad/s",   # type1-3axis: inertially fixed equatorial gyros (errbudget.plant.threeaxis)
    "pendulum_torque": "N*m",
    "gimbal_torque": "N*m",
    "resolver": "rad",
    "velocity_step": "m/s",
    "initial_tilt": "rad",
    "gyro_g_drift": "rad*s/m",          # drift per specific force (errbudget.plant.gsensitive)
}

#: Channels of each single-axis mechanisation, in the order the plant stacks them.
SINGLE_AXIS_CHANNELS = {
    "type1": ("velocity_step", "pendulum_torque", "float_torque", "gimbal_torque", "resolver", "initial_tilt",
              "gyro_g_drift"),
    "type2": ("velocity_step", "pendulum_torque", "float_torque", "initial_tilt", "gyro_g_drift"),
}

#: ``acts_on`` -> axes accepted by the three-axis mechanisations (both types;
#: :func:`errbudget.plant.threeaxis.check_sources` refuses what a type cannot represent).
THREE_AXIS_AXES = {"float_torque": ("x", "y", "z"), "pendulum_torque": ("x", "y"),
                   "float_torque_inertial": ("x", "y", "xy"), "initial_tilt": ("x", "y", "z"),
                   "gimbal_torque": ("x", "y", "z"), "gyro_g_drift": ("x", "y", "z")}

#: Kinds the type-1 equatorial pair (``float_torque_inertial`` on ``axis = "xy"``: the same drift on both
#: equatorial gyros) takes; its constants are per-gyro ``float_torque_inertial`` x and y sources.
EQUATORIAL_PAIR_KINDS = ("white", "random_walk", "gauss_markov")


def acts_on_axes(mechanisation: str) -> dict[str, tuple[str, ...]]:
    """For each ``acts_on`` of ``mechanisation`` the axes it takes (empty tuple: no axis).

    Examples
    --------
    >>> acts_on_axes("type2")["float_torque"]
    ()
    >>> acts_on_axes("type1-3axis")["pendulum_torque"]
    ('x', 'y')
    """
    if mechanisation in SINGLE_AXIS_CHANNELS:
        return {ch: () for ch in SINGLE_AXIS_CHANNELS[mechanisation]}
    return dict(THREE_AXIS_AXES)
