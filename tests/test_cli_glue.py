"""Issue 9, the glue: each command-line defect with the test that would have caught it.

Click's ``CliRunner`` on ``errbudget.cli.cli`` (the group maps errors to exit codes itself, so
in-process runs see what the console script does); a real subprocess where the process matters
(a full device or a closed file descriptor 1).
"""

from __future__ import annotations

import dataclasses
import json
import os
import pathlib
import stat
import subprocess
import sys
import threading
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from click.testing import CliRunner

from errbudget.cli import cli
from errbudget.errors import InputError

ROOT = pathlib.Path(__file__).resolve().parents[1]
ENV = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1",
       "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}


def invoke(*args, env=None):
    return CliRunner().invoke(cli, list(args), env=env, catch_exceptions=False)


def run(*args, **kwargs):
    """The real program in a subprocess (``python -m errbudget``, this checkout's package)."""
    if "stdout" not in kwargs and "stderr" not in kwargs:
        kwargs["capture_output"] = True
    return subprocess.run([sys.executable, "-m", "errbudget", *args], text=True, env=ENV, timeout=300,
                          cwd=ROOT, **kwargs)


def model_without_requirements(tmp_path, extra: str = "") -> pathlib.Path:
    text = (ROOT / "models" / "type1-paper.toml").read_text().split("# Accuracy requirements")[0]
    assert "[[requirements]]" not in text
    path = tmp_path / "noreq.toml"
    path.write_text(text + extra)
    return path


# ----------------------------------------------------------------------------- montecarlo --aligned

@pytest.mark.parametrize("model", ["type1-3axis", "type2-3axis"])
def test_montecarlo_aligned_three_axis(model):
    """Was: TypeError 'cannot unpack non-iterable InitialCondition object', exit 3."""
    r = invoke("montecarlo", model, "--aligned", "--runs", "200", "--at", "1h", "--format", "json")
    assert r.exit_code == 0, r.stderr
    data = json.loads(r.stdout)
    names = [row["name"] for row in data["sources"]]
    assert data["consistent"] is True
    joint = [n for n in names if n.startswith("initial misalignment (joint with")]
    assert len(joint) == 1, names
    # the correlated biases are simulated in the joint row, not twice
    from errbudget.alignment import budget_initial_condition
    from errbudget.model.modelfile import resolve

    _, ic = budget_initial_condition(resolve(model))
    assert ic.correlated and not set(ic.correlated) & set(names)


def test_budget_aligned_single_axis_name_clash(tmp_path):
    """Was: NameError (ModelError not imported), exit 3."""
    path = model_without_requirements(tmp_path, '\n[[sources]]\nname = "initial misalignment"\n'
                                                'acts_on = "initial_tilt"\nkind = "random_constant"\nvalue = "1 arcsec"\n')
    r = invoke("budget", str(path), "--aligned")
    assert r.exit_code == 2
    assert r.stdout == ""
    assert r.stderr == ("errbudget: sources: a source is already called 'initial misalignment'; "
                        "rename it to use --aligned\n")


# ----------------------------------------------------------------------------- allocate, several requirements

def _alloc(*args):
    r = invoke("allocate", *args, "--format", "json")
    assert r.exit_code == 0, r.stderr
    return json.loads(r.stdout)


def test_allocate_meets_every_requirement():
    """Was: only the last --require was used."""
    a, b = "nav_error <= 1 nmi @ 1 h", "nav_error <= 0.5 nmi @ 4 h"
    one, two, both = _alloc("-r", a), _alloc("-r", b), _alloc("-r", a, "-r", b)
    assert [c["requirement"] for c in both["requirements"]] == [a, b]
    for s1, s2, s in zip(one["sources"], two["sources"], both["sources"]):
        for key in ("alone_max", "allocated"):
            assert s[key] == pytest.approx(min(s1[key], s2[key]), rel=1e-12)
    for c in both["requirements"]:      # the joint allocation holds for each, equality for the binding one
        assert c["predicted_allocated_rad"] <= c["limit_rad"] * (1 + 1e-6)
    assert max(c["predicted_allocated_rad"] / c["limit_rad"] for c in both["requirements"]) <= 1 + 1e-6
    assert both["requirement"] in (a, b)
    assert both["met"] is False       # b fails with the magnitudes as they are
    # the order of the options does not matter
    swapped = _alloc("-r", b, "-r", a)
    assert [s["allocated"] for s in swapped["sources"]] == [s["allocated"] for s in both["sources"]]


