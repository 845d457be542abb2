"""What every command shares: the MODEL argument, the option families (output times ``--at``,
``--every/--until``; Dask ``--workers/--scheduler``; the filter's ``--filter``, ``--fix``, ``--design``,
``--design-omit``; ``--format``/``-o``), loading the model, ``--quiet``/``--verbose``, and the one output path (``--format``, ``-o``,
``--format xlsx``).

Part of the command line: :mod:`errbudget.cli` (the command group and its core commands) and
the lazily imported command modules (``design``, ``ci``, ``filter``, ``decisions``) take their
shared pieces from here. :func:`emit_document` is the one way a command writes its result:
Markdown or CSV text, JSON with its provenance (:mod:`errbudget.provenance`), or
an xlsx workbook (:mod:`errbudget.render.xlsx`, only to ``-o FILE``).
"""

from __future__ import annotations

import contextvars
import functools
import os
import pathlib
import time

import click
from click.core import ParameterSource

from .. import numbers, units
from .completion import complete_file, complete_model
from ..errors import InputError, LinearRangeError, excerpt
from ..model.times import parse_time_list
from ..render.output import check_writable, protect, write_text
from ..render.validity import excursion_note, linear_range_text

#: Output formats of a command that writes a table (``xlsx`` needs ``-o FILE``).
TABLE_FORMATS = ("md", "csv", "json", "xlsx")
#: The format a file name's suffix names (``-o day.csv`` without ``--format`` writes CSV).
SUFFIX_FORMATS = {".md": "md", ".csv": "csv", ".json": "json", ".xlsx": "xlsx", ".toml": "toml"}

#: ``--quiet`` / ``--verbose`` of the running command: -1, 0 or 1.
_VERBOSITY: contextvars.ContextVar[int] = contextvars.ContextVar("errbudget_verbosity", default=0)
_START: contextvars.ContextVar[float] = contextvars.ContextVar("errbudget_start", default=0.0)



#: The optional MODEL argument of most commands (a path, a shipped model's name, or the default).
MODEL_ARG = click.argument("model", required=False, metavar="[MODEL]", shell_complete=complete_model)


def parse_times(values, *, option: str = "--at") -> list[float] | None:
    """``--at`` values → sorted unique seconds, or None if none given (:func:`errbudget.model.times.parse_time_list`).

    A bad time is an :class:`~errbudget.errors.InputError` naming the option: one line, exit 2, like a bad
    ``--require`` or ``--fix`` (not click's usage block, which quoted the whole value).
    """
    return parse_time_list(values, field=option)


def split_legs(at) -> tuple[list[str], bool]:
    """``--at`` values without the word ``legs`` (the leg ends of a voyage), and whether it was given."""
    rest, legs = [], False
    for value in at:
        items = [item.strip() for item in str(value).split(",")]
        legs = legs or any(item.lower() == "legs" for item in items)
        kept = [item for item in items if item.lower() != "legs"]
        if kept:
            rest.append(",".join(kept))
    return rest, legs


def leg_end_times(model) -> list[float]:
    """The leg ends of ``model`` for ``--at legs``, s (a usage error when it has no ``[[legs]]`` with durations)."""
    from ..plant.voyage import leg_ends

    ends = leg_ends(model)
    if not ends:
        raise click.BadParameter(f"'legs' asks for the ends of the model's [[legs]]; expected a model with "
                                 f"[[legs]] and durations, found {'none' if not model.extra.get('legs') else 'no duration'}",
                                 param_hint="--at")
    return list(ends)


#: What ``--at`` means when a command is given no output times.
DEFAULT_TIMES_HELP = "Default: the model file's [output] times, else 10 min, 30 min, 1 h, 2 h, 4 h."


