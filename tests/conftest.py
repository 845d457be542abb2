"""pytest configuration: see modelhelpers.py for model-building helpers and hypothesis_profiles.py for
the hypothesis profiles (``ci`` by default; ``ERRBUDGET_HYPOTHESIS_PROFILE=long`` for long property runs).

The suite runs on parallel workers (pytest-xdist; ``-n auto --maxprocesses 4 --dist loadgroup`` in
pyproject.toml, ``-n 0`` for one process, e.g. under ``--pdb``). It is kept safe for that by construction:

* BLAS runs single-threaded in every worker (see below), so two workers fit two cores;
* every process (the controller and each worker) has a unit cache folder of its own, so no two
  workers write the same cache file (a worker writes the shipped models' strings to it first, for the
  command-line subprocesses its tests start: :func:`_warm_unit_cache`), and hypothesis has a storage
  folder per worker (its example database, used only by the ``long`` profile, stays shared: see
  hypothesis_profiles.py);
* tests write only under ``tmp_path`` (unique per worker), never into the checkout;
* a test that uses a fixture computed once per module (``scope="module"`` or ``"class"``: the
  report build of test_publish.py, the tables of test_tables.py, the figures of test_plot.py ...) is
  put in one xdist group per module (:func:`pytest_collection_modifyitems`), so ``--dist loadgroup``
  sends those tests to one worker and the fixture is computed once, not once per worker (a module
  may put all its tests in that group, as test_dask_processes.py does so that one worker imports
  distributed); every other test is scheduled freely.
"""

import atexit
import gc
import importlib
import os
import pathlib
import shutil
import tempfile

# One BLAS thread per worker (before numpy is imported; inherited by the tests' subprocesses): the suite's
# matrices are tiny, where threaded OpenBLAS only spins (measured: a quarter more CPU time for the same
# tests), and parallel workers on two cores would oversubscribe them. A test that needs more threads
# sets them with threadpoolctl (test_budget_speed.py). An explicit setting in the environment is kept.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

# The tests parse thousands of made-up unit strings: keep them out of the user's unit caches (and the
# user's cache out of the tests) with a cache folder of the session's own, inherited by subprocesses.
# The folder is made once, by the first pytest process (the xdist controller, whose environment the
# workers inherit), and removed when it exits; each process uses its own subfolder of it, so no cache
# file is written by two processes.
_TEST_CACHE_ROOT = "ERRBUDGET_TEST_CACHE_ROOT"
_WORKER = os.environ.get("PYTEST_XDIST_WORKER")
if _TEST_CACHE_ROOT not in os.environ and "ERRBUDGET_CACHE_DIR" not in os.environ:
    os.environ[_TEST_CACHE_ROOT] = tempfile.mkdtemp(prefix="errbudget-test-cache-")
    atexit.register(shutil.rmtree, os.environ[_TEST_CACHE_ROOT], True)
if _TEST_CACHE_ROOT in os.environ:
    os.environ["ERRBUDGET_CACHE_DIR"] = os.path.join(os.environ[_TEST_CACHE_ROOT], _WORKER or "main")


def _seed_unit_registry() -> None:
    """Start this process's cache folder with a copy of the user's built pint registries, if any.

    A registry folder (``pint-<version>-<digest of the definitions>``, complete once its manifest is
    written) is what any process would build from the same definitions, about a second of CPU per
    worker; the parsed-value files are not copied, so the tests' own strings stay out of the user's cache
    and the user's out of the tests. Without a user cache, each process builds its own as before."""

    from errbudget.units_cache import _MANIFEST, default_cache_dir

    target = pathlib.Path(os.environ["ERRBUDGET_CACHE_DIR"])
    saved = os.environ.pop("ERRBUDGET_CACHE_DIR")
    try:
        user = default_cache_dir()
    finally:
        os.environ["ERRBUDGET_CACHE_DIR"] = saved
    try:
        for folder in user.glob("pint-*") if user is not None else ():
            if (folder / _MANIFEST).is_file() and not (target / folder.name).exists():
                shutil.copytree(folder, target / folder.name)
    except OSError:
        pass   # an optimisation only


if _TEST_CACHE_ROOT in os.environ and _WORKER:
    _seed_unit_registry()

import pytest


def _controller(config) -> bool:
    """True in the xdist controller: it only hands out tests and collects reports, and imports no test
    module, so it skips hypothesis and errbudget (seconds of CPU before the workers start)."""
    return (not _WORKER and not config.getvalue("collectonly") and bool(getattr(config.option, "tx", None))
            and config.getoption("dist", "no") != "no")


def pytest_configure(config):
    if not _controller(config):
        import hypothesis_profiles

        hypothesis_profiles.load()   # before the test modules are imported (their @settings)
        if _TEST_CACHE_ROOT in os.environ:
            _warm_unit_cache()


