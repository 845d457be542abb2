"""``errbudget gate`` through the CLI: --format json, several models, --baseline/--tolerance, horizontal
requirements on a shipped three-axis model, and their error paths (exit 2)."""

from __future__ import annotations

import json
import pathlib
import re
import tomllib
import xml.etree.ElementTree as ET

import pytest

from clihelpers import run

ROOT = pathlib.Path(__file__).resolve().parents[1]
MODELS = sorted(str(p) for p in (ROOT / "models").glob("*.toml"))
PAPER = str(ROOT / "models" / "type1-paper.toml")
THREE = str(ROOT / "models" / "type1-3axis.toml")
NO_REQUIREMENTS = (ROOT / "models" / "type1-paper.toml").read_text().split("[[requirements]]")[0].replace(
    'name = "type1-paper"', 'name = "bare"')


def squeeze(text: str) -> str:
    return re.sub(r" +", " ", text)


# ----------------------------------------------------------------------------- JSON


def test_json_document():
    r = run("gate", PAPER, "--format", "json")
    assert r.returncode == 0 and r.stderr == ""
    doc = json.loads(r.stdout)
    assert doc["holds"] is True and [m["model"] for m in doc["models"]] == ["type1-paper"]
    first = doc["requirements"][0]
    assert first["text"] == "nav_error <= 1 nmi @ 1 h" and first["output"] == "nav_error"
    assert first["statistic"] == "rms" and first["limit_si"] == 1852.0 and first["limit_si_unit"] == "m"
    assert first["unit"] == "nmi" and first["limit"] == 1.0            # the user's unit: nmi stays nmi
    assert first["predicted"] == pytest.approx(first["predicted_si"] / 1852.0, rel=1e-12)
    assert first["margin_si"] == pytest.approx(1852.0 - first["predicted_si"], rel=1e-12)
    assert first["holds"] is True and first["largest_source"] == "gyro unbalance" and first["model"] == "type1-paper"
    angle = doc["requirements"][2]
    assert angle["unit"] == "arcmin" and angle["limit_si_unit"] == "rad" and angle["sigma"] == 3
    model = doc["models"][0]
    assert model["holds"] is True and model["requirements"] == 3 and model["failures"] == 0
    assert model["totals"]["times_s"] == [3600.0, 14400.0] and list(model["totals"]["total_rms_rad"]) == ["nav_error"]
    assert doc["provenance"]["model_sha256"] and doc["models"][0]["provenance"]["resolved_model"]["tuning"]


def test_json_to_file_and_failing_exit_1(tmp_path):
    out = tmp_path / "gate.json"
    r = run("gate", PAPER, "--require", "nav_error <= 1000 m @ 1 h", "--format", "json", "-o", str(out))
    assert r.returncode == 1 and r.stdout == "" and r.stderr == ""
    doc = json.loads(out.read_text())
    assert doc["holds"] is False and doc["models"][0]["failures"] == 1
    bad = [q for q in doc["requirements"] if not q["holds"]]
    assert [q["text"] for q in bad] == ["nav_error <= 1000 m @ 1 h"] and bad[0]["margin"] < 0


# ----------------------------------------------------------------------------- horizontal on a shipped model


def test_horizontal_requirements_on_a_shipped_three_axis_model():
    r = run("gate", THREE, "--require", "horizontal CEP50 <= 1 nmi/h @ 8 h", "--require",
            "horizontal CEP95 <= 6 nmi @ 4 h", "--require", "horizontal 2DRMS <= 3 nmi @ 4 h", "--format", "json")
    assert r.returncode == 1, r.stderr                        # the 2DRMS one fails
    doc = json.loads(r.stdout)
    cep50, cep95, drms = doc["requirements"][-3:]
    assert (cep50["statistic"], cep50["unit"], cep50["limit_si_unit"]) == ("CEP50", "nmi/h", "m/s")
    assert cep50["holds"] and cep50["predicted"] == pytest.approx(cep50["predicted_si"] * 3600 / 1852, rel=1e-12)
    assert not cep95["holds"] and cep95["predicted"] == pytest.approx(6.186, abs=5e-4)
    # 2DRMS = 2 √(σ_N² + σ_E²) of the north and east RMS the same run reports at 4 h
    north, east = (doc["requirements"][i]["predicted_si"] for i in (1, 2))
    assert drms["predicted_si"] == pytest.approx(2 * (north**2 + east**2) ** 0.5, rel=1e-12) and not drms["holds"]
    md = run("gate", THREE, "--require", "horizontal CEP50 <= 1 nmi/h @ 8 h")
    assert md.returncode == 0
    assert "| `horizontal CEP50 <= 1 nmi/h @ 8 h` | 0.7246 nmi/h (0.3728 m/s) |" in squeeze(md.stdout)


