"""Budget properties: superposition, scaling, grid independence, RSS total, shipped models."""

import filecmp
import math
import pathlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis_profiles import examples

from errbudget.engine.budget import DEFAULT_TIMES, InitialCondition, default_times, run_budget
from errbudget.model.modelfile import load, load_default, shipped_models

from modelhelpers import make

ROOT = pathlib.Path(__file__).resolve().parents[1]
MODELS = sorted((ROOT / "models").glob("*.toml"))


def white(name, q, acts_on="float_torque"):
    return {"name": name, "acts_on": acts_on, "kind": "white", "value": f"{q} deg/sqrt(h)"}


@settings(max_examples=examples(15))
@given(a=st.floats(1e-4, 1e-1), b=st.floats(1e-4, 1e-1), mech=st.sampled_from(["type1", "type2"]))
def test_superposition_of_independent_sources(a, b, mech):
    # two independent white drifts of root PSD a and b on one channel = one of sqrt(a^2 + b^2)
    times = [600.0, 3600.0]
    two = run_budget(make(mech, [white("a", a), white("b", b)]), times)
    one = run_budget(make(mech, [white("ab", math.hypot(a, b))]), times)
    assert np.allclose(two.total_rms, one.total_rms, rtol=1e-9, atol=0)


@settings(max_examples=examples(15))
@given(scale=st.floats(1e-3, 1e3), kind=st.sampled_from(["white", "random_walk", "gauss_markov", "random_constant"]))
def test_variance_scales_with_magnitude_squared(scale, kind):
    values = {"white": "0.001 deg/sqrt(h)", "random_walk": "0.001 deg/h/sqrt(h)",
              "gauss_markov": "0.01 deg/h", "random_constant": "0.01 deg/h"}
    base = {"name": "s", "acts_on": "float_torque", "kind": kind, "value": values[kind]}
    if kind == "gauss_markov":
        base["correlation_time"] = "30 min"
    model = make("type1", [base])
    times = [1800.0, 7200.0]
    r1 = run_budget(model, times).total_rms
    r2 = run_budget(model.with_sources([model.sources[0].scaled(scale)]), times).total_rms
    assert np.allclose(r2**2, scale**2 * r1**2, rtol=1e-9, atol=0)


@settings(max_examples=examples(15))
@given(extra=st.lists(st.floats(1.0, 20000.0), min_size=1, max_size=6))
def test_grid_independence(extra):
    # the value at a time does not depend on which other times are requested
    model = load_default()
    coarse = run_budget(model, [3600.0, 14400.0])
    grid = sorted(set(extra) | {3600.0, 14400.0})
    fine = run_budget(model, grid)
    idx = [grid.index(3600.0), grid.index(14400.0)]
    for c, f in zip(coarse.contributions, fine.contributions):
        assert np.allclose(f.rms[idx], c.rms, rtol=1e-8, atol=1e-15), c.name


def test_total_is_root_sum_square():
    # independent sources: the total variance is the sum of the variances of each source run alone, in
    # its own budget of a one-source model (separate runs, not the rows of this one)
    model = load_default()
    r = run_budget(model)
    alone = [run_budget(model.with_sources([s])).total_rms for s in model.sources]
    assert np.allclose(r.total_rms**2, sum(a**2 for a in alone), rtol=1e-12, atol=0)
    assert list(r.times) == list(DEFAULT_TIMES)


def test_time_zero_is_zero_error():
    # every error state starts at zero; only the stationary Gauss-Markov resolver error reaches
    # the output at t = 0, through the feedthrough J_P/(J_P + K(1 - delta)) of (J_P p^2 + mgh)/D
    m = load_default()
    r = run_budget(m, [0.0, 60.0])
    jp = m.pendulum.moment_of_inertia
    gamma = jp / (jp + m.kmr * (1 - m.tuning.mistuning))
    for c in r.contributions:
        expected = gamma * m.source(c.name).value if c.kind == "gauss_markov" else 0.0
        assert c.rms[0, 0] == pytest.approx(expected, rel=1e-6, abs=0), c.name


