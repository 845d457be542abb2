"""budget --aligned: the alignment residual is propagated jointly with the biases that limit it.

After a stationary gyrocompass alignment the azimuth error is ~ -eps_E/(Omega cos L) and the
tilt error sits at the pendulum-torque equilibrium, so the navigation errors they cause partly
cancel those of the same biases. Treating the 3x3 misalignment covariance as an independent row
double-counts them; the joint row must come out smaller where the correlation is strong.
"""

import numpy as np
import pytest

from errbudget.alignment import budget_initial_condition
from errbudget.engine.budget import InitialCondition, initial_condition_system, run_budget
from errbudget.plant.mechanisation import build_plant
from errbudget.model.modelfile import resolve

TIMES = [600.0, 3600.0, 14400.0]
NORTH, EAST = 0, 1


def one_source(name):
    m = resolve("type2-3axis")
    return m.with_sources([s for s in m.sources if s.name == name])


def joint_and_independent(model):
    _, ic = budget_initial_condition(model)
    joint = run_budget(model, TIMES, initial_condition=ic)
    indep = run_budget(model, TIMES, initial_condition=InitialCondition(ic.name, ic.states, ic.cov[:3, :3]))
    return ic, joint, indep


def test_east_drift_and_gyrocompass_azimuth_cancel():
    ic, joint, indep = joint_and_independent(one_source("gyro bias y (east)"))
    assert ic.correlated == ("gyro bias y (east)",)
    # the azimuth residual is ~ fully correlated with the east drift (|rho| > 0.99)
    rho = ic.cov[2, 3] / np.sqrt(ic.cov[2, 2] * ic.cov[3, 3])
    assert abs(rho) > 0.99
    assert len(joint.contributions) == 1 and "joint with 1 correlated bias" in joint.contributions[0].name
    assert joint.total_rms[1, NORTH] < 0.6 * indep.total_rms[1, NORTH]


def test_pendulum_torque_equilibrium_tilt_cancels():
    _, joint, indep = joint_and_independent(one_source("pendulum friction x"))
    # tilt about north moves the east channel: the aligned pendulum starts at its equilibrium
    assert joint.total_rms[0, EAST] < 0.2 * indep.total_rms[0, EAST]
    assert joint.total_rms[1, EAST] < 0.5 * indep.total_rms[1, EAST]


def test_joint_system_reduces_to_independent_rows_without_correlation():
    # zero cross-covariance: joint variance = initial-state row + source row (superposition)
    model = one_source("gyro bias y (east)")
    plant = build_plant(model)
    src = model.sources[0]
    cov = np.diag([1e-10, 2e-10, 3e-8, src.value**2])
    system = initial_condition_system(plant, ("c_x", "c_y", "c_z"), cov, sources=[src], scales=[1.0])
    from errbudget.stochastic.propagation import propagate

    joint = propagate(system.f, system.w, system.h, system.x0, system.p0, TIMES).rms
    alone = run_budget(model, TIMES, initial_condition=("ic", ("c_x", "c_y", "c_z"), cov[:3, :3])).total_rms
    assert np.allclose(joint, alone, rtol=1e-9, atol=0)


def test_single_axis_aligned_adds_an_initial_tilt_row():
    # the single axis is the north channel: the fine-alignment SD of tilt_y as a random-constant initial tilt,
    # whose response (J_P + A)p^2/D to a step is ~ sigma cos(ws t): eps(0+) = sigma exactly
    from errbudget.alignment import initial_misalignment_covariance

    model = resolve("type1-paper")
    aligned, ic = budget_initial_condition(model)
    assert ic is None
    row = aligned.source("initial misalignment")
    _, p = initial_misalignment_covariance(model)
    assert row.acts_on == "initial_tilt" and row.value == pytest.approx(np.sqrt(p[1, 1]), rel=1e-12, abs=0)
    r = run_budget(aligned, [1e-3, 3600.0])
    assert r.contribution("initial misalignment").rms[0, 0] == pytest.approx(row.value, rel=1e-6, abs=0)
    assert len(r.contributions) == len(model.sources) + 1


