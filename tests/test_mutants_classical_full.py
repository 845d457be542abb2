"""Tests written for the survivors in alignment/classical.py of the FULL mutmut run of alignment/.

Oracles, each independent of the code under test:

* the loop's state and input matrices written here from the classical module docstring (report
  5.41-5.43, 5.51-5.54): the rate errors e_x, e_y and the five implicit equations as residuals
  r(xdot, x, u) = 0, read off as M xdot + P x + Q u = 0 by evaluating them on unit vectors, and solved
  for xdot; the polar drive as its docstring states it (S_z = S_p |sin L|, no x-gyro term);
* the report's characteristic polynomial for ``couplings="report"`` (module docstring): the report's
  cubic times the x loop's D^2 + tau ws^2 D + ws^2, its coefficients written here;
* the augmented system written here from ``augmented_system``'s docstring: bias columns through the
  oracle's input matrix, a Gauss-Markov bias as u' = -u/T + w with E[w w] = 2 sd^2 / T, a random walk's
  root PSD squared, the white drift and tilt noise through the oracle's input columns, the initial loop
  state with ``s = e`` at rest, and ``only`` zeroing every other contribution; its SD by Van Loan's
  method with scipy's ``expm`` from t = 0 to each time directly (no stepping);
* the Ornstein-Uhlenbeck SD in closed form, p0 e^{-2 lam t} + q/(2 lam) (1 - e^{-2 lam t});
* the documented contracts: the verdict's text (1/|Re p| as time constant or growth time, the 1e-9
  relative margin), the result's fields when unstable (nan steady SD of three outputs, empty long
  history), the default grid (``cfg.duration`` in at most 1000 steps), the long grid (2001 points up to
  10 slowest time constants), the settling time as the first grid time after which the azimuth SD stays
  within 10 % of its steady value, ``propagate_sd``'s refusals and their labels, its rounding of steps
  to 1 ns and its uniform-grid path (the engine's, whose overflow it reports in the engine's words).
"""

from __future__ import annotations

import math
import warnings
from fractions import Fraction

import numpy as np
import pytest
import scipy.linalg

from errbudget.alignment.classical import (augmented_system, classical_loop, loop_matrices, propagate_sd,
                                           stability_verdict)
from errbudget.errors import NumericalError
from errbudget.model.alignment import CHANNELS, AlignmentConfig, alignment_sources, config_of
from errbudget.model.parameters import Model, Source
from alignment_fixtures import DEG_H, DEG_RT_H, DYN_CM, three_axis_model

_OUT = (0, 2, 4)


# ----------------------------------------------------------------------------- the oracle loop

def _oracle_loop(*, latitude, rotation_rate, gravity, radius, coupling, tau, couplings="exact",
                 north_velocity=0.0, damp_x=True, drive="z"):
    """(a, b) of the loop from the module docstring's equations, states (c_x, s_x, c_y, s_y, c_z), inputs
    (eps_x, eps_y, eps_z, b_x, b_y, L')."""
    X = 1.0 if couplings == "exact" else 0.0
    wh, wv = rotation_rate * math.cos(latitude), rotation_rate * math.sin(latitude)
    ws2, tl, ld = gravity / radius, math.tan(latitude), north_velocity / radius
    tx = tau if damp_x else 0.0
    sz = coupling * abs(math.sin(latitude)) if drive == "polar" else coupling

    def residuals(xd, x, u):
        cx, sx, cy, sy, cz = x
        cxd, sxd, cyd, syd, czd = xd
        epx, epy, epz, bx, by, ldot = u
        ex = X * ld * cz - X * wv * cy - cxd + epx          # e = phi - omega_I (5.41)
        ey = wh * cz + X * wv * cx - cyd + epy
        r = [tx * sxd + sx - ex,                             # s = F(D) e
             sxd - ws2 * (cx - bx) + X * tl * (wh * ey - ld * ex),
             tau * syd + sy - ey,
             syd - ws2 * (cy - by) + 2 * X * wv * ex]
        if drive == "z":   # cdot_z = -Omega_H c_y - c_x L' + e_x tanL - S_z e_y + S_z L' + eps_z (report: eps_x tanL)
            r.append(czd + wh * cy + X * cx * ld - tl * (X * ex + (1 - X) * epx) + sz * ey - sz * ldot - epz)
        else:              # cdot_z = -Omega_H c_y - c_x L' - S_p |sinL| (e_y - L') + eps_z
            r.append(czd + wh * cy + X * cx * ld + sz * (ey - ldot) - epz)
        return np.array(r)

    z5, z6 = np.zeros(5), np.zeros(6)
    M = np.column_stack([residuals(e, z5, z6) for e in np.eye(5)])
    P = np.column_stack([residuals(z5, e, z6) for e in np.eye(5)])
    Q = np.column_stack([residuals(z5, z5, e) for e in np.eye(6)])
    return -np.linalg.solve(M, P), -np.linalg.solve(M, Q)


