"""Sweeps and metrics: parsing, the grid, peaks against closed forms, serial = parallel.

Oracles: the closed form of the mistuned velocity-step peak (Table 4.21); grid independence of the
refined peak (5 s and 7 s first-pass grids agree); identity of the serial and the parallel sweep.
"""

import math

import pytest

from errbudget.errors import InputError
from errbudget.design.metrics import evaluate, parse_metric, peak
from errbudget.model.modelfile import resolve
from errbudget.render.tables import render_sweep
from errbudget.engine.execution import plan
from errbudget.design.sweep import grid, parse_vary, run_sweep


@pytest.fixture(scope="module")
def type1():
    return resolve("type1-paper")


@pytest.fixture
def step_model(make_model):
    # eps(t) = delta K v0 / (r (m r h - delta K) w) sin(w t): peak delta K v0 / (r sqrt(m g h (m r h - delta K)))
    return make_model(earth={"gravity": "10 m/s^2"}, tuning={"mistuning": 1e-3},
                      sources=[{"name": "velocity step", "acts_on": "velocity_step", "kind": "deterministic",
                                "value": "400 m/s"}])


def _exact(delta, v0, g=10.0, mh=0.2, jp=1e-2, r=6.4e6):
    k = mh * r - jp
    return delta * k * v0 / (r * math.sqrt(mh * g * (mh * r - delta * k)))


def test_parse_metric():
    m = parse_metric("peak nav_error over 0..2 h")
    assert (m.output, m.kind, m.start, m.stop, m.name) == ("nav_error", "peak", 0.0, 7200.0, "peak_nav_error")
    m = parse_metric("peak north over 10 min..4 h")
    assert (m.start, m.stop) == (600.0, 14400.0)
    m = parse_metric("nav_error @ 30 min")
    assert (m.kind, m.start, m.name) == ("at", 1800.0, "nav_error_at_30_min")


@pytest.mark.parametrize("text, message", [
    ("nav_error", "expected 'OUTPUT @ TIME'"),
    ("peak nav_error over 2 h..1 h", "expected a window"),
    ("nav_error @ 1 kg", "expected 's'"),
])
def test_parse_metric_errors(text, message):
    with pytest.raises(InputError, match=message):
        parse_metric(text)


def test_parse_vary(type1):
    v = parse_vary(type1, "sources.velocity step.value=20 m/s, 400 m/s")
    assert v.values == (20.0, 400.0) and v.column == "sources_velocity_step_value [m/s]"
    v = parse_vary(type1, "tuning.mistuning=1e-2,1e-3")
    assert v.values == (1e-2, 1e-3) and v.column == "tuning_mistuning [1]"
    v = parse_vary(type1, "sources.gyro unbalance.value=0.01 deg/h")
    assert v.key.unit == "deg/h" and v.values[0] == pytest.approx(0.01 * math.pi / 180 / 3600, rel=1e-12, abs=0)


@pytest.mark.parametrize("text, message", [
    ("tuning.mistuning", "expected KEY=V1,V2"),
    ("tuning.lag=8", "expected 's'"),
    ("tuning.nothing=1", "unknown parameter"),
    ("sources.nobody.value=1 m/s", "no source 'nobody'"),
    ("pendulum.mass=1 kg", "vary those"),
    ("gyro.coupling=i", "not a numeric parameter"),
    ("tuning.mistuning=", "at least one value"),
])
def test_parse_vary_errors(type1, text, message):
    with pytest.raises(InputError, match=message):
        parse_vary(type1, text)


def test_grid_order(type1):
    a = parse_vary(type1, "tuning.mistuning=0.1,0.2")   # |mistuning| < 1, as in a model file
    b = parse_vary(type1, "tuning.lag=1 s,2 s,3 s")
    assert grid([a, b]) == [(0.1, 1), (0.1, 2), (0.1, 3), (0.2, 1), (0.2, 2), (0.2, 3)]


