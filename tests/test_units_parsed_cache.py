"""The disk cache of parsed quantities: same results as pint, no pint import on a warm run, no way to
break a run."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from errbudget import units, units_cache

ROOT = Path(__file__).resolve().parents[1]
CASES = [("0.01 deg/h", "rad/s"), (" 0.001 deg/sqrt(h)", ("rad/s**0.5",)), ("1 dyn*cm", ("rad/s", "N*m")),
         ("5 arcsec", "rad"), ("3 ppm", ""), ("2 h", "s"), ("-0.0 m", "m")]


@pytest.fixture
def fresh(tmp_path, monkeypatch):
    """A process-like state: parsed cache empty, its folder tmp_path."""
    monkeypatch.setenv(units.CACHE_ENV, str(tmp_path))
    monkeypatch.setattr(units, "_PARSED", units._ParsedCache())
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
    monkeypatch.setattr(units, "_PARSED", units._ParsedCache())
    monkeypatch.setattr(units, "_parse_text", lambda *a: pytest.fail("parsed again"))
    again = [units.parse(t, e) for t, e in CASES]
    assert again == first and all(type(v) is float and type(u) is str for v, u in again)
    assert str(again[-1][0]) == "-0.0"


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
        monkeypatch.setattr(units, "_PARSED", units._ParsedCache())
        assert units.parse("5 arcsec", "rad") == _reference("5 arcsec", "rad")


def test_size_is_bounded(fresh, monkeypatch):
    monkeypatch.setattr(units_cache, "PARSED_CACHE_SIZE", 5)
    for k in range(12):   # at most 5 new entries per process, the file keeps the 5 newest
        units.parse(f"{k} m", "m")
        if k % 5 == 4 or k == 11:
            units._PARSED.save()
    (path,) = fresh.glob("parsed-*.json")
    rows = json.loads(path.read_text())["entries"]
    assert [r[1] for r in rows] == [f"{k} m" for k in range(7, 12)]


def test_unwritable_folder_falls_back(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    monkeypatch.setenv(units.CACHE_ENV, str(blocker / "cache"))
    monkeypatch.setattr(units, "_PARSED", units._ParsedCache())
    assert units.parse("1 nmi", "m") == (1852.0, "m")
    units._PARSED.save()  # no exception


def test_warm_run_does_not_import_pint(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT), units.CACHE_ENV: str(tmp_path)}
    probe = [sys.executable, "-c", "import sys; from errbudget.cli import cli\n"
             "try:\n    cli(['budget'])\nexcept SystemExit:\n    pass\n"
             "print('PINT' if 'pint' in sys.modules else 'NOPINT', 'SCIPY' if 'scipy' in sys.modules else 'NOSCIPY',"
             " file=sys.stderr)"]
    cold = subprocess.run(probe, capture_output=True, text=True, env=env, cwd=tmp_path, check=True)
    warm = subprocess.run(probe, capture_output=True, text=True, env=env, cwd=tmp_path, check=True)
    assert cold.stdout == warm.stdout
    assert cold.stderr.split()[-2] == "PINT"   # (pint itself may import scipy)
    assert warm.stderr.split()[-2:] == ["NOPINT", "NOSCIPY"]
