"""Units at the edges: the one pint registry and every alias errbudget accepts.

Inside errbudget every number is an SI float (radians for angles). Strings with
units, such as ``"0.01 deg/h"``, ``"0.001 deg/sqrt(h)"``, ``"1 dyn*cm"`` or
``"5 arcsec"``, are turned into SI floats here and nowhere else; display units are
turned back here too (:func:`convert`).

Angles are a dimension
----------------------
pint treats the radian as dimensionless, so ``"1 Hz"`` would pass as a drift
rate. errbudget loads pint's own definitions with one change — ``radian`` becomes
the base unit of a dimension ``[angle]`` — so degrees, arc seconds and
revolutions carry ``[angle]`` and hertz does not.

Aliases
-------
``sqrt(X)`` and ``√X`` are rewritten as ``(X)**0.5`` before parsing (pint does not
parse ``sqrt``), ``^`` is a power, ``h`` is the hour, ``nmi`` the nautical mile,
``dyn`` the dyne, ``g0`` the standard gravity (9.80665 m/s²), ``ppm`` 1e-6, and
``meru`` the milli-Earth-rate unit (7.2921e-8 rad/s), ``dph`` the degree per
hour.

Datasheet spellings
-------------------
``rt-X``, ``rtX`` and ``rt X`` (``deg/rt-hr``, ``deg/hr/rtHz``) mean ``(X)**0.5``
like ``√X``; ``hr`` is the hour. pint's ``g``, ``mg``, ``ug``, ``µg`` and ``μg``
are the gram and its fractions; where the field expects an acceleration (its
expected unit has the length in the numerator: ``m/s**2``, a root PSD
``(m/s**2)*s**0.5`` …) and the text read with grams does not fit, they are read
as the standard gravity and its fractions (``"20 ug"`` = 20 ``ug0``). Anywhere
else a gram where a ``g0`` would fit is refused with a hint: a drift coefficient
``"0.01 deg/h/g"`` is refused and the message says to write
``"0.01 deg/h/g0"`` (:func:`parse`). ``docs/model-file.md`` lists every spelling.
"""

from __future__ import annotations

import functools
import math
import pathlib
import re
import sys
from typing import Iterable

from .errors import UnitError
from .units_cache import (  # noqa: F401  (re-exported: the cache policy lives in units_cache)
    CACHE_ENV,
    PARSED_CACHE_SIZE,
    cached_registry,
    default_cache_dir,
    ParsedCache,
)

_EXTRA_DEFINITIONS = [
    "g0 = 9.80665 * meter / second ** 2",
    "meru = 7.2921e-8 * radian / second",
    "dph = degree / hour",
]

#: A number and the unit text after it, the one pattern for splitting ``"30 arcsec"``:
#: groups ``number`` (``"30"``) and ``unit`` (``"arcsec"``, ``""`` for a plain number).
NUMBER_UNIT = re.compile(r"^\s*(?P<number>[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(?P<unit>.*?)\s*$")

_SQRT_CALL = re.compile(r"(?:sqrt|√)\s*\(")
_SQRT_SYMBOL = re.compile(r"√\s*([A-Za-z_µμ][A-Za-z_0-9µμ]*)")
#: The datasheet root ``rt-hr``, ``rtHz``, ``rt h``: ``rt`` not inside a word, then a unit name.
_RT_SYMBOL = re.compile(r"(?<![A-Za-z_0-9µμ])rt[-\s]?\s*([A-Za-z_µμ][A-Za-z_0-9µμ]*)")
#: A gram or a gram fraction as a whole unit word (``g``, ``mg``, ``ug``, ``µg``, ``μg``, ``microg``, ``millig``).
_GRAM_WORD = re.compile(r"(?<![A-Za-z_0-9µμ])(micro|milli|µ|μ|u|m)?g(?![A-Za-z_0-9µμ])")


def _import_pint():
    """Import pint without its eager import of dask.

    pint imports ``dask.base`` at import time whenever dask is installed (to
    recognise dask arrays), about a third of its import time; errbudget never
    puts a dask array in a quantity. If dask is not imported yet, it is hidden
    for the duration of pint's import (``sys.modules[name] = None`` makes
    ``find_spec`` and ``import`` see no such module) and unhidden afterwards, so
    a later ``import dask`` works as usual.
    """
    if "pint" in sys.modules or "dask" in sys.modules:
        import pint

        return pint
    sys.modules["dask"] = None
    try:
        import pint
    finally:
        if sys.modules.get("dask", 0) is None:
            del sys.modules["dask"]
    return pint


