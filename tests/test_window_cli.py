"""The command line with window requirements and gates over several models, on model files written for
these tests (windowhelpers.SHIP, SURVEY): gate, allocate, plot, sweep, report; a heading never in metres;
one model's error does not remove the others' results."""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

from errbudget.ci import gate as gating
from errbudget.design.metrics import peak
from errbudget.errors import NumericalError
from errbudget.model.modelfile import loads
from errbudget.model.requirements import parse_requirement

from clihelpers import run
from windowhelpers import SHIP, SURVEY, one_second_grid, requirement_values

HOUR = 3600.0

WINDOW = '''
[[requirements]]
output = "nav_error"
limit = "3 nmi"
over = "0..12 h"
'''
TIGHT = '''
[[requirements]]
output = "nav_error"
limit = "0.5 nmi"
over = "1..6 h"
'''


@pytest.fixture
def files(tmp_path):
    """ship.toml (its window requirement holds), tight.toml (fails), broken.toml (a horizontal requirement on
    a single-axis model: exit 2 when loaded), survey.toml (three axes, no requirements)."""
    out = {}
    for name, text in [("ship", SHIP + WINDOW),
                       ("tight", SHIP.replace('name = "ship52"', 'name = "tight"') + TIGHT),
                       ("broken", SHIP.replace('name = "ship52"', 'name = "broken"')
                        + '\n[[requirements]]\noutput = "horizontal"\nstatistic = "CEP50"\nlimit = "1 nmi"\n'
                          'time = "1 h"\n'),
                       ("survey", SURVEY)]:
        path = tmp_path / f"{name}.toml"
        path.write_text(text)
        out[name] = path
    return out


def _ship_window_max():
    """The ship's nav_error over 0..12 h on every second (independent of the gate's search), m, and its time."""
    ship = loads(SHIP, source="ship.toml")
    r = parse_requirement("nav_error <= 3 nmi over 0..12 h")
    grid = one_second_grid(0.0, 12 * HOUR)
    values = requirement_values(ship, r, grid)
    return float(values.max()), float(grid[values.argmax()])


# ----------------------------------------------------------------------------- gate


def test_gate_window_requirement_from_the_model_file_and_require(files, tmp_path):
    junit = tmp_path / "gate.xml"
    r = run("gate", files["ship"], "--require", "nav_error <= 1 nmi/h over 1..12 h", "--junit", junit)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0] == "PASS: all 2 requirements hold for ship52"
    assert lines[2].split("|")[3].strip() == "at" and "| `nav_error <= 3 nmi over 0..12 h` " in r.stdout
    cases = ET.parse(junit).getroot().findall("testsuite/testcase")
    assert [c.get("name") for c in cases] == ["nav_error <= 3 nmi over 0..12 h", "nav_error <= 1 nmi/h over 1..12 h"]
    out = cases[0].find("system-out").text
    assert out.startswith("nav_error <= 3 nmi over 0..12 h: predicted ") and " at " in out
    doc = json.loads(run("gate", files["ship"], "--format", "json").stdout)
    (entry,) = doc["requirements"]
    top, when = _ship_window_max()
    assert entry["window_start_s"] == 0.0 and entry["time_s"] == 12 * HOUR
    assert entry["predicted_si"] >= top * (1 - 1e-12) and entry["predicted_si"] == pytest.approx(top, rel=1e-6)
    assert abs(entry["time_of_max_s"] - when) <= 1.0


def test_gate_window_fails_where_the_instant_passes(files):
    # the tight ship fails over 1..6 h; at 6 h alone its value is below the window's largest
    r = run("gate", files["tight"], "--format", "json")
    assert r.returncode == 1
    (entry,) = json.loads(r.stdout)["requirements"]
    assert not entry["holds"] and 1 * HOUR <= entry["time_of_max_s"] <= 6 * HOUR
    at = run("gate", files["tight"], "--require", "nav_error <= 0.5 nmi @ 6 h", "--format", "json")
    values = {e["text"]: e["predicted_si"] for e in json.loads(at.stdout)["requirements"]}
    assert values["nav_error <= 0.5 nmi @ 6 h"] <= values["nav_error <= 0.5 nmi over 1..6 h"] * (1 + 1e-12)