def test_horizontal_in_the_model_file(tmp_path):
    text = (ROOT / "models" / "type1-3axis.toml").read_text() + '''
[[requirements]]
output = "horizontal"
statistic = "CEP50"
limit = "1 nmi"
time = "1 h"
'''
    path = tmp_path / "m.toml"
    path.write_text(text)
    r = run("gate", str(path))
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("PASS: all 5 requirements hold for type1-3axis")
    # north 1367 m and east 1369 m RMS at 1 h, nearly uncorrelated (ρ = -1e-4): CEP50 ≈ 1.1774 σ = 1611 m
    assert "| `horizontal CEP50 <= 1 nmi @ 1 h` | 0.8697 nmi (1611 m) |" in squeeze(r.stdout)
    path.write_text(text.replace('statistic = "CEP50"', 'statistic = "CEP75"'))
    r = run("gate", str(path))
    assert r.returncode == 2 and r.stdout == ""
    assert "requirements[4].statistic: expected a horizontal statistic CEP50, CEP95, 2DRMS (CEP is CEP50, R95 CEP95), found 'CEP75'" in r.stderr
    bad = (ROOT / "models" / "type1-paper.toml").read_text() + text[text.index("[[requirements]]\noutput = \"horizontal\""):]
    path.write_text(bad)
    r = run("validate", str(path))
    assert r.returncode == 2 and "requirements[3].output: expected an output of a type1 model (nav_error), found " \
                                 "'horizontal'" in r.stderr


# ----------------------------------------------------------------------------- several models


def test_several_models_one_table_one_suite_each(tmp_path):
    junit = tmp_path / "gate.xml"
    summary = tmp_path / "summary.md"
    r = run("gate", *MODELS, "--junit", str(junit), env={"GITHUB_STEP_SUMMARY": str(summary)})
    assert r.returncode == 0, r.stderr
    # what the files state, read here with tomllib (each model's requirements plus its baseline-free suite)
    stated = {tomllib.loads(pathlib.Path(m).read_text())["name"]: len(tomllib.loads(pathlib.Path(m).read_text())
                                                                       .get("requirements", [])) for m in MODELS}
    total = sum(stated.values())
    assert r.stdout.startswith(f"PASS: all {total} requirements of {len(stated)} models hold\n")
    assert squeeze(r.stdout.splitlines()[2]).startswith("| model | requirement | predicted |")
    suites = ET.parse(junit).getroot().findall("testsuite")
    assert [s.get("name") for s in suites] == [f"errbudget gate: {n}" for n in stated]
    assert [s.get("tests") for s in suites] == [str(n) for n in stated.values()]
    assert ET.parse(junit).getroot().get("tests") == str(total)
    assert summary.read_text().startswith(f"### errbudget gate: {len(stated)} models\n")


