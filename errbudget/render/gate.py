"""Gate results → text: the verdict, the Markdown tables, the JSON document.

One or several models (:class:`~errbudget.ci.gate.GateResult` each),
optionally against a baseline (:class:`~errbudget.ci.baseline.BaselineComparison`).
Every value is shown in the unit the user wrote the requirement in (``nmi``
stays ``nmi``) beside SI. ASCII only, so that no console encoding can turn a
verdict into an encoding error. The JSON goes through
:func:`errbudget.render.budget.to_json`.
"""

from __future__ import annotations

import math

from ..model.times import time_label
from ..provenance import provenance
from .budget import instant_label, to_json
from .writers import markdown_table


def _number(value: float) -> str:
    """Four significant digits, without exponent for ordinary magnitudes."""
    v = float(value)
    if not math.isfinite(v):
        return str(v)
    if v != 0 and (abs(v) >= 1e4 and abs(v) < 1e9):
        return f"{v:.0f}"
    return f"{v:.4g}"


def _display(value_si: float, requirement) -> str:
    """``0.767 nmi (1420 m)``: the user's unit, then SI (SI alone when they are the same)."""
    si = requirement.si_unit
    if not requirement.unit or requirement.unit == si:
        return f"{_number(value_si)} {si}"
    return f"{_number(requirement.to_user(value_si))} {requirement.unit} ({_number(value_si)} {si})"


def _when(check) -> str:
    """Where the predicted value occurs: ``5.2 h`` (a window's largest value; its time for ``@ TIME``)."""
    return instant_label(check.time if check.time is not None else check.requirement.time)


def _percent(change: float) -> str:
    return "+inf%" if change == math.inf else f"{100 * change:+.1f}%"


def check_summary(check, radius: float | None = None) -> str:
    """One line about one requirement: predicted vs limit, margin, largest source (``radius`` is unused)."""
    r = check.requirement
    sigma = f"{r.sigma:g} sigma = " if r.sigma != 1 else ""
    relation = "<=" if check.passed else ">"
    share = "of the horizontal mean square" if r.horizontal else "of the variance"
    at = f" at {_when(check)}" if r.window else ""
    return (f"{r.text}: predicted {sigma}{_display(check.predicted, r)}{at} {relation} limit "
            f"{_display(check.limit, r)}, margin {_display(check.margin, r)} "
            f"({100 * check.margin_fraction:+.1f}%); largest source {check.largest_source} "
            f"({100 * check.largest_share:.0f}% {share})")


#: The basis of a gate on the free-inertial budget (:attr:`errbudget.ci.gate.GateResult.basis`): not repeated.
BUDGET_BASIS = "free-inertial budget"


def _on(result) -> str:
    """`` (on the error judged)`` for a filtered or aligned gate, empty for the free-inertial budget."""
    basis = getattr(result, "basis", BUDGET_BASIS)
    return "" if basis == BUDGET_BASIS else f" (on the {basis})"


def gate_verdict(result) -> str:
    """One line for one model: PASS or FAIL, how many requirements hold, and on which error when not the budget."""
    n, bad = len(result.checks), result.failures
    if not bad:
        return f"PASS: all {n} requirement{'s' if n != 1 else ''} hold for {result.model}{_on(result)}"
    worst = min(bad, key=lambda c: c.margin_fraction)
    return (f"FAIL: {len(bad)} of {n} requirement{'s' if n != 1 else ''} fail for {result.model}{_on(result)}; "
            f"worst: {check_summary(worst)}")


def error_line(error) -> str:
    """One line for a model that could not be evaluated (:class:`~errbudget.ci.gate.GateError`)."""
    what = "bad input" if error.exit_code == 2 else "numerical failure or internal error"
    named = error.message.startswith(f"{error.model}:")      # a model file's error names its file already
    return f"ERROR (exit {error.exit_code}, {what}): " + (error.message if named else f"{error.model}: {error.message}")


