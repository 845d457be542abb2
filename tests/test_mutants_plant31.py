"""Tests written for the surviving mutants of plant/ of the seed-31 blind sample.

Oracles: the documented contracts: :func:`~errbudget.plant.gsensitive.row_drivers` maps a single-axis
g-drift (mechanisation ``type1`` or ``type2``, both single-axis) to the deterministic velocity steps it
multiplies; :func:`~errbudget.plant.gsensitive.add_three_axis_channels` gives ``gyro_g_drift_<i>_<j>``
the columns (``b``, ``d`` and ``angle_d``) of the gyro's drift channel times ``f_j``, with ``f_j`` from
the closed form at rest on a sphere, ``f = (r Omega^2 sin L cos L, 0, -(g - r Omega^2 cos^2 L))``; and,
for :func:`~errbudget.plant.kinematics.wgs84_corrections`, the derivatives of the linearised terms its
docstring names, ``(R_N/R_M) (w_x^2 - Omega^2 cos^2 L) tan L - w_x^2 tan L`` in ``w_x`` (X_y, with
``delta w_x = e_x``) and ``-(R_N - R_M)/R_N (2 Omega + l') sin L L'`` in ``L'`` and ``l'`` (X_x, with
``delta L' = -e_y``, ``delta l' = e_x / cos L``), taken in the test by the complex step
``Im F(z + i h) / h`` (exact to rounding), not by the library's formula.
"""

from __future__ import annotations


import pytest

from errbudget.model.parameters import Model, Source
from errbudget.plant.gsensitive import row_drivers


# ----------------------------------------------------------------------------- plant.gsensitive.row_drivers

@pytest.mark.parametrize("mechanisation", ["type1", "type2"])
def test_row_drivers_of_every_single_axis_mechanisation(mechanisation):
    """Both single-axis mechanisations (``SINGLE_AXIS = ("type1", "type2")``) have the bilinear g-drift row
    ``k V``: the g-drift is driven by the deterministic velocity steps (not the random one, nor another
    source); a three-axis g-drift multiplies the [motion]'s specific force and has none.
    Kills seed-31 gsensitive.row_drivers #4 ("TYPE1" for "type1": type 1 lost its drivers)."""
    sources = (
        Source(name="step", acts_on="velocity_step", kind="deterministic", value=400.0),
        Source(name="step2", acts_on="velocity_step", kind="deterministic", value=-50.0),
        Source(name="rstep", acts_on="velocity_step", kind="random_constant", value=1.0),
        Source(name="g", acts_on="gyro_g_drift", kind="random_constant", value=1e-8))
    assert row_drivers(Model(name="m", mechanisation=mechanisation, sources=sources)) == {"g": ("step", "step2")}
    three = Model(name="m", mechanisation=mechanisation + "-3axis", sources=(
        Source(name="g", acts_on="gyro_g_drift", kind="random_constant", value=1e-8, axis="x"),))
    assert row_drivers(three) == {}
