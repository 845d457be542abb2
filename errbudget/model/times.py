"""Output times from strings: the ``--at`` lists of the command line, the uniform ``--every/--until`` grid,
and a model file's own ``[output]`` times.

``"600s,1 h"`` → sorted unique seconds. Each time lies in ``[0, units.MAX_TIME]``
(:func:`errbudget.units.check_time`).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from .. import units
from ..errors import InputError, ModelError
from ..units import check_time

#: ``<number><unit>``: the common spelling of a grid time, parsed without pint per value.
_PLAIN_TIME = re.compile(r"([0-9]+(?:\.[0-9]*)?(?:[eE][+-]?[0-9]+)?)\s*([A-Za-z]+)")


def parse_time_list(values, *, field: str = "--at") -> list[float] | None:
    """Times with units (``600s``, ``"1 h"``, comma-separated or repeated) → sorted unique seconds.

    A long grid (``60s,120s,…``) repeats a few units; pint's parser costs about a
    millisecond per string, so each unit is parsed once (``units.parse_time("1 unit")``)
    and the number multiplied by it, as pint does. Anything else goes through
    :func:`errbudget.units.parse_time` whole.

    Parameters
    ----------
    values : sequence of str
        The option's values; empty or None means "not given".
    field : str
        Named in error messages.

    Returns
    -------
    list of float or None
        Seconds, sorted and unique; None when no value was given.

    Raises
    ------
    InputError
        For a time without a unit, outside the allowed range, or a value with no
        time in it (``--at ""`` is an error, not the default times).

    Examples
    --------
    >>> parse_time_list(["600s,1 h", "10 min"])
    [600.0, 3600.0]
    """
    if not values:
        return None
    out = []
    per_unit: dict[str, float] = {}
    for v in values:
        for part in str(v).split(","):
            text = part.strip()
            if not text:
                continue
            m = _PLAIN_TIME.fullmatch(text)
            if m is None:
                out.append(units.parse_time(text, field=field))
                continue
            unit = m.group(2)
            if unit not in per_unit:
                per_unit[unit] = units.parse_time(f"1 {unit}", field=field)
            seconds = float(m.group(1)) * per_unit[unit]
            units.check_time(seconds, field=field, found=text)
            out.append(seconds)
    if not out:
        raise InputError(f"expected at least one time with a unit (e.g. '1 h'), found {values[0]!r}", field=field)
    return sorted(set(out))


def time_label(seconds: float) -> str:
    """A short human label for a time: ``600 s`` -> ``10 min``, ``3600`` -> ``1 h``.

    A time within a relative 1e-9 of a whole thousandth of an hour (or of a minute) is labelled
    in hours (minutes); any other in seconds, with every digit it needs, so that times further
    apart than that never share a label.

    >>> [time_label(t) for t in (600.0, 3600.0, 5400.0, 86399.999, 3600.0 * 1000.001, 0.25)]
    ['10 min', '1 h', '1.5 h', '86399.999 s', '1000.001 h', '0.25 s']
    """
    s = float(seconds)
    hour, minute = units.factor("h", "s"), units.factor("min", "s")
    for name, size in (("h", hour), ("min", minute)):
        if s >= size and math.isclose(s / size, round(s / size, 3)):
            return f"{round(s / size, 3):.12g} {name}"
    text = f"{s:.12g}"
    return f"{text if float(text) == s else repr(s)} s"


#: Most output times :func:`uniform_grid` makes (a 1-minute grid over 100 days is 144 000).
MAX_GRID_POINTS = 1_000_000

def uniform_grid(every: float, until: float) -> np.ndarray:
    """The output times ``every, 2·every, …`` up to and including ``until``, s.

    ``until`` is the last time: when it is not a whole number of steps (to
    rounding) it is appended after the last multiple of ``every`` below it.
    Each time is ``k·every`` (exact for whole seconds), so ``uniform_grid(60,
    86400)`` equals the 1440 times ``60 s, 120 s, …, 86400 s`` given one by one.

    Parameters
    ----------
    every : float
        Step, s, in ``(0, MAX_TIME]``.
    until : float
        Last time, s, in ``[every, MAX_TIME]``.

    Returns
    -------
    numpy.ndarray, shape (T,)
        Strictly increasing times, s.

    Raises
    ------
    InputError
        If a time is out of range, ``until < every``, or the grid would have more
        than :data:`MAX_GRID_POINTS` times.

    Examples
    --------
    >>> uniform_grid(60.0, 300.0).tolist()
    [60.0, 120.0, 180.0, 240.0, 300.0]
    >>> uniform_grid(600.0, 1000.0).tolist()
    [600.0, 1000.0]
    """
    check_time(float(every), field="every", allow_zero=False)
    check_time(float(until), field="until", allow_zero=False)
    every, until = float(every), float(until)
    if until < every:
        raise InputError(f"expected the last time (until) >= the step (every, {every:g} s), found {until:g} s",
                         field="until")
    ratio = until / every
    count = math.floor(ratio * (1.0 + 4.0 * np.finfo(float).eps))     # whole steps, to rounding
    if count + 1 > MAX_GRID_POINTS:
        raise InputError(f"expected at most {MAX_GRID_POINTS} output times, found {count} steps of {every:g} s "
                         f"up to {until:g} s; take a longer step", field="every")
    grid = every * np.arange(1, count + 1, dtype=float)
    if grid[-1] > until:                                    # a whole number of steps, to rounding
        grid[-1] = until
    elif until - grid[-1] > 4.0 * np.finfo(float).eps * until:
        grid = np.append(grid, until)
    return grid


#: Keys of a model file's ``[output]`` section.
OUTPUT_KEYS = ("times", "every", "until")


@dataclass(frozen=True)
class OutputTimes:
    """A model's own output times (its mission), from the ``[output]`` section: a list of times, or a
    uniform grid ``every`` … ``until``; what every command uses when given no ``--at``.

    Attributes
    ----------
    times : tuple of float or None
        Sorted unique times, s (the list form).
    every, until : float or None
        Step and last time of the grid form, s.
    """

    times: tuple[float, ...] | None = None
    every: float | None = None
    until: float | None = None

    def seconds(self) -> list[float]:
        """The output times, s."""
        if self.times is not None:
            return list(self.times)
        return uniform_grid(self.every, self.until).tolist()

    @property
    def last(self) -> float:
        """The last output time, s."""
        return self.times[-1] if self.times is not None else float(self.until)


def parse_output_section(raw, *, field_prefix: str = "output") -> OutputTimes:
    """The ``[output]`` table of a model file: ``times = ["10 min", "1 h"]`` (or one comma-separated
    string), or ``every = "10 min"`` with ``until = "24 h"`` (inclusive, as ``--every/--until``).

    Raises
    ------
    ModelError
        For an unknown key, both forms or neither, ``every`` without ``until`` (or the reverse), a
        time without a unit or out of range, ``until`` before ``every``, or too long a grid.
    """
    if not isinstance(raw, dict):
        raise ModelError("expected a table [output]", field=field_prefix)
    for key in raw:
        if key not in OUTPUT_KEYS:
            raise ModelError("unknown key; expected times, or every and until", field=f"{field_prefix}.{key}")
    if "times" in raw:
        if "every" in raw or "until" in raw:
            raise ModelError("give either times or every and until, not both", field=f"{field_prefix}.times")
        values = raw["times"]
        values = [values] if isinstance(values, str) else values
        if not isinstance(values, list) or not all(isinstance(v, str) for v in values):
            raise ModelError(f"expected a list of times with units, e.g. [\"10 min\", \"1 h\"], found {raw['times']!r}",
                             field=f"{field_prefix}.times")
        seconds = parse_time_list(values, field=f"{field_prefix}.times")
        if seconds is None or not seconds:
            raise ModelError("expected at least one time", field=f"{field_prefix}.times")
        return OutputTimes(times=tuple(seconds))
    for key in ("every", "until"):
        if key not in raw:
            raise ModelError("missing key; [output] needs times, or every and until (e.g. every = \"10 min\", "
                             "until = \"24 h\")", field=f"{field_prefix}.{key}")
    every, until = (_one_time(raw[k], f"{field_prefix}.{k}") for k in ("every", "until"))
    try:
        uniform_grid(every, until)
    except InputError as exc:
        raise ModelError(exc.message, field=f"{field_prefix}.{exc.field or 'every'}") from None
    return OutputTimes(every=every, until=until)


def _one_time(raw, field: str) -> float:
    if not isinstance(raw, str):
        raise ModelError(f"expected a time with a unit, e.g. \"1 h\", found {raw!r}", field=field)
    return units.parse_time(raw, field=field)
