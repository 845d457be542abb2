"""Datasheet terms -> [[sources]] for type 1's equatorial gyros: the pair axis 'xy', loadable and run as written."""

import math

import numpy as np
import pytest

from modelhelpers import model_text
from errbudget.engine.budget import run_budget
from errbudget.errors import InputError
from errbudget.instruments.allan import NoiseTerms
from errbudget.instruments.datasheet import sources_from_terms
from errbudget.model.modelfile import loads

DEG = math.pi / 180.0
H = 3600.0


def _terms():
    n, b, k = 0.002 * DEG / math.sqrt(H), 0.01 * DEG / H, 0.0005 * DEG / H**1.5
    return NoiseTerms(angle_random_walk=n, angle_random_walk_sd=0.0, bias_instability=b, bias_instability_sd=0.0,
                      rate_random_walk=k, rate_random_walk_sd=0.0, rate_ramp=None, rate_ramp_sd=None,
                      tau_flat=math.sqrt(3) * n / k, adev_flat=b, tau_range=(0.1, 1e5))


def test_inertial_entries_are_the_pair_and_load_into_a_type1_model():
    entries = sources_from_terms(_terms(), acts_on="float_torque_inertial")
    assert [e["axis"] for e in entries] == ["xy", "xy", "xy"]
    rows = [{k: v for k, v in e.items() if k != "si"} for e in entries]
    model = loads(model_text("type1-3axis", rows), source="pasted.toml")
    gm = next(s for s in model.sources if s.kind == "gauss_markov")
    assert gm.correlation_time > 1371.0        # longer than the polar-frame channel takes: the pair is exact
    result = run_budget(model, [600.0, 3600.0])
    assert np.all(np.isfinite(result.total_rms)) and np.all(result.total_rms[-1] > 0)
    for e, s in zip(entries, model.sources):
        assert s.value == pytest.approx(e["si"]["value"], rel=1e-3)


def test_inertial_entries_refuse_a_single_gyro_axis():
    with pytest.raises(InputError, match=r"axis: expected 'xy' for float_torque_inertial"):
        sources_from_terms(_terms(), acts_on="float_torque_inertial", axis="x")


def test_cli_allan_inertial_writes_pair_entries(tmp_path):
    from clihelpers import run

    # analytic Allan deviation of N, B, K (IEEE Std 952): s^2 = N^2/t + (2 ln2/pi) B^2 + K^2 t/3, in deg/h
    n, b, k = 0.002 / 60.0, 0.01, 0.0005 / 60.0          # deg/h*sqrt(s), deg/h, deg/h/sqrt(s)
    tau = np.logspace(-1, 5, 61)
    adev = np.sqrt(n**2 * 3600.0 / tau + 2 * math.log(2) / math.pi * b**2 + k**2 * tau / 3600.0 / 3.0)
    path = tmp_path / "adev.csv"
    path.write_text("tau [s],adev [deg/h]\n" + "".join(f"{float(t)!r},{float(a)!r}\n" for t, a in zip(tau, adev)),
                    encoding="utf-8")
    out = run("allan", str(path), "--acts-on", "float_torque_inertial", "--format", "toml")
    assert out.returncode == 0, out.stderr
    assert out.stdout.count('axis = "xy"') == out.stdout.count("[[sources]]") >= 2
    model = loads(model_text("type1-3axis").replace("sources = []\n", "") + out.stdout, source="pasted.toml")
    assert all(s.axis == "xy" for s in model.sources)
