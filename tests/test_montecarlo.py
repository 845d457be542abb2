"""Monte Carlo validation (errbudget.engine.montecarlo): the simulation agrees with the covariance.

Every stochastic assertion is seeded and made against a chi-square band, so it
cannot flake: N s^2 / sigma^2 ~ chi2(N) for the sample mean square s^2 of N
zero-mean Gaussian outputs of variance sigma^2.
"""

from __future__ import annotations

import json
import tracemalloc
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis_profiles import examples
from scipy.stats import chi2

from errbudget.engine import montecarlo as mc
from errbudget.engine.budget import DEFAULT_TIMES, run_budget
from errbudget.stochastic.discretize import discretize
from errbudget.errors import InputError, NumericalError
from errbudget.plant.mechanisation import build_plant
from errbudget.model.modelfile import loads, resolve
from errbudget.stochastic.sources import augment

from clihelpers import run

TIMES = (0.0,) + DEFAULT_TIMES          # 0, 10 min, 30 min, 1 h, 2 h, 4 h

SOURCES = {
    # white drift: the report's quality figure Q, rms = Q sqrt(t) (4.31)
    "white": 'kind = "white"\nvalue = "0.001 deg/sqrt(h)"',
    # drift-rate random walk: u' = w
    "random_walk": 'kind = "random_walk"\nvalue = "0.002 deg/h/sqrt(h)"',
    # first-order Gauss-Markov drift, stationary from t = 0
    "gauss_markov": 'kind = "gauss_markov"\nvalue = "0.005 deg/h"\ncorrelation_time = "1 h"',
}


def small_model(mechanisation: str, kind: str, *, acts_on: str = "float_torque", extra: str = "") -> object:
    return loads(f'''
name = "{mechanisation}-{kind}"
mechanisation = "{mechanisation}"

[[sources]]
name = "{kind} source"
acts_on = "{acts_on}"
{SOURCES[kind]}
{extra}
''', source=f"<{mechanisation}-{kind}>")


@settings(max_examples=examples(60))
@given(runs=st.integers(1, 10**7), level=st.floats(0.5, 1 - 1e-9),
       variance=st.floats(1e-30, 1e30, allow_subnormal=False))
def test_chi2_band_is_scipy_stats_chi2(runs, level, variance):
    """The band's quantiles (scipy.special's inverse incomplete gammas) against scipy.stats.chi2.ppf."""
    low, high = mc.chi2_band(variance, runs, level)
    tail = 0.5 * (1 - level)
    assert low == pytest.approx(variance * chi2.ppf(tail, runs) / runs, rel=1e-11)
    # the upper quantile through isf (chi2.ppf(1 - tail) loses the digits of tail when forming 1 - tail)
    assert high == pytest.approx(variance * chi2.isf(tail, runs) / runs, rel=1e-11)
    assert low < variance < high


@pytest.mark.parametrize("mechanisation", ["type1", "type2"])
@pytest.mark.parametrize("kind", ["white", "random_walk", "gauss_markov"])
def test_1000_runs_agree_with_covariance_inside_chi2_band(mechanisation, kind):
    model = small_model(mechanisation, kind)
    result = mc.simulate(model, TIMES, runs=1000, seed=20261213)
    (row,) = result.rows
    budget = run_budget(model, TIMES)
    np.testing.assert_array_equal(row.predicted_rms, budget.contribution(row.name).rms)
    # normalised statistic N s^2 / sigma^2 against chi2(N), Bonferroni over the non-zero times
    positive = row.predicted_rms[:, 0] > 0
    assert positive.sum() == len(TIMES) - 1          # nothing at t = 0, something afterwards
    stat = 1000 * (row.sample_rms[positive, 0] / row.predicted_rms[positive, 0]) ** 2
    a = 0.01 / positive.sum()
    assert np.all((stat > chi2.ppf(a / 2, 1000)) & (stat < chi2.ppf(1 - a / 2, 1000))), stat
    assert row.consistent and result.total.consistent and result.consistent
    assert row.sample_rms[0, 0] == 0.0               # t = 0: every error state is zero


