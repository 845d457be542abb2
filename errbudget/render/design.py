"""Rendering of ``optimize`` and ``sensitivity`` results: Markdown, CSV, JSON, xlsx sheets, plots.

Tables are lists of ``(header, values)`` columns (:mod:`errbudget.render.writers`): CSV
headers are ``snake_case [unit]``, numbers at full precision, an empty cell for an
unlimited margin. ``optimize``'s CSV is the choice, one row per part (with
``--pareto`` the Pareto front, one row per limit factor); JSON and Markdown hold
everything; xlsx has one sheet per table.
"""

from __future__ import annotations

import math

from ..model.keys import shown
from .output import write_bytes
from .plot import plot_format, render_figure
from .writers import columns_of, csv_text, markdown_table

#: Float format of the Markdown tables.
MD_FLOAT = ".4g"


def _finite(x: float) -> float:
    return x if math.isfinite(x) else float("nan")


# --------------------------------------------------------------------------- optimize

def choice_rows(design, columns=()) -> list[dict]:
    """One row per part: the grade, its magnitude, cost (and mass, power), margin and binding requirement."""
    rows = []
    for p in design.parts:
        row = {"part": p.part, "sources": "; ".join(p.sources), "grade": p.grade, "magnitude": p.text,
               "unit": p.unit, "value": shown(p.value, p.unit_scale), "cost": p.cost}
        row.update({c: dict(p.extra).get(c, float("nan")) for c in columns})
        row.update({"margin [factor]": _finite(p.margin), "max_value": _finite(p.max_value / p.unit_scale),
                    "binding": p.binding})
        rows.append(row)
    return rows


def requirement_rows(design) -> list[dict]:
    """One row per requirement: predicted with the choice, the limit and the best grades' value (SI)."""
    return [{"requirement": c.requirement.text, "unit": c.requirement.si_unit, "predicted": c.predicted,
             "limit": c.limit, "best_grades": c.best, "margin": c.limit - c.predicted,
             "met": "yes" if c.passed else "no",
             **({"at [h]": c.time / 3600.0} if any(k.time is not None for k in design.checks) else {})}
            for c in design.checks]


def pareto_rows(result) -> list[dict]:
    """One row per limit factor: each requirement's limit so scaled (in its own unit), the cost of the cheapest
    choice (empty when none meets it) and the grades."""
    rows = []
    for d in result.pareto:
        row = {"limit_factor": d.factor}
        row.update({f"limit: {c.requirement.text} [{c.requirement.unit or c.requirement.si_unit}]":
                    c.requirement.to_user(c.limit) for c in d.checks})
        row.update({"feasible": "yes" if d.feasible else "no", "cost": d.cost})
        row.update({c: (v if d.feasible else float("nan")) for c, v in d.totals})
        row.update({f"grade: {p.part}": (p.grade if d.feasible else "") for p in d.parts})
        rows.append(row)
    return rows


def optimize_json(result) -> dict:
    """SI values; ``null`` for an unlimited margin."""
    def num(x):
        return x if math.isfinite(x) else None

    def design(d):
        return {"feasible": d.feasible, "limit_factor": d.factor, "cost": num(d.cost), "totals": dict(d.totals),
                "parts": [{"part": p.part, "sources": list(p.sources), "grade": p.grade, "index": p.index,
                           "magnitude": p.text, "value_si": p.value, "unit": p.unit, "unit_scale": p.unit_scale,
                           "cost": p.cost, **dict(p.extra), "margin": num(p.margin), "max_value_si": num(p.max_value),
                           "binding": p.binding} for p in d.parts],
                "requirements": [{"requirement": c.requirement.text, "unit": c.requirement.si_unit,
                                  "predicted": c.predicted, "limit": c.limit, "best_grades": c.best,
                                  "met": c.passed, **({} if c.time is None else {"time_of_max_s": c.time})}
                                 for c in d.checks]}

    return {"model": result.design.model, "catalog": result.catalog_path, "minimize": result.minimize,
            "caps": dict(result.caps), "design": design(result.design),
            "pareto": [design(d) for d in result.pareto]}


def optimize_sheets(result) -> dict:
    """xlsx sheets: ``choice``, ``requirements`` and (with a front) ``pareto``."""
    sheets = {"choice": columns_of(choice_rows(result.design, result.columns)),
              "requirements": columns_of(requirement_rows(result.design))}
    if result.pareto:
        sheets["pareto"] = columns_of(pareto_rows(result))
    return sheets


