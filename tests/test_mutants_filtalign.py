"""Tests written against surviving mutants of filtering/ and alignment/ (docs/testing.md, "Mutation testing").

Each test checks a behaviour against an independent oracle: filterpy's ``KalmanFilter`` on a Van Loan
discretisation written here, a closed form (the time a growing covariance overflows, the gyrocompass
loop's response to a constant), or a documented exact property.
"""

from __future__ import annotations

import dataclasses
import math

import mpmath
import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings, strategies as st

from errbudget.alignment.classical import LOOP_INPUTS, classical_loop, loop_matrices
from errbudget.alignment.kalman import filter_model, simulate
from errbudget.errors import InputError, NumericalError
from errbudget.filtering import montecarlo
from errbudget.filtering.closedloop import closed_loop
from errbudget.filtering.design import run_design
from errbudget.filtering.montecarlo import simulate_filter
from errbudget.filtering.run import filter_setup
from errbudget.filtering.system import FilterSystem
from errbudget.filtering.timeline import MIN_BATCH, Event, Timeline, build_timeline, quiet_runs
from errbudget.model.alignment import AlignmentConfig, alignment_sources
from errbudget.model.fixes import parse_fix
from errbudget.model.parameters import Source
from errbudget.plant.mechanisation import build_plant
from errbudget.stochastic.expm import expm
from alignment_fixtures import three_axis_model
from filter_oracle import SOURCES, oracle_system
from hypothesis_profiles import examples
from modelhelpers import make


# ----------------------------------------------------------------------------- the filter's closed loop

def _van_loan_doubled(f, w, dt, halvings=12):
    """Φ, Q_d over ``dt``: Van Loan's block exponential (1978) on dt / 2^k, expm([[-F, W], [0, Fᵀ]] h) =
    [[·, Φ⁻¹ Q_d], [0, Φᵀ]] (short enough for the loop's 100 rad/s poles), then k doublings
    Φ₂ = Φ², Q₂ = Q + Φ Q Φᵀ."""
    n = len(f)
    big = np.zeros((2 * n, 2 * n))
    big[:n, :n], big[:n, n:], big[n:, n:] = -f, w, f.T
    e = scipy.linalg.expm(big * (dt / 2.0**halvings))
    phi = e[n:, n:].T
    q = phi @ e[:n, n:]
    for _ in range(halvings):
        q = q + phi @ q @ phi.T
        phi = phi @ phi
    return phi, 0.5 * (q + q.T)


def _filterpy_record_var(f, w, h, p0, times, fix_times, h_meas, r_var):
    """h P hᵀ at every record of the time line (one per plain output time, before and after a fix), from
    filterpy's KalmanFilter: predict (P = Φ P Φᵀ + Q_d, Van Loan) to each time, update (Joseph) at a fix."""
    from filterpy.kalman import KalmanFilter

    kf = KalmanFilter(dim_x=len(f), dim_z=1)
    kf.P, kf.H, kf.R = p0.copy(), h_meas.copy(), np.array([[r_var]])
    out, last = [], 0.0
    for t in times:
        kf.F, kf.Q = _van_loan_doubled(f, w, t - last)
        kf.predict()
        last = t
        out.append((h @ kf.P @ h.T).item())
        if t in fix_times:
            kf.update(np.zeros((1, 1)))
            out.append((h @ kf.P @ h.T).item())
    return np.array(out)


