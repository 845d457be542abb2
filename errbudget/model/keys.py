"""Model parameters addressed by dotted keys: ``tuning.mistuning``, ``sources.<name>.value`` …

Sweeps (``--vary``) and allocation (``--param``) change one number of a model
at a time. This module names those numbers, reads them in SI and in a display
unit, parses a value with units for them, and returns a validated copy of a
model with one of them changed; a swept parameter is a :class:`Vary` (``KEY=V1,V2,...``, :func:`parse_vary`).

Keys
----
``<section>.<field>``
    A numeric field of a fixed model-file section (:data:`errbudget.model.modelfile.SCHEMA`)
    that the model stores: ``earth.gravity``, ``pendulum.unbalance``,
    ``pendulum.moment_of_inertia``, ``tuning.mistuning``, ``tuning.lag``,
    ``gyro.angular_momentum``, ``platform.bandwidth`` … The display unit is the
    SI unit of the schema (degrees for ``earth.latitude``).
``sources.<name>.value`` / ``sources.<name>.correlation_time``
    A source's magnitude, displayed in the unit the model file used for it
    (:attr:`~errbudget.model.parameters.Source.unit`), or its correlation time (s).
``motion.speed`` / ``motion.course`` / ``motion.height``
    The vehicle's ``[motion]`` of a three-axis model (m/s, deg, m; at rest when the file has none):
    a sweep over speed or course rebuilds the plant at each point.
``fixes.interval`` / ``fixes.sd`` (or ``fixes[i].…``)
    A ``[[fixes]]`` entry's interval (s) or noise SD (its unit as written), the model's only entry
    or entry *i* (:mod:`errbudget.model.fixes`). A fix whose start was one interval keeps starting
    one interval after t = 0 when the interval changes.

A changed float-torque magnitude given as a torque (N m) is divided by the
gyro's angular momentum H, as the model file does; changing ``gyro.angular_momentum``
afterwards does not convert sources already loaded.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, replace

from .. import units
from ..errors import InputError, ModelError, excerpt
from ..plant.kinematics import MOTION_KEYS, motion_of
from .earth import WGS84_DERIVED
from .fixes import FIX_KEYS, SD_ANGLE, SD_LENGTH, model_fixes
from .modelfile import (
    SCHEMA,
    SOURCE_KEYS,
    check_model,
    check_ranges,
    check_source_value,
    check_tunable,
    check_value,
    source_units,
    source_value,
)
from .parameters import THREE_AXIS, Model

#: Display units that differ from the schema's SI unit.
_DISPLAY = {"earth.latitude": ("deg", units.factor("deg", "rad")), "motion.course": ("deg", units.factor("deg", "rad"))}
#: Pendulum keys the model file accepts but the model does not store.
_DERIVED = {"pendulum.mass", "pendulum.displacement", "pendulum.radius_of_gyration"}


@dataclass(frozen=True)
class ParamKey:
    """One addressable model parameter.

    Attributes
    ----------
    key : str
        The dotted key, normalised (``"tuning.mistuning"``, ``"sources.velocity step.value"``).
    section : str
        ``"earth"``, ``"pendulum"``, ``"tuning"``, ``"gyro"``, ``"platform"`` or ``"sources"``.
    name : str
        The field name, or the source name for ``sources`` keys.
    field : str
        The field name (``"value"`` or ``"correlation_time"`` for sources).
    si_units : tuple of str
        SI units a value may be given in (``""`` = plain number).
    unit : str
        Display unit (``""`` for a plain number).
    unit_scale : float
        SI value of one display unit.
    """

    key: str
    section: str
    name: str
    field: str
    si_units: tuple[str, ...]
    unit: str
    unit_scale: float

    @property
    def snake(self) -> str:
        """The key as a snake_case column name: ``sources.velocity step.value`` -> ``sources_velocity_step_value``."""
        out = "".join(ch if ch.isalnum() else "_" for ch in self.key.lower())
        while "__" in out:
            out = out.replace("__", "_")
        return out.strip("_")


def _schema():

    return SCHEMA


def _earth_derived(model: Model, section: str, name: str) -> bool:
    """Whether ``section.name`` is a value the model's Earth model derives (wgs84: radius, gravity, ellipticity)."""
    return section == "earth" and name in WGS84_DERIVED and model.earth.model == "wgs84"


def _has_motion(model: Model) -> bool:
    """Whether the model's mechanisation takes a ``[motion]`` (three-axis models)."""
    return model.mechanisation in THREE_AXIS


