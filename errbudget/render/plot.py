"""Plots of a budget against time, like the report's Figure 4.31.

Each source's contribution and the total (root-sum-square) against time, one
panel per output, with a legend below, the angle in arc seconds on the left axis
and, for position outputs, the position error ε·r in metres on the right; optionally requirements
(each a horizontal line at limit / k, a rate a line through the origin to its time, and a marker at its
time; a window requirement a line over its window; each horizontal statistic, CEP50, CEP95 or 2DRMS, among
them adds a panel of that statistic of the total, in metres and in the requirement's own unit) and log–log axes
(on which a constant float torque grows with slope 1 and a random one with
slope 1/2, the two curves of Fig. 4.31).

matplotlib is imported inside the functions, with the Agg canvas and no pyplot
state. PNG and SVG output is deterministic: no date or software version in the
metadata, and a fixed SVG id salt.
"""

from __future__ import annotations

import io
import pathlib

import numpy as np

from .. import units
from ..errors import InputError
from ..plant.mechanisation import POSITION_OUTPUTS
from .budget import position_radius
from .output import write_bytes

#: Output formats by file suffix.
FORMATS = {".png": "png", ".svg": "svg"}
#: Metadata that keeps the files byte-stable (no date, no software version).
_METADATA = {"png": {"Software": None}, "svg": {"Date": None, "Creator": None}}
#: Points of the default time grid.
DEFAULT_POINTS = 480


def plot_format(path, *, field: str = "output") -> str:
    """``"png"`` or ``"svg"`` from the file suffix.

    Raises
    ------
    InputError
        For any other suffix (naming ``field``, the option that gave the path).
    """
    suffix = pathlib.Path(str(path)).suffix.lower()
    if suffix not in FORMATS:
        raise InputError(f"expected a file ending in .png or .svg, found {str(path)!r}", field=field)
    return FORMATS[suffix]


def plot_times(until: float, points: int = DEFAULT_POINTS) -> np.ndarray:
    """A uniform grid of ``points`` times in (0, until], s (t = 0 is left out for log axes)."""
    if not until > 0:
        raise InputError(f"expected a positive end time, found {until!r} s", field="until")
    return np.linspace(until / points, until, points)