def _loop_args(model, cfg):
    e = model.earth
    drive = "polar" if model.mechanisation.startswith("type1") else "z"
    return dict(latitude=e.latitude, rotation_rate=e.rotation_rate, gravity=e.gravity, radius=e.radius,
                coupling=cfg.gyrocompass_coupling, tau=cfg.damping_time_constant, drive=drive)


def _oracle_augmented(model, cfg, couplings, only=None):
    """(A, W, P0) of the loop plus bias states, from ``augmented_system``'s docstring."""
    a, b = _oracle_loop(**_loop_args(model, cfg), couplings=couplings)
    src = alignment_sources(model)
    nb = len(src.biases)
    n = 5 + nb
    A, W = np.zeros((n, n)), np.zeros((n, n))
    A[:5, :5] = a
    for k, bb in enumerate(src.biases):
        A[:5, 5 + k] = b[:, :3] @ np.array(bb.vector) if bb.is_drift else b[:, CHANNELS.index(bb.channel)]
        keep = only is None or only == bb.name
        if math.isfinite(bb.correlation_time):
            A[5 + k, 5 + k] = -1.0 / bb.correlation_time
            W[5 + k, 5 + k] += keep * 2.0 * bb.sd**2 / bb.correlation_time
        W[5 + k, 5 + k] += keep * bb.walk_root_psd**2
    if only in (None, "drift noise"):
        W[:5, :5] += b[:, :3] @ src.drift_psd @ b[:, :3].T
    if only in (None, "tilt noise"):
        for k in range(2):
            W[:5, :5] += src.tilt_root_psd[k] ** 2 * np.outer(b[:, 3 + k], b[:, 3 + k])
    X = 1.0 if couplings == "exact" else 0.0
    e = model.earth
    wh, wv = e.rotation_rate * math.cos(e.latitude), e.rotation_rate * math.sin(e.latitude)
    # initial state from (c_x, c_y, c_z, biases): c as drawn, s = e at rest (cdot = 0, L' = 0)
    J = np.zeros((n, 3 + nb))
    J[0, 0], J[2, 1], J[4, 2] = 1.0, 1.0, 1.0
    J[1, 1] = -X * wv                      # s_x = e_x = -X Omega_V c_y + eps_x
    J[3, 2], J[3, 0] = wh, X * wv          # s_y = e_y = Omega_H c_z + X Omega_V c_x + eps_y
    for k, bb in enumerate(src.biases):
        J[5 + k, 3 + k] = 1.0
        if bb.is_drift:
            J[1, 3 + k], J[3, 3 + k] = bb.vector[0], bb.vector[1]
    init = 1.0 if only in (None, "initial") else 0.0
    d = [init * cfg.initial_tilt_sd**2] * 2 + [init * cfg.initial_azimuth_sd**2]
    d += [bb.sd**2 if only in (None, bb.name) else 0.0 for bb in src.biases]
    return A, W, J @ np.diag(d) @ J.T


