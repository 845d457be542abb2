"""Excel workbooks (``--format xlsx``): numbers stored as numbers, whatever the spreadsheet's locale.

A CSV opened with a German locale turns ``6.155685445200834e-05`` into text;
an xlsx cell holds an IEEE double. One sheet per output or table (the same
columns as the CSV, the unit in each header), and a ``provenance`` sheet
(:mod:`errbudget.provenance`: version, model file, its SHA-256 and every
resolved parameter with its SI unit). openpyxl is imported inside
:func:`xlsx_bytes`, so commands that do not write a workbook do not pay for it.

Every number is written with all 17 significant digits (``repr``; openpyxl
writes ``%.16g``, which can change the last bit): openpyxl makes the frame of
the workbook and the data rows are streamed into it (:func:`_rezip`), so that a
sheet of a million cells costs about what its CSV costs. The bytes are
deterministic: the workbook's creation and modification times are fixed and the
zip entries carry a fixed date, so the same result gives the same file.
"""

from __future__ import annotations

import datetime
import io
import math
import numbers
import re
import zipfile
from typing import Mapping, Sequence
from xml.sax.saxutils import escape

from .writers import Column

#: Name of the provenance sheet.
PROVENANCE_SHEET = "provenance"
#: Longest sheet name Excel accepts.
MAX_SHEET_NAME = 31
#: Date written into the workbook's properties and zip entries (the zip format's earliest).
FIXED_DATE = (1980, 1, 1, 0, 0, 0)

_BAD_SHEET_CHARS = re.compile(r"[\[\]:*?/\\]")


def sheet_name(name: str, taken: set[str]) -> str:
    """A valid, unique Excel sheet name for ``name`` (at most 31 characters, no ``[]:*?/\\``).

    Examples
    --------
    >>> sheet_name("nav_error [rad]", set())
    'nav_error (rad)'
    """
    text = _BAD_SHEET_CHARS.sub(lambda m: {"[": "(", "]": ")"}.get(m.group(), "_"), str(name)).strip("'") or "sheet"
    text = text[:MAX_SHEET_NAME]
    candidate, k = text, 2
    while candidate.lower() in {t.lower() for t in taken}:
        suffix = f" ({k})"
        candidate = text[:MAX_SHEET_NAME - len(suffix)] + suffix
        k += 1
    taken.add(candidate)
    return candidate


def cell(value):
    """A value as stored in a cell: finite numbers as numbers, NaN/inf/None as an empty cell, text as text."""
    if value is None or isinstance(value, bool):
        return value
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, numbers.Real):
        x = float(value)
        return x if math.isfinite(x) else None
    return str(value)


def _empty(value) -> bool:
    return value is None or (isinstance(value, float) and math.isnan(value))


def split_by(columns: Sequence[Column], key: str = "output", *, drop_empty: bool = False) -> dict[str, list[Column]]:
    """Long-format columns as one table per value of column ``key`` (that column dropped), in order of appearance.

    With ``drop_empty``, a column with no value in a table (every cell None or NaN, such as the
    ``position [m]`` of an ``azimuth`` output) is left out of that table.
    """
    columns = [(h, list(v)) for h, v in columns]
    index = [h for h, _ in columns].index(key)
    groups: dict[str, list[int]] = {}
    for i, value in enumerate(columns[index][1]):
        groups.setdefault(str(value), []).append(i)
    tables = {g: [(h, [v[i] for i in rows]) for j, (h, v) in enumerate(columns) if j != index]
              for g, rows in groups.items()}
    if drop_empty:
        tables = {g: [(h, v) for h, v in table if not all(_empty(x) for x in v)] for g, table in tables.items()}
    return tables


def frame_columns(frame) -> list[Column]:
    """A :class:`pandas.DataFrame` as columns (plain Python values)."""
    return [(str(c), frame[c].tolist()) for c in frame.columns]


