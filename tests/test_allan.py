"""instruments.allan: Allan deviation, IEEE 952 fit, Gauss–Markov matching, model-file entries."""

import inspect
import math
import pathlib
import re
import tomllib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad
from scipy.optimize import minimize_scalar

from errbudget.errors import InputError
from errbudget.instruments import allan
from errbudget.instruments.allan import (
    FLICKER_ADEV_FACTOR,
    GM_PEAK_ADEV_RATIO,
    GM_PEAK_TAU_RATIO,
    GM_SIGMA_PER_B,
    allan_deviation,
    fit_noise_terms,
    gauss_markov_allan_variance,
)
from errbudget.instruments.datasheet import sources_from_terms
from errbudget.render.allan import render_toml

from hypothesis_profiles import examples

DEG = math.pi / 180
H = 3600.0
C_B = 2 * math.log(2) / math.pi          # flicker plateau: σ² = (2 ln2/π) B²


def analytic_avar(tau, n, b, k, r=0.0):
    # σ²(τ) = N²/τ + (2 ln2/π) B² + K² τ/3 + R² τ²/2   (IEEE Std 952 Annex C)
    return n**2 / tau + C_B * b**2 + k**2 * tau / 3 + r**2 * tau**2 / 2


# ---------------------------------------------------------------------------------------------
# (a) the analytic curve


@settings(max_examples=examples(60), deadline=None)
@given(n_exp=st.floats(-7, -3), k_exp=st.floats(-9, -5), b_share=st.floats(0.3, 30.0),
       weighted=st.booleans())
def test_fit_recovers_analytic_curve(n_exp, k_exp, b_share, weighted):
    n, k = 10.0**n_exp, 10.0**k_exp
    # B set against the N–K floor: min over τ of N²/τ + K²τ/3 is 2NK/√3 at τ* = √3 N/K
    b = math.sqrt(b_share * 2 * n * k / math.sqrt(3) / C_B)
    tau_star = math.sqrt(3) * n / k
    tau = tau_star * 2.0 ** np.arange(-12, 13)
    m = np.full(tau.size, 1000) if weighted else None
    t = fit_noise_terms(tau, np.sqrt(analytic_avar(tau, n, b, k)), n_clusters=m)
    assert t.angle_random_walk == pytest.approx(n, rel=0.05, abs=0)
    assert t.rate_random_walk == pytest.approx(k, rel=0.05, abs=0)
    assert t.bias_instability == pytest.approx(b, rel=0.10, abs=0)
    assert t.rate_ramp is None
    # exact data: the flat minimum of the fitted curve is that of the true one, dσ²/dτ = 0
    # at τ = √3 N/K
    assert t.tau_flat == pytest.approx(tau_star, rel=1e-6, abs=0)
    assert t.adev_flat == pytest.approx(math.sqrt(analytic_avar(tau_star, n, b, k)), rel=1e-6, abs=0)