def parameter_keys(model: Model) -> tuple[str, ...]:
    """Every key :func:`resolve_key` accepts for ``model``."""
    keys = [f"{sec}.{k}" for sec, table in _schema().items() for k, spec in table.items()
            if spec.units and f"{sec}.{k}" not in _DERIVED and not _earth_derived(model, sec, k)]
    if _has_motion(model):

        keys += [f"motion.{k}" for k in MOTION_KEYS]
    for s in model.sources:
        keys.append(f"sources.{s.name}.value")
        if s.kind == "gauss_markov":
            keys.append(f"sources.{s.name}.correlation_time")
    if model.extra.get("fixes"):
        keys += fix_keys(model)
    return tuple(keys)


def resolve_key(model: Model, key: str) -> ParamKey:
    """The :class:`ParamKey` for a dotted key.

    Raises
    ------
    InputError
        If ``model`` has no such numeric parameter.

    Examples
    --------
    >>> from errbudget.model.modelfile import load_default
    >>> resolve_key(load_default(), "tuning.lag").unit
    's'
    """
    units.check_text(str(key), field="key", what="a parameter key")
    text = " ".join(str(key).split())
    if text.startswith("fixes"):
        return fix_key(model, text)
    if text.startswith("sources."):
        for fld in ("value", "correlation_time"):
            if text.endswith("." + fld):
                name = text[len("sources."):-len(fld) - 1]
                try:
                    source = model.source(name)
                except KeyError:
                    raise InputError(f"no source {excerpt(name)} in model {model.name!r}; expected one of "
                                     f"{', '.join(repr(s.name) for s in model.sources)}", field=text) from None
                if fld == "value":

                    return ParamKey(text, "sources", name, fld, source_units(source.acts_on, source.kind),
                                    source.unit, source.unit_scale)
                if source.kind != "gauss_markov":
                    raise InputError(f"source {name!r} is {source.kind}; only gauss_markov sources have a "
                                     "correlation_time", field=text)
                return ParamKey(text, "sources", name, fld, ("s",), "s", 1.0)
        raise InputError("expected sources.<name>.value or sources.<name>.correlation_time", field=text)
    section, _, name = text.partition(".")
    if section == "motion":

        if not _has_motion(model):
            raise InputError(f"a single-axis model ({model.mechanisation}) has no [motion]; motion.speed, "
                             "motion.course and motion.height are three-axis parameters", field=text)
        if name not in MOTION_KEYS:
            raise InputError(f"unknown parameter; expected one of {', '.join(parameter_keys(model))}", field=text)
        si = MOTION_KEYS[name].units[0]
        unit, scale = _DISPLAY.get(text, (si, 1.0))
        return ParamKey(text, section, name, name, (si,), unit, scale)
    schema = _schema()
    if section not in schema or name not in schema[section]:
        raise InputError(f"unknown parameter; expected one of {', '.join(parameter_keys(model))}", field=text)
    if text in _DERIVED:
        raise InputError("the model stores pendulum.unbalance and pendulum.moment_of_inertia; vary those",
                         field=text)
    spec = schema[section][name]
    if _earth_derived(model, section, name):
        raise InputError(f"model {model.name!r} has earth.model = 'wgs84', which derives earth.radius, "
                         "earth.gravity and earth.ellipticity; vary earth.latitude, or use earth.model = 'sphere'",
                         field=text)
    if not spec.units:
        raise InputError("not a numeric parameter (it takes a string)", field=text)
    unit, scale = _DISPLAY.get(text, (spec.units[0], 1.0))
    return ParamKey(text, section, name, name, tuple(spec.units), unit, scale)


def get_value(model: Model, pk: ParamKey) -> float:
    """The parameter's current value, SI (``nan`` for an unset optional field such as ``gyro.float_spring``)."""
    if pk.section == "fixes":
        return fix_value(model, pk)
    if pk.section == "sources":
        value = getattr(model.source(pk.name), pk.field)
    elif pk.section == "motion":

        value = getattr(motion_of(model), pk.field)
    else:
        value = getattr(getattr(model, pk.section), pk.field)
    return float("nan") if value is None else float(value)


