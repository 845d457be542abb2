"""The command line in-process (clihelpers.run, click's CliRunner): exit codes, stdout and stderr separately.

The installed script itself runs in test_script_smoke.py."""

import csv
import io
import json
import os

import pytest

from clihelpers import run


def test_help_and_version():
    r = run("--help")
    assert r.returncode == 0 and "budget" in r.stdout and r.stderr == ""
    v = run("--version")
    assert v.returncode == 0 and v.stdout.startswith("errbudget, version ")


def test_budget_default_markdown():
    r = run("budget")
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""
    assert "# Error budget: type1-paper (type1)" in r.stdout
    assert "| gyro random drift |" in r.stdout and "[arcsec]" in r.stdout and "[m]" in r.stdout


@pytest.mark.parametrize("command", [["budget"], ["filter", "--fix", "nav_error 100 m every 1 h"]])
def test_long_grids_are_a_row_per_time_in_markdown(command):
    """Up to 12 times (records) a Markdown table is sources x times; past 12, times x sources (a day every
    minute is 1440 rows, not 1440 columns). The cells are the JSON's values either way."""
    arcsec = 180 / 3.141592653589793 * 3600
    # (a filter's fix time is two records: before and after; 100 min is 10 times and 11 records)
    for until, by_row in (("120min" if command == ["budget"] else "100min", False), ("130min", True)):
        md = run(*command, "--every", "10min", "--until", until)
        doc = json.loads(run(*command, "--every", "10min", "--until", until, "--format", "json").stdout)
        assert md.returncode == 0, md.stderr
        table = md.stdout.split("## nav_error [arcsec]")[1].split("##")[0].strip().splitlines()
        header = [c.strip() for c in table[0].strip("|").split("|")]
        total = "total (rss)" if command == ["budget"] else "total (actual)"
        totals = doc["total_rms_rad"]["nav_error"]
        if by_row:
            assert header[0] == "time" and header[-1].startswith(("believed", total)) and len(table) == 2 + len(totals)
            column = header.index(f"{total} [arcsec]")
            cells = [row.strip("|").split("|")[column].strip() for row in table[2:]]
        else:
            assert header[0] == "source" and len(header) == 1 + len(totals)
            cells = [c.strip() for c in next(r for r in table if r.startswith(f"| {total}")).strip("|").split("|")[1:]]
        assert cells == [f"{v * arcsec:.4g}" for v in totals]


def test_budget_json_shape():
    r = run("budget", "--at", "600s", "--at", "1 h", "--format", "json")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert data["model"] == "type1-paper" and data["mechanisation"] == "type1"
    assert data["times_s"] == [600.0, 3600.0] and data["outputs"] == ["nav_error"]
    src = data["sources"][0]
    assert set(src) >= {"name", "acts_on", "kind", "rms_rad"} and len(src["rms_rad"]["nav_error"]) == 2
    assert len(data["total_rms_rad"]["nav_error"]) == 2


def test_budget_csv_full_precision_units_in_headers(tmp_path):
    out = tmp_path / "b.csv"
    r = run("budget", "type2-paper", "--format", "csv", "--at", "1h", "-o", str(out))
    assert r.returncode == 0, r.stderr
    assert r.stdout == ""
    rows = list(csv.DictReader(io.StringIO(out.read_text())))
    assert {"time [s]", "rms [rad]", "rms [arcsec]", "position [m]"} <= set(rows[0])
    total = [row for row in rows if row["source"] == "total"][0]
    rad = float(total["rms [rad]"])
    assert float(total["position [m]"]) == pytest.approx(rad * 6.4e6, rel=1e-15, abs=0)
    assert len(total["rms [rad]"].replace("e-", "").replace(".", "")) >= 12  # full precision


