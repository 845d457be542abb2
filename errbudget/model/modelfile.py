"""Model files (TOML) → validated SI :class:`~errbudget.model.parameters.Model`.

This is the only module that reads units from model files. Every key, its
expected dimension and its range is in :data:`errbudget.model.schema.SCHEMA`
(documented in ``docs/model-file.md``, which a test keeps in step with it);
reading a file safely and the shipped models are in :mod:`errbudget.model.files`. Any problem — a
missing key, an unknown key, a wrong unit, a negative mass, an unknown source
kind, an unstable loop — raises :class:`~errbudget.errors.InputError` whose
one-line message names the file, the key and what was expected.
"""

from __future__ import annotations

import contextlib
import functools
import math
import pathlib
import tomllib
from dataclasses import replace
from typing import Any, Callable

from .. import units
from ..errors import InputError, ModelError, ModelErrors, excerpt
from ..plant.mechanisation import acts_on_axes, build_plant, check_mechanisation
from ..plant.threeaxis import parse_motion
from ..plant.voyage import check_legs, parse_legs
from ..stochastic.sources import check_noise_stability, check_source
from .alignment import parse_alignment
from .earth import check_earth_section
from .fixes import parse_fixes_section
from .output import parse_output_section
from .requirements import parse_requirements_section
from .files import DEFAULT_MODEL, MAX_FILE_SIZE, read_text, read_text_hashed, sha256_hex, shipped_models
from .keytable import Key, check_keys
from .parameters import THREE_AXIS, Earth, Gyro, Model, Pendulum, Platform, Source, Tuning, output_choices
from .schema import (MAX_HEIGHT, MAX_LATITUDE, MAX_SPEED_FRACTION, SCHEMA, SOURCE_KEYS, SOURCE_LIMITS,
                     SOURCE_REFERENCE_TIME, check_value, defaults)
from .source_values import (ALTERNATIVE_UNITS, check_source_value, file_unit, source_limit, source_units,
                            source_value)

__all__ = ["DEFAULT_MODEL", "MAX_FILE_SIZE", "MAX_HEIGHT", "MAX_LATITUDE", "MAX_SPEED_FRACTION", "SCHEMA",
           "ALTERNATIVE_UNITS", "SOURCE_KEYS", "SOURCE_LIMITS", "SOURCE_REFERENCE_TIME", "SECTION_PARSERS", "Key", "check_model",
           "check_ranges", "check_source_value", "check_tunable", "check_value", "defaults", "from_dict", "load", "load_default",
           "loads", "notes", "unused_latitude", "read_text", "resolve", "shipped_models", "source_limit", "source_units",
           "source_value"]


#: Optional sections read by their own modules: name -> parser, which takes the raw TOML value and
#: ``field_prefix`` and returns the object stored in ``Model.extra[name]``.
SECTION_PARSERS: dict[str, Callable[..., Any]] = {
    "alignment": parse_alignment,
    "requirements": parse_requirements_section,
    "motion": parse_motion,
    "legs": parse_legs,
    "fixes": parse_fixes_section,
    "output": parse_output_section,
}

TOP_LEVEL = ("name", "mechanisation", "description", "sources", *SCHEMA)

def _value(key: Key, raw, field: str) -> float | str:
    if not key.units:
        if not isinstance(raw, str):
            raise ModelError(f"expected a string, found {excerpt(raw)}", field=field)
        units.check_text(raw, field=field, what="a name")
        if key.choices and raw not in key.choices:
            raise ModelError(f"expected one of {', '.join(repr(c) for c in key.choices)}, found {excerpt(raw)}",
                             field=field)
        return raw
    value, _ = units.parse(raw, key.units, field=field)
    check_value(key, value, field, found=raw)
    return value


