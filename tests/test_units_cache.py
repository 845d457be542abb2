"""The pint registry's disk cache: same registry as without it, and no way for the cache to break a run."""

import os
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


def test_cached_registry_equals_uncached(tmp_path):
    plain = units.build_registry(None)
    first = units.build_registry(tmp_path)   # fills the cache
    second = units.build_registry(tmp_path)  # reads it
    (folder,) = [p for p in tmp_path.iterdir() if p.is_dir()]
    assert (folder / "manifest.txt").is_file() and not [p for p in folder.iterdir() if p.name.startswith(".tmp")]
    assert _parsed(first) == _parsed(second) == _parsed(plain)
    # angle is a dimension in the cached registry too: hertz is no drift rate
    assert second.Quantity("1 Hz").dimensionality != second.Quantity("1 rad/s").dimensionality


def test_unwritable_cache_folder_falls_back(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    ureg = units.build_registry(blocker / "cache")  # mkdir fails: NotADirectoryError
    assert _parsed(ureg) == _parsed(units.build_registry(None))


def test_corrupt_cache_falls_back(tmp_path):
    units.build_registry(tmp_path)
    (folder,) = [p for p in tmp_path.iterdir() if p.is_dir()]
    for p in folder.glob("*.pickle"):
        p.write_bytes(p.read_bytes()[:100])  # a truncated pickle
    assert _parsed(units.build_registry(tmp_path)) == _parsed(units.build_registry(None))


def test_concurrent_first_runs(tmp_path):
    code = "from errbudget import units; print(units.parse('0.01 deg/h', 'rad/s')[0])"
    env = {**os.environ, "ERRBUDGET_CACHE_DIR": str(tmp_path), "PYTHONPATH": str(ROOT)}
    procs = [subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True) for _ in range(4)]
    results = [p.communicate(timeout=120) for p in procs]
    assert [p.returncode for p in procs] == [0] * 4, [err for _, err in results]
    assert {out.strip() for out, _ in results} == {repr(units.parse("0.01 deg/h", "rad/s")[0])}
    assert all(err == "" for _, err in results)


def test_empty_environment_variable_disables_the_cache(monkeypatch):
    monkeypatch.setenv(units.CACHE_ENV, "")
    assert units._default_cache_dir() is None
    monkeypatch.setenv(units.CACHE_ENV, "/some/where")
    assert units._default_cache_dir() == Path("/some/where")


def test_dask_is_hidden_from_pint_only():
    # pint is imported with dask hidden (its eager import costs a third of pint's); afterwards dask imports as usual
    pytest.importorskip("dask")
    code = ("import sys, importlib.util; import errbudget.units as u; u.registry(); "
            "assert 'dask' not in sys.modules; assert importlib.util.find_spec('dask') is not None; import dask")
    subprocess.run([sys.executable, "-c", code], check=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