def _van_loan_sd(A, W, P0, times, idx=_OUT):
    """SD of the states ``idx`` at each time from 0 directly: P(t) = Phi P0 Phi' + Qd by Van Loan's expm over
    t / m, repeated m times (m = ceil(t / 500 s), so that e^{-A h} of the Van Loan block stays small)."""
    n = A.shape[0]
    out = []
    for t in times:
        P = P0
        m = max(1, math.ceil(t / 500.0))
        E = scipy.linalg.expm(np.block([[-A, W], [np.zeros((n, n)), A.T]]) * (t / m))
        phi = E[n:, n:].T
        qd = phi @ E[:n, n:]
        for _ in range(m if t > 0 else 0):
            P = phi @ P @ phi.T + qd
        out.append(np.sqrt(np.maximum(np.diag(P)[list(idx)], 0.0)))
    return np.array(out)


# ----------------------------------------------------------------------------- models

def _sources():
    """Random-constant, Gauss-Markov and random-walk drifts and tilts, white drift and tilt noise (several of
    each, so that a bias state's index k >= 1 is exercised)."""
    s = [Source("x drift", "float_torque", "random_constant", 0.01 * DEG_H, axis="x"),
         Source("y gm drift", "float_torque", "gauss_markov", 0.02 * DEG_H, correlation_time=900.0, axis="y"),
         Source("z gm drift", "float_torque", "gauss_markov", 0.015 * DEG_H, correlation_time=2500.0, axis="z"),
         Source("y walk drift", "float_torque", "random_walk", 0.003 * DEG_H / 60.0, axis="y"),
         Source("z walk drift", "float_torque", "random_walk", 0.004 * DEG_H / 60.0, axis="z"),
         Source("x torque", "pendulum_torque", "random_constant", 50 * DYN_CM, axis="x"),
         Source("y gm torque", "pendulum_torque", "gauss_markov", 40 * DYN_CM, correlation_time=600.0, axis="y"),
         Source("x walk torque", "pendulum_torque", "random_walk", 2 * DYN_CM, axis="x"),
         Source("gyro noise", "float_torque", "white", 0.002 * DEG_RT_H),
         Source("y torque noise", "pendulum_torque", "white", 30 * DYN_CM, axis="y"),
         Source("x torque noise", "pendulum_torque", "white", 20 * DYN_CM, axis="x")]
    return tuple(s)


def _model(mech="type2", **cfg):
    base = dict(duration=900.0, gyrocompass_coupling=30.0, damping_time_constant=1500.0, initial_tilt_sd=0.3e-2,
                initial_azimuth_sd=4e-2, couplings="exact")
    base.update(cfg)
    return Model(name="classical full-run test", mechanisation=mech, sources=_sources(),
                 extra={"alignment": AlignmentConfig(**base)})


# (model, cfg passed or None, couplings override): the model's own config differs from the defaults; a passed cfg
# differs from the model's; the override differs from the cfg's couplings
_CASES = {
    "type2 exact, model's cfg": (_model(), None, None),
    "type2 report by override": (_model(), None, "report"),
    "type2, passed cfg, report": (_model(), AlignmentConfig(duration=700.0, gyrocompass_coupling=22.0,
                                                            damping_time_constant=1100.0, couplings="exact"), "report"),
    "type1 polar, exact": (_model("type1", gyrocompass_coupling=40.0), None, None),
    "type1 polar, report": (_model("type1", gyrocompass_coupling=40.0, couplings="report"), None, None),
    "type2, 0.5 s alignment": (_model(duration=0.5, measurement_interval=0.1), None, None),
}


# ----------------------------------------------------------------------------- loop_matrices

