"""``--format xlsx``: the workbook read back with openpyxl holds, cell for cell, what the JSON output says
(numbers as numbers, the unit in every header, a sheet per output or table, a provenance sheet)."""

import csv
import io
import json
import math
import pathlib

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from errbudget.render.xlsx import cell, provenance_rows, sheet_name, split_by, xlsx_bytes

from clihelpers import run
from hypothesis_profiles import examples

ROOT = pathlib.Path(__file__).resolve().parent.parent
ARCSEC = 180 * 3600 / math.pi          # rad -> arcsec, written out here (independent of errbudget.units)
UNIT_HEADER = r"\[[^\]]+\]$"


def _load_workbook(source):
    import openpyxl   # here, not at the top: collecting the suite need not import openpyxl

    return openpyxl.load_workbook(source)


def _both(tmp_path, *args):
    """Run a command twice: JSON (parsed) and xlsx (the workbook, opened)."""
    js, wb = tmp_path / "out.json", tmp_path / "out.xlsx"
    r = run(*args, "--format", "json", "-o", js)
    assert r.returncode in (0, 1), r.stderr
    r = run(*args, "--format", "xlsx", "-o", wb)
    assert r.returncode in (0, 1), r.stderr
    assert r.stdout == ""
    return json.loads(js.read_text()), _load_workbook(wb), wb


def _rows(ws):
    values = list(ws.iter_rows(values_only=True))
    return list(values[0]), [dict(zip(values[0], row)) for row in values[1:]]


def _check_provenance(wb, doc):
    header, rows = _rows(wb["provenance"])
    assert header == ["key", "value", "unit"]
    got = {r["key"]: (r["value"], r["unit"]) for r in rows}
    prov = doc["provenance"]
    assert got["errbudget_version"][0] == prov["errbudget_version"]
    assert got["model_sha256"][0] == prov["model_sha256"]
    resolved = prov["resolved_model"]
    for sec, unit in (("earth.radius", "m"), ("gyro.angular_momentum", "kg*m**2/s"), ("tuning.mistuning", None)):
        section, key = sec.split(".")
        assert got[f"resolved_model.{sec}"][0] == resolved[section][key]          # a number, exactly
        assert isinstance(got[f"resolved_model.{sec}"][0], (int, float))
        assert got[f"resolved_model.{sec}"][1] == unit
    for i, s in enumerate(resolved["sources"]):
        assert got[f"resolved_model.sources[{i}].value"] == (s["value"], s["value_unit"])
        assert got[f"resolved_model.sources[{i}].name"][0] == s["name"]


def test_budget_workbook_equals_the_json(tmp_path):
    doc, wb, _ = _both(tmp_path, "budget", "models/type1-3axis.toml", "--at", "10min,1h,4h")
    assert wb.sheetnames == [*doc["outputs"], "provenance"]
    for o in doc["outputs"]:
        header, rows = _rows(wb[o])
        assert header[:3] == ["source", "acts_on", "kind"]
        for h in header[header.index("time [s]"):]:
            assert h.endswith("]"), h                                   # the unit in each header
        names = [s["name"] for s in doc["sources"]] + ["total"]
        assert len(rows) == len(names) * len(doc["times_s"])
        for row in rows:
            k = doc["times_s"].index(row["time [s]"])
            expected = (doc["total_rms_rad"][o] if row["source"] == "total"
                        else next(s for s in doc["sources"] if s["name"] == row["source"])["rms_rad"][o])[k]
            assert row["rms [rad]"] == expected                          # the same double
            assert row["rms [arcsec]"] == pytest.approx(expected * ARCSEC, rel=1e-15, abs=0)
            assert row["time [h]"] == pytest.approx(row["time [s]"] / 3600, rel=1e-15)
            if o == "azimuth":
                assert "position [m]" not in row                         # no position: no column
            else:
                assert row["position [m]"] == pytest.approx(expected * doc["radii_m"][o], rel=1e-15, abs=0)
            for h in ("time [s]", "rms [rad]", "rms [arcsec]"):
                assert isinstance(row[h], (int, float)) and not isinstance(row[h], bool)   # a number, not text
    _check_provenance(wb, doc)


def test_allocate_workbook_equals_the_json(tmp_path):
    doc, wb, _ = _both(tmp_path, "allocate", "type1-paper", "--require", "nav_error <= 1 nmi @ 1 h",
                       "--param", "tuning.mistuning")
    assert wb.sheetnames == ["allocation", "provenance"]
    _, rows = _rows(wb["allocation"])
    sources = [r for r in rows if r["row_type"] == "source"]
    assert [r["name"] for r in sources] == [s["name"] for s in doc["sources"]]
    for row, s in zip(sources, doc["sources"]):
        assert row["value"] == pytest.approx(s["value"], rel=1e-15)
        assert row["contribution [rad]"] == s["contribution_rad"]
        for key in ("alone_max", "allocated"):
            if s[key] is None:
                assert row[key] is None
            else:
                assert row[key] == pytest.approx(s[key], rel=1e-12)
    (param,) = [r for r in rows if r["row_type"] == "param"]
    assert param["name"] == doc["params"][0]["name"]
    assert param["alone_max"] == pytest.approx(doc["params"][0]["max"], rel=1e-12)
    _check_provenance(wb, doc)


