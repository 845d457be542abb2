"""Accuracy requirements: ``OUTPUT [STATISTIC] <= VALUE (@ TIME | over T0..T1)[, k sigma]``.

Shared by ``errbudget allocate``, ``errbudget gate``, ``errbudget plot`` and the
model file's ``[[requirements]]``: this module is the one parser. Forms::

    nav_error <= 1 nmi @ 1 h                 # k times the total RMS of one output
    nav_error <= 2 nmi over 0..24 h          # its largest value over the window
    north <= 160 m @ 4 h, 3 sigma
    azimuth <= 10 arcmin @ 4 h
    nav_error <= 1 nmi/h @ 8 h               # rate form: the value at t divided by t
    nav_error <= 1 nmi/h over 1..24 h        # rate form: the largest of value(t) / t over the window
    horizontal CEP50 <= 1 nmi @ 1 h          # three-axis models: the joint north/east error
    horizontal CEP95 <= 2.5 nmi @ 4 h
    horizontal 2DRMS <= 3 nmi @ 4 h
    horizontal CEP50 <= 1 nmi/h @ 8 h

``VALUE`` is an angle (``"30 arcsec"``), a length (``"1 nmi"``, ``"160 m"``), or
either per time (``"1 nmi/h"``, ``"1 arcmin/h"``: the rate form, the value at
``TIME`` divided by ``TIME``). A length on a single output is the angle times
that output's radius (:func:`errbudget.engine.horizontal.position_radii`).
``TIME`` is a time (``"1 h"``); the optional ``k sigma`` multiplies the
predicted RMS (default 1).

``over T0..T1`` (:func:`parse_window`: ``"0..24 h"``, ``"30 min..2 h"``; a bare
number as ``T0`` takes the unit of ``T1``) asks for the largest value over the
closed window ``[T0, T1]``, found by :func:`errbudget.design.metrics.peak`
(a dense grid, then a search around each local maximum). For a rate the value
at each time t is divided by t, so a rate window starts after 0 (``1..24 h``):
error / elapsed time is undefined at t = 0.

``horizontal`` with a statistic ``CEP50``, ``CEP95`` or ``2DRMS`` (any case;
``CEP`` and ``R50`` are CEP50, ``R95`` is CEP95: :data:`HORIZONTAL_ALIASES`)
is the joint north/east position error of a three-axis model, computed exactly
from its 2×2 covariance (:mod:`errbudget.engine.horizontal`); its limit is a
length (or a length per time), and it takes no ``k sigma`` (a CEP is already a
probability).

The unit the user wrote is kept (:attr:`Requirement.unit`), so that results are
reported in it beside SI (:meth:`Requirement.to_user`).

The same requirement as a ``[[requirements]]`` table of a model file
(:func:`parse_requirements_section`; keys ``output``, ``statistic``, ``limit``,
``time`` or ``over``, ``sigma``) goes through the same checks (:func:`make_requirement`).
Valid ranges: ``k`` from :data:`MIN_SIGMA` to :data:`MAX_SIGMA`; an angle limit
(at ``TIME``, for a rate) from :data:`MIN_ANGLE_LIMIT` to :data:`MAX_ANGLE_LIMIT`;
a length limit from :data:`MIN_LENGTH_LIMIT` to :data:`MAX_LENGTH_LIMIT`; a time
from 0 to :data:`errbudget.units.MAX_TIME` (more than 0 for a rate).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from .. import units
from ..errors import RequirementError, excerpt
from ..numbers import MAX_TEXT_CHARS
from .keytable import Key, check_keys
from .parameters import HORIZONTAL, POSITION_OUTPUTS, has_horizontal, known_output

_PATTERN = re.compile(
    r"^\s*(?P<output>[A-Za-z_][A-Za-z_0-9]*)(?:\s+(?P<statistic>[A-Za-z0-9_]+))?\s*<=\s*(?P<value>[^@]+?)\s*"
    r"(?:@\s*(?P<time>[^,]+?)|\s(?i:over)\s+(?P<over>[^,]+?))\s*(?:,\s*(?P<sigma>\S+?)\s*sigma\s*)?$"
)
_SIGMA = re.compile(r"^[+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?$")

#: Range of the multiplier k of "k sigma" (a Gaussian 10-sigma bound is already 1 - 1.5e-23).
MIN_SIGMA, MAX_SIGMA = 0.1, 10.0
#: Range of an angle limit, rad: 1e-9 rad (0.2 milli-arcsec) to pi.
MIN_ANGLE_LIMIT, MAX_ANGLE_LIMIT = 1e-9, math.pi
#: Range of a length limit, m: 1 mm to 2e7 m (half the Earth's circumference).
MIN_LENGTH_LIMIT, MAX_LENGTH_LIMIT = 1e-3, 2e7

#: Statistics of a horizontal requirement, canonical spelling (matched in any case).
HORIZONTAL_STATISTICS = ("CEP50", "CEP95", "2DRMS")
#: Other names in use for them (matched in any case): a CEP without a level is the 50 % radius by
#: its definition (circular error probable), R95 the 95 % radius.
HORIZONTAL_ALIASES = {"CEP": "CEP50", "R50": "CEP50", "R95": "CEP95"}
#: The statistic of a single-output requirement: k times the total RMS.
RMS = "rms"

#: Keys of one ``[[requirements]]`` entry (the limit's unit is the output's: :func:`parse_requirement`).
REQUIREMENT_KEYS: dict[str, Key] = {
    "output": Key((), "output the requirement is on (nav_error, north, east, azimuth, or horizontal)"),
    "statistic": Key((), "only with output = horizontal, required there: CEP50, CEP95 or 2DRMS (any case)"),
    "limit": Key(("*",), "the largest value: an angle, a length, or either per time (the output's unit)"),
    "time": Key(("s",), "when it applies"),
    "over": Key(("s",), "instead of time: a window T0..T1, the largest value over it"),
    "sigma": Key(("",), "optional number k, the predicted value is k x RMS (default 1); not with horizontal"),
}


@dataclass(frozen=True)
class Requirement:
    """One accuracy requirement.

    Attributes
    ----------
    output : str
        Output name (``nav_error``, ``north``, ``east``, ``azimuth``) or ``horizontal``.
    limit : float
        The limit in SI, :attr:`si_unit`: rad, m, rad/s or m/s.
    limit_is_length : bool
        Whether the limit is a position (m, or m/s for a rate) rather than an angle.
    time : float
        When it applies, s: the time of ``@ TIME``, the end ``T1`` of a window ``over T0..T1``.
    sigma : float
        Multiplier k of the predicted RMS (1 for a horizontal statistic).
    text : str
        The requirement as written.
    statistic : str
        ``"rms"`` for one output; ``"CEP50"``, ``"CEP95"`` or ``"2DRMS"`` for ``horizontal``.
    rate : bool
        Rate form: the limit is per time, compared with the value at ``time`` divided by ``time``.
    unit : str
        The limit's unit as the user wrote it (``"nmi"``, ``"nmi/h"``, ``"arcmin"``).
    limit_as_written : float
        The limit's number as the user wrote it, in :attr:`unit` (None if unknown).
    start : float or None
        The start ``T0`` of a window ``over T0..T1``, s; None for ``@ TIME``.
    """

    output: str
    limit: float
    limit_is_length: bool
    time: float
    sigma: float = 1.0
    text: str = ""
    statistic: str = RMS
    rate: bool = False
    unit: str = ""
    limit_as_written: float | None = None
    start: float | None = None

    @property
    def window(self) -> bool:
        """Whether this is a window requirement ``over T0..T1`` (the largest value over it)."""
        return self.start is not None

    @property
    def span(self) -> tuple[float, float]:
        """``(T0, T1)``, s: the window, or ``(TIME, TIME)`` for ``@ TIME``."""
        return (self.start, self.time) if self.window else (self.time, self.time)

    @property
    def position(self) -> bool:
        """Whether the output is a position (``nav_error``, ``north``, ``east``, ``horizontal``), whose angle times
        a radius is metres; a heading (``azimuth``) or tilt is not, and is never shown in metres."""
        return self.horizontal or self.output in POSITION_OUTPUTS

    @property
    def horizontal(self) -> bool:
        """Whether this is a horizontal (joint north/east) statistic."""
        return self.output == HORIZONTAL

    @property
    def si_unit(self) -> str:
        """The SI unit of :attr:`limit` and of predicted values: ``m``, ``rad``, ``m/s`` or ``rad/s``."""
        return ("m" if self.limit_is_length else "rad") + ("/s" if self.rate else "")

    @property
    def limit_at_time(self) -> float:
        """The limit on the value at :attr:`time` (a rate times the time), m or rad."""
        return self.limit * self.time if self.rate else self.limit

    def limit_rad(self, radius: float) -> float:
        """The limit at :attr:`time` as an angle, rad (a length is divided by ``radius``, m)."""
        return self.limit_at_time / radius if self.limit_is_length else self.limit_at_time

    def from_angle(self, value_rad: float, radius: float) -> float:
        """A value at :attr:`time` given as an angle (rad) in :attr:`si_unit`: × ``radius`` (m) for a length, ÷ time
        for a rate."""
        value = value_rad * radius if self.limit_is_length else value_rad
        return value / self.time if self.rate else value

    def to_user(self, value_si: float) -> float:
        """A value in :attr:`si_unit` converted to the user's :attr:`unit` (unchanged if there is none)."""
        if not self.unit:
            return float(value_si)
        return float(value_si) * units.factor(self.si_unit, self.unit)

    def known_output(self, outputs) -> bool:
        """Whether a model with ``outputs`` has this requirement's output (``horizontal``: north and east)."""
        return known_output(outputs, self.output)

    def check_outputs(self, outputs) -> None:
        """Raise :class:`RequirementError` if the model has no such output, or a length limits an angle-only output."""

        outputs = tuple(outputs)
        if self.horizontal and not has_horizontal(outputs):
            raise RequirementError(f"{self.text!r} needs a three-axis model (north and east outputs); this model "
                                   f"has {', '.join(outputs)}", field="requirement")
        if not self.known_output(outputs):
            raise RequirementError(f"unknown output {self.output!r} in {self.text!r}; expected one of "
                                   f"{', '.join(outputs)}", field="requirement")
        if self.limit_is_length and not self.horizontal and self.output not in POSITION_OUTPUTS:
            raise RequirementError(f"{self.output} is not a position: expected an angle limit (e.g. '10 arcmin'), "
                                   f"found a length in {self.text!r}", field="requirement")


