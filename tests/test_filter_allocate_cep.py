"""``allocate --filter`` with a horizontal CEP50/CEP95: the CEP of the fix-aided error over the fix noise, exactly.

The filtered horizontal error of the model below is N(m, C): m the deterministic gyro bias's known response,
C the random sources' and the fix noise's covariance (the onboard filter designed for the model as given,
fixed while the truth's magnitudes change). The oracle is written here: m and C are summed from the
filter's own rows (``filtered_budget``, each row's response and mean square, no CEP code), and the CEP is
the root of P(|e| <= r) = p with P integrated by scipy's adaptive quadrature over the disk in north/east
coordinates (the east error's normal conditional on the north one, in closed form across the chord),
itself checked against scipy.stats' Rice and chi-square distributions. A root-sum-square of the sources'
CEPs with the fix noise's (what 2DRMS allows) misses these by percents.
"""

from __future__ import annotations

import json
import math
import time

import numpy as np
import pytest
import scipy.integrate
import scipy.optimize
import scipy.special
import scipy.stats
from hypothesis import given, settings, strategies as st

from clihelpers import run
from errbudget.design.allocate import allocate_all
from errbudget.design.filtered_allocation import filter_prediction
from errbudget.engine.horizontal import position_radii
from errbudget.filtering.run import filtered_budget
from errbudget.model.modelfile import loads
from errbudget.model.requirements import parse_requirement
from hypothesis_profiles import examples

HEAD = """mechanisation = "type1-3axis"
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
"""
#: name, acts_on, axis, kind, value, unit (allocate's display unit)
SOURCES = (("gyro bias x", "float_torque_inertial", "x", "random_constant", 0.01, "deg/h"),
           ("gyro bias y", "float_torque_inertial", "y", "deterministic", 0.01, "deg/h"),
           ("gyro drift x", "float_torque", "x", "white", 0.001, "deg/sqrt(h)"))
FIXES = '[[fixes]]\noutputs = ["north", "east"]\nsd = "50 m"\ninterval = "30 min"\n'
P = {"CEP50": 0.5, "CEP95": 0.95}


def model_text(values=None, requirements="") -> str:
    """The model with the sources at ``values`` (name -> display value, full precision; default as listed)."""
    values = values or {}
    text = 'name = "cep-filter"\n' + HEAD
    for name, acts_on, axis, kind, value, unit in SOURCES:
        text += (f'[[sources]]\nname = "{name}"\nacts_on = "{acts_on}"\naxis = "{axis}"\nkind = "{kind}"\n'
                 f'value = "{values.get(name, value)!r} {unit}"\n')
    return text + FIXES + requirements


def write(path, values=None, requirements=""):
    path.write_text(model_text(values, requirements))
    return path


DESIGN = loads(model_text(), source="design.toml")      # the onboard filter as designed: fixed throughout


# ----------------------------------------------------------------------------- the oracle


def gaussian(model, times, design=DESIGN):
    """(m, C) of the filtered north/east error at ``times`` just before a fix there, m and m²: summed from
    the filter's rows with the design fixed (a deterministic row's response is m's, every other row's mean
    square C's)."""
    budget = filtered_budget(model, times, design=design)
    idx = [budget.output_index("north"), budget.output_index("east")]
    r = np.asarray(position_radii(model))
    mean, cov = np.zeros((len(times), 2)), np.zeros((len(times), 2, 2))
    for c in budget.contributions:
        ms = c.mean_square[:, idx][:, :, idx] * np.outer(r, r)
        if c.response is not None:
            y = c.response[:, idx] * r
            mean += y
            ms = ms - y[:, :, None] * y[:, None, :]
        cov += ms
    return mean, 0.5 * (cov + np.swapaxes(cov, 1, 2))


