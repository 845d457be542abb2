"""Sweeps and Monte Carlo on real Dask processes: a scheduler and two workers on localhost, and interrupts.

These start real processes (that is the point: a cluster, signals, orphans): a scheduler with two
workers in a process of its own (tests/dask_cluster.py), whose client is this process (clihelpers.run,
in-process, as are the oracles), and the commands that start a local cluster of their own (its workers
are processes) or are signalled, as subprocesses. Marked ``dask_processes``: ``-m "not dask_processes"`` deselects them; they
run by default. Oracle: the bytes of the same command run in one process (``--workers 1``).
"""

import json
import os
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest

from clihelpers import run

# one xdist group, the name conftest.py gives the tests of the module-scoped cluster: the tests that are
# Dask clients in this process (the cluster's, the unreachable scheduler, the quiet settings) run on one
# worker, which imports distributed (a second of CPU) once
pytestmark = [pytest.mark.dask_processes, pytest.mark.xdist_group("tests/test_dask_processes.py")]

ROOT = Path(__file__).resolve().parents[1]
SWEEP = ["sweep", "--vary", "tuning.mistuning=1e-3,1e-2", "--vary", "tuning.lag=0 s,1 s",
         "--vary", "sources.velocity step.value=20 m/s,400 m/s", "--metric", "nav_error @ 1 h",
         "--metric", "nav_error @ 4 h", "--format", "csv"]
MONTECARLO = ["montecarlo", "--runs", "3000", "--at", "1h", "--format", "json"]


def _env(**extra) -> dict:
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    env.pop("DASK_SCHEDULER_ADDRESS", None)
    env.update(extra)
    return env


def _errbudget(*args, env=None, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "errbudget", *map(str, args)], capture_output=True, text=True,
                          env=env or _env(), timeout=120, **kwargs)


@pytest.fixture(scope="module")
def scheduler(tmp_path_factory):
    """A real Dask scheduler and two workers, in one process of their own on localhost
    (tests/dask_cluster.py); yields the address."""
    folder = tmp_path_factory.mktemp("dask")
    with open(folder / "cluster.log", "w") as log:
        proc = subprocess.Popen([sys.executable, str(Path(__file__).with_name("dask_cluster.py")), str(folder)],
                                stdout=log, stderr=subprocess.STDOUT, env=_env(), cwd=folder,
                                start_new_session=True)
        try:
            end = time.monotonic() + 60
            while not (folder / "address").exists():
                if proc.poll() is not None or time.monotonic() > end:
                    raise AssertionError(f"no Dask cluster (exit {proc.poll()}): {(folder / 'cluster.log').read_text()}")
                time.sleep(0.05)
            yield (folder / "address").read_text()
        finally:
            # the cluster is only the fixture: a process that does not stop within seconds is killed
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGTERM)
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()


def _start(*args, env=None) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "errbudget", *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env or _env())


def _finish(proc: subprocess.Popen) -> subprocess.CompletedProcess:
    stdout, stderr = proc.communicate(timeout=120)
    return subprocess.CompletedProcess(proc.args, proc.returncode, stdout, stderr)


def test_sweep_and_montecarlo_on_a_cluster_are_the_local_bytes(scheduler, tmp_path, monkeypatch):
    # the embedded local cluster is a command of its own (its workers are its children); meanwhile this
    # process is the client of the scheduler's two worker processes, then computes the references alone
    mc_two = _start(*MONTECARLO, "--workers", "2")
    remote = run(*SWEEP, "--scheduler", scheduler, "-o", tmp_path / "remote.csv")
    assert remote.returncode == 0, remote.stderr
    assert f"on {scheduler}" in remote.stderr           # it ran there (the progress line names the cluster)
    monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", scheduler)   # the variable is the same as --scheduler
    mc_remote = run(*MONTECARLO)
    monkeypatch.delenv("DASK_SCHEDULER_ADDRESS")
    assert mc_remote.returncode == 0 and f"on {scheduler}" in mc_remote.stderr, mc_remote.stderr
    local = run(*SWEEP, "--workers", "1", "-o", tmp_path / "local.csv")
    assert local.returncode == 0 and local.stderr == "", local.stderr
    assert (tmp_path / "remote.csv").read_bytes() == (tmp_path / "local.csv").read_bytes()
    # Monte Carlo seed blocks too
    mc_local = run(*MONTECARLO, "--workers", "1")
    assert mc_local.returncode == 0 and mc_local.stderr == "", mc_local.stderr
    assert mc_remote.stdout == mc_local.stdout and json.loads(mc_local.stdout)["runs"] == 3000
    mc_two = _finish(mc_two)
    assert mc_two.returncode == 0 and "on 2 local workers" in mc_two.stderr, mc_two.stderr
    assert mc_two.stdout == mc_local.stdout


def test_unreachable_scheduler_is_one_line_exit_2(tmp_path):
    """In this process, so that it also shows that a failed connection leaves no thread behind."""
    import threading

    import dask

    before = set(threading.enumerate())
    with dask.config.set({"distributed.comm.timeouts.connect": "0.2s"}):   # (30 s by default)
        r = run(*SWEEP, "--scheduler", "tcp://127.0.0.1:9", "-o", tmp_path / "x.csv")
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.startswith("errbudget: scheduler: cannot reach the Dask scheduler at 'tcp://127.0.0.1:9'")
    assert len(r.stderr.splitlines()) == 1 and list(tmp_path.iterdir()) == []
    assert set(threading.enumerate()) == before