def test_gate_bad_window_exits_2_and_reaches_junit(files, tmp_path):
    junit = tmp_path / "gate.xml"
    r = run("gate", files["ship"], "--require", "nav_error <= 1 nmi/h over 0..12 h", "--junit", junit)
    assert r.returncode == 2 and "undefined at t = 0" in r.stderr and r.stdout == ""
    assert ET.parse(junit).getroot().find("testsuite/testcase/error") is not None


# ----------------------------------------------------------------------------- several models


def test_several_models_each_result_beside_an_error(files, tmp_path):
    junit, summary = tmp_path / "gate.xml", tmp_path / "summary.md"
    r = run("gate", files["ship"], files["broken"], files["tight"], files["survey"], "--junit", junit,
            env={"GITHUB_STEP_SUMMARY": str(summary)})
    assert r.returncode == 2                                      # the worst: an input error beats a failure
    assert r.stdout.startswith("FAIL: 1 of 2 requirements of 2 models fail (1 skipped: no requirements) "
                               "(1 more could not be evaluated); worst: tight: ")
    assert "ERROR (exit 2, bad input): " in r.stdout and "requirements[0].output" in r.stderr
    suites = {s.get("name"): s for s in ET.parse(junit).getroot().findall("testsuite")}
    # a model that cannot be loaded is named by its argument
    assert set(suites) == {f"errbudget gate: {n}" for n in ("ship52", "tight", files["broken"], "survey52")}
    ship, tight = suites["errbudget gate: ship52"], suites["errbudget gate: tight"]
    assert (ship.get("failures"), ship.get("errors")) == ("0", "0") and ship.find("testcase/system-out") is not None
    assert tight.get("failures") == "1" and tight.find("testcase/failure") is not None
    broken = suites[f"errbudget gate: {files['broken']}"]
    assert broken.get("errors") == "1" and "requirements[0].output" in broken.find("testcase/error").get("message")
    assert suites["errbudget gate: survey52"].get("skipped") == "1"
    assert ET.parse(junit).getroot().get("errors") == "1" and ET.parse(junit).getroot().get("failures") == "1"
    text = summary.read_text()
    assert text.startswith("### errbudget gate: 3 models") and "| tight " in text and "ERROR (exit 2" in text
    doc = json.loads(run("gate", files["ship"], files["broken"], "--format", "json").stdout)
    assert doc["holds"] is False
    assert [m["model"] for m in doc["models"]] == ["ship52", str(files["broken"])]
    assert doc["models"][1]["error"]["exit_code"] == 2 and doc["models"][0]["holds"] is True


def test_a_numerical_failure_is_the_worst_and_the_others_stay(files, tmp_path, monkeypatch):
    real = gating.evaluate

    def evaluate(model, reqs, **options):
        if model.name == "ship52":
            raise NumericalError("the loop is unstable (for the test)")
        return real(model, reqs, **options)

    monkeypatch.setattr(gating, "evaluate", evaluate)
    junit = tmp_path / "gate.xml"
    r = run("gate", files["tight"], files["ship"], files["broken"], "--junit", junit)
    assert r.returncode == 3
    assert "the loop is unstable (for the test)" in r.stderr                  # the one raised
    assert f"errbudget: {files['broken']}: " in r.stderr and "(exit 2)" in r.stderr    # the other, named
    suites = {s.get("name"): s for s in ET.parse(junit).getroot().findall("testsuite")}
    assert suites["errbudget gate: tight"].find("testcase/failure") is not None     # the real failure is kept
    error = suites["errbudget gate: ship52"].find("testcase/error")
    assert error.get("type") == "NumericalError" and error.text.endswith("(exit 3)")
    assert suites[f"errbudget gate: {files['broken']}"].find("testcase/error").get("type") == "InputError"


