"""Provenance of a result: which errbudget, which model file, and the model as the engine used it.

Every JSON document a command prints carries a top-level ``"provenance"`` key
(:func:`with_provenance`), so a result can be reproduced and two results
compared (``errbudget diff``)::

    {"errbudget_version": "0.1.0",
     "model_path": "models/type1-paper.toml",
     "model_sha256": "<64 hex digits of the file's bytes as read>",
     "resolved_model": {...}}

``resolved_model`` (:func:`resolved_model`) is plain JSON in SI: every
parameter of every section and every source as the engine used it (defaults
filled in, a pendulum given as mass and displacement reduced to its unbalance
m h, a float torque in N m divided by H), with the SI unit of each number in
``"units"``. :func:`resolved_toml` writes it back as a model file which loads
to the same numbers, bit for bit (``repr`` of every float, SI units, which
:func:`errbudget.units.parse` converts with a factor of exactly 1).
"""

from __future__ import annotations

import json
import math
from dataclasses import fields

from . import version
from .model.alignment import ALIGNMENT_KEYS
from .errors import InputError
from .model.earth import WGS84_DERIVED
from .model.modelfile import loads, source_units
from .model.schema import SCHEMA
from .plant.kinematics import MOTION_KEYS

#: Sections of :class:`~errbudget.model.parameters.Model` written as ``[section]`` tables, in file order.
SECTIONS = ("earth", "pendulum", "tuning", "gyro", "platform")


def _si_unit(key) -> str:
    """The SI unit a :class:`~errbudget.model.schema.Key`'s value is stored in ("" dimensionless)."""
    return key.units[0] if key.units else ""


def _number(x) -> float | None:
    return None if x is None else float(x)


def resolved_model(model) -> dict:
    """The model as the engine uses it, as plain JSON (SI numbers, strings, lists, dicts).

    Parameters
    ----------
    model : Model

    Returns
    -------
    dict
        ``name``, ``mechanisation``, ``description``; one dict per section of
        :data:`SECTIONS` (key -> SI number, or string for a choice); ``sources``
        (name, acts_on, kind, axis, value SI, correlation_time s, unit of value);
        ``alignment``, ``motion``, ``legs`` (a list, SI numbers) and ``requirements`` when the model has them;
        ``units``: ``"section.key"`` -> SI unit of every number above; ``file_units``:
        ``"section.key"`` or ``"sources.NAME.value"`` -> {``unit`` as the model file writes it,
        ``si_per_unit``} for the values given with a unit (``errbudget diff`` shows them so).
    """

    out: dict = {"name": model.name, "mechanisation": model.mechanisation, "description": model.description}
    unit_of: dict[str, str] = {}
    for sec in SECTIONS:
        obj = getattr(model, sec)
        names = {f.name for f in fields(obj)}
        table = {}
        for key, spec in SCHEMA[sec].items():
            if key not in names:        # mass, displacement, radius_of_gyration: reduced by the loader
                continue
            value = getattr(obj, key)
            if value is None:           # a default computed by the engine (the tuned float spring)
                continue
            if spec.units:
                table[key] = float(value)
                unit_of[f"{sec}.{key}"] = _si_unit(spec)
            else:
                table[key] = value
        out[sec] = table
    sources = []
    for s in model.sources:
        entry = {"name": s.name, "acts_on": s.acts_on, "kind": s.kind}
        if s.axis:
            entry["axis"] = s.axis
        if getattr(s, "force_axis", None):
            entry["force_axis"] = s.force_axis
        entry["value"] = float(s.value)
        entry["value_unit"] = source_units(s.acts_on, s.kind)[0]
        if s.correlation_time is not None:
            entry["correlation_time"] = float(s.correlation_time)
            entry["correlation_time_unit"] = "s"
        sources.append(entry)
    out["sources"] = sources
    for name, (table, units_) in _extra_sections(model).items():
        out[name] = table
        unit_of.update({f"{name}.{k}": u for k, u in units_.items()})
    legs = model.extra.get("legs") or ()
    if legs:     # each leg: key -> SI number (s, m/s, rad, m); the last may have no duration
        out["legs"] = [{k: float(v) for k, v in (("duration", leg.duration), ("speed", leg.speed),
                                                  ("course", leg.course), ("height", leg.height)) if v is not None}
                       for leg in legs]
    requirements = model.extra.get("requirements") or ()
    if requirements:
        out["requirements"] = [_requirement(r) for r in requirements]
    out["units"] = unit_of
    file_units = {k: {"unit": u, "si_per_unit": float(scale)} for k, (u, scale) in model.file_units.items()}
    file_units.update({f"sources.{s.name}.value": {"unit": s.unit, "si_per_unit": float(s.unit_scale)}
                       for s in model.sources if s.unit})
    if file_units:
        out["file_units"] = file_units
    return out


