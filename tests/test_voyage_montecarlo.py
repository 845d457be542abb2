"""``montecarlo`` on a voyage: the paths are sampled through the voyage budget's piecewise plant (its segments,
its cut of the times, the jump at each change of velocity), so the ensemble checks the voyage budget.

Why the band holds for any seed: a random source's output at time t is a zero-mean Gaussian whose variance
is, by construction, the budget's σ²(t) (the same segment systems, exactly discretised, the same linear
jumps), so N s²/σ² ~ χ²(N) exactly, for every seed. A band of level 1 − 1e-9 per comparison (Bonferroni
over the m comparisons of a test) fails for a correct model with probability at most m·1e-9 per seed: no
seed of the few tried here, nor any that a change of seeds would pick, can make it flake in practice.
A random constant is sharper still: every run is c_i times the one response y(t), so its sample RMS over
the prediction is the same number at every time and output, exactly (to rounding), whatever the seed.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from errbudget.engine.budget import run_budget
from errbudget.engine.montecarlo import chi2_band, sample_mean_squares, simulate
from errbudget.engine.voyage import source_voyage_system
from errbudget.model.modelfile import loads
from errbudget.plant.voyage import voyage_pieces, voyage_tilt_states

from test_voyage_window import VOYAGE

TIMES = np.array([1800.0, 5400.0, 6000.0, 9000.0, 12000.0, 16200.0])   # across both leg changes


@pytest.fixture(scope="module")
def coaster():
    return loads(VOYAGE, source="coaster.toml")


def test_a_random_constant_is_sampled_along_the_voyage_exactly(coaster):
    # "azimuth" (a random 2' initial heading error) is what the ΔV × φ jump of a turn moves
    result = simulate(coaster, TIMES, runs=64, seed=3)
    row = next(r for r in result.rows if r.name == "azimuth")
    ratio = row.sample_rms / row.predicted_rms
    np.testing.assert_allclose(ratio, ratio[0, 0], rtol=1e-9)
    # a simulation without the jumps is not proportional to the voyage budget: the check sees them
    source = coaster.source("azimuth")
    pieces = voyage_pieces(coaster, float(TIMES[-1]))
    system = source_voyage_system(pieces, source, voyage_tilt_states(coaster, pieces[0].plant))
    no_jumps = dataclasses.replace(system, jumps=tuple(None for _ in system.jumps))
    per_source, _ = sample_mean_squares([no_jumps], ["azimuth"], TIMES, runs=64, seed=3)
    predicted = run_budget(coaster, TIMES).contribution("azimuth").rms
    off = np.sqrt(per_source[:, 0, :]) / predicted
    assert np.max(np.abs(off / off[0, 2] - 1)) > 1e-4


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_the_ensemble_variance_is_in_the_chi_square_band_of_the_voyage_budget(coaster, seed):
    runs = 2048
    result = simulate(coaster, TIMES, runs=runs, seed=seed, confidence=0.99)
    budget = run_budget(coaster, TIMES)
    for row in result.rows:
        np.testing.assert_allclose(row.predicted_rms, budget.contribution(row.name).rms, rtol=1e-12)
    noise = next(r for r in result.rows if r.name == "gyro noise x")
    variance = noise.predicted_rms**2
    m = np.count_nonzero(variance > 0)
    low, high = chi2_band(variance, runs, 1 - 1e-9 / m)
    sample = noise.sample_rms**2
    assert np.all(sample >= low) and np.all(sample <= high)
    assert result.consistent
