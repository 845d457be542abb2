"""Issue 28, "what a navigation engineer trips on": messages, options and tables, each on a model written
here (not a shipped one), checked through the command line."""

from __future__ import annotations

import json
import math
import pathlib

import numpy as np
import pytest

from clihelpers import run
from modelhelpers import model_text

ROOT = pathlib.Path(__file__).resolve().parents[1]
SHIPPED = sorted(p.stem for p in (ROOT / "models").glob("*.toml"))

#: A 52 deg type-1 platform with one random-constant drift and a white drift (a new user's model).
PLATFORM52 = model_text(
    "type1", name="platform52",
    sources=[{"name": "drift", "acts_on": "float_torque", "kind": "random_constant", "value": "0.01 deg/h"},
             {"name": "noise", "acts_on": "float_torque", "kind": "white", "value": "0.002 deg/sqrt(h)"}],
    earth={"latitude": "52 deg"})

#: The same platform with an [alignment] section and only a white drift: no bias sets a limit.
NOBIAS = model_text(
    "type1", name="nobias",
    sources=[{"name": "noise", "acts_on": "float_torque", "kind": "white", "value": "0.001 deg/sqrt(h)"}],
    earth={"latitude": "52 deg"},
    alignment={"duration": "10 min", "measurement_interval": "10 s", "initial_tilt_sd": "1 deg",
               "initial_azimuth_sd": "5 deg", "gyrocompass_coupling": 30, "damping_time_constant": "1500 s"})


@pytest.fixture
def platform(tmp_path):
    path = tmp_path / "platform52.toml"
    path.write_text(PLATFORM52)
    return path


def budget_json(tmp_path, model, name, *extra):
    out = tmp_path / name
    r = run("-q", "budget", model, "--at", "1h,2h", "--format", "json", "-o", out, *extra)
    assert r.returncode == 0, r.stderr
    return out


# ----------------------------------------------------------------------------- --tolerance 5


def test_diff_bare_tolerance_above_one_is_refused(tmp_path, platform):
    old = budget_json(tmp_path, platform, "old.json")
    r = run("diff", old, old, "--tolerance", "5")
    assert r.returncode == 2 and r.stdout == ""
    assert "--tolerance" in r.stderr and "'5%'" in r.stderr and "'0.05'" in r.stderr
    # 1 (100 %) and a percentage above 100 stay allowed
    assert run("diff", old, old, "--tolerance", "1").returncode == 0
    assert run("diff", old, old, "--tolerance", "150%").returncode == 0


def test_gate_bare_tolerance_above_one_is_refused(tmp_path, platform):
    baseline = tmp_path / "b.json"
    req = ("--require", "nav_error <= 10 nmi @ 2 h")
    assert run("-q", "gate", platform, *req, "--format", "json", "-o", baseline).returncode == 0
    r = run("gate", platform, *req, "--baseline", baseline, "--tolerance", "5")
    assert r.returncode == 2 and "'5%'" in r.stderr and "'0.05'" in r.stderr
    assert run("-q", "gate", platform, *req, "--baseline", baseline, "--tolerance", "0.05").returncode == 0


# ----------------------------------------------------------------------------- global flags after the command


def test_quiet_and_verbose_after_the_command(platform):
    loud = run("budget", platform, "--at", "1h")
    assert loud.returncode == 0 and "earth.latitude" in loud.stderr        # the note, see below
    quiet = run("budget", platform, "--at", "1h", "-q")
    assert quiet.returncode == 0 and quiet.stderr == "" and quiet.stdout == loud.stdout
    verbose = run("budget", "--verbose", platform, "--at", "1h")
    assert verbose.returncode == 0 and "loaded model 'platform52'" in verbose.stderr
    assert verbose.stdout == loud.stdout
    both = run("budget", platform, "-q", "--verbose")
    assert both.returncode == 2 and "exclude each other" in both.stderr
    # before the command as ever
    assert run("-q", "budget", platform, "--at", "1h").stderr == ""