def parse_value(model: Model, pk: ParamKey, text) -> float:
    """A value for ``pk`` (a quantity string, or a plain number if dimensionless) → SI float.

    A value means exactly what the same text means in a model file: a source
    magnitude goes through :func:`errbudget.model.modelfile.source_value` (a float
    torque in N m is divided by H), and every value is checked against the
    range of its key.

    Raises
    ------
    InputError
        If the unit does not fit the parameter or the value is out of its range.
    """

    raw = text.strip() if isinstance(text, str) else text
    if pk.section == "fixes":
        return parse_fix_value(model, pk, raw)
    if pk.section == "sources" and pk.field == "value":
        source = model.source(pk.name)
        return source_value(model, source.acts_on, source.kind, raw, field=pk.key)[0]
    value, _ = units.parse(raw, pk.si_units, field=pk.key)
    if pk.section == "sources":
        check_value(SOURCE_KEYS[pk.field], value, pk.key, found=raw)
    elif pk.section == "motion":
        try:
            check_ranges(_set_motion(model, pk, value))   # the model file's checks of [motion]
        except ModelError as exc:
            raise ModelError(f"{exc.message} (given as {excerpt(raw)})", field=exc.field) from None
    else:
        check_value(SCHEMA[pk.section][pk.name], value, pk.key, found=raw)
    return value


def with_value(model: Model, pk: ParamKey, value: float, *, check: bool = True) -> Model:
    """A copy of ``model`` with parameter ``pk`` set to ``value`` (SI).

    Parameters
    ----------
    model : Model
        The model to change (not modified).
    pk : ParamKey
        The parameter (:func:`parse_key`).
    value : float
        Its new value, SI.
    check : bool
        Validate the changed model (sign constraints of the schema, m r h > J_P,
        stable loops) as the model file would.

    Raises
    ------
    InputError
        If the value is out of range or the changed model is invalid (e.g. an unstable loop).
    """
    return with_values(model, [(pk, value)], check=check)


def with_value_in_range(model: Model, pk: ParamKey, value: float) -> Model:
    """:func:`with_value` checking the value against its key's own range and sign only, not the whole model
    (a root search that lets the budget judge the loop's stability, but must not leave the key's range:
    a lag of 1e-9 s puts a pole at 1e17 rad/s, where no discretisation is exact).

    Raises
    ------
    InputError
        If the value is outside the key's range.
    """
    return _set(model, pk, float(value), check=True)


def with_values(model: Model, changes, *, check: bool = True) -> Model:
    """A copy of ``model`` with every ``(ParamKey, SI value)`` of ``changes`` applied, validated once at the end."""
    out = model
    changes = list(changes)
    for pk, value in changes:
        out = _set(out, pk, float(value), check=check)
    if check and changes:
        _check(out, [pk for pk, _ in changes])
    return out


def _set(model: Model, pk: ParamKey, value: float, *, check: bool) -> Model:
    if not math.isfinite(value):
        raise InputError(f"expected a finite value, found {excerpt(value)}", field=pk.key)
    if pk.section == "fixes":
        return with_fix_value(model, pk, value, check=check)
    if pk.section == "sources":
        source = model.source(pk.name)
        if check and pk.field == "correlation_time":
            check_value(SOURCE_KEYS["correlation_time"], value, pk.key)
        if check and pk.field == "value":
            check_source_value(model, source.acts_on, source.kind, value, field=pk.key)
        new = replace(source, **{pk.field: value})
        return model.with_sources(new if s.name == pk.name else s for s in model.sources)
    if pk.section == "motion":
        out = _set_motion(model, pk, value)
        if check:
            check_ranges(out)
        return out
    if check:
        check_value(_schema()[pk.section][pk.name], value, pk.key)
    section = replace(getattr(model, pk.section), **{pk.field: value})
    return replace(model, **{pk.section: section})


def _set_motion(model: Model, pk: ParamKey, value: float) -> Model:

    return replace(model, extra={**model.extra, "motion": replace(motion_of(model), **{pk.field: value})})


def _check(model: Model, keys) -> None:

    field = ", ".join(pk.key for pk in keys)
    check_tunable(model, field=field)
    try:
        check_model(model)
    except ModelError as exc:
        raise ModelError(f"{exc.message} (with {field} changed)", field=field) from None


def display(pk: ParamKey, value_si: float) -> float:
    """``value_si`` in the display unit of ``pk`` (to 15 significant digits, so 30 deg shows as 30)."""
    return shown(value_si, pk.unit_scale)


def shown(value_si: float, unit_scale: float) -> float:
    """``value_si / unit_scale`` rounded to 15 significant digits (undoes the round trip of a unit conversion)."""
    x = value_si / unit_scale
    return float(f"{x:.15g}") if math.isfinite(x) else x


@dataclass(frozen=True)
class Vary:
    """One swept parameter: its key and its values (SI)."""

    key: ParamKey
    values: tuple[float, ...]

    @property
    def column(self) -> str:
        """Column header, ``snake_case [unit]``."""
        return f"{self.key.snake} [{self.key.unit or '1'}]"


