"""Numbers as written: the one reading of the number of a quantity, or a one-line refusal.

pint reads a quantity's text as a Python expression after deleting its commas,
so ``"0,01 deg/h"`` is 001 (= 1, or 0 in older readings), ``"1 000 m"`` is
1 × 0 m, ``"2..3 h"`` is 2 × .3 h, ``"10**400"`` an integer too large for a
float and ``"h**9**9**9"`` a computation that never ends. errbudget reads the
number itself (:func:`split_quantity`: one decimal number, then the unit, which
alone goes to pint) and refuses every other spelling with a line that says what
to write; :func:`read_number` reads a plain number (``--max-work``) the same
way. Every text is bounded (:data:`MAX_QUANTITY_CHARS`), and every check is a
regular expression without nested repetition on that bounded text, so a
refusal of a 10⁵-character input takes microseconds.
"""

from __future__ import annotations

import math
import re

from .errors import UnitError, excerpt

#: Longest text of one quantity or time errbudget reads, characters (``"0.01 deg/h"`` is 10).
MAX_QUANTITY_CHARS = 200
#: Longest text of a requirement or a fix (``"north,east 50 m every 1 h from 30 min"`` is 37).
MAX_TEXT_CHARS = 500
#: Largest |power| of a unit in a quantity (``h**0.5``, ``m**-2``; pint would raise ``h**9**9**9`` for ever).
MAX_UNIT_POWER = 99
#: The only number of a quantity: a decimal number with an optional exponent, at the start.
_NUMBER = re.compile(r"\s*(?P<number>[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)")
#: A number inside the unit text that is not part of a unit name (``g0``): allowed only as a power.
_UNIT_NUMBER = re.compile(r"(?<![\w.])(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
#: What may stand before a power: ``**``, ``^``, ``**(``, ``**-`` … (searched in a short window).
_POWER_BEFORE = re.compile(r"(?:\*\*|\^)\s*\(?\s*[-+]?\s*$")
#: A power right after a number (``2**3``) or a parenthesised number (``(9)**9``): a power of a number.
_POWER_AFTER = re.compile(r"\s*\)?\s*(?:\*\*|\^)")
_PAREN_NUMBER_POWER = re.compile(r"\(\s*[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?\s*\)\s*(?:\*\*|\^)")
#: NaN and infinity in the spellings pint and Python take (``nan``, ``NaN``, ``inf``, ``Infinity`` …).
_NONFINITE_WORD = re.compile(r"(?i)(?<![A-Za-z_0-9])(?:nan|inf|infinity)(?![A-Za-z_0-9])")
#: ``nm``/``NM`` as a unit word: pint's nanometre, a navigator's nautical mile (refused, :func:`split_quantity`).
_NM_WORD = re.compile(r"(?<![A-Za-z_0-9µμ])(?:nm|NM)(?![A-Za-z_0-9µμ])")
#: Digits grouped by commas, spaces or underscores (``1,000``, ``1 000``, ``1_000``) at the start.
_GROUPED = re.compile(r"\s*[-+]?\d{1,3}(?P<sep>[,_ \u00a0\u202f])\d{3}(?:(?P=sep)\d{3})*(?![\d,_])")
_DECIMAL_COMMA = re.compile(r"\s*[-+]?\d*,\d")
#: A character that is no part of a unit expression (pint's tokenizer drops ``#…``, ``;``, ``!``, ``@``, quotes).
_NOT_UNIT_CHAR = re.compile(r"[^\w\s*/^().+\-√°%·]")
#: Characters a unit may start with: a letter (µ, Å …), a parenthesis, a root, a degree or percent sign.
_UNIT_START = set("(√°%")


def _refuse(reason: str, text: str, field: str | None, hint: str = ""):
    """Raise the one-line :class:`UnitError` of a quantity text that is not read."""
    raise UnitError(f"{reason}, found {excerpt(text)}" + (f" ({hint})" if hint else ""), field=field)


def check_text(text: str, *, field: str | None = None, limit: int = MAX_QUANTITY_CHARS, what: str = "a quantity"):
    """Raise :class:`UnitError` if ``text`` is longer than ``limit`` characters (every parser is bounded by it)."""
    if len(text) > limit:
        raise UnitError(f"expected {what} of at most {limit} characters, found {excerpt(text)}", field=field)


def checked_float(number: str, text: str, field: str | None) -> float:
    """``float(number)`` of a decimal number text (``text``: the whole input, for the message), refused outside the
    float range: an overflow to infinity, or nonzero digits that underflow to 0 (``0.000…1`` with 400 zeros)."""
    value = float(number)
    if not math.isfinite(value):
        _refuse("expected a number within the float range (|x| below 1.8e308)", text, field)
    mantissa = number.lower().split("e")[0]
    if value == 0.0 and any(c in mantissa for c in "123456789"):
        _refuse("expected a number within the float range (0, or |x| above 5e-324)", text, field)
    return value


def split_quantity(text: str, *, field: str | None = None) -> tuple[float, str]:
    """``"0.01 deg/h"`` → ``(0.01, "deg/h")``: the one reading of a quantity's number.

    A quantity is one decimal number (sign, digits, point, exponent: ``0.01``,
    ``1e-3``, ``.5``, ``007``) and then its unit, in at most
    :data:`MAX_QUANTITY_CHARS` characters. The number is read by Python's
    ``float``, never by pint, so it means what it says; pint would read a decimal
    comma ``"0,01"`` as 001 (it deletes commas), ``"1 000 m"`` as 1 × 0 m,
    ``"2..3 h"`` as 2 × 0.3 h, ``"10**400"`` as an integer too big for a float.
    Refused, each with one line saying what to write instead:

    * a decimal comma or digits grouped by commas, spaces or underscores
      (``"0,01 deg/h"``, ``"1,000 m"``, ``"1 000 m"``, ``"1_000 arcmin"``);
    * a second number, or a number inside the unit other than a power of a unit
      (``"2..3 h"``, ``"1e-3=2"``, ``"1 m 2"``); a power of a number (``"10**400"``,
      ``"h**(9)**9"``) or a unit power beyond :data:`MAX_UNIT_POWER`;
    * a character that is no part of a unit expression (``"1 h @@"``, ``"1 h #c"``, ``"1 h;"``: pint's
      tokenizer drops them and read ``1 h``);
    * NaN and infinity in any spelling (``nan``, ``inf``, ``Infinity``, ``1e999``),
      a number that underflows to 0 (``1e-400``);
    * ``nm`` and ``NM``: pint's nanometre, but a navigator's nautical mile;
      write ``nmi`` for nautical miles (``nanometer`` for nanometres);
    * a text without a leading number (``"deg/h"``), or longer than the bound.

    Leading zeros are read as written: ``"01"`` and ``"001"`` are 1.

    Returns
    -------
    magnitude : float
    unit : str
        The unit text, stripped (``""`` for a plain number).

    Raises
    ------
    UnitError
        One line naming ``field``, quoting at most about 80 characters of ``text``.

    Examples
    --------
    >>> split_quantity("0.01 deg/h")
    (0.01, 'deg/h')
    >>> split_quantity("01")
    (1.0, '')
    >>> split_quantity("0,01 deg/h")
    Traceback (most recent call last):
    ...
    errbudget.errors.UnitError: expected a decimal point, found '0,01 deg/h' (write '0.01 deg/h')
    """
    check_text(text, field=field)
    m = _NUMBER.match(text)
    if m is None:
        stripped = text.strip()
        if _NONFINITE_WORD.match(stripped.lstrip("+-")):
            _refuse("expected a finite value", text, field)
        if stripped.startswith("−"):
            _refuse("expected a number and then a unit", text, field, "write '-' (ASCII hyphen-minus) for minus")
        _refuse("expected a number and then a unit (e.g. '0.01 deg/h')", text, field)
    number = m["number"]
    unit = text[m.end():]
    head = unit[:1]
    grouped = _GROUPED.match(text)
    if head in (",", " ", "\u00a0", "\u202f", "_") and grouped and grouped.end() > m.end():
        joined = re.sub(r"[,_ \u00a0\u202f]", "", text[: grouped.end()]).strip()
        rest = text[grouped.end():]
        hint = f"write '{joined}{rest}' without separators"
        if grouped["sep"] == "," and text[m.end() + 4: m.end() + 5] != ",":
            hint += f", or '{number.strip()}.{text[m.end() + 1: grouped.end()]}{rest}' if the comma is a decimal comma"
        _refuse("expected a number without digit separators", text, field, hint)
    if head == "," and _DECIMAL_COMMA.match(text):
        _refuse("expected a decimal point", text, field, f"write '{text.strip().replace(',', '.', 1)}'")
    if "," in unit:
        _refuse("expected a number and then a unit, without commas", text, field,
                "a comma is neither a decimal point nor a thousands separator here")
    unit = unit.strip()
    if head == "." or (unit[:1] == "." and ".." in text):
        _refuse("expected a number and then a unit", text, field,
                "'..' is no number: a range such as '0..24 h' is not a time")
    if unit[:1].isdigit() or unit[:1] == ".":
        _refuse("expected one number and then a unit", text, field, "a second number follows the first")
    if unit[:1] == "_" and unit[1:2].isdigit():
        _refuse("expected a number without digit separators", text, field,
                f"write '{number}{unit.lstrip('_')}'")
    if unit.startswith(("**", "^")):
        _refuse("expected a number in decimal or e-notation", text, field,
                "a power of a number is not read: write e.g. '1e-3' for 10**-3")
    if unit and not (unit[0].isalpha() or unit[0] in _UNIT_START):
        _refuse("expected a number and then a unit (e.g. '0.01 deg/h')", text, field)
    value = checked_float(number, text, field)
    if unit:
        _check_unit_text(unit, text, field)
    return value, unit


def _check_unit_text(unit: str, text: str, field: str | None) -> None:
    """Refuse NaN/inf words, ``nm``, numbers other than unit powers and powers of numbers in a unit text."""
    bad = _NOT_UNIT_CHAR.search(unit)
    if bad:
        _refuse("expected a unit of names, powers, '*', '/' and parentheses", text, field,
                f"{bad.group()!r} is no part of a unit")
    if _NONFINITE_WORD.search(unit):
        _refuse("expected a finite number and a unit", text, field)
    if _NM_WORD.search(unit):
        _refuse("expected a unit pint and a navigator read alike", text, field,
                "'nm' is pint's nanometre: write 'nmi' for nautical miles, 'nanometer' for nanometres")
    if _PAREN_NUMBER_POWER.search(unit):
        _refuse("expected powers of units only", text, field, "a power of a number is not read")
    for n in _UNIT_NUMBER.finditer(unit):
        if not _POWER_BEFORE.search(unit[max(0, n.start() - 8): n.start()]):
            _refuse("expected one number and then a unit", text, field, "a number inside the unit")
        if _POWER_AFTER.match(unit, n.end()) and not unit[n.end():].lstrip().startswith(")"):
            _refuse("expected powers of units only", text, field, "a power of a number is not read")
        power = float(n.group())
        if not power <= MAX_UNIT_POWER:
            _refuse(f"expected unit powers up to {MAX_UNIT_POWER}", text, field)


def read_number(value, *, field: str | None = None) -> float:
    """A plain number as written (a string: :func:`split_quantity` without a unit; an int or float) → float.

    Raises
    ------
    UnitError
        For a unit, a bad spelling (:func:`split_quantity`), NaN, infinity or a number outside the float range.

    Examples
    --------
    >>> read_number("3e10"), read_number(7)
    (30000000000.0, 7.0)
    """
    if isinstance(value, bool):
        raise UnitError(f"expected a number, found {value!r}", field=field)
    if isinstance(value, int):
        try:
            return float(value)
        except OverflowError:
            raise UnitError(f"expected a number within the float range (|x| below 1.8e308), found "
                            f"{excerpt(value)}", field=field) from None
    if isinstance(value, float):
        if not math.isfinite(value):
            raise UnitError(f"expected a finite value, found {value!r}", field=field)
        return value
    if not isinstance(value, str):
        raise UnitError(f"expected a number, found {excerpt(value)}", field=field)
    number, unit = split_quantity(value, field=field)
    if unit:
        _refuse("expected a plain number", value, field)
    return number