# ----------------------------------------------------------------------------- unknown model


def test_unknown_model_lists_the_shipped_names():
    r = run("budget", "nosuchmodel")
    assert r.returncode == 2 and "nosuchmodel" in r.stderr
    assert len(SHIPPED) == 5 and all(name in r.stderr for name in SHIPPED)
    assert len(r.stderr.strip().splitlines()) == 1


# ----------------------------------------------------------------------------- latitude of a single-axis model


@pytest.mark.parametrize("command", [("budget", "--at", "1h"),
                                     ("gate", "--require", "nav_error <= 10 nmi @ 1 h"),
                                     ("allocate", "--require", "nav_error <= 1 nmi @ 1 h")])
def test_single_axis_latitude_note(platform, command):
    r = run(command[0], platform, *command[1:])
    assert r.returncode == 0, r.stderr
    notes = [line for line in r.stderr.splitlines() if "earth.latitude" in line]
    assert len(notes) == 1 and "single-axis" in notes[0] and notes[0].startswith("errbudget: ")
    assert "earth.latitude" not in run("-q", command[0], platform, *command[1:]).stderr


def test_three_axis_has_no_latitude_note():
    r = run("budget", "type1-3axis", "--at", "1h")
    assert r.returncode == 0 and "latitude" not in r.stderr


# ----------------------------------------------------------------------------- align's n/a


def test_align_says_why_there_is_no_settling_time(tmp_path):
    path = tmp_path / "nobias.toml"
    path.write_text(NOBIAS)
    r = run("align", path, "--method", "classical")
    assert r.returncode == 0, r.stderr
    assert "n/a s" not in r.stdout and "n/ax" not in r.stdout
    settle = next(line for line in r.stdout.splitlines() if line.startswith("- settling"))
    assert "none: no bias source" in settle
    speed = next(line for line in r.stdout.splitlines() if "speed-up" in line)
    assert "at none; no speed-up over the classical loop: no bias source sets an azimuth limit" in speed


# ----------------------------------------------------------------------------- validate: every error at once

#: Six independent mistakes: an unknown top-level key, a pendulum mass in seconds, a mistuning of 2, a
#: source with an unknown kind, one with a drift in hertz, and a requirement on an unknown output.
BROKEN = """name = "broken"
mechanisation = "type1"
colour = "blue"
[pendulum]
mass = "3 s"
[tuning]
mistuning = 2
[[sources]]
name = "a"
acts_on = "float_torque"
kind = "wobbly"
value = "0.01 deg/h"
[[sources]]
name = "b"
acts_on = "float_torque"
kind = "random_constant"
value = "1 Hz"
[[sources]]
name = "c"
acts_on = "float_torque"
kind = "random_constant"
value = "0.01 deg/h"
[[requirements]]
output = "altitude"
limit = "1 nmi"
time = "1 h"
"""


