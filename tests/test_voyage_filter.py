"""The aided filter on a voyage (``[[legs]]``): the plant piecewise constant along the track, with the ΔV × φ
jump at each change of velocity in the truth and in the onboard filter (errbudget.filtering.stages).

Oracles, none of them errbudget's filter code:

* an independent per-segment recursion (tests/filter_oracle.py, ``voyage_filter``): the whole plant of
  each segment (no pruning) with its own shaping states, Van Loan's block exponential for Φ and Q_d, the
  design's Riccati recursion in Joseph form, and the actual error of [x, x̂] in covariance form through
  the jumps (the segments' plants and jumps are the voyage budget's, checked against the independent
  time-varying NED reference in tests/test_voyage.py);
* with no fix before the end, the actual error is the free-inertial voyage budget;
* one leg along a parallel (constant coefficients) is today's ``[motion]`` filter, bit for bit.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import filter_oracle as oracle
from errbudget.engine.budget import run_budget
from errbudget.filtering.run import run_filter
from errbudget.model.fixes import parse_fix
from errbudget.model.modelfile import loads
from errbudget.plant.voyage import voyage_pieces, voyage_tilt_states

HEAD = """\
name = "launch"
mechanisation = "type2-3axis"
[earth]
latitude = "50 deg"
"""
LEGS = [(1.0, 10.0, 60.0), (1.0, 8.0, 180.0), (1.0, 10.0, 300.0)]      # h, m/s, deg
END = 3 * 3600.0
SOURCES = """\
[[sources]]
name = "gyro bias x"
acts_on = "float_torque"
axis = "x"
kind = "random_constant"
value = "0.01 deg/h"
[[sources]]
name = "azimuth"
acts_on = "initial_tilt"
axis = "z"
kind = "random_constant"
value = "3 arcmin"
[[sources]]
name = "gyro noise z"
acts_on = "float_torque"
axis = "z"
kind = "white"
value = "0.005 deg/sqrt(h)"
[[sources]]
name = "gyro drift y"
acts_on = "float_torque"
axis = "y"
kind = "gauss_markov"
value = "0.005 deg/h"
correlation_time = "30 min"
"""


def legs_toml(legs) -> str:
    return "".join(f'[[legs]]\nduration = "{h} h"\nspeed = "{v} m/s"\ncourse = "{c} deg"\n' for h, v, c in legs)


@pytest.fixture(scope="module")
def launch():
    return loads(HEAD + legs_toml(LEGS) + SOURCES, source="launch.toml")


def _oracle(model, fix_text, *, omit=(), jumps=True):
    fix = parse_fix(fix_text)
    pieces = voyage_pieces(model, END)
    if not jumps:
        pieces = tuple(dataclasses.replace(p, jump=None) for p in pieces)
    tilt_x0 = voyage_tilt_states(model, pieces[0].plant)
    rows = [pieces[0].plant.outputs.index(o) for o in fix.outputs]
    r_var = (fix.sd / model.earth.radius if fix.sd_is_length else fix.sd) ** 2   # metres on the sphere: sd / r rad
    design = [s for s in model.sources if s.name not in omit]
    return oracle.voyage_filter(pieces, list(model.sources), design, tilt_x0, fix.times(END).tolist(), rows,
                                r_var, END)


def _ours(result):
    return {(float(t), ph): (a, b) for t, ph, a, b in zip(result.times, result.phases, result.actual_rms,
                                                           result.believed_rms)}


@pytest.mark.parametrize("fix_text", ["north,east 100 m every 25 min",      # fixes between the leg changes
                                      "north,east 100 m every 20 min",      # a fix at each leg change
                                      "azimuth 1 arcmin every 30 min"])
@pytest.mark.parametrize("omit", [(), ("gyro drift y",)])
def test_filter_on_a_voyage_equals_an_independent_per_segment_recursion(launch, fix_text, omit):
    theirs = _oracle(launch, fix_text, omit=omit)
    ours = _ours(run_filter(launch, [END], fixes=[parse_fix(fix_text)], omit=omit))
    assert set(ours) == set(theirs)
    actual = np.array([np.sqrt(np.diag(theirs[k][0])) for k in sorted(theirs)])
    believed = np.array([np.sqrt(np.diag(theirs[k][1])) for k in sorted(theirs)])
    got_actual = np.array([ours[k][0] for k in sorted(theirs)])
    got_believed = np.array([ours[k][1] for k in sorted(theirs)])
    np.testing.assert_allclose(got_actual, actual, rtol=0, atol=1e-9 * actual.max())
    np.testing.assert_allclose(got_believed, believed, rtol=0, atol=1e-9 * believed.max())
    if not omit:                      # the optimal filter's actual error is what it believes
        np.testing.assert_allclose(got_actual, got_believed, rtol=1e-9)


def test_the_manoeuvre_jump_acts_in_the_filter(launch):
    # the same recursion without the jumps is far from ours: the test sees the ΔV × φ coupling
    fix_text = "north,east 100 m every 25 min"
    without = _oracle(launch, fix_text, jumps=False)
    ours = _ours(run_filter(launch, [END], fixes=[parse_fix(fix_text)]))
    gap = max(np.max(np.abs(ours[k][0] - np.sqrt(np.diag(without[k][0])))) for k in without)
    peak = max(np.max(ours[k][0]) for k in without)
    assert gap > 1e-4 * peak


def test_without_fixes_before_the_end_the_filter_is_the_voyage_budget(launch):
    times = np.arange(600.0, END + 1.0, 600.0)
    filtered = run_filter(launch, times, fixes=[parse_fix("north,east 100 m every 4 h")])
    budget = run_budget(launch, times)
    np.testing.assert_allclose(filtered.total_rms, budget.total_rms, rtol=0, atol=1e-12 * budget.total_rms.max())
    for row in budget.contributions:
        np.testing.assert_allclose(filtered.contribution(row.name).rms, row.rms, rtol=0,
                                   atol=1e-12 * budget.total_rms.max())


def test_one_leg_along_a_parallel_is_todays_motion_filter():
    leg = HEAD + '[[legs]]\nduration = "6 h"\nspeed = "12 m/s"\ncourse = "90 deg"\n' + SOURCES
    motion = HEAD + '[motion]\nspeed = "12 m/s"\ncourse = "90 deg"\n' + SOURCES
    fixes = [parse_fix("north,east 100 m every 1 h")]
    a = run_filter(loads(leg), [1800.0, 6 * 3600.0], fixes=fixes)
    b = run_filter(loads(motion), [1800.0, 6 * 3600.0], fixes=fixes)
    assert a.phases == b.phases
    np.testing.assert_array_equal(a.actual_rms, b.actual_rms)
    np.testing.assert_array_equal(a.believed_rms, b.believed_rms)


def test_a_frozen_or_omitting_design_is_never_better_than_the_voyage_design(launch):
    # the filter designed on the voyage is the optimal linear estimator: any other design's actual error is
    # at least as large at every record (a design without a voyage: at rest for ever)
    fixes = [parse_fix("north,east 100 m every 25 min")]
    until = 2.2 * 3600.0                                   # across the first leg change
    optimal = run_filter(launch, [until], fixes=fixes)
    frozen = loads(HEAD + SOURCES, source="frozen.toml")
    for other in (run_filter(launch, [until], fixes=fixes, design=frozen),
                  run_filter(launch, [until], fixes=fixes, omit=("gyro bias x",))):
        assert other.phases == optimal.phases
        assert np.all(other.actual_rms >= optimal.actual_rms * (1 - 1e-9))
        assert np.any(other.actual_rms > optimal.actual_rms * (1 + 1e-3))


def test_a_design_file_with_the_same_voyage_is_the_optimal_filter(launch, tmp_path):
    fixes = [parse_fix("north,east 100 m every 25 min")]
    same = loads(HEAD + legs_toml(LEGS) + SOURCES, source="design.toml")
    a = run_filter(launch, [END], fixes=fixes)
    b = run_filter(launch, [END], fixes=fixes, design=same)
    np.testing.assert_allclose(b.actual_rms, a.actual_rms, rtol=1e-12)
    np.testing.assert_allclose(b.believed_rms, a.believed_rms, rtol=1e-12)
    assert math.isclose(float(a.actual_rms.max()), float(b.actual_rms.max()), rel_tol=1e-12)


def test_a_design_on_another_voyage_merges_both_segmentations(launch):
    # the onboard filter believes in one straight leg (a [motion] due 060 whose latitude changes: a voyage
    # of its own, cut elsewhere): the run steps through both models' segment ends; still no better than optimal
    until = 4800.0
    fixes = [parse_fix("north,east 100 m every 20 min")]
    other = loads(HEAD + '[motion]\nspeed = "10 m/s"\ncourse = "60 deg"\n' + SOURCES, source="straight.toml")
    optimal = run_filter(launch, [until], fixes=fixes)
    straight = run_filter(launch, [until], fixes=fixes, design=other)
    assert straight.phases == optimal.phases
    assert np.all(straight.actual_rms >= optimal.actual_rms * (1 - 1e-9))
    # up to the first leg's end the two tracks are the same: so are the errors (to the segments' midpoints)
    first = straight.times <= 3600.0
    np.testing.assert_allclose(straight.actual_rms[first], optimal.actual_rms[first], rtol=1e-6)


def test_the_total_only_run_on_a_voyage_is_the_full_runs_total(launch):
    # a filtered metric's run (total_only): a voyage's stages go through the one walk, not the batched path
    fixes = [parse_fix("north,east 100 m every 25 min")]
    times = np.arange(0.0, END + 1.0, 300.0)
    full = run_filter(launch, times, fixes=fixes)
    total = run_filter(launch, times, fixes=fixes, total_only=True)
    assert total.phases == full.phases and not total.contributions
    np.testing.assert_array_equal(total.actual_rms, full.actual_rms)
    np.testing.assert_array_equal(total.believed_rms, full.believed_rms)