def probability(m, c, radius: float) -> float:
    """P(|e| <= radius) for e ~ N(m, c): over the chord at north x, the east error given x is normal
    (mean m_e + c_ne/c_nn (x - m_n), variance c_ee - c_ne²/c_nn), integrated in closed form; then x by quad."""
    s_n = math.sqrt(c[0, 0])
    slope = c[0, 1] / c[0, 0]
    s_e = math.sqrt(max(c[1, 1] - c[0, 1] * slope, 0.0))

    root2 = math.sqrt(2.0)

    def chord(x):
        h = math.sqrt(max(radius * radius - x * x, 0.0))
        mu = m[1] + slope * (x - m[0])
        inside = 0.5 * (math.erfc((-h + mu) / (s_e * root2)) - math.erfc((h + mu) / (s_e * root2)))
        return math.exp(-0.5 * ((x - m[0]) / s_n) ** 2) / (s_n * math.sqrt(2 * math.pi)) * inside

    lo, hi = max(-radius, m[0] - 12 * s_n), min(radius, m[0] + 12 * s_n)
    if lo >= hi:
        return 0.0
    value, _ = scipy.integrate.quad(chord, lo, hi, epsabs=1e-14, epsrel=1e-13, limit=400,
                                    points=[x for x in (m[0],) if lo < x < hi])
    return value


def oracle_cep(m, c, p: float, guess: float) -> float:
    """The root of P(r) = p near ``guess``, m (bracketed from 1e-4 around it outwards)."""
    def f(r):
        return probability(m, c, r) - p

    lo, hi = guess * (1 - 1e-4), guess * (1 + 1e-4)
    while f(lo) >= 0:
        lo *= 0.5
    while f(hi) <= 0:
        hi *= 2.0
    return scipy.optimize.brentq(f, lo, hi, xtol=1e-12 * guess, rtol=1e-14)


def test_the_oracle_against_the_rice_and_chi_square_distributions():
    # a circular covariance σ² I: |e|/σ is Rice(|m|/σ) distributed; without an offset χ² with 2 degrees
    sigma, m = 30.0, np.array([40.0, -25.0])
    for r in (20.0, 60.0, 150.0):
        want = scipy.stats.rice.cdf(r / sigma, np.hypot(*m) / sigma)
        assert probability(m, sigma**2 * np.eye(2), r) == pytest.approx(want, abs=1e-12)
        assert probability(np.zeros(2), sigma**2 * np.eye(2), r) == pytest.approx(
            scipy.stats.chi2.cdf((r / sigma) ** 2, 2), abs=1e-12)
    # a correlated ellipse: the north/east roles swapped give the same probability
    c = np.array([[900.0, 500.0], [500.0, 400.0]])
    swap = np.array([[0, 1], [1, 0]])
    assert probability(m, c, 70.0) == pytest.approx(probability(swap @ m, swap @ c @ swap, 70.0), abs=1e-12)


def cep_of(model, t: float, statistic: str, guess: float, design=DESIGN) -> float:
    mean, cov = gaussian(model, [t], design)
    return oracle_cep(mean[0], cov[0], P[statistic], guess)


def allocated_model(rows, column, only=None):
    """The model with the allocation's ``column`` (display units); ``only``: that source, the others at zero."""
    values = {n: s[column] for n, s in rows.items()}
    if only is not None:
        values = {n: (v if n == only else 0.0) for n, v in values.items()}
    return loads(model_text(values), source="allocated.toml"), values