def time_grid_options(*, legs: bool = False, grid: bool = True, default: str = DEFAULT_TIMES_HELP):
    """The output times of a command: ``--at TIME`` (repeatable), and with ``grid`` the uniform grid
    ``--every STEP --until END`` instead (:func:`output_times` reads them).

    ``legs``: ``--at legs`` also names the ends of the model's ``[[legs]]`` (:func:`split_legs`);
    ``default``: what the command takes without ``--at``.
    """
    extra = "; 'legs': the ends of the model's [[legs]]" if legs else ""

    def decorate(command):
        if grid:
            command = click.option("--until", "until", default=None, metavar="TIME",
                                   help="Last output time of the --every grid, with unit, e.g. 24h.")(command)
            command = click.option("--every", "every", default=None, metavar="TIME",
                                   help="Output every TIME up to --until (inclusive), e.g. --every 1min --until 24h; "
                                        "instead of --at.")(command)
        return click.option("--at", "at", multiple=True, metavar="TIME",
                            help=f"Output time with unit, e.g. 600s or '1 h'; repeat or comma-separate{extra}. "
                                 f"{default}")(command)

    return decorate


def dask_options(command):
    """``--workers N`` (alias ``--jobs``) and ``--scheduler ADDRESS``: where a command's independent tasks
    run (:func:`errbudget.engine.execution.plan`)."""
    command = click.option("--scheduler", default=None, metavar="ADDRESS", envvar="DASK_SCHEDULER_ADDRESS",
                           help="Run on an existing Dask cluster, e.g. tcp://10.0.0.5:8786 (default: "
                                "$DASK_SCHEDULER_ADDRESS); the output is the same bytes.")(command)
    return click.option("--workers", "--jobs", "workers", type=click.IntRange(min=1), default=None, metavar="N",
                        help="Worker processes of the embedded local Dask cluster; 1 runs in this process "
                             "(default: all cores for long work, in this process for short work).")(command)


def fix_options(command):
    """``--fix``, ``--design``, ``--design-omit``: the fixes and the onboard filter's design model."""
    command = click.option("--design-omit", "omit", multiple=True, metavar="SOURCE",
                           help="A truth source the onboard filter does not model (repeatable).")(command)
    command = click.option("--design", "design_path", metavar="MODEL2", shell_complete=complete_model, default=None,
                           help="The onboard filter's own model file (its sources and parameters give the "
                                "gains).")(command)
    return click.option("--fix", "fix_texts", multiple=True, metavar="FIX",
                        help="'OUTPUTS SD every INTERVAL [from START]', e.g. 'nav_error 100 m every 30 min', "
                             "'north,east 50 m every 1 h', 'azimuth 1 arcmin every 1 h'; repeatable. "
                             "Default: the model file's [[fixes]].")(command)


def filter_options(command):
    """``--filter`` and the :func:`fix_options` of a command that can judge the filtered error instead of the
    free-inertial budget (``allocate``, ``gate``, ``optimize``, ``sensitivity``, ``montecarlo``): each of ``--fix``,
    ``--design``, ``--design-omit`` implies ``--filter`` (:func:`filtered`)."""
    command = fix_options(command)
    return click.option("--filter", "filter_", is_flag=True, default=False,
                        help="Judge the actual estimation error of the fix-aided filter (the model's [[fixes]], "
                             "or --fix) instead of the free-inertial budget; --fix, --design and --design-omit "
                             "imply it; see docs/kalman.md.")(command)


def filtered(filter_, fix_texts, design_path, omit) -> bool:
    """Whether any of the :func:`filter_options` asks for the filtered error."""
    return bool(filter_ or fix_texts or design_path is not None or omit)


def output_times(at, every, until) -> list[float] | None:
    """The output times of ``--at`` or of ``--every/--until`` (None: neither given, use the default).

    ``--at`` together with ``--every``/``--until`` is a usage error (exit 2), and so
    is one of ``--every``/``--until`` without the other.
    """
    if every is None and until is None:
        return parse_times(at)
    if at:
        raise click.UsageError("--at and --every/--until exclude each other; give output times one way")
    if every is None or until is None:
        raise click.UsageError("--every and --until go together, e.g. --every 1min --until 24h")
    from ..model.output import uniform_grid

    seconds = {option: units.parse_time(value, field=option) for option, value in (("--every", every),
                                                                                    ("--until", until))}
    try:
        return uniform_grid(seconds["--every"], seconds["--until"]).tolist()
    except InputError as exc:
        raise InputError(exc.message, field=f"--{exc.field}" if exc.field else "--every") from None


