"""The [alignment] section and the report's classical gyrocompass loop (section 5.5)."""

from __future__ import annotations

import dataclasses
import math
import sys
import pathlib

import numpy as np
import pytest
from scipy.linalg import expm

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from alignment_fixtures import DEG_H, three_axis_model  # noqa: E402

from errbudget.alignment import initial_misalignment_covariance, missing_values, run_alignment
from errbudget.render.alignment import alignment_json
from errbudget.alignment.classical import augmented_system, classical_loop, config_of, loop_matrices, report_polynomial
from errbudget.alignment.coarse import measurement_sds
from errbudget.model.alignment import AlignmentConfig, parse_alignment
from errbudget.model.parameters import Source
from errbudget.errors import ModelError

EARTH = dict(latitude=math.radians(59.35), rotation_rate=7.292115e-5, gravity=9.8, radius=6.4e6)
WH = EARTH["rotation_rate"] * math.cos(EARTH["latitude"])
WS2 = EARTH["gravity"] / EARTH["radius"]


# ---------------------------------------------------------------- parsing
def test_parse_alignment_units_and_defaults():
    cfg = parse_alignment({"duration": "10 min", "damping_time_constant": "0 s", "gyrocompass_coupling": 12,
                           "initial_azimuth_sd": "2 deg"})
    assert cfg.duration == 600.0 and cfg.damping_time_constant == 0.0 and cfg.gyrocompass_coupling == 12.0
    assert cfg.initial_azimuth_sd == pytest.approx(math.radians(2))
    assert cfg.measurement_interval == 1.0


def test_alignment_docs_table_matches_the_schema():
    # docs/alignment.md's [alignment] table: one row per key of ALIGNMENT_KEYS, with its unit kind, default and
    # meaning as the schema states them; and the dataclass defaults are the schema's defaults parsed
    import re
    from dataclasses import fields

    from errbudget import units
    from errbudget.model.alignment import ALIGNMENT_KEYS

    doc = (pathlib.Path(__file__).resolve().parents[1] / "docs" / "alignment.md").read_text(encoding="utf-8")
    section = doc[doc.index("## The `[alignment]` section"):]
    section = section[:section.index("\n## ", 3)]
    rows = {m[0]: (m[1].strip(), m[2].strip(), m[3].strip())
            for m in re.findall(r"^\| `([a-z_]+)` \| ([^|]*) \| ([^|]*) \| ([^|]*) \|$", section, re.M)}
    assert set(rows) == set(ALIGNMENT_KEYS)
    kinds = {"s": "time", "rad": "angle", "": "–"}
    for name, key in ALIGNMENT_KEYS.items():
        unit, default, meaning = rows[name]
        assert unit == (kinds[key.units[0]] if key.units else "/".join(f'`"{c}"`' for c in key.choices)), name
        assert default == f"{key.default:g}" if isinstance(key.default, float) else default == key.default, name
        assert meaning == key.doc, name
    cfg = AlignmentConfig()
    for f in fields(AlignmentConfig):
        key = ALIGNMENT_KEYS[f.name]
        if key.units and isinstance(key.default, str):
            assert getattr(cfg, f.name) == units.parse(key.default, key.units[0])[0], f.name
        else:
            assert getattr(cfg, f.name) == key.default, f.name
    assert parse_alignment({}) == cfg


@pytest.mark.parametrize("table, field, text", [
    ({"duration": "1 Hz"}, "alignment.duration", "expected"),
    ({"duration": "-5 s"}, "alignment.duration", "positive"),
    ({"gyrocompass_coupling": "3 s"}, "alignment.gyrocompass_coupling", "expected"),
    ({"initial_tilt_sd": "1 m"}, "alignment.initial_tilt_sd", "expected"),
    ({"durration": "1 s"}, "alignment.durration", "unknown key"),
    ({"couplings": "approx"}, "alignment.couplings", "expected one of"),
])
def test_parse_alignment_errors_name_the_field(table, field, text):
    with pytest.raises(ModelError) as info:
        parse_alignment(table)
    assert info.value.field == field
    assert text in info.value.message