def test_local_cluster_is_made_with_its_quiet_settings(monkeypatch):
    """In this process, with stand-ins for LocalCluster and Client: both are made while
    LOCAL_CLUSTER_CONFIG is in effect (the nannies hand it to the worker processes), and the settings
    are Dask's again afterwards."""
    import dask
    import distributed

    from errbudget.engine import execution

    seen = []

    class Recording:
        def __init__(self, *args, **kwargs):
            seen.append({key: dask.config.get(key) for key in execution.LOCAL_CLUSTER_CONFIG})

    before = {key: dask.config.get(key) for key in execution.LOCAL_CLUSTER_CONFIG}
    monkeypatch.setattr(distributed, "LocalCluster", Recording)
    monkeypatch.setattr(distributed, "Client", Recording)
    client, cluster = execution._start(execution.Plan("local", 2))
    assert isinstance(client, Recording) and isinstance(cluster, Recording)
    assert seen == [execution.LOCAL_CLUSTER_CONFIG] * 2
    assert {key: dask.config.get(key) for key in execution.LOCAL_CLUSTER_CONFIG} == before != seen[0]


def _tagged(tag: str) -> list[int]:
    """Processes whose environment carries ``tag`` (the command and everything it started)."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                environ = (entry / "environ").read_bytes()
            except OSError:
                continue
            if f"ERRBUDGET_TEST_TAG={tag}".encode() in environ.split(b"\0"):
                found.append(int(entry.name))
    return found


def _gone(tag: str, timeout: float = 15.0) -> list[int]:
    end = time.monotonic() + timeout
    while (left := _tagged(tag)) and time.monotonic() < end:
        time.sleep(0.2)
    return left


POINTS = 40    # about 0.1 s each: the sweep is still running when it is interrupted or killed
VALUES = ",".join(f"{1e-4 * (1 + k):g}" for k in range(POINTS))
PEAK = "peak nav_error over 0..20 min"


def _start_long_sweep(out: Path, tag: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "errbudget", "sweep", "--vary", f"tuning.mistuning={VALUES}",
                             "--metric", PEAK, "--workers", "2", "--format", "csv",
                             "-o", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=_env(ERRBUDGET_TEST_TAG=tag), start_new_session=True,
                            preexec_fn=_default_sigint)


def _default_sigint() -> None:
    """In the child before exec: SIGINT to its default, so that Python installs its handler even when
    this test runs with SIGINT ignored (a background job of a shell without job control, as in some CI)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.skipif(not Path("/proc/self/environ").exists(), reason="needs /proc to find the children")
def test_ctrl_c_is_one_line_exit_130_no_orphans_and_resumable(tmp_path):
    tag = uuid.uuid4().hex
    out = tmp_path / "grid.csv"
    proc = _start_long_sweep(out, tag)
    first = proc.stderr.readline()                      # the first progress line: workers are computing
    assert first.startswith(f"errbudget: sweeping {POINTS} grid points on 2 local workers"), first
    assert len(_tagged(tag)) >= 3                       # the command, two workers (and the resource tracker)
    os.killpg(proc.pid, signal.SIGINT)                  # what Ctrl-C at a terminal does: the whole group
    stdout, rest = proc.communicate(timeout=60)
    lines = (first + rest).splitlines()
    assert proc.returncode == 130, rest
    assert stdout == "" and "Traceback" not in rest
    assert [x for x in lines if not x.startswith("errbudget: sweeping")] == [lines[-1]]
    assert lines[-1].startswith("errbudget: interrupted; ") and lines[-1].endswith("rerun with --resume to finish")
    assert _gone(tag) == []                             # no worker, no resource_tracker survives
    part = tmp_path / "grid.csv.part"
    assert part.exists() and not out.exists()
    # the part file is resumable: this sweep's header, then the first rows of the grid, each the bytes of
    # the same points computed here (--resume itself is tested in test_sweep_scale.py)
    from errbudget.design.sweep import prepare
    from errbudget.render.sweep_file import CsvStream
    from errbudget.model.modelfile import resolve

    job = prepare(resolve("type1-paper"), [f"tuning.mistuning={VALUES}"], [PEAK])
    done = CsvStream(out, job, resume=True).resumed
    assert 1 <= done < POINTS and f"{done} of {POINTS} grid points" in lines[-1]
    head = ",".join(VALUES.split(",")[:done])
    first_rows = run("sweep", "--vary", f"tuning.mistuning={head}", "--metric", PEAK, "--workers", "1", "--format", "csv")
    assert part.read_text() == first_rows.stdout


@pytest.mark.skipif(not Path("/proc/self/environ").exists(), reason="needs /proc to find the children")
def test_killed_parent_leaves_no_process_behind(tmp_path):
    tag = uuid.uuid4().hex
    proc = _start_long_sweep(tmp_path / "grid.csv", tag)
    end = time.monotonic() + 60
    while len(_tagged(tag)) < 3 and time.monotonic() < end:   # the command and its two workers
        time.sleep(0.1)
    time.sleep(0.5)
    assert proc.poll() is None                          # still sweeping
    os.kill(proc.pid, signal.SIGKILL)                   # only the parent: nothing can clean up
    proc.communicate(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    assert _gone(tag) == []
