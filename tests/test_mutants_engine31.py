"""Tests written for the surviving mutants of engine/budget.py, engine/horizontal.py and filtering/ of the
seed-31 blind sample.

Oracles: closed forms of a first-order loop x' = a x + c (x(0) = 0): x(t) = (c/a)(e^{a t} - 1), so a
growing one (a > 0) overflows float64 (1.8e308) at the first output time with a t > ln(1.8e308 a / c), and
a decaying one settles to c/|a|; the documented contract of a refusal (:class:`InputError`: the exact
one-line message, "what was expected and what was found", and the field; :func:`response_rows`: a joint
propagation that overflows is redone source by source "so that the error names the source"); and
tests/filter_oracle.py, an independent closed-loop recursion (Riccati gains, the augmented [x; x̂]
covariance driven by the fix's reading noise alone) for :func:`errbudget.filtering.closedloop.walk`, with
its documented factor growth (one column per noisy update, compressed only beyond COMPRESS_WIDTH n).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from errbudget.engine.budget import response_rows
from errbudget.engine.horizontal import cep
from errbudget.errors import InputError, NumericalError
from errbudget.filtering.closedloop import COMPRESS_WIDTH, Loop, walk
from errbudget.filtering.design import run_design
from errbudget.filtering.run import filter_setup
from errbudget.filtering.stages import Stage
from errbudget.filtering.timeline import build_timeline
from errbudget.model.fixes import parse_fix
from errbudget.model.parameters import Source
from errbudget.plant.lti import LinearPlant
from errbudget.plant.mechanisation import build_plant

from filter_oracle import SOURCES, augmented, oracle_system
from modelhelpers import make


# ----------------------------------------------------------------------------- engine/budget.py

def _two_loop_plant(a_stable: float, a_growing: float) -> LinearPlant:
    """Two decoupled first-order loops x_i' = a_i x_i + u_i, both seen by the one output y = x1 + x2."""
    return LinearPlant(a=np.diag([a_stable, a_growing]), b=np.eye(2), c=np.array([[1.0, 1.0]]),
                       d=np.zeros((1, 2)), inputs=("u1", "u2"), outputs=("y",), states=("x1", "x2"))


def test_an_overflowing_joint_response_is_redone_source_by_source_naming_the_growing_source():
    """kills seed-31 budget.response_rows #78 (the fallback's source None) and #82 (its times dropped).

    A deterministic source on the growing loop (a = 1e-2 /s, c = 1) beside one on a decaying loop: the
    joint propagation overflows, and the documented fallback propagates each source alone, so the error is
    a NumericalError naming the growing source and the first output time past the closed-form overflow,
    x2(t) = 100 (e^{0.01 t} - 1) > 1.8e308 for t > 100 ln(1.8e306) = 70 543 s: t = 80 000 s on a 10 000 s
    grid. The decaying source alone is its closed form, (2/1e-3)(1 - e^{-1e-3 t})."""
    plant = _two_loop_plant(-1e-3, 1e-2)
    stable = Source(name="stable one", acts_on="u1", kind="deterministic", value=2.0)
    growing = Source(name="growing one", acts_on="u2", kind="deterministic", value=1.0)
    t = 10000.0 * np.arange(1, 11)
    first = t[np.argmax(t > 100.0 * math.log(np.finfo(float).max / 100.0))]
    assert first == 80000.0
    with np.errstate(all="ignore"):
        for sources in ([stable, growing], [growing, stable]):
            with pytest.raises(NumericalError) as err:
                response_rows(plant, sources, t)
            assert str(err.value).startswith(f"source 'growing one': propagation overflowed at t = {first:g} s")
    (row,) = response_rows(plant, [stable], t)
    np.testing.assert_allclose(row.response[:, 0], 2.0 / 1e-3 * (1.0 - np.exp(-1e-3 * t)), rtol=1e-12)


# ----------------------------------------------------------------------------- engine/horizontal.py

@pytest.mark.parametrize("p", [1.5, 0.0, 1.0, -0.25])
def test_a_probability_outside_0_1_is_refused_naming_what_was_found(p):
    """kills seed-31 horizontal._check_p #10 (the message None: it no longer says what was expected and
    what was found, InputError's documented message)."""
    with pytest.raises(InputError) as err:
        cep(np.eye(2), p)
    assert err.value.field == "p"
    assert err.value.message == f"expected a probability strictly between 0 and 1, found {p!r}"
    assert str(err.value) == f"p: expected a probability strictly between 0 and 1, found {p!r}"


# ----------------------------------------------------------------------------- filtering/closedloop.py

def test_walk_appends_one_fix_noise_column_per_update_and_its_factor_is_the_oracles_covariance():
    """kills seed-31 closedloop.walk #64 (``defer`` dropped at a fix's update: the factor compressed to n
    columns at every update once wider than n).

    walk's documented factor: each noise factor is appended as columns and the factor is QR-compressed only
    when it grows wider than COMPRESS_WIDTH n. The fix series' noise alone (no source, Z0 of no column)
    through 30 fixes every 30 min: after the k-th update Z has exactly k columns (30 < 4 n, n = 12), and
    E Z Zᵀ Eᵀ, before and after each update, is filter_oracle's augmented covariance of [x; x̂] driven by
    the reading noise alone (truth without W and P0; the design's own Riccati gains)."""
    model = make(sources=SOURCES[:1])
    fix = parse_fix("nav_error 100 m every 30 min")
    times = 1800.0 * np.arange(1, 31)
    setup = filter_setup(model, float(times[-1]), fixes=[fix])
    timeline = build_timeline(times, [fix])
    run = run_design(setup.design, timeline, [fix], setup.design_radii)
    loop = Loop([Stage(end=math.inf, truth=setup.truth, design=setup.design)], setup.t_map, run,
                [dict.fromkeys(fix.outputs, 1.0)])
    assert times.size < COMPRESS_WIDTH * loop.n and loop.n < times.size
    e = loop.e(0)
    widths, before_var, after_var = [], [], []
    for event, before, z in walk(loop, timeline.events, run.updates, np.zeros((loop.n, 0)), fix_noise=(0,)):
        assert event.fixes and before is not None
        widths.append(z.shape[1])
        before_var.append((e @ before @ before.T @ e.T).item())
        after_var.append((e @ z @ z.T @ e.T).item())
    assert widths == list(range(1, times.size + 1))

    f, w, h, p0 = oracle_system(build_plant(model), model.sources)
    r = model.earth.radius
    quiet_truth = (f, np.zeros_like(w), h, np.zeros_like(p0))
    want_before, want_after, *_ = augmented(quiet_truth, (f, w, h, p0), h * r, h * r, np.array([[100.0**2]]),
                                            1800.0, times.size)
    np.testing.assert_allclose(np.sqrt(before_var[1:]), np.sqrt([b.item() for b in want_before[1:]]), rtol=1e-6)
    np.testing.assert_allclose(np.sqrt(after_var), np.sqrt([a.item() for a in want_after]), rtol=1e-6)
    assert before_var[0] == 0.0 and want_before[0].item() == 0.0
