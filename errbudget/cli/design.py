"""The component-accuracy commands: ``tables``, ``allocate``, ``sweep``, ``plot``, ``report``.

Part of the command line (:mod:`errbudget.cli` registers them): parse, make one
library call, render. No physics here.
"""

from __future__ import annotations

import click

from .completion import complete_dir, complete_file
from .common import (MODEL_ARG, PositiveNumber, dask_options, emit, emit_document, load_model, note, note_model,
                     output_options, parse_times, progress_bar, requirements_of, step)
from ..model.requirements import parse_requirement
from .common import filter_options, filtered



@click.command()
@click.option("--out-dir", metavar="DIR", shell_complete=complete_dir, default=None,
              help="Write table_<id>.csv and .md (or only --format) into DIR instead of printing.")
@output_options(("csv", "md", "xlsx"), default=None,
                format_help="Output format (default: md on stdout; both csv and md with --out-dir); xlsx: one "
                            "sheet per table, to -o FILE.")
@click.option("--table", "table_ids", multiple=True, metavar="ID",
              help="Only this table: 1.1, 1.2, 4.21, example-2, 4.22; repeatable (CSV on stdout needs exactly one).")
def tables(out_dir, fmt, table_ids, output):
    """The report's numeric tables (1.1, 1.2, 4.21, Example 2, 4.22) regenerated
    from the engine, each computed value beside the printed one and their ratio.

    \b
    Examples:
      errbudget tables --table 4.21
      errbudget tables --table 4.22 --format csv > table_4_22.csv
      errbudget tables --out-dir reports/tables
      errbudget tables --table 4.21 --format csv --csv-dialect excel-de > table_4_21.csv
      errbudget tables --format xlsx -o tables.xlsx
    """
    from ..design.paper_tables import TABLES, report_tables

    for i in table_ids:
        if i not in TABLES:
            raise click.BadParameter(f"unknown table {i!r}; expected one of {', '.join(TABLES)}", param_hint="--table")
    if fmt == "xlsx" and (output in (None, "-") or out_dir is not None):
        raise click.UsageError("--format xlsx writes one workbook: give the file with -o FILE.xlsx (not --out-dir)")
    if out_dir is not None and output is not None:
        raise click.UsageError("--out-dir and -o exclude each other")
    if out_dir is None and fmt == "csv" and len(table_ids) != 1:
        raise click.UsageError(f"CSV {'on stdout ' if output is None else ''}holds one table: choose it with "
                               "--table ID, or use --out-dir DIR")
    result = report_tables(table_ids)
    if fmt == "xlsx":
        from ..render.xlsx import frame_columns

        emit_document("xlsx", output, None, sheets=lambda: {t.slug: frame_columns(t.frame(with_meta=True))
                                                             for t in result})
        return
    if out_dir is not None:
        from ..report import write_tables

        paths = write_tables(out_dir, result, (fmt,) if fmt else ("csv", "md"))
        note(f"wrote {len(paths)} files to {out_dir}")
        return
    from ..render.tables import table_csv, tables_markdown

    emit(table_csv(result[0]) if fmt == "csv" else tables_markdown(result), output)


@click.command()
@MODEL_ARG
@click.option("-r", "--require", "require", multiple=True, metavar="REQUIREMENT",
              help="'OUTPUT <= VALUE @ TIME[, k sigma]', e.g. 'nav_error <= 1 nmi @ 1 h', or 'OUTPUT <= VALUE over "
                   "T0..T1' (the whole window holds, e.g. 'nav_error <= 2 nmi over 0..24 h'); repeatable: the "
                   "allocation meets every one. Default: the model file's [[requirements]].")
@click.option("--weights", default=None, metavar="NAME=W,...",
              help="Shares of the joint allocation (of the variance budget); unlisted sources weigh 1.")
@click.option("--param", "params", multiple=True, metavar="KEY",
              help="Also find the largest value of a model parameter that meets the requirement, e.g. "
                   "tuning.mistuning, tuning.lag, pendulum.unbalance, 'sources.velocity step.value'; repeatable. "
                   "With the filter also fixes.interval and fixes.sd.")
