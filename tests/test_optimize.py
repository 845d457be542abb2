"""optimize: the cheapest grade per part that meets every requirement.

Oracle: an exhaustive search written here, every combination of grades put into the model and
checked by the gate (errbudget.ci.gate.evaluate: its own budget run per combination), on
random catalogs (hypothesis) and on the shipped catalog; the written model checked by `errbudget
gate`; margins checked by putting the grown magnitude back into the model (the binding requirement
then holds with equality).
"""

import csv
import itertools
import json
import math
import pathlib
from dataclasses import replace

import numpy as np
import pytest
from clihelpers import run
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis_profiles import examples

from errbudget.ci.gate import evaluate, model_requirements
from errbudget.design.optimize import linear_budget, optimize
from errbudget.errors import InputError, RequirementError
from errbudget.model.catalog import load_catalog, parse_catalog
from errbudget.model.modelfile import load, resolve
from errbudget.model.requirements import parse_requirement

ROOT = pathlib.Path(__file__).resolve().parents[1]
CATALOG = str(ROOT / "models" / "catalogs" / "type1-3axis-parts.toml")
THREE = str(ROOT / "models" / "type1-3axis.toml")


@pytest.fixture(scope="module")
def type1():
    return resolve("type1-paper")


@pytest.fixture(scope="module")
def three():
    return resolve(THREE)


def _with(model, catalog, choice):
    values = {s: part.grades[g].value for part, g in zip(catalog.parts, choice) for s in part.sources}
    return model.with_sources(replace(s, value=values[s.name]) if s.name in values else s for s in model.sources)


def _exhaustive(model, catalog, reqs):
    """Cheapest cost over every combination that the gate passes (None: none passes), by brute force."""
    best = None
    for choice in itertools.product(*(range(len(p.grades)) for p in catalog.parts)):
        cost = sum(p.grades[g].cost for p, g in zip(catalog.parts, choice))
        if best is not None and cost >= best:
            continue
        if evaluate(_with(model, catalog, choice), reqs).passed:
            best = cost
    return best


def _raw_catalog(model, draws):
    parts = []
    for names, grades in draws:
        parts.append({"name": names[0], "sources": list(names),
                      "grades": [{"name": f"g{j}", "value": f"{model.source(names[0]).value * f!r} "
                                  f"{_si_unit(model, names[0])}", "cost": c} for j, (f, c) in enumerate(grades)]})
    return {"parts": parts}


def _si_unit(model, name):
    from errbudget.model.source_values import source_units

    s = model.source(name)
    return source_units(s.acts_on, s.kind)[0]


#: Sources of type1-paper that can be one part (both torques in N m: one bearing grade for both, say).
GROUP = ("pendulum friction", "gimbal torque")


@st.composite
def catalogs(draw, names, groups=True):
    """2-4 parts of 2-4 grades; a part is one source, or (sometimes) the two torques together."""
    n = draw(st.integers(2, 4))
    group = groups and draw(st.booleans())
    units = [GROUP] + [(s,) for s in names if s not in GROUP] if group else [(s,) for s in names]
    chosen = draw(st.permutations(units))[:n]
    draws = []
    for part in chosen:
        k = draw(st.integers(2, 4))
        grades = [(draw(st.floats(0.05, 1.8)), draw(st.integers(0, 100))) for _ in range(k)]
        draws.append((part, grades))
    return draws


@settings(max_examples=examples(25), suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data(), factor=st.floats(0.2, 3.0))
def test_equals_exhaustive_search_on_random_catalogs(type1, data, factor):
    # the model's three requirements, limits scaled (some catalogs become infeasible); magnitudes up to 1.8 times
    # the model's (a 400 m/s velocity step may not exceed 0.1 sqrt(r g), about 790 m/s)
    reqs = [replace(r, limit=r.limit * factor)
            for r in (*model_requirements(type1), parse_requirement("nav_error <= 0.5 nmi/h @ 2 h"))]
    draws = data.draw(catalogs([s.name for s in type1.sources]))
    catalog = parse_catalog(_raw_catalog(type1, draws), type1)
    got = optimize(type1, catalog, reqs).design
    want = _exhaustive(type1, catalog, reqs)
    if want is None:
        assert not got.feasible and got.failing
        return
    assert got.feasible
    assert got.cost == want
    assert evaluate(_with(type1, catalog, [p.index for p in got.parts]), reqs).passed