def load_model(model: str | None):
    """The model named on the command line (a path, a shipped name, or the default).

    A model file is registered as an input of the command, so that ``-o`` (or
    ``--junit``) naming it is refused instead of overwriting it.
    """

    from ..model.modelfile import resolve

    if model is not None and os.path.exists(model):
        protect(model)
    m = resolve(model)
    step(f"loaded model {m.name!r} from {m.path} (sha256 {m.sha256[:12]})")
    return m


class PositiveNumber(click.ParamType):
    """A click type: a finite number above 0 read as written (:func:`errbudget.numbers.read_number`).

    ``3e10`` and ``300000`` are read; ``nan``, ``inf``, ``1e400``, ``0``, ``-1``, ``3,000`` and ``1 000`` are
    refused with one line naming the option (exit 2), not lifted into "no limit" (a NaN compares false with
    every limit, so ``click.FloatRange(min=0)`` let it through).
    """

    name = "number"

    def convert(self, value, param, ctx):
        if isinstance(value, float):
            return value
        field = max(param.opts, key=len) if param is not None and param.opts else None
        number = numbers.read_number(value, field=field)
        if not number > 0:
            raise InputError(f"expected a number more than 0, found {excerpt(value)}", field=field)
        return number


def note_model(m) -> None:
    """The note on a single-axis model's unused ``earth.latitude``
    (:func:`errbudget.model.modelfile.unused_latitude`), one line on stderr; quiet with ``-q``."""
    from ..model.modelfile import unused_latitude

    text = unused_latitude(m)
    if text:
        note(f"{m.name}: note: {text}")


def error_line(exc: BaseException) -> str:
    """The one-line message of an errbudget error (as printed after ``errbudget: ``); the findings of a
    :class:`~errbudget.errors.LinearRangeError` in words (:func:`errbudget.render.validity.linear_range_text`)."""
    if isinstance(exc, LinearRangeError):
        return " ".join(linear_range_text(exc).split())
    return exc.one_line() if hasattr(exc, "one_line") else " ".join(str(exc).split())


def check_plot(plot_path: str | None, output: str | None) -> None:
    """``--plot FILE`` beside ``-o FILE``, checked before any work (after the model is loaded, so that
    its file is known as an input), so that neither is written alone: a .png or .svg suffix, two
    different files, each one that can be written (:func:`errbudget.render.output.check_writable`).

    Raises
    ------
    click.UsageError
        When ``-o`` and ``--plot`` name the same file.
    InputError
        For a bad suffix or a file that cannot be written (exit 2).
    """
    if plot_path is None:
        return
    from ..render.plot import plot_format

    plot_format(plot_path, field="--plot")
    files = {"--plot": plot_path, **({"output": output} if output not in (None, "-") else {})}
    if len({os.path.realpath(f) for f in files.values()}) < len(files):
        raise click.UsageError(f"-o and --plot name the same file {plot_path!r}: give two files")
    for field, path in files.items():
        check_writable(path, field=field)


def emit(text: str, output: str | None) -> None:
    """Write command output to ``-o FILE`` (atomically) or stdout."""

    write_text(output, text)


def set_verbosity(quiet: bool, verbose: bool) -> None:
    """Set by the command group: quiet (no progress, no notes), verbose (steps and timing on stderr)."""
    if quiet and verbose:
        raise click.UsageError("--quiet and --verbose exclude each other")
    _VERBOSITY.set(-1 if quiet else 1 if verbose else 0)
    _START.set(time.perf_counter())


