"""``filter`` and ``montecarlo`` on a three-leg voyage over 24 h with [[fixes]] (a model written here).

A type-2 marine INS at 48 deg N on WGS84: 8 h at 12 kn on 090, 8 h at 6 kn due north (0.014 rad of
latitude), 8 h at 12 kn on 270; north/east fixes of 100 m every 3 h; a random-constant gyro bias and
azimuth error, a deterministic initial tilt and white gyro noise. The library results the CLI prints are
checked against independent recursions in tests/test_voyage_filter.py; here: the command line's path to
them (``--at legs``, ``--design``, ``--design-omit``, ``montecarlo`` and ``montecarlo --filter``).
"""

from __future__ import annotations

import csv
import io
import json
import math

import numpy as np
import pytest

from errbudget.engine.budget import run_budget
from errbudget.engine.montecarlo import chi2_band
from errbudget.filtering.run import run_filter
from errbudget.model.modelfile import loads

from clihelpers import run

LEGS = [(8.0, 12.0, 90.0), (8.0, 6.0, 0.0), (8.0, 12.0, 270.0)]     # h, kn, deg
ENDS = [28800.0, 57600.0, 86400.0]
FIXES = [10800.0 * k for k in range(1, 9)]

FERRY = """\
name = "ferry"
mechanisation = "type2-3axis"
[earth]
model = "wgs84"
latitude = "48 deg"
""" + "".join(f'[[legs]]\nduration = "{h} h"\nspeed = "{v} kn"\ncourse = "{c} deg"\n' for h, v, c in LEGS) + """\
[[fixes]]
outputs = ["north", "east"]
sd = "100 m"
interval = "3 h"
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
value = "2 arcmin"
[[sources]]
name = "tilt x"
acts_on = "initial_tilt"
axis = "x"
kind = "deterministic"
value = "10 arcsec"
[[sources]]
name = "gyro noise z"
acts_on = "float_torque"
axis = "z"
kind = "white"
value = "0.003 deg/sqrt(h)"
"""


@pytest.fixture(scope="module")
def ferry(tmp_path_factory):
    path = tmp_path_factory.mktemp("ferry") / "ferry.toml"
    path.write_text(FERRY)
    return path


@pytest.fixture(scope="module")
def optimal(ferry):
    r = run("filter", ferry, "--at", "legs", "--format", "json")
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def test_filter_at_the_leg_ends_of_a_voyage(ferry, optimal):
    # the records: every fix before and after, and the leg ends (16 h is not a fix time; 24 h is)
    expected = sorted([(t, p) for t in FIXES for p in ("before", "after")] + [(28800.0, ""), (57600.0, "")],
                      key=lambda r: (r[0], ("", "before", "after").index(r[1])))
    assert list(zip(optimal["times_s"], optimal["phases"])) == expected
    lib = run_filter(loads(FERRY), ENDS)
    for o, output in enumerate(lib.outputs):
        assert optimal["total_rms_rad"][output] == pytest.approx(lib.total_rms[:, o].tolist(), rel=1e-12)
        assert optimal["believed_rms_rad"][output] == pytest.approx(lib.believed_rms[:, o].tolist(), rel=1e-12)
    # the optimal filter's actual error is what it believes, on the voyage too
    for output in lib.outputs:
        np.testing.assert_allclose(optimal["total_rms_rad"][output], optimal["believed_rms_rad"][output], rtol=1e-9)


def test_filter_design_file_of_the_same_voyage_and_design_omit(ferry, optimal, tmp_path):
    design = tmp_path / "onboard.toml"
    design.write_text(FERRY.replace('name = "ferry"', 'name = "onboard"'))
    r = run("filter", ferry, "--at", "legs", "--design", design, "--format", "json")
    assert r.returncode == 0, r.stderr
    same = json.loads(r.stdout)
    for output in ("north", "east", "azimuth"):
        np.testing.assert_allclose(same["total_rms_rad"][output], optimal["total_rms_rad"][output], rtol=1e-12)
    r = run("filter", ferry, "--at", "legs", "--design-omit", "gyro bias x", "--format", "json")
    assert r.returncode == 0, r.stderr
    omitting = json.loads(r.stdout)
    assert omitting["times_s"] == optimal["times_s"]
    for output in ("north", "east", "azimuth"):
        worse = np.array(omitting["total_rms_rad"][output])
        best = np.array(optimal["total_rms_rad"][output])
        assert np.all(worse >= best * (1 - 1e-9))          # the optimal filter is the best linear estimator
    assert not np.allclose(omitting["total_rms_rad"]["north"], optimal["total_rms_rad"]["north"], rtol=1e-3)


def test_filter_with_a_fix_at_each_leg_change_and_a_csv(ferry):
    r = run("filter", ferry, "--fix", "north,east 50 m every 8 h", "--at", "legs", "--format", "csv")
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader(io.StringIO(r.stdout)))
    assert sorted({float(row["time [s]"]) for row in rows}) == ENDS
    assert {row["phase"] for row in rows} == {"before", "after"}


def test_montecarlo_on_the_voyage_checks_the_voyage_budget(ferry):
    r = run("montecarlo", ferry, "-n", "300", "--seed", "4", "--at", "legs", "--format", "json", "--workers", "1")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["times_s"] == ENDS
    budget = run_budget(loads(FERRY), ENDS)
    rows = {row["name"]: row for row in doc["sources"]}
    for c in budget.contributions:
        for o, output in enumerate(budget.outputs):
            assert rows[c.name]["predicted_rms_rad"][output] == pytest.approx(c.rms[:, o].tolist(), rel=1e-12)


def test_montecarlo_filter_on_the_voyage(ferry):
    r = run("montecarlo", ferry, "--filter", "-n", "400", "--seed", "2", "--at", "legs", "--format", "json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    lib = run_filter(loads(FERRY), ENDS)
    for o, output in enumerate(lib.outputs):
        assert doc["predicted_rms_rad"][output] == pytest.approx(lib.total_rms[:, o].tolist(), rel=1e-12)
    # inside the chi-square band of 400 runs at 1e-9 per comparison (tests/test_voyage_montecarlo.py argues it)
    low, high = chi2_band(lib.total_rms**2, 400, 1 - 1e-9)
    sample = np.array([doc["sample_rms_rad"][o] for o in lib.outputs]).T
    assert np.all(sample**2 >= low) and np.all(sample**2 <= high)
    assert math.isfinite(float(sample.max()))
