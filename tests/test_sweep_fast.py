"""The sweep's fast path (errbudget.stochastic.gridded, FastPlantResponse) against the reference path.

Oracles: the reference evaluation of a plant point kept in the library (PlantResponse: one run_budget on
the grid, one exact propagation per refinement step, the unpruned peak search); scipy.linalg.expm for the
batched Padé; discretize() item by item and the double integrator's closed form for the batched
discretisation; run_budget for the gridded RMS on a grid of irregular points and runs of equal steps.
"""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from errbudget.design import sweep_evaluation
from errbudget.design.sweep import prepare
from errbudget.engine.budget import run_budget
from errbudget.model.keys import with_values
from errbudget.model.modelfile import resolve
from errbudget.plant.mechanisation import build_plant
from errbudget.stochastic.discretize import discretize, discretize_many
from errbudget.stochastic.expm import expm_many
from errbudget.stochastic.gridded import GridPass, StatesAt, grid_rms
from errbudget.stochastic.sources import augment

#: The fast path against the reference, at the peak: both exact, they differ by rounding (1e-13 is typical).
PEAK_RTOL = 1e-9


def test_expm_many_equals_scipy():
    from scipy.linalg import expm

    rng = np.random.default_rng(7)
    a = rng.normal(size=(20, 6, 6)) * rng.uniform(0.01, 0.35, size=(20, 1, 1))
    a[3] *= 20.0                                     # above theta_9: handed to the scalar expm
    got = expm_many(a)
    for x, y in zip(a, got):
        assert np.allclose(y, expm(x), rtol=1e-13, atol=1e-15)


def test_discretize_many_equals_discretize_item_by_item():
    rng = np.random.default_rng(3)
    a, w, dts = [], [], []
    for k in range(12):
        m = rng.normal(size=(5, 5)) * 10.0 ** rng.uniform(-3, 2)
        m -= (np.max(np.real(np.linalg.eigvals(m))) + 0.1) * np.eye(5)       # stable
        g = rng.normal(size=(5, 1))
        a.append(m)
        w.append(g @ g.T if k % 3 else np.zeros((5, 5)))
        dts.append(10.0 ** rng.uniform(-6, 3))
    phi, qd = discretize_many(np.array(a), np.array(w), np.array(dts))
    for i in range(12):
        p1, q1 = discretize(a[i], w[i], dts[i])
        assert np.allclose(phi[i], p1, rtol=1e-12, atol=1e-14 * np.abs(p1).max())
        assert np.allclose(qd[i], q1, rtol=1e-12, atol=1e-14 * max(np.abs(q1).max(), 1e-300))


def test_discretize_many_double_integrator_closed_form():
    # x'' = w, PSD q:  Q_d = q [[dt^3/3, dt^2/2], [dt^2/2, dt]],  Phi = [[1, dt], [0, 1]]
    dts = np.array([0.5, 3.0, 40.0])
    a = np.broadcast_to(np.array([[0.0, 1.0], [0.0, 0.0]]), (3, 2, 2))
    w = np.broadcast_to(np.array([[0.0, 0.0], [0.0, 2.0]]), (3, 2, 2))
    phi, qd = discretize_many(a, w, dts)
    for dt, p, q in zip(dts, phi, qd):
        assert np.allclose(p, [[1.0, dt], [0.0, 1.0]], rtol=1e-14)
        assert np.allclose(q, 2.0 * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]]), rtol=1e-13)


@pytest.mark.parametrize("name", ["type1-paper", "type2-3axis"])
def test_grid_rms_equals_the_budget_on_irregular_points_and_runs(name):
    model = resolve(name)
    plant = build_plant(model)
    systems = [(s.name, augment(plant, s)) for s in model.sources]
    times = np.concatenate([[0.0, 1e-6, 0.3], np.arange(5.0, 2000.0, 5.0), [2001.5, 2003.0],
                            np.arange(2010.0, 2500.0, 10.0)])
    got = grid_rms(systems, times)
    ref = np.stack([c.rms for c in run_budget(model, times).contributions], axis=2)
    scale = ref.max(axis=0, keepdims=True)
    assert np.all(np.abs(got - ref) <= 1e-10 * scale)
    at = StatesAt(systems, 1000.0).rms(np.array([0.0, 2.5]))
    ref2 = np.stack([c.rms for c in run_budget(model, [1000.0, 1002.5]).contributions], axis=2)
    assert np.all(np.abs(at - ref2) <= 1e-10 * scale)