@pytest.mark.parametrize("name", ["type1-paper", "type2-paper"])
def test_shipped_models_consistent(name):
    result = mc.simulate(resolve(name), DEFAULT_TIMES, runs=1000, seed=5)
    # "consistent" is the chi^2 band of every source and the total, Bonferroni at 1 % (seeded)
    assert result.consistent, result.failures()


def test_deterministic_sources_are_exact_and_enter_total_in_quadrature():
    model = resolve("type1-paper")
    result = mc.simulate(model, [1800.0, 3600.0], runs=200, seed=3)
    budget = run_budget(model, [1800.0, 3600.0])
    det = [r for r in result.rows if r.kind == "deterministic"]
    assert [r.name for r in det] == ["velocity step", "pendulum friction"]
    for r in det:
        np.testing.assert_array_equal(r.sample_rms, budget.contribution(r.name).rms)
        np.testing.assert_array_equal(r.band_low, r.predicted_rms)
        np.testing.assert_array_equal(r.band_high, r.predicted_rms)
    # the total's prediction is the budget's RSS total; its band brackets it
    np.testing.assert_allclose(result.total.predicted_rms, budget.total_rms, rtol=1e-12)
    assert np.all(result.total.band_low < budget.total_rms) and np.all(budget.total_rms < result.total.band_high)


def scaled(model, factor: float):
    """``model`` with every source's magnitude multiplied by ``factor``."""
    return replace(model, sources=tuple(replace(src, value=factor * src.value) for src in model.sources))


def test_wrong_prediction_is_detected(monkeypatch):
    """The check can fail: predictions from a model with a 20 % smaller white source."""
    model = small_model("type1", "white")
    monkeypatch.setattr(mc, "run_budget", lambda m, t: run_budget(scaled(m, 0.8), t))
    result = mc.simulate(model, DEFAULT_TIMES, runs=1000, seed=1)
    assert not result.consistent
    assert {f[0] for f in result.failures()} == {"white source", "total"}


def test_batch_size_does_not_change_result():
    model = resolve("type1-paper")
    times = [600.0, 3600.0]
    runs = 2 * mc.BLOCK_RUNS + 300                       # two full blocks and a partial one
    results = [mc.simulate(model, times, runs=runs, seed=11, batch_size=b)
               for b in (1, mc.BLOCK_RUNS, 2 * mc.BLOCK_RUNS, 10**6)]
    for other in results[1:]:
        for a, b in zip((*results[0].rows, results[0].total), (*other.rows, other.total)):
            np.testing.assert_array_equal(a.sample_rms, b.sample_rms)


def test_source_order_and_seed():
    model = resolve("type2-paper")
    swapped = replace(model, sources=tuple(reversed(model.sources)))
    a = mc.simulate(model, [3600.0], runs=500, seed=2)
    b = mc.simulate(swapped, [3600.0], runs=500, seed=2)
    c = mc.simulate(model, [3600.0], runs=500, seed=3)
    by_name = {r.name: r.sample_rms for r in b.rows}
    for r in a.rows:
        np.testing.assert_array_equal(r.sample_rms, by_name[r.name])   # streams keyed by source name
    assert not np.array_equal(a.rows[2].sample_rms, c.rows[2].sample_rms)


def test_memory_is_bounded_by_the_batch():
    model = small_model("type2", "gauss_markov")
    times = np.arange(1, 61) * 60.0

    def peak(runs, times):
        tracemalloc.start()
        try:
            mc.sample_mean_squares([augment(build_plant(model), model.sources[0])], ["gm"], times, runs=runs,
                                   seed=1, batch_size=mc.BLOCK_RUNS)
            return tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()

    small = peak(2 * mc.BLOCK_RUNS, times)
    more_runs = peak(16 * mc.BLOCK_RUNS, times)
    more_times = peak(2 * mc.BLOCK_RUNS, np.arange(1, 601) * 60.0)
    assert more_runs < 1.5 * small + 1e6, (small, more_runs)       # 8x the runs, not 8x the memory
    assert more_times < 1.5 * small + 1e6, (small, more_times)     # 10x the times: only the (T, 2, 1) sums grow
    assert more_runs < 20e6


