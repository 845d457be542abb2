"""The commands on a three-leg voyage over 24 h (a model written here, not a shipped one).

A type-2 marine INS at 48 deg N on WGS84: 6 h at 15 kn on 045, 12 h at 12 kn due north, 6 h at
15 kn on 200; a deterministic 0.01 deg/h bias on the north gyro and a 1' initial azimuth error
(the values checked against the independent reference, tests/voyage_reference.py), white noise on
the vertical gyro.
"""

from __future__ import annotations

import csv
import io
import json
import math

import numpy as np
import pytest

import voyage_reference as ref
from errbudget.engine.budget import run_budget
from errbudget.model.modelfile import loads
from errbudget.model.earth import meridian_radius
from errbudget.provenance import model_of_document

from clihelpers import run

DEG = math.pi / 180.0
KN = 1852.0 / 3600.0
LEGS = [(6.0, 15.0, 45.0), (12.0, 12.0, 0.0), (6.0, 15.0, 200.0)]     # h, kn, deg
ENDS = [21600.0, 64800.0, 86400.0]

SHIP = """\
name = "ship"
mechanisation = "type2-3axis"
[earth]
model = "wgs84"
latitude = "48 deg"
""" + "".join(f'[[legs]]\nduration = "{h} h"\nspeed = "{v} kn"\ncourse = "{c} deg"\n' for h, v, c in LEGS) + """\
[[sources]]
name = "gyro bias x"
acts_on = "float_torque"
axis = "x"
kind = "deterministic"
value = "0.01 deg/h"
[[sources]]
name = "azimuth"
acts_on = "initial_tilt"
axis = "z"
kind = "deterministic"
value = "1 arcmin"
[[sources]]
name = "gyro noise z"
acts_on = "float_torque"
axis = "z"
kind = "white"
value = "0.002 deg/sqrt(h)"
"""


@pytest.fixture
def ship(tmp_path):
    path = tmp_path / "ship.toml"
    path.write_text(SHIP)
    return path


def reference_at(times) -> np.ndarray:
    """north, east, azimuth (rad) of the two deterministic sources, by the independent reference."""
    earth = ref.Earth("wgs84")
    track = [(h * 3600.0, v * KN * math.cos(c * DEG), v * KN * math.sin(c * DEG)) for h, v, c in LEGS]
    return ref.simulate(earth, 48 * DEG, track, times, drifts=[("x", 0.01 * DEG / 3600.0)], tilt=(0, 0, DEG / 60))