def test_allocate_defaults_to_the_model_requirements():
    data = _alloc("type1-paper")
    assert [c["requirement"] for c in data["requirements"]] == [
        "nav_error <= 1 nmi @ 1 h", "nav_error <= 4 nmi @ 4 h", "nav_error <= 3 arcmin @ 1 h, 3 sigma"]


def test_allocate_without_any_requirement_exit_2(tmp_path):
    path = model_without_requirements(tmp_path)
    out = tmp_path / "out.md"
    r = invoke("allocate", str(path), "-o", str(out))
    assert r.exit_code == 2
    assert r.stdout == "" and not out.exists()
    assert "no requirement: give --require 'OUTPUT <= VALUE @ TIME' or a [[requirements]] array in the model " \
           "file ('type1-paper' has none)" in r.stderr


# ----------------------------------------------------------------------------- gate: errors reach CI

def _gate_error_files(tmp_path, *args, expect):
    junit, summary = tmp_path / "gate.xml", tmp_path / "summary.md"
    summary.write_text("earlier step\n")
    r = invoke("gate", *args, "--junit", str(junit), env={"GITHUB_STEP_SUMMARY": str(summary)})
    assert r.exit_code == expect, r.stderr
    assert r.stdout == ""
    message = r.stderr.removeprefix("errbudget: ").strip()
    root = ET.parse(junit).getroot()
    assert root.get("errors") == "1" and root.get("failures") == "0"
    (case,) = root.findall("./testsuite/testcase")
    error = case.find("error")
    assert error.get("message") == message
    text = summary.read_text()
    assert text.startswith("earlier step\n### errbudget gate: ")
    assert f"ERROR (exit {expect}" in text and message in text
    return case, message


def test_gate_input_error_writes_junit_and_summary(tmp_path):
    case, message = _gate_error_files(tmp_path, "type1-paper", "-r", "north <= 1 nmi @ 1 h", expect=2)
    assert case.get("name") == "errbudget gate: type1-paper"
    assert message == "requirement: unknown output 'north' in 'north <= 1 nmi @ 1 h'; expected one of nav_error"


