"""Accuracy requirements: ``OUTPUT <= VALUE @ TIME[, k sigma]``.

Shared by ``errbudget allocate`` and ``errbudget gate``. ``VALUE`` is an angle
(``"30 arcsec"``) or a length (``"1 nmi"``, ``"160 m"``: divided by the Earth
radius r, since a position error is ε·r); ``TIME`` is a time (``"1 h"``); the
optional ``k sigma`` multiplies the predicted RMS (default 1). Examples::

    nav_error <= 1 nmi @ 1 h
    north <= 160 m @ 4 h, 3 sigma

The same requirement as a ``[[requirements]]`` table of a model file
(:func:`parse_requirements_section`) goes through the same checks
(:func:`make_requirement`). Valid ranges: ``k`` from :data:`MIN_SIGMA` to
:data:`MAX_SIGMA`; an angle limit from :data:`MIN_ANGLE_LIMIT` to
:data:`MAX_ANGLE_LIMIT`; a length limit from :data:`MIN_LENGTH_LIMIT` to
:data:`MAX_LENGTH_LIMIT`; a time from 0 to :data:`errbudget.units.MAX_TIME`.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from .. import units
from ..errors import RequirementError

_PATTERN = re.compile(
    r"^\s*(?P<output>[A-Za-z_][A-Za-z_0-9]*)\s*<=\s*(?P<value>[^@]+?)\s*@\s*(?P<time>[^,]+?)\s*"
    r"(?:,\s*(?P<sigma>\S+?)\s*sigma\s*)?$"
)
_SIGMA = re.compile(r"^[+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?$")

#: Range of the multiplier k of "k sigma" (a Gaussian 10-sigma bound is already 1 - 1.5e-23).
MIN_SIGMA, MAX_SIGMA = 0.1, 10.0
#: Range of an angle limit, rad: 1e-9 rad (0.2 milli-arcsec) to pi.
MIN_ANGLE_LIMIT, MAX_ANGLE_LIMIT = 1e-9, math.pi
#: Range of a length limit, m: 1 mm to 2e7 m (half the Earth's circumference).
MIN_LENGTH_LIMIT, MAX_LENGTH_LIMIT = 1e-3, 2e7

#: Keys of one ``[[requirements]]`` entry.
REQUIREMENT_KEYS = ("output", "limit", "time", "sigma")


@dataclass(frozen=True)
class Requirement:
    """One accuracy requirement.

    Attributes
    ----------
    output : str
        Output name (``nav_error``, ``north``, ``east``, ``azimuth``).
    limit : float
        The limit in SI: rad if ``limit_is_length`` is False, else m.
    limit_is_length : bool
        Whether the limit was given as a position (m) rather than an angle.
    time : float
        When it applies, s.
    sigma : float
        Multiplier k of the predicted RMS.
    text : str
        The requirement as written.
    """

    output: str
    limit: float
    limit_is_length: bool
    time: float
    sigma: float = 1.0
    text: str = ""

    def limit_rad(self, radius: float) -> float:
        """The limit as an angle, rad (a length is divided by ``radius``, m)."""
        return self.limit / radius if self.limit_is_length else self.limit

    def check_outputs(self, outputs) -> None:
        """Raise :class:`RequirementError` if the model has no such output, or a length limits an angle-only output."""
        from ..plant.mechanisation import POSITION_OUTPUTS

        if self.output not in outputs:
            raise RequirementError(f"unknown output {self.output!r} in {self.text!r}; expected one of "
                                   f"{', '.join(outputs)}", field="requirement")
        if self.limit_is_length and self.output not in POSITION_OUTPUTS:
            raise RequirementError(f"{self.output} is not a position: expected an angle limit (e.g. '10 arcmin'), "
                                   f"found a length in {self.text!r}", field="requirement")


def make_requirement(output, limit, time, sigma=1.0, *, text: str | None = None,
                     field: str = "requirement", fields: dict[str, str] | None = None) -> Requirement:
    """A checked :class:`Requirement` from its parts (quantity strings for ``limit`` and ``time``).

    Parameters
    ----------
    output : str
        An output name such as ``"nav_error"``.
    limit, time : str
        Quantities, e.g. ``"1 nmi"``, ``"1 h"``.
    sigma : float or str
        The multiplier k (a number; a string must be a plain decimal number).
    text : str, optional
        The requirement as written (default: built from the parts).
    field : str
        Name used in messages when ``fields`` does not name a part.
    fields : dict, optional
        Per-part names for messages: ``{"limit": "requirements[0].limit", ...}``.

    Raises
    ------
    RequirementError
        For a bad output name, unit, or a value outside its range.
    """
    names = {k: (fields or {}).get(k, field) for k in REQUIREMENT_KEYS}
    quote = "" if fields else f" in {text!r}"
    if not isinstance(output, str) or not output.isidentifier():
        raise RequirementError(f"expected an output name such as 'nav_error', found {output!r}{quote}",
                               field=names["output"])
    try:
        value, unit = units.parse(limit, ("rad", "m"), field=names["limit"])
        seconds = units.parse_time(time, field=names["time"])
    except Exception as exc:  # UnitError -> RequirementError with the same message
        raise RequirementError(getattr(exc, "message", str(exc)) + quote,
                               field=getattr(exc, "field", None) or field) from None
    if isinstance(sigma, str):
        if not _SIGMA.match(sigma):
            raise RequirementError(f"expected a number before 'sigma' (e.g. '3 sigma'), found {sigma!r}{quote}",
                                   field=names["sigma"])
        sigma = float(sigma)
    if isinstance(sigma, bool) or not isinstance(sigma, (int, float)) or not MIN_SIGMA <= sigma <= MAX_SIGMA:
        raise RequirementError(f"expected k sigma with k from {MIN_SIGMA:g} to {MAX_SIGMA:g}, found {sigma!r}{quote}",
                               field=names["sigma"])
    lo, hi, u = ((MIN_LENGTH_LIMIT, MAX_LENGTH_LIMIT, "m") if unit == "m"
                 else (MIN_ANGLE_LIMIT, MAX_ANGLE_LIMIT, "rad"))
    if not lo <= value <= hi:
        raise RequirementError(f"expected a limit from {lo:g} {u} to {hi:g} {u}, found {limit!r}{quote}",
                               field=names["limit"])
    if text is None:
        text = f"{output} <= {limit} @ {time}" + (f", {sigma:g} sigma" if sigma != 1.0 else "")
    return Requirement(output=output, limit=value, limit_is_length=(unit == "m"), time=seconds,
                       sigma=float(sigma), text=" ".join(text.split()))


def parse_requirement(text: str, *, field: str = "requirement") -> Requirement:
    """Parse ``"OUTPUT <= VALUE @ TIME[, k sigma]"``.

    Raises
    ------
    RequirementError
        If the text does not have that form, a unit does not fit or a value is out of range.

    Examples
    --------
    >>> r = parse_requirement("nav_error <= 1 nmi @ 1 h")
    >>> (r.output, r.limit, r.limit_is_length, r.time, r.sigma)
    ('nav_error', 1852.0, True, 3600.0, 1.0)
    """
    m = _PATTERN.match(text or "") if isinstance(text, str) else None
    if not m:
        raise RequirementError(f"expected 'OUTPUT <= VALUE @ TIME[, k sigma]' (e.g. 'nav_error <= 1 nmi @ 1 h'), "
                               f"found {text!r}", field=field)
    return make_requirement(m["output"], m["value"], m["time"], m["sigma"] if m["sigma"] else 1.0,
                            text=text, field=field)


def parse_requirements_section(raw, *, field_prefix: str = "requirements") -> tuple[Requirement, ...]:
    """Requirements from the ``[[requirements]]`` array of a model file.

    Raises
    ------
    RequirementError
        For a missing or unknown key, or a limit, time or sigma that does not
        fit; the message names the entry, e.g. ``requirements[1].limit``.

    Examples
    --------
    >>> (r,) = parse_requirements_section([{"output": "nav_error", "limit": "1 nmi", "time": "1 h"}])
    >>> r.text, r.limit, r.time
    ('nav_error <= 1 nmi @ 1 h', 1852.0, 3600.0)
    """
    if not isinstance(raw, list) or not all(isinstance(e, dict) for e in raw):
        raise RequirementError("expected an array of tables [[requirements]]", field=field_prefix)
    out = []
    for i, entry in enumerate(raw):
        where = f"{field_prefix}[{i}]"
        for key in entry:
            if key not in REQUIREMENT_KEYS:
                raise RequirementError(f"unknown key; expected one of {', '.join(REQUIREMENT_KEYS)}",
                                       field=f"{where}.{key}")
        for key in ("output", "limit", "time"):
            if key not in entry:
                raise RequirementError(f"missing key {key!r}; expected output, limit, time and optionally sigma",
                                       field=f"{where}.{key}")
        sigma = entry.get("sigma", 1.0)
        if isinstance(sigma, str):  # a table gives a number, not a string
            raise RequirementError(f"expected a number, found {sigma!r}", field=f"{where}.sigma")
        text = None
        if all(isinstance(entry[k], str) for k in ("output", "limit", "time")):
            text = f"{entry['output']} <= {entry['limit']} @ {entry['time']}"
            if "sigma" in entry and isinstance(sigma, (int, float)) and not isinstance(sigma, bool):
                text += f", {sigma:g} sigma"
        out.append(make_requirement(entry["output"], entry["limit"], entry["time"], sigma, text=text,
                                    fields={k: f"{where}.{k}" for k in REQUIREMENT_KEYS}))
    return tuple(out)
