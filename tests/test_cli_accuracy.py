"""The component-accuracy commands (tables, allocate, sweep, plot) on the command line.

Exit codes, stdout and stderr separately; bad input exits 2 with a one-line message and no output file.
Cases run in-process: through click's ``CliRunner`` on the command group (``run``, clihelpers.py) or
through the console entry point ``cli.main`` (``invoke``). The installed script runs each command
once in test_script_smoke.py; ``errbudget report`` runs as a subprocess in test_publish.py.
"""

import csv
import io
import json
import re

import pytest

from clihelpers import run


class Result:
    def __init__(self, returncode, stdout, stderr):
        self.returncode, self.stdout, self.stderr = returncode, stdout, stderr


@pytest.fixture
def invoke(capsys, monkeypatch):
    """Run ``errbudget ARGS`` in-process through cli.main (the console entry point)."""
    from errbudget.cli import main

    def _invoke(*args, cwd=None):
        if cwd is not None:
            monkeypatch.chdir(cwd)
        capsys.readouterr()
        with pytest.raises(SystemExit) as exc:
            main(list(args))
        out = capsys.readouterr()
        return Result(exc.value.code, out.out, out.err)

    return _invoke


def test_tables_csv_stdout():
    r = run("tables", "--table", "1.2", "--format", "csv")
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""
    rows = list(csv.DictReader(io.StringIO(r.stdout)))
    assert len(rows) == 7 and float(rows[0]["h [m]"]) == pytest.approx(1e-4 / 6.4e6, rel=1e-15, abs=0)


def test_tables_out_dir(tmp_path, invoke):
    r = invoke("tables", "--table", "1.1", "--table", "1.2", "--out-dir", str(tmp_path), "--format", "md")
    assert r.returncode == 0, r.stderr
    assert r.stdout == "" and "wrote 2 files" in r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["table_1_1.md", "table_1_2.md"]
    assert "| " in (tmp_path / "table_1_2.md").read_text()


@pytest.mark.parametrize("args, message", [
    (("tables", "--format", "csv"), "CSV on stdout holds one table"),
    (("tables", "--table", "9.9"), "unknown table '9.9'"),
])
def test_tables_usage_errors(args, message, invoke):
    r = invoke(*args)
    assert r.returncode == 2 and r.stdout == ""
    assert message in r.stderr


def test_allocate_json(tmp_path):
    out = tmp_path / "a.json"
    r = run("allocate", "type1-paper", "--require", "nav_error <= 1 nmi @ 1 h", "--param", "tuning.mistuning",
            "--weights", "gyro unbalance=2", "--format", "json", "-o", str(out))
    assert r.returncode == 0, r.stderr
    assert r.stdout == "" and r.stderr == ""
    data = json.loads(out.read_text())
    assert data["requirement"] == "nav_error <= 1 nmi @ 1 h"
    assert [p["name"] for p in data["params"]] == ["tuning.mistuning"]
    assert data["params"][0]["max"] > data["params"][0]["value"] == 0.001
    assert data["predicted_allocated_rad"] == pytest.approx(data["limit_rad"], rel=1e-6, abs=0)


def test_allocate_markdown_stdout(invoke):
    r = invoke("allocate", "--require", "nav_error <= 30 arcsec @ 30 min")
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("# Component accuracy: type1-paper") and r.stderr == ""


@pytest.mark.parametrize("args, message", [
    (("allocate", "--require", "nav_error < 1 nmi"), "--require: expected 'OUTPUT <= VALUE @ TIME"),
    (("allocate", "--require", "north <= 1 nmi @ 1 h"), "unknown output 'north'"),
    (("allocate", "--require", "nav_error <= 1 nmi @ 1 h", "--weights", "nobody=1"), "weights: no source 'nobody'"),
    (("allocate", "--require", "nav_error <= 1 nmi @ 1 h", "--param", "tuning.nothing"), "tuning.nothing: unknown"),
])
def test_allocate_bad_input_exit_2_no_file(tmp_path, args, message, invoke):
    out = tmp_path / "out.md"
    r = invoke(*args, "-o", str(out))
    assert r.returncode == 2, r.stderr
    assert r.stdout == ""
    assert message in r.stderr, r.stderr
    if "Missing" not in message:
        assert len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert list(tmp_path.iterdir()) == []


def test_sweep_csv():
    r = run("sweep", "type2-paper", "--vary", "tuning.lag=0.8 s,8 s", "--metric", "nav_error @ 1 h", "--format", "csv")
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""
    rows = list(csv.DictReader(io.StringIO(r.stdout)))
    assert [float(x["tuning_lag [s]"]) for x in rows] == [0.8, 8.0]
    assert all(float(x["nav_error_at_1_h [rad]"]) > 0 for x in rows)


def test_sweep_two_windows_of_one_output_are_two_columns():
    # each window named by its window, each the value of that metric swept alone (they once shared a name,
    # and the first column was silently overwritten by the second)
    both = run("sweep", "type1-paper", "--vary", "tuning.mistuning=1e-3,1e-2", "--metric", "peak nav_error over 0..6 h",
               "--metric", "peak nav_error over 0..17 min", "--format", "csv")
    assert both.returncode == 0, both.stderr
    rows = list(csv.DictReader(io.StringIO(both.stdout)))
    for window, name in (("0..6 h", "peak_nav_error_over_0_s_to_6_h"), ("0..17 min", "peak_nav_error_over_0_s_to_17_min")):
        alone = run("sweep", "type1-paper", "--vary", "tuning.mistuning=1e-3,1e-2", "--metric",
                    f"peak nav_error over {window}", "--format", "csv")
        assert [r[f"{name} [rad]"] for r in rows] == [r["peak_nav_error [rad]"] for r in csv.DictReader(io.StringIO(alone.stdout))]
        assert [r[f"{name}_time [s]"] for r in rows] == [r["peak_nav_error_time [s]"]
                                                         for r in csv.DictReader(io.StringIO(alone.stdout))]
    assert float(rows[0]["peak_nav_error_over_0_s_to_6_h [rad]"]) > float(rows[0]["peak_nav_error_over_0_s_to_17_min [rad]"])


