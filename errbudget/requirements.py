"""Accuracy requirements: ``OUTPUT <= VALUE @ TIME[, k sigma]``.

Shared by ``errbudget allocate`` and ``errbudget gate``. ``VALUE`` is an angle
(``"30 arcsec"``) or a length (``"1 nmi"``, ``"160 m"``: divided by the Earth
radius r, since a position error is ε·r); ``TIME`` is a time (``"1 h"``); the
optional ``k sigma`` multiplies the predicted RMS (default 1). Examples::

    nav_error <= 1 nmi @ 1 h
    north <= 160 m @ 4 h, 3 sigma
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from . import units
from .errors import RequirementError

_PATTERN = re.compile(
    r"^\s*(?P<output>[A-Za-z_][A-Za-z_0-9]*)\s*<=\s*(?P<value>[^@]+?)\s*@\s*(?P<time>[^,]+?)\s*"
    r"(?:,\s*(?P<sigma>[0-9.eE+-]+)\s*sigma\s*)?$"
)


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
        from .mechanisation import POSITION_OUTPUTS

        if self.output not in outputs:
            raise RequirementError(f"unknown output {self.output!r} in {self.text!r}; expected one of "
                                   f"{', '.join(outputs)}", field="requirement")
        if self.limit_is_length and self.output not in POSITION_OUTPUTS:
            raise RequirementError(f"{self.output} is not a position: expected an angle limit (e.g. '10 arcmin'), "
                                   f"found a length in {self.text!r}", field="requirement")


def parse_requirement(text: str, *, field: str = "requirement") -> Requirement:
    """Parse ``"OUTPUT <= VALUE @ TIME[, k sigma]"``.

    Raises
    ------
    RequirementError
        If the text does not have that form or a unit does not fit.

    Examples
    --------
    >>> r = parse_requirement("nav_error <= 1 nmi @ 1 h")
    >>> (r.output, r.limit, r.limit_is_length, r.time, r.sigma)
    ('nav_error', 1852.0, True, 3600.0, 1.0)
    """
    m = _PATTERN.match(text or "")
    if not m:
        raise RequirementError(f"expected 'OUTPUT <= VALUE @ TIME[, k sigma]' (e.g. 'nav_error <= 1 nmi @ 1 h'), "
                               f"found {text!r}", field=field)
    try:
        limit, unit = units.parse(m["value"], ("rad", "m"), field=field)
        time, _ = units.parse(m["time"], "s", field=field)
    except Exception as exc:  # UnitError -> RequirementError with the same message
        raise RequirementError(getattr(exc, "message", str(exc)) + f" in {text!r}", field=field) from None
    sigma = float(m["sigma"]) if m["sigma"] else 1.0
    if not limit > 0 or not sigma > 0 or time < 0:
        raise RequirementError(f"expected a positive limit, a positive sigma and a time >= 0, found {text!r}",
                               field=field)
    return Requirement(output=m["output"], limit=limit, limit_is_length=(unit == "m"), time=time, sigma=sigma,
                       text=" ".join(text.split()))
