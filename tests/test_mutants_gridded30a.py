"""Tests written for the surviving mutants of the full mutmut run of stochastic/gridded.py (part a: _run,
_initial, _runs, _Group, _power, _sym, _groups, _check_stable).

Oracles: the per-step recursion x_{k+1} = Φ x_k, P_{k+1} = Φ P_k Φᵀ + Q_d written here with Van Loan's
block exponential (filter_oracle.van_loan, scipy.linalg.expm), RMS = sqrt((H x)² + diag(H P Hᵀ)); e^{F t} x0 (scipy) for a
noise-free system; and the documented contract of the stability check: grid_rms refuses what
:func:`errbudget.stochastic.propagation.propagate` refuses (a random system with a right-half-plane pole
beyond its growth allowance), with the same message, and accepts what it accepts (a deterministic
system, a pole within the allowance).
"""

from __future__ import annotations

import types

import numpy as np
import pytest

from errbudget.errors import NumericalError
from errbudget.stochastic import gridded
from errbudget.stochastic.gridded import GridPass, StatesAt, grid_rms
from errbudget.stochastic.propagation import propagate
from errbudget.stochastic.sources import SourceSystem
from filter_oracle import van_loan as _van_loan

#: a damped oscillator (poles -0.05 ± 0.2j rad/s) and two outputs
F = np.array([[0.0, 1.0], [-0.0425, -0.1]])
H = np.array([[1.0, 0.0], [0.3, -2.0]])
G = np.array([[0.2], [1.0]])
P0 = np.array([[2.0, 0.6], [0.6, 0.5]])
X0 = np.array([1.5, -0.4])




def _oracle_rms(system, times):
    """RMS (T, p) of one system by the per-step recursion from t = 0."""
    w = np.asarray(system.w, dtype=float)
    x = np.asarray(system.x0, dtype=float)
    s = None if system.p0_factor is None else np.asarray(system.p0_factor, dtype=float).reshape(x.size, -1)
    p = np.asarray(system.p0, dtype=float) if s is None else s @ s.T
    h = np.asarray(system.h, dtype=float)
    out, last = [], 0.0
    for t in times:
        if t > last:
            phi, qd = _van_loan(system.f, w, t - last)
            x, p = phi @ x, phi @ p @ phi.T + qd
        last = t
        out.append(np.sqrt((h @ x) ** 2 + np.diag(h @ p @ h.T)))
    return np.array(out)


def _system(*, w=None, p0=None, factor=None, x0=X0, f=F, allowance=0.0, w_unit=None, scale=1.0):
    n = f.shape[0]
    return SourceSystem(f=f, w=np.zeros((n, n)) if w is None else w, h=H[:, :n], x0=x0,
                        p0=np.zeros((n, n)) if p0 is None else p0, states=tuple("ab"[:n]),
                        deterministic=False, growth_allowance=allowance, p0_factor=factor, w_unit=w_unit,
                        noise_scale=scale)


def _assert_matches_oracle(systems, times, rtol=1e-10):
    got = grid_rms(systems, times)
    for k, (_, system) in enumerate(systems):
        ref = _oracle_rms(system, times)
        assert np.allclose(got[:, :, k], ref, rtol=rtol, atol=rtol * np.abs(ref).max())


# ----------------------------------------------------------------------------- _initial, _run: P0 without a factor

def test_a_noise_free_system_given_p0_without_a_factor_carries_p0_through_runs_and_points():
    """SourceSystem.p0_factor is optional (None: the covariance is ``p0``): a noise-free system with only
    P0 = ``p0`` (two states) has the recursion's RMS on irregular points and a run of equal steps."""
    system = _system(p0=P0)
    times = np.concatenate([[0.0, 0.3], 0.3 + 2.5 * np.arange(1, 41), [104.0, 107.5]])
    _assert_matches_oracle([("p0", system)], times)


# ----------------------------------------------------------------------------- _check_stable

@pytest.mark.parametrize("factor, w_unit, scale", [(None, None, 1.0), (np.zeros((1, 0)), np.zeros((1, 1)), 2.0)])
def test_a_deterministic_unstable_system_is_not_refused(factor, w_unit, scale):
    """No noise, no initial covariance: only the mean e^{F t} x0 grows, which propagate accepts too."""
    f = np.array([[1e-3]])
    system = _system(f=f, x0=np.array([2.0]), factor=factor, w_unit=w_unit, scale=scale)
    times = np.concatenate([[0.0, 0.7], 0.7 + 3.0 * np.arange(1, 40)])
    got = grid_rms([("d", system)], times)[:, 0, 0]
    assert np.allclose(got, 2.0 * np.exp(1e-3 * times), rtol=1e-12)
    prop = propagate(f, system.w, system.h, system.x0, system.p0, times, p0_factor=factor)
    assert np.allclose(np.abs(prop.mean[:, 0]), got, rtol=1e-12)