def _pendulum(values: dict[str, Any]) -> Pendulum:
    out = {}
    if "unbalance" in values:
        if "mass" in values and "displacement" in values:
            raise ModelError("give either unbalance or mass and displacement, not both", field="pendulum.unbalance")
        out["unbalance"] = values["unbalance"]
    elif "displacement" in values:
        if "mass" not in values:
            raise ModelError("displacement needs mass (or give unbalance = m h)", field="pendulum.mass")
        out["unbalance"] = values["mass"] * values["displacement"]
    if "moment_of_inertia" in values and "radius_of_gyration" in values:
        raise ModelError("give either moment_of_inertia or radius_of_gyration, not both",
                         field="pendulum.radius_of_gyration")
    if "radius_of_gyration" in values:
        if "mass" not in values:
            raise ModelError("radius_of_gyration needs mass", field="pendulum.mass")
        out["moment_of_inertia"] = values["mass"] * values["radius_of_gyration"] ** 2
    elif "moment_of_inertia" in values:
        out["moment_of_inertia"] = values["moment_of_inertia"]
    return Pendulum(**out)


def _source(raw, index: int, model: Model, seen: set[str]) -> Source:
    where = f"sources[{index}]"
    if not isinstance(raw, dict):
        raise ModelError("expected a table [[sources]]", field=where)
    check_keys(raw, SOURCE_KEYS, where)
    for required in ("name", "acts_on", "kind", "value"):
        if required not in raw:
            raise ModelError(f"missing key {required!r}; expected name, acts_on, kind and value", field=f"{where}.{required}")
    name = _value(SOURCE_KEYS["name"], raw["name"], f"{where}.name")
    where = f"sources.{name}"
    if name in seen:
        raise ModelError("duplicate source name; expected every name once", field=f"{where}.name")
    seen.add(name)
    kind = _value(SOURCE_KEYS["kind"], raw["kind"], f"{where}.kind")
    acts_on = raw["acts_on"]
    if not isinstance(acts_on, str):
        raise ModelError(f"expected a string naming the channel, found {excerpt(acts_on)}", field=f"{where}.acts_on")
    axes = acts_on_axes(model.mechanisation)
    if acts_on not in axes:
        raise ModelError(f"expected one of {', '.join(repr(a) for a in axes)} for a {model.mechanisation} system, "
                         f"found {excerpt(acts_on)}", field=f"{where}.acts_on")
    axis = raw.get("axis")
    if axes[acts_on]:
        if axis is None:   # a three-axis source acts on one gyro or torquer axis: which one is not a default
            raise ModelError(f"missing key; a {acts_on} source of a {model.mechanisation} system needs axis = "
                             f"{' | '.join(repr(a) for a in axes[acts_on])} (one source per axis)",
                             field=f"{where}.axis")
        if axis not in axes[acts_on]:
            raise ModelError(f"expected axis {' | '.join(repr(a) for a in axes[acts_on])}, found {excerpt(axis)}",
                             field=f"{where}.axis")
    elif axis is not None:
        raise ModelError(f"a {model.mechanisation} source takes no axis, found {excerpt(axis)}", field=f"{where}.axis")
    if acts_on in ("velocity_step", "initial_tilt") and kind not in ("deterministic", "random_constant"):
        raise ModelError(f"a {acts_on} is a step: expected kind 'deterministic' or 'random_constant', found {excerpt(kind)}",
                         field=f"{where}.kind")
    force_axis = None
    if acts_on == "gyro_g_drift":
        if kind not in ("deterministic", "random_constant"):
            raise ModelError(f"a g-sensitive drift coefficient is a constant of the gyro: expected kind "
                             f"'deterministic' or 'random_constant', found {excerpt(kind)}", field=f"{where}.kind")
        if axes[acts_on]:
            force_axis = _value(SOURCE_KEYS["force_axis"], raw.get("force_axis", "z"), f"{where}.force_axis")
    if "force_axis" in raw and force_axis is None:
        raise ModelError("force_axis applies to three-axis gyro_g_drift sources only", field=f"{where}.force_axis")
    value, unit_text, scale = source_value(model, acts_on, kind, raw["value"], field=f"{where}.value")
    tau = None
    if kind == "gauss_markov":
        if "correlation_time" not in raw:
            raise ModelError("missing key; a gauss_markov source needs correlation_time (e.g. '1 h')",
                             field=f"{where}.correlation_time")
        tau = _value(SOURCE_KEYS["correlation_time"], raw["correlation_time"], f"{where}.correlation_time")
    elif "correlation_time" in raw:
        raise ModelError(f"correlation_time applies to gauss_markov sources only, this one is {kind!r}",
                         field=f"{where}.correlation_time")
    return Source(name=name, acts_on=acts_on, kind=kind, value=value, correlation_time=tau, axis=axis,
                  unit=unit_text, unit_scale=scale, force_axis=force_axis)


