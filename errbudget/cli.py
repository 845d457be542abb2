"""The ``errbudget`` command line: parse, make one library call, render.

No physics here. Exit status: 0 success, 1 a requirement or consistency check
failed, 2 usage or input error, 3 numerical failure (or an internal error, with
its traceback on stderr — never 1, so it cannot look like a failed gate),
130 interrupted. Data go to stdout or ``-o FILE`` (written atomically);
messages go to stderr.
"""

from __future__ import annotations

import sys

import click

FORMATS = click.Choice(["md", "csv", "json"])
MODEL_ARG = click.argument("model", required=False, metavar="[MODEL]")


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("errbudget")
    except PackageNotFoundError:  # pragma: no cover - running from a source tree
        from . import __version__

        return __version__


def parse_times(values, *, option: str = "--at") -> list[float] | None:
    """Times with units (``600s``, ``"1 h"``) → sorted unique seconds, or None if none given."""
    if not values:
        return None
    from . import units
    from .errors import InputError

    out = []
    for v in values:
        for part in str(v).split(","):
            if part.strip():
                try:
                    out.append(units.parse(part.strip(), "s", field=option)[0])
                except InputError as exc:
                    raise click.BadParameter(exc.message, param_hint=option) from None
    return sorted(set(out))


def load_model(model: str | None):
    """The model named on the command line (a path, a shipped name, or the default)."""
    from .modelfile import resolve

    return resolve(model)


def emit(text: str, output: str | None) -> None:
    """Write command output to ``-o FILE`` (atomically) or stdout."""
    from .outputfile import write_text

    write_text(output, text)


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(version=_version(), prog_name="errbudget")
def cli():
    """Stochastic error budgets for Schuler-tuned physical-pendulum inertial
    navigation systems (K. J. Åström, 1960).

    \b
    Run the budget of the built-in model (the report's type-1 system):
      errbudget budget
    Check a model file:
      errbudget validate models/type2-paper.toml
    """


@cli.command()
@MODEL_ARG
@click.option("--at", "at", multiple=True, metavar="TIME",
              help="Output time with unit, e.g. 600s or '1 h'; repeat or comma-separate. "
                   "Default 10 min, 30 min, 1 h, 2 h, 4 h.")
@click.option("--format", "fmt", type=FORMATS, default="md", show_default=True, help="Output format.")
@click.option("-o", "--output", metavar="FILE", default=None, help="Write to FILE instead of stdout ('-' = stdout).")
@click.option("--aligned", is_flag=True, default=False,
              help="Start from the alignment covariance (needs an [alignment] section); "
                   "lists the initial misalignment as its own source.")
def budget(model, at, fmt, output, aligned):
    """Each error source's contribution to the navigation error, and the total.

    MODEL is a model file or the name of a shipped model (default: type1-paper).

    \b
    Example:
      errbudget budget models/type1-paper.toml --at 1h --at 4h --format csv -o budget.csv
    """
    from .budget import DEFAULT_TIMES, run_budget
    from .report import render_budget

    times = parse_times(at) or list(DEFAULT_TIMES)
    m = load_model(model)
    initial = None
    if aligned:
        from .alignment import budget_initial_condition

        m, initial = budget_initial_condition(m)
    result = run_budget(m, times, initial_condition=initial)
    emit(render_budget(result, fmt), output)


@cli.command()
@click.argument("model")
def validate(model):
    """Check a model file and say what is wrong (exit 2) or that it is valid (exit 0).

    \b
    Example:
      errbudget validate models/type1-paper.toml
    """
    m = load_model(model)
    click.echo(f"{model}: valid {m.mechanisation} model {m.name!r} with {len(m.sources)} sources", err=True)


def main(argv=None) -> int:
    """Console entry point; returns (and exits with) the exit status."""
    from .errors import ErrbudgetError

    try:
        cli.main(args=argv, prog_name="errbudget", standalone_mode=False)
        code = 0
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
    except ErrbudgetError as exc:
        msg = exc.one_line() if hasattr(exc, "one_line") else " ".join(str(exc).split())
        click.echo(f"errbudget: {msg}", err=True)
        code = exc.exit_code
    except BrokenPipeError:  # pragma: no cover - e.g. piped into head
        code = 0
    except Exception:  # an internal error must not look like a failed requirement (exit 1)
        import traceback

        traceback.print_exc()
        click.echo("errbudget: internal error (please report it)", err=True)
        code = 3
    sys.exit(code)
