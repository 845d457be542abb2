"""Allocation on the filtered error: the closed loop is linear in each truth source (design fixed), and the
allocated magnitudes, put back into the model, give a filter result meeting the requirement with equality."""

from __future__ import annotations

import json
import math
import pathlib
from dataclasses import replace

import numpy as np
import pytest

from clihelpers import run
from errbudget.design.allocate import allocate
from errbudget.design.filtered_allocation import filter_prediction
from errbudget.model.fixes import parse_fix
from errbudget.filtering.run import run_filter
from errbudget.model.requirements import parse_requirement
from filter_oracle import FIX, SOURCES
from modelhelpers import make, model_text

ROOT = pathlib.Path(__file__).resolve().parents[1]

REQ = "nav_error <= 0.3 nmi @ 2 h"     # 2 h is a fix time: checked just before the fix


def _with_fixes(model, text=FIX):
    return replace(model, extra={**model.extra, "fixes": (parse_fix(text),)})


def _values(model, values):
    return model.with_sources(replace(s, value=values[s.name]) if s.name in values else s for s in model.sources)


def _actual(truth, design, req, omit=()):
    """k times the actual RMS at the requirement time, just before a fix there (the first record at t)."""
    r = run_filter(truth, [req.time], design=design, omit=omit)
    k = list(r.times).index(req.time)
    return req.sigma * float(r.total_rms[k, r.output_index(req.output)])


@pytest.fixture(scope="module")
def model():
    return _with_fixes(make("type1", SOURCES))


@pytest.mark.parametrize("omit", [(), ("gyro unbalance",)], ids=["optimal", "suboptimal"])
def test_rows_scale_with_their_source_when_the_design_stays(model, omit):
    """Truth magnitudes scaled by a_i, the design as given: row i is a_i times what it was, every row's
    square adds up to the total's, and the fix-noise row does not change."""
    times = [600.0, 3000.0, 7200.0]
    base = run_filter(model, times, design=model, omit=omit)
    scale = {"gyro unbalance": 3.0, "gyro random drift": 0.25, "resolver error": 7.0}
    scaled = _values(model, {s.name: s.value * scale[s.name] for s in model.sources})
    got = run_filter(scaled, times, design=model, omit=omit)
    for row in base.contributions:
        a = scale.get(row.name, 1.0)
        np.testing.assert_allclose(got.contribution(row.name).rms, a * row.rms, rtol=1e-9, atol=1e-18)
    rss = np.sqrt(sum(c.rms**2 for c in got.contributions))
    np.testing.assert_allclose(rss, got.total_rms, rtol=1e-9)
    # the design follows the truth only when asked: then the gains change, and the rows do not scale
    follow = run_filter(scaled, times, omit=omit)
    assert not np.allclose(follow.contribution("gyro unbalance").rms, got.contribution("gyro unbalance").rms,
                           rtol=1e-6)


@pytest.mark.parametrize("omit", [(), ("resolver error",)], ids=["optimal", "suboptimal"])
@pytest.mark.parametrize("sigma", [1.0, 2.0])
def test_alone_and_allocated_put_back_meet_the_requirement_with_equality(model, omit, sigma):
    req = parse_requirement(REQ + (f", {sigma:g} sigma" if sigma != 1 else ""))
    a = allocate(model, req, predict=filter_prediction(model, omit=omit))
    limit = req.limit_rad(model.earth.radius)
    assert a.limit == pytest.approx(limit, rel=1e-12)
    assert a.floor > 0
    for s in a.sources:       # each alone (every other source at zero), the fix noise as always
        assert math.isfinite(s.alone_max)
        alone = _values(model, {t.name: (s.alone_max if t.name == s.name else 0.0) for t in model.sources})
        assert _actual(alone, model, req, omit) == pytest.approx(limit, rel=1e-6, abs=0)
    together = _values(model, {s.name: s.allocated for s in a.sources})
    assert _actual(together, model, req, omit) == pytest.approx(limit, rel=1e-6, abs=0)
    assert a.predicted == pytest.approx(_actual(model, model, req, omit), rel=1e-12)


