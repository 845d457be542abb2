"""Window requirements on the filtered error of a voyage: ``gate --filter`` with ``OUTPUT <= L over T0..T1``
on ``[[legs]]`` (errbudget.filtering.window on the stages of errbudget.filtering.stages).

Oracle: the independent per-segment recursion of tests/filter_oracle.py (``voyage_filter_records``: the
whole plant of each segment, Van Loan's Φ and Q_d, the design's Riccati recursion in Joseph form, the
actual error of [x, x̂] through the ΔV × φ jumps), evaluated on every second of the window (the dense
maximum) and at the reported time itself and a millisecond either side (the refined value).
"""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import filter_oracle as oracle
from clihelpers import run
from errbudget.filtering.window import filter_window_peak, filter_window_peaks
from errbudget.model.fixes import parse_fix
from errbudget.model.modelfile import loads
from errbudget.model.requirements import parse_requirement
from errbudget.plant.voyage import voyage_pieces, voyage_tilt_states

LEG_CHANGES = (3600.0, 7200.0)
VOYAGE = """\
name = "launch"
mechanisation = "type2-3axis"
[earth]
latitude = "50 deg"
[[legs]]
duration = "1 h"
speed = "10 m/s"
course = "60 deg"
[[legs]]
duration = "1 h"
speed = "8 m/s"
course = "180 deg"
[[legs]]
duration = "1 h"
speed = "10 m/s"
course = "300 deg"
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


@pytest.fixture(scope="module")
def launch():
    return loads(VOYAGE, source="launch.toml")


def _oracle(model, fix_text, output, times):
    """The oracle's actual RMS of ``output`` (rad) at ``times``: (times, values), a fix time or segment end
    twice (before, after)."""
    fix = parse_fix(fix_text)
    until = float(times[-1])
    pieces = voyage_pieces(model, until)
    tilt_x0 = voyage_tilt_states(model, pieces[0].plant)
    rows = [pieces[0].plant.outputs.index(o) for o in fix.outputs]
    r_var = (fix.sd / model.earth.radius) ** 2                     # metres on the sphere: sd / r rad
    o = pieces[0].plant.outputs.index(output)
    recs = oracle.voyage_filter_records(pieces, list(model.sources), list(model.sources), tilt_x0,
                                        fix.times(until).tolist(), rows, r_var, list(times))
    return np.array([t for t, _ in recs]), np.array([math.sqrt(max(c[o, o], 0.0)) for _, c in recs])


@pytest.mark.parametrize("fix_text, t0, t1, where", [
    # fixes every 25 min: the heading error peaks 33 s after the first leg change, between two seconds
    ("north,east 100 m every 25 min", 3001, 4400, "hump"),
    # fixes every 50 min: the largest value is at the leg change itself (a segment end)
    ("north,east 100 m every 50 min", 3001, 4500, "leg change"),
])
def test_the_filtered_window_maximum_on_a_voyage_is_the_independent_recursions(launch, fix_text, t0, t1, where):
    got = filter_window_peaks(launch, "azimuth", float(t0), float(t1), fixes=[parse_fix(fix_text)]).total
    _, dense = _oracle(launch, fix_text, "azimuth", np.arange(t0, t1 + 1.0))
    assert got.value >= dense.max() * (1 - 1e-12)                          # never below the 1-s maximum
    at, there = _oracle(launch, fix_text, "azimuth", [got.time])
    assert got.value == pytest.approx(there.max(), rel=1e-9)               # a true value of the error, at its time
    if where == "hump":
        assert 3600.0 < got.time < 3700.0 and got.time != round(got.time)  # refined within a segment
        assert got.value > dense.max() * (1 + 1e-10)                       # above every second's value
        _, near = _oracle(launch, fix_text, "azimuth", [got.time - 1e-3, got.time, got.time + 1e-3])
        assert near.max() <= got.value * (1 + 1e-12)                       # and a maximum there
    else:
        assert got.time == LEG_CHANGES[0]


def test_filter_window_peak_on_a_voyage_in_the_requirements_unit(launch):
    fix = parse_fix("north,east 100 m every 25 min")
    req = parse_requirement("azimuth <= 2 arcmin over 3001..4400 s, 3 sigma")
    got = filter_window_peak(launch, req, fixes=[fix])
    total = filter_window_peaks(launch, "azimuth", 3001.0, 4400.0, fixes=[fix]).total
    assert got.time == total.time and got.value == pytest.approx(3.0 * total.value, rel=1e-15)


# ----------------------------------------------------------------------------- the CLI

@pytest.fixture(scope="module")
def voyage_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("voyage") / "launch.toml"
    path.write_text(VOYAGE + '[[fixes]]\noutputs = ["north", "east"]\nsd = "100 m"\ninterval = "25 min"\n')
    return path


def test_gate_filter_window_on_a_voyage_passes_and_fails_on_the_oracles_value(launch, voyage_file, tmp_path):
    _, there = _oracle(launch, "north,east 100 m every 25 min", "azimuth",
                       np.arange(3001.0, 4401.0))
    peak_arcmin = math.degrees(float(there.max())) * 60.0               # the 1-s maximum, in arcmin
    junit = tmp_path / "gate.xml"
    r = run("gate", voyage_file, "--filter", "--require", f"azimuth <= {peak_arcmin * 1.001!r} arcmin over 3001..4400 s",
            "--require", f"azimuth <= {peak_arcmin!r} arcmin over 3001..4400 s", "--format", "json", "--junit", junit)
    assert r.returncode == 1, r.stderr
    doc = json.loads(r.stdout)
    above, on = doc["requirements"]
    assert "actual error of the onboard filter" in doc["models"][0]["basis"]
    assert above["holds"] and not on["holds"]          # the refined maximum is above every second's value
    assert 3600.0 < on["time_of_max_s"] < 3700.0
    _, exact = _oracle(launch, "north,east 100 m every 25 min", "azimuth", [on["time_of_max_s"]])
    assert on["predicted_si"] == pytest.approx(float(exact.max()), rel=1e-9)
    cases = ET.parse(junit).getroot().findall(".//testcase")
    assert [c.find("failure") is None for c in cases] == [True, False]
    ok = run("gate", voyage_file, "--filter", "--require", f"azimuth <= {peak_arcmin * 1.001!r} arcmin over 3001..4400 s")
    assert ok.returncode == 0 and ok.stdout.startswith("PASS"), ok.stderr
