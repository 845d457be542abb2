"""Benchmark: Monte Carlo of a 24-hour mission at 1-minute outputs, vectorised against a per-run loop.

The peer is what one would write first: for each run, for each random source,
a generator, the initial state ``x = L0 z0``, then ``x = Φ x + L z`` and
``y = H x`` through the day, accumulating the sums of squares — with the same
exact Φ and the same noise factors L as errbudget (computed once, outside the
timing), so only the simulation loop is compared. errbudget runs
:func:`errbudget.engine.montecarlo.sample_mean_squares`: the same recursion on
``(blocks, n, 1024)`` state arrays, one matrix product per source and step.
Both run in this process; the script prints runs per second of each and the
ratio (target >= 50x), then the peak memory of a 10^5-run simulation
(tracemalloc: what numpy allocated; and the process's peak RSS).

Usage::

    python benchmarks/bench_montecarlo.py [--model type1-paper] [--hours 24] [--runs 10000]
                                          [--loop-runs 40] [--memory-runs 100000] [--cluster]

With ``--cluster`` the same simulation also runs on an embedded Dask LocalCluster of one
and of two worker processes (seed blocks as pieces), checked identical bit for bit.
"""

from __future__ import annotations

import argparse
import resource
import time
import tracemalloc

import numpy as np


def prepared(model, times):
    """(name, Φ, L, L0, H) of each random source on a uniform grid."""
    from errbudget.stochastic.discretize import discretize
    from errbudget.plant.mechanisation import build_plant
    from errbudget.engine.montecarlo import noise_factor
    from errbudget.stochastic.sources import augment

    plant = build_plant(model)
    dt = float(times[1] - times[0])
    out = []
    for source in model.sources:
        s = augment(plant, source)
        if s.deterministic:
            continue
        phi, qd = discretize(s.f, s.w, dt)
        out.append((source.name, phi, noise_factor(qd), noise_factor(s.p0), s.h))
    return out


def per_run_loop(sources, n_times, runs, seed):
    """Sample mean squares (T, S) and of the summed output (T,), one run at a time."""
    sums = np.zeros((n_times, len(sources)))
    total_sums = np.zeros(n_times)
    for run in range(runs):
        total = np.zeros(n_times)
        for s, (_, phi, lq, l0, h) in enumerate(sources):
            rng = np.random.default_rng([seed, s, run])
            x = l0 @ rng.standard_normal(l0.shape[1])          # x0 = L0 z0
            for k in range(n_times):
                x = phi @ x + lq @ rng.standard_normal(lq.shape[1])   # x_{k+1} = Phi x_k + L z_k
                y = float(h[0] @ x)                               # y = H x
                sums[k, s] += y * y
                total[k] += y
        total_sums += total**2
    return sums / runs, total_sums / runs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", default="type1-paper")
    parser.add_argument("--hours", type=float, default=24.0)
    parser.add_argument("--runs", type=int, default=10_000, help="runs of the vectorised simulation")
    parser.add_argument("--loop-runs", type=int, default=40, help="runs of the per-run loop")
    parser.add_argument("--memory-runs", type=int, default=100_000, help="runs of the memory measurement (0: skip)")
    parser.add_argument("--cluster", action="store_true",
                        help="also run the vectorised simulation on a local Dask cluster of 1 and of 2 workers")
    args = parser.parse_args()

    from errbudget.plant.mechanisation import build_plant
    from errbudget.model.modelfile import resolve
    from errbudget.engine.montecarlo import BLOCK_RUNS, DEFAULT_BATCH_RUNS, sample_mean_squares, simulate
    from errbudget.stochastic.sources import augment

    model = resolve(args.model)
    times = np.arange(1, int(round(args.hours * 60)) + 1) * 60.0
    sources = prepared(model, times)
    plant = build_plant(model)
    randoms = [s for s in model.sources if not augment(plant, s).deterministic]
    systems = [augment(plant, s) for s in randoms]
    names = [s.name for s in randoms]
    print(f"model {model.name}: {len(sources)} random sources, states {[p[1].shape[0] for p in sources]}, "
          f"noise ranks {[p[2].shape[1] for p in sources]}; {args.hours:g} h at 1-min outputs ({times.size} steps)")

    sample_mean_squares(systems, names, times[:10], runs=BLOCK_RUNS, seed=0)      # warm-up (caches, BLAS)
    t0 = time.perf_counter()
    serial = sample_mean_squares(systems, names, times, runs=args.runs, seed=1)
    vec_seconds = time.perf_counter() - t0
    vec_rate = args.runs / vec_seconds

    t0 = time.perf_counter()
    per_run_loop(sources, times.size, args.loop_runs, seed=1)
    loop_seconds = time.perf_counter() - t0
    loop_rate = args.loop_runs / loop_seconds

    print(f"vectorised : {args.runs:7d} runs in {vec_seconds:7.2f} s = {vec_rate:9.1f} runs/s")
    print(f"per-run loop: {args.loop_runs:7d} runs in {loop_seconds:7.2f} s = {loop_rate:9.1f} runs/s")
    print(f"ratio      : {vec_rate / loop_rate:.0f}x (target >= 50x)")

    t0 = time.perf_counter()
    result = simulate(model, times, runs=args.runs, seed=1)
    print(f"end to end : simulate({args.runs} runs) incl. the covariance budget {time.perf_counter() - t0:.2f} s; "
          f"consistent = {result.consistent}; 24-h total sample/predicted = "
          f"{result.total.sample_rms[-1, 0] / result.total.predicted_rms[-1, 0]:.4f} "
          f"(band {result.total.band_low[-1, 0] / result.total.predicted_rms[-1, 0]:.4f} … "
          f"{result.total.band_high[-1, 0] / result.total.predicted_rms[-1, 0]:.4f})")

    if args.cluster:
        from errbudget.engine.execution import Plan

        for workers in (1, 2):
            t0 = time.perf_counter()
            on = sample_mean_squares(systems, names, times, runs=args.runs, seed=1, plan=Plan("local", workers))
            seconds = time.perf_counter() - t0
            same = all(np.array_equal(a, b) for a, b in zip(serial, on))
            print(f"local Dask cluster, {workers} worker{'s' if workers > 1 else ' '}: {args.runs} runs in {seconds:7.2f} s "
                  f"= {args.runs / seconds:9.1f} runs/s (start-up included); identical to in-process: {same}")

    if args.memory_runs:
        tracemalloc.start()
        t0 = time.perf_counter()
        sample_mean_squares(systems, names, times, runs=args.memory_runs, seed=1)
        seconds = time.perf_counter() - t0
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024      # KiB on Linux
        print(f"memory     : {args.memory_runs} runs ({seconds:.1f} s, batch {DEFAULT_BATCH_RUNS} runs): "
              f"peak numpy/Python allocations {peak / 2**20:.1f} MiB (tracemalloc); "
              f"process peak RSS {rss:.0f} MiB (includes numpy, scipy, pandas, pint)")


if __name__ == "__main__":
    main()
