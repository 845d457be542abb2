"""``gate --filter`` / ``--aligned`` and the CEP of a known offset, on models written here (not shipped ones).

Oracles: the ``filter`` command's own records (the gate judges the record just before a fix), the
``budget --aligned`` output, |m| for a deterministic source alone (its response is a known vector,
no covariance), 2DRMS = 2 √(σ_N² + σ_E²) from the per-output totals, and the zero-mean CEP bounds
0.6745 √trace ≤ CEP50 ≤ 0.8326 √trace.
"""

from __future__ import annotations

import csv
import io
import json
import math
import xml.etree.ElementTree as ET

import pytest

from clihelpers import run

HEAD = """
mechanisation = "type1-3axis"
[earth]
radius = "6.4e6 m"
gravity = "9.8 m/s^2"
latitude = "45 deg"
ellipticity = 0.0
[pendulum]
unbalance = "0.2 kg*m"
moment_of_inertia = "1e-2 kg*m^2"
[tuning]
mistuning = 0.0
lag = "0 s"
[gyro]
angular_momentum = "1e5 g*cm^2/s"
float_inertia = "1000 g*cm^2"
[motion]
speed = "0 m/s"
course = "0 deg"
[alignment]
duration = "15 min"
measurement_interval = "1 s"
initial_tilt_sd = "1 deg"
initial_azimuth_sd = "5 deg"
gyrocompass_coupling = 30
damping_time_constant = "1500 s"
"""

SHIP = 'name = "gates-ship"\n' + HEAD + """
[[sources]]
name = "gyro bias x"
acts_on = "float_torque_inertial"
axis = "x"
kind = "random_constant"
value = "0.01 deg/h"
[[sources]]
name = "gyro bias y"
acts_on = "float_torque_inertial"
axis = "y"
kind = "random_constant"
value = "0.01 deg/h"
[[sources]]
name = "gyro bias z"
acts_on = "float_torque"
axis = "z"
kind = "random_constant"
value = "0.01 deg/h"
[[sources]]
name = "gyro drift x"
acts_on = "float_torque"
axis = "x"
kind = "white"
value = "0.001 deg/sqrt(h)"
[[fixes]]
outputs = ["north", "east"]
sd = "50 m"
interval = "1 h"
"""

DETERMINISTIC = 'name = "gates-det"\n' + HEAD + """
[[sources]]
name = "gyro bias y"
acts_on = "float_torque_inertial"
axis = "y"
kind = "deterministic"
value = "0.01 deg/h"
"""


@pytest.fixture()
def ship(tmp_path):
    path = tmp_path / "ship.toml"
    path.write_text(SHIP)
    return str(path)


def filter_records(path, at):
    doc = json.loads(run("filter", path, "--at", at, "--format", "json").stdout)
    return doc


def test_gate_filter_pass_and_fail_against_the_filter_command(ship, tmp_path):
    doc = filter_records(ship, "8h")
    k = doc["times_s"].index(28800.0)                       # the first record at 8 h: before the fix
    assert doc["phases"][k] == "before"
    north = doc["total_rms_rad"]["north"][k] * 6.4e6        # m
    east = doc["total_rms_rad"]["east"][k] * 6.4e6
    drms = 2 * math.hypot(north, east)
    # pass: limits 1 % above the filter's own values; fail: 1 % below
    junit = tmp_path / "gate.xml"
    ok = run("gate", ship, "--filter", "--require", f"north <= {1.01 * north} m @ 8 h",
             "--require", f"horizontal 2DRMS <= {1.01 * drms} m @ 8 h", "--format", "json", "--junit", junit)
    assert ok.returncode == 0, ok.stderr
    got = json.loads(ok.stdout)
    assert got["holds"] is True
    assert got["requirements"][0]["predicted_si"] == pytest.approx(north, rel=1e-9)
    assert got["requirements"][1]["predicted_si"] == pytest.approx(drms, rel=1e-9)
    assert got["models"][0]["basis"].startswith("actual error of the onboard filter (design = truth; fixes: north,")
    assert "[actual error of the onboard filter" in ET.parse(junit).getroot().find(".//system-out").text
    bad = run("gate", ship, "--fix", "north,east 50 m every 1 h", "--require", f"north <= {0.99 * north} m @ 8 h",
              "--junit", junit)
    assert bad.returncode == 1
    assert bad.stdout.startswith("FAIL: 1 of 1 requirement fail for gates-ship (on the actual error of the onboard "
                                 "filter (design = truth; fixes: north,east 50 m every 1 h)); worst: north <= ")
    failure = ET.parse(junit).getroot().find(".//failure")
    assert failure is not None and failure.get("type") == "RequirementNotMet"


