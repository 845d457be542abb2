"""Issue 9: every command that used to exit 3 near Schuler-period multiples now exits 0.

Each failing command of the issue, run through the click CLI (``errbudget.cli.cli``)
or, for the benchmark, as the script run in-process. The engine behind them is tested against
independent references in ``tests/test_propagation_robust.py``.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
DAY = 86400.0
SCHULER = 2 * np.pi * np.sqrt(6.4e6 / 9.8)    # s, the shipped models' Schuler period (R = 6.4e6 m, g = 9.8 m/s^2)

# ----------------------------------------------------------------------------- the failing commands of issue 9

MU = """name = "mu"
mechanisation = "type1"
[[sources]]
name = "gyro"
acts_on = "float_torque"
kind = "random_constant"
value = "0.02 deg/h"
"""


def _cli(args):
    from click.testing import CliRunner

    from errbudget.cli import cli

    return CliRunner().invoke(cli, args, catch_exceptions=False)


def _minutes(step: float, stop: float) -> str:
    return ",".join(f"{t:g}s" for t in np.arange(step, stop + 1, step))


@pytest.mark.parametrize("at", ["5077s,5078s", "10154s,10155s"])
def test_mu_at_schuler_multiples_exits_0(tmp_path, at):
    path = tmp_path / "mu.toml"
    path.write_text(MU)
    res = _cli(["budget", str(path), "--at", at])
    assert res.exit_code == 0, res.output


def test_default_model_every_minute_to_24_h_exits_0():
    res = _cli(["budget", "type1-paper", "--at", _minutes(60.0, DAY), "--format", "csv"])
    assert res.exit_code == 0, res.output


def _minutes_near_schuler_multiples(stop: float, window: float = 300.0) -> str:
    """The 1-minute grid to ``stop``, kept within ``window`` of each Schuler-period multiple (where a
    constant error passes through zero and issue 9's exit 3 happened) and at ``stop``."""
    t = np.arange(60.0, stop + 1, 60.0)
    k = np.round(t / SCHULER)
    keep = (np.abs(t - k * SCHULER) <= window) | (t == t[-1])
    return ",".join(f"{x:g}s" for x in t[keep])


@pytest.mark.slow
def test_type1_3axis_minutes_near_every_schuler_multiple_to_3_days_exits_0():
    res = _cli(["budget", "type1-3axis", "--at", _minutes_near_schuler_multiples(3 * DAY), "--format", "csv"])
    assert res.exit_code == 0, res.output
    assert len(res.output.splitlines()) > 8


@pytest.mark.slow
def test_sweep_peak_over_24_h_exits_0():
    res = _cli(["sweep", "type1-paper", "--vary", "tuning.mistuning=1e-3,2e-3",
                "--metric", "peak nav_error over 0..24 h"])
    assert res.exit_code == 0, res.output


def test_three_axis_peak_search_with_nanosecond_first_steps_exits_0():
    """The peak search's grid starts with nanosecond steps; over them the white gyro drift's Q_d has
    variances below its own rounding level (this was exit 3, "not positive semi-definite")."""
    res = _cli(["sweep", "type1-3axis", "--vary", "tuning.mistuning=1e-3", "--metric", "peak north over 0..4 h"])
    assert res.exit_code == 0, res.output
    assert "1.44e+04" in res.output   # the peak of the north error is at the end of the window


def test_plot_30_days_exits_0(tmp_path):
    res = _cli(["plot", "type1-paper", "--until", "30d", "-o", str(tmp_path / "p.png")])
    assert res.exit_code == 0, res.output


def test_montecarlo_10_minute_grid_to_24_h_exits_0():
    res = _cli(["montecarlo", "type1-paper", "--runs", "200", "--seed", "1", "--at", _minutes(600.0, DAY)])
    assert res.exit_code in (0, 1), res.output   # 1 would be a chi-square verdict, never a numerical failure


def test_bench_budget_runs(monkeypatch, capsys):
    """The benchmark script runs end to end, as ``__main__`` in this process (its own fresh
    ``python -m errbudget`` subprocess included), on the smallest grid that takes every path: three
    1-minute outputs, one run of each side, the naive loop (c) too; its engine half at 24 h is the
    1-minute budget above. The peer agrees with errbudget (the script prints the agreement)."""
    import runpy

    monkeypatch.setattr(sys, "argv", ["bench_budget.py", "--hours", "0.05", "--repeat", "1", "--subprocess", "1",
                                      "--step", "0.5"])
    monkeypatch.chdir(REPO)
    runpy.run_path(str(REPO / "benchmarks" / "bench_budget.py"), run_name="__main__")
    out = capsys.readouterr().out
    assert "model type1-paper: 3 outputs every 1 min to 0.05 h; median of 1" in out
    agreement = [float(line.split()[1]) for line in out.splitlines() if line.startswith("agreement")]
    assert len(agreement) == 2 and all(a < 1e-5 for a in agreement), out
    assert "naive loop" in out and "skipped" not in out
    for label in ("errbudget CLI, md", "errbudget subprocess", "filterpy peer", "ratio md", "ratio library"):
        assert label in out, label


def _ferry(tmp_path) -> Path:
    """A new user's model: type 2 on a ferry, 12 kn on course 45 deg at 41.4 N, lag 0 (and an [alignment])."""
    text = (REPO / "models" / "type2-3axis.toml").read_text(encoding="utf-8")
    for key, value in (("speed", '"12 knot"'), ("course", '"45 deg"'), ("latitude", '"41.4 deg"'),
                       ("mistuning", "2e-4")):
        text, n = re.subn(rf"(?m)^{key}\s*=.*$", f"{key} = {value}", text, count=1)
        assert n == 1, key
    path = tmp_path / "ferry.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_undamped_three_axis_model_moving_north_east_runs_every_minute_through_two_schuler_periods(tmp_path):
    """The ferry: every minute to 3 h (through the first two Schuler-period multiples, where issue 9's exit 3
    happened) and a Monte Carlo beside it, exit 0; the frozen-track growth L' tan L / 2 once ended it with exit 3
    (with the plant's growth allowance set to 0 both commands still exit 2 at once, at any horizon: the check
    is on every segment's loop, not on what grows). The day-long voyage itself is checked against an
    independent reference in test_voyage.py and test_voyage_cli.py."""
    path = _ferry(tmp_path)
    r = _cli(["budget", str(path), "--every", "1min", "--until", "3h", "--format", "csv",
              "-o", str(tmp_path / "b.csv")])
    assert r.exit_code == 0, r.output
    assert len((tmp_path / "b.csv").read_text().splitlines()) > 180
    r = _cli(["montecarlo", str(path), "--runs", "200", "--at", "1h,3h", "--format", "json"])
    assert r.exit_code == 0, r.output


def test_aligned_budget_and_montecarlo_of_the_moving_ferry_exit_0(tmp_path):
    """``--aligned`` on the ferry: the initial misalignment's system carries the plant's growth allowance
    as every source's does (it once did not, and both commands ended with exit 3 at their first time, so a
    3-h run fails without it as the 26-h one did)."""
    path = _ferry(tmp_path)
    r = _cli(["budget", str(path), "--aligned", "--every", "30min", "--until", "3h", "--format", "json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    initial = [s for s in doc["sources"] if s["name"].startswith("initial misalignment")]
    assert len(initial) == 1 and np.all(np.isfinite(initial[0]["rms_rad"]["north"]))
    assert min(initial[0]["rms_rad"]["north"]) > 0
    r = _cli(["montecarlo", str(path), "--aligned", "--runs", "300", "--at", "1h,3h", "--format", "json"])
    assert r.exit_code in (0, 1), r.output     # 1 would be a chi-square verdict, never a numerical failure