def test_peak_closed_form_and_grid_independence(step_model):
    p5 = peak(step_model, "nav_error", 0.0, 7200.0, step=5.0)
    p7 = peak(step_model, "nav_error", 0.0, 7200.0, step=7.0)
    assert p5.value == pytest.approx(_exact(1e-3, 400.0), rel=1e-9, abs=0)
    assert p7.value == pytest.approx(p5.value, rel=1e-10, abs=0)
    assert p5.time == pytest.approx(p7.time, abs=1e-2)
    at = evaluate(step_model, parse_metric("nav_error @ 1 h"))
    assert at.time == 3600.0 and 0 < at.value < p5.value


def test_sweep_reproduces_table_4_21(step_model):
    result = run_sweep(step_model, ["tuning.mistuning=1e-2,1e-4", "sources.velocity step.value=20 m/s,400 m/s"],
                       ["peak nav_error over 0..2 h"], workers=1)
    frame = result.frame()
    assert list(frame.columns[:2]) == ["tuning_mistuning [1]", "sources_velocity_step_value [m/s]"]
    for _, row in frame.iterrows():
        assert row["peak_nav_error [rad]"] == pytest.approx(
            _exact(row["tuning_mistuning [1]"], row["sources_velocity_step_value [m/s]"]), rel=1e-9)
        assert row["peak_nav_error_position [m]"] == pytest.approx(row["peak_nav_error [rad]"] * 6.4e6, rel=1e-15, abs=0)


def test_default_plan():
    # small jobs in this process, large ones on a local cluster of the machine's cores, a scheduler wins
    assert plan(seconds=1.0, scheduler="").mode == "serial"
    big = plan(seconds=1e4, scheduler="")
    assert big.mode in ("local", "serial") and (big.mode == "serial") == (big.workers == 1)
    assert plan(seconds=1e4, scheduler="", workers=1).mode == "serial"
    assert plan(seconds=0.0, scheduler="", workers=2) == plan(workers=2, scheduler="")
    assert plan(scheduler="tcp://127.0.0.1:1").address == "tcp://127.0.0.1:1"


@pytest.fixture(scope="module")
def plant_grid(type1):
    """The 576 plant points (24 mistunings x 24 lags) of a 24-h peak that the two plan tests judge, prepared
    once (a frozen job: planning reads it, a measured plan only times two of its points; about 0.7 s of CPU
    to prepare, every point's model checked)."""
    from errbudget.design.sweep import prepare

    values = ",".join(f"{1e-4 * (k + 1):g}" for k in range(24))
    lags = ",".join(f"{k / 10:g} s" for k in range(24))
    return prepare(type1, [f"tuning.mistuning={values}", f"tuning.lag={lags}"], ["peak nav_error over 0..24 h"])


def test_plan_follows_the_estimated_seconds(type1, plant_grid, monkeypatch):
    """A two-point 24-h peak sweep takes some 30 ms in one process on the fast path; a cluster costs about
    3 s to start, so it runs here. 576 plant points of a 24-h peak (estimated at 15 s) go to one."""
    from errbudget.design import cost
    from errbudget.engine import execution
    from errbudget.design.sweep import chunk_bounds, plan_for, prepare

    monkeypatch.setattr(execution, "machine_cores", lambda: 2)
    day = prepare(type1, ["tuning.mistuning=1e-3,2e-3"], ["peak nav_error over 0..24 h"])
    assert 0.02 < cost.sweep_seconds(day) < 0.2 and plan_for(day, scheduler="").mode == "serial"
    grid = plant_grid
    assert cost.sweep_seconds(grid) > execution.LOCAL_CLUSTER_MIN_SECONDS
    assert plan_for(grid, scheduler="") == execution.Plan("local", 2)
    # magnitudes only: the scalings of one plant point stay cheap however many there are
    steps = ",".join(f"{k + 1} m/s" for k in range(1000))
    scaled = prepare(type1, ["tuning.mistuning=1e-3", f"sources.velocity step.value={steps}"],
                     ["peak nav_error over 0..2 h"])
    assert cost.sweep_seconds(scaled) < execution.LOCAL_CLUSTER_MIN_SECONDS
    # one point, however long (its estimate made 1000 s here), is one piece: a cluster could only add its
    # start-up
    from errbudget.design import sweep as sweep_module

    monkeypatch.setattr(sweep_module, "sweep_seconds", lambda job: 1e3)
    long = prepare(type1, ["tuning.mistuning=1e-3"], ["peak nav_error over 0..1000 h"])
    assert plan_for(long, scheduler="").mode == "serial"
    # asked for workers, it still starts no more than the job has pieces (a second worker of a one-piece
    # job would only idle): one piece runs here, two pieces on two workers
    assert plan_for(long, scheduler="", workers=2) == execution.Plan("serial")
    two = prepare(type1, ["tuning.mistuning=1e-3,2e-3"], ["peak nav_error over 0..1000 h"])
    assert len(chunk_bounds(two.size)) >= 2
    assert plan_for(two, scheduler="", workers=8) == execution.Plan("local", len(chunk_bounds(two.size)))


