"""Tests written for the surviving mutants of plant/ and stochastic/ (docs/testing.md, "Mutation testing").

Oracles: closed forms (the Schuler loop's response to a constant, written below), scipy
(``scipy.linalg.block_diag``), exact properties (L Lᵀ = M of a PSD factor; eigenvalues of matrices built
from chosen spectra), and the contracts the docstrings state (what is refused, with which field and text).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st

from modelhelpers import make
from errbudget.errors import InputError, ModelError, NumericalError
from errbudget.model.modelfile import loads
from errbudget.model.parameters import Source
from errbudget.plant.lti import LinearPlant, block_diag
from errbudget.plant.mechanisation import build_plant
from errbudget.plant.voyage import segments
from errbudget.stochastic.discretize import discretize, discretize_many
from errbudget.stochastic.gridded import grid_rms
from errbudget.stochastic.propagation import check_times
from errbudget.stochastic.psd import check_psd, psd_factor, psd_factors
from errbudget.stochastic.sources import augment

DEG = math.pi / 180.0


# ----------------------------------------------------------------------------- plant.lti.block_diag

_block = st.tuples(st.integers(0, 3), st.integers(0, 3)).flatmap(
    lambda rc: st.lists(st.floats(-1e3, 1e3, allow_nan=False), min_size=rc[0] * rc[1], max_size=rc[0] * rc[1])
    .map(lambda v, rc=rc: np.array(v, dtype=float).reshape(rc)))


@settings(max_examples=60, deadline=None)
@given(st.lists(_block, min_size=0, max_size=4))
def test_block_diag_equals_scipy_for_any_2d_blocks_and_none(blocks):
    """The docstring's contract: scipy.linalg.block_diag for 2-D inputs, empty blocks and no block at all
    (scipy: shape (1, 0)) included."""
    ours, theirs = block_diag(*blocks), scipy.linalg.block_diag(*blocks)
    assert ours.shape == theirs.shape
    np.testing.assert_array_equal(ours, theirs)


def test_block_diag_of_nothing_is_scipys_one_by_zero():
    assert block_diag().shape == scipy.linalg.block_diag().shape == (1, 0)


# ----------------------------------------------------------------------------- plant.gsensitive

def test_a_noise_kind_g_drift_built_in_python_is_refused_naming_the_kinds():
    """The model file refuses a white g-sensitive drift first; a Model built in Python reaches the plant's
    own check, which must say the same: the field, the kinds expected and the kind found."""
    model = make("type2-3axis", sources=[{"name": "g", "acts_on": "gyro_g_drift", "kind": "random_constant",
                                           "value": "0.01 deg/h/g0", "axis": "x"}])
    white = replace(model, sources=tuple(replace(s, kind="white") for s in model.sources))
    with pytest.raises(ModelError) as exc:
        build_plant(white)
    assert exc.value.field == "sources.g.kind"
    assert "expected kind 'deterministic' or 'random_constant', found 'white'" in str(exc.value)


# ----------------------------------------------------------------------------- plant.voyage.segments

VOYAGE = """name = "voyage"
mechanisation = "type2-3axis"
[earth]
latitude = "48 deg"
[[legs]]
duration = "2 h"
speed = "8 m/s"
course = "30 deg"
[[legs]]
duration = "1 h"
speed = "6 m/s"
course = "0 deg"
[[sources]]
name = "gx"
acts_on = "float_torque"
axis = "x"
kind = "deterministic"
value = "0.01 deg/h"
"""


@pytest.mark.parametrize("until", [3 * 3600.0 * (1 + 1e-9), 4 * 3600.0, 5.9 * 3600.0, 6.1 * 3600.0])
def test_times_beyond_a_voyage_of_legs_with_durations_are_refused(until):
    """The legs last 3 h: any time after 3 h (beyond a rounding-sized margin) is refused, naming [[legs]],
    the voyage's end and the time found; not only times beyond twice the voyage."""
    model = loads(VOYAGE, source="voyage.toml")
    with pytest.raises(InputError) as exc:
        segments(model, until)
    assert exc.value.field == "legs"
    assert "expected times up to the end of the voyage (10800 s = 3 h" in str(exc.value)
    assert f"found {until:g} s" in str(exc.value)


def test_a_voyage_is_cut_up_to_its_end_exactly():
    model = loads(VOYAGE, source="voyage.toml")
    segs = segments(model, 3 * 3600.0)
    assert segs[0].start == 0.0 and segs[-1].end == pytest.approx(3 * 3600.0, rel=1e-15)
    assert [s.leg for s in segs][-1] == 1


# ----------------------------------------------------------------------------- stochastic.discretize

def test_discretize_many_refuses_a_negative_step_as_discretize_does():
    a = np.array([[[0.0, 1.0], [0.0, 0.0]]] * 3)
    w = np.zeros_like(a)
    with pytest.raises(ValueError, match=r"discretize: expected dt >= 0, found -1"):
        discretize(a[0], w[0], -1.0)
    with pytest.raises(ValueError, match=r"discretize_many: expected dt >= 0, found -1"):
        discretize_many(a, w, np.array([2.0, -1.0, 0.0]))


def test_an_overflowing_discretisation_names_the_step_and_the_size_of_a():
    """e^{A dt} of a growing mode at 1/s over 10 000 s is e^10000: not a float. Both the single and the
    batched discretisation refuse it with a message that names the step (s) and |A| (1/s)."""
    a, w = np.array([[1.0]]), np.array([[1.0]])
    with np.errstate(over="ignore", invalid="ignore"):
        with pytest.raises(NumericalError) as one:
            discretize(a, w, 1e4)
        with pytest.raises(NumericalError) as many:
            discretize_many(a[None], w[None], np.array([1e4]))
    want = "discretisation over 10000.0 s overflowed (largest |A| column sum 1 1/s)"
    assert str(one.value) == want
    assert str(many.value) == want