def test_gate_filter_cep_of_the_filtered_error(ship):
    doc = filter_records(ship, "8h")
    k = doc["times_s"].index(28800.0)
    trace = (doc["total_rms_rad"]["north"][k] ** 2 + doc["total_rms_rad"]["east"][k] ** 2) * 6.4e6**2
    r = run("gate", ship, "--filter", "--require", "horizontal CEP50 <= 10 km @ 8 h", "--format", "json")
    assert r.returncode == 0, r.stderr
    cep = json.loads(r.stdout)["requirements"][0]["predicted_si"]
    # zero-mean 2-D Gaussian of a given trace: CEP50 between the rank-one 0.6745 √trace and the circular
    # σ √(2 ln 2) = √(ln 2 · trace)
    assert 0.6744897501960817 * math.sqrt(trace) <= cep <= math.sqrt(math.log(2.0) * trace)
    # the free-inertial budget is far larger at 8 h: the filter was judged
    free = run("gate", ship, "--require", "horizontal CEP50 <= 10 km @ 8 h", "--format", "json")
    assert json.loads(free.stdout)["requirements"][0]["predicted_si"] > 20 * cep


def test_gate_filter_design_omit_and_design(ship, tmp_path):
    opt = json.loads(run("gate", ship, "--filter", "--require", "north <= 10 km @ 8 h", "--format", "json").stdout)
    omit = run("gate", ship, "--design-omit", "gyro bias z", "--require", "north <= 10 km @ 8 h", "--format", "json")
    assert omit.returncode in (0, 1), omit.stderr
    doc = json.loads(omit.stdout)
    assert "design = truth without gyro bias z" in doc["models"][0]["basis"]
    # a suboptimal filter is never better than the optimal one (its actual error, same fixes)
    assert doc["requirements"][0]["predicted_si"] >= opt["requirements"][0]["predicted_si"] * (1 - 1e-9)
    # against the filter command with the same omission
    f = json.loads(run("filter", ship, "--at", "8h", "--design-omit", "gyro bias z", "--format", "json").stdout)
    k = f["times_s"].index(28800.0)
    assert doc["requirements"][0]["predicted_si"] == pytest.approx(f["total_rms_rad"]["north"][k] * 6.4e6, rel=1e-9)
    design = tmp_path / "design.toml"
    design.write_text(SHIP.replace('name = "gates-ship"', 'name = "design"').replace('value = "0.001 deg/sqrt(h)"',
                                                                                       'value = "0.01 deg/sqrt(h)"'))
    d = run("gate", ship, "--design", design, "--require", "north <= 10 km @ 8 h", "--format", "json")
    f = json.loads(run("filter", ship, "--at", "8h", "--design", design, "--format", "json").stdout)
    assert json.loads(d.stdout)["requirements"][0]["predicted_si"] == pytest.approx(
        f["total_rms_rad"]["north"][k] * 6.4e6, rel=1e-9)


def test_gate_filter_errors(ship, tmp_path):
    bare = tmp_path / "bare.toml"
    bare.write_text(SHIP.split("[[fixes]]")[0])
    r = run("gate", bare, "--filter", "--require", "north <= 1 km @ 8 h", "--junit", tmp_path / "g.xml")
    assert r.returncode == 2 and "has no [[fixes]]; give --fix" in r.stderr
    assert ET.parse(tmp_path / "g.xml").getroot().find(".//error") is not None
    r = run("gate", ship, "--filter", "--aligned", "--require", "north <= 1 km @ 8 h")
    assert r.returncode == 2 and "--aligned and --filter" in r.stderr
    r = run("gate", ship, "--design-omit", "no such", "--require", "north <= 1 km @ 8 h")
    assert r.returncode == 2 and "no such" in r.stderr


