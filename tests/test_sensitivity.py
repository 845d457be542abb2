"""sensitivity: elasticities d ln T / d ln p of the budget's totals and of requirement values.

Oracle: central differences of independent budget runs written here (run_budget or the gate on models
changed with dataclasses.replace, a step of 1e-4 relative: another step than the library's), to 1e-5
relative where the derivative is not near zero; the forward difference at a parameter that is 0.
"""

import json
import math
from dataclasses import replace

import numpy as np
import pytest
from clihelpers import run

from errbudget.engine.budget import run_budget
from errbudget.ci.gate import evaluate
from errbudget.design.sensitivity import param_sensitivity, sensitivities, targets_of
from errbudget.errors import InputError
from errbudget.model.keys import resolve_key, with_value
from errbudget.model.modelfile import resolve
from errbudget.model.requirements import parse_requirement

H = 1e-4        # the oracle's relative step
RTOL = 1e-5


def _total(model, t, output):
    b = run_budget(model, [t])
    return float(b.total_rms[0, b.output_index(output)])


def _elasticity(f, v):
    """d ln f / d ln v by a central difference of f at v (1 ± H)."""
    return (math.log(f(v * (1 + H))) - math.log(f(v * (1 - H)))) / (math.log1p(H) - math.log1p(-H))


def _scaled_source(model, name, factor):
    return model.with_sources(replace(s, value=s.value * factor) if s.name == name else s for s in model.sources)


@pytest.fixture(scope="module")
def type1():
    return resolve("type1-paper")


@pytest.fixture(scope="module")
def type2_3axis():
    return resolve("type2-3axis")


def test_source_elasticities_agree_with_differences_of_budget_runs(type1):
    result = sensitivities(type1, times=[3600.0, 14400.0], params=())
    for s in result.rows:
        name = s.name.removeprefix("sources.").removesuffix(".value")
        for j, t in enumerate(result.targets):
            if abs(s.elasticity[j]) < 1e-3:
                continue
            want = _elasticity(lambda f: _total(_scaled_source(type1, name, f), t.time, t.output), 1.0)
            assert s.elasticity[j] == pytest.approx(want, rel=RTOL), (name, t.label)


@pytest.mark.parametrize("section, field", [("tuning", "mistuning"), ("pendulum", "unbalance")])
def test_plant_parameter_elasticities_agree_with_differences(type1, section, field):
    v = getattr(getattr(type1, section), field)

    def total(x, t=3600.0):
        m = replace(type1, **{section: replace(getattr(type1, section), **{field: x})})
        return _total(m, t, "nav_error")

    targets = targets_of(type1, times=[3600.0])
    got = param_sensitivity(type1, f"{section}.{field}", targets)
    assert got.converged and got.method == "central"
    want = _elasticity(total, v)
    assert abs(want) > 1e-4
    assert got.elasticity[0] == pytest.approx(want, rel=RTOL)


def test_correlation_time_elasticity(type1):
    targets = targets_of(type1, times=[3600.0])
    got = param_sensitivity(type1, "sources.resolver error.correlation_time", targets)
    src = type1.source("resolver error")

    def total(tau):
        return _total(type1.with_sources(replace(s, correlation_time=tau) if s is src else s
                                         for s in type1.sources), 3600.0, "nav_error")

    assert got.elasticity[0] == pytest.approx(_elasticity(total, src.correlation_time), rel=RTOL)


@pytest.mark.parametrize("key", ["earth.latitude", "motion.speed", "motion.course"])
def test_three_axis_parameters_on_requirements(type2_3axis, key):
    m = type2_3axis
    req = parse_requirement("north <= 3 nmi @ 4 h")
    pk = resolve_key(m, key)
    v = float(getattr(m.earth, "latitude") if key == "earth.latitude" else getattr(m.extra["motion"], pk.field))
    targets = targets_of(m, requirements=[req])
    got = param_sensitivity(m, key, targets)
    assert got.converged

    def value(x):
        changed = replace(m, earth=replace(m.earth, latitude=x)) if key == "earth.latitude" else \
            replace(m, extra={**m.extra, "motion": replace(m.extra["motion"], **{pk.field: x})})
        return evaluate(changed, [req]).checks[0].predicted

    want = _elasticity(value, v)
    assert abs(want) > 1e-3
    assert got.elasticity[0] == pytest.approx(want, rel=RTOL)


def test_zero_parameter_gives_the_forward_derivative(type1):
    targets = targets_of(type1, times=[3600.0])
    got = param_sensitivity(type1, "tuning.lag", targets)
    assert got.value == 0 and got.method == "forward" and np.isnan(got.elasticity[0])
    pk = resolve_key(type1, "tuning.lag")
    # lag is 0 or at least 1 ms: forward differences at 1 ms and 2 ms, extrapolated (2 D(h) - D(2h))
    t0 = _total(type1, 3600.0, "nav_error")
    d1 = (_total(with_value(type1, pk, 1e-3), 3600.0, "nav_error") - t0) / 1e-3
    d2 = (_total(with_value(type1, pk, 2e-3), 3600.0, "nav_error") - t0) / 2e-3
    assert got.derivative[0] == pytest.approx(2 * d1 - d2, rel=1e-9)
    assert got.derivative[0] == pytest.approx(d1, rel=1e-2)


def test_cep_source_elasticity_agrees_with_gate_differences():
    m = resolve("type1-3axis")
    req = parse_requirement("horizontal CEP50 <= 1 nmi @ 1 h")
    result = sensitivities(m, requirements=[req], params=())
    checked = 0
    for s in result.rows:
        if abs(s.elasticity[0]) < 1e-3:
            continue
        name = s.name.removeprefix("sources.").removesuffix(".value")
        want = _elasticity(lambda f: evaluate(_scaled_source(m, name, f), [req]).checks[0].predicted, 1.0)
        assert s.elasticity[0] == pytest.approx(want, rel=RTOL), name
        checked += 1
    assert checked >= 3