def _extra_section(name: str, raw) -> Any:
    return SECTION_PARSERS[name](raw, field_prefix=name)


def from_dict(raw: dict, *, source: str = "<model>") -> Model:
    """Build and validate a :class:`Model` from a parsed TOML document.

    Raises
    ------
    InputError
        With ``source`` as the file name in its message.
    """
    try:
        return _from_dict(raw, source)
    except InputError as exc:
        raise exc.with_source(source) from None


class _Collect:
    """The independent mistakes of one model file, gathered so that all are reported at once.

    ``with errors.check():`` keeps going after an :class:`InputError` (it is recorded);
    :meth:`raise_any` raises them together (:class:`~errbudget.errors.ModelErrors`, or the
    one error itself)."""

    def __init__(self):
        self.errors: list[InputError] = []

    @contextlib.contextmanager
    def check(self):
        try:
            yield
        except ModelErrors as exc:
            self.errors.extend(exc.errors)
        except InputError as exc:
            self.errors.append(exc)

    def raise_any(self) -> None:
        if len(self.errors) == 1:
            raise self.errors[0]
        if self.errors:
            raise ModelErrors(self.errors)


def _sections(raw: dict, errors: _Collect,
              written: dict[str, tuple[str, float]]) -> tuple[dict[str, dict[str, Any]], set[str]]:
    """Every ``[section]`` of :data:`SCHEMA`, key by key: a bad key is recorded and left out; also the
    names of the sections with a bad key (checks that combine their keys are then skipped). The unit
    of each good key given with one goes to ``written`` (:func:`file_unit`)."""
    out: dict[str, dict[str, Any]] = {}
    failed: set[str] = set()
    for name in SCHEMA:
        table = raw.get(name, {})
        out[name] = {}
        before = len(errors.errors)
        if not isinstance(table, dict):
            errors.errors.append(ModelError("expected a table", field=name))
        else:
            for key, value in table.items():
                with errors.check():
                    check_keys({key: value}, SCHEMA[name], name)
                    out[name][key] = _value(SCHEMA[name][key], value, f"{name}.{key}")
                    if SCHEMA[name][key].units:
                        unit = file_unit(value, SCHEMA[name][key].units, field=f"{name}.{key}")
                        if unit:
                            written[f"{name}.{key}"] = unit
        if len(errors.errors) > before:
            failed.add(name)
    return out, failed


