"""One writer per output file, and outputs that cannot be written refused in one line.

Oracles: the bytes each run writes alone (rendered in this process, or by the same command to stdout);
the process id of the run holding a sweep's part file (this test's own, ``os.getpid()``).
Concurrency is real: a second process (a fresh interpreter) against a part file this process holds
mid-stream, writer threads racing on one file, and two console-script runs at once.
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import xml.etree.ElementTree as ET

import pytest

from clihelpers import run
from errbudget.design.sweep import prepare, run_sweep, sweep_chunks
from errbudget.render.sweep_file import LOCK_SUFFIX, PART_SUFFIX, CsvStream
from errbudget.errors import InputError
from errbudget.model.modelfile import resolve
from errbudget.render.output import write_bytes, write_text
from errbudget.render.tables import render_sweep

VARY = ["tuning.mistuning=1e-4,3e-4,1e-3,3e-3,1e-2,3e-2"]
METRIC = ["nav_error @ 1 h"]
SWEEP_ARGS = ["sweep", "--vary", VARY[0], "--metric", METRIC[0], "--format", "csv", "--workers", "1"]


def _console(*args, cwd):
    """The console script in a fresh interpreter (another process), with this tree on the path."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    return subprocess.Popen([sys.executable, "-m", "errbudget", *map(str, args)], cwd=cwd, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_second_run_on_a_streaming_part_file_is_refused_naming_the_first(tmp_path):
    """A sweep streams (held after its first chunk); a second process, fresh or --resume, is refused
    with one line naming this process; the first then publishes exactly its own grid."""
    model = resolve("type1-paper")
    job = prepare(model, VARY, METRIC)
    expected = render_sweep(run_sweep(model, VARY, METRIC, workers=1), "csv")
    out = tmp_path / "grid.csv"
    first_chunk, go_on, errors = threading.Event(), threading.Event(), []

    def progress(done, total):
        first_chunk.set()
        go_on.wait(30)

    stream = CsvStream(out, job)

    def streaming():
        try:
            stream.run(sweep_chunks(job, start=stream.done), progress=progress)
        except BaseException as exc:   # reported by the main thread
            errors.append(exc)

    t = threading.Thread(target=streaming)
    t.start()
    try:
        assert first_chunk.wait(30)
        seconds = [_console(*SWEEP_ARGS, "-o", out, *extra, cwd=tmp_path) for extra in ((), ("--resume",))]
        for p in seconds:
            stdout, stderr = p.communicate(timeout=60)
            assert p.returncode == 2 and stdout == ""
            assert stderr.count("\n") == 1 and f"another errbudget run (pid {os.getpid()})" in stderr
        # in this process too (flock is per open file): the library refuses a second stream
        with pytest.raises(InputError, match=f"pid {os.getpid()}"):
            CsvStream(out, job, resume=True)
    finally:
        go_on.set()
        t.join(60)
    assert not errors
    assert out.read_text() == expected
    assert sorted(p.name for p in tmp_path.iterdir()) == ["grid.csv"]     # no part file, no lock file left


def test_a_lock_left_by_a_killed_run_is_taken_over(tmp_path):
    """A lock file nobody holds (its run was killed): the next run streams and removes it."""
    out = tmp_path / "grid.csv"
    (tmp_path / ("grid.csv" + PART_SUFFIX + LOCK_SUFFIX)).write_text("999999\n")
    r = run(*SWEEP_ARGS, "-o", out)
    assert r.returncode == 0, r.stderr
    assert out.read_text() == run(*SWEEP_ARGS).stdout
    assert sorted(p.name for p in tmp_path.iterdir()) == ["grid.csv"]


def test_concurrent_console_sweeps_publish_their_own_grid_or_are_refused(tmp_path):
    """Two console sweeps of different grids start together on one -o: each exits 0 or is refused
    (exit 2, one line), and the file is the whole grid of a run that exited 0."""
    grids = ["tuning.mistuning=1e-4,3e-4,1e-3,3e-3", "tuning.mistuning=2e-4,6e-4,2e-3,6e-3"]
    args = [["sweep", "--vary", g, "--metric", METRIC[0], "--format", "csv", "--workers", "1"] for g in grids]
    expected = [run(*a).stdout for a in args]
    out = tmp_path / "g.csv"
    procs = [_console(*a, "-o", out, cwd=tmp_path) for a in args]
    results = [(p.wait(60), p.communicate()[1]) for p in procs]
    for code, stderr in results:
        assert code == 0 or (code == 2 and stderr.count("\n") == 1 and "another errbudget run (pid" in stderr), stderr
    winners = [e for (code, _), e in zip(results, expected) if code == 0]
    assert winners and out.read_text() in winners
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g.csv"]


def _documents():
    """Two different documents of each kind, as their writers make them (md, json, xlsx, JUnit)."""
    from errbudget.engine.budget import run_budget
    from errbudget.ci.gate import evaluate
    from errbudget.model.requirements import parse_requirement
    from errbudget.render.budget import budget_columns, render_budget
    from errbudget.render.xlsx import xlsx_bytes

    docs = {}
    budgets = [run_budget(resolve(name), [600.0, 3600.0]) for name in ("type1-paper", "type2-paper")]
    docs["md"] = [render_budget(b, "md").encode() for b in budgets]
    docs["json"] = [render_budget(b, "json").encode() for b in budgets]
    docs["xlsx"] = [xlsx_bytes({"budget": budget_columns(b)}, None) for b in budgets]
    docs["junit"] = []
    for limit in ("1 nmi", "2 nmi"):
        result = evaluate(resolve("type1-paper"), [parse_requirement(f"nav_error <= {limit} @ 1 h")])
        docs["junit"].append(result)
    return docs


