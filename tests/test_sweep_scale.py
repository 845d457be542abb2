"""Sweeps at scale, in this process: magnitudes as scalings, chunk independence, streaming and --resume.

Oracles: the budget of every grid point's own model (run_budget / metrics.peak on point_model, an
independent per-point computation) for the scaled values; the whole-grid CSV of render_sweep for the
streamed and resumed files; the serial Monte Carlo for the block-piece path (bit for bit).
"""

import numpy as np
import pytest

from clihelpers import run
from errbudget.design import sweep_evaluation
from errbudget.engine.budget import run_budget
from errbudget.engine.execution import Plan
from errbudget.design.metrics import peak
from errbudget.design.sweep import chunk_bounds, point_model, prepare, run_sweep, sweep_chunks
from errbudget.render.sweep_file import PART_SUFFIX, CsvStream
from errbudget.errors import InputError
from errbudget.model.modelfile import resolve
from errbudget.render.tables import render_sweep

VARIES = ["tuning.mistuning=1e-3,1e-2", "sources.velocity step.value=20 m/s,400 m/s",
          "sources.gyro unbalance.value=0 deg/h,0.01 deg/h,0.1 deg/h"]
AT = ["nav_error @ 1 h", "nav_error @ 4 h"]
#: A scaled value against its own propagation: both round (about 1e-12 relative over an hour of a
#: three-axis plant, moving with the numpy/LAPACK build); a wrong scaling is off by a factor.
SCALE_RTOL = 1e-10


@pytest.fixture(scope="module")
def type1():
    return resolve("type1-paper")


def test_magnitudes_are_scalings_of_one_propagation(type1):
    result = run_sweep(type1, VARIES, AT, workers=1)
    assert len(result.points) == 12
    for point, values in zip(result.points, result.values):
        own = run_budget(point_model(type1, result.varies, point), [3600.0, 14400.0]).total_rms[:, 0]
        assert [v.value for v in values] == pytest.approx(own, rel=SCALE_RTOL, abs=0)


@pytest.mark.parametrize("name, varies, outputs", [
    # white and Gauss-Markov magnitudes (RMS proportional to the root PSD / the sigma)
    ("type1-paper", ["sources.gyro random drift.value=1e-4 deg/sqrt(h),1e-3 deg/sqrt(h)",
                     "sources.resolver error.value=1 arcsec,10 arcsec"], ("nav_error",)),
    # three axes, a plant key between two magnitudes (grid order mixes them)
    ("type2-3axis", ["sources.gyro bias x (north).value=0.001 deg/h,0.01 deg/h", "tuning.lag=0 s,1 s",
                     "sources.gyro random drift z.value=1e-4 deg/sqrt(h),1e-3 deg/sqrt(h)"], ("north", "azimuth")),
])
def test_every_kind_of_magnitude_scales(name, varies, outputs):
    model = resolve(name)
    metrics = [f"{o} @ 1 h" for o in outputs]
    result = run_sweep(model, varies, metrics, workers=1)
    for point, values in zip(result.points, result.values):
        budget = run_budget(point_model(model, result.varies, point), [3600.0])
        own = [budget.total_rms[0, budget.output_index(o)] for o in outputs]
        assert [v.value for v in values] == pytest.approx(own, rel=SCALE_RTOL, abs=0)


def test_scaled_peak_equals_the_peak_of_the_point_model(make_model):
    model = make_model(tuning={"mistuning": 1e-2}, sources=[
        {"name": "velocity step", "acts_on": "velocity_step", "kind": "deterministic", "value": "400 m/s"},
        {"name": "drift", "acts_on": "float_torque", "kind": "random_constant", "value": "0.01 deg/h"}])
    varies = ["sources.velocity step.value=20 m/s,400 m/s", "sources.drift.value=0.01 deg/h,1 deg/h"]
    result = run_sweep(model, varies, ["peak nav_error over 0..20 min"], workers=1)
    for point, (value,) in zip(result.points, result.values):
        own = peak(point_model(model, result.varies, point), "nav_error", 0.0, 1200.0)
        assert value.value == pytest.approx(own.value, rel=SCALE_RTOL, abs=0)
        assert value.time == pytest.approx(own.time, abs=1e-3)


def test_one_propagation_per_plant_point(type1, monkeypatch):
    built = []
    original = sweep_evaluation.response_of

    def counting(model, *args, **kwargs):
        built.append(model.tuning.mistuning)
        return original(model, *args, **kwargs)

    monkeypatch.setattr(sweep_evaluation, "response_of", counting)
    sweep_evaluation.RESPONSES.clear()
    run_sweep(type1, VARIES, AT, workers=1)
    assert built == [1e-3, 1e-2]          # 12 grid points, 2 plant points


