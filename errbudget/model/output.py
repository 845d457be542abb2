"""The output grid and a model file's ``[output]`` section: the times every command uses when given no ``--at``.

:func:`uniform_grid` is the ``--every … --until`` grid (and the ``[output]`` section's ``every``/``until``);
:class:`OutputTimes` a model's own mission times.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import units
from ..errors import InputError, ModelError
from ..units import check_time
from .keytable import Key
from .times import parse_time_list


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
        raise InputError(f"expected at most {MAX_GRID_POINTS} output times, found {count:.4g} steps of {every:g} s "
                         f"up to {until:g} s; take a longer step", field="every")
    grid = every * np.arange(1, count + 1, dtype=float)
    if grid[-1] > until:                                    # a whole number of steps, to rounding
        grid[-1] = until
    elif until - grid[-1] > 4.0 * np.finfo(float).eps * until:
        grid = np.append(grid, until)
    return grid


#: Keys of a model file's ``[output]`` section (``times``, or ``every`` with ``until``).
OUTPUT_KEYS: dict[str, Key] = {
    "times": Key(("s",), "the output times, a list (or one comma-separated string) of times with units"),
    "every": Key(("s",), "step of a uniform grid of output times (with until)"),
    "until": Key(("s",), "last time of the uniform grid, inclusive (with every)"),
}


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
