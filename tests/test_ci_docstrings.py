"""Docstrings of the CI and spreadsheet modules document only parameters that exist (the check of
test_accuracy_docstrings.py, over these modules)."""

import importlib
import inspect

import pytest

from test_accuracy_docstrings import _documented

MODULES = ["errbudget.provenance", "errbudget.analysis.diff", "errbudget.render.diff", "errbudget.render.xlsx",
           "errbudget.cli_ci", "errbudget.model.files"]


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


def test_the_check_sees_these_modules():
    from errbudget.render.xlsx import xlsx_bytes

    assert _documented(inspect.getdoc(xlsx_bytes)) == {"sheets", "provenance"}
