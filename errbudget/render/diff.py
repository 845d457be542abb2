"""Rendering of ``errbudget diff`` (:mod:`errbudget.ci.diff`) as Markdown, CSV, JSON and workbook sheets."""

from __future__ import annotations

import math

from .. import units
from ..model.times import time_label
from .budget import to_json
from .writers import Column, csv_text, markdown_table


def _num(x):
    return float("nan") if x is None or (isinstance(x, float) and not math.isfinite(x)) else x


def diff_columns(d) -> list[Column]:
    """One row per output, source and time: old, new, change (rad and arcsec), ratio, and whether it exceeds."""
    arcsec = units.factor("rad", "arcsec")
    rows = d.rows

    def scaled(values, k):
        return [float("nan") if v is None else v * k for v in values]

    old, new, change = [r.old for r in rows], [r.new for r in rows], [r.change for r in rows]
    return [("output", [r.output for r in rows]), ("source", [r.source for r in rows]),
            ("time [s]", [r.time for r in rows]),
            ("old_rms [rad]", scaled(old, 1.0)), ("new_rms [rad]", scaled(new, 1.0)),
            ("change [rad]", scaled(change, 1.0)),
            ("old_rms [arcsec]", scaled(old, arcsec)), ("new_rms [arcsec]", scaled(new, arcsec)),
            ("change [arcsec]", scaled(change, arcsec)),
            ("ratio [1]", [_num(r.ratio) for r in rows]),
            ("exceeds", ["yes" if d.exceeds(r) else "" for r in rows])]


def param_columns(d) -> list[Column]:
    """The changed model parameters: key, SI unit, old and new value, and both in the model file's unit."""
    return [("parameter", [p.key for p in d.params]), ("unit", [p.unit for p in d.params]),
            ("old", [p.old for p in d.params]), ("new", [p.new for p in d.params]),
            ("file_unit", [p.file_unit for p in d.params]),
            ("old_in_file_unit", [_num(p.old_in_file_unit) for p in d.params]),
            ("new_in_file_unit", [_num(p.new_in_file_unit) for p in d.params])]


def _as_written(p) -> str:
    """``0.01 deg/h -> 0.011 deg/h``: a change in the model file's unit ("" when it has none)."""
    if not p.file_unit:
        return ""
    def one(v):
        return "(none)" if v is None else f"{v:.9g} {p.file_unit}"
    return f"{one(p.old_in_file_unit)} -> {one(p.new_in_file_unit)}"


def diff_verdict(d) -> str:
    """One line: the comparison holds, or which totals grew beyond the tolerance."""
    tol = f"{100 * d.tolerance:g}%"
    if d.passed:
        return f"no total grew by more than {tol} ({d.old_name} -> {d.new_name})"
    worst = ", ".join(f"{r.output} total @ {time_label(r.time)} +{100 * (r.ratio - 1):.3g}%"
                      if math.isfinite(r.ratio) else f"{r.output} total @ {time_label(r.time)} from 0"
                      for r in d.regressions)
    return f"{len(d.regressions)} total(s) grew by more than {tol}: {worst}"


def diff_json(d) -> dict:
    """The comparison as JSON (SI radians); ``passed`` false when a total grew beyond the tolerance."""
    return {
        "old": d.old_name, "new": d.new_name, "model_old": d.model_old, "model_new": d.model_new,
        "tolerance": d.tolerance, "passed": d.passed,
        "rows": [{"output": r.output, "source": r.source, "time_s": r.time, "old_rms_rad": r.old,
                  "new_rms_rad": r.new, "change_rad": r.change,
                  "ratio": r.ratio if r.ratio is None or math.isfinite(r.ratio) else None,
                  "exceeds": d.exceeds(r)} for r in d.rows],
        "parameters": [{"key": p.key, "unit": p.unit, "old": p.old, "new": p.new,
                        **({"file_unit": p.file_unit, "old_in_file_unit": p.old_in_file_unit,
                            "new_in_file_unit": p.new_in_file_unit} if p.file_unit else {})} for p in d.params],
        "model_files": [{"model_path": path, "model_sha256": sha} for path, sha in d.files],
        "notes": list(d.notes),
    }


def diff_markdown(d) -> str:
    """Markdown: the verdict, the changed parameters, per output the table of old, new, change and ratio."""
    arcsec = units.factor("rad", "arcsec")
    lines = [f"# Budget diff: {d.old_name} -> {d.new_name}", "", f"{'PASS' if d.passed else 'FAIL'}: "
             f"{diff_verdict(d)}.", ""]
    lines += [f"Note: {n}." for n in d.notes] + ([""] if d.notes else [])
    shown = [f"`{path}` (sha256 {sha[:12]})" for path, sha in d.files if path and sha]
    if len(shown) == 2:
        lines += [f"Models: {d.model_old} {shown[0]} -> {d.model_new} {shown[1]}"
                  + (" (the same file contents)." if d.files[0][1] == d.files[1][1] else "."), ""]
    if d.params:
        table = param_columns(d)[:4] + [("in the model file", [_as_written(p) for p in d.params])]
        lines += ["## Changed model parameters (SI, and as the model file writes them)", "",
                  markdown_table(table, floatfmt=".9g"), ""]
    elif not d.notes:
        lines += ["The two models are the same (provenance).", ""]
    for output in dict.fromkeys(r.output for r in d.rows):
        rows = [r for r in d.rows if r.output == output]
        table = [("source", [r.source for r in rows]), ("time", [time_label(r.time) for r in rows]),
                 ("old [arcsec]", [_num(r.old and r.old * arcsec) for r in rows]),
                 ("new [arcsec]", [_num(r.new and r.new * arcsec) for r in rows]),
                 ("change [arcsec]", [_num(r.change and r.change * arcsec) for r in rows]),
                 ("ratio", [_num(r.ratio) for r in rows]),
                 ("", ["EXCEEDS" if d.exceeds(r) else "" for r in rows])]
        lines += [f"## {output}", "", markdown_table(table, floatfmt=".6g", missingval="-"), ""]
    return "\n".join(lines)


def diff_sheets(d) -> dict[str, list[Column]]:
    """Workbook sheets: ``diff`` (every row) and ``parameters`` (the changed ones)."""
    return {"diff": diff_columns(d), "parameters": param_columns(d)}


def render_diff(d, fmt: str) -> str:
    """``md``, ``csv`` or ``json`` text (JSON without provenance: :func:`errbudget.provenance.with_provenance`)."""
    if fmt == "json":
        return to_json(diff_json(d))
    if fmt == "csv":
        return csv_text(diff_columns(d))
    return diff_markdown(d)