@settings(max_examples=examples(8), suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data(), factor=st.floats(0.3, 3.0))
def test_cep_equals_exhaustive_search_on_random_catalogs(three, data, factor):
    reqs = [parse_requirement(f"horizontal CEP50 <= {factor!r} nmi @ 1 h"),
            parse_requirement(f"horizontal CEP95 <= {3 * factor!r} nmi @ 4 h")]
    draws = data.draw(catalogs([s.name for s in three.sources], groups=False))
    catalog = parse_catalog(_raw_catalog(three, draws), three)
    got = optimize(three, catalog, reqs).design
    want = _exhaustive(three, catalog, reqs)
    assert got.feasible == (want is not None)
    if want is not None:
        assert got.cost == want
        assert evaluate(_with(three, catalog, [p.index for p in got.parts]), reqs).passed


def test_shipped_catalog_equals_exhaustive_and_gate_passes(three, tmp_path):
    reqs = model_requirements(three)
    catalog = load_catalog(CATALOG, three)
    assert 3 <= len(catalog.parts) <= 6 and all(3 <= len(p.grades) <= 5 for p in catalog.parts)
    design = optimize(three, catalog, reqs).design
    assert design.cost == _exhaustive(three, catalog, reqs)
    out = tmp_path / "chosen.toml"
    r = run("optimize", THREE, "--catalog", CATALOG, "--write-model", out, "--format", "json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["design"]["cost"] == design.cost
    gate = run("gate", out)
    assert gate.returncode == 0, gate.stdout + gate.stderr
    written = load(out)
    for part, choice in zip(catalog.parts, design.parts):
        for s in part.sources:
            assert written.source(s).value == choice.value
    # the predicted values optimize reports are the gate's
    result = evaluate(written, reqs)
    for c, g in zip(design.checks, result.checks):
        assert c.predicted == pytest.approx(g.predicted, rel=1e-9)


def test_margin_grown_part_meets_binding_requirement_with_equality(three):
    reqs = model_requirements(three)
    catalog = load_catalog(CATALOG, three)
    design = optimize(three, catalog, reqs).design
    base = _with(three, catalog, [p.index for p in design.parts])
    for p, part in zip(design.parts, catalog.parts):
        assert p.margin >= 1.0
        grown = base.with_sources(replace(s, value=s.value * p.margin) if s.name in part.sources else s
                                  for s in base.sources)
        checks = {c.requirement.text: c for c in evaluate(grown, reqs).checks}
        assert checks[p.binding].predicted == pytest.approx(checks[p.binding].limit, rel=1e-9), p.part
        assert all(c.predicted <= c.limit * (1 + 1e-9) for c in checks.values())


def test_infeasible_refused_with_requirement_and_best(three):
    catalog = load_catalog(CATALOG, three)
    best = [min(range(len(p.grades)), key=lambda g: p.grades[g].value) for p in catalog.parts]
    oracle = evaluate(_with(three, catalog, best), [parse_requirement("north <= 0.05 nmi @ 1 h")]).checks[0]
    r = run("optimize", THREE, "--catalog", CATALOG, "-r", "north <= 0.05 nmi @ 1 h")
    assert r.returncode == 1 and r.stdout.startswith("# No design of type1-3axis from ")   # the best grades
    assert r.stderr.startswith("errbudget: optimize: no choice meets the requirements: 'north <= 0.05 nmi @ 1 h' "
                               "needs <= 92.6 m, the best grades give ")
    assert f"give {oracle.predicted:.6g} m" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_2drms_is_linear(three):
    catalog = load_catalog(CATALOG, three)
    req = parse_requirement("horizontal 2DRMS <= 2 nmi @ 2 h")
    lin = linear_budget(three, catalog, [req])
    assert not lin.cep
    for choice in [(0, 1, 2, 3), (3, 0, 1, 0), (2, 2, 0, 1)]:
        m = [p.grades[g].value for p, g in zip(catalog.parts, choice)]
        gate = evaluate(_with(three, catalog, choice), [req]).checks[0]
        assert lin.values(m)[0] == pytest.approx(gate.predicted, rel=1e-9)
    design = optimize(three, catalog, [req]).design
    assert design.feasible and design.cost == _exhaustive(three, catalog, [req])


@pytest.mark.parametrize("text", ["horizontal CEP50 <= 1 nmi @ 1 h", "horizontal CEP95 <= 2 nmi @ 4 h"])
def test_cep_by_monotone_cuts_equals_exhaustive(three, text):
    catalog = load_catalog(CATALOG, three)
    reqs = [parse_requirement(text), parse_requirement("azimuth <= 10 arcmin @ 4 h")]
    design = optimize(three, catalog, reqs).design
    assert design.cost == _exhaustive(three, catalog, reqs)
    base = _with(three, catalog, [p.index for p in design.parts])
    for c, g in zip(design.checks, evaluate(base, reqs).checks):
        assert c.predicted == pytest.approx(g.predicted, rel=1e-9)
    for p, part in zip(design.parts, catalog.parts):      # the margin meets its binding requirement with equality
        if p.binding != text:
            continue
        grown = base.with_sources(replace(s, value=s.value * p.margin) if s.name in part.sources else s
                                  for s in base.sources)
        check = evaluate(grown, [reqs[0]]).checks[0]
        assert check.predicted == pytest.approx(check.limit, rel=1e-9), p.part


def test_cep_bound_constants():
    from errbudget.design.optimize import CHI2_1

    # P(|z| <= x) = erf(x / sqrt 2) for a unit normal z: x^2 = chi2_1^-1(p)
    assert math.erf(math.sqrt(CHI2_1["CEP50"] / 2)) == pytest.approx(0.5, rel=1e-14)
    assert math.erf(math.sqrt(CHI2_1["CEP95"] / 2)) == pytest.approx(0.95, rel=1e-14)


def test_cep_refused_with_cost_curves(three):
    catalog = parse_catalog({"parts": [{"name": "gyro bias z (polar)", "cost_curve": {
        "a": 1, "b": 1, "unit": "0.01 deg/h", "min": "0.001 deg/h", "max": "0.1 deg/h"}}]}, three)
    with pytest.raises(RequirementError, match="CEP50 is not linear"):
        optimize(three, catalog, [parse_requirement("horizontal CEP50 <= 1 nmi @ 1 h")])


def test_sources_outside_catalog_keep_their_magnitude(type1):
    # only the gyro unbalance is chosen; the velocity step (outside) is doubled in the model: a dearer grade
    catalog = parse_catalog({"parts": [{"name": "gyro unbalance", "grades": [
        {"name": "a", "value": "0.01 deg/h", "cost": 1}, {"name": "b", "value": "0.001 deg/h", "cost": 2}]}]}, type1)
    req = [parse_requirement("nav_error <= 1 nmi @ 1 h")]
    assert optimize(type1, catalog, req).design.parts[0].grade == "a"
    worse = type1.with_sources(replace(s, value=s.value * 3) if s.name == "velocity step" else s
                               for s in type1.sources)
    want = _exhaustive(worse, catalog, req)
    assert optimize(worse, catalog, req).design.cost == want


def test_pareto_cost_falls_as_the_limit_loosens_and_each_point_is_exhaustive(three, tmp_path):
    catalog = load_catalog(CATALOG, three)
    reqs = model_requirements(three)
    result = optimize(three, catalog, reqs, pareto=(0.5, 1.0, 4.0))
    costs = [d.cost for d in result.pareto]
    assert costs == sorted(costs, reverse=True)
    for d in result.pareto[1:]:       # (1.0: as in the test above; 0.5 is slow by brute force)
        assert d.cost == _exhaustive(three, catalog, [replace(r, limit=r.limit * d.factor) for r in reqs])
    png = tmp_path / "front.png"
    r = run("optimize", "type1-3axis", "--catalog", CATALOG, "--pareto-factors", "0.5,1,4", "--plot", png,
            "--format", "csv")
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader(r.stdout.splitlines()))
    assert list(rows[0])[:3] == ["limit_factor", "limit: north <= 1 nmi @ 1 h [nmi]", "limit: north <= 3 nmi @ 4 h [nmi]"]
    assert [float(row["limit: north <= 1 nmi @ 1 h [nmi]"]) for row in rows] == pytest.approx([0.5, 1.0, 4.0])
    assert [float(row["cost"]) for row in rows] == costs
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_outputs_md_csv_xlsx(tmp_path):
    md = run("optimize", "type1-3axis", "--catalog", CATALOG)
    assert md.returncode == 0 and "| part " in md.stdout and "## Requirements" in md.stdout
    csv = run("optimize", "type1-3axis", "--catalog", CATALOG, "--format", "csv")
    assert csv.stdout.splitlines()[0].startswith("part,sources,grade,magnitude,unit,value,cost,mass,margin [factor]")
    x = tmp_path / "o.xlsx"
    assert run("optimize", "type1-3axis", "--catalog", CATALOG, "-o", x).returncode == 0
    import openpyxl

    assert {"choice", "requirements"} <= set(openpyxl.load_workbook(x).sheetnames)