@pytest.mark.parametrize("couplings", ["exact", "report"])
@pytest.mark.parametrize("drive", ["z", "polar"])
@pytest.mark.parametrize("damp_x", [True, False])
@pytest.mark.parametrize("lat_deg", [59.35, -33.0])
def test_loop_matrices_are_the_docstring_equations(couplings, drive, damp_x, lat_deg):
    """kills full-run classical.loop_matrices #50, #51 (``damp_x=False`` ignored or tau 1 s in the x loop),
    #249, #250 (the polar drive's drift_z input +1 or -2 for -1 in the residual, i.e. cdot_z gets -eps_z or
    2 eps_z).

    The oracle solves the docstring's implicit equations written here as residuals (not the module's M, P, Q).
    """
    args = dict(latitude=math.radians(lat_deg), rotation_rate=7.292115e-5, gravity=9.8, radius=6.4e6,
                coupling=30.0, tau=1500.0, couplings=couplings, north_velocity=7.0, damp_x=damp_x, drive=drive)
    a, b = loop_matrices(**args)
    ao, bo = _oracle_loop(**args)
    scale_a, scale_b = np.max(np.abs(ao)), np.max(np.abs(bo))
    np.testing.assert_allclose(a, ao, rtol=0, atol=1e-12 * scale_a)
    np.testing.assert_allclose(b, bo, rtol=0, atol=1e-12 * scale_b)


def test_undamped_x_loop_is_a_schuler_loop_and_polar_drift_z_drives_cdot_z_alone():
    """kills full-run classical.loop_matrices #50, #51, #249, #250 (as above), by two closed forms of the
    docstring: without F(D) in the x loop and with only the report's couplings, the x loop is the undamped
    Schuler loop (poles +- i sqrt(g/r)); and eps_z enters only cdot_z, with gain 1."""
    ws = math.sqrt(9.8 / 6.4e6)
    a, b = loop_matrices(latitude=1.0, rotation_rate=7.292115e-5, gravity=9.8, radius=6.4e6, coupling=30.0,
                         tau=1500.0, couplings="report", damp_x=False, drive="polar")
    ev = np.linalg.eigvals(a[:2, :2])
    np.testing.assert_allclose(sorted(ev.imag), [-ws, ws], rtol=1e-12)
    assert np.all(np.abs(ev.real) <= 1e-12 * ws)
    np.testing.assert_allclose(b[:, 2], [0, 0, 0, 0, 1], rtol=0, atol=1e-15)


# ----------------------------------------------------------------------------- augmented_system

@pytest.mark.parametrize("case", list(_CASES))
@pytest.mark.parametrize("only", [None, "initial", "drift noise", "tilt noise", "y gm drift", "z gm drift",
                                  "z walk drift", "x walk torque", "x drift"])
def test_augmented_system_is_the_docstring_system(case, only):
    """kills full-run classical.augmented_system #3 (the model's [alignment] ignored when no cfg is passed),
    #12, #13 (the couplings or the drive not passed to the loop), #22 (one state too many), #41, #43 (a
    Gauss-Markov pole off the diagonal for k >= 1), #53, #54, #55, #57, #59, #60 (a random walk's PSD
    overwriting the Gauss-Markov intensity, subtracted, off the diagonal, doubled or cubed for squared), #83
    (tilt noise root PSD doubled for squared), #93, #95, #97, #99 (``only`` zeroing the wrong bias noises),
    #110, #115 (the exact couplings' Omega_V terms in the initial s for ``couplings="report"``).

    The oracle (A, W, P0) is written here from the docstrings (module header above).
    """
    model, cfg, couplings = _CASES[case]
    A, W, P0, names, src = augmented_system(model, cfg, couplings=couplings, only=only)
    c = cfg or config_of(model)
    Ao, Wo, P0o = _oracle_augmented(model, c, couplings or c.couplings, only)
    assert names == tuple(bb.name for bb in alignment_sources(model).biases)
    assert A.shape == Ao.shape and W.shape == Wo.shape and P0.shape == P0o.shape
    for got, want in ((A, Ao), (W, Wo), (P0, P0o)):
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12 * np.max(np.abs(want)))


# ----------------------------------------------------------------------------- classical_loop