# ----------------------------------------------------------------------------- stochastic.propagation

def test_output_grids_are_refused_saying_what_is_expected():
    with pytest.raises(InputError, match="^times: expected at least one output time$") as exc:
        check_times([])
    assert exc.value.field == "times"
    with pytest.raises(InputError, match=r"expected finite times >= 0 s, found \[0.0, -1.0\]"):
        check_times([0.0, -1.0])
    with pytest.raises(InputError, match=r"expected strictly increasing times, found \[1.0, 1.0\]"):
        check_times([1.0, 1.0])
    np.testing.assert_array_equal(check_times([0, 5, 7.5]), [0.0, 5.0, 7.5])


# ----------------------------------------------------------------------------- stochastic.psd

def _psd(rng, n, rank, spread):
    """M = D V diag(lam) Vᵀ D with lam >= 0 chosen (rank ``rank``) and variances spread over 10^±spread."""
    v, _ = np.linalg.qr(rng.normal(size=(n, n)))
    lam = np.r_[rng.uniform(0.5, 2.0, size=rank), np.zeros(n - rank)]
    d = 10.0 ** rng.uniform(-spread, spread, size=n)
    m = (d[:, None] * v) @ np.diag(lam) @ (d[:, None] * v).T
    return 0.5 * (m + m.T)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 6), st.integers(0, 6))
def test_psd_factors_reproduce_each_matrix_on_its_own_scale(seed, n, spread):
    """L Lᵀ = M for every matrix of a stack (full rank and rank-deficient, variances spread over up to
    twelve decades), each entry to rounding of its own scale sqrt(M_ii M_jj); the rank is the chosen one;
    the batched factors equal psd_factor's."""
    rng = np.random.default_rng(seed)
    ranks = [n, max(1, n - 1), 1]
    stack = np.array([_psd(rng, n, r, spread) for r in ranks])
    scale = np.sqrt(np.einsum("bii->bi", stack))
    for m, sc, r, got in zip(stack, scale, ranks, psd_factors(stack, what="test")):
        err = np.abs(got @ got.T - m) / np.outer(sc, sc)
        assert err.max() <= 1e-10
        assert got.shape == (n, r)
        one = psd_factor(m)
        np.testing.assert_allclose(got @ got.T, one @ one.T, rtol=0, atol=1e-10 * float(np.max(np.outer(sc, sc))))


def test_check_psd_accepts_psd_up_to_rounding_and_refuses_a_negative_eigenvalue():
    rng = np.random.default_rng(3)
    v, _ = np.linalg.qr(rng.normal(size=(4, 4)))
    d = np.array([1e-6, 1.0, 1e3, 1e-2])                       # variances of different units
    for lam in ([1.0, 0.5, 0.25, 0.0], [1.0, 0.0, 0.0, 0.0], [1.0, 1.0, 1.0, -1e-18]):
        m = (d[:, None] * v) @ np.diag(lam) @ (d[:, None] * v).T
        check_psd(0.5 * (m + m.T), what="test")                # PSD, or negative by rounding only: no error
    m = v @ np.diag([1.0, 0.5, 0.25, -1e-3]) @ v.T              # eigenvalue -1e-3 ||M||: indefinite
    with pytest.raises(NumericalError, match="^test: not positive semi-definite"):
        check_psd(0.5 * (m + m.T), what="test")


# ----------------------------------------------------------------------------- stochastic.sources + gridded

def test_a_random_constant_through_the_schuler_loop_is_exact_at_its_zeros_on_the_fast_grid():
    """x'' = -w^2 x + u, u a random constant of SD sigma: x = (sigma/w^2)(1 - cos wt), v = x' =
    (sigma/w) sin wt, zero every Schuler period. Carried as a response (x = Phi sigma e_u, P = x xᵀ), the
    grid RMS keeps rounding-level accuracy *absolute to the peak* at those zeros, on runs of equal steps
    and at irregular points; a rank-one P carried as a matrix (the cancellation of Phi P Phiᵀ) is off by
    ~sqrt(eps) of the peak there (docs/physics.md: judge on the matrix's own scale)."""
    w = math.sqrt(9.80665 / 6.371e6)                          # Schuler frequency, rad/s (84.4 min)
    plant = LinearPlant(a=np.array([[0.0, 1.0], [-w * w, 0.0]]), b=np.array([[0.0], [1.0]]),
                        c=np.eye(2), d=np.zeros((2, 1)), inputs=("u",), outputs=("x", "v"), states=("x", "v"))
    sigma = 1e-7
    system = augment(plant, Source(name="c", acts_on="u", kind="random_constant", value=sigma))
    period = 2.0 * math.pi / w
    near = np.array([-0.3, -0.1, 0.1, 0.3])
    times = np.unique(np.concatenate([np.arange(0.0, period, 10.0), 0.5 * period + near, period + near]))
    got = grid_rms([("c", system)], times)[:, :, 0]
    want = np.abs(np.stack([sigma / w**2 * (1.0 - np.cos(w * times)), sigma / w * np.sin(w * times)], axis=1))
    err = np.abs(got - want) / want.max(axis=0)
    assert err.max() <= 1e-12
