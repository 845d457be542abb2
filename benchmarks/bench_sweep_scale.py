"""Benchmark: a 10^4-point sweep against a per-point loop of run_budget, and 1 Dask worker against 2.

The grid is two plant parameters (``tuning.mistuning``, ``tuning.lag``) times two
source magnitudes (``sources.velocity step.value``, ``sources.gyro unbalance.value``),
10 values each, on the type-1 model; the metrics are the total navigation error at
1 h and at 4 h. The peer is the obvious loop: for every grid point, the model at
that point (:func:`errbudget.design.sweep.point_model`) and its
:func:`errbudget.engine.budget.run_budget`. The loop is timed on an evenly spaced
sample of the grid (``--loop-points``; its rate does not depend on which points)
and its values are checked against the sweep's (relative difference printed).

Then the same grid on an embedded Dask LocalCluster with one worker process and
with two (start-up and shut-down included), and a check that all three runs give
the same values bit for bit.

Usage::

    python benchmarks/bench_sweep.py [--per-axis 10] [--loop-points 200] [--no-cluster] [--plant-grid 8]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--per-axis", type=int, default=10, help="values per swept key (grid: per-axis^4)")
    parser.add_argument("--loop-points", type=int, default=200, help="grid points the per-point loop is timed on")
    parser.add_argument("--no-cluster", action="store_true", help="skip the 1- and 2-worker cluster runs")
    parser.add_argument("--plant-grid", type=int, default=0, metavar="K",
                        help="also: 1 against 2 workers on a K x K plant grid (mistuning x lag) with a peak "
                             "metric, where the work is propagation, not scaling")
    args = parser.parse_args()

    from errbudget.engine.budget import run_budget
    from errbudget.engine.execution import Plan
    from errbudget.design.sweep import point_model, prepare, run_sweep
    from errbudget.model.modelfile import resolve

    n = args.per_axis
    varies = [
        "tuning.mistuning=" + ",".join(f"{v:g}" for v in np.geomspace(1e-4, 1e-2, n)),
        "tuning.lag=" + ",".join(f"{v:g} s" for v in np.linspace(0.0, 2.0, n)),
        "sources.velocity step.value=" + ",".join(f"{v:g} m/s" for v in np.linspace(20, 400, n)),
        "sources.gyro unbalance.value=" + ",".join(f"{v:g} deg/h" for v in np.geomspace(1e-3, 1e-1, n)),
    ]
    metrics = ["nav_error @ 1 h", "nav_error @ 4 h"]
    times = [3600.0, 14400.0]
    model = resolve("type1-paper")
    job = prepare(model, varies, metrics)
    run_budget(model, times)                                      # warm-up: caches, BLAS set-up

    t0 = time.perf_counter()
    serial = run_sweep(model, job.varies, job.metrics, workers=1)
    t_sweep = time.perf_counter() - t0

    sample = np.unique(np.linspace(0, job.size - 1, min(args.loop_points, job.size)).astype(int))
    t0 = time.perf_counter()
    loop = [run_budget(point_model(model, job.varies, job.point(int(i))), times).total_rms[:, 0] for i in sample]
    t_loop = time.perf_counter() - t0
    swept = np.array([[v.value for v in serial.values[int(i)]] for i in sample])
    worst = float(np.max(np.abs(swept / np.array(loop) - 1.0)))

    rate_sweep, rate_loop = job.size / t_sweep, sample.size / t_loop
    print(f"grid: {job.size} points ({n}^4: 2 plant parameters x 2 source magnitudes), {len(metrics)} metrics, "
          f"{os.cpu_count()} cores")
    print(f"per-point run_budget loop  {rate_loop:10.1f} points/s   ({sample.size} points in {t_loop:.2f} s)")
    print(f"sweep, in this process     {rate_sweep:10.1f} points/s   ({job.size} points in {t_sweep:.2f} s)")
    print(f"speed ratio                {rate_sweep / rate_loop:10.1f}x  (sweep / loop)")
    print(f"largest relative difference to the loop: {worst:.1e}")
    if args.no_cluster:
        return
    runs = {}
    for workers in (1, 2):
        t0 = time.perf_counter()
        runs[workers] = run_sweep(model, job.varies, job.metrics, plan=Plan("local", workers))
        elapsed = time.perf_counter() - t0
        print(f"local cluster, {workers} worker{'s' if workers > 1 else ' '}   {job.size / elapsed:10.1f} points/s   "
              f"({elapsed:.2f} s, cluster start-up and shut-down included)")
    same = all(r.values == serial.values for r in runs.values())
    print(f"identical values (in-process, 1 worker, 2 workers): {same}")
    if args.plant_grid:
        k = args.plant_grid
        heavy = [varies[0].split("=")[0] + "=" + ",".join(f"{v:g}" for v in np.geomspace(1e-4, 1e-2, k)),
                 "tuning.lag=" + ",".join(f"{v:g} s" for v in np.linspace(0.0, 2.0, k))]
        seconds = {}
        for workers in (1, 2):
            t0 = time.perf_counter()
            runs[workers] = run_sweep(model, heavy, ["peak nav_error over 0..1 h"], plan=Plan("local", workers))
            seconds[workers] = time.perf_counter() - t0
            print(f"plant grid {k}x{k}, peak metric, {workers} worker{'s' if workers > 1 else ' '}: {seconds[workers]:.2f} s")
        print(f"2 workers against 1: {seconds[1] / seconds[2]:.2f}x; identical: {runs[1].values == runs[2].values}")


if __name__ == "__main__":
    main()
