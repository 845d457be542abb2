"""Check results → text: the Monte Carlo validation (and, re-exported, the accuracy gate).

The companion of :mod:`errbudget.render.budget` for the two commands that end in a
verdict (``montecarlo``; ``gate``, whose text is in :mod:`errbudget.render.gate`): Markdown, CSV (ASCII ``snake_case [unit]``
headers, full precision) and JSON (SI radians). Display units appear only here
and in :mod:`errbudget.render.budget`. The text is ASCII, so that no console encoding
can turn a verdict into an encoding error.
"""

from __future__ import annotations

import math

import numpy as np

from .. import units
from ..model.times import time_label
from .budget import to_csv, to_json
from .writers import columns_of, markdown_table

_ARCSEC = units.factor("rad", "arcsec")


def _number(value: float) -> str:
    """Four significant digits, without exponent for ordinary magnitudes."""
    v = float(value)
    if v != 0 and (abs(v) >= 1e4 and abs(v) < 1e9):
        return f"{v:.0f}"
    return f"{v:.4g}"


# ----------------------------------------------------------------------------- Monte Carlo


def percent(level: float) -> str:
    """A confidence level as a percentage with the digits that show its distance from 100 %.

    >>> percent(0.99), percent(1 - 0.01 / 648)
    ('99%', '99.9985%')
    """
    miss = 100.0 * (1.0 - level)
    digits = max(0, math.ceil(-math.log10(miss)) + 1) if 0 < miss < 1 else 0
    return f"{100.0 * level:.{digits}f}%" if digits else f"{100.0 * level:g}%"


def montecarlo_verdict(result) -> str:
    """One line: consistent or not, with runs, seed and the band's confidence."""
    basis = (f"{result.runs} runs, seed {result.seed}; {percent(result.confidence)} family-wise chi-square band, "
             f"Bonferroni over {result.comparisons} comparisons ({percent(result.level)} each)")
    if result.consistent:
        return f"consistent: every sample RMS is inside its band; {basis}"
    labels = record_labels(result.times)          # a fix's two records told apart
    fails = [(row.name, result.outputs[o], labels[k]) for row in (*result.rows, result.total)
             for k, o in zip(*np.nonzero(~row.within))]
    where = "; ".join(f"{name} {output} at {label}" for name, output, label in fails[:5])
    more = f" and {len(fails) - 5} more" if len(fails) > 5 else ""
    return f"INCONSISTENT: {len(fails)} sample RMS outside the band: {where}{more}; {basis}"


def montecarlo_rows(result) -> list[dict]:
    """Long-format rows: one per output, source (and total) and time, SI."""
    rows = []
    for o, output in enumerate(result.outputs):
        for row in (*result.rows, result.total):
            for k, t in enumerate(result.times):
                pred = float(row.predicted_rms[k, o])
                sample = float(row.sample_rms[k, o])
                rows.append({
                    "output": output, "source": row.name, "kind": row.kind, "time [s]": float(t),
                    "predicted_rms [rad]": pred, "sample_rms [rad]": sample,
                    "sample_over_predicted [1]": sample / pred if pred > 0 else (1.0 if sample == 0 else float("inf")),
                    "band_low_rms [rad]": float(row.band_low[k, o]), "band_high_rms [rad]": float(row.band_high[k, o]),
                    "inside_band": bool(row.within[k, o]),
                })
    return rows


def montecarlo_json(result) -> dict:
    """The documented JSON shape (total first), followed by the bands and the per-source rows."""
    def per_output(array):
        return {o: [float(v) for v in array[:, i]] for i, o in enumerate(result.outputs)}

    def band(row):
        return {o: {"low": [float(v) for v in row.band_low[:, i]], "high": [float(v) for v in row.band_high[:, i]]}
                for i, o in enumerate(result.outputs)}

    return {
        "times_s": [float(t) for t in result.times],
        "runs": result.runs,
        "seed": result.seed,
        "sample_rms_rad": per_output(result.total.sample_rms),
        "predicted_rms_rad": per_output(result.total.predicted_rms),
        "consistent": result.consistent,
        "model": result.model,
        "mechanisation": result.mechanisation,
        "outputs": list(result.outputs),
        "radius_m": result.radius,
        "confidence": result.confidence,
        "comparisons": result.comparisons,
        "band_level": result.level,
        "band_rms_rad": band(result.total),
        "sources": [
            {"name": r.name, "kind": r.kind, "sample_rms_rad": per_output(r.sample_rms),
             "predicted_rms_rad": per_output(r.predicted_rms), "band_rms_rad": band(r), "consistent": r.consistent}
            for r in result.rows
        ],
    }


def record_labels(times) -> list[str]:
    """A time label per record; a time that appears twice in a row (``montecarlo --filter``: a fix, its
    records before and after the update) is labelled ``"… before fix"`` / ``"… after fix"``, as
    :func:`errbudget.render.filter.record_labels` labels them."""
    times = [float(t) for t in times]
    labels = []
    for k, t in enumerate(times):
        if k + 1 < len(times) and times[k + 1] == t:
            labels.append(f"{time_label(t)} before fix")
        elif k > 0 and times[k - 1] == t:
            labels.append(f"{time_label(t)} after fix")
        else:
            labels.append(time_label(t))
    return labels


def montecarlo_markdown(result) -> str:
    """Verdict, then per output a table of prediction, sample and band (arcsec)."""
    parts = [f"# Monte Carlo validation: {result.model} ({result.mechanisation})", "",
             montecarlo_verdict(result), ""]
    labels = record_labels(result.times)
    for o, output in enumerate(result.outputs):
        records = []
        for row in (*result.rows, result.total):
            for k, t in enumerate(result.times):
                pred, sample = row.predicted_rms[k, o], row.sample_rms[k, o]
                records.append({
                    "source": row.name, "time": labels[k],
                    "predicted [arcsec]": pred * _ARCSEC, "sample [arcsec]": sample * _ARCSEC,
                    "sample/predicted": sample / pred if pred > 0 else float("nan"),
                    "band [arcsec]": f"[{_number(row.band_low[k, o] * _ARCSEC)}, {_number(row.band_high[k, o] * _ARCSEC)}]",
                    "inside": ("exact (not simulated)" if row.kind == "deterministic"
                               else "yes" if row.within[k, o] else "**NO**"),
                })
        table = markdown_table(columns_of(records), floatfmt=("", "", ".5g", ".5g", ".4f", "", ""),
                               colalign=("left", "left", "right", "right", "right", "right", "left"),
                               missingval="-")
        parts += [f"## {output}", "", table, ""]
    return "\n".join(parts)


def render_montecarlo(result, fmt: str) -> str:
    """The Monte Carlo result as ``md``, ``csv`` or ``json`` text."""
    if fmt == "json":
        return to_json(montecarlo_json(result))
    if fmt == "csv":
        return to_csv(montecarlo_rows(result))
    return montecarlo_markdown(result)


# ----------------------------------------------------------------------------- gate

# the gate's text (one or several models, a baseline, JSON) lives in errbudget.render.gate
from .gate import (  # noqa: E402,F401
    check_summary,
    error_summary,
    gate_json,
    gate_markdown,
    gate_verdict,
    render_gate,
    render_gate_json,
    step_summary,
)
