"""optimize --filter: the cheapest grades for requirements on the actual error of the fix-aided onboard filter,
its design fixed (the model as given, or --design; --design-omit).

Oracle: an exhaustive search over every combination of grades, each put into the truth model and judged
by the gate on the filtered error with the same fixed design (errbudget.ci.gate.evaluate with
ErrorSource("filter"): its own filter run per combination), on random catalogs (hypothesis) and on a
three-axis model with horizontal statistics; the written model checked by ``errbudget gate --filter``.
Models written here (windowhelpers), not shipped ones.
"""

import itertools
import json
from dataclasses import replace

import pytest
from clihelpers import run
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis_profiles import examples
from windowhelpers import SHIP, SURVEY

from errbudget.ci.gate import ErrorSource, evaluate
from errbudget.design.filtered_allocation import filter_prediction
from errbudget.design.optimize import optimize
from errbudget.errors import RequirementError
from errbudget.model.catalog import load_catalog, parse_catalog
from errbudget.model.fixes import parse_fix
from errbudget.model.modelfile import load, loads
from errbudget.model.requirements import parse_requirement

SHIP_FIX = "nav_error 20 m every 1 h"
SURVEY_FIX = "north,east 30 m every 1 h"


def _aided(model, fix):
    return replace(model, extra={**model.extra, "fixes": (parse_fix(fix),)})


@pytest.fixture(scope="module")
def ship():
    return _aided(loads(SHIP), SHIP_FIX)


@pytest.fixture(scope="module")
def survey():
    return _aided(loads(SURVEY), SURVEY_FIX)


def _with(model, catalog, choice):
    values = {s: part.grades[g].value for part, g in zip(catalog.parts, choice) for s in part.sources}
    return model.with_sources(replace(s, value=values[s.name]) if s.name in values else s for s in model.sources)


def _exhaustive(model, catalog, reqs, *, omit=()):
    """Cheapest cost over every combination whose filtered error the gate passes, the onboard filter
    designed from ``model`` as given (None: none passes)."""
    source = ErrorSource("filter", design=model, omit=tuple(omit))
    best = None
    for choice in itertools.product(*(range(len(p.grades)) for p in catalog.parts)):
        cost = sum(p.grades[g].cost for p, g in zip(catalog.parts, choice))
        if best is not None and cost >= best:
            continue
        if evaluate(_with(model, catalog, choice), reqs, source=source).passed:
            best = cost
    return best


def _catalog(model, draws):
    from errbudget.model.source_values import source_units

    parts = []
    for name, grades in draws:
        s = model.source(name)
        unit = source_units(s.acts_on, s.kind)[0]
        parts.append({"name": name, "grades": [{"name": f"g{j}", "value": f"{s.value * f!r} {unit}", "cost": c}
                                               for j, (f, c) in enumerate(grades)]})
    return parse_catalog({"parts": parts}, model)


@settings(max_examples=examples(8), deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data(), limit=st.floats(60.0, 400.0))
def test_filtered_equals_exhaustive_search_on_random_catalogs(ship, data, limit):
    # between fixes (2.5 h) and at a fix time (3 h: just before the fix, the top of the sawtooth)
    names = [s.name for s in ship.sources]
    chosen = data.draw(st.permutations(names))[:data.draw(st.integers(2, 3))]
    draws = [(n, [(data.draw(st.floats(0.1, 5.0)), data.draw(st.integers(0, 50)))
                  for _ in range(data.draw(st.integers(2, 3)))]) for n in chosen]
    catalog = _catalog(ship, draws)
    reqs = [parse_requirement(f"nav_error <= {limit:.5g} m @ 2.5 h"),
            parse_requirement(f"nav_error <= {1.2 * limit:.5g} m @ 3 h")]
    got = optimize(ship, catalog, reqs, filtered=filter_prediction(ship)).design
    want = _exhaustive(ship, catalog, reqs)
    assert got.feasible == (want is not None)
    if want is None:
        assert got.failing
        return
    assert got.cost == want
    gate = evaluate(_with(ship, catalog, [p.index for p in got.parts]), reqs,
                    source=ErrorSource("filter", design=ship))
    assert gate.passed
    for c, g in zip(got.checks, gate.checks):      # the values optimize reports are the gate's
        assert c.predicted == pytest.approx(g.predicted, rel=1e-9)


