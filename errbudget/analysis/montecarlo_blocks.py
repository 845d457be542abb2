"""Monte Carlo seed blocks as pieces of work on Dask (:mod:`errbudget.analysis.execution`).

A piece is a run of whole seed blocks (:data:`errbudget.analysis.montecarlo.BLOCK_RUNS`
runs each); it returns every block's sums of squares at every time, and the
caller adds them block by block in block order, as the serial simulation does,
so the result is the same bits whatever the pieces, the workers or the
scheduler. Pieces are a function of the number of runs only
(:data:`TARGET_PIECES`), and their results are kept under about 64 MB each.
"""

from __future__ import annotations

import hashlib
import math
import pickle
from dataclasses import dataclass

import numpy as np

from .execution import ordered_map
from .montecarlo import BLOCK_RUNS, _simulate_batch, _Simulated, source_key


#: About this many pieces of seed blocks per distributed Monte Carlo run (a function of the runs only).
TARGET_PIECES = 64


def distributed_squares(systems, names, steps, seed, runs, plan, progress):
    """As :func:`errbudget.analysis.montecarlo._serial_squares`, with pieces of whole seed blocks on Dask; the same sums, bit for bit."""
    full, rest = divmod(runs, BLOCK_RUNS)
    p = np.asarray(systems[0].h).shape[0]
    # a piece returns (T, blocks, S + 1, p) block sums: keep that under about 64 MB
    cap = max(1, int(8e6 // max(1, steps.size * (len(systems) + 1) * p)))
    per = max(1, min(cap, math.ceil(full / TARGET_PIECES))) if full else 1
    pieces = [(b, min(per, full - b), BLOCK_RUNS) for b in range(0, full, per)]
    if rest:
        pieces.append((full, 1, rest))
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
    steps: np.ndarray
    seed: int
    token: str


_PREPARED: dict = {}


def _piece_squares(job: _MonteCarloJob, piece) -> np.ndarray:
    """Block sums of squares (T, blocks, S + 1, p) of one piece ``(first block, blocks, runs per block)``."""
    sims = _PREPARED.get(job.token)
    if sims is None:
        _PREPARED.clear()
        sims = _PREPARED[job.token] = [_Simulated(s, n) for s, n in zip(job.systems, job.names)]
    first, count, size = piece
    out = np.empty((job.steps.size, count, len(sims) + 1, sims[0].h.shape[0]))

    def keep(k, squares):
        out[k] = squares

    _simulate_batch(keep, sims, [source_key(n) for n in job.names], job.steps, job.seed, first, count, size)
    return out