def _from_dict(raw: dict, source: str) -> Model:
    """:func:`from_dict` without the file name; every independent mistake is reported
    (:class:`~errbudget.errors.ModelErrors`): unknown keys, each key of each section, each
    source, each optional section. The checks of the whole model (:func:`check_model`) run
    only on a model without such mistakes."""
    errors = _Collect()
    for key in raw:
        with errors.check():
            check_keys({key: raw[key]}, TOP_LEVEL + tuple(SECTION_PARSERS), "")
    missing = [k for k in ("name", "mechanisation", "sources") if k not in raw]
    for required in missing:
        errors.errors.append(ModelError("missing key; every model file needs name, mechanisation and [[sources]]",
                                        field=required))
    if missing:                         # nothing more can be checked
        errors.raise_any()
    name = raw["name"]
    if not isinstance(name, str) or not name:
        errors.errors.append(ModelError(f"expected a non-empty string, found {name!r}", field="name"))
        name = "<unnamed>"
    mech = raw["mechanisation"]
    try:
        if not isinstance(mech, str):
            raise ModelError(f"expected a string, found {mech!r}", field="mechanisation")
        check_mechanisation(mech)
    except InputError as exc:           # without a mechanisation nothing else can be checked
        errors.errors.append(exc)
        errors.raise_any()
    written: dict[str, tuple[str, float]] = {}
    sections, failed = _sections(raw, errors, written)
    if "earth" not in failed:
        with errors.check():
            check_earth_section(sections["earth"])       # model = "wgs84" derives radius, gravity, ellipticity
    pendulum = Pendulum()
    if "pendulum" not in failed:
        with errors.check():
            pendulum = _pendulum(sections["pendulum"])
    model = Model(name=name, mechanisation=mech, description=str(raw.get("description", "")), path=source,
                  stated=frozenset(f"{sec}.{key}" for sec in SCHEMA
                                   for key in (raw.get(sec) if isinstance(raw.get(sec), dict) else {})),
                  file_units=written)
    for sec, cls in (("earth", Earth), ("tuning", Tuning), ("gyro", Gyro), ("platform", Platform)):
        with errors.check():
            model = replace(model, **{sec: cls(**sections[sec])})
    model = replace(model, pendulum=pendulum)
    if not abs(model.tuning.mistuning) < 1:
        errors.errors.append(ModelError(f"expected |mistuning| < 1 (a departure from Schuler tuning, A = K(1 - "
                                        f"delta)), found {model.tuning.mistuning!r}", field="tuning.mistuning"))
    if not failed & {"earth", "pendulum"}:
        with errors.check():
            check_tunable(model)
    raw_sources = raw["sources"]
    sources = []
    if not isinstance(raw_sources, list):
        errors.errors.append(ModelError("expected an array of tables [[sources]]", field="sources"))
    elif not raw_sources:
        errors.errors.append(ModelError("expected at least one [[sources]] entry (a budget of no sources is "
                                        "empty)", field="sources"))
    else:
        seen: set[str] = set()
        for i, s in enumerate(raw_sources):
            with errors.check():
                sources.append(_source(s, i, model, seen))
    model = replace(model, sources=tuple(sources))
    extra = {}
    for k in SECTION_PARSERS:
        if k in raw:
            with errors.check():
                extra[k] = _extra_section(k, raw[k])
    model = replace(model, extra=extra)
    if errors.errors:       # the outputs named by requirements and fixes, if a plant can be built at all
        with contextlib.suppress(InputError):
            _check_outputs(model, build_plant(model), errors)
    errors.raise_any()
    check_model(model)
    return model


def check_tunable(model: Model, *, field: str = "pendulum.moment_of_inertia") -> None:
    """Raise :class:`ModelError` unless m r h > J_P, i.e. the pendulum can be Schuler-tuned (eq. 1.25).

    ``field`` names the key the message blames (a sweep names the keys it changed).
    """
    if not model.kmr > 0:
        raise ModelError(f"expected m r h > J_P (a pendulum that can be Schuler-tuned), found m r h = "
                         f"{model.pendulum.unbalance * model.earth.radius:.6g} kg m^2 and J_P = "
                         f"{model.pendulum.moment_of_inertia:.6g} kg m^2", field=field)


def check_model(model: Model) -> None:
    """Check that the model runs: stable loops, every source realisable, no random source driving a
    loop that grows (:func:`errbudget.stochastic.sources.check_noise_stability`, the budget's own test).

    Raises
    ------
    ModelError
        For an unstable loop or a source that cannot act on its channel.
    """
    if not model.sources:
        raise ModelError("expected at least one source (a budget of no sources is empty)", field="sources")
    check_ranges(model)
    plant = build_plant(model)
    check_legs(model)
    _check_outputs(model, plant, _Collect()).raise_any()
    for s in model.sources:
        try:
            check_source(plant, s)
        except ModelError as exc:
            raise ModelError(exc.message, field=f"sources.{s.name}.kind") from None
    check_noise_stability(plant, model.sources)


