"""optimize with window requirements (``OUTPUT <= LIMIT over T0..T1``): every time of the window holds.

Oracles: an exhaustive search over every combination of grades, each put into the model and judged by
the gate (errbudget.ci.gate.evaluate: its own budget and window search per combination); the chosen
design checked again by the independent dense evaluation of tests/windowhelpers.py (the window's value
every second, refined every 5 ms around the largest seconds); the written model checked by ``errbudget
gate``. The models are written here (windowhelpers), not shipped ones.
"""

import itertools
import json
from dataclasses import replace

import numpy as np
import pytest
from clihelpers import run
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis_profiles import examples
from windowhelpers import SHIP, SURVEY, dense_maximum

from errbudget.ci.gate import evaluate
from errbudget.design import optimize as optimize_module
from errbudget.design.optimize import linear_budget, optimize
from errbudget.model.catalog import load_catalog, parse_catalog
from errbudget.model.modelfile import load, loads
from errbudget.model.requirements import parse_requirement


def _quiet(model):
    """The ship model with a five times smaller gyro drift: the pendulum bias's Schuler humps then make the
    window maxima interior (about 42 min and 2 h 6 min) rather than at the windows' ends."""
    return model.with_sources(replace(s, value=s.value / 5) if s.name == "gyro drift" else s for s in model.sources)


@pytest.fixture(scope="module")
def ship():
    return _quiet(loads(SHIP))


@pytest.fixture(scope="module")
def survey():
    return loads(SURVEY)


def _with(model, catalog, choice):
    values = {s: part.grades[g].value for part, g in zip(catalog.parts, choice) for s in part.sources}
    return model.with_sources(replace(s, value=values[s.name]) if s.name in values else s for s in model.sources)


def _exhaustive(model, catalog, reqs):
    """Cheapest cost over every combination the gate passes (None: none does), by brute force."""
    best = None
    for choice in itertools.product(*(range(len(p.grades)) for p in catalog.parts)):
        cost = sum(p.grades[g].cost for p, g in zip(catalog.parts, choice))
        if best is not None and cost >= best:
            continue
        if evaluate(_with(model, catalog, choice), reqs).passed:
            best = cost
    return best


def _catalog(model, draws):
    """Grades as factors of each source's magnitude in the model (SI text), with costs."""
    from errbudget.model.source_values import source_units

    parts = []
    for name, grades in draws:
        s = model.source(name)
        unit = source_units(s.acts_on, s.kind)[0]
        parts.append({"name": name, "grades": [{"name": f"g{j}", "value": f"{s.value * f!r} {unit}", "cost": c}
                                               for j, (f, c) in enumerate(grades)]})
    return parse_catalog({"parts": parts}, model)


def _dense_ok(model, req):
    """The independent dense maximum of ``req`` on ``model`` is within its limit (to 1e-9)."""
    _, refined = dense_maximum(model, req)
    return refined <= req.limit * (1 + 1e-9)


#: Windows of the ship model: around the pendulum bias's Schuler humps (20..60 min, 1..3 h: the total's
#: largest value is inside them), a rate window, and one from 0 (a velocity step's transient).
WINDOWS = ("nav_error <= {L} nmi over 20..60 min", "nav_error <= {L} nmi over 1..3 h",
           "nav_error <= {L} nmi/h over 30 min..4 h", "nav_error <= {L} nmi over 0..2 h")


@settings(max_examples=examples(8), deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data(), limit=st.floats(0.05, 0.4), which=st.sampled_from(WINDOWS), instant=st.booleans())
def test_window_equals_exhaustive_search_on_random_catalogs(ship, data, limit, which, instant):
    names = [s.name for s in ship.sources]
    chosen = data.draw(st.permutations(names))[:data.draw(st.integers(2, 3))]
    draws = [(n, [(data.draw(st.floats(0.1, 2.5)), data.draw(st.integers(0, 50)))
                  for _ in range(data.draw(st.integers(2, 3)))]) for n in chosen]
    catalog = _catalog(ship, draws)
    reqs = [parse_requirement(which.format(L=f"{limit:.4g}"))]
    if instant:
        reqs.append(parse_requirement(f"nav_error <= {3 * limit:.4g} nmi @ 5 h"))
    got = optimize(ship, catalog, reqs).design
    want = _exhaustive(ship, catalog, reqs)
    assert got.feasible == (want is not None)
    if want is None:
        assert got.failing
        return
    assert got.cost == want
    design = _with(ship, catalog, [p.index for p in got.parts])
    assert evaluate(design, reqs).passed
    assert _dense_ok(design, reqs[0])
    # the reported value of the window is its exact maximum: the gate's
    gate = evaluate(design, reqs).checks[0]
    assert got.checks[0].predicted == pytest.approx(gate.predicted, rel=1e-12)