def test_gate_aligned_against_budget_aligned(ship):
    rows = list(csv.DictReader(io.StringIO(run("budget", ship, "--aligned", "--at", "1h", "--format", "csv").stdout)))
    north = next(float(r["position [m]"]) for r in rows if r["output"] == "north" and r["source"] == "total")
    east = next(float(r["position [m]"]) for r in rows if r["output"] == "east" and r["source"] == "total")
    free = next(float(r["position [m]"]) for r in csv.DictReader(io.StringIO(
        run("budget", ship, "--at", "1h", "--format", "csv").stdout)) if r["output"] == "north" and r["source"] == "total")
    assert abs(north - free) > 0.5 * free          # the alignment covariance (with its correlated biases) is there
    r = run("gate", ship, "--aligned", "--require", f"north <= {1.01 * north} m @ 1 h",
            "--require", f"horizontal 2DRMS <= {0.99 * 2 * math.hypot(north, east)} m @ 1 h", "--format", "json")
    assert r.returncode == 1
    doc = json.loads(r.stdout)
    assert doc["models"][0]["basis"] == "aligned budget (from the alignment covariance)"
    first, second = doc["requirements"]
    assert first["holds"] and first["predicted_si"] == pytest.approx(north, rel=1e-9)
    assert not second["holds"] and second["predicted_si"] == pytest.approx(2 * math.hypot(north, east), rel=1e-9)
    assert first["largest_source"].startswith("initial misalignment")


def test_cep_of_a_known_offset(tmp_path):
    # a deterministic 0.01 deg/h bias alone: its error at 8 h is a known vector m, no covariance: CEP = |m|
    path = tmp_path / "det.toml"
    path.write_text(DETERMINISTIC)
    rows = list(csv.DictReader(io.StringIO(run("budget", path, "--at", "8h", "--format", "csv").stdout)))
    north = next(float(r["position [m]"]) for r in rows if r["output"] == "north" and r["source"] == "total")
    east = next(float(r["position [m]"]) for r in rows if r["output"] == "east" and r["source"] == "total")
    offset = math.hypot(north, east)
    assert offset > 5000
    for stat in ("CEP50", "CEP95"):
        r = run("gate", path, "--require", f"horizontal {stat} <= 100 km @ 8 h", "--format", "json")
        assert r.returncode == 0
        assert json.loads(r.stdout)["requirements"][0]["predicted_si"] == pytest.approx(offset, rel=1e-9)
    # a circle of 0.9 |m| never holds it (the zero-mean formula said 0.6745 |m| would hold half)
    r = run("gate", path, "--require", f"horizontal CEP50 <= {0.9 * offset} m @ 8 h")
    assert r.returncode == 1
    r = run("gate", path, "--require", f"horizontal 2DRMS <= {2.01 * offset} m @ 8 h", "--format", "json")
    assert r.returncode == 0 and json.loads(r.stdout)["requirements"][0]["predicted_si"] == pytest.approx(
        2 * offset, rel=1e-9)


# ----------------------------------------------------------------------------- --horizontal


def test_budget_horizontal_csv_of_a_known_offset(tmp_path):
    path = tmp_path / "det.toml"
    path.write_text(DETERMINISTIC)
    rows = budget_rows_of(path, "1h,8h")
    r = run("budget", path, "--at", "1h,8h", "--horizontal", "--format", "csv")
    assert r.returncode == 0
    table = list(csv.DictReader(io.StringIO(r.stdout)))
    assert [float(x["time [s]"]) for x in table] == [3600.0, 28800.0]
    for x in table:
        t = float(x["time [s]"])
        north, east = rows[("north", t)], rows[("east", t)]
        # signed offsets with the budget's magnitudes; no covariance: CEP50 = CEP95 = |m|, 2DRMS = 2 |m|
        assert abs(float(x["mean_north [m]"])) == pytest.approx(north, rel=1e-12)
        assert abs(float(x["mean_east [m]"])) == pytest.approx(east, rel=1e-12)
        assert float(x["semi_major_1sigma [m]"]) == 0.0 and float(x["semi_minor_1sigma [m]"]) == 0.0
        for stat in ("cep50 [m]", "cep95 [m]"):
            assert float(x[stat]) == pytest.approx(math.hypot(north, east), rel=1e-9)
        assert float(x["drms2 [m]"]) == pytest.approx(2 * math.hypot(north, east), rel=1e-12)


