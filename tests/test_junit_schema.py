"""The gate's JUnit XML against the schema Jenkins' xunit plugin validates with (junit-10.xsd).

Oracle: tests/data/junit-10.xsd, the plugin's own schema (its provenance is in the file's first
comment), checked with the xmlschema package; and the wall-clock time of the run around the gate for
the ``time`` attributes (they are measured, so they lie between 0 and the run's own duration).
"""

from __future__ import annotations

import pathlib
import re
import time
import xml.etree.ElementTree as ET

import pytest

from clihelpers import run
from errbudget.model.files import shipped_models

xmlschema = pytest.importorskip("xmlschema")

SCHEMA = pathlib.Path(__file__).parent / "data" / "junit-10.xsd"


@pytest.fixture(scope="module")
def schema():
    return xmlschema.XMLSchema(str(SCHEMA))


def _without_requirements(tmp_path) -> pathlib.Path:
    """A copy of the type-1 model with no [[requirements]] (a gate of several models skips it)."""
    text = shipped_models()["type1-paper"].read_text()
    head = text.split("[[requirements]]", 1)[0]
    path = tmp_path / "norequirements.toml"
    path.write_text(head.replace('name = "type1-paper"', 'name = "norequirements"'))
    return path


def _failing(tmp_path) -> pathlib.Path:
    """A copy of the type-1 model whose first requirement (1 nmi at 1 h) is 1 m: it fails."""
    text = shipped_models()["type1-paper"].read_text()
    path = tmp_path / "failing.toml"
    path.write_text(text.replace('name = "type1-paper"', 'name = "failing"').replace('limit = "1 nmi"', 'limit = "1 m"'))
    return path


def _gate(tmp_path, *args):
    junit = tmp_path / "gate.xml"
    started = time.perf_counter()
    r = run("gate", *args, "--junit", junit)
    return r, junit, time.perf_counter() - started


def test_the_schema_rejects_what_it_should(schema):
    """The schema itself bites on the two defects it was brought in for."""
    ok = '<testsuites name="g" tests="1" failures="0" errors="0" time="0.5"><testsuite name="s" tests="1" ' \
         'failures="0" errors="0" skipped="1" time="0.5"><testcase name="c" time="0.5"><skipped/></testcase>' \
         '</testsuite></testsuites>'
    assert schema.is_valid(ok)
    assert not schema.is_valid(ok.replace('<testsuites name="g"', '<testsuites name="g" skipped="1"'))
    assert not schema.is_valid(ok.replace('time="0.5"', 'time="1e-05"', 1))


def test_gate_with_a_skipped_model_and_a_failure_is_valid_junit(tmp_path, schema):
    model = _without_requirements(tmp_path)
    r, junit, elapsed = _gate(tmp_path, "type1-paper", _failing(tmp_path), model)
    assert r.returncode == 1, r.stderr
    schema.validate(str(junit))
    root = ET.parse(junit).getroot()
    assert "skipped" not in root.attrib
    suites = root.findall("testsuite")
    assert [s.get("skipped") for s in suites] == ["0", "0", "1"]
    assert [s.get("failures") for s in suites] == ["0", "1", "0"]
    assert root.get("tests") == str(sum(int(s.get("tests")) for s in suites))
    # real times: every suite that ran a budget took some, none more than the whole run
    times = [float(s.get("time")) for s in suites]
    assert all(re.fullmatch(r"\d+\.\d{3}", s.get("time")) for s in root.iter() if s.get("time") is not None)
    assert times[0] > 0 and times[1] > 0 and sum(times) <= elapsed
    assert float(root.get("time")) == pytest.approx(sum(times), abs=2e-3)
    for s in suites:
        cases = [float(c.get("time")) for c in s.findall("testcase")]
        assert sum(cases) == pytest.approx(float(s.get("time")), abs=1e-3 * len(cases))


def test_gate_against_a_baseline_is_valid_junit(tmp_path, schema):
    base = tmp_path / "base.json"
    assert run("gate", "type1-paper", "--format", "json", "-o", base).returncode == 0
    r, junit, _ = _gate(tmp_path, "type1-paper", "--baseline", base)
    assert r.returncode == 0, r.stderr
    schema.validate(str(junit))


@pytest.mark.parametrize("args", [("--require", "nav_error <= 1 parsec @ 1 h"), ("nosuchmodel",)],
                         ids=["bad-requirement", "no-model"])
def test_gate_error_is_valid_junit(tmp_path, schema, args):
    r, junit, elapsed = _gate(tmp_path, *args)
    assert r.returncode == 2
    schema.validate(str(junit))
    root = ET.parse(junit).getroot()
    assert root.find("./testsuite/testcase/error") is not None
    assert 0 <= float(root.get("time")) <= elapsed
