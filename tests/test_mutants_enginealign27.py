"""Tests written for the surviving mutants of the fourth sample (seed 27) in engine/budget.py,
engine/horizontal.py and alignment/ (docs/testing.md, "Mutation testing"), each against an oracle of its own:

* the WGS84 meridian and prime-vertical radii in closed form, R_M = a (1 - e²) / W³ and R_N = a / W with
  W = sqrt(1 - e² sin² L) (a and e² from NIMA TR8350.2, written here): what a voyage's result carries as the
  metres per radian of its north and east outputs at the start latitude;
* the documented contract of the budget's stability check: a random constant on an unstable loop is
  refused, naming the source, on a voyage as on the frozen plant of the same model (``run_budget``'s), while a
  deterministic response on the same loop may grow and is not refused;
* the exact one-line message and field of a budget without north and east outputs (the CLI pins them);
* the SD of the mean of n independent samples, σ/√n, with n = window / sampling interval the number of
  pick-off samples in the coarse window, and the variance q²/dt of a white tilt of root PSD q (rad √s, the
  torque over m g h, report eq. 1.18) read over one sampling interval dt, at intervals other than 1 s;
* ``missing_values``' docstring: each key only where that figure is nan, its value saying why; a speed-up
  that is nan because the Kalman filter never reaches the limit says the Kalman time's reason, one that is
  nan because the filter is within the limit at time 0 says so.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from errbudget.alignment import missing_values, run_alignment
from errbudget.alignment.coarse import measurement_sds
from errbudget.alignment.kalman import filter_model
from errbudget.engine.budget import BudgetResult, run_budget, voyage_budget
from errbudget.engine.horizontal import horizontal_covariance, horizontal_error, source_covariances
from errbudget.errors import InputError, NumericalError
from errbudget.model.alignment import config_of
from errbudget.model.modelfile import loads
from errbudget.model.parameters import Model, Source

from alignment_fixtures import three_axis_model
from test_voyage import LEGS, voyage_model

A_WGS, E2_WGS = 6378137.0, 6.69437999014e-3          # WGS84 semi-major axis, m, and first eccentricity squared


# ----------------------------------------------------------------------------- engine/budget.py

def test_a_wgs84_voyage_budget_carries_the_meridian_and_prime_vertical_radii():
    """The metres of a voyage's north and east outputs are R_M and R_N at the start latitude (48 deg N),
    as the stationary budget of the same model has them: not None (the sphere's radius for both)."""
    s = math.sin(math.radians(48.0))
    w = math.sqrt(1.0 - E2_WGS * s * s)
    want = {"north": A_WGS * (1.0 - E2_WGS) / w**3, "east": A_WGS / w}
    model = loads(voyage_model("type2-3axis", "wgs84", legs=LEGS[:2]))
    still = loads(voyage_model("type2-3axis", "wgs84", legs=[]))
    for result in (voyage_budget(model, [3600.0]), run_budget(still, [3600.0])):
        assert result.radii is not None and set(result.radii) == set(want)
        for out, r in want.items():
            assert result.radii[out] == pytest.approx(r, rel=1e-12)


def _mistuned(kind: str, *, motion: bool = False) -> Model:
    """A voyage (two legs, or a [motion] at 8 m/s on course 030) whose Schuler loop is mistuned by 0.9:
    under way, unstable (a pole in the right half plane beyond the track's growth allowance), driven by one
    gyro drift of ``kind``. The model file check refuses such a loop, so the mistuning is set on the loaded
    model, as a caller (a sweep point) may."""
    text = voyage_model("type2-3axis", "sphere", legs=[] if motion else LEGS[:2],
                        sources=[("gx", "float_torque", "x", "0.01 deg/h", kind)])
    if motion:
        text = text.replace("[[sources]]", '[motion]\nspeed = "8 m/s"\ncourse = "30 deg"\n[[sources]]', 1)
    model = loads(text)
    return dataclasses.replace(model, tuning=dataclasses.replace(model.tuning, mistuning=0.9))


def test_a_voyage_refuses_a_random_constant_on_an_unstable_loop_as_the_frozen_budget_does():
    message = r"^source 'gx': the loop is unstable \(pole at \+[0-9.e-]+[+-][0-9.e-]+j rad/s\) and driven by a random"
    with pytest.raises(NumericalError, match=message):       # the start point's plant for all time
        run_budget(_mistuned("random_constant", motion=True), [3600.0], frozen=True)
    for motion in (True, False):                              # along the track
        with pytest.raises(NumericalError, match=message):
            voyage_budget(_mistuned("random_constant", motion=motion), [3600.0])
    # a known (deterministic) input's response may grow: not refused, on the voyages or frozen
    for motion in (True, False):
        assert np.all(np.isfinite(voyage_budget(_mistuned("deterministic", motion=motion), [3600.0]).total_rms))
    assert np.all(np.isfinite(run_budget(_mistuned("deterministic", motion=True), [3600.0], frozen=True).total_rms))


# ----------------------------------------------------------------------------- engine/horizontal.py

@pytest.mark.parametrize("outputs", [("north", "azimuth"), ("x_tilt", "y_tilt", "azimuth"), ("east", "down")])
@pytest.mark.parametrize("call", [horizontal_covariance, horizontal_error, source_covariances])
def test_a_budget_without_north_and_east_is_refused_with_the_exact_message(outputs, call):
    budget = BudgetResult(model="m", mechanisation="type2-3axis", times=np.array([3600.0]), outputs=outputs,
                          radius=6.4e6)
    with pytest.raises(InputError) as exc:
        call(budget, Model(name="m", mechanisation="type2-3axis"))
    assert (exc.value.field, exc.value.message) == (
        "output", "expected a budget with north and east outputs, found " + ", ".join(outputs))


# ----------------------------------------------------------------------------- alignment/coarse.py

@pytest.mark.parametrize("window, interval", [(60.0, 0.5), (30.0, 0.25), (600.0, 2.0), (120.0, 4.0)])
def test_the_coarse_window_average_has_the_sd_of_the_mean_of_its_samples(window, interval):
    # no bias: the window average of n = window / interval pick-off samples, each of variance
    # σ_p² + q²/dt (pick-off noise and a white tilt of root PSD q read over dt = interval), has SD
    # sqrt((σ_p² + q²/dt) / n)
    q_torque = 2e-6                                   # N m √s
    base = three_axis_model(white=False)
    srcs = (Source("x pendulum noise", "pendulum_torque", "white", q_torque, axis="x"),
            Source("z gyro noise", "float_torque", "white", 1e-8, axis="z"))
    m = Model(name="coarse", mechanisation="type2", sources=srcs, extra=base.extra)
    cfg = dataclasses.replace(config_of(m), measurement_interval=interval, coarse_window=window)
    q = q_torque / (m.pendulum.unbalance * m.earth.gravity)
    samples = round(window / interval)
    g_sd, _ = measurement_sds(m, cfg)
    assert g_sd == pytest.approx(math.sqrt((cfg.pickoff_noise_sd**2 + q * q / interval) / samples), rel=1e-12)


# ----------------------------------------------------------------------------- alignment/kalman.py

@pytest.mark.parametrize("interval", [0.5, 1.0, 2.0])
@pytest.mark.parametrize("q_torque", [2e-6, 5e-5])
def test_the_fine_filters_measurement_noise_is_the_pickoff_noise_plus_the_white_tilt_over_one_sample(
        interval, q_torque):
    # a white tilt of root PSD q (rad √s) read over one sampling interval dt has variance q²/dt; only the x
    # pick-off has one here, the y pick-off has the pick-off noise alone
    base = three_axis_model(white=False)
    srcs = base.sources + (Source("x pendulum noise", "pendulum_torque", "white", q_torque, axis="x"),)
    m = Model(name="fine", mechanisation="type2", sources=srcs, extra=base.extra)
    cfg = dataclasses.replace(config_of(m), measurement_interval=interval)
    q = q_torque / (m.pendulum.unbalance * m.earth.gravity)
    fm = filter_model(m, cfg)
    sp2 = cfg.pickoff_noise_sd**2
    np.testing.assert_allclose(fm.r, np.diag([sp2 + q * q / interval, sp2]), rtol=1e-12, atol=0.0)
    assert fm.dt == interval


# ----------------------------------------------------------------------------- alignment/__init__.py

def test_a_speedup_undefined_because_the_kalman_filter_never_reaches_the_limit_says_why():
    # 60 s of alignment: the classical loop settles (a settling time), the Kalman SD never comes within
    # 1.1 times the limit, so the speed-up is nan for the Kalman time's reason
    res = run_alignment(three_axis_model(duration=60.0), method="classical", seed=None)
    assert math.isfinite(res.classical.settling_time_s) and math.isnan(res.kalman_time_to_classical_limit_s)
    assert math.isnan(res.speedup)
    why = missing_values(res)
    assert set(why) == {"kalman_time", "speedup"}
    assert why["kalman_time"] == ("none: the Kalman azimuth SD stays above 1.1 times the classical limit up "
                                  "to 60 s")
    assert why["speedup"] == why["kalman_time"]


def test_a_speedup_undefined_because_the_limit_is_reached_at_time_0_says_so():
    # initial SDs far below the bias-limited limit: both the classical settling time and the Kalman time
    # are 0, and the speed-up 0/0 is nan, said to be so because the filter is within the limit at once
    base = three_axis_model(duration=60.0)
    cfg = dataclasses.replace(config_of(base), initial_azimuth_sd=1e-9, initial_tilt_sd=1e-9)
    res = run_alignment(dataclasses.replace(base, extra={**base.extra, "alignment": cfg}), method="classical",
                        seed=None)
    assert res.kalman_time_to_classical_limit_s == 0.0 and math.isfinite(res.classical.settling_time_s)
    assert math.isnan(res.speedup)
    assert missing_values(res) == {"speedup": "none: the Kalman filter reaches the limit at once (time 0)"}