@pytest.mark.parametrize("raw, field, message", [
    ({"parts": [{"name": "nope", "grades": [{"value": "1 deg/h", "cost": 1}]}]}, "parts[0].sources", "no source 'nope'"),
    ({"parts": [{"name": "gyro unbalance", "grades": [{"value": "1 m", "cost": 1}]}]},
     "parts[0].grades[0].value", "expected"),
    ({"parts": [{"name": "gyro unbalance", "grades": [{"value": "1 deg/h", "cost": -1}]}]},
     "parts[0].grades[0].cost", "expected a finite number >= 0, found -1"),
    ({"parts": [{"name": "gyro unbalance", "grades": [{"value": "1 deg/h"}]}]},
     "parts[0].grades[0].cost", "missing key 'cost'"),
    ({"parts": [{"name": "gyro unbalance", "grades": [{"value": "1 deg/h", "cost": 1, "colour": 2}]}]},
     "parts[0].grades[0].colour", "unknown key"),
    ({"parts": [{"name": "a", "sources": ["gyro unbalance"], "grades": [{"value": "1 deg/h", "cost": 1}]},
                {"name": "b", "sources": ["gyro unbalance"], "grades": [{"value": "1 deg/h", "cost": 1}]}]},
     "parts[1].sources", "already in part 'a'"),
    ({"parts": [{"name": "gyro unbalance", "grades": [{"value": "1 deg/h", "cost": 1, "mass": 2},
                                                        {"value": "2 deg/h", "cost": 1}]}]},
     "parts[0].grades[1]", "expected the columns cost, mass"),
    ({"parts": [{"name": "gyro unbalance", "cost_curve": {"a": 1, "b": 0, "unit": "1 deg/h", "min": "1 deg/h",
                                                          "max": "2 deg/h"}}]},
     "parts[0].cost_curve.b", "expected a number > 0, found 0"),
    ({"parts": [{"name": "gyro unbalance", "cost_curve": {"a": 1, "b": 1, "unit": "1 deg/h", "min": "2 deg/h",
                                                          "max": "1 deg/h"}}]},
     "parts[0].cost_curve.max", "expected max >= min ('2 deg/h'), found '1 deg/h'"),
    ({"parts": [{"name": "gyro unbalance", "cost_curve": {"a": 1, "b": 1, "unit": "1 deg/h", "min": "1 deg/h"}}]},
     "parts[0].cost_curve.max", "missing key 'max'"),
    ({"parts": [{"name": "gyro unbalance", "grades": [{"value": "1 deg/h", "cost": 1}],
                 "cost_curve": {"a": 1, "b": 1, "unit": "1 deg/h", "min": "1 deg/h", "max": "2 deg/h"}}]},
     "parts[0].cost_curve", "expected grades or a cost_curve, found both"),
])
def test_catalog_errors_name_file_and_field(type1, raw, field, message):
    with pytest.raises(InputError) as info:
        parse_catalog(raw, type1, source="parts.toml")
    assert info.value.source == "parts.toml" and info.value.field == field
    assert message in info.value.message