def render_optimize(result, fmt: str) -> str:
    """``md`` (everything) or ``csv`` (the choice; the Pareto front when there is one)."""
    if fmt == "csv":
        rows = pareto_rows(result) if result.pareto else choice_rows(result.design, result.columns)
        return csv_text(columns_of(rows))
    d = result.design
    totals = "".join(f", {c} {v:g}" for c, v in d.totals)
    goal = "Cheapest" if result.minimize == "cost" else f"Least-{result.minimize}"
    caps = "".join(f"; {c} <= {v:g}" for c, v in result.caps)
    if d.feasible:
        head = [f"# {goal} design of {d.model} from {result.catalog_path}", "",
                f"Total cost {d.cost:g}{totals}; every requirement met{caps}. Margin: the factor by which a part's "
                "magnitude could grow, the others fixed, before the binding requirement fails."]
    else:
        head = [f"# No design of {d.model} from {result.catalog_path} meets every requirement", "",
                infeasible_line(d).removeprefix("optimize: ") + ". Below: every part at its best grade."]
    parts = [*head, "", markdown_table(columns_of(choice_rows(d, result.columns)), floatfmt=MD_FLOAT), "",
             "## Requirements", "",
             markdown_table(columns_of(requirement_rows(d)), floatfmt=MD_FLOAT), ""]
    if result.pareto:
        parts += ["## Pareto front: cost against every limit times a factor", "",
                  markdown_table(columns_of(pareto_rows(result)), floatfmt=MD_FLOAT), ""]
    return "\n".join(parts)


def infeasible_line(design) -> str:
    """One line: the requirements no choice meets, each with the best that can be had (SI), or the caps."""
    if not design.failing and design.caps_note:
        return f"optimize: no choice meets the requirements {design.caps_note}"
    fails = "; ".join(f"{c.requirement.text!r} needs <= {c.limit:.6g} {c.requirement.si_unit}, the best grades give "
                      f"{c.best:.6g} {c.requirement.si_unit}" for c in design.failing)
    return f"optimize: no choice meets the requirements: {fails}"


def pareto_figure(result):
    """Cost of the cheapest choice against the limit factor (a step plot; gaps where none meets it)."""
    from matplotlib.figure import Figure
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    fig = Figure(figsize=(6.4, 4.0))
    ax = fig.add_subplot(1, 1, 1)
    x = [d.factor for d in result.pareto]
    y = [d.cost if d.feasible else float("nan") for d in result.pareto]
    ax.plot(x, y, "o-", drawstyle="steps-post")
    ax.set_xscale("log")
    ax.xaxis.set_major_formatter(ScalarFormatter())
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xticks(x, [f"{f:g}" for f in x], fontsize=7, rotation=45)
    ax.set_xlabel("limit factor (every requirement's limit times this)")
    ax.set_ylabel("cost of the cheapest choice")
    ax.set_title(f"Pareto front, {result.design.model}")
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    return fig


def plot_pareto(result, path) -> None:
    """:func:`pareto_figure` to ``path`` (.png or .svg), atomically."""
    write_bytes(path, render_figure(pareto_figure(result), plot_format(path, field="--plot")))


# --------------------------------------------------------------------------- sensitivity

def sensitivity_rows(result) -> list[dict]:
    """Long format: one row per (source or parameter, target), display units for the parameter."""
    rows = []
    for s in result.rows:
        for j, t in enumerate(result.targets):
            rows.append({"name": s.name, "kind": s.kind, "value": shown(s.value, s.unit_scale), "unit": s.unit,
                         "target": t.label, "target_value": float(result.totals[j]), "target_unit": t.unit,
                         "elasticity": float(s.elasticity[j]), "derivative_per_unit": float(s.derivative[j]),
                         "method": s.method, "step_si": s.step, "converged": "yes" if s.converged else "no"})
    return rows


def _wide(result) -> list[dict]:
    rows = []
    for s in result.rows:
        row = {"name": s.name, "value": shown(s.value, s.unit_scale), "unit": s.unit}
        for j, t in enumerate(result.targets):
            row[f"E: {t.label}"] = float(s.elasticity[j]) if s.value != 0 else float("nan")
        row["method"] = s.method + ("" if s.converged else " (not converged)")
        rows.append(row)
    return rows