def _report_sextic(model, cfg):
    """The report's cubic (module docstring) times the x loop's D^2 + tau ws^2 D + ws^2."""
    e = model.earth
    wh, ws2, tau = e.rotation_rate * math.cos(e.latitude), e.gravity / e.radius, cfg.damping_time_constant
    sz = cfg.gyrocompass_coupling * (abs(math.sin(e.latitude)) if model.mechanisation.startswith("type1") else 1.0)
    cubic = [1.0, tau * ws2, ws2 + wh**2 + tau * ws2 * sz * wh, ws2 * sz * wh]
    return np.polymul(cubic, [1.0, tau * ws2, ws2])


@pytest.mark.parametrize("case", list(_CASES))
def test_classical_loop_against_the_oracle_system(case):
    """kills full-run classical.classical_loop #15, #16 (the couplings or the drive not passed to the loop),
    #38 (time constants 2/|Re p|), #43, #46 (the SD history with the cfg's couplings for the override), #53,
    #60, #61, #62, #63 (the default grid: 1001 steps, 50 points, from 1 s, steps - 1 or + 2 points), #91 (the
    steady gain's sign), #101 (a source's SD "at the end" taken at 1 s when the alignment is shorter), #111,
    #115 (a bias response with the cfg's couplings), #153, #154, #157, #158 (a white-noise response with the
    model's cfg or the cfg's couplings), #236, #243, #245 (the long grid: 11 time constants, 50 or 2002
    points), #276, #278, #279 (the settling time one grid point early, after the second-last excursion, or
    two points late), #280 (``couplings`` None in the result).

    Oracles: the system written here from the docstrings, its SD by Van Loan with scipy's expm directly from
    0 to each time, the steady state x = -a^-1 b u of the oracle loop, the report's polynomial written here,
    the settling time's definition applied to the result's long history (itself checked against the oracle).
    """
    model, cfg, couplings = _CASES[case]
    res = classical_loop(model, cfg, couplings=couplings)
    c = cfg or config_of(model)
    cpl = couplings or c.couplings
    assert res.couplings == cpl
    a, b = _oracle_loop(**_loop_args(model, c), couplings=cpl)
    poles = np.linalg.eigvals(a)
    scale = np.max(np.abs(poles))
    assert res.stable and np.all(poles.real < 0)
    # poles (sorted by real part, as the result's), time constants 1/|Re p|
    np.testing.assert_allclose(np.sort_complex(res.poles), np.sort_complex(poles), rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(np.sort(res.time_constants), np.sort(1.0 / np.abs(poles.real)), rtol=1e-6)
    if cpl == "report":
        np.testing.assert_allclose(res.polynomial, _report_sextic(model, c), rtol=1e-8,
                                   atol=1e-14 * np.max(np.abs(_report_sextic(model, c))))
    # the default grid: the duration in min(steps, 1000) steps
    steps = min(max(1, round(c.duration / c.measurement_interval)), 1000)
    np.testing.assert_array_equal(res.times_s, np.linspace(0.0, c.duration, steps + 1))
    A, W, P0 = _oracle_augmented(model, c, cpl)
    pick = np.unique(np.r_[np.arange(0, len(res.times_s), 97), len(res.times_s) - 1])
    want = _van_loan_sd(A, W, P0, res.times_s[pick])
    np.testing.assert_allclose(res.std_rad[pick], want, rtol=1e-7, atol=1e-14)
    # responses: one per bias (steady at +1 SD, SD at the end alone), then the white noises
    gain = -np.linalg.solve(a, b)[list(_OUT)]
    src = alignment_sources(model)
    assert len(res.responses) == len(src.biases) + 2
    var = np.zeros(3)
    for r, bb in zip(res.responses, src.biases):
        assert (r.name, r.channel) == (bb.name, bb.channel)
        col = (gain[:, :3] @ np.array(bb.vector) if bb.is_drift else gain[:, CHANNELS.index(bb.channel)]) * bb.sd
        np.testing.assert_allclose(r.steady_rad, col, rtol=1e-7, atol=1e-15)
        var += col**2
        Ak, Wk, P0k = _oracle_augmented(model, c, cpl, bb.name)
        np.testing.assert_allclose(r.sd_at_duration_rad, _van_loan_sd(Ak, Wk, P0k, [c.duration])[0],
                                   rtol=1e-7, atol=1e-16)
    for r, label in zip(res.responses[len(src.biases):], ("drift noise", "tilt noise")):
        assert (r.name, r.channel, r.steady_rad) == (f"white {label}", label.replace(" ", "_"), (0.0, 0.0, 0.0))
        Ak, Wk, P0k = _oracle_augmented(model, c, cpl, label)
        np.testing.assert_allclose(r.sd_at_duration_rad, _van_loan_sd(Ak, Wk, P0k, [c.duration])[0],
                                   rtol=1e-7, atol=1e-16)
    np.testing.assert_allclose(res.steady_sd_rad, np.sqrt(var), rtol=1e-7)
    # the long grid: 2001 points to 10 slowest time constants (at least the duration)
    hor = max(c.duration, 10.0 / np.min(np.abs(poles.real)))
    assert res.long_times_s.shape == (2001,) and res.long_times_s[0] == 0.0
    np.testing.assert_allclose(res.long_times_s, np.linspace(0.0, hor, 2001), rtol=1e-7)
    lp = np.arange(0, 2001, 250)
    np.testing.assert_allclose(res.long_std_rad[lp], _van_loan_sd(A, W, P0, res.long_times_s[lp]),
                               rtol=1e-6, atol=1e-14)
    _check_settling(res)


def _check_settling(res):
    """settling_time_s: the first long-grid time from which the azimuth SD is <= 1.1 x its steady SD for good
    (0 if always, nan if never)."""
    sd, target = res.long_std_rad[:, 2], 1.1 * res.steady_sd_rad[2]
    within = sd <= target
    good = [k for k in range(len(sd)) if within[k:].all()]
    if not good:
        assert math.isnan(res.settling_time_s)
    else:
        assert res.settling_time_s == res.long_times_s[good[0]]


def test_settling_in_the_last_interval_of_the_long_grid():
    """kills full-run classical.classical_loop #273 (``outside[-1] < len(grid) - 2``: an azimuth SD that comes
    within 10 % of steady only at the last grid point called never settled).

    The horizon is found by bisection so that the last long-grid point is within 10 % and the one before it
    is not; the settling time is then the last grid time, by its definition (applied to the long history)."""
    model = three_axis_model()
    res = classical_loop(model)
    target = 1.1 * res.steady_sd_rad[2]

    def last_within(h):
        r = classical_loop(model, horizon=h)
        return r, bool(r.long_std_rad[-1, 2] <= target)

    lo, hi = model.extra["alignment"].duration, res.long_times_s[-1]
    assert not last_within(lo)[1] and last_within(hi)[1]
    for _ in range(20):           # the bracket shrinks to (hi - lo) / 2^20, far below the grid step hi / 2000
        mid = 0.5 * (lo + hi)
        if last_within(mid)[1]:
            hi = mid
        else:
            lo = mid
    r, ok = last_within(hi)
    assert ok and r.long_std_rad[-2, 2] > target
    assert r.settling_time_s == r.long_times_s[-1]
    _check_settling(r)


def test_settling_time_when_the_azimuth_sd_reaches_zero():
    """kills full-run classical.classical_loop #263 (``>=`` for ``>``: an SD equal to 1.1 x steady counted
    outside): a model with no source has steady SD 0, and over a horizon long enough the azimuth SD decays to
    exactly 0 (an underflow), which is within 10 % of 0; the settling time is then finite."""
    model = Model(name="no sources", mechanisation="type2", sources=(),
                  extra={"alignment": AlignmentConfig(duration=600.0)})
    res = classical_loop(model, horizon=4e6)
    assert res.steady_sd_rad == (0.0, 0.0, 0.0)
    assert res.long_std_rad[-1, 2] == 0.0 and res.long_std_rad[0, 2] > 0.0
    assert math.isfinite(res.settling_time_s)
    _check_settling(res)


def test_many_steps_give_a_1000_step_default_grid_and_int_times_are_taken_as_float():
    """kills full-run classical.classical_loop #53 (1001 steps), #66, #68 (times kept as given: an int array
    for int times, where ``times_s`` is documented in s, float)."""
    model = _model(duration=3000.0, measurement_interval=1.0)
    res = classical_loop(model)
    np.testing.assert_array_equal(res.times_s, np.linspace(0.0, 3000.0, 1001))
    res = classical_loop(model, times=[0, 10, 20, 300])
    assert res.times_s.dtype == np.float64
    np.testing.assert_array_equal(res.times_s, [0.0, 10.0, 20.0, 300.0])


def test_unstable_loop_result_fields():
    """kills full-run classical.classical_loop #81 (four nan steady SDs), #86, #88, #89 (a non-empty long
    grid or long history of four columns): with F = 1 (tau = 0) the loop is unstable for every S_z > 0 (module
    docstring), and the documented fields are nan for the three outputs and empty histories."""
    res = classical_loop(_model(damping_time_constant=0.0))
    assert not res.stable and res.stability.startswith("unstable: ")
    assert len(res.steady_sd_rad) == 3 and all(math.isnan(v) for v in res.steady_sd_rad)
    assert res.long_times_s.shape == (0,) and res.long_std_rad.shape == (0, 3)
    assert res.responses == () and math.isnan(res.settling_time_s)


def test_pole_on_the_imaginary_axis_has_an_infinite_time_constant_without_a_warning():
    """kills full-run classical.classical_loop #33 (``errstate(divide=None)``: 1/0 warns). With F = 1, S_z = 0
    and the report's couplings the x loop is the undamped Schuler loop, whose poles have real part exactly 0
    (a real 2x2 block of zero trace); their time constant is documented as inf."""
    model = _model(damping_time_constant=0.0, gyrocompass_coupling=0.0, couplings="report")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = classical_loop(model)
    assert np.any(np.isinf(res.time_constants))
    assert res.stability.startswith("marginal: ")


# ----------------------------------------------------------------------------- stability_verdict

def test_stability_verdict_texts_and_margin():
    """kills full-run classical.stability_verdict #12 (``<=``: a pole exactly at -1e-9 x scale called
    stable), #17, #18, #19 (the time constant as -Re p, +1/Re p or -2/Re p), #25, #26 (the growth time as Re p
    or 2/Re p). The time constant and growth time are 1/|Re p| (documented in ClassicalResult), here 2 s
    and 4 s, printed with 4 significant digits."""
    ok, text = stability_verdict(np.array([-3.0 + 1j, -0.5 + 0.25j]))
    assert ok and text == "stable: slowest pole -0.5+0.25j 1/s (time constant 2 s)"
    ok, text = stability_verdict(np.array([-1.0, 0.25 - 2j]))
    assert not ok and text == "unstable: pole +0.25-2j 1/s in the right half-plane (growth time 4 s)"
    ok, text = stability_verdict(np.array([-1.0, -1e-9]))     # scale 1: exactly at the margin, not beyond it
    assert not ok and text.startswith("marginal: ")


# ----------------------------------------------------------------------------- propagate_sd

def _ou(lam, q, p0, t):
    t = np.asarray(t, dtype=float)
    return np.sqrt(p0 * np.exp(-2 * lam * t) + q / (2 * lam) * (1 - np.exp(-2 * lam * t)))


_LAM, _Q, _P0 = 0.01, 3e-4, 0.2
_A1, _W1, _P01 = np.array([[-_LAM]]), np.array([[_Q]]), np.array([[_P0]])


def test_a_grid_of_zeros_gives_the_initial_sd():
    """kills full-run classical.propagate_sd #32 (``dts[1] >= 0``: 32 times 0 taken as a uniform grid, which
    has no step). Every time is the start: the SD is sqrt(p0)."""
    out = propagate_sd(_A1, _W1, _P01, np.zeros(40), [0])
    np.testing.assert_allclose(out[:, 0], math.sqrt(_P0), rtol=1e-14)


def test_steps_off_by_a_fraction_of_a_nanosecond_on_an_uneven_grid():
    """kills full-run classical.propagate_sd #83 (steps of an uneven grid rounded to 0.1 ns for 1 ns): the
    documented rounding makes a grid off by 0.3 ns give bit for bit the SDs of the exact grid."""
    a = np.array([[-0.3, 0.2], [-0.1, -0.05]])
    w, p0 = np.diag([1e-3, 2e-4]), np.array([[0.4, 0.1], [0.1, 0.3]])
    exact = np.array([0.0, 1.0, 2.5, 4.0, 7.0, 11.0])
    off = exact + 3e-10 * np.array([0, 1, 1, 1, 1, 1])     # every step but the first off by < 1e-15 s
    assert propagate_sd(a, w, p0, off, [0, 1]).tobytes() == propagate_sd(a, w, p0, exact, [0, 1]).tobytes()


def test_exact_fraction_times_are_accepted():
    """kills full-run classical.propagate_sd #11, #13 (times not converted to float: an object array of
    Fractions, which numpy cannot round). Times are array_like of real numbers; the OU closed form holds."""
    times = [Fraction(0), Fraction(1, 2), Fraction(7, 4), Fraction(10)]
    out = propagate_sd(_A1, _W1, _P01, times, [0])
    np.testing.assert_allclose(out[:, 0], _ou(_LAM, _Q, _P0, [float(t) for t in times]), rtol=1e-10)


def test_refusals_name_the_classical_loop_covariance():
    """kills full-run classical.propagate_sd #1, #2, #3 (the label None or altered), #6, #8 (the initial
    covariance's label None or the default), #90, #94 (the process noise's label None or the default), #107
    (the overflow's message None).

    The refusal of a covariance that is not PSD names what it is (errbudget.stochastic.psd), prefixed by the
    label of this propagation; a non-uniform grid reports an overflow in its own words."""
    with pytest.raises(NumericalError) as exc:
        propagate_sd(_A1, _W1, np.array([[-1.0]]), [0.0, 1.0], [0])
    assert str(exc.value).startswith("classical loop covariance: initial covariance: not positive semi-definite")
    with pytest.raises(NumericalError) as exc:
        propagate_sd(np.array([[-0.123]]), np.array([[-1.0]]), _P01, [0.0, 1.0, 2.5], [0])
    assert str(exc.value).startswith("classical loop covariance: process noise over 1 s: not positive semi")
    with pytest.raises(NumericalError) as exc, np.errstate(over="ignore", invalid="ignore"):
        propagate_sd(np.array([[50.0]]), _W1, _P01, [0.0, 5.0, 10.0, 15.0, 21.0], [0])
    assert str(exc.value) == "classical loop covariance overflowed at t = 15 s; expected a stable loop"


def test_uniform_grid_of_short_steps_is_propagated_as_the_engine_propagates_one():
    """kills full-run classical.propagate_sd #30 (a grid of exactly MIN_UNIFORM_RUN = 32 points not taken
    as uniform), #33 (steps <= 1 s not taken as uniform), #34, #36 (no grid taken as uniform), #54 (the
    uniform path's label None).

    Documented: a uniform grid (equal steps, at least MIN_UNIFORM_RUN times) is propagated as the engine
    propagates one (errbudget.stochastic.propagation.propagate_uniform), which reports an overflow in its
    words, naming the label; the non-uniform path's words differ (test above)."""
    times = np.arange(32) * 0.5
    with pytest.raises(NumericalError) as exc, np.errstate(over="ignore", invalid="ignore"):
        propagate_sd(np.array([[400.0]]), _W1, _P01, times, [0])
    assert str(exc.value).startswith("classical loop covariance: propagation overflowed at t = ")
    # and a stable uniform grid is the OU closed form
    np.testing.assert_allclose(propagate_sd(_A1, _W1, _P01, times, [0])[:, 0], _ou(_LAM, _Q, _P0, times), rtol=1e-10)