def budget_rows_of(path, at, *extra):
    out = {}
    for x in csv.DictReader(io.StringIO(run("budget", path, "--at", at, "--format", "csv", *extra).stdout)):
        if x["source"] == "total" and x["output"] in ("north", "east"):
            out[(x["output"], float(x["time [s]"]))] = float(x["position [m]"])
    return out


def test_budget_horizontal_of_random_sources_by_monte_carlo(ship):
    import numpy as np

    rows = budget_rows_of(ship, "2h")
    doc = json.loads(run("budget", ship, "--at", "2h", "--horizontal", "--format", "json").stdout)
    h = doc["horizontal"]
    a, b = h["ellipse_1sigma"]["semi_major_m"][0], h["ellipse_1sigma"]["semi_minor_m"][0]
    th = h["ellipse_1sigma"]["orientation_rad"][0]
    # the ellipse holds the budget's per-axis variances: σ_N² = a² cos² + b² sin², σ_E² = a² sin² + b² cos²
    assert math.hypot(a * math.cos(th), b * math.sin(th)) == pytest.approx(rows[("north", 7200.0)], rel=1e-9)
    assert math.hypot(a * math.sin(th), b * math.cos(th)) == pytest.approx(rows[("east", 7200.0)], rel=1e-9)
    # CEP50 / CEP95 against a seeded Monte Carlo of that ellipse (99.9 % binomial band)
    rng = np.random.default_rng(np.random.SeedSequence(7))
    n = 400_000
    z = rng.standard_normal((n, 2)) * [a, b]
    e = z @ np.array([[math.cos(th), math.sin(th)], [-math.sin(th), math.cos(th)]])
    dist = np.hypot(e[:, 0], e[:, 1])
    for key, p in (("cep50_m", 0.5), ("cep95_m", 0.95)):
        inside = np.count_nonzero(dist <= h[key][0]) / n
        assert abs(inside - p) <= 3.2905 * math.sqrt(p * (1 - p) / n)


def test_filter_horizontal_json_and_xlsx(ship, tmp_path):
    import openpyxl

    r = run("filter", ship, "--at", "2h", "--horizontal", "--format", "json")
    assert r.returncode == 0
    doc = json.loads(r.stdout)
    h = doc["horizontal"]
    assert h["phases"] == doc["phases"] and h["times_s"] == doc["times_s"]
    for k, _ in enumerate(doc["times_s"]):
        north = doc["total_rms_rad"]["north"][k] * 6.4e6
        east = doc["total_rms_rad"]["east"][k] * 6.4e6
        assert h["drms2_m"][k] == pytest.approx(2 * math.hypot(north, east), rel=1e-9)
    out = tmp_path / "f.xlsx"
    assert run("filter", ship, "--at", "2h", "--horizontal", "-o", out).returncode == 0
    sheet = openpyxl.load_workbook(out)["horizontal"]
    header = [c.value for c in sheet[1]]
    assert header[:3] == ["time [s]", "time [h]", "phase"] and "cep95 [m]" in header
    assert sheet.cell(2, header.index("cep95 [m]") + 1).value == pytest.approx(h["cep95_m"][0], rel=1e-12)


def test_horizontal_needs_a_three_axis_model():
    r = run("budget", "type1-paper", "--horizontal")
    assert r.returncode == 2 and r.stdout == ""
    assert "--horizontal: expected a three-axis model (north and east outputs), found 'type1-paper'" in r.stderr


# ----------------------------------------------------------------------------- allocate --filter, horizontal


def with_values(text, values):
    """SHIP's text with each named source's value replaced (in its own unit)."""
    blocks = text.split("[[sources]]")
    out = [blocks[0]]
    for block in blocks[1:]:
        name = block.split('name = "')[1].split('"')[0]
        if name in values:
            unit = block.split('value = "')[1].split('"')[0].split(" ", 1)[1]
            old = block.split('value = "')[1].split('"')[0]
            block = block.replace(f'value = "{old}"', f'value = "{values[name]!r} {unit}"')
        out.append(block)
    return "[[sources]]".join(out)


