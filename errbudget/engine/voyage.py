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

The rows kept
-------------
One command propagates the same row along the same voyage more than once (an
allocation asks for the budget of the model as it is once per requirement, and its
checks give many a source the magnitude an earlier check gave it). So
:func:`propagate_system_voyage` keeps its results, keyed on the bytes of everything
the propagation reads (every segment's ``F``, noise intensity and scale, ``H``,
growth allowance, the row's initial mean and covariance factor, the jumps, the
segment ends and the output times): an equal key is an equal computation, and a hit
returns its numbers bit for bit (the arrays read-only). The memo is least recently
used and bounded in bytes (:data:`ROWS`, an :class:`errbudget.memo.Memo` of at most
:data:`ROW_CACHE_BYTES`, keys and results counted).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..memo import Memo
from ..plant.voyage import VoyagePiece
from ..stochastic.propagation import propagate_responses
from ..stochastic.sources import SourceSystem, augment, reachable_states, source_columns

_EPS = float(np.finfo(float).eps)

#: Most bytes (keys and results) the memo of voyage rows holds (:func:`propagate_system_voyage`).
ROW_CACHE_BYTES = 64 * 2**20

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


@dataclass(frozen=True)
class VoyageSystem:
    """One budget row's system on every segment of a voyage, in one state layout, and the jumps between.

    What the voyage budget propagates (:func:`propagate_system_voyage`), the Monte Carlo samples
    (:mod:`errbudget.engine.montecarlo_sampling`) and a window's maximum refines between grid points
    (:mod:`errbudget.engine.peaks`): segment ``k`` holds from ``ends[k - 1]`` (0 for the first) to
    ``ends[k]``, with ``systems[k]``; at ``ends[k]`` the state goes through ``x⁺ = (I + J_k) x``
    (``jumps[k]``, None: no change of velocity there). The last segment runs on past its end.

    Attributes
    ----------
    ends : tuple of float
        s.
    systems : tuple of SourceSystem
    jumps : tuple of (numpy.ndarray or None)
        ``J_k`` of the system's state, shape (n, n).
    """

    ends: tuple[float, ...]
    systems: tuple[SourceSystem, ...]
    jumps: tuple[np.ndarray | None, ...]

    @property
    def first(self) -> SourceSystem:
        """The system of the first segment (its ``x0``, ``p0``, ``h``, ``deterministic`` are the row's)."""
        return self.systems[0]

    @property
    def deterministic(self) -> bool:
        """True when the row is a known signal (mean only), as its systems."""
        return self.first.deterministic

    def segment_at(self, t: float) -> int:
        """The segment a state at ``t`` s (after the jumps at ``t``) moves on: the first ending after ``t``."""
        for k, end in enumerate(self.ends[:-1]):
            if end > t + 4.0 * _EPS * max(end, 1.0):
                return k
        return len(self.ends) - 1

    def moves(self, t_from: float, times: np.ndarray) -> list[tuple[int, np.ndarray, np.ndarray, bool]]:
        """How the state goes from ``t_from`` to ``times`` (>= ``t_from``, increasing): per segment crossed,
        ``(k, indices into times, times from the start on it, whether its jump follows)``.

        The times on a segment end with its end when the state is carried beyond it; a time at a segment's
        end (to 4 eps) is that segment's (the outputs before its jump: the jump moves no output) and the
        state left there is after the jump, so that a propagation from it starts on the next segment.
        """
        out = []
        k, start, i, n = self.segment_at(t_from), float(t_from), 0, times.size
        while True:
            last = k == len(self.ends) - 1
            end = self.ends[k]
            tol = 4.0 * _EPS * max(end, 1.0)
            j = n if last else int(np.searchsorted(times, end + tol, side="right"))
            idx = np.arange(i, j)
            local = np.maximum(times[idx] - start, 0.0)
            more = j < n
            at_end = not last and idx.size > 0 and end - times[j - 1] <= tol
            if more and not at_end:
                local = np.append(local, end - start)
            out.append((k, idx, local, (more or at_end) and self.jumps[k] is not None))
            if not more:
                return out
            i, start, k = j, end, k + 1

    def propagate_from(self, x, s, t_from: float, times, *, what: str, passed: list | None = None):
        """Mean, covariance of the outputs at ``times`` from the state (``x``, factor ``s``) at ``t_from``
        (after its jumps), and the state at the last time (after the jumps there): ``(mean (T, p), cov
        (T, p, p), x, s)``. Each segment with :meth:`SourceSystem.propagate_from` (the package's one
        propagation, its stability check), the jumps as ``x⁺ = (I + J) x``, ``S⁺ = (I + J) S``.

        ``passed``: a list to which ``(end, x, s)`` is appended for every segment the state crossed in one
        step, no output time on it, to its end (the state after that end's jump): from there a propagation
        to a later time does exactly what this one did (:class:`errbudget.engine.peaks.VoyageRow`)."""
        times = np.asarray(times, dtype=float)
        p = self.first.h.shape[0]
        means = np.empty((times.size, p))
        covs = np.empty((times.size, p, p))
        moves = self.moves(t_from, times)
        for m, (k, idx, local, jump) in enumerate(moves):
            if local.size:
                prop = self.systems[k].propagate_from(x, s, local, what=what)
                means[idx] = prop.mean[:idx.size]
                covs[idx] = prop.cov[:idx.size]
                x, s = prop.final_mean, prop.final_factor
            if jump:
                step = np.eye(x.size) + self.jumps[k]
                x, s = step @ x, step @ s                                  # mean (I+J) x, P -> (I+J) P (I+J)'
            if passed is not None and m + 1 < len(moves) and not idx.size:
                passed.append((self.ends[k], x, s))
        return means, covs, x, s