@pytest.mark.parametrize("content, message", [
    ('name = "x"\nmechanisation = "type1"\nsources = []\n[pendulum]\nmass = "-1 kg"\ndisplacement = "1 cm"\n', "pendulum.mass: expected a positive value"),
    ('name = "x"\nmechanisation = "type1"\nsources = [{name = "a", acts_on = "float_torque", kind = "brown", value = "1 deg/h"}]\n', "sources.a.kind: expected one of"),
    ('name = "x"\nmechanisation = "type1"\n', "sources: missing key"),
])
def test_bad_model_exit_2_one_line_no_output_file(tmp_path, content, message):
    model = tmp_path / "bad.toml"
    model.write_text(content)
    out = tmp_path / "out.csv"
    r = run("budget", str(model), "-o", str(out))
    assert r.returncode == 2
    assert r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and str(model) in lines[0] and message in lines[0], r.stderr
    assert not out.exists()
    assert list(tmp_path.iterdir()) == [model]  # no temporary file left either


def test_existing_output_file_untouched_on_error(tmp_path):
    out = tmp_path / "out.md"
    out.write_text("previous")
    r = run("budget", "--at", "1 kg", "-o", str(out))
    assert r.returncode == 2 and "--at" in r.stderr
    assert out.read_text() == "previous"


def test_validate():
    ok = run("validate", "models/type1-paper.toml", cwd=os.path.dirname(os.path.dirname(__file__)))
    assert ok.returncode == 0 and "valid type1 model" in ok.stderr and ok.stdout == ""
    missing = run("validate", "no/such.toml")
    assert missing.returncode == 2 and "no/such.toml: cannot read the model file" in missing.stderr


def test_usage_error_is_exit_2():
    r = run("budget", "--format", "xml")
    assert r.returncode == 2 and "Invalid value" in r.stderr


def test_unwritable_output_is_an_input_error(tmp_path):
    r = run("budget", "-o", str(tmp_path / "no" / "such" / "x.csv"))
    assert r.returncode == 2 and r.stdout == ""
    assert "output: cannot write" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    j = run("gate", "--junit", str(tmp_path / "no" / "g.xml"))
    assert j.returncode == 2 and j.stdout == "" and "cannot write" in j.stderr  # no verdict before the error
    (tmp_path / "afile").write_text("x")
    d = run("report", "--out-dir", str(tmp_path / "afile" / "x"))
    assert d.returncode == 2 and "cannot create the folder" in d.stderr


def test_output_file_gets_ordinary_permissions(tmp_path):
    out = tmp_path / "b.md"
    old = os.umask(0o022)
    try:
        r = run("budget", "--at", "1h", "-o", str(out))
    finally:
        os.umask(old)
    assert r.returncode == 0, r.stderr
    assert out.stat().st_mode & 0o777 == 0o644


def test_azimuth_is_not_a_position():
    r = run("budget", "type2-3axis", "--at", "1h", "--format", "csv")
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader(io.StringIO(r.stdout)))
    assert all(row["position [m]"] == "" for row in rows if row["output"] == "azimuth")
    assert all(float(row["position [m]"]) >= 0 for row in rows if row["output"] == "north")
    md = run("budget", "type2-3axis", "--at", "1h")
    assert "## azimuth [m]" not in md.stdout and "## north [m]" in md.stdout
    a = run("allocate", "type2-3axis", "--require", "azimuth <= 1 nmi @ 1 h")
    assert a.returncode == 2 and "azimuth is not a position" in a.stderr


def test_help_imports_no_numpy():
    # 'errbudget --help' lists every command, so it imports the lazy command modules: none of them may pull
    # in numpy (the merged [output] grid and requirements' import of the plant took --help from 70 to 190 ms)
    import subprocess
    import sys

    code = ("import sys\nfrom errbudget.cli import main\ntry:\n    main(['--help'])\nexcept SystemExit:\n    pass\n"
            "print('numpy' in sys.modules, file=sys.stderr)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and r.stderr.strip().splitlines()[-1] == "False", r.stderr
