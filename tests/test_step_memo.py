"""The memos (errbudget.memo.Memo) of discrete steps (errbudget.stochastic.propagation.discrete_step), three-axis
plants and voyage rows: a hit is bit for bit
what the uncached computation gives (oracle: errbudget.stochastic.discretize.discretize and
errbudget.stochastic.psd.psd_factor called directly), and the memo never holds more bytes than its bound.
A voyage's gate (a few dozen segments, every budget of the command on the same segments) gives the same
numbers with the memo as with a memo that keeps nothing."""

from __future__ import annotations

import threading
from dataclasses import replace

import numpy as np
import pytest

from errbudget.ci.gate import evaluate, model_requirements
from errbudget.engine import voyage
from errbudget.filtering import design
from errbudget.engine.budget import run_budget
from errbudget.engine.peaks import VoyageRow, row_systems, window_grid, window_peaks
from errbudget.memo import Memo
from errbudget.model.modelfile import loads
from errbudget.plant import threeaxis
from errbudget.plant.voyage import voyage_pieces
from errbudget.stochastic import propagation
from errbudget.stochastic.discretize import discretize
from errbudget.stochastic.propagation import CACHE_BYTES, DiscreteStep, discrete_step
from errbudget.stochastic.psd import psd_factor
from errbudget.stochastic.sources import augment, source_columns


def _system(seed: int, n: int = 5):
    """A stable system with a stiff pole (100 rad/s beside 1e-3 rad/s) and a rank-deficient noise intensity."""
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(n, n)) * 1e-3 - np.diag([100.0] + [1e-3] * (n - 1))
    g = rng.normal(size=(n, 2))
    return a, g @ g.T


@pytest.fixture
def fresh(monkeypatch):
    memo = Memo(max_bytes=CACHE_BYTES)
    monkeypatch.setattr(propagation, "STEPS", memo)
    return memo


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_hit_is_the_uncached_computation_bit_for_bit(fresh, seed):
    a, w = _system(seed)
    for dt in (0.37, 5.0, 3600.0):
        phi, qd = discretize(a, w, dt)                      # the oracle: the uncached path, called directly
        lq = psd_factor(qd, what="oracle")
        first = discrete_step(a, w, dt)
        again = discrete_step(a.copy(), w.copy(), dt)      # equal bytes, other arrays: a hit
        assert again is first
        for got in (first, again):
            assert np.array_equal(got.phi, phi) and np.array_equal(got.qd, qd) and np.array_equal(got.qd_factor, lq)
    assert len(fresh) == 3
    # a scaled source: c² Q and c L of the unit step, exactly
    scaled = discrete_step(a, w, 5.0, noise_scale=3.0)
    phi, qd = discretize(a, w, 5.0)
    assert np.array_equal(scaled.qd, qd * 9.0) and np.array_equal(scaled.qd_factor, psd_factor(qd) * 3.0)
    assert len(fresh) == 3                                  # the scaled step is the unit step's entry


def test_another_key_is_another_entry(fresh):
    a, w = _system(3)
    one = discrete_step(a, w, 5.0)
    assert discrete_step(a, w, 5.0 + 1e-12) is not one      # the step is part of the key
    b = a.copy()
    b[0, 1] = np.nextafter(b[0, 1], 1.0)                    # one ulp of F
    assert discrete_step(b, w, 5.0) is not one
    assert discrete_step(a, 2.0 * w, 5.0) is not one
    assert len(fresh) == 4


def _size(key, step: DiscreteStep) -> int:
    return sum(len(k) for k in key if isinstance(k, bytes)) + step.phi.nbytes + step.qd.nbytes + \
        step.qd_factor.nbytes