def test_progress_callback_and_silence(capsys):
    calls = []
    mc.simulate(small_model("type1", "white"), np.arange(1, 201) * 60.0, runs=3000, seed=1,
                batch_size=mc.BLOCK_RUNS, progress=lambda done, total: calls.append((done, total)))
    done = [d for d, _ in calls]
    assert done == sorted(done) and calls[-1] == (3000 * 200, 3000 * 200) and len(calls) > 3
    assert capsys.readouterr() == ("", "")


def test_noise_factor_singular_and_badly_scaled():
    # a stiff, badly scaled Qd (type 2 Gauss-Markov drift: diagonal from 1e-31 to 1e-14)
    system = augment(build_plant(resolve("type2-paper")), resolve("type2-paper").sources[4])
    _, qd = discretize(system.f, system.w, 60.0)
    factor = mc.noise_factor(qd)
    scale = np.sqrt(np.outer(np.diag(qd), np.diag(qd)))
    assert np.all(np.abs(factor @ factor.T - qd) <= 1e-9 * scale)
    # rank one, and zero
    assert mc.noise_factor(np.outer([1.0, 2.0, 0.0], [1.0, 2.0, 0.0])).shape == (3, 1)
    assert mc.noise_factor(np.zeros((2, 2))).shape == (2, 0)
    with pytest.raises(NumericalError, match="not positive semi-definite"):
        mc.noise_factor([[1.0, 2.0], [2.0, 1.0]])


def test_realised_covariance_matches_prediction():
    """Propagating L Lᵀ instead of Qd reproduces the predicted output variance (P = Φ P Φᵀ + L Lᵀ)."""
    for name in ("type1-paper", "type2-paper"):
        model = resolve(name)
        plant = build_plant(model)
        for source in model.sources:
            s = augment(plant, source)
            if s.deterministic or not s.w.any():
                continue
            phi, qd = discretize(s.f, s.w, 600.0)
            l0, lq = mc.noise_factor(s.p0), mc.noise_factor(qd)
            p = l0 @ l0.T
            ref = s.p0.copy()
            for _ in range(24):
                p = phi @ p @ phi.T + lq @ lq.T
                ref = phi @ ref @ phi.T + qd
            np.testing.assert_allclose(s.h @ p @ s.h.T, s.h @ ref @ s.h.T, rtol=1e-8)


def test_bad_arguments():
    model = small_model("type1", "white")
    with pytest.raises(InputError, match="runs"):
        mc.simulate(model, [60.0], runs=1, seed=1)
    with pytest.raises(InputError, match="seed"):
        mc.simulate(model, [60.0], runs=10, seed=-1)
    with pytest.raises(InputError, match="confidence"):
        mc.simulate(model, [60.0], runs=10, seed=1, confidence=1.0)
    with pytest.raises(InputError, match="increasing"):
        mc.simulate(model, [60.0, 30.0], runs=10, seed=1)


def test_chi2_band_closed_form():
    # for large N, chi2(N)/N ~ 1 +- z sqrt(2/N)
    low, high = mc.chi2_band(4.0, 100_000, 0.95)
    np.testing.assert_allclose([low, high], 4.0 * (1 + np.array([-1.96, 1.96]) * np.sqrt(2 / 100_000)), rtol=2e-4)


# ----------------------------------------------------------------------------- CLI, in-process


def run_cli(*args, env=None, cwd=None):
    """``errbudget ARGS`` in-process (click's CliRunner; the real script: test_script_smoke.py)."""
    return run(*args, env=env, cwd=cwd)


