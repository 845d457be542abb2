"""``errbudget filter`` on the command line: every documented path, exit codes, stdout and stderr apart."""

from __future__ import annotations

import csv
import io
import hashlib
import json
import pathlib
import math

import pytest

from clihelpers import run
from modelhelpers import model_text

FIX = "nav_error 100 m every 30 min"
SOURCES = [
    {"name": "gyro unbalance", "acts_on": "float_torque", "kind": "random_constant", "value": "0.01 deg/h"},
    {"name": "gyro random drift", "acts_on": "float_torque", "kind": "white", "value": "0.001 deg/sqrt(h)"},
]
FIXES_SECTION = '[[fixes]]\noutputs = ["nav_error"]\nsd = "100 m"\ninterval = "30 min"\n'


def _model(tmp_path, sources=SOURCES, extra="", name="m.toml"):
    path = tmp_path / name
    text = model_text("type1", sources)
    path.write_text(extra + text if extra.startswith("fixes =") else text + extra)    # a bare key goes on top
    return str(path)


def test_markdown_default_shows_each_fix_before_and_after():
    r = run("filter", "--fix", FIX, "--at", "1h")
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""
    assert "# Filter error budget: type1-paper (type1)" in r.stdout
    assert "30 min before fix [m]" in r.stdout and "1 h after fix [m]" in r.stdout
    assert "| total (actual)" in r.stdout and "| believed by the filter" in r.stdout
    assert "optimal (design = truth)" in r.stdout


def test_json_shape_and_rss_total(tmp_path):
    out = tmp_path / "f.json"
    r = run("filter", _model(tmp_path), "--fix", FIX, "--at", "1h", "--design-omit", "gyro unbalance",
            "--format", "json", "-o", str(out))
    assert r.returncode == 0, r.stderr
    assert r.stdout == ""
    doc = json.loads(out.read_text())
    assert list(doc) == ["model", "times_s", "phases", "outputs", "fixes", "design", "sources", "total_rms_rad",
                         "believed_rms_rad", "provenance"]
    assert doc["provenance"]["model_sha256"] == hashlib.sha256(pathlib.Path(_model(tmp_path)).read_bytes()).hexdigest()
    assert doc["times_s"] == [1800.0, 1800.0, 3600.0, 3600.0]
    assert doc["phases"] == ["before", "after", "before", "after"]
    assert doc["fixes"] == [{"outputs": ["nav_error"], "sd": 100.0, "sd_unit": "m", "interval_s": 1800.0,
                             "start_s": 1800.0}]
    assert doc["design"] == {"omitted": ["gyro unbalance"], "model": None}
    assert [s["name"] for s in doc["sources"]] == ["gyro unbalance", "gyro random drift", "fix noise (nav_error)"]
    for k, total in enumerate(doc["total_rms_rad"]["nav_error"]):
        rss = math.sqrt(sum(s["rms_rad"]["nav_error"][k] ** 2 for s in doc["sources"]))
        assert math.isclose(rss, total, rel_tol=1e-9)
        assert total > doc["believed_rms_rad"]["nav_error"][k]


def test_csv_long_format_with_phase_on_an_every_grid():
    r = run("filter", "--fix", FIX, "--every", "10min", "--until", "1h", "--format", "csv")
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader(io.StringIO(r.stdout)))
    assert list(rows[0]) == ["output", "source", "kind", "time [s]", "time [h]", "phase", "rms [rad]",
                             "rms [arcsec]", "position [m]"]
    totals = [row for row in rows if row["source"] == "total (actual)"]
    assert [(row["time [s]"], row["phase"]) for row in totals] == [
        ("600.0", ""), ("1200.0", ""), ("1800.0", "before"), ("1800.0", "after"), ("2400.0", ""), ("3000.0", ""),
        ("3600.0", "before"), ("3600.0", "after")]


def test_model_file_fixes_and_a_design_file(tmp_path):
    truth = _model(tmp_path, extra=FIXES_SECTION)
    design = _model(tmp_path, sources=SOURCES[1:], name="design.toml")
    by_file = run("filter", truth, "--design", design, "--at", "1h", "--format", "json")
    by_omit = run("filter", truth, "--design-omit", "gyro unbalance", "--at", "1h", "--format", "json")
    assert by_file.returncode == 0 and by_omit.returncode == 0, by_file.stderr + by_omit.stderr
    a, b = json.loads(by_file.stdout), json.loads(by_omit.stdout)
    assert a["design"] == {"omitted": [], "model": design}
    for x, y in zip(a["total_rms_rad"]["nav_error"], b["total_rms_rad"]["nav_error"]):
        assert math.isclose(x, y, rel_tol=1e-9)


