"""Docstrings of the requirement and gate modules document only parameters that exist (python-control's check)."""

import importlib
import inspect

import pytest

from test_accuracy_docstrings import _documented

MODULES = ["errbudget.model.requirements", "errbudget.analysis.gate", "errbudget.analysis.baseline",
           "errbudget.analysis.horizontal", "errbudget.render.gate", "errbudget.render.junit"]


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


def test_the_main_entry_points_are_documented():
    from errbudget.analysis.gate import predict
    from errbudget.model.requirements import make_requirement

    assert {"budget", "model", "requirement", "index"} <= _documented(inspect.getdoc(predict))
    assert {"output", "limit", "time", "sigma", "statistic"} <= _documented(inspect.getdoc(make_requirement))
