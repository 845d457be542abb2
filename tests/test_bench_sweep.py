"""benchmarks/bench_sweep.py keeps running against the library it measures (its "before" path patches the
filter's design recursion, whose signature a change of the library can break), and its two paths agree."""

from __future__ import annotations

import pathlib
import re
import runpy
import sys

REPO = pathlib.Path(__file__).resolve().parents[1]


def test_bench_sweep_runs_and_its_paths_agree(monkeypatch, capsys):
    monkeypatch.setattr(sys, "argv", ["bench_sweep.py", "--points", "2", "--before-points", "2", "--models",
                                      "type1-paper", "--filtered-points", "2", "--hours", "2"])
    runpy.run_path(str(REPO / "benchmarks" / "bench_sweep.py"), run_name="__main__")
    rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("type1-paper")]
    assert len(rows) == 2                                   # the plant sweep and the fix-interval sweep
    for line in rows:
        worst = float(re.search(r"x\s+(\S+)", line).group(1))   # max rel diff, after the ratio
        assert worst < 1e-9, line