def _check_outputs(model: Model, plant, errors: _Collect) -> _Collect:
    """Record each requirement and fix that names an output the plant does not have."""
    for i, req in enumerate(model.extra.get("requirements", ())):
        if not req.known_output(plant.outputs):
            errors.errors.append(ModelError(
                f"expected an output of a {model.mechanisation} model ({', '.join(output_choices(plant.outputs))}), "
                f"found {req.output!r}",
                field=f"requirements[{i}].output"))
    for i, fix in enumerate(model.extra.get("fixes", ())):
        with errors.check():
            fix.check_outputs(plant.outputs, field=f"fixes[{i}]")
    return errors


def check_ranges(model: Model) -> None:
    """Check every stored number of ``model`` against its range (what a sweep may have changed).

    Raises
    ------
    ModelError
        Naming the key, the range and the value.
    """
    for sec in ("earth", "tuning", "gyro", "platform"):
        obj = getattr(model, sec)
        for name, key in SCHEMA[sec].items():
            value = getattr(obj, name, None)
            if key.units and value is not None:
                check_value(key, float(value), f"{sec}.{name}")
    for name in ("unbalance", "moment_of_inertia"):
        check_value(SCHEMA["pendulum"][name], model.pendulum.__dict__[name], f"pendulum.{name}")
    for s in model.sources:
        check_source_value(model, s.acts_on, s.kind, s.value, field=f"sources.{s.name}.value")
        if s.correlation_time is not None:
            check_value(SOURCE_KEYS["correlation_time"], s.correlation_time, f"sources.{s.name}.correlation_time")
    motion = model.extra.get("motion")
    legs = model.extra.get("legs")
    if motion is not None and legs:
        raise ModelError("give either [motion] (one leg for ever) or [[legs]], not both", field="legs")
    if legs and model.mechanisation not in THREE_AXIS:
        raise ModelError(f"a single-axis model ({model.mechanisation}) has no voyage; [[legs]] are for "
                         "type1-3axis and type2-3axis models", field="legs")
    moves = [("motion", motion)] if motion is not None else []
    moves += [(f"legs[{i}]", leg) for i, leg in enumerate(legs or ())]
    for where, move in moves:
        vmax = MAX_SPEED_FRACTION * math.sqrt(model.earth.radius * model.earth.gravity)
        speed = getattr(move, "speed", 0.0)
        if not (math.isfinite(speed) and 0 <= speed <= vmax):
            raise ModelError(f"expected 0 .. {vmax:.4g} m/s ({MAX_SPEED_FRACTION:g} sqrt(r g): the equations "
                             f"assume v << sqrt(r g)), found {excerpt(speed)} m/s", field=f"{where}.speed")
        height = getattr(move, "height", 0.0)
        if not (math.isfinite(height) and abs(height) <= MAX_HEIGHT):
            raise ModelError(f"expected |height| <= {MAX_HEIGHT:g} m, found {excerpt(height)} m", field=f"{where}.height")
        course = getattr(move, "course", 0.0)
        if not (math.isfinite(course) and abs(course) <= 4 * math.pi):
            raise ModelError(f"expected |course| <= 720 deg, found {course * units.factor('rad', 'deg')!r} deg",
                             field=f"{where}.course")


def notes(model: Model) -> tuple[str, ...]:
    """Things a user may not expect of a valid model (``errbudget validate`` prints them on stderr)."""
    if model.mechanisation in ("type1", "type2") and model.earth.model == "wgs84":
        return (("single-axis model on the WGS84 Earth: the budget uses the radius a and the normal gravity "
                 "at earth.latitude, not earth.rotation_rate or the ellipticity (only 'errbudget align' uses "
                 "the rotation rate)"),)
    if model.mechanisation in ("type1", "type2"):
        return (("single-axis model: the budget does not use earth.latitude, earth.rotation_rate or "
                 "earth.ellipticity (only 'errbudget align' uses latitude and rotation rate)"),)
    return ()