def test_the_bound_holds_and_the_oldest_go_first():
    a, w = _system(4)
    step = DiscreteStep(phi=a, qd=w, qd_factor=w)
    keys = [((5, 5), a.tobytes(), w.tobytes(), float(dt)) for dt in range(40)]
    size = _size(keys[0], step)
    memo = Memo(max_bytes=10 * size + size // 2)            # room for 10 entries
    for i, key in enumerate(keys):
        memo.put(key, step, nbytes=size)
        if i == 5:
            assert memo.get(keys[0]) is step                # used again: now the most recent
        assert memo.nbytes <= memo.max_bytes
        assert memo.nbytes == size * len(memo)
    assert len(memo) == 10
    assert memo.get(keys[0]) is None and memo.get(keys[29]) is None     # the oldest went
    assert all(memo.get(k) is step for k in keys[30:])
    memo.put(keys[-1], step, nbytes=size)                   # storing a key again counts it once
    assert memo.nbytes == size * len(memo)
    tiny = Memo(max_bytes=size - 1)                          # an entry larger than the bound is not kept
    assert tiny.put(keys[0], step, nbytes=size) is step
    assert len(tiny) == 0 and tiny.nbytes == 0
    memo.clear()
    assert len(memo) == 0 and memo.nbytes == 0


def test_a_memo_bounded_in_entries_keeps_the_most_recent():
    memo = Memo(max_items=3)
    for k in range(6):
        assert memo.put(k, str(k)) == str(k)
        if k == 3:
            assert memo.get(1) == "1"                       # used again: now the most recent
    assert memo.keys() == [1, 4, 5] and memo.get(0) is None
    nothing = Memo(max_items=0)                             # a bound of 0 keeps nothing
    nothing.put("a", 1)
    assert len(nothing) == 0 and nothing.get("a") is None


def test_a_memo_shared_by_threads_keeps_its_bounds_and_its_count():
    memo = Memo(max_items=50, max_bytes=400)
    sizes = {}

    def work(offset):
        for k in range(2000):
            memo.put((offset, k % 97), k, nbytes=k % 13)
            memo.get((offset, (k * 7) % 97))

    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(memo) <= 50 and memo.nbytes <= 400
    for key in memo.keys():
        sizes[key] = memo.get(key) % 13                   # each value k was stored with nbytes k % 13
    assert memo.nbytes == sum(sizes.values())


def test_the_module_memo_stays_within_its_bound(fresh, monkeypatch):
    a, w = _system(5)
    fresh.max_bytes = 3 * 1024
    for k in range(20):
        discrete_step(a, w, 1.0 + k)
        assert fresh.nbytes <= fresh.max_bytes
    assert 0 < len(fresh) < 20


VOYAGE = """\
name = "short sub"
mechanisation = "type1-3axis"
[earth]
latitude = "60 deg"
ellipticity = 0.0033528
[[legs]]
duration = "15 min"
speed = "18 kn"
course = "300 deg"
[[legs]]
duration = "15 min"
speed = "8 kn"
course = "170 deg"
[[sources]]
name = "gyro drift xy"
acts_on = "float_torque_inertial"
axis = "xy"
kind = "gauss_markov"
value = "0.004 deg/h"
correlation_time = "2 h"
[[sources]]
name = "gyro bias z"
acts_on = "float_torque"
axis = "z"
kind = "random_constant"
value = "0.003 deg/h"
[[sources]]
name = "gyro rw z"
acts_on = "float_torque"
axis = "z"
kind = "white"
value = "0.001 deg/sqrt(h)"
[[requirements]]
output = "horizontal"
statistic = "CEP95"
limit = "3 nmi"
over = "0..30 min"
[[requirements]]
output = "azimuth"
limit = "15 arcmin"
over = "0..30 min"
[[requirements]]
output = "north"
limit = "1 nmi"
time = "20 min"
"""


def test_a_voyage_gate_is_the_same_with_and_without_the_memo(monkeypatch):
    model = loads(VOYAGE, source="short-sub.toml")
    requirements = model_requirements(model)
    monkeypatch.setattr(propagation, "STEPS", Memo(max_bytes=0))        # keeps nothing: every step computed
    monkeypatch.setattr(threeaxis, "PLANTS", Memo(max_items=0))
    monkeypatch.setattr(voyage, "ROWS", Memo(max_bytes=0))
    bare = evaluate(model, requirements)
    memo = Memo(max_bytes=CACHE_BYTES)
    monkeypatch.setattr(propagation, "STEPS", memo)
    monkeypatch.setattr(threeaxis, "PLANTS", Memo(max_items=threeaxis.PLANT_CACHE_SIZE))
    monkeypatch.setattr(voyage, "ROWS", Memo(max_bytes=voyage.ROW_CACHE_BYTES))
    cached = evaluate(model, requirements)
    assert len(memo) > 0
    for b, c in zip(bare.checks, cached.checks, strict=True):
        assert (b.predicted, b.time, b.total_rms, b.largest_source, b.largest_share) == \
            (c.predicted, c.time, c.total_rms, c.largest_source, c.largest_share)
    assert np.array_equal(bare.total_rms, cached.total_rms)


# ----------------------------------------------------------------------------- the three-axis plants kept


def test_a_kept_plant_is_the_plant_built_anew(monkeypatch):
    """(Oracle: the plant built with the memo emptied before each build.)"""
    model = loads(VOYAGE, source="short-sub.toml")
    monkeypatch.setattr(threeaxis, "PLANTS", Memo(max_items=threeaxis.PLANT_CACHE_SIZE))
    kept = threeaxis.build_plant(model)
    assert threeaxis.build_plant(model) is kept
    monkeypatch.setattr(threeaxis, "PLANTS", Memo(max_items=threeaxis.PLANT_CACHE_SIZE))
    anew = threeaxis.build_plant(model)
    assert anew is not kept
    for name in ("a", "b", "c", "d", "angle_c", "angle_d"):
        assert np.array_equal(getattr(anew, name), getattr(kept, name))
        assert not getattr(kept, name).flags.writeable
    assert (anew.states, anew.inputs, anew.outputs, anew.growth_allowance) == \
        (kept.states, kept.inputs, kept.outputs, kept.growth_allowance)
    # the bound: the oldest go
    monkeypatch.setattr(threeaxis, "PLANTS", Memo(max_items=3))
    lats = [0.5, 0.6, 0.7, 0.8, 0.9]
    for lat in lats:
        threeaxis.build_plant(replace(model, earth=replace(model.earth, latitude=lat)))
        assert len(threeaxis.PLANTS) <= 3
    assert {key[1].latitude for key in threeaxis.PLANTS.keys()} == set(lats[-3:])


# ----------------------------------------------------------------------------- one window budget, several requirements


def test_window_peaks_on_a_given_budget_is_window_peaks():
    model = loads(VOYAGE, source="short-sub.toml")
    start, stop = 0.0, 1800.0
    grid_budget = run_budget(model, window_grid(model, start, stop))
    for output, statistic in (("azimuth", "rms"), ("horizontal", "CEP95")):
        own = window_peaks(model, output, start, stop, statistic=statistic, sources=True)
        given = window_peaks(model, output, start, stop, statistic=statistic, sources=True, budget=grid_budget)
        assert given == own
    with pytest.raises(ValueError, match="search grid"):
        window_peaks(model, "azimuth", start, 1200.0, budget=grid_budget)


def test_the_gate_shares_a_window_budget_and_gives_each_requirement_alone():
    model = loads(VOYAGE, source="short-sub.toml")
    requirements = model_requirements(model)
    together = evaluate(model, requirements).checks
    for r, check in zip(requirements, together, strict=True):
        (alone,) = evaluate(model, [r]).checks
        assert (alone.predicted, alone.time, alone.total_rms, alone.largest_source, alone.largest_share) == \
            (check.predicted, check.time, check.total_rms, check.largest_source, check.largest_share)


# ----------------------------------------------------------------------------- a voyage row's states, any order


def test_a_voyage_rows_state_at_an_earlier_time_is_the_state_from_the_start():
    """VoyageRow keeps the segment ends it passed on its way from t = 0: a time before the cursor starts from
    the last of them, and gives bit for bit what the propagation from t = 0 gives (oracle: the row's
    VoyageSystem propagated from t = 0 directly); a later time goes on from the cursor, as before (oracle:
    the system propagated from the previous state)."""
    model = loads(VOYAGE, source="short-sub.toml")
    rows = [sys for _, sys in row_systems(model, 1800.0)]
    assert all(isinstance(r, VoyageRow) for r in rows) and len(rows[0].system.ends) > 5
    ends = rows[0].system.ends
    queries = [1500.0, 300.0, 900.0, ends[3], 100.0, 1700.0, ends[2] + 1e-13, 1750.0, ends[2], 450.0,
               ends[3] + 1e-3, 1799.0, 0.0, 1200.0]
    for row in rows:
        system, first = row.system, row.system.first
        x0, s0 = first.x0, first.initial_factor()
        cursor = (0.0, x0, s0)
        for t in queries:
            x, s = row.state_at(t)
            if t >= cursor[0]:                      # on from the previous state
                t0, xa, sa = cursor
            else:                                   # from t = 0
                t0, xa, sa = 0.0, x0, s0
            if t > t0:
                _, _, xa, sa = system.propagate_from(xa, sa, t0, [t], what="oracle")
            assert np.array_equal(x, xa) and np.array_equal(s, sa), t
            cursor = (t, xa, sa)
        assert row._passed and all(a[0] < b[0] for a, b in zip(row._passed, row._passed[1:]))


# ----------------------------------------------------------------------------- the voyage rows kept


def test_a_kept_voyage_row_is_the_rows_propagation(monkeypatch):
    """(Oracle: the row's VoyageSystem propagated from t = 0 directly, never kept.)"""
    monkeypatch.setattr(voyage, "ROWS", Memo(max_bytes=voyage.ROW_CACHE_BYTES))
    model = loads(VOYAGE, source="short-sub.toml")
    times = np.linspace(0.0, 1800.0, 97)
    pieces = voyage_pieces(model, 1800.0)
    results = []
    for value in (1.0, 1.0, 2.5):                 # the same row twice, then the source at another magnitude
        src = replace(model.source("gyro drift xy"), value=model.source("gyro drift xy").value * value)
        columns = source_columns(pieces[0].plant, src)

        def build(plant, keep, src=src):
            return augment(plant, src, keep=keep)

        kept = voyage.propagate_system_voyage(pieces, build, columns, times, what="kept")
        system = voyage.voyage_system(pieces, build, columns)
        mean, cov, _, _ = system.propagate_from(system.first.x0, system.first.initial_factor(), 0.0, times,
                                                what="oracle")
        assert np.array_equal(kept.mean, mean) and np.array_equal(kept.cov, cov)
        assert not kept.mean.flags.writeable and not kept.cov.flags.writeable
        results.append(kept)
    assert results[1].mean is results[0].mean                      # a hit
    assert results[2].mean is not results[0].mean and len(voyage.ROWS) == 2
    size = sum(len(k) + voyage.ROWS.get(k)[0].nbytes + voyage.ROWS.get(k)[1].nbytes for k in voyage.ROWS.keys())
    assert voyage.ROWS.nbytes == size
    # the bound: room for one row only, the older goes
    voyage.ROWS.max_bytes = size // 2 + 1
    src = model.source("gyro rw z")
    voyage.propagate_system_voyage(pieces, lambda p, k: augment(p, src, keep=k),
                                   source_columns(pieces[0].plant, src), times, what="kept")
    assert len(voyage.ROWS) == 1 and voyage.ROWS.nbytes <= voyage.ROWS.max_bytes


# ----------------------------------------------------------------------------- the design filter's steps kept


def test_a_kept_design_step_is_the_discretisation_bit_for_bit(monkeypatch):
    """(Oracle: errbudget.stochastic.discretize.discretize called directly.)"""
    monkeypatch.setattr(design, "STEPS", Memo(max_bytes=design.STEP_CACHE_BYTES))
    a, w = _system(6)
    for dt in (0.25, 60.0, 3600.0):
        phi, qd = discretize(a, w, dt)
        first = design.design_step(a, w, dt)
        again = design.design_step(a.copy(), w.copy(), dt)          # equal bytes: the kept step
        assert again is first
        assert np.array_equal(first.phi, phi) and np.array_equal(first.qd, qd)
        assert not first.phi.flags.writeable and not first.qd.flags.writeable
    assert design.design_step(a, 2.0 * w, 60.0) is not design.design_step(a, w, 60.0)
    assert len(design.STEPS) == 4
