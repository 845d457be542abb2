"""Docstrings of the filter modules document only parameters that exist (python-control's check)."""

import importlib
import inspect

import pytest

from test_accuracy_docstrings import _documented

MODULES = ["errbudget.filtering.fixes", "errbudget.filtering.system", "errbudget.filtering.timeline",
           "errbudget.filtering.design", "errbudget.filtering.closedloop", "errbudget.filtering.run",
           "errbudget.filtering.interval", "errbudget.filtering.params", "errbudget.filtering.montecarlo",
           "errbudget.filtering.allocation",
           "errbudget.render.filter"]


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


def test_the_check_sees_the_filter_parameters():
    from errbudget.filtering.run import run_filter

    assert {"model", "times", "fixes", "design", "omit", "initial_sd", "progress"} <= \
        _documented(inspect.getdoc(run_filter))
