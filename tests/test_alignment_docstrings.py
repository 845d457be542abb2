"""Every parameter a public alignment function documents exists in its signature, and vice versa."""

from __future__ import annotations

import importlib
import inspect
import re

import pytest

MODULES = ["errbudget.alignment", "errbudget.alignment.model", "errbudget.alignment.classical",
           "errbudget.alignment.kalman", "errbudget.alignment.coarse", "errbudget.render.alignment"]


def _documented(doc: str) -> set[str]:
    m = re.search(r"\nParameters\n-+\n(.*?)(?:\n(?:Returns|Raises|Examples|Notes|Yields)\n|\Z)", doc, re.S)
    if not m:
        return set()
    names = set()
    for line in m.group(1).splitlines():
        hit = re.match(r"^([A-Za-z_]\w*(?:, *[A-Za-z_]\w*)*) :", line)     # "name : type" at column 0
        if hit:
            names.update(n.strip() for n in hit.group(1).split(","))
    return names


def _functions():
    for modname in MODULES:
        mod = importlib.import_module(modname)
        for name, obj in vars(mod).items():
            if name.startswith("_") or not inspect.isfunction(obj) or obj.__module__ != modname:
                continue
            yield f"{modname}.{name}", obj


@pytest.mark.parametrize("qualname, func", list(_functions()), ids=lambda x: x if isinstance(x, str) else "")
def test_documented_parameters_exist(qualname, func):
    doc = inspect.getdoc(func) or ""
    documented = _documented("\n" + doc)
    actual = set(inspect.signature(func).parameters)
    assert documented <= actual, f"{qualname} documents {sorted(documented - actual)} which it does not take"
    if documented:
        assert actual <= documented, f"{qualname} does not document {sorted(actual - documented)}"
