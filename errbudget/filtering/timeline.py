"""The time line of a filter run: output times, fix times, and a record before and after each fix.

The filter's error jumps down at every fix and grows between them (the
sawtooth); so besides the requested output times, every fix time up to the
last output time is reported twice: just before the update (``"before"``) and
just after it (``"after"``). A requested time that is a fix time gives these
two records only.
"""

from __future__ import annotations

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
    """

    time: float
    fixes: tuple[int, ...]
    output: bool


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


def build_timeline(times, fixes) -> Timeline:
    """The events of a run up to the last output time.

    Parameters
    ----------
    times : array_like
        Requested output times, s, strictly increasing, >= 0.
    fixes : sequence of Fix
        Fix series (:class:`errbudget.model.fixes.Fix`).
    """
    t = check_times(times)
    until = float(t[-1])
    at: dict[float, list[int]] = {}
    for k, fix in enumerate(fixes):
        for tf in fix.times(until).tolist():
            at.setdefault(float(tf), []).append(k)
    outputs = set(t.tolist())
    events, rec_t, rec_p = [], [], []
    for tk in sorted(outputs | set(at)):
        which = tuple(at.get(tk, ()))
        events.append(Event(time=tk, fixes=which, output=tk in outputs))
        if which:
            rec_t += [tk, tk]
            rec_p += ["before", "after"]
        else:
            rec_t.append(tk)
            rec_p.append("")
    return Timeline(events=tuple(events), times=np.asarray(rec_t, dtype=float), phases=tuple(rec_p))


#: Shortest run of equal steps without fixes that is taken in one batch (:func:`quiet_runs`).
MIN_BATCH = 4


def quiet_runs(timeline: Timeline) -> dict[int, int]:
    """``{first event: length}`` of the runs of at least :data:`MIN_BATCH` events with equal positive steps
    and no fixes (the grid points between two fixes of a filtered metric's grid), for the batched
    recursions of a filtered metric (``run_design(batched=True)``, ``closed_loop(total_only=True)``):
    the maximal stretches of fix-free events whose steps from the event before are one positive value."""
    events = timeline.events
    if len(events) < MIN_BATCH:
        return {}
    times = np.fromiter((e.time for e in events), dtype=float, count=len(events))
    quiet = np.fromiter((not e.fixes for e in events), dtype=bool, count=len(events))
    dts = np.diff(times, prepend=0.0)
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
