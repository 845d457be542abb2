"""A filter run (:class:`errbudget.filtering.run.FilterResult`) as Markdown, CSV, JSON and the sawtooth plot.

Like a budget: per output, one row per truth source and per fix series' noise,
the actual total (their RSS) and what the filter believes; a fix time is
shown twice, just before and just after the update. CSV is long format with
a ``phase`` column; JSON is SI radians in the shape documented in
``docs/kalman.md``.
"""

from __future__ import annotations

import numpy as np

from .. import units
from ..model.times import time_label
from ..plant.mechanisation import POSITION_OUTPUTS
from .budget import position_radius, series_columns, to_json
from .output import write_bytes
from .plot import fixed_layout, plot_format, render_figure
from .writers import csv_text, markdown_table


def _series(result, o: int) -> list[tuple[str, str, np.ndarray]]:
    rows = [(c.name, c.kind, c.rms[:, o]) for c in result.contributions]
    return rows + [("total (actual)", "rss", result.total_rms[:, o]),
                   ("believed by the filter", "believed", result.believed_rms[:, o])]


def record_labels(result) -> list[str]:
    """``"30 min"``, or ``"30 min before fix"`` / ``"30 min after fix"`` at a fix."""
    return [time_label(t) + (f" {p} fix" if p else "") for t, p in zip(result.times, result.phases)]


def filter_json(result) -> dict:
    """The documented JSON shape (SI radians; ``phases`` tells the two records of a fix time apart)."""
    outs = list(result.outputs)

    def per_output(values):
        return {o: [float(v) for v in values[:, i]] for i, o in enumerate(outs)}

    return {
        "model": result.model,
        "times_s": [float(t) for t in result.times],
        "phases": list(result.phases),
        "outputs": outs,
        "fixes": [f.as_json() for f in result.fixes],
        "design": {"omitted": list(result.omitted), "model": result.design_model},
        "sources": [{"name": c.name, "rms_rad": per_output(c.rms)} for c in result.contributions],
        "total_rms_rad": per_output(result.total_rms),
        "believed_rms_rad": per_output(result.believed_rms),
    }


def filter_columns(result) -> list[tuple[str, list]]:
    """Long format: output, source, kind, time, phase, RMS in rad, arcsec and m (m empty for the azimuth)."""
    arcsec = units.factor("rad", "arcsec")
    cols: dict[str, list] = {k: [] for k in ("output", "source", "kind", "time [s]", "time [h]", "phase",
                                              "rms [rad]", "rms [arcsec]", "position [m]")}
    t = [float(x) for x in result.times]
    for o, output in enumerate(result.outputs):
        to_m = position_radius(result, output)
        for name, kind, rms in _series(result, o):
            cols["output"] += [output] * len(t)
            cols["source"] += [name] * len(t)
            cols["kind"] += [kind] * len(t)
            cols["time [s]"] += t
            cols["time [h]"] += [x / units.factor("h", "s") for x in t]
            cols["phase"] += list(result.phases)
            cols["rms [rad]"] += [float(v) for v in rms]
            cols["rms [arcsec]"] += [float(v) * arcsec for v in rms]
            cols["position [m]"] += [float(v) * to_m for v in rms]
    return list(cols.items())


def filter_markdown(result) -> str:
    """Per output: sources × records in arcsec, m (position outputs) and rad (records × sources past
    :data:`errbudget.render.budget.MD_TIME_COLUMNS` records)."""
    if result.optimal:
        design = "optimal (design = truth)"
    elif result.design_model:
        design = f"suboptimal: design model {result.design_model}" + (
            f", omitting {', '.join(result.omitted)}" if result.omitted else "")
    else:
        design = f"suboptimal: the filter omits {', '.join(result.omitted)}"
    fixes = "; ".join(f.text for f in result.fixes) or "none (free inertial)"
    parts = [f"# Filter error budget: {result.model} ({result.mechanisation})", "",
             f"Fixes: {fixes}. Filter: {design}. Rows: each truth source alone through the closed loop with the "
             "filter's gains; the total is their RSS, the actual estimation error.", ""]
    labels = record_labels(result)
    for o, output in enumerate(result.outputs):
        series = _series(result, o)
        values = np.vstack([s[2] for s in series])
        shown = [("arcsec", units.factor("rad", "arcsec")), ("m", position_radius(result, output)), ("rad", 1.0)]
        if output not in POSITION_OUTPUTS:
            shown = [s for s in shown if s[0] != "m"]
        for unit, scale in shown:
            columns = series_columns([s[0] for s in series], labels, values * scale, unit)
            parts += [f"## {output} [{unit}]", "", markdown_table(columns, floatfmt=".4g"), ""]
    return "\n".join(parts)


def filter_sheets(result) -> dict[str, list]:
    """One sheet per output for ``--format xlsx`` (:func:`errbudget.render.xlsx.xlsx_bytes`): the columns of
    :func:`filter_columns` of that output's rows."""
    cols = filter_columns(result)
    names = cols[0][1]
    sheets = {}
    for output in result.outputs:
        keep = [i for i, name in enumerate(names) if name == output]
        sheets[output] = [(head, [values[i] for i in keep]) for head, values in cols[1:]]
    return sheets


def render_filter(result, fmt: str) -> str:
    """The filter run as ``md``, ``csv`` or ``json`` text."""
    if fmt == "json":
        return to_json(filter_json(result))
    if fmt == "csv":
        return csv_text(filter_columns(result))
    return filter_markdown(result)


def filter_figure(result):
    """The sawtooth: actual and believed RMS of each output against time, each fix a vertical drop."""
    from matplotlib.figure import Figure

    hours = result.times / 3600.0
    n_out = len(result.outputs)
    fig = Figure(figsize=(8.0, 1.6 + 2.8 * n_out), dpi=100)
    for o, output in enumerate(result.outputs):
        ax = fig.add_subplot(n_out, 1, o + 1)
        position = output in POSITION_OUTPUTS
        scale = position_radius(result, output) if position else units.factor("rad", "arcsec")
        unit = "m" if position else "arcsec"
        for c in result.contributions:
            ax.plot(hours, c.rms[:, o] * scale, linewidth=1.0, alpha=0.8, label=c.name)
        ax.plot(hours, result.total_rms[:, o] * scale, color="black", linewidth=2.0, label="total (actual)")
        if not result.optimal:
            ax.plot(hours, result.believed_rms[:, o] * scale, color="black", linestyle="--", linewidth=1.2,
                    label="believed by the filter")
        ax.set_xlim(0.0, float(hours[-1]))
        ax.set_ylim(bottom=0.0)
        ax.set_xlabel("time [h]")
        ax.set_ylabel(f"{output} RMS [{unit}]")
        ax.grid(True, alpha=0.3)
        if o == 0:
            ax.legend(fontsize=7, ncol=2)
    fig.suptitle(f"Filtered error: {result.model} ({'; '.join(f.text for f in result.fixes) or 'no fixes'})")
    fixed_layout(fig, n_out, right=0.3)
    return fig


def plot_filter(result, path) -> None:
    """Draw the sawtooth of ``result`` to ``path`` (.png or .svg), written atomically."""

    fmt = plot_format(path)
    write_bytes(path, render_figure(filter_figure(result), fmt))
