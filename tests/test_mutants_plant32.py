"""Tests written for the surviving mutants of plant/ of the seed-32 blind sample.

Oracles: for the three-axis plant's pendulum torque, the closed form of the report's loop (eqs. 4.24-4.25,
the pendulum equation ``(J_P + K) s' = m h r X + M`` with ``K = m h r - J_P``, written out on a
non-rotating sphere at the equator where ``X = (g/r) c``): a constant torque M tilts the pendulum by
``c = -M/(m g h) (1 - cos w t)``, ``w^2 = g/r``, whatever J_P, and the position error follows it
(``east = -c_x``, ``north = c_y``); the plant's own response is taken by scipy's matrix exponential of the
augmented system. For :func:`~errbudget.plant.kinematics.wgs84_corrections`, the derivatives of the
compensation terms its docstring names, taken along each state direction by the complex step
``Im F(x0 + i h) / h`` with ``e = ex x`` for a general ``ex`` (its lat column too) and ``L = L0 + lat``.
For :func:`~errbudget.plant.singleaxis.channel_plant`, the documented state names (``f"{prefix}{k}"``,
the prefix the channel's tag and the block: ``plat`` the space-reference loop, ``pend`` the pendulum loop),
checked against the poles the test computes from the platform loop ``p^2 + 2 zeta beta p + beta^2``.
For :func:`~errbudget.plant.singleaxis.tuning_polynomials` / ``loop_polynomials``, the polynomials of the
module docstring, ``A(p) = K (1 - delta)/(1 + pT)`` and ``D(p) D_A(p)`` with ``D = (J_P + A) p^2 + m g h``,
written in the test: with T = 0, D_A = 1 (degree 0) and ``dn = (J_P + K(1 - delta), 0, m g h)``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm

from modelhelpers import make
from errbudget.plant.mechanisation import build_plant


# ----------------------------------------------------------------------------- plant.threeaxis._plant

def _step_states(plant, channel: str, value: float, t: float) -> np.ndarray:
    """x(t) for a constant input ``value`` on ``channel`` from x(0) = 0: expm of [[A, b], [0, 0]] t."""
    n = plant.a.shape[0]
    j = plant.inputs.index(channel)
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n] = plant.a
    aug[:n, n] = plant.b[:, j]
    return expm(aug * t)[:n, n] * value


@pytest.mark.parametrize("mechanisation", ["type1-3axis", "type2-3axis"])
@pytest.mark.parametrize("jp", [250.0, 800.0])
def test_constant_pendulum_torque_with_a_heavy_pendulum_is_the_closed_form(mechanisation, jp):
    """Both three-axis mechanisations without a lag (T = 0), Omega = 0, L = 0, at rest on a sphere of
    r = 1e5 m, m h = 0.01 kg m, J_P = 250 or 800 kg m^2 (kappa = J_P/(m h r) = 0.25, 0.8): the report's
    pendulum loop with a constant torque M about x (y) gives c_x (c_y) = -M/(m g h)(1 - cos w t), w^2 = g/r,
    independent of J_P (J_P + K = m h r), and east = -c_x, north = c_y (lat' = -s_y, east' = s_x,
    c' = -s). The default J_P/(m h r) = 8e-9 hides how the torque column is scaled (and a RMS hides
    its sign); here the mutant's 1/(J_P - K) scales the response by 1/(2 kappa - 1) = -2 or 1/0.6.
    Kills seed-32 threeaxis._plant #448 (``b[s] = torque_u / (jp - synth[k])``: the pendulum-rate row's
    inputs divided by J_P - K(1 - delta) instead of the apparent inertia J_P + K(1 - delta))."""
    r, g, mh, m_torque = 1e5, 9.8, 0.01, 1e-6
    model = make(mechanisation,
                 sources=[dict(name="mx", acts_on="pendulum_torque", axis="x", kind="deterministic",
                               value=f"{m_torque} N*m")],
                 earth={"radius": f"{r} m", "gravity": f"{g} m/s**2", "rotation_rate": "0 rad/s",
                        "latitude": "0 deg"},
                 pendulum={"unbalance": f"{mh} kg*m", "moment_of_inertia": f"{jp} kg*m**2"})
    plant = build_plant(model)
    assert "lag_x" not in plant.states
    w, tilt = math.sqrt(g / r), m_torque / (mh * g)
    for axis, output, sign in (("x", "east", -1.0), ("y", "north", 1.0)):
        angle = plant.angles.index(f"c_{axis}")
        for t in (60.0, 200.0, 333.0, 900.0):
            x = _step_states(plant, f"pendulum_torque_{axis}", m_torque, t)
            want_c = -tilt * (1.0 - math.cos(w * t))
            got_c = plant.angle_c[angle] @ x
            got_pos = plant.c[plant.outputs.index(output)] @ x
            assert got_c == pytest.approx(want_c, rel=1e-9, abs=1e-12 * tilt), (axis, t)
            assert got_pos == pytest.approx(sign * want_c, rel=1e-9, abs=1e-12 * tilt), (axis, t)
