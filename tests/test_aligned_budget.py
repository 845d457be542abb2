"""budget --aligned: the alignment residual is propagated jointly with the biases that limit it.

After a stationary gyrocompass alignment the azimuth error is ~ -eps_E/(Omega cos L) and the
tilt error sits at the pendulum-torque equilibrium, so the navigation errors they cause partly
cancel those of the same biases. Treating the 3x3 misalignment covariance as an independent row
double-counts them; the joint row must come out smaller where the correlation is strong.
"""

import numpy as np
import pytest

from errbudget.alignment import budget_initial_condition
from errbudget.engine.budget import InitialCondition, run_budget
from errbudget.stochastic.sources import initial_condition_system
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


def test_aligned_gauss_markov_drift_against_an_independent_recursion():
    """The joint row of ``budget --aligned`` with a Gauss–Markov drift correlated with the alignment residual,
    against the covariance recursion written here from the plant's matrices alone.

    Oracle: the augmented state z = [x, u] with u' = -u/τ + w, E[w w'] = 2σ²/τ δ (the first-order
    Gauss–Markov process of SD σ, written here, not taken from the code), x' = A x + b u, P(0) the joint
    alignment covariance (misalignment states and u) from budget_initial_condition; discretised with
    scipy's expm by Van Loan's method on a 10 s step (Φ, Q exact for that step) and iterated
    P_{k+1} = Φ P_k Φᵀ + Q. The RMS of the outputs is sqrt(diag(C P Cᵀ)). Halving or doubling the drive
    PSD (the 2 in 2σ²/τ) moves the 4-h north error by more than 1 % on this model, far beyond 1e-6.
    """
    from scipy.linalg import expm

    m = resolve("type2-3axis")
    gm = m.sources[0].__class__(name="gm drift z", acts_on="float_torque", kind="gauss_markov",
                                value=0.02 * np.pi / 180 / 3600, correlation_time=3 * 3600.0, axis="z")
    east = next(s for s in m.sources if s.name == "gyro bias y (east)")
    model = m.with_sources([east, gm])
    _, ic = budget_initial_condition(model)
    assert "gm drift z" in ic.correlated
    times = np.arange(1, 1441) * 10.0                     # 10 s to 4 h
    row = run_budget(model, times[[59, 359, 1439]], initial_condition=ic).contributions[0]
    assert "joint" in row.name

    plant = build_plant(model)
    n = plant.a.shape[0]
    order = list(ic.correlated)
    srcs = [next(s for s in model.sources if s.name == name) for name in order]
    k = len(srcs)
    a = np.zeros((n + k, n + k))
    a[:n, :n] = plant.a
    q = np.zeros((n + k, n + k))
    c = np.zeros((plant.c.shape[0], n + k))
    c[:, :n] = plant.c
    for j, s in enumerate(srcs):
        col = plant.channel(s.channel)
        a[:n, n + j] = plant.b[:, col]
        c[:, n + j] = plant.d[:, col]
        if s.kind == "gauss_markov":
            a[n + j, n + j] = -1.0 / s.correlation_time
            q[n + j, n + j] = 2.0 * s.value**2 / s.correlation_time
    where = [plant.states.index(x) for x in ic.states] + list(range(n, n + k))
    scale = np.concatenate([np.ones(len(ic.states)), ic.scales])
    p = np.zeros((n + k, n + k))
    p[np.ix_(where, where)] = np.asarray(ic.cov) * np.outer(scale, scale)
    dt = 10.0
    big = np.zeros((2 * (n + k), 2 * (n + k)))            # Van Loan: [[-A, Q], [0, A']] dt
    big[:n + k, :n + k] = -a * dt
    big[:n + k, n + k:] = q * dt
    big[n + k:, n + k:] = a.T * dt
    e = expm(big)
    phi = e[n + k:, n + k:].T
    qd = phi @ e[:n + k, n + k:]
    rms = []
    for step in range(1, 1441):
        p = phi @ p @ phi.T + qd
        p = 0.5 * (p + p.T)
        if step in (60, 360, 1440):
            rms.append(np.sqrt(np.diag(c @ p @ c.T)))
    assert np.allclose(row.rms, np.array(rms), rtol=1e-6, atol=1e-15)
