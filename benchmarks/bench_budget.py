"""Benchmark: a 24-hour budget at 1-minute outputs, errbudget end to end against a careful filterpy peer.

Side by side in one process, median of ``--repeat`` runs (default 5), interleaved:

(a) errbudget end to end, exactly as the command line runs it: ``errbudget.cli.main(["budget", "--at",
    <1440 times>])`` in-process (model loading, the budget and the rendering, stdout captured), for the
    default Markdown and for ``--format json``; and the library call alone (load + ``run_budget``).
    Also a fresh ``python -m errbudget budget --every 1min --until 24h`` subprocess (imports included).
(b) the careful peer, what an engineer would script by hand with filterpy: per source the same
    continuous-time system (``errbudget.stochastic.sources.augment``), discretised with filterpy's
    ``van_loan_discretization`` on the largest short step h = Δ/2^k with ρ(F)·h <= 1 (Van Loan's block
    exponential contains e^{-F h}, which grows like e^{|λ|h}: the stiff platform loop forbids long steps),
    doubled k times to the output interval Δ (Φ₂ = Φ², Q₂ = Q + Φ Q Φᵀ), then one
    ``KalmanFilter.predict()`` per output interval, recording H x and H P Hᵀ.
(c) the old naive loop, ``predict()`` every ``--step`` s, only when it is cheap (at most
    ``--naive-limit`` predict() calls in all), as a check of the peer.

Prints the agreement of the peer with errbudget (largest difference over the peak of the total) and the
ratios errbudget / peer (target <= 0.5).

Usage::

    python benchmarks/bench_budget.py [--hours 24] [--repeat 5] [--model type1-paper] [--quick]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import math
import os
import statistics
import subprocess
import sys
import time

import numpy as np


def peer_budget(model, times):
    """RMS of each source on the uniform grid ``times`` (s), filterpy by hand: Van Loan + doubling + predict()."""
    from filterpy.common import van_loan_discretization
    from filterpy.kalman import KalmanFilter

    from errbudget.plant.mechanisation import build_plant
    from errbudget.stochastic.sources import augment

    plant = build_plant(model)
    interval = float(times[1] - times[0]) if len(times) > 1 else float(times[0])
    out = []
    for source in model.sources:
        s = augment(plant, source)
        n = s.f.shape[0]
        lam, vec = np.linalg.eigh(s.w)
        g = vec * np.sqrt(np.clip(lam, 0, None))             # G G' = W
        rho = float(np.max(np.abs(np.linalg.eigvals(s.f)))) if n else 0.0
        k = max(0, math.ceil(math.log2(rho * interval))) if rho * interval > 1 else 0
        phi, q = van_loan_discretization(s.f, g, interval / 2.0**k)  # accurate: rho(F) h <= 1
        for _ in range(k):
            q = q + phi @ q @ phi.T                          # Q_2h = Q_h + Phi_h Q_h Phi_h'
            phi = phi @ phi                                  # Phi_2h = Phi_h^2
        kf = KalmanFilter(dim_x=n, dim_z=1)
        kf.F, kf.Q = phi, 0.5 * (q + q.T)
        kf.x = s.x0.reshape(n, 1).copy()
        kf.P = s.p0.copy()
        rms = np.empty((len(times), s.h.shape[0]))
        for i in range(len(times)):
            kf.predict()                                     # x = F x, P = F P F' + Q
            mean = s.h @ kf.x[:, 0]
            var = np.diag(s.h @ kf.P @ s.h.T)                # H P H'
            rms[i] = np.sqrt(mean**2 + np.clip(var, 0, None))
        out.append(rms)
    return out


def naive_budget(model, times, step):
    """The old naive peer: Van Loan on ``step`` s and predict() every ``step`` s."""
    from filterpy.common import van_loan_discretization
    from filterpy.kalman import KalmanFilter

    from errbudget.plant.mechanisation import build_plant
    from errbudget.stochastic.sources import augment

    plant = build_plant(model)
    per_output = int(round((times[1] - times[0]) / step))
    out = []
    for source in model.sources:
        s = augment(plant, source)
        n = s.f.shape[0]
        lam, vec = np.linalg.eigh(s.w)
        g = vec * np.sqrt(np.clip(lam, 0, None))
        phi, q = van_loan_discretization(s.f, g, step)
        kf = KalmanFilter(dim_x=n, dim_z=1)
        kf.F, kf.Q = phi, q
        kf.x = s.x0.reshape(n, 1).copy()
        kf.P = s.p0.copy()
        rms = []
        for _ in times:
            for _ in range(per_output):
                kf.predict()
            mean = s.h @ kf.x[:, 0]
            var = np.diag(s.h @ kf.P @ s.h.T)
            rms.append(np.sqrt(mean**2 + np.clip(var, 0, None)))
        out.append(np.array(rms))
    return out


def cli_in_process(args) -> float:
    """Wall time of ``errbudget.cli.main(args)`` with stdout captured (exit status checked)."""
    from errbudget.cli import main

    sink = io.StringIO()
    t0 = time.perf_counter()
    with contextlib.redirect_stdout(sink):
        try:
            main(args)                        # exits with the command's status, as the console script
            code = 0
        except SystemExit as exc:
            code = exc.code
    elapsed = time.perf_counter() - t0
    if code != 0:
        raise SystemExit(f"errbudget {' '.join(args[:1])} exited {code}")
    return elapsed


def library_call(name, times) -> tuple[float, object]:
    from errbudget.engine.budget import run_budget
    from errbudget.model.modelfile import resolve

    t0 = time.perf_counter()
    result = run_budget(resolve(name), times)
    return time.perf_counter() - t0, result


def fresh_subprocess(name, every, until) -> float:
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env = {**os.environ, "PYTHONPATH": root + os.pathsep + os.environ.get("PYTHONPATH", "")}
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "errbudget", "budget", name, "--every", every, "--until", until],
                   check=True, stdout=subprocess.DEVNULL, env=env, cwd=root)
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--hours", type=float, default=24.0, help="horizon, h (outputs every minute)")
    parser.add_argument("--repeat", type=int, default=5, help="runs of each side; the median is reported")
    parser.add_argument("--model", default="type1-paper")
    parser.add_argument("--step", type=float, default=0.05, help="step of the naive filterpy loop (c), s")
    parser.add_argument("--naive-limit", type=float, default=2e5,
                        help="run the naive loop (c) only below this many predict() calls in all")
    parser.add_argument("--subprocess", type=int, default=1, help="fresh subprocess runs (median reported)")
    parser.add_argument("--quick", action="store_true", help="4 h horizon, 3 runs, one subprocess run")
    args = parser.parse_args()
    if args.quick:
        args.hours, args.repeat = min(args.hours, 4.0), min(args.repeat, 3)
        args.subprocess = min(args.subprocess, 1)
    subruns = args.subprocess

    from errbudget.model.modelfile import resolve

    minutes = int(round(args.hours * 60))
    times = 60.0 * np.arange(1, minutes + 1)
    at = ",".join(f"{60 * i}s" for i in range(1, minutes + 1))
    md = ["budget", args.model, "--at", at]
    js = md + ["--format", "json"]

    # warm imports and caches of both sides once, outside the timings
    cli_in_process(md[:2] + ["--at", "60s,120s"])
    peer_budget(resolve(args.model), times[:2])

    t_md, t_json, t_lib, t_peer = [], [], [], []
    for _ in range(args.repeat):          # interleaved, so that a change in machine load hits both sides
        t_md.append(cli_in_process(md))
        t_json.append(cli_in_process(js))
        elapsed, ours = library_call(args.model, times)
        t_lib.append(elapsed)
        t0 = time.perf_counter()
        theirs = peer_budget(resolve(args.model), times)
        t_peer.append(time.perf_counter() - t0)
    t_sub = [fresh_subprocess(args.model, "1min", f"{minutes}min") for _ in range(subruns)]

    peak = float(np.max(ours.total_rms))
    print(f"model {args.model}: {times.size} outputs every 1 min to {args.hours:g} h; median of {args.repeat}")
    print(f"{'source':24s} {'kind':16s} {'max rms [rad]':>14s} {'peer - errbudget':>17s}  (over the peak)")
    worst = 0.0
    for c, ref in zip(ours.contributions, theirs):
        diff = float(np.max(np.abs(c.rms - ref))) / peak
        worst = max(worst, diff)
        print(f"{c.name:24s} {c.kind:16s} {float(np.max(c.rms)):14.3e} {diff:17.2e}")
    total_peer = np.sqrt(sum(r**2 for r in theirs))
    total_diff = float(np.max(np.abs(total_peer - ours.total_rms))) / peak
    print(f"agreement      {worst:10.2e}   (largest row difference / peak of the total; target ~1e-6)")
    print(f"agreement      {total_diff:10.2e}   (total RSS / its peak)")

    steps = times[-1] / args.step * len(ours.contributions)
    if times.size > 1 and steps <= args.naive_limit:
        t0 = time.perf_counter()
        naive = naive_budget(resolve(args.model), times, args.step)
        t_naive = time.perf_counter() - t0
        naive_diff = max(float(np.max(np.abs(c.rms - r))) for c, r in zip(ours.contributions, naive)) / peak
        print(f"naive loop     {t_naive:10.3f} s    predict() every {args.step:g} s; agreement {naive_diff:.2e}")
    else:
        print(f"naive loop     skipped ({steps:.3g} predict() calls above --naive-limit {args.naive_limit:g})")

    med = statistics.median
    print(f"errbudget CLI, md     {med(t_md):8.3f} s   (in-process errbudget.cli.main, model + budget + render)")
    print(f"errbudget CLI, json   {med(t_json):8.3f} s")
    print(f"errbudget library     {med(t_lib):8.3f} s   (load + run_budget)")
    print(f"errbudget subprocess  {med(t_sub):8.3f} s   (fresh python -m errbudget budget --every 1min, "
          f"imports included; median of {subruns})")
    print(f"filterpy peer         {med(t_peer):8.3f} s   (load + Van Loan + doubling + predict() per output)")
    print(f"ratio md              {med(t_md) / med(t_peer):8.2f}    (errbudget / peer; target <= 0.5)")
    print(f"ratio json            {med(t_json) / med(t_peer):8.2f}")
    print(f"ratio library         {med(t_lib) / med(t_peer):8.2f}")


if __name__ == "__main__":
    main()