@filter_options
@output_options()
def allocate(model, require, weights, params, filter_, fix_texts, design_path, omit, fmt, output):
    """Component accuracy for a system accuracy: per source the largest magnitude
    that alone meets the requirement, and a root-sum-square allocation that meets
    it with every source together, in each source's own unit.

    With several requirements (repeated --require, or the model file's
    [[requirements]] when no --require is given) both columns meet every one
    of them: per source the smallest magnitude over the requirements.

    With --filter (or --fix, --design, --design-omit) the requirement is checked
    against the actual estimation error of the onboard filter aided by fixes,
    its gains those of the design as given: "how good must the gyro be with
    hourly fixes". The fix noise is a floor no source changes.

    MODEL is a model file or the name of a shipped model (default: type1-paper).

    \b
    Examples:
      errbudget allocate models/type1-paper.toml --require "nav_error <= 1 nmi @ 1 h"
      errbudget allocate models/type1-paper.toml --require "nav_error <= 2 nmi over 0..24 h"
      errbudget allocate --require "nav_error <= 2 arcmin @ 2 h, 1 sigma" \\
          --weights "gyro unbalance=3,velocity step=1" --param tuning.mistuning --format json -o alloc.json
      errbudget allocate --require "nav_error <= 0.5 nmi @ 4 h" --fix "nav_error 100 m every 1 h" \\
          --param fixes.interval --param fixes.sd
    """
    from ..design.allocate import allocate_all, parse_weights
    from ..render.tables import allocation_json, allocation_rows, render_allocation
    from ..render.writers import columns_of

    m = load_model(model)
    note_model(m)
    reqs = requirements_of(m, require)
    predict = None
    if filtered(filter_, fix_texts, design_path, omit):
        from .filter import filtered_model
        from ..design.filtered_allocation import filter_prediction, refuse_window

        if any(k.startswith("fixes") and k.endswith(".interval") for k in params):
            for i, req in enumerate(reqs):   # before any work, naming where the requirement was written
                refuse_window(req, field="--require" if require else f"{m.path}: requirements[{i}]")

        m, design = filtered_model(m, fix_texts, design_path, omit)
        predict = filter_prediction(m, design=design, omit=omit)
    with progress_bar(f"allocating {len(params)} parameters for {len(reqs)} requirements", show=bool(params)) as bar:
        result = allocate_all(m, reqs, weights=parse_weights(weights, [s.name for s in m.sources]), params=params,
                              progress=bar, predict=predict)
    emit_document(fmt, output, m, render=lambda f: render_allocation(result, f),
                  json_doc=lambda: allocation_json(result), sheets=lambda: {"allocation": columns_of(allocation_rows(result))})


@click.command()
@MODEL_ARG
@click.option("--vary", "varies", multiple=True, required=True, metavar="KEY=V1,V2,...",
              help="A model parameter and its values, with units where it has one: tuning.mistuning=1e-3,1e-2, "
                   "'tuning.lag=0.8 s,8 s', 'sources.velocity step.value=20 m/s,400 m/s'; repeat for a grid.")
@click.option("--metric", "metrics", multiple=True, required=True, metavar="METRIC",
              help="'peak OUTPUT over T0..T1' or 'OUTPUT @ TIME' (total RMS); repeatable.")
@dask_options
@click.option("--resume", is_flag=True, default=False,
              help="Continue an interrupted CSV sweep from FILE.part (same model, --vary and --metric), "
                   "computing only the points it lacks.")
@click.option("--max-work", type=PositiveNumber(), default=None, metavar="STATE_TIMES",
              help="Refuse more work than this, points x metric times x states (default 1e7, about ten "
                   "minutes on one core); it raises the limit of a peak's search grid (5e7) in proportion.")
@output_options()
def sweep(model, varies, metrics, workers, scheduler, resume, max_work, fmt, output):
    """A metric over a grid of parameter values (the report's tables are such sweeps).

    A peak metric evaluates the budget every 5 s over its window, each of those
    times counting 1/50 of an @ time (they propagate fifty times faster); work
    above points x metric times x states = 1e7 (about ten minutes), or a
    peak's grid above 5e7 times x states (about 1 GB), is refused (exit 2)
    unless --max-work raises the limit. Points that differ only in source
    magnitudes (sources.NAME.value) are scalings of one propagation, except for
    horizontal and filtered metrics (evaluated at every point; a filtered one's
    times, its grid and three per fix, count 1/15). See docs/sweep.md.

    Large grids run on an embedded local Dask cluster, or with --scheduler on
    an existing one; the output is the same bytes either way. With
    --format csv -o FILE the rows stream to FILE.part in grid order as they
    finish (renamed to FILE when complete); after an interrupt (exit 130),
    --resume computes only the missing points.

    \b
    Example (Table 4.21 with the whole type-1 budget):
      errbudget sweep models/type1-paper.toml --vary tuning.mistuning=1e-2,1e-3,1e-4 \\
          --vary "sources.velocity step.value=20 m/s,400 m/s" \\
          --metric "peak nav_error over 0..2 h" --metric "nav_error @ 1 h" --format csv
    Example (on a cluster, resumable):
      errbudget sweep --vary tuning.mistuning=1e-4,1e-3,1e-2 --vary "tuning.lag=0 s,1 s,2 s" \\
          --metric "nav_error @ 1 h" --scheduler tcp://127.0.0.1:8786 --format csv -o grid.csv [--resume]
    """
    from ..design.cost import check_sweep
    from ..design.sweep import measured_plan, prepare
    from ..render.tables import render_sweep, sweep_json
    from ..render.writers import columns_of

    stream = fmt == "csv" and output not in (None, "-") and _regular_or_new(output)
    if resume and not stream:
        raise click.UsageError("--resume continues a CSV file: give --format csv -o FILE")
    m = load_model(model)
    check_sweep(m, varies, metrics, max_work=max_work)
    job = prepare(m, varies, metrics)
    plan, reason = measured_plan(job, workers=workers, scheduler=scheduler)
    if reason:
        note(reason)
    # at once when the work leaves this process (the line says where), else once it has taken PROGRESS_DELAY
    delay = 0.0 if plan.parallel else None
    if stream:
        _stream_sweep(job, output, plan, resume, delay)
        return
    from ..design.sweep import run_sweep

    with progress_bar(f"sweeping {job.size} grid points{plan.where()}", delay=delay) as bar:
        result = run_sweep(m, job.varies, job.metrics, plan=plan, progress=bar)
    step(f"swept {len(result.points)} grid points")
    emit_document(fmt, output, m, render=lambda f: render_sweep(result, f), json_doc=lambda: sweep_json(result),
                  sheets=lambda: {"sweep": columns_of(result.rows())})


