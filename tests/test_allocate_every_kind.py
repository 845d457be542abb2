"""``allocate`` on every source kind and channel, single and three axis, lags 0 to 100 ms: exit 0, and the
allocation meets the requirement when an independent ``budget`` run (its own CliRunner call on a model
file with the allocated magnitudes written in) checks it.

The single-axis g-sensitive drift's row is k V, V the velocity step it rides on (bilinear): its
``alone max`` holds with the step as the model has it, and the joint allocation holds with the allocated
step. Before, the allocation took the g-drift row as linear in k alone and the tool's own check ended in
exit 3; and a white drift beside a differentiator lag of 1-3 ms failed the check by 7e-6 (the
discretisation's stiffness, docs/numerics).
"""

from __future__ import annotations

import json

import pytest

from clihelpers import run

LAGS = ("0 s", "1 ms", "10 ms", "100 ms")
LAGS_3AXIS = LAGS
RTOL = 1e-6

SINGLE = {
    "type1": [
        ("velocity step", "velocity_step", "deterministic", "400 m/s", None),
        ("g drift", "gyro_g_drift", "random_constant", "0.01 deg/h/g0", None),
        ("gyro white", "float_torque", "white", "0.001 deg/sqrt(h)", None),
        ("gyro walk", "float_torque", "random_walk", "0.0001 deg/h/sqrt(h)", None),
        ("gyro bias", "float_torque", "random_constant", "0.01 deg/h", None),
        ("pendulum gm", "pendulum_torque", "gauss_markov", "10 dyn*cm", "600 s"),
        ("gimbal", "gimbal_torque", "random_constant", "10 dyn*cm", None),
        ("resolver", "resolver", "random_constant", "1 arcsec", None),
        ("tilt", "initial_tilt", "random_constant", "10 arcsec", None),
    ],
    "type2": [
        ("velocity step", "velocity_step", "deterministic", "400 m/s", None),
        ("g drift", "gyro_g_drift", "random_constant", "0.01 deg/h/g0", None),
        ("g drift known", "gyro_g_drift", "deterministic", "0.005 deg/h/g0", None),
        ("gyro white", "float_torque", "white", "0.001 deg/sqrt(h)", None),
        ("gyro walk", "float_torque", "random_walk", "0.0001 deg/h/sqrt(h)", None),
        ("gyro bias", "float_torque", "deterministic", "0.01 deg/h", None),
        ("pendulum gm", "pendulum_torque", "gauss_markov", "10 dyn*cm", "600 s"),
        ("tilt", "initial_tilt", "random_constant", "10 arcsec", None),
    ],
}
THREE = [
    ("g drift x", "gyro_g_drift", "random_constant", "0.01 deg/h/g0", "x"),
    ("gyro white y", "float_torque", "white", "0.001 deg/sqrt(h)", "y"),
    ("gyro walk z", "float_torque", "random_walk", "0.0001 deg/h/sqrt(h)", "z"),
    ("gyro bias x", "float_torque", "random_constant", "0.01 deg/h", "x"),
    ("gyro gm z", "float_torque", "gauss_markov", "0.005 deg/h", "z"),
    ("pendulum x", "pendulum_torque", "deterministic", "50 dyn*cm", "x"),
    ("tilt y", "initial_tilt", "random_constant", "10 arcsec", "y"),
]


TYPE1_ONLY = [
    ("g drift z", "gyro_g_drift", "random_constant", "0.01 deg/h/g0", "z"),
    ("g drift equatorial", "gyro_g_drift", "deterministic", "0.01 deg/h/g0", "y"),
    ("inertial bias x", "float_torque_inertial", "random_constant", "0.01 deg/h", "x"),
    ("equatorial pair", "float_torque_inertial", "white", "0.001 deg/sqrt(h)", "xy"),
    ("gimbal z", "gimbal_torque", "random_constant", "100 dyn*cm", "z"),
]


def _model(mechanisation: str, lag: str, sources, values=None) -> str:
    values = values or {}
    lines = ['name = "alloc"', f'mechanisation = "{mechanisation}"',
             "[earth]", 'radius = "6.4e6 m"', 'gravity = "9.8 m/s^2"', 'latitude = "45 deg"',
             "[pendulum]", 'unbalance = "0.2 kg*m"', 'moment_of_inertia = "1e-2 kg*m^2"',
             "[tuning]", "mistuning = 1e-3", f'lag = "{lag}"', "[gyro]", 'coupling = "iii"']
    if mechanisation.endswith("3axis"):
        lines += ["[motion]", 'speed = "10 m/s"', 'course = "30 deg"']
    for name, acts_on, kind, value, extra in sources:
        lines += ["[[sources]]", f'name = "{name}"', f'acts_on = "{acts_on}"', f'kind = "{kind}"',
                  f'value = "{values.get(name, value)}"']
        if kind == "gauss_markov":
            lines.append(f'correlation_time = "{extra if not mechanisation.endswith("3axis") else "600 s"}"')
        if mechanisation.endswith("3axis"):
            lines.append(f'axis = "{extra}"')
    return "\n".join(lines) + "\n"


