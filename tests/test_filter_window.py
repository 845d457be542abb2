"""Window requirements on the filtered (fix-aided) error: ``gate --filter`` with ``OUTPUT <= L over T0..T1``.

Oracle: an independent covariance recursion of the truth and the onboard estimate together
(tests/filter_oracle.py's systems and discretisation, not errbudget's filter code), stepped every second
with the design's own Riccati recursion for the gains, the value just before each fix kept (the top of the
sawtooth); its 1-s maximum is then refined every millisecond either side of the largest seconds, where an
interior Schuler hump falls between two seconds.
"""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings, strategies as st

from clihelpers import run
from errbudget.ci.gate import ErrorSource, predicted_errors
from errbudget.engine.horizontal import horizontal_values
from errbudget.filtering.window import filter_window_peak, filter_window_peaks
from errbudget.model.fixes import parse_fix
from errbudget.model.requirements import parse_requirement
from errbudget.plant.mechanisation import build_plant
from filter_oracle import SOURCES, discretise, oracle_system
from hypothesis_profiles import examples
from errbudget.model.modelfile import loads
from modelhelpers import make, model_text

MODEL = make(sources=SOURCES)


def _sawtooth(model, interval: int, sd_m: float, t0: int, t1: int, omit=(), design=None, refine: bool = True):
    """The oracle: nav_error RMS (rad) of the actual error on every second of [t0, t1], the value before
    the fix at a fix time (fixes every ``interval`` s from ``interval``), refined every 1 ms within a second
    of the largest 1-s local maxima (``refine``); the onboard filter's gains from ``design`` (default: the truth, on the
    same plant) less ``omit``. Returns (1-s maximum, refined maximum, its time)."""
    plant = build_plant(model)
    design = model if design is None else design
    ft, wt, ht, p0t = oracle_system(plant, model.sources)
    fd, wd, hd, p0d = oracle_system(build_plant(design), [s for s in design.sources if s.name not in omit])
    r = model.earth.radius
    nt, nd = len(ft), len(fd)
    e = np.hstack([ht[[0]], -hd[[0]]])                             # y - y_hat, rad per state
    h_t, h_d = ht[[0]] * r, hd[[0]] * r                            # the fix z = r eps + v, m
    r_var = np.array([[sd_m**2]])

    def steps(dt):
        phit, qt = discretise(ft, wt, dt)
        phid, qd = discretise(fd, wd, dt)
        return scipy.linalg.block_diag(phit, phid), scipy.linalg.block_diag(qt, np.zeros((nd, nd))), phid, qd

    m, q, phid, qd = steps(1.0)
    p = scipy.linalg.block_diag(p0t, np.zeros((nd, nd)))           # [x, x_hat], x_hat(0) = 0
    pd = p0d.copy()
    value = lambda p: math.sqrt(max((e @ p @ e.T).item(), 0.0))     # noqa: E731
    times, values, after = [], [], {}
    if t0 == 0:
        times.append(0.0), values.append(value(p))
    after[0] = p.copy()
    for t in range(1, t1 + 1):
        p = m @ p @ m.T + q                                        # P = M P M' + Q
        pd = phid @ pd @ phid.T + qd                               # design: P- = Phi P+ Phi' + Qd
        if t >= t0:
            times.append(float(t)), values.append(value(p))      # before the fix at a fix time
        if t % interval == 0:
            k = pd @ h_d.T @ np.linalg.inv(h_d @ pd @ h_d.T + r_var)   # K = P- H' S^-1
            pd = (np.eye(nd) - k @ h_d) @ pd
            a = np.eye(nt + nd)
            a[nt:, :nt] = k @ h_t                                  # x_hat+ = x_hat + K (H_t x + v - H_d x_hat)
            a[nt:, nt:] -= k @ h_d
            g = np.zeros((nt + nd, 1))
            g[nt:] = k
            p = a @ p @ a.T + g @ r_var @ g.T
            p = 0.5 * (p + p.T)
            if t0 <= t < t1:
                times.append(float(t)), values.append(value(p))  # the right limit after it
        if t >= t0 - 1:
            after[t] = p.copy()
    values = np.array(values)
    coarse = float(values.max())
    m_ms, q_ms, _, _ = steps(1e-3)
    best, when = coarse, times[int(np.argmax(values))]
    order = np.argsort(values)[::-1][:6] if refine else []
    # the 1-ms recursion P_j = M P_(j-1) M' + Q read through e only: e P_j e' = r_j P_0 r_j' + sum_(i<j) r_i Q r_i'
    # with r_j = e M^j, the same sums as the matrix recursion (a row per step instead of two matrix products)
    if len(order):
        rows = [e]
        for _ in range(1000):
            rows.append(rows[-1] @ m_ms)
        rows = np.vstack(rows)                                     # r_0 .. r_1000
        noise = np.concatenate([[0.0], np.cumsum(np.einsum("ji,ik,jk->j", rows[:-1], q_ms, rows[:-1]))])
    for i in order:
        for lo in (int(times[i]) - 1, int(times[i])):             # a second either side, from the state after lo
            if lo < t0 or lo + 1 > t1:
                continue
            ms = np.einsum("ji,ik,jk->j", rows, after[lo], rows) + noise      # e P_j e', j = 0 .. 1000
            v = np.sqrt(np.maximum(ms[1:], 0.0))
            j = int(np.argmax(v))                                  # the first of the largest, as v > best kept
            if v[j] > best:
                best, when = float(v[j]), lo + (j + 1) * 1e-3
    return coarse, best, when