def test_cli_catalog_error_is_one_line_exit_2(tmp_path):
    bad = tmp_path / "parts.toml"
    bad.write_text('[[parts]]\nname = "gyro unbalance"\ngrades = [{ value = "1 m", cost = 1 }]\n')
    r = run("optimize", "--catalog", bad)
    assert r.returncode == 2
    assert r.stderr.startswith(f"errbudget: {bad}: parts[0].grades[0].value: ")
    assert len(r.stderr.strip().splitlines()) == 1
    cep = run("optimize", "type1-3axis", "--catalog", CATALOG, "-r", "horizontal CEP95 <= 2 nmi @ 4 h",
              "--format", "json")
    assert cep.returncode == 0 and json.loads(cep.stdout)["design"]["cost"] == 55.0


# ----------------------------------------------------------------------------- continuous mode (cost curves)

def _unit_variances(model, names, reqs):
    """Per requirement: k² σ_i² / L² per SI magnitude² of each named source, and the rest, from one budget run."""
    from errbudget.engine.budget import run_budget

    times = sorted({r.time for r in reqs})
    b = run_budget(model, times)
    coef, rest = np.zeros((len(reqs), len(names))), np.zeros(len(reqs))
    for j, r in enumerate(reqs):
        k, o = times.index(r.time), b.output_index(r.output)
        lim = r.limit_at_time / model.earth.radius if r.limit_is_length else r.limit_at_time
        for c in b.contributions:
            v = (r.sigma * c.rms[k, o] / lim) ** 2
            if c.name in names:
                coef[j, names.index(c.name)] = v / model.source(c.name).value ** 2
            else:
                rest[j] += v
    return coef, rest


