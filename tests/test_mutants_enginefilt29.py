"""Tests written for the surviving mutants of the sixth sample (seed 29) in engine/budget.py,
engine/horizontal.py and filtering/ (docs/testing.md, "Mutation testing"), each against an oracle of its own:

* the documented contract of a horizontal statistic's ``mean``: shape (2,) or (T, 2), T the number of
  covariances; for one covariance a (2, 2) mean is refused with the exact one-line message and field;
* a rate's definition, value / t: the window maximum of a filtered horizontal CEP50 with a known (deterministic)
  offset, per time, is the largest of the gate's own instant CEP50(t) / t (``predicted_errors`` and
  ``horizontal_values``, a numerical integral per time) on a 100-s grid, to the grid's resolution;
* :class:`Source`'s contract (``value: float``, a magnitude ``scaled`` multiplies): the initial-state
  component :func:`build_system` returns is a Source of kind ``initial_condition`` whose size is all in its
  factor (the SDs given), its value the float 0, scaling to 0;
* the contract of a bad covariance: refused with an InputError naming its eigenvalues, and nothing else (no
  RuntimeWarning: pytest's filterwarnings = error, and a warnings filter of "error" here): [[-1, b], [b, 0]],
  b = 1e-10, has λ1 = (a + d)/2 + hypot((a − d)/2, b) = −0.5 + 0.5 = 0 exactly in floating point (b² = 1e-20
  is below half an ulp of 0.25) while det = −b² ≠ 0, and λ2 = a + d − λ1 = −1;
* the documented window of :func:`filter_window_peaks`, ``0 <= start < stop``: an empty window
  (start == stop) is refused with the exact message and field ``window``.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from errbudget.ci.gate import ErrorSource, predicted_errors
from errbudget.engine.horizontal import horizontal_values, statistic
from errbudget.errors import InputError
from errbudget.filtering.window import filter_window_peaks
from errbudget.filtering.system import INITIAL_STATE, build_system
from errbudget.model.modelfile import loads
from errbudget.model.parameters import Source
from errbudget.plant.mechanisation import build_plant

from filter_oracle import SOURCES
from modelhelpers import make
from test_filter_window import SHIP


# ----------------------------------------------------------------------------- engine/horizontal.py

@pytest.mark.parametrize("name", ["CEP50", "CEP95", "2DRMS"])
def test_one_covariance_refuses_a_mean_of_shape_2_2_with_the_exact_message(name):
    """One 2x2 covariance (T = 1): a mean is (2,) or (1, 2); a (2, 2) mean is two offsets for one
    covariance, refused naming the shapes."""
    cov = np.diag([4.0, 1.0])
    assert statistic(name, cov, np.array([[1.0, 0.5]])) == pytest.approx(statistic(name, cov, [1.0, 0.5]))
    with pytest.raises(InputError) as err:
        statistic(name, cov, np.ones((2, 2)))
    assert str(err.value) == "mean: expected a mean of shape (2,) or (1, 2), found (2, 2)"
    assert err.value.field == "mean"


def test_a_covariance_whose_larger_eigenvalue_rounds_to_zero_is_refused_without_a_warning():
    cov = np.array([[-1.0, 1e-10], [1e-10, 0.0]])
    assert np.hypot(0.5, 1e-10) == 0.5 and -1.0 * 0.0 - 1e-10 * 1e-10 != 0.0     # λ1 = 0, det != 0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for c in (cov, np.array([cov, np.eye(2)])):
            with pytest.raises(InputError) as err:
                statistic("CEP50", c)
            assert str(err.value).startswith("cov2: expected a positive semi-definite covariance, found "
                                             "eigenvalues 0.0 and -1.0")
            assert err.value.field == "cov2"


# ----------------------------------------------------------------------------- filtering/window.py

MODEL = make(sources=SOURCES)


@pytest.mark.parametrize("t", [0.0, 3600.0])
def test_an_empty_filter_window_is_refused_with_the_exact_message(t):
    with pytest.raises(InputError) as err:
        filter_window_peaks(MODEL, "nav_error", t, t)
    assert str(err.value) == f"window: expected a window 0 <= T0 < T1, found {t!r}..{t!r} s"
    assert err.value.field == "window"


def test_a_filtered_horizontal_cep_rate_with_a_known_offset_is_the_largest_instant_cep_over_t():
    """SHIP (test_filter_window.py): a deterministic gyro bias (the offset m of N(m, C)) and a random one,
    fixes every hour; the CEP50 rate over 7300..10800 s against CEP50(t) / t of the gate every 100 s."""
    model = loads(SHIP, source="ship.toml")
    t0, t1 = 7300.0, 10800.0
    rate = filter_window_peaks(model, "horizontal", t0, t1, statistic="CEP50", per_time=True)
    times = np.arange(t0, t1 + 0.5, 100.0)
    instant = horizontal_values(model, predicted_errors(model, times, ErrorSource(kind="filter")), "CEP50") / times
    assert t0 <= rate.total.time <= t1
    assert rate.total.value >= instant.max() * (1 - 1e-12)
    assert rate.total.value == pytest.approx(instant.max(), rel=1e-3)      # the grid's resolution


# ----------------------------------------------------------------------------- filtering/system.py

def test_the_initial_state_component_is_a_source_of_value_zero_its_size_in_its_factor():
    model = make(sources=SOURCES)
    plant = build_plant(model)
    system = build_system(plant, model.sources, initial_sd={"flo_plat1": 2e-6})
    src = system.sources[-1]
    assert isinstance(src, Source) and (src.name, src.acts_on, src.kind) == (INITIAL_STATE, "initial_condition",
                                                                            "initial_condition")
    assert isinstance(src.value, float) and src.value == 0.0 and src.scaled(3.0).value == 0.0
    factor = system.factor[-1]
    assert factor.shape[1] == 1 and factor[system.states.index("flo_plat1"), 0] == 2e-6
    assert np.count_nonzero(factor) == 1
