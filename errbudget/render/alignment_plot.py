"""The alignment plot: azimuth and tilt SD against time, classical loop beside the Kalman filter."""

from __future__ import annotations

import numpy as np

from .. import units
from ..alignment import STATE_NAMES
from .output import write_bytes
from .plot import fixed_layout, plot_format, render_figure


def plot_alignment(result, path) -> None:
    """Azimuth and tilt SD against time, classical loop and Kalman filter (PNG or SVG by suffix).

    Logarithmic time axis: the Kalman filter over ``duration``, the classical
    loop over ten of its slowest time constants (or ``duration`` if it is not
    stable). matplotlib is imported here; the figure is drawn on an Agg canvas of its own (no
    pyplot state, no change of the user's backend).

    Parameters
    ----------
    result : errbudget.alignment.AlignmentResult
        From :func:`errbudget.alignment.run_alignment`.
    path : str or os.PathLike
        The image file, .png or .svg (deterministic bytes, as :func:`errbudget.render.plot.render_figure`).
        Written atomically.

    Raises
    ------
    InputError
        For another suffix, before anything is drawn.
    """
    from matplotlib.figure import Figure

    fmt = plot_format(path)
    arcsec = units.factor("rad", "arcsec")
    k, c = result.kalman, result.classical
    ct, cs = (c.long_times_s, c.long_std_rad) if len(c.long_times_s) else (c.times_s, c.std_rad)
    fig = Figure(figsize=(7, 7))
    axes = fig.subplots(2, 1, sharex=True)
    for ax, idx, label in ((axes[0], [2], "azimuth"), (axes[1], [0, 1], "tilt")):
        for i in idx:
            ax.loglog(k.times_s[1:], k.std_rad[1:, i] * arcsec, label=f"Kalman {STATE_NAMES[i]}")
            ax.loglog(ct[1:], np.maximum(cs[1:, i], 1e-30) * arcsec, "--", label=f"classical {STATE_NAMES[i]}")
        lim = [k.limit_sd_rad[i] for i in idx]
        ax.axhline(max(lim) * arcsec, color="k", lw=0.8, ls=":", label="bias limit")
        ax.set_ylabel(f"{label} SD [arcsec]")
        ax.legend(fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
    axes[1].set_xlabel("time [s]")
    coupling = "S_z" if c.drive == "z" else "S_p"
    axes[0].set_title(f"Alignment: {coupling} = {result.config.gyrocompass_coupling:g}, "
                      f"tau = {result.config.damping_time_constant:g} s ({c.stability.split(':')[0]})")
    fixed_layout(fig, 2, bottom=0.6, top=0.4, left=0.9, right=0.25, gap=0.15)
    write_bytes(path, render_figure(fig, fmt))   # atomic, like every other output
