"""Tests written for the surviving mutants of plant/ and alignment/ of the sixth sample (seed 29).

Oracles: documented contracts: ``row_drivers``' doctest (``{g-drift name: the velocity steps}``); ``model_at``
refuses a track that reaches a pole (a sphere's track ``L0 + v t / r``, written here, put exactly on the pole);
LAPACK's xGEBAL (``scipy.linalg.matrix_balance(permute=False)``) on a matrix whose scales pass the
overflow guard; scheme (i)'s float factor with a given spring, whose d.c. value is ``S(0) = (H^2/K) / k`` (the spring's
static deflection, written here); the exact one-line message of the type-2 ``float_torque_inertial`` refusal;
``stability_verdict``'s closed band ``|Re p| <= 1e-9 |p|max`` of "marginal" (a pole on its edge); the coarse
gravity SD of a window holding one sample, ``sigma_p^2 + q^2/dt`` (a single sample is not averaged); and
``tangent_basis``' orthonormal float64 columns perpendicular to ``u`` also for float32 data (the module
normalises its data in float64).
"""

from __future__ import annotations

import math
import pathlib
import sys
from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg

from errbudget.alignment import config_of
from errbudget.alignment.classical import stability_verdict
from errbudget.alignment.coarse import measurement_sds, tangent_basis
from errbudget.errors import ModelError
from errbudget.model.parameters import Earth, Gyro, Model, Source
from errbudget.plant.gsensitive import row_drivers
from errbudget.plant.lti import matrix_balance
from errbudget.plant.singleaxis import float_factor
from errbudget.plant.threeaxis import Motion, build_plant, model_at

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from alignment_fixtures import three_axis_model  # noqa: E402

DEG_H = math.radians(1.0) / 3600.0


# ----------------------------------------------------------------------------- plant.gsensitive.row_drivers

def test_row_drivers_map_each_g_drift_to_the_velocity_steps():
    """The documented example: a g-drift's row is driven by the deterministic velocity steps; keys are the
    g-drifts only (a velocity step or another source is not a bilinear row)."""
    m = Model(name="m", mechanisation="type2", sources=(
        Source(name="step", acts_on="velocity_step", kind="deterministic", value=400.0),
        Source(name="other", acts_on="float_torque", kind="random_constant", value=1e-9),
        Source(name="g", acts_on="gyro_g_drift", kind="random_constant", value=1e-8)))
    assert row_drivers(m) == {"g": ("step",)}


# ----------------------------------------------------------------------------- plant.kinematics.model_at

def test_a_track_that_reaches_the_pole_at_t_is_refused():
    """On a sphere L(t) = L0 + v t / r due north: at t = (pi/2 - L0) r / v the track is on the pole (to
    rounding), where the plant's tan L is unbounded: refused with field 'motion'."""
    earth = Earth()
    assert earth.ellipticity == 0.0
    v = 100.0
    m = Model(name="t", mechanisation="type2-3axis", earth=earth, extra={"motion": Motion(speed=v, course=0.0)})
    t = (math.pi / 2 - earth.latitude) * earth.radius / v
    with pytest.raises(ModelError, match="reaches a pole") as exc:
        model_at(m, t)
    assert exc.value.field == "motion"
    assert model_at(m, 0.5 * t).earth.latitude == pytest.approx(earth.latitude + v * 0.5 * t / earth.radius,
                                                                 rel=1e-12)


# ----------------------------------------------------------------------------- plant.lti.matrix_balance

# scipy casts xGEBAL's permutation output (unused with permute=False) to int, which warns on this matrix
@pytest.mark.filterwarnings("ignore:invalid value encountered in cast:RuntimeWarning")
def test_balancing_past_the_overflow_guard_matches_lapack():
    """Entries from 1e-245 to 1e259: column 0's step hits the guard scale * f >= 1/SFMIN1 (at scale 6e197)
    while columns 1 and 2 still move; that column is left as it is and the sweep goes on to the others, as
    xGEBAL does (scipy): the same powers of 2 (exactly) and the same balanced matrix."""
    a = np.array([[0.0, 8.654485162110303e+150, 2.5995678371418168e-179],
                  [1.6105495680763804e-245, 6.513163255756227e-218, 1.0298914835673057e+259],
                  [0.0, 1.7640482076951476e-180, 0.0]])
    b, d = matrix_balance(a)
    want_b, t = scipy.linalg.matrix_balance(a, permute=False)
    assert d.tolist() == np.diag(t).tolist()
    assert np.allclose(b, want_b, rtol=1e-14, atol=0.0)