def test_baseline_still_compares_the_models_that_run(files, tmp_path):
    baseline = tmp_path / "baseline.json"
    assert run("gate", files["ship"], files["tight"], "--format", "json", "-o", baseline).returncode == 1
    files["tight"].write_text(files["broken"].read_text().replace('name = "broken"', 'name = "tight"'))
    junit = tmp_path / "gate.xml"
    r = run("gate", files["ship"], files["tight"], "--baseline", baseline, "--junit", junit)
    assert r.returncode == 2 and "not comparable" not in r.stderr
    assert "BASELINE OK: no value grew by more than 5%" in r.stdout
    suites = {s.get("name"): s for s in ET.parse(junit).getroot().findall("testsuite")}
    assert suites["errbudget gate: ship52"].get("tests") == "2"          # its requirement and the baseline case
    assert suites[f"errbudget gate: {files['tight']}"].get("errors") == "1"


def test_a_window_requirement_survives_the_provenance_round_trip(files):
    from errbudget.model.modelfile import loads as load_text
    from errbudget.provenance import model_of_document

    doc = json.loads(run("gate", files["ship"], "--format", "json").stdout)
    again = model_of_document(doc)
    assert again.extra["requirements"][0].span == (0.0, 12 * HOUR)
    assert load_text(SHIP + WINDOW, source="x.toml").extra["requirements"][0].limit == \
        again.extra["requirements"][0].limit


