"""Small table writers: Markdown pipe tables and CSV, without pandas.

A table is a list of ``(header, values)`` columns. :func:`markdown_table`
lays it out as ``DataFrame.to_markdown`` (tabulate's ``pipe`` format) did,
byte for byte: a column whose every value reads as a number is formatted with
its ``floatfmt`` and aligned on the decimal point, any other column is left
aligned, every column at least two characters wider than its header. Tables
with non-ASCII, control or multi-line text are handed to tabulate itself (the
same layout, wide characters measured by their display width).
:func:`csv_text` writes what ``DataFrame.to_csv(index=False)`` wrote: one
header row, ``repr`` (full precision) of every float, an empty cell for NaN
or None.
"""

from __future__ import annotations

import contextvars
import csv
import io
import math
import numbers
import re
from typing import Sequence

import numpy as np

Column = tuple[str, Sequence]

# tabulate's reading of a number with thousands separators ("1,000.5"), kept so that the layout is the same
_THOUSANDS = re.compile(r"^(([+-]?[0-9]{1,3})(?:,([0-9]{3}))*)?(?(1)\.[0-9]*|\.[0-9]+)?$")
_PLAIN = re.compile(r"^[\x20-\x7e]*$")  # printable ASCII: one character, one column
_RANK = {type(None): 0, bool: 1, int: 2, float: 3, str: 5}
#: A character that no number int() or float() reads, nor tabulate's thousands form, can hold (an ASCII
#: text: other tables go to tabulate itself): digits, signs, point, comma, underscore, spaces, and the
#: letters of e, inf, infinity and nan are all that can.
_NOT_A_NUMBER = re.compile(r"[^\s0-9eEiInNfFtTyYaA+\-._,]")
#: A plain decimal number as ``format`` writes one (the fast path of :func:`_after_point`).
_DECIMAL = re.compile(r"^[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?$")


def _converts(conv, value) -> bool:
    try:
        conv(value)
        return True
    except (ValueError, TypeError):
        return False


def _is_number(value) -> bool:
    if type(value) in (float, int):
        return True
    if not _converts(float, value):
        return False
    if not isinstance(value, str):
        return True
    x = float(value)
    return not (math.isinf(x) or math.isnan(x)) or value.lower() in ("inf", "-inf", "nan")


def _is_int(value) -> bool:
    return (type(value) is int
            or ((hasattr(value, "is_integer") or hasattr(value, "__array__"))
                and str(type(value)).startswith("<class 'numpy.int"))
            or (isinstance(value, str) and _converts(int, value)))


def _value_type(value):
    """The least generic type a cell reads as: None (missing), bool, int, float or str."""
    kind = type(value)
    if kind is float or kind is int or kind is bool:   # the common cells, without string parsing
        return kind
    if value is None or (isinstance(value, str) and not value):
        return type(None)
    if type(value) is bool or (isinstance(value, str) and value in ("True", "False")):
        return bool
    if isinstance(value, str) and _NOT_A_NUMBER.search(value):   # "10 min": no parsing needed to tell
        return str
    thousands = isinstance(value, str) and bool(_THOUSANDS.match(value))
    if _is_int(value) or (thousands and "." not in value):
        return int
    if _is_number(value) or thousands:
        return float
    return str


def _column_type(values):
    """The most generic of the cells' types, starting from bool (as tabulate does)."""
    rank = max([1] + [_RANK.get(_value_type(v), 5) for v in values])
    return {1: bool, 2: int, 3: float, 5: str}[rank]


def _format(value, kind, floatfmt: str, missingval: str) -> str:
    if value is None:
        return missingval
    if isinstance(value, str) and not value:
        return ""
    if kind is int:
        return format(value, "") if not isinstance(value, str) else value
    if kind is float:
        try:
            return format(float(value.replace(",", "") if isinstance(value, str) else value), floatfmt)
        except (ValueError, TypeError):
            return f"{value}"
    return f"{value}"


