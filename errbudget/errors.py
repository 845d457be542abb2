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


class NumericalError(ErrbudgetError):
    """A numerical failure: the result would be wrong, so none is given."""

    exit_code = 3