def overall_verdict(results, comparison=None, skipped=(), errors=()) -> str:
    """One line for the whole run: the requirements' verdict (one model: :func:`gate_verdict`), then the baseline's,
    then one :func:`error_line` per model that could not be evaluated."""
    line = _requirements_verdict(results, skipped, errors)
    if comparison is not None:
        line += "\n" + baseline_verdict(comparison)
    return "\n".join([line] + [error_line(e) for e in errors])


def _requirements_verdict(results, skipped, errors) -> str:
    if len(results) == 1 and not skipped and not errors:
        line = gate_verdict(results[0])
    else:
        checks = [c for r in results for c in r.checks]
        bad = [(r.model, c) for r in results for c in r.failures]
        models = f"{len(results)} model{'s' if len(results) != 1 else ''}"
        skip = f" ({len(skipped)} skipped: no requirements)" if skipped else ""
        skip += f" ({len(errors)} more could not be evaluated)" if errors else ""
        if not bad:
            line = f"PASS: all {len(checks)} requirements of {models} hold{skip}"
        else:
            model, worst = min(bad, key=lambda mc: mc[1].margin_fraction)
            line = (f"FAIL: {len(bad)} of {len(checks)} requirements of {models} fail{skip}; worst: {model}: "
                    f"{check_summary(worst)}")
    return line


def baseline_verdict(comparison) -> str:
    """One line: whether anything grew by more than the tolerance against the baseline."""
    tol = f"{100 * comparison.tolerance:g}%"
    bad = comparison.regressions
    if not bad:
        return f"BASELINE OK: no value grew by more than {tol} against {comparison.path}"
    worst = max(bad, key=lambda c: c.change)
    return (f"BASELINE FAIL: {len(bad)} value{'s' if len(bad) != 1 else ''} grew by more than {tol} against "
            f"{comparison.path}; worst: {worst.model}: {worst.name}: {_number(worst.baseline)} -> "
            f"{_number(worst.new)} {worst.unit} ({_percent(worst.change)})")


def _requirement_rows(results, comparison) -> list[dict]:
    several = len(results) > 1
    windows = any(c.requirement.window for r in results for c in r.checks)
    old = {(c.model, c.name): c for c in comparison.changes} if comparison is not None else {}
    rows = []
    for result in results:
        for c in result.checks:
            r = c.requirement
            sigma = f"{r.sigma:g} sigma: " if r.sigma != 1 else ""
            row = {"model": result.model} if several else {}
            row.update({"requirement": f"`{r.text}`", "predicted": sigma + _display(c.predicted, r)})
            if windows:   # where in the window the largest value is
                row["at"] = _when(c)
            row.update({"limit": _display(c.limit, r),
                        "margin": f"{_display(c.margin, r)} ({100 * c.margin_fraction:+.1f}%)"})
            if comparison is not None:
                ch = old[(result.model, r.text)]
                row["baseline"] = _display(ch.baseline, r)
                row["change"] = _percent(ch.change) + (" **WORSE**" if ch.regressed(comparison.tolerance) else "")
            row["largest source"] = f"{c.largest_source} ({100 * c.largest_share:.0f}%)"
            row["result"] = "pass" if c.passed else "**FAIL**"
            rows.append(row)
    return rows


def _table(rows: list[dict]) -> str:
    columns = [(k, [r[k] for r in rows]) for k in rows[0]]
    aligns = ["right" if k in ("predicted", "at", "limit", "margin", "baseline", "change") else "left"
              for k, _ in columns]
    return markdown_table(columns, colalign=aligns)


def totals_markdown(results, comparison) -> str:
    """The totals at the requirement times against the baseline: model, output, time, baseline, new, change."""
    several = len(results) > 1
    rows = []
    for c in comparison.changes:
        if c.kind != "total":
            continue
        row = {"model": c.model} if several else {}
        row.update({"total RMS": c.name, "baseline [rad]": f"{c.baseline:.6g}", "new [rad]": f"{c.new:.6g}",
                    "change": _percent(c.change),
                    "result": "**WORSE**" if c.regressed(comparison.tolerance) else "ok"})
        rows.append(row)
    if not rows:
        return ""
    columns = [(k, [r[k] for r in rows]) for k in rows[0]]
    aligns = ["right" if k in ("baseline [rad]", "new [rad]", "change") else "left" for k, _ in columns]
    return markdown_table(columns, colalign=aligns) + "\n"


