"""The small-angle check covers the plant's angle states, not only its outputs (engine/validity.py).

A three-axis tilt can leave the linear model's range while every output is still small: an initial tilt
φ0 about north is the tilt state c_x = φ0 cos(ω_s t) of the undamped Schuler loop (ω_s = √(g/R); the
Earth-rate couplings change it by less than Ω t ≈ 4e-3 of itself in the first minute), while the position
error it drives grows as φ0 (1 − cos ω_s t), 3e-4 rad at 60 s. Two initial tilts of 0.08 rad (each inside
the range; a known one and a random one) make a total tilt of √2 · 0.08 = 0.113 rad.
"""

from __future__ import annotations

import json
import math
import re

import pytest

from clihelpers import run

MODEL = '''name = "tilt-ship"
mechanisation = "type2-3axis"
[earth]
radius = "6.4e6 m"
gravity = "9.8 m/s^2"
latitude = "45 deg"
ellipticity = 0.0
[pendulum]
unbalance = "0.2 kg*m"
moment_of_inertia = "1e-2 kg*m^2"
[tuning]
mistuning = 0.0
lag = "0 s"
[gyro]
angular_momentum = "1e5 g*cm^2/s"
float_inertia = "1000 g*cm^2"
[[sources]]
name = "tilt known"
acts_on = "initial_tilt"
axis = "x"
kind = "deterministic"
value = "0.08 rad"
'''
RANDOM = '''[[sources]]
name = "tilt random"
acts_on = "initial_tilt"
axis = "x"
kind = "random_constant"
value = "0.08 rad"
'''
W_S = math.sqrt(9.8 / 6.4e6)


@pytest.fixture
def tilted(tmp_path):
    path = tmp_path / "tilt.toml"
    path.write_text(MODEL + RANDOM)
    return path


def _reported(stderr: str, what: str) -> float:
    found = re.search(rf"'total': {what} reaches ([0-9.e+-]+) rad", stderr)
    assert found, stderr
    return float(found.group(1))


def test_gate_refuses_a_tilt_state_outside_the_range_while_the_outputs_are_small(tilted):
    budget = run("budget", tilted, "--at", "60s", "--format", "json")
    assert budget.returncode == 0
    totals = json.loads(budget.stdout)["total_rms_rad"]
    assert max(abs(v[0]) for v in totals.values()) < 1e-3          # every output: 3.5e-4 rad at most
    # ... but the tilt is sqrt(2) 0.08 cos(w_s t): the budget notes it, the gate never passes it
    assert "state c_x" in budget.stderr and budget.stderr.count("\n") == 1
    r = run("gate", tilted, "--require", "north <= 10 km @ 60 s")
    assert r.returncode == 3 and r.stdout == ""
    assert r.stderr.count("\n") == 1 and "'total': state c_x" in r.stderr and "at 60 s" in r.stderr
    assert _reported(r.stderr, "state c_x") == pytest.approx(math.sqrt(2) * 0.08 * math.cos(W_S * 60.0), rel=5e-3)


def test_a_window_is_checked_over_its_whole_span(tilted):
    # at T1 = 10 min the tilt is back to 0.083 rad; at 5 min it is 0.105 rad: only the window's grid finds it
    assert run("gate", tilted, "--require", "north <= 100 km @ 10 min").returncode == 0
    r = run("gate", tilted, "--require", "north <= 100 km over 5 min..10 min")
    assert r.returncode == 3 and "first above 0.1 rad at 300 s" in r.stderr
    assert _reported(r.stderr, "state c_x") == pytest.approx(math.sqrt(2) * 0.08 * math.cos(W_S * 300.0), rel=5e-3)


def test_the_filter_checks_the_truths_tilt_and_a_tilt_inside_the_range_passes(tilted, tmp_path):
    # the onboard filter estimates, it does not level the platform: the truth's tilt is what leaves the range
    f = run("filter", tilted, "--fix", "north,east 50 m every 10 min", "--at", "60s")
    assert f.returncode == 0 and "'total': state c_x" in f.stderr
    g = run("gate", tilted, "--fix", "north,east 50 m every 10 min", "--require", "north <= 10 km @ 60 s")
    assert g.returncode == 3 and "state c_x" in g.stderr
    inside = tmp_path / "inside.toml"
    inside.write_text(MODEL)                                        # one tilt, 0.08 rad: in range
    ok = run("gate", inside, "--require", "north <= 10 km @ 60 s")
    assert ok.returncode == 0 and ok.stderr == "", ok.stderr
