"""The accuracy gate (errbudget.ci.gate, ``errbudget gate``): requirements against the budget."""

from __future__ import annotations

import pathlib
from dataclasses import replace
import re
import xml.etree.ElementTree as ET

import pytest

from errbudget.ci import gate
from errbudget.engine.budget import run_budget
from errbudget.errors import InputError, NumericalError, RequirementError
from errbudget.model.modelfile import loads, resolve, shipped_models
from errbudget.model.requirements import parse_requirement

from clihelpers import run

ROOT = pathlib.Path(__file__).resolve().parents[1]

#: A model whose second requirement deliberately fails (test only: the shipped models pass).
FAILING_MODEL = (ROOT / "models" / "type1-paper.toml").read_text().split("[[requirements]]")[0] + '''
[[requirements]]
output = "nav_error"
limit = "1 nmi"
time = "1 h"

[[requirements]]
output = "nav_error"
limit = "1000 m"
time = "1 h"
'''


def run_cli(*args, env=None, cwd=None):
    """``errbudget ARGS`` in-process (click's CliRunner; the real script: test_script_smoke.py)."""
    return run(*args, env=env, cwd=cwd)


# ----------------------------------------------------------------------------- library


def test_parse_requirements_section():
    reqs = gate.parse_requirements_section([
        {"output": "nav_error", "limit": "1 nmi", "time": "1 h"},
        {"output": "nav_error", "limit": "3 arcmin", "time": "60 min", "sigma": 3},
    ])
    assert [r.text for r in reqs] == ["nav_error <= 1 nmi @ 1 h", "nav_error <= 3 arcmin @ 60 min, 3 sigma"]
    assert reqs[0] == parse_requirement("nav_error <= 1 nmi @ 1 h")
    assert reqs[1].limit_rad(6.4e6) == pytest.approx(3 * 2.908882086657216e-4) and reqs[1].sigma == 3.0


@pytest.mark.parametrize("entry, field, message", [
    ({"output": "nav_error", "limit": "1 nmi"}, "requirements[0].time", "missing key 'time'"),
    ({"output": "nav_error", "limit": "1 nmi", "time": "1 h", "when": 1}, "requirements[0].when", "unknown key"),
    ({"output": "nav_error", "limit": "1 h", "time": "1 h"}, "requirements[0].limit", "expected 'rad' or 'm'"),
    ({"output": "nav_error", "limit": "1 nmi", "time": "1 m"}, "requirements[0].time", "expected 's'"),
    ({"output": "nav_error", "limit": "1 nmi", "time": "1 h", "sigma": -1}, "requirements[0].sigma", "k from 0.1 to 10"),
])
def test_parse_requirements_section_errors(entry, field, message):
    with pytest.raises(InputError, match=message) as exc:
        gate.parse_requirements_section([entry])
    assert exc.value.field == field


def test_model_file_requirements_error_names_file_and_key():
    text = FAILING_MODEL.replace('limit = "1000 m"', 'limit = "1000 s"')
    with pytest.raises(InputError) as exc:
        loads(text, source="bad.toml")
    assert exc.value.one_line().startswith("bad.toml: requirements[1].limit: expected 'rad' or 'm'")


def test_evaluate_predicted_is_sigma_times_total_rms():
    model = resolve("type1-paper")
    reqs = [parse_requirement("nav_error <= 1 nmi @ 1 h"), parse_requirement("nav_error <= 100 arcsec @ 4 h, 2 sigma")]
    result = gate.evaluate(model, reqs)
    budget = run_budget(model, [3600.0, 14400.0])
    first, second = result.checks
    # a length limit: predicted in m, the RMS angle times the radius; an angle limit: rad
    assert first.total_rms == budget.total_rms[0, 0] and first.predicted == first.total_rms * 6.4e6
    assert first.unit == "m" and second.unit == "rad"
    assert second.predicted == 2 * budget.total_rms[1, 0]
    assert first.limit == 1852.0 and first.passed and first.margin == first.limit - first.predicted
    assert not second.passed and second.margin < 0 and not result.passed and result.failures == (second,)
    # largest source: the constant gyro unbalance, with its share of the total variance
    unbalance = budget.contribution("gyro unbalance").rms[0, 0]
    assert first.largest_source == "gyro unbalance"
    assert first.largest_share == pytest.approx((unbalance / budget.total_rms[0, 0]) ** 2)


def test_shipped_models_pass_their_own_gate():
    gated = {}
    for name in sorted(shipped_models()):
        model = resolve(name)
        if gate.model_requirements(model):
            gated[name] = gate.evaluate(model, gate.model_requirements(model))
    assert {"type1-paper", "type2-paper"} <= set(gated)
    for name, result in gated.items():
        assert result.passed, (name, [c.requirement.text for c in result.failures])
        assert all(c.margin_fraction > 0.1 for c in result.checks), name      # not passing by a hair


def test_evaluate_errors():
    model = resolve("type1-paper")
    with pytest.raises(RequirementError, match="unknown output 'north'"):
        gate.evaluate(model, [parse_requirement("north <= 1 nmi @ 1 h")])
    with pytest.raises(RequirementError, match="azimuth is not a position"):
        gate.evaluate(resolve("type1-3axis"), [parse_requirement("azimuth <= 1 nmi @ 1 h")])
    with pytest.raises(RequirementError, match="at least one"):
        gate.evaluate(model, [])
    with pytest.raises(RequirementError, match="no requirements"):
        gate.collect_requirements(loads(FAILING_MODEL.split("[[requirements]]")[0]), ())


# ----------------------------------------------------------------------------- CLI, in-process


