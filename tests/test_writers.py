"""The Markdown and CSV writers against their oracles: tabulate's pipe format and pandas' to_csv."""

import functools
import math

import numpy as np
import pytest

from hypothesis import given, settings
from hypothesis import strategies as st

from errbudget.render.writers import csv_text, markdown_table

from hypothesis_profiles import examples

# printable ASCII, from bytes: st.characters, and a listed alphabet (which st.text turns into st.characters),
# build hypothesis' Unicode table (a second of CPU in each worker), and a character per draw costs a
# millisecond per table; a byte string is one draw
ascii_text = st.binary(max_size=12).map(lambda b: "".join(chr(0x20 + x % 95) for x in b))
numeric_text = st.sampled_from(["12", "1e5", "0.5", "-3.25", "1,000", "1,000.5", "nan", "inf", "unlimited", "none",
                                "", " 7 ", "True", "-", "2.31e+05"])
finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
number = st.one_of(finite, st.floats(min_value=1e-12, max_value=1e12), st.just(float("nan")), st.just(float("inf")))
cell = st.one_of(number, st.integers(-10**6, 10**6), ascii_text, numeric_text, st.none(), st.booleans())
column_kind = st.sampled_from(["float", "int", "text", "numeric_text", "mixed"])
FORMATS = [".4g", ".5g", ".6g", ".4f", "", "g", ".3e", ".2E", "G"]


# Strategies are built once, here, not inside the composite strategies: hypothesis validates each new
# strategy it draws from, which cost more than the drawing when every draw built new ones. Headers are
# stripped with map, not kept by a filter: hypothesis rewrites a filter on text into character classes,
# which builds its Unicode table (a second of CPU in each worker).
header_text = ascii_text.map(str.strip)
format_choice = st.sampled_from(FORMATS)
_cells = {(kind, mixed): {"float": st.one_of(number, st.none()) if mixed else number,
                          "int": st.integers(-10**6, 10**6), "text": ascii_text, "numeric_text": numeric_text,
                          "mixed": cell if mixed else st.one_of(finite, ascii_text)}[kind]
          for kind in ("float", "int", "text", "numeric_text", "mixed") for mixed in (False, True)}


@functools.cache
def _column(strategy, n_rows):
    """A column of exactly ``n_rows`` cells of ``strategy`` (one list strategy per pair, built once)."""
    return st.lists(strategy, min_size=n_rows, max_size=n_rows)


@st.composite
def table(draw, *, mixed_cells):
    n_rows = draw(st.integers(min_value=1, max_value=6))
    n_cols = draw(st.integers(min_value=1, max_value=5))
    columns = []
    for k in range(n_cols):
        strategy = _cells[draw(column_kind), mixed_cells]
        header = draw(header_text) or f"c{k}"
        columns.append((f"{header}{k}", draw(_column(strategy, n_rows))))
    return columns


@settings(max_examples=examples(150), deadline=None)
@given(columns=table(mixed_cells=True), fmt=st.sampled_from(FORMATS),
       per_column=st.booleans(), align=st.lists(st.sampled_from(["left", "right", "center", "decimal"]), max_size=5),
       missing=st.sampled_from(["", "-"]), data=st.data())
def test_markdown_is_tabulates_pipe_table(columns, fmt, per_column, align, missing, data):
    from tabulate import tabulate

    floatfmt = tuple(data.draw(format_choice) for _ in columns) if per_column else fmt
    colalign = tuple(align) or None
    rows = list(zip(*[v for _, v in columns]))
    expected = tabulate(rows, headers=[h for h, _ in columns], tablefmt="pipe", floatfmt=floatfmt, colalign=colalign,
                        missingval=missing, showindex=False)
    assert markdown_table(columns, floatfmt=floatfmt, colalign=colalign, missingval=missing) == expected


@settings(max_examples=examples(25), deadline=None)
@given(n_rows=st.integers(1, 5), n_float=st.integers(10, 60), fmt=st.sampled_from(FORMATS),
       per_column=st.booleans(), lead_text=st.booleans(), data=st.data())