# ---------------------------------------------------------------- classical loop
@pytest.mark.parametrize("sz", [1.0, 10.0, 30.0, 100.0])
@pytest.mark.parametrize("tau", [0.0, 300.0, 1500.0, 5000.0])
def test_report_mode_polynomial_is_the_reports_determinant(sz, tau):
    # det [[D^2 F + g/R, -D F W_H], [-S_z D + W_H, D + S_z W_H]] (1 + tau D)
    #   = D^3 + tau ws^2 D^2 + (ws^2 + W_H^2 + tau ws^2 S_z W_H) D + ws^2 S_z W_H
    # times the (decoupled, equally damped) x loop D^2 + tau ws^2 D + ws^2.
    a, _ = loop_matrices(**EARTH, coupling=sz, tau=tau, couplings="report")
    cubic = np.array([1.0, tau * WS2, WS2 + WH**2 + tau * WS2 * sz * WH, WS2 * sz * WH])
    np.testing.assert_allclose(report_polynomial(**EARTH, coupling=sz, tau=tau), cubic, rtol=1e-15)
    expected = np.polymul(cubic, [1.0, tau * WS2, WS2])
    got = np.real(np.poly(a))
    scale = math.sqrt(WS2) ** np.arange(6)          # coefficient of D^(5-k) has unit 1/s^k
    np.testing.assert_allclose(got / scale, expected / scale, rtol=1e-7, atol=1e-9)
    poles = np.sort_complex(np.linalg.eigvals(a))
    want = np.sort_complex(np.concatenate([np.roots(cubic), np.roots([1.0, tau * WS2, WS2])]))
    np.testing.assert_allclose(poles, want, atol=1e-9 * math.sqrt(WS2))


def test_f_equal_one_is_unstable_and_reported_honestly():
    # tau = 0: the cubic D^3 + (ws^2 + W_H^2) D + ws^2 S_z W_H has no D^2 term; roots sum to 0,
    # so with a real negative root the complex pair has positive real part.
    m = three_axis_model(tau=0.0)
    res = classical_loop(m)
    assert not res.stable and res.stability.startswith("unstable")
    assert np.max(res.report_poles.real) > 0
    assert np.sum(res.report_poles).real == pytest.approx(0.0, abs=1e-12)
    assert res.responses == () and math.isnan(res.steady_sd_rad[2])


def test_hurwitz_boundary_of_the_reports_cubic():
    # a2 a1 > a0  <=>  tau (ws^2 + W_H^2 + tau ws^2 S_z W_H) > S_z W_H
    sz = 100.0
    for tau in (200.0, 600.0, 2000.0):
        p = report_polynomial(**EARTH, coupling=sz, tau=tau)
        hurwitz = p[1] * p[2] > p[3]
        assert hurwitz == bool(np.all(np.roots(p).real < 0))


def test_steady_state_errors_closed_forms():
    # At rest (D = 0): c_y = b_y, and from the azimuth drive
    #   S_z W_H c_z = eps_x tanL - S_z eps_y + eps_z - W_H' c_y ,
    # W_H' = W_H (report) or W_H + W_V tanL = Omega / cos L (exact: x-gyro term of 5.51).
    L = EARTH["latitude"]
    for couplings, whp in (("report", WH), ("exact", EARTH["rotation_rate"] / math.cos(L))):
        sz = 30.0
        a, b = loop_matrices(**EARTH, coupling=sz, tau=1500.0, couplings=couplings)
        gain = -np.linalg.solve(a, b)
        cz = gain[4]
        # the exact model adds Omega^2/ws^2 ~ 0.3 % terms (centripetal compensation, c_x coupling)
        rel = 1e-9 if couplings == "report" else 1e-2
        assert cz[1] == pytest.approx(-1.0 / WH, rel=1e-9, abs=0)                  # east gyro: eps_E / (Omega cos L)
        assert cz[2] == pytest.approx(1.0 / (sz * WH), rel=rel, abs=0)
        assert cz[0] == pytest.approx(math.tan(L) / (sz * WH), rel=rel, abs=0)
        assert gain[2, 4] == pytest.approx(1.0, rel=rel, abs=0)                    # tilt_y = M_y/(m g h)
        assert cz[4] == pytest.approx(-whp / (sz * WH), rel=rel, abs=0)
        assert gain[0, 3] == pytest.approx(1.0, rel=1e-9, abs=0)                  # tilt_x = M_x/(m g h)


