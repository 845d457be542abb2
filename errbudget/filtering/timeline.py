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
    times_all = sorted(outputs | set(at))
    ends = set()
    for b in boundaries:
        tol = 4.0 * np.finfo(float).eps * max(b, 1.0)
        if b >= until - tol:
            break
        i = int(np.searchsorted(times_all, b))
        near = [times_all[j] for j in (i - 1, i) if 0 <= j < len(times_all) and abs(times_all[j] - b) <= tol]
        ends.add(near[0] if near else float(b))
    events, rec_t, rec_p = [], [], []
    stage = 0
    for tk in sorted(set(times_all) | ends):
        which = tuple(at.get(tk, ()))
        events.append(Event(time=tk, fixes=which, output=tk in outputs, stage=stage, boundary=tk in ends))
        stage += tk in ends
        if not events[-1].records:
            continue
        if which:
            rec_t += [tk, tk]
            rec_p += ["before", "after"]
        else:
            rec_t.append(tk)
            rec_p.append("")
    return Timeline(events=tuple(events), times=np.asarray(rec_t, dtype=float), phases=tuple(rec_p))
