"""The pint registry's disk cache: same registry as without it, and no way for the cache to break a run."""

import logging
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from errbudget import units

ROOT = Path(__file__).resolve().parents[1]
TEXTS = [("0.01 deg/h", "rad/s"), ("0.001 deg/sqrt(h)", "rad/s**0.5"), ("1 dyn*cm", "N*m"), ("5 arcsec", "rad"),
         ("1 nmi", "m"), ("10 ug0", "m/s**2"), ("1 meru", "rad/s"), ("3 ppm", ""), ("1 rpm", "rad/s")]


def _parsed(ureg):
    out = []
    for text, unit in TEXTS:
        q = ureg.Quantity(units._rewrite_sqrt(text))
        out.append((float(q.to(unit or "").magnitude), str(q.dimensionality)))
    return out


@pytest.fixture(scope="module")
def plain():
    """The registry built without a cache (pint parses every definition), and what pint logged meanwhile."""
    records: list[logging.LogRecord] = []
    handler = logging.Handler(logging.DEBUG)
    handler.emit = records.append
    root = logging.getLogger()
    root.addHandler(handler)
    try:
        registry = units.build_registry(None)
    finally:
        root.removeHandler(handler)
    return registry, records


@pytest.fixture(scope="module")
def filled(tmp_path_factory):
    """A cache folder filled by one build, and the registry that build returned."""
    folder = tmp_path_factory.mktemp("filled")
    return folder, units.build_registry(folder)


def test_cached_registry_equals_uncached(plain, filled):
    folder, first = filled                   # filled the cache
    second = units.build_registry(folder)    # reads it
    (built,) = [p for p in folder.iterdir() if p.is_dir()]
    assert (built / "manifest.txt").is_file() and not [p for p in built.iterdir() if p.name.startswith(".tmp")]
    assert _parsed(first) == _parsed(second) == _parsed(plain[0])
    # angle is a dimension in the cached registry too: hertz is no drift rate
    assert second.Quantity("1 Hz").dimensionality != second.Quantity("1 rad/s").dimensionality


def test_registry_redefines_no_unit_of_pint(plain):
    """Our extra units (g0, meru, dph) are added only where pint lacks them: pint 0.25 names g0
    itself, and a second definition of it is logged as a redefinition (pint's own warning)."""
    registry, records = plain
    assert not [r for r in records if "Redefining" in r.getMessage()]
    assert registry("1 g0").to("m/s**2").magnitude == 9.80665
    assert registry("1 dph").to("deg/h").magnitude == pytest.approx(1.0, rel=1e-15)


def test_unwritable_cache_folder_falls_back(tmp_path, plain):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    ureg = units.build_registry(blocker / "cache")  # mkdir fails: NotADirectoryError
    assert _parsed(ureg) == _parsed(plain[0])


def test_corrupt_cache_falls_back(tmp_path, plain, filled):
    shutil.copytree(filled[0], tmp_path, dirs_exist_ok=True)
    (folder,) = [p for p in tmp_path.iterdir() if p.is_dir()]
    for p in folder.glob("*.pickle"):
        p.write_bytes(p.read_bytes()[:100])  # a truncated pickle
    assert _parsed(units.build_registry(tmp_path)) == _parsed(plain[0])


def test_concurrent_first_runs(tmp_path):
    # two first runs at once on an empty cache (each builds the registry, about a second, and writes it):
    # the race of two writers, one per core, as when two CI jobs or sweeps start together
    code = "from errbudget import units; print(units.parse('0.01 deg/h', 'rad/s')[0])"
    env = {**os.environ, "ERRBUDGET_CACHE_DIR": str(tmp_path), "PYTHONPATH": str(ROOT)}
    procs = [subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True) for _ in range(2)]
    results = [p.communicate(timeout=120) for p in procs]
    assert [p.returncode for p in procs] == [0] * 2, [err for _, err in results]
    assert {out.strip() for out, _ in results} == {repr(units.parse("0.01 deg/h", "rad/s")[0])}
    assert all(err == "" for _, err in results)
    # one complete registry is left, and no writer's temporary folder
    (built,) = [p for p in tmp_path.iterdir() if p.is_dir() and p.name.startswith("pint-")]
    assert (built / "manifest.txt").is_file()
    assert not [p for p in tmp_path.rglob("*") if p.name.startswith(".tmp")]


def test_empty_environment_variable_disables_the_cache(monkeypatch):
    monkeypatch.setenv(units.CACHE_ENV, "")
    assert units.default_cache_dir() is None
    monkeypatch.setenv(units.CACHE_ENV, "/some/where")
    assert units.default_cache_dir() == Path("/some/where")