def _warm_unit_cache() -> None:
    """Fill this process's unit cache with what the shipped models and their budgets need, and write it.

    The command-line subprocesses the tests start inherit the cache folder (``ERRBUDGET_CACHE_DIR``), and a
    process finds every string it parses there or imports pint and loads the registry (half a second of
    CPU). The values parsed in this process are written only when it exits, so without this every such
    subprocess would start as a user's very first run does; now those on the shipped models start as a
    user's second run (the cold start itself is tested on folders of its own: test_units_parsed_cache.py,
    test_units_cache.py). The default budget and the gate of every shipped model, run here once: about
    0.4 s of CPU in a worker, where five of the suite's CLI subprocesses then skip pint (0.45 s each)."""
    import contextlib
    import io

    from errbudget import units
    from errbudget.cli import main

    models = sorted(str(p) for p in (pathlib.Path(__file__).parents[1] / "models").glob("*.toml"))
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        for args in (["budget"], ["gate", *models]):
            try:
                main(args)
            except SystemExit:
                pass
    units._PARSED.save()


def pytest_collection(session):
    """On a fresh checkout, share the rewriting of the test modules between the xdist workers.

    pytest rewrites the asserts of every test module it imports (about 5 s of CPU for this suite) and
    keeps the result in ``__pycache__``; on a fresh clone (CI) every worker would rewrite every module,
    each in the same order, at the same time. Worker k of N first imports the modules starting k/N of the
    way down the list (a rotation), so each rewrites its own share and then reads the others' from the
    cache. Collection itself is unchanged: it finds the modules imported. Only for a run of the whole
    suite (no paths given: pyproject's testpaths); a module that fails to import is left to the
    collection, which reports it as usual."""
    if not _WORKER or session.config.args_source is not pytest.Config.ArgsSource.TESTPATHS:
        return None
    count = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    index = int(_WORKER.removeprefix("gw")) if _WORKER.removeprefix("gw").isdigit() else 0
    if count < 2 or index == 0:
        return None
    names = sorted(p.stem for p in pathlib.Path(__file__).parent.glob("test_*.py"))
    start = len(names) * index // count
    for name in names[start:] + names[:start]:
        try:
            importlib.import_module(name)
        except Exception:
            pass
    return None


def pytest_collection_finish(session):
    """Move everything alive after collection (the modules of numpy, scipy, pint, hypothesis ..., the
    collected tests) out of the garbage collector's sight (:func:`gc.freeze`), and again after each test
    module (:func:`pytest_runtest_logfinish`: what its tests imported, matplotlib, pandas, filterpy ...):
    a full collection then walks only what the running tests allocate, not the millions of long-lived
    objects of the libraries (about 1.5 s of CPU per worker went to a dozen such walks). Garbage is
    collected first, so none is frozen; a frozen object is still freed when its last reference goes (only
    a cycle of frozen objects that becomes garbage waits for the end of the worker, one run)."""
    _freeze()


_last_module = [None]


def pytest_runtest_logfinish(nodeid, location):
    """Freeze again when the tests move on to another module (see :func:`pytest_collection_finish`)."""
    module = nodeid.split("::", 1)[0]
    if module != _last_module[0]:
        _last_module[0] = module
        _freeze()


def _freeze() -> None:
    gc.collect()
    gc.freeze()


# a script the Dask tests run in a process of their own: not a test module, and importing it (for
# --doctest-modules) would load distributed in every worker
collect_ignore = ["dask_cluster.py"]

# fixtures computed once per module (or class); session-scoped ones are per worker anyway
_SHARED_SCOPES = ("module", "class", "package")


@pytest.hookimpl(tryfirst=True)  # before any plugin reads the marks
def pytest_collection_modifyitems(config, items):
    """Put the tests that share a module- or class-scoped fixture of the suite in one xdist group per module."""
    for item in items:
        info = getattr(item, "_fixtureinfo", None)
        if info is None:
            continue
        shared = any(defs and defs[-1].scope in _SHARED_SCOPES and defs[-1].baseid
                     for defs in info.name2fixturedefs.values())
        if shared:
            item.add_marker(pytest.mark.xdist_group(item.nodeid.split("::")[0]))


@pytest.fixture
def make_model():
    """Build a validated model from keyword sections (see modelhelpers.make)."""
    from modelhelpers import make

    return make


@pytest.fixture(autouse=True)
def _no_timed_progress(monkeypatch):
    """In-process runs draw no progress bar on their own: the bar appears once a run has taken
    ``PROGRESS_DELAY`` seconds, which on a loaded machine any command may, so a test's stderr would
    depend on the machine's load. Tests of the bar set the delay themselves."""
    import errbudget.cli.common as cli_ci

    monkeypatch.setattr(cli_ci, "PROGRESS_DELAY", float("inf"))
