"""Benchmark: a sweep spread over the local cores against the same sweep run serially.

The grid is Table 4.21 widened: mistuning × velocity step × lag on the type-1
model, metric the peak navigation error over 0..2 h and the error at 1 h. Both
runs happen in this process (``workers=1`` is the serial peer); the script checks
that the results are identical and prints the speed ratio. Measured on the
2-core development machine, 64 points: 1.48x (1.64x with OPENBLAS_NUM_THREADS=1,
which stops the worker processes' BLAS threads competing for the same cores).

Usage::

    python benchmarks/bench_sweep.py [--points-per-axis 4] [--workers N]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--points-per-axis", type=int, default=4)
    parser.add_argument("--workers", type=int, default=None, help="default: the sweep's own choice")
    args = parser.parse_args()

    from errbudget.model.modelfile import resolve
    from errbudget.analysis.sweep import run_sweep

    n = args.points_per_axis
    mistuning = ",".join(f"{v:g}" for v in np.logspace(-4, -2, n))
    speeds = ",".join(f"{v:g} m/s" for v in np.linspace(20, 400, n))
    lags = ",".join(f"{v:g} s" for v in np.linspace(0.0, 2.0, n))
    varies = [f"tuning.mistuning={mistuning}", f"sources.velocity step.value={speeds}", f"tuning.lag={lags}"]
    metrics = ["peak nav_error over 0..2 h", "nav_error @ 1 h"]
    model = resolve("type1-paper")

    t0 = time.perf_counter()
    serial = run_sweep(model, varies, metrics, workers=1)
    t_serial = time.perf_counter() - t0
    t0 = time.perf_counter()
    parallel = run_sweep(model, varies, metrics, workers=args.workers)
    t_parallel = time.perf_counter() - t0

    same = serial == parallel or repr(serial) == repr(parallel)
    print(f"grid: {n ** 3} points, {len(metrics)} metrics, {os.cpu_count()} cores")
    print(f"serial         {t_serial:8.2f} s")
    print(f"parallel       {t_parallel:8.2f} s")
    print(f"speed ratio    {t_serial / t_parallel:8.2f}x   (serial / parallel)")
    print(f"identical      {same}")


if __name__ == "__main__":
    main()
