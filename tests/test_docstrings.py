"""Every public function of the package has a numpydoc docstring, and a docstring's Parameters section
names only parameters the function has; a function that documents any parameter documents them all
(python-control's check, over every module of errbudget)."""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re

import errbudget

MODULES = sorted(m.name for m in pkgutil.walk_packages(errbudget.__path__, "errbudget.")
                 if not m.name.endswith("__main__"))
_ENTRY = re.compile(r"^(?P<names>[A-Za-z_]\w*(?:\s*,\s*[A-Za-z_]\w*)*)\s*:(?:\s|$)")


def documented(doc: str) -> set[str]:
    """Names in the numpydoc Parameters section of a cleaned docstring."""
    lines = (doc or "").splitlines()
    names: set[str] = set()
    prev = ""
    for i, line in enumerate(lines[:-1]):
        if line.strip() == "Parameters" and set(lines[i + 1].strip()) == {"-"}:
            for entry in lines[i + 2:]:
                if entry and not entry.startswith(" "):
                    if set(entry.strip()) == {"-"}:   # the underline of the next section
                        names.discard(prev)
                        break
                    m = _ENTRY.match(entry)
                    if m:
                        names |= {n.strip() for n in m["names"].split(",")}
                    prev = entry.split(":")[0].strip()
            break
    return names


def _functions():
    for name in MODULES:
        module = importlib.import_module(name)
        for attr, obj in vars(module).items():
            if inspect.isfunction(obj) and obj.__module__ == name:
                yield f"{name}.{attr}", obj


FUNCTIONS = list(_functions())


def _problems(qualname: str, func) -> list[str]:
    """What is wrong with the docstring of ``func`` (empty if nothing)."""
    public = not qualname.rsplit(".", 1)[1].startswith("_")
    if not func.__doc__:
        return [f"{qualname} is public and has no docstring"] if public else []
    params = set(inspect.signature(func).parameters)
    names = documented(inspect.getdoc(func))
    found = []
    if names - params:
        found.append(f"{qualname} documents parameters it does not have: {sorted(names - params)}")
    if names and public and not params <= names:
        found.append(f"{qualname} does not document {sorted(params - names)}")
    return found


def test_documented_parameters_exist():
    """Every function at once (one test item, not one per function: an item costs pytest and its
    parallel workers milliseconds of bookkeeping, the check microseconds); the message lists every
    offending function."""
    problems = [line for qualname, func in FUNCTIONS for line in _problems(qualname, func)]
    assert problems == [], "\n".join(problems)


def test_every_module_is_seen():
    assert {"errbudget.cli", "errbudget.filtering.run", "errbudget.alignment.kalman",
            "errbudget.stochastic.propagation", "errbudget.render.xlsx"} <= set(MODULES)
    assert len(FUNCTIONS) > 300


def test_the_check_finds_parameters():
    from errbudget.design.allocate import allocate
    from errbudget.ci.gate import predict
    from errbudget.filtering.run import run_filter
    from errbudget.model.requirements import make_requirement
    from errbudget.render.xlsx import xlsx_bytes

    assert {"model", "requirement", "weights", "params"} <= documented(inspect.getdoc(allocate))
    assert {"budget", "model", "requirement", "index"} <= documented(inspect.getdoc(predict))
    assert {"output", "limit", "time", "sigma", "statistic"} <= documented(inspect.getdoc(make_requirement))
    assert {"model", "times", "fixes", "design", "omit", "initial_sd"} <= documented(inspect.getdoc(run_filter))
    assert documented(inspect.getdoc(xlsx_bytes)) == {"sheets", "provenance"}


def test_the_check_catches_a_stale_parameter():
    def f(a, b=1):
        """Do.

        Parameters
        ----------
        a, b : float
            Numbers.
        c : int
            Gone.

        Returns
        -------
        out : float
        """

    assert documented(inspect.getdoc(f)) == {"a", "b", "c"}
    assert _problems("m.f", f) == ["m.f documents parameters it does not have: ['c']"]

    def g(a, b):
        """Do.

        Parameters
        ----------
        a : float
            A number.
        """

    def h(a):
        pass

    assert _problems("m.g", g) == ["m.g does not document ['b']"]
    assert _problems("m.h", h) == ["m.h is public and has no docstring"]
    assert _problems("m._g", g) == _problems("m._h", h) == []


#: The layout's rule (issue 10): one concept per module, and none longer than this.
MAX_MODULE_LINES = 500


def test_no_module_is_longer_than_500_lines():
    import pathlib

    root = pathlib.Path(errbudget.__file__).parent
    long = {str(p.relative_to(root)): n for p in root.rglob("*.py")
            if (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_MODULE_LINES}
    assert long == {}, f"split these modules: {long}"
