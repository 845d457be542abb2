"""Results → tables (pandas) → CSV, Markdown and JSON.

The only place display units appear: every column name carries its unit
(``rms [arcsec]``, ``position [m]``), CSV keeps full float precision, and the
JSON keeps SI radians in the shape documented in the README.
"""

from __future__ import annotations

import json
import math

import numpy as np

from .. import units

#: Display units of angles in tables.
ANGLE_UNITS = (("rad", "rad"), ("arcsec", "arcsec"))


def time_label(seconds: float) -> str:
    """A short human label for a time: ``600 s`` -> ``10 min``, ``3600`` -> ``1 h``."""
    s = float(seconds)
    if s >= 3600 and math.isclose(s / 3600, round(s / 3600, 3)):
        return f"{s / 3600:g} h"
    if s >= 60 and math.isclose(s / 60, round(s / 60, 3)):
        return f"{s / 60:g} min"
    return f"{s:g} s"


def budget_rows(result) -> list[dict]:
    """Long-format rows of a budget: one per output, source (and total) and time.

    ``position [m]`` is ε·r for the position outputs and empty (NaN) for ``azimuth``.
    """
    from ..plant.mechanisation import POSITION_OUTPUTS

    rows = []
    for o, output in enumerate(result.outputs):
        to_m = result.radius if output in POSITION_OUTPUTS else float("nan")
        entries = [(c.name, c.acts_on, c.kind, c.axis or "", c.rms[:, o]) for c in result.contributions]
        entries.append(("total", "", "rss", "", result.total_rms[:, o]))
        for name, acts_on, kind, axis, rms in entries:
            for t, value in zip(result.times, rms):
                rows.append({
                    "output": output, "source": name, "acts_on": acts_on, "kind": kind, "axis": axis,
                    "time [s]": float(t), "time [h]": float(t) / 3600.0,
                    "rms [rad]": float(value),
                    "rms [arcsec]": units.convert(float(value), "rad", "arcsec"),
                    "position [m]": float(value) * to_m,
                })
    return rows


def budget_frame(result):
    """The budget as a long-format :class:`pandas.DataFrame` (units in column names)."""
    import pandas as pd

    frame = pd.DataFrame(budget_rows(result))
    if all(not a for a in frame["axis"]):
        frame = frame.drop(columns="axis")
    return frame


def budget_json(result) -> dict:
    """The budget in the documented JSON shape (SI radians)."""
    return {
        "model": result.model,
        "mechanisation": result.mechanisation,
        "times_s": [float(t) for t in result.times],
        "outputs": list(result.outputs),
        "radius_m": result.radius,
        "sources": [
            {"name": c.name, "acts_on": c.acts_on, "kind": c.kind, **({"axis": c.axis} if c.axis else {}),
             "rms_rad": {o: [float(v) for v in c.rms[:, i]] for i, o in enumerate(result.outputs)},
             **({"response_rad": {o: [float(v) for v in c.response[:, i]] for i, o in enumerate(result.outputs)}}
                if c.response is not None else {})}
            for c in result.contributions
        ],
        "total_rms_rad": {o: [float(v) for v in result.total_rms[:, i]] for i, o in enumerate(result.outputs)},
    }


def budget_markdown(result) -> str:
    """Readable Markdown: per output, sources × times in arcsec, in metres and in rad."""
    import pandas as pd

    from ..plant.mechanisation import POSITION_OUTPUTS

    parts = [f"# Error budget: {result.model} ({result.mechanisation})", ""]
    labels = [time_label(t) for t in result.times]
    for o, output in enumerate(result.outputs):
        names = [c.name for c in result.contributions] + ["total (rss)"]
        values = np.vstack([c.rms[:, o] for c in result.contributions] + [result.total_rms[:, o]]) \
            if result.contributions else result.total_rms[:, o][None, :]
        shown = [("arcsec", units.convert(1.0, "rad", "arcsec")), ("m", result.radius), ("rad", 1.0)]
        if output not in POSITION_OUTPUTS:  # an azimuth error is no position
            shown = [s for s in shown if s[0] != "m"]
        for unit, scale in shown:
            frame = pd.DataFrame(values * scale, columns=[f"{lab} [{unit}]" for lab in labels])
            frame.insert(0, "source", names)
            parts += [f"## {output} [{unit}]", "", frame.to_markdown(index=False, floatfmt=".4g"), ""]
    return "\n".join(parts)


def to_csv(frame) -> str:
    """CSV with one header row and full float precision."""
    return frame.to_csv(index=False, lineterminator="\n")


def to_json(data: dict) -> str:
    """JSON text, two-space indented, ending in a newline."""
    return json.dumps(data, indent=2, allow_nan=False) + "\n"


def render_budget(result, fmt: str) -> str:
    """The budget as ``md``, ``csv`` or ``json`` text."""
    if fmt == "json":
        return to_json(budget_json(result))
    if fmt == "csv":
        return to_csv(budget_frame(result))
    return budget_markdown(result)
