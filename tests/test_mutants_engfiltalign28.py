"""Tests written for the surviving mutants of the fifth sample (seed 28) in engine/budget.py,
engine/horizontal.py, filtering/ and alignment/ (docs/testing.md, "Mutation testing"), each against an oracle
of its own:

* the documented contract of the budget's stability check on a voyage's initial-condition row: a random initial
  state on an unstable loop is refused with the message naming the row (``source 'NAME': the loop is
  unstable ...``), as a random source's is;
* a mean square E[y yᵀ] of a zero-mean random initial state x0 ~ N(0, P0) is H Φ(t) P0 Φ(t)ᵀ Hᵀ, Φ(t) = e^{A t}
  by scipy's ``expm`` on a leg along a parallel (constant coefficients), its diagonal the row's rms²;
* the exact one-line message and field of an unknown horizontal statistic (the CLI pins them);
* a filtered budget's rows say what each acts on, as the model's sources (and the fixes' rows "fix") do;
* Schuler tuning, K = A: the velocity-step transfer p (K − A)/(r D) of a single-axis loop (report eq. 4.21) is
  zero, so a source on that channel reaches no state and adds none to the filter's state, nor noise;
* entries of a given initial misalignment covariance read as Python's ``float()`` reads them: a non-numeric one
  raises ``float()``'s own ValueError;
* ``missing_values``' wording of the Kalman time: it is nan only when the Kalman azimuth SD "stays above 1.1
  times the classical limit", so an SD exactly at 1.1 times the limit at time 0 is within it (time 0).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import scipy.linalg

from errbudget.alignment import missing_values, run_alignment
from errbudget.alignment.kalman import filter_model, kalman_alignment
from errbudget.engine.budget import InitialCondition, voyage_budget
from errbudget.engine.horizontal import statistic
from errbudget.errors import InputError, NumericalError
from errbudget.filtering.run import filtered_budget
from errbudget.filtering.system import build_system
from errbudget.model.alignment import config_of
from errbudget.model.fixes import parse_fix
from errbudget.model.modelfile import loads
from errbudget.model.parameters import Source
from errbudget.plant.mechanisation import build_plant

from alignment_fixtures import three_axis_model
from filter_oracle import SOURCES
from modelhelpers import make
from test_voyage import LEGS, TILT_Z, voyage_model


# ----------------------------------------------------------------------------- engine/budget.py

def test_a_voyage_refuses_a_random_initial_condition_on_an_unstable_loop_naming_its_row():
    """Two legs whose Schuler loop is mistuned by 0.9 (unstable under way, as in
    test_mutants_enginealign27.py), one known (deterministic) drift, whose growing response is not refused,
    and a random initial state: refused, the message naming the initial-condition row as a source."""
    model = loads(voyage_model("type2-3axis", "sphere", legs=LEGS[:2],
                               sources=[("gx", "float_torque", "x", "0.01 deg/h", "deterministic")]))
    model = dataclasses.replace(model, tuning=dataclasses.replace(model.tuning, mistuning=0.9))
    assert np.all(np.isfinite(voyage_budget(model, [3600.0]).total_rms))
    ic = InitialCondition("initial misalignment", ("c_z", "s_x"), np.diag([TILT_Z**2, (1e-6) ** 2]))
    message = (r"^source 'initial misalignment': the loop is unstable \(pole at \+[0-9.e-]+[+-][0-9.e-]+j rad/s\) "
               r"and driven by a random")
    with pytest.raises(NumericalError, match=message):
        voyage_budget(model, [3600.0], initial_condition=ic)


def test_a_voyage_s_initial_condition_mean_square_is_h_phi_p0_phi_h_on_a_parallel():
    """One 3-h leg due east at 7.7 m/s: the coefficients are those of the start point throughout, so the
    initial state's mean square is H e^{At} P0 e^{Aᵀt} Hᵀ (scipy expm), positive semi-definite, its diagonal
    the row's rms² (Contribution's docstring)."""
    leg = loads(voyage_model("type2-3axis", "sphere", legs=[(3.0, 7.7, 90.0)]))
    ic = InitialCondition("ic", ("c_z", "s_x"), np.diag([TILT_Z**2, (1e-6) ** 2]))
    times = [1800.0, 3600.0, 7200.0]
    row = voyage_budget(leg, times, initial_condition=ic).contributions[-1]
    plant = build_plant(leg)
    n = plant.a.shape[0]
    where = [plant.states.index("c_z"), plant.states.index("s_x")]
    p0 = np.zeros((n, n))
    p0[np.ix_(where, where)] = ic.cov
    for k, t in enumerate(times):
        phi = scipy.linalg.expm(plant.a * t)
        want = plant.c @ phi @ p0 @ phi.T @ plant.c.T
        np.testing.assert_allclose(row.mean_square[k], want, rtol=0.0, atol=1e-9 * np.max(np.abs(want)))
        np.testing.assert_allclose(np.diagonal(row.mean_square[k]), row.rms[k] ** 2, rtol=1e-9)


# ----------------------------------------------------------------------------- engine/horizontal.py

@pytest.mark.parametrize("name", ["CEP90", "cep50", "", "2drms"])
def test_an_unknown_horizontal_statistic_is_refused_with_the_exact_message_and_field(name):
    with pytest.raises(InputError) as exc:
        statistic(name, np.eye(2))
    assert (exc.value.field, exc.value.message) == (
        "statistic", f"expected one of CEP50, CEP95, 2DRMS, found {name!r}")


# ----------------------------------------------------------------------------- filtering/run.py

def test_a_filtered_budget_s_rows_say_what_they_act_on():
    model = make(sources=SOURCES)
    fix = parse_fix("nav_error 100 m every 30 min")
    budget = filtered_budget(model, [900.0, 1800.0, 3600.0], fixes=[fix])
    assert [(c.name, c.acts_on, c.kind) for c in budget.contributions] == [
        (s["name"], s["acts_on"], s["kind"]) for s in SOURCES] + [(fix.label, "fix", "fix_noise")]


# ----------------------------------------------------------------------------- filtering/system.py

def test_a_source_on_a_channel_that_reaches_no_state_adds_no_state_to_the_filter():
    """A Schuler-tuned single-axis loop (mistuning 0) does not see a velocity step: its transfer
    p (K - A)/(r D) (report eq. 4.21) is zero. A white source on that channel (a Source built by a caller)
    leaves the filter's state as the other sources make it, with no noise and no initial covariance."""
    plant = build_plant(make(sources=SOURCES[:2]))
    j = plant.channel("velocity_step")
    assert not np.any(plant.b[:, j]) and not np.any(plant.d[:, j])
    drift = Source("drift", "float_torque", "white", 1e-8)
    dead = Source("velocity noise", "velocity_step", "white", 1.0)
    alone, both = build_system(plant, [drift]), build_system(plant, [drift, dead])
    assert both.states == alone.states and both.sources == (drift, dead)
    np.testing.assert_array_equal(both.f, alone.f)
    np.testing.assert_array_equal(both.h, alone.h)
    np.testing.assert_array_equal(both.w[0], alone.w[0])
    assert not np.any(both.w[1]) and not np.any(both.mean[1]) and not np.any(both.factor[1])