# ----------------------------------------------------------------------------- plant.singleaxis.float_factor

def test_float_factor_uses_the_given_spring():
    """gyro.float_spring = k given: the float's static deflection under the tuned torque is (H^2/K)/k, so
    S(0) = (H^2/K)/k (not 1, which is the default spring's)."""
    base = Model(name="s", mechanisation="type1")
    tuned = base.gyro.angular_momentum**2 / base.kmr
    k = 3.0 * tuned
    m = replace(base, gyro=Gyro(float_spring=k))
    assert float_factor(m, 0.0) == pytest.approx(1.0 / 3.0, rel=1e-14)
    assert float_factor(base, 0.0) == pytest.approx(1.0, rel=1e-14)


# ----------------------------------------------------------------------------- plant.threeaxis.check_sources

def test_type2_float_torque_inertial_message_is_exact():
    m = Model(name="t", mechanisation="type2-3axis",
              sources=(Source(name="s", acts_on="float_torque_inertial", kind="white", value=1e-9, axis="x"),))
    with pytest.raises(ModelError) as exc:
        build_plant(m)
    assert exc.value.field == "sources.s.acts_on"
    assert str(exc.value) == ("sources.s.acts_on: float_torque_inertial exists for type1-3axis only (the gyros of type 2 sit on "
                                 "the pendulum); use acts_on = 'float_torque'")


# ----------------------------------------------------------------------------- alignment.classical.stability_verdict

def test_a_pole_on_the_edge_of_the_marginal_band_is_marginal():
    """The band |Re p| <= 1e-9 max|p| is closed: Re p = 1e-9 exactly (max |p| = 1) is marginal, not unstable."""
    stable, text = stability_verdict(np.array([1e-9 + 0.0j, -1.0 + 0.0j]))
    assert not stable and text.startswith("marginal:")
    stable, text = stability_verdict(np.array([2e-9 + 0.0j, -1.0 + 0.0j]))
    assert not stable and text.startswith("unstable:")


# ----------------------------------------------------------------------------- alignment.coarse.measurement_sds

def test_a_window_holding_one_sample_is_not_averaged():
    """A coarse window of 1.5 dt holds one sample: its gravity SD is that of one sample, sqrt(sigma_p^2 + q^2/dt)
    (a white tilt of root PSD q sampled every dt has variance q^2/dt)."""
    q_torque = 2e-6
    srcs = (Source("x pendulum noise", "pendulum_torque", "white", q_torque, axis="x"),
            Source("z gyro drift", "float_torque", "random_constant", 0.01 * DEG_H, axis="z"))
    base = three_axis_model(white=False)
    m = type(base)(name="coarse", mechanisation="type2", sources=srcs, extra=base.extra)
    cfg = config_of(m)
    dt = cfg.measurement_interval
    cfg = replace(cfg, coarse_window=1.5 * dt)
    q = q_torque / (m.pendulum.unbalance * m.earth.gravity)
    g_sd, _ = measurement_sds(m, cfg)
    assert g_sd == pytest.approx(math.sqrt(cfg.pickoff_noise_sd**2 + q * q / dt), rel=1e-12)


# ----------------------------------------------------------------------------- alignment.coarse.tangent_basis

def test_tangent_basis_of_float32_data_is_orthonormal_in_float64():
    u = np.array([0.3, -0.5, 0.8], dtype=np.float32)
    basis = tangent_basis(u)
    assert basis.shape == (3, 2) and basis.dtype == np.float64
    u64 = u.astype(float) / np.linalg.norm(u.astype(float))
    assert np.abs(basis.T @ basis - np.eye(2)).max() <= 1e-15
    assert np.abs(u64 @ basis).max() <= 1e-15
