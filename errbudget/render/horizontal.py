"""The horizontal error per time (``budget --horizontal``, ``filter --horizontal``): offset, error ellipse,
CEP50, CEP95 and 2DRMS, as columns for Markdown, CSV and xlsx, and as a JSON object.

The values come from :func:`errbudget.engine.horizontal.horizontal_statistics` (SI: m, rad); here they
are only laid out, with the orientation also in degrees from north towards east.
"""

from __future__ import annotations

import math

from .budget import time_label
from .writers import Column, csv_text, markdown_table


def horizontal_columns(stats) -> list[Column]:
    """One row per time: ``time [s]``, (``phase``,) the offset, the 1-σ semi-axes, the orientation, CEP50,
    CEP95, 2DRMS, in m and degrees."""
    cols: list[Column] = [("time [s]", [float(t) for t in stats.times]),
                          ("time [h]", [float(t) / 3600.0 for t in stats.times])]
    if any(stats.phases):
        cols.append(("phase", list(stats.phases)))
    cols += [
        ("mean_north [m]", [float(v) for v in stats.mean_north]),
        ("mean_east [m]", [float(v) for v in stats.mean_east]),
        ("semi_major_1sigma [m]", [float(v) for v in stats.semi_major]),
        ("semi_minor_1sigma [m]", [float(v) for v in stats.semi_minor]),
        ("orientation [deg]", [math.degrees(float(v)) for v in stats.orientation]),
        ("cep50 [m]", [float(v) for v in stats.cep50]),
        ("cep95 [m]", [float(v) for v in stats.cep95]),
        ("drms2 [m]", [float(v) for v in stats.drms2]),
    ]
    return cols


def horizontal_json(stats) -> dict:
    """The ``horizontal`` object of a budget's or filter's JSON document (SI: m, rad)."""
    doc = {"times_s": [float(t) for t in stats.times]}
    if any(stats.phases):
        doc["phases"] = list(stats.phases)
    doc.update({
        "mean_m": {"north": [float(v) for v in stats.mean_north], "east": [float(v) for v in stats.mean_east]},
        "ellipse_1sigma": {"semi_major_m": [float(v) for v in stats.semi_major],
                           "semi_minor_m": [float(v) for v in stats.semi_minor],
                           "orientation_rad": [float(v) for v in stats.orientation],
                           "orientation": "major axis, from north towards east"},
        "cep50_m": [float(v) for v in stats.cep50],
        "cep95_m": [float(v) for v in stats.cep95],
        "drms2_m": [float(v) for v in stats.drms2],
    })
    return doc


def horizontal_markdown(stats) -> str:
    """A Markdown section: heading, one sentence on what the columns are, the table."""
    cols = horizontal_columns(stats)
    shown = [("time", [time_label(t) for t in stats.times])] + [c for c in cols if c[0] not in ("time [s]",
                                                                                                 "time [h]")]
    return ("## Horizontal error\n\n"
            "Known offset (the deterministic sources' summed north/east response), the 1-sigma ellipse of the "
            "random part (semi-axes; orientation of the major axis from north towards east), and the CEP50, "
            "CEP95 and 2DRMS of the offset Gaussian.\n\n" + markdown_table(shown, floatfmt=".6g") + "\n")


def horizontal_csv(stats) -> str:
    """The table as CSV (one header row)."""
    return csv_text(horizontal_columns(stats))
