"""Allan-deviation results as text: TOML ``[[sources]]``, Markdown, JSON, and the log-log plot."""

from __future__ import annotations

import json
import pathlib
from collections.abc import Mapping, Sequence

import numpy as np

from .. import units
from ..errors import InputError
from ..instruments.allan import FLICKER_ADEV_FACTOR
from ..instruments.allan_bootstrap import adev_interval
from .budget import to_json
from .output import write_bytes
from .plot import fixed_layout, plot_format, render_figure

_SOURCE_KEYS = ("name", "acts_on", "axis", "kind", "value", "correlation_time")


def render_toml(sources: Sequence[Mapping]) -> str:
    """The ``[[sources]]`` TOML text of entries from :func:`sources_from_terms`.

    Keys are written in the model file's order; the SI numbers (``si``) become
    a trailing comment on the ``value`` line.

    Parameters
    ----------
    sources : sequence of mapping
        Entries with string values for ``name``, ``acts_on``, ``kind``, ``value``
        and optionally ``axis``, ``correlation_time``, plus an optional ``si`` dict.

    Returns
    -------
    str
        TOML text, one ``[[sources]]`` table per entry, separated by blank lines.

    Raises
    ------
    InputError
        For a missing or unknown key or a non-string value.
    """
    if isinstance(sources, Mapping) or not isinstance(sources, Sequence):
        raise InputError(f"expected a list of source dicts, found {type(sources).__name__}", field="sources")
    blocks = []
    for i, src in enumerate(sources):
        where = f"sources[{i}]"
        if not isinstance(src, Mapping):
            raise InputError(f"expected a dict, found {type(src).__name__}", field=where)
        for key in src:
            if key not in (*_SOURCE_KEYS, "si"):
                raise InputError(f"unknown key; expected one of {', '.join(_SOURCE_KEYS)} or si",
                                 field=f"{where}.{key}")
        lines = ["[[sources]]"]
        for key in _SOURCE_KEYS:
            if key not in src:
                if key in ("name", "acts_on", "kind", "value"):
                    raise InputError("missing key; expected name, acts_on, kind and value", field=f"{where}.{key}")
                continue
            if not isinstance(src[key], str):
                raise InputError(f"expected a string, found {src[key]!r}", field=f"{where}.{key}")
            line = f"{key} = {json.dumps(src[key], ensure_ascii=False)}"   # a JSON string is a TOML basic string
            si = src.get("si")
            if key == "value" and isinstance(si, Mapping) and "value" in si:
                line += f"  # {float(si['value']):.6g} {si.get('unit', '')}".rstrip()
            lines.append(line)
        blocks.append("\n".join(lines) + "\n")
    return "\n".join(blocks)


#: The fitted terms: JSON key, NoiseTerms attribute, SI unit, display unit.
TERMS = (
    ("angle_random_walk", "angle_random_walk", "rad/s**0.5", "deg/sqrt(h)"),
    ("bias_instability", "bias_instability", "rad/s", "deg/h"),
    ("rate_random_walk", "rate_random_walk", "rad/s**1.5", "deg/h/sqrt(h)"),
    ("rate_ramp", "rate_ramp", "rad/s**2", "deg/h**2"),
)


def allan_json(analysis) -> str:
    """JSON: ``{"terms": {name: {"value", "sd", "unit"}}, "sources": [...], "curve": {...}}``, all SI; the curve
    holds ``tau_s``, ``adev_rad_per_s`` and, when known, ``clusters`` (non-overlapping, M = ⌊n/m⌋)."""
    terms = {}
    for key, attr, si_unit, _ in TERMS:
        value = getattr(analysis.terms, attr)
        if value is None:
            continue
        terms[key] = {"value": float(value), "sd": float(getattr(analysis.terms, attr + "_sd")), "unit": si_unit}
    doc = {"file": analysis.source, "terms": terms,
           "tau_flat_s": float(analysis.terms.tau_flat),
           "sources": [{k: v for k, v in s.items()} for s in analysis.sources],
           "curve": {"tau_s": [float(t) for t in analysis.tau], "adev_rad_per_s": [float(a) for a in analysis.adev]}}
    if analysis.n_clusters is not None:   # the non-overlapping counts: a table's 'clusters' column
        doc["curve"]["clusters"] = [int(m) for m in analysis.n_clusters]
    return to_json(doc)


def allan_markdown(analysis) -> str:
    """The fitted terms in SI and datasheet units, then the ready-to-paste TOML."""
    lines = [f"## IEEE Std 952 noise terms of {analysis.source}", "",
             "| term | value | SD | value (datasheet) |", "|:--|--:|--:|--:|"]
    for key, attr, si_unit, shown in TERMS:
        value = getattr(analysis.terms, attr)
        if value is None:
            continue
        sd = getattr(analysis.terms, attr + "_sd")
        f = units.factor(si_unit, shown)
        lines.append(f"| {key.replace('_', ' ')} | {value:.4g} {si_unit} | {sd:.2g} {si_unit} | "
                     f"{value * f:.4g} {shown} |")
    lines += ["", f"Flat minimum of the fitted curve at tau = {analysis.terms.tau_flat:.4g} s.", "",
              "Ready-to-paste model-file sources:", "", "```toml", render_toml(analysis.sources).rstrip(), "```", ""]
    return "\n".join(lines)


def allan_plot(analysis, path) -> None:
    """Log-log plot of the data, the fit and each term's line, to ``path`` (PNG or SVG).

    Raises
    ------
    InputError
        For an unknown image suffix or an unwritable path.
    """
    fmt = plot_format(path)
    from matplotlib.figure import Figure  # heavy: only on this path

    to_dh = units.factor("rad/s", "deg/h")
    tau = np.asarray(analysis.tau)
    t = analysis.terms
    fine = np.geomspace(tau.min(), tau.max(), 200)
    fig = Figure(figsize=(7, 4.5))
    ax = fig.add_subplot(1, 1, 1)
    if analysis.n_clusters is not None:   # 68 % χ² intervals (edf = clusters − 1): the data's own spread
        lo, hi = adev_interval(analysis.adev, analysis.n_clusters)
        ax.errorbar(tau, analysis.adev * to_dh, yerr=[(analysis.adev - lo) * to_dh, (hi - analysis.adev) * to_dh],
                    fmt="o", ms=4, capsize=2, lw=0.8, label="data, 68 % interval")
        ax.set_xscale("log")
        ax.set_yscale("log")
    else:
        ax.loglog(tau, analysis.adev * to_dh, "o", ms=4, label="data (no cluster counts: no interval)")
    ax.loglog(fine, np.sqrt(t.allan_variance(fine)) * to_dh, "-", label="fit")
    parts = [("angle random walk N", t.angle_random_walk**2 / fine),
             ("bias instability B", np.full_like(fine, (FLICKER_ADEV_FACTOR * t.bias_instability) ** 2)),
             ("rate random walk K", t.rate_random_walk**2 * fine / 3)]
    if t.rate_ramp:
        parts.append(("rate ramp R", t.rate_ramp**2 * fine**2 / 2))
    for label, var in parts:
        if np.any(var > 0):
            ax.loglog(fine, np.sqrt(var) * to_dh, "--", lw=0.9, label=label)
    ax.set_xlabel("averaging time tau [s]")
    ax.set_ylabel("Allan deviation [deg/h]")
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=8)
    ax.set_title(pathlib.Path(analysis.source).name)
    fixed_layout(fig, 1, bottom=0.6, top=0.4, left=0.9, right=0.25)
    write_bytes(path, render_figure(fig, fmt))
