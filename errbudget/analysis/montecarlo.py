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
:math:`\\sigma^2` of :func:`errbudget.analysis.budget.run_budget`. A random source's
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

Reproducibility
---------------
Runs are grouped in fixed blocks of :data:`BLOCK_RUNS`; blocks are the pieces
that run in parallel (on Dask, :mod:`errbudget.analysis.execution`). Block *b* of the source
called *name* draws from ``SeedSequence(seed, spawn_key=(key(name), b))`` (the
node (key, b) of the tree that ``SeedSequence(seed).spawn`` grows, with
``key`` = :func:`source_key`), the sums of squares are
formed per block and added in block order, and blocks are computed as stacked
arrays of one shape. So the result is bit-for-bit the same whatever the batch
size (memory), whatever order the sources are listed in, and wherever the blocks
ran (this process, a local cluster, a remote one; any number of workers).

Memory is bounded by the batch: about ``8 * batch_size * (3 Σn + 2 Σr)``
bytes for the states and noise, plus ``(T, sources, p)`` accumulators; no
per-run history is kept.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from .budget import DEFAULT_TIMES, InitialCondition, initial_condition_system, run_budget
from ..stochastic.propagation import check_times, psd_factor
from ..stochastic.discretize import Discretizer
from ..errors import InputError
from ..plant.mechanisation import build_plant
from ..model.parameters import Model
from ..stochastic.sources import SourceSystem, augment

#: Runs per seed block (fixed: changing it changes the random streams).
BLOCK_RUNS = 1024
#: Default batch: runs held in memory at once (a whole number of blocks).
DEFAULT_BATCH_RUNS = 16 * BLOCK_RUNS
#: Default family-wise confidence of the χ² band.
DEFAULT_CONFIDENCE = 0.99

ProgressCallback = Callable[[int, int], None]


# ----------------------------------------------------------------------------- factors


def noise_factor(cov, *, what: str = "covariance") -> np.ndarray:
    """A square root L (n, r) of a symmetric PSD matrix, L Lᵀ = cov, r = numerical rank.

    The package's one "PSD up to rounding" factorisation,
    :func:`errbudget.stochastic.propagation.psd_factor`: scaled to unit diagonal for
    accuracy (the states of one error model differ by twenty orders of
    magnitude), eigen-factorised, eigenvalues below ``n·eps`` of the largest
    dropped, and definiteness judged on the matrix's own scale (a negative part
    of norm up to τ = 1024·n·eps·‖cov‖₂ is rounding and dropped).

    Parameters
    ----------
    cov : array_like, shape (n, n)
        Symmetric positive semi-definite.
    what : str
        Label for error messages.

    Returns
    -------
    numpy.ndarray, shape (n, r)
        ``r`` is 0 for a zero matrix.

    Raises
    ------
    NumericalError
        If ``cov`` is not finite, not symmetric or not PSD within rounding.

    Examples
    --------
    >>> l = noise_factor([[4.0, 2.0], [2.0, 1.0]])   # rank one
    >>> l.shape, bool(np.allclose(l @ l.T, [[4, 2], [2, 1]]))
    ((2, 1), True)
    """
    return psd_factor(cov, what=what)


def source_key(name: str) -> int:
    """The stable integer that keys a source's random streams: 64 bits of SHA-256 of its name."""
    return int.from_bytes(hashlib.sha256(name.encode("utf-8")).digest()[:8], "little")


def block_generator(seed: int, key: int, block: int) -> np.random.Generator:
    """The generator of one source (``key``) and one block of runs."""
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(key, block))))


# ----------------------------------------------------------------------------- simulation


