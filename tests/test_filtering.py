"""The filter's covariance analysis against independent recursions, Monte Carlo and closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.stats
from hypothesis import given, settings, strategies as st

from errbudget import units
from errbudget.engine.budget import run_budget
from errbudget.model.fixes import parse_fix
from errbudget.filtering.run import run_filter
from errbudget.model.modelfile import resolve
from errbudget.plant.mechanisation import build_plant
from filter_oracle import FIX, SOURCES, augmented, discretise, oracle_system, riccati
from hypothesis_profiles import examples
from modelhelpers import make

DEG_H = units.factor("deg/h", "rad/s")

DT, COUNT = 1800.0, 8


def _fix_records(result):
    """Indices of the before/after records (the fixes are every DT from DT)."""
    before = [i for i, p in enumerate(result.phases) if p == "before"]
    after = [i for i, p in enumerate(result.phases) if p == "after"]
    return before, after


def _run(model, **kw):
    return run_filter(model, DT * np.arange(1, COUNT + 1), fixes=[parse_fix(FIX)], **kw)


def test_optimal_equals_an_independent_riccati_recursion():
    # random constant + white drift, position fixes: P- = Phi P+ Phi' + Qd, P+ = (I - K H) P-
    model = make(sources=SOURCES[:2])
    result = _run(model)
    plant = build_plant(model)
    f, w, h, p0 = oracle_system(plant, model.sources)
    r = model.earth.radius
    pb, pa, _ = riccati(f, w, h * r, np.array([[100.0**2]]), p0, DT, COUNT)
    before, after = _fix_records(result)
    want_b = np.sqrt([(h @ p @ h.T).item() for p in pb])
    want_a = np.sqrt([(h @ p @ h.T).item() for p in pa])
    for got in (result.total_rms[:, 0], result.believed_rms[:, 0]):
        np.testing.assert_allclose(got[before], want_b, rtol=1e-6)
        np.testing.assert_allclose(got[after], want_a, rtol=1e-6)
    # the sawtooth: every fix lowers the error, and it regrows before the next
    assert np.all(result.total_rms[after, 0] < result.total_rms[before, 0])
    assert np.all(result.total_rms[before[1:], 0] > result.total_rms[after[:-1], 0])


def test_suboptimal_actual_is_the_rss_of_its_rows_an_independent_recursion_and_above_the_belief():
    model = make(sources=SOURCES)
    result = _run(model, omit=["gyro unbalance"])
    total = result.total_rms
    rss = np.sqrt(sum(c.rms**2 for c in result.contributions))
    np.testing.assert_allclose(rss, total, rtol=1e-9)
    assert [c.name for c in result.contributions] == [s.name for s in model.sources] + ["fix noise (nav_error)"]
    plant = build_plant(model)
    truth = oracle_system(plant, model.sources)
    design = oracle_system(plant, [s for s in model.sources if s.name != "gyro unbalance"])
    r = model.earth.radius
    before, after, bel_b, bel_a, _ = augmented(truth, design, truth[2] * r, design[2] * r,
                                               np.array([[100.0**2]]), DT, COUNT)
    ib, ia = _fix_records(result)
    np.testing.assert_allclose(total[ib, 0], np.sqrt([x.item() for x in before]), rtol=1e-6)
    np.testing.assert_allclose(total[ia, 0], np.sqrt([x.item() for x in after]), rtol=1e-6)
    np.testing.assert_allclose(result.believed_rms[ib, 0], np.sqrt([x.item() for x in bel_b]), rtol=1e-6)
    np.testing.assert_allclose(result.believed_rms[ia, 0], np.sqrt([x.item() for x in bel_a]), rtol=1e-6)
    assert np.all(total[ib + ia, 0] > 1.2 * result.believed_rms[ib + ia, 0])


def test_optimal_actual_equals_believed_and_superposition_holds():
    model = make(sources=SOURCES)
    result = _run(model)
    np.testing.assert_allclose(result.total_rms, result.believed_rms, rtol=1e-9)
    # linear: scaling one source by 3 scales its row by 3 and leaves the gains (design) as they are
    scaled = model.with_sources([s.scaled(3.0) if s.name == "gyro unbalance" else s for s in model.sources])
    again = run_filter(scaled, DT * np.arange(1, COUNT + 1), fixes=[parse_fix(FIX)], design=model)
    np.testing.assert_allclose(again.contribution("gyro unbalance").rms,
                               3.0 * result.contribution("gyro unbalance").rms, rtol=1e-9)
    np.testing.assert_allclose(again.contribution("resolver error").rms, result.contribution("resolver error").rms,
                               rtol=1e-9)


@pytest.mark.parametrize("name", ["type1-paper", "type2-paper", "type1-3axis", "type2-3axis"])
def test_without_fixes_the_filter_budget_is_the_free_inertial_budget(name):
    model = resolve(name)
    times = [600.0, 3600.0, 14400.0]
    result = run_filter(model, times, fixes=[])
    budget = run_budget(model, times)
    for a, b in zip(result.contributions, budget.contributions):
        assert a.name == b.name
        np.testing.assert_allclose(a.rms, b.rms, rtol=1e-9, atol=1e-18)
    np.testing.assert_allclose(result.total_rms, budget.total_rms, rtol=1e-9)


def test_design_file_without_a_source_equals_omitting_it():
    model = make(sources=SOURCES)
    design = make(sources=SOURCES[1:])
    a = _run(model, omit=["gyro unbalance"])
    b = _run(model, design=design)
    np.testing.assert_allclose(b.total_rms, a.total_rms, rtol=1e-9)
    np.testing.assert_allclose(b.believed_rms, a.believed_rms, rtol=1e-9)
    assert b.design_model == "test.toml" and not b.optimal


def test_design_with_other_parameters_uses_the_independent_recursion():
    # the design believes a 10x smaller random drift and a mistuned plant: no state matches exactly
    model = make(sources=SOURCES[:2])
    design = make(sources=[SOURCES[0], {**SOURCES[1], "value": "0.0001 deg/sqrt(h)"}], tuning={"mistuning": 1e-3})
    result = _run(model, design=design)
    truth = oracle_system(build_plant(model), model.sources)
    des = oracle_system(build_plant(design), design.sources)
    r = model.earth.radius
    before, after, *_ = augmented(truth, des, truth[2] * r, des[2] * r, np.array([[100.0**2]]), DT, COUNT)
    ib, ia = _fix_records(result)
    np.testing.assert_allclose(result.total_rms[ib, 0], np.sqrt([x.item() for x in before]), rtol=1e-6)
    np.testing.assert_allclose(result.total_rms[ia, 0], np.sqrt([x.item() for x in after]), rtol=1e-6)


@pytest.mark.parametrize("omit", [[], ["gyro unbalance"]], ids=["optimal", "suboptimal"])
def test_monte_carlo_with_filterpy_gains_falls_in_the_chi2_band(omit):
    """2000 truth trajectories and measurements, the filter's estimate by filterpy's gains (batched)."""
    from filterpy.kalman import KalmanFilter

    model = make(sources=SOURCES)
    result = _run(model, omit=omit)
    plant = build_plant(model)
    ft, wt, ht, p0t = oracle_system(plant, model.sources)
    fd, wd, hd, p0d = oracle_system(plant, [s for s in model.sources if s.name not in omit])
    phit, qdt = discretise(ft, wt, DT)
    phid, qdd = discretise(fd, wd, DT)
    r = model.earth.radius
    kf = KalmanFilter(dim_x=len(fd), dim_z=1)           # the design filter: its gains drive every run
    kf.P, kf.F, kf.Q, kf.H, kf.R = p0d.copy(), phid, qdd, hd * r, np.array([[100.0**2]])
    runs = 2000
    rng = np.random.default_rng(np.random.SeedSequence(20261216))

    def factor(m):
        vals, vecs = np.linalg.eigh(0.5 * (m + m.T))
        return vecs * np.sqrt(np.clip(vals, 0.0, None))

    x = factor(p0t) @ rng.standard_normal((len(ft), runs))
    xh = np.zeros((len(fd), runs))
    lq = factor(qdt)
    errors = []
    for _ in range(COUNT):
        x = phit @ x + lq @ rng.standard_normal((len(ft), runs))
        kf.predict()
        xh = phid @ xh
        errors.append((ht @ x - hd @ xh)[0])
        z = r * (ht @ x)[0] + 100.0 * rng.standard_normal(runs)
        kf.update(np.zeros(1))
        xh = xh + kf.K @ (z - r * (hd @ xh)[0])[None, :]
        errors.append((ht @ x - hd @ xh)[0])
    ms = np.mean(np.square(errors), axis=1)
    ib, ia = _fix_records(result)
    predicted = np.empty(2 * COUNT)
    predicted[0::2] = result.total_rms[ib, 0] ** 2
    predicted[1::2] = result.total_rms[ia, 0] ** 2
    # N ms / sigma^2 ~ chi2(N) (zero-mean Gaussian errors); two-sided 1e-3, Bonferroni over the records
    alpha = 1e-3 / predicted.size
    lo, hi = scipy.stats.chi2.ppf([alpha / 2, 1 - alpha / 2], runs) / runs
    ratio = ms / predicted
    assert np.all((ratio > lo) & (ratio < hi)), ratio


def test_three_axis_position_fixes_make_the_azimuth_observable_down_to_the_gyrocompass_limit():
    """North/east fixes observe the east level rate Omega cos L psi - eps_E; with an unknown initial
    velocity (which hides the Schuler transient) psi and the east drift eps_E are not separable, so the
    azimuth's posterior SD is that of psi given Omega cos L psi - eps_E:
    sigma_c sigma_psi / sqrt(sigma_psi^2 + sigma_c^2), sigma_c = sigma_eps_E / (Omega cos L) -> sigma_c."""
    sources = [{"name": "azimuth", "acts_on": "initial_tilt", "axis": "z", "kind": "random_constant",
                "value": "1 deg"},
               {"name": "east bias", "acts_on": "float_torque", "axis": "y", "kind": "random_constant",
                "value": "0.01 deg/h"},
               {"name": "north bias", "acts_on": "float_torque", "axis": "x", "kind": "random_constant",
                "value": "0.01 deg/h"}]
    sources += [{"name": f"tilt {a}", "acts_on": "initial_tilt", "axis": a, "kind": "random_constant",
                 "value": "1 deg"} for a in ("x", "y")]
    model = make("type2-3axis", sources, earth={"latitude": "45 deg"})
    r = model.earth.radius
    times = 3600.0 * np.array([0.5, 1.0, 2.0, 3.0, 4.0])
    velocity = {"s_x": 10.0 / r, "s_y": 10.0 / r}          # 10 m/s initial velocity error, rad/s
    fixed = run_filter(model, times, fixes=[parse_fix("north,east 10 m every 2 min")], initial_sd=velocity)
    free = run_filter(model, times, fixes=[], initial_sd=velocity)
    az = fixed.output_index("azimuth")
    sigma_psi = units.factor("deg", "rad")
    sigma_c = 0.01 * DEG_H / (model.earth.rotation_rate * math.cos(model.earth.latitude))
    limit = sigma_c * sigma_psi / math.hypot(sigma_psi, sigma_c)
    plain = [i for i, p in enumerate(fixed.phases) if p == "after" and fixed.times[i] >= 7200.0]
    np.testing.assert_allclose(fixed.total_rms[plain, az], limit, rtol=2e-3)
    assert np.all(free.total_rms[:, az] > 0.9 * sigma_psi)          # free inertial: the azimuth stays unknown
    # the limit is set by the east drift: without it the azimuth is found far below sigma_c
    no_east = model.with_sources([s for s in model.sources if s.name != "east bias"])
    better = run_filter(no_east, times, fixes=[parse_fix("north,east 10 m every 2 min")], initial_sd=velocity)
    assert np.all(better.total_rms[plain, az] < 0.2 * sigma_c)


def test_records_hold_each_fix_before_and_after():
    model = make(sources=SOURCES[:2])
    result = run_filter(model, [600.0, 1800.0, 4000.0], fixes=[parse_fix("nav_error 100 m every 30 min")])
    assert result.times.tolist() == [600.0, 1800.0, 1800.0, 3600.0, 3600.0, 4000.0]
    assert result.phases == ("", "before", "after", "before", "after", "")


def test_model_fixes_are_the_default():
    model = make(sources=SOURCES[:2])
    from dataclasses import replace

    with_fixes = replace(model, extra={**model.extra, "fixes": (parse_fix(FIX),)})
    a = run_filter(with_fixes, [3600.0])
    b = run_filter(model, [3600.0], fixes=[parse_fix(FIX)])
    np.testing.assert_array_equal(a.total_rms, b.total_rms)


def test_longest_fix_interval_brackets_the_limit():
    from dataclasses import replace

    from errbudget.filtering.interval import longest_interval, peak_error

    model = make(sources=SOURCES[:2])
    fix = parse_fix("nav_error 100 m every 1 h")
    limit = 300.0 / model.earth.radius
    until = 2 * 3600.0
    best = longest_interval(model, fix, limit, outputs=["nav_error"], until=until, lo=600.0, tol=0.02)
    assert 600.0 < best < until

    def peak(interval):
        return peak_error(model, replace(fix, interval=interval, start=interval), ["nav_error"], until=until)

    assert peak(best) <= limit < peak(best * 1.05)


@settings(max_examples=examples(6))
@given(sd=st.floats(1.0, 1e4), interval=st.floats(120.0, 7200.0), start=st.floats(0.0, 3600.0),
       scale=st.floats(0.1, 10.0))
def test_property_rows_add_up_and_the_optimal_filter_knows_its_error(sd, interval, start, scale):
    model = make(sources=SOURCES)
    fix = parse_fix(f"nav_error {sd!r} m every {interval!r} s from {start!r} s")
    times = [1800.0, 5400.0, 10800.0]
    result = run_filter(model, times, fixes=[fix])
    rss = np.sqrt(sum(c.rms**2 for c in result.contributions))
    np.testing.assert_allclose(rss, result.total_rms, rtol=1e-9)
    np.testing.assert_allclose(result.total_rms, result.believed_rms, rtol=1e-7)
    # scaling every source and the fix noise by s scales the optimal error by s (the gains do not change)
    scaled = model.with_sources([s.scaled(scale) for s in model.sources])
    big = run_filter(scaled, times, fixes=[parse_fix(f"nav_error {sd * scale!r} m every {interval!r} s from "
                                                     f"{start!r} s")])
    np.testing.assert_allclose(big.total_rms, scale * result.total_rms, rtol=1e-7)


def test_a_design_with_another_earth_radius_reads_the_fix_in_its_own_metres():
    # the fix measures r_t eps + v metres; the design filter models r_d eps_d: the oracle works in metres
    model = make(sources=SOURCES[:2])
    design = make(sources=SOURCES[:2], earth={"radius": "6.378e6 m"})
    result = _run(model, design=design)
    truth = oracle_system(build_plant(model), model.sources)
    des = oracle_system(build_plant(design), design.sources)
    before, after, bel_b, _, _ = augmented(truth, des, truth[2] * model.earth.radius, des[2] * design.earth.radius,
                                           np.array([[100.0**2]]), DT, COUNT)
    ib, ia = _fix_records(result)
    np.testing.assert_allclose(result.total_rms[ib, 0], np.sqrt([x.item() for x in before]), rtol=1e-6)
    np.testing.assert_allclose(result.total_rms[ia, 0], np.sqrt([x.item() for x in after]), rtol=1e-6)
    np.testing.assert_allclose(result.believed_rms[ib, 0], np.sqrt([x.item() for x in bel_b]), rtol=1e-6)


def _wgs84_radii(latitude):
    """R_M and R_N of the WGS84 ellipsoid at ``latitude`` (rad), from its defining constants."""
    a, f = 6378137.0, 1 / 298.257223563
    e2 = f * (2 - f)
    w = 1 - e2 * math.sin(latitude) ** 2
    return a * (1 - e2) / w**1.5, a / math.sqrt(w)


def test_metres_on_a_wgs84_earth_are_the_budgets():
    """North metres are R_M radians and east R_N (as in the budget), for the fixes' noise, the tables and the
    initial velocity: a fix of 100 m is the fix of 100/R_M rad north, 100/R_N rad east; before the first
    fix the filter's error in metres is the budget's."""
    from errbudget.filtering.system import initial_velocity_sd
    from errbudget.render.filter import filter_columns

    model = resolve("type1-3axis-wgs84")
    r_m, r_n = _wgs84_radii(model.earth.latitude)
    assert r_m != pytest.approx(model.earth.radius, rel=1e-4) and r_n != pytest.approx(r_m, rel=1e-4)
    times = [1800.0, 3600.0, 5400.0]
    metres = run_filter(model, times, fixes=[parse_fix("north 100 m every 1 h"), parse_fix("east 70 m every 1 h")])
    angles = run_filter(model, times, fixes=[parse_fix(f"north {100 / r_m!r} rad every 1 h"),
                                             parse_fix(f"east {70 / r_n!r} rad every 1 h")])
    np.testing.assert_allclose(metres.total_rms, angles.total_rms, rtol=1e-12, atol=0)
    np.testing.assert_allclose(metres.believed_rms, angles.believed_rms, rtol=1e-12, atol=0)
    cols = dict(filter_columns(metres))
    budget = run_budget(model, [1800.0])
    for k, output in enumerate(budget.outputs):
        rows = [i for i, (o, s, t) in enumerate(zip(cols["output"], cols["source"], cols["time [s]"]))
                if o == output and s == "total (actual)" and t == 1800.0]
        radius = {"north": r_m, "east": r_n}.get(output)
        if radius is None:
            assert math.isnan(cols["position [m]"][rows[0]])
        else:
            assert cols["position [m]"][rows[0]] == pytest.approx(budget.total_rms[0, k] * radius, rel=1e-12)
    assert initial_velocity_sd(model, 2.0) == pytest.approx({"s_x": 2.0 / r_n, "s_y": 2.0 / r_m}, rel=1e-13)


def test_filter_memory_is_linear_in_the_sources_and_bounded():
    """Memory of the filter's budget: per source and output time, its output rows (about 320 bytes with
    three outputs, docs/kalman.md), the working covariance columns QR-compressed to the state dimension
    (a day of 1000 sources took 3.6 GiB when every source's columns were kept). Measured with tracemalloc
    after a warm-up run (discretisation caches, imports): peak(400 sources) within 4.5 x peak(100) and
    under 1 KiB a source and a time."""
    import tracemalloc
    from dataclasses import replace

    from errbudget.filtering.run import run_filter
    from errbudget.model.fixes import parse_fix

    m = resolve("type2-3axis")
    base = next(s for s in m.sources if s.kind == "white")
    times = np.arange(1, 13) * 900.0
    fixes = [parse_fix("north,east 100 m every 1 h")]

    def peak(n: int) -> int:
        model = m.with_sources([replace(base, name=f"w{i}", value=base.value * (1 + i / n)) for i in range(n)])
        tracemalloc.start()
        try:
            run_filter(model, times, fixes=fixes)
            return tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()

    peak(10)                                   # warm-up: caches and lazy imports are not the sources' memory
    small, large = peak(100), peak(400)
    assert large < 4.5 * small
    assert large / (400 * times.size) < 1024


def test_longest_interval_counts_the_other_fix_series_and_refuses_an_unreachable_limit():
    # pinned by mutation testing (docs/testing.md). Another fix series every 20 min keeps the error low:
    # with it, no fix of the searched series is needed before `until` (checked here with peak_error),
    # though without it the limit is exceeded.
    from dataclasses import replace

    from errbudget.errors import InputError
    from errbudget.filtering.interval import longest_interval, peak_error

    model = make(sources=SOURCES[:2])
    fix = parse_fix("nav_error 100 m every 1 h")
    other = parse_fix("nav_error 50 m every 20 min")
    until = 2 * 3600.0
    at_until = replace(fix, interval=until, start=until)
    with_other = peak_error(model, at_until, ["nav_error"], until=until, fixes=[other])
    alone = peak_error(model, at_until, ["nav_error"], until=until)
    limit = 0.5 * (with_other + alone)
    assert with_other < limit < alone
    assert longest_interval(model, fix, limit, outputs=["nav_error"], until=until, lo=600.0, tol=0.05,
                            fixes=[other]) == until
    # a limit below what fixes every `lo` s give is refused, naming the limit
    with pytest.raises(InputError) as exc:
        longest_interval(model, fix, 1e-3 * with_other, outputs=["nav_error"], until=until, lo=600.0, tol=0.5)
    assert exc.value.field == "limit"


def test_fix_rows_and_a_bad_initial_state_are_named():
    # pinned by mutation testing (docs/testing.md): a fix series' row is kind "fix_noise" (run_filter's
    # docstring); an initial SD on a state the sources do not reach is refused naming initial_sd
    from errbudget.errors import InputError

    model = make(sources=SOURCES[:2])
    result = run_filter(model, [1800.0, 3600.0], fixes=[parse_fix(FIX)])
    fix_rows = [c for c in result.contributions if c.acts_on == "fix"]
    assert len(fix_rows) == 1 and fix_rows[0].kind == "fix_noise"
    with pytest.raises(InputError) as exc:
        run_filter(model, [1800.0], fixes=[parse_fix(FIX)], initial_sd={"no such state": 1e-6})
    assert exc.value.field == "initial_sd"