def _definitions(pint) -> str:
    """pint's own definitions, ``radian`` the base unit of ``[angle]``, constants inlined, our extras appended."""
    here = pathlib.Path(pint.__file__).parent
    text = (here / "default_en.txt").read_text(encoding="utf-8")
    if "radian = [] = rad" not in text or "@import constants_en.txt" not in text:  # pragma: no cover
        raise RuntimeError("unsupported pint definitions file; cannot make angle a dimension")
    text = text.replace("radian = [] = rad", "radian = [angle] = rad")
    text = text.replace("@import constants_en.txt", (here / "constants_en.txt").read_text(encoding="utf-8"))
    return text + "\n" + "\n".join(d for d in _EXTRA_DEFINITIONS if not _defines(text, d.split("=")[0].strip())) + "\n"


def _defines(text: str, name: str) -> bool:
    """Whether pint's definitions ``text`` already name ``name`` (a unit or an alias: pint 0.25 has ``g0``)."""
    return re.search(rf"(?m)(?:^|=)[ \t]*{re.escape(name)}[ \t]*(?:=|#|$)", text) is not None


def build_registry(cache_dir: pathlib.Path | str | None = None):
    """Build the errbudget registry, through pint's disk cache in ``cache_dir`` when given.

    Parsing pint's definitions costs about 0.1 s; pint can keep the parsed
    definitions as pickles in a folder (``cache_folder``). The cache is
    filled in a private temporary folder and its files are renamed into
    ``cache_dir/pint-<version>-<hash>/`` one by one (a rename is atomic), the
    manifest last, so that concurrent first runs never read a partial file.
    A cache is used only when its manifest lists files that all exist. Any
    failure — an unwritable or read-only folder, a corrupt file — falls back
    to parsing without a cache; the result is the same registry either way.

    Parameters
    ----------
    cache_dir : path, optional
        Folder of the cache; None builds without one.

    Returns
    -------
    pint.UnitRegistry
    """
    pint = _import_pint()
    text = _definitions(pint)
    if cache_dir is not None:
        try:
            return cached_registry(pint, text, pathlib.Path(cache_dir))
        except Exception:  # the cache is an optimisation only
            pass
    ureg = pint.UnitRegistry(None, cache_folder=None)
    ureg.load_definitions(text.splitlines())
    return ureg


@functools.lru_cache(maxsize=1)
def registry():
    """The errbudget pint registry (built once per process, its parse cached across processes).

    Returns
    -------
    pint.UnitRegistry
        pint's default definitions with ``radian`` as the base unit of ``[angle]``.
        The parsed definitions are cached in the user cache folder (or
        ``$ERRBUDGET_CACHE_DIR``; set it empty for no cache), see
        :func:`build_registry`.
    """
    return build_registry(default_cache_dir())


_PARSED = ParsedCache()


def _rewrite_sqrt(text: str) -> str:
    """Rewrite ``sqrt(X)``/``√(X)`` as ``(X)**0.5`` and ``√X`` as ``(X)**0.5``."""
    out = text
    while True:
        m = _SQRT_CALL.search(out)
        if not m:
            break
        depth, i = 1, m.end()
        while i < len(out) and depth:
            depth += {"(": 1, ")": -1}.get(out[i], 0)
            i += 1
        if depth:
            raise UnitError(f"unbalanced parenthesis in {text!r}")
        out = out[: m.start()] + "(" + out[m.end() : i - 1] + ")**0.5" + out[i:]
    out = _RT_SYMBOL.sub(r"(\1)**0.5", out)
    return _SQRT_SYMBOL.sub(r"(\1)**0.5", out).replace("^", "**")


def gravity_spelling(text: str) -> str | None:
    """``text`` with every gram word (``g``, ``mg``, ``ug``, ``µg`` …) made a fraction of ``g0``; None if it has none.

    Examples
    --------
    >>> gravity_spelling("20 ug")
    '20 ug0'
    >>> gravity_spelling("0.01 deg/h/g")
    '0.01 deg/h/g0'
    >>> gravity_spelling("1 kg") is None
    True
    """
    out, count = _GRAM_WORD.subn(lambda m: f"{m.group(1) or ''}g0", text)
    return out if count else None


def quantity(text: str):
    """Parse ``text`` into a pint Quantity of the errbudget registry.

    Parsed texts are cached (pint's parser costs about a millisecond per
    quantity and model files repeat the same strings); treat the result as
    read-only.

    Raises
    ------
    UnitError
        If the text is not a number followed by a known unit expression.
    """
    return _quantity(text)


@functools.lru_cache(maxsize=4096)
def _quantity(text: str):
    ureg = registry()
    try:
        q = ureg.Quantity(_rewrite_sqrt(text.strip()))
    except UnitError:
        raise
    except Exception as exc:  # pint raises several unrelated types
        raise UnitError(f"cannot read {text!r} as a quantity ({type(exc).__name__}: {exc})") from None
    if not hasattr(q, "magnitude"):
        q = ureg.Quantity(float(q))
    return q


