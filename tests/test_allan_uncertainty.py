"""Honest uncertainties of the IEEE Std 952 fit: a seeded study over many records of known noise.

Oracles: the known noise of the records (generated here, independently of the library's simulator:
white rate samples of SD N √f_s plus a cumulative sum of K √Δt steps); allantools' ``oadev`` for the
library's own overlapping Allan variance; the closed forms N²/τ, (2 ln2/π) B², K²τ/3 for its simulator.
"""

from __future__ import annotations

import math
import pathlib
import runpy

import numpy as np
import pytest

from errbudget.errors import InputError
from errbudget.instruments.allan import FLICKER_ADEV_FACTOR, _wnnls, allan_deviation, fit_noise_terms
from errbudget.instruments.allan_bootstrap import overlapping_avar, simulate_rates

#: Records for the other tests here: 4096 s at 1 Hz, N = 1e-4 rad/√s, K = 6e-6 rad/s/√s.
FS, SAMPLES, ARW, RRW = 1.0, 4096, 1e-4, 6e-6

#: The z-score study (benchmarks/allan_zscore_study.py: its records, fits and statistic).
STUDY = runpy.run_path(str(pathlib.Path(__file__).resolve().parents[1] / "benchmarks" / "allan_zscore_study.py"))
#: Why a band derived from the record count, and which. The statistic is m = mean of the k = 2n squared
#: z-scores of N and K over n records. With honest SDs each z is (θ̂ − θ)/ŝ with ŝ estimated from R = 64
#: bootstrap replicas, so z is about Student's t with R degrees of freedom: E z² = R/(R − 2) = 1.032
#: (the centre). The k terms are independent between records (N and K of one record correlate by -0.2,
#: which adds 2ρ² = 0.08 to the variance of their squares); the variance of z² is 2 for normal z,
#: measured 2.84, 3.05 and 2.95 over 8000, 4000 and 17500 z-scores of the study (the errors of the
#: few-cluster points are skewed and heavy-tailed): Z2_VARIANCE = 3.2 with the correlation, rounded up. So m/centre is close to
#: χ²_d/d with d = 2k/Z2_VARIANCE (the χ² of that variance, Satterthwaite), and its two-sided 99.9 %
#: quantiles give the band of the RMS √m. Its sampling SD is about √(v/k)/2: 0.09 for the suite's 100
#: z-scores (measured 0.095 over 40 seeds), so no ±0.15 band holds for every seed there (the old test held
#: only for its chosen seed: 20261225 gave 1.30). The suite's band is [0.73, 1.32]; the ±0.15 band of the
#: issue is the 99.9 % band of 350 records (700 z-scores: [0.896, 1.140]; ±0.15 holds with 99.9 % even at
#: the measured centre 1.082 ± 0.013), run by the script over many seeds (seeds 1..25: all 25 inside, RMS
#: 0.992 .. 1.126; docs/allan.md).
Z2_VARIANCE = 3.2
CONFIDENCE = 0.999
SUITE_RECORDS = 50
#: The bootstrap replicas behind each SD of the study's records (the default for 2048 samples).
REPLICAS = 64
#: Seed of the suite's study. Any seed holds the band with 99.9 %: over seeds 1..40 the RMS of 50 records
#: ranged 0.856 .. 1.210; 20261225, the seed the old test failed on, gives 1.31 (its first 50 records are a
#: draw of one in several hundred, inside the band near its top; 300 records of it give 1.09).
SEED = 1


def rms_band(k: int) -> tuple[float, float]:
    """The two-sided CONFIDENCE band of the RMS of k z-scores of honest SDs (the argument above)."""
    from scipy.special import gammaincinv

    d = 2.0 * k / Z2_VARIANCE
    centre = REPLICAS / (REPLICAS - 2.0)
    # the q-quantile of χ²_d is 2 P⁻¹(d/2, q), P the regularised lower incomplete gamma function
    return tuple(math.sqrt(centre * 2.0 * gammaincinv(d / 2.0, q) / d)
                 for q in ((1 - CONFIDENCE) / 2, (1 + CONFIDENCE) / 2))


