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

import numpy as np

import pytest
from clihelpers import run
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis_profiles import examples
from windowhelpers import SHIP, SURVEY

from errbudget.ci.gate import ErrorSource, evaluate
from errbudget.design.filtered_allocation import filter_prediction
from errbudget.design.optimize import optimize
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


#: Windows on the sawtooth of fixes every hour: the tops before the fixes at 2 h and 3 h inside, a Schuler hump
#: between fixes, a rate.
FILTER_WINDOWS = ("nav_error <= {L:.5g} m over 1..3 h", "nav_error <= {L:.5g} m over 70..110 min",
                  "nav_error <= {R:.5g} m/h over 30 min..3 h")


@settings(max_examples=examples(6), deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data(), limit=st.floats(60.0, 400.0), which=st.sampled_from(FILTER_WINDOWS))
def test_filtered_window_equals_exhaustive_search_on_random_catalogs(ship, data, limit, which):
    names = [s.name for s in ship.sources]
    chosen = data.draw(st.permutations(names))[:2]
    draws = [(n, [(data.draw(st.floats(0.1, 5.0)), data.draw(st.integers(0, 50)))
                  for _ in range(data.draw(st.integers(2, 3)))]) for n in chosen]
    catalog = _catalog(ship, draws)
    reqs = [parse_requirement(which.format(L=limit, R=limit / 1.5))]
    got = optimize(ship, catalog, reqs, filtered=filter_prediction(ship)).design
    want = _exhaustive(ship, catalog, reqs)
    assert got.feasible == (want is not None)
    if want is None:
        return
    assert got.cost == want
    gate = evaluate(_with(ship, catalog, [p.index for p in got.parts]), reqs,
                    source=ErrorSource("filter", design=ship)).checks[0]
    assert gate.passed
    assert got.checks[0].predicted == pytest.approx(gate.predicted, rel=1e-12)
    assert got.checks[0].time == pytest.approx(gate.time, abs=1e-6)


def test_filtered_window_cutting_planes_on_a_coarse_grid(ship, monkeypatch):
    # rows only at the fix times (the sawtooth's tops): a Schuler hump between fixes is missed by them and
    # found by the filter's exact window search; the answer is still the exhaustive one
    from errbudget.design import optimize as optimize_module

    catalog = _catalog(ship, [("pendulum bias", [(0.3, 20), (1.0, 8), (3.0, 1)]),
                              ("gyro drift", [(0.3, 30), (1.0, 10), (3.0, 2)])])
    reqs = [parse_requirement("nav_error <= 200 m over 70..110 min")]
    monkeypatch.setattr(optimize_module, "window_grid", lambda model, r, **kw: np.array([r.start, 2 * 3600.0]))
    got = optimize(ship, catalog, reqs, filtered=filter_prediction(ship)).design
    assert got.cost == _exhaustive(ship, catalog, reqs)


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


def test_cli_filtered_window_write_model_and_gate_filter_passes(tmp_path):
    model = tmp_path / "ship.toml"
    model.write_text(SHIP)
    parts = tmp_path / "parts.toml"
    parts.write_text(PARTS)
    out = tmp_path / "chosen.toml"
    req = "nav_error <= 180 m over 1..3 h"
    r = run("optimize", model, "--catalog", parts, "--fix", SHIP_FIX, "--require", req, "--write-model", out,
            "--format", "json")
    assert r.returncode == 0, r.stderr
    ship = _aided(loads(SHIP), SHIP_FIX)
    want = _exhaustive(ship, load_catalog(str(parts), ship), [parse_requirement(req)])
    doc = json.loads(r.stdout)["design"]
    assert want is not None and doc["cost"] == want
    gate = run("gate", "--filter", "--design", model, out, "--format", "json")
    assert gate.returncode == 0, gate.stdout + gate.stderr
    check = json.loads(gate.stdout)["requirements"][0]
    assert check["predicted_si"] == doc["requirements"][0]["predicted"]
    assert check["time_of_max_s"] == doc["requirements"][0]["time_of_max_s"]


def test_cli_write_model_keeps_the_models_own_fixes(tmp_path):
    """A model with [[fixes]], optimized on its budget (no --filter): the written file is the whole model,
    its fixes included (it was refused before: "would be lost"), so ``gate --filter`` on it judges the
    fixes of the file the user wrote. Oracle: the fixes parsed from that file, and the filter gate on the
    original model with the chosen grades put in by hand."""
    model = tmp_path / "ship.toml"
    model.write_text(SHIP + "\n[[fixes]]\noutputs = [\"nav_error\"]\nsd = \"20 m\"\ninterval = \"1 h\"\n")
    parts = tmp_path / "parts.toml"
    parts.write_text(PARTS)
    out = tmp_path / "chosen.toml"
    r = run("optimize", model, "--catalog", parts, "--require", "nav_error <= 5 km @ 3 h", "--write-model", out,
            "--format", "json")
    assert r.returncode == 0, r.stderr
    def numbers(path):
        return [(f.outputs, f.sd, f.sd_is_length, f.interval, f.start) for f in load(path).extra["fixes"]]
    assert numbers(out) == numbers(model) == [(("nav_error",), 20.0, True, 3600.0, 3600.0)]
    chosen = {p["part"]: p for p in json.loads(r.stdout)["design"]["parts"]}
    head = out.read_text().split("name =")[0]                     # the choice in the catalog's own words
    for part, grades in (("pendulum bias", ("100 ug", "20 ug", "5 ug")), ("gyro drift", ("0.03 deg/h", "0.003 deg/h",
                                                                                     "0.0005 deg/h"))):
        text = grades[chosen[part]["index"]]
        assert f"#   {part}: grade {chosen[part]['grade']} = {text} (cost" in head
    chosen = load(out)
    by_hand = load(model).with_sources(replace(s, value=c.value) for s, c in zip(load(model).sources, chosen.sources))
    want = evaluate(by_hand, [parse_requirement("nav_error <= 150 m @ 2.5 h")], source=ErrorSource("filter"))
    gate = run("gate", "--filter", out, "--require", "nav_error <= 150 m @ 2.5 h", "--format", "json")
    assert gate.returncode == 1, gate.stderr                    # --require adds to the file's requirement
    rows = {row["text"]: row for row in json.loads(gate.stdout)["requirements"]}
    assert rows["nav_error <= 150 m @ 2.5 h"]["predicted_si"] == want.checks[0].predicted
    assert rows["nav_error <= 150 m @ 2.5 h"]["holds"] is False