CURVES = {"parts": [
    {"name": "gyro unbalance", "cost_curve": {"a": 10, "b": 1, "unit": "0.01 deg/h", "min": "1e-4 deg/h",
                                               "max": "1 deg/h"}},
    {"name": "resolver error", "cost_curve": {"a": 3, "b": 1, "unit": "5 arcsec", "min": "0.01 arcsec",
                                               "max": "100 arcsec"}},
    {"name": "gyro random drift", "cost_curve": {"a": 2, "b": 1, "unit": "0.001 deg/sqrt(h)",
                                                  "min": "1e-5 deg/sqrt(h)", "max": "0.1 deg/sqrt(h)"}}]}


def test_cost_curves_equal_the_lagrange_closed_form(type1):
    # min sum_p a_p u_p / m_p  s.t.  sum_p A_p m_p^2 = c  (one requirement, no bound active):
    # (b/2) a_p u_p y_p^(-3/2) = lambda A_p with y = m^2  ->  y_p = mu (a_p u_p / A_p)^(2/3), mu = c / sum A_p w_p
    req = [parse_requirement("nav_error <= 1 nmi @ 1 h")]
    catalog = parse_catalog(CURVES, type1)
    names = [p.name for p in catalog.parts]
    coef, rest = _unit_variances(type1, names, req)
    au = np.array([p.curve.a * p.curve.unit for p in catalog.parts])
    w = (au / coef[0]) ** (2 / 3)
    m = np.sqrt((1 - rest[0]) / (coef[0] @ w) * w)
    design = optimize(type1, catalog, req).design
    # 1e-7: the unit variances here come from a budget run at the model's magnitudes, optimize's from unit
    # magnitudes; the stiff white-noise discretisation agrees between the two to some 4e-8 in variance
    assert [p.value for p in design.parts] == pytest.approx(m, rel=1e-7)
    assert design.cost == pytest.approx(float(np.sum(au / m)), rel=1e-9)
    assert evaluate(_with_values(type1, catalog, design), req).passed
    assert all(p.margin == pytest.approx(1.0, abs=1e-8) for p in design.parts)   # all on the limit


def _with_values(model, catalog, design):
    values = {s: c.value for part, c in zip(catalog.parts, design.parts) for s in part.sources}
    return model.with_sources(replace(s, value=values[s.name]) if s.name in values else s for s in model.sources)


def test_cost_curves_no_random_feasible_point_is_cheaper(type1):
    raw = {"parts": [dict(p, cost_curve={**p["cost_curve"], "b": b}) for p, b in zip(CURVES["parts"], (1, 2, 0.5))]}
    catalog = parse_catalog(raw, type1)
    reqs = list(model_requirements(type1))
    design = optimize(type1, catalog, reqs).design
    assert evaluate(_with_values(type1, catalog, design), reqs).passed
    names = [p.name for p in catalog.parts]
    coef, rest = _unit_variances(type1, names, reqs)
    rng = np.random.default_rng(7)
    curves = [p.curve for p in catalog.parts]
    lo, hi = np.log([c.min for c in curves]), np.log([c.max for c in curves])
    best = np.array([p.value for p in design.parts])
    # random points in the log box and around the optimum
    z = np.vstack([rng.uniform(lo, hi, (4000, 3)), np.log(best) + rng.normal(0, 0.05, (4000, 3))])
    m = np.exp(np.clip(z, lo, hi))
    feasible = np.all(rest + (m ** 2) @ coef.T <= 1.0, axis=1)
    cost = sum(c.a * (m[:, i] / c.unit) ** -c.b for i, c in enumerate(curves))
    assert feasible.sum() > 100
    assert cost[feasible].min() >= design.cost * (1 - 1e-7)