def test_fix_sd_and_interval_parameters(model, tmp_path):
    """``allocate --param fixes.interval --param fixes.sd``: the largest fix noise and interval, each checked by
    filter runs of its own. Through the command line (its CSV rows, in the order asked, at full precision),
    which calls :func:`allocate` with ``params``; an allocation of two filter parameters costs seconds, so it
    is computed once."""
    r = run("allocate", _file(tmp_path), "--require", REQ, "--fix", FIX, "--param", "fixes.interval",
            "--param", "fixes.sd", "--format", "csv")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    header = lines[0].split(",")
    rows = [dict(zip(header, line.split(","))) for line in lines[1:] if line.startswith("param,")]
    assert [row["name"] for row in rows] == ["fixes.interval", "fixes.sd"]
    assert [row["unit"] for row in rows] == ["s", "m"]
    interval, sd = (float(row["alone_max"]) for row in rows)
    assert all(row["limited_by"] == "requirement" for row in rows)
    req = parse_requirement(REQ)
    limit = req.limit_rad(model.earth.radius)
    fix = parse_fix(FIX)
    trial = _with_fixes(model, FIX)
    trial = replace(trial, extra={**trial.extra, "fixes": (replace(fix, sd=sd),)})
    assert _actual(trial, model, req) == pytest.approx(limit, rel=1e-6, abs=0)
    # the interval: the sawtooth's peak over (0, 2 h], on a grid of its own, reaches the limit and no more
    def peak(dt):
        f = replace(fix, interval=dt, start=dt)
        times = np.union1d(np.linspace(1.0, req.time, 2001), dt * np.arange(1, int(req.time // dt) + 1))
        r = run_filter(model, times[times <= req.time], fixes=[f], design=model)
        return float(np.max(r.total_rms[:, r.output_index("nav_error")]))
    at_interval = peak(interval)
    assert at_interval == pytest.approx(limit, rel=2e-3)
    assert at_interval <= limit * (1 + 1e-6) < peak(1.05 * interval)


def _file(tmp_path, extra=""):
    path = tmp_path / "m.toml"
    path.write_text(model_text("type1", SOURCES) + extra)
    return str(path)


FIXES = '[[fixes]]\noutputs = ["nav_error"]\nsd = "100 m"\ninterval = "30 min"\n'


def test_cli_filter_switch_uses_the_model_fixes_and_equals_fix(tmp_path):
    switch = run("allocate", _file(tmp_path, FIXES), "--require", REQ, "--filter", "--format", "json")
    assert switch.returncode == 0, switch.stderr
    given = run("allocate", _file(tmp_path), "--require", REQ, "--fix", FIX, "--format", "json")
    assert given.returncode == 0, given.stderr
    a, b = json.loads(switch.stdout), json.loads(given.stdout)
    assert a["sources"] == b["sources"] and a["floor_rad"] == b["floor_rad"] > 0
    assert "onboard filter (design = truth" in a["basis"]
    assert a["predicted_allocated_rad"] == pytest.approx(a["limit_rad"], rel=1e-6)
    free = json.loads(run("allocate", _file(tmp_path), "--require", REQ, "--format", "json").stdout)
    assert "basis" not in free and free["sources"][0]["alone_max"] < a["sources"][0]["alone_max"]


def test_cli_design_omit_and_design_file(tmp_path):
    omit = run("allocate", _file(tmp_path), "--require", REQ, "--fix", FIX, "--design-omit", "resolver error",
               "--format", "json")
    assert omit.returncode == 0, omit.stderr
    assert "without resolver error" in json.loads(omit.stdout)["basis"]
    design = tmp_path / "design.toml"
    design.write_text(model_text("type1", SOURCES[:2]))
    r = run("allocate", _file(tmp_path), "--require", REQ, "--fix", FIX, "--design", str(design))
    assert r.returncode == 0, r.stderr
    assert "design model" in r.stdout and "running the filter again" in r.stdout
    assert "The fix noise," in r.stdout


@pytest.mark.parametrize("args, message", [
    (("--require", REQ, "--param", "fixes.interval"), "has no [[fixes]]"),
    (("--require", "nav_error <= 1 m @ 2 h", "--fix", FIX), "already reaches the limit"),
])
def test_cli_errors_exit_2(tmp_path, args, message):
    r = run("allocate", _file(tmp_path), *args)
    assert r.returncode == 2 and r.stdout == ""
    assert message in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_cli_filter_without_fixes_is_a_usage_error(tmp_path):
    r = run("allocate", _file(tmp_path), "--require", REQ, "--filter")
    assert r.returncode == 2 and r.stdout == "" and "no fixes" in r.stderr


def test_cli_window_for_a_fix_interval_names_the_model_file_entry(tmp_path):
    # one of the model file's [[requirements]] refused before any work: the message names the file and the entry
    # (a horizontal CEP is allocated on the filtered error now: tests/test_filter_allocate_cep.py)
    path = ROOT / "models" / "type1-3axis.toml"
    text = path.read_text() + '\n[[requirements]]\noutput = "north"\nlimit = "1 nmi"\nover = "0..1 h"\n'
    (tmp_path / "h.toml").write_text(text)
    r = run("allocate", tmp_path / "h.toml", "--fix", "north,east 50 m every 1 h", "--param", "fixes.0.interval",
            "-o", tmp_path / "a.csv")
    n = text.count("[[requirements]]") - 1
    assert r.returncode == 2 and r.stderr.startswith(f"errbudget: {tmp_path / 'h.toml'}: requirements[{n}]: "), r.stderr
    assert "for fixes.interval" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "a.csv").exists()


def test_cli_fix_parameter_without_the_filter_exit_2(tmp_path):
    r = run("allocate", _file(tmp_path, FIXES), "--require", REQ, "--param", "fixes.sd")
    assert r.returncode == 2 and "needs the filtered error" in r.stderr


def test_a_truth_parameter_with_the_design_as_given():
    """tuning.mistuning moves the truth's loop; the onboard filter keeps the design's: its plant differs."""
    from errbudget.model.keys import resolve_key, with_value

    model = _with_fixes(make("type1", SOURCES, tuning={"mistuning": 0.01}))
    req = parse_requirement(REQ)
    a = allocate(model, req, predict=filter_prediction(model), params=["tuning.mistuning"])
    (p,) = a.params
    assert p.limited_by == "requirement" and p.max > model.tuning.mistuning
    truth = with_value(model, resolve_key(model, "tuning.mistuning"), p.max)
    assert _actual(truth, model, req) == pytest.approx(req.limit_rad(model.earth.radius), rel=1e-6, abs=0)


def test_no_fix_needed_before_the_requirement_time_is_unbounded(model):
    req = parse_requirement("nav_error <= 20 nmi @ 2 h")
    (p,) = allocate(model, req, predict=filter_prediction(model), params=["fixes.interval"]).params
    assert p.limited_by == "unbounded" and p.max == math.inf


def test_cli_several_requirements_with_the_filter(tmp_path):
    r = run("allocate", _file(tmp_path), "--require", REQ, "--require", "nav_error <= 0.4 nmi @ 3 h",
            "--fix", FIX, "--format", "json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    checks = doc["requirements"]
    assert len(checks) == 2 and all(c["predicted_allocated_rad"] <= c["limit_rad"] * (1 + 1e-6) for c in checks)
    assert max(c["predicted_allocated_rad"] / c["limit_rad"] for c in checks) == pytest.approx(1.0, rel=1e-6)
