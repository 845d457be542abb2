"""Plots: PNG and SVG files exist, are deterministic, and bad input leaves no file."""

import sys

import numpy as np
import pytest

from errbudget.engine.budget import run_budget
from errbudget.errors import InputError
from errbudget.model.modelfile import resolve
from errbudget.render.plot import budget_figure, plot_budget, plot_format, plot_times
from errbudget.report import plot_model
from errbudget.model.requirements import parse_requirement


@pytest.fixture(scope="module")
def result():
    return run_budget(resolve("type1-paper"), plot_times(4 * 3600.0, 60))


def test_png_and_svg_deterministic(tmp_path, result):
    req = parse_requirement("nav_error <= 1 nmi @ 1 h")
    for suffix in (".png", ".svg"):
        a, b = tmp_path / f"a{suffix}", tmp_path / f"b{suffix}"
        plot_budget(result, a, requirements=(req,))
        plot_budget(result, b, requirements=(req,))
        assert a.stat().st_size > 1000
        assert a.read_bytes() == b.read_bytes()
    assert tmp_path.joinpath("a.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    svg = tmp_path.joinpath("a.svg").read_text()
    assert "<svg" in svg and "Date" not in svg


def test_figure_content(result):
    fig = budget_figure(result, log=True, requirements=(parse_requirement("nav_error <= 2 nmi @ 2 h, 3 sigma"),))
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
        plot_model(resolve("type1-paper"), out, until=3600.0,
                   requirements=(parse_requirement("north <= 1 m @ 1 h"),))
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_matplotlib_not_imported_by_budget():
    # the library imports matplotlib only when plotting
    import subprocess

    code = "import errbudget.engine.budget, errbudget.render.plot, sys; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def _drawn(monkeypatch, model, *requirements, until=8 * 3600.0, points=40):
    """The figure plot_model draws (not rendered), and the budget it drew."""
    from errbudget.render import plot

    figures = []
    monkeypatch.setattr(plot, "render_figure", lambda fig, fmt: figures.append(fig) or b"")
    plot_model(model, "x.png", until=until, requirements=requirements, points=points)
    return figures[0], run_budget(model, plot_times(until, points))


def test_horizontal_requirement_has_a_panel_of_its_statistic(monkeypatch, tmp_path):
    """2DRMS against its closed form 2 sqrt(trace C) and CEP95 against QUADPACK's P(r) = 0.95, C the total
    north/east covariance of the budget (rad^2 times R_M, R_N of the WGS84 model); the limit line at the
    limit at TIME (a rate times its time)."""
    from scipy.integrate import quad

    from errbudget.engine.horizontal import position_radii

    monkeypatch.chdir(tmp_path)
    model = resolve("type1-3axis-wgs84")
    req = parse_requirement("horizontal 2DRMS <= 0.5 nmi/h @ 6 h")
    fig, budget = _drawn(monkeypatch, model, req)
    assert len(fig.axes) == 4 and fig.axes[-1].get_ylabel() == "horizontal 2DRMS [m]"
    idx = [budget.output_index("north"), budget.output_index("east")]
    r = np.asarray(position_radii(model))
    cov = budget.total_mean_square[:, idx][:, :, idx] * np.outer(r, r)
    lines = {line.get_label(): line for line in fig.axes[-1].get_lines()}
    drawn = lines["total horizontal 2DRMS"].get_ydata()
    np.testing.assert_allclose(drawn, 2 * np.sqrt(cov[:, 0, 0] + cov[:, 1, 1]), rtol=1e-12)
    rate = lines[f"requirement {req.text}"]
    hours, limit = np.asarray(rate.get_xdata()), np.asarray(rate.get_ydata())
    assert hours[-1] == pytest.approx(6.0) and limit[-1] == pytest.approx(0.5 * 1852.0 * 6)   # 0.5 nmi/h at 6 h
    np.testing.assert_allclose(limit, 0.5 * 1852.0 * hours, rtol=1e-12)                    # through the origin
    assert f"requirement {req.text}" in [t.get_text() for t in fig.legends[0].get_texts()]

    fig, _ = _drawn(monkeypatch, model, parse_requirement("horizontal CEP95 <= 3 nmi @ 4 h"))
    drawn = {line.get_label(): line for line in fig.axes[-1].get_lines()}["total horizontal CEP95"].get_ydata()
    for k in (3, 17, 39):
        lam = np.linalg.eigvalsh(cov[k])
        rho = lambda phi: lam[0] * np.cos(phi) ** 2 + lam[1] * np.sin(phi) ** 2   # noqa: E731
        p, _ = quad(lambda phi: 1 - np.exp(-drawn[k] ** 2 / (2 * rho(phi))), 0, np.pi, epsabs=1e-13, epsrel=1e-12)
        assert p / np.pi == pytest.approx(0.95, abs=1e-9), k


def test_requirement_on_a_later_panel_is_in_the_legend(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    req = parse_requirement("east <= 2 nmi @ 4 h")
    fig, _ = _drawn(monkeypatch, resolve("type1-3axis"), req)
    assert len(fig.axes) == 3          # three outputs (the metre axes are theirs), no horizontal panel
    assert f"requirement {req.text}" in [t.get_text() for t in fig.legends[0].get_texts()]


def test_several_requirements_each_on_its_panel(monkeypatch, tmp_path):
    """Each requirement on its output's panel at its limit in arcsec (nmi over the sphere's radius, by
    hand), a panel per horizontal statistic (two CEP95 share one), all in the legend."""
    monkeypatch.chdir(tmp_path)
    model = resolve("type1-3axis")
    texts = ["north <= 1 nmi @ 1 h", "east <= 6 arcmin @ 2 h, 3 sigma", "horizontal CEP95 <= 3 nmi @ 4 h",
             "horizontal 2DRMS <= 4 nmi @ 6 h", "horizontal CEP95 <= 2 nmi @ 2 h"]
    reqs = [parse_requirement(t) for t in texts]
    fig, budget = _drawn(monkeypatch, model, *reqs)
    assert len(fig.axes) == 3 + 2
    assert [ax.get_ylabel() for ax in fig.axes[3:]] == ["horizontal CEP95 [m]", "horizontal 2DRMS [m]"]

    def limits(ax):
        return {line.get_label()[len("requirement "):]: line.get_ydata()[0] for line in ax.get_lines()
                if line.get_label().startswith("requirement ")}

    arcsec = 180 * 3600 / np.pi
    north, east = (fig.axes[budget.output_index(o)] for o in ("north", "east"))
    assert limits(north) == pytest.approx({texts[0]: 1852.0 / model.earth.radius * arcsec})
    assert limits(east) == pytest.approx({f"{texts[1]} (limit / k)": 6 * 60 / 3})
    assert limits(fig.axes[3]) == pytest.approx({texts[2]: 3 * 1852.0, texts[4]: 2 * 1852.0})
    assert limits(fig.axes[4]) == pytest.approx({texts[3]: 4 * 1852.0})
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert all(any(label.startswith(f"requirement {t}") for label in legend) for t in texts)


def test_requirements_differ_in_style_and_a_later_one_says_so(monkeypatch, tmp_path):
    """Two requirements on one panel have different line styles; one whose time is after the plot's end has
    no marker (it was clipped, or stretched a log axis) and says so in its label."""
    monkeypatch.chdir(tmp_path)
    early, late = parse_requirement("nav_error <= 1 nmi @ 1 h"), parse_requirement("nav_error <= 4 nmi @ 4 h")
    fig, _ = _drawn(monkeypatch, resolve("type1-paper"), early, late, until=2 * 3600.0, points=20)
    lines = {line.get_label(): line for line in fig.axes[0].get_lines()}
    first, second = lines[f"requirement {early.text}"], lines[f"requirement {late.text} (its time is after the plot's 2 h)"]
    assert first.get_linestyle() != second.get_linestyle()
    markers = [line for line in fig.axes[0].get_lines() if line.get_marker() == "v"]
    assert [m.get_xdata()[0] for m in markers] == [1.0]
    # styles are counted per panel: two north requirements differ though an east one comes between them
    reqs = [parse_requirement(t) for t in ("north <= 1 nmi @ 1 h", "east <= 2 nmi @ 1 h", "east <= 3 nmi @ 1 h",
                                           "east <= 4 nmi @ 1 h", "azimuth <= 1 deg @ 1 h", "north <= 3 nmi @ 1 h")]
    fig, _ = _drawn(monkeypatch, resolve("type1-3axis"), *reqs, until=2 * 3600.0, points=20)
    for ax in fig.axes:
        styles = [line.get_linestyle() for line in ax.get_lines() if line.get_label().startswith("requirement ")]
        assert len(set(styles)) == len(styles), styles
