"""Tests written for the surviving mutants of stochastic/ of the seed-30 blind sample.

Oracles: closed forms of scalar systems (x' = k x: Φ(dt) = e^{k dt}; noise-free, from x(0) = 1, the state
e^{k t} overflows float64 beyond t = 709.78/k); the documented contracts: :func:`propagate` raises
:class:`~errbudget.errors.NumericalError` when the propagation overflows (also when the system has no
output rows, so no output is itself non-finite); the memo of discrete steps is keyed on the bytes of F *as
float64* and counts, per entry, the key's bytes and the arrays' (F and W: 8 n² each, Φ and Q_d: 8 n² each,
the noise factor 8 n r), so its bound holds in those bytes; and :func:`reachable_states` returns indices,
an integer array, for the empty system too (the graph walk over zero states reaches nothing).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from errbudget.errors import NumericalError
from errbudget.memo import Memo
from errbudget.stochastic import propagation
from errbudget.stochastic.propagation import discrete_step, propagate
from errbudget.stochastic.sources import reachable_states


@pytest.fixture
def fresh(monkeypatch):
    """An empty memo of discrete steps of the documented bound, in place of the module's."""
    memo = Memo(max_bytes=propagation.CACHE_BYTES)
    monkeypatch.setattr(propagation, "STEPS", memo)
    return memo


# ----------------------------------------------------------------------------- propagation._check_finite

@pytest.mark.parametrize("outputs", [0, 1])
def test_a_noise_free_mean_that_overflows_is_refused_with_or_without_outputs(outputs):
    """x' = x, x(0) = 1, steps of 100 s: each Φ = e^100 is finite, the state e^{100 k} overflows after 7
    steps (e^800 > 1.8e308). The overflow is refused (NumericalError) also with no output rows (h of shape
    (0, 1)), where every output mean and covariance is an empty, hence finite, array and only the state is
    not finite. Kills seed-30 propagation._check_finite #2 (`or` for the first `and`: a finite-looking
    output then hid the overflowed state)."""
    f, h = np.array([[1.0]]), np.ones((outputs, 1))
    t = 100.0 * np.arange(0, 10)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)            # the overflow itself
        with pytest.raises(NumericalError, match=r"^no outputs: propagation overflowed at t = "):
            propagate(f, np.zeros((1, 1)), h, [1.0], None, t, what="no outputs")
    # below the overflow the same call is the closed form e^t
    pr = propagate(f, np.zeros((1, 1)), h, [1.0], None, t[:7], what="no outputs")
    np.testing.assert_allclose(pr.final_mean, [np.exp(600.0)], rtol=1e-12)


def test_a_noisy_uniform_run_that_overflows_is_refused_without_outputs():
    """x' = 0.5 x + w with a growth allowance of 1/s (so the random source is not refused as unstable): a
    uniform run of 40 steps of 100 s overflows (e^{50 k}, beyond e^709 after 15 steps); with no output rows
    only the run's states are non-finite, and the propagation is still refused. Kills seed-30
    propagation._check_finite #2."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        with pytest.raises(NumericalError, match=r"^run: propagation overflowed at t = "):
            propagate(np.array([[0.5]]), np.ones((1, 1)), np.zeros((0, 1)), [1.0], None, 100.0 * np.arange(40),
                      what="run", growth_allowance=1.0)


# ----------------------------------------------------------------------------- propagation.discrete_step

def _float_with_the_bytes_of(k: int) -> float:
    """The float64 whose 8 bytes are those of the int64 ``k`` (a subnormal for a small positive k)."""
    return float(np.frombuffer(np.int64(k).tobytes(), dtype=np.float64)[0])


@pytest.mark.parametrize("int_first", [False, True])
def test_an_integer_state_matrix_is_keyed_as_its_float_values(fresh, int_first):
    """F = [[3]] given as an int64 array and F = [[1.5e-323]] (the float64 with the same 8 bytes) are two
    different systems: Φ(1 s) = e^3 and e^{1.5e-323} = 1, whichever is discretised first. The memo's key is
    F's float64 bytes, so the two never share an entry, and an int F shares the entry of the equal float F.
    Kills seed-30 propagation.discrete_step #29 (`dtype=float` dropped on F: the int's raw bytes keyed the
    entry, and one system was handed the other's step)."""
    tiny = _float_with_the_bytes_of(3)
    assert 0.0 < tiny < 1e-320
    w = np.zeros((1, 1))
    calls = [("int", np.array([[3]], dtype=np.int64)), ("tiny", np.array([[tiny]]))]
    if not int_first:
        calls.reverse()
    got = {name: discrete_step(f, w, 1.0).phi[0, 0] for name, f in calls}
    assert got["int"] == pytest.approx(np.exp(3.0), rel=1e-14)
    assert got["tiny"] == 1.0
    assert len(fresh) == 2
    # the int F and the float F of the same values are one entry (one computation, one object)
    assert discrete_step(np.array([[3.0]]), w, 1.0) is discrete_step(np.array([[3]]), w, 1.0)
    assert len(fresh) == 2


