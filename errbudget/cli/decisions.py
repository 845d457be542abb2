"""The design-decision commands: ``optimize`` and ``sensitivity``.

Part of the command line (:mod:`errbudget.cli` registers them lazily): parse, make one
library call, render. No physics here.
"""

from __future__ import annotations

import click

from .completion import complete_file
from .common import (MODEL_ARG, check_plot, emit_document, filter_options, filtered, load_model, note,
                                  output_options, requirements_of, step, time_grid_options)
from ..model.requirements import parse_requirement
from ..numbers import read_number


def _factors(text: str) -> tuple[float, ...]:
    out = []
    for part in text.split(","):
        value = read_number(part.strip(), field="--pareto-factors")      # as written, or one line (numbers.py)
        if not value > 0:
            raise click.BadParameter(f"expected numbers > 0, found {part.strip()!r}", param_hint="--pareto-factors")
        out.append(value)
    return tuple(sorted(set(out)))


def _caps(texts) -> dict[str, float]:
    out = {}
    for text in texts:
        name, eq, value = text.partition("=")
        if not eq or not name.strip():
            raise click.BadParameter(f"expected COLUMN=VALUE with a number >= 0 (e.g. mass=2.5), found {text!r}",
                                     param_hint="--max-total")
        cap = read_number(value.strip(), field="--max-total")               # as written, or one line (numbers.py)
        if not cap >= 0:
            raise click.BadParameter(f"expected COLUMN=VALUE with a number >= 0 (e.g. mass=2.5), found {text!r}",
                                     param_hint="--max-total")
        out[name.strip()] = cap
    return out


@click.command()
@MODEL_ARG
@click.option("--catalog", "catalog_path", required=True, metavar="PARTS.toml", shell_complete=complete_file,
              help="The parts catalog: per part (a source, or sources that are one part) its grades, each a "
                   "magnitude and a cost (and optionally mass, power), or a cost curve a (m/u)^-b from min to max; "
                   "see docs/design.md.")
@click.option("-r", "--require", "require", multiple=True, metavar="REQUIREMENT",
              help="'OUTPUT <= VALUE @ TIME[, k sigma]', 'OUTPUT <= VALUE over T0..T1' (every time of the window) "
                   "or 'horizontal CEP50|CEP95|2DRMS <= VALUE @ TIME'; repeatable: the choice meets every one. "
                   "Default: the model file's [[requirements]].")
@click.option("--pareto", is_flag=True, default=False,
              help="Also the Pareto front: the cheapest cost with every limit scaled by 0.5 ... 2 (13 factors).")
@click.option("--pareto-factors", default=None, metavar="F1,F2,...",
              help="The limit factors of the Pareto front (implies --pareto), e.g. 0.5,0.7,1,1.4,2.")
@click.option("--plot", "plot_path", metavar="FILE", shell_complete=complete_file, default=None,
              help="With --pareto: draw the cost against the limit factor to FILE (.png or .svg).")
@click.option("--minimize", default="cost", show_default=True, metavar="COLUMN",
              help="The catalog column whose total is minimised: cost, or mass or power where the catalog gives "
                   "them.")
@click.option("--max-total", "max_totals", multiple=True, metavar="COLUMN=VALUE",
              help="A cap on a column's total over the choice, e.g. mass=2.5 or cost=50; repeatable.")
@click.option("--write-model", "write_model", metavar="FILE.toml", shell_complete=complete_file, default=None,
              help="Write the model with the chosen magnitudes (and the requirements used) to FILE.toml, "
                   "for 'errbudget gate'.")