@functools.lru_cache(maxsize=256)
def _unit_quantity(unit: str):
    """One ``unit`` (``""`` = dimensionless) as a Quantity, cached."""
    ureg = registry()
    return ureg.Quantity(1.0, unit) if unit else ureg.Quantity(1.0)


def _describe(units: Iterable[str]) -> str:
    units = list(units)
    return " or ".join(f"'{u}'" if u else "a plain number" for u in units)


def parse(value, expected: str | tuple[str, ...], *, field: str | None = None) -> tuple[float, str]:
    """Turn a value from a model file or an option into an SI float.

    Parameters
    ----------
    value : str or float or int
        A quantity string such as ``"0.01 deg/h"``; a bare number is accepted only
        when one of the expected units is dimensionless (``""``).
    expected : str or tuple of str
        SI units the value may have, e.g. ``("rad/s", "N*m")``; the first whose
        dimension matches is used. ``""`` means dimensionless.
    field : str, optional
        Dotted name of the field, used in error messages.

    Returns
    -------
    si_value : float
        The magnitude in the matched SI unit.
    unit : str
        The matched SI unit (an element of ``expected``).

    Raises
    ------
    UnitError
        If the value has no unit, an unknown unit or the wrong dimension.

    Examples
    --------
    >>> parse("0.01 deg/h", "rad/s")[0]  # doctest: +ELLIPSIS
    4.848...e-08
    """
    expected = (expected,) if isinstance(expected, str) else tuple(expected)
    if isinstance(value, bool):
        raise UnitError(f"expected {_describe(expected)}, found {value!r}", field=field)
    if isinstance(value, (int, float)):
        if "" in expected:
            if not math.isfinite(float(value)):
                raise UnitError(f"expected a finite value, found {value!r}", field=field)
            return float(value), ""
        raise UnitError(f"expected a quantity with a unit ({_describe(expected)}), found the bare number {value!r}",
                        field=field)
    if not isinstance(value, str):
        raise UnitError(f"expected a quantity string ({_describe(expected)}), found {value!r}", field=field)
    key = ("parse", value, tuple(expected))
    hit = _PARSED.get(key)
    if hit is not None:
        return hit
    scaled = _parse_scaled(value, expected)
    if scaled is not None:
        return scaled
    si, unit = _parse_text(value, expected, field)
    _PARSED.put(key, si, unit)
    return si, unit


def _parse_scaled(value: str, expected: tuple[str, ...]) -> tuple[float, str] | None:
    """``<number> <unit>`` as the number times the SI value of ``1 <unit>``, the unit parsed once.

    A sweep of a thousand values (``"1 m/s,2 m/s,…"``) would otherwise pay pint's
    parser a thousand times and evict the parsed-value cache. Only for a
    multiplicative unit (pint converts ``x <unit>`` as ``x`` times the same factor,
    so the float is the one pint gives, as the tests check); ``None`` for anything
    else, which :func:`_parse_text` then reads (and words its errors).
    """
    m = NUMBER_UNIT.match(value)
    # white space between the number and a unit ("1.5e" or "2e3m" are left to pint's own reading)
    if m is None or not m.group("unit") or not value[m.end("number")].isspace():
        return None
    unit_text = m.group("unit")
    key = ("scale", unit_text, expected)   # the SI value of 1 unit_text, a multiplicative unit
    hit = _PARSED.get(key)
    if hit is None:
        one = f"1 {unit_text}"
        try:
            hit = _parse_text(one, expected, None)
        except UnitError:
            return None
        if not getattr(quantity(gravity_spelling(one) or one), "_is_multiplicative", False):
            return None
        _PARSED.put(key, *hit)
    si = float(m.group("number")) * hit[0]
    return (si, hit[1]) if math.isfinite(si) else None


def _parse_text(value: str, expected: tuple[str, ...], field: str | None) -> tuple[float, str]:
    """:func:`parse` of a string through pint (no disk cache)."""
    try:
        q = quantity(value)
    except UnitError as exc:
        raise UnitError(exc.message, field=field) from None
    hit = _match(q, expected, value, field)
    if hit is not None:
        return hit
    gravity = gravity_spelling(value)
    if gravity is not None:
        try:
            qg = quantity(gravity)
        except UnitError:
            qg = None
        if qg is not None:
            for unit in expected:
                if qg.dimensionality != _unit_quantity(unit).dimensionality:
                    continue
                if _is_acceleration_like(unit):   # "20 ug" where an acceleration is expected: micro-g0
                    return _match(qg, (unit,), value, field)
                raise UnitError(f"expected {_describe(expected)}, found {value!r}: pint's 'g' is the gram; write "
                                f"{gravity!r} (g0 is the standard gravity, 9.80665 m/s^2)", field=field)
    if len(expected) == 1 and expected[0] and q.dimensionless:
        hint = "a unit is missing"
    else:
        hint = f"its dimension is {q.dimensionality}"
    raise UnitError(f"expected {_describe(expected)}, found {value!r} ({hint})", field=field)