def test_the_study_band_is_the_issue_band():
    """350 records: the 99.9 % band lies inside ±0.15; the suite's 50 records: a wider one, by the same argument."""
    from errbudget.instruments.allan_bootstrap import default_replicas

    assert default_replicas(STUDY["SAMPLES"]) == REPLICAS
    low, high = rms_band(2 * STUDY["STUDY_RECORDS"])
    assert 1 - STUDY["BAND"] < low and high < 1 + STUDY["BAND"]
    assert rms_band(2 * SUITE_RECORDS) == pytest.approx((0.7281, 1.3227), abs=1e-4)


def test_normalised_errors_of_n_and_k_spread_like_one():
    """The RMS of the z-scores lies in the band of its record count (SDs by the bootstrap, B detected against
    its null distribution); with the linearised SDs of independent points it falls above that band."""
    low, high = rms_band(2 * SUITE_RECORDS)
    rms = STUDY["rms"](STUDY["zscores"](SEED, SUITE_RECORDS))
    assert low <= rms <= high, rms
    assert STUDY["rms"](STUDY["zscores"](SEED, SUITE_RECORDS, independent=True)) > high


def _records(rng, count):
    white = ARW * math.sqrt(FS) * rng.standard_normal((count, SAMPLES))
    walk = np.cumsum(RRW * math.sqrt(1.0 / FS) * rng.standard_normal((count, SAMPLES)), axis=1)
    return white + walk


def test_bootstrap_sds_are_seeded_and_scale_with_the_noise():
    rng = np.random.default_rng(7)
    y = _records(rng, 1)[0]
    a = allan_deviation(y, FS)
    kw = dict(n_clusters=a.n_clusters, rate_ramp=False, samples=SAMPLES, sample_rate=FS, replicas=16)
    first, again = fit_noise_terms(a.tau, a.adev, **kw), fit_noise_terms(a.tau, a.adev, **kw)
    assert first == again                                     # the default generator is seeded
    other = fit_noise_terms(a.tau, a.adev, **kw, rng=np.random.default_rng(1))
    assert other.angle_random_walk == first.angle_random_walk   # the estimate does not depend on the seed
    # the same record ten times larger: every term and SD ten times larger (the same replicas, scaled)
    big = fit_noise_terms(a.tau, 10 * a.adev, **kw)
    assert big.angle_random_walk_sd == pytest.approx(10 * first.angle_random_walk_sd, rel=1e-6)
    assert big.rate_random_walk_sd == pytest.approx(10 * first.rate_random_walk_sd, rel=1e-6)


def test_overlapping_avar_is_allantools_oadev():
    import allantools

    y = _records(np.random.default_rng(3), 2)
    m = np.array([1, 2, 4, 8, 16, 100, 2047])
    ours = overlapping_avar(y, FS, m)
    for row, mine in zip(y, ours):
        tau, adev, _, _ = allantools.oadev(row, rate=FS, data_type="freq", taus=m / FS)
        assert mine == pytest.approx(np.asarray(adev) ** 2, rel=1e-12)


def test_simulated_noise_has_the_closed_form_allan_variance():
    """σ²(τ) = N²/τ + (2 ln2/π) B² + K²τ/3, each term alone, averaged over many replicas (a χ² band)."""
    rng = np.random.default_rng(11)
    n, fs, count = 4096, 10.0, 200
    m = np.array([4, 16, 64])
    tau = m / fs
    cases = [(dict(angle_random_walk=1e-4), 1e-8 / tau),
             (dict(angle_random_walk=0.0, rate_random_walk=1e-5), 1e-10 * tau / 3),
             (dict(angle_random_walk=0.0, bias_instability=1e-5), np.full(3, FLICKER_ADEV_FACTOR**2 * 1e-10))]
    for kw, expected in cases:
        mean = overlapping_avar(simulate_rates(rng, count, n, fs, **kw), fs, m).mean(axis=0)
        # each record's estimate has a relative SD below √(2/(M−1)) ≤ 0.23 here; 200 records: < 0.02
        # (flicker: the record's lowest frequencies are missing, a few % low at τ = 6.4 s of 410 s)
        assert mean == pytest.approx(expected, rel=0.08)