def _after_point(text: str) -> int:
    """Characters after the decimal point (or the exponent's ``e``), -1 for none."""
    if _DECIMAL.match(text):                    # (what the slow path below decides for such a text)
        if "." not in text and "e" not in text and "E" not in text:
            return -1                           # an integer
        pos = text.rfind(".")
        pos = text.lower().rfind("e") if pos < 0 else pos
        return len(text) - pos - 1
    if not (_is_number(text) or _THOUSANDS.match(text)) or _is_int(text):
        return -1
    pos = text.rfind(".")
    pos = text.lower().rfind("e") if pos < 0 else pos
    return len(text) - pos - 1 if pos >= 0 else -1


def _formatted_points(cells: list[str]) -> list[int]:
    """Characters after the decimal point (or the exponent's ``e``), -1 for none, of each ``format(x, fmt)``
    of a float x (also inf and nan): :func:`_after_point` without parsing, in one loop (a long grid has tens
    of thousands of cells)."""
    points = []
    for text in cells:
        pos = text.rfind(".")
        if pos < 0:
            pos = max(text.rfind("e"), text.rfind("E"))
        points.append(len(text) - pos - 1 if pos >= 0 else -1)
    return points


def _decimal_float_block(columns: Sequence[Column], fmts: Sequence[str]) -> list[tuple[str, ...]]:
    """The cells of a table's float columns aligned on the decimal point, each column's tuple, all laid out
    at once: each row formatted in one comprehension, the decimal points and widths found with numpy, so
    that a column costs no calls of its own (the times of a long grid are thousands of columns)."""
    n_cols = len(columns)
    if len(set(fmts)) == 1:   # every cell in one flat list, row by row (a long grid has tens of thousands)
        fmt = fmts[0]
        texts = [format(v, fmt) for row in zip(*[values for _, values in columns]) for v in row]
    else:
        texts = [format(v, f) for row in zip(*[values for _, values in columns]) for v, f in zip(row, fmts)]
    points = np.array(_formatted_points(texts)).reshape(-1, n_cols)            # (R, C)
    lengths = np.fromiter(map(len, texts), dtype=int, count=len(texts)).reshape(-1, n_cols)
    most = points.max(axis=0)
    padded = lengths + (most - points)
    width = np.maximum(padded.max(axis=0), [len(h) + 2 for h, _ in columns])
    lead, trail = (width - padded).ravel().tolist(), (most - points).ravel().tolist()
    laid = [" " * a + t + " " * b for t, a, b in zip(texts, lead, trail)]
    return [tuple(laid[c::n_cols]) for c in range(n_cols)]


def _align(cells: list[str], align: str, width: int, *, formatted: bool = False) -> list[str]:
    if align == "decimal":
        points = _formatted_points(cells) if formatted else [_after_point(c) for c in cells]
        most = max(points)
        cells = [c + (most - p) * " " for c, p in zip(cells, points)]
    elif align:
        cells = [c.strip() for c in cells]
    width = max([width] + [len(c) for c in cells])
    if align in ("decimal", "right"):
        return [c.rjust(width) for c in cells]
    if align == "center":
        return [f"{c:^{width}s}" for c in cells]
    return [c.ljust(width) for c in cells] if align else cells


def _near_overflow(columns: Sequence[Column]) -> bool:
    """Whether a column holds a finite float within a rounding of the largest double: printed with few
    digits it reads back as inf (``1.798e+308``), which tabulate then treats as text."""
    return any(type(v) is float and 1e308 <= abs(v) < math.inf for _, values in columns for v in values)


def _all_floats(values: list) -> bool:
    return bool(values) and all(type(v) is float for v in values)


def _plain(columns: Sequence[Column], floats: Sequence[bool] | None = None) -> bool:
    """Whether every header and text cell is plain ASCII (``floats[i]``: column i is all floats, no text)."""
    floats = floats or [False] * len(columns)
    return all(_PLAIN.match(str(h)) for h, _ in columns) and all(
        v is None or not isinstance(v, str) or _PLAIN.match(v)
        for (_, values), only_floats in zip(columns, floats) if not only_floats for v in values)