def test_gate_bad_model_file_writes_junit(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("this is not toml [")
    case, message = _gate_error_files(tmp_path, str(bad), expect=2)
    assert case.get("name") == f"errbudget gate: {bad}" and str(bad) in message


def _patched_budget(monkeypatch, fill):
    import errbudget.ci.gate as gate          # the gate's own binding of the budget
    import errbudget.engine.budget as budget

    real = budget.run_budget

    def fake(model, times, **kwargs):
        result = real(model, times, **kwargs)
        rows = tuple(dataclasses.replace(c, rms=np.full_like(c.rms, fill)) for c in result.contributions)
        return dataclasses.replace(result, contributions=rows)

    monkeypatch.setattr(gate, "run_budget", fake)


@pytest.mark.parametrize("fill, words", [(np.nan, "is nan, not a finite number"),
                                         (np.inf, "is inf, not a finite number"),
                                         (0.0, "is exactly 0, which a model whose 6 sources are all nonzero")])
def test_gate_fails_closed(tmp_path, monkeypatch, fill, words):
    """A non-finite or impossible zero prediction is a numerical failure (exit 3), never a pass."""
    _patched_budget(monkeypatch, fill)
    case, message = _gate_error_files(tmp_path, "type1-paper", expect=3)
    assert words in message and "check the model's" in message and "a gate never passes on it" in message
    assert case.find("error").get("type") == "NumericalError"


def test_gate_zero_is_fine_when_the_model_can_give_zero(make_model):
    """A model with a zero-magnitude source may predict exactly 0: not an error."""
    from errbudget.ci.gate import evaluate
    from errbudget.model.requirements import parse_requirement

    m = make_model(sources=[{"name": "gyro", "acts_on": "float_torque", "kind": "random_constant",
                             "value": "0 deg/h"}])
    result = evaluate(m, [parse_requirement("nav_error <= 1 nmi @ 1 h")])
    assert result.passed and result.checks[0].predicted == 0


def test_gate_internal_error_writes_junit(tmp_path, monkeypatch):
    from errbudget.ci import gate

    def boom(model, reqs, **options):
        raise RuntimeError("bug")

    monkeypatch.setattr(gate, "evaluate", boom)
    junit = tmp_path / "gate.xml"
    r = invoke("gate", "type1-paper", "--junit", str(junit))
    assert r.exit_code == 3
    assert "errbudget: internal error (please report it)" in r.stderr
    error = ET.parse(junit).getroot().find("./testsuite/testcase/error")
    assert error.get("message") == "internal error: RuntimeError: bug"


# ----------------------------------------------------------------------------- output files

def test_output_onto_a_fifo_is_written_in_place(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    got = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_bytes()))
    reader.start()
    r = invoke("budget", "-o", str(fifo))
    reader.join(timeout=60)
    assert r.exit_code == 0, r.stderr
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)          # still a FIFO, not a regular file
    assert got and got[0].decode().startswith("# Error budget: type1-paper")


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() != 0, reason="mknod needs root")
def test_output_onto_a_device_as_root_keeps_the_device(tmp_path):
    """As root the rename would replace the device node: a private copy of /dev/null (1, 3)."""
    dev = tmp_path / "null"
    os.mknod(dev, stat.S_IFCHR | 0o666, os.makedev(1, 3))
    r = invoke("budget", "-o", str(dev))
    assert r.exit_code == 0, r.stderr
    st = os.lstat(dev)
    assert stat.S_ISCHR(st.st_mode) and st.st_rdev == os.makedev(1, 3)
    full = tmp_path / "full"
    os.mknod(full, stat.S_IFCHR | 0o666, os.makedev(1, 7))
    r = invoke("budget", "-o", str(full))
    assert r.exit_code == 2
    assert r.stderr == f"errbudget: output: cannot write {str(full)!r} (No space left on device)\n"
    assert stat.S_ISCHR(os.lstat(full).st_mode)


def test_output_through_a_symlink(tmp_path):
    target = tmp_path / "real" / "budget.md"
    target.parent.mkdir()
    target.write_text("old\n")
    os.chmod(target, 0o640)
    link = tmp_path / "link.md"
    link.symlink_to(target)
    r = invoke("budget", "-o", str(link))
    assert r.exit_code == 0, r.stderr
    assert link.is_symlink() and os.readlink(link) == str(target)
    assert target.read_text().startswith("# Error budget: type1-paper")
    assert stat.S_IMODE(os.stat(target).st_mode) == 0o640
    assert sorted(p.name for p in target.parent.iterdir()) == ["budget.md"]   # no temporary left


@pytest.mark.parametrize("via", ["same", "symlink", "hardlink"])
def test_output_onto_the_model_file_is_refused(tmp_path, via):
    model = tmp_path / "m.ins"   # a suffix that names no format: the suffix rule would refuse a .toml first
    model.write_text((ROOT / "models" / "type1-paper.toml").read_text())
    before = model.read_bytes()
    out = {"same": model, "symlink": tmp_path / "s.ins", "hardlink": tmp_path / "h.ins"}[via]
    if via == "symlink":
        out.symlink_to(model)
    elif via == "hardlink":
        os.link(model, out)
    r = invoke("budget", str(model), "--format", "md", "-o", str(out))
    assert r.exit_code == 2
    assert r.stderr == (f"errbudget: output: cannot write {str(out)!r}: it is an input of this command "
                        "(a model or record file); choose another output file\n")
    assert model.read_bytes() == before


def test_output_name_too_long(tmp_path):
    out = tmp_path / ("x" * 300 + ".md")
    r = invoke("budget", "-o", str(out))
    assert r.exit_code == 2
    assert r.stderr == f"errbudget: output: cannot write {str(out)!r} (File name too long)\n"


def test_output_name_at_the_length_limit(tmp_path):
    """A name that fits must not fail because the temporary file's name is longer."""
    out = tmp_path / ("x" * 252 + ".md")
    r = invoke("budget", "-o", str(out))
    assert r.exit_code == 0, r.stderr
    assert [p.name for p in tmp_path.iterdir()] == [out.name]


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
def test_stdout_on_a_full_device():
    with open("/dev/full", "w") as full:
        proc = run("budget", stdout=full, stderr=subprocess.PIPE)
    assert proc.returncode == 2
    assert proc.stderr == "errbudget: output: cannot write to stdout (No space left on device)\n"