def test_northward_velocity_error_is_v_over_r_omega_cos_l():
    # c_z = L'/W_H = v / (R Omega cos L): the classical gyrocompass speed error (report RHS S_z D L)
    m = three_axis_model(couplings="report")
    res = classical_loop(m, times=[0.0, 10.0])
    assert res.azimuth_per_north_velocity == pytest.approx(1.0 / (6.4e6 * WH), rel=1e-9, abs=0)
    res = classical_loop(three_axis_model(), times=[0.0, 10.0])
    assert res.azimuth_per_north_velocity == pytest.approx(1.0 / (6.4e6 * WH), rel=2e-2, abs=0)


def test_classical_steady_sd_is_bias_limited_and_grid_independent():
    m = three_axis_model(white=False)
    r1 = classical_loop(m, times=np.linspace(0, 600, 61))
    r2 = classical_loop(m, times=np.linspace(0, 600, 601))
    np.testing.assert_allclose(r1.std_rad[-1], r2.std_rad[-1], rtol=1e-9)
    lim = math.hypot(0.01 * DEG_H / WH, 0.0)
    assert r1.steady_sd_rad[2] == pytest.approx(lim, rel=0.05, abs=0)
    assert r1.settling_time_s > 3600


# ---------------------------------------------------------------- results
def test_json_shape_and_budget_covariance():
    m = three_axis_model(duration=120.0)
    res = run_alignment(m, method="all")
    doc = alignment_json(res)
    assert set(doc["std_rad"]) == {"tilt_x", "tilt_y", "azimuth"}
    assert len(doc["times_s"]) == len(doc["std_rad"]["azimuth"]) == 121
    assert all(len(p) == 2 for p in doc["gyrocompass"]["poles_per_s"])
    assert doc["gyrocompass"]["stable"] is True
    sim = doc["simulation"]                       # seeded run: estimates against truth
    assert len(sim["estimate_rad"]["azimuth"]) == 121
    assert all(abs(v) < 4 for v in sim["final_error_over_sd"].values())
    assert alignment_json(run_alignment(m, method="all")) == doc          # deterministic (SeedSequence(0))
    names, p = initial_misalignment_covariance(m)
    assert names == ("tilt_x", "tilt_y", "azimuth")
    assert p.shape == (3, 3) and np.allclose(p, p.T, rtol=1e-12, atol=0) and np.all(np.linalg.eigvalsh(p) > 0)
    assert math.sqrt(p[2, 2]) == pytest.approx(doc["std_rad"]["azimuth"][-1], rel=1e-12, abs=0)


def test_plot_writes_png(tmp_path):
    from errbudget.render.alignment_plot import plot_alignment

    res = run_alignment(three_axis_model(duration=60.0), method="kalman")
    out = tmp_path / "align.png"
    plot_alignment(res, out)
    assert out.stat().st_size > 1000


def test_shipped_models_have_alignment_sections():
    from errbudget.model.modelfile import load, shipped_models

    for name, path in shipped_models().items():
        cfg = load(path).extra["alignment"]
        assert isinstance(cfg, AlignmentConfig), name


# ---------------------------------------------------------------- type-1 analogue (polar-axis drive)
@pytest.mark.parametrize("sp, tau", [(10.0, 1500.0), (60.0, 800.0), (30.0, 0.0)])
def test_polar_drive_is_the_reports_determinant_with_sz_equal_sp_sin_l(sp, tau):
    # type 1: the polar drive turns at Omega - S_p phi_y; its down component is -S_p sinL phi_y,
    # so the report's determinant holds with S_z = S_p sin L.
    a, _ = loop_matrices(**EARTH, coupling=sp, tau=tau, couplings="report", drive="polar")
    cubic = report_polynomial(**EARTH, coupling=sp * math.sin(EARTH["latitude"]), tau=tau)
    expected = np.polymul(cubic, [1.0, tau * WS2, WS2])
    scale = math.sqrt(WS2) ** np.arange(6)
    np.testing.assert_allclose(np.real(np.poly(a)) / scale, expected / scale, rtol=1e-7, atol=1e-9)