def markdown_table(columns: Sequence[Column], *, floatfmt: str | Sequence[str] = "g",
                   colalign: Sequence[str] | None = None, missingval: str = "") -> str:
    """A Markdown pipe table, laid out as ``DataFrame.to_markdown(index=False, ...)``.

    Parameters
    ----------
    columns : sequence of (str, sequence)
        Header and values of each column, all of the same length.
    floatfmt : str or sequence of str
        Format of the numbers, one for all columns or one per column.
    colalign : sequence of str, optional
        ``"left"``, ``"right"``, ``"center"`` or ``"decimal"`` per column,
        instead of decimal for number columns and left for text.
    missingval : str
        Shown for None.

    Returns
    -------
    str
        The table, without a final newline.

    Examples
    --------
    >>> print(markdown_table([("source", ["a", "bb"]), ("rms [m]", [1.5, 12.25])], floatfmt=".4g"))
    | source   |   rms [m] |
    |:---------|----------:|
    | a        |      1.5  |
    | bb       |     12.25 |
    """
    columns = [(str(h), list(v)) for h, v in columns]
    floatfmts = [floatfmt] * len(columns) if isinstance(floatfmt, str) else list(floatfmt)
    floats = [_all_floats(v) for _, v in columns]     # the common column, looked at once
    if not _plain(columns, floats) or len(floatfmts) != len(columns) or _near_overflow(columns):
        from tabulate import tabulate  # wide characters, control codes: tabulate's own measure

        rows = list(zip(*[v for _, v in columns]))
        return tabulate(rows, headers=[h for h, _ in columns], tablefmt="pipe", floatfmt=floatfmt,
                        colalign=colalign, missingval=missingval, showindex=False)
    kinds = [float if f else _column_type(v) for (_, v), f in zip(columns, floats)]
    aligns = ["decimal" if k in (int, float) else "left" for k in kinds]
    for i, a in enumerate(colalign or ()):
        if i < len(aligns) and a != "global":
            aligns[i] = a
    block = [i for i, (f, a) in enumerate(zip(floats, aligns)) if f and a == "decimal"]
    batched = dict(zip(block, _decimal_float_block([columns[i] for i in block], [floatfmts[i] for i in block]))) \
        if block else {}
    cells, headers, widths = [], [], []
    for i, ((header, values), kind, fmt, align, only_floats) in enumerate(zip(columns, kinds, floatfmts, aligns,
                                                                               floats)):
        if i in batched:                           # the common case: float columns, laid out together
            col = list(batched[i])
        elif only_floats:
            col = _align([format(v, fmt) for v in values], align, len(header) + 2, formatted=True)
        else:
            col = _align([_format(v, kind, fmt, missingval) for v in values], align, len(header) + 2)
        width = len(col[0]) if col and align in ("decimal", "right") else max([len(header) + 2] + [len(c) for c in col])
        header = header.ljust(width) if align == "left" else (
            f"{header:^{width}s}" if align == "center" else header.rjust(width) if align else header)
        cells.append(col)
        headers.append(header)
        widths.append(width)

    def segment(align, w):
        w += 2
        if align in ("right", "decimal"):
            return "-" * (w - 1) + ":"
        if align == "center":
            return ":" + "-" * (w - 2) + ":"
        return ":" + "-" * (w - 1) if align == "left" else "-" * w

    lines = ["|" + "|".join(f" {h} " for h in headers) + "|",
             "|" + "|".join(segment(a, w) for a, w in zip(aligns, widths)) + "|"]
    lines += ["|" + "|".join(f" {c} " for c in row) + "|" for row in zip(*cells)]
    return "\n".join(line.rstrip() for line in lines)


def _missing(value) -> bool:
    return value is None or (isinstance(value, float) and math.isnan(value))


