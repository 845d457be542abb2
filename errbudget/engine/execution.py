"""Where independent pieces of work run: in this process, on an embedded local Dask cluster, or on a cluster.

Sweeps (chunks of grid points) and Monte Carlo runs (seed blocks) are lists of
independent pieces: pure functions of one shared job (the model and what is
asked of it) and one piece. :func:`ordered_map` runs them and hands the results
back **in piece order**, whatever order they finish in, so the assembled
result is the same bytes in every case:

* ``serial``: in this process, one piece after the other (small jobs: starting
  worker processes costs seconds);
* ``local``: an embedded :class:`distributed.LocalCluster` of worker processes
  with one thread each, sized to the machine (``--workers N`` to choose), started
  and shut down by the command, so nothing has to be started by hand;
* ``cluster``: an existing Dask scheduler, named by ``--scheduler ADDRESS`` or the
  ``DASK_SCHEDULER_ADDRESS`` environment variable (``dask scheduler`` and
  ``dask worker ADDRESS`` start one).

Every piece runs with single-threaded BLAS (:func:`single_threaded`) wherever
it runs, so that no result depends on how many BLAS threads a process has.

Dask is imported only here, inside the functions that start a client, so that
commands that never scale out (``errbudget budget``) do not pay for it.

Interrupts
----------
Worker processes of the local cluster are started with SIGINT ignored (a
disposition that child processes inherit), so Ctrl-C
at a terminal, which signals the whole process group, reaches only the
command: it stops, cancels what is running and shuts the cluster down (with
further SIGINTs ignored meanwhile), and the command line prints one line and
exits 130. A killed parent takes its workers with it: they watch the nanny
that started them, which lives in the parent. The command itself ignores
SIGINT only until the worker processes have been forked (milliseconds after the
cluster's scheduler is up, :func:`_local_cluster`); a Ctrl-C in that instant is
kept for it only if the kernel hands it to the main thread, so a second one may
be needed.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import multiprocessing
import os
import signal
import threading
import uuid
import warnings
from dataclasses import dataclass
from typing import Any, Callable, Iterator, Sequence

from ..errors import ErrbudgetError, InputError
from ..stochastic.blas_threads import single_thread

#: The environment variable naming an existing Dask scheduler (Dask's own name for it).
SCHEDULER_ENV = "DASK_SCHEDULER_ADDRESS"
#: Estimated one-core seconds above which a job is spread over a local cluster (starting
#: one costs about 3 s on the 2-core development machine, shutting it down 0.5 s).
LOCAL_CLUSTER_MIN_SECONDS = 10.0
#: Pieces in flight per worker (the rest wait in this process, so memory stays bounded).
IN_FLIGHT_PER_WORKER = 4
#: Most worker processes of a local cluster per core of the machine (``--workers`` above it is refused:
#: more processes than that only share the cores and take their memory).
MAX_WORKERS_PER_CORE = 4
#: Seconds to wait for a local cluster to close.
CLOSE_TIMEOUT = 10.0
#: Dask settings of the embedded local cluster (its scheduler, nannies and worker processes, and this
#: process's client of it), which has no dashboard: so nothing reads the workers' statistical profiler (a
#: stack sample every 10 ms in every worker) or the system monitor (every 0.5 s), and the event-loop
#: health tick, every 20 ms in every process, only times the loop for log lines that are silenced. An idle
#: cluster of two workers on the 2-core development machine burned 1.9 CPU-s per 10 s with Dask's defaults,
#: 0.5 CPU-s with these. An existing cluster (``--scheduler``) keeps its own settings.
LOCAL_CLUSTER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
}


def machine_cores() -> int:
    """Cores this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


@dataclass(frozen=True)
class Plan:
    """Where a job runs.

    Attributes
    ----------
    mode : str
        ``"serial"``, ``"local"`` (embedded LocalCluster) or ``"cluster"`` (existing scheduler).
    workers : int
        Worker processes of a local cluster (1 for serial; 0 = whatever the cluster has).
    address : str or None
        Scheduler address of ``"cluster"``.
    """

    mode: str = "serial"
    workers: int = 1
    address: str | None = None

    @property
    def parallel(self) -> bool:
        """True when pieces run in other processes."""
        return self.mode != "serial"

    def where(self) -> str:
        """Where, for a progress line: ``""``, ``" on 2 local workers"``, ``" on tcp://…"``."""
        if self.mode == "cluster":
            return f" on {self.address}"
        return f" on {self.workers} local workers" if self.mode == "local" else ""


