"""Before/after byte comparison of every command's output on the shipped models.

A restructuring must not change a single output byte. This script runs every command of the CLI
(in one process, through click's test runner, with ``--quiet``) on every shipped model and writes
each run's stdout and exit code, and every file it wrote, into a folder::

    python benchmarks/compare_outputs.py snapshot OUT_BEFORE      # on the old tree
    python benchmarks/compare_outputs.py snapshot OUT_AFTER       # on the new tree
    python benchmarks/compare_outputs.py compare OUT_BEFORE OUT_AFTER

``compare`` lists every file that differs or exists on one side only and exits 1 if any does.
Which tree runs is the one first on ``sys.path``: run it from the checkout with
``PYTHONPATH=$PWD``. Provenance blocks carry the package version and the model file's path and hash,
written with the checkout's root as ``<root>``; nothing carries a date (JUnit's wall-clock ``time``
attributes are written as ``<t>``).
"""
from __future__ import annotations

import os
import pathlib
import re
import shutil
import sys
import tempfile
import zipfile

#: The checkout whose package runs (paths in provenance blocks are written relative to it).
ROOT = pathlib.Path(__file__).resolve().parents[1]
MODELS = ["type1-paper", "type2-paper", "type1-3axis", "type2-3axis", "type1-3axis-wgs84"]
THREE_AXIS = {"type1-3axis", "type2-3axis", "type1-3axis-wgs84"}


def commands(work: pathlib.Path) -> list[tuple[str, list[str]]]:
    """(name, argv) of every run; ``{work}`` is a scratch folder for files a command writes."""
    runs: list[tuple[str, list[str]]] = []
    for m in MODELS:
        pos = "north" if m in THREE_AXIS else "nav_error"
        runs += [
            (f"validate-{m}", ["validate", m]),
            (f"budget-md-{m}", ["budget", m]),
            (f"budget-csv-{m}", ["budget", m, "--every", "10min", "--until", "6h", "--format", "csv"]),
            (f"budget-json-{m}", ["budget", m, "--at", "1h,5061s,24h", "--format", "json"]),
            (f"budget-xlsx-{m}", ["budget", m, "--at", "1h,4h", "-o", str(work / f"budget-{m}.xlsx")]),
            (f"budget-aligned-{m}", ["budget", m, "--aligned", "--at", "1h,4h", "--format", "csv"]),
            (f"allocate-{m}", ["allocate", m, "--require", f"{pos} <= 1 nmi @ 4 h"]),
            (f"allocate-json-{m}", ["allocate", m, "--require", f"{pos} <= 1 nmi @ 4 h", "--format", "json"]),
            (f"sweep-{m}", ["sweep", m, "--vary", "tuning.mistuning=1e-3,2e-3", "--metric",
                            f"peak {pos} over 0..2 h", "--metric", f"{pos} @ 1 h", "--format", "csv",
                            "--workers", "1"]),
            (f"plot-{m}", ["plot", m, "--until", "6h", "-o", str(work / f"plot-{m}.png")]),
            (f"align-{m}", ["align", m, "--method", "all", "--format", "json"]),
            (f"filter-{m}", ["filter", m, "--fix", f"{pos} 100 m every 30 min", "--at", "1h,2h,3h",
                             "--format", "csv"]),
            (f"montecarlo-{m}", ["montecarlo", m, "--runs", "40", "--seed", "7", "--at", "1h,2h",
                                 "--format", "json", "--workers", "1"]),
            (f"gate-{m}", ["gate", m, "--require", f"{pos} <= 1 nmi @ 1 h", "--format", "json",
                           "--junit", str(work / f"gate-{m}.xml")]),
        ]
    runs += [
        ("gate-all", ["gate", *[f"models/{m}.toml" for m in MODELS], "--format", "json"]),
        ("tables", ["tables"]),
        ("tables-csv", ["tables", "--format", "csv", "--out-dir", str(work / "tables")]),
        ("allan-md", ["allan", str(work / "rate.csv"), "--sample-rate", "10"]),
        ("allan-json", ["allan", str(work / "rate.csv"), "--sample-rate", "10", "--format", "json",
                        "--plot", str(work / "allan.png")]),
        ("diff", ["diff", str(work / "a.json"), str(work / "b.json"), "--format", "json"]),
        ("report", ["report", "--out-dir", str(work / "reports")]),
    ]
    return runs