def test_validate_and_budget_at_the_leg_ends_joined_with_another_time(ship):
    # one budget of the whole voyage: --at legs joins other times (1 h, in the first leg), and every time
    # agrees with the independent reference
    assert run("validate", ship).returncode == 0
    r = run("budget", ship, "--at", "legs,1h", "--format", "json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["times_s"] == [3600.0] + ENDS
    rows = {row["name"]: row for row in doc["sources"]}
    got = np.array([[rows[n]["response_rad"][o] for o in ("north", "east", "azimuth")]
                    for n in ("gyro bias x", "azimuth")]).sum(axis=0).T     # (T, 3)
    theirs = reference_at(np.array([3600.0] + ENDS))
    scale = np.abs(theirs).max(axis=0)
    assert np.all(np.abs(got - theirs).max(axis=0) / scale < 1e-6)
    # the voyage is in the provenance: the recorded model loads back with the same legs
    assert model_of_document(doc).extra["legs"] == loads(SHIP).extra["legs"]


def test_at_legs_needs_legs(tmp_path):
    # (that --at legs joins other times: the budget at the leg ends above)
    plain = tmp_path / "plain.toml"
    plain.write_text(SHIP.split("[[legs]]")[0] + SHIP[SHIP.index("[[sources]]"):])
    r = run("budget", plain, "--at", "legs")
    assert r.returncode == 2 and "--at" in r.stderr and "[[legs]]" in r.stderr


def test_times_beyond_the_voyage_are_refused(ship):
    r = run("budget", ship, "--at", "25h")
    assert r.returncode == 2
    assert r.stderr.strip().splitlines()[-1] == (
        "errbudget: legs: expected times up to the end of the voyage (86400 s = 24 h, the sum of the legs' "
        "durations), found 90000 s; give the last leg no duration to let it run on")


def test_gate_plot_and_sweep_of_a_source_on_the_voyage(ship, tmp_path):
    model = loads(SHIP)
    # at 7 h and 8 h, in the second leg: past the first change of velocity (6 h), so a command that took
    # the voyage for one leg (or for no motion) would part from the budget's voyage
    budget = run_budget(model, [25200.0, 28800.0])
    r_m = meridian_radius(48 * DEG, model.earth.radius, model.earth.ellipticity)
    total = budget.total_rms[0, 0] * r_m
    r = run("gate", ship, "--require", "north <= 10 nmi @ 7 h", "--require", f"north <= {0.9 * total:.6g} m @ 7 h",
            "--format", "json")
    assert r.returncode == 1, r.stderr                  # the second requirement fails
    doc = json.loads(r.stdout)
    assert [q["holds"] for q in doc["requirements"]] == [True, False]
    assert doc["requirements"][0]["predicted_si"] == pytest.approx(total, rel=1e-12)
    png = tmp_path / "ship.png"
    r = run("plot", ship, "-o", png, "--until", "8h")
    assert r.returncode == 0, r.stderr
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    r = run("sweep", ship, "--vary", "sources.gyro bias x.value=0.01 deg/h,0.03 deg/h",
            "--metric", "north @ 8 h", "--format", "csv")
    assert r.returncode == 0, r.stderr
    rows = [float(row["north_at_8_h [rad]"]) for row in csv.DictReader(io.StringIO(r.stdout))]
    # the budget's rows at 8 h: the bias's grows threefold, the others stay (total^2 = sum of rows^2)
    at = {c.name: c.rms[1, 0] for c in budget.contributions}
    assert rows[0] == pytest.approx(budget.total_rms[1, 0], rel=1e-9)
    assert rows[1] == pytest.approx(math.sqrt(budget.total_rms[1, 0] ** 2 + 8 * at["gyro bias x"] ** 2), rel=1e-9)


def test_motion_keys_do_not_sweep_a_voyage(ship):
    r = run("sweep", ship, "--vary", "motion.speed=1 m/s,2 m/s", "--metric", "north @ 1 h")
    assert r.returncode == 2
    assert "legs: give either [motion] (one leg for ever) or [[legs]], not both" in r.stderr


@pytest.mark.parametrize("edit, field, expected", [
    ("", "legs[1].duration", "missing key 'duration'; expected a duration"),
    ('duration = "12.0 kn"\n', "legs[1].duration", "expected 's'"),
    ('durasion = "12.0 h"\n', "legs[1].durasion", "unknown key; expected one of duration, speed, course, height"),
    ('duration = "0 h"\n', "legs[1].duration", "expected a duration > 0 s"),
])
def test_bad_legs_are_one_line_errors(tmp_path, edit, field, expected):
    text = SHIP.replace('duration = "12.0 h"\n', edit, 1)
    (tmp_path / "bad.toml").write_text(text)
    r = run("validate", "bad.toml", cwd=tmp_path)
    assert r.returncode == 2
    line = r.stderr.strip()
    assert "\n" not in line and line.startswith(f"errbudget: bad.toml: {field}: ") and expected in line


def test_legs_with_motion_or_on_a_single_axis_model_are_refused(tmp_path):
    both = tmp_path / "both.toml"
    both.write_text(SHIP + '[motion]\nspeed = "1 m/s"\n')
    r = run("validate", both)
    assert r.returncode == 2 and "both.toml: legs: give either [motion]" in r.stderr
    single = tmp_path / "single.toml"
    single.write_text('name = "s"\nmechanisation = "type1"\n[[legs]]\nspeed = "1 m/s"\n[[sources]]\nname = "b"\n'
                      'acts_on = "float_torque"\nkind = "deterministic"\nvalue = "0.01 deg/h"\n')
    r = run("validate", single)
    assert r.returncode == 2 and "single.toml: legs: a single-axis model (type1) has no voyage" in r.stderr


def test_sensitivity_of_a_voyage_differentiates_no_motion_key(ship):
    # a voyage of [[legs]] has no one speed or course: sensitivity leaves motion.* out (it differentiated
    # motion.speed and ended in 'the model is not valid at motion.speed') and runs the rest
    from errbudget.design.sensitivity import default_params
    from errbudget.model.modelfile import load

    params = default_params(load(ship))
    assert "tuning.mistuning" in params and not any(p.startswith("motion.") for p in params)
    # (at 10 min, in the first leg's voyage as 1 h was: the parameter list is the point, and with motion.* in it
    # this is the same exit 2 at any time; the rows listed are the same as at 1 h, at a sixth of the segments
    # of every differentiated run -- 0.2 s of CPU instead of 1.5 s)
    r = run("-q", "sensitivity", ship, "--at", "10min")
    assert r.returncode == 0, r.stderr
    assert "motion." not in r.stdout and "tuning.mistuning" in r.stdout
