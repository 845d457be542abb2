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

import reprlib

#: Characters of an input that a message quotes; longer input is cut, with an ellipsis.
QUOTE_CHARS = 80
#: Characters of a field name a message shows (a 100 000-character key is cut).
FIELD_CHARS = 120
#: Characters of one message line (a safety net: messages quote input through :func:`excerpt`).
LINE_CHARS = 2000

_REPR = reprlib.Repr()
_REPR.maxstring = QUOTE_CHARS
_REPR.maxother = QUOTE_CHARS
_REPR.maxlong = 40
_REPR.maxlevel = 2
_REPR.maxlist = _REPR.maxtuple = _REPR.maxdict = _REPR.maxset = 4


def excerpt(value, limit: int = QUOTE_CHARS) -> str:
    """``repr(value)`` for a message, at most about ``limit`` characters (the middle cut out, ``...``).

    Integers too long to print (Python refuses more than 4300 digits) are described by their size.

    Examples
    --------
    >>> excerpt("0.01 deg/h")
    "'0.01 deg/h'"
    >>> excerpt("x" * 100_000)  # doctest: +ELLIPSIS
    "'xxx...xxx'...'xxx...xxx' (100000 characters)"
    >>> excerpt(2 ** 1024)
    '179769313486... (309 digits)'
    >>> excerpt(2 ** 100_000)
    'an integer of about 30103 digits'
    """
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 128:
        digits = int((value.bit_length() - 1) * 0.30102999566398120) + 1
        if digits > 4000:                            # str() refuses more than 4300 digits
            return f"an integer of about {digits} digits"
        text = str(value)
        return f"{text[:12]}... ({len(text.lstrip('-'))} digits)"
    if isinstance(value, str):
        if len(value) <= limit:
            return repr(value)
        head = limit * 3 // 4
        return repr(value[:head]) + "..." + repr(value[-(limit - head):]) + f" ({len(value)} characters)"
    return _REPR.repr(value)


def _cut(text: str, limit: int) -> str:
    """``text`` cut to ``limit`` characters, its middle replaced by ``...``."""
    if len(text) <= limit:
        return text
    return text[: limit * 3 // 4] + "..." + text[-(limit // 4):]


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
        parts = [_cut(str(self.source), LINE_CHARS // 4)] if self.source else []
        parts += [_cut(" ".join(str(self.field).split()), FIELD_CHARS)] if self.field else []
        text = _cut(" ".join(str(self.message).split()), LINE_CHARS)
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


class LinearRangeError(NumericalError):
    """Predictions outside the small-angle range of the linear model, refused (exit 3), with the findings.

    The library gives the findings, not their text: the command line writes them
    (:func:`errbudget.render.validity.linear_range_text`); ``str()`` of the error is a short summary.

    Parameters
    ----------
    what : str
        Who refuses, e.g. ``"gate: model 'ship'"``.
    excursions : tuple
        The findings (:class:`errbudget.engine.validity.Excursion`: row, output, times, value, bound).
    consequence : str
        What the refusal means, e.g. ``"a gate never passes on it"``.
    """

    def __init__(self, what: str, excursions, *, consequence: str = ""):
        self.what, self.excursions, self.consequence = what, tuple(excursions), consequence
        self.message = (f"{what}: {len(self.excursions)} predicted values outside the small-angle range of the "
                        f"linear model" + (f" ({consequence})" if consequence else ""))
        super().__init__(self.message)
