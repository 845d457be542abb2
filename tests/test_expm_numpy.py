"""The numpy replacements of scipy on the budget path, against scipy as the oracle.

expm (Higham 2005 scaling and squaring) on hypothesis-drawn matrices, stiff and
ill-scaled ones, and every augmented / Van Loan block the shipped models
discretise; matrix_balance (xGEBAL, job 'S') and block_diag exactly; the
square-root covariance step's numpy QR against LAPACK dgeqrf (equal S Sᵀ).
"""

import numpy as np
import pytest
import scipy.linalg as sl
from hypothesis import example, given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from errbudget.memo import Memo
from errbudget.plant import lti
from errbudget.stochastic import discretize as disc
from errbudget.stochastic.expm import expm
from errbudget.stochastic.propagation import factor_step

ROOT_MODELS = ("type1-paper", "type2-paper", "type1-3axis", "type2-3axis")


def _rel(x, ref):
    return np.linalg.norm(x - ref) / max(np.linalg.norm(ref), 1e-300)


def _agrees(a, tol=1e-13, factor=4.0):
    """expm(a) within ``tol`` (relative, Frobenius norm) of scipy's (of A, or of its balanced similar
    matrix, scaled back: expm balances what it squares), or else no further from the exact
    e^A (mpmath, 40 digits) than ``tol`` or ``factor`` times scipy's own distance from it: where e^A is
    ill-conditioned (stiff, ill-scaled) neither is within 1e-13 of it, and where scipy's is the one
    off (e.g. 5e-13 for a 5 x 5 matrix of ones and zeros, on which ours is 2e-16 off) ours passes.

    Or within ||A||_1 u of it (u the unit roundoff): the relative condition number of e^A is at least
    ||A||, so that is the least error a backward-stable method may make, and on some ill-scaled stiff
    matrices both are there (e.g. ||A||_1 = 1.6e8, e^A of norm 4e6: ours 6.4e-10 off, scipy's 2.2e-12,
    where ||A||_1 u is 1.8e-8; a randomised run of 800 such matrices)."""
    ours, ref = expm(a), sl.expm(a)
    if _rel(ours, ref) < tol:
        return True
    with np.errstate(invalid="ignore"):   # (see test_matrix_balance_is_scipys)
        b, (scale, _) = sl.matrix_balance(a, permute=False, separate=True)
    if _rel(ours, sl.expm(b) * (scale[:, None] / scale[None, :])) < tol:
        return True                       # scipy's e^A = D e^B D^-1 of the balanced B (exact powers of 2)
    import mpmath

    with mpmath.workdps(40):
        exact = np.array(mpmath.expm(mpmath.matrix(a.tolist())).tolist(), dtype=float)
    floor = float(np.abs(a).sum(axis=0).max()) * 2.0**-53
    return _rel(ours, exact) <= max(tol, factor * _rel(ref, exact), floor)


finite = st.floats(-1.0, 1.0, allow_nan=False)


@given(arrays(float, st.tuples(st.integers(1, 8)).map(lambda t: (t[0], t[0])), elements=finite),
       st.floats(-6, 1))
def test_expm_matches_scipy_on_random_matrices(a, log_scale):
    a = a * 10.0 ** log_scale
    assert _agrees(a)


def _stiff(log_rates, seed, log_h, spread):
    """A = D^-1 V diag(-lambda) V^-1 D h: poles over up to 9 decades, rows and columns scaled by up to
    10^(+-spread)."""
    rng = np.random.default_rng(seed)
    n = len(log_rates)
    v = np.eye(n) + 0.3 * rng.standard_normal((n, n))
    d = np.diag(10.0 ** rng.uniform(-spread, spread, n))
    return np.linalg.solve(d, v @ np.diag(-(10.0 ** np.array(log_rates))) @ np.linalg.solve(v, d)) * 10.0 ** log_h