def test_several_models_in_a_real_process(files, tmp_path):
    junit = tmp_path / "gate.xml"
    r = subprocess.run([sys.executable, "-m", "errbudget", "gate", str(files["broken"]), str(files["ship"]),
                        "--junit", str(junit)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    assert r.stdout.startswith("PASS: all 1 requirements of 1 model hold (1 more could not be evaluated)")
    assert r.stderr.count("errbudget: ") == 1 and "requirements[0].output" in r.stderr
    names = [s.get("name") for s in ET.parse(junit).getroot().findall("testsuite")]
    assert names == ["errbudget gate: ship52", f"errbudget gate: {files['broken']}"]


# ----------------------------------------------------------------------------- allocate, plot, sweep, report


def test_allocate_window_and_no_metres_for_a_heading(files):
    r = run("allocate", files["survey"], "--require", "azimuth <= 5 arcmin over 0..12 h")
    assert r.returncode == 0, r.stderr
    head = r.stdout.splitlines()[2]
    assert head.startswith("Requirement `azimuth <= 5 arcmin over 0..12 h`: limit 0.00145444 rad = 300 arcsec over")
    assert " m " not in head and "own peak at" in r.stdout
    at = run("allocate", files["survey"], "--require", "azimuth <= 5 arcmin @ 12 h").stdout.splitlines()[2]
    assert at == ("Requirement `azimuth <= 5 arcmin @ 12 h`: limit 0.00145444 rad = 300 arcsec at 12 h (as written: "
                  f"5 arcmin; the model predicts {at.split('predicts ')[1]}")
    assert " m " not in at
    # a position keeps its metres
    nav = run("allocate", files["ship"], "--require", "nav_error <= 3 arcmin over 0..2 h").stdout.splitlines()[2]
    assert "= 180 arcsec = 5585 m over 0 s to 2 h" in nav
    doc = json.loads(run("allocate", files["ship"], "--format", "json").stdout)
    assert doc["window_start_s"] == 0.0 and doc["time_s"] == 12 * HOUR
    assert 0 <= doc["time_of_max_s"] <= 12 * HOUR and doc["allocated_time_of_max_s"] is not None
    assert all(s["own_peak_time_s"] is not None for s in doc["sources"])


def test_allocate_filter_refuses_a_fix_interval_over_a_window(files):
    # a window is allocated on the filtered error (tests/test_filter_window.py); a fix interval is not
    r = run("allocate", files["ship"], "--fix", "nav_error 100 m every 1 h", "--param", "fixes.interval")
    assert r.returncode == 2 and "requirements[0]" in r.stderr and "for fixes.interval" in r.stderr


def test_plot_draws_window_requirements(files, tmp_path):
    out = tmp_path / "plot.png"
    r = run("plot", files["survey"], "-o", out, "--until", "12 h", "--require", "north <= 2 nmi over 1..10 h",
            "--require", "horizontal CEP50 <= 1 nmi/h over 1..12 h", "--require", "azimuth <= 5 arcmin over 0..20 h")
    assert r.returncode == 0, r.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plot_window_lines(files):
    from errbudget.engine.budget import run_budget
    from errbudget.render.plot import budget_figure, plot_times

    survey = loads(SURVEY, source="survey.toml")
    result = run_budget(survey, plot_times(12 * HOUR, 48))
    reqs = [parse_requirement("north <= 2 nmi over 1..10 h"), parse_requirement("north <= 1 nmi/h over 2..20 h")]
    fig = budget_figure(result, requirements=reqs)
    lines = {ln.get_label(): ln for ln in fig.axes[0].get_lines() if ln.get_label().startswith("requirement")}
    level = lines["requirement north <= 2 nmi over 1..10 h"]
    x, y = level.get_xdata(), level.get_ydata()
    assert (x[0], x[-1]) == (1.0, 10.0) and y.min() == y.max() == pytest.approx(2 * 1852 / 6.4e6 * 206264.806, 1e-6)
    rate = lines["requirement north <= 1 nmi/h over 2..20 h"]
    x, y = rate.get_xdata(), rate.get_ydata()           # 1 nmi/h x t, up to the plot's end
    assert (x[0], x[-1]) == (2.0, 12.0)
    assert y == pytest.approx(1852 * x / 6.4e6 * 206264.806, rel=1e-6)


def test_sweep_window_metric_is_the_window_maximum(files):
    r = run("sweep", files["ship"], "--vary", "tuning.mistuning=1e-3", "--metric", "nav_error over 0..2 h",
            "--format", "json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["metrics"][0]["name"] == "peak_nav_error"
    value = doc["rows"][0]["peak_nav_error [rad]"]
    ship = loads(SHIP, source="ship.toml")
    assert value == pytest.approx(peak(ship, "nav_error", 0.0, 2 * HOUR).value, rel=1e-12)
    top = requirement_values(ship, parse_requirement("nav_error <= 1 arcmin over 0..2 h"), one_second_grid(0, 7200))
    assert value >= top.max() * (1 - 1e-12)


def test_report_allocation_of_a_heading_window(files, tmp_path):
    from errbudget.report import publish

    models = tmp_path / "models"
    models.mkdir()
    (models / "survey.toml").write_text(SURVEY + '\n[[requirements]]\noutput = "azimuth"\nlimit = "5 arcmin"\n'
                                                 'over = "0..12 h"\n')
    publish(tmp_path / "out", models_dir=models, plots=False)
    text = (tmp_path / "out" / "allocations" / "survey.md").read_text()
    line = text.splitlines()[2]
    assert line.startswith("Requirement `azimuth <= 5 arcmin over 0..12 h`: limit 0.00145444 rad = 300 arcsec over")
    assert " m " not in line and "own peak at" in text


def test_docs_name_the_sections():
    doc = (pathlib.Path(__file__).resolve().parents[1] / "docs" / "ci-gate.md").read_text()
    for heading in ("## Writing a mission specification", "### Windows", "### Rates", "### Filtered and aligned gates",
                    "### Known offsets"):
        assert heading in doc


def test_gate_filter_judges_the_model_files_window(files, tmp_path):
    # no longer refused: the window of the model file's [[requirements]] is judged on the sawtooth
    # (tests/test_filter_window.py checks its value against an independent recursion)
    junit = tmp_path / "gate.xml"
    r = run("gate", files["ship"], "--fix", "nav_error 100 m every 1 h", "--junit", junit)
    assert r.returncode == 0 and r.stderr == "", r.stderr
    assert "over" in r.stdout and ET.parse(junit).getroot().find("testsuite/testcase/error") is None


def test_an_error_line_names_the_file_once(tmp_path):
    """A model file that cannot be read: the summary's ERROR line names the file once, not as
    'broken.toml: broken.toml: …' (the model file's message already starts with it)."""
    broken = tmp_path / "broken.toml"
    broken.write_text('name = "broken"\nmechanisation = "type1"\n')
    r = run("gate", "type1-paper", str(broken))
    line = [ln for ln in r.stdout.splitlines() if "ERROR (exit 2" in ln][0]
    assert line.count("broken.toml:") == 1, line
