"""Three-axis models with a differentiator lag: the filter's rows add up to its total, and every row is
homogeneous in its source's magnitude, for lags from 0 to 100 ms.

With a lag T > 0 and the pendulum's own inertia J_P the loop has a pole at 1/(gamma T), gamma = J_P/(J_P +
K(1 - delta)) ~ 8e-9, i.e. 1.3e11 rad/s at T = 1 ms, beside Schuler (1.2e-3 rad/s). The discretisation of a
white drift over a step then carries rounding of about 1e-5 of the slow part (the cancellation between the
white drift entering the position error directly and the fast loop's tracking of it; docs/kalman.md,
'The filter's error budget').
Before, the filter discretised each source's noise and the total's noise separately, so the rows' RSS
missed the total by up to 5.5e-5, and a white row at two magnitudes was not in proportion (allocate's own
check failed by 7e-6). Now a source's noise is discretised at unit magnitude and scaled (exactly
homogeneous), and the total's noise is the rows' noise columns together (exactly additive).

Oracles: the sum of squares of the rows (independent per-source propagations) against the joint
propagation; the magnitude scaling law var(c v) = c^2 var(v) of a linear model.
"""

from __future__ import annotations

import json

import mpmath as mp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis_profiles import examples

from clihelpers import run
from errbudget.engine.budget import run_budget
from errbudget.filtering.run import run_filter
from errbudget.model.fixes import parse_fix
from errbudget.plant.mechanisation import build_plant
from errbudget.stochastic.discretize import discretize
from errbudget.stochastic.sources import augment
from modelhelpers import make, model_text

SOURCES = [
    {"name": "white x", "acts_on": "float_torque", "axis": "x", "kind": "white", "value": "0.001 deg/sqrt(h)"},
    {"name": "white y", "acts_on": "float_torque", "axis": "y", "kind": "white", "value": "0.002 deg/sqrt(h)"},
    {"name": "walk z", "acts_on": "float_torque", "axis": "z", "kind": "random_walk", "value": "0.0001 deg/h/sqrt(h)"},
    {"name": "bias x", "acts_on": "float_torque", "axis": "x", "kind": "random_constant", "value": "0.01 deg/h"},
    {"name": "friction y", "acts_on": "pendulum_torque", "axis": "y", "kind": "deterministic", "value": "50 dyn*cm"},
]


def _model(lag_s: float, mechanisation: str = "type2-3axis", sources=SOURCES):
    if mechanisation == "type1-3axis":   # type 1's equatorial gyros: constants on their inertial channel
        sources = [dict(s, acts_on="float_torque_inertial") if s["kind"] == "random_constant" else s for s in sources]
        sources = [s for s in sources if not (s["kind"] == "random_walk" and s["axis"] != "z")]
    return make(mechanisation, sources=sources,
                earth={"latitude": "59 deg"}, tuning={"mistuning": 0.0, "lag": f"{lag_s!r} s"},
                pendulum={"unbalance": "0.2 kg*m", "moment_of_inertia": "1e-2 kg*m^2"},
                gyro={"coupling": "iii"}, motion={"speed": "250 m/s", "course": "90 deg"})


def _check_rows_add_up(result):
    rows = np.array([c.rms for c in result.contributions])           # (sources + fixes, R, p)
    rss = np.sqrt(np.sum(rows**2, axis=0))
    np.testing.assert_allclose(rss, result.actual_rms, rtol=1e-9, atol=0.0)


@settings(max_examples=examples(6), deadline=None)
@given(lag=st.one_of(st.just(0.0), st.floats(1e-3, 0.1)),
       mechanisation=st.sampled_from(["type1-3axis", "type2-3axis"]))
def test_filter_rows_add_up_to_the_total_for_any_lag(lag, mechanisation):
    model = _model(lag, mechanisation)
    result = run_filter(model, [5400.0, 7200.0], fixes=[parse_fix("north,east 50 m every 1 h")])
    _check_rows_add_up(result)


@pytest.mark.parametrize("lag", [0.0, 1e-3, 1e-3 + 1e-15, 3e-3, 1e-2, 0.1])
def test_filter_rows_add_up_at_the_lags_of_the_issue(lag):
    result = run_filter(_model(lag), [3600.0, 4 * 3600.0], fixes=[parse_fix("north,east 50 m every 1 h")])
    _check_rows_add_up(result)