def test_polar_drive_has_no_x_gyro_erratum():
    # no x-gyro signal in the type-1 azimuth drive: a y tilt gives -b_y / S_z,eff even in the exact model
    sp = 40.0
    szeff = sp * math.sin(EARTH["latitude"])
    a, b = loop_matrices(**EARTH, coupling=sp, tau=1500.0, couplings="exact", drive="polar")
    gain = -np.linalg.solve(a, b)
    assert gain[4, 4] == pytest.approx(-1.0 / szeff, rel=1e-2, abs=0)
    assert gain[4, 1] == pytest.approx(-1.0 / WH, rel=1e-9, abs=0)
    assert gain[4, 0] == pytest.approx(0.0, abs=1e-3 / WH)


def test_type1_models_use_the_polar_drive_and_polar_frame_gyros():
    from dataclasses import replace

    from errbudget.model.alignment import alignment_sources
    from errbudget.model.modelfile import resolve

    m = resolve("type1-3axis")
    res = classical_loop(m, times=[0.0, 60.0])
    assert res.drive == "polar"
    assert res.effective_coupling == pytest.approx(m.extra["alignment"].gyrocompass_coupling * math.sin(m.earth.latitude))
    # (the latitude is north: |sin L| = sin L)
    src = alignment_sources(m)
    vecs = {b.channel: np.array(b.vector) for b in src.biases if b.is_drift}
    L = m.earth.latitude
    np.testing.assert_allclose(vecs["drift_y"], [0, 1, 0], atol=1e-15)
    np.testing.assert_allclose(vecs["drift_z"], [math.cos(L), 0, -math.sin(L)], atol=1e-15)   # the polar axis
    assert classical_loop(replace(m, mechanisation="type2-3axis"), times=[0.0, 60.0]).drive == "z"


# ---------------------------------------------------------------- properties
from hypothesis import given, settings, strategies as st  # noqa: E402
from hypothesis_profiles import examples  # noqa: E402


@settings(max_examples=examples(25))
@given(sz=st.floats(1.0, 200.0), tau=st.floats(100.0, 5000.0), k=st.floats(0.1, 10.0))
def test_steady_state_scales_with_the_bias(sz, tau, k):
    # linear loop: x_ss(k u) = k x_ss(u)
    a, b = loop_matrices(**EARTH, coupling=sz, tau=tau)
    u = np.array([1e-8, -2e-8, 3e-8, 1e-6, -1e-6, 0.0])
    x1 = np.linalg.solve(a, b @ u)
    xk = np.linalg.solve(a, b @ (k * u))
    np.testing.assert_allclose(xk, k * x1, rtol=1e-9, atol=1e-300)


@settings(max_examples=examples(10))
@given(tilt=st.floats(1e-4, 0.05), az=st.floats(1e-3, 0.2), dt=st.sampled_from([0.5, 1.0, 2.0, 5.0]))
def test_kalman_covariance_symmetric_and_positive_definite(tilt, az, dt):
    from dataclasses import replace

    from errbudget.alignment.kalman import kalman_alignment

    m = three_axis_model(duration=60.0)
    cfg = replace(m.extra["alignment"], initial_tilt_sd=tilt, initial_azimuth_sd=az, measurement_interval=dt)
    res = kalman_alignment(m, cfg)
    p = res.final_covariance
    np.testing.assert_allclose(p, p.T, rtol=0, atol=0)
    assert np.linalg.eigvalsh(p)[0] > 0
    # the tilts are measured: their SD falls below the initial one and the pick-off noise
    assert np.all(res.std_rad[-1, :2] < min(tilt, 5e-6))


def test_no_coupling_is_marginal_not_stable():
    # S_z = 0: the azimuth is not driven (a pole at 0): no north seeking
    res = classical_loop(three_axis_model(coupling=0.0), times=[0.0, 10.0])
    assert not res.stable and res.stability.startswith("marginal")
    assert np.min(np.abs(res.poles)) < 1e-12