def test_stdout_closed():
    proc = subprocess.run([sys.executable, "-m", "errbudget", "budget"], stderr=subprocess.PIPE, text=True,
                          env=ENV, cwd=ROOT, timeout=300, preexec_fn=lambda: os.close(1))
    assert proc.returncode == 2
    assert proc.stderr == "errbudget: output: cannot write to stdout: it is closed\n"


def test_gate_on_a_full_stdout_is_not_a_pass():
    """The verdict that cannot be printed must not end in exit 0."""
    with open("/dev/full", "w") as full:
        proc = run("gate", "type1-paper", stdout=full, stderr=subprocess.PIPE)
    assert proc.returncode == 2
    assert proc.stderr == "errbudget: output: cannot write to stdout (No space left on device)\n"


# ----------------------------------------------------------------------------- cost limits

def test_montecarlo_refuses_hours_of_work():
    r = invoke("montecarlo", "--runs", "1000000000")
    assert r.exit_code == 2 and r.stdout == ""
    assert r.stderr == ("errbudget: --runs: 1000000000 runs x 5 times x 25 states = 1.25e+11 state-steps, above "
                        "the limit of 3e+10 (about ten minutes on one core, see docs/montecarlo.md); reduce --runs "
                        "or raise the limit with --max-work\n")


def test_montecarlo_max_work_is_the_limit():
    r = invoke("montecarlo", "--runs", "100", "--at", "1h", "--max-work", "2499")   # 100 x 1 x 25 = 2500
    assert r.exit_code == 2 and "above the limit of 2.5e+03" in r.stderr
    r = invoke("montecarlo", "--runs", "100", "--at", "1h", "--max-work", "2500", "--format", "json")
    assert r.exit_code == 0, r.stderr


def test_sweep_refuses_a_peak_grid_above_its_memory_limit():
    r = invoke("sweep", "type1-3axis", "--vary", "tuning.mistuning=1e-3", "--metric", "peak north over 0..2000 h")
    assert r.exit_code == 2 and r.stdout == ""
    assert r.stderr == ("errbudget: --metric: the search grid of 'peak north over 0..2000 h' is 1440010 times x "
                        "65 states = 9.36e+07 state-times, above the limit of 5e+07 (about 1 GB of memory, see "
                        "docs/component-accuracy.md); shorten its window or raise the limit with --max-work\n")
    # --max-work raises it in proportion (the check alone: the sweep would take a minute)
    from errbudget.design.cost import check_sweep
    from errbudget.model.modelfile import resolve

    args = (resolve("type1-3axis"), ["tuning.mistuning=1e-3"], ["peak north over 0..2000 h"])
    check_sweep(*args, max_work=1e7 * 9.37e7 / 5e7)
    with pytest.raises(InputError, match="above the limit of 9.3e"):
        check_sweep(*args, max_work=1e7 * 9.3e7 / 5e7)


def test_sweep_work_counts_a_peak_grid_time_as_a_fiftieth():
    """A 12-point sweep of a 30-h peak on a three-axis model was refused as 'about ten minutes' (it takes
    some 16 s); a peak's grid time counts 1/50 of a general one, the ratio of their measured rates."""
    from errbudget.design.cost import MAX_SWEEP_WORK, state_count, sweep_work
    from errbudget.design.metrics import peak_grid
    from errbudget.model.modelfile import resolve

    model = resolve("type1-3axis")
    metrics = ["horizontal CEP50 @ 24 h", "peak horizontal CEP95 over 0..30 h"]
    varies = ["tuning.mistuning=0,1e-4,1e-3,1e-2", "tuning.lag=0 s,0.1 s,1 s"]
    work, how, option = sweep_work(model, varies, metrics)
    grid, states = len(peak_grid(0.0, 30 * 3600.0)), state_count(model)
    assert grid == 30 * 720 + 10 and work == pytest.approx(12 * (1 + grid / 50) * states, rel=1e-15)
    assert work < MAX_SWEEP_WORK and option == "--metric"   # 433 metric times against 12 points
    assert how == f"12 grid points x (1 + {grid} peak-grid times / 50) metric times x {states} states"


