"""Tests written for the surviving mutants of filtering/ of the seed-31 blind sample.

Oracles: the documented contract of a refusal (:class:`~errbudget.errors.InputError` and the field it
names); :mod:`filter_oracle`'s independent covariance analysis of a suboptimal filter (the augmented
[x, x̂] recursion with the design's own Riccati gains, scipy's expm and quadrature); and a deterministic
property of the Monte Carlo that holds for every seed: a truth whose only random input is one random
constant c (fixes of negligible noise) gives in every run the error c_i y(t) of the one response y(t) of
the filter that is run, so the sample RMS over the prediction is the same number at every record that
the fix noise does not dominate, whatever the draws.
"""

from __future__ import annotations

import numpy as np
import pytest

from errbudget.errors import InputError
from errbudget.filtering.montecarlo import simulate_filter
from errbudget.model.fixes import parse_fix
from errbudget.plant.mechanisation import build_plant
from filter_oracle import augmented, oracle_system
from modelhelpers import make

RC = {"name": "gyro unbalance", "acts_on": "float_torque", "kind": "random_constant", "value": "0.01 deg/h"}
WH = {"name": "gyro random drift", "acts_on": "float_torque", "kind": "white", "value": "0.01 deg/sqrt(h)"}
DT, COUNT = 1800.0, 4


# ----------------------------------------------------------------------------- filtering.montecarlo.simulate_filter

@pytest.mark.parametrize("runs", [1, 0, -3])
def test_filter_monte_carlo_refuses_fewer_than_two_runs_naming_runs(runs):
    """kills seed-31 montecarlo.simulate_filter #8 (the refusal's field): the contract is an InputError
    whose field is ``runs``, before any work."""
    model = make(sources=[RC])
    with pytest.raises(InputError) as err:
        simulate_filter(model, [DT], runs=runs, seed=0, fixes=[parse_fix("nav_error 100 m every 30 min")])
    assert err.value.field == "runs"
    assert err.value.message == f"expected at least 2 runs, found {runs}"


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_the_runs_follow_the_design_files_filter_not_the_truths(seed):
    """kills seed-31 montecarlo.simulate_filter #33 (the runs' setup built without the design model, so the
    runs would apply the truth's optimal gains while the prediction is the design's).

    The truth has one random constant and nothing else random but a fix noise of 1 mm; the design file
    also believes a white gyro drift, so its gains are not the truth's optimal ones (which, for a rank-one
    truth, learn the constant at the first fix and leave only the fix noise after it). Every run's error is
    then c_i y(t) with y the design filter's response: sample RMS / prediction is one constant at every
    record before a fix (the fix noise is 1e-5 of the error there, the ratio constant to 1e-6), for any seed:
    the noise's share of the ratio is about 1e-5 / RMS(c_i / sigma), above the 1e-4 tolerance only if the 16
    draws' RMS is below 0.1 sigma, chi2(16) < 0.16, a chance of about 1e-13. The mutant's ratio falls to ~1e-6
    after the first fix.
    The prediction itself is the independent augmented recursion's (filter_oracle.augmented)."""
    truth_model = make(sources=[RC])
    design_model = make(sources=[RC, WH])
    fix = parse_fix("nav_error 0.001 m every 30 min")
    times = DT * np.arange(1, COUNT + 1)
    mc = simulate_filter(truth_model, times, runs=16, seed=seed, fixes=[fix], design=design_model)
    assert mc.times.shape == (2 * COUNT,)                     # a before and an after record at each fix
    before = np.arange(0, 2 * COUNT, 2)
    r = truth_model.earth.radius
    truth = oracle_system(build_plant(truth_model), truth_model.sources)
    des = oracle_system(build_plant(design_model), design_model.sources)
    want, *_ = augmented(truth, des, truth[2] * r, des[2] * r, np.array([[0.001**2]]), DT, COUNT)
    want = np.sqrt([x.item() for x in want])
    np.testing.assert_allclose(mc.total.predicted_rms[before, 0], want, rtol=1e-6)
    ratio = mc.total.sample_rms[before, 0] / want
    np.testing.assert_allclose(ratio, ratio[0], rtol=1e-4)