def plan(*, seconds: float = 0.0, scheduler: str | None = None, workers: int | None = None,
         pieces: int | None = None) -> Plan:
    """Choose where a job of ``seconds`` estimated one-core seconds runs.

    Parameters
    ----------
    seconds : float
        Estimated serial run time (from the work estimates of :mod:`errbudget.design.cost`), s.
    scheduler : str, optional
        Address of an existing Dask scheduler; default the ``DASK_SCHEDULER_ADDRESS``
        environment variable. When set, the job runs there.
    workers : int, optional
        Worker processes of the local cluster: 1 runs in this process, N >= 2
        starts N (no more than the job has pieces, and at most :data:`MAX_WORKERS_PER_CORE`
        per core); default the machine's cores for jobs above
        :data:`LOCAL_CLUSTER_MIN_SECONDS`, else serial.
    pieces : int, optional
        How many independent pieces the job has; by default no more workers than pieces are
        started, and a job of one piece runs in this process (a cluster could only add its start-up).

    Raises
    ------
    InputError
        For ``workers`` < 1, or more than :data:`MAX_WORKERS_PER_CORE` per core.

    Examples
    --------
    >>> plan(seconds=1.0, scheduler="").mode
    'serial'
    >>> plan(scheduler="tcp://127.0.0.1:8786").mode
    'cluster'
    >>> plan(workers=3, scheduler="").workers
    3
    >>> plan(seconds=1e4, scheduler="", pieces=1).mode
    'serial'
    >>> plan(workers=3, scheduler="", pieces=2).workers      # no more workers than pieces
    2
    """
    if workers is not None and (isinstance(workers, bool) or int(workers) < 1):
        raise InputError(f"expected a number of workers >= 1, found {workers!r}", field="workers")
    most = MAX_WORKERS_PER_CORE * machine_cores()
    if workers is not None and int(workers) > most:
        raise InputError(f"expected at most {most} workers on this machine ({machine_cores()} cores, "
                         f"{MAX_WORKERS_PER_CORE} a core), found {int(workers)}", field="workers")
    address = scheduler if scheduler is not None else os.environ.get(SCHEDULER_ENV)
    address = (address or "").strip()
    if address:
        return Plan("cluster", 0, address)
    if workers is not None:
        n = int(workers) if pieces is None else min(int(workers), max(1, int(pieces)))
        return Plan("serial") if n == 1 else Plan("local", n)
    cores = machine_cores() if pieces is None else min(machine_cores(), int(pieces))
    if cores < 2 or not seconds >= LOCAL_CLUSTER_MIN_SECONDS:
        return Plan("serial")
    return Plan("local", cores)


# ----------------------------------------------------------------------------- running


def single_threaded():
    """A context with BLAS limited to one thread (the same arithmetic in every process)."""

    return single_thread()


def ordered_map(fn: Callable[[Any, Any], Any], shared: Any, pieces: Sequence[Any], *,
                plan: Plan = Plan()) -> Iterator[Any]:
    """Yield ``fn(shared, piece)`` for every piece, in the order of ``pieces``.

    ``fn`` must be a module-level function (it is pickled to the workers) and
    pure: its result may depend only on its arguments. ``shared`` is sent to
    each worker once. Results are yielded as soon as every earlier piece is
    done; at most :data:`IN_FLIGHT_PER_WORKER` pieces per worker are pending.

    Raises
    ------
    InputError
        If the scheduler at ``plan.address`` cannot be reached (exit 2).
    Exception
        Whatever a piece raised (an errbudget error keeps its class and message).
    """
    pieces = list(pieces)
    if not pieces:
        return
    if not plan.parallel:
        with single_threaded():
            for piece in pieces:
                yield fn(shared, piece)
        return
    yield from _dask_map(fn, shared, pieces, plan)