@pytest.mark.parametrize("total_only", [False, True])
@pytest.mark.parametrize("noisy", [False, True])
def test_closed_loop_with_default_scales_is_filterpys_optimal_filter(total_only, noisy):
    # the truth is the design (optimal filter): the actual error is the filter's own P, h P hᵀ. closed_loop
    # without `scales` reads the truth's outputs as they are (r_t = r_d). Outputs every 300 s, fixes every
    # 1800 s: four-event runs between fixes (the batched path when total_only) and single fix events;
    # a random constant alone (noise-free truth) or with a white drift
    model = make(sources=SOURCES[:2] if noisy else SOURCES[:1])
    fix = parse_fix("nav_error 100 m every 30 min")
    times = 300.0 * np.arange(1, 13)
    setup = filter_setup(model, float(times[-1]), fixes=[fix])
    timeline = build_timeline(times, [fix])
    run = run_design(setup.design, timeline, [fix], setup.design_radii, batched=total_only)
    loop = closed_loop(setup.truth, setup.design, setup.t_map, run, timeline, [fix], total_only=total_only)
    f, w, h, p0 = oracle_system(build_plant(model), model.sources)
    r = model.earth.radius
    want = _filterpy_record_var(f, w, h, p0, times.tolist(), {1800.0, 3600.0}, h * r, 100.0**2)
    assert loop.total_var.shape == (len(want), 1)
    np.testing.assert_allclose(np.sqrt(loop.total_var[:, 0]), np.sqrt(want), rtol=1e-6)
    if not total_only:                 # and the rows add up to it
        np.testing.assert_allclose(sum(row.mean_square for row in loop.rows)[:, 0], want, rtol=1e-6)


def test_an_overflowing_closed_loop_is_a_numerical_error_that_names_the_propagation_and_time():
    # a truth that grows like e^{t} (F + I) beside a stable design: x and ẽ = x̂ - x overflow (e^{725} times
    # the 1e-7 rad of the source) before the run's end at 800 s; the check at the end names it
    model = make(sources=SOURCES[:1])
    fix = parse_fix("nav_error 100 m every 100 s")
    times = 10.0 * np.arange(1, 81)
    setup = filter_setup(model, float(times[-1]), fixes=[fix])
    truth = dataclasses.replace(setup.truth, f=setup.truth.f + np.eye(setup.truth.n))
    timeline = build_timeline(times, [fix])
    for total_only, what in ((True, "filter total"), (False, "noise-free sources")):
        run = run_design(setup.design, timeline, [fix], setup.design_radii, batched=total_only)
        with np.errstate(all="ignore"), pytest.raises(NumericalError) as err:
            closed_loop(truth, setup.design, setup.t_map, run, timeline, [fix], total_only=total_only)
        assert str(err.value) == f"{what}: the closed-loop covariance is not finite at 800 s"


def test_an_overflowing_design_covariance_names_the_first_time_it_is_detected():
    # one state u' = λ u, u(0) ~ N(0, 1 rad²): P(t) = e^{2λt} until the first fix (100 s), which overflows
    # (> 1.797e308) at t* = ln(DBL_MAX) / (2λ) = 70.98 s for λ = 5/s. Event by event the first record time
    # after t* is named (80 s); the batched run checks at the end of each run of equal steps, here the
    # nine quiet events 10 … 90 s before the fix: it names 90 s
    lam = 5.0
    src = Source("u", "float_torque", "random_constant", 1.0)
    system = FilterSystem(f=np.array([[lam]]), h=np.array([[1.0]]), states=("u",), outputs=("nav_error",),
                          sources=(src,), w=(np.zeros((1, 1)),), factor=(np.ones((1, 1)),), mean=(np.zeros(1),))
    fix = parse_fix("nav_error 1 arcsec every 100 s")
    times = 10.0 * np.arange(1, 101)
    timeline = build_timeline(times, [fix])
    assert timeline.quiet[0] == 9
    t_star = math.log(np.finfo(float).max) / (2 * lam)
    first = float(times[np.argmax(times > t_star)])
    assert (first, t_star) == (80.0, pytest.approx(70.98, abs=0.01))
    for batched, at in ((False, first), (True, 90.0)):
        with np.errstate(all="ignore"), pytest.raises(NumericalError) as err:
            run_design(system, timeline, [fix], {}, batched=batched)
        assert str(err.value) == f"design filter: the covariance is not finite at {at:g} s"


# ----------------------------------------------------------------------------- the batched runs

