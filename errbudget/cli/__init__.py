"""The ``errbudget`` command line: parse, make one library call, render.

No physics here. Exit status: 0 success, 1 a requirement or consistency check
failed, 2 usage or input error, 3 numerical failure (or an internal error, with
its traceback on stderr — never 1, so it cannot look like a failed gate),
130 interrupted. Data go to stdout or ``-o FILE`` (written atomically);
messages go to stderr.
"""

from __future__ import annotations

import importlib
import os
import sys
import traceback

import click

from .. import version
from .common import (HORIZONTAL_OPTION, MODEL_ARG, PositiveNumber, check_horizontal, check_plot, dask_options, emit,
                     emit_document, error_line, filter_options, horizontal_views, leg_end_times, linear_validity_note,
                     load_model, note, note_model, output_help, output_options, output_times, parse_times, progress_bar,
                     set_verbosity, split_legs, step, suffix_sets_format, time_grid_options, verbosity_options)
from .completion import complete_file, install as _install_completion
from ..errors import ErrbudgetError
from ..render.output import protect, reset_protected, restore_protected

_install_completion()   # file names and shipped model names complete; bash keeps its own file completion


def _print_version(ctx, value) -> None:
    """``--version``: read from the package metadata only when asked (importlib.metadata costs start-up)."""
    if value and not ctx.resilient_parsing:
        click.echo(f"errbudget, version {version()}")
        ctx.exit()


class ErrbudgetGroup(click.Group):
    """The command group; maps errors to exit codes, so that ``main`` and click's
    ``CliRunner`` see the same: an :class:`~errbudget.errors.ErrbudgetError` is one
    line on stderr and its exit code (2 input, 3 numerical); any other exception
    is a traceback and exit 3 (never 1, which means "requirement failed")."""

    #: Commands defined in other modules, ``name -> "module:attribute"``: imported only when
    #: invoked or listed (``--help``), so that ``errbudget budget`` does not pay for them.
    lazy_commands = {
        "tables": "errbudget.cli.design:tables",
        "allocate": "errbudget.cli.design:allocate",
        "sweep": "errbudget.cli.design:sweep",
        "plot": "errbudget.cli.design:plot",
        "report": "errbudget.cli.design:report",
        "diff": "errbudget.cli.ci:diff",
        "gate": "errbudget.cli.ci:gate",
        "filter": "errbudget.cli.filter:filter_command",
        "optimize": "errbudget.cli.decisions:optimize",
        "sensitivity": "errbudget.cli.decisions:sensitivity",
    }

    def list_commands(self, ctx):
        return sorted({*super().list_commands(ctx), *self.lazy_commands})

    def get_command(self, ctx, name):
        command = super().get_command(ctx, name)
        if command is None and name in self.lazy_commands:
            module, attribute = self.lazy_commands[name].split(":")
            command = getattr(importlib.import_module(module), attribute)
            self.add_command(command, name)
        return verbosity_options(command) if command is not None else None

    def invoke(self, ctx):

        token = reset_protected()
        try:
            return super().invoke(ctx)
        except (click.exceptions.Exit, click.exceptions.ClickException, click.exceptions.Abort):
            raise
        except KeyboardInterrupt:   # here, before click's own handler adds an empty line: one line, 130
            click.echo("errbudget: interrupted", err=True)
            raise click.exceptions.Exit(130) from None
        except ErrbudgetError as exc:
            click.echo(f"errbudget: {error_line(exc)}", err=True)
            raise click.exceptions.Exit(exc.exit_code) from None
        except Exception:
    
            traceback.print_exc()
            click.echo("errbudget: internal error (please report it)", err=True)
            raise click.exceptions.Exit(3) from None
        finally:
            restore_protected(token)