def budget_figure(result, *, log: bool = False, requirements=(), title: str | None = None, horizontal=None):
    """A :class:`matplotlib.figure.Figure` of ``result`` (a :class:`~errbudget.engine.budget.BudgetResult`).

    ``requirements``: :class:`~errbudget.model.requirements.Requirement` objects, each drawn on the
    panel of its output. ``horizontal``: for the horizontal ones, a mapping from statistic (CEP50,
    CEP95 or 2DRMS) to its value for the total north/east covariance, m, at ``result.times``; each
    statistic is drawn in a panel of its own below the outputs, with its requirements.
    """
    from matplotlib.figure import Figure

    horizontal = dict(horizontal or {})
    arcsec = units.factor("rad", "arcsec")
    hours = result.times / units.factor("h", "s")
    until = float(result.times[-1])
    n_out = len(result.outputs)
    n_panels = n_out + len(horizontal)
    n_entries = len(result.contributions) + 1 + len(requirements) + len(horizontal)
    legend_rows = (n_entries + 1) // 2
    height = 1.2 + 2.8 * n_panels + 0.2 * legend_rows
    fig = Figure(figsize=(8.0, height), dpi=100)
    axes = [fig.add_subplot(n_panels, 1, i + 1) for i in range(n_panels)]
    for o, (ax, output) in enumerate(zip(axes, result.outputs)):
        for c in result.contributions:
            y = c.rms[:, o] * arcsec
            label = f"{c.name} ({c.kind.replace('_', ' ')})"
            ax.plot(hours, _positive(y) if log else y, linewidth=1.2, label=label)
        total = result.total_rms[:, o] * arcsec
        ax.plot(hours, _positive(total) if log else total, color="black", linewidth=2.0, label="total (rss)")
        here = [req for req in requirements if not req.horizontal and req.output == output]
        for i, req in enumerate(here):          # a line style each on this panel
            limit = req.limit_rad(position_radius(result, output)) / req.sigma * arcsec
            _requirement_line(ax, req, limit, " (limit / k)" if req.sigma != 1 else "", index=i,
                              until=until, log=log, first=float(result.times[0]))
        _time_axes(ax, hours, log, f"{output} RMS [arcsec]")
        if output in POSITION_OUTPUTS:  # an angle of the Earth's radius is a position: epsilon r
            scale = position_radius(result, output) / arcsec
            right = ax.secondary_yaxis("right", functions=(lambda x, s=scale: x * s, lambda m, s=scale: m / s))
            right.set_ylabel("position error [m]")
    for ax, (stat, values) in zip(axes[n_out:], horizontal.items()):   # a horizontal statistic (m), its limits
        values = np.asarray(values, dtype=float)
        ax.plot(hours, _positive(values) if log else values, color=HORIZONTAL_COLOR, linestyle=HORIZONTAL_STYLE,
                linewidth=2.0, label=f"total horizontal {stat}")
        here = [req for req in requirements if req.horizontal and req.statistic == stat]
        for i, req in enumerate(here):
            _requirement_line(ax, req, req.limit_at_time, index=i, until=until, log=log,
                              first=float(result.times[0]))
        _time_axes(ax, hours, log, f"horizontal {stat} [m]")
        length = next((u for u in (_length_unit(req) for req in here) if u not in ("", "m")), None)
        if length:   # the requirement's own length unit (nmi) on the right
            per_m = units.factor("m", length)
            right = ax.secondary_yaxis("right", functions=(lambda x, k=per_m: x * k, lambda y, k=per_m: y / k))
            right.set_ylabel(f"horizontal {stat} [{length}]")
    legend = {}   # each label once, from whichever panel drew it (a requirement on the second output, say)
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            legend.setdefault(label, handle)
    fig.legend(list(legend.values()), list(legend), loc="lower center", ncol=2, fontsize=8, frameon=False)
    fig.suptitle(title or f"Error budget: {result.model} ({result.mechanisation})")
    fixed_layout(fig, n_panels, bottom=0.55 + 0.2 * legend_rows)
    return fig


#: Line styles of the requirements, in order (one figure may draw several, the legend tells them apart).
REQUIREMENT_STYLES = ("--", "-.", ":", (0, (5, 1, 1, 1, 1, 1)), (0, (8, 2)))
#: Colour and line style of a horizontal statistic's total (the outputs' totals are solid black).
HORIZONTAL_COLOR = "dimgray"
HORIZONTAL_STYLE = (0, (6, 1.5))


def _length_unit(requirement) -> str:
    """The length unit a requirement was written in (``"nmi"`` for ``"1 nmi/h"``), "" if not known."""
    unit = (requirement.unit or "") if requirement.limit_is_length else ""
    return unit.split("/")[0].strip() if requirement.rate else unit


