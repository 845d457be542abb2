"""The time line of a filter run: output times, fix times, and a record before and after each fix.

The filter's error jumps down at every fix and grows between them (the
sawtooth); so besides the requested output times, every fix time up to the
last output time is reported twice: just before the update (``"before"``) and
just after it (``"after"``). A requested time that is a fix time gives these
two records only.

On a voyage the run also stops at each boundary between stages
(:mod:`errbudget.filtering.stages`: a change of the plant, and the jump of a change of
velocity), which gives no record of its own: an event knows its stage (the one of the
interval that ends at it) and whether a boundary follows it (after its records and updates).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from ..stochastic.propagation import check_times

#: Phase of a record: a plain output time, or just before / after the fixes at that time.
PHASES = ("", "before", "after")


@dataclass(frozen=True)
class Event:
    """One instant the propagation stops at.

    Attributes
    ----------
    time : float
        s.
    fixes : tuple of int
        Indices of the fixes taken at this time (in the order given).
    output : bool
        Whether it is a requested output time.
    stage : int
        Index of the stage of the interval that ends here (:mod:`errbudget.filtering.stages`).
    boundary : bool
        Whether the stage ends here (its jumps follow the event's records and updates).
    """

    time: float
    fixes: tuple[int, ...]
    output: bool
    stage: int = 0
    boundary: bool = False

    @property
    def records(self) -> bool:
        """Whether the event gives records (an output time or fixes; not a bare stage boundary)."""
        return self.output or bool(self.fixes)


@dataclass(frozen=True)
class Timeline:
    """Events and the records they produce.

    Attributes
    ----------
    events : tuple of Event
        Strictly increasing times.
    times : numpy.ndarray, shape (R,)
        Time of each record, s (non-decreasing: a fix time appears twice).
    phases : tuple of str
        Per record, one of :data:`PHASES`.
    """

    events: tuple[Event, ...]
    times: np.ndarray
    phases: tuple[str, ...]

    @functools.cached_property
    def event_times(self) -> np.ndarray:
        """The time of each event, s (computed once)."""
        return np.fromiter((e.time for e in self.events), dtype=float, count=len(self.events))

    @functools.cached_property
    def steps(self) -> np.ndarray:
        """:func:`snapped_steps` of this time line (computed once), s."""
        return snapped_steps(self.event_times)

    @functools.cached_property
    def quiet(self) -> dict[int, int]:
        """:func:`quiet_runs` of this time line (computed once)."""
        return quiet_runs(self)


def build_timeline(times, fixes, boundaries=()) -> Timeline:
    """The events of a run up to the last output time.

    Parameters
    ----------
    times : array_like
        Requested output times, s, strictly increasing, >= 0.
    fixes : sequence of Fix
        Fix series (:class:`errbudget.model.fixes.Fix`).
    boundaries : sequence of float
        Ends of the stages but the last, s, increasing (a boundary within 4 eps of another event's
        time is that event's).
    """
    t = check_times(times)
    until = float(t[-1])
    at: dict[float, list[int]] = {}
    for k, fix in enumerate(fixes):
        for tf in fix.times(until).tolist():
            at.setdefault(float(tf), []).append(k)
    outputs = set(t.tolist())
    keys = sorted(outputs | set(at))
    ends = set()
    for b in boundaries:
        tol = 4.0 * np.finfo(float).eps * max(b, 1.0)
        if b >= until - tol:
            break
        i = int(np.searchsorted(keys, b))
        near = [keys[j] for j in (i - 1, i) if 0 <= j < len(keys) and abs(keys[j] - b) <= tol]
        ends.add(near[0] if near else float(b))
    none: tuple[int, ...] = ()
    if ends:
        events, stage = [], 0
        for tk in sorted(set(keys) | ends):
            events.append(Event(tk, tuple(at[tk]) if tk in at else none, tk in outputs, stage, tk in ends))
            stage += tk in ends
        events = tuple(events)
    else:
        events = tuple(Event(tk, tuple(at[tk]) if tk in at else none, tk in outputs) for tk in keys)
    rec_t: list[float] = []
    rec_p: list[str] = []
    for e in events:
        if not e.records:
            continue
        if e.fixes:
            rec_t += [e.time, e.time]
            rec_p += ["before", "after"]
        else:
            rec_t.append(e.time)
            rec_p.append("")
    return Timeline(events=events, times=np.asarray(rec_t, dtype=float), phases=tuple(rec_p))


#: Steps closer than this many units in the last place of the last event time are one step
#: (:func:`snapped_steps`): differences of grid times that are equal but for rounding.
STEP_ULPS = 8


def snapped_steps(times) -> np.ndarray:
    """Each event's step from the one before (the first from 0), s, with the steps that differ by rounding
    only made one: sorted, positive steps less than :data:`STEP_ULPS` ulps of the last time apart are one
    group, and each takes the value its group holds most often (a zero step stays zero).

    A grid ``start + k·step`` and fix times ``k·interval`` give steps that differ in their last bits, and
    steps of 1e-12 s where a grid time and a fix time differ by rounding; the batched recursions
    (``run_design(batched=True)``, ``closed_loop(total_only=True)``) discretise each group once and take
    its runs in one batch. A step moves by at most the tolerance (1.5e-10 s on a day), the run's times
    by rounding: the values change in the twelfth digit at most.

    Examples
    --------
    >>> snapped_steps([0.0, 0.1, 0.2, 0.30000000000000004, 0.4]).tolist()
    [0.0, 0.1, 0.1, 0.1, 0.1]
    """
    t = np.asarray(times, dtype=float)
    d = np.diff(t, prepend=0.0)
    if not d.size:
        return d
    tol = STEP_ULPS * np.spacing(max(abs(float(t[-1])), 1.0))
    values, inverse, counts = np.unique(d, return_inverse=True, return_counts=True)
    group = np.cumsum(np.r_[True, (np.diff(values) > tol) | (values[:-1] <= 0)])   # a new group at each gap, and after 0
    rep = values.copy()
    for g in np.unique(group).tolist():
        members = np.flatnonzero(group == g)
        if members.size > 1:
            rep[members] = values[members[np.argmax(counts[members])]]
    return rep[inverse.reshape(-1)]


#: Shortest run of equal steps without fixes that is taken in one batch (:func:`quiet_runs`).
MIN_BATCH = 4


def quiet_runs(timeline: Timeline) -> dict[int, int]:
    """``{first event: length}`` of the runs of at least :data:`MIN_BATCH` events with equal positive steps
    and no fixes (the grid points between two fixes of a filtered metric's grid), for the batched
    recursions of a filtered metric (``run_design(batched=True)``, ``closed_loop(total_only=True)``):
    the maximal stretches of fix-free events whose steps from the event before (:attr:`Timeline.steps`:
    equal but for rounding) are one positive value."""
    events = timeline.events
    if len(events) < MIN_BATCH:
        return {}
    quiet = np.fromiter((not e.fixes and not e.boundary for e in events), dtype=bool, count=len(events))
    dts = timeline.steps
    # a stretch starts where an event is quiet and its step differs from the one before (or that one is a fix)
    same = np.r_[False, (dts[1:] == dts[:-1]) & quiet[:-1]] & quiet
    starts = np.flatnonzero(quiet & ~same & (dts > 0))
    runs: dict[int, int] = {}
    for k in starts.tolist():
        j = k + 1
        while j < len(events) and same[j]:
            j += 1
        if j - k >= MIN_BATCH:
            runs[k] = j - k
    return runs
