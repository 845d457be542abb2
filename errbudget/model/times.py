"""Times from strings and back: the ``--at`` lists of the command line, and their labels.

(The uniform ``--every/--until`` grid and a model file's ``[output]`` times, which need numpy, are
:mod:`errbudget.model.output`: this module is on the path of ``errbudget --help``.)

``"600s,1 h"`` → sorted unique seconds. Each time lies in ``[0, units.MAX_TIME]``
(:func:`errbudget.units.check_time`).
"""

from __future__ import annotations

import math
import re

from .. import numbers, units
from ..errors import InputError, excerpt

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
        parts = str(v).split(",")
        for i, part in enumerate(parts):
            text = part.strip()
            if not text:
                continue
            units.check_text(text, field=field, what="a time")
            m = _PLAIN_TIME.fullmatch(text)
            if m is None:
                if i + 1 < len(parts) and _is_plain_number(text):
                    fraction = _DECIMAL_FRACTION.match(parts[i + 1])
                    hint = (f"; for a decimal write a point ('{text}.{parts[i + 1]}', not a comma)" if fraction
                            else f" (each time carries its unit, e.g. '{text} h')")
                    raise InputError(f"expected a time with a unit, found {excerpt(text)} before a comma: times are "
                                     f"separated by commas{hint}", field=field)
                out.append(units.parse_time(text, field=field))
                continue
            unit = m.group(2)
            if unit not in per_unit:
                per_unit[unit] = units.parse_time(f"1 {unit}", field=field)
            seconds = numbers.checked_float(m.group(1), text, field) * per_unit[unit]
            units.check_time(seconds, field=field, found=text)
            out.append(seconds)
    if not out:
        raise InputError(f"expected at least one time with a unit (e.g. '1 h'), found {excerpt(values[0])}",
                         field=field)
    return sorted(set(out))


#: What follows a decimal comma: digits, an optional exponent, then a unit or nothing (``5 h`` of ``1,5 h``,
#: ``5e3 s``; not ``7.3 h``, which is a time of its own).
_DECIMAL_FRACTION = re.compile(r"\d+(?:[eE][-+]?\d+)?(?![\d.])")


def _is_plain_number(text: str) -> bool:
    """Whether ``text`` is a number without a unit (``"1"`` of ``"1,5 h"`` split at its comma)."""
    m = units.NUMBER_UNIT.match(text)
    return m is not None and not m["unit"]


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