def _regular_or_new(path: str) -> bool:
    """True for a path that is a regular file or does not exist (streamed); False for a device or FIFO."""
    import os
    import stat

    try:
        return stat.S_ISREG(os.stat(path).st_mode)
    except OSError:
        return True


def _stream_sweep(job, output, plan, resume, delay) -> None:
    from ..design.sweep import sweep_chunks
    from ..render.sweep_file import CsvStream

    stream = CsvStream(output, job, resume=resume)
    if stream.resumed:
        click.echo(f"errbudget: resuming {output}: {stream.resumed} of {stream.total} grid points already done",
                   err=True)
    try:
        with progress_bar(f"sweeping {stream.total} grid points{plan.where()}", delay=delay) as bar:
            stream.run(sweep_chunks(job, plan=plan, start=stream.done), progress=bar)
    except KeyboardInterrupt:
        click.echo(f"errbudget: interrupted; {stream.done} of {stream.total} grid points are in {stream.part}: "
                   "rerun with --resume to finish", err=True)
        raise click.exceptions.Exit(130) from None


@click.command()
@MODEL_ARG
@click.option("-o", "--output", required=True, metavar="FILE.png|svg", shell_complete=complete_file,
              help="Output file; the suffix sets the format.")
@click.option("--until", default=None, metavar="TIME",
              help="End of the time axis, with unit (default: the model file's last [output] time, else 24h).")
@click.option("--log", is_flag=True, default=False, help="Log-log axes (slope 1: constant drift; 1/2: white drift).")
@click.option("-r", "--require", "require", multiple=True, metavar="REQUIREMENT",
              help="Draw this requirement, e.g. 'nav_error <= 1 nmi @ 1 h' (a window, 'over 0..24 h', as a line over "
                   "it); repeatable; a horizontal one "
                   "(CEP50, CEP95, 2DRMS) adds a panel of its statistic. Default: the model file's "
                   "[[requirements]].")
@click.option("--no-requirements", is_flag=True, default=False,
              help="Draw no requirement (not even the model file's).")
def plot(model, output, until, log, require, no_requirements):
    """Each source's contribution and the total against time (like the report's Fig. 4.31),
    with the model file's requirements (or those given by --require).

    \b
    Example:
      errbudget plot models/type1-paper.toml -o budget.png --until 24h --log --require "nav_error <= 1 nmi @ 1 h"
    """
    from ..ci.gate import model_requirements
    from ..render.plot import plot_format
    from ..report import plot_model, plot_until

    plot_format(output)
    until_s = parse_times([until], option="--until") if until is not None else None
    if until is not None and (not until_s or not until_s[0] > 0):
        raise click.BadParameter(f"expected a positive time, found {until!r}", param_hint="--until")
    if no_requirements and require:
        raise click.UsageError("--no-requirements and --require contradict each other: give one")
    reqs = tuple(parse_requirement(r, field="--require") for r in require)
    m = load_model(model)
    note_model(m)
    if not reqs and not no_requirements:
        reqs = model_requirements(m)
    plot_model(m, output, until=until_s[0] if until_s else plot_until(m), log=log, requirements=reqs)


@click.command()
@click.option("--out-dir", metavar="DIR", shell_complete=complete_dir,
              default="reports", show_default=True, help="Output folder.")
@click.option("--models", "models_dir", metavar="DIR", shell_complete=complete_dir, default=None,
              help="Folder of model files (default: ./models, else the shipped models).")
def report(out_dir, models_dir):
    """Regenerate everything published: the report's tables, the budget of every
    model file and its plot, and an index README.md.

    \b
    Example:
      errbudget report --out-dir reports/
    """
    from ..report import publish

    with progress_bar("writing the report") as bar:
        result = publish(out_dir, models_dir=models_dir, progress=bar)
    note(f"wrote {len(result.files)} files to {out_dir}")