@contextlib.contextmanager
def _sigint_ignored(*, defer: bool = False):
    """Ignore SIGINT for the duration (main thread only): children started meanwhile inherit SIG_IGN,
    and shutting down cannot be broken off half-way by a second Ctrl-C.

    With ``defer`` the signal is also blocked, so that one arriving meanwhile stays pending (Linux keeps
    blocked signals even when ignored) and interrupts the command as soon as the handler is back.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    if defer and hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if defer and hasattr(signal, "pthread_sigmask"):
            signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


def _quiet_logs(level) -> None:

    for name in ("distributed", "distributed.client", "distributed.scheduler", "distributed.worker",
                 "distributed.nanny", "distributed.core", "distributed.comm"):
        logging.getLogger(name).setLevel(level)


class ClusterError(ErrbudgetError):
    """The embedded local Dask cluster could not be started (exit status 3, one line)."""

    exit_code = 3


def _start(plan: Plan):
    """(client, cluster or None) for ``plan``."""

    import dask
    from distributed import Client, LocalCluster

    if plan.mode == "cluster":
        _quiet_logs(logging.ERROR)
        try:
            # how long to wait is Dask's own setting (distributed.comm.timeouts.connect, 30 s;
            # DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT=5s in the environment)
            _reach(plan.address)
            return Client(plan.address, set_as_default=False), None
        except Exception as exc:   # unreachable, malformed, or a protocol this installation lacks (tls, ucx)
            reason = " ".join(str(exc).split())[:200] or type(exc).__name__
            raise InputError(f"cannot reach the Dask scheduler at {plan.address!r} ({reason}); expected the "
                             f"address 'dask scheduler' printed, e.g. tcp://127.0.0.1:8786", field="scheduler") from None
    _quiet_logs(logging.CRITICAL)
    # the settings are read when the scheduler, the nannies (which hand them to their worker processes)
    # and the client are made
    with dask.config.set(LOCAL_CLUSTER_CONFIG):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")      # a cluster of our own: its start-up notes are not the user's
                cluster = _local_cluster(plan.workers, LocalCluster, logging.CRITICAL)
        except (OSError, TimeoutError, RuntimeError) as exc:
            reason = " ".join(str(exc).split()) or type(exc).__name__
            raise ClusterError(f"could not start a local Dask cluster of {plan.workers} workers ({reason}); "
                               "retry, or run in this process with --workers 1") from None
        try:
            return Client(cluster, set_as_default=False), cluster
        except BaseException:
            _close(None, cluster, kill=True)
            raise


def _reach(address: str) -> None:
    """Connect to the scheduler once and hang up, on an event loop of this call's own.

    A :class:`distributed.Client` that cannot connect raises but leaves its event-loop thread
    running in this process; this probe fails the same way (Dask's connect timeout and security
    settings) and leaves nothing behind.

    Raises
    ------
    OSError, TimeoutError, ValueError
        As :func:`distributed.comm.connect` does for an unreachable or malformed address.
    """

    from distributed.comm import connect
    from distributed.security import Security

    async def probe():
        comm = await connect(address, **Security().get_connection_args("client"))
        await comm.close()

    asyncio.run(probe())


def _local_cluster(workers: int, cls, log_level):
    """A LocalCluster of ``workers`` processes, built in a helper thread while this (main) thread ignores
    SIGINT only until every worker process has been forked (a disposition the fork copies): the workers
    never react to a Ctrl-C, and one after the forks interrupts the command even while the workers start."""

    box: dict = {}

    def build():
        try:
            # no dashboard; the scheduler's plain HTTP routes on a free port (another cluster may hold 8787)
            box["cluster"] = cls(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                                 scheduler_kwargs={"dashboard_address": "127.0.0.1:0"}, silence_logs=log_level,
                                 host="127.0.0.1")
        except BaseException as exc:   # handed to the main thread
            box["error"] = exc

    before = set(multiprocessing.active_children())
    thread = threading.Thread(target=build, name="errbudget-cluster-start", daemon=True)
    try:
        with _sigint_ignored(defer=True):
            thread.start()
            while thread.is_alive() and len(set(multiprocessing.active_children()) - before) < workers:
                thread.join(0.01)
        while thread.is_alive():
            thread.join(0.1)               # a Ctrl-C now interrupts here
    except KeyboardInterrupt:
        with _sigint_ignored():
            thread.join()
        if "cluster" in box:
            _close(None, box["cluster"], kill=True)
        raise
    if "error" in box:
        raise box["error"]
    return box["cluster"]


def _close(client, cluster, *, kill: bool) -> None:
    """Close the client and the local cluster; ``kill``: without waiting for running pieces. Never raises
    (a failure to shut down must not hide the result or the interrupt)."""

    with _sigint_ignored():
        _quiet_logs(logging.CRITICAL)
        if client is not None:
            with contextlib.suppress(Exception):
                client.close(timeout=CLOSE_TIMEOUT)
        if cluster is not None:
            if kill:
                _kill_workers(cluster)
            try:
                cluster.close(timeout=CLOSE_TIMEOUT)
            except Exception:
                _kill_workers(cluster)


def _dask_map(fn, shared, pieces, plan: Plan) -> Iterator[Any]:

    from distributed import as_completed

    futures: dict = {}
    finished = False
    client = cluster = None
    try:
        client, cluster = _start(plan)
        run = uuid.uuid4().hex
        shared_future = client.scatter(shared, broadcast=True, hash=False)
        workers = max(1, len(client.scheduler_info(n_workers=-1).get("workers", {})) or plan.workers or 1)
        window = IN_FLIGHT_PER_WORKER * workers
        done: dict[int, Any] = {}
        queue = as_completed(loop=client.loop)
        submitted = 0

        def submit():
            nonlocal submitted
            i = submitted
            fut = client.submit(_run_piece, fn, shared_future, pieces[i], key=f"errbudget-{run}-{i}", pure=False)
            futures[fut] = i
            queue.add(fut)
            submitted += 1

        while submitted < len(pieces) and submitted < window:
            submit()
        wanted = 0
        for fut in queue:
            i = futures.pop(fut)
            done[i] = _result(fut, plan)
            fut.release()
            if submitted < len(pieces):
                submit()
            while wanted in done:
                yield done.pop(wanted)
                wanted += 1
        finished = True
    finally:
        for fut in list(futures):
            with contextlib.suppress(Exception):
                fut.cancel()
        # interrupted or failed: do not wait for the pieces still running
        _close(client, cluster, kill=not finished)


class ClusterLost(ErrbudgetError):
    """The Dask cluster went away mid-job (every worker, or the scheduler): exit status 3, one line."""

    exit_code = 3


def _result(fut, plan: Plan):
    """``fut.result()``; a piece cancelled because the cluster went away is :class:`ClusterLost`
    (a piece's own error keeps its class and message)."""
    from distributed.client import FutureCancelledError

    try:
        return fut.result()
    except (FutureCancelledError, asyncio.CancelledError) as exc:
        where = f"the Dask scheduler at {plan.address}" if plan.mode == "cluster" else "the local Dask cluster"
        raise ClusterLost(f"{where} lost the job's pieces before they finished (its workers or the scheduler "
                          f"went away: {type(exc).__name__}); rerun (a sweep to -o FILE with --resume)") from None
    except OSError as exc:
        if type(exc).__module__.startswith("distributed"):
            raise ClusterLost(f"the connection to the Dask cluster was lost ({type(exc).__name__}); rerun "
                              "(a sweep to -o FILE with --resume)") from None
        raise


def _kill_workers(cluster) -> None:
    """SIGKILL the local cluster's worker processes (their nannies, in this process, then close at once)."""
    for nanny in list(getattr(cluster, "workers", {}).values()):
        try:
            pid = nanny.process.process.pid
        except AttributeError:
            continue
        if pid:
            with contextlib.suppress(OSError):
                os.kill(pid, signal.SIGKILL)


def _run_piece(fn, shared, piece):
    """One piece on a worker, with single-threaded BLAS."""
    with single_threaded():
        return fn(shared, piece)