@filter_options
@output_options()
def optimize(model, catalog_path, require, pareto, pareto_factors, plot_path, minimize, max_totals, write_model,
             filter_, fix_texts, design_path, omit, fmt, output):
    """The cheapest choice of one grade per part that meets every requirement.

    The squared error at each requirement time is linear in the sources'
    variances, so the choice is an exact multiple-choice integer program
    (solved with HiGHS); sources not in the catalog keep their magnitude. A
    window requirement is a constraint at every time of the gate's search
    grid, and each solution is checked by the window's exact maximum (a row
    is added there and the program solved again where it fails between grid
    times). With --filter (or --fix, --design, --design-omit) the
    requirements (windows too) are judged on the fix-aided filter's actual
    error, its design fixed as the model is given (or --design) while the
    grades change; gate the written model with 'gate --filter --design MODEL'.
    Per part the margin: by what factor its magnitude could grow, the others
    fixed, before a requirement fails. Exits 1 when even the best grades fail
    a requirement (naming it and the best that can be had, and writing the
    best grades' table and the Pareto front, but no --write-model).

    MODEL is a model file or the name of a shipped model (default: type1-paper).

    \b
    Examples:
      errbudget optimize models/type1-3axis.toml --catalog models/catalogs/type1-3axis-parts.toml
      errbudget optimize type1-3axis --catalog parts.toml --write-model chosen.toml && errbudget gate chosen.toml
      errbudget optimize type1-3axis --catalog parts.toml --pareto --plot front.png --format csv -o front.csv
      errbudget optimize type1-3axis --catalog parts.toml --minimize mass --max-total cost=40
      errbudget optimize type1-paper --catalog parts.toml --fix "nav_error 100 m every 1 h" \\
          --require "nav_error <= 0.3 nmi @ 4 h" --write-model chosen.toml
    """
    from ..design.optimize import DEFAULT_PARETO, design_toml, optimize as run_optimize
    from ..model.catalog import load_catalog
    from ..render.design import infeasible_line, optimize_json, optimize_sheets, plot_pareto, render_optimize
    from ..render.output import check_writable, protect, write_text

    factors = _factors(pareto_factors) if pareto_factors is not None else (DEFAULT_PARETO if pareto else ())
    caps = _caps(max_totals)
    if plot_path and not factors:
        raise click.UsageError("--plot draws the Pareto front: add --pareto")
    m = load_model(model)
    protect(catalog_path)
    check_plot(plot_path, output)
    if write_model is not None:
        check_writable(write_model, field="--write-model")
    reqs = requirements_of(m, require)
    aided = fixes = None
    if filtered(filter_, fix_texts, design_path, omit):
        from .filter import filtered_model
        from ..design.filtered_allocation import filter_prediction
        from ..model.fixes import model_fixes

        m, filter_design = filtered_model(m, fix_texts, design_path, omit)
        aided = filter_prediction(m, design=filter_design, omit=omit)
        fixes = model_fixes(m)
    catalog = load_catalog(catalog_path, m)
    step(f"catalog of {len(catalog.parts)} parts, {sum(len(p.grades) for p in catalog.parts)} grades")
    result = run_optimize(m, catalog, reqs, pareto=factors, minimize=minimize, caps=caps, filtered=aided)
    if plot_path:
        plot_pareto(result, plot_path)
    if write_model is not None and result.design.feasible:
        write_text(write_model, design_toml(m, catalog, result.design, reqs, fixes=fixes))
        note(f"wrote the chosen design to {write_model}")
        if aided is not None:     # its filter is the one designed from the model as given, not the new truth
            onboard = aided.design.path or aided.design.name
            note(f"gate it with the same onboard filter: errbudget gate --filter --design {onboard}"
                 + "".join(f" --design-omit '{s}'" for s in omit) + f" {write_model}")
    emit_document(fmt, output, m, render=lambda f: render_optimize(result, f), json_doc=lambda: optimize_json(result),
                  sheets=lambda: optimize_sheets(result))
    if not result.design.feasible:      # the best grades (and the front) are written; no model is
        click.echo(f"errbudget: {infeasible_line(result.design)}", err=True)
        raise click.exceptions.Exit(1)


@click.command()
@MODEL_ARG
@time_grid_options(grid=False, default="Every output's total RMS there is a target.")
@click.option("-r", "--require", "require", multiple=True, metavar="REQUIREMENT",
              help="A requirement whose value is a target, e.g. 'nav_error <= 1 nmi @ 1 h', or a window "
                   "'nav_error <= 2 nmi over 0..24 h' (its largest value, differentiated at the time it occurs); "
                   "repeatable. Without --at and --require: the model file's [[requirements]].")
@click.option("--param", "params", multiple=True, metavar="KEY",
              help="A plant parameter to differentiate (default: mistuning, lag, unbalance, inertias, damping, "
                   "bandwidth, latitude, speed, course and correlation times, as the model has them); repeatable.")
@click.option("--plot", "plot_path", metavar="FILE", shell_complete=complete_file, default=None,
              help="Also draw a tornado plot of the elasticities, one panel per target (.png or .svg).")
@filter_options
@output_options()
def sensitivity(model, at, require, params, plot_path, filter_, fix_texts, design_path, omit, fmt, output):
    """Which source or parameter moves the error most: d ln(error) / d ln(parameter).

    Source magnitudes exactly (each one's share of the variance); plant
    parameters by central differences of budget runs at two steps that must
    agree (Richardson), or the derivative itself where the parameter is 0.
    With --filter (or --fix, --design, --design-omit) the requirements' values
    are those of the fix-aided filter, its design fixed, and fixes.interval
    and fixes.sd are parameters too.

    MODEL is a model file or the name of a shipped model (default: type1-paper).

    \b
    Examples:
      errbudget sensitivity models/type1-paper.toml --at 1h --at 4h
      errbudget sensitivity type2-3axis --require "north <= 1 nmi @ 1 h" --plot tornado.png
      errbudget sensitivity type1-paper --require "nav_error <= 5 nmi over 0..8 h"
      errbudget sensitivity --at 1h --param tuning.mistuning --param tuning.lag --format csv
      errbudget sensitivity --require "nav_error <= 0.5 nmi @ 4 h" --fix "nav_error 100 m every 1 h"
    """
    from .common import parse_times, progress_bar
    from ..design.sensitivity import sensitivities
    from ..render.design import plot_tornado, render_sensitivity, sensitivity_json, sensitivity_rows
    from ..render.writers import columns_of

    times = parse_times(at) or []
    m = load_model(model)
    check_plot(plot_path, output)
    reqs = tuple(parse_requirement(r, field="--require") for r in require)
    if not times and not reqs:
        reqs = requirements_of(m, ())
    predict = None
    if filtered(filter_, fix_texts, design_path, omit):
        from .filter import filtered_model
        from ..design.filtered_allocation import filter_prediction

        if times:
            raise click.UsageError("--filter differentiates requirements: give --require instead of --at")
        m, design = filtered_model(m, fix_texts, design_path, omit)
        predict = filter_prediction(m, design=design, omit=omit)
    with progress_bar("differentiating") as bar:
        result = sensitivities(m, times=times, requirements=reqs, params=params or None, progress=bar,
                               predict=predict)
    if plot_path:
        plot_tornado(result, plot_path)
    emit_document(fmt, output, m, render=lambda f: render_sensitivity(result, f),
                  json_doc=lambda: sensitivity_json(result),
                  sheets=lambda: {"sensitivity": columns_of(sensitivity_rows(result))})
