"""``errbudget allan``: CSV records in, IEEE Std 952 terms and model-file sources out.

The oracle is the analytic Allan variance written here,
σ²(τ) = N²/τ + (2 ln2/π) B² + K² τ/3, tabulated in datasheet units (deg/h);
the raw-sample path is a seeded white-plus-random-walk record whose terms are known.
"""

from __future__ import annotations

import json
import math
import tomllib

import numpy as np
import pytest
from click.testing import CliRunner

from errbudget.cli import cli
from errbudget.model.modelfile import loads, shipped_models

DEG_H = math.pi / 180 / 3600          # 1 deg/h in rad/s
N = 0.002 * math.pi / 180 / 60        # 0.002 deg/sqrt(h) in rad/sqrt(s)
B = 0.01 * DEG_H                      # 0.01 deg/h
K = 0.05 * DEG_H / 60                 # 0.05 deg/h/sqrt(h) in rad/s/sqrt(s)


def analytic_csv(path, *, unit="deg/h", scale=1 / DEG_H):
    tau = np.geomspace(0.1, 2e4, 40)
    var = N**2 / tau + 2 * math.log(2) / math.pi * B**2 + K**2 * tau / 3
    rows = "".join(f"{float(t)!r},{math.sqrt(v) * scale!r}\n" for t, v in zip(tau, var))
    path.write_text(f"tau [s],adev [{unit}]\n" + rows)
    return path


def invoke(*args):
    return CliRunner().invoke(cli, list(args))


def test_json_recovers_the_terms_of_an_analytic_curve(tmp_path):
    res = invoke("allan", str(analytic_csv(tmp_path / "a.csv")), "--format", "json")
    assert res.exit_code == 0, res.stderr
    terms = json.loads(res.stdout)["terms"]
    assert terms["angle_random_walk"]["value"] == pytest.approx(N, rel=0.05)
    assert terms["bias_instability"]["value"] == pytest.approx(B, rel=0.10)
    assert terms["rate_random_walk"]["value"] == pytest.approx(K, rel=0.05)
    assert terms["angle_random_walk"]["unit"] == "rad/s**0.5"


def test_header_unit_is_honoured(tmp_path):
    # the same curve in rad/s and in deg/h gives the same SI terms
    a = json.loads(invoke("allan", str(analytic_csv(tmp_path / "a.csv")), "--format", "json").stdout)["terms"]
    b = json.loads(invoke("allan", str(analytic_csv(tmp_path / "b.csv", unit="rad/s", scale=1.0)),
                          "--format", "json").stdout)["terms"]
    for key in a:
        assert b[key]["value"] == pytest.approx(a[key]["value"], rel=1e-9, abs=1e-30)


def test_toml_is_ready_to_paste_into_a_model_file(tmp_path):
    res = invoke("allan", str(analytic_csv(tmp_path / "a.csv")), "--format", "toml", "--name", "imu gyro")
    assert res.exit_code == 0, res.stderr
    kinds = [s["kind"] for s in tomllib.loads(res.stdout)["sources"]]
    assert kinds == ["white", "gauss_markov", "random_walk"]
    base = shipped_models()["type1-paper"].read_text()
    model = loads(base + "\n" + res.stdout, source="pasted.toml")
    white = next(s for s in model.sources if s.name == "imu gyro angle random walk")
    assert white.value == pytest.approx(N, rel=0.05)


def test_raw_samples_with_sample_rate_or_time_column(tmp_path):
    rng = np.random.default_rng(np.random.SeedSequence(952))
    fs, n = 10.0, 2**15          # 55 min of samples: the estimate is within 0.6 % of N (5 % allowed)
    rate = rng.normal(0.0, N * math.sqrt(fs), n)           # white rate: per-sample SD N sqrt(fs)
    (tmp_path / "r.csv").write_text("rate [rad/s]\n" + "".join(f"{float(r)!r}\n" for r in rate))
    res = invoke("allan", str(tmp_path / "r.csv"), "--sample-rate", "10", "--format", "json")
    assert res.exit_code == 0, res.stderr
    got = json.loads(res.stdout)["terms"]["angle_random_walk"]["value"]
    assert got == pytest.approx(N, rel=0.05)
    t = np.arange(n) / fs
    (tmp_path / "t.csv").write_text("time [s],rate [rad/s]\n" + "".join(f"{float(a)!r},{float(r)!r}\n"
                                                                        for a, r in zip(t, rate)))
    res2 = invoke("allan", str(tmp_path / "t.csv"), "--format", "json")
    assert res2.exit_code == 0, res2.stderr
    assert json.loads(res2.stdout)["terms"]["angle_random_walk"]["value"] == pytest.approx(got, rel=1e-12)


