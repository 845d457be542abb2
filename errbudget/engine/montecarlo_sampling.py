"""The seeded simulation behind the Monte Carlo check (:mod:`errbudget.engine.montecarlo`):
sums of squares of N runs of each random source, in this process or on Dask.

Reproducibility
---------------
Runs are grouped in fixed blocks of :data:`BLOCK_RUNS`; blocks are the pieces
that run in parallel (on Dask, :mod:`errbudget.engine.execution`). Block *b* of the source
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

On Dask (:mod:`errbudget.engine.execution`) a piece is a run of whole seed blocks; it returns
every block's sums of squares at every time, and the caller adds them block by block in block
order, as the serial simulation does, so the result is the same bits whatever the pieces, the
workers or the scheduler. Pieces are a function of the number of runs only
(:data:`TARGET_PIECES`), and their results are kept under about 64 MB each.
"""

from __future__ import annotations

import hashlib
import math
import pickle
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from ..errors import InputError
from ..stochastic.discretize import Discretizer
from ..stochastic.propagation import check_times
from ..stochastic.psd import psd_factor
from ..stochastic.sources import SourceSystem
from .execution import ordered_map
from .voyage import VoyageSystem

#: Runs per seed block (fixed: changing it changes the random streams).
BLOCK_RUNS = 1024
#: Default batch: runs held in memory at once (a whole number of blocks).
DEFAULT_BATCH_RUNS = 16 * BLOCK_RUNS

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
    """One random source prepared for simulation: its schedule of steps between the output times, Φ and L
    per segment and step length, L0, H.

    A :class:`~errbudget.stochastic.sources.SourceSystem` steps once from one output time to the next. A
    :class:`~errbudget.engine.voyage.VoyageSystem` (a voyage) steps through every segment in between with
    that segment's system and goes through the jump ``x⁺ = (I + J) x`` at each change of velocity
    (:meth:`~errbudget.engine.voyage.VoyageSystem.moves`: the voyage budget's cut of the times), so that
    the simulated paths are those of the piecewise plant the voyage budget propagates.
    """

    def __init__(self, system, name: str, times: np.ndarray):
        voyage = isinstance(system, VoyageSystem)
        systems = system.systems if voyage else (system,)
        self.jumps = system.jumps if voyage else (None,)
        first = systems[0]
        if np.any(first.x0 != 0):
            raise InputError(f"source {name!r}: a random source with a non-zero initial mean cannot be "
                             "validated by the zero-mean χ² test", field="sources")
        self.name = name
        self.n = first.f.shape[0]
        self.h = tuple(np.asarray(s.h, dtype=float) for s in systems)
        self.l0 = first.initial_factor(what=f"source {name!r}: initial covariance")
        self._systems = systems
        self._disc: dict[int, Discretizer] = {}
        self._steps: dict[tuple[int, float], tuple[np.ndarray, np.ndarray]] = {}
        self.schedule = _voyage_schedule(system, times) if voyage else _plain_schedule(times)

    def step(self, segment: int, dt: float) -> tuple[np.ndarray, np.ndarray]:
        hit = self._steps.get((segment, dt))
        if hit is None:
            disc = self._disc.get(segment)
            if disc is None:
                system = self._systems[segment]
                disc = self._disc[segment] = Discretizer(system.f, system.w)
            phi, qd = disc(dt)
            hit = self._steps[(segment, dt)] = (phi, noise_factor(
                qd, what=f"source {self.name!r}: process noise over {dt:g} s"))
        return hit


def _plain_schedule(times: np.ndarray) -> list:
    """Per output time, ``(moves, segment of the output)``: one step from the previous time (none for dt = 0)."""
    steps = np.diff(np.concatenate([[0.0], times]))
    return [(((0, float(dt)),) if dt > 0 else (), 0) for dt in steps]


#: A move of a voyage's schedule that is the jump at a segment's end, not a step.
JUMP = None