def test_mixed_curves_and_grades_equal_the_best_over_fixed_grades(type1, tmp_path):
    grades = [{"name": "400", "value": "400 m/s", "cost": 0}, {"name": "100", "value": "100 m/s", "cost": 4}]
    raw = {"parts": CURVES["parts"][:2] + [{"name": "velocity step", "grades": grades}]}
    req = [parse_requirement("nav_error <= 0.6 nmi @ 1 h")]
    mixed = optimize(type1, parse_catalog(raw, type1), req).design
    single = [optimize(type1, parse_catalog({"parts": CURVES["parts"][:2] + [{"name": "velocity step",
                                                                              "grades": [g]}]}, type1), req).design
              for g in grades]
    assert mixed.cost == pytest.approx(min(d.cost for d in single), rel=1e-9)
    path = tmp_path / "curves.toml"
    path.write_text('[[parts]]\nname = "gyro unbalance"\ncost_curve = { a = 10, b = 1, unit = "0.01 deg/h", '
                    'min = "1e-4 deg/h", max = "1 deg/h" }\n')
    out = tmp_path / "m.toml"
    r = run("optimize", "--catalog", path, "--write-model", out)
    assert r.returncode == 0, r.stderr
    assert "continuous" in r.stdout
    assert run("gate", out).returncode == 0


def test_report_includes_the_design_of_a_model_with_a_catalog(tmp_path, monkeypatch):
    import shutil

    import errbudget.design.paper_tables
    import errbudget.report as pub

    monkeypatch.setattr(errbudget.design.paper_tables, "report_tables", lambda ids=None: ())
    models = tmp_path / "models"
    (models / "catalogs").mkdir(parents=True)
    shutil.copy(THREE, models)
    shutil.copy(ROOT / "models" / "type2-paper.toml", models)          # no catalog: no design
    shutil.copy(CATALOG, models / "catalogs")
    result = pub.publish(tmp_path / "out", models_dir=models, plots=False)
    assert {f for f in result.files if f.startswith("designs/")} == {"designs/type1-3axis.csv",
                                                                      "designs/type1-3axis.md"}
    text = (tmp_path / "out" / "designs" / "type1-3axis.csv").read_text()
    rows = list(csv.DictReader(text.splitlines()))
    want = optimize(resolve(THREE), load_catalog(CATALOG, resolve(THREE)), model_requirements(resolve(THREE)))
    assert sum(float(r["cost"]) for r in rows) == pytest.approx(want.design.cost)
    assert "[type1-3axis](designs/type1-3axis.md)" in (tmp_path / "out" / "README.md").read_text()


def _exhaustive_by(model, catalog, reqs, minimize, caps):
    """(least total of ``minimize``, then least cost) over the combinations within ``caps`` that the gate passes."""
    def total(choice, name):
        return math.fsum(g.cost if name == "cost" else dict(g.extra)[name]
                         for g in (p.grades[i] for p, i in zip(catalog.parts, choice)))

    best = None
    for choice in itertools.product(*(range(len(p.grades)) for p in catalog.parts)):
        key = (total(choice, minimize), total(choice, "cost"))
        if best is not None and key >= best:
            continue
        if all(total(choice, c) <= cap for c, cap in caps.items()) and \
                evaluate(_with(model, catalog, choice), reqs).passed:
            best = key
    return best


@pytest.mark.parametrize("minimize, caps", [("mass", {}), ("cost", {"mass": 1.75}), ("mass", {"cost": 30})])
def test_minimize_a_column_with_caps_equals_exhaustive(three, minimize, caps):
    catalog = load_catalog(CATALOG, three)
    reqs = model_requirements(three)
    design = optimize(three, catalog, reqs, minimize=minimize, caps=caps).design
    want = _exhaustive_by(three, catalog, reqs, minimize, caps)
    assert (dict(design.totals).get(minimize, design.cost), design.cost) == pytest.approx(want)


