"""Monte Carlo of the real filter: simulated truth and fixes, filterpy's gains, the sample error against the
covariance analysis.

Each run draws the truth's random constants and initial states, its process noise between events
(the exact discretisation of the truth model) and the fix noise; the onboard filter is filterpy's
``KalmanFilter`` on the design model, whose gains do not depend on the data, so they are taken from one
filter and applied to every run at once (``x̂ = Φ_d x̂``; ``x̂ += K (z − h_d x̂)``). The sample mean square
of the actual estimation error of each output at each record is compared with the closed-loop
prediction of :func:`errbudget.filtering.run.run_filter` inside its χ² band
(:func:`errbudget.engine.montecarlo.chi2_band`, Bonferroni over every record and output).

A deterministic source is drawn as a random constant of σ = |value|: the budget adds its square like a
variance (docs/kalman.md), which is what a random sign gives.

On a voyage the runs step through the stages of :func:`errbudget.filtering.stages.filter_stages` (the
plants along the track), the truth and the estimate going through the jump of each change of velocity
(``x⁺ = (I + J_t) x``, ``x̂⁺ = (I + J_d) x̂``), as the prediction does.
"""

from __future__ import annotations

import numpy as np

from ..engine.montecarlo import MonteCarloResult, MonteCarloRow, chi2_band, within_band
from ..errors import InputError
from ..stochastic.propagation import discrete_step
from ..stochastic.psd import psd_factor
from .design import run_design
from ..model.fixes import model_fixes
from .run import filter_setup, run_filter
from .system import design_source
from .timeline import build_timeline

#: Most runs x events x states one call simulates (about a minute).
MAX_WORK = 2e9


def simulate_filter(model, times, *, runs: int, seed: int, fixes=None, design=None, omit=(),
                    confidence: float = 0.99, initial_sd=None) -> MonteCarloResult:
    """Sample RMS of the actual estimation error over ``runs`` simulated runs, beside its prediction.

    Parameters
    ----------
    model : Model
        The truth model.
    times : array_like
        Output times, s (the records also hold each fix before and after).
    runs, seed : int
        Number of runs (>= 2) and the root seed (:class:`numpy.random.SeedSequence`).
    fixes, design, omit, initial_sd : see :func:`errbudget.filtering.run.run_filter`
        The fixes, the design model, the omitted sources and the initial SDs, as there.
    confidence : float
        Family-wise confidence of the χ² bands.

    Returns
    -------
    MonteCarloResult
        ``rows`` empty; ``total`` the actual error of all sources together, ``times`` the records.

    Raises
    ------
    InputError
        For fewer than 2 runs or more work than :data:`MAX_WORK`.
    """
    if runs < 2:
        raise InputError(f"expected at least 2 runs, found {runs}", field="runs")
    fixes = tuple(model_fixes(model) if fixes is None else fixes)
    predicted = run_filter(model, times, fixes=fixes, design=design, omit=omit, initial_sd=initial_sd)
    # deterministic truth sources: random constants of |value|
    setup = filter_setup(model, float(np.max(times)), fixes=fixes, design=design, omit=omit, initial_sd=initial_sd,
                         truth_sources=[design_source(s) for s in model.sources])
    stages = setup.stages
    timeline = build_timeline(times, fixes, setup.boundaries)
    truth, des = stages[0].truth, stages[0].design
    work = float(runs) * len(timeline.events) * (truth.n + des.n)
    if work > MAX_WORK:
        raise InputError(f"expected at most {MAX_WORK:.3g} run-event-states, found {work:.3g}; fewer runs or times",
                         field="runs")
    gains = run_design(stages, timeline, fixes, setup.design_radii)   # filterpy's KalmanFilter
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    x = psd_factor(truth.p0, what="truth initial covariance")
    x = x @ rng.standard_normal((x.shape[1], runs))
    xh = np.zeros((des.n, runs))
    scales = setup.scales
    square = []
    last = 0.0
    for event, updates in zip(timeline.events, gains.updates):
        stage = stages[event.stage]
        truth, des = stage.truth, stage.design
        if event.time > last:
            dt = event.time - last
            step = discrete_step(truth.f, truth.w_total, dt, what="truth model")
            x = step.phi @ x
            if step.qd_factor.shape[1]:
                x = x + step.qd_factor @ rng.standard_normal((step.qd_factor.shape[1], runs))
            xh = discrete_step(des.f, des.w_total, dt, what="design filter").phi @ xh
            last = event.time
        if event.fixes:
            square.append(np.mean((truth.h @ x - des.h @ xh) ** 2, axis=1))
        for u in updates:
            h_truth = truth.output_rows([u.output])[0]
            z = scales[u.fix][u.output] * (h_truth @ x) + np.sqrt(u.r) * rng.standard_normal(runs)
            xh = xh + np.outer(u.gain, z - u.h @ xh)                 # x_hat += K (z - h x_hat)
        if event.records:
            square.append(np.mean((truth.h @ x - des.h @ xh) ** 2, axis=1))
        if event.boundary:                                           # a change of velocity: x+ = (I + J) x
            if stage.truth_jump is not None:
                x = x + stage.truth_jump @ x
            if stage.design_jump is not None:
                xh = xh + stage.design_jump @ xh
    sample = np.sqrt(np.array(square))
    pred = predicted.total_rms
    comparisons = int(np.count_nonzero(pred > 0))
    level = 1.0 - (1.0 - float(confidence)) / max(1, comparisons)
    low, high = chi2_band(pred**2, runs, level)
    low, high = np.sqrt(low), np.sqrt(high)
    total = MonteCarloRow(name="filter error (actual)", kind="rss", sample_rms=sample, predicted_rms=pred,
                          band_low=low, band_high=high, within=within_band(sample, low, high, pred))
    return MonteCarloResult(model=model.name, mechanisation=model.mechanisation, times=predicted.times,
                            outputs=predicted.outputs, radius=model.earth.radius, runs=runs, seed=seed,
                            confidence=float(confidence), comparisons=comparisons, rows=(), total=total)

