"""The ``errbudget filter`` command: the error of a navigation filter aided by fixes, and its budget.

Part of the command line (:mod:`errbudget.cli` registers it): parse, make one
library call (:func:`errbudget.filtering.run.run_filter`), render. No physics here;
filterpy is imported only when the command runs.
"""

from __future__ import annotations

import click

from .completion import complete_file
from .common import (HORIZONTAL_OPTION, MODEL_ARG, check_horizontal, check_plot, emit_document, filtered, fix_options,
                     horizontal_views, linear_validity_note, load_model, output_options, output_times, progress_bar,
                     time_grid_options)


@click.command("filter")
@MODEL_ARG
@fix_options
@time_grid_options()
@output_options()
@click.option("--plot", "plot_path", metavar="FILE", shell_complete=complete_file, default=None,
              help="Also draw the sawtooth (actual and believed RMS against time) to FILE (.png or .svg), on a "
                   "dense grid of its own up to the last output time.")
@click.option("--initial-velocity-sd", "velocity_sd", metavar="SPEED", default=None,
              help="Three-axis models: SD of an initial velocity error on each horizontal axis, e.g. '1 m/s' "
                   "(known to the truth and the filter; see docs/kalman.md on the azimuth).")
@HORIZONTAL_OPTION
def filter_command(model, fix_texts, design_path, omit, at, fmt, output, plot_path, velocity_sd, horizontal, every,
                   until):
    """The estimation error of a Kalman filter aided by position or heading fixes:
    each error source's share through the closed loop, the actual total, and what
    the filter believes.

    MODEL is a model file or the name of a shipped model (default: type1-paper).
    With --design or --design-omit the filter is suboptimal: its gains come from
    the design model, its actual error from the truth model with those gains.
    Every fix up to the last output time is shown before and after.

    \b
    Examples:
      errbudget filter --fix "nav_error 100 m every 30 min" --every 10min --until 24h
      errbudget filter type1-3axis --fix "north,east 50 m every 1 h" --design-omit "gyro bias z (polar)"
      errbudget filter --fix "nav_error 100 m every 30 min" --format json -o filter.json --plot sawtooth.png
      errbudget filter type1-3axis --fix "north,east 50 m every 1 h" --horizontal --format csv
    """
    from ..engine.budget import default_times
    from ..filtering.run import plot_times, run_filter
    from ..render.filter import filter_json, filter_sheets, plot_filter, render_filter

    times = output_times(at, every, until)
    m = load_model(model)
    times = times or default_times(m)
    check_plot(plot_path, output)                  # after the model is known as an input, before any work
    if horizontal:
        check_horizontal(m)
    fixes, design = _fixes_and_design(m, fix_texts, design_path, omit)
    initial = _initial(m, velocity_sd)
    with progress_bar("filtering") as bar:
        result = run_filter(m, times, fixes=fixes, design=design, omit=omit, initial_sd=initial, progress=bar)
    linear_validity_note(result, m, filtered=True)
    if plot_path is not None:                      # drawn on a dense grid of its own, not the tables' times
        with progress_bar("filtering for the plot") as bar:
            plotted = run_filter(m, plot_times(times), fixes=fixes, design=design, omit=omit, initial_sd=initial,
                                 progress=bar)
        plot_filter(plotted, plot_path)
    views = (lambda f: render_filter(result, f), lambda: filter_json(result), lambda: filter_sheets(result))
    if horizontal:
        views = horizontal_views(m, result, *views)
    emit_document(fmt, output, m, render=views[0], json_doc=views[1], sheets=views[2])


def gate_source(filter_, fix_texts, design_path, omit, aligned):
    """``gate``'s :class:`errbudget.ci.gate.ErrorSource` from its options (the fixes parsed, the design
    loaded once for every model)."""
    from ..ci.gate import ErrorSource
    from ..model.fixes import parse_fix

    if not filtered(filter_, fix_texts, design_path, omit):
        return ErrorSource("aligned" if aligned else "budget")
    if aligned:
        raise click.UsageError("--aligned and --filter (or --fix, --design, --design-omit) exclude each other")
    if design_path is not None and omit:
        raise click.UsageError("--design and --design-omit exclude each other; give the design model one way")
    fixes = tuple(parse_fix(text) for text in fix_texts) or None
    design = load_model(design_path) if design_path is not None else None
    return ErrorSource("filter", fixes=fixes, design=design, omit=tuple(omit))


def _initial(m, velocity_sd):
    if velocity_sd is None:
        return None
    from .. import units
    from ..filtering.system import initial_velocity_sd

    return initial_velocity_sd(m, units.parse(velocity_sd, "m/s", field="--initial-velocity-sd")[0])


def _fixes_and_design(m, fix_texts, design_path, omit):
    from ..model.fixes import model_fixes, parse_fix

    if design_path is not None and omit:
        raise click.UsageError("--design and --design-omit exclude each other; give the design model one way")
    fixes = [parse_fix(text) for text in fix_texts] or list(model_fixes(m))
    if not fixes:
        raise click.UsageError("no fixes: give --fix, e.g. --fix 'nav_error 100 m every 30 min', or a [[fixes]] "
                               "section in the model file")
    design = load_model(design_path) if design_path is not None else None
    return fixes, design


def filtered_model(m, fix_texts, design_path, omit):
    """``allocate --filter``: the model with its fixes (``--fix`` replaces the model's ``[[fixes]]``, so that
    ``fixes.interval`` / ``fixes.sd`` name them) and the design model (None: the truth as given)."""
    from dataclasses import replace

    fixes, design = _fixes_and_design(m, fix_texts, design_path, omit)
    return replace(m, extra={**m.extra, "fixes": tuple(fixes)}), design


def filter_montecarlo(m, times, *, filter_, aligned, fix_texts, design_path, omit, runs, seed, confidence,
                      velocity_sd=None):
    """``montecarlo --filter``: parse the filter options and run :func:`errbudget.filtering.montecarlo.simulate_filter`."""
    if not filter_:
        raise click.UsageError("--fix, --design, --design-omit and --initial-velocity-sd belong to --filter")
    if aligned:
        raise click.UsageError("--aligned and --filter exclude each other")
    from ..filtering.montecarlo import simulate_filter

    fixes, design = _fixes_and_design(m, fix_texts, design_path, omit)
    return simulate_filter(m, times, runs=runs, seed=seed, fixes=fixes, design=design, omit=omit,
                           confidence=confidence, initial_sd=_initial(m, velocity_sd))
