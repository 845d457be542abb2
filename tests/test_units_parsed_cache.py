"""The disk cache of parsed quantities: same results as pint, no pint import on a warm run, no way to
break a run."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hypothesis_profiles import examples

from errbudget import units, units_cache

ROOT = Path(__file__).resolve().parents[1]
CASES = [("0.01 deg/h", "rad/s"), (" 0.001 deg/sqrt(h)", ("rad/s**0.5",)), ("1 dyn*cm", ("rad/s", "N*m")),
         ("5 arcsec", "rad"), ("3 ppm", ""), ("2 h", "s"), ("-0.0 m", "m")]


@pytest.fixture
def fresh(tmp_path, monkeypatch):
    """A process-like state: parsed cache empty, its folder tmp_path."""
    monkeypatch.setenv(units.CACHE_ENV, str(tmp_path))
    monkeypatch.setattr(units, "_PARSED", units.ParsedCache())
    units.factor.cache_clear()
    yield tmp_path
    units.factor.cache_clear()


def _reference(text, expected):
    return units._parse_text(text, (expected,) if isinstance(expected, str) else tuple(expected), None)


def test_cached_results_are_exactly_pints(fresh, monkeypatch):
    first = [units.parse(t, e) for t, e in CASES]
    assert first == [_reference(t, e) for t, e in CASES]
    units._PARSED.save()
    (path,) = fresh.glob("parsed-*.json")
    monkeypatch.setattr(units, "_PARSED", units.ParsedCache())
    monkeypatch.setattr(units, "_parse_text", lambda *a: pytest.fail("parsed again"))
    again = [units.parse(t, e) for t, e in CASES]
    assert again == first and all(type(v) is float and type(u) is str for v, u in again)
    assert str(again[-1][0]) == "-0.0"


UNITS = [("deg/h", "rad/s"), ("dph", "rad/s"), ("deg/rt-hr", "rad/s**0.5"), ("deg/h/√Hz", "rad/s**0.5"),
         ("dyn*cm", ("rad/s", "N*m")), ("arcsec", "rad"), ("ug", "m/s**2"), ("mg", "m/s**2"), ("ppm", ""),
         ("nmi", "m"), ("min", "s"), ("m/s", "m/s"), ("kg*m**2", "kg*m**2")]


@settings(max_examples=examples(150))
@given(st.sampled_from(UNITS),
       st.floats(-1e12, 1e12, allow_nan=False).filter(lambda x: x == 0 or abs(x) > 1e-12),
       st.sampled_from(["{!r}", "{:g}", "{:.3e}", "{:.17g}", "  {!r}  "]), st.sampled_from([" ", "  ", "\t"]))
def test_number_times_the_unit_is_pints_reading_of_the_whole_string(case, x, form, space):
    """``"<x> <unit>"`` is read as x times the SI value of one unit; the float is pint's own for the string."""
    unit, expected = case
    number = form.format(x)
    text = f"{number}{space}{unit}" + ("  " if number.startswith(" ") else "")
    assert units.parse(text, expected) == _reference(text, expected)


def test_a_thousand_values_of_one_unit_parse_the_unit_once(fresh, monkeypatch):
    calls = []
    real = units._parse_text
    monkeypatch.setattr(units, "_parse_text", lambda *a: calls.append(a[0]) or real(*a))
    values = [units.parse(f"{k} m/s", "m/s") for k in range(1, 1001)]
    assert values == [(float(k), "m/s") for k in range(1, 1001)] and calls == ["1 m/s"]
    units._PARSED.save()
    (path,) = fresh.glob("parsed-*.json")
    assert len(json.loads(path.read_text())["entries"]) == 1    # the cache is not filled with the values
    # a unit that is not multiplicative is never a scale: pint reads (and here refuses) the whole string
    for text in ("20 degC", "30 degC"):
        with pytest.raises(units.UnitError) as fast:
            units.parse(text, "K")
        with pytest.raises(units.UnitError) as slow:
            _reference(text, "K")
        assert str(fast.value) == str(slow.value) and "degree_Celsius" in str(fast.value)


