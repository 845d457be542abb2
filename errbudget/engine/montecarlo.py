"""Monte Carlo validation of the covariance budget.

Every source is simulated, run by run, through the same exactly discretised
error model that :mod:`errbudget.stochastic.propagation` propagates
(:func:`errbudget.stochastic.sources.augment`, :func:`errbudget.stochastic.discretize.discretize`):

.. math::

    x_0 = \\bar x_0 + L_0 z_0, \\qquad x_{k+1} = \\Phi_k x_k + L_k z_k, \\qquad y_k = H x_k,

with :math:`z` standard normal, :math:`L_0 L_0^T = P_0` and
:math:`L_k L_k^T = Q_{d,k}` (:func:`noise_factor`; :math:`Q_d` is often
singular and badly scaled, so it is factorised by a scaled eigen-decomposition
instead of a Cholesky factorisation). The simulation steps straight from one
requested time to the next: the discretisation is exact, so no inner grid is
needed.

What is compared
----------------
For each random source the sample mean square of each output,
:math:`s^2 = \\frac1N\\sum_i y_i^2`, is compared with the predicted variance
:math:`\\sigma^2` of :func:`errbudget.engine.budget.run_budget`. A random source's
output is a zero-mean Gaussian, so

.. math::  N s^2 / \\sigma^2 \\sim \\chi^2(N)

exactly (whatever the kind: random constant, white, random walk,
Gauss–Markov), and the band is
:math:`\\sigma^2 [\\chi^2_{a/2}(N),\\ \\chi^2_{1-a/2}(N)] / N` with
:math:`a = (1 - \\text{confidence}) / m`: Bonferroni over all *m* comparisons
(every random row, output and requested time), so the chance that a correct
model is reported inconsistent is at most ``1 - confidence``.

The total is simulated run by run as the sum of the random sources' outputs
(which also checks that they add up as independent, root-sum-square), plus the
deterministic sources added in quadrature — the budget's own convention for its
``total (rss)`` row. A deterministic source is not random: its sample is its
response, computed once, and equals the prediction exactly.

Reproducibility and memory: :mod:`errbudget.engine.montecarlo_sampling` (seed blocks,
the same bits wherever they ran).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .budget import DEFAULT_TIMES, InitialCondition, row_systems, run_budget
from .montecarlo_sampling import (BLOCK_RUNS, DEFAULT_BATCH_RUNS, ProgressCallback, check_count,  # noqa: F401
                                  noise_factor, sample_mean_squares)
from ..stochastic.propagation import check_times
from ..errors import InputError
from ..model.parameters import Model

#: Default family-wise confidence of the χ² band.
DEFAULT_CONFIDENCE = 0.99

# ----------------------------------------------------------------------------- statistics


def chi2_band(variance, runs: int, level: float) -> tuple[np.ndarray, np.ndarray]:
    """Two-sided band of the sample mean square of N zero-mean Gaussians of variance σ².

    :math:`N s^2/\\sigma^2 \\sim \\chi^2(N)`, so with probability ``level`` the
    sample mean square lies in :math:`\\sigma^2[\\chi^2_{(1-c)/2}(N), \\chi^2_{(1+c)/2}(N)]/N`;
    χ²_q(N) = 2 P⁻¹(N/2, q) by :mod:`scipy.special` (not scipy.stats: a second of import).

    Examples
    --------
    >>> lo, hi = chi2_band(1.0, 1000, 0.95)
    >>> round(float(lo), 3), round(float(hi), 3)
    (0.914, 1.09)
    """
    from scipy.special import gammainccinv, gammaincinv

    tail = 0.5 * (1.0 - level)
    v = np.asarray(variance, dtype=float)
    return v * (2.0 * gammaincinv(0.5 * runs, tail)) / runs, v * (2.0 * gammainccinv(0.5 * runs, tail)) / runs


@dataclass(frozen=True)
class MonteCarloRow:
    """One source (or the total) of a Monte Carlo validation.

    Attributes
    ----------
    name, kind : str
        As in the budget (``kind`` of the total is ``"rss"``).
    sample_rms, predicted_rms : numpy.ndarray, shape (T, p)
        Sample RMS over the runs and covariance prediction, rad.
    band_low, band_high : numpy.ndarray, shape (T, p)
        The χ² band of the sample RMS, rad (equal to the prediction for a
        deterministic source).
    within : numpy.ndarray of bool, shape (T, p)
        Whether the sample lies inside the band.
    """

    name: str
    kind: str
    sample_rms: np.ndarray
    predicted_rms: np.ndarray
    band_low: np.ndarray
    band_high: np.ndarray
    within: np.ndarray

    @property
    def consistent(self) -> bool:
        """True when the sample is inside the band at every time and output."""
        return bool(np.all(self.within))


@dataclass(frozen=True)
class MonteCarloResult:
    """Monte Carlo validation of one model's budget.

    Attributes
    ----------
    model, mechanisation : str
    times : numpy.ndarray, shape (T,)
        s.
    outputs : tuple of str
    radius : float
        Earth radius, m.
    runs, seed : int
    confidence : float
        Family-wise confidence of the bands.
    comparisons : int
        Number m of random comparisons the Bonferroni correction is over.
    rows : tuple of MonteCarloRow
        One per source, in model order (then the initial condition, if any).
    total : MonteCarloRow
        The total.
    """

    model: str
    mechanisation: str
    times: np.ndarray
    outputs: tuple[str, ...]
    radius: float
    runs: int
    seed: int
    confidence: float
    comparisons: int
    rows: tuple[MonteCarloRow, ...]
    total: MonteCarloRow

    @property
    def consistent(self) -> bool:
        """True when every row and the total are inside their bands."""
        return self.total.consistent and all(r.consistent for r in self.rows)

    @property
    def level(self) -> float:
        """Confidence of each single comparison (Bonferroni)."""
        return 1.0 - (1.0 - self.confidence) / max(1, self.comparisons)

    def failures(self) -> list[tuple[str, str, float]]:
        """(row, output, time) of every comparison outside its band."""
        out = []
        for row in (*self.rows, self.total):
            for k, o in zip(*np.nonzero(~row.within)):
                out.append((row.name, self.outputs[o], float(self.times[k])))
        return out


#: Agreement demanded where the band is narrower than rounding (a deterministic row,
#: a zero crossing of a random constant's response): this fraction of the row's peak RMS.
ROUNDING_SLACK = 1e-6


def within_band(sample_rms, low_rms, high_rms, predicted_rms) -> np.ndarray:
    """Whether each sample RMS lies in its chi-square band, widened by :data:`ROUNDING_SLACK` of the largest prediction."""
    slack = ROUNDING_SLACK * np.max(predicted_rms, axis=0, initial=0.0)
    return (sample_rms >= low_rms - slack) & (sample_rms <= high_rms + slack)


def simulate(model: Model, times=DEFAULT_TIMES, *, runs: int, seed: int,
             confidence: float = DEFAULT_CONFIDENCE, batch_size: int = DEFAULT_BATCH_RUNS,
             progress: ProgressCallback | None = None, initial_condition=None, plan=None) -> MonteCarloResult:
    """Monte Carlo validation of ``model``'s budget: sample RMS against prediction.

    Parameters
    ----------
    model : Model
        A validated model.
    times : array_like
        Output times, s, strictly increasing and >= 0.
    runs : int
        Number of realisations N (>= 2).
    seed : int
        Root seed, >= 0; same seed, same result (whatever ``batch_size``).
    confidence : float
        Family-wise confidence of the χ² bands, in (0, 1).
    batch_size : int
        Runs in memory at once (see :func:`sample_mean_squares`).
    progress : callable, optional
        ``progress(done, total)`` in run-steps; the library never prints.
    initial_condition : InitialCondition or tuple, optional
        As in :func:`errbudget.engine.budget.run_budget` (an :class:`~errbudget.engine.budget.InitialCondition`
        or ``(name, states, cov)``): a random initial state (e.g. the alignment
        covariance), simulated and checked as its own row, jointly with the
        sources it names as correlated (which leave their own rows).
    plan : errbudget.engine.execution.Plan, optional
        Where the seed blocks run (:func:`errbudget.engine.execution.plan`); the same bits anywhere.

    Returns
    -------
    MonteCarloResult

    Raises
    ------
    InputError
        For bad ``runs``, ``seed``, ``confidence`` or ``times``.
    NumericalError
        If a covariance cannot be factorised.

    Examples
    --------
    >>> from errbudget.model.modelfile import load_default
    >>> mc = simulate(load_default(), [3600.0], runs=200, seed=1)
    >>> mc.consistent
    True
    """
    t = check_times(times)
    check_count(runs, "runs", minimum=2)
    if not 0.0 < float(confidence) < 1.0:
        raise InputError(f"expected a confidence in (0, 1), found {confidence!r}", field="confidence")
    ic = InitialCondition.coerce(initial_condition) if initial_condition is not None else None
    if ic is not None and ic.row_name() in {s.name for s in model.sources}:
        raise InputError(f"initial condition {ic.row_name()!r} has the name of a source; expected a new name",
                         field="initial_condition")
    # the prediction is the budget (on a voyage: along the track), and the simulation runs the same plant
    budget = run_budget(model, t) if ic is None else run_budget(model, t, initial_condition=ic)
    # sources correlated with the initial state are simulated jointly with it, as run_budget propagates them
    joined = set(ic.correlated) if ic is not None else set()
    kinds = {s.name: s.kind for s in model.sources if s.name not in joined}
    systems = dict(row_systems(model, float(t[-1]), ic))
    if ic is not None:
        kinds[ic.row_name()] = "initial_condition"
    order = list(systems)
    random_names = [n for n in order if not systems[n].deterministic]
    if random_names:
        per_source, summed = sample_mean_squares([systems[n] for n in random_names], random_names, t, runs=runs,
                                                 seed=seed, batch_size=batch_size, progress=progress, plan=plan)
    else:
        per_source, summed = np.zeros((t.size, 0, len(budget.outputs))), np.zeros((t.size, len(budget.outputs)))
    predicted = {c.name: c.rms**2 for c in budget.contributions}
    random_var = sum((predicted[n] for n in random_names), np.zeros_like(budget.total_rms))
    det_ms = sum((predicted[n] for n in order if systems[n].deterministic), np.zeros_like(budget.total_rms))
    comparisons = int(sum(np.count_nonzero(predicted[n] > 0) for n in random_names)
                      + np.count_nonzero(random_var > 0))
    level = 1.0 - (1.0 - float(confidence)) / max(1, comparisons)

    def row(name, kind, sample_ms, pred_random, pred_fixed):
        low, high = chi2_band(pred_random, runs, level)
        low, high = low + pred_fixed, high + pred_fixed
        sample, pred, low, high = (np.sqrt(v) for v in (sample_ms, pred_random + pred_fixed, low, high))
        return MonteCarloRow(name=name, kind=kind, sample_rms=sample, predicted_rms=pred, band_low=low,
                             band_high=high, within=within_band(sample, low, high, pred))

    rows, index = [], {n: i for i, n in enumerate(random_names)}
    for n in order:
        if n in index:
            rows.append(row(n, kinds[n], per_source[:, index[n], :], predicted[n], 0.0))
        else:  # deterministic: the response is the sample, exactly
            rows.append(row(n, kinds[n], predicted[n], np.zeros_like(det_ms), predicted[n]))
    total = row("total", "rss", summed + det_ms, random_var, det_ms)
    return MonteCarloResult(model=model.name, mechanisation=model.mechanisation, times=t,
                            outputs=budget.outputs, radius=budget.radius, runs=int(runs), seed=int(seed),
                            confidence=float(confidence), comparisons=comparisons, rows=tuple(rows), total=total)

