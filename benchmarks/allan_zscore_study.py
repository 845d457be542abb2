"""The seeded study behind the honesty of the Allan fit's SDs: normalised errors of N and K over many records.

    python benchmarks/allan_zscore_study.py                 # seeds 1..25, STUDY_RECORDS records each
    python benchmarks/allan_zscore_study.py 100 130 300     # seeds 100..129, 300 records each

Each record is white rate noise and a rate random walk of known N and K (drawn here, not with the library's
simulator), its overlapping Allan deviation fitted by :func:`errbudget.instruments.allan.fit_noise_terms`
exactly as ``errbudget allan`` fits a record (terms detected, the default bootstrap of 64 replicas), each
record's bootstrap with a generator of its own (spawned from the seed: the bootstrap's error is then
independent from record to record, as it is between a user's records). The statistic is the RMS of the 2n
z-scores (fitted − true)/SD of N and K; honest SDs put it near 1. ``tests/test_allan_uncertainty.py`` runs
a short study in the suite, with a band derived from its record count; this script runs the ±0.15 band of
the issue with :data:`STUDY_RECORDS` records, where ±0.15 is a 99.9 % band (argued there), and prints the
fraction of seeds inside it.
"""
from __future__ import annotations

import math
import sys
import time

import numpy as np

#: The records: 2048 s at 1 Hz (11 octave τ, 1 s .. 1024 s), N = 1e-4 rad/√s, K = 1.4e-5 rad/s/√s (the N–K
#: crossover at 3N²/K² = 153 s, mid-range, so both terms rest on several octaves).
FS, SAMPLES, ARW, RRW = 1.0, 2048, 1e-4, 1.4e-5
#: Records of the ±0.15 study (700 z-scores: ±0.15 is then a 99.9 % band, tests/test_allan_uncertainty.py).
STUDY_RECORDS = 350
#: The band of the issue on the RMS of the z-scores.
BAND = 0.15


def records(rng: np.random.Generator, count: int) -> np.ndarray:
    """``count`` records of white rate noise (SD N √f_s per sample) plus a random walk (steps K √Δt), rad/s."""
    white = ARW * math.sqrt(FS) * rng.standard_normal((count, SAMPLES))
    walk = np.cumsum(RRW * math.sqrt(1.0 / FS) * rng.standard_normal((count, SAMPLES)), axis=1)
    return white + walk


def zscores(seed: int, count: int, *, independent: bool = False, detected: list | None = None) -> np.ndarray:
    """z-scores of N and K, shape (count, 2), of ``count`` records of ``seed``. ``independent``: with the
    linearised SDs of independent points instead (the old behaviour), for comparison. ``detected``: a list
    that gets, per record, whether the fit took a bias instability for present (there is none)."""
    from errbudget.instruments.allan import allan_deviation, fit_noise_terms

    record_seeds, bootstrap_seeds = np.random.SeedSequence(seed).spawn(2)
    z = []
    for y, own in zip(records(np.random.default_rng(record_seeds), count), bootstrap_seeds.spawn(count)):
        a = allan_deviation(y, FS)
        kw = {} if independent else dict(samples=SAMPLES, sample_rate=FS, rng=np.random.default_rng(own))
        t = fit_noise_terms(a.tau, a.adev, n_clusters=a.n_clusters, rate_ramp=False, **kw)
        if detected is not None:
            detected.append(t.bias_instability > 0)
        z.append(((t.angle_random_walk - ARW) / t.angle_random_walk_sd,
                  (t.rate_random_walk - RRW) / t.rate_random_walk_sd))
    return np.array(z)


def rms(z) -> float:
    """The RMS of the z-scores (about 0: a bias counts as error)."""
    return float(np.sqrt(np.mean(np.square(z))))


def main(args: list[str]) -> int:
    first, stop = (int(args[0]), int(args[1])) if len(args) >= 2 else (1, 26)
    count = int(args[2]) if len(args) >= 3 else STUDY_RECORDS
    inside, values, pooled, detected, start = 0, [], [], [], time.perf_counter()
    for seed in range(first, stop):
        z = zscores(seed, count, detected=detected)
        pooled.append(z)
        value = rms(z)
        values.append(value)
        inside += abs(value - 1.0) <= BAND
        print(f"seed {seed}: RMS {value:.3f} (N {rms(z[:, 0]):.3f}, K {rms(z[:, 1]):.3f})", flush=True)
    print(f"{inside} of {len(values)} seeds inside 1 ± {BAND} ({count} records each); RMS mean "
          f"{np.mean(values):.3f}, SD {np.std(values, ddof=1) if len(values) > 1 else 0.0:.3f}, range {min(values):.3f} .. {max(values):.3f}; "
          f"{time.perf_counter() - start:.0f} s")
    z2 = np.square(np.concatenate(pooled)).ravel()
    print(f"pooled over {z2.size} z-scores: mean z² {z2.mean():.4f} (SE {z2.std(ddof=1) / math.sqrt(z2.size):.4f}), "
          f"variance of z² {z2.var(ddof=1):.2f}, corr(z_N, z_K) "
          f"{np.corrcoef(np.concatenate(pooled).T)[0, 1]:.3f}; a bias instability taken for present in "
          f"{sum(detected)} of {len(detected)} records")
    return 0 if inside == len(values) else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
