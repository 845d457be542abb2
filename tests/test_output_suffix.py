"""``-o FILE`` without ``--format``: the suffix sets the format (``-o day.csv`` writes CSV, not
Markdown); a suffix that contradicts ``--format``, or names a format the command does not write,
is refused before any work (exit 2, nothing written).

Oracle: the bytes of the same command with the format given explicitly (``--format F -o FILE``).
"""

from __future__ import annotations

import json
import pathlib

import pytest

from clihelpers import run

# each command with cheap arguments, and the formats whose suffix it follows
COMMANDS = {
    "budget": (["budget", "--at", "1h"], ("md", "csv", "json")),
    "montecarlo": (["montecarlo", "--runs", "40", "--at", "1h"], ("md", "csv", "json")),
    "sweep": (["sweep", "--vary", "tuning.mistuning=1e-3,1e-2", "--metric", "nav_error @ 1 h"], ("md", "csv", "json")),
    "allocate": (["allocate", "--require", "nav_error <= 1 nmi @ 1 h"], ("md", "csv", "json")),
    "align": (["align", "--duration", "2min", "--method", "classical"], ("csv",)),   # 0.2 s a run
    "gate": (["gate", "--require", "nav_error <= 1 nmi @ 1 h"], ("md", "json")),
    "tables": (["tables", "--table", "1.1"], ("md", "csv")),
}


@pytest.mark.parametrize("name", COMMANDS)
def test_suffix_sets_the_format(name, tmp_path):
    args, formats = COMMANDS[name]
    for fmt in formats:
        inferred, explicit = tmp_path / f"a.{fmt}", tmp_path / f"b.{fmt}"
        r = run(*args, "-o", inferred)
        assert r.returncode == 0, (fmt, r.stderr)
        e = run(*args, "--format", fmt, "-o", explicit)
        assert e.returncode == 0, (fmt, e.stderr)
        assert inferred.read_bytes() == explicit.read_bytes(), fmt
    if "md" in formats:   # another suffix (or none) keeps the default, Markdown
        r = run(*args, "-o", tmp_path / "notes.txt")
        assert r.returncode == 0 and (tmp_path / "notes.txt").read_text() == (tmp_path / "a.md").read_text()


def test_xlsx_and_toml_suffixes(tmp_path):
    # a white-noise Allan deviation, 0.002 deg/sqrt(h): sigma(tau) = N / sqrt(tau)
    allan_adev_csv = tmp_path / "adev.csv"
    allan_adev_csv.write_text("tau [s],adev [deg/h]\n" + "".join(f"{t},{0.002 * 60 / t ** 0.5!r}\n"
                                                                 for t in (1, 2, 4, 8, 16, 32, 64, 128)))
    r = run("budget", "--at", "1h", "-o", tmp_path / "b.xlsx")
    assert r.returncode == 0 and (tmp_path / "b.xlsx").read_bytes()[:2] == b"PK"   # a zip: the workbook
    r = run("allan", allan_adev_csv, "-o", tmp_path / "s.toml")
    e = run("allan", allan_adev_csv, "--format", "toml")
    assert r.returncode == 0 and (tmp_path / "s.toml").read_text() == e.stdout and "[[sources]]" in e.stdout
    r = run("allan", allan_adev_csv, "-o", tmp_path / "s.json")
    assert r.returncode == 0 and "terms" in json.loads((tmp_path / "s.json").read_text())


