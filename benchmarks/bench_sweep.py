"""Benchmark: per-point cost of a plant-parameter peak sweep, the reference path against the fast path.

A sweep of ``tuning.mistuning`` (geometric, 1e-5 .. 3e-2, ``--points`` values) with
``peak OUTPUT over 0..24 h``, on type1-paper (``nav_error``) and on a three-axis model
(``north``). Per point, one plant response at unit magnitudes and its peak: the
"before" is the reference evaluation that the sweep used until now and that the
library keeps for the tests (:class:`errbudget.design.sweep_evaluation.PlantResponse`:
one ``run_budget`` on the 5-s grid, one exact propagation per source and
refinement step, every candidate refined); the "after" is
:class:`~errbudget.design.sweep_evaluation.FastPlantResponse`. Both run in this
process, on the same points, with single-threaded BLAS; CPU seconds of this
process (``time.process_time``: the machine is shared, wall time is not ours).
The reference is timed on an evenly spaced subset (``--before-points``, said in
the output) as 1000 of its points would take minutes; the values of both are
compared on that subset (peak values, relative).

Then a fix-interval sweep (``fixes.interval``, 5 min .. 2 h, ``--filtered-points`` values) with
``filtered peak nav_error over 0..24 h`` on type1-paper with ``[[fixes]] nav_error 100 m``: the "before"
is the old :func:`~errbudget.design.metrics.evaluate_filtered`, kept here (:func:`old_evaluate_filtered`):
filterpy's ``KalmanFilter`` for the design filter and every closed-loop row (each source, each fix, the
total) although the metric reads only the total; the "after" is the library's (the same recursion
written out, the total alone, steps equal but for rounding taken as one and discretised once per run, the
closed loop on the design's own steps; docs/sweep.md).

The old script (a 10^4-point magnitude grid, 1 against 2 Dask workers) is
``benchmarks/bench_sweep_scale.py``.

Usage::

    python benchmarks/bench_sweep.py [--points 1000] [--before-points 50] [--models type1-paper,type1-3axis]
                                     [--filtered-points 200]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

OUTPUT = {"type1-paper": "nav_error", "type2-paper": "nav_error"}
FIXES = '\n[[fixes]]\noutputs = ["nav_error"]\nsd = "100 m"\ninterval = "30 min"\n'


def old_run_design(design, timeline, fixes, radii, batched=False):
    """The design filter as the library ran it before (filterpy's KalmanFilter, the shared step cache)."""
    from filterpy.kalman import KalmanFilter

    from errbudget.errors import NumericalError
    from errbudget.filtering.design import DesignRun, Update
    from errbudget.stochastic.propagation import discrete_step

    from errbudget.filtering.system import FilterSystem

    if not isinstance(design, FilterSystem):     # the stages of run_filter's setup: one on a fixed track
        (stage,) = design
        design = stage.design
    n = design.n
    kf = KalmanFilter(dim_x=n, dim_z=1)
    kf.x = np.zeros((n, 1))
    kf.P = design.p0.copy()
    w = design.w_total
    h_all = {o: design.output_rows([o])[0] for o in design.outputs}
    believed, updates = [], []
    last = 0.0

    def record():
        p = kf.P
        believed.append(np.array([h @ p @ h for h in (h_all[o] for o in design.outputs)]))

    for event in timeline.events:
        if event.time > last:
            step = discrete_step(design.f, w, event.time - last, what="design filter")
            kf.predict(F=step.phi, Q=step.qd)
            kf.P = 0.5 * (kf.P + kf.P.T)
            last = event.time
        done = []
        if event.fixes:
            record()
            for k in event.fixes:
                fix = fixes[k]
                for o in fix.outputs:
                    h = h_all[o]
                    r = fix.sd_rad(o, radii) ** 2
                    s = float(h @ kf.P @ h) + r
                    if not (np.isfinite(s) and s > 0):
                        raise NumericalError("design filter: innovation variance not positive")
                    kf.update(np.zeros(1), R=np.array([[r]]), H=h.reshape(1, n))
                    kf.P = 0.5 * (kf.P + kf.P.T)
                    done.append(Update(fix=k, output=o, h=h, r=r, gain=kf.K[:, 0].copy()))
        record()
        updates.append(tuple(done))
    return DesignRun(updates=tuple(updates), believed_var=np.clip(np.array(believed), 0.0, None),
                     final_cov=kf.P.copy())


def old_evaluate_filtered(model, metric, step):
    """The old filtered metric: the whole run_filter (every row) with the old design filter."""
    from errbudget.design.metrics import MetricValue, filtered_grid
    from errbudget.filtering import run as filter_run
    from errbudget.model.fixes import model_fixes

    fixes = model_fixes(model)
    keep = filter_run.run_design
    filter_run.run_design = old_run_design
    try:
        result = filter_run.run_filter(model, filtered_grid(metric, fixes, step=step), fixes=fixes)
    finally:
        filter_run.run_design = keep
    o = result.output_index(metric.output)
    inside = (result.times >= metric.start) & (result.times <= metric.stop)
    values = np.where(inside, result.total_rms[:, o], -np.inf)
    k = int(np.argmax(values))
    return MetricValue(float(values[k]), float(result.times[k]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--points", type=int, default=1000, help="sweep points of the fast path")
    parser.add_argument("--before-points", type=int, default=50, help="points the reference path is timed on")
    parser.add_argument("--models", default="type1-paper,type1-3axis")
    parser.add_argument("--hours", type=float, default=24.0, help="the peak window, 0..HOURS h")
    parser.add_argument("--filtered-points", type=int, default=200, help="fix-interval sweep points (0: none)")
    args = parser.parse_args()

    import scipy.optimize  # noqa: F401  (imported once, before any timing)

    from errbudget.design import sweep_evaluation
    from errbudget.design.sweep import prepare
    from errbudget.model.keys import with_values
    from errbudget.model.modelfile import resolve
    from errbudget.stochastic.blas_threads import single_thread

    values = np.geomspace(1e-5, 3e-2, args.points)
    subset = np.unique(np.linspace(0, args.points - 1, min(args.before_points, args.points)).astype(int))

    def run(cls, model, metric, indices):
        sweep_evaluation.RESPONSES.clear()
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
    print(f"{'model':<14} {'metric':<30} {'before ms/pt':>12} {'after ms/pt':>12} {'ratio':>7} {'max rel diff':>13}"
          f" {'after, all points':>18}")
    for name in args.models.split(","):
        model = resolve(name)
        metric = f"peak {OUTPUT.get(name, 'north')} over 0..{args.hours:g} h"
        run(sweep_evaluation.FastPlantResponse, model, metric, subset[:2])       # warm-up
        fast_all, after_all = run(sweep_evaluation.FastPlantResponse, model, metric, np.arange(args.points))
        # before and after point by point, alternately, so that both see the same load of a shared machine
        fast, ref, before, after = [], [], 0.0, 0.0
        for i in subset:
            r, b = run(sweep_evaluation.PlantResponse, model, metric, np.array([i]))
            f, a = run(sweep_evaluation.FastPlantResponse, model, metric, np.array([i]))
            ref, fast = ref + r, fast + f
            before, after = before + b / subset.size, after + a / subset.size
        worst = max(abs(f.value / r.value - 1.0) for f, r in zip(fast, ref))
        print(f"{name:<14} {metric:<30} {before * 1e3:12.1f} {after * 1e3:12.1f} {before / after:6.1f}x "
              f"{worst:13.1e} {after_all * 1e3:15.1f} ms")
    print(f"(before and after: the same {subset.size} points, evenly spaced, timed alternately point by point, "
          f"values compared there; the last column: the fast path on all {args.points} points)")
    if args.filtered_points:
        filtered(args)


def filtered(args) -> None:
    import filterpy.kalman  # noqa: F401  (imported once, before any timing)
    import tempfile
    from pathlib import Path

    from errbudget.design.metrics import evaluate_filtered, parse_metric
    from errbudget.model.keys import parse_vary, with_values
    from errbudget.model.modelfile import load, resolve
    from errbudget.stochastic.blas_threads import single_thread

    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "type1-fix.toml"
        path.write_text(Path(resolve("type1-paper").path).read_text() + FIXES)
        model = load(str(path))
    count = args.filtered_points
    minutes = np.geomspace(5.0, 120.0, count)
    vary = parse_vary(model, "fixes.interval=" + ",".join(f"{float(m)!r} min" for m in minutes))
    metric = parse_metric(f"filtered peak nav_error over 0..{args.hours:g} h")
    models = [with_values(model, [(vary.key, x)], check=False) for x in vary.values]
    subset = np.unique(np.linspace(0, count - 1, min(args.before_points, count)).astype(int))

    def timed(fn, indices):
        t0 = time.process_time()
        with single_thread(10**6):
            out = [fn(models[i], metric, step=5.0) for i in indices]
        return out, (time.process_time() - t0) / len(indices)

    timed(evaluate_filtered, subset[:1])
    after_all, after_every = timed(evaluate_filtered, range(count))
    # before and after point by point, alternately, so that both see the same load of a shared machine
    before = after = 0.0
    ref = []
    for i in subset:
        r, b = timed(old_evaluate_filtered, [i])
        _, a = timed(evaluate_filtered, [i])
        ref += r
        before, after = before + b / subset.size, after + a / subset.size
    worst = max(abs(after_all[i].value / r.value - 1.0) for i, r in zip(subset, ref))
    print(f"\nfixes.interval sweep, {count} points geometric 5 min .. 2 h, {metric.text}, type1-paper + "
          f"[[fixes]] nav_error 100 m")
    print(f"{'type1-paper':<14} {'filtered peak nav_error':<30} {before * 1e3:12.1f} {after * 1e3:12.1f} "
          f"{before / after:6.1f}x {worst:13.1e} {after_every * 1e3:15.1f} ms")
    print(f"(before and after: the same {subset.size} points, timed alternately; the last column: all {count})")


if __name__ == "__main__":
    main()