def test_validate_reports_every_independent_error(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text(BROKEN)
    r = run("validate", path)
    assert r.returncode == 2 and r.stdout == ""
    lines = r.stderr.strip().splitlines()
    fields = ["colour", "pendulum.mass", "tuning.mistuning", "sources.a.kind", "sources.b.value", "requirements"]
    assert len(lines) == len(fields), r.stderr
    for line, field in zip(lines, fields):
        assert line.startswith(f"errbudget: {path}: {field}"), (line, field)
    # each line is the message that file would give with only that mistake
    for line, field in zip(lines, fields):
        assert line.count("errbudget:") == 1
    # another command names the first and says that validate lists them all
    b = run("budget", path)
    assert b.returncode == 2 and len(b.stderr.strip().splitlines()) == 1
    assert b.stderr.startswith(f"errbudget: {path}: colour") and "5 more" in b.stderr and "validate" in b.stderr


def test_validate_one_error_is_one_line(tmp_path):
    path = tmp_path / "one.toml"
    path.write_text(PLATFORM52.replace('"0.01 deg/h"', '"0.01 deg"'))
    r = run("validate", path)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "more" not in r.stderr


# ----------------------------------------------------------------------------- tables

#: A marine three-axis INS at 45 deg on the WGS84 Earth, with datasheet numbers.
MARINE = model_text(
    "type2-3axis", name="marine",
    sources=[{"name": f"gyro {a} bias", "acts_on": "float_torque", "axis": a, "kind": "random_constant",
              "value": "0.003 deg/h"} for a in ("x", "y", "z")],
    earth={"model": "wgs84", "latitude": "45 deg"})


def test_three_axis_json_has_per_axis_radii_only(tmp_path):
    path = tmp_path / "marine.toml"
    path.write_text(MARINE)
    doc = json.loads(budget_json(tmp_path, path, "m.json").read_text())
    assert "radius_m" not in doc
    # R_M and R_N of WGS84 at 45 deg, written out: a (1 - e^2) / w^3 and a / w, w = sqrt(1 - e^2 sin^2 L)
    a, f = 6378137.0, 1 / 298.257223563
    e2 = f * (2 - f)
    w = math.sqrt(1 - e2 * 0.5)
    assert doc["radii_m"]["north"] == pytest.approx(a * (1 - e2) / w**3, rel=1e-12)
    assert doc["radii_m"]["east"] == pytest.approx(a / w, rel=1e-12)


def test_xlsx_azimuth_sheet_has_no_position_column(tmp_path):
    import openpyxl

    path = tmp_path / "marine.toml"
    path.write_text(MARINE)
    out = tmp_path / "m.xlsx"
    assert run("-q", "budget", path, "--at", "1h", "-o", out).returncode == 0
    wb = openpyxl.load_workbook(out)
    headers = {name: [c.value for c in wb[name][1]] for name in ("north", "east", "azimuth")}
    assert "position [m]" in headers["north"] and "position [m]" in headers["east"]
    assert "position [m]" not in headers["azimuth"] and "rms [arcsec]" in headers["azimuth"]


def test_diff_lists_changed_parameters_in_the_model_files_unit(tmp_path, platform):
    old = budget_json(tmp_path, platform, "old.json")
    changed = tmp_path / "changed.toml"
    changed.write_text(PLATFORM52.replace('"0.01 deg/h"', '"0.011 deg/h"').replace('"52 deg"', '"53 deg"'))
    new = budget_json(tmp_path, changed, "new.json")
    r = run("diff", old, new, "--tolerance", "50%")
    assert r.returncode == 0, r.stderr
    assert "0.01 deg/h" in r.stdout and "0.011 deg/h" in r.stdout       # as the file writes it
    assert "52 deg" in r.stdout and "53 deg" in r.stdout
    doc = json.loads(run("diff", old, new, "--tolerance", "50%", "--format", "json").stdout)
    p = next(p for p in doc["parameters"] if p["key"] == "sources.drift.value")
    assert p["file_unit"] == "deg/h" and p["old_in_file_unit"] == pytest.approx(0.01, rel=1e-12)
    assert p["new_in_file_unit"] == pytest.approx(0.011, rel=1e-12)
    assert p["old"] == pytest.approx(0.01 * math.pi / 180 / 3600, rel=1e-12) and p["unit"] == "rad/s"


# ----------------------------------------------------------------------------- --csv-dialect excel-de


def test_csv_dialect_excel_de(tmp_path, platform):
    import csv
    import io

    plain = run("-q", "budget", platform, "--at", "1h,2h", "--format", "csv")
    de = run("-q", "budget", platform, "--at", "1h,2h", "--format", "csv", "--csv-dialect", "excel-de")
    assert plain.returncode == de.returncode == 0, de.stderr
    rows = list(csv.reader(io.StringIO(plain.stdout)))
    rows_de = list(csv.reader(io.StringIO(de.stdout), delimiter=";"))
    assert rows_de[0] == rows[0]                                  # the same headers ("time [s]" keeps its dot-free text)
    assert len(rows_de) == len(rows) and all(len(r) == len(rows[0]) for r in rows_de)
    for row, row_de in zip(rows[1:], rows_de[1:]):
        for cell, cell_de in zip(row, row_de):
            try:
                number = float(cell)
            except ValueError:
                assert cell_de == cell                            # text stays as it is
            else:
                assert "." not in cell_de and float(cell_de.replace(",", ".")) == number   # the same double
    assert any("," in cell for row in rows_de[1:] for cell in row)
    # a file too, and the default is unchanged
    out = tmp_path / "b.csv"
    assert run("-q", "budget", platform, "--at", "1h,2h", "-o", out, "--csv-dialect", "excel-de").returncode == 0
    assert out.read_text() == de.stdout
    assert run("-q", "budget", platform, "--at", "1h,2h", "--format", "csv").stdout == plain.stdout
    bad = run("budget", platform, "--csv-dialect", "excel-fr")
    assert bad.returncode == 2 and "excel-de" in bad.stderr


def test_tables_csv_dialect_excel_de_reads_back_with_pandas(tmp_path):
    """tables takes --csv-dialect from the shared output options: read back with pandas in the German
    dialect (sep=';', decimal=','), every number is the double of the default CSV, in stdout, -o and --out-dir."""
    import io

    import pandas as pd

    plain = run("tables", "--table", "4.21", "--format", "csv")
    de = run("tables", "--table", "4.21", "--format", "csv", "--csv-dialect", "excel-de")
    assert plain.returncode == de.returncode == 0, de.stderr
    want = pd.read_csv(io.StringIO(plain.stdout))
    got = pd.read_csv(io.StringIO(de.stdout), sep=";", decimal=",")
    assert list(got.columns) == list(want.columns) and len(got) == len(want) > 0
    numeric = want.select_dtypes("number").columns
    assert len(numeric) > 3 and all(got[c].dtype.kind == "f" for c in numeric if want[c].dtype.kind == "f")
    pd.testing.assert_frame_equal(got, want, check_exact=True)
    assert "," in de.stdout.splitlines()[1] and "." not in de.stdout.splitlines()[1].split(";")[0]
    out = tmp_path / "t.csv"
    assert run("tables", "--table", "4.21", "-o", out, "--csv-dialect", "excel-de").returncode == 0
    assert out.read_text() == de.stdout
    assert run("tables", "--table", "4.21", "--out-dir", tmp_path / "d", "--format", "csv",
               "--csv-dialect", "excel-de").returncode == 0
    assert (tmp_path / "d" / "table_4_21.csv").read_text() == de.stdout


# ----------------------------------------------------------------------------- growth laws the docs state


def test_random_drift_grows_like_sqrt_three_halves_q_sqrt_t():
    """A white float torque of quality figure Q on a perfectly tuned type-1 loop. The nav error is
    eps(t) = int_0^t (1 - cos w (t - s)) q(s) ds (the Schuler loop's step response 1 - cos w t), so
    E eps^2 = Q^2 (3t/2 - 2 sin(w t)/w + sin(2 w t)/(4 w)): like Q^2 w^4 t^5 / 20 at first and
    (3/2) Q^2 t after many Schuler periods -- not the report's Q sqrt(t) (docs/errata.md)."""
    from errbudget.engine.budget import run_budget
    from modelhelpers import make

    m = make("type1", [{"name": "q", "acts_on": "float_torque", "kind": "white", "value": "0.001 deg/sqrt(h)"}],
             tuning={"mistuning": 0.0})
    q = 0.001 * math.pi / 180 / 60                        # rad/sqrt(s)
    w = math.sqrt(m.earth.gravity / m.earth.radius)
    times = [600.0, 3600.0, 24 * 3600.0, 48 * 3600.0]
    rms = run_budget(m, times).contributions[0].rms[:, 0]
    for t, got in zip(times, rms):
        assert got == pytest.approx(q * math.sqrt(1.5 * t - 2 * math.sin(w * t) / w + math.sin(2 * w * t) / (4 * w)),
                                    rel=1e-6)
    assert rms[0] == pytest.approx(q * w**2 * 600.0**2.5 / math.sqrt(20), rel=0.05)     # t^(5/2) at first
    assert rms[3] / (q * math.sqrt(times[3])) == pytest.approx(math.sqrt(1.5), rel=1e-3)  # not Q sqrt(t)


def test_readme_every_until_row_count(platform):
    r = run("-q", "budget", platform, "--every", "1min", "--until", "24h", "--format", "csv")
    rows = [line for line in r.stdout.splitlines()[1:] if line.split(",")[1] == "total"]
    assert len(rows) == 1440                                # 1 min, 2 min, ..., 24 h: no row at 0
    readme = (ROOT / "README.md").read_text()
    assert "is 1440 rows" in readme and "1441" not in readme


def test_docs_count_the_shipped_models():
    text = (ROOT / "docs" / "ci-gate.md").read_text()
    assert "all four shipped models" not in text
    assert "all five shipped models" in text and len(SHIPPED) == 5


# ----------------------------------------------------------------------------- the docs' claims on the filters

AZIMUTH_PRIOR = {"name": "initial azimuth", "acts_on": "initial_tilt", "axis": "z", "kind": "random_constant",
                 "value": "10 arcmin"}


def _azimuth_after_fixes(tmp_path, mechanisation, acts_on):
    path = tmp_path / f"{mechanisation}.toml"
    path.write_text(model_text(mechanisation, name="east-gyro", earth={"latitude": "45 deg"}, sources=[
        {"name": "gyro east", "acts_on": acts_on, "axis": "y", "kind": "random_constant", "value": "0.01 deg/h"},
        AZIMUTH_PRIOR]))
    r = run("-q", "filter", path, "--fix", "north,east 100 m every 1 h", "--at", "4h,24h",
            "--initial-velocity-sd", "10 m/s", "--format", "json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    after = {t: v for t, p, v in zip(doc["times_s"], doc["phases"], doc["total_rms_rad"]["azimuth"]) if p == "after"}
    return after[4 * 3600.0], after[24 * 3600.0]


def test_earth_rotation_separates_azimuth_from_east_drift_only_in_type1(tmp_path):
    # the gyrocompass limit sigma_eps / (Omega cos L) with the 10' prior: sigma_c sigma_psi / sqrt(sum of squares)
    sigma_c = 0.01 * math.pi / 180 / 3600 / (7.292115e-5 * math.cos(math.pi / 4))
    sigma_psi = 10 / 60 * math.pi / 180
    limit = sigma_c * sigma_psi / math.hypot(sigma_c, sigma_psi)
    four, day = _azimuth_after_fixes(tmp_path, "type2-3axis", "float_torque")     # Earth-fixed gyros
    assert four == pytest.approx(limit, rel=0.05) and day == pytest.approx(four, rel=0.15) and day > 0.8 * limit
    four, day = _azimuth_after_fixes(tmp_path, "type1-3axis", "float_torque_inertial")   # inertially fixed
    assert four < 0.2 * limit and day < 0.02 * limit


def test_tilt_bias_limit_needs_a_north_gyro_bias(tmp_path):
    alignment = {"duration": "2 h", "measurement_interval": "4 s", "initial_tilt_sd": "1 deg",
                 "initial_azimuth_sd": "5 deg", "gyrocompass_coupling": 30, "damping_time_constant": "1500 s"}
    friction = [{"name": f"friction {a}", "acts_on": "pendulum_torque", "axis": a, "kind": "random_constant",
                 "value": "50 dyn*cm"} for a in "xy"]

    def gyro(a):
        return {"name": f"gyro {a}", "acts_on": "float_torque", "axis": a, "kind": "random_constant",
                "value": "0.01 deg/h"}

    def tilts(axes):
        path = tmp_path / f"al{''.join(axes)}.toml"
        path.write_text(model_text("type2-3axis", name="al", earth={"latitude": "45 deg"}, alignment=alignment,
                                   sources=friction + [gyro(a) for a in axes]))
        r = run("-q", "align", path, "--method", "kalman", "--format", "json")
        assert r.returncode == 0, r.stderr
        doc = json.loads(r.stdout)
        return doc["std_rad"]["tilt_x"][-1], doc["std_rad"]["tilt_y"][-1], doc["kalman"]["bias_limit_sd_rad"]

    # sigma(b) = sigma(M) / (m g h), written out: 50 dyn cm = 5e-6 N m, m h = 0.2 kg m (the defaults), g = 9.8
    m_g_h = 0.2 * 9.8
    x, y, limit = tilts("xyz")
    assert limit["tilt_y"] == pytest.approx(5e-6 / m_g_h, rel=0.02)
    assert x == pytest.approx(limit["tilt_x"], rel=0.02) and y == pytest.approx(limit["tilt_y"], rel=0.02)
    x, y, limit = tilts("yz")                   # no north gyro bias: the y tilt falls below its "limit"
    assert x == pytest.approx(limit["tilt_x"], rel=0.02) and y < 0.5 * limit["tilt_y"]


# ----------------------------------------------------------------------------- plots


def test_filter_plot_is_drawn_on_its_own_dense_grid(tmp_path, platform):
    fix = ("--fix", "nav_error 100 m every 1 h")
    a, b = tmp_path / "a.svg", tmp_path / "b.svg"
    ra = run("-q", "filter", platform, *fix, "--at", "1h,2h,4h", "--plot", a)
    rb = run("-q", "filter", platform, *fix, "--every", "5min", "--until", "4h", "--plot", b)
    assert ra.returncode == rb.returncode == 0, ra.stderr + rb.stderr
    assert a.read_bytes() == b.read_bytes()            # the requested times do not shape the curve
    assert ra.stdout != rb.stdout                      # while the tables are those asked for


def test_filter_plot_grid_resolves_the_schuler_ripple():
    from errbudget.filtering.run import plot_times

    grid = plot_times([3600.0, 7200.0, 4 * 3600.0])
    assert grid[-1] == 4 * 3600.0 and grid[0] > 0 and all(b > a for a, b in zip(grid, grid[1:]))
    period = 2 * math.pi * math.sqrt(6.4e6 / 9.8)       # the Schuler period, 84.6 min
    assert max(b - a for a, b in zip(grid, grid[1:])) <= period / 40


def _figure(monkeypatch, tmp_path, model_text_, *texts, until=24 * 3600.0):
    """The figure ``errbudget plot`` draws for a model written here (not rendered), through the CLI."""
    from errbudget.render import plot

    figures = []
    monkeypatch.setattr(plot, "render_figure", lambda fig, fmt: figures.append(fig) or b"")
    path = tmp_path / "m.toml"
    path.write_text(model_text_)
    args = [a for t in texts for a in ("--require", t)]
    r = run("-q", "plot", path, "-o", tmp_path / "p.png", "--until", f"{until / 3600:g}h", *args)
    assert r.returncode == 0, r.stderr
    return figures[0]


def _requirement_lines(ax):
    return {line.get_label(): line for line in ax.get_lines() if line.get_label().startswith("requirement")}


def test_plot_draws_a_rate_requirement_as_a_slope_through_the_origin(monkeypatch, tmp_path):
    fig = _figure(monkeypatch, tmp_path, MARINE, "north <= 1 nmi/h @ 8 h", "north <= 3 nmi @ 4 h", until=48 * 3600.0)
    north = fig.axes[0]
    lines = _requirement_lines(north)
    rate, level = lines["requirement north <= 1 nmi/h @ 8 h"], lines["requirement north <= 3 nmi @ 4 h"]
    # 1 nmi/h is 1852 m per hour of the north radius R_M (WGS84 at 45 deg), in arcsec: a line y = k t to 8 h
    a, f = 6378137.0, 1 / 298.257223563
    e2 = f * (2 - f)
    r_m = a * (1 - e2) / (1 - e2 * 0.5) ** 1.5
    per_hour = 1852.0 / r_m * 180 * 3600 / math.pi
    x, y = np.asarray(rate.get_xdata(), float), np.asarray(rate.get_ydata(), float)
    assert x[0] == 0 and y[0] == 0 and x[-1] == pytest.approx(8.0) and y[-1] == pytest.approx(8 * per_hour, rel=1e-9)
    np.testing.assert_allclose(y, per_hour * x, rtol=1e-12)
    assert np.ptp(np.asarray(level.get_ydata(), float)) == 0          # a level limit stays a level line
    markers = [m for m in north.get_lines() if m.get_marker() == "v"]
    assert sorted(float(m.get_xdata()[0]) for m in markers) == [4.0, 8.0]


def test_plot_marker_at_the_end_is_not_clipped(monkeypatch, tmp_path):
    fig = _figure(monkeypatch, tmp_path, MARINE, "azimuth <= 30 arcmin @ 24 h")
    azimuth = fig.axes[2]
    (marker,) = [m for m in azimuth.get_lines() if m.get_marker() == "v"]
    assert float(marker.get_xdata()[0]) == pytest.approx(24.0) and marker.get_clip_on() is False


def test_plot_totals_differ_in_style_and_the_cep_panel_shows_the_requirements_unit(monkeypatch, tmp_path):
    fig = _figure(monkeypatch, tmp_path, MARINE, "horizontal CEP50 <= 2 nmi @ 12 h")
    total = next(line for line in fig.axes[0].get_lines() if line.get_label() == "total (rss)")
    cep_ax = fig.axes[3]
    cep = next(line for line in cep_ax.get_lines() if line.get_label() == "total horizontal CEP50")
    assert (cep.get_linestyle(), cep.get_color()) != (total.get_linestyle(), total.get_color())
    assert cep_ax.get_ylabel() == "horizontal CEP50 [m]"
    (right,) = [c for c in cep_ax.child_axes if c.get_ylabel()]
    assert right.get_ylabel() == "horizontal CEP50 [nmi]"
    # the secondary axis is metres / 1852
    assert right._functions[0](1852.0) == pytest.approx(1.0)


# ----------------------------------------------------------------------------- a model's own output times

MISSION = PLATFORM52 + '[output]\nevery = "2 h"\nuntil = "48 h"\n'


def _times_of_csv(text):
    import csv
    import io

    return sorted({float(row["time [s]"]) for row in csv.DictReader(io.StringIO(text))})


def test_model_output_times_are_every_commands_default(monkeypatch, tmp_path):
    path = tmp_path / "mission.toml"
    path.write_text(MISSION)
    mission = [7200.0 * k for k in range(1, 25)]               # 2 h, 4 h, ..., 48 h
    budget = run("-q", "budget", path, "--format", "csv")
    assert budget.returncode == 0, budget.stderr
    assert _times_of_csv(budget.stdout) == mission
    assert _times_of_csv(run("-q", "budget", path, "--at", "1h", "--format", "csv").stdout) == [3600.0]
    filtered = run("-q", "filter", path, "--fix", "nav_error 100 m every 12 h", "--format", "csv")
    assert filtered.returncode == 0, filtered.stderr
    assert set(mission) <= set(_times_of_csv(filtered.stdout))
    # plot: its time axis ends at the mission's last time
    from errbudget.render import plot

    figures = []
    monkeypatch.setattr(plot, "render_figure", lambda fig, fmt: figures.append(fig) or b"")
    assert run("-q", "plot", path, "-o", tmp_path / "p.png").returncode == 0
    assert figures[0].axes[0].get_xlim()[1] == pytest.approx(48.0)


def test_model_output_times_as_a_list(tmp_path):
    path = tmp_path / "list.toml"
    path.write_text(PLATFORM52 + '[output]\ntimes = ["30 min", "8 h", "2 h"]\n')
    r = run("-q", "budget", path, "--format", "csv")
    assert r.returncode == 0, r.stderr
    assert _times_of_csv(r.stdout) == [1800.0, 7200.0, 28800.0]


def test_report_uses_the_models_mission(tmp_path):
    models = tmp_path / "models"
    models.mkdir()
    (models / "mission.toml").write_text(MISSION)
    r = run("-q", "report", "--out-dir", tmp_path / "out", "--models", models)
    assert r.returncode == 0, r.stderr
    assert _times_of_csv((tmp_path / "out" / "budgets" / "mission.csv").read_text()) == [7200.0 * k
                                                                                         for k in range(1, 25)]


@pytest.mark.parametrize("section, message", [
    ('times = ["1 h"]\nevery = "1 h"\nuntil = "2 h"\n', "output.times"),
    ('every = "1 h"\n', "output.until"),
    ('every = "1 h"\nuntil = "30 min"\n', "output.until"),
    ('times = "1 parsec"\n', "output.times"),
    ('colour = "red"\n', "output.colour"),
])
def test_bad_output_sections(tmp_path, section, message):
    path = tmp_path / "bad.toml"
    path.write_text(PLATFORM52 + "[output]\n" + section)
    r = run("validate", path)
    assert r.returncode == 2 and f"{path}: {message}" in r.stderr, r.stderr


@pytest.mark.parametrize("section", ['every = "2 h"\nuntil = "48 h"\n', 'times = ["30 min", "8 h"]\n'])
def test_output_times_survive_the_provenance_round_trip(tmp_path, section):
    from errbudget.provenance import resolved_toml

    path = tmp_path / "mission.toml"
    path.write_text(PLATFORM52 + "[output]\n" + section)
    first = json.loads(run("-q", "budget", path, "--format", "json").stdout)
    again = tmp_path / "again.toml"
    again.write_text(resolved_toml(first["provenance"]["resolved_model"]))
    second = json.loads(run("-q", "budget", again, "--format", "json").stdout)
    assert second["times_s"] == first["times_s"] and second["total_rms_rad"] == first["total_rms_rad"]


def test_csv_dialect_choices_are_the_writers_dialects():
    from errbudget.cli import cli
    from errbudget.render.writers import CSV_DIALECTS

    option = next(p for p in cli.get_command(None, "budget").params if p.name == "csv_dialect")
    assert list(option.type.choices) == list(CSV_DIALECTS)


def test_csv_dialect_on_tables_of_records_and_a_resumed_sweep(tmp_path, platform):
    import csv
    import io

    alloc = run("-q", "allocate", platform, "--require", "nav_error <= 1 nmi @ 1 h", "--format", "csv",
                "--csv-dialect", "excel-de")
    assert alloc.returncode == 0, alloc.stderr
    rows = list(csv.DictReader(io.StringIO(alloc.stdout), delimiter=";"))
    assert rows and all("." not in r["alone_max"] for r in rows)
    plain = list(csv.DictReader(io.StringIO(run("-q", "allocate", platform, "--require", "nav_error <= 1 nmi @ 1 h",
                                                "--format", "csv").stdout)))
    assert [float(r["alone_max"].replace(",", ".")) for r in rows] == [float(r["alone_max"]) for r in plain]
    # a sweep written in excel-de resumes in excel-de (its rows are read back in that dialect)
    out = tmp_path / "grid.csv"
    args = ("-q", "sweep", platform, "--vary", "tuning.mistuning=1e-4,1e-3,1e-2", "--metric", "nav_error @ 1 h",
            "-o", out, "--csv-dialect", "excel-de")
    assert run(*args).returncode == 0
    first = out.read_text()
    assert run(*args, "--resume").returncode == 0 and out.read_text() == first
    assert ";" in first.splitlines()[0]


def test_montecarlo_uses_the_models_output_times(tmp_path):
    path = tmp_path / "list.toml"
    path.write_text(PLATFORM52 + '[output]\ntimes = "1 h, 3 h"\n')
    r = run("-q", "montecarlo", path, "--runs", "20", "--format", "json")
    assert r.returncode in (0, 1), r.stderr
    assert json.loads(r.stdout)["times_s"] == [3600.0, 10800.0]
