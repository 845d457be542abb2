"""``--every/--until``: a uniform output grid for ``budget`` and ``montecarlo`` (issue 10).

A 1-minute grid over 100 days is 144 000 times, beyond the command-line length
limit as ``--at`` values; the grid is built by the library
(:func:`errbudget.engine.budget.uniform_grid`) and equals the same times given
one by one.
"""

from __future__ import annotations

import json

import click
import numpy as np
import pytest
from click.testing import CliRunner

from errbudget.engine.budget import MAX_GRID_POINTS, run_budget, uniform_grid
from errbudget.cli import cli
from errbudget.errors import InputError
from errbudget.model.modelfile import load_default


def _run(args):
    return CliRunner().invoke(cli, args, catch_exceptions=False)


def test_uniform_grid_is_k_times_every_inclusive():
    grid = uniform_grid(60.0, 86400.0)
    assert grid.size == 1440 and grid[0] == 60.0 and grid[-1] == 86400.0
    assert np.array_equal(grid, 60.0 * np.arange(1, 1441))


def test_uniform_grid_appends_an_until_between_steps():
    assert uniform_grid(600.0, 1000.0).tolist() == [600.0, 1000.0]
    assert uniform_grid(0.1, 0.3).tolist() == pytest.approx([0.1, 0.2, 0.3], rel=1e-15)
    assert uniform_grid(0.1, 0.3).size == 3                        # 0.3/0.1 = 2.9999999999999996


@pytest.mark.parametrize("every, until, field", [(0.0, 60.0, "every"), (-1.0, 60.0, "every"),
                                                 (60.0, 30.0, "until"), (60.0, 1e8, "until"),
                                                 (float("nan"), 60.0, "every"), (1e-3, 1e7, "every")])
def test_uniform_grid_refuses_bad_grids(every, until, field):
    with pytest.raises(InputError) as info:
        uniform_grid(every, until)
    assert info.value.field == field


def test_max_grid_points_allows_a_minute_grid_over_100_days():
    assert 144_000 <= MAX_GRID_POINTS


def test_budget_every_equals_the_same_at_times():
    every = _run(["budget", "--every", "10min", "--until", "2h", "--format", "json"])
    at = _run(["budget", "--at", ",".join(f"{600 * i}s" for i in range(1, 13)), "--format", "json"])
    assert every.exit_code == 0 and at.exit_code == 0
    assert json.loads(every.stdout) == json.loads(at.stdout)
    assert json.loads(every.stdout)["times_s"] == [600.0 * i for i in range(1, 13)]


def test_budget_every_a_day_at_one_minute():
    res = _run(["budget", "--every", "1min", "--until", "24h", "--format", "json"])
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout)
    assert len(data["times_s"]) == 1440 and data["times_s"][-1] == 86400.0
    ref = run_budget(load_default(), [3600.0, 86400.0])
    total = np.array(data["total_rms_rad"]["nav_error"])
    assert total[[59, -1]] == pytest.approx(ref.total_rms[:, 0], rel=1e-12)


@pytest.mark.parametrize("args, message", [
    (["--at", "1h", "--every", "1min", "--until", "2h"], "--at and --every/--until exclude each other"),
    (["--at", "1h", "--every", "1min"], "--at and --every/--until exclude each other"),
    (["--every", "1min"], "--every and --until go together"),
    (["--until", "1h"], "--every and --until go together"),
    (["--every", "0s", "--until", "1h"], "--every"),
    (["--every", "1 m", "--until", "1h"], "--every"),
    (["--every", "10min", "--until", "1min"], "--until"),
    (["--every", "1ms", "--until", "100 day"], "at most 1000000 output times"),
])
def test_grid_usage_errors_exit_2(args, message):
    for command in (["budget"], ["montecarlo", "--runs", "2"]):
        res = _run(command + args)
        assert res.exit_code == 2, (command, args, res.output)
        assert message in res.output


def test_montecarlo_every():
    res = _run(["montecarlo", "--runs", "50", "--every", "30min", "--until", "2h", "--format", "json"])
    assert res.exit_code in (0, 1), res.output
    assert json.loads(res.stdout)["times_s"] == [1800.0, 3600.0, 5400.0, 7200.0]


def test_help_shows_the_grid_options():
    for command in ("budget", "montecarlo"):
        res = _run([command, "--help"])
        assert "--every" in res.output and "--until" in res.output
    assert "--every 1min --until 24h" in _run(["budget", "--help"]).output


@pytest.mark.parametrize("text", ["600s", "600 s", "1h", "1.5 h", "0.25h", "90min", "1e3s", "2.5e-1 h", "3 day",
                                  "10 minutes", "7 hours", "1. h", "86400s", "0s", "1e7 s"])
def test_at_fast_path_equals_pint(text):
    from errbudget import units
    from errbudget.cli.common import parse_times

    assert parse_times([text]) == [units.parse_time(text)]


def test_at_fast_path_on_a_grid_and_its_errors():
    from errbudget import units
    from errbudget.cli.common import parse_times

    rng = np.random.default_rng(3)
    texts = [f"{v:.6g} {u}" for v, u in zip(rng.uniform(0, 100, 300), rng.choice(["s", "min", "h", "ms"], 300))]
    assert parse_times([",".join(texts)]) == sorted(set(units.parse_time(t) for t in texts))
    for bad, message in [("1e8 s", "expected a time"), ("5 m", "expected"), ("5 parsecs", "")]:
        res = _run(["budget", "--at", bad])
        assert res.exit_code == 2 and message in res.output


def _option_help(command: str) -> dict[str, str]:
    """Each option of ``command`` (by its first long name) and its help, as click declares it."""
    ctx = click.Context(cli)
    cmd = cli.get_command(ctx, command)
    return {next(o for o in p.opts if o.startswith("--")): p.help for p in cmd.params
            if isinstance(p, click.Option)}


def test_each_option_family_is_declared_once():
    """--at/--every/--until, --workers/--scheduler, --filter/--fix/--design/--design-omit: one declaration
    (cli/common.py), so the same words in every command that takes them."""
    families = {"--every": ["budget", "montecarlo", "filter"], "--until": ["budget", "montecarlo", "filter"],
                "--at": ["montecarlo", "filter"],
                "--workers": ["sweep", "montecarlo"], "--scheduler": ["sweep", "montecarlo"],
                "--filter": ["allocate", "gate", "sensitivity", "montecarlo"],
                "--fix": ["filter", "allocate", "gate", "sensitivity", "montecarlo"],
                "--design": ["filter", "allocate", "gate", "sensitivity", "montecarlo"],
                "--design-omit": ["filter", "allocate", "gate", "sensitivity", "montecarlo"]}
    helps = {c: _option_help(c) for c in {c for cs in families.values() for c in cs}}
    for option, commands in families.items():
        texts = {helps[c][option] for c in commands}
        assert len(texts) == 1, (option, texts)
    assert "'legs'" in _option_help("budget")["--at"] and "'legs'" not in helps["filter"]["--at"]
