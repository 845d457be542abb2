"""Excel workbooks (``--format xlsx``): numbers stored as numbers, whatever the spreadsheet's locale.

A CSV opened with a German locale turns ``6.155685445200834e-05`` into text;
an xlsx cell holds an IEEE double. One sheet per output or table (the same
columns as the CSV, the unit in each header), and a ``provenance`` sheet
(:mod:`errbudget.provenance`: version, model file, its SHA-256 and every
resolved parameter with its SI unit). openpyxl is imported inside
:func:`xlsx_bytes`, so commands that do not write a workbook do not pay for it.

Every number is written with all 17 significant digits (``repr``): openpyxl
writes ``%.16g``, which can change the last bit, so those cells' text is put
right after openpyxl has written the file (:func:`_exact_numbers`). The bytes are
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
    from openpyxl.styles import Font
    from openpyxl.utils import get_column_letter

    wb = Workbook()
    wb.remove(wb.active)
    taken: set[str] = {PROVENANCE_SHEET}
    bold = Font(bold=True)
    named = [(sheet_name(name, taken), columns) for name, columns in sheets.items()]
    exact: list[dict[str, str]] = []     # per sheet: coordinate -> repr of a float that %.16g would round
    for name, columns in [*named, (PROVENANCE_SHEET, provenance_rows(provenance))]:
        ws = wb.create_sheet(name)
        columns = [(h, list(v)) for h, v in columns]
        ws.append([str(h) for h, _ in columns])
        for c in ws[1]:
            c.font = bold
        letters = [get_column_letter(j + 1) for j in range(len(columns))]
        fix = {}
        for r, row in enumerate(zip(*[v for _, v in columns]), start=2):   # (row 1: the header)
            values = [cell(v) for v in row]
            ws.append(values)
            # the coordinates by count: openpyxl's ws.max_row scans every cell, which made a sheet of R
            # rows cost R^2 (a 1-min budget over a day, minutes)
            for letter, x in zip(letters, values):
                if type(x) is float and float("%.16g" % x) != x:
                    fix[f"{letter}{r}"] = repr(x)
        ws.freeze_panes = "A2"
        exact.append(fix)
    when = datetime.datetime(*FIXED_DATE)
    wb.properties.created = when
    wb.properties.creator = "errbudget"
    buf = io.BytesIO()
    wb.save(buf)
    return _rezip(buf.getvalue(), {f"xl/worksheets/sheet{i + 1}.xml": fix for i, fix in enumerate(exact) if fix})


_MODIFIED = re.compile(rb"(<dcterms:modified[^>]*>)[^<]*(</dcterms:modified>)")
_FIXED_W3CDTF = b"%04d-%02d-%02dT%02d:%02d:%02dZ" % FIXED_DATE
_NUMBER_CELL = re.compile(rb'(<c r="([A-Z]+[0-9]+)"[^>]*><v>)([^<]*)(</v>)')


def _exact_numbers(xml: bytes, fix: dict[str, str]) -> bytes:
    """Sheet XML with the text of the cells in ``fix`` (coordinate -> ``repr``) replaced."""
    def sub(m):
        text = fix.get(m.group(2).decode())
        return m.group(0) if text is None else m.group(1) + text.encode() + m.group(4)

    return _NUMBER_CELL.sub(sub, xml)


def _rezip(data: bytes, fixes: dict[str, dict[str, str]]) -> bytes:
    """The same zip with every entry dated :data:`FIXED_DATE` (openpyxl stamps the current time) and the
    numbers of ``fixes`` (sheet file -> coordinate -> text) written exactly."""
    out = io.BytesIO()
    with zipfile.ZipFile(io.BytesIO(data)) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            content = src.read(info.filename)
            if info.filename in fixes:
                content = _exact_numbers(content, fixes[info.filename])
            elif info.filename == "docProps/core.xml":   # openpyxl sets "modified" to the time of saving
                content = _MODIFIED.sub(rb"\g<1>" + _FIXED_W3CDTF + rb"\g<2>", content)
            dst.writestr(zipfile.ZipInfo(info.filename, date_time=FIXED_DATE), content,
                         compress_type=zipfile.ZIP_DEFLATED)
    return out.getvalue()