@settings(max_examples=examples(4))
@given(interval_min=st.integers(20, 180), start_min=st.integers(0, 120), length_min=st.integers(30, 150),
       omit=st.sampled_from([(), ("gyro unbalance",)]))
def test_the_window_maximum_of_the_sawtooth_is_an_independent_dense_recursions(interval_min, start_min,
                                                                               length_min, omit):
    interval, t0, t1 = 60 * interval_min, 60 * start_min, 60 * (start_min + length_min)
    fix = parse_fix(f"nav_error 100 m every {interval} s")
    got = filter_window_peaks(MODEL, "nav_error", float(t0), float(t1), fixes=[fix], omit=omit).total
    coarse, refined, when = _sawtooth(MODEL, interval, 100.0, t0, t1, omit)
    assert got.value >= coarse * (1 - 1e-12)
    assert got.value == pytest.approx(refined, rel=1e-9)
    assert abs(got.time - when) <= 1.0
    assert t0 <= got.time <= t1


def test_an_interior_hump_between_fixes_is_found_by_the_refinement():
    # fixes every 3 h (beyond half a Schuler period): the error peaks between two fixes, off every grid point
    fix = parse_fix("nav_error 100 m every 3 h")
    got = filter_window_peaks(MODEL, "nav_error", 11000.0, 16000.0, fixes=[fix]).total
    coarse, refined, when = _sawtooth(MODEL, 10800, 100.0, 11000, 16000)
    assert 11000 + 60 < got.time < 16000 - 60 and got.time % 5 != 0   # inside, between the 5-s grid's points
    assert got.value >= coarse and got.value == pytest.approx(refined, rel=1e-9)


def test_a_fix_time_is_judged_before_its_update_and_a_rate_is_divided_by_its_time():
    fix = parse_fix("nav_error 100 m every 30 min")
    # a window ending on a fix: the top of the sawtooth there, as the gate takes it at that instant
    req = parse_requirement("nav_error <= 100 km over 1000..3600 s")
    got = filter_window_peak(MODEL, req, fixes=[fix])
    coarse, refined, _ = _sawtooth(MODEL, 1800, 100.0, 1000, 3600)
    assert got.time == 3600.0 and got.value == pytest.approx(refined * MODEL.earth.radius, rel=1e-9)
    rate = filter_window_peak(MODEL, parse_requirement("nav_error <= 100 km/h over 1000..3600 s"), fixes=[fix])
    assert rate.value <= got.value / 1000.0 * 3600.0 * (1 + 1e-12)   # max v/t <= max v / T0 (per hour)


# ----------------------------------------------------------------------------- the CLI

SHIP = '''name = "window-ship"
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
kind = "deterministic"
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
'''


@pytest.fixture
def ship(tmp_path):
    path = tmp_path / "window-ship.toml"
    path.write_text(SHIP)
    return path


def _instants(path, requirement_at, times):
    """The gate's own instant value ``requirement_at(t)`` at each of ``times`` (JSON), an oracle beside the
    window search: the window's maximum is at least each and, on the 1-s neighbours, refined by ms."""
    reqs = [a for t in times for a in ("--require", requirement_at(t))]
    r = run("gate", path, "--filter", *reqs, "--format", "json")
    assert r.returncode in (0, 1), r.stderr
    return np.array([q["predicted_si"] for q in json.loads(r.stdout)["requirements"]])