def test_linearised_covariance_is_kept_without_the_record():
    tau = np.logspace(0, 3, 10)
    adev = np.sqrt(1e-8 / tau + 1e-12 * tau / 3)
    t = fit_noise_terms(tau, adev, n_clusters=np.maximum(4000 // tau, 2).astype(int))
    assert t.bias_instability == 0                          # none in the curve: not fitted
    coef, cov = _wnnls(np.column_stack([1 / tau, tau]), adev**2, np.sqrt(2 / (np.maximum(4000 // tau, 2) - 1)), True)
    assert t.angle_random_walk_sd == pytest.approx(math.sqrt(cov[0, 0]) / (2 * t.angle_random_walk), rel=1e-9)


def test_samples_without_sample_rate_is_refused():
    tau = np.array([1.0, 2.0, 4.0])
    with pytest.raises(InputError, match="both samples and sample_rate"):
        fit_noise_terms(tau, 1e-4 / np.sqrt(tau), samples=100)


def _record_with_flicker(rng, n, fs):
    """White rate noise, flicker (Kasdin's α = 1 filter on white noise, circular) and a rate random walk."""
    arw, bias, rrw = 1e-4, 6e-5, 2e-6
    white = arw * math.sqrt(fs) * rng.standard_normal(n)
    j = np.arange(1, n // 2 + 1)
    shape = np.concatenate([[0.0], (2 * np.sin(np.pi * j / n)) ** -0.5])
    flicker = np.fft.irfft(np.fft.rfft(bias * rng.standard_normal(n)) * shape, n)
    walk = np.cumsum(rrw * math.sqrt(1 / fs) * rng.standard_normal(n))
    return white + flicker + walk


@pytest.mark.parametrize("count", ["differences", "clusters"])
def test_raw_samples_and_their_allantools_table_give_one_answer(tmp_path, count):
    """One record, two routes: the samples, and allantools' oadev table of them with its overlapping
    difference counts (``ns``) or errbudget's non-overlapping cluster counts: the same terms and SDs."""
    import allantools

    from errbudget.instruments.records import analyse_record

    fs, n = 10.0, 2**14
    y = _record_with_flicker(np.random.default_rng(5), n, fs)
    raw = tmp_path / "raw.csv"
    raw.write_text("rate [rad/s]\n" + "".join(f"{v!r}\n" for v in y.tolist()))
    m = 2 ** np.arange(13)
    tau, adev, _, ns = allantools.oadev(y, rate=fs, data_type="freq", taus=m / fs)
    counts = ns if count == "differences" else n // m
    table = tmp_path / "table.csv"
    table.write_text(f"tau [s],adev [rad/s],{count}\n" + "".join(f"{float(t)!r},{float(a)!r},{int(c)}\n"
                                                                  for t, a, c in zip(tau, adev, counts)))
    a, b = analyse_record(raw, sample_rate=fs).terms, analyse_record(table).terms
    assert a.bias_instability > 3 * a.bias_instability_sd          # detected, on both routes
    for name in ("angle_random_walk", "bias_instability", "rate_random_walk"):
        assert getattr(b, name) == pytest.approx(getattr(a, name), rel=1e-9)
        assert getattr(b, name + "_sd") == pytest.approx(getattr(a, name + "_sd"), rel=1e-6)


def test_differences_that_no_record_has_are_refused(tmp_path):
    from errbudget.instruments.records import analyse_record

    table = tmp_path / "t.csv"
    table.write_text("tau [s],adev [rad/s],differences\n1,1e-4,1000\n2,7e-5,999\n4,5e-5,990\n")
    with pytest.raises(InputError, match="counts that no record has"):
        analyse_record(table)


def test_adev_interval_is_the_chi_square_interval():
    """σ² edf/χ²_{1−p/2}(edf) ≤ σ² ≤ σ² edf/χ²_{p/2}(edf), edf = M − 1 (NIST SP 1065 eq. 45), from scipy."""
    from scipy.stats import chi2

    from errbudget.instruments.allan_bootstrap import adev_interval

    adev, m = np.array([1e-4, 5e-5, 2e-5]), np.array([1000, 30, 2])
    lo, hi = adev_interval(adev, m)
    edf = m - 1.0
    p = math.erf(1 / math.sqrt(2))
    assert lo == pytest.approx(adev * np.sqrt(edf / chi2.ppf(0.5 + p / 2, edf)), rel=1e-12)
    assert hi == pytest.approx(adev * np.sqrt(edf / chi2.ppf(0.5 - p / 2, edf)), rel=1e-12)
    assert np.all(lo < adev) and np.all(hi > adev) and (hi - lo)[2] > (hi - lo)[0]


def test_plot_draws_the_intervals(tmp_path, monkeypatch):
    """The plot of a record with cluster counts draws one error bar per point."""
    import matplotlib.axes

    from errbudget.instruments.records import analyse_record
    from errbudget.render.allan import allan_plot

    calls = []
    original = matplotlib.axes.Axes.errorbar
    monkeypatch.setattr(matplotlib.axes.Axes, "errorbar",
                        lambda self, x, y, **kw: calls.append((len(x), kw["yerr"])) or original(self, x, y, **kw))
    table = tmp_path / "t.csv"
    tau = 2.0 ** np.arange(8)
    table.write_text("tau [s],adev [rad/s],clusters\n" + "".join(
        f"{float(t)!r},{1e-4 / math.sqrt(t)!r},{int(512 // t)}\n" for t in tau))
    allan_plot(analyse_record(table), tmp_path / "a.svg")
    assert calls and calls[0][0] == 8 and np.all(np.asarray(calls[0][1]) > 0)


def test_json_curve_is_a_table_that_gives_the_same_fit(tmp_path):
    """allan --format json of raw samples carries the non-overlapping counts: written back as a table with
    its 'clusters' column, it gives the samples' terms and SDs."""
    import json

    from clihelpers import run

    fs, n = 10.0, 2**13
    y = _record_with_flicker(np.random.default_rng(8), n, fs)
    raw = tmp_path / "raw.csv"
    raw.write_text("rate [rad/s]\n" + "".join(f"{v!r}\n" for v in y.tolist()))
    first = json.loads(run("allan", raw, "--sample-rate", fs, "--format", "json").stdout)
    curve = first["curve"]
    assert curve["clusters"] == [n // round(t * fs) for t in curve["tau_s"]]
    table = tmp_path / "table.csv"
    table.write_text("tau [s],adev [rad/s],clusters\n" + "".join(
        f"{t!r},{a!r},{m}\n" for t, a, m in zip(curve["tau_s"], curve["adev_rad_per_s"], curve["clusters"])))
    again = json.loads(run("allan", table, "--format", "json").stdout)
    for key, term in first["terms"].items():
        assert again["terms"][key]["value"] == pytest.approx(term["value"], rel=1e-9, abs=1e-30)
        assert again["terms"][key]["sd"] == pytest.approx(term["sd"], rel=1e-6)


def test_batched_nnls_is_scipys():
    """nnls_rows (every subset of the few terms, all rows at once) against scipy.optimize.nnls, row by row,
    on seeded random systems of 3 and 4 columns with some right-hand sides that force zeros."""
    from scipy.optimize import nnls

    from errbudget.instruments.allan import nnls_rows

    rng = np.random.default_rng(4)
    for p in (2, 3, 4):
        a = rng.standard_normal((200, 9, p))
        b = rng.standard_normal((200, 9))
        x = nnls_rows(a, b)
        assert np.all(x >= 0) and np.any(x == 0)
        for row, (ai, bi) in enumerate(zip(a, b)):
            assert x[row] == pytest.approx(nnls(ai, bi)[0], rel=1e-9, abs=1e-12)