def snapshot(out: pathlib.Path) -> None:
    """Run every command and write its exit code, stdout and written files under ``out``."""
    from click.testing import CliRunner

    from errbudget.cli import cli

    out.mkdir(parents=True, exist_ok=True)
    work = pathlib.Path(tempfile.mkdtemp(prefix="errbudget-compare-"))
    runner = CliRunner()
    env = {"ERRBUDGET_CACHE_DIR": ""}
    # a seeded gyro record (white rate noise and a random walk of rate) for allan
    import numpy as np

    rng = np.random.default_rng(20261225)
    rate = 1e-3 * rng.standard_normal(20000) + np.cumsum(1e-6 * rng.standard_normal(20000))
    (work / "rate.csv").write_text("rate [deg/h]\n" + "\n".join(repr(float(x)) for x in rate) + "\n")
    # the two budgets diff compares
    for name, args in (("a", ["budget", "type1-paper", "--at", "1h,4h", "--format", "json"]),
                       ("b", ["budget", "type2-paper", "--at", "1h,4h", "--format", "json"])):
        r = runner.invoke(cli, ["-q", *args], env=env)
        (work / f"{name}.json").write_text(r.stdout)
    for name, args in commands(work):
        r = runner.invoke(cli, ["-q", *args], env=env)
        text = r.stdout.replace(str(work), "<work>").replace(str(ROOT), "<root>")
        (out / f"{name}.out").write_text(f"exit {r.exit_code}\n{text}")
        if r.exit_code not in (0, 1):
            print(f"{name}: exit {r.exit_code}: {r.stderr[-400:]}", file=sys.stderr)
    for path in sorted(work.rglob("*")):
        if path.is_file() and path.name not in ("a.json", "b.json", "rate.csv"):
            dest = out / "files" / path.relative_to(work)
            if path.suffix == ".xlsx":  # a zip: its members, which hold the paths, compared one by one
                with zipfile.ZipFile(path) as z:
                    members = {n: z.read(n) for n in z.namelist()}
            else:
                members = {"": path.read_bytes()}
            if path.suffix == ".xml":  # JUnit carries the run's wall-clock times: the one thing not its output
                members = {"": re.sub(rb'time="[0-9.]+"', b'time="<t>"', members[""])}
            for member, data in members.items():
                target = dest / member if member else dest
                target.parent.mkdir(parents=True, exist_ok=True)
                target.write_bytes(data.replace(str(work).encode(), b"<work>").replace(str(ROOT).encode(), b"<root>"))
    shutil.rmtree(work)


def compare(before: pathlib.Path, after: pathlib.Path) -> int:
    """Print every file that differs between two snapshots; 1 if any does."""
    names = {p.relative_to(before) for p in before.rglob("*") if p.is_file()}
    names |= {p.relative_to(after) for p in after.rglob("*") if p.is_file()}
    bad = 0
    for name in sorted(names):
        a, b = before / name, after / name
        if not a.exists() or not b.exists():
            print(f"only in {'after' if b.exists() else 'before'}: {name}")
            bad += 1
        elif a.read_bytes() != b.read_bytes():
            print(f"differs: {name}")
            bad += 1
    print(f"{len(names) - bad} of {len(names)} files identical")
    return 1 if bad else 0


def main(argv: list[str]) -> int:
    if len(argv) == 2 and argv[0] == "snapshot":
        os.environ["ERRBUDGET_CACHE_DIR"] = ""
        snapshot(pathlib.Path(argv[1]))
        return 0
    if len(argv) == 3 and argv[0] == "compare":
        return compare(pathlib.Path(argv[1]), pathlib.Path(argv[2]))
    print(__doc__, file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