def _peak(cls, model, point, varies, metrics):
    job = prepare(model, varies, metrics)
    mdl = with_values(job.model, [(v.key, x) for v, x in zip(job.varies, job.point(point))], check=False)
    r = cls(mdl, list(job.metrics), job.step)
    weights = [abs(dict(r.magnitudes)[n]) / u for n, u in zip(r.names, r.unit_values)]
    return [r.value(k, weights) for k in range(len(job.metrics))]


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mistuning=st.floats(1e-5, 3e-2), lag=st.floats(0.0, 3.0), hours=st.floats(0.3, 3.0))
def test_fast_peak_equals_the_reference_over_plant_parameters(mistuning, lag, hours):
    model = resolve("type1-paper")
    varies = [f"tuning.mistuning={mistuning!r}", f"tuning.lag={lag!r} s"]
    metrics = [f"peak nav_error over 0..{hours!r} h", "nav_error @ 1 h"]
    fast = _peak(sweep_evaluation.FastPlantResponse, model, 0, varies, metrics)
    ref = _peak(sweep_evaluation.PlantResponse, model, 0, varies, metrics)
    for f, r in zip(fast, ref):
        assert f.value == pytest.approx(r.value, rel=PEAK_RTOL, abs=0)
        assert f.time == pytest.approx(r.time, abs=1e-3)


@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mistuning=st.floats(1e-5, 1e-2), hours=st.floats(0.5, 4.0))
def test_fast_peak_equals_the_reference_on_a_three_axis_model(mistuning, hours):
    model = resolve("type1-3axis")
    varies = [f"tuning.mistuning={mistuning!r}"]
    metrics = [f"peak north over 0..{hours!r} h", f"peak azimuth over 0..{hours!r} h"]
    fast = _peak(sweep_evaluation.FastPlantResponse, model, 0, varies, metrics)
    ref = _peak(sweep_evaluation.PlantResponse, model, 0, varies, metrics)
    for f, r in zip(fast, ref):
        assert f.value == pytest.approx(r.value, rel=PEAK_RTOL, abs=0)
        assert f.time == pytest.approx(r.time, abs=1e-3)


def test_sweep_uses_the_fast_path():
    from errbudget.design.metrics import parse_metric

    model = resolve("type1-paper")
    chosen = sweep_evaluation.response_of(model, [parse_metric("nav_error @ 1 h")], 5.0)
    assert type(chosen) is sweep_evaluation.FastPlantResponse


def test_grid_pass_states_equal_a_direct_discretisation():
    model = resolve("type1-paper")
    plant = build_plant(model)
    systems = [(s.name, augment(plant, s)) for s in model.sources]
    times = np.concatenate([[0.0, 0.5], np.arange(5.0, 3000.0, 5.0)])
    grid = GridPass(systems, times)
    for index in (1, 40, times.size - 2):
        reused = grid.states_at(index).rms(np.array([0.0, 1.7]))
        direct = StatesAt(systems, float(times[index])).rms(np.array([0.0, 1.7]))
        assert np.allclose(reused, direct, rtol=1e-10, atol=1e-12 * np.abs(direct).max())


FIX_TEXT = {"type1-paper": "nav_error 100 m every 7 min", "type1-3axis": "north,east 50 m every 13 min"}


@pytest.mark.parametrize("name", ["type1-paper", "type1-3axis"])
def test_filtered_total_only_equals_the_full_run(name):
    from errbudget.design.metrics import filtered_grid, parse_metric
    from errbudget.filtering.run import run_filter
    from errbudget.model.fixes import parse_fix

    model = resolve(name)
    fixes = [parse_fix(FIX_TEXT[name])]
    grid = filtered_grid(parse_metric("filtered peak nav_error over 0..3 h" if name == "type1-paper" else
                                      "filtered peak north over 0..3 h"), fixes, step=5.0)
    full = run_filter(model, grid, fixes=fixes)
    fast = run_filter(model, grid, fixes=fixes, total_only=True)
    assert np.array_equal(fast.times, full.times)
    assert np.all(np.abs(fast.actual_rms - full.actual_rms) <= 1e-9 * full.actual_rms.max(axis=0))
    assert np.allclose(fast.believed_rms, full.believed_rms, rtol=1e-9, atol=0)


def test_design_filter_is_filterpys_recursion():
    from filterpy.kalman import KalmanFilter

    from errbudget.filtering.design import run_design
    from errbudget.filtering.system import build_system
    from errbudget.filtering.timeline import build_timeline
    from errbudget.model.fixes import parse_fix
    from errbudget.plant.kinematics import position_radii
    from errbudget.stochastic.propagation import discrete_step

    model = resolve("type1-paper")
    fixes = [parse_fix("nav_error 100 m every 10 min")]
    design = build_system(build_plant(model), model.sources, as_design=True)
    timeline = build_timeline(np.arange(60.0, 7200.0, 60.0), fixes)
    run = run_design(design, timeline, fixes, position_radii(model))
    kf = KalmanFilter(dim_x=design.n, dim_z=1)       # the oracle: filterpy itself, event by event
    kf.x, kf.P, last, gains = np.zeros((design.n, 1)), design.p0.copy(), 0.0, []
    h = design.output_rows(["nav_error"])[0]
    for event in timeline.events:
        if event.time > last:
            step = discrete_step(design.f, design.w_total, event.time - last)
            kf.predict(F=step.phi, Q=step.qd)
            kf.P = 0.5 * (kf.P + kf.P.T)
            last = event.time
        for k in event.fixes:
            r = fixes[k].sd_rad("nav_error", position_radii(model)) ** 2
            kf.update(np.zeros(1), R=np.array([[r]]), H=h.reshape(1, -1))
            kf.P = 0.5 * (kf.P + kf.P.T)
            gains.append(kf.K[:, 0].copy())
    ours = [u.gain for ups in run.updates for u in ups]
    assert len(ours) == len(gains) == 11
    for a, b in zip(ours, gains):
        assert np.allclose(a, b, rtol=1e-13, atol=0)
    assert np.allclose(run.final_cov, kf.P, rtol=1e-13, atol=1e-30)


