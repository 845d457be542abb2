"""Benchmark: start-up of ``errbudget --help`` and of ``errbudget budget`` end to end.

Each command runs in fresh subprocesses (``python -m errbudget`` from this
source tree), the median of ``--repeat`` runs (5 by default) is printed with
the target beside it: both under 0.5 s on the development machine (stated,
not asserted). The floors, ``python -c 'import click'`` (any click program)
and ``python -c 'import numpy, click'`` (any click program that computes with
numpy), are timed the same way for comparison, and the script lists the heavy
modules that ``errbudget.cli`` imports at start-up (there should be none).

The package's bytecode is compiled first (``compileall``), as ``pip install``
does for an installed package: with ``PYTHONDONTWRITEBYTECODE`` set (some
containers set it) a source tree is otherwise recompiled on every start, which
is not what a user's installation does.

Usage::

    python benchmarks/bench_startup.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import compileall
import os
import pathlib
import statistics
import subprocess
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
HEAVY = ("numpy", "scipy", "pandas", "pint", "gtsam", "matplotlib", "filterpy", "tabulate")
TARGET_S = 0.5


def median_of(cmd, repeat: int, env) -> float:
    """Median wall time of ``repeat`` fresh runs of ``cmd`` (after one untimed warm-up run)."""
    subprocess.run(cmd, check=True, capture_output=True, env=env, cwd=ROOT)  # warms the file cache and the units cache
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True, env=env, cwd=ROOT)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    compileall.compile_dir(ROOT / "errbudget", quiet=1)
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    ours = [sys.executable, "-m", "errbudget"]
    rows = [("errbudget --help", ours + ["--help"], f"target < {TARGET_S:g} s"),
            ("errbudget budget", ours + ["budget"], f"target < {TARGET_S:g} s"),
            ("python -c 'import click'", [sys.executable, "-c", "import click"], "floor of a click program"),
            ("python -c 'import numpy, click'", [sys.executable, "-c", "import numpy, click"],
             "floor of a click program using numpy")]
    print(f"median of {args.repeat} fresh processes each; {os.cpu_count()} cores, load average "
          f"{', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    for label, cmd, note in rows:
        t = median_of(cmd, args.repeat, env)
        print(f"{label:32s} {t * 1000:8.1f} ms   ({note})")
    probe = f"import sys, errbudget.cli; print(','.join(m for m in {HEAVY!r} if m in sys.modules))"
    loaded = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True, cwd=ROOT,
                            env=env).stdout.strip()
    print(f"heavy modules imported by errbudget.cli: {loaded or 'none'}")


if __name__ == "__main__":
    main()
