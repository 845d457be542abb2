"""Model files: defaults, alternatives, and one-line errors naming file, key and expectation."""

import math
import pathlib
import re

import pytest

from errbudget.errors import InputError
from errbudget.model.alignment import ALIGNMENT_KEYS
from errbudget.model.fixes import FIX_KEYS
from errbudget.model.keytable import Key
from errbudget.model.modelfile import SCHEMA, SOURCE_KEYS, load, loads
from errbudget.model.output import OUTPUT_KEYS
from errbudget.model.parameters import Earth, Gyro, Pendulum, Platform, Tuning
from errbudget.model.requirements import REQUIREMENT_KEYS
from errbudget.plant.kinematics import MOTION_KEYS
from errbudget.plant.voyage import LEG_KEYS

from modelhelpers import make, model_text

ROOT = pathlib.Path(__file__).resolve().parents[1]
DRIFT = {"name": "d", "acts_on": "float_torque", "kind": "random_constant", "value": "0.01 deg/h"}


def test_defaults_are_the_reports_numbers():
    m = make("type1", [DRIFT])
    assert m.earth == Earth() and m.earth.radius == 6.4e6 and m.earth.gravity == 9.8
    assert m.pendulum == Pendulum() and m.pendulum.unbalance == 0.2 and m.pendulum.moment_of_inertia == 1e-2
    assert m.tuning == Tuning() and m.platform == Platform() and m.gyro == Gyro()
    assert m.platform.bandwidth == 100.0 and m.platform.damping == 0.7


def test_mass_displacement_and_radius_of_gyration():
    m = make("type1", [DRIFT], pendulum={"mass": "0.5 kg", "displacement": "1 cm", "radius_of_gyration": "10 cm"})
    assert m.pendulum.unbalance == pytest.approx(0.005)
    assert m.pendulum.moment_of_inertia == pytest.approx(0.5 * 0.01)


def test_float_torque_as_torque_is_divided_by_H():
    m = make("type2", [{**DRIFT, "value": "1 dyn*cm"}], gyro={"angular_momentum": "1e5 g*cm^2/s"})
    s = m.sources[0]
    assert s.value == pytest.approx(1e-7 / 1e-2)
    assert s.unit == "dyn*cm" and s.value / s.unit_scale == pytest.approx(1.0)


def test_quality_figure_spelling():
    m = make("type1", [{**DRIFT, "kind": "white", "value": "0.001 deg/sqrt(h)"}])
    assert m.sources[0].value == pytest.approx(0.001 * math.pi / 180 / 60)
    assert m.sources[0].unit == "deg/sqrt(h)"


@pytest.mark.parametrize("sections, sources, pattern", [
    ({"pendulum": {"mass": "-0.5 kg", "displacement": "1 cm"}}, [DRIFT],
     r"^test.toml: pendulum.mass: expected a positive value, found '-0.5 kg'$"),
    ({"earth": {"gravity": "9.8 m/s"}}, [DRIFT], r"^test.toml: earth.gravity: expected 'm/s\*\*2', found '9.8 m/s'"),
    ({"earth": {"radius": 6.4e6}}, [DRIFT], r"^test.toml: earth.radius: expected a quantity with a unit"),
    ({"tuning": {"lagg": "1 s"}}, [DRIFT], r"^test.toml: tuning.lagg: unknown key; expected one of mistuning, lag$"),
    ({}, [{**DRIFT, "kind": "pink"}], r"^test.toml: sources.d.kind: expected one of 'deterministic'.*found 'pink'$"),
    ({}, [{**DRIFT, "acts_on": "accelerometer"}], r"^test.toml: sources.d.acts_on: expected one of .*found 'accelerometer'$"),
    ({}, [{**DRIFT, "value": "1 Hz"}], r"^test.toml: sources.d.value: expected 'rad/s' or 'N\*m', found '1 Hz'"),
    ({}, [{**DRIFT, "value": "-1 deg/h"}], r"^test.toml: sources.d.value: expected a magnitude >= 0"),
    ({}, [{**DRIFT, "kind": "gauss_markov"}], r"^test.toml: sources.d.correlation_time: missing key"),
    ({}, [{k: v for k, v in DRIFT.items() if k != "value"}], r"^test.toml: sources\[0\].value: missing key 'value'"),
    ({}, [DRIFT, DRIFT], r"^test.toml: sources.d.name: duplicate source name"),
    ({"tuning": {"mistuning": 3.0}}, [DRIFT], r"^test.toml: tuning.mistuning: expected -1 < value < 1, found"),
    ({"tuning": {"mistuning": -1.0}}, [DRIFT], r"^test.toml: tuning.mistuning: expected -1 < value < 1, found"),
    ({"gyro": {"coupling": "iv"}}, [DRIFT], r"^test.toml: gyro.coupling: expected one of 'i', 'ii', 'iii', found 'iv'$"),
    ({"pendulum": {"unbalance": "1e-3 kg*m", "moment_of_inertia": "9e3 kg*m^2"}}, [DRIFT], r"^test.toml: pendulum.moment_of_inertia: expected m r h > J_P"),
    ({}, [{**DRIFT, "axis": "x"}], r"^test.toml: sources.d.axis: a type1 source takes no axis"),
    ({}, [{"name": "v", "acts_on": "velocity_step", "kind": "white", "value": "1 m/s*s^0.5"}],
     r"^test.toml: sources.v.kind: a velocity_step is a step"),
])
def test_bad_input_is_one_line_naming_file_and_key(sections, sources, pattern):
    with pytest.raises(InputError) as info:
        make("type1", sources, **sections)
    msg = str(info.value)
    assert "\n" not in msg
    assert re.search(pattern, msg), msg
    assert isinstance(info.value, ValueError)


