"""Results → tables → CSV, Markdown and JSON.

The only place display units appear: every column name carries its unit
(``rms [arcsec]``, ``position [m]``), CSV keeps full float precision, and the
JSON keeps SI radians in the shape documented in the README. Tables are
written by :mod:`errbudget.render.writers` (no pandas on this path); each
display unit is one :func:`errbudget.units.factor` times a column.
"""

from __future__ import annotations

import json


import numpy as np

from .. import units
from ..model.times import time_label
from ..plant.mechanisation import POSITION_OUTPUTS
from .writers import Column, columns_of, csv_dialect, csv_text, markdown_table

#: Display units of angles in tables.
ANGLE_UNITS = (("rad", "rad"), ("arcsec", "arcsec"))
#: Most output times a Markdown budget shows as columns (sources × times); more, and each table is
#: times × sources, a row per time (a day every minute: 1440 rows, not 1440 columns).
MD_TIME_COLUMNS = 12


def instant_label(seconds: float) -> str:
    """A computed instant (where a window's largest value is) to five significant digits, in h, min or s:
    ``19.186 h``, ``1.0054 h``, ``12.5 s`` (:func:`time_label` is for times as given, with every digit)."""
    t = float(seconds)
    for name, size in (("h", units.factor("h", "s")), ("min", units.factor("min", "s"))):
        if t >= size:
            return f"{t / size:.5g} {name}"
    return f"{t:.5g} s"


def position_radius(result, output: str) -> float:
    """Metres per radian of ``output`` (NaN for a non-position output such as ``azimuth``).

    ``result.radii`` (north R_M, east R_N for a WGS84 Earth) when the result
    carries it, else ``result.radius``.
    """
    if output not in POSITION_OUTPUTS:
        return float("nan")
    radii = getattr(result, "radii", None) or {}
    return float(radii.get(output, result.radius))


def budget_columns(result) -> list[Column]:
    """The budget in long format, as columns: one row per output, source (and total) and time.

    ``position [m]`` is ε·r for the position outputs (r = :func:`position_radius`:
    R_M for north and R_N for east on a WGS84 Earth) and empty (NaN) for
    ``azimuth``; the ``axis`` column is left out when no source has an axis.
    """
    arcsec = units.factor("rad", "arcsec")
    n = len(result.times)
    times = np.asarray(result.times, dtype=float)
    text = {"output": [], "source": [], "acts_on": [], "kind": [], "axis": []}
    rms, to_m = [], []
    for o, output in enumerate(result.outputs):
        entries = [(c.name, c.acts_on, c.kind, c.axis or "", c.rms[:, o]) for c in result.contributions]
        entries.append(("total", "", "rss", "", result.total_rms[:, o]))
        for entry in entries:
            for key, value in zip(text, (output, *entry[:4])):
                text[key] += [value] * n
            rms.append(np.asarray(entry[4], dtype=float))
        to_m += [position_radius(result, output)] * (len(entries) * n)
    rms_rad = np.concatenate(rms) if rms else np.zeros(0)
    t = np.tile(times, len(rms))
    columns = [(key, values) for key, values in text.items() if key != "axis" or any(values)]
    return columns + [("time [s]", t.tolist()), ("time [h]", (t / units.factor("h", "s")).tolist()), ("rms [rad]", rms_rad.tolist()),
                      ("rms [arcsec]", (rms_rad * arcsec).tolist()),
                      ("position [m]", (rms_rad * np.asarray(to_m, dtype=float)).tolist())]


def budget_rows(result) -> list[dict]:
    """Long-format rows of a budget (:func:`budget_columns` as one dict per row)."""
    columns = budget_columns(result)
    return [dict(zip([h for h, _ in columns], row)) for row in zip(*[v for _, v in columns])]


def budget_frame(result):
    """The budget as a long-format :class:`pandas.DataFrame` (units in column names)."""
    import pandas as pd

    return pd.DataFrame(dict(budget_columns(result)))