def _csv_column(values) -> list[str]:
    """The cells of one column as ``DataFrame.to_csv`` wrote its dtype: bool, int, float (repr) or object.

    A numpy array of numbers, or a list of floats (a budget's columns), takes a fast path with the
    same cells: ``repr`` of each Python float, NaN empty (a day every second is 1.5 million rows).
    """
    if isinstance(values, np.ndarray) and values.ndim == 1 and values.dtype.kind in "fiub":
        cells = list(map(repr if values.dtype.kind == "f" else str, values.tolist()))
        if values.dtype.kind == "f":
            for i in np.flatnonzero(np.isnan(values)).tolist():
                cells[i] = ""
        return cells
    values = list(values)
    types = set(map(type, values))
    if types <= {float}:
        return ["" if v != v else repr(v) for v in values]
    if types <= {str}:
        return values
    present = [v for v in values if not _missing(v)]
    if present and len(present) == len(values) and all(type(v) is bool for v in values):
        return [str(v) for v in values]
    if present and all(isinstance(v, numbers.Real) and not isinstance(v, bool) for v in present):
        if len(present) == len(values) and all(isinstance(v, numbers.Integral) for v in values):
            return [str(int(v)) for v in values]
        return ["" if _missing(v) else repr(float(v)) for v in values]
    return ["" if _missing(v) else str(v) for v in values]


#: CSV dialects of ``--csv-dialect``: name -> (field separator, decimal mark). ``excel`` is the
#: default (comma, point); ``excel-de`` is what a spreadsheet in a German (or French, …) locale
#: reads as numbers: semicolon-separated, decimal comma.
CSV_DIALECTS = {"excel": (",", "."), "excel-de": (";", ",")}

_CSV_DIALECT: contextvars.ContextVar[str] = contextvars.ContextVar("errbudget_csv_dialect", default="excel")


def set_csv_dialect(name: str) -> contextvars.Token:
    """Make :func:`csv_text` write the dialect ``name`` (a key of :data:`CSV_DIALECTS`) from now on;
    returns the token that :func:`reset_csv_dialect` takes to undo it.

    Raises
    ------
    ValueError
        For an unknown dialect.
    """
    if name not in CSV_DIALECTS:
        raise ValueError(f"set_csv_dialect: expected one of {', '.join(CSV_DIALECTS)}, found {name!r}")
    return _CSV_DIALECT.set(name)


def csv_dialect() -> tuple[str, str]:
    """The field separator and decimal mark :func:`csv_text` writes now (:func:`set_csv_dialect`)."""
    return CSV_DIALECTS[_CSV_DIALECT.get()]


def reset_csv_dialect(token: contextvars.Token) -> None:
    """Undo :func:`set_csv_dialect`."""
    _CSV_DIALECT.reset(token)


def _is_float_column(values) -> bool:
    if isinstance(values, np.ndarray):
        return values.dtype.kind == "f"
    present = [v for v in values if not _missing(v)]
    return bool(present) and all(isinstance(v, numbers.Real) and not isinstance(v, (bool, numbers.Integral))
                                 for v in present)


def csv_text(columns: Sequence[Column]) -> str:
    """CSV as ``DataFrame.to_csv(index=False, lineterminator="\\n")`` wrote it, in the dialect of
    :func:`set_csv_dialect` (default ``excel``; ``excel-de``: ``;`` between fields and a decimal comma in
    every number, the same digits otherwise).

    Examples
    --------
    >>> print(csv_text([("time [s]", [600.0, 3600.0]), ("rms [rad]", [1 / 3, float("nan")])]), end="")
    time [s],rms [rad]
    600.0,0.3333333333333333
    3600.0,
    """
    separator, decimal = csv_dialect()
    cells = []
    for _, values in columns:
        column = _csv_column(values)
        if decimal != "." and _is_float_column(values):
            column = [c.replace(".", decimal) for c in column]
        cells.append(column)
    out = io.StringIO()
    writer = csv.writer(out, delimiter=separator, lineterminator="\n", quoting=csv.QUOTE_MINIMAL)
    writer.writerow([h for h, _ in columns])
    writer.writerows(zip(*cells))
    return out.getvalue()


def columns_of(rows: Sequence[dict]) -> list[Column]:
    """Records (dicts with the same keys, in order) as columns."""
    if not rows:
        return []
    return [(k, [r[k] for r in rows]) for k in rows[0]]
