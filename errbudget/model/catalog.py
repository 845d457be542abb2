"""Parts catalogs: the grades a designer can buy for each error source (``errbudget optimize``).

A catalog is a TOML file with one ``[[parts]]`` table per part. A part is one
source of the model, or a group of sources that are one part (the three gyros of
one gyro model: one grade for all three)::

    [[parts]]
    name = "gyro bias"                       # a label for the tables
    sources = ["gyro bias x (equatorial)",   # default: [name], the source called name
               "gyro bias y (equatorial)", "gyro bias z (polar)"]
    grades = [
      { name = "tactical",   value = "0.01 deg/h",  cost = 12000 },
      { name = "navigation", value = "0.003 deg/h", cost = 40000, mass = 1.2, power = 8 },
    ]

(``[[parts.grades]]`` tables are the same TOML.) ``value`` is a magnitude in any
unit the model file takes for those sources, read by the model file's own
:func:`errbudget.model.source_values.source_value` (so ``"1e-5 N*m"`` on a float
torque is divided by H exactly as in a model file); ``cost`` is a number >= 0;
``mass`` and ``power`` are optional numbers >= 0 (in the catalog's own units,
summed over the chosen grades and reported, not optimised). Every grade of a part
must give the same columns. A source may belong to one part only.

Instead of grades a part may give a **cost curve** (the continuous mode), any magnitude
from ``min`` to ``max`` at the cost :math:`a (m/u)^{-b}` (a, b > 0; u the ``unit``)::

    [[parts]]
    name = "gyro unbalance"
    cost_curve = { a = 12, b = 1, unit = "0.01 deg/h", min = "0.001 deg/h", max = "0.1 deg/h" }

(``unit`` is a magnitude: ``"0.01 deg/h"`` means the cost is a at 0.01 deg/h.) Mass
and power columns need grades on every part.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass

from ..errors import InputError
from .files import read_text
from .source_values import source_value
from .parameters import Model

#: Keys of a ``[[parts]]`` table.
PART_KEYS = ("name", "sources", "grades", "cost_curve")
#: Keys of a cost curve.
CURVE_KEYS = ("a", "b", "unit", "min", "max")
#: Keys of one grade.
GRADE_KEYS = ("name", "value", "cost", "mass", "power")
#: The optional numeric columns of a grade besides its cost.
EXTRA_COLUMNS = ("mass", "power")


@dataclass(frozen=True)
class Grade:
    """One purchasable grade of a part.

    Attributes
    ----------
    name : str
        Its label (default ``"grade <i>"``).
    value : float
        The magnitude of every source of the part, SI (the source's model unit).
    text : str
        The magnitude as written (``"0.003 deg/h"``).
    cost : float
        Its cost (the catalog's currency), >= 0.
    extra : tuple of (str, float)
        The optional columns (``mass``, ``power``) it gives.
    """

    name: str
    value: float
    text: str
    cost: float
    extra: tuple[tuple[str, float], ...] = ()


@dataclass(frozen=True)
class CostCurve:
    """The cost ``a * (m / unit) ** -b`` of any magnitude m from ``min`` to ``max`` (SI)."""

    a: float
    b: float
    unit: float
    min: float
    max: float
    text: str = ""

    def cost(self, m: float) -> float:
        """The cost of magnitude ``m`` (SI)."""
        return self.a * (m / self.unit) ** -self.b


@dataclass(frozen=True)
class Part:
    """One part: the sources that take one grade together, and its grades (or its cost curve)."""

    name: str
    sources: tuple[str, ...]
    grades: tuple[Grade, ...]
    curve: CostCurve | None = None


@dataclass(frozen=True)
class Catalog:
    """A parsed parts catalog.

    Attributes
    ----------
    parts : tuple of Part
    path : str
        The file it came from (``"<catalog>"`` for one parsed from a dict).
    columns : tuple of str
        The optional columns every grade has (a subset of :data:`EXTRA_COLUMNS`).
    """

    parts: tuple[Part, ...]
    path: str = "<catalog>"
    columns: tuple[str, ...] = ()

    @property
    def continuous(self) -> bool:
        """Whether some part has a cost curve."""
        return any(p.curve is not None for p in self.parts)


def _number(raw, field: str, source: str) -> float:
    if isinstance(raw, bool) or not isinstance(raw, (int, float)) or not math.isfinite(raw) or raw < 0:
        raise InputError(f"expected a finite number >= 0, found {raw!r}", source=source, field=field)
    return float(raw)


def parse_catalog(raw: dict, model: Model, *, source: str = "<catalog>") -> Catalog:
    """A :class:`Catalog` from the parsed TOML ``raw`` for ``model``.

    Raises
    ------
    InputError
        Naming the file and the field (``parts[1].grades[0].value``), the expected and the found:
        for an unknown or missing key, a source the model lacks or listed twice, a magnitude in a
        unit the source does not take, a cost that is not a number >= 0, or grades with
        different columns.

    Examples
    --------
    >>> from errbudget.model.modelfile import load_default
    >>> c = parse_catalog({"parts": [{"name": "gyro unbalance", "grades": [
    ...     {"value": "0.01 deg/h", "cost": 1}, {"value": "0.003 deg/h", "cost": 3}]}]}, load_default())
    >>> c.parts[0].sources, [g.cost for g in c.parts[0].grades]
    (('gyro unbalance',), [1.0, 3.0])
    """
    if not isinstance(raw, dict):
        raise InputError("expected a TOML table", source=source, field="parts")
    for key in raw:
        if key != "parts":
            raise InputError("unknown key; expected [[parts]] tables only", source=source, field=key)
    parts_raw = raw.get("parts")
    if not isinstance(parts_raw, list) or not parts_raw or not all(isinstance(p, dict) for p in parts_raw):
        raise InputError("expected at least one [[parts]] table", source=source, field="parts")
    names = [s.name for s in model.sources]
    seen: dict[str, str] = {}
    part_names: set[str] = set()
    parts = []
    columns: tuple[str, ...] | None = None
    for i, p in enumerate(parts_raw):
        where = f"parts[{i}]"
        for key in p:
            if key not in PART_KEYS:
                raise InputError(f"unknown key; expected one of {', '.join(PART_KEYS)}", source=source,
                                 field=f"{where}.{key}")
        name = p.get("name")
        if not isinstance(name, str) or not name.strip():
            raise InputError(f"expected a part name (a string), found {name!r}", source=source, field=f"{where}.name")
        name = " ".join(name.split())
        if name in part_names:
            raise InputError(f"expected unique part names, found {name!r} twice", source=source,
                             field=f"{where}.name")
        part_names.add(name)
        srcs = p.get("sources", [name])
        if not isinstance(srcs, list) or not srcs or not all(isinstance(s, str) for s in srcs):
            raise InputError(f"expected a list of source names, found {srcs!r}", source=source,
                             field=f"{where}.sources")
        srcs = [" ".join(s.split()) for s in srcs]
        for s in srcs:
            if s not in names:
                raise InputError(f"no source {s!r} in model {model.name!r}; expected one of "
                                 f"{', '.join(repr(n) for n in names)}", source=source, field=f"{where}.sources")
            if s in seen:
                raise InputError(f"source {s!r} is already in part {seen[s]!r}; a source belongs to one part",
                                 source=source, field=f"{where}.sources")
            seen[s] = name
        if "cost_curve" in p:
            if "grades" in p:
                raise InputError("expected grades or a cost_curve, found both", source=source,
                                 field=f"{where}.cost_curve")
            parts.append(Part(name=name, sources=tuple(srcs), grades=(),
                              curve=_curve(p["cost_curve"], model, srcs, f"{where}.cost_curve", source)))
            continue
        grades_raw = p.get("grades")
        if not isinstance(grades_raw, list) or not grades_raw or not all(isinstance(g, dict) for g in grades_raw):
            raise InputError("expected at least one grade, e.g. grades = [{ value = \"0.01 deg/h\", cost = 1 }]",
                             source=source, field=f"{where}.grades")
        grades = []
        for j, g in enumerate(grades_raw):
            gw = f"{where}.grades[{j}]"
            for key in g:
                if key not in GRADE_KEYS:
                    raise InputError(f"unknown key; expected one of {', '.join(GRADE_KEYS)}", source=source,
                                     field=f"{gw}.{key}")
            for key in ("value", "cost"):
                if key not in g:
                    raise InputError(f"missing key {key!r}; expected value and cost (mass, power optional)",
                                     source=source, field=f"{gw}.{key}")
            gname = g.get("name", f"grade {j}")
            if not isinstance(gname, str) or not gname.strip():
                raise InputError(f"expected a string, found {gname!r}", source=source, field=f"{gw}.name")
            text = g["value"]
            value = _magnitude(model, srcs, text, f"{gw}.value", source)
            extra = tuple((c, _number(g[c], f"{gw}.{c}", source)) for c in EXTRA_COLUMNS if c in g)
            here = tuple(c for c, _ in extra)
            if columns is None:
                columns = here
            elif here != columns:
                raise InputError(f"expected the columns {', '.join(('cost',) + columns)} of the first grade, found "
                                 f"{', '.join(('cost',) + here)}", source=source, field=gw)
            grades.append(Grade(name=" ".join(gname.split()), value=value,
                                text=str(text), cost=_number(g["cost"], f"{gw}.cost", source), extra=extra))
        parts.append(Part(name=name, sources=tuple(srcs), grades=tuple(grades)))
    if columns and any(p.curve is not None for p in parts):
        raise InputError(f"the columns {', '.join(columns)} need grades on every part; a cost curve has none",
                         source=source, field="parts")
    return Catalog(parts=tuple(parts), path=source, columns=columns or ())


def _magnitude(model: Model, sources, text, field: str, source: str) -> float:
    """``text`` as the magnitude (SI) of every one of ``sources`` (the same for all of them)."""
    values = set()
    for s in sources:
        src = model.source(s)
        try:
            values.add(source_value(model, src.acts_on, src.kind, text, field=field)[0])
        except InputError as exc:
            raise InputError(f"{exc.message} (for source {s!r})", source=source, field=field) from None
    if len(values) != 1:
        raise InputError(f"{text!r} means different magnitudes for the sources {', '.join(map(repr, sources))}; "
                         "give a part sources of one kind and channel", source=source, field=field)
    return values.pop()


def _curve(raw, model: Model, sources, where: str, source: str) -> CostCurve:
    if not isinstance(raw, dict):
        raise InputError("expected a table { a = ..., b = ..., unit = ..., min = ..., max = ... }", source=source,
                         field=where)
    for key in raw:
        if key not in CURVE_KEYS:
            raise InputError(f"unknown key; expected {', '.join(CURVE_KEYS)}", source=source, field=f"{where}.{key}")
    for key in CURVE_KEYS:
        if key not in raw:
            raise InputError(f"missing key {key!r}; expected {', '.join(CURVE_KEYS)}", source=source,
                             field=f"{where}.{key}")
    a, b = (_number(raw[k], f"{where}.{k}", source) for k in ("a", "b"))
    for k, v in (("a", a), ("b", b)):
        if not v > 0:
            raise InputError(f"expected a number > 0, found {raw[k]!r}", source=source, field=f"{where}.{k}")
    unit, lo, hi = (_magnitude(model, sources, raw[k], f"{where}.{k}", source) for k in ("unit", "min", "max"))
    for k, v in (("unit", unit), ("min", lo)):
        if not v > 0:
            raise InputError(f"expected a magnitude > 0, found {raw[k]!r}", source=source, field=f"{where}.{k}")
    if not hi >= lo:
        raise InputError(f"expected max >= min ({raw['min']!r}), found {raw['max']!r}", source=source,
                         field=f"{where}.max")
    return CostCurve(a=a, b=b, unit=unit, min=lo, max=hi,
                     text=f"{a:g} * (m / {raw['unit']})^-{b:g}, {raw['min']} .. {raw['max']}")


def load_catalog(path, model: Model) -> Catalog:
    """Read and parse the catalog file ``path`` for ``model`` (:func:`parse_catalog`).

    Raises
    ------
    InputError
        If the file cannot be read, is not TOML, or is not a valid catalog.
    """
    text = read_text(path, what="catalog file")
    try:
        raw = tomllib.loads(text.removeprefix("\ufeff"))
    except (ValueError, RecursionError) as exc:   # TOMLDecodeError, or an integer of > 4300 digits
        raise InputError(f"not valid TOML ({exc})", source=str(path)) from None
    return parse_catalog(raw, model, source=str(path))
