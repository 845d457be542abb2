"""The small-angle check of the plant's angle states along a voyage (engine/validity.py, ``[[legs]]``).

The model is tests/test_validity_states.py's (type2-3axis, two initial tilts of 0.08 rad about north, a known
and a random one) on a voyage of two short legs. The oracle is the same closed form: the tilt state is
c_x = φ0 cos(ω_s t) of the undamped Schuler loop for each tilt, √2 · 0.08 cos(ω_s t) in total (0.113 rad at
60 s) while every output stays below 1e-3 rad. The legs change it by less than the tolerance: at 5 m/s the
turn's jump ΔV × φ moves the velocity error by 0.6 m/s at most, a Schuler swing of 0.6 / √(g R) = 8e-5 rad
(7e-4 of the tilt), and the latitude moves by 5e-5 rad over the voyage.
"""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

from clihelpers import run
from errbudget.engine.budget import run_budget
from errbudget.engine.validity import angle_state_budget, state_excursions
from errbudget.model.modelfile import loads
from errbudget.plant.voyage import legs_of
from test_validity_states import MODEL, RANDOM, W_S

LEGS = '''[[legs]]
duration = "40 s"
speed = "5 m/s"
course = "90 deg"
[[legs]]
speed = "5 m/s"
course = "0 deg"
'''
EAST = '''[[legs]]
duration = "60 s"
speed = "5 m/s"
course = "90 deg"
'''
MOTION = '''[motion]
speed = "5 m/s"
course = "90 deg"
'''


def _model(tmp_path, *parts, name="voyage.toml"):
    path = tmp_path / name
    path.write_text(MODEL + "".join(parts))
    return path


def test_the_tilt_state_along_a_voyage_is_the_closed_form_and_leaves_the_range(tmp_path):
    model = loads(MODEL + RANDOM + LEGS, source="voyage.toml")
    assert legs_of(model) is not None
    times = [10.0, 40.0, 60.0, 90.0]
    states = angle_state_budget(model, times)
    assert "c_x" in states.outputs
    total = states.total_rms[:, states.outputs.index("c_x")]
    np.testing.assert_allclose(total, math.sqrt(2) * 0.08 * np.cos(W_S * np.array(times)), rtol=5e-3)
    found = [e for e in state_excursions(model, times) if e.source == "total"]
    assert [(e.output, e.time, e.kind) for e in found] == [("c_x", 10.0, "state")]
    assert found[0].value == pytest.approx(math.sqrt(2) * 0.08 * math.cos(W_S * 10.0), rel=5e-3)


def test_one_leg_without_north_motion_is_the_one_plant_motion_check():
    times = [10.0, 30.0, 60.0]
    leg = loads(MODEL + RANDOM + EAST, source="leg.toml")
    motion = loads(MODEL + RANDOM + MOTION, source="motion.toml")
    assert legs_of(leg) is not None and legs_of(motion) is None      # a voyage of one segment, the one plant
    for distinct in (False, True):
        a = angle_state_budget(leg, times, distinct=distinct)
        b = angle_state_budget(motion, times, distinct=distinct)
        assert a.outputs == b.outputs
        for x, y in zip(a.contributions, b.contributions):
            assert x.name == y.name
            np.testing.assert_array_equal(x.rms, y.rms)
        assert state_excursions(leg, times, distinct=distinct) == state_excursions(motion, times, distinct=distinct)


def test_gate_refuses_and_budget_notes_a_voyage_whose_tilt_leaves_the_range(tmp_path):
    path = _model(tmp_path, RANDOM, LEGS)
    budget = run("budget", path, "--at", "60s", "--format", "json")
    assert budget.returncode == 0
    totals = json.loads(budget.stdout)["total_rms_rad"]
    assert max(abs(v[0]) for v in totals.values()) < 1e-3          # every output is small
    assert budget.stderr.count("\n") == 1 and "'total': state c_x" in budget.stderr and "at 60 s" in budget.stderr
    r = run("gate", path, "--require", "north <= 10 km @ 60 s")
    assert r.returncode == 3 and r.stdout == ""
    found = re.search(r"'total': state c_x reaches ([0-9.e+-]+) rad", r.stderr)
    assert found, r.stderr
    assert float(found.group(1)) == pytest.approx(math.sqrt(2) * 0.08 * math.cos(W_S * 60.0), rel=5e-3)
    # the filter: the truth's tilt along the voyage (the onboard filter does not level the platform)
    f = run("filter", path, "--fix", "north,east 50 m every 10 min", "--at", "60s")
    assert f.returncode == 0 and f.stderr.count("\n") == 1 and "'total': state c_x" in f.stderr
    g = run("gate", path, "--fix", "north,east 50 m every 10 min", "--require", "north <= 10 km @ 60 s")
    assert g.returncode == 3 and g.stdout == "" and "state c_x" in g.stderr


def test_a_voyage_inside_the_range_gives_no_note_and_passes(tmp_path):
    path = _model(tmp_path, LEGS)                                   # one tilt of 0.08 rad: in range
    budget = run("budget", path, "--at", "60s")
    assert budget.returncode == 0 and budget.stderr == "", budget.stderr
    ok = run("gate", path, "--require", "north <= 10 km @ 60 s")
    assert ok.returncode == 0 and ok.stderr == "", ok.stderr


def test_the_heading_state_is_the_azimuth_output_along_the_voyage():
    # c_z is read as the azimuth is, on every segment (the initial tilt realised with the voyage's x0 on both)
    heading = '''[[sources]]
name = "heading"
acts_on = "initial_tilt"
axis = "z"
kind = "random_constant"
value = "0.01 rad"
[[sources]]
name = "drift z"
acts_on = "float_torque"
axis = "z"
kind = "deterministic"
value = "1 deg/h"
'''
    model = loads(MODEL + heading + LEGS, source="heading.toml")
    times = [20.0, 40.0, 70.0, 100.0]
    states = angle_state_budget(model, times)
    budget = run_budget(model, times)
    np.testing.assert_allclose(states.total_rms[:, states.outputs.index("c_z")],
                               budget.total_rms[:, budget.outputs.index("azimuth")], rtol=1e-12, atol=0.0)
    assert "c_z" not in angle_state_budget(model, times, distinct=True).outputs