@pytest.mark.parametrize("weighted", [False, True])
def test_fit_recovers_rate_ramp(weighted):
    n, b, k = 1e-5, 3e-6, 1e-8            # rad/√s, rad/s, rad/s/√s
    r = 1e-9                              # rad/s²: R²τ²/2 = K²τ/3 at τ = 2K²/(3R²) ≈ 67 s
    tau = 0.01 * 2.0 ** np.arange(0, 24)  # 0.01 s … 8.4e4 s
    m = np.maximum(2**24 // 2 ** np.arange(24), 2) if weighted else None
    t = fit_noise_terms(tau, np.sqrt(analytic_avar(tau, n, b, k, r)), n_clusters=m)
    assert t.rate_ramp == pytest.approx(r, rel=0.05, abs=0)
    assert t.angle_random_walk == pytest.approx(n, rel=0.05, abs=0)
    assert t.rate_random_walk == pytest.approx(k, rel=0.05, abs=0)
    assert t.bias_instability == pytest.approx(b, rel=0.10, abs=0)
    # and refused when told so: the fit then has no ramp term at all
    assert fit_noise_terms(tau, np.sqrt(analytic_avar(tau, n, b, k, r)), rate_ramp=False).rate_ramp is None


def test_fit_sds_scale_with_cluster_count():
    # the weights are 1/SD(σ̂²) with SD = σ² √(2/(M−1)): 4x the clusters (M−1) halves every SD
    tau = np.logspace(-2, 4, 20)
    adev = np.sqrt(analytic_avar(tau, 1e-5, 3e-6, 1e-8)) * (1 + 0.01 * np.sin(np.arange(20)))
    t1 = fit_noise_terms(tau, adev, n_clusters=np.full(20, 101))
    t4 = fit_noise_terms(tau, adev, n_clusters=np.full(20, 401))
    assert t1.angle_random_walk == pytest.approx(t4.angle_random_walk, rel=1e-9, abs=0)
    assert t1.angle_random_walk_sd == pytest.approx(2 * t4.angle_random_walk_sd, rel=1e-9, abs=0)
    assert t1.rate_random_walk_sd == pytest.approx(2 * t4.rate_random_walk_sd, rel=1e-9, abs=0)


# ---------------------------------------------------------------------------------------------
# (b) raw samples

def test_fit_recovers_terms_from_raw_samples():
    """One seeded gyro record of 2^20 samples at 10 Hz (29 h).

    * white rate noise of (two-sided) PSD N²: per-sample SD N √f_s;
    * rate random walk: Ω_k = Σ K √Δt w_j (PSD K²/(2πf)²);
    * bias instability as flicker rate noise of two-sided PSD B²/(2π f): white noise of SD B
      at 4 f_s, filtered circularly by H(ω) = (2 sin(ω/2))^(-1/2) (Kasdin 1995, α = 1: PSD
      B² Δt'/(2 sin(πfΔt')) ≈ B²/(2πf)), then averaged over blocks of 4 — a gyro reports
      the mean rate over each sample interval, which keeps the discrete flicker's excess at
      m = 1, 2 (50 %, 15 %) out of the curve.

    Crossovers at τ = 1 s (N–B) and τ = 10 s (B–K).
    """
    fs, n, over = 10.0, 2**20, 4
    arw = 1e-4                                                  # rad/√s
    bias = arw / math.sqrt(C_B * 1.0)                           # N²/τ = C_B B² at τ = 1 s
    rrw = bias * math.sqrt(3 * C_B / 10.0)                      # K²τ/3 = C_B B² at τ = 10 s
    rng = np.random.default_rng(np.random.SeedSequence(20261216))
    white = arw * math.sqrt(fs) * rng.standard_normal(n)
    walk = np.cumsum(rrw * math.sqrt(1 / fs) * rng.standard_normal(n))
    nf = n * over
    j = np.arange(1, nf // 2 + 1)
    shape = np.concatenate([[0.0], (2 * np.sin(np.pi * j / nf)) ** -0.5])
    flicker = np.fft.irfft(np.fft.rfft(bias * rng.standard_normal(nf)) * shape, nf).reshape(n, over).mean(axis=1)
    a = allan_deviation(white + walk + flicker, fs)
    t = fit_noise_terms(a.tau, a.adev, n_clusters=a.n_clusters)
    assert t.angle_random_walk == pytest.approx(arw, rel=0.05, abs=0)
    assert t.rate_random_walk == pytest.approx(rrw, rel=0.05, abs=0)
    assert t.bias_instability == pytest.approx(bias, rel=0.10, abs=0)
    assert t.rate_ramp is None
    # the SDs are of the right size: normalised errors inside a 4-sigma band
    assert abs(t.angle_random_walk - arw) < 4 * t.angle_random_walk_sd
    assert abs(t.rate_random_walk - rrw) < 4 * t.rate_random_walk_sd


# ---------------------------------------------------------------------------------------------
# (c) allan_deviation against a textbook overlapping Allan deviation

def textbook_oadev(y, m):
    # cluster means ȳ_k = (S_{k+m} − S_k)/m with S the cumulative sum, k = 0 … n−m;
    # σ²(mΔt) = ½ mean_k (ȳ_{k+m} − ȳ_k)²   (IEEE Std 952 eq. C.3, overlapping clusters)
    s = np.concatenate([[0.0], np.cumsum(y)])
    ybar = (s[m:] - s[:-m]) / m
    return math.sqrt(0.5 * np.mean((ybar[m:] - ybar[:-m]) ** 2))


@pytest.mark.parametrize("taus", [None, "all", "decade", [0.02, 0.1, 0.1, 1.0, 30.0]])
def test_allan_deviation_matches_textbook_formula(taus):
    fs = 50.0
    rng = np.random.default_rng(np.random.SeedSequence(952))
    y = 1e-3 + 2e-5 * rng.standard_normal(3001) + np.cumsum(1e-7 * rng.standard_normal(3001))
    a = allan_deviation(y, fs, taus=taus)
    if taus is None:
        assert list(a.m) == [2**i for i in range(11)]              # octaves up to (n − 1)/2 = 1500
    if taus == "all":
        assert list(a.m) == list(range(1, 1501))
    if isinstance(taus, list):
        assert list(a.m) == [1, 5, 50, 1500]                       # rounded, merged, kept if m ≤ 1500
    assert np.all(np.diff(a.tau) > 0)
    np.testing.assert_allclose(a.tau, a.m / fs, rtol=1e-15)
    np.testing.assert_array_equal(a.n_clusters, 3001 // a.m)
    np.testing.assert_array_equal(a.n_differences, 3001 - 2 * a.m + 1)
    expected = [textbook_oadev(y, int(m)) for m in a.m]
    np.testing.assert_allclose(a.adev, expected, rtol=1e-9)


def test_allan_deviation_of_white_noise_is_n_over_sqrt_tau():
    # white rate noise, per-sample SD N √f_s: σ(τ) = N/√τ; relative scatter ~1/√(2(M−1))
    fs, arw = 100.0, 2e-4
    rng = np.random.default_rng(np.random.SeedSequence(7))
    a = allan_deviation(arw * math.sqrt(fs) * rng.standard_normal(2**16), fs)
    z = (a.adev / (arw / np.sqrt(a.tau)) - 1) * np.sqrt(2 * (a.n_clusters - 1))
    assert np.all(np.abs(z) < 4)


@pytest.mark.parametrize("kwargs, field", [
    ({"rate": np.zeros((4, 4)), "sample_rate": 1.0}, "rate"),
    ({"rate": np.zeros(4), "sample_rate": 1.0}, "rate"),
    ({"rate": np.array([0, 1, np.nan, 0, 1, 0.0]), "sample_rate": 1.0}, "rate"),
    ({"rate": np.zeros(100), "sample_rate": 0.0}, "sample_rate"),
    ({"rate": np.zeros(100), "sample_rate": float("inf")}, "sample_rate"),
    ({"rate": np.zeros(100), "sample_rate": 1.0, "taus": "weekly"}, "taus"),
    ({"rate": np.zeros(100), "sample_rate": 1.0, "taus": [-1.0]}, "taus"),
    ({"rate": np.zeros(100), "sample_rate": 1.0, "taus": [1000.0]}, "taus"),
])
def test_allan_deviation_rejects(kwargs, field):
    with pytest.raises(InputError) as err:
        allan_deviation(**kwargs)
    assert err.value.field == field


GOOD_TAU = np.array([1.0, 2.0, 4.0, 8.0])
GOOD_ADEV = np.array([1.0, 0.8, 0.7, 0.75])


@pytest.mark.parametrize("tau, adev, clusters, field", [
    (GOOD_TAU[:2], GOOD_ADEV[:2], None, "tau"),                        # fewer than 3 points
    (GOOD_TAU, GOOD_ADEV[:3], None, "adev"),                           # lengths differ
    (np.array([1.0, 0.0, 4.0, 8.0]), GOOD_ADEV, None, "tau"),          # not positive
    (np.array([1.0, 4.0, 2.0, 8.0]), GOOD_ADEV, None, "tau"),          # not increasing
    (np.array([1.0, 2.0, np.inf, 8.0]), GOOD_ADEV, None, "tau"),       # not finite
    (GOOD_TAU, np.array([1.0, -0.8, 0.7, 0.75]), None, "adev"),        # not positive
    (GOOD_TAU, np.array([1.0, np.nan, 0.7, 0.75]), None, "adev"),      # not finite
    (GOOD_TAU, GOOD_ADEV, [10, 5, 2], "n_clusters"),                   # length
    (GOOD_TAU, GOOD_ADEV, [10, 5, 2, 1], "n_clusters"),                # one cluster
    (GOOD_TAU[:3], GOOD_ADEV[:3], None, "tau"),                        # ramp needs 4 points
])
def test_fit_rejects(tau, adev, clusters, field):
    with pytest.raises(InputError) as err:
        fit_noise_terms(tau, adev, n_clusters=clusters, rate_ramp=True if tau.size == 3 else None)
    assert err.value.field == field


# ---------------------------------------------------------------------------------------------
# (d) the Gauss–Markov matching constants

def gm_avar_numeric(tau, sigma, tau_c):
    # from the autocorrelation R(u) = σ² e^{−u/τ_c}: the angle structure function
    # D(t) = E[(θ(t) − θ(0))²] = 2 ∫₀^t (t − u) R(u) du, and with θ₂ − 2θ₁ + θ₀ the
    # difference of two adjacent increments, σ²(τ) = (4 D(τ) − D(2τ)) / (2 τ²)
    def d(t):
        return 2 * quad(lambda u: (t - u) * sigma**2 * math.exp(-u / tau_c), 0, t, epsabs=0, epsrel=1e-13)[0]
    return (4 * d(tau) - d(2 * tau)) / (2 * tau**2)


@pytest.mark.parametrize("x", [1e-4, 3e-3, 0.1, 1.0, 1.8926, 5.0, 100.0])
def test_gauss_markov_allan_variance_closed_form(x):
    sigma, tau_c = 2e-6, 300.0
    assert gauss_markov_allan_variance(x * tau_c, sigma, tau_c) == pytest.approx(
        gm_avar_numeric(x * tau_c, sigma, tau_c), rel=1e-8, abs=0)


def test_gauss_markov_peak_constants():
    res = minimize_scalar(lambda x: -gm_avar_numeric(x, 1.0, 1.0), bracket=(1.0, 2.0, 4.0), tol=1e-10)
    assert GM_PEAK_TAU_RATIO == pytest.approx(res.x, rel=1e-6, abs=0)
    assert GM_PEAK_ADEV_RATIO == pytest.approx(math.sqrt(-res.fun), rel=1e-10, abs=0)
    assert GM_SIGMA_PER_B == pytest.approx(math.sqrt(2 * math.log(2) / math.pi) / math.sqrt(-res.fun), rel=1e-10)
    assert FLICKER_ADEV_FACTOR == pytest.approx(0.6642824702679601, rel=1e-15, abs=0)


def fitted_terms():
    tau = np.logspace(-2, 5, 30)
    n, b, k = 0.002 * DEG / math.sqrt(H), 0.01 * DEG / H, 0.005 * DEG / H**1.5
    return fit_noise_terms(tau, np.sqrt(analytic_avar(tau, n, b, k))), (n, b, k)


def test_gauss_markov_source_peaks_on_the_flat_minimum():
    terms, (n, b, k) = fitted_terms()
    gm = next(s for s in sources_from_terms(terms) if s["kind"] == "gauss_markov")
    sigma, tau_c = gm["si"]["value"], gm["si"]["correlation_time"]
    # its Allan deviation peaks at τ_flat = √3 N/K with height √(2 ln2/π) B
    res = minimize_scalar(lambda lt: -gm_avar_numeric(math.exp(lt), sigma, tau_c),
                          bracket=(math.log(tau_c), math.log(2 * tau_c), math.log(4 * tau_c)), tol=1e-10)
    assert math.exp(res.x) == pytest.approx(math.sqrt(3) * n / k, rel=1e-5, abs=0)
    assert math.sqrt(-res.fun) == pytest.approx(FLICKER_ADEV_FACTOR * b, rel=1e-9, abs=0)


# ---------------------------------------------------------------------------------------------
# model-file entries

def test_sources_units_round_trip_through_the_unit_parser():
    from errbudget import units

    terms, (n, b, k) = fitted_terms()
    srcs = sources_from_terms(terms, significant_digits=8)
    assert [s["kind"] for s in srcs] == ["white", "gauss_markov", "random_walk"]
    assert [s["name"] for s in srcs] == ["gyro angle random walk", "gyro bias instability", "gyro rate random walk"]
    white, gm, walk = srcs
    assert white["value"] == "0.002 deg/sqrt(h)"
    assert walk["value"] == "0.005 deg/h/sqrt(h)"
    assert units.parse(white["value"], "rad/s**0.5")[0] == pytest.approx(n, rel=1e-7, abs=0)
    assert units.parse(walk["value"], "rad/s**1.5")[0] == pytest.approx(k, rel=1e-7, abs=0)
    assert units.parse(gm["value"], "rad/s")[0] == pytest.approx(GM_SIGMA_PER_B * b, rel=1e-7, abs=0)
    assert units.parse(gm["correlation_time"], "s")[0] == pytest.approx(gm["si"]["correlation_time"], rel=1e-7)
    for s in srcs:
        assert units.parse(s["value"], s["si"]["unit"])[0] == pytest.approx(s["si"]["value"], rel=1e-7, abs=0)


def test_render_toml_is_accepted_by_the_model_file_loader():
    from errbudget.model import modelfile

    terms, (n, _b, k) = fitted_terms()
    srcs = sources_from_terms(terms, name_prefix="measured gyro")
    text = render_toml(srcs)
    assert text.count("[[sources]]") == 3
    assert tomllib.loads(text)["sources"][1]["correlation_time"] == srcs[1]["correlation_time"]
    shipped = modelfile.shipped_models()["type1-paper"]
    model = modelfile.loads(shipped.read_text() + "\n" + text)
    got = {s.name: s for s in model.sources}
    assert got["measured gyro angle random walk"].value == pytest.approx(n, rel=1e-3, abs=0)
    assert got["measured gyro rate random walk"].value == pytest.approx(k, rel=1e-3, abs=0)
    assert got["measured gyro bias instability"].correlation_time == pytest.approx(
        terms.tau_flat / GM_PEAK_TAU_RATIO, rel=1e-3, abs=0)


def test_zero_terms_give_no_entries_and_names_are_escaped():
    tau = np.logspace(-2, 3, 12)
    terms = fit_noise_terms(tau, 1e-5 / np.sqrt(tau))        # white only
    srcs = sources_from_terms(terms, name_prefix='gyro "A"', axis="x")
    assert [s["kind"] for s in srcs] == ["white"]
    parsed = tomllib.loads(render_toml(srcs))["sources"][0]
    assert parsed["name"] == 'gyro "A" angle random walk' and parsed["axis"] == "x"


@pytest.mark.parametrize("kwargs, field", [
    ({"acts_on": "pendulum_torque"}, "acts_on"),
    ({"axis": "w"}, "axis"),
    ({"significant_digits": 0}, "significant_digits"),
])
def test_sources_from_terms_rejects(kwargs, field):
    terms, _ = fitted_terms()
    with pytest.raises(InputError) as err:
        sources_from_terms(terms, **kwargs)
    assert err.value.field == field


@pytest.mark.parametrize("sources, field", [
    ({"name": "x"}, "sources"),
    ([{"name": "x", "acts_on": "float_torque", "kind": "white"}], "sources[0].value"),
    ([{"name": "x", "acts_on": "float_torque", "kind": "white", "value": 1.0}], "sources[0].value"),
    ([{"name": "x", "acts_on": "float_torque", "kind": "white", "value": "1 deg/sqrt(h)", "q": "1"}],
     "sources[0].q"),
])
def test_render_toml_rejects(sources, field):
    with pytest.raises(InputError) as err:
        render_toml(sources)
    assert err.value.field == field


def test_allantools_is_imported_lazily():
    import subprocess
    import sys

    code = "import sys, errbudget.instruments.allan; print('allantools' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd=pathlib.Path(allan.__file__).parents[2])
    assert out.stdout.strip() == "False"


def documented_parameters(doc):
    # names of the numpydoc "Parameters" section: lines "name : type" up to the next underlined header
    section = re.search(r"^Parameters\n-+\n(.*?)(?=^\S[^\n]*\n-+\n|\Z)", doc, flags=re.MULTILINE | re.DOTALL)
    return set() if section is None else set(re.findall(r"^(\w+) :", section.group(1), flags=re.MULTILINE))


@pytest.mark.parametrize("func", [allan_deviation, fit_noise_terms, gauss_markov_allan_variance,
                                  sources_from_terms, render_toml])
def test_docstrings_document_exactly_the_parameters(func):
    assert documented_parameters(inspect.getdoc(func)) == set(inspect.signature(func).parameters)


@settings(max_examples=examples(60))
@given(st.lists(st.lists(st.floats(allow_nan=False, allow_infinity=False, width=64), min_size=2, max_size=2),
                min_size=1, max_size=40),
       st.sampled_from(["{!r}", "{:.6g}", " {!r} ", "{:e}"]), st.sampled_from(["\n", "\r\n"]),
       st.booleans())
def test_plain_number_tables_read_as_the_csv_module_reads_them(rows, form, newline, blank):
    """The fast reader (numpy.loadtxt) gives the floats of the careful one (csv module, float()),
    whatever the number format, line ending or blank lines."""
    from errbudget.instruments import records

    lines = ["time [s],rate [deg/h]"] + [",".join(form.format(x) for x in row) for row in rows]
    if blank:
        lines.insert(2, "")
    text = newline.join(lines) + newline
    fast = records._columns(text, "t.csv")
    assert all(isinstance(v, np.ndarray) for _, v in fast.values())
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(records, "_plain_numbers", lambda text: None)
        slow = records._columns(text, "t.csv")
    assert fast.keys() == slow.keys() == {"time", "rate"}
    for key in fast:
        assert fast[key][0] == slow[key][0]
        a = records._numbers(fast[key][1], "t.csv", key)
        b = records._numbers(slow[key][1], "t.csv", key)
        assert a.tolist() == b.tolist()


def test_malformed_tables_keep_their_line_by_line_errors(tmp_path):
    from errbudget.instruments import records

    for text, field in [("rate [rad/s]\n1\n2,3\n", "line 3"), ("rate [rad/s]\n1\nx\n", "rate"),
                        ("rate [rad/s],rate [deg/h]\n1,2\n", "rate"), ("rate\n1\n2\n", None)]:
        cols = None
        try:
            cols = records._columns(text, "r.csv")
            records._numbers(cols["rate"][1], "r.csv", "rate")
        except InputError as exc:
            assert field is None or exc.field == field, (text, exc.field)
        else:
            assert field is None and cols["rate"][0] == "", text