def test_sweep_workbook_equals_the_json(tmp_path):
    doc, wb, _ = _both(tmp_path, "sweep", "type1-paper", "--vary", "tuning.mistuning=1e-3,1e-2",
                       "--vary", "sources.velocity step.value=20 m/s,400 m/s", "--metric", "nav_error @ 1 h")
    header, rows = _rows(wb["sweep"])
    assert header == list(doc["rows"][0])
    assert rows == doc["rows"]
    _check_provenance(wb, doc)


def test_montecarlo_workbook_equals_the_json(tmp_path):
    doc, wb, _ = _both(tmp_path, "montecarlo", "type1-paper", "--runs", "30", "--at", "1h,2h",
                       "--confidence", "0.999999")
    assert wb.sheetnames == [*doc["outputs"], "provenance"]
    for o in doc["outputs"]:
        _, rows = _rows(wb[o])
        for row in rows:
            k = doc["times_s"].index(row["time [s]"])
            if row["source"] == "total":
                sample, pred = doc["sample_rms_rad"][o][k], doc["predicted_rms_rad"][o][k]
                band = doc["band_rms_rad"][o]
            else:
                s = next(s for s in doc["sources"] if s["name"] == row["source"])
                sample, pred, band = s["sample_rms_rad"][o][k], s["predicted_rms_rad"][o][k], s["band_rms_rad"][o]
            assert row["sample_rms [rad]"] == sample and row["predicted_rms [rad]"] == pred
            assert row["band_low_rms [rad]"] == band["low"][k] and row["band_high_rms [rad]"] == band["high"][k]
            assert isinstance(row["inside_band"], bool)
    _check_provenance(wb, doc)


def test_tables_workbook_equals_the_csv(tmp_path, monkeypatch):
    from errbudget.design import paper_tables
    from errbudget.render.tables import table_csv

    computed = paper_tables.report_tables(("1.1", "1.2"))
    monkeypatch.setattr(paper_tables, "report_tables", lambda ids=None: computed)   # compute them once
    out = tmp_path / "t.xlsx"
    r = run("tables", "--table", "1.1", "--table", "1.2", "--format", "xlsx", "-o", out)
    assert r.returncode == 0, r.stderr
    wb = _load_workbook(out)
    assert wb.sheetnames == ["table_1_1", "table_1_2", "provenance"]
    for name, table in zip(wb.sheetnames[:2], computed):
        expected = list(csv.reader(io.StringIO(table_csv(table))))
        got = list(wb[name].iter_rows(values_only=True))
        assert list(got[0]) == expected[0]
        assert len(got) == len(expected)
        for g_row, e_row in zip(got[1:], expected[1:]):
            for g, e in zip(g_row, e_row):
                if e == "":
                    assert g is None
                elif isinstance(g, (int, float)) and not isinstance(g, bool):
                    assert g == float(e)                              # CSV holds repr: the same double
                else:
                    assert str(g) == e
    header, rows = _rows(wb["provenance"])
    assert {r["key"] for r in rows} == {"errbudget_version", "model_path", "model_sha256"}


def test_diff_workbook(tmp_path):
    js = tmp_path / "b.json"
    assert run("budget", "--format", "json", "-o", js).returncode == 0
    out = tmp_path / "d.xlsx"
    r = run("diff", js, js, "--format", "xlsx", "-o", out)
    assert r.returncode == 0, r.stderr
    wb = _load_workbook(out)
    assert wb.sheetnames == ["diff", "parameters", "provenance"]
    header, rows = _rows(wb["diff"])
    assert "ratio [1]" in header and all(r["ratio [1]"] == 1.0 for r in rows)
    assert all(r["change [rad]"] == 0.0 for r in rows)


@pytest.mark.parametrize("args", [
    ("budget",), ("allocate", "--require", "nav_error <= 1 nmi @ 1 h"),
    ("sweep", "--vary", "tuning.mistuning=1e-3", "--metric", "nav_error @ 1 h"),
    ("montecarlo", "--runs", "10"), ("tables", "--table", "4.21"),
], ids=lambda a: a[0])
@pytest.mark.parametrize("output", [None, "-"])
def test_xlsx_needs_an_output_file(args, output):
    r = run(*args, "--format", "xlsx", *(("-o", output) if output else ()))
    assert r.returncode == 2 and r.stdout == ""
    assert "-o FILE" in r.stderr