def test_wide_float_tables_are_tabulates_pipe_table(n_rows, n_float, fmt, per_column, lead_text, data):
    """A long time grid: many float columns (laid out together, row by row), against tabulate."""
    from tabulate import tabulate

    columns = [("source", data.draw(_column(ascii_text, n_rows)))] if lead_text else []
    columns += [(f"{k} s [m]", data.draw(_column(number, n_rows))) for k in range(n_float)]
    floatfmt = tuple(data.draw(format_choice) for _ in columns) if per_column else fmt
    rows = list(zip(*[v for _, v in columns]))
    expected = tabulate(rows, headers=[h for h, _ in columns], tablefmt="pipe", floatfmt=floatfmt, showindex=False)
    assert markdown_table(columns, floatfmt=floatfmt) == expected


def test_markdown_wide_characters_go_to_tabulate():
    from tabulate import tabulate

    columns = [("source", ["θ drift", "陀螺"]), ("rms [arcsec]", [1.5, 22.25])]
    assert markdown_table(columns, floatfmt=".4g") == tabulate(
        list(zip(*[v for _, v in columns])), headers=["source", "rms [arcsec]"], tablefmt="pipe", floatfmt=".4g")


def test_a_float_that_rounds_past_the_largest_double_in_a_mixed_column_goes_to_tabulate():
    """1.7975e308 printed with 4 digits reads back as inf, so tabulate takes that column for text; a column of
    floats and None is not all floats, and was once laid out as numbers (found by the property above)."""
    from tabulate import tabulate

    columns = [("c00", [0.0, 1.7975000000000001e+308, None])]
    expected = tabulate(list(zip(*[v for _, v in columns])), headers=["c00"], tablefmt="pipe", floatfmt=".4g",
                        showindex=False)
    assert markdown_table(columns, floatfmt=".4g") == expected
    assert expected.splitlines()[2] == "|          0 |"


def _pandas_csv(columns):
    import pandas as pd

    return pd.DataFrame({h: v for h, v in columns}).to_csv(index=False, lineterminator="\n")


CSV_KINDS = {"float": number, "float_or_none": st.one_of(number, st.none()), "int": st.integers(-10**9, 10**9),
             "int_and_float": st.one_of(st.integers(-100, 100), finite), "bool": st.booleans(),
             "text": st.one_of(ascii_text, st.sampled_from(['a,b', 'say "x"', "line\nbreak"])),
             "text_or_none": st.one_of(ascii_text, st.none(), st.just(float("nan"))),
             "text_and_float": st.one_of(ascii_text, finite)}
csv_kind = st.sampled_from(sorted(CSV_KINDS))


@st.composite
def csv_table(draw):
    n_rows = draw(st.integers(min_value=1, max_value=6))
    columns = []
    for k in range(draw(st.integers(min_value=1, max_value=5))):
        kind = draw(csv_kind)
        values = draw(_column(CSV_KINDS[kind], n_rows))
        if kind in ("float", "int", "bool") and draw(st.booleans()):   # a numpy column (the writer's fast path)
            values = np.array(values, dtype={"float": float, "int": np.int64, "bool": bool}[kind])
        columns.append((f"col {k} [{kind}]", values))
    return columns


@settings(max_examples=examples(150), deadline=None)
@given(columns=csv_table())
def test_csv_is_pandas_to_csv(columns):
    assert csv_text(columns) == _pandas_csv(columns)


def test_csv_full_precision():
    x = math.pi / 648000
    assert csv_text([("x [rad]", [x])]) == f"x [rad]\n{x!r}\n"
    assert float(csv_text([("x", [x])]).splitlines()[1]) == x


@settings(max_examples=examples(150), deadline=None)
@given(st.floats(min_value=1e-9, max_value=9e6), st.sampled_from([1.0, 60.0, 3600.0]),
       st.sampled_from([0.0, 1e-10, -1e-10, 3e-9, 1e-6, -1e-3]))
def test_time_label_reads_back_as_its_time(t, unit, shift):
    """A table's time label, read back as a time (the model file's parser, pint), is the time within the
    1e-9 the label allows, and times further apart than 2e-9 have different labels. Times on and near
    whole thousandths of a minute and of an hour (``unit``, ``shift``) are drawn as often as any."""
    from errbudget.model.times import parse_time_list
    from errbudget.model.times import time_label

    if unit > 1 and round(t / unit, 3) > 0:
        t = round(t / unit, 3) * unit * (1 + shift)
    for time in (t, t * (1 + 3e-9)):
        label = time_label(time)
        assert parse_time_list([label], field="t")[0] == pytest.approx(time, rel=1e-9, abs=0), label
    assert time_label(t) != time_label(t * (1 + 3e-9))
