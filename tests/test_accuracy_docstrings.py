"""Docstrings of the component-accuracy modules document only parameters that exist (python-control's check)."""

import importlib
import inspect
import re

import pytest

MODULES = ["errbudget.analysis.allocate", "errbudget.analysis.metrics", "errbudget.model.keys", "errbudget.render.plot", "errbudget.render.publish",
           "errbudget.render.tables", "errbudget.analysis.sweep", "errbudget.analysis.paper_tables"]
_ENTRY = re.compile(r"^(?P<names>[A-Za-z_]\w*(?:\s*,\s*[A-Za-z_]\w*)*)\s*:(?:\s|$)")


def _documented(doc: str) -> set[str]:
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
            if inspect.isfunction(obj) and obj.__module__ == name and obj.__doc__:
                yield f"{name}.{attr}", obj


@pytest.mark.parametrize("qualname, func", list(_functions()), ids=lambda x: x if isinstance(x, str) else "")
def test_documented_parameters_exist(qualname, func):
    params = set(inspect.signature(func).parameters)
    missing = _documented(inspect.getdoc(func)) - params
    assert not missing, f"{qualname} documents parameters it does not have: {sorted(missing)}"


def test_the_check_finds_parameters():
    from errbudget.analysis.allocate import allocate

    assert {"model", "requirement", "weights", "params"} <= _documented(inspect.getdoc(allocate))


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

    assert _documented(inspect.getdoc(f)) == {"a", "b", "c"}