def parse_vary(model: Model, text: str) -> Vary:
    """``"KEY=V1,V2,..."`` → :class:`Vary` (values with units unless the parameter is dimensionless).

    Raises
    ------
    InputError
        Without ``=``, with no values, an unknown key or a value of the wrong unit.

    Examples
    --------
    >>> from errbudget.model.modelfile import load_default
    >>> parse_vary(load_default(), "tuning.lag=0.8 s,8 s").values
    (0.8, 8.0)
    """
    key, eq, values = str(text).partition("=")
    if not eq or not key.strip():
        raise InputError(f"expected KEY=V1,V2,... (e.g. 'tuning.mistuning=1e-3,1e-2'), found {excerpt(text)}",
                         field="vary")
    if "=" in values:   # "tuning.mistuning=1e-3=2": pint would read the value '1e-3=2' as 0.002
        raise InputError(f"expected one '=' in KEY=V1,V2,... (e.g. 'tuning.mistuning=1e-3,1e-2'), found "
                         f"{excerpt(text)}", field="vary")
    pk = resolve_key(model, key)
    parts = [p.strip() for p in values.split(",") if p.strip()]
    if not parts:
        raise InputError(f"expected at least one value after '=', found {excerpt(text)}", field=pk.key)
    return Vary(pk, tuple(parse_value(model, pk, p) for p in parts))


# ----------------------------------------------------------------------------- [[fixes]] keys

_KEY = re.compile(r"^fixes(?:\[(?P<index>\d+)\])?\.(?P<field>interval|sd)$")


def fix_key(model, text: str):
    """The :class:`errbudget.model.keys.ParamKey` of ``fixes[.i].interval|sd`` (``name`` = the index).

    Raises
    ------
    InputError
        If the model has no such fix, or several fixes and no index.
    """
    m = _KEY.match(text)
    fixes = model_fixes(model)
    if m is None:
        raise InputError("expected fixes.interval, fixes.sd, fixes[i].interval or fixes[i].sd", field=text)
    if not fixes:
        raise InputError(f"model {model.name!r} has no [[fixes]]", field=text)
    if m["index"] is None and len(fixes) > 1:
        raise InputError(f"the model has {len(fixes)} [[fixes]]; name one, e.g. fixes[0].{m['field']}", field=text)
    i = int(m["index"] or 0)
    if i >= len(fixes):
        raise InputError(f"expected an index below {len(fixes)}, found {i}", field=text)
    fix = fixes[i]
    if m["field"] == "interval":
        return ParamKey(text, "fixes", str(i), "interval", ("s",), "s", 1.0)
    return ParamKey(text, "fixes", str(i), "sd", ("m",) if fix.sd_is_length else ("rad",), fix.sd_unit,
                    fix.sd_scale)


def fix_keys(model) -> tuple[str, ...]:
    """The fix keys of ``model`` (for the list of parameters)."""
    fixes = model_fixes(model)
    if len(fixes) == 1:
        return ("fixes.interval", "fixes.sd")
    return tuple(f"fixes[{i}].{f}" for i in range(len(fixes)) for f in ("interval", "sd"))


def fix_value(model, pk) -> float:
    """The parameter's current SI value."""
    return float(getattr(model_fixes(model)[int(pk.name)], pk.field))


def _check_fix(pk, value: float, found=None) -> None:
    if pk.field == "interval":
        check_value(FIX_KEYS["interval"], value, pk.key, found=found)
    else:
        check_value(SD_LENGTH if pk.si_units == ("m",) else SD_ANGLE, value, pk.key, found=found)


def parse_fix_value(model, pk, text) -> float:
    """A value for ``pk`` (``"45 min"``, ``"30 m"``) → SI, checked against the fix's ranges."""
    raw = text.strip() if isinstance(text, str) else text
    value = units.parse(raw, pk.si_units, field=pk.key)[0]
    _check_fix(pk, value, found=raw)
    return value


def with_fix_value(model, pk, value: float, *, check: bool = True):
    """A copy of ``model`` with the fix parameter set to ``value`` (SI)."""
    if check:
        _check_fix(pk, value)
    fixes = list(model_fixes(model))
    i = int(pk.name)
    fix = fixes[i]
    if pk.field == "interval":
        start = value if fix.start == fix.interval else fix.start
        fixes[i] = replace(fix, interval=value, start=start)
    else:
        fixes[i] = replace(fix, sd=value)
    return replace(model, extra={**model.extra, "fixes": tuple(fixes)})
