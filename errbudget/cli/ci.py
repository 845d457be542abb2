"""The CI commands: ``gate`` (the accuracy gate, on one or several models, optionally against a baseline) and
``diff`` (two budgets side by side).

Part of the command line (:mod:`errbudget.cli` registers it): parse, make the
library calls (:mod:`errbudget.ci.gate`, :mod:`errbudget.ci.baseline`, :mod:`errbudget.ci.diff`),
render (:mod:`errbudget.render.gate`, :mod:`errbudget.render.junit`, :mod:`errbudget.render.diff`). No physics here.
"""

from __future__ import annotations

import os
import time

import click

from .completion import complete_file, complete_model
from .common import (emit, emit_document, error_line, filter_options, load_model, note, note_model, output_help,
                     output_options, step, suffix_sets_format)
from .filter import gate_source
from ..errors import ErrbudgetError
from ..render.output import protect, refuse_same_file


@click.command()
@click.argument("models", nargs=-1, metavar="[MODEL]...", shell_complete=complete_model)
@click.option("-r", "--require", "require", multiple=True, metavar="REQUIREMENT",
              help="'OUTPUT <= VALUE @ TIME[, k sigma]' or 'horizontal CEP50|CEP95|2DRMS <= VALUE @ TIME', e.g. "
                   "'nav_error <= 1 nmi @ 1 h'; 'over T0..T1' instead of '@ TIME' is the largest value over "
                   "that window ('nav_error <= 2 nmi over 0..24 h'); repeatable. Added to every model's "
                   "[[requirements]].")
@click.option("--junit", metavar="FILE", shell_complete=complete_file, default=None,
              help="Also write JUnit XML to FILE: one test suite per model, one test case per requirement.")
@click.option("--format", "fmt", type=click.Choice(["md", "json"]), default="md", show_default=True,
              help="Output format: md (verdict and tables) or json (every requirement in SI and in its own unit).")
@click.option("-o", "--output", metavar="FILE", shell_complete=complete_file,
              default=None, help=output_help(("md", "json")))
@click.option("--baseline", metavar="OLD.json", shell_complete=complete_file, default=None,
              help="Also fail (exit 1) when a predicted value or a total grew by more than --tolerance against "
                   "OLD.json, a previous 'gate --format json' output.")
@click.option("--tolerance", metavar="TOL", default=None,
              help="Relative growth allowed against --baseline, e.g. 5% or 0.05 (default 5%).")
@filter_options
@click.option("--aligned", is_flag=True, default=False,
              help="Judge the budget started from the alignment covariance, as 'budget --aligned' (the model's "
                   "[alignment] section).")
@suffix_sets_format(("md", "json"))
def gate(models, require, junit, fmt, output, baseline, tolerance, filter_, fix_texts, design_path, omit, aligned):
    """Accuracy gate for CI: exit 0 when every requirement of every MODEL holds,
    1 when any fails (or, with --baseline, a value grew by more than the
    tolerance), 2 for bad input (bad requirement, unknown output, unit that does
    not fit, a baseline that is not comparable), 3 for a numerical failure —
    including a predicted value that is not finite, or exactly 0 where the
    model cannot give 0 (the gate fails closed), or one outside the small-angle
    range of the linear model (it cannot be trusted).

    By default the free-inertial budget is judged. With --filter (or --fix,
    --design, --design-omit) the actual estimation error of the onboard filter
    aided by each model's [[fixes]] (or --fix) is, just before a fix at a fix
    time; with --aligned the budget started from the alignment covariance.
    Horizontal statistics of a deterministic source's known error vector are
    those of the offset Gaussian.

    MODEL is a model file or a shipped model's name (default: type1-paper);
    several make one run with one summary table. With several models, one
    without requirements (no [[requirements]], no --require) is skipped and
    listed; none at all is exit 2. Prints a verdict line and a Markdown table
    (predicted value in the requirement's own unit and in SI, margin, largest
    contributing source) or, with --format json, a document for scripts;
    appends the table to $GITHUB_STEP_SUMMARY when that is set. A model that
    cannot be evaluated (bad input, numerical failure) gets an <error> test case
    in the JUnit file and an ERROR line in the summary, beside every other
    model's result; the exit status is the worst of them.

    \b
    Examples:
      errbudget gate models/type1-paper.toml --require "nav_error <= 1 nmi @ 1 h" --junit gate.xml
      errbudget gate models/*.toml --junit gate.xml
      errbudget gate type1-3axis --require "horizontal CEP50 <= 1 nmi/h @ 8 h"
      errbudget gate models/ship.toml --require "nav_error <= 2 nmi over 0..24 h"
      errbudget gate models/*.toml --format json -o baseline.json
      errbudget gate models/*.toml --baseline baseline.json --tolerance 5%
      errbudget gate ship.toml --fix "north,east 50 m every 1 h" --require "horizontal CEP95 <= 300 m @ 24 h"
      errbudget gate ship.toml --aligned --require "azimuth <= 5 arcmin @ 4 h"
    """
    from ..ci import gate as gating
    from ..ci.baseline import DEFAULT_TOLERANCE, compare, load_baseline, parse_tolerance
    from ..model.requirements import parse_requirement
    from ..render.gate import render_gate, render_gate_json, step_summary
    from ..render.junit import append_step_summary, write_junit

    started = time.perf_counter()
    summary = os.environ.get("GITHUB_STEP_SUMMARY")
    if tolerance is not None and baseline is None:
        raise click.UsageError("--tolerance goes with --baseline OLD.json")
    names = list(models) or [None]
    try:   # the run's own input, for every model
        refuse_same_file({"-o": output, "--junit": junit, "GITHUB_STEP_SUMMARY": summary})
        tol = parse_tolerance(tolerance) if tolerance is not None else DEFAULT_TOLERANCE
        extra = tuple(parse_requirement(t, field="--require") for t in require)
        source = gate_source(filter_, fix_texts, design_path, omit, aligned)
    except Exception as exc:
        _fail(exc, ", ".join(n or "type1-paper" for n in names), junit, summary, time.perf_counter() - started)
        raise
    run = gating.gate_models(names, _load, extra=extra, source=source, describe=lambda e: (_line(e), _code(e)))
    results, skipped, errors, used, comparison = list(run.results), list(run.skipped), list(run.errors), run.models, None
    try:
        run.check_any()
        if baseline is not None and results:
            protect(baseline)
            comparison = compare(results, load_baseline(baseline), tol, path=baseline,
                                 missing=[e.model for e in errors])
    except Exception as exc:
        _fail(exc, ", ".join([r.model for r in results] or skipped), junit, summary, time.perf_counter() - started)
        raise
    if junit:  # first, so that an unwritable path is an input error before any verdict is printed
        try:
            write_junit(results, junit, comparison=comparison, skipped=skipped, errors=errors)
        except ErrbudgetError as exc:
            _report_gate_error(", ".join([r.model for r in results] + [e.model for e in errors]), error_line(exc),
                               exc.exit_code, None, summary, time.perf_counter() - started)
            raise
    if results:
        text = (render_gate_json(results, comparison, skipped, used, errors=errors) if fmt == "json"
                else render_gate(results, comparison, skipped, errors=errors))
        emit(text, output)
    if summary:
        append_step_summary(step_summary(results, comparison, skipped, errors=errors), summary)
    if errors:   # the worst exit status of them (3 over 2), after every other model's result is written
        for i, e in enumerate(errors):
            if i != run.worst:
                click.echo(f"errbudget: {e.model}: {e.message} (exit {e.exit_code})", err=True)
        raise run.raised[run.worst]
    if not all(r.passed for r in results) or (comparison is not None and not comparison.passed):
        raise click.exceptions.Exit(1)