@pytest.mark.parametrize("args, message", [
    (("--vary", "tuning.lag=8", "--metric", "nav_error @ 1 h"), "tuning.lag: expected 's'"),
    (("--vary", "tuning.lag=8 s", "--metric", "nav_error at 1 h"), "metric: expected 'OUTPUT @ TIME'"),
    (("--vary", "tuning.lag=8 s", "--metric", "nav_error @ 1 h", "--metric", "nav_error @ 60 min"),
     "metric: expected each metric once, found 'nav_error @ 1 h' and 'nav_error @ 60 min'"),
])
def test_sweep_bad_input(tmp_path, args, message, invoke):
    out = tmp_path / "s.csv"
    r = invoke("sweep", *args, "-o", str(out))
    assert r.returncode == 2 and r.stdout == ""
    assert message in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert list(tmp_path.iterdir()) == []


def test_plot_svg(tmp_path):
    out = tmp_path / "b.svg"
    r = run("plot", "type1-paper", "-o", str(out), "--until", "2h", "--log", "--require", "nav_error <= 1 nmi @ 1 h")
    assert r.returncode == 0, r.stderr
    assert r.stdout == "" and r.stderr == ""
    assert out.read_text().lstrip().startswith("<?xml")


def test_plot_horizontal_requirement(tmp_path):
    out = tmp_path / "h.svg"
    r = run("plot", "type2-3axis", "-o", str(out), "--until", "6h", "--require", "horizontal CEP95 <= 3 nmi @ 4 h")
    assert r.returncode == 0 and r.stdout == "" and r.stderr == "", r.stderr
    plain = tmp_path / "p.svg"
    assert run("plot", "type2-3axis", "-o", str(plain), "--until", "6h", "--no-requirements").returncode == 0
    height = [float(re.search(r'<svg[^>]* height="([\d.]+)pt"', f.read_text())[1]) for f in (out, plain)]
    assert height[0] - height[1] == pytest.approx(2.8 * 72 + 0.2 * 72, abs=0.01)   # a panel, a legend row


def _plotted(monkeypatch, invoke, *args):
    """The requirement lines of the figure ``errbudget plot ARGS`` draws (not rendered): label -> limit."""
    from errbudget.render import plot

    figures = []
    monkeypatch.setattr(plot, "render_figure", lambda fig, fmt: figures.append(fig) or b"")
    r = invoke("plot", *args, "-o", "x.png", "--until", "2h")
    assert r.returncode == 0 and r.stderr == "", r.stderr
    return {line.get_label(): line.get_ydata()[0] for ax in figures[0].axes for line in ax.get_lines()
            if line.get_label().startswith("requirement ")}


def test_plot_draws_the_model_files_requirements(tmp_path, monkeypatch, invoke):
    """By default the model file's [[requirements]] (type2-paper: 1 nmi @ 1 h, 4 nmi @ 4 h and 3 arcmin at
    3 sigma, at their limits in arcsec by hand); --require replaces them; --no-requirements draws none."""
    monkeypatch.chdir(tmp_path)
    arcsec_per_nmi = 1852.0 / 6.4e6 * 180 * 3600 / 3.141592653589793
    drawn = _plotted(monkeypatch, invoke, "type2-paper")
    assert sorted(drawn.values()) == pytest.approx(sorted([arcsec_per_nmi, 4 * arcsec_per_nmi, 60.0]))
    assert any("(limit / k)" in label for label in drawn)
    drawn = _plotted(monkeypatch, invoke, "type2-paper", "-r", "nav_error <= 2 nmi @ 1 h")
    assert list(drawn.values()) == pytest.approx([2 * arcsec_per_nmi])
    assert _plotted(monkeypatch, invoke, "type2-paper", "--no-requirements") == {}


@pytest.mark.parametrize("args, message", [
    (("-o", "x.png", "--require", "horizontal CEP50 <= 1 nmi @ 1 h"), "needs a three-axis model"),
    (("-o", "x.png", "--require", "nav_error <= 1 nmi @ 1 h", "--no-requirements"), "contradict"),
    (("-o", "x.pdf"), "expected a file ending in .png or .svg"),
    (("-o", "x.png", "--until", "2 kg"), "--until"),
    (("-o", "x.png", "--require", "nav_error <= 1 kg @ 1 h"), "--require"),
])
def test_plot_bad_input(tmp_path, args, message, invoke):
    r = invoke("plot", *args, cwd=tmp_path)
    assert r.returncode == 2 and r.stdout == ""
    assert message in r.stderr, r.stderr
    assert list(tmp_path.iterdir()) == []


def test_bad_requirement_one_line(tmp_path):
    out = tmp_path / "out.json"
    r = run("allocate", "--require", "nav_error <= 1 kg @ 1 h", "--format", "json", "-o", str(out))
    assert r.returncode == 2 and r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("errbudget: --require: expected 'rad' or 'm'"), r.stderr
    assert list(tmp_path.iterdir()) == []


def test_help_has_examples(invoke):
    for cmd in ("tables", "allocate", "sweep", "plot", "report"):
        r = invoke(cmd, "--help")
        assert r.returncode == 0 and "Example" in r.stdout and f"errbudget {cmd}" in r.stdout, cmd