def gate_markdown(results, comparison=None, skipped=(), errors=()) -> str:
    """The summary table of every requirement (a ``model`` column with several models), then the skipped
    models, the models that could not be evaluated and, against a baseline, the totals."""
    if not isinstance(results, (list, tuple)):
        results = [results]
    parts = [_table(_requirement_rows(results, comparison)) + "\n"] if any(r.checks for r in results) else []
    if skipped:
        parts.append("Skipped (no [[requirements]] and no --require): " + ", ".join(skipped) + "\n")
    if errors:
        parts.append("Not evaluated:\n\n" + "".join(f"- {error_line(e)}\n" for e in errors))
    if comparison is not None:
        totals = totals_markdown(results, comparison)
        if totals:
            parts.append(f"Total RMS at the requirement times against {comparison.path} "
                         f"(tolerance {100 * comparison.tolerance:g}%):\n\n{totals}")
    return "\n".join(parts)


def render_gate(results, comparison=None, skipped=(), errors=()) -> str:
    """Verdict line(s), blank line, Markdown tables."""
    if not isinstance(results, (list, tuple)):
        results = [results]
    return (f"{overall_verdict(results, comparison, skipped, errors)}\n\n"
            f"{gate_markdown(results, comparison, skipped, errors)}")


def step_summary(results, comparison=None, skipped=(), errors=()) -> str:
    """The Markdown appended to ``$GITHUB_STEP_SUMMARY``: a heading, the verdict, the tables; a run whose only
    model could not be evaluated gets :func:`error_summary`."""
    if not isinstance(results, (list, tuple)):
        results = [results]
    if not results and not skipped and len(errors) == 1:
        return error_summary(errors[0].model, errors[0].message, errors[0].exit_code)
    if len(results) == 1 and not skipped and not errors:
        head = f"{results[0].model} ({results[0].mechanisation})"
    else:
        head = f"{len(results) + len(errors)} models"
    return (f"### errbudget gate: {head}\n\n{overall_verdict(results, comparison, skipped, errors)}\n\n"
            f"{gate_markdown(results, comparison, skipped, errors)}\n")


def error_summary(model: str, message: str, exit_code: int) -> str:
    """The Markdown appended to ``$GITHUB_STEP_SUMMARY`` when the gate could not evaluate (exit 2 or 3)."""
    what = "bad input" if exit_code == 2 else "numerical failure or internal error"
    return f"### errbudget gate: {model}\n\nERROR (exit {exit_code}, {what}): {message}\n\n"


# ----------------------------------------------------------------------------- JSON


def _finite_or_none(value: float):
    return float(value) if math.isfinite(value) else None


def check_json(check, model: str, change=None, tolerance: float | None = None) -> dict:
    """One requirement: text, output, statistic, limit/predicted/margin in SI and in the user's unit, verdict.

    ``time_s`` is the requirement's time (a window's end), ``window_start_s`` a window's start (null for
    ``@ TIME``), ``time_of_max_s`` when the predicted value occurs (for a window, where its largest value is).
    """
    r = check.requirement
    unit = r.unit or r.si_unit
    limit_user = r.limit_as_written if r.limit_as_written is not None else r.to_user(check.limit)
    entry = {
        "model": model,
        "text": r.text,
        "output": r.output,
        "statistic": r.statistic,
        "time_s": r.time,
        "window_start_s": r.start,
        "time_of_max_s": check.time if check.time is not None else r.time,
        "sigma": r.sigma,
        "rate": r.rate,
        "limit_si": check.limit,
        "limit_si_unit": check.unit,
        "predicted_si": _finite_or_none(check.predicted),
        "margin_si": _finite_or_none(check.margin),
        "unit": unit,
        "limit": limit_user,
        "predicted": _finite_or_none(r.to_user(check.predicted)),
        "margin": _finite_or_none(r.to_user(check.margin)),
        "margin_fraction": _finite_or_none(check.margin_fraction),
        "holds": check.passed,
        "largest_source": check.largest_source,
        "largest_share": check.largest_share,
    }
    if change is not None:
        entry["baseline_predicted_si"] = change.baseline
        entry["change"] = _finite_or_none(change.change)
        entry["grew_beyond_tolerance"] = change.regressed(tolerance)
    return entry