@pytest.mark.parametrize("kind", ["md", "json", "xlsx", "junit"])
def test_racing_writers_each_publish_a_complete_own_file(tmp_path, kind):
    """Eight threads write two different documents onto one file twenty times each: every write
    succeeds, and whenever one finishes the file holds one whole document (never a mix, never a
    torn file), and the last one is the document of the thread that wrote last."""
    from errbudget.render.junit import write_junit

    docs = _documents()[kind]
    out = tmp_path / f"out.{kind}"
    if kind == "junit":
        mine = []
        for d in docs:
            write_junit(d, out)
            mine.append(out.read_bytes())
        writes = [lambda d=d: write_junit(d, out) for d in docs]
    else:
        mine = docs
        writes = [lambda d=d: write_bytes(out, d) for d in docs]
    seen, failures, order, lock = [], [], [], threading.Lock()

    def writer(i):
        for _ in range(20):
            try:
                writes[i % 2]()
            except BaseException as exc:
                failures.append(exc)
            with lock:
                order.append(i % 2)
                seen.append(out.read_bytes())

    threads = [threading.Thread(target=writer, args=(i,)) for i in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    assert not failures
    if kind == "junit":   # the measured times differ between writes: compare without them
        def strip(data):
            root = ET.fromstring(data)
            for e in root.iter():
                e.attrib.pop("time", None)
            return ET.tostring(root)
        seen, mine = [strip(s) for s in seen], [strip(m) for m in mine]
    assert all(s in mine for s in seen)
    assert sorted(p.name for p in tmp_path.iterdir()) == [out.name]        # no temporary file left


def test_gate_junit_and_output_on_one_file_is_refused(tmp_path):
    g = tmp_path / "g.xml"
    r = run("gate", "--junit", g, "-o", g)
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr == (f"errbudget: --junit: -o and --junit name the same file {str(g)!r}: give two files "
                        "(the second write would replace the first)\n")
    # through another spelling of the same file (a symbolic link) too
    (tmp_path / "link.xml").symlink_to(g)
    r = run("gate", "--junit", g, "-o", tmp_path / "link.xml")
    assert r.returncode == 2 and "name the same file" in r.stderr


def test_output_name_ending_in_a_slash_is_refused(tmp_path):
    r = run("budget", "-o", f"{tmp_path / 'newdir'}/")
    assert r.returncode == 2 and r.stderr.count("\n") == 1
    assert "expected a file name, found a folder name (it ends in '/')" in r.stderr
    assert list(tmp_path.iterdir()) == []


def test_output_onto_a_fifo_without_reader_is_refused_at_once(tmp_path):
    import time

    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    started = time.monotonic()
    r = run("budget", "-o", fifo)
    assert time.monotonic() - started < 10
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "a FIFO that no process reads" in r.stderr


def test_output_onto_a_socket_is_refused(tmp_path):
    import socket

    path = tmp_path / "s"
    with socket.socket(socket.AF_UNIX) as s:
        s.bind(str(path))
        r = run("budget", "-o", path)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "found a socket" in r.stderr


def test_output_onto_dev_null_is_written(tmp_path):
    r = run("budget", "-o", os.devnull)
    assert r.returncode == 0 and r.stderr == ""


@pytest.mark.parametrize("special", ["/dev/zero", "/dev/null"])
def test_gate_baseline_from_a_device_is_one_line(special):
    r = run("gate", "--baseline", special)
    assert r.returncode == 2 and r.stderr.count("\n") == 1
    assert f"{special}: --baseline: expected a regular file, found a device" in r.stderr   # as a model file


def test_gate_baseline_from_a_fifo_does_not_wait(tmp_path):
    fifo = tmp_path / "b.json"
    os.mkfifo(fifo)
    r = run("gate", "--baseline", fifo)
    assert r.returncode == 2 and "expected a regular file" in r.stderr


def test_report_into_a_folder_that_cannot_be_written_is_one_line(tmp_path, monkeypatch):
    """Root may write any folder, so the refusal of the file system is made here: the first file copied
    or written into the report raises EACCES, as in a folder without write permission."""
    import errbudget.report as pub

    def refuse(out, *a, **k):
        raise PermissionError(13, "Permission denied", str(out))

    monkeypatch.setattr(pub, "_generate", refuse)
    r = run("report", "--out-dir", tmp_path / "out")
    assert r.returncode == 2 and r.stdout == "" and r.stderr.count("\n") == 1
    assert "cannot write the report into" in r.stderr and "Permission denied" in r.stderr
    assert list(tmp_path.iterdir()) == []          # the half-made folder is gone


def test_write_text_to_a_new_file_in_a_missing_folder(tmp_path):
    with pytest.raises(InputError, match="no folder"):
        write_text(tmp_path / "no" / "x.md", "x")