def test_three_axis_heading_and_position_fixes():
    r = run("filter", "type1-3axis", "--fix", "north,east 50 m every 1 h", "--fix", "azimuth 1 arcmin every 1 h",
            "--at", "2h", "--format", "json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["outputs"] == ["north", "east", "azimuth"]
    assert doc["sources"][-1]["name"] == "fix noise (azimuth)"
    assert doc["fixes"][1]["sd_unit"] == "arcmin"


def test_plot_writes_the_sawtooth(tmp_path):
    png = tmp_path / "saw.png"
    r = run("filter", "--fix", FIX, "--every", "10min", "--until", "2h", "--plot", str(png))
    assert r.returncode == 0, r.stderr
    assert png.read_bytes().startswith(b"\x89PNG")


@pytest.mark.parametrize("args, message", [
    (("--fix", "nav 100 m every"), "errbudget: --fix: expected 'OUTPUTS SD every INTERVAL [from START]'"),
    (("--fix", "azimuth 100 m every 1 h", "type1-3axis"), "errbudget: --fix: the azimuth is no position"),
    (("--fix", "north 100 m every 1 h"), "errbudget: fixes[0].outputs: expected an output of the model"),
    (("--fix", "nav_error 100 kg every 1 h"), "errbudget: --fix:"),
    (("--fix", FIX, "--design-omit", "nope"), "errbudget: --design-omit: expected a source of the design model"),
    (("--fix", FIX, "--design", "type2-paper"), "errbudget: --design: expected a design model of the truth's"),
    ((), "no fixes: give --fix"),
    (("--fix", FIX, "--design", "type1-paper", "--design-omit", "gyro unbalance"), "exclude each other"),
    (("--fix", FIX, "--plot", "x.pdf"), "expected a file ending in .png or .svg"),
])
def test_bad_input_exits_2_with_one_line(args, message, tmp_path):
    r = run("filter", *args, cwd=tmp_path)
    assert r.returncode == 2
    assert r.stdout == ""
    assert message in r.stderr
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("section, message", [
    ('[[fixes]]\noutputs = ["nav_error"]\nsd = "100 m"\n', "m.toml: fixes[0].interval: missing key 'interval'"),
    ('[[fixes]]\noutputs = ["nav_error"]\nsd = "100 m"\ninterval = "1 h"\ncolour = 1\n',
     "m.toml: fixes[0].colour: unknown key"),
    ('[[fixes]]\noutputs = ["nav_error"]\nsd = "-1 m"\ninterval = "1 h"\n', "m.toml: fixes[0].sd:"),
    ('[[fixes]]\noutputs = ["nav_error"]\nsd = "100 m"\ninterval = "0.1 s"\n', "m.toml: fixes[0].interval: expected"),
    ('[[fixes]]\noutputs = ["north"]\nsd = "100 m"\ninterval = "1 h"\n', "m.toml: fixes[0].outputs: expected an output"),
    ('fixes = 3\n', "m.toml: fixes: expected an array of tables"),
])
def test_bad_fixes_section_exits_2_naming_file_and_field(tmp_path, section, message):
    r = run("filter", _model(tmp_path, extra=section))
    assert r.returncode == 2
    assert r.stdout == ""
    assert message in r.stderr, r.stderr


def test_validate_accepts_a_fixes_section(tmp_path):
    r = run("validate", _model(tmp_path, extra=FIXES_SECTION))
    assert r.returncode == 0, r.stderr


@pytest.mark.parametrize("omit", [(), ("--design-omit", "gyro unbalance")], ids=["optimal", "suboptimal"])
def test_montecarlo_filter_is_inside_its_band(tmp_path, omit):
    r = run("montecarlo", _model(tmp_path, SOURCES + [{"name": "resolver error", "acts_on": "resolver",
                                                         "kind": "gauss_markov", "value": "5 arcsec",
                                                         "correlation_time": "10 min"}]),
            "--filter", "--fix", FIX, *omit, "--at", "2h", "--runs", "2000", "--seed", "3", "--format", "json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["consistent"] is True
    assert doc["times_s"] == [1800.0, 1800.0, 3600.0, 3600.0, 5400.0, 5400.0, 7200.0, 7200.0]
    assert doc["runs"] == 2000 and doc["comparisons"] == 8


def test_montecarlo_filter_markdown_labels_each_fix_before_and_after(tmp_path):
    r = run("montecarlo", _model(tmp_path), "--filter", "--fix", FIX, "--at", "1h", "--runs", "50", "--seed", "1")
    assert r.returncode == 0, r.stderr
    rows = [line for line in r.stdout.splitlines() if line.startswith("| filter error (actual)")]
    assert [row.split("|")[2].strip() for row in rows] == ["30 min before fix", "30 min after fix",
                                                           "1 h before fix", "1 h after fix"]


def test_montecarlo_filter_verdict_names_the_record_of_a_fix():
    from dataclasses import replace

    import numpy as np

    from errbudget.model.fixes import parse_fix
    from errbudget.filtering.montecarlo import simulate_filter
    from errbudget.model.modelfile import resolve
    from errbudget.render.montecarlo import montecarlo_verdict

    mc = simulate_filter(resolve("type1-paper"), [3600.0], runs=20, seed=1, fixes=[parse_fix(FIX)])
    within = np.ones_like(mc.total.within)
    within[1, 0] = False                                  # the record just after the fix at 30 min
    verdict = montecarlo_verdict(replace(mc, total=replace(mc.total, within=within)))
    assert "filter error (actual) nav_error at 30 min after fix" in verdict


def test_montecarlo_filter_against_the_belief_of_a_suboptimal_filter_fails():
    """The band has power: the suboptimal filter's *believed* RMS is not what the runs show."""
    import numpy as np

    from errbudget.model.fixes import parse_fix
    from errbudget.filtering.montecarlo import simulate_filter
    from errbudget.filtering.run import run_filter
    from errbudget.model.modelfile import resolve

    model = resolve("type1-paper")
    kw = dict(fixes=[parse_fix(FIX)], omit=["gyro unbalance"])
    mc = simulate_filter(model, [3600.0, 7200.0], runs=2000, seed=5, **kw)
    believed = run_filter(model, [3600.0, 7200.0], **kw).believed_rms
    assert mc.consistent
    later = mc.times > 1800.0
    assert np.all(mc.total.sample_rms[later] > mc.total.band_high[later] * believed[later] / mc.total.predicted_rms[later])


@pytest.mark.parametrize("args, message", [
    (("--fix", FIX), "--fix, --design, --design-omit and --initial-velocity-sd belong to --filter"),
    (("--filter",), "no fixes: give --fix"),
    (("--filter", "--fix", FIX, "--aligned"), "--aligned and --filter exclude each other"),
    (("--filter", "--fix", FIX, "--design", "type1-paper", "--design-omit", "x"), "exclude each other"),
])
def test_montecarlo_filter_usage_errors(args, message):
    r = run("montecarlo", *args, "--runs", "10")
    assert r.returncode == 2
    assert r.stdout == ""
    assert message in r.stderr


def test_sweep_over_the_fix_interval_with_a_filtered_metric(tmp_path):
    r = run("sweep", _model(tmp_path, extra=FIXES_SECTION), "--vary", "fixes.interval=30 min,1 h",
            "--vary", "fixes.sd=10 m,100 m", "--metric", "filtered nav_error @ 1 h", "--format", "csv")
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader(io.StringIO(r.stdout)))
    assert [(row["fixes_interval [s]"], row["fixes_sd [m]"]) for row in rows] == [
        ("1800.0", "10.0"), ("1800.0", "100.0"), ("3600.0", "10.0"), ("3600.0", "100.0")]
    # against the filter command itself: at a fix time the metric is the value just before the fix
    for row in rows:
        interval, sd = float(row["fixes_interval [s]"]), float(row["fixes_sd [m]"])
        doc = json.loads(run("filter", _model(tmp_path, name="plain.toml"), "--fix",
                             f"nav_error {sd} m every {interval} s", "--at", "1h", "--format", "json").stdout)
        want = max(v for t, v in zip(doc["times_s"], doc["total_rms_rad"]["nav_error"]) if t == 3600.0)
        assert math.isclose(float(row["filtered_nav_error_at_1_h [rad]"]), want, rel_tol=1e-12)
    a, b = (float(rows[k]["filtered_nav_error_at_1_h [rad]"]) for k in (0, 1))
    assert a < b                                       # better fixes, smaller error


@pytest.mark.parametrize("extra, key, message", [
    ("", "fixes.interval=1 h", "has no [[fixes]]"),
    (FIXES_SECTION + FIXES_SECTION, "fixes.sd=1 m", "name one, e.g. fixes[0].sd"),
    (FIXES_SECTION, "fixes[3].sd=1 m", "expected an index below 1"),
    (FIXES_SECTION, "fixes.interval=0.1 s", "fixes.interval: expected"),
    (FIXES_SECTION, "fixes.sd=1 arcsec", "fixes.sd:"),
])
def test_fix_keys_refuse_bad_input(tmp_path, extra, key, message):
    r = run("sweep", _model(tmp_path, extra=extra), "--vary", key, "--metric", "filtered nav_error @ 1 h")
    assert r.returncode == 2
    assert message in r.stderr, r.stderr


def test_filtered_metric_needs_fixes(tmp_path):
    r = run("sweep", _model(tmp_path), "--vary", "tuning.mistuning=1e-3", "--metric", "filtered nav_error @ 1 h")
    assert r.returncode == 2
    assert "a filtered metric needs [[fixes]]" in r.stderr


def test_initial_velocity_sd_adds_its_row_on_three_axis_models():
    r = run("filter", "type2-3axis", "--fix", "north,east 10 m every 10 min", "--initial-velocity-sd", "10 m/s",
            "--at", "1h", "--format", "json")
    assert r.returncode == 0, r.stderr
    names = [s["name"] for s in json.loads(r.stdout)["sources"]]
    assert names[-2:] == ["initial state", "fix noise (north,east)"]
    bad = run("filter", "--fix", FIX, "--initial-velocity-sd", "10 m/s")
    assert bad.returncode == 2 and "needs a three-axis model" in bad.stderr
    unit = run("filter", "type2-3axis", "--fix", "north 10 m every 10 min", "--initial-velocity-sd", "10 m")
    assert unit.returncode == 2 and "--initial-velocity-sd" in unit.stderr


def test_a_design_that_models_nothing_is_refused(tmp_path):
    r = run("filter", _model(tmp_path), "--fix", FIX, "--design-omit", "gyro unbalance",
            "--design-omit", "gyro random drift")
    assert r.returncode == 2
    assert "expected the design filter to model at least one source" in r.stderr


def test_fix_at_time_zero_and_an_output_at_zero():
    r = run("filter", "--fix", "nav_error 100 m every 1 h from 0 s", "--at", "0s,1h", "--format", "json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["times_s"] == [0.0, 0.0, 3600.0, 3600.0]
    assert doc["fixes"][0]["start_s"] == 0.0


def test_filter_progress_on_stderr(monkeypatch, tmp_path):
    from errbudget.cli import common as cli_ci

    monkeypatch.setattr(cli_ci, "PROGRESS_DELAY", 0.0)
    plain = run("filter", _model(tmp_path), "--fix", FIX, "--at", "1h", "--format", "csv")
    assert plain.returncode == 0, plain.stderr
    # the design run, the noise-free sources, the white drift, the fix noise, the total
    assert plain.stderr.splitlines() == [f"errbudget: filtering: {p}%" for p in (20, 40, 60, 80, 100)]
    quiet = run("--quiet", "filter", _model(tmp_path), "--fix", FIX, "--at", "1h", "--format", "csv")
    assert quiet.stderr == "" and quiet.stdout == plain.stdout


@pytest.mark.parametrize("speed", ["1e300 m/s", "5000 m/s", "-1 m/s"])
def test_initial_velocity_sd_outside_the_linear_model_is_one_line(speed):
    # 1e300 m/s printed numpy warnings and a source line before exit 3; the error model is linear in small
    # velocities (0.2 sqrt(r g), as a [motion] speed): exit 2, one line naming the option
    r = run("filter", "type1-3axis", "--initial-velocity-sd", speed, "--fix", "north 100 m every 1 h", "--at", "2h")
    assert r.returncode == 2 and r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("errbudget: --initial-velocity-sd: expected a speed")
