"""The package's house rules that import-linter does not see, checked on its source (README, "Layout").

* One import style: modules of the package import each other in the relative form.
* No module imports a private name (``_x``) of another module.
* Function-local imports stand only at the documented lazy boundaries: the CLI's command bodies
  (``errbudget/cli/``), heavy third-party libraries, and the start-up path's own standard-library
  imports (``errbudget/__init__.py``'s version lookup, ``errbudget/units_cache.py``).

Each rule is also shown to bite: a source text that breaks it is found.
"""

from __future__ import annotations

import ast
import pathlib

import pytest

PACKAGE = pathlib.Path(__file__).resolve().parents[1] / "errbudget"

#: Third-party libraries a function body may import (their import is the cost the boundary avoids).
HEAVY = {"matplotlib", "pandas", "openpyxl", "tabulate", "scipy", "pint", "platformdirs", "filterpy", "gtsam",
         "dask", "distributed", "allantools", "threadpoolctl"}
#: Modules whose function bodies may import from the standard library (the start-up path).
STARTUP = {"__init__.py", "units_cache.py"}


def _modules():
    return sorted(PACKAGE.rglob("*.py"))


def _relative(path: pathlib.Path) -> str:
    return path.relative_to(PACKAGE).as_posix()


def absolute_self_imports(tree: ast.AST) -> list[str]:
    """``from errbudget… import`` / ``import errbudget…`` statements of a module."""
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and (node.module or "").split(".")[0] == "errbudget":
            found.append(node.module)
        elif isinstance(node, ast.Import):
            found += [a.name for a in node.names if a.name.split(".")[0] == "errbudget"]
    return found


def private_imports(tree: ast.AST) -> list[str]:
    """Names beginning with one underscore imported from another module of the package."""
    return [a.name for node in ast.walk(tree) if isinstance(node, ast.ImportFrom) and node.level > 0
            for a in node.names if a.name.startswith("_") and not a.name.startswith("__")]


def local_imports(tree: ast.AST) -> list[tuple[str, bool]]:
    """(top-level module, is the package's own) of every import inside a function body."""
    found = []
    for fn in ast.walk(tree):
        if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
            continue
        for node in ast.walk(fn):
            if isinstance(node, ast.Import):
                found += [(a.name.split(".")[0], False) for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                found.append(((node.module or "").split(".")[0], node.level > 0))
    return found


def local_import_breaches(path_in_package: str, tree: ast.AST) -> list[str]:
    """The function-local imports of a module that stand at none of the documented boundaries."""
    if path_in_package.startswith("cli/"):
        return []
    bad = []
    for top, own in local_imports(tree):
        if own or top == "errbudget":
            bad.append(f"errbudget module (from .{top})" if own else top)
        elif top not in HEAVY and path_in_package not in STARTUP:
            bad.append(top)
    return bad


@pytest.fixture(scope="module")
def offenders() -> dict[str, dict[str, list[str]]]:
    """Each rule's findings, by the module's path in the package, from one parse of every module (parsing them
    all is most of the rules' cost, which each of the three paid before; the trees are dropped as they are
    read: a million live AST nodes would slow every garbage collection after)."""
    found: dict[str, dict[str, list[str]]] = {"style": {}, "private": {}, "local": {}}
    for p in _modules():
        path, tree = _relative(p), ast.parse(p.read_text())
        found["style"][path] = absolute_self_imports(tree)
        found["private"][path] = private_imports(tree)
        found["local"][path] = local_import_breaches(path, tree)
    return found


def test_one_import_style_in_the_package(offenders):
    assert {k: v for k, v in offenders["style"].items() if v} == {}


def test_no_private_name_is_imported_across_modules(offenders):
    assert {k: v for k, v in offenders["private"].items() if v} == {}


def test_function_local_imports_only_at_the_documented_boundaries(offenders):
    assert {k: v for k, v in offenders["local"].items() if v} == {}


def test_the_rules_bite():
    assert absolute_self_imports(ast.parse("from errbudget.engine.budget import run_budget")) == ["errbudget.engine.budget"]
    assert absolute_self_imports(ast.parse("from ..engine.budget import run_budget")) == []
    assert private_imports(ast.parse("from ..engine.peaks import _bounds, refine_peak")) == ["_bounds"]
    body = "def f():\n    from ..engine.budget import run_budget\n    import json\n    import scipy.linalg\n"
    assert local_import_breaches("design/x.py", ast.parse(body)) == ["errbudget module (from .engine)", "json"]
    assert local_import_breaches("cli/x.py", ast.parse(body)) == []
    assert local_import_breaches("units_cache.py", ast.parse("def f():\n    import json\n")) == []
