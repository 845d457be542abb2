"""The text of the small-angle findings (:mod:`errbudget.engine.validity`): the note on stderr after a
budget or a filter run, ``validate``'s warnings on sources, and the message of a refused gate
(:class:`errbudget.errors.LinearRangeError`).
"""

from __future__ import annotations

import math

#: What a source's own steady effect is, by its channel (:func:`errbudget.engine.validity.source_excursions`).
SOURCE_EFFECTS = {
    "pendulum_torque": "tilts the pendulum by b/g (M/(m h g))",
    "initial_tilt": "is an angle",
    "resolver": "is an angle",
    "velocity_step": "swings the platform by v/sqrt(g R)",
}


def _hours(seconds: float) -> str:
    return f"{seconds / 3600:g} h" if seconds >= 3600 else f"{seconds:g} s"


def excursion_text(e) -> str:
    """One finding (an :class:`~errbudget.engine.validity.Excursion`) in words: the row, the output (or
    ``state NAME``, an angle state of the plant), the value and the times."""
    what = f"state {e.output}" if getattr(e, "kind", "output") == "state" else e.output
    return (f"{e.source!r}: {what} reaches {e.value:.3g} rad ({math.degrees(e.value):.3g} deg) "
            f"at {_hours(e.peak_time)}, first above {e.bound:g} rad at {_hours(e.time)}")


def excursion_note(found, *, what: str = "") -> str:
    """The one-line note naming every excursion of ``found`` (empty when there is none)."""
    if not found:
        return ""
    head = f"{what}: " if what else ""
    return (f"{head}outside the small-angle range (|angle| <= {found[0].bound:g} rad) of the linear model, not to be "
            "trusted: " + "; ".join(excursion_text(e) for e in found))


def linear_range_text(error) -> str:
    """The message of a :class:`~errbudget.errors.LinearRangeError`: who refuses, every finding, what it means."""
    tail = f" ({error.consequence})" if error.consequence else ""
    return f"{error.what}: " + excursion_note(error.excursions) + tail


def source_excursion_text(s) -> str:
    """One :class:`~errbudget.engine.validity.SourceExcursion` in words: the source, its effect and its size."""
    return (f"source {s.source!r} {SOURCE_EFFECTS[s.acts_on]} = {s.angle:.3g} rad ({math.degrees(s.angle):.3g} deg), "
            f"outside the small-angle range (|angle| <= {s.bound:g} rad) of the linear model: its predictions "
            "cannot be trusted")
