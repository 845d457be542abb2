"""The fast paths of the budget agree with the one-source-at-a-time square-root propagation (issue 10).

* noise-free sources of one plant propagated together as columns of one response matrix
  (:func:`errbudget.engine.budget.response_rows`) equal each source alone
  (:func:`errbudget.engine.budget.source_contribution`);
* on a uniform grid the covariance is a running sum of squared responses
  (``propagation.propagate_uniform``), equal to the per-step QR compression (:func:`factor_step`)
  used for other grids.
"""

from __future__ import annotations

import numpy as np
import pytest

from errbudget.engine.budget import response_rows, source_contribution
from errbudget.model.modelfile import resolve
from errbudget.plant.mechanisation import build_plant
from errbudget.stochastic import propagation
from errbudget.stochastic.sources import augment

MODELS = ["type1-paper", "type2-paper", "type1-3axis"]
DAY = 60.0 * np.arange(1, 1441)


@pytest.mark.parametrize("name", MODELS)
def test_response_rows_equal_each_source_alone(name):
    model = resolve(name)
    plant = build_plant(model)
    free = [s for s in model.sources if s.kind in ("deterministic", "random_constant")]
    assert free
    together = response_rows(plant, free, DAY)
    peak = max(float(np.max(source_contribution(plant, s, DAY).rms)) for s in model.sources)
    for src, row in zip(free, together):
        alone = source_contribution(plant, src, DAY)
        assert row.name == src.name and row.kind == src.kind
        np.testing.assert_allclose(row.rms, alone.rms, rtol=0, atol=1e-12 * peak)
        if src.kind == "deterministic":
            np.testing.assert_allclose(row.response, alone.response, rtol=0, atol=1e-12 * peak)
        else:
            assert row.response is None


@pytest.mark.parametrize("name", MODELS)
def test_uniform_grid_sum_of_squares_equals_the_qr_steps(name):
    model = resolve(name)
    plant = build_plant(model)
    noisy = [s for s in model.sources if s.kind in ("white", "random_walk", "gauss_markov")]
    assert noisy
    grid = DAY[:480]
    for src in noisy:
        s = augment(plant, src)
        fast = propagation.propagate(s.f, s.w, s.h, s.x0, None, grid, p0_factor=s.initial_factor())
        # one extra time between outputs makes the grid non-uniform: the per-step QR path
        mixed = np.sort(np.append(grid, grid[-1] + 7.0))
        slow = propagation.propagate(s.f, s.w, s.h, s.x0, None, mixed, p0_factor=s.initial_factor())
        peak = float(np.max(fast.var))
        np.testing.assert_allclose(fast.var, slow.var[:-1], rtol=0, atol=1e-12 * peak)
        np.testing.assert_allclose(fast.cov, np.swapaxes(fast.cov, 1, 2), rtol=0, atol=0)
        assert np.all(fast.var >= 0)
        # the final state covariance: one more 7 s step from the uniform grid's end reproduces the mixed one
        step = propagation.discrete_step(s.f, s.w, 7.0)
        p_end = step.phi @ fast.final_state_cov @ step.phi.T + step.qd
        scale = float(np.max(np.abs(slow.final_state_cov)))
        np.testing.assert_allclose(p_end, slow.final_state_cov, rtol=0, atol=1e-10 * scale)


def test_uniform_grid_from_zero():
    """A grid starting at t = 0 carries no noise at the first output."""
    model = resolve("type1-paper")
    s = augment(build_plant(model), model.source("gyro random drift"))
    grid = 60.0 * np.arange(0, 100)
    fast = propagation.propagate(s.f, s.w, s.h, s.x0, None, grid, p0_factor=s.initial_factor())
    slow = propagation.propagate(s.f, s.w, s.h, s.x0, None, np.append(grid, grid[-1] + 1.0),
                                 p0_factor=s.initial_factor())
    assert fast.var[0, 0] == 0.0
    np.testing.assert_allclose(fast.var, slow.var[:-1], rtol=0, atol=1e-12 * float(np.max(fast.var)))


def test_single_thread_is_set_once_and_restored():
    from threadpoolctl import threadpool_info, threadpool_limits

    def blas():
        return [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]

    with threadpool_limits(2, user_api="blas"):   # the suite runs BLAS single-threaded (conftest.py)
        before = blas()
        assert before and all(n == 2 for n in before)
        with propagation.single_thread(1000):
            assert all(n == 1 for n in blas())
            with propagation.single_thread(1000):
                assert all(n == 1 for n in blas())
            assert all(n == 1 for n in blas())
        assert blas() == before