def test_filter_cli_total_is_the_rss_of_its_rows_at_a_lag_of_one_millisecond(tmp_path):
    """The issue's case: ``tuning.lag = "0.001000000000001 s"`` gave 6.886197e-05 against 6.886292e-05."""
    text = tmp_path / "m.toml"
    text.write_text(model_text("type2-3axis", SOURCES, earth={"latitude": "59 deg"},
                               tuning={"mistuning": 0.0, "lag": "0.001000000000001 s"},
                               gyro={"coupling": "iii"}, motion={"speed": "250 m/s", "course": "90 deg"}))
    r = run("filter", text, "--fix", "north,east 50 m every 1 h", "--at", "4h", "--format", "json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    for out in doc["outputs"]:
        rows = np.array([s["rms_rad"][out] for s in doc["sources"]])
        np.testing.assert_allclose(np.sqrt((rows**2).sum(axis=0)), doc["total_rms_rad"][out], rtol=1e-9)


@pytest.mark.parametrize("lag", [0.0, 1e-3, 3e-3, 1e-2, 0.1])
@pytest.mark.parametrize("name", ["white x", "walk z"])
def test_a_noise_row_is_homogeneous_in_its_magnitude(lag, name):
    """var(c v) = c^2 var(v): the budget row of a white drift (a random walk) at 0.0037x its magnitude, to
    1e-12 -- what an allocation puts back into the model and checks."""
    scale = 0.0037
    base = run_budget(_model(lag), [1800.0, 3600.0, 7200.0]).contribution(name).rms
    value = next(s for s in SOURCES if s["name"] == name)["value"]
    number, unit = value.split(" ", 1)
    scaled_sources = [dict(s, value=f"{float(number) * scale!r} {unit}") if s["name"] == name else s
                      for s in SOURCES]
    scaled = run_budget(_model(lag, sources=scaled_sources), [1800.0, 3600.0, 7200.0]).contribution(name).rms
    np.testing.assert_allclose(scaled, scale * base, rtol=1e-12)


def _eigen_reference(a, w, h, dt):
    """H Q_d H^T by an eigen-decomposition at 50 digits (mpmath): with A = V diag(l) V^-1 and
    W~ = V^-1 W V^-H, Q_d = V [W~_ij (e^{(l_i + conj l_j) dt} - 1)/(l_i + conj l_j)] V^H."""
    with mp.workdps(50):
        lam, v = mp.eig(mp.matrix(a.tolist()))
        vi = mp.inverse(v)
        wt = vi * mp.matrix(w.tolist()) * vi.transpose_conj()
        n = a.shape[0]
        qt = mp.matrix(n, n)
        for i in range(n):
            for j in range(n):
                s = lam[i] + mp.conj(lam[j])
                qt[i, j] = wt[i, j] * (mp.expm1(s * dt) / s if abs(s) > mp.mpf(10) ** -40 else dt)
        r = mp.matrix(h.tolist()) * (v * qt * v.transpose_conj()) * mp.matrix(h.tolist()).T
        return np.array([float(mp.re(r[i, i])) for i in range(r.rows)])


@pytest.mark.parametrize("lag, bound", [(1e-3, 1e-4), (1e-2, 2e-7), (0.1, 1e-8)])
def test_white_drift_discretisation_against_a_50_digit_eigen_reference(lag, bound):
    """The known limit, measured: over 1 h a white drift on gyro x gives the output variance to 3.3e-5 at a
    1 ms lag (the lag pole at 1.3e11 rad/s), 4e-8 at 10 ms and 3e-9 at 100 ms (1.3e9 rad/s); at lag 0 to
    rounding. The filter's rows add up and scale exactly whatever this rounding (tests above); its size is
    what docs/kalman.md states, and what a better discretisation of the stiff loop would lower."""
    model = _model(lag)
    plant = build_plant(model)
    system = augment(plant, model.source("white x"))
    _, q = discretize(system.f, system.w, 3600.0)
    ref = _eigen_reference(system.f, system.w, system.h, 3600.0)
    got = np.diag(system.h @ q @ system.h.T)
    np.testing.assert_allclose(got, ref, rtol=bound)