def test_errors_are_not_cached_and_raise_the_same(fresh):
    for text, expected in [("1 Hz", "rad/s"), ("1 furlong/fortnight", "rad"), ("1 parsec", "s"), ("abc", "m")]:
        with pytest.raises(units.UnitError) as first:
            units.parse(text, expected, field="x.y")
        with pytest.raises(units.UnitError) as second:
            units.parse(text, expected, field="x.y")
        assert str(first.value) == str(second.value)
    units._PARSED.save()
    assert not list(fresh.glob("parsed-*.json"))


def test_key_includes_expected_units(fresh):
    assert units.parse("1 dyn*cm", ("N*m",)) == _reference("1 dyn*cm", ("N*m",))
    with pytest.raises(units.UnitError):
        units.parse("1 dyn*cm", ("rad/s",))


def test_corrupt_or_foreign_files_are_ignored(fresh, monkeypatch):
    units.parse("5 arcsec", "rad")
    units._PARSED.save()
    (path,) = fresh.glob("parsed-*.json")
    good = json.loads(path.read_text())
    for bad in ("{not json", json.dumps({"header": {**good["header"], "pint": "0.0"}, "entries": good["entries"]}),
                json.dumps({"header": good["header"], "entries": [["parse", "5 arcsec", ["rad"], 1.0, "m"]]}),
                json.dumps({"header": good["header"], "entries": [["parse", "5 arcsec", ["rad"], "1", "rad"]]}),
                json.dumps({"header": good["header"], "entries": [[1, 2]]})):
        path.write_text(bad)
        monkeypatch.setattr(units, "_PARSED", units.ParsedCache())
        assert units.parse("5 arcsec", "rad") == _reference("5 arcsec", "rad")


def test_size_is_bounded(fresh, monkeypatch):
    monkeypatch.setattr(units_cache, "PARSED_CACHE_SIZE", 5)
    for k in range(12):   # at most 5 new entries per process, the file keeps the 5 newest
        units.parse(f"{k}m", "m")   # (no space: "<number> <unit>" would store one scale of "m")
        if k % 5 == 4 or k == 11:
            units._PARSED.save()
    (path,) = fresh.glob("parsed-*.json")
    rows = json.loads(path.read_text())["entries"]
    assert [r[1] for r in rows] == [f"{k}m" for k in range(7, 12)]


def test_unwritable_folder_falls_back(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    monkeypatch.setenv(units.CACHE_ENV, str(blocker / "cache"))
    monkeypatch.setattr(units, "_PARSED", units.ParsedCache())
    assert units.parse("1 nmi", "m") == (1852.0, "m")
    units._PARSED.save()  # no exception


def test_warm_run_does_not_import_pint(tmp_path):
    # the built registry of this process's cache is copied in (what a first run builds, a second of CPU; not
    # the parsed values), so that the cold run below only parses; without one it builds its own
    units.registry()
    for folder in Path(os.environ[units.CACHE_ENV]).glob("pint-*"):
        if (folder / units_cache._MANIFEST).is_file():
            shutil.copytree(folder, tmp_path / folder.name)
    env = {**os.environ, "PYTHONPATH": str(ROOT), units.CACHE_ENV: str(tmp_path)}
    # the cold run imports pint, with dask hidden from pint only (its eager import of dask.base is a third of
    # pint's): dask is not imported, and importable afterwards (find_spec sees no hidden module)
    probe = [sys.executable, "-c", "import importlib.util, sys; from errbudget.cli import cli\n"
             "try:\n    cli(['budget'])\nexcept SystemExit:\n    pass\n"
             "print('PINT' if 'pint' in sys.modules else 'NOPINT', 'SCIPY' if 'scipy' in sys.modules else 'NOSCIPY',"
             " 'DASK' if 'dask' in sys.modules else 'NODASK', importlib.util.find_spec('dask') is not None,"
             " file=sys.stderr)"]
    cold = subprocess.run(probe, capture_output=True, text=True, env=env, cwd=tmp_path, check=True)
    warm = subprocess.run(probe, capture_output=True, text=True, env=env, cwd=tmp_path, check=True)
    assert cold.stdout == warm.stdout
    cold_flags, warm_flags = cold.stderr.split()[-4:], warm.stderr.split()[-4:]
    assert cold_flags[0] == "PINT" and cold_flags[2:] == ["NODASK", "True"]   # (pint itself may import scipy)
    assert warm_flags == ["NOPINT", "NOSCIPY", "NODASK", "True"]
