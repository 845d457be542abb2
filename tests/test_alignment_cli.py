"""``errbudget align`` on the command line, in-process (clihelpers.run); the real script in test_script_smoke.py."""

from __future__ import annotations

import json
import pathlib
import pytest

from clihelpers import run

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_align_json_shape():
    p = run("align", str(ROOT / "models" / "type2-paper.toml"), "--duration", "3min", "--format", "json")
    assert p.returncode == 0, p.stderr
    doc = json.loads(p.stdout)
    assert len(doc["times_s"]) == 181 and doc["times_s"][-1] == 180.0
    assert set(doc["std_rad"]) == {"tilt_x", "tilt_y", "azimuth"}
    assert doc["gyrocompass"]["stable"] is True
    assert all(len(pole) == 2 and pole[0] < 0 for pole in doc["gyrocompass"]["poles_per_s"])
    assert p.stderr == ""


def test_align_markdown_to_file_atomically(tmp_path):
    out = tmp_path / "align.md"
    p = run("align", "--method", "all", "--duration", "2min", "-o", str(out))
    assert p.returncode == 0, p.stderr
    assert p.stdout == ""
    text = out.read_text()
    assert "Classical gyrocompass loop" in text and "Coarse alignment (gtsam)" in text


@pytest.mark.parametrize("args, code, text", [
    (("align", "--duration", "1 Hz"), 2, "--duration"),
    (("align", "--method", "magic"), 2, "magic"),
    (("align", "--duration", "0.1 s"), 2, "duration"),
    (("align", "--duration", "1min", "--plot", "x.pdf"), 2, "expected a file ending in .png or .svg"),
])
def test_align_usage_errors_exit_2(args, code, text, tmp_path):
    out = tmp_path / "x.json"
    p = run(*args, "-o", str(out))
    assert p.returncode == code
    assert text in p.stderr
    assert not out.exists()


def test_bad_alignment_section_is_an_input_error(tmp_path):
    text = (ROOT / "models" / "type2-3axis.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace('duration = "15 min"', 'duration = "15 Hz"', 1))
    p = run("align", str(bad))
    assert p.returncode == 2
    assert "alignment.duration" in p.stderr and p.stdout == ""


def test_coarse_json_to_stdout_dash():
    p = run("align", "type2-3axis", "--method", "coarse", "--duration", "1min", "--format", "json", "-o", "-")
    assert p.returncode == 0, p.stderr
    doc = json.loads(p.stdout)
    assert "coarse" in doc and "simulation" not in doc
    assert doc["coarse"]["std_rad"]["azimuth"] > doc["coarse"]["std_rad"]["tilt_x"]


def test_align_plot_draws_the_kalman_and_classical_sd(tmp_path, monkeypatch):
    """--plot draws the azimuth SD of the JSON document (the same run), in arcsec, for any --method; an SVG
    twice is the same bytes."""
    from errbudget.render import alignment_plot

    svgs = [tmp_path / "a.svg", tmp_path / "b.svg"]
    for svg in svgs:
        p = run("align", "type2-3axis", "--duration", "2min", "--format", "json", "--plot", str(svg))
        assert p.returncode == 0, p.stderr
    assert svgs[0].read_bytes() == svgs[1].read_bytes() and b"<svg" in svgs[0].read_bytes()
    doc = json.loads(p.stdout)
    figures = []
    monkeypatch.setattr(alignment_plot, "render_figure", lambda fig, fmt: figures.append(fig) or b"")
    assert run("align", "type2-3axis", "--duration", "2min", "--method", "coarse", "--plot",
               str(tmp_path / "b.png")).returncode == 0
    lines = {line.get_label(): line for line in figures[0].axes[0].get_lines()}
    drawn = lines["Kalman azimuth"].get_ydata()
    assert drawn == pytest.approx([v * 180 * 3600 / 3.141592653589793 for v in doc["std_rad"]["azimuth"][1:]])
    assert "classical azimuth" in lines