def test_long_alignment_csv_has_both_methods():
    from errbudget.render.alignment import render_alignment

    res = run_alignment(three_axis_model(duration=2400.0), method="kalman", seed=None)
    lines = render_alignment(res, "csv").splitlines()
    assert len(lines) == 2402 and lines[0].startswith("time [s],kalman_tilt_x_sd [rad]")
    assert all(len(line.split(",")) == 7 and "" not in line.split(",") for line in lines[1:])


@pytest.mark.parametrize("tau, sz", [(0.0, 30.0), (1500.0, 0.0)])
def test_unstable_or_marginal_loop_still_renders(tau, sz):
    import json

    from errbudget.render.alignment import render_alignment

    res = run_alignment(three_axis_model(tau=tau, coupling=sz, duration=60.0), seed=None)
    doc = json.loads(render_alignment(res, "json"))           # allow_nan=False inside: no NaN leaks
    assert doc["gyrocompass"]["stable"] is False
    assert doc["gyrocompass"]["settling_time_s"] is None and doc["kalman"]["speedup_vs_classical"] is None
    assert "n/a" in render_alignment(res, "md")


# ---------------------------------------------------------------- SD propagation
@settings(max_examples=examples(40))
@given(n=st.integers(2, 6), seed=st.integers(0, 2**32 - 1), steps=st.integers(1, 90),
       dt=st.floats(0.5, 1e3), from_zero=st.booleans(), uneven=st.booleans())
def test_sd_propagation_is_the_covariance_recursion(n, seed, steps, dt, from_zero, uneven):
    """propagate_sd (a uniform grid: sums of squared responses; any other: a QR step each) against
    P <- Phi P Phi' + Qd written here, Phi and Qd by Van Loan's block exponential (scipy). Steps of
    half a second and more: propagate_sd rounds each step to 1 ns."""
    from scipy.linalg import expm

    from errbudget.alignment.classical import propagate_sd

    rng = np.random.default_rng(seed)
    m = rng.standard_normal((n, n)) / dt
    a = m - (max(np.linalg.eigvals(m).real) + 0.1 / dt) * np.eye(n)     # stable, time constants ~ dt
    g = rng.standard_normal((n, n)); w = g @ g.T / dt
    c = rng.standard_normal((n, n)); p0 = c @ c.T
    times = dt * np.arange(0 if from_zero else 1, steps + 1, dtype=float)
    if uneven:
        times = np.sort(times + rng.uniform(0, 0.4 * dt, times.size))
    sel = list(range(min(3, n)))
    p, last, want = p0.copy(), 0.0, []
    for t in times:
        h = t - last
        if h > 0:
            e = expm(np.block([[-a, w], [np.zeros((n, n)), a.T]]) * h)
            phi = e[n:, n:].T
            p = phi @ p @ phi.T + phi @ e[:n, n:]
        last = t
        want.append(np.sqrt(np.diag(p)[sel]))
    got = propagate_sd(a, w, p0, times, out_idx=sel)
    np.testing.assert_allclose(got, np.array(want), rtol=1e-8, atol=0)


@settings(max_examples=examples(40))
@given(lat=st.floats(1.0, 85.0), coupling=st.floats(1.0, 100.0), tau=st.sampled_from([0.0, 300.0, 1500.0, 5000.0]),
       v=st.floats(-20.0, 20.0), drive=st.sampled_from(["z", "polar"]), couplings=st.sampled_from(["exact", "report"]),
       damp_x=st.booleans())