def _voyage_schedule(system, times: np.ndarray) -> list:
    """Per output time, ``(moves, segment of the output)``: the steps ``(segment, dt)`` and jumps
    ``(segment, JUMP)`` since the previous output time, as the voyage budget cuts them."""
    out, pending = [], []
    for k, idx, local, jump in system.moves(0.0, times):
        prev = 0.0
        for j, tau in enumerate(local.tolist()):
            if tau > prev:
                pending.append((k, tau - prev))
            prev = tau
            if j < idx.size:
                out.append((tuple(pending), k))
                pending = []
        if jump:
            pending.append((k, JUMP))
    return out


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
    plan : errbudget.engine.execution.Plan, optional
        Where the seed blocks run (default here); summed in block order: the same bits anywhere.

    Returns
    -------
    per_source : numpy.ndarray, shape (T, S, p)
        :math:`\\frac1N\\sum_i y_{s,i}(t)^2`, rad².
    summed : numpy.ndarray, shape (T, p)
        The same for the run-by-run sum of all sources' outputs.
    """
    t = check_times(times)
    check_count(runs, "runs")
    check_count(seed, "seed", minimum=0)
    check_count(batch_size, "batch_size")
    if len(systems) != len(names):
        raise InputError(f"expected one name per system, found {len(names)} names for {len(systems)} systems",
                         field="names")
    if not systems:
        raise InputError("expected at least one random source", field="systems")
    sims = [_Simulated(s, n, t) for s, n in zip(systems, names)]     # input errors here, before any worker
    if plan is not None and plan.parallel:
        acc = distributed_squares(systems, names, t, seed, runs, plan, progress)
    else:
        acc = _serial_squares(sims, names, t.size, seed, runs, batch_size, progress)
    return acc[:, :-1, :] / runs, acc[:, -1, :] / runs


def _serial_squares(sims, names, count_times, seed, runs, batch_size, progress):
    """Sums of squares (T, S + 1, p), block by block in block order, in this process (BLAS threads allowed:
    the (n, n) x (n, 1024) products split over outputs, not over sums, so the bits are a worker's)."""
    acc = np.zeros((count_times, len(sims) + 1, sims[0].h[0].shape[0]))
    total_work, done = runs * count_times, 0

    def add(k, squares):
        for b in range(squares.shape[0]):
            acc[k] += squares[b]

    for first, count, size in _batches(runs, batch_size):
        _simulate_batch(add, sims, [source_key(n) for n in names], count_times, seed, first, count, size,
                        progress=None if progress is None else
                        (lambda k, base=done, c=count * size: progress(base + k * c, total_work)))
        done += count * size * count_times
        if progress is not None:
            progress(done, total_work)
    return acc


def _simulate_batch(sink, sims, keys, count_times, seed, first, count, size, *, progress=None) -> None:
    """Simulate blocks first … first + count - 1; ``sink(k, squares)`` gets each of the ``count_times`` output
    times' block sums of squares (count, S + 1, p), the last of the S + 1 being the run-by-run sum of the
    sources."""
    p = sims[0].h[0].shape[0]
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
    report_every = max(1, count_times // 100)
    total = np.empty((count, p, size))
    for k in range(count_times):
        total.fill(0.0)
        for s, sim in enumerate(sims):
            x = states[s]
            moves, segment = sim.schedule[k]
            for at, dt in moves:
                if dt is JUMP:
                    x = x + sim.jumps[at] @ x         # x+ = (I + J) x at a change of velocity
                    continue
                phi, lq = sim.step(at, dt)
                x = phi @ x                           # x_{k+1} = Phi x_k ...
                if lq.shape[1]:
                    z = np.empty((count, lq.shape[1], size))
                    for b in range(count):
                        gens[s][b].standard_normal(out=z[b])
                    x += lq @ z                       # ... + L z_k,  L L' = Qd
            states[s] = x
            y = sim.h[segment] @ x                    # y = H x, (count, p, size)
            total += y
            squares[:, s, :] = np.sum(y * y, axis=-1)
        squares[:, -1, :] = np.sum(total * total, axis=-1)
        sink(k, squares)
        if progress is not None and (k + 1) % report_every == 0 and k + 1 < count_times:
            progress(k + 1)


def check_count(value, name: str, *, minimum: int = 1) -> None:
    """Raise :class:`InputError` naming ``name`` unless ``value`` is an integer (not a bool) >= ``minimum``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise InputError(f"expected an integer >= {minimum}, found {value!r}", field=name)


# ----------------------------------------------------------------------------- on Dask


#: About this many pieces of seed blocks per distributed Monte Carlo run (a function of the runs only).
TARGET_PIECES = 64


def distributed_squares(systems, names, times, seed, runs, plan, progress):
    """As :func:`_serial_squares`, with pieces of whole seed blocks on Dask; the same sums, bit for bit."""
    steps = np.asarray(times, dtype=float)
    full = runs // BLOCK_RUNS
    p = np.asarray((systems[0].first if isinstance(systems[0], VoyageSystem) else systems[0]).h).shape[0]
    # a piece returns (T, blocks, S + 1, p) block sums: keep that under about 64 MB
    cap = max(1, int(8e6 // max(1, steps.size * (len(systems) + 1) * p)))
    per = max(1, min(cap, math.ceil(full / TARGET_PIECES))) if full else 1
    pieces = _batches(runs, per * BLOCK_RUNS)          # whole seed blocks, `per` a piece; the partial one alone
    token = hashlib.sha256(pickle.dumps((tuple(systems), tuple(names)))).hexdigest()
    job = _MonteCarloJob(tuple(systems), tuple(names), steps, int(seed), token)
    acc = np.zeros((steps.size, len(systems) + 1, p))
    total_work, done = runs * steps.size, 0
    for (first, count, size), squares in zip(pieces, ordered_map(_piece_squares, job, pieces, plan=plan)):
        for k in range(steps.size):
            for b in range(count):                    # block by block, in block order
                acc[k] += squares[k, b]
        done += count * size * steps.size
        if progress is not None:
            progress(done, total_work)
    return acc


@dataclass(frozen=True)
class _MonteCarloJob:
    """What every piece of a distributed Monte Carlo run shares (sent to each worker once)."""

    systems: tuple
    names: tuple
    times: np.ndarray
    seed: int
    token: str


_PREPARED: dict = {}


def _piece_squares(job: _MonteCarloJob, piece) -> np.ndarray:
    """Block sums of squares (T, blocks, S + 1, p) of one piece ``(first block, blocks, runs per block)``."""
    sims = _PREPARED.get(job.token)
    if sims is None:
        _PREPARED.clear()
        sims = _PREPARED[job.token] = [_Simulated(s, n, job.times) for s, n in zip(job.systems, job.names)]
    first, count, size = piece
    out = np.empty((job.times.size, count, len(sims) + 1, sims[0].h[0].shape[0]))

    def keep(k, squares):
        out[k] = squares

    _simulate_batch(keep, sims, [source_key(n) for n in job.names], job.times.size, job.seed, first, count, size)
    return out