def _budget(path, output: str, time: str):
    """k = 1: the total and every row at ``time`` from an independent ``budget`` run, rad."""
    r = run("budget", path, "--at", time, "--format", "json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    rows = {s["name"]: s["rms_rad"][output][0] for s in doc["sources"]}
    return doc["total_rms_rad"][output][0], rows


CASES = [("type1", "0 s", SINGLE["type1"])] + [("type2", lag, SINGLE["type2"]) for lag in LAGS] + \
        [("type2-3axis", lag, THREE) for lag in LAGS_3AXIS] + \
        [("type1-3axis", lag, [s for s in THREE if s[0] != "g drift x"] + TYPE1_ONLY) for lag in ("0 s", "1 ms")]


@pytest.mark.parametrize("mechanisation, lag, sources", CASES,
                         ids=[f"{m}-{lag.replace(' ', '')}" for m, lag, _ in CASES])
def test_allocation_meets_the_requirement_in_an_independent_budget(tmp_path, mechanisation, lag, sources):
    if mechanisation == "type1-3axis":   # inertially fixed equatorial gyros take constants on their own channel
        sources = [s for s in sources if not (s[1] == "float_torque" and s[4] in ("x", "y") and s[2] != "white")]
    output = "north" if mechanisation.endswith("3axis") else "nav_error"
    # (type 1's gimbal torque alone may reach 1e7 dyn cm, the model file's linear range, at 0.5 nmi)
    require, time = f"{output} <= {0.1 if mechanisation == 'type1-3axis' else 0.5} nmi @ 1 h", "1h"
    path = tmp_path / "m.toml"
    path.write_text(_model(mechanisation, lag, sources))
    r = run("allocate", path, "--require", require, "--format", "json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    limit = doc["limit_rad"]
    rows = {s["name"]: s for s in doc["sources"]}
    # the joint allocation, written into a model file, meets the limit with equality
    joint = {n: f"{s['allocated']!r} {s['unit']}" for n, s in rows.items() if s["allocated"] is not None}
    joint_path = tmp_path / "joint.toml"
    joint_path.write_text(_model(mechanisation, lag, sources, joint))
    total, _ = _budget(joint_path, output, time)
    assert total == pytest.approx(limit, rel=RTOL)
    # each alone max: its own row meets the limit with equality, the others as the model has them. A budget
    # row is its own source's alone, but for the single-axis g-drift's k V, which rides on the velocity step's
    # value: so one budget run with every alone max but the steps' (the steps as the model has them), and one
    # with the steps' (the rows are those of one run per source to the last bit: checked on every case)
    alone = {name: f"{s['alone_max']!r} {s['unit']}" for name, s in rows.items() if s["alone_max"] is not None}
    acts_on = {name: a for name, a, *_ in sources}
    steps = [name for name in alone if acts_on[name] == "velocity_step"]
    for group in ([name for name in alone if name not in steps], steps):
        if not group:
            continue
        one = tmp_path / "alone.toml"
        one.write_text(_model(mechanisation, lag, sources, {name: alone[name] for name in group}))
        _, got = _budget(one, output, time)
        for name in group:
            assert got[name] == pytest.approx(limit, rel=RTOL), name


def test_g_drift_allocation_by_hand():
    """Type 2, single axis, a step v and a g-drift k alone: rows c_v = s_v v and c_k = s_k k v (bilinear).
    Equal shares of (L/k)^2: v = L / (sqrt 2 s_v), then k = L / (sqrt 2 s_k v) -- the g-drift's allocation
    at the allocated step, written out here from two budget rows at unit magnitudes."""
    import math
    import tempfile
    from pathlib import Path

    src = [("velocity step", "velocity_step", "deterministic", "1 m/s", None),
           ("g drift", "gyro_g_drift", "random_constant", "1 deg/h/g0", None)]
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "m.toml"
        path.write_text(_model("type2", "0 s", src))
        _, rows = _budget(path, "nav_error", "1h")
        s_v, s_kv = rows["velocity step"], rows["g drift"]          # per m/s; per (deg/h/g0 * m/s)
        limit = 1852.0 / 6.4e6
        v = limit / math.sqrt(2) / s_v
        k = limit / math.sqrt(2) / (s_kv * v)
        r = run("allocate", path, "--require", "nav_error <= 1 nmi @ 1 h", "--format", "json")
        assert r.returncode == 0, r.stderr
        got = {s["name"]: s for s in json.loads(r.stdout)["sources"]}
        assert got["velocity step"]["allocated"] == pytest.approx(v, rel=1e-9)
        assert got["g drift"]["allocated"] == pytest.approx(k, rel=1e-9)
        assert got["g drift"]["alone_max"] == pytest.approx(limit / s_kv, rel=1e-9)   # at the model's 1 m/s


def test_param_lag_on_a_three_axis_model_stays_in_its_range(tmp_path):
    """``--param tuning.lag`` from a lag of 0 searched from 1e-9 s, where the lag pole 1/(gamma T) is at 1e17
    rad/s and no discretisation is exact: the process noise came out indefinite, exit 3. The search stays in
    the key's range (0 or 1 ms .. 100 s); an independent budget at the reported maximum meets the limit."""
    sources = [s for s in THREE if s[2] != "gauss_markov"]
    path = tmp_path / "m.toml"
    path.write_text(_model("type2-3axis", "0 s", sources))
    r = run("allocate", path, "--require", "north <= 1 nmi @ 1 h", "--param", "tuning.lag", "--format", "json")
    assert r.returncode == 0, r.stderr
    (param,) = json.loads(r.stdout)["params"]
    assert 1e-3 <= param["max"] <= 100.0 and param["limited_by"] in ("requirement", "validity")
    at_max = tmp_path / "lag.toml"
    at_max.write_text(_model("type2-3axis", f"{param['max']!r} s", sources))
    total, _ = _budget(at_max, "north", "1h")
    assert total <= 1852.0 / 6.4e6 * (1 + RTOL)