def _zero_rows(result) -> list[dict]:
    rows = []
    for s in result.rows:
        if s.value != 0:
            continue
        row = {"name": s.name, "unit": s.unit}
        for j, t in enumerate(result.targets):
            # one header for every row (parameters of different units share the table): per the row's unit
            row[f"dT/dp: {t.label} [{t.unit} per unit]"] = float(s.derivative[j])
        row["method"] = s.method + ("" if s.converged else " (not converged)")
        rows.append(row)
    return rows


def sensitivity_json(result) -> dict:
    """SI values; elasticities ``null`` where the parameter is 0 (then ``derivative_per_unit`` applies)."""
    def num(x):
        return float(x) if math.isfinite(x) else None

    return {"model": result.model,
            "targets": [{"label": t.label, "unit": t.unit, "time_s": t.time, "output": t.output,
                         "value": float(v), **({} if w is None else {"time_of_max_s": w})}
                        for t, v, w in zip(result.targets, result.totals, _peak_times(result))],
            "rows": [{"name": s.name, "kind": s.kind, "value_si": s.value, "unit": s.unit, "unit_scale": s.unit_scale,
                      "elasticity": [num(e) for e in s.elasticity],
                      "derivative_per_unit": [num(d) for d in s.derivative], "method": s.method,
                      "step_si": s.step, "converged": s.converged} for s in result.rows]}


def _peak_times(result) -> tuple:
    """Per target the time of a window's largest value, s (None for the others)."""
    return result.peak_times or (None,) * len(result.targets)


def render_sensitivity(result, fmt: str) -> str:
    """``md`` (elasticities per target, and derivatives of the parameters that are 0) or ``csv`` (long format)."""
    if fmt == "csv":
        return csv_text(columns_of(sensitivity_rows(result)))
    parts = [f"# Sensitivities of {result.model}", "",
             "E = d ln(target) / d ln(parameter): the percent change of the error per percent of the parameter. "
             "Sources: exact (their share of the variance); parameters: Richardson-checked differences of runs.", "",
             "Targets: " + "; ".join(f"{t.label} = {v:.6g} {t.unit}" + ("" if w is None else f" (at {w / 3600:.4g} h)")
                                     for t, v, w in zip(result.targets, result.totals, _peak_times(result))),
             "", markdown_table(columns_of(_wide(result)), floatfmt=MD_FLOAT), ""]
    zero = _zero_rows(result)
    if zero:
        parts += ["## Parameters at 0: the derivative per display unit", "",
                  markdown_table(columns_of(zero), floatfmt=MD_FLOAT), ""]
    return "\n".join(parts)


#: Bars per tornado panel (the largest |E|).
TORNADO_BARS = 12


def tornado_figure(result):
    """One panel per target: the largest elasticities as horizontal bars, largest on top."""
    from matplotlib.figure import Figure

    n = len(result.targets)
    fig = Figure(figsize=(7.5, 0.6 + 3.2 * n))
    for j, t in enumerate(result.targets):
        ax = fig.add_subplot(n, 1, j + 1)
        rows = [(s.name.removeprefix("sources.").removesuffix(".value"), float(s.elasticity[j]))
                for s in result.rows if s.value != 0 and math.isfinite(float(s.elasticity[j]))]
        rows = sorted(rows, key=lambda r: abs(r[1]), reverse=True)[:TORNADO_BARS][::-1]
        names, values = [r[0] for r in rows], [r[1] for r in rows]
        ax.barh(range(len(rows)), values, color=["tab:red" if v > 0 else "tab:blue" for v in values])
        ax.set_yticks(range(len(rows)), names, fontsize=8)
        ax.axvline(0.0, color="black", linewidth=0.8)
        ax.set_title(t.label, fontsize=9)
        ax.set_xlabel("elasticity d ln(error) / d ln(parameter)", fontsize=8)
        ax.grid(True, axis="x", alpha=0.3)
    fig.tight_layout()
    return fig


def plot_tornado(result, path) -> None:
    """:func:`tornado_figure` to ``path`` (.png or .svg), atomically."""
    write_bytes(path, render_figure(tornado_figure(result), plot_format(path, field="--plot")))