def test_southern_loop_is_the_mirror_of_the_northern(lat, coupling, tau, v, drive, couplings, damp_x):
    """Reflected north-south (latitude -L, north velocity -v) the loop has the same poles, for both drives:
    Omega_V, tan L and L' change sign, Omega_H does not, and the polar drive's correction follows the
    hemisphere (S_z = S_p |sin L|). With the report's northern sign the southern polar loop was unstable."""
    kw = dict(rotation_rate=EARTH["rotation_rate"], gravity=EARTH["gravity"], radius=EARTH["radius"], tau=tau,
              coupling=coupling, drive=drive, couplings=couplings, damp_x=damp_x)
    north, _ = loop_matrices(latitude=math.radians(lat), north_velocity=v, **kw)
    south, _ = loop_matrices(latitude=-math.radians(lat), north_velocity=-v, **kw)
    pn, ps = (np.sort_complex(np.linalg.eigvals(a)) for a in (north, south))
    np.testing.assert_allclose(ps, pn, rtol=0, atol=1e-9 * np.max(np.abs(pn)))
    if drive == "polar" and couplings == "report":   # and the report's determinant with S_z = S_p |sin L|
        cubic = report_polynomial(**{**EARTH, "latitude": -math.radians(lat)},
                                  coupling=coupling * abs(math.sin(math.radians(lat))), tau=tau)
        if v == 0.0:
            expected = np.polymul(cubic, [1.0, (tau if damp_x else 0.0) * WS2, WS2])
            scale = math.sqrt(WS2) ** np.arange(6)
            np.testing.assert_allclose(np.real(np.poly(south)) / scale, expected / scale, rtol=1e-7, atol=1e-9)


def test_type1_model_in_the_southern_hemisphere_gyrocompasses():
    from dataclasses import replace

    from errbudget.model.modelfile import resolve

    m = resolve("type1-3axis")
    south = replace(m, earth=replace(m.earth, latitude=-m.earth.latitude))
    res = classical_loop(south, times=[0.0, 60.0])
    assert res.stable and res.effective_coupling == pytest.approx(classical_loop(m, times=[0.0]).effective_coupling)
    assert res.effective_coupling > 0


# ---------------------------------------------------------------- pinned by mutation testing (docs/testing.md)

def test_initial_loop_state_is_the_rate_error_of_a_loop_at_rest():
    # a loop at rest (cdot = 0, no bias) with misalignment c shows s = e (5.41): s_x = -c_y Omega_V,
    # s_y = c_z Omega_H + c_x Omega_V; c_x, c_y ~ N(0, tilt_sd²), c_z ~ N(0, az_sd²) independent
    m = three_axis_model(white=False)
    cfg = config_of(m)
    lat, rate = m.earth.latitude, m.earth.rotation_rate
    wh, wv = rate * math.cos(lat), rate * math.sin(lat)
    t2, a2 = cfg.initial_tilt_sd**2, cfg.initial_azimuth_sd**2
    _, _, p0, _, _ = augmented_system(m, cfg, couplings="exact", only="initial")
    cx, sx, cy, sy, cz = range(5)
    want = np.zeros((5, 5))
    want[cx, cx] = want[cy, cy] = t2
    want[cz, cz] = a2
    want[sx, sx] = wv**2 * t2
    want[sx, cy] = want[cy, sx] = -wv * t2
    want[sy, sy] = wh**2 * a2 + wv**2 * t2
    want[sy, cz] = want[cz, sy] = wh * a2
    want[sy, cx] = want[cx, sy] = wv * t2
    np.testing.assert_allclose(p0[:5, :5], want, rtol=1e-12, atol=1e-12 * np.max(want))


def test_white_drift_response_at_the_end_against_van_loan():
    # the SD at the end of the alignment from the white drift alone: P(T) = ∫₀ᵀ e^{As} W e^{Aᵀs} ds
    # from zero, by Van Loan's block exponential (scipy's expm, not the code's propagation)
    m = three_axis_model(duration=600.0)
    cfg = config_of(m)
    res = classical_loop(m, cfg)
    white = [r for r in res.responses if r.name == "white drift noise"]
    assert len(white) == 1
    a, w, _, _, _ = augmented_system(m, cfg, only="drift noise")
    n = a.shape[0]
    big = np.zeros((2 * n, 2 * n))
    big[:n, :n], big[:n, n:], big[n:, n:] = -a, w, a.T
    e = expm(big * cfg.duration)
    p = e[n:, n:].T @ e[:n, n:]
    sd = np.sqrt(np.diag(p)[[0, 2, 4]])
    assert sd[2] > 0
    np.testing.assert_allclose(white[0].sd_at_duration_rad, sd, rtol=1e-6)


