"""A Dask scheduler and two single-thread workers in one process on localhost (test_dask_processes.py).

``python tests/dask_cluster.py FOLDER`` writes the scheduler's address to ``FOLDER/address`` once both
workers have registered, and runs until it is signalled. One interpreter instead of three (a ``dask
scheduler`` and two ``dask worker`` commands, each importing distributed and errbudget): the tests'
client still reaches it only over TCP, and its workers compute in another process than the client's.
It runs with the settings errbudget gives its own local clusters (no profiler, a slow event-loop tick:
``LOCAL_CLUSTER_CONFIG``), so that idling between the tests' requests costs little CPU.
"""

import asyncio
import pathlib
import sys

import dask
from distributed import Scheduler, Worker

from errbudget.engine.execution import LOCAL_CLUSTER_CONFIG


async def serve(folder: pathlib.Path) -> None:
    """Start the scheduler and two workers, publish the address, then wait for a signal."""
    async with Scheduler(host="127.0.0.1", port=0, dashboard=False) as scheduler:
        workers = [Worker(scheduler.address, nthreads=1, host="127.0.0.1", dashboard=False,
                          local_directory=str(folder / f"worker{k}")) for k in range(2)]
        async with workers[0], workers[1]:
            while len(scheduler.workers) < 2:
                await asyncio.sleep(0.01)
            part = folder / "address.part"
            part.write_text(scheduler.address)
            part.rename(folder / "address")           # complete when it appears
            await asyncio.Event().wait()


if __name__ == "__main__":
    with dask.config.set(LOCAL_CLUSTER_CONFIG):
        asyncio.run(serve(pathlib.Path(sys.argv[1])))