@pytest.mark.parametrize("args, message", [
    (["budget", "--format", "md", "-o", "day.csv"], "--format md but -o day.csv names a .csv file: give --format csv"),
    (["budget", "--format", "csv", "-o", "day.JSON"], "--format csv but -o day.JSON names a .json file"),
    (["sweep", "--vary", "tuning.mistuning=1e-3", "--metric", "nav_error @ 1 h", "--format", "json", "-o", "g.csv"],
     "--format json but -o g.csv names a .csv file"),
    (["gate", "-o", "gate.csv"], "-o gate.csv names a .csv file, which this command does not write: expected a FILE "
                                 "ending in .md, .json (or --format)"),
    (["align", "-o", "a.xlsx"], "-o a.xlsx names a .xlsx file, which this command does not write"),
    (["budget", "-o", "b.toml"], "-o b.toml names a .toml file, which this command does not write"),
    # --format given, and a suffix naming a format the command does not write: refused too (wrote JSON to b.toml)
    (["budget", "--at", "1h", "--format", "json", "-o", "b.toml"],
     "--format json but -o b.toml names a .toml file: give a FILE that does not end in .toml"),
    (["tables", "--table", "1.1", "--format", "md", "-o", "t.json"], "--format md but -o t.json names a .json file"),
    (["align", "--format", "csv", "-o", "a.xlsx"], "--format csv but -o a.xlsx names a .xlsx file"),
    (["gate", "--format", "md", "-o", "g.csv"], "--format md but -o g.csv names a .csv file"),
])
def test_contradicting_suffix_is_refused_before_any_work(args, message, tmp_path):
    r = run(*args, cwd=tmp_path)
    assert r.returncode == 2 and r.stdout == "" and message in r.stderr, r.stderr
    assert list(tmp_path.iterdir()) == []


# each command that takes --plot beside -o, with cheap arguments, and its input file under a suffix that names
# no format (allan: a white-noise Allan deviation; align and filter: a copy of the default model)
PLOTTING = {
    "align": (["align", "m.ins", "--duration", "2min"], "m.ins"),
    "filter": (["filter", "m.ins", "--fix", "nav_error 100 m every 30 min", "--at", "1h"], "m.ins"),
    "allan": (["allan", "adev.rec"], "adev.rec"),
}


@pytest.mark.parametrize("name", PLOTTING)
def test_plot_beside_output_fails_before_either_is_written(name, tmp_path):
    """--plot into a missing folder, --plot naming the -o file, -o into a missing folder, onto a folder or onto
    the command's input: exit 2 before any work, neither file written, the option named (align wrote its
    document, then failed on the plot; filter and allan wrote the plot, then failed on the document)."""
    from errbudget.model.modelfile import resolve

    (tmp_path / "adev.rec").write_text("tau [s],adev [deg/h]\n" + "".join(f"{t},{0.12 / t ** 0.5!r}\n"
                                                                        for t in (1, 2, 4, 8, 16, 32, 64, 128)))
    (tmp_path / "m.ins").write_text(pathlib.Path(resolve(None).path).read_text())
    (tmp_path / "folder").mkdir()
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()}
    args, source = PLOTTING[name]
    cases = [(["-o", "out.md", "--plot", "missing/p.png"], "errbudget: --plot: cannot write 'missing/p.png' (no folder"),
             (["-o", "same.svg", "--plot", "same.svg"], "-o and --plot name the same file 'same.svg'"),
             (["-o", "missing/out.md", "--plot", "p.png"], "errbudget: output: cannot write 'missing/out.md' (no folder"),
             (["-o", "folder", "--plot", "p.png"], "errbudget: output: cannot write 'folder': expected a file name"),
             (["-o", source, "--plot", "p.png"], f"errbudget: output: cannot write '{source}': it is an input"),
             (["-o", "out.md", "--plot", "p.pdf"], "errbudget: --plot: expected a file ending in .png or .svg")]
    for extra, message in cases:
        r = run(*args, *extra, cwd=tmp_path)
        assert r.returncode == 2 and r.stdout == "" and message in r.stderr, (extra, r.stderr)
        assert {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()} == before, extra
        assert list((tmp_path / "folder").iterdir()) == []
    r = run(*args, "-o", "out.md", "--plot", "p.png", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "out.md").stat().st_size > 0 and (tmp_path / "p.png").read_bytes()[:4] == b"\x89PNG"
