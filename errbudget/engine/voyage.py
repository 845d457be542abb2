"""Propagation along a voyage: a sequence of time-invariant segments joined by linear jumps.

The voyage's segments (:func:`errbudget.plant.voyage.voyage_pieces`) each have a
plant with frozen coefficients. A source's system is built on every segment's
plant with one state layout (the union, over the segments, of the states its
channel reaches, :func:`voyage_keep`), and propagated segment by segment with the
package's one propagation (:func:`errbudget.stochastic.propagation.propagate`,
exact discretisation, square-root covariance; noise-free sources as response
columns with :func:`errbudget.stochastic.propagation.propagate_responses`). At a
segment end the state (mean and every response or factor column) goes through
the jump ``x⁺ = (I + J) x`` of a change of velocity, so a covariance goes as
``(I + J) P (I + J)ᵀ``:

.. math::  Z^{+} = (I + J_{aug}) Z, \\qquad Z = [\\bar x, S], \\quad P = S S^T .

The outputs at a segment's end are taken before its jump (the jump moves only
velocity-error states, not the outputs).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from errbudget.plant.voyage import VoyagePiece, legs_of
from errbudget.stochastic.propagation import propagate_responses
from errbudget.stochastic.sources import SourceSystem, reachable_states

_EPS = float(np.finfo(float).eps)

#: Grid step of a window's maximum on a voyage, s: its plant changes along the track, so there is no one
#: time-invariant system to refine on between grid points; the maximum is that of this grid.
VOYAGE_PEAK_STEP = 1.0


def search_step(model, step: float) -> float:
    """The peak-search grid step for ``model``: ``step``, or :data:`VOYAGE_PEAK_STEP` on a voyage (finer)."""
    return min(step, VOYAGE_PEAK_STEP) if legs_of(model) is not None else step


@dataclass(frozen=True)
class VoyagePropagation:
    """Output statistics along a voyage.

    Attributes
    ----------
    times : numpy.ndarray, shape (T,)
        s.
    mean : numpy.ndarray, shape (T, p)
        Output mean, rad.
    cov : numpy.ndarray, shape (T, p, p)
        Output covariance, rad².
    """

    times: np.ndarray
    mean: np.ndarray
    cov: np.ndarray

    @property
    def rms(self) -> np.ndarray:
        """sqrt(mean² + variance), shape (T, p), rad."""
        return np.sqrt(self.mean**2 + np.clip(np.einsum("tii->ti", self.cov), 0.0, None))


def _local_times(times: np.ndarray, start: float, end: float, first: bool, last: bool):
    """The output times of one segment (``start < t <= end``; the first from t = 0, the last to any t),
    relative to its start, with the end appended when it is not one (the state at the jump is needed):
    (indices into ``times``, local times)."""
    tol = 4.0 * _EPS * max(end, 1.0)
    inside = np.ones(times.size, dtype=bool)
    if not first:
        inside &= times > start + tol
    if not last:
        inside &= times <= end + tol
    idx = np.flatnonzero(inside)
    local = np.maximum(times[idx] - start, 0.0)
    if not last and (not idx.size or end - times[idx[-1]] > tol):
        local = np.append(local, end - start)
    return idx, local


def voyage_keep(pieces: tuple[VoyagePiece, ...], columns) -> np.ndarray:
    """Plant states reachable from input ``columns`` on any segment or through any jump (increasing indices)."""
    adjacency = sum(np.abs(p.plant.a) + (np.abs(p.jump) if p.jump is not None else 0.0) for p in pieces)
    drive = sum(np.abs(p.plant.b[:, columns]).sum(axis=1) for p in pieces)
    return reachable_states(adjacency, drive)


def lift_jump(jump: np.ndarray, keep: np.ndarray, size: int, input_jumps=()) -> np.ndarray:
    """``J`` of the plant states, as the increment of a system's state: kept states first, then inputs.

    ``input_jumps``: pairs (index of an input state in the system, column of ``jump @ x0`` over the
    plant states) for a channel realised as ``x = x~ + x0 u`` (the initial tilt: ``x~⁺ = x~ + J x~ + J x0 u``).
    """
    out = np.zeros((size, size))
    k = keep.size
    out[:k, :k] = jump[np.ix_(keep, keep)]
    for where, column in input_jumps:
        out[:k, where] = column[keep]
    return out


def propagate_responses_voyage(pieces: tuple[VoyagePiece, ...], columns: list[int], values, times: np.ndarray,
                               *, tilt_x0: np.ndarray | None = None, what: str = "noise-free sources"
                               ) -> np.ndarray:
    """Signed output responses of constant inputs ``u_j = values[j]`` on plant input ``columns[j]``, (T, p, m).

    Each source is one column of ``z = [x~; u]``, propagated segment by segment through
    ``ż = [[A_k, B_k], [0, 0]] z`` and the jumps (the noise-free half of the budget, like
    :func:`errbudget.engine.budget.response_rows`). ``tilt_x0`` (n, 3): the initial-tilt states
    (:func:`errbudget.plant.voyage.voyage_tilt_states`) for the jump of a tilt channel.
    """
    plant0 = pieces[0].plant
    channels = sorted(set(columns))
    keep = voyage_keep(pieces, channels)
    n, m = keep.size, len(channels)
    tilt = {plant0.channel(f"initial_tilt_{a}"): i for i, a in enumerate("xyz") if f"initial_tilt_{a}" in plant0.inputs}
    z = np.zeros((n + m, len(columns)))
    for k, (col, value) in enumerate(zip(columns, values)):
        z[n + channels.index(col), k] = value                   # c e_u
    out = np.empty((times.size, plant0.c.shape[0], len(columns)))
    for i, piece in enumerate(pieces):
        seg, plant = piece.segment, piece.plant
        f = np.zeros((n + m, n + m))
        f[:n, :n] = plant.a[np.ix_(keep, keep)]
        f[:n, n:] = plant.b[np.ix_(keep, channels)]            # u_j drives its channel, u_j' = 0
        h = np.hstack([plant.c[:, keep], plant.d[:, channels]])
        last = i == len(pieces) - 1
        idx, local = _local_times(times, seg.start, seg.end, i == 0, last)
        if not local.size:
            continue
        y = propagate_responses(f, np.vstack([h, np.eye(n + m)]), z, local, what=what)   # (T, p + N, m)
        p = h.shape[0]
        out[idx] = y[:idx.size, :p]
        z = y[-1, p:]
        if piece.jump is not None and not last:
            pairs = [(n + j, piece.jump @ tilt_x0[:, tilt[c]]) for j, c in enumerate(channels)
                     if c in tilt and tilt_x0 is not None]
            z = z + lift_jump(piece.jump, keep, n + m, pairs) @ z    # x+ = (I + J) x
    return out


def propagate_system_voyage(pieces: tuple[VoyagePiece, ...], build, columns: list[int], times: np.ndarray, *,
                            what: str) -> VoyagePropagation:
    """Mean and covariance of one source's system along the voyage.

    Parameters
    ----------
    pieces : tuple of VoyagePiece
    build : callable
        ``build(plant, keep) -> SourceSystem``: the source's system on a segment's plant, keeping the
        plant states ``keep`` (e.g. ``lambda p, k: augment(p, source, keep=k)``). Its states must be the
        kept plant states first; the rest (shaping, input states) are left alone by the jumps.
    columns : list of int
        Plant input columns the source drives (what :func:`voyage_keep` starts from); empty: keep
        every plant state (a random initial state).
    times : numpy.ndarray
        Output times, s.
    what : str
        Label for error messages.

    Returns
    -------
    VoyagePropagation
    """
    keep = voyage_keep(pieces, columns) if columns else np.arange(pieces[0].plant.a.shape[0])
    p = pieces[0].plant.c.shape[0]
    means = np.empty((times.size, p))
    covs = np.empty((times.size, p, p))
    x = s = None
    for i, piece in enumerate(pieces):
        seg = piece.segment
        system: SourceSystem = build(piece.plant, keep)
        if x is None:
            x, s = system.x0, system.initial_factor(what=f"{what}: initial covariance")
        last = i == len(pieces) - 1
        idx, local = _local_times(times, seg.start, seg.end, i == 0, last)
        if not local.size:
            continue
        # SourceSystem.propagate_from: the unit noise scaled (a row exactly proportional to its magnitude, on a
        # voyage as on a frozen track), and the propagation's own stability check
        prop = system.propagate_from(x, s, local, what=what)
        means[idx] = prop.mean[:idx.size]
        covs[idx] = prop.cov[:idx.size]
        x, s = prop.final_mean, prop.final_factor
        if piece.jump is not None and not last:
            step = np.eye(x.size) + lift_jump(piece.jump, keep, x.size)
            x, s = step @ x, step @ s                                  # mean (I+J) x, P -> (I+J) P (I+J)'
    return VoyagePropagation(times=times, mean=means, cov=covs)
