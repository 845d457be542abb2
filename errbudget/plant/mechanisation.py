"""Which error model a model file's ``mechanisation`` selects.

=================  ==========================================  ======================
mechanisation      model                                       outputs
=================  ==========================================  ======================
``type1``          single axis, platform + resolver (3.2)      ``nav_error``
``type2``          single axis, gyros on the pendulum (3.3)    ``nav_error``
``type1-3axis``    three axes over the rotating Earth (5.2)    ``north, east, azimuth``
``type2-3axis``    three axes over the rotating Earth (5.3)    ``north, east, azimuth``
=================  ==========================================  ======================
"""

from __future__ import annotations

from ..errors import ModelError
# the mechanisation kinds (model/) and the channel registry, re-exported where callers have always found them
from ..model.parameters import MECHANISATIONS, POSITION_OUTPUTS, SINGLE_AXIS, THREE_AXIS, Model, outputs  # noqa: F401
from .channels import ACTS_ON_UNITS, acts_on_axes  # noqa: F401
from . import gsensitive, singleaxis, threeaxis



def check_mechanisation(name: str) -> str:
    """Return ``name`` if it is a known mechanisation, else raise :class:`ModelError`."""
    if name not in MECHANISATIONS:
        raise ModelError(f"expected one of {', '.join(repr(m) for m in MECHANISATIONS)}, found {name!r}",
                         field="mechanisation")
    return name


def check_coupling(model: Model) -> None:
    """Refuse a ``gyro.coupling`` the mechanisation's error model does not implement.

    The three-axis type-2 model has no gyro float: its synthesised inertia is K (1 - delta)/(1 + pT),
    the tuning condition 3.34 met identically up to ``[tuning]`` (schemes ii and iii of report
    3.33); the spring-restrained float of scheme (i) exists only in the single-axis model
    (:func:`errbudget.plant.singleaxis.check_scheme_i`). Without this check ``coupling = "i"`` in a
    ``type2-3axis`` file would be ignored and the budget of scheme (iii) printed under its name.

    Raises
    ------
    ModelError
        ``field="gyro.coupling"``.
    """
    if model.mechanisation == "type2-3axis" and model.gyro.coupling == "i":
        raise ModelError("scheme 'i' (spring-restrained float) is modelled only in the single-axis type2 model; "
                         "the type2-3axis model has no float dynamics (A = K(1 - delta)/(1 + pT), schemes 'ii'/'iii'): "
                         "expected gyro.coupling = 'ii' or 'iii', found 'i'", field="gyro.coupling")


def build_plant(model: Model):
    """The :class:`~errbudget.plant.lti.LinearPlant` of ``model``'s mechanisation.

    Raises
    ------
    ModelError
        For an unknown mechanisation, a coupling it does not implement (:func:`check_coupling`), or a
        loop its builder refuses (unstable, or not Schuler-tuned).
    """
    check_mechanisation(model.mechanisation)
    check_coupling(model)
    build = singleaxis.build_plant if model.mechanisation in SINGLE_AXIS else threeaxis.build_plant
    if not gsensitive.uses_g_drift(model):
        return build(model)
    gsensitive.check_sources(model)
    plant = build(model)
    return plant if model.mechanisation in SINGLE_AXIS else gsensitive.add_three_axis_channels(model, plant)