def _runs_by_scan(fixed, steps):
    """The maximal stretches of consecutive fix-free events with one positive step, of at least
    MIN_BATCH events: ``{first: length}`` (a plain scan, the docstring of quiet_runs)."""
    runs, k = {}, 0
    while k < len(steps):
        if fixed[k] or steps[k] <= 0:
            k += 1
            continue
        j = k + 1
        while j < len(steps) and not fixed[j] and steps[j] == steps[k]:
            j += 1
        if j - k >= MIN_BATCH:
            runs[k] = j - k
        k = j
    return runs


def _timeline(steps, fixed):
    t = np.cumsum(np.asarray(steps, dtype=float))
    events = tuple(Event(float(tk), (0,) if fx else (), not fx) for tk, fx in zip(t, fixed))
    return Timeline(events=events, times=t, phases=("",) * len(t))


def test_a_run_of_exactly_min_batch_quiet_steps_is_one_batch():
    # 1, 2, 3, 4 s: MIN_BATCH (4) equal steps; then a fix at 5 s, three steps (too few), a fix, five steps
    steps = [1.0] * 4 + [1.0] + [2.0] * 3 + [1.0] + [3.0] * 5
    fixed = [False] * 4 + [True] + [False] * 3 + [True] + [False] * 5
    assert MIN_BATCH == 4
    assert quiet_runs(_timeline(steps, fixed)) == {0: 4, 9: 5}


@settings(max_examples=examples(100), deadline=None)
@given(st.lists(st.tuples(st.sampled_from([0.5, 1.0, 2.0]), st.integers(0, 4).map(lambda k: k == 0)),
                max_size=40))
def test_quiet_runs_are_the_maximal_fix_free_stretches_of_one_step(pairs):
    # steps of 0.5, 1 or 2 s (exact sums: no rounding to snap), about one event in five a fix
    steps = [s for s, _ in pairs]
    fixed = [fx for _, fx in pairs]
    assert quiet_runs(_timeline(steps, fixed)) == _runs_by_scan(fixed, steps)


# ----------------------------------------------------------------------------- the classical gyrocompass loop

def test_classical_bias_responses_follow_the_config_given_not_the_models():
    # a random constant bias β ~ N(0, σ²) starts the loop at rest with no misalignment (c = 0, the filtered
    # rate errors s = e = ε, 5.41) and drives it through its input column: x(T) = e^{A_β T} x_0 with
    # A_β = [[A, b_β], [0, 0]] (scipy's expm, not the code's propagation); its SD at the end is σ |x(T)|.
    # The model's own [alignment] has S_z = 30, tau = 1500 s; the config passed overrides it everywhere
    model = three_axis_model(coupling=30.0, tau=1500.0, duration=600.0)
    cfg = AlignmentConfig(duration=900.0, gyrocompass_coupling=60.0, damping_time_constant=2000.0,
                          couplings="exact")
    res = classical_loop(model, cfg, times=[0.0, cfg.duration])
    assert res.stable
    e = model.earth
    a, b = loop_matrices(latitude=e.latitude, rotation_rate=e.rotation_rate, gravity=e.gravity, radius=e.radius,
                         coupling=60.0, tau=2000.0, couplings="exact")
    by_name = {r.name: r for r in res.responses}
    biases = alignment_sources(model).biases
    assert len(biases) == 5
    for bias in biases:
        col = b[:, :3] @ np.array(bias.vector) if bias.is_drift else b[:, LOOP_INPUTS.index(bias.channel)]
        aug = np.zeros((6, 6))
        aug[:5, :5], aug[:5, 5] = a, col
        x0 = np.zeros(6)
        x0[5] = 1.0
        if bias.is_drift:
            x0[1], x0[3] = bias.vector[0], bias.vector[1]      # s_x = ε_x, s_y = ε_y at rest
        want = bias.sd * np.abs((scipy.linalg.expm(aug * cfg.duration) @ x0)[[0, 2, 4]])
        np.testing.assert_allclose(by_name[bias.name].sd_at_duration_rad, want, rtol=1e-6,
                                   atol=1e-9 * np.max(want))