def test_an_interior_peak_is_a_binding_row_between_grid_times(ship, monkeypatch):
    # with a coarse grid (15 min) the largest value of the window lies between the rows' times; the
    # cutting planes add rows at the exact maxima and the answer is still the exhaustive one
    draws = [("pendulum bias", [(0.5, 20), (1.0, 8), (2.0, 1)]), ("gyro drift", [(0.3, 30), (1.0, 10), (3.0, 2)]),
             ("velocity step", [(0.25, 9), (1.0, 3), (2.0, 0)])]
    catalog = _catalog(ship, draws)
    reqs = [parse_requirement("nav_error <= 250 m over 20..60 min")]   # the grid alone would take a choice of 18 (244 m on it, 261 m between)
    want = _exhaustive(ship, catalog, reqs)
    fine = optimize(ship, catalog, reqs).design
    rows = {}
    original = optimize_module.rows_at

    def counting(model, catalog, reqs, items, **kw):
        lin = original(model, catalog, reqs, items, **kw)
        rows.setdefault("n", []).append(lin.coefficients.shape[0])
        return lin

    monkeypatch.setattr(optimize_module, "window_grid",
                        lambda model, r, **kw: np.arange(r.start, r.time + 1.0, 900.0))
    monkeypatch.setattr(optimize_module, "rows_at", counting)
    coarse = optimize(ship, catalog, reqs).design
    assert want is not None and fine.cost == want and coarse.cost == want
    assert len(rows["n"]) > 1          # rows were added at the exact maxima
    assert _dense_ok(_with(ship, catalog, [p.index for p in coarse.parts]), reqs[0])


def test_window_margin_puts_the_exact_maximum_on_the_limit(ship):
    draws = [("pendulum bias", [(0.5, 20), (1.0, 8), (2.0, 1)]), ("gyro drift", [(0.3, 30), (1.0, 10), (3.0, 2)])]
    catalog = _catalog(ship, draws)
    req = parse_requirement("nav_error <= 0.2 nmi over 1..3 h")
    design = optimize(ship, catalog, [req]).design
    assert design.feasible
    base = _with(ship, catalog, [p.index for p in design.parts])
    for p, part in zip(design.parts, catalog.parts):
        grown = base.with_sources(replace(s, value=p.max_value) if s.name == part.sources[0] else s
                                  for s in base.sources)
        _, refined = dense_maximum(grown, req)
        assert refined == pytest.approx(req.limit, rel=1e-8), p.part


def test_window_rows_equal_the_gate_on_its_grid(ship):
    # each row is the requirement's squared ratio at its time, linear in the squared magnitudes: the rows of
    # a design equal the window's values on the grid from a budget run of that design
    from windowhelpers import requirement_values

    catalog = _catalog(ship, [("pendulum bias", [(0.5, 1), (2.0, 0)]), ("gyro drift", [(0.7, 1), (1.5, 0)])])
    req = parse_requirement("nav_error <= 1 nmi/h over 1..3 h")
    lin = linear_budget(ship, catalog, [req])
    m = np.array([catalog.parts[0].grades[1].value, catalog.parts[1].grades[0].value])
    design = _with(ship, catalog, [1, 0])
    want = requirement_values(design, req, lin.times)
    assert np.allclose(req.limit * np.sqrt(lin.row_ratios(m)), want, rtol=1e-10, atol=0)


def test_horizontal_cep_window_equals_exhaustive(survey):
    draws = [("gyro bias x", [(0.5, 9), (1.0, 4), (2.0, 1)]), ("pendulum bias y", [(0.3, 7), (3.0, 0)])]
    catalog = _catalog(survey, draws)
    for text in ("horizontal CEP50 <= 0.45 nmi over 0..2 h", "horizontal 2DRMS <= 1.1 nmi over 1..2 h"):
        reqs = [parse_requirement(text)]
        got = optimize(survey, catalog, reqs).design
        want = _exhaustive(survey, catalog, reqs)
        assert want is not None and got.cost == want, text
        assert _dense_ok(_with(survey, catalog, [p.index for p in got.parts]), reqs[0])