@given(st.lists(st.floats(-6, 3), min_size=2, max_size=8), st.integers(0, 2**32 - 1), st.floats(-3, 1))
def test_expm_matches_scipy_on_stiff_matrices(log_rates, seed, log_h):
    """Stiff: e^A is then ill-conditioned at the 1e-13 level (scipy's own result is up to 1e-11 off the
    exact one, e.g. for poles 1 and 1000 over 1 s; with ||A|| = 3700 and ||e^A|| = 2e-3, scipy's is
    4e-14 off and ours 4e-13)."""
    a = _stiff(log_rates, seed, log_h, 1.0)
    if np.all(np.isfinite(sl.expm(a))):
        assert _agrees(a, 1e-12, 10.0)


#: log10 rates of the ill-scaled stiff matrix a randomised run found (seed 59, h = 1 s)
ILL_SCALED_EXAMPLE = [0.0, -1.192092896e-07, -4.921104314966698, 0.0078125, 0.0, 1.6018937026077795, 0.0078125, 0.0]


@given(st.lists(st.floats(-6, 3), min_size=2, max_size=8), st.integers(0, 2**32 - 1), st.floats(-3, 1))
@example(ILL_SCALED_EXAMPLE, 59, 0.0)
def test_expm_matches_scipy_on_ill_scaled_stiff_matrices(log_rates, seed, log_h):
    """Rows and columns scaled over 12 decades: entries up to 1e9 around an e^A of order 1 (the rounding
    of the LU solve then depends on its pivoting; scipy's factors the transpose). Here the numpy expm
    is allowed 1e-11 from the exact e^A, or 200x scipy's distance, or ||A||_1 u (see :func:`_agrees`;
    with entries up to 1e9 that floor reaches 1e-7, so it admits the rare ill-conditioned matrix, and
    the example below has a test of its own at 1e-12). The plants errbudget builds are balanced and
    agree with scipy's to 2e-16."""
    a = _stiff(log_rates, seed, log_h, 3.0)
    if np.all(np.isfinite(sl.expm(a))):
        assert _agrees(a, 1e-11, 200.0)


def test_balancing_keeps_an_ill_scaled_stiff_matrix_accurate():
    """Found by a randomised run: ours was 1.4e-10 off the exact e^A (scipy's 4.7e-13) before expm
    balanced the matrices it squares, and is 1.5e-13 off now; ||A||_1 u is 4.6e-11 here, so the floor of
    :func:`_agrees` alone would not have caught it again."""
    import mpmath

    a = _stiff(ILL_SCALED_EXAMPLE, 59, 0.0, 3.0)
    with mpmath.workdps(40):
        exact = np.array(mpmath.expm(mpmath.matrix(a.tolist())).tolist(), dtype=float)
    assert _rel(expm(a), exact) < 1e-12


def test_expm_special_cases():
    assert expm(np.zeros((0, 0))).shape == (0, 0)
    assert expm(np.array([[2.0]])) == pytest.approx(np.exp(2.0), rel=1e-15)
    assert np.array_equal(expm(np.zeros((3, 3))), np.eye(3))
    nil = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]]) * 50.0   # nilpotent, large norm
    assert _rel(expm(nil), np.eye(3) + nil + nil @ nil / 2) < 1e-15
    with pytest.raises(ValueError):
        expm(np.ones((2, 3)))
    with pytest.raises(ValueError):
        expm(np.array([[np.nan, 0.0], [0.0, 1.0]]))


@pytest.mark.parametrize("name", ROOT_MODELS)
def test_expm_matches_scipy_on_the_shipped_models_blocks(name, monkeypatch):
    """Every matrix the budgets of the shipped models exponentiate (augmented and Van Loan blocks)."""
    from errbudget.engine.budget import run_budget
    from errbudget.model.modelfile import resolve
    from errbudget.stochastic import propagation

    seen = []

    def checked(a):
        seen.append(np.array(a))
        return expm(a)

    monkeypatch.setattr(disc, "expm", checked)
    monkeypatch.setattr(propagation, "STEPS", Memo(max_bytes=propagation.CACHE_BYTES))
    model = resolve(name)
    run_budget(model, [600.0, 3600.0])
    assert seen
    for a in seen:
        assert _rel(expm(a), sl.expm(a)) < 1e-13