def test_gate_pass(tmp_path):
    summary = tmp_path / "summary.md"
    summary.write_text("earlier step\n")
    junit = tmp_path / "gate.xml"
    proc = run_cli("gate", str(ROOT / "models" / "type1-paper.toml"), "--junit", str(junit),
                   env={"GITHUB_STEP_SUMMARY": str(summary)})
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    lines = proc.stdout.splitlines()
    assert lines[0] == "PASS: all 3 requirements hold for type1-paper"
    assert re.sub(r" +", " ", lines[2]) == "| requirement | predicted | limit | margin | largest source | result |"
    # in the unit the requirement was written in (nmi stays nmi), beside SI
    assert re.sub(r" +", " ", lines[4]).startswith("| `nav_error <= 1 nmi @ 1 h` | 0.767 nmi (1420 m) | "
                                                    "1 nmi (1852 m) | 0.233 nmi (431.5 m) (+23.3%) |")
    text = summary.read_text()
    assert text.startswith("earlier step\n### errbudget gate: type1-paper (type1)\n")   # appended, not replaced
    assert "| `nav_error <= 4 nmi @ 4 h`  " in text
    root = ET.parse(junit).getroot()
    cases = root.findall("./testsuite/testcase")
    assert root.get("tests") == "3" and root.get("failures") == "0" and len(cases) == 3
    assert cases[0].get("name") == "nav_error <= 1 nmi @ 1 h" and cases[0].find("failure") is None


def test_gate_fail(tmp_path):
    model = tmp_path / "failing.toml"
    model.write_text(FAILING_MODEL)
    junit = tmp_path / "gate.xml"
    summary = tmp_path / "summary.md"
    proc = run_cli("gate", str(model), "--require", "nav_error <= 3 nmi @ 4 h", "--junit", str(junit),
                   env={"GITHUB_STEP_SUMMARY": str(summary)})
    assert proc.returncode == 1, proc.stderr
    assert proc.stderr == ""
    verdict = proc.stdout.splitlines()[0]
    assert verdict.startswith("FAIL: 1 of 3 requirements fail for type1-paper; worst: nav_error <= 1000 m @ 1 h: "
                              "predicted 1420 m > limit 1000 m, margin -420.5 m (-42.0%); largest source gyro unbalance "
                              "(92% of the variance)")
    assert proc.stdout.count("**FAIL**") == 1 and proc.stdout.count("| pass     |") == 2
    assert "FAIL: 1 of 3" in summary.read_text()
    root = ET.parse(junit).getroot()
    suite = root.find("testsuite")
    assert suite.get("tests") == "3" and suite.get("failures") == "1"
    failed = [c for c in suite.findall("testcase") if c.find("failure") is not None]
    assert [c.get("name") for c in failed] == ["nav_error <= 1000 m @ 1 h"]
    assert "predicted 1420 m > limit 1000 m" in failed[0].find("failure").get("message")


@pytest.mark.parametrize("requirement, message", [
    ("nav_error < 1 nmi @ 1 h", "expected 'OUTPUT <= VALUE @ TIME[, k sigma]'"),
    ("north <= 1 nmi @ 1 h", "unknown output 'north' in 'north <= 1 nmi @ 1 h'; expected one of nav_error"),
    ("nav_error <= 1 h @ 1 h", "expected 'rad' or 'm' or 'rad/s' or 'm/s', found '1 h' (its dimension is [time])"),
])
def test_gate_bad_input_exits_2(tmp_path, requirement, message):
    junit = tmp_path / "gate.xml"
    proc = run_cli("gate", "type1-paper", "--require", requirement, "--junit", str(junit))
    assert proc.returncode == 2
    assert proc.stdout == ""
    assert proc.stderr.startswith("errbudget: ") and message in proc.stderr
    # CI shows the error instead of "no results": one JUnit test case with an <error>
    (case,) = ET.parse(junit).getroot().findall("./testsuite/testcase")
    assert message in case.find("error").get("message")


@pytest.mark.parametrize("error, code", [(NumericalError("covariance lost positive semi-definiteness"), 3),
                                         (RuntimeError("bug"), 3), (KeyboardInterrupt(), 130)])
def test_gate_failures_that_are_not_requirement_failures(monkeypatch, capsys, error, code):
    """A numerical failure, an internal error or Ctrl-C must not look like a failed gate (exit 1)."""
    from errbudget import cli

    def boom(model, reqs, **options):
        raise error

    monkeypatch.setattr(gate, "evaluate", boom)
    with pytest.raises(SystemExit) as exc:
        cli.main(["gate", "type1-paper"])
    assert exc.value.code == code
    out, err = capsys.readouterr()
    assert out == "" and err


def test_gate_models_records_each_model_and_the_worst_status():
    """The multi-model loop is library: every model it can is evaluated, one that cannot is recorded with
    its exit status, a model without requirements is skipped among several, the worst status wins."""
    def load(arg):
        if arg == "broken":
            raise NumericalError("broken: overflow")
        return resolve(arg)

    req = parse_requirement("nav_error <= 1 nmi @ 1 h")
    outcome = gate.gate_models(["type1-paper", "no-such-model", "broken", "type2-paper"], load, extra=(req,))
    assert [r.model for r in outcome.results] == ["type1-paper", "type2-paper"]
    assert [(e.model, e.exit_code) for e in outcome.errors] == [("no-such-model", 2), ("broken", 3)]
    assert outcome.worst == 1 and isinstance(outcome.raised[1], NumericalError)
    outcome.check_any()
    only = gate.gate_models(["type1-paper", "type2-paper"], lambda a: replace(resolve(a), extra={}))   # no requirements
    assert only.skipped == ("type1-paper", "type2-paper") and only.worst is None
    with pytest.raises(RequirementError, match="none of the 2 models states requirements"):
        only.check_any()