def test_sweep_over_the_motion_of_a_three_axis_model():
    r = invoke("sweep", "type2-3axis", "--vary", "motion.speed=0 knot,10 knot", "--vary", "motion.course=90 deg",
               "--metric", "north @ 2 h", "--format", "csv")
    assert r.exit_code == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0].startswith("motion_speed [m/s],motion_course [deg],north_at_2_h [rad]") and len(lines) == 3
    values = [[float(x) for x in line.split(",")[:2]] for line in lines[1:]]
    assert values == [[0.0, 90.0], [pytest.approx(10 * 1852 / 3600, rel=1e-14), 90.0]]   # knots in m/s, deg
    r = invoke("sweep", "type1-paper", "--vary", "motion.speed=1 m/s", "--metric", "nav_error @ 1 h")
    assert r.exit_code == 2 and r.stdout == "" and len(r.stderr.splitlines()) == 1
    assert r.stderr.startswith("errbudget: motion.speed: a single-axis model (type1) has no [motion]")


def test_sweep_refuses_many_peaks_naming_vary():
    values = ",".join(f"{v:g}" for v in np.geomspace(1e-4, 1e-2, 1000))
    r = invoke("sweep", "--vary", f"tuning.mistuning={values}", "--metric", "peak nav_error over 0..30 h")
    assert r.exit_code == 2 and r.stdout == ""
    assert r.stderr.startswith("errbudget: --vary: 1000 grid points x (0 + 21610 peak-grid times / 50) metric times "
                               "x 25 states = 1.08e+07 state-times, above the limit of 1e+07")


def test_sweep_refuses_a_large_grid_naming_vary():
    values = ",".join(f"{v:g}" for v in np.geomspace(1e-4, 1e-2, 500))
    r = invoke("sweep", "--vary", f"tuning.mistuning={values}", "--vary", "tuning.lag=0 s,1 s",
               "--metric", "nav_error @ 1 h", "--max-work", "1000")
    assert r.exit_code == 2
    assert r.stderr.startswith("errbudget: --vary: 1000 grid points x 1 metric times x 25 states = 2.5e+04")


# ----------------------------------------------------------------------------- report: one complete run

@pytest.fixture
def small_publish(tmp_path, monkeypatch):
    """publish() with one model, no tables and no plots (fast)."""
    import errbudget.report as pub
    import errbudget.design.paper_tables

    monkeypatch.setattr(errbudget.design.paper_tables, "report_tables", lambda ids=None: ())
    models = tmp_path / "models"
    models.mkdir()
    (models / "type2-paper.toml").write_text((ROOT / "models" / "type2-paper.toml").read_text())
    return lambda out: pub.publish(out, models_dir=models, plots=False)


