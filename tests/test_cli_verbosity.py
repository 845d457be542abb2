"""Global ``--quiet`` and ``--verbose``; progress on stderr (never stdout) for sweep, allocate --param and report."""

import re

import pytest

import errbudget.cli.common as cli_ci
from errbudget.cli.common import DelayedProgress

from clihelpers import run

SWEEP = ("sweep", "type1-paper", "--vary", "tuning.mistuning=1e-3,2e-3,3e-3,4e-3", "--metric", "nav_error @ 1 h",
         "--format", "csv", "--jobs", "1")
STEP = re.compile(r"errbudget: \[ *\d+\.\d{3} s\] .+")


def test_verbose_prints_steps_with_times_on_stderr_only():
    quiet, verbose = run("budget", "--format", "csv"), run("--verbose", "budget", "--format", "csv")
    assert verbose.returncode == 0
    assert verbose.stdout == quiet.stdout                       # data unchanged
    lines = verbose.stderr.splitlines()
    assert lines and all(STEP.fullmatch(line) for line in lines), verbose.stderr
    assert "loaded model 'type1-paper'" in verbose.stderr and "wrote csv to stdout" in verbose.stderr
    assert quiet.stderr == ""


def test_quiet_and_verbose_exclude_each_other():
    r = run("--quiet", "--verbose", "budget")
    assert r.returncode == 2 and "--quiet and --verbose exclude each other" in r.stderr


def test_quiet_drops_notes_but_not_errors(tmp_path):
    r = run("validate", "type1-paper")
    assert "note:" in r.stderr
    q = run("-q", "validate", "type1-paper")
    assert q.returncode == 0 and "note:" not in q.stderr and "valid" in q.stderr   # the verdict stays
    r = run("-q", "tables", "--table", "1.1", "--out-dir", tmp_path / "t")
    assert r.returncode == 0 and r.stderr == ""
    r = run("-q", "budget", "no-such-model.toml")
    assert r.returncode == 2 and "no-such-model.toml" in r.stderr


def test_sweep_progress_on_stderr(monkeypatch):
    monkeypatch.setattr(cli_ci, "PROGRESS_DELAY", 0.0)
    plain = run(*SWEEP)
    assert plain.returncode == 0
    assert plain.stderr.splitlines() == [f"errbudget: sweeping 4 grid points: {p}%" for p in (20, 50, 70, 100)]
    quiet = run("--quiet", *SWEEP)
    assert quiet.stderr == "" and quiet.stdout == plain.stdout


def test_quick_runs_print_no_progress():
    r = run(*SWEEP)                       # well under PROGRESS_DELAY
    assert r.returncode == 0 and r.stderr == ""


def test_allocate_param_progress(monkeypatch):
    monkeypatch.setattr(cli_ci, "PROGRESS_DELAY", 0.0)
    r = run("allocate", "type1-paper", "--require", "nav_error <= 1 nmi @ 1 h", "--require",
            "nav_error <= 2 nmi @ 2 h", "--param", "tuning.mistuning", "--format", "csv")
    assert r.returncode == 0, r.stderr
    assert r.stderr.splitlines() == ["errbudget: allocating 1 parameters for 2 requirements: 50%",
                                     "errbudget: allocating 1 parameters for 2 requirements: 100%"]
    assert "errbudget" not in r.stdout


def test_report_progress(monkeypatch, tmp_path):
    import pathlib
    import shutil

    import errbudget.design.paper_tables
    import errbudget.report

    monkeypatch.setattr(cli_ci, "PROGRESS_DELAY", 0.0)
    monkeypatch.setattr(errbudget.design.paper_tables, "report_tables", lambda ids=None: ())
    monkeypatch.setattr(errbudget.report, "plot_model", lambda m, path, **kw: pathlib.Path(path).write_bytes(b""))
    models = tmp_path / "models"
    models.mkdir()
    shutil.copy(pathlib.Path(__file__).resolve().parent.parent / "models" / "type2-paper.toml", models)
    r = run("report", "--out-dir", tmp_path / "out", "--models", models)
    assert r.returncode == 0, r.stderr
    assert r.stderr.splitlines()[:-1] == ["errbudget: writing the report: 50%", "errbudget: writing the report: 100%"]
    assert re.fullmatch(r"errbudget: wrote \d+ files to .*", r.stderr.splitlines()[-1])
    q = run("-q", "report", "--out-dir", tmp_path / "out", "--models", models)
    assert q.returncode == 0 and q.stderr == ""


def test_delayed_progress_waits(monkeypatch):
    import io

    clock = iter([0.0, 1.0, 3.0, 4.0])
    monkeypatch.setattr(cli_ci.time, "perf_counter", lambda: next(clock))
    bar = DelayedProgress("x", delay=2.0)
    bar.bar.stream = io.StringIO()
    bar(1, 4)       # t = 1 s: nothing
    bar(2, 4)       # t = 3 s: drawn
    bar(4, 4)
    assert bar.bar.stream.getvalue().splitlines() == ["errbudget: x: 50%", "errbudget: x: 100%"]


@pytest.mark.parametrize("shell", ["bash", "zsh", "fish"])
def test_shell_completion_script(shell):
    r = run(env={"_ERRBUDGET_COMPLETE": f"{shell}_source"})
    assert r.returncode == 0
    assert "_ERRBUDGET_COMPLETE" in r.stdout


def test_completion_of_commands():
    r = run(env={"_ERRBUDGET_COMPLETE": "bash_complete", "COMP_WORDS": "errbudget di", "COMP_CWORD": "1"})
    assert r.returncode == 0 and "diff" in r.stdout