def test_the_filtered_answer_is_not_the_free_inertial_one(ship):
    # the fixes bound the error: a requirement the free-inertial budget needs the best grades for is met
    # by cheap ones on the filtered error
    catalog = _catalog(ship, [("pendulum bias", [(0.2, 10), (1.0, 2), (4.0, 0)]),
                              ("gyro drift", [(0.2, 10), (1.0, 2), (4.0, 0)])])
    reqs = [parse_requirement("nav_error <= 150 m @ 2.5 h")]
    filtered = optimize(ship, catalog, reqs, filtered=filter_prediction(ship)).design
    free = optimize(ship, catalog, reqs).design
    assert filtered.feasible and filtered.cost == _exhaustive(ship, catalog, reqs)
    assert not free.feasible or free.cost > filtered.cost


def test_horizontal_statistics_with_an_omitted_source_equal_exhaustive(survey):
    # a CEP50 (exact CEP rows, monotone cuts) and a 2DRMS on the three-axis model, the onboard filter not
    # modelling the gyro noise
    draws = [("gyro noise y", [(0.3, 9), (1.0, 4), (3.0, 1)]), ("pendulum bias y", [(0.3, 7), (1.0, 3), (3.0, 0)])]
    catalog = _catalog(survey, draws)
    omit = ("gyro noise y",)
    reqs = [parse_requirement("horizontal CEP50 <= 500 m @ 2.5 h"), parse_requirement("horizontal 2DRMS <= 2 km @ 3 h")]
    got = optimize(survey, catalog, reqs, filtered=filter_prediction(survey, omit=omit)).design
    want = _exhaustive(survey, catalog, reqs, omit=omit)
    assert want is not None and got.cost == want
    assert evaluate(_with(survey, catalog, [p.index for p in got.parts]), reqs,
                    source=ErrorSource("filter", design=survey, omit=omit)).passed


def test_a_window_on_the_filtered_error_is_refused(ship):
    catalog = _catalog(ship, [("gyro drift", [(1.0, 1)])])
    with pytest.raises(RequirementError, match="one time"):
        optimize(ship, catalog, [parse_requirement("nav_error <= 1 nmi over 0..3 h")],
                 filtered=filter_prediction(ship))


PARTS = '''[[parts]]
name = "pendulum bias"
grades = [{ name = "A", value = "100 ug", cost = 1 }, { name = "B", value = "20 ug", cost = 4 },
          { name = "C", value = "5 ug", cost = 10 }]

[[parts]]
name = "gyro drift"
grades = [{ name = "A", value = "0.03 deg/h", cost = 2 }, { name = "B", value = "0.003 deg/h", cost = 5 },
          { name = "C", value = "0.0005 deg/h", cost = 12 }]
'''


def test_cli_filtered_write_model_and_gate_filter_passes(tmp_path):
    model = tmp_path / "ship.toml"
    model.write_text(SHIP)
    parts = tmp_path / "parts.toml"
    parts.write_text(PARTS)
    out = tmp_path / "chosen.toml"
    reqs = ["nav_error <= 150 m @ 2.5 h", "nav_error <= 200 m @ 3 h"]
    r = run("optimize", model, "--catalog", parts, "--fix", SHIP_FIX, *sum((["--require", q] for q in reqs), []),
            "--write-model", out, "--format", "json")
    assert r.returncode == 0, r.stderr
    ship = _aided(loads(SHIP), SHIP_FIX)
    want = _exhaustive(ship, load_catalog(str(parts), ship), [parse_requirement(q) for q in reqs])
    assert want is not None and json.loads(r.stdout)["design"]["cost"] == want
    assert f"errbudget gate --filter --design {model} {out}" in r.stderr
    gate = run("gate", "--filter", "--design", model, out)       # the written [[fixes]], the fixed design
    assert gate.returncode == 0, gate.stdout + gate.stderr
    assert load(out).extra["fixes"][0].interval == 3600.0
