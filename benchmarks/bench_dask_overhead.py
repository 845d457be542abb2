"""Benchmark: what the embedded local Dask cluster costs beside the work: its start-up and shut-down, and
the overhead of one task (a piece of work), on this machine.

Three runs of :func:`errbudget.engine.execution.ordered_map` with a task that does nothing
(``operator.mul``): one task on a fresh cluster (start-up, one task, shut-down), ``--tasks`` tasks on a
fresh cluster, and the same in this process. The per-task overhead is the difference of the first two
over the extra tasks (wall time: it is the latency the command waits for). ``docs/sweep.md`` uses these
figures for the 10^6-point estimate.

Usage::

    python benchmarks/bench_dask_overhead.py [--workers 2] [--tasks 400]
"""

from __future__ import annotations

import argparse
import operator
import time


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--tasks", type=int, default=400)
    args = parser.parse_args()

    from errbudget.engine.execution import Plan, ordered_map

    local = Plan("local", args.workers)
    t0 = time.perf_counter()
    list(ordered_map(operator.mul, 1, [1], plan=local))
    one = time.perf_counter() - t0
    t0 = time.perf_counter()
    list(ordered_map(operator.mul, 1, list(range(1, args.tasks + 1)), plan=local))
    many = time.perf_counter() - t0
    t0 = time.perf_counter()
    list(ordered_map(operator.mul, 1, list(range(1, args.tasks + 1)), plan=Plan()))
    here = time.perf_counter() - t0
    per_task = (many - one) / (args.tasks - 1)
    print(f"local cluster, {args.workers} workers: start-up + 1 task + shut-down {one:.2f} s; {args.tasks} tasks "
          f"{many:.2f} s; per task {per_task * 1e3:.2f} ms (wall); in this process {here * 1e6 / args.tasks:.1f} us "
          f"a task")


if __name__ == "__main__":
    main()