def provenance_rows(provenance: Mapping | None) -> list[Column]:
    """The provenance as three columns ``key``, ``value``, ``unit``: one row per scalar, dotted keys."""
    keys, values, unit_col = [], [], []
    if provenance:
        resolved = provenance.get("resolved_model") or {}
        si_units = resolved.get("units", {}) if isinstance(resolved, dict) else {}
        for k in ("errbudget_version", "model_path", "model_sha256"):
            keys.append(k)
            values.append(provenance.get(k))
            unit_col.append("")

        def walk(prefix: str, node, unit: str = "") -> None:
            if isinstance(node, dict):
                for k, v in node.items():
                    if k == "units" and prefix == "resolved_model" or k.endswith("_unit"):
                        continue
                    own = node.get(f"{k}_unit", si_units.get(f"{prefix.removeprefix('resolved_model.')}.{k}", ""))
                    walk(f"{prefix}.{k}", v, own)
            elif isinstance(node, list):
                for i, v in enumerate(node):
                    walk(f"{prefix}[{i}]", v)
            else:
                keys.append(prefix)
                values.append(node)
                unit_col.append(unit)

        walk("resolved_model", resolved)
    return [("key", keys), ("value", values), ("unit", unit_col)]


def xlsx_bytes(sheets: Mapping[str, Sequence[Column]], provenance: Mapping | None) -> bytes:
    """A workbook with one sheet per entry of ``sheets`` and a ``provenance`` sheet.

    openpyxl (write-only mode) makes the workbook's frame — the sheets with their
    bold header row, frozen below it, the styles, the properties — and the data rows
    are streamed into each sheet's XML here, row by row, while the zip is written:
    no cell objects (openpyxl's cost: a day every second, 196 s and 3 GB), numbers
    written as ``repr`` (all 17 digits; openpyxl writes ``%.16g``), text inline.

    Parameters
    ----------
    sheets : mapping of str to list of Column
        Sheet name -> columns (``(header, values)``, as :mod:`errbudget.render.writers`);
        the header row first, numbers stored as numbers (NaN and None as empty cells).
    provenance : dict or None
        :func:`errbudget.provenance.provenance` of the result (None: a sheet without a model).

    Returns
    -------
    bytes
        The ``.xlsx`` file.
    """
    from openpyxl import Workbook
    from openpyxl.cell import WriteOnlyCell
    from openpyxl.styles import Font

    wb = Workbook(write_only=True)
    taken: set[str] = {PROVENANCE_SHEET}
    bold = Font(bold=True)
    named = [(sheet_name(name, taken), columns) for name, columns in sheets.items()]
    data: dict[str, list[Column]] = {}
    for i, (name, columns) in enumerate([*named, (PROVENANCE_SHEET, provenance_rows(provenance))]):
        ws = wb.create_sheet(name)
        ws.freeze_panes = "A2"
        columns = list(columns)
        header = []
        for h, _ in columns:
            c = WriteOnlyCell(ws, value=str(h))
            c.font = bold
            header.append(c)
        ws.append(header)
        data[f"xl/worksheets/sheet{i + 1}.xml"] = columns
    when = datetime.datetime(*FIXED_DATE)
    wb.properties.created = when
    wb.properties.creator = "errbudget"
    buf = io.BytesIO()
    wb.save(buf)
    return _rezip(buf.getvalue(), data)


_MODIFIED = re.compile(rb"(<dcterms:modified[^>]*>)[^<]*(</dcterms:modified>)")
_FIXED_W3CDTF = b"%04d-%02d-%02dT%02d:%02d:%02dZ" % FIXED_DATE
#: Characters XML 1.0 cannot hold (openpyxl refuses them too): dropped from text cells.
_ILLEGAL_XML = re.compile(r"[\x00-\x08\x0b\x0c\x0e-\x1f]")
#: zlib level of the zip entries.
_DEFLATE_LEVEL = 1
#: Rows per chunk written into a sheet's zip entry.
_ROWS_PER_CHUNK = 2048


def _letters(n: int) -> list[str]:
    """Column letters A, B, …, Z, AA, … of the first ``n`` columns."""
    out = []
    for j in range(1, n + 1):
        text = ""
        while j:
            j, r = divmod(j - 1, 26)
            text = chr(65 + r) + text
        out.append(text)
    return out


