"""``errbudget report`` regenerates the committed reports/: numbers of every CSV to a relative 1e-6
(times of peaks to 1e-3 or 1e-7 s: the location of a flat maximum is ill-conditioned).

If this fails after a change to the engine or to a model file, regenerate and commit:
``errbudget report --out-dir reports/``.
"""

import csv
import io
import math
import pathlib
import re
import shutil

import pytest

from errbudget.report import COMPARE_RTOL, TIME_ATOL, TIME_RTOL

from clihelpers import run

ROOT = pathlib.Path(__file__).resolve().parent.parent
COMMITTED = ROOT / "reports"
ABS_TOL = 1e-18   # rad; every published value is either 0 or far above this
HINT = "regenerate with: errbudget report --out-dir reports/"


@pytest.fixture(scope="module")
def regenerated(tmp_path_factory):
    out = tmp_path_factory.mktemp("reports")
    r = run("report", "--out-dir", str(out), "--models", str(ROOT / "models"), cwd=ROOT)  # in-process
    assert r.returncode == 0, r.stderr
    assert r.stdout == ""
    # progress lines (the run takes more than PROGRESS_DELAY), then the note
    assert re.fullmatch(r"(errbudget: writing the report: \d+%\n)*errbudget: wrote \d+ files to .*\n", r.stderr), \
        r.stderr
    return out


def _csvs(folder):
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*.csv"))


def _same(a: str, b: str, header: str) -> bool:
    try:
        x, y = float(a), float(b)
    except ValueError:
        return a == b
    if math.isnan(x) or math.isnan(y):
        return math.isnan(x) and math.isnan(y)
    is_time = header.startswith("t_peak") or header.endswith("_time [s]")
    if is_time:
        return math.isclose(x, y, rel_tol=TIME_RTOL, abs_tol=TIME_ATOL)
    return math.isclose(x, y, rel_tol=COMPARE_RTOL, abs_tol=ABS_TOL)


def test_layout(regenerated):
    for rel in ("README.md", "tables/table_4_21.csv", "tables/table_4_21.md", "budgets/type1-paper.csv",
                "budgets/type2-paper.md", "allocations/type1-paper.csv", "allocations/type1-paper.md",
                "plots/type1-paper.png"):
        assert (regenerated / rel).is_file(), rel
    models = sorted(p.stem for p in (ROOT / "models").glob("*.toml"))
    assert sorted(p.stem for p in (regenerated / "plots").glob("*.png")) == models
    for png in (regenerated / "plots").glob("*.png"):
        assert png.read_bytes()[:4] == b"\x89PNG" and png.stat().st_size > 5000
    index = (regenerated / "README.md").read_text()
    for link in re.findall(r"\]\(((?:tables|budgets|plots)/[^)]+)\)", index):
        assert (regenerated / link).is_file(), link


def test_committed_reports_match(regenerated):
    assert COMMITTED.is_dir() and (COMMITTED / "README.md").is_file(), f"reports/ is missing; {HINT}"
    assert _csvs(regenerated) == _csvs(COMMITTED), f"the set of published CSV files changed; {HINT}"
    for rel in _csvs(regenerated):
        new = list(csv.reader(io.StringIO((regenerated / rel).read_text())))
        old = list(csv.reader(io.StringIO((COMMITTED / rel).read_text())))
        assert new[0] == old[0], f"{rel}: header changed; {HINT}"
        assert len(new) == len(old), f"{rel}: row count changed; {HINT}"
        for i, (a, b) in enumerate(zip(new[1:], old[1:]), start=2):
            bad = [(h, x, y) for h, x, y in zip(new[0], a, b) if not _same(x, y, h)]
            assert not bad, f"{rel} line {i}: {bad[:3]}; {HINT}"
    assert sorted(p.name for p in (COMMITTED / "plots").glob("*.png")) == \
        sorted(p.name for p in (regenerated / "plots").glob("*.png"))


def test_committed_plots_are_the_regenerated_bytes(regenerated):
    """The PNGs carry no date or version: the same tree and matplotlib draw the same bytes (the figures of
    docs/ likewise, tests/test_docs_figures.py, whose script names the matplotlib they were drawn with)."""
    import runpy

    import matplotlib

    drawn_with = runpy.run_path(str(ROOT / "benchmarks" / "docs_figures.py"))["MATPLOTLIB"]
    if matplotlib.__version__ != drawn_with:
        pytest.skip(f"plots drawn with matplotlib {drawn_with}, found {matplotlib.__version__}")
    for png in sorted((regenerated / "plots").glob("*.png")):
        assert png.read_bytes() == (COMMITTED / "plots" / png.name).read_bytes(), f"plots/{png.name}; {HINT}"


def test_stale_files_removed(tmp_path, monkeypatch):
    import errbudget.report as pub

    import errbudget.design.paper_tables

    monkeypatch.setattr(errbudget.design.paper_tables, "report_tables", lambda ids=None: ())
    models = tmp_path / "models"
    models.mkdir()
    shutil.copy(ROOT / "models" / "type2-paper.toml", models)
    pub.publish(tmp_path / "out", models_dir=models, plots=False)
    (tmp_path / "out" / "budgets" / "removed-model.csv").write_text("x\n")
    (tmp_path / "out" / "notes.txt").write_text("mine")
    result = pub.publish(tmp_path / "out", models_dir=models, plots=False)
    assert sorted(result.files) == ["README.md", "allocations/type2-paper.csv", "allocations/type2-paper.md",
                                    "budgets/type2-paper.csv", "budgets/type2-paper.md", "budgets/type2-paper.xlsx"]
    assert not (tmp_path / "out" / "budgets" / "removed-model.csv").exists()
    assert (tmp_path / "out" / "notes.txt").read_text() == "mine"


def test_deterministic_text(regenerated, tmp_path):
    # the tables alone, again: byte-identical CSV
    from errbudget.report import write_tables
    from errbudget.design.paper_tables import report_tables

    paths = write_tables(tmp_path, report_tables(["1.1", "1.2"]), ("csv", "md"))
    for p in paths:
        assert p.read_bytes() == (regenerated / "tables" / p.name).read_bytes()


def test_xlsx_beside_every_budget_csv(regenerated):
    """The workbook written beside each budget CSV holds the same cells: a sheet per output, numbers as numbers."""
    import openpyxl

    for path in sorted((regenerated / "budgets").glob("*.csv")):
        rows = list(csv.DictReader(io.StringIO(path.read_text())))
        wb = openpyxl.load_workbook(path.with_suffix(".xlsx"))
        outputs = list(dict.fromkeys(r["output"] for r in rows))
        assert wb.sheetnames == [*outputs, "provenance"]
        for o in outputs:
            expected = [r for r in rows if r["output"] == o]
            got = list(wb[o].iter_rows(values_only=True))
            assert list(got[0]) == [h for h in expected[0] if h != "output"]
            assert len(got) - 1 == len(expected)
            for g, e in zip(got[1:], expected):
                for h, value in zip(got[0], g):
                    if e[h] == "":
                        assert value is None, (path.name, h)
                    elif isinstance(value, (int, float)):
                        assert value == float(e[h]), (path.name, h)   # CSV holds repr: the same double
                    else:
                        assert value == e[h], (path.name, h)
    tables = openpyxl.load_workbook(regenerated / "tables" / "tables.xlsx")
    assert sorted(tables.sheetnames[:-1]) == sorted(p.stem for p in (regenerated / "tables").glob("table_*.csv"))
    assert tables.sheetnames[-1] == "provenance"