def _extra_sections(model) -> dict[str, tuple[dict, dict]]:
    """``[alignment]``, ``[output]`` and ``[motion]`` as (key -> SI value, key -> SI unit), when the model has them."""
    out = {}
    alignment = model.extra.get("alignment")
    if alignment is not None:

        table, unit_of = {}, {}
        for key, spec in ALIGNMENT_KEYS.items():
            value = getattr(alignment, key)
            if spec.units:
                table[key], unit_of[key] = float(value), _si_unit(spec)
            else:
                table[key] = value
        out["alignment"] = (table, unit_of)
    output = model.extra.get("output")
    if output is not None:      # the model's own output times, s
        table = ({"times": [float(t) for t in output.times]} if output.times is not None
                 else {"every": float(output.every), "until": float(output.until)})
        out["output"] = (table, dict.fromkeys(table, "s"))
    motion = model.extra.get("motion")
    if motion is not None:

        out["motion"] = ({k: float(getattr(motion, k)) for k in MOTION_KEYS},
                         {k: MOTION_KEYS[k].units[0] for k in MOTION_KEYS})
    return out


def _requirement(r) -> dict:
    entry = {"output": r.output, "statistic": r.statistic, "limit": float(r.limit), "limit_unit": r.si_unit,
             "time": float(r.time), "time_unit": "s", "sigma": float(r.sigma)}
    if r.window:   # over start..time
        entry["start"] = float(r.start)
    if r.text:
        entry["text"] = r.text
    return entry


def provenance(model) -> dict:
    """The provenance of a result computed from ``model`` (None: a result of no model, e.g. the report's tables).

    Returns
    -------
    dict
        ``errbudget_version``, ``model_path``, ``model_sha256`` (SHA-256 of the
        model file's bytes as read, :attr:`Model.sha256`) and ``resolved_model``
        (:func:`resolved_model`); the last three None without a model.
    """
    if model is None:
        return {"errbudget_version": version(), "model_path": None, "model_sha256": None, "resolved_model": None}
    return {"errbudget_version": version(), "model_path": model.path, "model_sha256": model.sha256 or None,
            "resolved_model": resolved_model(model)}


def with_provenance(document: dict, model) -> dict:
    """``document`` with a top-level ``"provenance"`` key (:func:`provenance`), added last.

    The one way a command's JSON gets its provenance.
    """
    return {**document, "provenance": provenance(model)}


# --------------------------------------------------------------------------- back to a model file

def _toml_string(text: str) -> str:
    return json.dumps(text, ensure_ascii=False)   # a JSON string is a TOML basic string


def _quantity(value: float, unit: str) -> str:
    """``value`` (SI) as a model file writes it: a bare number when dimensionless, else ``"repr unit"``."""
    if not math.isfinite(value):

        raise InputError(f"expected a finite value, found {value!r}", field="resolved_model")
    return repr(float(value)) if not unit else _toml_string(f"{float(value)!r} {unit}")