def gate_json(results, comparison=None, skipped=(), models_used=None, errors=()) -> dict:
    """The gate as a JSON document.

    ``{"holds", "requirements": [...], "models": [...]}``: ``holds`` is the
    overall verdict (every requirement of every model, and no growth beyond the
    tolerance against a baseline); ``requirements`` lists every requirement of
    every model (:func:`check_json`, with its ``model``); ``models`` has one
    entry per model with its own ``holds``, its file and the total RMS of
    every output at the requirement times (``totals``, what ``--baseline``
    compares), skipped models with ``"skipped": true``, and models that could not
    be evaluated with ``"holds": false`` and an ``error`` object (``message``,
    ``exit_code``; such a run's ``holds`` is false). With a baseline, a
    ``baseline`` object gives the file, the tolerance and the regressions.
    ``models_used`` (the :class:`~errbudget.model.parameters.Model` objects by
    name) adds each model's ``provenance``; the document's own ``provenance``
    is that of the model when there is one, else the version alone.
    """

    models_used = models_used or {}
    if not isinstance(results, (list, tuple)):
        results = [results]
    changes = {(c.model, c.kind, c.name): c for c in comparison.changes} if comparison is not None else {}
    tol = comparison.tolerance if comparison is not None else None
    requirements, models = [], []
    for result in results:
        for c in result.checks:
            requirements.append(check_json(c, result.model, changes.get((result.model, "requirement",
                                                                         c.requirement.text)), tol))
        entry = {
            "model": result.model,
            "mechanisation": result.mechanisation,
            "model_path": result.model_path,
            "basis": getattr(result, "basis", BUDGET_BASIS),
            "holds": result.passed,
            "requirements": len(result.checks),
            "failures": len(result.failures),
            "totals": {
                "times_s": [float(t) for t in result.times],
                "total_rms_rad": {o: [float(v) for v in result.total_rms[:, i]] for i, o in enumerate(result.outputs)},
            },
        }
        if result.model in models_used:
            entry["provenance"] = provenance(models_used[result.model])
        if comparison is not None:
            entry["baseline_holds"] = not any(c.regressed(tol) for c in comparison.for_model(result.model))
        models.append(entry)
    models += [{"model": e.model, "holds": False, "error": {"message": e.message, "exit_code": e.exit_code}}
               for e in errors]
    models += [{"model": name, "skipped": True, "reason": "no requirements"} for name in skipped]
    holds = all(r.passed for r in results) and (comparison is None or comparison.passed) and not errors
    doc = {"holds": holds, "requirements": requirements, "models": models}
    if comparison is not None:
        doc["baseline"] = {
            "path": comparison.path, "tolerance": comparison.tolerance, "holds": comparison.passed,
            "regressions": [{"model": c.model, "kind": c.kind, "name": c.name, "unit": c.unit,
                             "baseline": c.baseline, "new": c.new, "change": _finite_or_none(c.change)}
                            for c in comparison.regressions],
        }
    only = list(models_used.values()) if len(results) == 1 and not skipped and not errors else []
    doc["provenance"] = provenance(only[0] if len(only) == 1 else None)
    return doc


def render_gate_json(results, comparison=None, skipped=(), models_used=None, errors=()) -> str:
    """:func:`gate_json` as text (:func:`errbudget.render.budget.to_json`)."""
    return to_json(gate_json(results, comparison, skipped, models_used, errors))


__all__ = ["check_summary", "error_line", "gate_verdict", "overall_verdict", "baseline_verdict", "gate_markdown", "render_gate",
           "step_summary", "error_summary", "check_json", "gate_json", "render_gate_json", "totals_markdown",
           "time_label"]