def test_measured_plan_runs_a_cheap_study_here(plant_grid, monkeypatch):
    """The estimate says a cluster; one point timed (a clock that says 1 ms) says 0.6 s in all: it runs here,
    with the one line that says why. A clock that says 1 s a point (some 580 s) keeps the cluster."""
    from errbudget.design import sweep as sweep_module
    from errbudget.engine import execution

    monkeypatch.setattr(execution, "machine_cores", lambda: 2)
    grid = plant_grid
    assert sweep_module.plan_for(grid, scheduler="").mode == "local"

    def clock(step):
        ticks = iter([0.0, step])
        return lambda: next(ticks)

    chosen, reason = sweep_module.measured_plan(grid, scheduler="", clock=clock(1e-3))
    assert chosen.mode == "serial"
    assert reason.startswith("one grid point took 1 ms here: about 0.") and "so in this process" in reason
    chosen, reason = sweep_module.measured_plan(grid, scheduler="", clock=clock(1.0))
    assert chosen == execution.Plan("local", 2) and "on a local cluster of 2 workers" in reason
    # asked for workers, or a scheduler named: no measurement, no line
    assert sweep_module.measured_plan(grid, scheduler="", workers=2) == (execution.Plan("local", 2), None)


def test_scheduler_from_the_environment(monkeypatch):
    monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", "tcp://10.0.0.5:8786")
    assert plan(seconds=0.0).address == "tcp://10.0.0.5:8786"
    assert plan(seconds=0.0, scheduler="tcp://127.0.0.1:9").address == "tcp://127.0.0.1:9"


def test_sweep_errors(type1):
    with pytest.raises(InputError, match="unknown output 'north'"):
        run_sweep(type1, ["tuning.mistuning=1e-3"], ["north @ 1 h"])
    with pytest.raises(InputError, match="varied once"):
        run_sweep(type1, ["tuning.mistuning=1e-3", "tuning.mistuning=1e-2"], ["nav_error @ 1 h"])
    # mistuning 1 and 2 are refused as they are in a model file (|delta| < 1), before any work
    for value in ("1", "2"):
        with pytest.raises(InputError, match=r"^tuning.mistuning: expected -1 < value < 1, found '%s'$" % value):
            run_sweep(type1, [f"tuning.mistuning={value}"], ["nav_error @ 1 h"])


def test_render(step_model):
    result = run_sweep(step_model, ["tuning.mistuning=1e-3"], ["nav_error @ 1 h"], workers=1)
    md = render_sweep(result, "md")
    assert "tuning_mistuning [1] |" in md and md.count("\n|") == 3
    csv_text = render_sweep(result, "csv")
    assert csv_text.splitlines()[0] == ("tuning_mistuning [1],nav_error_at_1_h [rad],nav_error_at_1_h [arcsec],"
                                        "nav_error_at_1_h_position [m]")
    assert '"rows"' in render_sweep(result, "json")


def test_position_uses_each_points_earth_radius():
    # the position of a point is eps * r with that point's own r (earth.radius may be swept)
    from errbudget.model.modelfile import resolve
    from errbudget.design.sweep import run_sweep

    res = run_sweep(resolve("type1-paper"), ["earth.radius=6.4e6 m,1.28e7 m"], ["nav_error @ 1 h"], workers=1)
    rows = res.rows()
    for row, r in zip(rows, (6.4e6, 1.28e7)):
        assert row["nav_error_at_1_h_position [m]"] == pytest.approx(row["nav_error_at_1_h [rad]"] * r, rel=1e-15, abs=0)