def test_several_models_one_fails_and_a_skipped_one(tmp_path):
    bare = tmp_path / "bare.toml"
    bare.write_text(NO_REQUIREMENTS)
    junit = tmp_path / "gate.xml"
    r = run("gate", PAPER, THREE, str(bare), "--require", "nav_error <= 1000 m @ 1 h", "--junit", str(junit))
    assert r.returncode == 2                                   # --require applies to every model: north-only 3-axis
    assert "unknown output 'nav_error'" in r.stderr            # ... which errors, and the other two still report
    assert r.stdout.startswith("FAIL: 2 of 5 requirements of 2 models fail (1 more could not be evaluated)")
    assert [s.get("name") for s in ET.parse(junit).getroot().findall("testsuite")] == [
        "errbudget gate: type1-paper", "errbudget gate: bare", "errbudget gate: type1-3axis"]
    r = run("gate", PAPER, str(bare), THREE, "--junit", str(junit), "--format", "json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert [m["model"] for m in doc["models"]] == ["type1-paper", "type1-3axis", "bare"]
    assert doc["models"][2] == {"model": "bare", "skipped": True, "reason": "no requirements"}
    root = ET.parse(junit).getroot()
    skipped = root.findall("testsuite")[2]
    assert skipped.get("skipped") == "1" and skipped.find("testcase/skipped") is not None
    md = run("gate", PAPER, str(bare))
    assert md.returncode == 0
    assert md.stdout.startswith("PASS: all 3 requirements of 1 model hold (1 skipped: no requirements)")
    assert "Skipped (no [[requirements]] and no --require): bare" in md.stdout
    failing = tmp_path / "failing.toml"
    failing.write_text(NO_REQUIREMENTS.replace('name = "bare"', 'name = "tight"') +
                       '[[requirements]]\noutput = "nav_error"\nlimit = "1000 m"\ntime = "1 h"\n')
    r = run("gate", PAPER, str(failing), "--junit", str(junit))
    assert r.returncode == 1
    assert r.stdout.startswith("FAIL: 1 of 4 requirements of 2 models fail; worst: tight: nav_error <= 1000 m @ 1 h")
    suites = ET.parse(junit).getroot().findall("testsuite")
    assert [s.get("failures") for s in suites] == ["0", "1"]


def test_several_models_errors(tmp_path):
    bare = tmp_path / "bare.toml"
    bare.write_text(NO_REQUIREMENTS)
    r = run("gate", str(bare), str(bare))
    assert r.returncode == 2 and "model 'bare' is given twice" in r.stderr
    other = tmp_path / "other.toml"
    other.write_text(NO_REQUIREMENTS.replace('name = "bare"', 'name = "other"'))
    junit = tmp_path / "gate.xml"
    r = run("gate", str(bare), str(other), "--junit", str(junit))
    assert r.returncode == 2 and r.stdout == ""
    assert "none of the 2 models states requirements" in r.stderr
    assert ET.parse(junit).getroot().find("testsuite/testcase/error") is not None
    r = run("gate", str(bare))                                   # one model, none: as before
    assert r.returncode == 2 and "no requirements" in r.stderr


# ----------------------------------------------------------------------------- baseline


@pytest.fixture
def baseline(tmp_path):
    path = tmp_path / "baseline.json"
    r = run("gate", PAPER, THREE, "--format", "json", "-o", str(path))
    assert r.returncode == 0, r.stderr
    return path


def test_baseline_identical_run_exits_0(baseline, tmp_path):
    junit = tmp_path / "gate.xml"
    r = run("gate", PAPER, THREE, "--baseline", str(baseline), "--tolerance", "5%", "--junit", str(junit))
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0] == "PASS: all 7 requirements of 2 models hold"
    assert lines[1] == f"BASELINE OK: no value grew by more than 5% against {baseline}"
    assert squeeze(lines[3]).startswith("| model | requirement | predicted | limit | margin | baseline | change |")
    assert "+0.0%" in r.stdout and "Total RMS at the requirement times against" in r.stdout
    cases = ET.parse(junit).getroot().findall("testsuite/testcase")
    assert [c.get("name") for c in cases if c.get("name").startswith("baseline")] == ["baseline (tolerance 5%)"] * 2
    doc = json.loads(run("gate", PAPER, THREE, "--baseline", str(baseline), "--format", "json").stdout)
    assert doc["holds"] and doc["baseline"] == {"path": str(baseline), "tolerance": 0.05, "holds": True,
                                                "regressions": []}
    assert all(q["change"] == 0 for q in doc["requirements"])


def test_baseline_ten_percent_worse_gyro_exits_1(baseline, tmp_path):
    # the same model with its largest source 10 % larger: the requirements still hold, the baseline fails
    worse = tmp_path / "type1-paper.toml"
    text = (ROOT / "models" / "type1-paper.toml").read_text()
    start = text.index('name = "gyro unbalance"')
    value = re.search(r'value = "([0-9.eE+-]+) ([^"]+)"', text[start:])
    new = f'value = "{float(value[1]) * 1.1!r} {value[2]}"'
    worse.write_text(text[:start] + text[start:].replace(value[0], new, 1))
    r = run("gate", str(worse), THREE, "--baseline", str(baseline), "--tolerance", "5%")
    assert r.returncode == 1, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0] == "PASS: all 7 requirements of 2 models hold"
    assert lines[1].startswith(f"BASELINE FAIL: 5 values grew by more than 5% against {baseline}; worst: "
                               "type1-paper: ")
    assert "**WORSE**" in r.stdout
    assert re.search(r"\| type1-paper \| `nav_error <= 4 nmi @ 4 h` \|.*\| \+9\.\d% \*\*WORSE\*\* \|", squeeze(r.stdout))
    junit = tmp_path / "gate.xml"
    assert run("gate", str(worse), THREE, "--baseline", str(baseline), "--junit", str(junit)).returncode == 1
    suites = ET.parse(junit).getroot().findall("testsuite")
    assert [s.get("failures") for s in suites] == ["1", "0"]
    failure = suites[0].find("testcase[@name='baseline (tolerance 5%)']/failure")
    assert failure.get("type") == "BaselineRegression" and "nav_error <= 1 nmi @ 1 h: " in failure.get("message")
    # a looser tolerance lets the same change through
    assert run("gate", str(worse), THREE, "--baseline", str(baseline), "--tolerance", "0.15").returncode == 0
    doc = json.loads(run("gate", str(worse), THREE, "--baseline", str(baseline), "--format", "json").stdout)
    assert doc["holds"] is False and doc["baseline"]["holds"] is False
    names = {(q["model"], q["kind"], q["name"]) for q in doc["baseline"]["regressions"]}
    assert ("type1-paper", "requirement", "nav_error <= 1 nmi @ 1 h") in names
    assert ("type1-paper", "total", "nav_error @ 4 h") in names
    assert all(m == "type1-paper" for m, _, _ in names)