def statistic_of(output: str, statistic, quote: str, field: str) -> str:
    """The canonical statistic for ``output`` (``"rms"``, or CEP50/CEP95/2DRMS of ``horizontal``; aliases
    resolved); :class:`RequirementError` naming ``field`` for one that does not fit."""
    if output == HORIZONTAL:
        if statistic is None:
            raise RequirementError(f"expected a statistic after 'horizontal' ({', '.join(HORIZONTAL_STATISTICS)}, "
                                   f"e.g. 'horizontal CEP50 <= 1 nmi @ 1 h'){quote}", field=field)
        name = statistic.strip().upper() if isinstance(statistic, str) else None
        if name in HORIZONTAL_STATISTICS:
            return name
        if name in HORIZONTAL_ALIASES:
            return HORIZONTAL_ALIASES[name]
        raise RequirementError(f"expected a horizontal statistic {', '.join(HORIZONTAL_STATISTICS)} (CEP is CEP50, "
                               f"R95 CEP95), found {excerpt(statistic)}{quote}", field=field)
    if statistic is None or (isinstance(statistic, str) and statistic.strip().lower() == RMS):
        return RMS
    raise RequirementError(f"a statistic such as {excerpt(statistic)} applies to 'horizontal' only (the joint north/east "
                           f"error of a three-axis model); {output!r} takes 'OUTPUT <= VALUE @ TIME'{quote}",
                           field=field)