# ----------------------------------------------------------------------------- the vehicle's motion

MOTION_SOURCES = ({"name": "bias y", "acts_on": "float_torque", "axis": "y", "kind": "random_constant",
                   "value": "0.01 deg/h"},
                  {"name": "drift z", "acts_on": "float_torque", "axis": "z", "kind": "white",
                   "value": "0.002 deg/sqrt(h)"})


def test_sweep_over_speed_and_course_is_the_model_file_with_that_motion():
    """Oracle: each grid point's budget from a model file that states its [motion] (the file's own
    parser, knots and degrees), against the sweep's rows (keys.with_value on the loaded model)."""
    from errbudget.engine.budget import run_budget
    from modelhelpers import make

    base = dict(earth={"latitude": "-40 deg"}, motion={"speed": "3 m/s", "course": "10 deg"})
    model = make("type2-3axis", MOTION_SOURCES, **base)
    result = run_sweep(model, ["motion.speed=0 knot,12 knot", "motion.course=45 deg,200 deg"],
                       ["north @ 3 h", "east @ 7 h"])
    deg = math.pi / 180
    knots12 = 12 * 1852 / 3600
    expected = [(0.0, 45.0), (0.0, 200.0), (knots12, 45.0), (knots12, 200.0)]
    assert all(s == pytest.approx(es, rel=1e-15) and c / deg == pytest.approx(ec, rel=1e-15)
               for (s, c), (es, ec) in zip(result.points, expected))
    for (speed, course), values in zip(result.points, result.values):
        oracle = make("type2-3axis", MOTION_SOURCES, earth=base["earth"],
                      motion={"speed": f"{speed!r} m/s", "course": f"{course / deg!r} deg"})
        b = run_budget(oracle, [3 * 3600.0, 7 * 3600.0])
        expected = (b.total_rms[0, b.output_index("north")], b.total_rms[1, b.output_index("east")])
        assert [v.value for v in values] == pytest.approx(expected, rel=1e-12)


def test_motion_keys_are_three_axis_checked_and_not_allocated():
    from errbudget.design.allocate import allocate_param
    from errbudget.model.keys import parameter_keys
    from errbudget.model.requirements import parse_requirement

    three = resolve("type1-3axis")
    assert {"motion.speed", "motion.course", "motion.height"} <= set(parameter_keys(three))
    assert not any(k.startswith("motion.") for k in parameter_keys(resolve("type1-paper")))
    with pytest.raises(InputError, match="a single-axis model .type1. has no \\[motion\\]"):
        parse_vary(resolve("type1-paper"), "motion.speed=1 m/s")
    with pytest.raises(InputError, match=r"expected 0 \.\. 1.*m/s .* \(given as '5000 knot'\)"):
        parse_vary(three, "motion.speed=5000 knot")
    with pytest.raises(InputError, match=r"expected \|height\| <= 100000 m"):
        parse_vary(three, "motion.height=0 m,200 km")
    with pytest.raises(InputError, match="not a component accuracy"):
        allocate_param(three, parse_requirement("north <= 1 nmi @ 1 h"), "motion.speed")


def test_swept_latitude_gives_each_point_its_own_wgs84_radii():
    """north/east metres at each swept latitude use that latitude's R_M and R_N (closed forms, WGS84 a and f):
    they used the model's own latitude at every point."""
    model = resolve("type1-3axis-wgs84")
    res = run_sweep(model, ["earth.latitude=0 deg,45 deg,80 deg"], ["north @ 1 h", "east @ 1 h"], workers=1)
    a, f = 6378137.0, 1 / 298.257223563
    e2 = f * (2 - f)
    for row in res.rows():
        s2 = math.sin(math.radians(row["earth_latitude [deg]"])) ** 2
        r_m, r_n = a * (1 - e2) / (1 - e2 * s2) ** 1.5, a / math.sqrt(1 - e2 * s2)
        assert row["north_at_1_h_position [m]"] == pytest.approx(row["north_at_1_h [rad]"] * r_m, rel=1e-12)
        assert row["east_at_1_h_position [m]"] == pytest.approx(row["east_at_1_h [rad]"] * r_n, rel=1e-12)