def test_white_noise_has_no_steady_misalignment_and_the_steady_sd_is_the_rss_of_the_responses():
    # a zero-mean white noise leaves no constant error of its own at rest: its row's steady state is 0, and
    # the bias-limited SD is the root sum of squares of every row's steady state (each bias at 1 SD)
    res = classical_loop(three_axis_model(duration=120.0), times=[0.0, 120.0])
    white = [r for r in res.responses if r.name.startswith("white ")]
    assert [r.name for r in white] == ["white drift noise"]
    for r in white:
        assert r.steady_rad == (0.0, 0.0, 0.0)
        assert r.sd_at_duration_rad[2] > 0.0
    rss = np.sqrt(np.sum([np.square(r.steady_rad) for r in res.responses], axis=0))
    np.testing.assert_allclose(res.steady_sd_rad, rss, rtol=1e-12)


# ----------------------------------------------------------------------------- the Kalman fine alignment

@pytest.mark.parametrize("which, label", [("p0", "initial covariance"), ("qd", "process noise"),
                                          ("r", "pick-off noise")])
def test_simulated_alignment_refuses_an_indefinite_matrix_and_names_it(which, label):
    # the last variance made minus the largest: no draw can have that covariance; the error says which of
    # the simulation's three matrices it is
    fm = filter_model(three_axis_model(white=True))
    good = getattr(fm, which)
    bad = good.copy()
    bad[-1, -1] -= 2.0 * np.max(np.diag(good))
    assert np.min(np.linalg.eigvalsh(bad)) < 0
    with pytest.raises(NumericalError, match=f"^alignment {label}: not positive semi-definite"):
        simulate(dataclasses.replace(fm, **{which: bad}), 3, np.random.default_rng(1))


# ----------------------------------------------------------------------------- the filter's Monte Carlo

@pytest.mark.parametrize("omit", [(), ("gyro unbalance",)])
def test_filter_monte_carlo_work_is_runs_times_events_times_both_models_states(monkeypatch, omit):
    # the guard's measure (the message's 'run-event-states'): runs x events x (truth states + design states);
    # a limit of exactly that passes, one less is refused with the count found (the limit patched down from
    # 2e9 so that the refused run would be small)
    model = make(sources=SOURCES)
    fix = parse_fix("nav_error 100 m every 30 min")
    times = [1800.0, 3600.0]
    runs = 3
    setup = filter_setup(model, times[-1], fixes=[fix], omit=omit)
    events = len(build_timeline(times, [fix]).events)
    assert setup.design.n == setup.truth.n - len(omit)
    work = runs * events * (setup.truth.n + setup.design.n)
    monkeypatch.setattr(montecarlo, "MAX_WORK", work - 1)
    with pytest.raises(InputError, match=f"found {work:.3g};") as err:
        simulate_filter(model, times, runs=runs, seed=1, fixes=[fix], omit=omit)
    assert err.value.field == "runs"
    monkeypatch.setattr(montecarlo, "MAX_WORK", work)
    assert simulate_filter(model, times, runs=runs, seed=1, fixes=[fix], omit=omit).total is not None


# ----------------------------------------------------------------------------- expm's choice of degree

def test_expm_squares_a_badly_scaled_matrix_just_above_theta_9_after_balancing():
    # entries from 0.025 to 14 000, d6 = ||A⁶||^(1/6) = 2.32 just above θ₉ = 2.098 (d8 = 1.52 below it): the
    # degree-9 approximant unbalanced is 4e-14 off e^A (scipy's expm, which does that, 3e-14); balanced and
    # squared, expm's is 2e-17 off. The oracle is e^A to 40 digits (mpmath)
    a = np.array([[-0.025, 0.195, -591.0], [0.0, 0.42, -14122.0], [0.0, 0.0, -0.278]])
    d6, d8 = (np.abs(np.linalg.matrix_power(a, k)).sum(axis=0).max() ** (1 / k) for k in (6, 8))
    assert 2.098 < d6 < 2.098 ** (7 / 6) and d8 < 2.098
    with mpmath.workdps(40):
        exact = np.array(mpmath.expm(mpmath.matrix(a.tolist())).tolist(), dtype=float)
    assert np.max(np.abs(expm(a) - exact)) < 1e-15 * np.max(np.abs(exact))