def parse_window(text, *, field: str = "requirement") -> tuple[float, float]:
    """``"T0..T1"`` → ``(T0, T1)``, s, with ``0 <= T0 < T1``.

    Each end is a time with a unit (:func:`errbudget.units.parse_time`); a bare
    number as ``T0`` takes the unit of ``T1`` (``"0..24 h"``, ``"1.5..3 h"``).

    Raises
    ------
    RequirementError
        If the text is not two times joined by ``..``, an end is not a time, or
        ``T0 >= T1``.

    Examples
    --------
    >>> parse_window("0..24 h")
    (0.0, 86400.0)
    >>> parse_window("30 min..2 h")
    (1800.0, 7200.0)
    """
    parts = text.split("..") if isinstance(text, str) else []
    if len(parts) != 2 or not all(p.strip() for p in parts):
        raise RequirementError(f"expected a window 'T0..T1' (e.g. '0..24 h', '30 min..2 h'), found {text!r}",
                               field=field)
    a, b = (p.strip() for p in parts)
    number = units.NUMBER_UNIT.match(a)
    if number and not number["unit"]:                    # "0..24 h": T0 in T1's unit
        unit = units.NUMBER_UNIT.match(b)
        a = f"{a} {unit['unit']}" if unit and unit["unit"] else a
    try:
        t0 = units.parse_time(a, field=field)
        t1 = units.parse_time(b, field=field)
    except Exception as exc:  # UnitError -> RequirementError with the same message
        raise RequirementError(f"{getattr(exc, 'message', str(exc))} in the window {text!r}",
                               field=getattr(exc, "field", None) or field) from None
    if not t0 < t1:
        raise RequirementError(f"expected a window T0..T1 with T0 < T1, found {text!r}", field=field)
    return t0, t1