def test_same_result_same_bytes(tmp_path):
    a, b = tmp_path / "a.xlsx", tmp_path / "b.xlsx"
    assert run("budget", "--format", "xlsx", "-o", a).returncode == 0
    assert run("budget", "--format", "xlsx", "-o", b).returncode == 0
    assert a.read_bytes() == b.read_bytes() and a.read_bytes()[:2] == b"PK"
    import zipfile

    with zipfile.ZipFile(a) as z:   # no time of writing anywhere: neither in the properties nor in the zip
        core = z.read("docProps/core.xml").decode()
        assert core.count("1980-01-01T00:00:00Z") == 2
        assert {i.date_time for i in z.infolist()} == {(1980, 1, 1, 0, 0, 0)}


def test_xlsx_refuses_to_overwrite_the_model(tmp_path):
    model = tmp_path / "m.ins"   # a suffix naming no format (a .toml FILE is refused by the suffix rule first)
    model.write_text((ROOT / "models" / "type1-paper.toml").read_text())
    r = run("budget", model, "--format", "xlsx", "-o", model)
    assert r.returncode == 2 and "input of this command" in r.stderr
    assert model.read_text() == (ROOT / "models" / "type1-paper.toml").read_text()


def test_helpers():
    taken = set()
    assert sheet_name("a/b:c", taken) == "a_b_c" and sheet_name("A/B:C", taken) == "A_B_C (2)"
    assert len(sheet_name("x" * 40, taken)) == 31
    assert cell(float("nan")) is None and cell(float("inf")) is None and cell(3) == 3 and cell(True) is True
    assert cell(1.5) == 1.5 and cell("t") == "t"
    split = split_by([("output", ["a", "b", "a"]), ("v [m]", [1, 2, 3])])
    assert split == {"a": [("v [m]", [1, 3])], "b": [("v [m]", [2])]}
    assert provenance_rows(None) == [("key", []), ("value", []), ("unit", [])]
    wb = _load_workbook(io.BytesIO(xlsx_bytes({"provenance": [("x [1]", [1.0])]}, None)))
    assert wb.sheetnames == ["provenance (2)", "provenance"]


@settings(max_examples=examples(20))
@given(st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=1, max_size=30))
def test_every_double_comes_back_exactly(values):
    # openpyxl alone writes %.16g, which loses the last bit of some doubles
    wb = _load_workbook(io.BytesIO(xlsx_bytes({"v": [("x [1]", values)]}, None)))
    got = [row[0] for row in wb["v"].iter_rows(min_row=2, values_only=True)]
    assert [float(g) for g in got] == [float(v) for v in values]


def test_a_double_that_16_digits_would_round():
    x = 5.1112322355555905e-05
    assert float("%.16g" % x) != x
    wb = _load_workbook(io.BytesIO(xlsx_bytes({"v": [("x [rad]", [x, None, "text"])]}, None)))
    assert [r[0] for r in wb["v"].iter_rows(min_row=2, values_only=True)] == [x, None, "text"]


def test_tables_to_a_file(tmp_path):
    out = tmp_path / "t.csv"
    r = run("tables", "--table", "1.1", "--format", "csv", "-o", out)
    assert r.returncode == 0 and r.stdout == ""
    assert out.read_text() == run("tables", "--table", "1.1", "--format", "csv").stdout
    r = run("tables", "--format", "xlsx", "-o", tmp_path / "t.xlsx", "--out-dir", tmp_path / "d")
    assert r.returncode == 2 and "not --out-dir" in r.stderr
    r = run("tables", "--table", "1.1", "-o", tmp_path / "t.md", "--out-dir", tmp_path / "d")
    assert r.returncode == 2 and "exclude each other" in r.stderr
    r = run("tables", "--format", "csv", "-o", tmp_path / "all.csv")
    assert r.returncode == 2 and "CSV holds one table" in r.stderr


def test_filter_workbook_equals_the_json(tmp_path):
    doc, wb, _ = _both(tmp_path, "filter", "models/type2-3axis.toml", "--fix", "north,east 100 m every 1 h",
                       "--every", "30min", "--until", "3h")
    assert wb.sheetnames == [*doc["outputs"], "provenance"]
    series = {s["name"]: s["rms_rad"] for s in doc["sources"]}
    series["total (actual)"] = doc["total_rms_rad"]
    series["believed by the filter"] = doc["believed_rms_rad"]
    for o in doc["outputs"]:
        header, rows = _rows(wb[o])
        assert header[:2] == ["source", "kind"]
        assert len(rows) == len(series) * len(doc["times_s"])
        for j, row in enumerate(rows):
            k = j % len(doc["times_s"])                   # each series over every record (a fix time twice)
            assert row["time [s]"] == doc["times_s"][k] and (row["phase"] or "") == (doc["phases"][k] or "")
            assert row["rms [rad]"] == series[row["source"]][o][k]
            assert row["rms [arcsec]"] == pytest.approx(row["rms [rad]"] * ARCSEC, rel=1e-15, abs=0)
    _check_provenance(wb, doc)