def _filtered_peak_of_the_full_run(model, metric, fixes, **kw):
    """The oracle: the peak of the full run's total (every row, the design filter step by step as filterpy,
    each step of the time line as it is, each fix as the full update matrix) over the metric's records."""
    from errbudget.design.metrics import filtered_grid
    from errbudget.filtering.run import run_filter

    full = run_filter(model, filtered_grid(metric, fixes, step=5.0), fixes=fixes, **kw)
    o = full.output_index(metric.output)
    inside = (full.times >= metric.start) & (full.times <= metric.stop)
    values = np.where(inside, full.actual_rms[:, o], -np.inf)
    k = int(np.argmax(values))
    return float(values[k]), float(full.times[k])



@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(minutes=st.floats(3.0, 40.0), hours=st.floats(0.5, 3.0), sd=st.floats(10.0, 300.0))
def test_filtered_peak_equals_the_full_run_over_fix_intervals(minutes, hours, sd):
    # fix times k*interval and grid times k*interval/16 differ by rounding: steps of 1e-12 s and ulp-variants
    # of the grid step, which the batched path takes as one step each (Timeline.steps)
    from dataclasses import replace

    from errbudget.design.metrics import evaluate_filtered, parse_metric
    from errbudget.model.fixes import parse_fix

    base = resolve("type1-paper")
    fixes = (parse_fix(f"nav_error {sd!r} m every {minutes!r} min"),)
    metric = parse_metric(f"filtered peak nav_error over 0..{hours!r} h")
    value, time = _filtered_peak_of_the_full_run(base, metric, fixes)
    got = evaluate_filtered(replace(base, extra={**base.extra, "fixes": fixes}), metric, step=5.0)
    assert got.value == pytest.approx(value, rel=PEAK_RTOL, abs=0)
    assert got.time == pytest.approx(time, abs=1e-3)


@pytest.mark.parametrize("omit", [(), ("gyro random drift",)])
def test_filtered_total_only_with_an_omitting_design_equals_the_full_run(omit):
    # a design that omits a source has another W: the closed loop discretises the truth itself
    from errbudget.design.metrics import filtered_grid, parse_metric
    from errbudget.filtering.run import run_filter
    from errbudget.model.fixes import parse_fix

    model = resolve("type1-paper")
    fixes = [parse_fix("nav_error 100 m every 11.3 min")]
    grid = filtered_grid(parse_metric("filtered peak nav_error over 0..2 h"), fixes, step=5.0)
    full = run_filter(model, grid, fixes=fixes, omit=omit)
    fast = run_filter(model, grid, fixes=fixes, omit=omit, total_only=True)
    assert np.array_equal(fast.times, full.times)
    assert np.allclose(fast.actual_rms, full.actual_rms, rtol=1e-9, atol=0)
    assert np.allclose(fast.believed_rms, full.believed_rms, rtol=1e-9, atol=0)


def test_snapped_steps_join_rounding_variants_only():
    from errbudget.filtering.timeline import STEP_ULPS, snapped_steps

    from errbudget.design.metrics import filtered_grid, parse_metric
    from errbudget.filtering.timeline import build_timeline
    from errbudget.model.fixes import parse_fix

    fixes = [parse_fix("nav_error 100 m every 818.4222660570281 s")]      # a point of a fix-interval sweep
    step = fixes[0].interval / 16                                    # the metric's grid step (not a binary fraction)
    grid = filtered_grid(parse_metric("filtered peak nav_error over 0..24 h"), fixes, step=5.0)
    times = build_timeline(grid, fixes).event_times
    raw = np.diff(times, prepend=0.0)
    got = snapped_steps(times)
    tol = STEP_ULPS * np.spacing(times[-1])
    assert got[0] == 0.0 and np.all(got[1:] > 0)
    assert np.all(np.abs(got - raw) <= tol)                         # each step moved by rounding at most
    assert np.all(np.isin(got, raw))                                 # every value one of the steps
    near = np.abs(raw - step) <= tol
    assert np.unique(raw[near]).size > 3 and np.unique(got[near]).size == 1   # the grid step: one value
    tiny = (raw > 0) & (raw < 1e-9)                                  # a grid time and a fix time apart by rounding
    assert tiny.sum() > 3 and np.unique(got[tiny]).size == 1
    early = times < step                                            # the geometric points of the first step
    assert early.sum() == 10 and np.array_equal(got[early], raw[early])   # far from the rest: kept as they are