def test_baseline_not_comparable_exits_2(baseline, tmp_path):
    r = run("gate", PAPER, "--baseline", str(baseline))
    assert r.returncode == 2 and r.stdout == ""
    assert "is not comparable: models only in the baseline: 'type1-3axis'; only in this run: none" in r.stderr
    extra = tmp_path / "extra.toml"
    extra.write_text((ROOT / "models" / "type1-3axis.toml").read_text() +
                     '\n[[requirements]]\noutput = "north"\nlimit = "2 nmi"\ntime = "2 h"\n')
    r = run("gate", PAPER, str(extra), "--baseline", str(baseline))
    assert r.returncode == 2 and r.stdout == ""
    assert ("the requirements of 'type1-3axis' differ; only in the baseline: none; only in this run: "
            "'north <= 2 nmi @ 2 h'") in r.stderr
    # and the other way: the baseline has a requirement this run lacks
    wider = tmp_path / "wider.json"
    assert run("gate", PAPER, str(extra), "--format", "json", "-o", str(wider)).returncode == 0
    r = run("gate", PAPER, THREE, "--baseline", str(wider))
    assert r.returncode == 2 and "only in the baseline: 'north <= 2 nmi @ 2 h'; only in this run: none" in r.stderr


@pytest.mark.parametrize("content, message", [
    ("not json", "is not JSON"),
    ('{"holds": true}', "is not a gate result"),
    (None, "cannot read the baseline"),
])
def test_baseline_bad_file_exits_2(tmp_path, content, message):
    path = tmp_path / "old.json"
    if content is not None:
        path.write_text(content)
    junit = tmp_path / "gate.xml"
    r = run("gate", PAPER, "--baseline", str(path), "--junit", str(junit))
    assert r.returncode == 2 and r.stdout == "" and message in r.stderr
    assert ET.parse(junit).getroot().find("testsuite/testcase/error") is not None


@pytest.mark.parametrize("args, message", [
    (("--tolerance", "5%"), "--tolerance goes with --baseline"),
    (("--baseline", "x.json", "--tolerance", "five"), "expected a relative tolerance such as '5%' or '0.05'"),
    (("--baseline", "x.json", "--tolerance", "-1%"), "expected a relative tolerance"),
])
def test_tolerance_errors(args, message):
    r = run("gate", PAPER, *args)
    assert r.returncode == 2 and message in r.stderr and r.stdout == ""


# ----------------------------------------------------------------------------- allocate and sweep


def test_allocate_and_sweep_take_horizontal_statistics():
    r = run("allocate", THREE, "--require", "horizontal CEP50 <= 1 nmi @ 1 h")
    assert r.returncode == 0, r.stderr
    assert "Requirement `horizontal CEP50 <= 1 nmi @ 1 h`: limit" in r.stdout and "= 1852 m at 1 h" in r.stdout
    assert "(ratio 1.000000000)" in r.stdout
    r = run("sweep", THREE, "--vary", "pendulum.unbalance=0.1 kg*m,0.2 kg*m", "--metric", "horizontal CEP50 @ 1 h",
            "--format", "csv")
    assert r.returncode == 0, r.stderr
    header, first, _ = r.stdout.splitlines()
    assert header == "pendulum_unbalance [kg*m],horizontal_cep50_at_1_h [m]"
    gate_doc = json.loads(run("gate", THREE, "--require", "horizontal CEP50 <= 10 nmi @ 1 h", "--format", "json",
                              "--require", "north <= 10 nmi @ 1 h").stdout)
    assert float(first.split(",")[1]) > 0 and gate_doc["requirements"][-2]["statistic"] == "CEP50"
    r = run("sweep", PAPER, "--vary", "pendulum.unbalance=0.1 kg*m", "--metric", "horizontal CEP50 @ 1 h")
    assert r.returncode == 2 and "needs a three-axis model" in r.stderr
