"""Where work runs, at its limits: too many workers, schedulers this installation cannot speak to, and a
cluster that goes away mid-job. Each is one line on stderr with its exit status, never a traceback."""

from __future__ import annotations

import pytest

from clihelpers import run
from errbudget.engine import execution

SWEEP = ("sweep", "--vary", "tuning.mistuning=1e-3,2e-3", "--metric", "nav_error @ 1 h")


def _one_line(r, code: int) -> str:
    assert r.returncode == code, r.stderr
    assert r.stdout == "" and "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    return lines[0]


def test_too_many_workers_is_refused_before_any_process_starts(monkeypatch):
    monkeypatch.setattr(execution, "machine_cores", lambda: 2)
    line = _one_line(run(*SWEEP, "--workers", "1000"), 2)
    assert line == "errbudget: workers: expected at most 8 workers on this machine (2 cores, 4 a core), found 1000"


@pytest.mark.parametrize("pieces, asked, started", [(2, 8, 2), (1, 8, 1), (5, 3, 3), (None, 6, 6)])
def test_no_more_workers_than_pieces(monkeypatch, pieces, asked, started):
    monkeypatch.setattr(execution, "machine_cores", lambda: 2)
    p = execution.plan(workers=asked, scheduler="", pieces=pieces)
    assert p.workers == started and p.mode == ("serial" if started == 1 else "local")


@pytest.mark.parametrize("address", ["tls://127.0.0.1:1", "ucx://127.0.0.1:1", "nosuch://x"])
def test_a_scheduler_this_installation_cannot_reach_is_one_line(address):
    line = _one_line(run(*SWEEP, "--scheduler", address), 2)
    assert line.startswith(f"errbudget: scheduler: cannot reach the Dask scheduler at {address!r} (")


class _Cancelled:
    """A future whose piece the cluster dropped (every worker or the scheduler gone)."""

    def __init__(self, exc):
        self.exc = exc

    def result(self):
        raise self.exc


def test_a_cluster_that_went_away_is_cluster_lost_not_a_traceback():
    from distributed.client import FutureCancelledError
    from distributed.comm.core import CommClosedError

    for exc in (FutureCancelledError("errbudget-x-0", reason="lost"), CommClosedError("in <TCP>: Stream is closed")):
        with pytest.raises(execution.ClusterLost) as err:
            execution._result(_Cancelled(exc), execution.Plan("cluster", 0, "tcp://127.0.0.1:8786"))
        assert err.value.exit_code == 3
        assert "tcp://127.0.0.1:8786 lost" in str(err.value) or "connection to the Dask cluster" in str(err.value)
    # a piece's own error is not the cluster's: it keeps its class
    with pytest.raises(ZeroDivisionError):
        execution._result(_Cancelled(ZeroDivisionError("x")), execution.Plan("local", 2))