def make_requirement(output, limit, time, sigma=1.0, *, statistic=None, over=None, text: str | None = None,
                     field: str = "requirement", fields: dict[str, str] | None = None) -> Requirement:
    """A checked :class:`Requirement` from its parts (quantity strings for ``limit`` and ``time``).

    Parameters
    ----------
    output : str
        An output name such as ``"nav_error"``, or ``"horizontal"``.
    limit, time : str
        Quantities, e.g. ``"1 nmi"``, ``"1 nmi/h"``, ``"1 h"``; ``time`` is None with ``over``.
    sigma : float or str
        The multiplier k (a number; a string must be a plain decimal number).
    statistic : str, optional
        ``"CEP50"``, ``"CEP95"`` or ``"2DRMS"`` (any case) for ``horizontal``;
        none (or ``"rms"``) for a single output.
    over : str, optional
        A window ``"T0..T1"`` (:func:`parse_window`) instead of ``time``: the largest value over it.
    text : str, optional
        The requirement as written (default: built from the parts).
    field : str
        Name used in messages when ``fields`` does not name a part.
    fields : dict, optional
        Per-part names for messages: ``{"limit": "requirements[0].limit", ...}``.

    Raises
    ------
    RequirementError
        For a bad output name or statistic, a unit that does not fit, a value
        outside its range, ``k sigma`` on a horizontal statistic, a rate at
        time 0 (or over a window from 0), or both or neither of ``time`` and ``over``.
    """
    names = {k: (fields or {}).get(k, field) for k in REQUIREMENT_KEYS}
    quote = "" if fields else f" in {excerpt(text)}"
    if not isinstance(output, str) or not output.isidentifier():
        raise RequirementError(f"expected an output name such as 'nav_error', found {excerpt(output)}{quote}",
                               field=names["output"])
    stat = statistic_of(output, statistic, quote, names["statistic"])
    horizontal = output == HORIZONTAL
    expected = ("m", "m/s") if horizontal else ("rad", "m", "rad/s", "m/s")
    if (time is None) == (over is None):
        raise RequirementError(f"expected either a time ('@ 1 h') or a window ('over 0..24 h'){quote}",
                               field=names["over" if time is None else "time"])
    start = None
    if over is not None:
        try:
            start, seconds = parse_window(over, field=names["over"])
        except RequirementError as exc:
            raise RequirementError(exc.message + quote, field=exc.field) from None
    try:
        value, unit = units.parse(limit, expected, field=names["limit"])
        if over is None:
            seconds = units.parse_time(time, field=names["time"])
    except Exception as exc:  # UnitError -> RequirementError with the same message
        message = getattr(exc, "message", str(exc))
        if horizontal and "expected" in message:
            message += " (a horizontal statistic is a length, or a length per time)"
        raise RequirementError(message + quote, field=getattr(exc, "field", None) or field) from None
    if isinstance(sigma, str):
        if not _SIGMA.match(sigma):
            raise RequirementError(f"expected a number before 'sigma' (e.g. '3 sigma'), found {sigma!r}{quote}",
                                   field=names["sigma"])
        sigma = float(sigma)
    if isinstance(sigma, bool) or not isinstance(sigma, (int, float)) or not MIN_SIGMA <= sigma <= MAX_SIGMA:
        raise RequirementError(f"expected k sigma with k from {MIN_SIGMA:g} to {MAX_SIGMA:g}, found {sigma!r}{quote}",
                               field=names["sigma"])
    if horizontal and sigma != 1.0:
        raise RequirementError(f"'k sigma' applies to RMS requirements; a horizontal {stat} is already a "
                               f"probability statement (use CEP95 or 2DRMS for a wider bound){quote}",
                               field=names["sigma"])
    rate = unit.endswith("/s")
    if rate and seconds <= 0:
        raise RequirementError(f"a rate limit ({limit!r}) is the value at TIME divided by TIME: expected a time "
                               f"more than 0 s, found {time!r}{quote}", field=names["time"])
    if rate and start is not None and start <= 0:
        raise RequirementError(f"a rate limit ({limit!r}) is the value at t divided by t, undefined at t = 0: "
                               f"expected a window that starts after 0 (e.g. 'over 1..24 h'), found {over!r}{quote}",
                               field=names["over"])
    when = f"over {over}" if over is not None else f"@ {time}"
    lo, hi, u = ((MIN_LENGTH_LIMIT, MAX_LENGTH_LIMIT, "m") if unit.startswith("m")
                 else (MIN_ANGLE_LIMIT, MAX_ANGLE_LIMIT, "rad"))
    at_time = value * seconds if rate else value
    if not lo <= at_time <= hi:
        at = f" (at {time if over is None else over.split('..')[1].strip()}: {at_time:g} {u})" if rate else ""
        raise RequirementError(f"expected a limit from {lo:g} {u} to {hi:g} {u}{' at TIME' if rate else ''}, "
                               f"found {limit!r}{at}{quote}", field=names["limit"])
    written = units.NUMBER_UNIT.match(limit) if isinstance(limit, str) else None
    if text is None:
        head = output if stat == RMS else f"{output} {stat}"
        text = f"{head} <= {limit} {when}" + (f", {sigma:g} sigma" if sigma != 1.0 else "")
    return Requirement(output=output, limit=value, limit_is_length=unit.startswith("m"), time=seconds,
                       sigma=float(sigma), text=" ".join(text.split()), statistic=stat, rate=rate,
                       unit=" ".join(written["unit"].split()) if written else "",
                       limit_as_written=float(written["number"]) if written else None, start=start)