def voyage_system(pieces: tuple[VoyagePiece, ...], build, columns: list[int], *, input_jump=None) -> VoyageSystem:
    """One row's :class:`VoyageSystem`: ``build(plant, keep)`` on every segment's plant.

    Parameters
    ----------
    pieces : tuple of VoyagePiece
    build : callable
        ``build(plant, keep) -> SourceSystem``: the row's system on a segment's plant, keeping the plant
        states ``keep`` first (e.g. ``lambda p, k: augment(p, source, keep=k)``); the rest (shaping,
        input states) are left alone by the jumps, but for ``input_jump``.
    columns : list of int
        Plant input columns the row drives (what :func:`voyage_keep` starts from); empty: keep every
        plant state (a random initial state).
    input_jump : tuple (int, numpy.ndarray), optional
        ``(index of the input state in the system, x0 over the plant states)`` of a channel realised as
        ``x = x~ + x0 u`` (the initial tilt, :func:`lift_jump`).
    """
    keep = voyage_keep(pieces, columns) if columns else np.arange(pieces[0].plant.a.shape[0])
    systems, jumps = [], []
    for piece in pieces:
        system = build(piece.plant, keep)
        systems.append(system)
        if piece.jump is None:
            jumps.append(None)
            continue
        pairs = () if input_jump is None else ((input_jump[0], piece.jump @ input_jump[1]),)
        jumps.append(lift_jump(piece.jump, keep, system.f.shape[0], pairs))
    return VoyageSystem(ends=tuple(p.segment.end for p in pieces), systems=tuple(systems), jumps=tuple(jumps))


def source_voyage_system(pieces: tuple[VoyagePiece, ...], source, tilt_x0: np.ndarray | None) -> VoyageSystem:
    """:func:`voyage_system` of one model source (:func:`~errbudget.stochastic.sources.augment` on each
    segment), the jump of an initial-tilt channel's input state included (``tilt_x0``:
    :func:`errbudget.plant.voyage.voyage_tilt_states`)."""
    plant0 = pieces[0].plant
    columns = source_columns(plant0, source)
    keep = voyage_keep(pieces, columns)
    input_jump = None
    channel = source.channel
    if channel.startswith("initial_tilt_") and tilt_x0 is not None and source.kind != "white":
        axis = "xyz".index(channel[-1])
        x0 = np.zeros(plant0.a.shape[0])
        x0[:tilt_x0.shape[0]] = tilt_x0[:, axis]
        input_jump = (keep.size, x0)                    # augment: the kept states, then the input u
    return voyage_system(pieces, lambda p, k: augment(p, source, keep=k), columns, input_jump=input_jump)


def propagate_system_voyage(pieces: tuple[VoyagePiece, ...], build, columns: list[int], times: np.ndarray, *,
                            what: str) -> VoyagePropagation:
    """Mean and covariance of one source's system along the voyage (:func:`voyage_system` from t = 0).

    Parameters
    ----------
    pieces : tuple of VoyagePiece
    build : callable
        As :func:`voyage_system`.
    columns : list of int
        As :func:`voyage_system`.
    times : numpy.ndarray
        Output times, s.
    what : str
        Label for error messages.

    Returns
    -------
    VoyagePropagation
    """
    system = voyage_system(pieces, build, columns)
    first = system.first
    s0 = first.initial_factor(what=f"{what}: initial covariance")
    times = np.asarray(times, dtype=float)
    key = row_key(system, first.x0, s0, times)
    hit = ROWS.get(key)
    if hit is not None:
        return VoyagePropagation(times=times, mean=hit[0], cov=hit[1])
    means, covs, _, _ = system.propagate_from(first.x0, s0, 0.0, times, what=what)
    for array in (means, covs):
        array.setflags(write=False)
    ROWS.put(key, (means, covs), nbytes=len(key) + means.nbytes + covs.nbytes)
    return VoyagePropagation(times=times, mean=means, cov=covs)


#: The memo of voyage rows (:func:`propagate_system_voyage`, module docstring).
ROWS = Memo(max_bytes=ROW_CACHE_BYTES)


def row_key(system: VoyageSystem, x0, s0, times) -> bytes:
    """The bytes of everything :meth:`VoyageSystem.propagate_from` reads from ``(x0, s0)`` at t = 0 to ``times``
    (module docstring), each array after its number of dimensions and its shape (so that the bytes say where
    each array ends): equal keys are equal computations."""
    parts: list[bytes] = []

    def add(array) -> None:
        a = np.ascontiguousarray(array, dtype=float)
        parts.append(np.asarray([a.ndim, *a.shape], dtype=np.int64).tobytes())
        parts.append(a.tobytes())

    for item in (x0, s0, times, np.asarray(system.ends)):
        add(item)
    for sys, jump in zip(system.systems, system.jumps):
        w, scale = (sys.w, 1.0) if sys.w_unit is None else (sys.w_unit, sys.noise_scale)
        for item in (sys.f, w, sys.h, [scale, sys.growth_allowance]):
            add(item)
        add(np.zeros(0) if jump is None else jump)
        parts.append(b"J" if jump is not None else b"-")
    return b"".join(parts)
