"""The report's tables regenerated: every computed cell within the printed precision, and the engine
against closed forms.

Oracles: the printed tables of Åström (1960) (external values; provenance: tables 1.1, 1.2, 4.21, 4.22 and
the table of Example 2 in section 4.21 of the report in shared/seeds); the exact closed forms of the
single-axis loop written next to each test; linearity (the peak scales with the input).
"""

import csv
import io
import math
import re

import pytest

from errbudget.design import paper_tables as tables
from errbudget.render.tables import table_csv, table_markdown
from errbudget.design.paper_tables import ARCSEC, KNOWN_ERRATA, R_EARTH, printed_precision, report_tables

HEADER = re.compile(r"^[a-z][a-z0-9_]*( \[[^\]]+\])?$")


@pytest.fixture(scope="module")
def all_tables():
    return {t.id: t for t in report_tables()}


def _check_cells(table):
    """Every compared cell rounds to the printed value, unless listed as an erratum."""
    assert table.comparisons, f"table {table.id} compares nothing"
    for c in table.comparisons:
        key = (table.id, c.row, c.quantity)
        if key in KNOWN_ERRATA:
            assert not c.agrees, f"{key} is listed as an erratum but agrees"
            continue
        assert c.agrees, (f"table {table.id}, {c.row}, {c.quantity}: computed {c.computed!r} {c.unit}, "
                          f"printed {c.printed_text} (tolerance {c.tolerance:g})")


@pytest.mark.parametrize("text, half", [("2.5e-5", 5e-7), ("0.002", 5e-4), ("100", 50.0), ("5", 0.5),
                                        ("16", 0.5), ("0.16", 5e-3), ("50000", 5000.0), ("1e-2", 5e-3),
                                        ("1.6", 0.05), ("5e-4", 5e-5)])
def test_printed_precision(text, half):
    assert printed_precision(text) == pytest.approx(half, rel=1e-12, abs=0)


def test_conversion_constants():
    from errbudget import units

    assert units.convert(1.0, "N*m", "dyn*cm") == pytest.approx(tables.NM_TO_DYNCM, rel=1e-15, abs=0)
    assert units.convert(ARCSEC, "rad", "arcsec") == pytest.approx(1.0, rel=1e-15, abs=0)


def test_table_1_1(all_tables):
    t = all_tables["1.1"]
    _check_cells(t)
    assert len(t.rows) == 10 and t.constants[0] == ("g", 9.8, "m/s^2")
    # |psi| < 3 (dr/r) v / sqrt(r g): dr = 10 m, v = 20 m/s
    first = t.rows[0]
    assert first["psi_bound [rad]"] == pytest.approx(3 * 10 / R_EARTH * 20 / math.sqrt(R_EARTH * 9.8), rel=1e-15, abs=0)
    assert "not the engine" in t.method and any("cannot compute" in n for n in t.notes)


def test_table_1_2(all_tables):
    t = all_tables["1.2"]
    _check_cells(t)
    for row in t.rows:  # h = K^2 / r  (J_P = m K^2 = m r h, eq. 1.16)
        assert row["h [m]"] == pytest.approx(row["radius_of_gyration [m]"] ** 2 / R_EARTH, rel=1e-15, abs=0)


def _exact_eps10(delta, v0, g=10.0, mh=0.2, jp=1e-2, r=R_EARTH):
    """Peak of eps(t) = delta K v0 / (r (m r h - delta K) w) sin(w t), w^2 = m g h / (m r h - delta K)."""
    k = mh * r - jp
    return delta * k * v0 / (r * math.sqrt(mh * g * (mh * r - delta * k)))


def test_table_4_21(all_tables):
    t = all_tables["4.21"]
    _check_cells(t)
    assert ("g", 10.0, "m/s^2") in t.constants
    for row in t.rows:
        delta, v0 = row["mistuning [1]"], row["v0 [m/s]"]
        assert row["eps10 [rad]"] == pytest.approx(_exact_eps10(delta, v0), rel=1e-8, abs=0)
        # the first maximum, at pi / (2 w)
        w = math.sqrt(0.2 * 10.0 / (0.2 * R_EARTH - delta * (0.2 * R_EARTH - 1e-2)))
        assert row["t_peak [s]"] == pytest.approx(math.pi / (2 * w), abs=0.05)
    by = {(r["mistuning [1]"], r["v0 [m/s]"]): r["eps10 [rad]"] for r in t.rows}
    for delta in (1e-2, 1e-3, 1e-4, 1e-5):  # linear in v0
        assert by[(delta, 400.0)] / by[(delta, 20.0)] == pytest.approx(20.0, rel=1e-9, abs=0)


def test_table_example_2(all_tables):
    t = all_tables["example-2"]
    _check_cells(t)
    omega_s = math.sqrt(10.0 / R_EARTH)
    for row in t.rows:
        # delta = omega_s T (4.23), good to O(gamma) and O(omega_s^2 T t_peak)
        assert row["delta_equivalent [1]"] == pytest.approx(omega_s * row["lag [s]"], rel=1e-6, abs=0)
        assert row["t_peak [s]"] < 1e-3  # the peak follows the step within microseconds
        assert row["eps10 [rad]"] == pytest.approx(20.0 * row["lag [s]"] / R_EARTH, rel=1e-6, abs=0)  # v0 T / r (4.23)


def test_table_4_22(all_tables):
    t = all_tables["4.22"]
    _check_cells(t)
    for row in t.rows:
        mh = row["unbalance [kg*m]"]
        mgh = mh * 10.0
        # eps(t) = (M0/mgh)(1 - cos w t): time average M0/mgh, peak 2 M0/mgh
        assert row["response_mean_per_torque [rad/(N*m)]"] == pytest.approx(1 / mgh, rel=1e-9, abs=0)
        assert row["response_peak_per_torque [rad/(N*m)]"] == pytest.approx(2 / mgh, rel=1e-9, abs=0)
        assert row["friction_1arcsec [dyn*cm]"] == pytest.approx(ARCSEC * mgh * 1e7, rel=1e-9, abs=0)
        assert row["friction_1arcsec_peak [dyn*cm]"] == pytest.approx(row["friction_1arcsec [dyn*cm]"] / 2, rel=1e-9, abs=0)
        assert row["torque_capacity_a50 [N*m]"] == pytest.approx(50 * mh, rel=1e-15, abs=0)
    assert any("less than 50 dyn cm" in n for n in t.notes)


def test_markdown_and_csv_render(all_tables):
    for t in all_tables.values():
        md = table_markdown(t)
        assert md.count("\n|") >= len(t.rows) + 1 and "_printed" in md and "Notes:" in md
        text = table_csv(t)
        rows = list(csv.reader(io.StringIO(text)))
        header, body = rows[0], rows[1:]
        assert len(body) == len(t.rows)
        assert all(HEADER.match(h) for h in header), header
        for h in header:
            if h in ("method", "printed_as"):
                continue
            for r in body:  # numbers as numbers
                float(r[header.index(h)])
        assert "g [m/s^2]" in header or t.id == "1.2"


def test_unknown_table():
    from errbudget.errors import InputError

    with pytest.raises(InputError, match="unknown table '9.9'"):
        report_tables(["9.9"])