def _value(value, unit: str | None) -> str:
    if isinstance(value, str):
        return _toml_string(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_quantity(v, unit or "") for v in value) + "]"
    return _quantity(value, unit or "")


def resolved_toml(resolved: dict) -> str:
    """A model file (TOML text) that loads to the model of ``resolved`` (:func:`resolved_model`).

    Every number is written as ``repr`` in its SI unit, so loading the text
    gives back the same floats.

    Raises
    ------
    InputError
        If ``resolved`` is not a resolved model (a missing key).

    Examples
    --------
    >>> from errbudget.model.modelfile import load_default, loads
    >>> m = load_default()
    >>> again = loads(resolved_toml(resolved_model(m)))
    >>> [s.value for s in again.sources] == [s.value for s in m.sources]
    True
    """

    try:
        return _resolved_toml(resolved)
    except (KeyError, TypeError, AttributeError) as exc:
        raise InputError(f"expected a resolved model (provenance.resolved_model), missing or bad {exc}",
                         field="resolved_model") from None


def _resolved_toml(resolved: dict) -> str:
    unit_of = resolved.get("units", {})
    lines = [f"name = {_toml_string(resolved['name'])}", f"mechanisation = {_toml_string(resolved['mechanisation'])}",
             f"description = {_toml_string(resolved.get('description', ''))}"]
    for sec in (*SECTIONS, "motion", "alignment", "output"):
        if sec not in resolved:
            continue
        lines += ["", f"[{sec}]"]
        table = resolved[sec]
        if sec == "earth" and table.get("model") == "wgs84":    # derived from the ellipsoid: not given again
            table = {k: v for k, v in table.items() if k not in WGS84_DERIVED}
        lines += [f"{k} = {_value(v, unit_of.get(f'{sec}.{k}'))}" for k, v in table.items()]
    for s in resolved["sources"]:
        lines += ["", "[[sources]]", f"name = {_toml_string(s['name'])}", f"acts_on = {_toml_string(s['acts_on'])}",
                  f"kind = {_toml_string(s['kind'])}"]
        if s.get("axis"):
            lines.append(f"axis = {_toml_string(s['axis'])}")
        if s.get("force_axis"):
            lines.append(f"force_axis = {_toml_string(s['force_axis'])}")
        value = f"{float(s['value'])!r} {s['value_unit']}"
        lines.append(f"value = {_toml_string(value)}")
        if s.get("correlation_time") is not None:
            lines.append(f"correlation_time = {_quantity(s['correlation_time'], 's')}")
    leg_units = {"duration": "s", "speed": "m/s", "course": "rad", "height": "m"}
    for leg in resolved.get("legs", ()):
        lines += ["", "[[legs]]"] + [f"{k} = {_quantity(v, leg_units[k])}" for k, v in leg.items()]
    for r in resolved.get("requirements", ()):
        lines += ["", "[[requirements]]", f"output = {_toml_string(r['output'])}"]
        if r.get("statistic", "rms") not in ("rms", "RMS"):
            lines.append(f"statistic = {_toml_string(r['statistic'])}")
        window = f"{float(r.get('start', 0.0))!r} s..{float(r['time'])!r} s"
        when = (f"over = {_toml_string(window)}" if "start" in r else f"time = {_quantity(r['time'], r['time_unit'])}")
        lines += [f"limit = {_quantity(r['limit'], r['limit_unit'])}", when, f"sigma = {float(r['sigma'])!r}"]
    return "\n".join(lines) + "\n"


def model_of_document(document: dict, *, source: str = "<json>"):
    """The model recorded in a JSON output's provenance, loaded back (:func:`resolved_toml`).

    Raises
    ------
    InputError
        If ``document`` has no ``provenance.resolved_model``.
    """

    resolved = (document.get("provenance") or {}).get("resolved_model") if isinstance(document, dict) else None
    if not isinstance(resolved, dict):
        raise InputError("expected an errbudget JSON output with provenance.resolved_model", source=source)
    return loads(resolved_toml(resolved), source=source)