def test_values_do_not_depend_on_chunks_or_caches(type1):
    job = prepare(type1, VARIES, AT)
    sweep_evaluation.RESPONSES.clear()
    whole = sweep_evaluation.evaluate_chunk(job, (0, job.size))
    pieces = []
    for a in range(job.size):           # one point at a time, each with an empty cache
        sweep_evaluation.RESPONSES.clear()
        pieces.extend(sweep_evaluation.evaluate_chunk(job, (a, a + 1)))
    assert whole == tuple(pieces)


def test_chunk_bounds_cover_the_grid_once():
    for size in (1, 7, 128, 129, 10_000, 1_000_000):
        b = chunk_bounds(size)
        assert b[0][0] == 0 and b[-1][1] == size and all(x[1] == y[0] for x, y in zip(b, b[1:]))
        assert chunk_bounds(size, start=size // 2)[0][0] == size // 2


def test_stream_equals_the_whole_grid_csv_and_resumes(type1, tmp_path, monkeypatch):
    job = prepare(type1, VARIES, AT)
    expected = render_sweep(run_sweep(type1, VARIES, AT, workers=1), "csv")
    out = tmp_path / "grid.csv"
    (stream := CsvStream(out, job)).run(sweep_chunks(job, start=stream.done))
    assert out.read_text() == expected and not (tmp_path / ("grid.csv" + PART_SUFFIX)).exists()
    # interrupted after 5 rows and half of the 6th (a torn line): resume computes only the 7 missing points
    lines = expected.splitlines(keepends=True)
    part = tmp_path / ("again.csv" + PART_SUFFIX)
    part.write_text("".join(lines[:6]) + lines[6][:9])
    evaluated = []
    original = sweep_evaluation.evaluate_chunk

    def counting(job, bounds):
        evaluated.extend(range(*bounds))
        return original(job, bounds)

    monkeypatch.setattr("errbudget.design.sweep.evaluate_chunk", counting)
    stream = CsvStream(tmp_path / "again.csv", job, resume=True)
    assert stream.resumed == 5
    stream.run(sweep_chunks(job, start=stream.done))
    assert evaluated == list(range(5, 12))
    assert (tmp_path / "again.csv").read_text() == expected and not part.exists()


@pytest.mark.parametrize("content, message", [
    ("a [1],b [1]\n", "does not hold this sweep: expected the header"),
    (None, "row 2: expected the grid point 0.001, 20.0, 0.0 of this sweep"),
])
def test_resume_refuses_another_study(type1, tmp_path, content, message):
    job = prepare(type1, VARIES, AT)
    expected = render_sweep(run_sweep(type1, VARIES, AT, workers=1), "csv")
    if content is None:     # same header, another grid
        header, first, rest = expected.split("\n", 2)
        content = "\n".join([header, first.replace("0.001,", "0.002,", 1), rest])
    (tmp_path / ("grid.csv" + PART_SUFFIX)).write_text(content)
    with pytest.raises(InputError, match=message):
        CsvStream(tmp_path / "grid.csv", job, resume=True)


def test_cli_resume(tmp_path):
    args = ["sweep", "--vary", "tuning.mistuning=1e-3,1e-2", "--vary", "sources.velocity step.value=20 m/s,400 m/s",
            "--metric", "nav_error @ 1 h", "--format", "csv"]
    whole = run(*args)
    assert whole.returncode == 0 and whole.stderr == ""
    out = tmp_path / "g.csv"
    (tmp_path / "g.csv.part").write_text("".join(whole.stdout.splitlines(keepends=True)[:3]))
    r = run(*args, "-o", out, "--resume", "--workers", "1")
    assert r.returncode == 0, r.stderr
    assert r.stderr == f"errbudget: resuming {out}: 2 of 4 grid points already done\n"
    assert out.read_text() == whole.stdout
    # another grid against the same file: exit 2, one line, the file untouched
    r = run(*args[:2], "tuning.mistuning=1e-3,2e-2", *args[3:], "-o", out, "--resume")
    assert r.returncode == 2 and len(r.stderr.splitlines()) == 1 and "row 4: expected the grid point" in r.stderr
    assert out.read_text() == whole.stdout


def test_cli_jobs_is_workers():
    args = ["sweep", "--vary", "tuning.mistuning=1e-3,1e-2", "--metric", "nav_error @ 1 h", "--format", "csv"]
    assert run(*args, "--jobs", "1").stdout == run(*args, "--workers", "1").stdout == run(*args).stdout


@pytest.mark.parametrize("extra", [(), ("--format", "md", "-o", "x.md")])
def test_cli_resume_needs_a_csv_file(extra):
    r = run("sweep", "--vary", "tuning.mistuning=1e-3", "--metric", "nav_error @ 1 h", "--resume", *extra)
    assert r.returncode == 2 and "--resume continues a CSV file" in r.stderr


def test_montecarlo_block_pieces_equal_the_serial_sums(type1, monkeypatch):
    # the Dask path's pieces and block-order sums, run here (serial ordered_map): the same bits
    from errbudget.engine import montecarlo_sampling
    from errbudget.engine.execution import ordered_map
    from errbudget.engine.montecarlo import simulate

    monkeypatch.setattr(montecarlo_sampling, "ordered_map", lambda fn, shared, pieces, plan: ordered_map(
        fn, shared, pieces, plan=Plan()))
    monkeypatch.setattr(montecarlo_sampling, "TARGET_PIECES", 3)
    serial = simulate(type1, [600.0, 1800.0], runs=3 * 1024 + 100, seed=3)
    pieces = simulate(type1, [600.0, 1800.0], runs=3 * 1024 + 100, seed=3, plan=Plan("local", 2))
    for a, b in zip((*serial.rows, serial.total), (*pieces.rows, pieces.total)):
        assert np.array_equal(a.sample_rms, b.sample_rms)


def test_budget_does_not_import_dask():
    # a fresh interpreter (the point is start-up): dask is imported only when a job leaves the process
    import subprocess
    import sys
    from pathlib import Path

    code = ("import sys; from errbudget.cli import main\n"
            "try:\n    main(['budget', '--at', '1h'])\nexcept SystemExit:\n    pass\n"
            "from errbudget.design import sweep\nfrom errbudget.engine import montecarlo\n"
            "print(sorted(m for m in ('dask', 'distributed') if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                       cwd=Path(__file__).resolve().parents[1])
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines()[-1] == "[]"


def test_horizontal_metrics_are_not_scaled_but_evaluated_on_each_point():
    """A CEP of the summed 2x2 covariance is not a root-sum-square of per-source RMS values: each grid point
    (also one that differs only in a magnitude) gives what the gate predicts for that point's own model."""
    from errbudget.ci.gate import evaluate
    from errbudget.model.requirements import parse_requirement

    model = resolve("type1-3axis")
    varies = ["tuning.mistuning=0,1e-3", "sources.gyro bias z (polar).value=0.005 deg/h,0.02 deg/h"]
    result = run_sweep(model, varies, ["horizontal CEP50 @ 1 h", "horizontal 2DRMS @ 4 h", "north @ 1 h"],
                       plan=Plan())
    req = [parse_requirement("horizontal CEP50 <= 1 nmi @ 1 h"), parse_requirement("horizontal 2DRMS <= 9 nmi @ 4 h")]
    for point, values in zip(result.points, result.values):
        own = point_model(model, result.varies, point)
        gate = evaluate(own, req)
        assert [c.predicted for c in gate.checks] == pytest.approx([values[0].value, values[1].value], rel=1e-9)
        assert values[2].value == pytest.approx(float(run_budget(own, [3600.0]).total_rms[0, 0]), rel=SCALE_RTOL)


@pytest.mark.parametrize("varies", [
    ["tuning.mistuning=0,1e-3"],
    ["sources.g.value=0.2 deg/h/g0,0.5 deg/h/g0", "tuning.mistuning=0,1e-3"],
    ["sources.step.value=-100 m/s,200 m/s,400 m/s"],
])
def test_g_sensitive_drift_sees_the_velocity_step_at_every_point(make_model, varies):
    """The g-sensitive drift multiplies the velocity step's acceleration: the step's value is part of the
    plant, not a scaling of its own row; every point equals its own model's budget."""
    model = make_model("type2", sources=[
        {"name": "step", "acts_on": "velocity_step", "kind": "deterministic", "value": "400 m/s"},
        {"name": "g", "acts_on": "gyro_g_drift", "kind": "random_constant", "value": "0.5 deg/h/g0"}],
        tuning={"mistuning": 0.0, "lag": "0 s"})
    result = run_sweep(model, varies, ["nav_error @ 30 min", "peak nav_error over 0..2 h"], plan=Plan())
    for point, values in zip(result.points, result.values):
        own = point_model(model, result.varies, point)
        assert values[0].value == pytest.approx(float(run_budget(own, [1800.0]).total_rms[0, 0]), rel=SCALE_RTOL)
        assert values[1].value == pytest.approx(peak(own, "nav_error", 0.0, 7200.0).value, rel=1e-9)
