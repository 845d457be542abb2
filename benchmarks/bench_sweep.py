"""Benchmark: per-point cost of a plant-parameter peak sweep, the reference path against the fast path.

A sweep of ``tuning.mistuning`` (geometric, 1e-5 .. 3e-2, ``--points`` values) with
``peak OUTPUT over 0..24 h``, on type1-paper (``nav_error``) and on a three-axis model
(``north``). Per point, one plant response at unit magnitudes and its peak: the
"before" is the reference evaluation that the sweep used until now and that the
library keeps for the tests (:class:`errbudget.design.sweep_points.PlantResponse`:
one ``run_budget`` on the 5-s grid, one exact propagation per source and
refinement step, every candidate refined); the "after" is
:class:`~errbudget.design.sweep_points.FastPlantResponse`. Both run in this
process, on the same points, with single-threaded BLAS; CPU seconds of this
process (``time.process_time``: the machine is shared, wall time is not ours).
The reference is timed on an evenly spaced subset (``--before-points``, said in
the output) as 1000 of its points would take minutes; the values of both are
compared on that subset (peak values, relative).

The old script (a 10^4-point magnitude grid, 1 against 2 Dask workers) is
``benchmarks/bench_sweep_scale.py``.

Usage::

    python benchmarks/bench_sweep.py [--points 1000] [--before-points 50] [--models type1-paper,type1-3axis]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

OUTPUT = {"type1-paper": "nav_error", "type2-paper": "nav_error"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--points", type=int, default=1000, help="sweep points of the fast path")
    parser.add_argument("--before-points", type=int, default=50, help="points the reference path is timed on")
    parser.add_argument("--models", default="type1-paper,type1-3axis")
    parser.add_argument("--hours", type=float, default=24.0, help="the peak window, 0..HOURS h")
    args = parser.parse_args()

    import scipy.optimize  # noqa: F401  (imported once, before any timing)

    from errbudget.design import sweep_points
    from errbudget.design.sweep import prepare
    from errbudget.model.keys import with_values
    from errbudget.model.modelfile import resolve
    from errbudget.stochastic.blas_threads import single_thread

    values = np.geomspace(1e-5, 3e-2, args.points)
    subset = np.unique(np.linspace(0, args.points - 1, min(args.before_points, args.points)).astype(int))

    def run(cls, model, metric, indices):
        job = prepare(model, ["tuning.mistuning=" + ",".join(repr(float(v)) for v in values[indices])], [metric])
        out = []
        t0 = time.process_time()
        with single_thread(10**6):
            for i in range(job.size):
                mdl = with_values(job.model, [(v.key, x) for v, x in zip(job.varies, job.point(i))], check=False)
                r = cls(mdl, list(job.metrics), job.step)
                weights = [abs(dict(r.magnitudes)[n]) / u for n, u in zip(r.names, r.unit_values)]
                out.append(r.value(0, weights))
        return out, (time.process_time() - t0) / job.size

    print(f"tuning.mistuning sweep, {args.points} points geometric 1e-5 .. 3e-2, peak over 0..{args.hours:g} h; "
          f"CPU time of this process, one core")
    print(f"{'model':<14} {'metric':<30} {'before ms/pt':>12} {'after ms/pt':>12} {'ratio':>7} {'max rel diff':>13}")
    for name in args.models.split(","):
        model = resolve(name)
        metric = f"peak {OUTPUT.get(name, 'north')} over 0..{args.hours:g} h"
        run(sweep_points.FastPlantResponse, model, metric, subset[:2])       # warm-up
        fast_all, after = run(sweep_points.FastPlantResponse, model, metric, np.arange(args.points))
        ref, before = run(sweep_points.PlantResponse, model, metric, subset)
        fast = [fast_all[i] for i in subset]
        worst = max(abs(f.value / r.value - 1.0) for f, r in zip(fast, ref))
        print(f"{name:<14} {metric:<30} {before * 1e3:12.1f} {after * 1e3:12.1f} {before / after:6.1f}x "
              f"{worst:13.1e}")
    print(f"(before: timed on {subset.size} of the points, evenly spaced; after: all {args.points}; values "
          f"compared on those {subset.size})")


if __name__ == "__main__":
    main()