def _load(arg):
    """A gate's model, registered as an input and noted on stderr like every command's."""
    m = load_model(arg)
    note_model(m)
    return m


def _known(exc: BaseException) -> bool:
    """An errbudget error or a usage error (exit 2 as well), as opposed to an internal error."""
    return isinstance(exc, (ErrbudgetError, click.ClickException))


def _code(exc: BaseException) -> int:
    """The exit status of an error: an errbudget or usage error's own (2 or 3), 3 for anything else."""
    return exc.exit_code if _known(exc) else 3


def _line(exc: BaseException) -> str:
    """The one-line message of an error (an internal error says so)."""
    line = error_line(exc) if _known(exc) else f"internal error: {type(exc).__name__}: {exc}"
    return " ".join(line.split())


def _fail(exc: BaseException, model: str, junit, summary, seconds: float = 0.0) -> None:
    """A gate that cannot run at all (bad --require or --tolerance, a bad baseline, no requirements anywhere):
    CI must show the error, not "no results": the JUnit <error> case and the summary line, then exit 2/3."""
    _report_gate_error(model, _line(exc), _code(exc), junit, summary, seconds)


def _report_gate_error(model: str, message: str, code: int, junit, summary, seconds: float = 0.0) -> None:
    """The JUnit error case and summary line of a gate ending in exit 2 or 3; a failure to write them is a warning."""
    from ..render.junit import write_gate_error

    for problem in write_gate_error(model, message, code, junit=junit, summary=summary, seconds=seconds):
        click.echo(f"errbudget: {problem}", err=True)


@click.command()
@click.argument("old", metavar="OLD.json", shell_complete=complete_file)
@click.argument("new", metavar="NEW.json", shell_complete=complete_file)
@click.option("--tolerance", default="5%", show_default=True, metavar="PERCENT",
              help="Allowed growth of a total RMS, e.g. 5% or 0.05.")
@output_options()
def diff(old, new, tolerance, fmt, output):
    """Compare two budgets (``budget --format json``): per output, source and time
    the old and new RMS, the change and the ratio, and the model parameters that
    changed (from the provenance).

    Exit 0 when no total grows by more than the tolerance, 1 when one does (the
    row is named on stderr and marked in the table), 2 when the files are not
    errbudget budgets or not comparable (different outputs or times: the message
    says which).

    \b
    Example:
      errbudget budget models/type1-paper.toml --format json -o old.json
      errbudget budget my-change.toml --format json -o new.json
      errbudget diff old.json new.json --tolerance 5% --format md
    """
    from ..ci.diff import diff_budgets, load_document, parse_tolerance
    from ..render.diff import diff_json, diff_sheets, diff_verdict, render_diff

    tol = parse_tolerance(tolerance, field="--tolerance")
    for path in (old, new):
        protect(path)
    result = diff_budgets(load_document(old), load_document(new), tolerance=tol, old_name=old, new_name=new)
    step(f"compared {len(result.rows)} rows, {len(result.params)} changed parameters")
    emit_document(fmt, output, None, render=lambda f: render_diff(result, f), json_doc=lambda: diff_json(result),
                  sheets=lambda: diff_sheets(result))
    if not result.passed:
        click.echo(f"errbudget: diff: {diff_verdict(result)}", err=True)
        raise click.exceptions.Exit(1)
    note(f"diff: {diff_verdict(result)}")