def _verbosity_after_command(ctx, param, value) -> None:
    """``-q``/``-v`` given after the command (``errbudget budget -q``): the same as before it."""
    if not value or ctx.resilient_parsing:
        return
    wanted = -1 if param.name == "quiet" else 1
    if _VERBOSITY.get() == -wanted:
        raise click.UsageError("--quiet and --verbose exclude each other")
    _VERBOSITY.set(wanted)


def verbosity_options(command: click.Command) -> click.Command:
    """Give ``command`` the group's ``-q/--quiet`` and ``-v/--verbose`` too, so that they may follow the
    command name (``errbudget budget --verbose``) as well as precede it. Idempotent."""
    names = {opt for p in command.params for opt in getattr(p, "opts", ())}
    for short, long, name, text in (("-q", "--quiet", "quiet", "No progress bars and no notes on stderr."),
                                    ("-v", "--verbose", "verbose", "Steps and their timing on stderr.")):
        if short not in names and long not in names:
            command.params.append(click.Option([short, long, name], is_flag=True, default=False,
                                               expose_value=False, show_default=False, callback=_verbosity_after_command,
                                               help=f"{text} May also precede the command."))
    return command


def quiet() -> bool:
    """Whether ``--quiet`` was given."""
    return _VERBOSITY.get() < 0


def note(message: str) -> None:
    """An informational line on stderr (``errbudget: ...``), suppressed by ``--quiet``."""
    if not quiet():
        click.echo(f"errbudget: {message}", err=True)


#: ``--horizontal`` of ``budget`` and ``filter``.
HORIZONTAL_OPTION = click.option(
    "--horizontal", is_flag=True, default=False,
    help="Three-axis models: also the horizontal error per time (known offset of the deterministic sources, "
         "1-sigma error ellipse, orientation, CEP50, CEP95, 2DRMS of the offset Gaussian): a table after the "
         "budget (md), a 'horizontal' object (json), a sheet (xlsx); with csv the table alone.")


def check_horizontal(model) -> None:
    """``--horizontal`` needs north and east outputs: refused (exit 2) before any work otherwise."""
    from ..model.parameters import has_horizontal, outputs

    names = outputs(model.mechanisation)
    if not has_horizontal(names):
        raise InputError(f"expected a three-axis model (north and east outputs), found {model.name!r} with "
                         f"{', '.join(names)}", field="--horizontal")


def horizontal_views(model, result, render, json_doc, sheets):
    """``--horizontal``: the ``render``, ``json_doc`` and ``sheets`` of :func:`emit_document` with the horizontal
    table of ``result`` (:func:`errbudget.engine.horizontal.horizontal_statistics`) added; CSV is the table alone
    (a CSV has one header row)."""
    from ..engine.horizontal import horizontal_statistics
    from ..render.horizontal import horizontal_columns, horizontal_csv, horizontal_json, horizontal_markdown

    stats = horizontal_statistics(result, model)

    def text(fmt):
        return horizontal_csv(stats) if fmt == "csv" else render(fmt).rstrip("\n") + "\n\n" + \
            horizontal_markdown(stats)

    return (text, lambda: {**json_doc(), "horizontal": horizontal_json(stats)},
            lambda: {**sheets(), "horizontal": horizontal_columns(stats)})


def linear_validity_note(result, model=None, *, initial_condition=None, filtered: bool = False) -> None:
    """The one-line note on stderr naming every row and output of ``result`` (a budget or filter result), and
    every angle state of ``model``'s plant (the truth's, ``filtered``), outside the small-angle range, with
    the source and the time (:func:`errbudget.engine.validity.excursions`, ``state_excursions``)."""
    from ..engine.validity import excursions, state_excursions

    states = () if model is None else state_excursions(model, sorted(set(result.times.tolist())),
                                                       initial_condition=initial_condition, distinct=not filtered)
    text = excursion_note(excursions(result) + states)
    if text:
        click.echo(f"errbudget: warning: {text}", err=True)


def step(message: str) -> None:
    """A step with the time since the command started, on stderr with ``--verbose`` only."""
    if _VERBOSITY.get() > 0:
        click.echo(f"errbudget: [{time.perf_counter() - _START.get():7.3f} s] {message}", err=True)


