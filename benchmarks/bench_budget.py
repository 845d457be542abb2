"""Benchmark: a 24-hour budget at 1-minute outputs, errbudget against filterpy by hand.

The peer approach is what a navigation engineer would write by hand: the same
continuous-time error model per source, discretised with filterpy's own
``van_loan_discretization`` on a step short enough for Van Loan's method to be
accurate (the platform poles near 70 rad/s forbid long steps: the block
exponential contains e^{+|λ|Δt}), then ``KalmanFilter.predict`` stepped through
the day, sampling the covariance every minute. Both run in this process; the
script prints the largest relative disagreement of the RMS (target < 1e-9)
and the end-to-end speed ratio.

Usage::

    python benchmarks/bench_budget.py [--hours 24] [--step 0.05] [--model type1-paper]
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def filterpy_budget(model, times, step):
    """RMS of each source on ``times`` (s), by filterpy predict() every ``step`` seconds."""
    from filterpy.common import van_loan_discretization
    from filterpy.kalman import KalmanFilter

    from errbudget.plant.mechanisation import build_plant
    from errbudget.stochastic.sources import augment

    plant = build_plant(model)
    out = []
    for source in model.sources:
        s = augment(plant, source)
        n = s.f.shape[0]
        lam, vec = np.linalg.eigh(s.w)
        g = vec * np.sqrt(np.clip(lam, 0, None))          # G G' = W
        phi, q = van_loan_discretization(s.f, g, step)
        kf = KalmanFilter(dim_x=n, dim_z=1)
        kf.F, kf.Q = phi, q
        kf.x = s.x0.reshape(n, 1).copy()
        kf.P = s.p0.copy()
        per_output = int(round((times[1] - times[0]) / step))
        rms = []
        for _ in times:
            for _ in range(per_output):
                kf.predict()                                 # x = F x, P = F P F' + Q
            mean = s.h @ kf.x[:, 0]
            var = np.diag(s.h @ kf.P @ s.h.T)
            rms.append(np.sqrt(mean**2 + np.clip(var, 0, None)))
        out.append(np.array(rms))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--hours", type=float, default=24.0)
    parser.add_argument("--step", type=float, default=0.05, help="filterpy inner step, s")
    parser.add_argument("--model", default="type1-paper")
    args = parser.parse_args()

    from errbudget.analysis.budget import run_budget
    from errbudget.model.modelfile import resolve

    model = resolve(args.model)
    times = np.arange(60.0, args.hours * 3600.0 + 1.0, 60.0)
    run_budget(model, times[:2])  # warm imports for both sides

    t0 = time.perf_counter()
    ours = run_budget(resolve(args.model), times)
    t_ours = time.perf_counter() - t0

    t0 = time.perf_counter()
    theirs = filterpy_budget(resolve(args.model), times, args.step)
    t_theirs = time.perf_counter() - t0

    rows, total_ours, total_theirs = [], 0.0, 0.0
    print(f"{'source':24s} {'kind':16s} {'max rms [rad]':>14s} {'max rel diff':>14s}")
    for c, ref in zip(ours.contributions, theirs):
        scale = np.max(np.abs(ref))
        rel = np.max(np.abs(c.rms - ref)) / scale if scale else 0.0
        rows.append((c.name, scale, rel))
        total_ours = total_ours + c.rms**2
        total_theirs = total_theirs + ref**2
        print(f"{c.name:24s} {c.kind:16s} {scale:14.3e} {rel:14.3e}")
    total_rel = np.max(np.abs(np.sqrt(total_ours) - np.sqrt(total_theirs))) / np.max(np.sqrt(total_theirs))
    print(f"model {model.name}: {times.size} outputs over {args.hours:g} h, filterpy step {args.step:g} s "
          f"({int(round(times[-1] / args.step))} predict() calls per source)")
    print(f"errbudget      {t_ours:10.3f} s")
    print(f"filterpy       {t_theirs:10.3f} s")
    print(f"speed ratio    {t_theirs / t_ours:10.1f}x   (filterpy time / errbudget time, end to end)")
    big = max(r[1] for r in rows)
    major = max(r[2] for r in rows if r[1] >= 1e-4 * big)
    print(f"agreement      {major:10.2e}   (every row above 1e-4 of the largest; target < 1e-9)")
    print(f"agreement      {max(r[2] for r in rows):10.2e}   (every row)")
    print(f"agreement      {total_rel:10.2e}   (total RSS; target < 1e-9)")
    print("note: a row far below the others (the 2e-8 rad gimbal torque) can differ by more over 24 h: the\n"
          "      filterpy loop adds the roundoff of the 1e-6 N m input state at each of its ~1.7e6 steps, while\n"
          "      errbudget matches the exact partial-fraction solution to 1e-9 (tests/test_singleaxis.py).")


if __name__ == "__main__":
    main()
