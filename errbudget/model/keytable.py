"""The one form of a model-file key table: ``name -> Key`` (unit, meaning, range, default).

Every section of a model file states its keys as a ``dict[str, Key]``: the fixed sections
(:data:`errbudget.model.schema.SCHEMA`), ``[[sources]]`` (:data:`~errbudget.model.schema.SOURCE_KEYS`),
``[[fixes]]`` (:data:`~errbudget.model.fixes.FIX_KEYS`), ``[alignment]``
(:data:`~errbudget.model.alignment.ALIGNMENT_KEYS`), ``[output]``
(:data:`~errbudget.model.output.OUTPUT_KEYS`), ``[[requirements]]``
(:data:`~errbudget.model.requirements.REQUIREMENT_KEYS`), ``[motion]``
(:data:`errbudget.plant.kinematics.MOTION_KEYS`) and ``[[legs]]`` (:data:`errbudget.plant.voyage.LEG_KEYS`).
An unknown key is refused by :func:`check_keys`. This module sits below the plant (which reads
``[motion]`` and ``[[legs]]``), beside the model in memory.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .. import units
from ..errors import InputError, ModelError, excerpt


@dataclass(frozen=True)
class Key:
    """One key of a model-file section.

    Attributes
    ----------
    units : tuple of str
        SI units the value may have (``""`` = plain number); empty for strings.
    doc : str
        What it means (one line).
    positive : bool
        Whether the value must be > 0 (``nonnegative`` allows 0).
    choices : tuple of str
        Allowed values of a string key.
    minimum, maximum : float or None
        The valid range, SI (inclusive unless ``exclusive``): outside it the
        model is not meaningful (the error model is linear, the Schuler loop
        must stay a Schuler loop) or the numerics are not well posed.
    zero_ok : bool
        Whether 0 is valid besides ``[minimum, maximum]`` (``tuning.lag = 0`` is no lag).
    exclusive : bool
        Whether the bounds themselves are invalid (``-1 < mistuning < 1``).
    display : tuple of (str, float)
        Unit and SI value of one unit used to state the range in messages (default the SI unit).
    default : str, float or None
        The default as a model file would write it (``"15 min"``), for sections
        whose defaults live in their schema (``[alignment]``); None elsewhere,
        where the dataclasses of :mod:`errbudget.model.parameters` hold them.
    """

    units: tuple[str, ...]
    doc: str
    positive: bool = False
    nonnegative: bool = False
    choices: tuple[str, ...] = ()
    minimum: float | None = None
    maximum: float | None = None
    zero_ok: bool = False
    exclusive: bool = False
    display: tuple[str, float] | None = None
    default: str | float | None = None

    def range_text(self, found=None) -> str:
        """The valid range in words, e.g. ``"1e+05 m .. 1e+08 m"``; first in the unit of ``found`` when that is a
        quantity in another unit (``"1e300 km"``: ``"100 km .. 1e+05 km (1e+05 m .. 1e+08 m)"``)."""
        unit, scale = self.display or ((self.units[0] if self.units else ""), 1.0)
        text = self._range_in(unit, scale)
        written = _written_unit(found, self.units)
        if written is not None and written[0] != unit:
            text = f"{self._range_in(*written)} ({text})"
        return f"0 or {text}" if self.zero_ok else text

    def _range_in(self, unit: str, scale: float) -> str:
        unit = f" {unit}" if unit else ""
        lo, hi = self.minimum / scale, self.maximum / scale
        return f"{lo:g} < value < {hi:g}{unit}" if self.exclusive else f"{lo:g}{unit} .. {hi:g}{unit}"

    def check_range(self, value: float, field: str, found=None) -> None:
        """Raise :class:`ModelError` unless ``value`` (SI) is finite and in the key's range."""
        shown = value if found is None else found
        if not math.isfinite(value):
            raise ModelError(f"expected a finite value, found {excerpt(shown)}", field=field)
        if self.minimum is None or (self.zero_ok and value == 0):
            return
        if self.exclusive:
            ok = self.minimum < value < self.maximum
        else:
            ok = self.minimum <= value <= self.maximum
        if not ok:
            raise ModelError(f"expected {self.range_text(shown)}, found {excerpt(shown)}", field=field)


def _written_unit(found, expected: tuple[str, ...]) -> tuple[str, float] | None:
    """The unit of a quantity text as written and the SI value of one of it (None for a number or a bad text)."""
    if not isinstance(found, str) or not expected:
        return None
    try:
        unit = units.split_quantity(found)[1]
        return (unit, units.parse(f"1 {unit}", expected)[0]) if unit else None
    except InputError:
        return None


def check_keys(table, keys, where: str, *, error: type[InputError] = ModelError) -> None:
    """Raise ``error`` naming ``where.KEY`` for the first key of ``table`` not in ``keys``.

    Parameters
    ----------
    table : mapping
        The raw TOML table.
    keys : mapping of str to Key
        The section's key table.
    where : str
        Dotted prefix of the field in the message (``""``: the key alone).
    error : type
        The error class (:class:`ModelError`; the requirements' own :class:`~errbudget.errors.RequirementError`).
    """
    for key in table:
        if key not in keys:
            raise error(f"unknown key; expected one of {', '.join(keys)}", field=f"{where}.{key}" if where else key)
