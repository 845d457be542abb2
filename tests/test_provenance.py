"""Provenance on every JSON output: version, the model file's SHA-256, and the resolved model, which
written back as a model file reproduces the same numbers (bit for bit)."""

import dataclasses
import hashlib
import json
import pathlib

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from errbudget.engine.budget import run_budget
from errbudget.errors import InputError
from errbudget.model.modelfile import load, load_default, loads, shipped_models
from errbudget import version
from errbudget.provenance import model_of_document, provenance, resolved_model, resolved_toml

from clihelpers import run
from hypothesis_profiles import examples

ROOT = pathlib.Path(__file__).resolve().parent.parent
MODELS = sorted((ROOT / "models").glob("*.toml"))
TIMES = [600.0, 3600.0, 14400.0]


def _budget_json(*args):
    r = run("budget", *args, "--format", "json")
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def _numbers(doc):
    return doc["total_rms_rad"], [(s["name"], s["rms_rad"], s.get("response_rad")) for s in doc["sources"]]


@pytest.mark.parametrize("path", MODELS, ids=lambda p: p.stem)
def test_sha256_is_the_files_bytes(path):
    # oracle: hashlib over the bytes read here, independently of the loader
    assert load(path).sha256 == hashlib.sha256(path.read_bytes()).hexdigest()


def test_default_model_has_its_files_hash_and_path():
    doc = _budget_json()
    shipped = shipped_models()["type1-paper"]
    assert doc["provenance"]["model_sha256"] == hashlib.sha256(shipped.read_bytes()).hexdigest()
    assert doc["provenance"]["model_path"] == str(shipped)
    assert doc["provenance"]["errbudget_version"] == version()
    assert list(doc["provenance"]) == ["errbudget_version", "model_path", "model_sha256", "resolved_model"]


def test_loads_hashes_the_text_and_a_bom_counts():
    text = (ROOT / "models" / "type1-paper.toml").read_text()
    assert loads(text).sha256 == hashlib.sha256(text.encode()).hexdigest()
    assert loads("\ufeff" + text).sha256 != loads(text).sha256


@pytest.mark.parametrize("path", MODELS, ids=lambda p: p.stem)
def test_round_trip_through_the_cli_reproduces_the_numbers(path, tmp_path):
    first = _budget_json(str(path), "--at", "10min,1h,4h")
    again = tmp_path / "again.toml"
    again.write_text(resolved_toml(first["provenance"]["resolved_model"]))
    second = _budget_json(str(again), "--at", "10min,1h,4h")
    assert _numbers(second) == _numbers(first)          # exactly: same floats
    assert _without_texts(second) == _without_texts(first)
    assert second["provenance"]["model_sha256"] == hashlib.sha256(again.read_bytes()).hexdigest()


def _without_texts(doc):
    """The resolved model without the requirements' texts and the file's units (written back as SI numbers, not
    as the user wrote them)."""
    resolved = json.loads(json.dumps(doc["provenance"]["resolved_model"]))
    resolved.pop("file_units", None)
    for r in resolved.get("requirements", ()):
        r.pop("text", None)
    return resolved


def test_model_of_document_loads_the_recorded_model():
    doc = _budget_json("type2-paper")
    m = model_of_document(doc)
    assert [s.value for s in m.sources] == [s.value for s in load(shipped_models()["type2-paper"]).sources]
    with pytest.raises(InputError, match="provenance.resolved_model"):
        model_of_document({"model": "x"})


def test_resolved_model_is_si_and_complete():
    m = load(ROOT / "models" / "type1-3axis.toml")
    r = resolved_model(m)
    assert r["earth"]["latitude"] == pytest.approx(59.35 * 3.141592653589793 / 180, rel=1e-15)
    assert r["units"]["earth.latitude"] == "rad" and r["units"]["gyro.angular_momentum"] == "kg*m**2/s"
    assert r["gyro"]["angular_momentum"] == pytest.approx(1e5 * 1e-3 * 1e-4, rel=1e-15)   # 1e5 g cm^2/s
    friction = next(s for s in r["sources"] if s["name"] == "pendulum friction x")
    assert friction["value"] == pytest.approx(50e-7, rel=1e-15) and friction["value_unit"] == "N*m"   # 50 dyn cm
    assert {"alignment", "motion", "requirements"} <= set(r)
    assert json.loads(json.dumps(r, allow_nan=False)) == r
    assert provenance(None)["resolved_model"] is None


def test_mass_and_displacement_resolve_to_the_unbalance():
    text = (ROOT / "models" / "type1-paper.toml").read_text()
    m = load(ROOT / "models" / "type1-paper.toml")
    start = text.index("[pendulum]")
    end = text.index("\n[", start + 1)
    custom = text[:start] + '[pendulum]\nmass = "2 kg"\ndisplacement = "0.1 m"\nradius_of_gyration = "0.05 m"\n' + \
        text[end:]
    c = loads(custom)
    r = resolved_model(c)
    assert r["pendulum"] == {"unbalance": pytest.approx(0.2, rel=1e-15), "moment_of_inertia": pytest.approx(5e-3)}
    again = loads(resolved_toml(r))
    assert again.pendulum == c.pendulum and [s.value for s in again.sources] == [s.value for s in c.sources]
    assert m.sha256 != c.sha256


@settings(max_examples=examples(6))
@given(name=st.sampled_from(sorted(shipped_models())), scale=st.floats(0.3, 3.0),
       mistuning=st.floats(-1e-3, 1e-3), radius=st.floats(6.3e6, 6.5e6))
