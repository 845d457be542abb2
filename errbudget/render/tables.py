"""Rendering of report tables, allocations and sweeps as Markdown, CSV and JSON.

Companion of :mod:`errbudget.render.budget` (which renders budgets). CSV: one header
row of ``snake_case [unit]`` names, full float precision, numbers as numbers.
Markdown: pipe tables (:mod:`errbudget.render.writers`; a DataFrame's own
``to_markdown`` for the report tables and sweeps, which are DataFrames), with notes under the table.
JSON: SI values plus display values; ``null`` for an unlimited magnitude.
"""

from __future__ import annotations

import math

from .. import units
from ..model.keys import display, shown
from ..model.times import time_label
from .budget import instant_label, to_csv, to_json
from .writers import columns_of, markdown_table

#: Float format of Markdown tables.
MD_FLOAT = ".4g"


def _md(frame) -> str:
    return frame.to_markdown(index=False, floatfmt=MD_FLOAT)


# --------------------------------------------------------------------------- report tables

def table_markdown(table, *, level: int = 2) -> str:
    """One report table as Markdown: heading, constants and method, the table, notes."""
    head = "#" * level
    consts = ", ".join(f"{name} = {value:g} {unit}" for name, value, unit in table.constants)
    n = len(table.comparisons)
    bad = len(table.disagreements)
    status = (f"all {n} compared cells round to the printed values" if not bad
              else f"{bad} of {n} compared cells differ from the printed values beyond rounding")
    label = "Example 2 (4.21)" if table.id == "example-2" else f"Table {table.id}"
    parts = [f"{head} {label}: {table.title}", "",
             f"Method: {table.method}. Constants: {consts}. Columns *_printed are the report's values, *_ratio "
             f"= computed / printed; {status}.", "",
             _md(table.frame(with_meta=False)), ""]
    if table.notes:
        parts += ["Notes:", ""] + [f"- {note}" for note in table.notes] + [""]
    return "\n".join(parts)


def table_csv(table) -> str:
    """One report table as CSV (with its constants and method as columns)."""
    return to_csv(table.frame(with_meta=True))


def tables_markdown(tables) -> str:
    """Several report tables as one Markdown document."""
    parts = ["# The report's tables, regenerated", ""]
    parts += [table_markdown(t) for t in tables]
    return "\n".join(parts)


# --------------------------------------------------------------------------- allocation

def _shown(x: float, scale: float) -> float | None:

    return shown(x, scale) if math.isfinite(x) else None


def allocation_json(a) -> dict:
    """The allocation in the documented JSON shape (display units; SI beside them)."""
    req = a.requirement
    return {
        "requirement": req.text,
        "model": a.model,
        "output": req.output,
        "time_s": req.time,
        "window_start_s": req.start,
        "time_of_max_s": a.time,
        "allocated_time_of_max_s": a.allocated_time,
        "sigma": req.sigma,
        "statistic": req.statistic,
        "unit": req.unit,       # the requirement's own unit (nmi stays nmi), for limit and predicted
        "limit": req.limit_as_written if req.limit_as_written is not None else req.to_user(req.from_angle(a.limit,
                                                                                                          a.radius)),
        "predicted": req.to_user(req.from_angle(a.predicted, a.radius)),
        "limit_rad": a.limit,
        "predicted_rad": a.predicted,
        "met": a.met,
        "predicted_allocated_rad": a.predicted_allocated,
        **({"basis": a.basis, "floor_rad": a.floor} if a.basis else {}),
        **({"driven_by": {n: list(steps) for n, steps in a.driven.items()}} if a.driven else {}),
        "sources": [
            {"name": s.name, "unit": s.unit, "value": s.shown(s.value),
             "alone_max": _shown(s.alone_max, s.unit_scale), "allocated": _shown(s.allocated, s.unit_scale),
             "kind": s.kind, "acts_on": s.acts_on, "weight": s.weight, "contribution_rad": s.contribution,
             "own_peak_time_s": s.peak_time,
             "sensitivity_rad_per_unit": s.sensitivity * s.unit_scale}
            for s in a.sources
        ],
        "params": [
            {"name": p.name, "unit": p.unit, "value": _shown(p.value, p.unit_scale), "max": _shown(p.max, p.unit_scale),
             "limited_by": p.limited_by, "predicted_at_max_rad": p.predicted_at_max}
            for p in a.params
        ],
        "requirements": [{"requirement": c.requirement.text, "limit_rad": c.limit, "predicted_rad": c.predicted,
                          "predicted_allocated_rad": c.predicted_allocated, "time_of_max_s": c.time,
                          "allocated_time_of_max_s": c.allocated_time} for c in a.checks],
    }