def cli_allocate(tmp_path, req, values=None):
    start = write(tmp_path / "start.toml", values)
    r = run("allocate", start, "--filter", "--require", req, "--format", "json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    return start, doc, {s["name"]: s for s in doc["sources"]}


# ----------------------------------------------------------------------------- at one time


@pytest.mark.parametrize("statistic, text, limit", [("CEP50", "150 m", 150.0), ("CEP95", "300 m", 300.0),
                                                     ("CEP50", "100 m/h", 150.0)])     # a rate: 100 m/h × 1.5 h
def test_the_joint_allocation_and_each_source_alone_put_the_cep_on_the_limit(tmp_path, statistic, text, limit):
    req = f"horizontal {statistic} <= {text} @ 1.5 h"
    _, doc, rows = cli_allocate(tmp_path, req)
    joint, _ = allocated_model(rows, "allocated")
    assert cep_of(joint, 5400.0, statistic, limit) == pytest.approx(limit, rel=1e-9)
    for name in rows:                                   # each alone, the others at zero, over the fix noise
        alone, _ = allocated_model(rows, "alone_max", only=name)
        assert cep_of(alone, 5400.0, statistic, limit) == pytest.approx(limit, rel=1e-9), name
    # the floor the JSON reports is the fix noise's own CEP (every source at zero)
    floor, _ = allocated_model(rows, "alone_max", only="")
    assert doc["floor_rad"] * DESIGN.earth.radius == pytest.approx(cep_of(floor, 5400.0, statistic, limit / 2),
                                                                   rel=1e-9)


def test_a_source_at_zero_the_onboard_filter_does_not_model(tmp_path):
    # the random constant at 0: the design models no such bias (suboptimal once the truth has one), and the
    # allocation reads its rows from a run at one display unit
    start = {"gyro bias x": 0.0}
    design = loads(model_text(start), source="start.toml")
    _, _, rows = cli_allocate(tmp_path, "horizontal CEP95 <= 300 m @ 1.5 h", start)
    joint, _ = allocated_model(rows, "allocated")
    assert cep_of(joint, 5400.0, "CEP95", 300.0, design) == pytest.approx(300.0, rel=1e-9)
    alone, _ = allocated_model(rows, "alone_max", only="gyro bias x")
    assert cep_of(alone, 5400.0, "CEP95", 300.0, design) == pytest.approx(300.0, rel=1e-9)


def test_several_requirements_each_met_as_reported(tmp_path):
    # the model file's two CEPs at two times: per source the smaller magnitude; the oracle's CEP of the joint
    # allocation at each time is the reported one, within its limit, and each source alone meets both
    reqs = ('[[requirements]]\noutput = "horizontal"\nstatistic = "CEP50"\nlimit = "150 m"\ntime = "1.5 h"\n'
            '[[requirements]]\noutput = "horizontal"\nstatistic = "CEP95"\nlimit = "200 m"\ntime = "75 min"\n')
    r = run("allocate", write(tmp_path / "two.toml", requirements=reqs), "--filter", "--format", "json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    rows = {s["name"]: s for s in doc["sources"]}
    radius = DESIGN.earth.radius
    joint, _ = allocated_model(rows, "allocated")
    binding = []
    for check, (statistic, t, limit) in zip(doc["requirements"], [("CEP50", 5400.0, 150.0), ("CEP95", 4500.0, 200.0)]):
        got = cep_of(joint, t, statistic, limit)
        assert got == pytest.approx(check["predicted_allocated_rad"] * radius, rel=1e-9)
        assert got <= limit * (1 + 1e-9)
        binding.append(got / limit)
        for name in rows:
            alone, _ = allocated_model(rows, "alone_max", only=name)
            assert cep_of(alone, t, statistic, limit) <= limit * (1 + 1e-9), (name, statistic)
    assert max(binding) > 0.99


def test_the_root_sum_square_with_the_floor_would_miss_the_limit(tmp_path):
    # what 2DRMS's exact rule would give for a CEP: hypot(contribution, floor) = L, percents off the oracle
    _, doc, rows = cli_allocate(tmp_path, "horizontal CEP50 <= 150 m @ 1.5 h")
    floor = doc["floor_rad"] * DESIGN.earth.radius
    name = "gyro drift x"
    s = rows[name]["sensitivity_rad_per_unit"]         # the source's own CEP per display unit, rad
    hypot_value = math.sqrt(150.0**2 - floor**2) / (s * DESIGN.earth.radius)
    alone, _ = allocated_model({**rows, name: {**rows[name], "alone_max": hypot_value}}, "alone_max", only=name)
    got = cep_of(alone, 5400.0, "CEP50", 150.0)
    assert abs(got / 150.0 - 1) > 1e-3
    assert rows[name]["alone_max"] != pytest.approx(hypot_value, rel=1e-3)


def test_the_gate_passes_the_allocation_on_the_limit_and_fails_one_percent_tighter(tmp_path):
    req = "horizontal CEP95 <= 300 m @ 1.5 h"
    start, _, rows = cli_allocate(tmp_path, req)
    values = {n: s["allocated"] for n, s in rows.items()}

    def gate(values, text):
        path = write(tmp_path / "gated.toml", values)
        r = run("gate", path, "--filter", "--design", start, "--require", text, "--format", "json")
        assert r.returncode in (0, 1), r.stderr
        return r.returncode, json.loads(r.stdout)["requirements"][0]["predicted_si"]

    code, got = gate(values, req)
    assert got == pytest.approx(300.0, rel=1e-9)
    assert gate({n: v * (1 - 2e-9) for n, v in values.items()}, req)[0] == 0          # a hair inside: passes
    assert gate(values, "horizontal CEP95 <= 297 m @ 1.5 h")[0] == 1                  # 1 % tighter: fails


@settings(max_examples=examples(4), deadline=None)
@given(statistic=st.sampled_from(["CEP50", "CEP95"]), factor=st.floats(1.05, 4.0),
       weight=st.floats(0.2, 5.0))
def test_any_limit_and_probability_is_met_with_equality(statistic, factor, weight):
    # library call (no CLI): limits from just above the fix noise's floor to four times it, uneven weights
    floor = {"CEP50": 68.7, "CEP95": 144.4}[statistic]      # the fix noise's CEP at 1.5 h, m (rounded up)
    limit = floor * factor
    req = parse_requirement(f"horizontal {statistic} <= {limit!r} m @ 1.5 h")
    weights = {"gyro bias x": 1.0, "gyro bias y": weight, "gyro drift x": 1.0}
    a = allocate_all(DESIGN, [req], weights=weights, predict=filter_prediction(DESIGN))
    values = {s.name: s.shown(s.allocated) for s in a.sources}
    joint = loads(model_text(values), source="joint.toml")
    assert cep_of(joint, 5400.0, statistic, limit) == pytest.approx(limit, rel=1e-9)
    name = "gyro bias y"                                    # the deterministic one alone: an offset over the floor
    row = next(s for s in a.sources if s.name == name)
    alone = loads(model_text({n: (row.shown(row.alone_max) if n == name else 0.0) for n in values}), source="a.toml")
    assert cep_of(alone, 5400.0, statistic, limit) == pytest.approx(limit, rel=1e-9)


# ----------------------------------------------------------------------------- a window


WINDOW = "horizontal CEP95 <= 600 m over 55..62 min"


def _gl_probability(mean, cov, radius, nodes=160):
    """``probability`` on many times at once: the chord integral by Gauss-Legendre in θ, x = r sin θ (a coarse
    screen; the times that come close to p are then checked by the adaptive ``probability``)."""
    z, w = np.polynomial.legendre.leggauss(nodes)
    theta, w = z * math.pi / 2, w * math.pi / 2
    x, h = radius * np.sin(theta), radius * np.cos(theta)
    s_n = np.sqrt(cov[:, 0, 0])[:, None]
    slope = (cov[:, 0, 1] / cov[:, 0, 0])[:, None]
    s_e = np.sqrt(np.maximum(cov[:, 1, 1] - cov[:, 0, 1] ** 2 / cov[:, 0, 0], 0.0))[:, None]
    mu = mean[:, 1:2] + slope * (x[None, :] - mean[:, 0:1])
    inside = 0.5 * (scipy.special.erf((h - mu) / (s_e * math.sqrt(2))) - scipy.special.erf((-h - mu) / (s_e * math.sqrt(2))))
    density = np.exp(-0.5 * ((x[None, :] - mean[:, 0:1]) / s_n) ** 2) / (s_n * math.sqrt(2 * math.pi))
    return (density * inside * h[None, :]) @ w


def test_a_window_holds_at_every_second_and_touches_the_limit(tmp_path):
    _, doc, rows = cli_allocate(tmp_path, WINDOW)
    times = [float(t) for t in range(3300, 3721)]                   # every second of 55..62 min
    for column, only in [("allocated", None)] + [("alone_max", n) for n in rows]:
        model, _ = allocated_model(rows, column, only=only)
        mean, cov = gaussian(model, times)
        coarse = _gl_probability(mean, cov, 600.0)
        assert coarse.min() >= 0.95 - 1e-6, (column, only)
        worst = np.argsort(coarse)[:3]                              # the closest to the limit, adaptively
        for k in worst:
            assert probability(mean[k], cov[k], 600.0) >= 0.95 - 1e-11, (column, only, times[k])
        k = int(worst[0])                                           # the top of the sawtooth: before the fix
        assert times[k] == 3600.0, (column, only)
        assert oracle_cep(mean[k], cov[k], 0.95, 600.0) == pytest.approx(600.0, rel=1e-9), (column, only)
    assert doc["allocated_time_of_max_s"] == pytest.approx(3600.0, abs=1e-6)


# ----------------------------------------------------------------------------- the command line


def test_cli_model_file_requirement_and_markdown(tmp_path):
    req = '[[requirements]]\noutput = "horizontal"\nstatistic = "CEP50"\nlimit = "150 m"\ntime = "1.5 h"\n'
    path = write(tmp_path / "m.toml", requirements=req)
    started = time.perf_counter()
    r = run("allocate", path, "--filter")
    seconds = time.perf_counter() - started
    assert r.returncode == 0, r.stderr
    assert "horizontal CEP50 <= 150 m @ 1.5 h" in r.stdout and "gyro bias y" in r.stdout
    assert seconds < 5.0


def test_cli_the_fix_noise_alone_over_the_limit_is_one_line_exit_2(tmp_path):
    path = write(tmp_path / "m.toml")
    for req in ("horizontal CEP50 <= 50 m @ 1.5 h", "horizontal CEP95 <= 400 m over 55..62 min"):
        r = run("allocate", path, "--filter", "--require", req)
        assert r.returncode == 2 and r.stdout == "", r.stderr
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"errbudget: {req}: "), r.stderr
        assert "what no source changes) already reaches the limit" in lines[0]
        assert " m (the actual estimation error of the onboard filter" in lines[0]


def test_cli_a_fix_interval_with_a_cep_is_refused_exit_2(tmp_path):
    path = write(tmp_path / "m.toml")
    r = run("allocate", path, "--filter", "--require", "horizontal CEP50 <= 150 m @ 1.5 h", "--param",
            "fixes.interval")
    assert r.returncode == 2 and r.stdout == "" and "expected an output requirement for fixes" in r.stderr


# ----------------------------------------------------------------------------- sensitivity --filter


def test_sensitivity_of_a_cep_over_the_fix_noise_is_the_oracles_difference(tmp_path):
    # E_i = d ln CEP / d ln v_i: the oracle's central difference of runs with source i at (1 ± h) v_i, the
    # onboard filter as designed; a window's at the time of its largest value (the top before the fix at 1 h)
    path = write(tmp_path / "m.toml")
    reqs = [("horizontal CEP95 <= 300 m @ 1.5 h", "CEP95", 5400.0), (WINDOW, "CEP95", 3600.0)]
    r = run("sensitivity", path, "--filter", *[a for q, _, _ in reqs for a in ("--require", q)], "--param",
            "tuning.lag", "--format", "json")
    assert r.returncode == 0, r.stderr
    rows = {row["name"]: row for row in json.loads(r.stdout)["rows"]}
    h = 1e-3
    base = {name: value for name, _, _, _, value, _ in SOURCES}
    for j, (_, statistic, t) in enumerate(reqs):
        total = 0.0
        for name in base:
            up = cep_of(loads(model_text({**base, name: base[name] * (1 + h)}), source="u.toml"), t, statistic, 300.0)
            down = cep_of(loads(model_text({**base, name: base[name] * (1 - h)}), source="d.toml"), t, statistic, 300.0)
            want = (math.log(up) - math.log(down)) / (math.log1p(h) - math.log1p(-h))
            got = rows[f"sources.{name}.value"]["elasticity"][j]
            assert got == pytest.approx(want, abs=1e-6), (name, statistic, t)
            total += got
        assert 0.0 < total < 1.0                    # the fix noise takes the rest