def test_round_trip_of_perturbed_models_reproduces_the_budget(name, scale, mistuning, radius):
    base = load(shipped_models()[name])
    m = dataclasses.replace(base, tuning=dataclasses.replace(base.tuning, mistuning=mistuning),
                            earth=dataclasses.replace(base.earth, radius=radius),
                            sources=tuple(s.scaled(scale) if i % 2 == 0 else s for i, s in enumerate(base.sources)))
    again = loads(resolved_toml(resolved_model(m)))
    assert again.earth == m.earth and again.tuning == m.tuning and again.gyro == m.gyro
    assert [(s.name, s.value, s.correlation_time) for s in again.sources] == \
        [(s.name, s.value, s.correlation_time) for s in m.sources]
    a, b = run_budget(m, TIMES), run_budget(again, TIMES)
    assert (a.total_rms == b.total_rms).all()
    assert all((x.rms == y.rms).all() for x, y in zip(a.contributions, b.contributions))


def test_resolved_toml_refuses_what_is_not_a_resolved_model():
    with pytest.raises(InputError, match="resolved model"):
        resolved_toml({"name": "x"})


def _json_of(*args, tmp_path):
    out = tmp_path / "out.json"
    r = run(*args, "--format", "json", "-o", str(out))
    assert r.returncode == 0, r.stderr
    return json.loads(out.read_text())


@pytest.mark.parametrize("args", [
    ("budget", "type2-paper", "--at", "1h"),
    ("allocate", "type1-paper", "--require", "nav_error <= 1 nmi @ 1 h"),
    ("sweep", "type1-paper", "--vary", "tuning.mistuning=1e-3,1e-2", "--metric", "nav_error @ 1 h"),
    ("align", "type2-paper", "--method", "classical", "--duration", "2min"),   # montecarlo: test_xlsx.py
], ids=lambda a: a[0])
def test_every_json_output_has_the_provenance(args, tmp_path):
    doc = _json_of(*args, tmp_path=tmp_path)
    path = shipped_models()[args[1]]
    assert doc["provenance"]["model_sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
    assert doc["provenance"]["resolved_model"] == resolved_model(load(path))
    assert list(doc)[-1] == "provenance"


def test_aligned_budget_records_the_input_model():
    doc = _budget_json("type1-paper", "--aligned", "--at", "1h")
    assert doc["provenance"]["resolved_model"] == resolved_model(load_default())


def test_gate_json_has_each_models_provenance_and_it_reproduces_the_verdict(tmp_path):
    paths = [p for name, p in sorted(shipped_models().items()) if "3axis" in name]
    res = run("gate", *map(str, paths), "--format", "json")
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    assert doc["provenance"]["model_path"] is None and doc["provenance"]["errbudget_version"] == version()
    for path, entry in zip(paths, doc["models"]):
        prov = entry["provenance"]
        assert prov["model_sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
        again = tmp_path / f"{entry['model']}.toml"
        again.write_text(resolved_toml(prov["resolved_model"]), encoding="utf-8")
        one = json.loads(run("gate", str(again), "--format", "json").stdout)
        def numbers(resolved):   # a requirement's text comes back in SI words ("1852.0 m" for "1 nmi")
            return {**{k: v for k, v in resolved.items() if k != "file_units"},   # written back in SI units
                    "requirements": [{k: v for k, v in r.items() if k != "text"}
                                     for r in resolved.get("requirements", [])]}
        assert numbers(one["provenance"]["resolved_model"]) == numbers(prov["resolved_model"])
        mine = [r for r in doc["requirements"] if r["model"] == entry["model"]]
        assert [r["predicted_si"] for r in one["requirements"]] == [r["predicted_si"] for r in mine]


def test_round_trip_keeps_force_axis_statistics_rates_and_the_wgs84_earth(tmp_path):
    """What this session added to the model file comes back from the provenance: the ellipsoid (its derived
    keys not given again), a g-sensitive drift's force axis, a horizontal rate requirement."""
    path = tmp_path / "mine.toml"
    path.write_text('''name = "mine"
mechanisation = "type2-3axis"
[earth]
model = "wgs84"
latitude = "48.1 deg"
[gyro]
angular_momentum = "1e5 g*cm^2/s"
float_inertia = "1000 g*cm^2"
coupling = "iii"
[[sources]]
name = "g drift"
acts_on = "gyro_g_drift"
axis = "x"
force_axis = "z"
kind = "random_constant"
value = "0.002 deg/h/g0"
[[sources]]
name = "bias y"
acts_on = "float_torque"
axis = "y"
kind = "random_constant"
value = "0.005 dph"
[[requirements]]
output = "horizontal"
statistic = "CEP95"
limit = "1 nmi/h"
time = "8 h"
''', encoding="utf-8")
    first = run("gate", str(path), "--format", "json")
    assert first.returncode in (0, 1), first.stderr
    doc = json.loads(first.stdout)
    again = tmp_path / "again.toml"
    again.write_text(resolved_toml(doc["provenance"]["resolved_model"]), encoding="utf-8")
    second = json.loads(run("gate", str(again), "--format", "json").stdout)
    assert [(r["statistic"], r["limit_si"], r["predicted_si"]) for r in second["requirements"]] == \
        [(r["statistic"], r["limit_si"], r["predicted_si"]) for r in doc["requirements"]]
    assert doc["requirements"][0]["limit_si_unit"] == "m/s"
    a = json.loads(run("budget", str(path), "--format", "json").stdout)
    b = json.loads(run("budget", str(again), "--format", "json").stdout)
    assert a["total_rms_m"] == b["total_rms_m"] and a["sources"] == b["sources"]