def _snapshot(folder: pathlib.Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_report_crash_half_way_leaves_the_old_report(tmp_path, monkeypatch, small_publish):
    out = tmp_path / "out"
    small_publish(out)
    (out / "notes.txt").write_text("mine")
    before = _snapshot(out)
    import errbudget.report as render     # the report's own binding of the writer

    real = render.allocations_markdown

    def crash(*args, **kwargs):   # after the budgets and the allocation CSV of the new run are written
        real(*args, **kwargs)
        raise KeyboardInterrupt

    monkeypatch.setattr(render, "allocations_markdown", crash)
    with pytest.raises(KeyboardInterrupt):
        small_publish(out)
    assert _snapshot(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["models", "out"]   # no staging folder left


def test_report_crash_in_the_swap_restores_the_old_report(tmp_path, monkeypatch, small_publish):
    """Where the folders cannot be exchanged in one call: a failed second rename puts the old one back."""
    import errbudget.report as pub

    out = tmp_path / "out"
    small_publish(out)
    before = _snapshot(out)
    monkeypatch.setattr(pub, "_exchange", lambda a, b: False)
    real_rename, calls = os.rename, []

    def rename(src, dst):
        calls.append((src, dst))
        if len(calls) == 2:       # the new folder into place
            raise OSError(28, "No space left on device")
        real_rename(src, dst)

    monkeypatch.setattr(os, "rename", rename)
    with pytest.raises(OSError):
        small_publish(out)
    assert _snapshot(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["models", "out"]


@pytest.mark.parametrize("exchange", [True, False], ids=["exchange", "two-renames"])
def test_report_replaces_the_whole_folder(tmp_path, monkeypatch, small_publish, exchange):
    import errbudget.report as pub

    if not exchange:
        monkeypatch.setattr(pub, "_exchange", lambda a, b: False)
    out = tmp_path / "out"
    small_publish(out)
    (out / "budgets" / "removed-model.csv").write_text("x\n")
    (out / "budgets" / "type2-paper.md").write_text("half-written\n")
    (out / "notes.txt").write_text("mine")
    os.chmod(out, 0o750)
    old_inode = os.stat(out).st_ino
    result = small_publish(out)
    assert os.stat(out).st_ino != old_inode                 # a new folder was swapped in
    assert stat.S_IMODE(os.stat(out).st_mode) == 0o750
    files = _snapshot(out)
    assert sorted(files) == sorted([*result.files, "notes.txt"])
    assert files["notes.txt"] == b"mine" and files["budgets/type2-paper.md"] != b"half-written\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["models", "out"]


def test_report_swap_exchanges_in_one_call_on_linux(tmp_path):
    import errbudget.report as pub

    if not sys.platform.startswith("linux"):
        pytest.skip("renameat2 is Linux-only")
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    (a / "x").write_text("a")
    (b / "x").write_text("b")
    if not pub._exchange(a, b):
        pytest.skip("this file system cannot exchange")
    assert (a / "x").read_text() == "b" and (b / "x").read_text() == "a"


def test_report_refuses_the_current_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    r = invoke("report", "--out-dir", ".")
    assert r.exit_code == 2
    assert r.stderr.startswith("errbudget: out-dir: expected a folder of its own for the report, found '.'")


def test_sweep_work_counts_a_filtered_metric_by_its_filter_times(tmp_path):
    """A filtered peak runs the filter on its own grid (16 points a fix interval, at least every 5 s) and through
    every fix, at each grid point: it was counted as a fast peak grid (1/50), and 400 points of a day with fixes
    every minute (about 24 minutes) passed. Counted by hand: grid times + 3 per fix, each 1/15 of a time."""
    from errbudget.design.cost import MAX_SWEEP_WORK, check_sweep, state_count, sweep_work
    from errbudget.model.modelfile import resolve

    path = tmp_path / "fixed.toml"
    path.write_text((ROOT / "models" / "type2-3axis.toml").read_text()
                    + '\n[[fixes]]\noutputs = ["north", "east"]\nsd = "50 m"\ninterval = "1 min"\n')
    model = resolve(str(path))
    states = state_count(model)
    grid = 24 * 720 + 10               # every 5 s (1 min / 16 is shorter) over 0..24 h, 9 early points and 24 h
    varies = ["tuning.mistuning=0,1e-3", "sources.gyro bias z (down).value=0.01 deg/h,0.02 deg/h"]
    work, how, option = sweep_work(model, varies, ["filtered peak north over 0..24 h", "north @ 1 h"])
    filt = grid + 3 * 1440                               # fixes at 1, 2, ... 1440 min
    assert work == pytest.approx(2 * 1 * states + 4 * filt / 15 * states, rel=1e-12)
    assert how == (f"2 plant points (of 4 grid points) x 1 metric times x {states} states + 4 grid points x "
                   f"(0 + {filt} filter times / 15) metric times x {states} states") and option == "--metric"
    # the fix interval swept: the mean over its values (1 min: 1440 fixes to 24 h; 10 min: 144)
    work, _, _ = sweep_work(model, ["fixes.interval=1 min,10 min"], ["filtered north @ 24 h"])
    assert work == pytest.approx(2 * (1 + 3 * (1440 + 144) / 2) / 15 * states, rel=1e-12)
    with pytest.raises(InputError, match="400 grid points x"):
        check_sweep(model, [f"tuning.mistuning={','.join(str(i * 1e-6) for i in range(400))}"],
                    ["filtered peak north over 0..24 h"])
    assert work < MAX_SWEEP_WORK