def test_allocate_filter_2drms_met_by_the_filter_command(ship, tmp_path):
    r = run("allocate", ship, "--require", "horizontal 2DRMS <= 500 m @ 8 h", "--filter", "--format", "json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    for column in ("allocated", "alone_max"):
        values = {s["name"]: s[column] for s in doc["sources"]}
        if column == "alone_max":        # one source at its largest magnitude, the others at zero
            name = "gyro drift x"
            values = {n: (v if n == name else 0.0) for n, v in values.items()}
        path = tmp_path / f"{column}.toml"
        path.write_text(with_values(SHIP, values))
        # the onboard filter stays as designed for the model as given (--design): only the truth changes
        f = json.loads(run("filter", path, "--design", ship, "--at", "8h", "--horizontal", "--format", "json").stdout)
        k = f["times_s"].index(28800.0)                          # before the fix at 8 h
        assert f["horizontal"]["drms2_m"][k] == pytest.approx(500.0, rel=1e-6)


def test_peak_horizontal_metric_of_a_known_offset(tmp_path):
    # the sweep metric's refinement (design/metrics.py) uses the offset too: its peak of CEP50 equals the
    # largest |m| on an independent dense 1-s grid of the budget's north/east magnitudes
    import numpy as np

    from errbudget.design.metrics import peak
    from errbudget.engine.budget import run_budget
    from errbudget.model.modelfile import resolve

    path = tmp_path / "det.toml"
    path.write_text(DETERMINISTIC)
    m = resolve(str(path))
    got = peak(m, "horizontal", 0.0, 3 * 3600.0, statistic="CEP50")
    t = np.arange(0.0, 3 * 3600.0 + 1, 1.0)
    b = run_budget(m, t)
    dense = np.hypot(b.total_rms[:, b.output_index("north")], b.total_rms[:, b.output_index("east")]) * 6.4e6
    assert got.value == pytest.approx(dense.max(), rel=1e-9) and got.value >= dense.max() * (1 - 1e-12)


@pytest.mark.parametrize("output, window", [("north", (1800.0, 7200.0)), ("horizontal CEP50", (600.0, 5400.0)),
                                            ("east", (4000.0, 5200.0))])   # east: a Schuler hump inside, at 81 min
def test_gate_aligned_window_against_a_dense_aligned_budget(ship, output, window):
    """A window requirement on the aligned error: the gate's maximum against an independent dense evaluation,
    the aligned budget (budget_initial_condition, run_budget with its initial state) every second over the
    window, then every millisecond within a second of the largest second: at least the 1-s maximum and
    within 1e-9 of the refined one; and where it is."""
    import numpy as np

    from errbudget.alignment import budget_initial_condition
    from errbudget.engine.budget import run_budget
    from errbudget.engine.horizontal import horizontal_values
    from errbudget.model.modelfile import load

    aligned, ic = budget_initial_condition(load(ship))

    def values(times):
        b = run_budget(aligned, times, initial_condition=ic)
        if output in ("north", "east"):
            return b.total_rms[:, b.output_index(output)] * b.radii[output]
        return horizontal_values(aligned, b, "CEP50")

    t0, t1 = window
    grid = np.arange(t0, t1 + 0.5, 1.0)
    dense = values(grid)
    k = int(np.argmax(dense))
    fine = np.arange(max(t0, grid[k] - 1.0), min(t1, grid[k] + 1.0) + 1e-9, 1e-3)
    refined = float(np.max(values(fine)))
    r = run("gate", ship, "--aligned", "--require", f"{output} <= 1000 km over {t0:g}..{t1:g} s", "--format", "json")
    assert r.returncode in (0, 1), r.stderr
    got = json.loads(r.stdout)["requirements"][0]
    assert got["predicted_si"] >= float(dense[k]) * (1 - 1e-12)
    assert got["predicted_si"] == pytest.approx(refined, rel=1e-9)
    assert abs(got["time_of_max_s"] - grid[k]) <= 1.0
    if output == "east":    # inside the window: found by the refinement, on the joint initial-condition row too
        assert t0 + 60 < got["time_of_max_s"] < t1 - 60


def test_gate_filter_window_is_judged_on_the_sawtooth(ship):
    # no longer refused (tests/test_filter_window.py checks the value against an independent recursion)
    r = run("gate", ship, "--fix", "north,east 50 m every 1 h", "--require", "north <= 1 km over 0..2 h")
    assert r.returncode in (0, 1) and r.stderr == "", r.stderr