@click.group(cls=ErrbudgetGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.option("--version", is_flag=True, expose_value=False, is_eager=True, help="Show the version and exit.",
              callback=lambda ctx, param, value: _print_version(ctx, value))
@click.option("-q", "--quiet", is_flag=True, default=False, help="No progress bars and no notes on stderr.")
@click.option("-v", "--verbose", is_flag=True, default=False, help="Steps and their timing on stderr.")
def cli(quiet, verbose):
    """Stochastic error budgets for Schuler-tuned physical-pendulum inertial
    navigation systems (K. J. Åström, 1960).

    \b
    Run the budget of the built-in model (the report's type-1 system):
      errbudget budget
    Check a model file:
      errbudget validate models/type2-paper.toml
    Shell completion (bash; zsh and fish alike):
      eval "$(_ERRBUDGET_COMPLETE=bash_source errbudget)"
    """
    set_verbosity(quiet, verbose)


@cli.command()
@MODEL_ARG
@time_grid_options(legs=True)
@output_options()
@click.option("--aligned", is_flag=True, default=False,
              help="Start from the alignment covariance (needs an [alignment] section); "
                   "lists the initial misalignment as its own source.")
@HORIZONTAL_OPTION
def budget(model, at, fmt, output, aligned, horizontal, every, until):
    """Each error source's contribution to the navigation error, and the total.

    MODEL is a model file or the name of a shipped model (default: type1-paper).

    \b
    Examples:
      errbudget budget models/type1-paper.toml --at 1h --at 4h --format csv -o budget.csv
      errbudget budget --every 1min --until 24h --format csv -o day.csv
      errbudget budget --format xlsx -o budget.xlsx
      errbudget budget type1-3axis --horizontal --every 10min --until 24h --format csv -o cep.csv
      errbudget budget voyage.toml --at legs      (at the end of each of its [[legs]])
    """
    from ..engine.budget import default_times, run_budget
    from ..render.budget import budget_columns, budget_json, render_budget

    at, at_legs = split_legs(at)
    times = output_times(at, every, until)
    m = source_model = load_model(model)
    times = times or ([] if at_legs else default_times(m))
    if at_legs:
        times = sorted(set(times) | set(leg_end_times(m)))
    if horizontal:
        check_horizontal(m)
    initial = None
    if aligned:
        from ..alignment import budget_initial_condition

        m, initial = budget_initial_condition(m)
    else:
        note_model(m)
    result = run_budget(m, times, initial_condition=initial)
    step(f"budget of {len(result.contributions)} sources at {len(times)} times")
    linear_validity_note(result, m, initial_condition=initial)
    views = (lambda f: render_budget(result, f), lambda: budget_json(result), lambda: _split(budget_columns(result)))
    if horizontal:
        views = horizontal_views(m, result, *views)
    emit_document(fmt, output, source_model, render=views[0], json_doc=views[1], sheets=views[2])


def _split(columns):
    """Long-format columns as one workbook sheet per output."""
    from ..render.xlsx import split_by

    return split_by(columns, "output", drop_empty=True)


@cli.command()
@click.argument("model")
def validate(model):
    """Check a model file and say what is wrong (exit 2) or that it is valid (exit 0).

    Every independent mistake of the file is reported at once, each on its own line.

    \b
    Example:
      errbudget validate models/type1-paper.toml
    """
    from ..errors import InputError, error_lines
    from ..model.modelfile import notes

    try:
        m = load_model(model)
    except InputError as exc:           # every independent mistake of the file, one line each
        for line in error_lines(exc):
            click.echo(f"errbudget: {line}", err=True)
        raise click.exceptions.Exit(exc.exit_code) from None
    click.echo(f"{model}: valid {m.mechanisation} model {m.name!r} with {len(m.sources)} sources", err=True)
    for text in notes(m):
        note(f"{model}: note: {text}")
    from ..engine.validity import source_excursions
    from ..render.validity import source_excursion_text

    for found in source_excursions(m):
        click.echo(f"errbudget: {model}: warning: {source_excursion_text(found)}", err=True)


def main(argv=None) -> int:
    """Console entry point; returns (and exits with) the exit status."""

    try:
        # standalone_mode=False: click *returns* the code of a click.exceptions.Exit
        # (how a command reports "check failed", exit 1) instead of raising it
        returned = cli.main(args=argv, prog_name="errbudget", standalone_mode=False)
        code = returned if isinstance(returned, int) and not isinstance(returned, bool) else 0
    except click.exceptions.Exit as exc:
        code = exc.exit_code
    except click.exceptions.ClickException as exc:  # usage errors: exit 2
        exc.show()
        code = 2
    except click.exceptions.Abort:
        click.echo("interrupted", err=True)
        code = 130
    except KeyboardInterrupt:
        click.echo("interrupted", err=True)
        code = 130
    except ErrbudgetError as exc:  # raised outside a command (the group's invoke maps those inside)
        click.echo(f"errbudget: {error_line(exc)}", err=True)
        code = exc.exit_code
    except Exception:  # an internal error must not look like a failed requirement (exit 1)

        traceback.print_exc()
        click.echo("errbudget: internal error (please report it)", err=True)
        code = 3
    sys.exit(code)


@cli.command()
@MODEL_ARG
@click.option("--duration", default=None, metavar="TIME",
              help="Alignment duration with unit, e.g. 15min or '900 s' (default: the model's [alignment]).")
@click.option("--method", type=click.Choice(["kalman", "classical", "coarse", "all"]), default="all",
              show_default=True, help="Which alignment to report (the JSON always has the Kalman SD and the "
                                      "classical poles).")
@output_options(("md", "csv", "json"))
@click.option("--plot", "plot_path", metavar="FILE", shell_complete=complete_file, default=None,
              help="Also draw the azimuth and tilt SD against time, Kalman filter beside the classical loop, "
                   "to FILE (.png or .svg).")
def align(model, duration, method, fmt, output, plot_path):
    """Initial alignment: the report's gyrocompass loop, Kalman fine alignment, gtsam coarse alignment.

    MODEL is a model file or the name of a shipped model (default: type1-paper);
    its [alignment] section sets S_z, the damping time constant and the initial SDs.

    \b
    Example:
      errbudget align models/type2-paper.toml --duration 15min --method all --format json -o align.json
      errbudget align type2-3axis --duration 30min --plot alignment.png
    """
    from ..alignment import run_alignment
    from ..render.alignment import alignment_json, render_alignment

    seconds = None
    if duration is not None:
        times = parse_times([duration], option="--duration")
        seconds = times[0] if times else None
    m = load_model(model)
    check_plot(plot_path, output)        # after the model is known as an input, before any work
    result = run_alignment(m, method=method, duration=seconds)
    if plot_path:
        from ..render.alignment_plot import plot_alignment

        plot_alignment(result, plot_path)
    emit_document(fmt, output, m, render=lambda f: render_alignment(result, f), json_doc=lambda: alignment_json(result))


#: Monte Carlo work (runs × output times) above which a progress bar is shown on stderr.
PROGRESS_THRESHOLD = 2_000_000


@cli.command()
@MODEL_ARG
@click.option("-n", "--runs", type=click.IntRange(min=2), default=1000, show_default=True,
              help="Number of realisations N.")
@click.option("--seed", type=click.IntRange(min=0), default=1, show_default=True,
              help="Root seed; the same seed gives byte-identical output.")
@time_grid_options()
@click.option("--confidence", type=click.FloatRange(0, 1, min_open=True, max_open=True), default=0.99,
              show_default=True, help="Family-wise confidence of the chi-square bands (Bonferroni over every "
                                      "source, output and time).")
@click.option("--batch-size", type=click.IntRange(min=1), default=None, metavar="RUNS",
              help="Runs held in memory at once (memory only: the result does not depend on it).")
@click.option("--progress/--no-progress", default=None,
              help="Progress bar on stderr (default: only for long runs).")
@click.option("--aligned", is_flag=True, default=False,
              help="Also start from the alignment covariance, as 'budget --aligned' (three-axis models).")
@click.option("--max-work", type=PositiveNumber(), default=None, metavar="STATE_STEPS",
              help="Refuse more work than this, runs x times x states (default 3e10, about ten minutes).")
@dask_options
@output_options()
@filter_options
@click.option("--initial-velocity-sd", "velocity_sd", metavar="SPEED", default=None,
              help="With --filter, three-axis models: SD of an initial velocity error, e.g. '1 m/s'.")
def montecarlo(model, runs, seed, at, confidence, batch_size, progress, aligned, max_work, workers, scheduler, fmt,
               output, filter_, fix_texts, design_path, omit, velocity_sd, every, until):
    """Monte Carlo check of the budget: sample RMS of N simulated runs of every
    source beside the covariance prediction and its chi-square band.

    Exits 1 when a sample RMS is outside its band (the covariance analysis and
    the simulation disagree). Refuses (exit 2) work above runs x times x states
    = 3e10 state-steps, about ten minutes, unless --max-work raises the limit.
    Long runs spread their seed blocks over an embedded local Dask cluster (or
    --scheduler's); the output is the same bytes wherever they ran. With --filter
    (or --fix, --design, --design-omit, --initial-velocity-sd) the aided filter is
    simulated instead (docs/kalman.md): truth runs and fixes, filterpy's gains,
    the actual estimation error against the closed-loop covariance.

    \b
    Example:
      errbudget montecarlo models/type2-paper.toml --runs 10000 --seed 7 --at 1h --at 4h --format json
      errbudget montecarlo --runs 200 --every 10min --until 4h
      errbudget montecarlo --filter --fix "nav_error 100 m every 30 min" --design-omit "gyro unbalance" --at 2h
      errbudget montecarlo --runs 100000 --scheduler tcp://127.0.0.1:8786
    """
    from ..engine.budget import default_times
    from ..render.montecarlo import montecarlo_json, montecarlo_rows, montecarlo_verdict, render_montecarlo
    from ..render.writers import columns_of
    from ..engine.montecarlo import DEFAULT_BATCH_RUNS, simulate

    times = output_times(at, every, until)
    m = source_model = load_model(model)
    times = times or default_times(m)
    if filter_ or fix_texts or design_path or omit or velocity_sd:
        from .filter import filter_montecarlo

        result = filter_montecarlo(m, times, filter_=filter_, aligned=aligned, fix_texts=fix_texts,
                                   design_path=design_path, omit=omit, runs=runs, seed=seed, confidence=confidence,
                                   velocity_sd=velocity_sd)
        emit_document(fmt, output, source_model, render=lambda f: render_montecarlo(result, f),
                      json_doc=lambda: montecarlo_json(result),
                      sheets=lambda: _split(columns_of(montecarlo_rows(result))))
        if not result.consistent:
            click.echo(f"errbudget: {montecarlo_verdict(result)}", err=True)
            raise click.exceptions.Exit(1)
        return
    initial = None
    if aligned:
        from ..alignment import budget_initial_condition

        m, initial = budget_initial_condition(m)
    from ..design.cost import MAX_MONTECARLO_WORK, check_work, montecarlo_seconds, montecarlo_work
    from ..engine.execution import plan

    work, how = montecarlo_work(m, times, runs, initial_condition=initial)
    check_work(work, how, limit=max_work or MAX_MONTECARLO_WORK, option="--runs", unit="state-steps",
               doc="docs/montecarlo.md")
    where = plan(seconds=montecarlo_seconds(work), scheduler=scheduler, workers=workers)
    show = progress if progress is not None else (runs * len(times) >= PROGRESS_THRESHOLD or where.parallel)
    with progress_bar(f"simulating {runs} runs{where.where()}", show=show, delay=0.0) as bar:
        result = simulate(m, times, runs=runs, seed=seed, confidence=confidence,
                          batch_size=batch_size or DEFAULT_BATCH_RUNS, progress=bar,
                          initial_condition=initial, plan=where)
    emit_document(fmt, output, source_model, render=lambda f: render_montecarlo(result, f),
                  json_doc=lambda: montecarlo_json(result), sheets=lambda: _split(columns_of(montecarlo_rows(result))))
    if not result.consistent:
        click.echo(f"errbudget: {montecarlo_verdict(result)}", err=True)
        raise click.exceptions.Exit(1)


@cli.command()
@click.argument("record", metavar="FILE", shell_complete=complete_file)
@click.option("--sample-rate", type=float, default=None, metavar="HZ",
              help="Sample rate of raw 'rate [UNIT]' samples (or give a 'time [s]' column).")
@click.option("--acts-on", type=click.Choice(["float_torque", "float_torque_inertial"]), default="float_torque",
              show_default=True, help="Channel of the ready-to-paste sources.")
@click.option("--name", "name_prefix", default="gyro", show_default=True, help="Start of each source name.")
@click.option("--axis", type=click.Choice(["x", "y", "z", "xy"]), default=None,
              help="Gyro axis of a three-axis model, written into every source (xy: both equatorial gyros; "
                   "the default with --acts-on float_torque_inertial).")
@click.option("--format", "fmt", type=click.Choice(["toml", "md", "json"]), default="md", show_default=True,
              help="Output format: toml (just the [[sources]]), md or json (SI).")
@click.option("-o", "--output", metavar="FILE", shell_complete=complete_file,
              default=None, help=output_help(("toml", "md", "json")))
@click.option("--plot", "plot_path", metavar="FILE", shell_complete=complete_file, default=None,
              help="Also draw the data, the fit and each term, log-log (.png or .svg).")
@suffix_sets_format(("toml", "md", "json"))
def allan(record, sample_rate, acts_on, name_prefix, axis, fmt, output, plot_path):
    """Gyro noise terms (IEEE Std 952) from an Allan deviation or raw rate samples,
    and ready-to-paste [[sources]] for a model file.

    FILE is a CSV with either 'tau [s]' and 'adev [UNIT]' columns (UNIT any angular
    rate, e.g. deg/h), or raw samples 'rate [UNIT]' with --sample-rate or a
    'time [s]' column (the overlapping Allan deviation is computed with allantools).

    \b
    Example:
      errbudget allan gyro-adev.csv --format toml >> models/my-ins.toml
      errbudget allan gyro-rate.csv --sample-rate 100 --plot adev.png
      errbudget allan gyro-z.csv --axis z --name "gyro z" --format toml >> models/my-3axis.toml
    """
    from ..instruments.records import analyse_record
    from ..render.allan import allan_json, allan_markdown, allan_plot, render_toml

    if os.path.exists(record):
        protect(record)                  # -o or --plot onto the record is refused
    check_plot(plot_path, output)
    result = analyse_record(record, sample_rate=sample_rate, acts_on=acts_on, name_prefix=name_prefix, axis=axis)
    text = {"toml": lambda: render_toml(result.sources), "md": lambda: allan_markdown(result),
            "json": lambda: allan_json(result)}[fmt]()
    if plot_path:
        allan_plot(result, plot_path)
    emit(text, output)