def test_markdown_and_plot(tmp_path):
    png = tmp_path / "adev.png"
    res = invoke("allan", str(analytic_csv(tmp_path / "a.csv")), "--plot", str(png), "-o", str(tmp_path / "a.md"))
    assert res.exit_code == 0, res.stderr
    text = (tmp_path / "a.md").read_text()
    assert "| angle random walk |" in text and "deg/sqrt(h)" in text and "```toml" in text
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("content, args, field", [
    ("tau [s],adev\n1,2\n2,3\n4,5\n", (), "adev"),                       # no unit
    ("tau [s],adev [m]\n1,2\n2,3\n4,5\n", (), "adev"),                   # not a rate
    ("tau [s],adev [Hz]\n1,2\n2,3\n4,5\n", (), "adev"),                  # Hz is not an angular rate
    ("tau [s],adev [deg/h]\n1,x\n2,3\n4,5\n", (), "adev"),               # not a number
    ("tau [s],adev [deg/h]\n1,nan\n2,3\n4,5\n", (), "adev"),             # not finite
    ("rate [deg/h]\n1\n2\n3\n", (), "sample_rate"),                      # raw samples need a rate
    ("rate [deg/h]\n1\n2\n3\n", ("--sample-rate", "-1"), "sample_rate"),
    ("time [s],rate [deg/h]\n0,1\n1,2\n3,3\n", (), "time"),              # uneven samples
    ("foo [s],bar [deg/h]\n1,2\n", (), None),                            # neither shape
])
def test_bad_records_exit_2_with_one_line(tmp_path, content, args, field):
    path = tmp_path / "bad.csv"
    path.write_text(content)
    out = tmp_path / "out.md"
    out.write_text("old")
    res = invoke("allan", str(path), *args, "-o", str(out))
    assert res.exit_code == 2, res.output
    assert res.stderr.count("\n") == 1 and str(path) in res.stderr
    if field:
        assert f": {field}: " in res.stderr
    assert out.read_text() == "old"


def test_missing_file_exits_2(tmp_path):
    res = invoke("allan", str(tmp_path / "nope.csv"))
    assert res.exit_code == 2 and "nope.csv" in res.stderr


@pytest.mark.parametrize("name, axis", [("type1-3axis", "z"), ("type2-3axis", "x"), ("type2-3axis", "y")])
def test_toml_with_axis_is_ready_to_paste_into_a_three_axis_model(tmp_path, name, axis):
    """Without --axis the three-axis loader refuses the entries ('axis: missing key'); with it they load.
    (Type 1's equatorial gyros x, y are fixed in inertial space: a random walk there is refused by the
    model's own rule, so they are tried on type 2.)"""
    csv = str(analytic_csv(tmp_path / "a.csv"))
    base = shipped_models()[name].read_text()
    bare = invoke("allan", csv, "--format", "toml", "--name", "imu")
    with pytest.raises(Exception, match="axis"):
        loads(base + "\n" + bare.stdout, source="pasted.toml")
    res = invoke("allan", csv, "--format", "toml", "--name", f"imu {axis}", "--axis", axis)
    assert res.exit_code == 0, res.stderr
    assert {s["axis"] for s in tomllib.loads(res.stdout)["sources"]} == {axis}
    model = loads(base + "\n" + res.stdout, source="pasted.toml")
    white = next(s for s in model.sources if s.name == f"imu {axis} angle random walk")
    assert white.value == pytest.approx(N, rel=0.05) and white.axis == axis


def test_axis_is_refused_when_not_an_axis(tmp_path):
    res = invoke("allan", str(analytic_csv(tmp_path / "a.csv")), "--axis", "w")
    assert res.exit_code == 2
