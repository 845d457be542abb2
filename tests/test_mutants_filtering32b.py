"""Tests written for the rounding-tolerance survivors of filtering/ of the seed-32 blind sample (docs/testing.md,
"Mutation testing"), each against an oracle of its own:

* the documented rule of a tolerance applied by the test itself, ulp by ulp through the band where the
  original and the mutant differ: :func:`~errbudget.filtering.timeline.build_timeline`'s "a boundary within
  4 eps (of max(b, 1 s)) of another event's time is that event's", and
  :func:`~errbudget.filtering.stages.filter_stages`' "the two models' ends to 4 eps are one boundary", each
  side's jump at its own segment end (the ends set by the test through the legs' durations, so the rule
  needs no errbudget arithmetic to apply).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
from scipy.optimize import minimize_scalar

from errbudget.filtering.stages import filter_stages
from errbudget.filtering.timeline import build_timeline
from errbudget.filtering.window import filter_window_peaks
from errbudget.model.fixes import parse_fix
from errbudget.model.modelfile import loads
from errbudget.plant.mechanisation import build_plant
from filter_oracle import oracle_system, van_loan
from modelhelpers import make

EPS = float(np.finfo(float).eps)


def _up(x: float, k: int) -> float:
    """``x`` moved ``k`` ulps (up for k > 0, down for k < 0)."""
    for _ in range(abs(k)):
        x = float(np.nextafter(x, math.inf if k > 0 else -math.inf))
    return x


# ----------------------------------------------------------------------------- timeline.build_timeline

@pytest.mark.parametrize("key", [0.25, 0.75, 1.5])
def test_a_boundary_merges_with_an_output_time_exactly_within_4_eps(key):
    """kills seed-32 timeline.build_timeline #32 (the boundary tolerance 4 eps · max(b, 1) → max(b, 2): 8 eps
    below 1 s, 8 eps instead of 4 eps · b in [1, 2) s).

    A stage boundary b a few ulps above (and below) an output time: the documented rule, applied here,
    is that b within 4 eps · max(b, 1 s) of the output time is that event (one event, an output and a
    boundary), and farther is an event of its own (no output, a boundary) after (before) it. Every ulp
    from the time up to 12 eps either side, so the band 4-8 eps (4b-8 eps) is crossed ulp by ulp; the
    event list is build_timeline's public result (the walk's stops and where the stage changes)."""
    until = 3.0
    for direction in (1, -1):
        for k in range(1, 200):
            b = _up(key, direction * k)
            if abs(b - key) > 12 * EPS:
                break
            events = build_timeline([key, until], [], [b]).events
            got = [(e.time, e.output, e.boundary, e.stage) for e in events]
            if abs(b - key) <= 4.0 * EPS * max(b, 1.0):
                want = [(key, True, True, 0), (until, True, False, 1)]
            elif b > key:
                want = [(key, True, False, 0), (b, False, True, 0), (until, True, False, 1)]
            else:
                want = [(b, False, True, 0), (key, True, False, 1), (until, True, False, 1)]
            assert got == want, (key, direction * k, (b - key) / EPS)


def test_a_boundary_within_4_eps_of_the_last_output_time_gives_no_stage():
    """kills seed-32 timeline.build_timeline #32 at the run's end (a boundary within 8 eps of a last output
    time below 1 s dropped, instead of within 4 eps).

    The documented rule: the run stops at the last output time, and a boundary that is that time to
    4 eps · max(b, 1 s) is no boundary of the run (its stage never starts); one farther before it is an
    event of its own ending stage 0. Every ulp below the last time 0.5 s down to 12 eps before it."""
    until = 0.5
    for k in range(1, 200):
        b = _up(until, -k)
        if until - b > 12 * EPS:
            break
        got = [(e.time, e.output, e.boundary) for e in build_timeline([0.1, until], [], [b]).events]
        if until - b <= 4.0 * EPS:
            assert got == [(0.1, True, False), (until, True, False)], (k, (until - b) / EPS)
        else:
            assert got == [(0.1, True, False), (b, False, True), (until, True, False)], (k, (until - b) / EPS)


# ----------------------------------------------------------------------------- stages.filter_stages

HEAD = 'name = "east"\nmechanisation = "type2-3axis"\n[earth]\nlatitude = "50 deg"\n'
AZIMUTH = ('[[sources]]\nname = "azimuth"\nacts_on = "initial_tilt"\naxis = "z"\nkind = "random_constant"\n'
           'value = "3 arcmin"\n')


def _voyage(first_end: float):
    """Two legs due east along the parallel (one segment each): 10 m/s for ``first_end`` s, then 5 m/s on
    (a change of velocity, so a jump, at exactly ``first_end``: the first segment's end is the duration)."""
    return loads(HEAD + f'[[legs]]\nduration = "{first_end!r} s"\nspeed = "10 m/s"\ncourse = "90 deg"\n'
                 '[[legs]]\nspeed = "5 m/s"\ncourse = "90 deg"\n' + AZIMUTH, source="east.toml")


@pytest.mark.parametrize("truth_first", [True, False])
def test_each_models_jump_is_at_its_own_segment_end_when_the_ends_are_more_than_4_eps_apart(truth_first):
    """kills seed-32 stages.filter_stages #80 (a side's end taken for a stage end within 5 eps instead of
    4 eps: the later side's jump applied at the earlier end).

    A truth and a design voyage whose legs change velocity at T = 1000 s and at T + k ulps (k = 1..12,
    0.5-6 eps of T), the later one either side. The documented rule, applied here: the ends to
    4 eps · max(end, 1 s) are one boundary carrying both jumps; farther apart, two stages end at the two
    ends, each carrying only the jump of the model whose segment ends there (its velocity changes there),
    and the last stage (to inf) none. The ends are exactly the durations the test wrote (a leg along a
    parallel is one segment, its end t + duration from t = 0)."""
    early = 1000.0
    for k in range(1, 13):
        late = _up(early, k)
        truth, design = (_voyage(early), _voyage(late)) if truth_first else (_voyage(late), _voyage(early))
        stages = filter_stages(truth, truth.sources, design, design.sources, 3000.0)
        got = [(s.end, s.truth_jump is not None, s.design_jump is not None) for s in stages]
        if late - early <= 4.0 * EPS * early:
            want = [(early, True, True), (math.inf, False, False)]
        else:
            want = [(early, truth_first, not truth_first), (late, not truth_first, truth_first),
                    (math.inf, False, False)]
        assert got == want, (k, (late - early) / (EPS * early))


# ----------------------------------------------------------------------------- window._Search.local_at

def test_a_rate_window_finds_its_interior_maximum_below_one_second():
    """kills seed-32 window._Search.local_at #81 (the refined value divided by max(t, lo, 1 s) instead of t:
    below 1 s a rate is the bare RMS there, so the search never lifts the grid's value).

    A white azimuth gyro noise (1 deg/√h: the azimuth a random walk, Var = q t) and an azimuth fix of
    3 arcsec at 0.3 s: after it Var ≈ ε² + q (t − 0.3) with ε² ≪ q · 0.3, so RMS ÷ t rises from the fix and
    falls again as the walk takes over, its maximum interior near 2 · 0.3 − 2 ε²/q ≈ 0.595 s, between the
    grid's early points (0.32-0.38 s) and its end 0.95 s. The oracle: the actual azimuth-error variance
    after the fix from the augmented [x, x̂] covariance (the design's gain K = P⁻hᵀ/(hP⁻hᵀ + r²) at the fix,
    Φ and Q_d of each interval by Van Loan), RMS ÷ t scanned on 64 points of the window and maximised by
    scipy's bounded search around the best; filter_window_peaks(per_time=True) must give that value and
    time (the mutant keeps the grid's end, 7 % lower)."""
    src = [{"name": "gyro noise z", "acts_on": "float_torque", "axis": "z", "kind": "white",
            "value": "1 deg/sqrt(h)"}]
    model = make("type1-3axis", sources=src, earth={"latitude": "52 deg"})
    t_fix, sd = 0.3, 3.0
    start, stop = 0.32, 0.95
    got = filter_window_peaks(model, "azimuth", start, stop, fixes=[parse_fix(f"azimuth {sd} arcsec every 100 s "
                                                                              f"from {t_fix} s")], per_time=True)
    plant = build_plant(model)
    f, w, h, p0 = oracle_system(plant, model.sources)
    h = h[[plant.outputs.index("azimuth")]]
    r_var = math.radians(sd / 3600.0) ** 2
    n = len(f)
    phi, qd = van_loan(f, w, t_fix)
    p_minus = phi @ p0 @ phi.T + qd
    gain = p_minus @ h.T / (h @ p_minus @ h.T + r_var)
    a = np.eye(2 * n)
    a[n:, :n] = gain @ h
    a[n:, n:] -= gain @ h
    m = scipy.linalg.block_diag(phi, phi)
    pa = m @ scipy.linalg.block_diag(p0, np.zeros((n, n))) @ m.T + scipy.linalg.block_diag(qd, np.zeros((n, n)))
    g = np.vstack([np.zeros((n, 1)), gain])
    pa = a @ pa @ a.T + r_var * g @ g.T
    e = np.hstack([h, -h])

    def rate(t):
        ph, q = van_loan(f, w, t - t_fix)
        mm = scipy.linalg.block_diag(ph, ph)
        var = e @ (mm @ pa @ mm.T + scipy.linalg.block_diag(q, np.zeros((n, n)))) @ e.T
        return math.sqrt(float(var[0, 0])) / t

    scan = np.linspace(start, stop, 64)
    i = int(np.argmax([rate(t) for t in scan]))
    assert 0 < i < scan.size - 1 and scan[i] < 1.0          # interior, below 1 s
    best = minimize_scalar(lambda t: -rate(t), bounds=(scan[i - 1], scan[i + 1]), method="bounded",
                           options={"xatol": 1e-10})
    assert got.total.value == pytest.approx(-best.fun, rel=1e-9)
    assert got.total.time == pytest.approx(best.x, abs=1e-4)
