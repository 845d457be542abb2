"""Benchmark: how fast ``errbudget --help`` answers (target under 0.3 s).

The peer is the floor any click program pays — a bare interpreter that
imports click — run side by side in the same way (fresh subprocesses, best
of N). The ratio shows what errbudget adds on top; heavy modules (numpy,
scipy, pandas, pint, gtsam, matplotlib) must be imported lazily, so the
script also lists any of them that ``errbudget.cli`` imports at start-up.

Usage::

    python benchmarks/bench_startup.py [--repeat 10]
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import time

HEAVY = ("numpy", "scipy", "pandas", "pint", "gtsam", "matplotlib", "filterpy")


def best_of(cmd, repeat):
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=10)
    args = parser.parse_args()
    exe = shutil.which("errbudget")
    ours_cmd = [exe, "--help"] if exe else [sys.executable, "-m", "errbudget", "--help"]
    peer_cmd = [sys.executable, "-c", "import click"]
    ours = best_of(ours_cmd, args.repeat)
    peer = best_of(peer_cmd, args.repeat)
    probe = ("import sys, errbudget.cli; "
             f"print(','.join(m for m in {HEAVY!r} if m in sys.modules))")
    loaded = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout.strip()
    print(f"errbudget --help        {ours * 1000:8.1f} ms (best of {args.repeat}; target < 300 ms)")
    print(f"python -c 'import click'{peer * 1000:8.1f} ms")
    print(f"ratio                   {ours / peer:8.2f}x")
    print(f"heavy modules imported by errbudget.cli: {loaded or 'none'}")


if __name__ == "__main__":
    main()