@given(arrays(float, st.tuples(st.integers(1, 7)).map(lambda t: (t[0], t[0])),
              elements=st.floats(-1.0, 1.0, allow_nan=False).map(lambda x: x if abs(x) > 1e-30 else 0.0)),
       arrays(float, st.integers(1, 7), elements=st.floats(-8, 8)),
       arrays(bool, st.integers(1, 7)))
@example(np.array([[0.0, 0.0], [1.0, 1.91196337e-26]]), np.array([0.0]), np.array([False]))
def test_matrix_balance_is_scipys(a, log_spread, zero):
    """(The example, found by a randomised run: a scale of 2^85 makes scipy cast it to an integer
    permutation index, which numpy warns about; scipy's scale is still right.)"""
    n = a.shape[0]
    spread = np.resize(10.0 ** log_spread, (n, n))
    a = a * spread * np.where(np.resize(zero, (n, n)), 0.0, 1.0)
    with np.errstate(invalid="ignore"):
        ref_b, (ref_scale, _) = sl.matrix_balance(a, permute=False, separate=True)
    b, scale = lti.matrix_balance(a)
    assert np.array_equal(scale, ref_scale)
    assert np.array_equal(b, ref_b)


def test_matrix_balance_of_companion_matrices_and_the_plant_realisation():
    den = [1.0, 1e3, 1e6, 1e9]
    a = np.array([[-1e3, -1e6, -1e9], [1, 0, 0], [0, 1, 0]], dtype=float)
    b, scale = lti.matrix_balance(a)
    assert np.array_equal(scale, sl.matrix_balance(a, permute=False, separate=True)[1][0])
    assert not np.all(scale == 1.0)
    plant = lti.from_transfer_function([1.0], den, input_name="u", output_name="y", state_prefix="x")
    assert np.array_equal(plant.a, b)       # the balancing is applied (powers of 2: exact)
    p = np.roots(den)
    assert np.allclose(np.sort_complex(np.linalg.eigvals(plant.a)), np.sort_complex(p), rtol=1e-9)


def test_block_diag_is_scipys():
    blocks = [np.ones((2, 2)), 2 * np.ones((1, 3)), np.arange(6.0).reshape(3, 2), np.zeros((0, 2))]
    assert np.array_equal(lti.block_diag(*blocks), sl.block_diag(*blocks))
    assert np.array_equal(lti.block_diag(np.ones((2, 1)), np.ones((1, 1))),
                          sl.block_diag(np.ones((2, 1)), np.ones((1, 1))))


@given(st.integers(1, 6), st.integers(0, 6), st.integers(1, 6), st.integers(0, 2), st.integers(0, 2**32 - 1))
def test_factor_step_qr_gives_lapack_covariance(n, r, q, keep, seed):
    rng = np.random.default_rng(seed)
    phi = rng.standard_normal((n, n))
    s = rng.standard_normal((n, keep + r))
    lq = rng.standard_normal((n, q))
    out = factor_step(phi, s, lq, keep=keep)
    ps = phi @ s
    assert np.array_equal(out[:, :keep], ps[:, :keep])
    m = out[:, keep:]
    stacked = np.hstack([ps[:, keep:], lq]).T
    if stacked.shape[0] > n:
        qr, _, _, info = sl.lapack.dgeqrf(np.asfortranarray(stacked))
        ref = np.triu(qr[:n]).T
        assert np.allclose(np.abs(m), np.abs(ref), rtol=1e-12, atol=1e-12)   # same up to column signs
        assert np.allclose(np.tril(m), m)
    full = np.hstack([ps[:, keep:], lq])
    assert np.allclose(m @ m.T, full @ full.T, rtol=1e-12, atol=1e-12)
