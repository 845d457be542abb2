"""``allocate`` judges a horizontal statistic as ``gate`` does: of the offset Gaussian N(m, C).

A deterministic source's response is a known error vector m (its mean), a random source's a covariance C.
The allocation's magnitudes, written into the model, must pass the gate with the allocated total on the limit
(to 1e-9: a source's contribution is homogeneous in its magnitude), and a deterministic source alone at its
``alone max`` puts its known error vector's length |m| on a CEP limit (the oracle: the circle around the
origin that holds a point at distance |m| has radius |m|).
"""

from __future__ import annotations

import json

import pytest

from clihelpers import run

MODEL = '''name = "offset-alloc"
mechanisation = "type1-3axis"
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
[motion]
speed = "0 m/s"
course = "0 deg"
[[sources]]
name = "gyro bias y"
acts_on = "float_torque_inertial"
axis = "y"
kind = "deterministic"
value = "{bias} deg/h"
[[sources]]
name = "gyro drift x"
acts_on = "float_torque"
axis = "x"
kind = "white"
value = "{drift} deg/sqrt(h)"
'''
REQ = "horizontal CEP50 <= 5 km @ 8 h"


def _write(tmp_path, name, bias, drift):
    """The model with the bias in deg/h and the drift in deg/sqrt(h) (allocate's display units), full precision."""
    path = tmp_path / f"{name}.toml"
    path.write_text(MODEL.format(bias=repr(bias), drift=repr(drift)))
    return path


def _gate(path, req=REQ):
    r = run("gate", path, "--require", req, "--format", "json")
    assert r.returncode in (0, 1), r.stderr
    return r.returncode, json.loads(r.stdout)["requirements"][0]["predicted_si"]


def test_the_allocation_passes_the_gate_on_the_boundary(tmp_path):
    path = _write(tmp_path, "start", 0.01, 0.003)
    r = run("allocate", path, "--require", REQ, "--format", "json")
    assert r.returncode == 0, r.stderr
    rows = {s["name"]: s for s in json.loads(r.stdout)["sources"]}
    bias, drift = rows["gyro bias y"]["allocated"], rows["gyro drift x"]["allocated"]
    # the allocated model, written and gated: on the limit to 1e-9, inside it a hair below, outside a hair above
    code, got = _gate(_write(tmp_path, "allocated", bias, drift))
    assert got == pytest.approx(5000.0, rel=1e-9)
    assert _gate(_write(tmp_path, "inside", bias * (1 - 2e-9), drift * (1 - 2e-9)))[0] == 0
    assert _gate(_write(tmp_path, "outside", bias * (1 + 2e-9), drift * (1 + 2e-9)))[0] == 1
    # each source alone at its alone max: on the limit; a deterministic one's CEP is its distance |m|
    for name, values in (("gyro bias y", (rows["gyro bias y"]["alone_max"], 0.0)),
                         ("gyro drift x", (0.0, rows["gyro drift x"]["alone_max"]))):
        code, got = _gate(_write(tmp_path, "alone", *values))
        assert got == pytest.approx(5000.0, rel=1e-9), name
    # the known offset alone: CEP50 = |m| = 2DRMS / 2 (no covariance)
    only_bias = _write(tmp_path, "bias", rows["gyro bias y"]["alone_max"], 0.0)
    assert _gate(only_bias, "horizontal 2DRMS <= 100 km @ 8 h")[1] == pytest.approx(2 * 5000.0, rel=1e-9)