def test_settling_time_is_zero_when_the_sd_never_leaves_the_limit():
    # (almost) no initial misalignment and a well damped loop: the azimuth SD rises from 0 towards its
    # bias-limited value without passing 1.1 times it, so it is never outside: settled at time 0
    m = three_axis_model(white=False)
    cfg = dataclasses.replace(config_of(m), initial_tilt_sd=1e-12, initial_azimuth_sd=1e-12)
    res = classical_loop(m, cfg)
    assert res.long_std_rad[0, 2] < 1e-9 * res.steady_sd_rad[2]
    assert res.settling_time_s == 0.0


def test_loop_matrices_refusals_name_the_field_and_the_value():
    with pytest.raises(ModelError) as exc:
        loop_matrices(**EARTH, coupling=30.0, tau=1500.0, drive="x")
    assert exc.value.field == "drive" and "found 'x'" in str(exc.value)
    with pytest.raises(ModelError) as exc:
        loop_matrices(**EARTH, coupling=30.0, tau=1500.0, couplings="rough")
    assert exc.value.field == "alignment.couplings" and "found 'rough'" in str(exc.value)


def test_coarse_gravity_sd_of_a_white_pendulum_torque():
    # a white tilt of root PSD q (rad √s) sampled every dt has variance q²/dt; the window average of
    # n = window/dt samples, with the pick-off noise σ_p, has variance (σ_p² + q²/dt)/n
    q_torque = 2e-6                                   # N m √s
    srcs = (Source("x pendulum noise", "pendulum_torque", "white", q_torque, axis="x"),
            Source("z gyro drift", "float_torque", "random_constant", 0.01 * DEG_H, axis="z"))
    base = three_axis_model(white=False)
    m = type(base)(name="coarse", mechanisation="type2", sources=srcs, extra=base.extra)
    cfg = config_of(m)
    q = q_torque / (m.pendulum.unbalance * m.earth.gravity)
    dt = cfg.measurement_interval
    n = max(1, int(cfg.coarse_window / dt))
    g_sd, _ = measurement_sds(m, cfg)
    assert g_sd == pytest.approx(math.sqrt((cfg.pickoff_noise_sd**2 + q * q / dt) / n), rel=1e-12)


def test_run_alignment_keeps_the_method_and_missing_values_keys():
    res = run_alignment(three_axis_model(duration=60.0), method="classical", seed=None)
    assert res.method == "classical"
    # white drift only: no bias sets an azimuth limit, so no settling time, Kalman time or speed-up
    base = three_axis_model(duration=60.0)
    white = tuple(s for s in base.sources if s.kind == "white")
    res = run_alignment(type(base)(name="white", mechanisation="type2", sources=white, extra=base.extra),
                        method="classical", seed=None)
    why = missing_values(res)
    assert set(why) == {"settling", "kalman_time", "speedup"}
    assert "no bias source" in why["settling"]


def test_missing_settling_time_names_the_end_of_the_horizon_searched():
    # the classical search runs past the alignment's duration (10 slowest time constants): a settling time
    # not found is "not within 10 % by" the end of that horizon, not by the duration
    res = run_alignment(three_axis_model(duration=60.0), method="classical", seed=None)
    c = res.classical
    assert len(c.long_times_s) and c.long_times_s[-1] > res.config.duration
    unsettled = dataclasses.replace(res, classical=dataclasses.replace(c, settling_time_s=math.inf))
    assert missing_values(unsettled)["settling"].endswith(f"by {float(c.long_times_s[-1]):g} s")


def test_speedup_is_the_ratio_even_for_a_limit_reached_within_the_first_second():
    # the speed-up is settling time / Kalman time for any Kalman time > 0: here an initial azimuth SD a hair
    # above 1.1 times the classical limit, sampled every 0.5 s, is within it from t = 1 s
    m = three_axis_model(duration=60.0, white=False)
    half = dataclasses.replace(config_of(m), measurement_interval=0.5)
    limit = classical_loop(m, half).steady_sd_rad[2]
    cfg = dataclasses.replace(half, initial_azimuth_sd=1.1 * limit * (1 + 1e-9))
    res = run_alignment(dataclasses.replace(m, extra={**m.extra, "alignment": cfg}), method="kalman", seed=None)
    t_k = res.kalman_time_to_classical_limit_s
    assert 0 < t_k <= 1.0
    assert res.speedup == pytest.approx(res.classical.settling_time_s / t_k, rel=1e-12)