def test_bad_time_grid():
    from errbudget.errors import InputError

    with pytest.raises(InputError, match="strictly increasing"):
        run_budget(load_default(), [10.0, 5.0])


@pytest.mark.parametrize("path", MODELS, ids=[p.stem for p in MODELS])
def test_every_shipped_model_loads_and_runs(path):
    model = load(path)
    result = run_budget(model, [600.0, 3600.0])
    assert np.all(np.isfinite(result.total_rms)) and np.all(result.total_rms[-1] > 0)
    packaged = shipped_models().get(path.stem)
    assert packaged is not None, f"{path.name} is not shipped inside the package"
    assert filecmp.cmp(path, packaged, shallow=False), f"{path.name} differs from errbudget/models/{path.name}"


def test_default_model_is_the_report_type1_system():
    m = load_default()
    assert (m.name, m.mechanisation) == ("type1-paper", "type1")
    assert m.earth.radius == 6.4e6 and m.earth.gravity == 9.8


def test_schuler_multiples_grid_independent_and_non_negative():
    """Issue 9: 1 s either side of a Schuler-period multiple, every kind runs, and a time's value does not
    depend on its neighbours (exact discretisation, square-root covariance)."""
    sources = [{"name": "rc", "acts_on": "float_torque", "kind": "random_constant", "value": "0.02 deg/h"},
               {"name": "gm", "acts_on": "float_torque", "kind": "gauss_markov", "value": "0.01 deg/h",
                "correlation_time": "1 h"},
               {"name": "rw", "acts_on": "pendulum_torque", "kind": "random_walk", "value": "0.01 dyn*cm/sqrt(s)"},
               white("w", 1e-3)]
    model = make("type1", sources)
    pairs = [5077.0, 5078.0, 10154.0, 10155.0]
    together = run_budget(model, pairs)
    for i, t in enumerate(pairs):
        alone = run_budget(model, [t])
        for a, b in zip(alone.contributions, together.contributions):
            assert np.all(b.rms >= 0)
            np.testing.assert_allclose(b.rms[i], a.rms[0], rtol=1e-9, atol=0)


def test_default_times_are_the_model_files_output_times_else_the_default_grid():
    # pinned by mutation testing (docs/testing.md): the [output] section, in seconds, sorted
    src = [white("gyro noise", 0.01)]
    own = make(sources=src, output={"times": ["30 min", "8 h", "2 h"]})
    assert default_times(own) == [1800.0, 7200.0, 28800.0]
    assert default_times(make(sources=src)) == [600.0, 1800.0, 3600.0, 7200.0, 14400.0]


def test_joint_initial_condition_row_names_count_the_absorbed_biases():
    cov = np.eye(1)
    assert InitialCondition("tilt", ("x",), cov).row_name() == "tilt"
    assert InitialCondition("tilt", ("x",), cov, correlated=("a",)).row_name() == "tilt (joint with 1 correlated bias)"
    assert (InitialCondition("tilt", ("x",), cov, correlated=("a", "b")).row_name()
            == "tilt (joint with 2 correlated biases)")


def test_rows_keep_their_sources_channel_and_axis():
    # pinned by mutation testing (docs/testing.md): every kind's row says what it acts on, on which axis
    src = [{"name": "gy noise", "acts_on": "float_torque", "axis": "y", "kind": "white", "value": "0.001 deg/sqrt(h)"},
           {"name": "gx bias", "acts_on": "float_torque", "axis": "x", "kind": "random_constant", "value": "0.01 deg/h"},
           {"name": "tilt z", "acts_on": "initial_tilt", "axis": "z", "kind": "deterministic", "value": "1 arcmin"}]
    result = run_budget(make("type2-3axis", src), [600.0, 1200.0])
    assert [(c.name, c.acts_on, c.axis) for c in result.contributions] == [
        ("gy noise", "float_torque", "y"), ("gx bias", "float_torque", "x"), ("tilt z", "initial_tilt", "z")]