def unused_latitude(model: Model) -> str | None:
    """The note of ``budget``, ``gate`` and ``allocate`` on a single-axis model whose file states
    ``earth.latitude`` but has no ``[alignment]`` section: nothing it runs uses that latitude (the
    report's single-axis loops are one horizontal channel on a non-rotating Earth; latitude and Earth
    rate enter only the three-axis plant and the alignment). None otherwise (see :func:`notes`)."""
    if (model.mechanisation in ("type1", "type2") and model.earth.model != "wgs84"
            and "earth.latitude" in model.stated and "alignment" not in model.extra):
        return ("single-axis model: earth.latitude is not used (the single-axis loops have no Earth rate "
                "and no latitude; a three-axis mechanisation or an [alignment] section uses it)")
    return None


def loads(text: str, *, source: str = "<string>", sha256: str | None = None) -> Model:
    """Parse a model from TOML text (``source`` names it in error messages).

    A leading byte-order mark (as some Windows editors write) is ignored.
    ``sha256`` is kept on the model (:attr:`Model.sha256`); by default the
    SHA-256 of ``text`` encoded as UTF-8.
    """
    digest = sha256 if sha256 is not None else sha256_hex(text.encode("utf-8"))
    return _parsed(text, source, digest)


#: Models parsed from the same text, source and digest are parsed and checked once; the last
#: :data:`PARSED_MODELS` are kept (a Model is frozen, so sharing one is safe).
PARSED_MODELS = 32


@functools.lru_cache(maxsize=PARSED_MODELS)
def _parsed(text: str, source: str, digest: str) -> Model:
    """:func:`loads` itself, cached (an error is raised again each time: exceptions are not cached)."""
    text = text.removeprefix("\ufeff")
    if "\x00" in text:
        raise ModelError("not a text file (it contains NUL characters); expected a TOML model file", source=source)
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(f"not valid TOML ({exc})", source=source) from None
    except RecursionError:
        raise ModelError("not a model file: arrays or tables nested too deeply", source=source) from None
    except ValueError as exc:   # an integer of more than 4300 digits (Python's int-from-text limit)
        raise ModelError(f"not a model file: a number too long to read ({str(exc)[:80]})", source=source) from None
    return replace(from_dict(raw, source=source), sha256=digest)


def load(path) -> Model:
    """Read and validate a model file.

    Parameters
    ----------
    path : str or pathlib.Path
        A ``.toml`` model file: a regular file of at most :data:`MAX_FILE_SIZE`
        bytes, UTF-8 (a leading byte-order mark is ignored).

    Raises
    ------
    InputError
        If the file cannot be read or is not a valid model.
    """
    text, digest = read_text_hashed(path)
    return loads(text, source=str(path), sha256=digest)


def load_default() -> Model:
    """The built-in default model (:data:`DEFAULT_MODEL`)."""
    return load(shipped_models()[DEFAULT_MODEL])


def resolve(name_or_path: str | None) -> Model:
    """Load a model given a path, the name of a shipped model, or None (the default).

    Raises
    ------
    InputError
        For a name that is neither a file nor a shipped model (the message lists the shipped names), or
        a file that is not a valid model.
    """
    if name_or_path is None:
        return load_default()
    p = pathlib.Path(name_or_path)
    if not p.exists() and name_or_path in shipped_models():
        return load(shipped_models()[name_or_path])
    if not p.exists() and not p.is_symlink():
        raise InputError(f"cannot read the model file (No such file or directory) and it is not a shipped "
                         f"model: expected a file or one of {', '.join(sorted(shipped_models()))}", source=name_or_path)
    return load(p)