def budget_json(result) -> dict:
    """The budget in the documented JSON shape (SI radians; ``rms_m`` in metres for the position outputs).

    ``rms_m`` and ``total_rms_m`` hold the position outputs only, each the
    radians times :func:`position_radius` (``radii_m``).
    """
    positions = [(i, o, position_radius(result, o)) for i, o in enumerate(result.outputs) if o in POSITION_OUTPUTS]
    total = result.total_rms
    return {
        "model": result.model,
        "mechanisation": result.mechanisation,
        "times_s": [float(t) for t in result.times],
        "outputs": list(result.outputs),
        "sources": [
            {"name": c.name, "acts_on": c.acts_on, "kind": c.kind, **({"axis": c.axis} if c.axis else {}),
             "rms_rad": {o: [float(v) for v in c.rms[:, i]] for i, o in enumerate(result.outputs)},
             "rms_m": {o: [float(v * r) for v in c.rms[:, i]] for i, o, r in positions},
             **({"response_rad": {o: [float(v) for v in c.response[:, i]] for i, o in enumerate(result.outputs)}}
                if c.response is not None else {})}
            for c in result.contributions
        ],
        "total_rms_rad": {o: [float(v) for v in total[:, i]] for i, o in enumerate(result.outputs)},
        "radii_m": {o: r for _, o, r in positions},
        "total_rms_m": {o: [float(v * r) for v in total[:, i]] for i, o, r in positions},
    }


def budget_markdown(result) -> str:
    """Readable Markdown: per output, sources × times in arcsec, in metres and in rad (times × sources,
    a row per time, for more than :data:`MD_TIME_COLUMNS` times)."""
    parts = [f"# Error budget: {result.model} ({result.mechanisation})", ""]
    labels = [time_label(t) for t in result.times]
    names = [c.name for c in result.contributions] + ["total (rss)"]
    for o, output in enumerate(result.outputs):
        values = np.vstack([c.rms[:, o] for c in result.contributions] + [result.total_rms[:, o]]) \
            if result.contributions else result.total_rms[:, o][None, :]
        shown = [("arcsec", units.factor("rad", "arcsec")), ("m", position_radius(result, output)), ("rad", 1.0)]
        if output not in POSITION_OUTPUTS:  # an azimuth error is no position
            shown = [s for s in shown if s[0] != "m"]
        for unit, scale in shown:
            scaled = values * scale
            parts += [f"## {output} [{unit}]", "", markdown_table(series_columns(names, labels, scaled, unit),
                                                                  floatfmt=".4g"), ""]
    return "\n".join(parts)


def series_columns(names: list[str], labels: list[str], values: np.ndarray, unit: str) -> list[Column]:
    """A Markdown table's columns of ``values`` (shape (len(names), len(labels)), in ``unit``): a column per
    time label and a row per name (sources × times), or, past :data:`MD_TIME_COLUMNS` times, a row per time."""
    if len(labels) > MD_TIME_COLUMNS:
        return [("time", labels)] + [(f"{name} [{unit}]", values[i].tolist()) for i, name in enumerate(names)]
    return [("source", names)] + [(f"{lab} [{unit}]", values[:, k].tolist()) for k, lab in enumerate(labels)]


def to_csv(table) -> str:
    """CSV with one header row and full float precision, of columns, records or a DataFrame."""
    if hasattr(table, "to_csv"):
        separator, decimal = csv_dialect()
        return table.to_csv(index=False, lineterminator="\n", sep=separator, decimal=decimal)
    if table and isinstance(table[0], dict):
        table = columns_of(table)
    return csv_text(table)


def to_json(data: dict) -> str:
    """JSON text, two-space indented, ending in a newline."""
    return json.dumps(data, indent=2, allow_nan=False) + "\n"


def render_budget(result, fmt: str) -> str:
    """The budget as ``md``, ``csv`` or ``json`` text."""
    if fmt == "json":
        return to_json(budget_json(result))
    if fmt == "csv":
        return csv_text(budget_columns(result))
    return budget_markdown(result)