def _match(q, expected: tuple[str, ...], value: str, field: str | None) -> tuple[float, str] | None:
    """``q`` in the first expected unit of its dimension (None if none fits)."""
    for unit in expected:
        target = _unit_quantity(unit)
        if q.dimensionality == target.dimensionality:
            si = float(q.to(target.units).magnitude)
            if not math.isfinite(si):
                raise UnitError(f"expected a finite value, found {value!r}", field=field)
            return si, unit
    return None


def _is_acceleration_like(unit: str) -> bool:
    """Whether ``unit`` has the length in the numerator and no mass or angle (m/s**2, (m/s**2)*s**0.5 …).

    There a gram word (``"20 ug"``) is read as a fraction of ``g0``; elsewhere
    (a drift coefficient ``rad/s/(m/s**2)`` has the length in the denominator)
    it is refused with a hint.
    """
    dim = _unit_quantity(unit).dimensionality
    return dim.get("[length]", 0) > 0 and not dim.get("[mass]", 0) and not dim.get("[angle]", 0)


#: Longest time errbudget accepts anywhere (output times, metric windows,
#: correlation times, alignment durations), s: 1e7 s, about 116 days, so that
#: 30-day budgets work and a typo such as "1e300 s" is refused before any
#: array is allocated.
MAX_TIME = 1e7


def parse_time(value, *, field: str | None = None, allow_zero: bool = True) -> float:
    """A time with a unit (``"1 h"``, ``"600s"``) → seconds, checked to be in ``[0, MAX_TIME]``.

    Raises
    ------
    UnitError
        If the value is not a time, is negative (or zero when ``allow_zero`` is
        False), or is longer than :data:`MAX_TIME`.

    Examples
    --------
    >>> parse_time("2 h")
    7200.0
    """
    seconds, _ = parse(value.strip() if isinstance(value, str) else value, "s", field=field)
    check_time(seconds, field=field, found=value, allow_zero=allow_zero)
    return seconds


def check_time(seconds: float, *, field: str | None = None, found=None, allow_zero: bool = True) -> None:
    """Raise :class:`UnitError` unless ``seconds`` is finite and in ``[0, MAX_TIME]`` (``(0, MAX_TIME]``)."""
    shown = f"{seconds!r} s" if found is None else repr(found)
    low_ok = seconds >= 0 if allow_zero else seconds > 0
    if not (math.isfinite(seconds) and low_ok and seconds <= MAX_TIME):
        low = "0 s" if allow_zero else "more than 0 s"
        raise UnitError(f"expected a time from {low} to {MAX_TIME:g} s (about 116 days), found {shown}", field=field)


def convert(value: float, from_unit: str, to_unit: str) -> float:
    """Convert an SI float to a display unit, e.g. ``convert(x, "rad", "arcsec")``."""
    ureg = registry()
    return float(ureg.Quantity(value, from_unit or "").to(to_unit or "").magnitude)


@functools.lru_cache(maxsize=256)
def factor(from_unit: str, to_unit: str) -> float:
    """The number that turns a value in ``from_unit`` into ``to_unit``.

    The one place a conversion factor is made: ``factor("rad", "arcsec")`` is
    206264.806..., ``factor("deg/h", "rad/s")`` is π/648000. Cached, so a
    vectorised caller multiplies an array by it instead of converting each
    value through pint.

    Parameters
    ----------
    from_unit, to_unit : str
        Units pint understands after errbudget's aliases (``""`` is a plain number).

    Returns
    -------
    float

    Raises
    ------
    UnitError
        If the units are unknown or of different dimensions.

    Examples
    --------
    >>> round(factor("rad", "arcsec"), 3)
    206264.806
    """
    key = ("factor", from_unit, (to_unit,))
    hit = _PARSED.get(key)
    if hit is not None:
        return hit[0]
    try:
        value = float(_unit_quantity(_rewrite_sqrt(from_unit)).to(_unit_quantity(_rewrite_sqrt(to_unit))).magnitude)
    except Exception as exc:  # pint raises several unrelated types
        raise UnitError(f"cannot convert {from_unit!r} to {to_unit!r}: {exc}") from None
    _PARSED.put(key, value, "")
    return value