def allocation_rows(a) -> list[dict]:
    """One row per source, then one per parameter (``row_type``), display units in column ``unit``."""
    rows = []
    for s in a.sources:
        rows.append({"row_type": "source", "name": s.name, "kind": s.kind, "unit": s.unit,
                     "value": s.shown(s.value), "alone_max": _nan(s.alone_max / s.unit_scale),
                     "allocated": _nan(s.allocated / s.unit_scale), "weight": s.weight,
                     "contribution [rad]": s.contribution, "contribution [arcsec]": s.contribution * _arcsec(),
                     "limited_by": "" if s.sensitivity > 0 else "no effect"})
    for p in a.params:
        rows.append({"row_type": "param", "name": p.name, "kind": "", "unit": p.unit, "value": p.value / p.unit_scale,
                     "alone_max": _nan(p.max / p.unit_scale), "allocated": float("nan"), "weight": float("nan"),
                     "contribution [rad]": float("nan"), "contribution [arcsec]": float("nan"),
                     "limited_by": p.limited_by})
    return rows


def allocation_frame(a):
    """:func:`allocation_rows` as a :class:`pandas.DataFrame`."""
    import pandas as pd

    return pd.DataFrame(allocation_rows(a))


def _nan(x: float) -> float:
    """An unlimited value is an empty CSV cell (a spreadsheet reads no number as 'inf')."""
    return x if math.isfinite(x) else float("nan")


def _arcsec() -> float:
    return units.factor("rad", "arcsec")


def allocation_csv(a) -> str:
    """CSV: one header row; ``alone_max`` holds a parameter's ``max``; an empty cell is unlimited."""
    return to_csv(allocation_rows(a))


def allocation_markdown(a) -> str:
    """The component-accuracy table as Markdown."""
    req = a.requirement
    arcsec = _arcsec()
    metres = f" = {a.limit * a.radius:.4g} m" if req.position else ""   # a heading in metres means nothing
    when = (f"at {time_label(req.time)}" if not req.window else
            f"over {time_label(req.start)} to {time_label(req.time)}, on the largest value in the window"
            + (f" of value(t) x {time_label(req.time)} / t" if req.rate else ""))
    lines = [f"# Component accuracy: {a.model}", "",
             f"Requirement `{req.text}`: limit {a.limit:.6g} rad = {a.limit * arcsec:.4g} arcsec{metres} {when}"
             + (f", on {req.sigma:g} sigma" if req.sigma != 1 else "")
             + (f" (as written: {req.to_user(req.from_angle(a.limit, a.radius)):.6g} {req.unit}; the model predicts "
                f"{req.to_user(req.from_angle(a.predicted, a.radius)):.6g} {req.unit})"
                if req.unit not in ("", "rad", "m") else "") + ".",
             f"The model as it is predicts {a.predicted:.6g} rad ({a.predicted * arcsec:.4g} arcsec)"
             + (f", largest at {instant_label(a.time)}" if a.time is not None else "") + ": "
             f"{'met' if a.met else 'NOT met'} (ratio {a.predicted / a.limit:.4f}).", "",
             *([f"Checked against {a.basis}. The fix noise, {a.floor * arcsec:.4g} arcsec RMS, is a floor no source "
                "magnitude changes: the sources share the rest of the variance budget, and `alone max` keeps it.", ""]
               if a.basis else []),
             "`alone max` is the largest magnitude that meets the requirement with every other source at zero; "
             "`allocated` is a joint allocation that meets it with equality, each source taking the share "
             "weight / sum of weights of the variance budget. Both were checked by running the budget again.", ""]
    if a.checks:   # the columns are the smallest over the requirements: only the binding one is met with equality
        lines[-2] = ("With several requirements each column is, per source, the smallest over the requirements: "
                     "`alone max` of the largest magnitude that meets that requirement with every other source at "
                     "zero, `allocated` of the joint allocation (each source taking the share weight / sum of "
                     "weights of the variance budget) that meets that requirement with equality. So every "
                     "requirement holds, with margin where another requirement binds a source harder. Both were "
                     "checked by running the budget again.")
    for name, steps in a.driven.items():   # a single-axis g-drift's row is k V: "every other source at zero" is 0
        lines[-1:-1] = [f"The row of {name!r} is its coefficient times the velocity step it rides on "
                        f"({', '.join(repr(n) for n in steps) or 'none'}): its `alone max` holds with the steps as the "
                        "model has them, its `allocated` with the allocated steps."]
    if a.basis:    # the verification runs were runs of the filter
        lines[-2] = lines[-2].replace("running the budget again", "running the filter again")
    if a.checks:  # several requirements: the binding one above, every one here
        lines += [f"Every one of {len(a.checks)} requirements holds with both columns (the smallest magnitude "
                  "over the requirements):", ""]
        lines += [f"- `{c.requirement.text}`: now {c.predicted / c.limit:.4f} of the limit, allocated "
                  f"{c.predicted_allocated / c.limit:.6f}" for c in a.checks] + [""]

    def show(x, fmt=MD_FLOAT):
        if math.isnan(x):
            return "none"
        return "unlimited" if not math.isfinite(x) else format(x, fmt)

    table = columns_of([{"source": s.name, "kind": s.kind, "unit": s.unit or "-", "value": s.shown(s.value),
                           "alone max": show(s.shown(s.alone_max)), "allocated": show(s.shown(s.allocated)),
                           "weight": s.weight, "now [arcsec]": s.contribution * arcsec,
                           **({"own peak at": instant_label(s.peak_time) if s.peak_time is not None else "-"}
                              if req.window else {})} for s in a.sources])
    if req.window:
        lines += ["A window requirement holds over the whole window: `alone max` is set by the source's own "
                  "largest contribution in the window (at `own peak at`), `allocated` by the total's largest "
                  "value, wherever in the window each falls.", ""]
    lines += [markdown_table(table, floatfmt=MD_FLOAT), "",
              f"With the allocated magnitudes: {a.predicted_allocated:.9g} rad against {a.limit:.9g} rad "
              f"(ratio {a.predicted_allocated / a.limit if a.limit else float('nan'):.9f})"
              + (f", largest at {instant_label(a.allocated_time)}" if a.allocated_time is not None else "") + ".", ""]
    if a.params:
        ptable = columns_of([{"parameter": p.name, "unit": p.unit or "-", "value": p.value / p.unit_scale,
                                "max": show(p.max / p.unit_scale, ".6g"), "limited by": p.limited_by}
                               for p in a.params])
        lines += ["## Parameters", "",
                  "The largest value of each parameter, every source at its magnitude, that meets the requirement.",
                  "", markdown_table(ptable, floatfmt=".6g"), ""]
    return "\n".join(lines)


