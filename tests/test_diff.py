"""``errbudget diff OLD.json NEW.json``: exit 0 for identical runs, 1 when a total grows beyond the
tolerance (the row named), 2 for files that are not comparable or not errbudget budgets."""

import csv
import io
import json
import pathlib

import pytest

from errbudget.ci.diff import diff_budgets, parse_tolerance
from errbudget.errors import InputError

from clihelpers import run

ROOT = pathlib.Path(__file__).resolve().parent.parent
TYPE1 = ROOT / "models" / "type1-paper.toml"


def _budget(model, path, *extra):
    r = run("budget", str(model), "--format", "json", "-o", str(path), *extra)
    assert r.returncode == 0, r.stderr
    return json.loads(path.read_text())


def _worse_gyro(tmp_path, factor=1.1):
    """type1-paper with the gyro unbalance drift ``factor`` times larger (the line is edited in the text)."""
    text = TYPE1.read_text()
    start = text.index('name = "gyro unbalance"')
    line_start = text.index("value = ", start)
    line_end = text.index("\n", line_start)
    line = text[line_start:line_end]
    number = line.split('"')[1].split()[0]
    new = line.replace(f'"{number} ', f'"{float(number) * factor!r} ', 1)
    path = tmp_path / "worse.toml"
    path.write_text(text[:line_start] + new + text[line_end:])
    return path


@pytest.fixture(scope="module")
def budgets(tmp_path_factory):
    d = tmp_path_factory.mktemp("diff")
    old = _budget(TYPE1, d / "old.json")
    worse = _budget(_worse_gyro(d), d / "new.json")
    return d, old, worse


def test_identical_runs_exit_0(budgets):
    d, _, _ = budgets
    r = run("diff", d / "old.json", d / "old.json")
    assert r.returncode == 0, r.stderr
    assert "PASS" in r.stdout and "The two models are the same" in r.stdout
    old = d / "old.json"
    assert r.stderr == f"errbudget: diff: no total grew by more than 5% ({old} -> {old})\n"
    assert run("-q", "diff", d / "old.json", d / "old.json").stderr == ""


def test_ten_percent_worse_gyro_exits_1_naming_the_row(budgets):
    d, old, new = budgets
    r = run("diff", d / "old.json", d / "new.json", "--tolerance", "5%")
    assert r.returncode == 1
    # oracle: the growth of the total at each time, from the two JSON documents directly
    growth = [b / a - 1 for a, b in zip(old["total_rms_rad"]["nav_error"], new["total_rms_rad"]["nav_error"])]
    labels = ["10 min", "30 min", "1 h", "2 h", "4 h"]
    exceeding = [lab for lab, g in zip(labels, growth) if g > 0.05]
    assert exceeding and "4 h" in exceeding    # the gyro unbalance dominates at 4 h
    assert r.stderr.startswith(f"errbudget: diff: {len(exceeding)} total(s) grew by more than 5%: ")
    for lab, g in zip(labels, growth):
        assert (f"nav_error total @ {lab} +" in r.stderr) == (g > 0.05)
    assert "FAIL" in r.stdout and "EXCEEDS" in r.stdout
    assert "sources.gyro unbalance.value" in r.stdout     # the changed parameter, from the provenance
    # a larger tolerance lets it pass
    assert run("diff", d / "old.json", d / "new.json", "--tolerance", "20%").returncode == 0


def test_csv_rows_are_old_new_change_and_ratio(budgets, tmp_path):
    d, old, new = budgets
    out = tmp_path / "diff.csv"
    r = run("diff", d / "old.json", d / "new.json", "--format", "csv", "-o", out)
    assert r.returncode == 1 and r.stdout == ""
    rows = list(csv.DictReader(io.StringIO(out.read_text())))
    n_times = len(old["times_s"])
    assert len(rows) == (len(old["sources"]) + 1) * n_times
    for row in rows:
        k = old["times_s"].index(float(row["time [s]"]))
        if row["source"] == "total":
            a, b = old["total_rms_rad"]["nav_error"][k], new["total_rms_rad"]["nav_error"][k]
        else:
            a = next(s for s in old["sources"] if s["name"] == row["source"])["rms_rad"]["nav_error"][k]
            b = next(s for s in new["sources"] if s["name"] == row["source"])["rms_rad"]["nav_error"][k]
        assert float(row["old_rms [rad]"]) == a and float(row["new_rms [rad]"]) == b
        assert float(row["change [rad]"]) == b - a
        assert float(row["ratio [1]"]) == (b / a if a else 1.0)
        assert (row["exceeds"] == "yes") == (row["source"] == "total" and b > a * 1.05)