def _requirement_line(ax, requirement, limit: float, note: str = "", *, index: int = 0,
                      until: float = float("inf"), log: bool = False, first: float = 0.0) -> None:
    """One requirement on its panel, in red (style ``index`` of :data:`REQUIREMENT_STYLES`): what it
    means, and a marker at its time (not clipped at the axis' end) unless that is after ``until`` (s,
    the end of the time axis: the label says so).

    ``limit`` is the limit at the requirement's time. A level limit is a horizontal line; a rate
    (``1 nmi/h @ 8 h``: the value at 8 h at most 8 nmi) is the line ``limit · t / time`` from the
    origin to its time (from the first plotted time on log axes), where it is checked.

    A window requirement ``over T0..T1`` is drawn over its window only (from ``first``, the plot's first
    time, if it starts before it): a level line, or for a rate the line limit × t / T1 (``limit`` is the
    value at T1), since a rate bounds value(t) / t at every t of the window; no marker.
    """
    style = REQUIREMENT_STYLES[index % len(REQUIREMENT_STYLES)]
    if requirement.window:
        t0, t1 = max(requirement.start, first), min(requirement.time, until)
        if t0 >= t1:
            note += f" (its window is outside the plot's {until / units.factor('h', 's'):g} h)"
            ax.plot([], [], color="red", linestyle=style, linewidth=1.2, label=f"requirement {requirement.text}{note}")
            return
        t = np.linspace(t0, t1, 200)
        y = limit * t / requirement.time if requirement.rate else np.full_like(t, limit)
        ax.plot(t / units.factor("h", "s"), y, color="red", linestyle=style, linewidth=1.2,
                label=f"requirement {requirement.text}{note}")
        return
    after = requirement.time > until * (1 + 1e-12)
    if after:
        note += f" (its time is after the plot's {until / units.factor('h', 's'):g} h)"
    label = f"requirement {requirement.text}{note}"
    hour = units.factor("h", "s")
    at = requirement.time / hour
    if requirement.rate:
        end = min(at, until / hour)
        start = end / 1000.0 if log else 0.0
        x = np.linspace(start, end, 50)
        ax.plot(x, limit * x / at, color="red", linestyle=style, linewidth=1.2, label=label)
    else:
        ax.axhline(limit, color="red", linestyle=style, linewidth=1.2, label=label)
    if not after:
        ax.plot([at], [limit], marker="v", color="red", markersize=8, linestyle="none", clip_on=False, zorder=5)


def _time_axes(ax, hours: np.ndarray, log: bool, ylabel: str) -> None:
    """Scales (log-log or linear from 0), labels and grid of one panel against time in hours."""
    if log:
        ax.set_xscale("log")
        ax.set_yscale("log")
    else:
        ax.set_xlim(0.0, float(hours[-1]))
        ax.set_ylim(bottom=0.0)
    ax.set_xlabel("time [h]")
    ax.set_ylabel(ylabel)
    ax.grid(True, which="both", alpha=0.3)


def fixed_layout(fig, panels: int, *, bottom: float = 0.55, top: float = 0.55, left: float = 0.95,
                 right: float = 0.95, gap: float = 0.75) -> None:
    """Place the ``panels`` stacked axes of ``fig`` with fixed margins, in inches.

    ``left``/``right`` leave room for the tick and axis labels on either side (a secondary axis
    on the right), ``top`` for the title, ``bottom`` for the last x labels and anything below,
    ``gap`` between panels for their x labels. ``tight_layout`` finds much the same by drawing
    every text once more to measure it: a third of the time of a plot.
    """
    width, height = fig.get_figwidth(), fig.get_figheight()
    panel = (height - top - bottom - (panels - 1) * gap) / panels
    fig.subplots_adjust(left=left / width, right=1.0 - right / width, bottom=bottom / height,
                        top=1.0 - top / height, hspace=gap / panel if panels > 1 else 0.0)


def _positive(y: np.ndarray) -> np.ndarray:
    """Zeros (and negatives) become NaN so that log axes leave gaps instead of failing."""
    out = np.asarray(y, dtype=float).copy()
    out[out <= 0] = np.nan
    return out


def render_figure(fig, fmt: str) -> bytes:
    """The figure as PNG or SVG bytes, deterministic."""
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    with matplotlib.rc_context({"svg.hashsalt": "errbudget", "svg.fonttype": "path"}):
        fig.savefig(buf, format=fmt, metadata=_METADATA[fmt])
    return buf.getvalue()


def plot_budget(result, path, *, log: bool = False, requirements=(), title: str | None = None,
                horizontal=None) -> None:
    """Draw ``result`` to ``path`` (.png or .svg), written atomically (``requirements``, ``horizontal``:
    see :func:`budget_figure`)."""

    fmt = plot_format(path)
    fig = budget_figure(result, log=log, requirements=requirements, title=title, horizontal=horizontal)
    write_bytes(path, render_figure(fig, fmt))