def test_cost_curves_meet_the_window(ship):
    catalog = parse_catalog({"parts": [
        {"name": "pendulum bias", "cost_curve": {"a": 2.0, "b": 1.0, "unit": "20 ug", "min": "1 ug", "max": "200 ug"}},
        {"name": "gyro drift", "cost_curve": {"a": 5.0, "b": 1.5, "unit": "0.003 deg/h", "min": "1e-4 deg/h",
                                         "max": "0.1 deg/h"}}]}, ship)
    req = parse_requirement("nav_error <= 0.15 nmi over 1..3 h")
    design = optimize(ship, catalog, [req]).design
    assert design.feasible
    chosen = ship.with_sources(replace(s, value={p.part: p.value for p in design.parts}.get(s.name, s.value))
                               for s in ship.sources)
    assert evaluate(chosen, [req]).passed and _dense_ok(chosen, req)


#: The ship model of :func:`_quiet` as a file.
QUIET_SHIP = SHIP.replace('value = "0.003 deg/h"', 'value = "0.0006 deg/h"')

SHIP_PARTS = '''[[parts]]
name = "pendulum bias"
grades = [{ name = "A", value = "60 ug", cost = 1 }, { name = "B", value = "20 ug", cost = 4 },
          { name = "C", value = "5 ug", cost = 10 }]

[[parts]]
name = "gyro drift"
grades = [{ name = "A", value = "0.01 deg/h", cost = 2 }, { name = "B", value = "0.003 deg/h", cost = 5 },
          { name = "C", value = "0.0005 deg/h", cost = 12 }]

[[parts]]
name = "velocity step"
grades = [{ name = "A", value = "4 m/s", cost = 0 }, { name = "B", value = "1 m/s", cost = 3 },
          { name = "C", value = "0.2 m/s", cost = 8 }]
'''


def test_cli_window_write_model_and_gate_passes(tmp_path, ship):
    model = tmp_path / "ship.toml"
    model.write_text(QUIET_SHIP)
    parts = tmp_path / "parts.toml"
    parts.write_text(SHIP_PARTS)
    out = tmp_path / "chosen.toml"
    reqs = ["nav_error <= 0.2 nmi over 20..60 min", "nav_error <= 0.3 nmi/h over 30 min..6 h"]
    r = run("optimize", model, "--catalog", parts, *sum((["--require", q] for q in reqs), []),
            "--write-model", out, "--format", "json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    cat = load_catalog(str(parts), ship)
    want = _exhaustive(ship, cat, [parse_requirement(q) for q in reqs])
    assert doc["design"]["cost"] == want
    gate = run("gate", out, "--format", "json")
    assert gate.returncode == 0, gate.stdout + gate.stderr
    written = load(out)
    for q in reqs:
        assert _dense_ok(written, parse_requirement(q))


def test_cli_infeasible_window_names_the_requirement_and_the_best(tmp_path):
    model = tmp_path / "ship.toml"
    model.write_text(QUIET_SHIP)
    parts = tmp_path / "parts.toml"
    parts.write_text(SHIP_PARTS)
    r = run("optimize", model, "--catalog", parts, "--require", "nav_error <= 0.01 nmi over 1..3 h")
    assert r.returncode == 1
    line = r.stderr.strip().splitlines()[-1]
    assert "nav_error <= 0.01 nmi over 1..3 h" in line and "the best grades give" in line
    best = float(line.split("the best grades give")[1].split()[0])
    # the best that can be had is the window's exact maximum with every part at its best grade
    ship = loads(QUIET_SHIP)
    catalog = load_catalog(str(parts), ship)
    best_of = {p.name: min(abs(g.value) for g in p.grades) for p in catalog.parts}
    top = ship.with_sources(replace(s, value=best_of.get(s.name, s.value)) for s in ship.sources)
    _, refined = dense_maximum(top, parse_requirement("nav_error <= 0.01 nmi over 1..3 h"))
    assert best == pytest.approx(refined, rel=1e-5)


def test_pareto_front_of_a_window_each_point_exhaustive_and_where_its_maximum_is(ship):
    draws = [("pendulum bias", [(0.5, 20), (1.0, 8), (2.0, 1)]), ("gyro drift", [(0.3, 30), (1.0, 10), (3.0, 2)])]
    catalog = _catalog(ship, draws)
    req = parse_requirement("nav_error <= 250 m over 20..60 min")
    result = optimize(ship, catalog, [req], pareto=(0.6, 1.0, 1.6))
    for d in result.pareto:
        scaled = [replace(req, limit=req.limit * d.factor)]
        want = _exhaustive(ship, catalog, scaled)
        assert d.feasible == (want is not None) and (want is None or d.cost == want), d.factor
        if d.feasible:      # the time of the largest value is the gate's
            gate = evaluate(_with(ship, catalog, [p.index for p in d.parts]), scaled).checks[0]
            assert d.checks[0].time == pytest.approx(gate.time, abs=1e-6)
            assert 20 * 60 < d.checks[0].time < 60 * 60
