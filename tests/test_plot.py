"""Plots: PNG and SVG files exist, are deterministic, and bad input leaves no file."""

import sys

import numpy as np
import pytest

from errbudget.analysis.budget import run_budget
from errbudget.errors import InputError
from errbudget.model.modelfile import resolve
from errbudget.render.plot import budget_figure, plot_budget, plot_format, plot_model, plot_times
from errbudget.model.requirements import parse_requirement


@pytest.fixture(scope="module")
def result():
    return run_budget(resolve("type1-paper"), plot_times(4 * 3600.0, 60))


def test_png_and_svg_deterministic(tmp_path, result):
    req = parse_requirement("nav_error <= 1 nmi @ 1 h")
    for suffix in (".png", ".svg"):
        a, b = tmp_path / f"a{suffix}", tmp_path / f"b{suffix}"
        plot_budget(result, a, requirement=req)
        plot_budget(result, b, requirement=req)
        assert a.stat().st_size > 1000
        assert a.read_bytes() == b.read_bytes()
    assert tmp_path.joinpath("a.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    svg = tmp_path.joinpath("a.svg").read_text()
    assert "<svg" in svg and "Date" not in svg


def test_figure_content(result):
    fig = budget_figure(result, log=True, requirement=parse_requirement("nav_error <= 2 nmi @ 2 h, 3 sigma"))
    ax = fig.axes[0]
    labels = [line.get_label() for line in ax.get_lines()]
    assert [t.get_text() for t in fig.legends[0].get_texts()][-2] == "total (rss)"
    assert "total (rss)" in labels and any(lab.startswith("gyro unbalance") for lab in labels)
    assert any("requirement" in lab and "limit / k" in lab for lab in labels)
    assert ax.get_xscale() == "log" and ax.get_yscale() == "log"
    assert ax.get_xlabel() == "time [h]" and "[arcsec]" in ax.get_ylabel()
    total = [line for line in ax.get_lines() if line.get_label() == "total (rss)"][0]
    assert np.allclose(total.get_xdata(), result.times / 3600.0)


def test_plot_model_small(tmp_path):
    out = tmp_path / "m.png"
    plot_model(resolve("type2-paper"), out, until=3600.0, points=20)
    assert out.exists()


@pytest.mark.parametrize("path", ["plot.pdf", "plot", "-"])
def test_bad_suffix(tmp_path, path):
    with pytest.raises(InputError, match="expected a file ending in .png or .svg"):
        plot_format(path)


def test_bad_requirement_output_leaves_no_file(tmp_path):
    out = tmp_path / "x.png"
    with pytest.raises(InputError, match="unknown output"):
        plot_model(resolve("type1-paper"), out, until=3600.0, requirement=parse_requirement("north <= 1 m @ 1 h"))
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_matplotlib_not_imported_by_budget():
    # the library imports matplotlib only when plotting
    import subprocess

    code = "import errbudget.analysis.budget, errbudget.render.plot, sys; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