def parse_requirement(text: str, *, field: str = "requirement") -> Requirement:
    """Parse ``"OUTPUT [STATISTIC] <= VALUE @ TIME[, k sigma]"`` or ``"… <= VALUE over T0..T1[, k sigma]"``.

    Raises
    ------
    RequirementError
        If the text does not have that form, a unit does not fit or a value is out of range.

    Examples
    --------
    >>> r = parse_requirement("nav_error <= 1 nmi @ 1 h")
    >>> (r.output, r.limit, r.limit_is_length, r.time, r.sigma, r.unit)
    ('nav_error', 1852.0, True, 3600.0, 1.0, 'nmi')
    >>> r = parse_requirement("horizontal cep50 <= 1 nmi/h @ 8 h")
    >>> (r.output, r.statistic, r.rate, r.si_unit, round(r.limit_at_time, 6), r.limit_as_written)
    ('horizontal', 'CEP50', True, 'm/s', 14816.0, 1.0)
    >>> r = parse_requirement("nav_error <= 2 nmi over 0..24 h")
    >>> (r.window, r.start, r.time, r.span)
    (True, 0.0, 86400.0, (0.0, 86400.0))
    """
    if isinstance(text, str):
        # bounded, and one space between words: the pattern's lazy groups beside \s* would otherwise try every
        # split of a run of spaces (cubic: 500 characters of trailing spaces took seconds, 1600 minutes)
        units.check_text(text, field=field, limit=MAX_TEXT_CHARS, what="a requirement")
        text = " ".join(text.split())
    m = _PATTERN.match(text or "") if isinstance(text, str) else None
    if not m:
        raise RequirementError(f"expected 'OUTPUT <= VALUE @ TIME[, k sigma]' or 'OUTPUT <= VALUE over T0..T1' "
                               f"(e.g. 'nav_error <= 1 nmi @ 1 h', 'nav_error <= 2 nmi over 0..24 h', "
                               f"'horizontal CEP50 <= 1 nmi @ 1 h'), found {excerpt(text)}", field=field)
    return make_requirement(m["output"], m["value"], m["time"], m["sigma"] if m["sigma"] else 1.0,
                            statistic=m["statistic"], over=m["over"], text=text, field=field)


