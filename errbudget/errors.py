"""Exception classes of errbudget.

Every error the library raises on purpose derives from :class:`ErrbudgetError`;
the command line catches that base class and maps it to an exit status:

* :class:`InputError` (and its subclasses) — bad model file, bad option, bad
  requirement: exit status 2.
* :class:`NumericalError` — a covariance that lost symmetry or positive
  semi-definiteness, a discretisation that failed: exit status 3.

Input errors subclass :class:`ValueError` so that library users can catch them
the usual way.
"""

from __future__ import annotations


class ErrbudgetError(Exception):
    """Base class of all deliberate errbudget errors."""

    exit_code = 1


class InputError(ErrbudgetError, ValueError):
    """Bad input: a model file, a CLI option or a library argument.

    Parameters
    ----------
    message : str
        What was expected and what was found.
    source : str, optional
        The file (or other origin) the input came from.
    field : str, optional
        The dotted key of the offending field, e.g. ``"pendulum.unbalance"``.
    """

    exit_code = 2

    def __init__(self, message: str, *, source: str | None = None, field: str | None = None):
        self.message = message
        self.source = source
        self.field = field
        super().__init__(self.one_line())

    def one_line(self) -> str:
        """The message as one line: ``file: field: message``."""
        parts = [p for p in (self.source, self.field) if p]
        text = " ".join(str(self.message).split())
        return ": ".join([*parts, text])

    def with_source(self, source: str) -> "InputError":
        """A copy of this error attributed to ``source`` (a file name)."""
        err = type(self).__new__(type(self))
        InputError.__init__(err, self.message, source=source, field=self.field)
        return err


class UnitError(InputError):
    """A quantity with a missing, unknown or dimensionally wrong unit."""


class ModelError(InputError):
    """A model that is structurally wrong: missing key, unknown kind, unstable loop."""


class RequirementError(InputError):
    """A requirement string that cannot be parsed or does not fit the model."""


class ModelErrors(ModelError):
    """Several independent mistakes of one model file, each an :class:`InputError` of its own.

    Its message, field and :meth:`one_line` are the first error's, followed by how many more
    there are; :meth:`lines` gives every error's own line (``errbudget validate`` prints them all).
    """

    def __init__(self, errors, *, source: str | None = None):
        self.errors = tuple(e.with_source(source) if source else e for e in errors)
        first = self.errors[0]
        super().__init__(first.message, source=first.source, field=first.field)

    def one_line(self) -> str:
        """The first error's line and how many more there are."""
        more = len(getattr(self, "errors", ())) - 1
        line = super().one_line()
        return f"{line} (and {more} more: errbudget validate lists them)" if more > 0 else line

    def lines(self) -> tuple[str, ...]:
        """Every error's own line."""
        return tuple(e.one_line() for e in self.errors)

    def with_source(self, source: str) -> "ModelErrors":
        """A copy with every error attributed to ``source``."""
        return ModelErrors(self.errors, source=source)


def error_lines(exc: BaseException) -> tuple[str, ...]:
    """The lines of an error: one per independent mistake (:class:`ModelErrors`), else its one line."""
    if isinstance(exc, ModelErrors):
        return exc.lines()
    return (exc.one_line() if isinstance(exc, InputError) else " ".join(str(exc).split()),)


class NumericalError(ErrbudgetError):
    """A numerical failure: the result would be wrong, so none is given."""

    exit_code = 3