def test_missing_top_level_keys():
    with pytest.raises(InputError, match=r"^m.toml: mechanisation: missing key"):
        loads('name = "x"\nsources = []\n', source="m.toml")
    with pytest.raises(InputError, match=r"^m.toml: mechanisation: expected one of 'type1'"):
        loads('name = "x"\nmechanisation = "type3"\nsources = []\n', source="m.toml")
    with pytest.raises(InputError, match=r"^m.toml: not valid TOML"):
        loads('name = = "x"\n', source="m.toml")


def test_unreadable_file(tmp_path):
    with pytest.raises(InputError, match=r"nope.toml: cannot read the model file"):
        load(tmp_path / "nope.toml")


def test_every_key_is_documented():
    doc = (ROOT / "docs" / "model-file.md").read_text(encoding="utf-8")
    for section, keys in SCHEMA.items():
        for key in keys:
            assert f"`{section}.{key}`" in doc, f"{section}.{key} missing from docs/model-file.md"
    for key in SOURCE_KEYS:
        assert f"`sources.{key}`" in doc, f"sources.{key} missing from docs/model-file.md"


def test_every_range_is_documented():
    # each row of the keys table states the range the schema checks, in the schema's own words
    doc = (ROOT / "docs" / "model-file.md").read_text(encoding="utf-8")
    rows = {m[0]: m[1] for m in re.findall(r"^\| `([a-z_]+\.[a-z_]+)` \| [^|]* \| ([^|]*) \|", doc, re.M)}
    for section, keys in SCHEMA.items():
        for key, spec in keys.items():
            if spec.units:
                assert spec.minimum is not None and spec.maximum is not None, f"{section}.{key} has no range"
                assert rows.get(f"{section}.{key}", "").strip() == spec.range_text(), (
                    f"{section}.{key}: docs say {rows.get(f'{section}.{key}')!r}, schema {spec.range_text()!r}")
    tau = SOURCE_KEYS["correlation_time"]
    assert f"`sources.correlation_time`: {tau.minimum:g} s to {tau.maximum:g} s" in doc
    from errbudget.model.modelfile import MAX_FILE_SIZE, MAX_SPEED_FRACTION, SOURCE_LIMITS
    from errbudget.units import MAX_TIME

    assert f"{MAX_TIME:g} s" in doc and MAX_FILE_SIZE == 1 << 20 and "1 MiB" in doc
    assert f"{MAX_SPEED_FRACTION:g} √(r g)" in doc
    for unit, (limit, _, _) in SOURCE_LIMITS.items():
        assert f"{limit:g} {unit.replace('*', '·')}" in doc, unit


def test_documented_keys_exist():
    # a key documented but not implemented is a defect too
    doc = (ROOT / "docs" / "model-file.md").read_text(encoding="utf-8")
    known = {f"{s}.{k}" for s, keys in SCHEMA.items() for k in keys} | {f"sources.{k}" for k in SOURCE_KEYS}
    for section, key in re.findall(r"\| `(earth|pendulum|tuning|gyro|platform|sources)\.([a-z_]+)`", doc):
        assert f"{section}.{key}" in known, f"docs/model-file.md documents unknown key {section}.{key}"