def test_json_lists_the_changed_parameters(budgets):
    d, old, new = budgets
    r = run("diff", d / "old.json", d / "new.json", "--format", "json")
    assert r.returncode == 1
    doc = json.loads(r.stdout)
    assert doc["passed"] is False and doc["tolerance"] == 0.05
    (param,) = doc["parameters"]
    assert param["key"] == "sources.gyro unbalance.value" and param["unit"] == "rad/s"
    assert param["new"] == pytest.approx(1.1 * param["old"], rel=1e-12)
    assert "provenance" in doc and doc["provenance"]["errbudget_version"]
    assert sum(row["exceeds"] for row in doc["rows"]) >= 1


def test_different_times_exit_2_saying_which(budgets, tmp_path):
    d, _, _ = budgets
    _budget(TYPE1, tmp_path / "other.json", "--at", "10min,30min,1h,2h,3h")
    r = run("diff", d / "old.json", tmp_path / "other.json")
    assert r.returncode == 2 and r.stdout == ""
    assert "not comparable: different output times" in r.stderr
    assert "only in" in r.stderr and "14400 s" in r.stderr and "10800 s" in r.stderr


def test_different_outputs_exit_2(budgets, tmp_path):
    d, _, _ = budgets
    _budget(ROOT / "models" / "type1-3axis.toml", tmp_path / "three.json")
    r = run("diff", d / "old.json", tmp_path / "three.json")
    assert r.returncode == 2
    assert "not comparable: different outputs" in r.stderr and "nav_error" in r.stderr and "north" in r.stderr


@pytest.mark.parametrize("content, message", [
    ("not json", "not JSON"),
    ('{"model": "x"}', "not an errbudget budget"),
    ('[1, 2]', "not an errbudget budget"),
    ('{"times_s": [1], "outputs": ["a"], "sources": [], "total_rms_rad": {"a": ["x"]}}', "expected 1 numbers"),
])
def test_not_an_errbudget_budget_exits_2(budgets, tmp_path, content, message):
    d, _, _ = budgets
    bad = tmp_path / "bad.json"
    bad.write_text(content)
    r = run("diff", d / "old.json", bad)
    assert r.returncode == 2 and message in r.stderr and str(bad) in r.stderr
    assert r.stderr.count("\n") == 1


def test_sweep_json_is_not_a_budget(budgets, tmp_path):
    d, _, _ = budgets
    out = tmp_path / "sweep.json"
    r = run("sweep", "--vary", "tuning.mistuning=1e-3", "--metric", "nav_error @ 1 h", "--format", "json", "-o", out)
    assert r.returncode == 0, r.stderr
    r = run("diff", out, d / "old.json")
    assert r.returncode == 2 and "not an errbudget budget" in r.stderr


def test_missing_file_and_bad_tolerance_exit_2(budgets, tmp_path):
    d, _, _ = budgets
    r = run("diff", d / "old.json", tmp_path / "missing.json")
    assert r.returncode == 2 and "missing.json" in r.stderr
    r = run("diff", d / "old.json", d / "old.json", "--tolerance", "-5%")
    assert r.returncode == 2 and "--tolerance" in r.stderr


def test_xlsx_needs_a_file(budgets):
    d, _, _ = budgets
    r = run("diff", d / "old.json", d / "old.json", "--format", "xlsx")
    assert r.returncode == 2 and "-o FILE" in r.stderr


def test_parse_tolerance():
    assert parse_tolerance("5%") == 0.05 and parse_tolerance(" 12.5 % ") == 0.125 and parse_tolerance("0") == 0
    for bad in ("", "abc", "-1", "nan", "inf%"):
        with pytest.raises(InputError):
            parse_tolerance(bad)


def test_growth_from_zero_exceeds_and_sources_may_differ():
    def doc(total, sources):
        return {"times_s": [1.0], "outputs": ["a"], "total_rms_rad": {"a": [total]},
                "sources": [{"name": n, "rms_rad": {"a": [v]}} for n, v in sources]}

    d = diff_budgets(doc(0.0, [("x", 0.0)]), doc(1e-9, [("x", 0.0), ("y", 1e-9)]), tolerance=0.5)
    assert not d.passed and d.regressions[0].ratio == float("inf")
    y = next(r for r in d.rows if r.source == "y")
    assert y.old is None and y.new == 1e-9 and y.change is None
    assert d.notes and "no provenance" in d.notes[0]


@pytest.mark.parametrize("where", ["total", "source"])
@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -1.0])
def test_a_budget_with_a_nan_or_negative_rms_is_refused_not_passed(budgets, tmp_path, where, bad):
    # a NaN compares false with every tolerance: diff used to exit 0 ("no total grew") on a NaN total
    d, old, _ = budgets
    doc = json.loads((d / "old.json").read_text())
    if where == "total":
        doc["total_rms_rad"]["nav_error"][1] = bad
    else:
        doc["sources"][0]["rms_rad"]["nav_error"][0] = bad
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    r = run("diff", str(d / "old.json"), str(path))
    assert r.returncode == 2 and r.stdout == ""
    assert len(r.stderr.strip().splitlines()) == 1
    assert "expected a finite RMS >= 0" in r.stderr and "bad.json" in r.stderr