def parse_requirements_section(raw, *, field_prefix: str = "requirements") -> tuple[Requirement, ...]:
    """Requirements from the ``[[requirements]]`` array of a model file.

    Raises
    ------
    RequirementError
        For a missing or unknown key, or a statistic, limit, time or sigma that
        does not fit; the message names the entry, e.g. ``requirements[1].limit``.

    Examples
    --------
    >>> (r,) = parse_requirements_section([{"output": "nav_error", "limit": "1 nmi", "time": "1 h"}])
    >>> r.text, r.limit, r.time
    ('nav_error <= 1 nmi @ 1 h', 1852.0, 3600.0)
    >>> (r,) = parse_requirements_section([{"output": "horizontal", "statistic": "CEP95", "limit": "2 nmi",
    ...                                     "time": "4 h"}])
    >>> r.text
    'horizontal CEP95 <= 2 nmi @ 4 h'
    >>> (r,) = parse_requirements_section([{"output": "nav_error", "limit": "2 nmi", "over": "0..24 h"}])
    >>> r.text, r.span
    ('nav_error <= 2 nmi over 0..24 h', (0.0, 86400.0))
    """
    if not isinstance(raw, list) or not all(isinstance(e, dict) for e in raw):
        raise RequirementError("expected an array of tables [[requirements]]", field=field_prefix)
    out = []
    for i, entry in enumerate(raw):
        where = f"{field_prefix}[{i}]"
        check_keys(entry, REQUIREMENT_KEYS, where, error=RequirementError)
        for key in ("output", "limit"):
            if key not in entry:
                raise RequirementError(f"missing key {key!r}; expected output, limit, time (or over) and optionally "
                                       "statistic (horizontal) and sigma", field=f"{where}.{key}")
        if "time" not in entry and "over" not in entry:
            raise RequirementError("missing key 'time'; expected time = '1 h' or over = '0..24 h' (the largest "
                                   "value over a window)", field=f"{where}.time")
        if "time" in entry and "over" in entry:
            raise RequirementError("expected either time = '1 h' or over = '0..24 h', found both",
                                   field=f"{where}.over")
        over = entry.get("over")
        if over is not None and not isinstance(over, str):
            raise RequirementError(f"expected a window such as '0..24 h', found {over!r}", field=f"{where}.over")
        sigma = entry.get("sigma", 1.0)
        if isinstance(sigma, str):  # a table gives a number, not a string
            raise RequirementError(f"expected a number, found {sigma!r}", field=f"{where}.sigma")
        statistic = entry.get("statistic")
        if statistic is not None and not isinstance(statistic, str):
            raise RequirementError(f"expected a string such as 'CEP50', found {statistic!r}",
                                   field=f"{where}.statistic")
        text = None
        if all(isinstance(entry[k], str) for k in ("output", "limit", "over" if over is not None else "time")):
            head = entry["output"] if statistic is None else f"{entry['output']} {statistic.strip().upper()}"
            text = f"{head} <= {entry['limit']} " + (f"over {over}" if over is not None else f"@ {entry['time']}")
            if "sigma" in entry and isinstance(sigma, (int, float)) and not isinstance(sigma, bool):
                text += f", {sigma:g} sigma"
        out.append(make_requirement(entry["output"], entry["limit"], entry.get("time"), sigma, statistic=statistic,
                                    over=over, text=text, fields={k: f"{where}.{k}" for k in REQUIREMENT_KEYS}))
    return tuple(out)