@pytest.mark.parametrize("mechanisation, latitude, axis, force_axis",
                         [("type2-3axis", "-35 deg", "y", "z"), ("type2-3axis", "50 deg", "y", "x"),
                          ("type1-3axis", "59.35 deg", "y", "z")])
def test_g_sensitive_drift_is_joint_like_the_drift_it_gives_at_rest(mechanisation, latitude, axis, force_axis):
    """An aligned budget with a g-sensitive drift k (gyro ``axis``, force axis j) equals the one with the
    constant drift k f_j it gives at rest (f the specific force, here -g_eff on the down axis and the
    centripetal term on north): the same cancellation between the alignment residual and the drift, so
    the sign and size of the g-drift's joint row are those of its drift."""
    from errbudget.model.parameters import Source
    from errbudget.plant.gsensitive import specific_force
    from modelhelpers import make

    k = 0.05 * np.pi / 180 / 3600 / 9.80665            # 0.05 deg/h/g0
    base = make(mechanisation, [{"name": "bias z", "acts_on": "float_torque", "axis": "z", "kind": "random_constant",
                                 "value": "0.003 deg/h"}], earth={"latitude": latitude})
    f = specific_force(base)["xyz".index(force_axis)]
    # (the specific force itself is checked against its closed form in test_alignment_kalman.py)
    channel = "float_torque_inertial" if mechanisation == "type1-3axis" else "float_torque"
    g_model = base.with_sources([*base.sources, Source("g", "gyro_g_drift", "random_constant", k, axis=axis,
                                                       force_axis=force_axis)])
    drift = base.with_sources([*base.sources, Source("g", channel, "random_constant", k * f, axis=axis)])
    rows = []
    for m in (g_model, drift):
        _, ic = budget_initial_condition(m)
        assert ic.correlated and "g" in ic.correlated
        rows.append(run_budget(m, TIMES, initial_condition=ic).total_rms)
    np.testing.assert_allclose(rows[0], rows[1], rtol=1e-9, atol=1e-18)


def test_g_sensitive_drift_on_a_force_axis_without_force_at_rest_is_independent():
    """A g-drift on the east force axis (f_y = 0 at rest: the specific force lies in the meridian plane)
    gives no drift during the alignment: the residual is that of the model without it, and the g-drift is
    not among the correlated sources (it exited 3, a division by f_y = 0)."""
    from errbudget.model.parameters import Source
    from modelhelpers import make

    # course 90 deg: the east specific force is -3e-18 (cos 90 deg), zero up to rounding
    base = make("type2-3axis", [{"name": "bias z", "acts_on": "float_torque", "axis": "z", "kind": "random_constant",
                                 "value": "0.003 deg/h"}], motion={"speed": "250 m/s", "course": "90 deg"})
    k = 0.05 * np.pi / 180 / 3600 / 9.80665
    g_model = base.with_sources([*base.sources, Source("g", "gyro_g_drift", "random_constant", k, axis="y",
                                                       force_axis="y")])
    (_, ic_g), (_, ic) = budget_initial_condition(g_model), budget_initial_condition(base)
    assert "g" not in ic_g.correlated and ic_g.correlated == ic.correlated
    np.testing.assert_array_equal(ic_g.cov, ic.cov)
    joint = "initial misalignment (joint with 1 correlated bias)"
    r = run_budget(g_model, TIMES, initial_condition=ic_g)
    assert r.contribution(joint).rms == pytest.approx(
        run_budget(base, TIMES, initial_condition=ic).contribution(joint).rms, rel=1e-12)
    assert r.contribution("g").rms == pytest.approx(run_budget(g_model, TIMES).contribution("g").rms, rel=1e-12)
