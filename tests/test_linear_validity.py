"""The small-angle range of the linear model (engine/validity.py): the note on stderr, the gate's exit 3,
``validate``'s warning, on models written here.

Oracles: a pendulum bias b tilts the pendulum by b/g (400 mg: 0.4 rad); a velocity step v swings the
platform by v/√(g R); a deterministic row's value is the |response| the budget prints in its CSV.
"""

from __future__ import annotations

import csv
import io
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from clihelpers import run
from errbudget.engine.validity import SMALL_ANGLE, excursions, source_excursions
from errbudget.errors import LinearRangeError
from errbudget.model.modelfile import load
from errbudget.render.validity import source_excursion_text

HEAD = """
name = "gates-linear"
mechanisation = "type1"
[earth]
radius = "6.4e6 m"
gravity = "9.8 m/s^2"
latitude = "45 deg"
[pendulum]
unbalance = "0.2 kg*m"
moment_of_inertia = "1e-2 kg*m^2"
[tuning]
mistuning = {delta}
lag = "0 s"
[gyro]
angular_momentum = "1e5 g*cm^2/s"
float_inertia = "1000 g*cm^2"
[[sources]]
name = "gyro drift"
acts_on = "float_torque"
kind = "random_constant"
value = "0.01 deg/h"
"""

BIAS = """
[[sources]]
name = "pendulum bias"
acts_on = "pendulum_torque"
kind = "random_constant"
value = "{bias}"
"""

STEP = """
[[sources]]
name = "manoeuvre"
acts_on = "velocity_step"
kind = "deterministic"
value = "{speed}"
"""


def model(tmp_path, text, name="m.toml"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def budget_rows(path, at):
    return list(csv.DictReader(io.StringIO(run("budget", path, "--at", at, "--format", "csv").stdout)))


def test_budget_names_the_source_output_and_time(tmp_path):
    path = model(tmp_path, HEAD.format(delta=0.9999) + STEP.format(speed="1000 m/s"))
    r = run("budget", path, "--at", "10 min,1h", "--format", "csv")
    assert r.returncode == 0
    rows = list(csv.DictReader(io.StringIO(r.stdout)))
    value = {float(x["time [s]"]): float(x["rms [rad]"]) for x in rows if x["source"] == "manoeuvre"}
    assert value[3600.0] > 1.0                                   # the 7.6 rad: far outside
    (line,) = [x for x in r.stderr.splitlines() if "small-angle" in x]
    assert line.startswith("errbudget: warning: outside the small-angle range (|angle| <= 0.1 rad) of the linear "
                           "model, not to be trusted: 'manoeuvre': nav_error reaches ")
    first = min(t for t, v in value.items() if v > SMALL_ANGLE)
    assert f"first above 0.1 rad at {first:g} s" in line or f"first above 0.1 rad at {first / 3600:g} h" in line
    assert f"reaches {max(value.values()):.3g} rad" in line
    assert "'gyro drift'" not in line                            # a source inside the range is not named


def test_inside_the_range_no_note(tmp_path):
    path = model(tmp_path, HEAD.format(delta=0.001) + STEP.format(speed="100 m/s"))
    r = run("budget", path, "--at", "1h,4h")
    assert r.returncode == 0 and "small-angle" not in r.stderr
    r = run("validate", path)
    assert r.returncode == 0 and "warning" not in r.stderr


def test_gate_refuses_a_prediction_outside_the_range(tmp_path):
    path = model(tmp_path, HEAD.format(delta=0.9999) + STEP.format(speed="1000 m/s"))
    junit = tmp_path / "g.xml"
    # a limit the value meets: the gate must still not pass it
    r = run("gate", path, "--require", "nav_error <= 10000 km @ 1 h", "--junit", junit)
    assert r.returncode == 3 and r.stdout == ""
    assert "small-angle range" in r.stderr and "'manoeuvre': nav_error" in r.stderr and "at 1 h" in r.stderr
    error = ET.parse(junit).getroot().find(".//error")
    assert error is not None and "small-angle" in error.get("message")


def test_gate_boundary_by_the_budget_value(tmp_path):
    # the deterministic step's |response| at 1 h, read from the budget, decides: scaled just inside or outside
    # (the gyro drift adds about 2e-4 rad in quadrature at 1 h: not enough to cross on its own)
    base = model(tmp_path, HEAD.format(delta=0.9999) + STEP.format(speed="100 m/s"), "base.toml")
    value = next(float(x["rms [rad]"]) for x in budget_rows(base, "1h") if x["source"] == "manoeuvre")
    for factor, code in ((0.98, 0), (1.02, 3)):
        speed = 100.0 * factor * SMALL_ANGLE / value              # the response is linear in the step
        path = model(tmp_path, HEAD.format(delta=0.9999) + STEP.format(speed=f"{speed!r} m/s"), f"m{factor}.toml")
        r = run("gate", path, "--require", "nav_error <= 10000 km @ 1 h")
        assert r.returncode == code, r.stderr


@pytest.mark.parametrize("bias, warns", [("400 mg", True), ("90 mg", False), ("110 mg", True)])
def test_validate_warns_on_a_steady_tilt_outside_the_range(tmp_path, bias, warns):
    path = model(tmp_path, HEAD.format(delta=0.001) + BIAS.format(bias=bias))
    r = run("validate", path)
    assert r.returncode == 0
    lines = [x for x in r.stderr.splitlines() if "warning" in x]
    if not warns:
        assert lines == []
        return
    b_over_g = float(bias.split()[0]) * 1e-3                      # b/g, rad
    (line,) = lines
    assert f"source 'pendulum bias' tilts the pendulum by b/g (M/(m h g)) = {b_over_g:.3g} rad" in line


def test_validate_warns_on_a_velocity_step(tmp_path):
    path = model(tmp_path, HEAD.format(delta=0.001) + STEP.format(speed="1000 m/s"))
    (line,) = [x for x in run("validate", path).stderr.splitlines() if "warning" in x]
    assert f"= {1000 / math.sqrt(9.8 * 6.4e6):.3g} rad" in line and "'manoeuvre'" in line


def test_excursions_library():
    class R:
        times = np.array([1.0, 2.0, 3.0])
        outputs = ("north", "east")

        class C:
            name = "a"
            rms = np.array([[0.05, 0.0], [0.2, 0.3], [0.15, math.nan]])
        contributions = (C,)
        total_rms = np.array([[0.05, 0.0], [0.2, 0.01], [0.15, 0.0]])

    found = excursions(R)
    assert [(e.source, e.output, e.time, e.value, e.peak_time) for e in found] == [
        ("a", "north", 2.0, 0.2, 2.0), ("a", "east", 2.0, 0.3, 2.0), ("total", "north", 2.0, 0.2, 2.0)]
    assert all(e.bound == SMALL_ANGLE for e in found)


def test_the_engine_gives_findings_and_render_the_words(tmp_path):
    """The engine's findings are numbers and names (no text); the words are render's, the gate's exit 3
    carries the findings."""
    m = load(model(tmp_path, HEAD.format(delta=0.001) + STEP.format(speed="1000 m/s")))
    (s,) = source_excursions(m)
    assert (s.source, s.acts_on) == ("manoeuvre", "velocity_step")
    assert s.angle == pytest.approx(1000 / math.sqrt(9.8 * 6.4e6), rel=1e-12)   # v / sqrt(g R)
    assert source_excursion_text(s).startswith("source 'manoeuvre' swings the platform by v/sqrt(g R) = ")
    err = LinearRangeError("gate: model 'x'", (), consequence="a gate never passes on it")
    assert err.exit_code == 3 and err.excursions == () and "'x'" in str(err)