@pytest.mark.parametrize("n, noisy", [(1, False), (1, True), (3, False), (3, True)])
def test_the_memo_counts_each_step_as_its_key_and_arrays(fresh, n, noisy):
    """One discrete step of an n-state system costs the memo 8 n² bytes each for F and W (the key) and for
    Φ and Q_d, plus 8 n r for the noise factor (r = 0 noise-free, r = n for the full-rank Q_d of a diagonal
    positive W over a stable diagonal F). Kills seed-30 propagation.discrete_step #56 (`- qd.nbytes`: each
    entry undercounted by 2 · 8 n²)."""
    f = -np.diag(np.arange(1.0, n + 1.0)) * 1e-2
    w = np.diag(np.arange(1.0, n + 1.0)) if noisy else np.zeros((n, n))
    r = n if noisy else 0
    step = discrete_step(f, w, 10.0)
    assert step.qd_factor.shape == (n, r)
    assert fresh.nbytes == 8 * (4 * n * n + n * r)
    discrete_step(f, w, 20.0)
    assert fresh.nbytes == 2 * 8 * (4 * n * n + n * r)


def test_the_memo_bound_drops_the_oldest_step_at_its_documented_size(monkeypatch):
    """A memo bounded at three noise-free 2-state steps (3 · 4 · 8 · 4 = 384 bytes) keeps three: the fourth
    step drops the first, whose next call is a new computation (another object, the same closed form
    e^{-dt/100}). Kills seed-30 propagation.discrete_step #56 (with the undercount, six fitted and the first
    was kept)."""
    memo = Memo(max_bytes=3 * 4 * 8 * 4)
    monkeypatch.setattr(propagation, "STEPS", memo)
    f, w = np.diag([-1e-2, -2e-2]), np.zeros((2, 2))
    first = discrete_step(f, w, 1.0)
    for dt in (2.0, 3.0, 4.0):
        discrete_step(f, w, dt)
    assert len(memo) == 3 and memo.nbytes == 384
    again = discrete_step(f, w, 1.0)
    assert again is not first
    np.testing.assert_allclose(np.diag(again.phi), np.exp([-1e-2, -2e-2]), rtol=1e-14)


# ----------------------------------------------------------------------------- sources.reachable_states

def _walk(a: np.ndarray, b: np.ndarray) -> list[int]:
    """The oracle: a breadth-first walk of the graph j -> i for a[i, j] != 0, from the states b drives."""
    n = a.shape[0]
    seen = [i for i in range(n) if b[i] != 0]
    queue = list(seen)
    while queue:
        j = queue.pop(0)
        for i in range(n):
            if a[i, j] != 0 and i not in seen:
                seen.append(i)
                queue.append(i)
    return sorted(seen)


@pytest.mark.parametrize("n", [0, 1, 4, 7])
def test_reachable_states_are_integer_indices_also_of_the_empty_system(n):
    """The indices reached, against a graph walk written here, on random sparse systems, and on the system
    of no states, where nothing is reached: an empty *integer* array, usable as an index (np.ix_ and plain
    indexing). Kills seed-30 sources.reachable_states #23 (np.zeros(None): a TypeError) and #24
    (dtype=None: an empty float array, refused as an index)."""
    rng = np.random.default_rng(30 + n)
    a = np.where(rng.random((n, n)) < 0.25, rng.normal(size=(n, n)), 0.0)
    b = np.zeros(n)
    if n:
        b[0] = 1.0
    keep = reachable_states(a, b)
    assert isinstance(keep, np.ndarray) and keep.ndim == 1
    assert np.issubdtype(keep.dtype, np.integer)
    assert keep.tolist() == _walk(a, b)
    assert a[np.ix_(keep, keep)].shape == (len(keep), len(keep))
    assert b[keep].shape == (len(keep),)