#: Seconds a job runs before its progress is shown (so that quick runs print nothing); 0 with ``--verbose``.
PROGRESS_DELAY = 2.0


class DelayedProgress:
    """A :class:`~errbudget.render.progress.Progress` that starts drawing only after ``delay`` seconds.

    A run that ends sooner prints nothing; a longer one shows its bar (terminal)
    or a line per 10 % (CI logs) from then on, on stderr.
    """

    def __init__(self, label: str, *, delay: float):
        from ..render.progress import Progress

        self.bar = Progress(label)
        self.delay = delay
        self.start = time.perf_counter()

    def __call__(self, done: int, total: int) -> None:
        if time.perf_counter() - self.start >= self.delay:
            self.bar(done, total)

    def __enter__(self) -> "DelayedProgress":
        return self

    def __exit__(self, *exc) -> None:
        self.bar.close()


class _NoProgress:
    def __enter__(self):
        return None

    def __exit__(self, *exc) -> None:
        pass


def progress_bar(label: str, *, show: bool = True, delay: float | None = None):
    """``with progress_bar(label) as bar:`` -- ``bar`` is a progress callback ``bar(done, total)`` on stderr, or
    None (``--quiet``, or not ``show``). It draws after ``delay`` seconds (default :data:`PROGRESS_DELAY`, 0 with
    ``--verbose``)."""
    if not show or quiet():
        return _NoProgress()
    if delay is None:
        delay = 0.0 if _VERBOSITY.get() > 0 else PROGRESS_DELAY
    return DelayedProgress(label, delay=delay)


def format_for_output(fmt: str | None, output: str | None, formats) -> str | None:
    """The format a command writes: ``--format`` when given, else the one ``-o FILE``'s suffix names
    (:data:`SUFFIX_FORMATS`), else the default ``fmt``.

    Usage errors (exit 2), raised before any work is done, so that a file named ``.csv`` holds CSV:
    a suffix naming another format than ``--format`` (``--format md -o day.csv``, ``--format json
    -o b.toml``), and, without ``--format``, a suffix naming a format the command does not write
    (``gate -o gate.csv``). Other suffixes (``.txt``, none) take ``--format`` or the default.
    """
    named = SUFFIX_FORMATS.get(pathlib.PurePath(output).suffix.lower()) if output not in (None, "-") else None
    if named is None:
        return fmt
    ctx = click.get_current_context(silent=True)
    given = ctx is not None and ctx.get_parameter_source("fmt") not in (None, ParameterSource.DEFAULT)
    if given and fmt != named:
        fix = f"give --format {named}, or" if named in formats else "give"
        raise click.UsageError(f"--format {fmt} but -o {output} names a .{named} file: {fix} a FILE that does not "
                               f"end in .{named}")
    if named in formats:
        return named
    raise click.UsageError(f"-o {output} names a .{named} file, which this command does not write: "
                           f"expected a FILE ending in {', '.join('.' + f for f in formats)} (or --format)")


def suffix_sets_format(formats):
    """Decorate a command with ``fmt`` and ``output`` parameters: ``fmt`` becomes
    :func:`format_for_output` of both (``formats``: those the command writes)."""

    def decorate(command):
        @functools.wraps(command)
        def wrapped(*args, **kwargs):
            kwargs["fmt"] = format_for_output(kwargs.get("fmt"), kwargs.get("output"), formats)
            return command(*args, **kwargs)

        return wrapped

    return decorate


def output_help(formats) -> str:
    """The help of a command's ``-o/--output`` for the ``formats`` it writes."""
    xlsx = "; xlsx needs a FILE" if "xlsx" in formats else ""
    return (f"Write to FILE instead of stdout ('-' = stdout{xlsx}); without --format, FILE's suffix "
            f"({', '.join('.' + f for f in formats)}) sets the format.")