def test_cli_json_is_byte_identical_and_has_the_documented_shape(tmp_path):
    args = ["montecarlo", "type2-paper", "--runs", "300", "--seed", "1", "--at", "1h", "--at", "4h",
            "--format", "json"]
    first = run_cli(*args, "--progress")
    second = run_cli(*args, "-o", str(tmp_path / "mc.json"))
    assert first.returncode == 0 and second.returncode == 0, first.stderr
    assert first.stdout == (tmp_path / "mc.json").read_text() and second.stdout == ""
    data = json.loads(first.stdout)
    assert data["times_s"] == [3600.0, 14400.0] and data["runs"] == 300 and data["seed"] == 1
    assert set(data["sample_rms_rad"]) == set(data["predicted_rms_rad"]) == {"nav_error"}
    assert data["consistent"] is True
    assert "errbudget: simulating 300 runs: 100%" in first.stderr   # progress on stderr, never stdout


def test_cli_inconsistent_exits_1(monkeypatch, capsys):
    from errbudget import cli

    model = small_model("type1", "white")
    monkeypatch.setattr(cli, "load_model", lambda name: model)
    monkeypatch.setattr(mc, "run_budget", lambda m, t: run_budget(scaled(m, 0.8), t))
    with pytest.raises(SystemExit) as exc:
        cli.main(["montecarlo", "--runs", "1000", "--format", "csv"])
    assert exc.value.code == 1
    out, err = capsys.readouterr()
    assert out.startswith("output,source,kind,time [s],predicted_rms [rad],sample_rms [rad]")
    assert "INCONSISTENT" in err


def test_initial_condition_row():
    """A random initial state (as ``budget --aligned`` adds) is simulated and checked as its own row."""
    model = resolve("type1-paper")
    cov = np.diag([1e-8, 1e-14])                       # (1e-4 rad)^2, (1e-7 rad/s)^2
    initial = ("initial state", ("ini_pend0", "ini_pend1"), cov)
    result = mc.simulate(model, [600.0, 3600.0], runs=1000, seed=8, initial_condition=initial)
    row = result.rows[-1]
    assert (row.name, row.kind) == ("initial state", "initial_condition") and result.consistent
    budget = run_budget(model, [600.0, 3600.0], initial_condition=initial)
    np.testing.assert_array_equal(row.predicted_rms, budget.contribution("initial state").rms)
    np.testing.assert_allclose(result.total.predicted_rms, budget.total_rms, rtol=1e-12)
    with pytest.raises(InputError, match="name of a source"):
        mc.simulate(model, [600.0], runs=10, seed=1, initial_condition=("gyro unbalance",) + initial[1:])


@settings(max_examples=examples(60))
@given(n=st.integers(1, 6), data=st.data())
def test_noise_factor_property(n, data):
    """L Lᵀ = Q to 1e-9 of sqrt(Q_ii Q_jj), and L has the rank of Q, for any scaling of the states."""
    rank = data.draw(st.integers(0, n))
    seed = data.draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    scales = 10.0 ** rng.uniform(-15, 0, size=n)
    a = rng.standard_normal((n, rank))
    q = (scales[:, None] * a) @ (scales[:, None] * a).T
    factor = mc.noise_factor(q)
    assert factor.shape == (n, rank)
    assert np.all(np.abs(factor @ factor.T - q) <= 1e-9 * np.sqrt(np.outer(np.diag(q), np.diag(q))) + 1e-300)


def test_cli_output_does_not_depend_on_batch_size(capsys):
    from errbudget import cli

    outputs = []
    for extra in ([], ["--batch-size", "1024"], ["--batch-size", "3000"]):
        with pytest.raises(SystemExit) as exc:
            cli.main(["montecarlo", "type2-paper", "--runs", "2500", "--seed", "9", "--at", "1h", "--format", "json",
                      *extra])
        assert exc.value.code == 0
        outputs.append(capsys.readouterr().out)
    assert outputs[0] == outputs[1] == outputs[2]