def test_gate_filter_window_pass_and_fail_with_json_and_junit(ship, tmp_path):
    junit = tmp_path / "gate.xml"
    r = run("gate", ship, "--filter", "--require", "north <= 1 km over 0..3 h",
            "--require", "horizontal CEP50 <= 10 km over 7300..10800 s", "--format", "json", "--junit", junit)
    assert r.returncode == 1, r.stderr
    doc = json.loads(r.stdout)
    north, cep = doc["requirements"]
    assert "actual error of the onboard filter" in doc["models"][0]["basis"]
    assert not north["holds"] and cep["holds"]
    # the window's top: the sawtooth's top just before a fix, at least the gate's instant there
    at = _instants(ship, lambda t: f"north <= 1 km @ {t:g} s", [3600.0, 7200.0, 10800.0])
    assert north["predicted_si"] >= at.max() * (1 - 1e-12)
    assert north["time_of_max_s"] in (3600.0, 7200.0, 10800.0) and north["predicted_si"] == pytest.approx(at.max(),
                                                                                                         rel=1e-9)
    # horizontal CEP50 (a deterministic bias: the offset Gaussian N(m, C)): the gate's instant statistic (a
    # numerical integral per time) every 10 s over the window, every second within a minute of the largest,
    # and finer within a second of that
    model = loads(ship.read_text(), source="ship.toml")
    source = ErrorSource(kind="filter")

    def cep50(times):
        return horizontal_values(model, predicted_errors(model, times, source), "CEP50")

    t0, t1 = 7300.0, 10800.0
    coarse = np.arange(t0, t1 + 0.5, 10.0)
    t10 = coarse[int(np.argmax(cep50(coarse)))]
    seconds = np.arange(max(t0, t10 - 60.0), min(t1, t10 + 60.0) + 0.5, 1.0)
    dense = cep50(seconds)
    k = int(np.argmax(dense))
    fine = np.linspace(max(t0, seconds[k] - 1.0), min(t1, seconds[k] + 1.0), 201)
    j = int(np.argmax(cep50(fine)))
    fine = np.linspace(fine[max(j - 1, 0)], fine[min(j + 1, 200)], 201)   # 20 ms around it, every 0.1 ms
    assert cep["predicted_si"] >= dense[k] * (1 - 1e-12)
    assert cep["predicted_si"] == pytest.approx(max(dense[k], cep50(fine).max()), rel=1e-9)
    assert t0 + 60 < cep["time_of_max_s"] < t1 - 30         # a hump inside the window, before the fix at t1
    assert abs(cep["time_of_max_s"] - seconds[k]) <= 1.0
    cases = ET.parse(junit).getroot().findall(".//testcase")
    assert len(cases) == 2
    assert cases[0].find("failure") is not None and cases[1].find("failure") is None
    assert "over 0..3 h" in cases[0].get("name")


def test_gate_filter_window_from_the_model_file_passes(ship, tmp_path):
    path = tmp_path / "with-reqs.toml"
    path.write_text(SHIP + '''
[[requirements]]
output = "north"
limit = "5 km"
over = "0..3 h"
''')
    r = run("gate", path, "--filter")
    assert r.returncode == 0, r.stderr
    assert "over 0..3 h" in r.stdout


# ----------------------------------------------------------------------------- allocate --filter over a window

def _aided(path, values=None):
    """The single-axis model of the filter tests with fixes every 40 min, its sources at ``values`` (display
    units, full precision), written to ``path``."""
    sources = [dict(s) for s in SOURCES]
    for s in sources:
        if values is not None:
            s["value"] = f"{values[s['name']]!r} {s['value'].split(' ', 1)[1]}"
    path.write_text(model_text("type1", sources) + '[[fixes]]\noutputs = ["nav_error"]\nsd = "100 m"\n'
                    'interval = "40 min"\n')
    return path


def test_allocate_filter_over_a_window_makes_the_whole_window_hold(tmp_path):
    start = _aided(tmp_path / "start.toml")
    r = run("allocate", start, "--filter", "--require", "nav_error <= 600 m over 0..2 h", "--format", "json")
    assert r.returncode == 0, r.stderr
    rows = {s["name"]: s for s in json.loads(r.stdout)["sources"]}
    design = loads(start.read_text(), source="start.toml")           # the onboard filter: designed as it was
    radius = design.earth.radius
    joint = _aided(tmp_path / "joint.toml", {n: s["allocated"] for n, s in rows.items()})
    coarse, refined, _ = _sawtooth(loads(joint.read_text(), source="joint.toml"), 2400, 100.0, 0, 7200,
                                   design=design)
    assert coarse * radius <= 600.0 * (1 + 1e-9)                       # every second of the window holds
    assert refined * radius == pytest.approx(600.0, rel=1e-9)          # and the joint allocation is on the limit
    for name in rows:                                                 # each alone (the others 0) holds too
        alone = _aided(tmp_path / "alone.toml", {n: (s["alone_max"] if n == name else 0.0) for n, s in rows.items()})
        coarse, _, _ = _sawtooth(loads(alone.read_text(), source="alone.toml"), 2400, 100.0, 0, 7200, design=design,
                                 refine=False)
        assert coarse * radius <= 600.0 * (1 + 1e-9), name
    # the gate on the allocated truth with the filter as designed: on the boundary
    g = run("gate", joint, "--design", start, "--require", "nav_error <= 600 m over 0..2 h", "--format", "json")
    assert g.returncode in (0, 1), g.stderr
    assert json.loads(g.stdout)["requirements"][0]["predicted_si"] == pytest.approx(600.0, rel=1e-9)
