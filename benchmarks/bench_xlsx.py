"""Benchmark: ``budget --format xlsx`` against ``--format md`` on a long, fine grid.

Each format runs once in a fresh subprocess (``python -m errbudget budget --every
EVERY --until UNTIL --format F -o FILE`` from this source tree); the script prints
the wall time and the peak resident memory of each (``ru_maxrss`` of the child),
and the ratio xlsx/md, whose target is at most 3 (stated, not asserted). The
default grid is the one a user reported (1 s over 24 h: 86 401 rows, 196 s and
3 GB for xlsx when openpyxl built every cell).

Usage::

    python benchmarks/bench_xlsx.py [--every 1s] [--until 24h] [--model type1-paper]
"""

from __future__ import annotations

import argparse
import os
import pathlib
import resource
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
TARGET_RATIO = 3.0


def run(fmt: str, args, folder: pathlib.Path) -> tuple[float, float]:
    """Wall time (s) and peak RSS (MiB) of one ``budget`` run writing ``fmt``."""
    out = folder / f"budget.{fmt}"
    cmd = [sys.executable, "-m", "errbudget", "budget", args.model, "--every", args.every, "--until", args.until,
           "--format", fmt, "-o", str(out)]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    start = time.perf_counter()
    subprocess.run(cmd, check=True, env=env, cwd=ROOT, capture_output=True)
    wall = time.perf_counter() - start
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss   # KiB on Linux; the largest child so far
    return wall, max(peak, before) / 1024


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--every", default="1s")
    parser.add_argument("--until", default="24h")
    parser.add_argument("--model", default="type1-paper")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = pathlib.Path(tmp)
        md_s, md_mb = run("md", args, folder)      # md first: the peak RSS is a running maximum over children
        xlsx_s, xlsx_mb = run("xlsx", args, folder)
        sizes = {f: (folder / f"budget.{f}").stat().st_size / 2**20 for f in ("md", "xlsx")}
    print(f"budget {args.model} --every {args.every} --until {args.until}")
    print(f"  md   : {md_s:7.2f} s, peak RSS {md_mb:7.1f} MiB, {sizes['md']:.1f} MiB written")
    print(f"  xlsx : {xlsx_s:7.2f} s, peak RSS <= {xlsx_mb:7.1f} MiB, {sizes['xlsx']:.1f} MiB written")
    print(f"  ratio xlsx/md: {xlsx_s / md_s:.2f} (target <= {TARGET_RATIO:g})")


if __name__ == "__main__":
    main()
