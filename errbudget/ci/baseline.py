"""The gate against a baseline: did a change make the budget worse?

``errbudget gate --baseline OLD.json --tolerance 5%`` compares this run with a
previous ``errbudget gate --format json`` output: every requirement's predicted
value (by model and requirement text) and every output's total RMS at the
requirement times (the JSON's ``models[].totals``). A value that grows by more
than the tolerance,

.. math::  \\frac{x_{new} - x_{old}}{x_{old}} > \\text{tol}

(any growth from an old value of exactly 0), is a regression: the gate exits 1
even when every requirement still holds. A decrease is never a regression.

The baseline must be comparable: the same models, and per model the same
requirements (texts) at the same times with the same outputs; otherwise
:func:`compare` raises :class:`~errbudget.errors.InputError` (exit 2) saying
what differs. This module only computes; the text is in
:mod:`errbudget.render.gate`.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass
from typing import Sequence

from ..errors import InputError
from ..model.files import read_text
from ..model.times import time_label

#: Default tolerance of ``--tolerance``: 5 %.
DEFAULT_TOLERANCE = 0.05

_TOLERANCE = re.compile(r"^\s*(?P<number>[+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(?P<percent>%?)\s*$")


def parse_tolerance(text, *, field: str = "--tolerance") -> float:
    """``"5%"`` → 0.05, ``"0.05"`` → 0.05: a relative growth allowed, >= 0.

    The one tolerance policy of ``gate --baseline`` and ``diff``. A bare number above 1
    (``"5"``) is refused: it would allow a growth of 500 %, and is almost surely meant as
    a percentage. ``"1"`` (100 %) and any percentage (``"150%"``) stay allowed.

    Raises
    ------
    InputError
        If the text is not a non-negative number, optionally followed by ``%``, or is a
        bare number above 1.

    Examples
    --------
    >>> parse_tolerance("5%"), parse_tolerance("0.1")
    (0.05, 0.1)
    """
    if isinstance(text, (int, float)) and not isinstance(text, bool):
        value = float(text)
    else:
        m = _TOLERANCE.match(text) if isinstance(text, str) else None
        if not m:
            raise InputError(f"expected a relative tolerance such as '5%' or '0.05', found {text!r}", field=field)
        value = float(m["number"]) / (100.0 if m["percent"] else 1.0)
        if not m["percent"] and value > 1:
            raise InputError(f"a bare {m['number']} would allow a growth of {value * 100:g} %, which is almost surely "
                             f"not meant: give a percentage or a fraction, e.g. '{m['number']}%' or "
                             f"'{value / 100:g}', found {text!r}", field=field)
    if not (math.isfinite(value) and value >= 0):
        raise InputError(f"expected a tolerance >= 0, found {text!r}", field=field)
    return value


@dataclass(frozen=True)
class Change:
    """One value against the baseline.

    Attributes
    ----------
    model : str
    kind : str
        ``"requirement"`` (a predicted value) or ``"total"`` (a total RMS).
    name : str
        The requirement text, or ``"OUTPUT @ TIME"`` for a total.
    unit : str
        SI unit of both values (``m``, ``rad``, ``m/s``, ``rad/s``).
    baseline, new : float
        The old and the new value.
    """

    model: str
    kind: str
    name: str
    unit: str
    baseline: float
    new: float

    @property
    def change(self) -> float:
        """Relative change (new − old)/old; 0 for 0 → 0, inf for growth from 0."""
        if self.baseline == 0:
            return 0.0 if self.new == 0 else math.inf
        return (self.new - self.baseline) / self.baseline

    def regressed(self, tolerance: float) -> bool:
        """Whether the value grew by more than ``tolerance`` (or is not finite)."""
        return not math.isfinite(self.new) or self.change > tolerance


@dataclass(frozen=True)
class BaselineComparison:
    """This run against a baseline.

    Attributes
    ----------
    path : str
        The baseline file.
    tolerance : float
        Relative growth allowed.
    changes : tuple of Change
        Requirements first, then totals, in the order of this run.
    """

    path: str
    tolerance: float
    changes: tuple[Change, ...]

    @property
    def regressions(self) -> tuple[Change, ...]:
        """The values that grew by more than the tolerance."""
        return tuple(c for c in self.changes if c.regressed(self.tolerance))

    @property
    def passed(self) -> bool:
        """True when nothing grew by more than the tolerance."""
        return not self.regressions

    def for_model(self, model: str) -> tuple[Change, ...]:
        """The changes of one model."""
        return tuple(c for c in self.changes if c.model == model)


#: Largest baseline read, bytes (a gate document of a hundred models is some hundred kB).
MAX_BASELINE_SIZE = 64 << 20


def load_baseline(path) -> dict:
    """Read a previous ``errbudget gate --format json`` output.

    Raises
    ------
    InputError
        If the file cannot be read, is not JSON, or is not a gate document.
    """
    try:   # a regular file of at most MAX_BASELINE_SIZE bytes of UTF-8, read as a model file is
        text = read_text(path, what="baseline", max_size=MAX_BASELINE_SIZE)
    except InputError as exc:
        raise InputError(exc.message, source=exc.source, field="--baseline") from None
    try:
        doc = json.loads(text)
    except (ValueError, RecursionError) as exc:   # not JSON, or an integer of > 4300 digits
        raise InputError(f"the baseline {str(path)!r} is not JSON ({exc}); expected the output of "
                         "'errbudget gate --format json'", field="--baseline") from None
    if not (isinstance(doc, dict) and isinstance(doc.get("models"), list) and isinstance(doc.get("requirements"), list)
            and all(isinstance(m, dict) and "model" in m for m in doc["models"])):
        raise InputError(f"the baseline {str(path)!r} is not a gate result: expected the output of "
                         "'errbudget gate --format json' (keys 'holds', 'requirements', 'models')", field="--baseline")
    return doc


def _listing(names) -> str:
    return ", ".join(repr(n) for n in names) or "none"


def _number(value, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"expected a number at {where}, found {value!r}", field="--baseline")
    return float(value)


def compare(results: Sequence, baseline: dict, tolerance: float, *, path: str = "baseline",
            missing: Sequence[str] = ()) -> BaselineComparison:
    """Compare gate results with a baseline document.

    Parameters
    ----------
    results : sequence of errbudget.ci.gate.GateResult
        This run, one per model.
    baseline : dict
        A previous gate JSON document (:func:`load_baseline`).
    tolerance : float
        Relative growth allowed (:func:`parse_tolerance`).
    path : str
        The baseline's name, for messages.
    missing : sequence of str
        Models of this run that could not be evaluated (a gate error, named by their argument when they
        could not be loaded): when there are any, the baseline's models that this run has no result for
        are left out, so that the other models are still compared (the run fails on its errors anyway).

    Returns
    -------
    BaselineComparison

    Raises
    ------
    InputError
        When the baseline is not comparable: other models, other requirements
        of a model, or totals at other times or of other outputs.
    """
    new_models = [r.model for r in results]
    old_models = {m["model"]: m for m in baseline["models"] if not m.get("skipped")
                  and (not missing or m["model"] in new_models)}
    if set(old_models) != set(new_models):
        raise InputError(f"the baseline {path!r} is not comparable: models only in the baseline: "
                         f"{_listing(sorted(set(old_models) - set(new_models)))}; only in this run: "
                         f"{_listing([m for m in new_models if m not in old_models])}", field="--baseline")
    old_reqs: dict[tuple[str, str], dict] = {}
    for i, entry in enumerate(baseline["requirements"]):
        if not (isinstance(entry, dict) and "text" in entry and "model" in entry):
            raise InputError(f"the baseline {path!r} is not a gate result: requirements[{i}] has no model or text",
                             field="--baseline")
        old_reqs[(entry["model"], entry["text"])] = entry
    changes, totals = [], []
    for result in results:
        texts = [c.requirement.text for c in result.checks]
        before = [t for (m, t) in old_reqs if m == result.model]
        if set(texts) != set(before):
            raise InputError(f"the baseline {path!r} is not comparable: the requirements of {result.model!r} differ; "
                             f"only in the baseline: {_listing([t for t in before if t not in texts])}; only in this "
                             f"run: {_listing([t for t in texts if t not in before])}", field="--baseline")
        for c in result.checks:
            entry = old_reqs[(result.model, c.requirement.text)]
            if entry.get("limit_si_unit") != c.unit:
                raise InputError(f"the baseline {path!r} is not comparable: {c.requirement.text!r} of "
                                 f"{result.model!r} is in {entry.get('limit_si_unit')!r} there, {c.unit!r} here",
                                 field="--baseline")
            old = _number(entry.get("predicted_si"), f"{result.model}: {c.requirement.text}: predicted_si")
            changes.append(Change(result.model, "requirement", c.requirement.text, c.unit, old, c.predicted))
        totals += _total_changes(result, old_models[result.model], path)
    return BaselineComparison(path=path, tolerance=tolerance, changes=tuple(changes + totals))


def _total_changes(result, old: dict, path: str) -> list[Change]:
    """The total RMS of every output at every requirement time, against the baseline's ``totals``."""

    tot = old.get("totals")
    if not isinstance(tot, dict) or not isinstance(tot.get("total_rms_rad"), dict):
        raise InputError(f"the baseline {path!r} is not a gate result: model {result.model!r} has no totals",
                         field="--baseline")
    times = [float(t) for t in tot.get("times_s", [])]
    if times != [float(t) for t in result.times]:
        raise InputError(f"the baseline {path!r} is not comparable: the totals of {result.model!r} are at "
                         f"{times} s there, {list(result.times)} s here", field="--baseline")
    outputs = list(tot["total_rms_rad"])
    if outputs != list(result.outputs):
        raise InputError(f"the baseline {path!r} is not comparable: the outputs of {result.model!r} are "
                         f"{_listing(outputs)} there, {_listing(result.outputs)} here", field="--baseline")
    out = []
    for o, output in enumerate(result.outputs):
        values = tot["total_rms_rad"][output]
        if not isinstance(values, list) or len(values) != len(times):
            raise InputError(f"the baseline {path!r} is not a gate result: totals of {output!r} of "
                             f"{result.model!r} are not one number per time", field="--baseline")
        for k, t in enumerate(result.times):
            old_value = _number(values[k], f"{result.model}: totals.{output}[{k}]")
            out.append(Change(result.model, "total", f"{output} @ {time_label(t)}", "rad", old_value,
                              float(result.total_rms[k, o])))
    return out