def test_model_text_round_trip():
    text = model_text("type2", [DRIFT], tuning={"lag": "0.8 s"})
    assert loads(text).tuning.lag == 0.8


def test_requirement_output_must_exist_in_the_mechanisation():
    text = model_text("type1", [DRIFT]) + '[[requirements]]\noutput = "north"\nlimit = "1 nmi"\ntime = "1 h"\n'
    with pytest.raises(InputError, match=r"^r.toml: requirements\[0\].output: expected an output of a type1 model "
                                         r"\(nav_error\), found 'north'$"):
        loads(text, source="r.toml")


def test_a_file_changed_on_disk_is_read_again(tmp_path):
    """Parsed models are kept by their text: the same text is the same model, a changed file a new one,
    and a bad file fails on every load (errors are not kept)."""
    path = tmp_path / "m.toml"
    text = model_text(tuning={"mistuning": 1e-3}, sources=[
        {"name": "drift", "acts_on": "float_torque", "kind": "random_constant", "value": "0.01 deg/h"}])
    path.write_text(text)
    first = load(path)
    assert load(path) is first and first.tuning.mistuning == 1e-3
    path.write_text(text.replace("mistuning = 0.001", "mistuning = 0.002"))
    assert "0.002" in path.read_text() and load(path).tuning.mistuning == 2e-3
    path.write_text(text.replace("mistuning = 0.001", "mistuning = 2"))
    for _ in range(2):
        with pytest.raises(InputError, match="tuning.mistuning"):
            load(path)
    assert first.tuning.mistuning == 1e-3       # the model handed out earlier is untouched


def test_three_axis_source_without_axis_says_the_key_is_missing():
    """It said "expected axis 'x' | 'y' | 'z', found None" (a new user's white drift written once for all gyros)."""
    with pytest.raises(InputError) as info:
        make("type2-3axis", [{**DRIFT, "kind": "white", "value": "0.002 deg/sqrt(h)"}])
    assert str(info.value) == ("test.toml: sources.d.axis: missing key; a float_torque source of a type2-3axis "
                               "system needs axis = 'x' | 'y' | 'z' (one source per axis)")
    with pytest.raises(InputError, match=r"sources.d.axis: expected axis 'x' \| 'y', found 'z'$"):
        make("type2-3axis", [{**DRIFT, "acts_on": "pendulum_torque", "value": "1 dyn*cm", "axis": "z"}])


def test_every_section_states_its_keys_in_one_form():
    """Every model-file section's key table is ``name -> Key`` (errbudget.model.keytable), with a meaning."""
    tables = {**{f"[{s}]": t for s, t in SCHEMA.items()}, "[[sources]]": SOURCE_KEYS, "[[fixes]]": FIX_KEYS,
              "[alignment]": ALIGNMENT_KEYS, "[output]": OUTPUT_KEYS, "[[requirements]]": REQUIREMENT_KEYS,
              "[motion]": MOTION_KEYS, "[[legs]]": LEG_KEYS}
    for section, table in tables.items():
        assert isinstance(table, dict) and table, section
        for name, key in table.items():
            assert isinstance(key, Key) and key.doc, f"{section} {name}"


def test_an_unknown_key_is_named_with_the_section_s_keys_in_every_section():
    base = model_text("type1-3axis", sources=[{"name": "d", "acts_on": "float_torque", "axis": "x", "kind": "random_constant",
                                               "value": "0.01 deg/h"}])
    cases = [("[motion]\nspeed = \"1 m/s\"\nsped = \"1 m/s\"\n", "motion.sped", "speed, course, height"),
             ("[[legs]]\nduration = \"1 h\"\nlag = 1\n", "legs[0].lag", "duration, speed, course, height"),
             ("[[requirements]]\noutput = \"north\"\nlimit = \"1 nmi\"\ntime = \"1 h\"\nsigmas = 1\n",
              "requirements[0].sigmas", "output, statistic, limit, time, over, sigma")]
    for text, field, expected in cases:
        with pytest.raises(InputError) as info:
            loads(base + text)
        assert field in str(info.value) and f"unknown key; expected one of {expected}" in str(info.value), text