def test_fix_parameters_refused(tmp_path):
    from errbudget.model.files import shipped_models

    path = tmp_path / "fixed.toml"
    path.write_text(shipped_models()["type1-paper"].read_text()
                    + '\n[[fixes]]\noutputs = ["nav_error"]\nsd = "100 m"\ninterval = "30 min"\n')
    m = resolve(str(path))
    with pytest.raises(InputError, match="does not depend on the fixes"):
        param_sensitivity(m, "fixes.interval", targets_of(m, times=[3600.0]))


def test_cli_csv_json_and_tornado(tmp_path):
    png = tmp_path / "tornado.png"
    r = run("sensitivity", "type1-paper", "--at", "1h", "--param", "tuning.mistuning", "--plot", png,
            "--format", "csv")
    assert r.returncode == 0, r.stderr
    head, *rows = r.stdout.splitlines()
    assert head.startswith("name,kind,value,unit,target,target_value,target_unit,elasticity")
    assert any(row.startswith("tuning.mistuning,parameter,0.001,") for row in rows)
    assert png.read_bytes()[:4] == b"\x89PNG"
    j = run("sensitivity", "--require", "nav_error <= 1 nmi @ 1 h", "--param", "tuning.mistuning", "--format", "json")
    doc = json.loads(j.stdout)
    shares = [row["elasticity"][0] for row in doc["rows"] if row["kind"] == "source"]
    assert sum(shares) == pytest.approx(1.0, rel=1e-12)        # the variance shares add up
    md = run("sensitivity")                                     # the model file's requirements
    assert md.returncode == 0 and "| tuning.mistuning " in md.stdout and "tuning.lag" in md.stdout
    bad = run("sensitivity", "--at", "1h", "--param", "fixes.interval")
    assert bad.returncode == 2


def test_filtered_error_sensitivities_agree_with_differences_of_filter_runs(type1):
    from errbudget.cli.filter import filtered_model
    from errbudget.design.filtered_allocation import filter_prediction
    from errbudget.filtering.run import run_filter
    from errbudget.model.fixes import model_fixes

    truth, _ = filtered_model(type1, ["nav_error 100 m every 1 h"], None, ())
    design = truth                                   # the onboard filter as designed, fixed from here on
    req = parse_requirement("nav_error <= 0.5 nmi @ 4.5 h")
    result = sensitivities(truth, requirements=[req], params=["tuning.mistuning", "fixes.sd", "fixes.interval"],
                           predict=filter_prediction(truth, design=design))
    (fix,) = model_fixes(truth)

    def value(model, fixes):
        r = run_filter(model, [req.time], fixes=fixes, design=design)
        k = list(r.times).index(req.time)          # (the result also holds the times around each fix)
        return float(r.total_rms[k, r.output_index("nav_error")])

    rows = {s.name: s for s in result.rows}
    for s in truth.sources:
        e = rows[f"sources.{s.name}.value"].elasticity[0]
        if abs(e) > 1e-3:
            want = _elasticity(lambda f: value(_scaled_source(truth, s.name, f), [fix]), 1.0)
            assert e == pytest.approx(want, rel=RTOL), s.name
    want = _elasticity(lambda x: value(replace(truth, tuning=replace(truth.tuning, mistuning=x)), [fix]),
                       truth.tuning.mistuning)
    assert rows["tuning.mistuning"].elasticity[0] == pytest.approx(want, rel=RTOL)
    want = _elasticity(lambda sd: value(truth, [replace(fix, sd=sd)]), fix.sd)
    assert rows["fixes.sd"].elasticity[0] == pytest.approx(want, rel=RTOL)
    want = _elasticity(lambda dt: value(truth, [replace(fix, interval=dt, start=dt)]), fix.interval)
    assert abs(want) > 1e-3 and rows["fixes.interval"].converged
    assert rows["fixes.interval"].elasticity[0] == pytest.approx(want, rel=RTOL)
    # the CLI: the same through --fix
    r = run("sensitivity", "--require", req.text, "--fix", "nav_error 100 m every 1 h", "--param", "fixes.sd",
            "--format", "json")
    doc = json.loads(r.stdout)
    got = {row["name"]: row["elasticity"][0] for row in doc["rows"]}
    assert got["fixes.sd"] == pytest.approx(rows["fixes.sd"].elasticity[0], rel=1e-12)
    assert run("sensitivity", "--at", "1h", "--fix", "nav_error 100 m every 1 h").returncode == 2


@pytest.mark.parametrize("statistic", ["2DRMS", "CEP50", "CEP95"])
def test_horizontal_elasticities_with_known_offsets_agree_with_gate_differences(statistic):
    from test_optimize import OFFSETS, THREE
    import pathlib

    from errbudget.model.modelfile import loads

    m = loads(pathlib.Path(THREE).read_text() + OFFSETS, source="offsets.toml")
    req = parse_requirement(f"horizontal {statistic} <= 2 nmi @ 2 h")
    result = sensitivities(m, requirements=[req], params=())
    checked = 0
    for s in result.rows:
        if abs(s.elasticity[0]) < 1e-3:
            continue
        name = s.name.removeprefix("sources.").removesuffix(".value")
        want = _elasticity(lambda f: evaluate(_scaled_source(m, name, f), [req]).checks[0].predicted, 1.0)
        assert s.elasticity[0] == pytest.approx(want, rel=RTOL), name
        checked += 1
    assert checked >= 3
    assert any(abs(s.elasticity[0]) > 1e-3 for s in result.rows if "torquer" in s.name)