class _Simulated:
    """One random source prepared for simulation: Φ and L per step length, L0, H."""

    def __init__(self, system: SourceSystem, name: str):
        if np.any(system.x0 != 0):
            raise InputError(f"source {name!r}: a random source with a non-zero initial mean cannot be "
                             "validated by the zero-mean χ² test", field="sources")
        self.name = name
        self.n = system.f.shape[0]
        self.h = np.asarray(system.h, dtype=float)
        self.l0 = system.initial_factor(what=f"source {name!r}: initial covariance")
        self._disc = Discretizer(system.f, system.w)
        self._steps: dict[float, tuple[np.ndarray, np.ndarray]] = {}

    def step(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        hit = self._steps.get(dt)
        if hit is None:
            phi, qd = self._disc(dt)
            hit = self._steps[dt] = (phi, noise_factor(qd, what=f"source {self.name!r}: process noise over {dt:g} s"))
        return hit


def _batches(runs: int, batch_runs: int) -> list[tuple[int, int, int]]:
    """(first block, number of blocks, runs per block): full blocks in chunks, the partial block alone."""
    full, rest = divmod(runs, BLOCK_RUNS)
    per = max(1, batch_runs // BLOCK_RUNS)
    out = [(b, min(per, full - b), BLOCK_RUNS) for b in range(0, full, per)]
    if rest:
        out.append((full, 1, rest))
    return out


def sample_mean_squares(systems: Sequence[SourceSystem], names: Sequence[str], times, *, runs: int, seed: int,
                        batch_size: int = DEFAULT_BATCH_RUNS, progress: ProgressCallback | None = None,
                        plan=None) -> tuple[np.ndarray, np.ndarray]:
    """Simulate random sources and return the sample mean squares of their outputs.

    Parameters
    ----------
    systems : sequence of SourceSystem
        Random (zero-mean) sources, all with the same outputs.
    names : sequence of str
        Their names; each keys its random streams (:func:`source_key`).
    times : array_like, shape (T,)
        Output times, s.
    runs : int
        Number of realisations N.
    seed : int
        Root seed (>= 0).
    batch_size : int
        Runs simulated at once (rounded down to whole blocks, at least one);
        only memory and speed depend on it, not the result.
    progress : callable, optional
        Called as ``progress(done, total)`` in run-steps (runs × times).
    plan : errbudget.analysis.execution.Plan, optional
        Where the seed blocks run (default here); summed in block order: the same bits anywhere.

    Returns
    -------
    per_source : numpy.ndarray, shape (T, S, p)
        :math:`\\frac1N\\sum_i y_{s,i}(t)^2`, rad².
    summed : numpy.ndarray, shape (T, p)
        The same for the run-by-run sum of all sources' outputs.
    """
    t = check_times(times)
    _check_count(runs, "runs")
    _check_count(seed, "seed", minimum=0)
    _check_count(batch_size, "batch_size")
    if len(systems) != len(names):
        raise InputError(f"expected one name per system, found {len(names)} names for {len(systems)} systems",
                         field="names")
    if not systems:
        raise InputError("expected at least one random source", field="systems")
    steps = np.diff(np.concatenate([[0.0], t]))
    sims = [_Simulated(s, n) for s, n in zip(systems, names)]     # input errors here, before any worker
    if plan is not None and plan.parallel:
        from .montecarlo_blocks import distributed_squares

        acc = distributed_squares(systems, names, steps, seed, runs, plan, progress)
    else:
        acc = _serial_squares(sims, names, steps, seed, runs, batch_size, progress)
    return acc[:, :-1, :] / runs, acc[:, -1, :] / runs


def _serial_squares(sims, names, steps, seed, runs, batch_size, progress):
    """Sums of squares (T, S + 1, p), block by block in block order, in this process (BLAS threads allowed:
    the (n, n) x (n, 1024) products split over outputs, not over sums, so the bits are a worker's)."""
    acc = np.zeros((steps.size, len(sims) + 1, sims[0].h.shape[0]))
    total_work, done = runs * steps.size, 0

    def add(k, squares):
        for b in range(squares.shape[0]):
            acc[k] += squares[b]

    for first, count, size in _batches(runs, batch_size):
        _simulate_batch(add, sims, [source_key(n) for n in names], steps, seed, first, count, size,
                        progress=None if progress is None else
                        (lambda k, base=done, c=count * size: progress(base + k * c, total_work)))
        done += count * size * steps.size
        if progress is not None:
            progress(done, total_work)
    return acc


def _simulate_batch(sink, sims, keys, steps, seed, first, count, size, *, progress=None) -> None:
    """Simulate blocks first … first + count - 1; ``sink(k, squares)`` gets each time's block sums of squares
    (count, S + 1, p), the last of the S + 1 being the run-by-run sum of the sources."""
    p = sims[0].h.shape[0]
    squares = np.empty((count, len(sims) + 1, p))
    states, gens = [], []
    for sim, key in zip(sims, keys):
        g = [block_generator(seed, key, first + b) for b in range(count)]
        x = np.zeros((count, sim.n, size))
        if sim.l0.shape[1]:
            z = np.empty((count, sim.l0.shape[1], size))
            for b in range(count):
                g[b].standard_normal(out=z[b])
            x += sim.l0 @ z                           # x0 = L0 z0
        states.append(x)
        gens.append(g)
    report_every = max(1, steps.size // 100)
    total = np.empty((count, p, size))
    for k, dt in enumerate(steps):
        total.fill(0.0)
        for s, sim in enumerate(sims):
            x = states[s]
            if dt > 0:
                phi, lq = sim.step(float(dt))
                x = phi @ x                           # x_{k+1} = Phi x_k ...
                if lq.shape[1]:
                    z = np.empty((count, lq.shape[1], size))
                    for b in range(count):
                        gens[s][b].standard_normal(out=z[b])
                    x += lq @ z                       # ... + L z_k,  L L' = Qd
                states[s] = x
            y = sim.h @ x                             # y = H x, (count, p, size)
            total += y
            squares[:, s, :] = np.sum(y * y, axis=-1)
        squares[:, -1, :] = np.sum(total * total, axis=-1)
        sink(k, squares)
        if progress is not None and (k + 1) % report_every == 0 and k + 1 < steps.size:
            progress(k + 1)


def _check_count(value, name: str, *, minimum: int = 1) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise InputError(f"expected an integer >= {minimum}, found {value!r}", field=name)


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


def _within(sample_rms, low_rms, high_rms, predicted_rms) -> np.ndarray:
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
        As in :func:`errbudget.analysis.budget.run_budget` (an :class:`~errbudget.analysis.budget.InitialCondition`
        or ``(name, states, cov)``): a random initial state (e.g. the alignment
        covariance), simulated and checked as its own row, jointly with the
        sources it names as correlated (which leave their own rows).
    plan : errbudget.analysis.execution.Plan, optional
        Where the seed blocks run (:func:`errbudget.analysis.execution.plan`); the same bits anywhere.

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
    _check_count(runs, "runs", minimum=2)
    if not 0.0 < float(confidence) < 1.0:
        raise InputError(f"expected a confidence in (0, 1), found {confidence!r}", field="confidence")
    ic = InitialCondition.coerce(initial_condition) if initial_condition is not None else None
    budget = run_budget(model, t) if ic is None else run_budget(model, t, initial_condition=ic)
    plant = build_plant(model)
    # sources correlated with the initial state are simulated jointly with it, as run_budget propagates them
    joined = set(ic.correlated) if ic is not None else set()
    systems = {s.name: augment(plant, s) for s in model.sources if s.name not in joined}
    kinds = {s.name: s.kind for s in model.sources if s.name not in joined}
    if ic is not None:
        name = ic.row_name()
        if name in systems:
            raise InputError(f"initial condition {name!r} has the name of a source; expected a new name",
                             field="initial_condition")
        systems[name] = initial_condition_system(plant, ic.states, ic.cov,
                                                 sources=[model.source(n) for n in ic.correlated],
                                                 scales=ic.scales)
        kinds[name] = "initial_condition"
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
                             band_high=high, within=_within(sample, low, high, pred))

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