def _cell_xml(ref: str, value) -> str:
    """One ``<c>`` element: a number (``repr``, every digit), a boolean, inline text; '' for an empty cell."""
    x = cell(value)
    if x is None or x == "":
        return ""
    if type(x) is bool:
        return f'<c r="{ref}" t="b"><v>{int(x)}</v></c>'
    if type(x) is int:
        return f'<c r="{ref}" t="n"><v>{x}</v></c>'
    if type(x) is float:
        return f'<c r="{ref}" t="n"><v>{x!r}</v></c>'
    text = escape(_ILLEGAL_XML.sub("", x))
    space = ' xml:space="preserve"' if text != text.strip() else ""
    return f'<c r="{ref}" t="inlineStr"><is><t{space}>{text}</t></is></c>'


def _column_cells(letter: str, first: int, values: list) -> list[str]:
    """The ``<c>`` elements of one column's cells in rows ``first, first + 1, …`` (the common columns, all
    floats or all text, without a call per cell)."""
    kinds = set(map(type, values))
    if kinds == {float}:
        return [f'<c r="{letter}{r}" t="n"><v>{x!r}</v></c>' if x - x == 0 else ""   # NaN, inf: empty
                for r, x in enumerate(values, start=first)]
    if kinds == {str}:
        texts = {v: _cell_xml("\0", v) for v in set(values)}                       # each text escaped once
        return [texts[v].replace("\0", f"{letter}{r}", 1) for r, v in enumerate(values, start=first)]
    return [_cell_xml(f"{letter}{r}", v) for r, v in enumerate(values, start=first)]


def _rows_xml(columns: Sequence[Column]):
    """The data rows (2, 3, …) of a sheet as XML text, in chunks of :data:`_ROWS_PER_CHUNK` rows."""
    columns = [list(v) for _, v in columns]
    letters = _letters(len(columns))
    total = min(map(len, columns)) if columns else 0
    for a in range(0, total, _ROWS_PER_CHUNK):
        b = min(a + _ROWS_PER_CHUNK, total)
        cells = [_column_cells(letter, a + 2, v[a:b]) for letter, v in zip(letters, columns)]
        yield "".join(f'<row r="{r}">{"".join(row)}</row>' for r, row in enumerate(zip(*cells), start=a + 2))


def _rezip(data: bytes, rows: dict[str, Sequence[Column]]) -> bytes:
    """The same zip with every entry dated :data:`FIXED_DATE` (openpyxl stamps the current time) and the
    data rows of ``rows`` (sheet file -> columns) streamed in after each sheet's header row."""
    out = io.BytesIO()
    # deflate level 1: five times faster than the default 6 on sheet XML, for a file about a third larger
    with zipfile.ZipFile(io.BytesIO(data)) as src, \
            zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED, compresslevel=_DEFLATE_LEVEL) as dst:
        for info in src.infolist():
            content = src.read(info.filename)
            entry = zipfile.ZipInfo(info.filename, date_time=FIXED_DATE)
            entry.compress_type = zipfile.ZIP_DEFLATED
            entry._compresslevel = _DEFLATE_LEVEL
            if info.filename in rows:
                content = content.replace(b"<sheetData />", b"<sheetData></sheetData>")
                head, sep, tail = content.partition(b"</sheetData>")
                if not sep:
                    raise ValueError(f"no sheetData in {info.filename}")   # an openpyxl that writes otherwise
                with dst.open(entry, "w", force_zip64=True) as fh:
                    fh.write(head)
                    for text in _rows_xml(rows[info.filename]):
                        fh.write(text.encode("utf-8"))
                    fh.write(sep + tail)
                continue
            if info.filename == "docProps/core.xml":   # openpyxl sets "modified" to the time of saving
                content = _MODIFIED.sub(rb"\g<1>" + _FIXED_W3CDTF + rb"\g<2>", content)
            dst.writestr(entry, content)
    return out.getvalue()
