"""Benchmark: the 24-hour filter error budget of each shipped model, errbudget against a hand-written filterpy loop.

Both sides compute the same thing: the optimal filter aided by 100 m position fixes (the intervals of
docs/kalman.md), outputs every 5 minutes, and one row per source through the closed loop with the
filter's fixed gains (plus the fix noise's row).

(a) errbudget: ``run_filter`` (library call; the model is loaded outside the timing).
(b) the peer, what an engineer would script by hand: the whole plant plus one shaping state per
    non-white source; discretised with filterpy's ``van_loan_discretization`` on the short step
    h = Δ/2^k with ρ(F)·h <= 1 and doubled to Δ (Φ₂ = Φ², Q₂ = Q + Φ Q Φᵀ); the gains from a filterpy
    ``KalmanFilter`` (predict / update); then per source the covariance of [x, x̂] propagated with plain
    numpy, P = M P Mᵀ + Q between outputs and P = A P Aᵀ (+ K r Kᵀ) at each fix.

Prints, per model, the agreement of the totals (largest difference / peak) and the time ratio
errbudget / peer.

Usage::

    python benchmarks/bench_filter.py [--hours 24] [--repeat 3] [--model NAME ...]
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np

#: Fix of each shipped model (docs/kalman.md) and the output step, s.
FIXES = {"type1-paper": "nav_error 100 m every 100 min", "type2-paper": "nav_error 100 m every 100 min",
         "type1-3axis": "north,east 100 m every 55 min", "type2-3axis": "north,east 100 m every 55 min"}
STEP = 300.0


def _discretise(f, w, dt):
    from filterpy.common import van_loan_discretization

    lam, vec = np.linalg.eigh(0.5 * (w + w.T))
    g = vec * np.sqrt(np.clip(lam, 0, None))                 # G G' = W
    rho = float(np.max(np.abs(np.linalg.eigvals(f))))
    k = max(0, math.ceil(math.log2(rho * dt))) if rho * dt > 1 else 0
    phi, q = van_loan_discretization(f, g, dt / 2.0**k)      # accurate: rho(F) h <= 1
    for _ in range(k):
        q = q + phi @ q @ phi.T                              # Q_2h = Q_h + Phi_h Q_h Phi_h'
        phi = phi @ phi                                      # Phi_2h = Phi_h^2
    return phi, 0.5 * (q + q.T)


def _system(plant, sources):
    """F, per-source W_j and P0_j, H of the whole plant plus shaping states (deterministic as its square)."""
    n0 = plant.a.shape[0]
    shaped = [s for s in sources if s.kind != "white"]
    n = n0 + len(shaped)
    f = np.zeros((n, n))
    f[:n0, :n0] = plant.a
    h = np.zeros((plant.c.shape[0], n))
    h[:, :n0] = plant.c
    ws, p0s, k = [], [], n0
    for s in sources:
        j = plant.inputs.index(s.channel)
        w, p0 = np.zeros((n, n)), np.zeros((n, n))
        if s.kind == "white":
            w[:n0, :n0] = np.outer(plant.b[:, j], plant.b[:, j]) * s.value**2
        else:
            f[:n0, k] = plant.b[:, j]
            h[:, k] = plant.d[:, j]
            if s.kind == "gauss_markov":
                f[k, k] = -1.0 / s.correlation_time
                w[k, k] = 2.0 * s.value**2 / s.correlation_time
                p0[k, k] = s.value**2
            elif s.kind == "random_walk":
                w[k, k] = s.value**2
            else:                                            # random constant, deterministic
                p0[k, k] = s.value**2
            k += 1
        ws.append(w)
        p0s.append(p0)
    return f, ws, p0s, h


def peer_filter(model, fix, times):
    """Per-source actual RMS (T', p) on the records (outputs; before and after each fix), by hand."""
    from filterpy.kalman import KalmanFilter

    from errbudget.plant.mechanisation import build_plant

    plant = build_plant(model)
    f, ws, p0s, h = _system(plant, model.sources)
    n = f.shape[0]
    phi, qd = _discretise(f, sum(ws), STEP)
    rows = [h[plant.outputs.index(o)] for o in fix.outputs]
    r_var = [fix.sd_rad(o, model.earth.radius) ** 2 for o in fix.outputs]
    fix_at = set(np.round(fix.times(times[-1]), 6).tolist())
    kf = KalmanFilter(dim_x=n, dim_z=1)
    kf.F, kf.Q, kf.P = phi, qd, sum(p0s)
    gains = []                                               # per step: [(K, h, r)] at a fix, [] otherwise
    for t in times:
        kf.predict()                                         # P = F P F' + Q
        done = []
        if round(float(t), 6) in fix_at:
            for hr, r in zip(rows, r_var):
                kf.update(np.zeros(1), R=np.array([[r]]), H=hr.reshape(1, n))   # Joseph form
                done.append((kf.K[:, 0].copy(), hr, r))
        gains.append(done)
    m = np.zeros((2 * n, 2 * n))
    m[:n, :n] = m[n:, n:] = phi
    e = np.hstack([h, -h])
    out = []
    components = [(w, p0, False) for w, p0 in zip(ws, p0s)] + [(np.zeros((n, n)), np.zeros((n, n)), True)]
    for w, p0, noise in components:
        q = np.zeros((2 * n, 2 * n))
        if np.any(w):
            q[:n, :n] = _discretise(f, w, STEP)[1]
        p = np.zeros((2 * n, 2 * n))
        p[:n, :n] = p0
        rec = []
        for done in gains:
            p = m @ p @ m.T + q                              # between outputs: [x, x_hat] -> [Phi x + w, Phi x_hat]
            if done:
                rec.append(np.diag(e @ p @ e.T))
            for k, hr, r in done:
                a = np.eye(2 * n)
                a[n:, :n] = np.outer(k, hr)                  # x_hat += K (h x + v - h x_hat)
                a[n:, n:] -= np.outer(k, hr)
                p = a @ p @ a.T
                if noise:
                    p[n:, n:] += np.outer(k, k) * r
            rec.append(np.diag(e @ p @ e.T))
        out.append(np.sqrt(np.clip(np.array(rec), 0, None)))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--hours", type=float, default=24.0)
    parser.add_argument("--repeat", type=int, default=3, help="runs of each side; the median is reported")
    parser.add_argument("--model", action="append", default=None, help="shipped model (default: all four)")
    args = parser.parse_args()

    from errbudget.model.fixes import parse_fix
    from errbudget.filtering.run import run_filter
    from errbudget.model.modelfile import resolve

    times = STEP * np.arange(1, int(round(args.hours * 3600 / STEP)) + 1)
    print(f"{'model':12s} {'rows':>4s} {'errbudget [s]':>13s} {'peer [s]':>9s} {'ratio':>6s} {'agreement':>10s}")
    for name in args.model or list(FIXES):
        model = resolve(name)
        fix = parse_fix(FIXES[name])
        run_filter(model, times[:2], fixes=[fix])            # warm imports and caches of both sides
        peer_filter(model, fix, times[:2])
        t_ours, t_peer = [], []
        for _ in range(args.repeat):                         # interleaved: a change in load hits both
            t0 = time.perf_counter()
            ours = run_filter(model, times, fixes=[fix])
            t_ours.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            theirs = peer_filter(model, fix, times)
            t_peer.append(time.perf_counter() - t0)
        total_peer = np.sqrt(sum(r**2 for r in theirs))
        peak = float(np.max(ours.total_rms))
        agreement = float(np.max(np.abs(total_peer - ours.total_rms))) / peak
        a, b = statistics.median(t_ours), statistics.median(t_peer)
        print(f"{name:12s} {len(ours.contributions):4d} {a:13.3f} {b:9.3f} {a / b:6.2f} {agreement:10.2e}")


if __name__ == "__main__":
    main()