UNSTABLE = np.array([[0.0, 1.0], [1e-4, -0.1]])        # a pole at +0.99e-3 rad/s
RANDOM_UNSTABLE = {
    "white noise, w only (scale 1)": dict(w=G @ G.T),
    "white noise of unit intensity and scale 1": dict(w=G @ G.T, w_unit=G @ G.T, scale=1.0),
    "P0 from a factor": dict(factor=np.linalg.cholesky(P0)),
    "P0 without a factor": dict(p0=P0),
    "a float32 factor whose square underflows in float32": dict(factor=np.array([[1e-25], [0.0]], np.float32)),
}


@pytest.mark.parametrize("case", sorted(RANDOM_UNSTABLE))
def test_a_random_unstable_system_is_refused_with_propagates_message(case):
    system = _system(f=UNSTABLE, x0=np.zeros(2), **RANDOM_UNSTABLE[case])
    times = np.arange(0.0, 50.0, 5.0)
    with pytest.raises(NumericalError) as expected:
        propagate(system.f, system.w, system.h, system.x0, system.p0, times, what="source 'r'",
                  p0_factor=system.p0_factor)
    with pytest.raises(NumericalError) as got:
        grid_rms([("r", system)], times)
    assert str(got.value) == str(expected.value)
    assert "the loop is unstable (pole at +0.000990" in str(got.value)


def test_a_pole_within_the_growth_allowance_is_not_refused():
    """growth_allowance 2e-3 1/s > the pole's 0.99e-3: propagate accepts it, and so does the grid."""
    system = _system(f=UNSTABLE, w=G @ G.T, factor=np.linalg.cholesky(P0), allowance=2e-3)
    times = np.concatenate([[0.0], 4.0 * np.arange(1, 40)])
    _assert_matches_oracle([("r", system)], times)


# ----------------------------------------------------------------------------- _groups

def test_states_at_of_no_systems_gives_empty_rms():
    """(p, S) with S = 0 systems: no group, an empty result (not an error)."""
    at = StatesAt([], 10.0)
    assert at.rms(2.0).shape == (0, 0)
    assert at.rms(np.array([0.0, 1.0, 2.0])).shape == (3, 0, 0)


# ----------------------------------------------------------------------------- _runs

GRIDS = {
    # from t = 5 s (the first step is positive): 40 steps of 5 s, one of 3 s, 40 of 5 s
    "two runs of 5 s around a 3 s step": np.concatenate([5.0 * np.arange(1, 41), [203.0],
                                                         203.0 + 5.0 * np.arange(1, 41)]),
    # 40 different steps (none equal to its neighbour), then 40 equal ones
    "distinct steps then a run": np.cumsum(np.concatenate([np.linspace(0.3, 3.0, 40), np.full(40, 2.0)])),
}


@pytest.mark.parametrize("grid", sorted(GRIDS))
def test_only_runs_of_equal_steps_are_propagated_as_runs(grid):
    """Noise, P0 from a factor and a mean: the recursion's RMS at every point of grids starting at t > 0
    (where the first step is positive and a run may start at index 0)."""
    system = _system(w=G @ G.T, factor=np.linalg.cholesky(P0))
    _assert_matches_oracle([("s", system), ("p0", _system(p0=P0, w=0.5 * G @ G.T))], GRIDS[grid])


# ----------------------------------------------------------------------------- _run

class _PoisonedNumpy(types.ModuleType):
    """numpy, with ``empty`` giving arrays of inf: any arithmetic on an entry never written overflows
    or gives inf - inf, a floating-point error under np.errstate."""

    def __getattr__(self, name):
        return getattr(np, name)

    @staticmethod
    def empty(shape, dtype=float, order="C"):
        return np.full(shape, np.inf, dtype=dtype, order=order)


def test_a_run_computes_only_from_entries_it_has_written(monkeypatch):
    """np.empty's contents are arbitrary: the giant steps of a run (here 3 to 17 of them) must be built
    from giants already computed, never from the unwritten rest. With empty arrays full of inf, no
    floating-point error is raised and the RMS is the recursion's."""
    monkeypatch.setattr(gridded, "np", _PoisonedNumpy("numpy"))
    system = _system(w=G @ G.T, factor=np.linalg.cholesky(P0))
    times = np.concatenate([[0.0], 1.5 * np.arange(1, 41), 60.0 + 2.0 * np.arange(1, 301)])
    with np.errstate(over="raise", invalid="raise", divide="raise"):
        got = GridPass([("s", system)], times).rms[:, :, 0]
    ref = _oracle_rms(system, times)
    assert np.allclose(got, ref, rtol=1e-10, atol=1e-10 * np.abs(ref).max())