def output_options(formats=TABLE_FORMATS, default: str | None = "md", *, format_help: str = "Output format."):
    """``--format`` and ``-o/--output`` of a command (and ``--csv-dialect`` when it writes CSV): the format
    follows ``-o FILE``'s suffix when ``--format`` is not given (:func:`format_for_output`); ``--format xlsx``
    without ``-o FILE`` is a usage error (exit 2). Both are refused before any work is done. ``format_help``:
    the help of ``--format`` (a command whose default is None says what it does then)."""

    csv = "csv" in formats

    def decorate(command):
        @suffix_sets_format(formats)
        @functools.wraps(command)
        def wrapped(*args, **kwargs):
            if kwargs.get("fmt") == "xlsx" and kwargs.get("output") in (None, "-"):
                raise click.UsageError("--format xlsx writes a workbook: give the file with -o FILE.xlsx")
            if not csv:
                return command(*args, **kwargs)
            from ..render.writers import reset_csv_dialect, set_csv_dialect

            token = set_csv_dialect(kwargs.pop("csv_dialect"))
            try:
                return command(*args, **kwargs)
            finally:
                reset_csv_dialect(token)

        if csv:
            wrapped = click.option("--csv-dialect", "csv_dialect", type=click.Choice(["excel", "excel-de"]),
                                   default="excel", show_default=True,
                                   help="CSV for a spreadsheet's locale: excel (comma, decimal point) or "
                                        "excel-de (semicolon, decimal comma).")(wrapped)
        wrapped = click.option("-o", "--output", metavar="FILE", shell_complete=complete_file, default=None,
                               help=output_help(formats))(wrapped)
        return click.option("--format", "fmt", type=click.Choice(list(formats)), default=default,
                            show_default=default is not None, help=format_help)(wrapped)

    return decorate


def emit_document(fmt: str, output, model, *, render=None, json_doc=None, sheets=None) -> None:
    """Write a command's result: the one helper behind every table and JSON output.

    Parameters
    ----------
    fmt : str
        ``md`` / ``csv`` (``render(fmt)`` gives the text), ``json`` (``json_doc()`` gives the
        document; a top-level ``provenance`` of ``model`` is added) or ``xlsx`` (``sheets()`` gives
        ``{name: columns}``; written with a provenance sheet to ``output``, which must be a file).
    output : str or None
        ``-o FILE``; None or ``-`` is stdout.
    model : Model or None
        The model the result was computed from (None: no model, e.g. the report's tables).
    render : callable, optional
        ``render(fmt) -> str`` for ``md`` and ``csv``.
    json_doc : callable, optional
        ``json_doc() -> dict`` for ``json`` (called only then).
    sheets : callable, optional
        ``sheets() -> {name: columns}`` for ``xlsx`` (called only then).
    """
    from ..render.output import write_bytes

    step(f"rendering {fmt}")
    if fmt == "xlsx":
        from ..provenance import provenance
        from ..render.xlsx import xlsx_bytes

        if output in (None, "-"):
            raise click.UsageError("--format xlsx writes a workbook: give the file with -o FILE.xlsx")
        write_bytes(output, xlsx_bytes(sheets(), provenance(model)))
    elif fmt == "json":
        from ..provenance import with_provenance
        from ..render.budget import to_json

        write_text(output, to_json(with_provenance(json_doc(), model)))
    else:
        write_text(output, render(fmt))
    step(f"wrote {fmt} to {output or 'stdout'}")


def requirements_of(model, require):
    """The requirements a command judges: ``--require`` texts (parsed), else the model file's
    ``[[requirements]]``; a usage error when there are none."""
    from ..ci.gate import model_requirements
    from ..model.requirements import parse_requirement

    reqs = tuple(parse_requirement(r, field="--require") for r in require)
    if not reqs:
        reqs = model_requirements(model)
    if not reqs:
        raise click.UsageError(f"no requirement: give --require 'OUTPUT <= VALUE @ TIME' or a [[requirements]] "
                               f"array in the model file ({model.name!r} has none)")
    return reqs