def allocations_markdown(allocations) -> str:
    """Several allocations of one model (one per requirement) as one Markdown document."""
    parts = []
    for a in allocations:
        text = allocation_markdown(a)
        parts.append(text.replace(f"# Component accuracy: {a.model}", f"# Component accuracy: {a.model}: "
                                  f"`{a.requirement.text}`", 1))
    return "\n".join(parts)


def allocations_csv(allocations) -> str:
    """Several allocations as one CSV, a ``requirement`` column first."""
    rows = [{"requirement": a.requirement.text, **row} for a in allocations for row in allocation_rows(a)]
    return to_csv(rows)


def render_allocation(a, fmt: str) -> str:
    """The allocation as ``md``, ``csv`` or ``json``."""
    if fmt == "json":
        return to_json(allocation_json(a))
    if fmt == "csv":
        return allocation_csv(a)
    return allocation_markdown(a)


# --------------------------------------------------------------------------- sweeps

def sweep_json(result) -> dict:
    """The sweep: its parameters and metrics, then one record per grid point."""

    return {
        "model": result.model,
        "vary": [{"name": v.key.key, "unit": v.key.unit, "values": [display(v.key, x) for x in v.values]}
                 for v in result.varies],
        "metrics": [{"name": m.name, "text": m.text} for m in result.metrics],
        "rows": result.rows(),
    }


def sweep_markdown(result) -> str:
    """The sweep grid as Markdown."""
    metrics = "; ".join(f"`{m.text}`" for m in result.metrics)
    return "\n".join([f"# Sweep: {result.model}", "", f"Metrics: {metrics} (total RMS of all sources).", "",
                      _md(result.frame()), ""])


def render_sweep(result, fmt: str) -> str:
    """The sweep as ``md``, ``csv`` or ``json``."""
    if fmt == "json":
        return to_json(sweep_json(result))
    if fmt == "csv":
        return to_csv(result.frame())
    return sweep_markdown(result)
