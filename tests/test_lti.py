"""The controllable canonical form of ``from_transfer_function`` against scipy.signal.tf2ss (the oracle)."""

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from errbudget.plant.lti import _controllable_canonical, from_transfer_function

from hypothesis_profiles import examples

# zero, or a magnitude from 1e-3 to 10 (subnormal coefficients are no transfer function of a real loop)
coefficient = st.one_of(st.just(0.0), st.builds(lambda m, sign: m * sign, st.floats(min_value=1e-3, max_value=10.0),
                                                 st.sampled_from([-1.0, 1.0])))


def _tf_value(a, b, c, d, s):
    """G(s) = C (sI - A)^-1 B + D of one realisation."""
    n = a.shape[0]
    return (c @ np.linalg.solve(s * np.eye(n) - a, b) + d).item() if n else d.item()


@st.composite
def proper_tf(draw):
    """A proper transfer function: den of degree n (leading coefficient away from 0), num of degree <= n,
    possibly with leading zeros."""
    n = draw(st.integers(min_value=0, max_value=6))
    lead = draw(st.floats(min_value=0.1, max_value=10.0)) * draw(st.sampled_from([-1.0, 1.0]))
    den = [lead] + draw(st.lists(coefficient, min_size=n, max_size=n))
    m = draw(st.integers(min_value=0, max_value=n))
    num = draw(st.lists(coefficient, min_size=m + 1, max_size=m + 1))
    zeros = draw(st.integers(min_value=0, max_value=2))
    return [0.0] * zeros + num, [0.0] * draw(st.integers(min_value=0, max_value=1)) + den


@settings(max_examples=examples(60), deadline=None)
@given(tf=proper_tf(), seed=st.integers(min_value=0, max_value=2**32 - 1))
def test_realisation_has_the_transfer_function_of_tf2ss(tf, seed):
    from scipy.signal import BadCoefficients, tf2ss

    num, den = tf
    if not np.any(num):
        return
    plant = from_transfer_function(num, den, input_name="u", output_name="y", state_prefix="x")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BadCoefficients)
        oracle = tf2ss(num, den)
    rng = np.random.default_rng(seed)
    poles = np.linalg.eigvals(plant.a) if plant.a.size else np.zeros(0)
    for _ in range(5):
        s = complex(rng.normal(0, 3), rng.normal(0, 3))
        if poles.size and np.min(np.abs(poles - s)) < 1e-3:  # too close to a pole to compare
            continue
        ours = _tf_value(plant.a, plant.b, plant.c, plant.d, s)
        theirs = _tf_value(*oracle, s)
        exact = np.polyval(num, s) / np.polyval(den, s)
        assert ours == pytest.approx(theirs, rel=1e-7, abs=1e-9 * (1 + abs(exact)))
        assert ours == pytest.approx(exact, rel=1e-7, abs=1e-9 * (1 + abs(exact)))


@settings(max_examples=examples(50), deadline=None)
@given(tf=proper_tf())
def test_unbalanced_form_is_tf2ss_exactly(tf):
    """Before balancing, the matrices are those of scipy.signal.tf2ss (monic den, trimmed num)."""
    from scipy.signal import BadCoefficients, tf2ss

    num, den = (np.trim_zeros(np.asarray(x, dtype=float), "f") for x in tf)
    if not num.size:
        return
    num, den = num / den[0], den / den[0]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BadCoefficients)
        expected = tf2ss(num, den)
    for ours, theirs in zip(_controllable_canonical(num, den), expected):
        np.testing.assert_array_equal(ours, np.atleast_2d(theirs))


def test_direct_feedthrough_and_leading_zeros():
    # (2p^2 + 3)/(p^2 + p + 1), num with leading zeros: d = 2, and G(0) = 3
    g = from_transfer_function([0, 0, 2, 0, 3], [0, 1, 1, 1], input_name="u", output_name="y", state_prefix="x")
    assert g.d.item() == 2.0
    assert g.states == ("x0", "x1")
    assert _tf_value(g.a, g.b, g.c, g.d, 1e-12) == pytest.approx(3.0)


def test_improper_is_refused():
    with pytest.raises(ValueError, match="transfer function to y from u is improper"):
        from_transfer_function([1, 0, 0], [1, 1], input_name="u", output_name="y", state_prefix="x")


def test_zero_path_has_no_states():
    g = from_transfer_function([0.0], [1.0, 2.0], input_name="u", output_name="y", state_prefix="x")
    assert g.a.shape == (0, 0) and g.d.item() == 0.0 and g.states == ()
