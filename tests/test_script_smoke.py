"""Smoke tests of the real program: ``python -m errbudget`` in a fresh process, a few commands.

Everything else about the command line runs in-process (clihelpers.run, click's ``CliRunner``); these
check that the script itself starts, maps exit codes through ``sys.exit`` and keeps stdout and stderr
apart. Never through PATH: ``sys.executable -m errbudget`` with this checkout first on PYTHONPATH.

One success on stdout (budget), one input error through ``sys.exit`` (gate), and progress on stderr
beside data on stdout with a plot beside them (filter: filterpy and matplotlib's Agg canvas imported in a
fresh process, where an import that leans on another module's having run first would fail). Each fresh
process costs a second or two of CPU, so the other commands run in-process only (test_cli*.py,
test_montecarlo.py for montecarlo's progress, test_alignment_cli.py, test_publish.py for ``report``).
The processes are started together when the module begins (on two cores they overlap) and each test waits
for its own. Other real-process checks live where the process is the point: test_cli_glue.py (a full
device, a closed stdout), test_plot.py (a fresh interpreter's imports), test_cli_robust.py (the benchmark
script).
"""

from __future__ import annotations

import json
import os
import pathlib
import subprocess
import sys
import tomllib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
ENV = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1",
       "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
NAN_MODEL = (ROOT / "models" / "type1-3axis.toml").read_text(encoding="utf-8").replace(
    "ellipticity = 0.0", "ellipticity = nan", 1)


def commands(tmp: pathlib.Path) -> dict[str, list[str]]:
    """The argument lists, by test name (files they read or write are under ``tmp``)."""
    (tmp / "nan.toml").write_text(NAN_MODEL, encoding="utf-8")
    return {
        "budget": ["budget"],
        "gate": ["gate", str(tmp / "nan.toml")],
        "filter": ["--verbose", "filter", "--fix", "nav_error 100 m every 30 min", "--at", "1h", "--format", "json",
                   "--plot", str(tmp / "sawtooth.svg")],
    }


class Finished:
    def __init__(self, proc: subprocess.Popen):
        self.stdout, self.stderr = proc.communicate(timeout=300)
        self.returncode = proc.returncode


@pytest.fixture(scope="module")
def script(tmp_path_factory):
    """Start every command at once; ``script(name)`` waits for that one and returns its result."""
    tmp = tmp_path_factory.mktemp("smoke")
    procs = {name: subprocess.Popen([sys.executable, "-m", "errbudget", *args], cwd=ROOT, env=ENV, text=True,
                                    stdout=subprocess.PIPE, stderr=subprocess.PIPE)
             for name, args in commands(tmp).items()}
    done: dict[str, Finished] = {}

    def wait(name: str) -> Finished:
        if name not in done:
            done[name] = Finished(procs[name])
        return done[name]

    wait.tmp = tmp
    yield wait
    for proc in procs.values():
        if proc.poll() is None:
            proc.kill()
            proc.communicate()


def test_console_script_entry_point_is_main():
    """What ``pip install`` turns into the ``errbudget`` script (no PATH look-up here)."""
    from errbudget.cli import main

    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]["scripts"]
    module, _, name = scripts["errbudget"].partition(":")
    assert getattr(__import__(module, fromlist=[name]), name) is main


def test_budget(script):
    r = script("budget")
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""
    assert "# Error budget: type1-paper (type1)" in r.stdout and "| gyro random drift |" in r.stdout


def test_gate_bad_model_exit_2_one_line(script):
    r = script("gate")
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.strip() == f"errbudget: {script.tmp / 'nan.toml'}: earth.ellipticity: expected a finite value, found nan"


def test_filter_json_on_stdout_progress_on_stderr(script):
    r = script("filter")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["phases"] == ["before", "after", "before", "after"] and doc["outputs"] == ["nav_error"]
    assert "errbudget: filtering: 100%" in r.stderr
    assert (script.tmp / "sawtooth.svg").read_text().lstrip().startswith("<?xml")