# ----------------------------------------------------------------------------- alignment/kalman.py

@pytest.mark.parametrize("bad", ["abc", "1,5", "0x10"])
def test_a_non_numeric_initial_misalignment_entry_raises_float_s_own_error(bad):
    base = three_axis_model(white=False)
    p0 = [[bad, 0.0, 0.0], [0.0, 1e-8, 0.0], [0.0, 0.0, 1e-6]]
    with pytest.raises(ValueError) as want:
        float(bad)
    with pytest.raises(ValueError) as exc:
        filter_model(base, p0_misalignment=p0)
    assert str(exc.value) == str(want.value)
    # a numeric string is read as float() reads it
    p0[0][0] = "2.5e-8"
    assert filter_model(base, p0_misalignment=p0).p0[0, 0] == 2.5e-8


# ----------------------------------------------------------------------------- alignment/__init__.py

def test_a_kalman_sd_exactly_at_the_limit_at_time_0_is_within_it():
    """The initial azimuth SD set to 1.1 times the classical limit (the bias-limited steady SD, which the
    initial SDs do not change): the Kalman SD at time 0 is exactly there, not above, so the Kalman time is 0
    and the speed-up is nan because the filter reaches the limit at once."""
    base = three_axis_model(duration=60.0)
    limit = run_alignment(base, method="classical", seed=None).classical.steady_sd_rad[2]
    cfg = dataclasses.replace(config_of(base), initial_azimuth_sd=1.1 * limit)
    model = dataclasses.replace(base, extra={**base.extra, "alignment": cfg})
    res = run_alignment(model, method="classical", seed=None)
    assert res.classical.steady_sd_rad[2] == limit
    assert kalman_alignment(model, cfg).std_rad[0, 2] == 1.1 * limit      # sqrt(x²) == x in binary64
    assert res.kalman_time_to_classical_limit_s == 0.0
    assert math.isnan(res.speedup)
    assert missing_values(res).get("speedup") == "none: the Kalman filter reaches the limit at once (time 0)"