def test_caps_that_no_choice_meets_are_refused_with_the_least_total(three, tmp_path):
    catalog = load_catalog(CATALOG, three)
    least = _exhaustive_by(three, catalog, model_requirements(three), "mass", {})[0]
    out = tmp_path / "never-written.toml"
    r = run("optimize", THREE, "--catalog", CATALOG, "--max-total", "mass=1.5", "--write-model", out)
    assert r.returncode == 1 and "# No design" in r.stdout and not out.exists()
    assert r.stderr == (f"errbudget: optimize: no choice meets the requirements within mass <= 1.5 (the least mass "
                        f"that meets them is {least:g})\n")
    bad = run("optimize", THREE, "--catalog", CATALOG, "--max-total", "mass")
    assert bad.returncode == 2 and "COLUMN=VALUE" in bad.stderr
    assert run("optimize", THREE, "--catalog", CATALOG, "--minimize", "weight").returncode == 2


# two deterministic biases (known offsets of the horizontal error, adding as vectors)
OFFSETS = '''
[[sources]]
name = "torquer offset x"
acts_on = "float_torque_inertial"
axis = "x"
kind = "deterministic"
value = "0.005 deg/h"

[[sources]]
name = "torquer offset z"
acts_on = "float_torque"
axis = "z"
kind = "deterministic"
value = "-0.004 deg/h"
'''


@pytest.fixture(scope="module")
def with_offsets():
    from errbudget.model.modelfile import loads

    return loads(pathlib.Path(THREE).read_text() + OFFSETS, source="offsets.toml")


def test_2drms_with_a_known_offset_equals_exhaustive(with_offsets):
    catalog = load_catalog(CATALOG, with_offsets)
    reqs = [parse_requirement("horizontal 2DRMS <= 3 nmi @ 2 h")]
    design = optimize(with_offsets, catalog, reqs).design
    assert design.cost == _exhaustive(with_offsets, catalog, reqs)
    got = evaluate(_with(with_offsets, catalog, [p.index for p in design.parts]), reqs).checks[0]
    assert design.checks[0].predicted == pytest.approx(got.predicted, rel=1e-9)


def test_offsets_the_catalog_moves_or_under_a_cep_are_refused(with_offsets):
    catalog = parse_catalog({"parts": [{"name": "torquer offset x", "grades": [
        {"value": "0.005 deg/h", "cost": 1}, {"value": "0.001 deg/h", "cost": 2}]}]}, with_offsets)
    with pytest.raises(RequirementError, match="'torquer offset x' adds a known offset"):
        optimize(with_offsets, catalog, [parse_requirement("horizontal 2DRMS <= 3 nmi @ 2 h")])
    with pytest.raises(RequirementError, match="CEP50 with a known offset"):
        optimize(with_offsets, load_catalog(CATALOG, with_offsets), [parse_requirement("horizontal CEP50 <= 2 nmi @ 2 h")])
    # per output the deterministic sources add in quadrature like every row: allowed
    design = optimize(with_offsets, catalog, [parse_requirement("north <= 3 nmi @ 2 h")]).design
    assert design.cost == _exhaustive(with_offsets, catalog, [parse_requirement("north <= 3 nmi @ 2 h")])


def test_console_script_in_a_fresh_process(tmp_path):
    import os
    import subprocess
    import sys

    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
           "OPENBLAS_NUM_THREADS": "1"}
    p = subprocess.run([sys.executable, "-m", "errbudget", "optimize", THREE, "--catalog", CATALOG, "--format", "csv",
                        "--write-model", str(tmp_path / "m.toml")], capture_output=True, text=True, env=env, cwd=ROOT,
                       timeout=300)
    assert p.returncode == 0, p.stderr
    assert p.stderr == f"errbudget: wrote the chosen design to {tmp_path / 'm.toml'}\n"
    assert p.stdout.splitlines()[0].startswith("part,sources,grade,")
    q = subprocess.run([sys.executable, "-m", "errbudget", "sensitivity", "--at", "1h", "--param", "tuning.lag",
                        "--format", "json"], capture_output=True, text=True, env=env, cwd=ROOT, timeout=300)
    assert q.returncode == 0 and q.stderr == "", q.stderr
    assert json.loads(q.stdout)["rows"][-1]["name"] == "tuning.lag"
