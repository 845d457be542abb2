"""External fixes: the ``[[fixes]]`` model-file section and the ``--fix`` text form.

A fix measures one or more outputs of the error model plus white noise of a
given standard deviation, every ``interval`` from ``start`` (default: one
interval after t = 0)::

    [[fixes]]
    outputs = ["north", "east"]     # or ["nav_error"], or ["azimuth"] (a heading fix)
    sd = "50 m"                     # a length for position outputs, or an angle
    interval = "1 h"
    start = "30 min"                # optional

and on the command line ``--fix "north,east 50 m every 1 h"``,
``--fix "nav_error 100 m every 30 min from 10 min"``, ``--fix "azimuth 1 arcmin every 1 h"``.

A position output is an angle ε (rad) of the error model; the fix measures the
position error ε·r, m, with r from :func:`measurement_radius` — the one place
that turns an angular error into a length (the output's radius: ``earth.radius``
on the sphere, R_M for north and R_N for east on the WGS84 ellipsoid). Internally a fix is
stated in the output's own unit: the measured angle ε with the SD ``sd / r``
(:meth:`Fix.sd_rad`).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from .. import units
from ..errors import InputError, ModelError, excerpt
from ..numbers import MAX_TEXT_CHARS
from .keytable import Key, check_keys
from .schema import check_value
from .parameters import POSITION_OUTPUTS, known_output

#: Outputs a fix may measure (their model must have them).
FIX_OUTPUTS = ("nav_error", "north", "east", "azimuth")

#: Keys of one ``[[fixes]]`` entry. ``sd`` is checked by :data:`SD_LENGTH` or :data:`SD_ANGLE`, by its unit.
FIX_KEYS: dict[str, Key] = {
    "outputs": Key((), "outputs the fix measures: nav_error; north and/or east; or azimuth",
                   choices=FIX_OUTPUTS),
    "sd": Key(("m", "rad"), "standard deviation of the fix's white measurement noise (a length or an angle)",
              positive=True),
    "interval": Key(("s",), "time between fixes", positive=True, minimum=1.0, maximum=units.MAX_TIME,
                    display=("h", 3600.0)),
    "start": Key(("s",), "time of the first fix (default: one interval)", nonnegative=True, minimum=0.0,
                 maximum=units.MAX_TIME, display=("h", 3600.0)),
}
#: Range of a length SD, m: 1 mm to 1000 km.
SD_LENGTH = Key(("m",), "fix SD as a length", positive=True, minimum=1e-3, maximum=1e6)
#: Range of an angle SD, rad: 1e-9 rad to 0.1 rad (the error model is linear).
SD_ANGLE = Key(("rad",), "fix SD as an angle", positive=True, minimum=1e-9, maximum=0.1,
               display=("arcsec", units.factor("arcsec", "rad")))
#: Most fixes of one entry a run may hold (a 1-s fix over 30 days is 2.6 million).
MAX_FIXES = 200_000

_TEXT = re.compile(r"^\s*(?P<outputs>[A-Za-z_][A-Za-z_0-9]*(?:\s*,\s*[A-Za-z_][A-Za-z_0-9]*)*)\s+"
                   r"(?P<sd>.+?)\s+every\s+(?P<interval>.+?)(?:\s+from\s+(?P<start>.+?))?\s*$")


def measurement_radius(radii, output: str) -> float:
    """Metres per radian of ``output``: its radius r for a position output (ε·r), 1 for an angle (azimuth).

    The one place an angular position error becomes a length for a fix.

    Parameters
    ----------
    radii : mapping of str to float
        The model's metres per radian of each position output, m
        (:func:`errbudget.plant.kinematics.position_radii`: ``earth.radius`` on the sphere; R_M for
        ``north`` and R_N for ``east`` on the WGS84 ellipsoid, as in the budget).
    output : str
        Output name.
    """
    return float(radii[output]) if output in POSITION_OUTPUTS else 1.0


@dataclass(frozen=True)
class Fix:
    """One series of fixes.

    Attributes
    ----------
    outputs : tuple of str
        Outputs measured (each with the same noise SD, independent between outputs and fixes).
    sd : float
        Noise SD, SI: m when ``sd_is_length``, else rad.
    sd_is_length : bool
        Whether ``sd`` is a length (position outputs only).
    interval : float
        Time between fixes, s.
    start : float
        Time of the first fix, s.
    sd_unit : str
        The unit the SD was written in (``"m"``, ``"arcmin"``), for display.
    sd_scale : float
        SI value of one ``sd_unit``.
    text : str
        The fix as written (``"north,east 50 m every 1 h"``), or a description of the table.
    """

    outputs: tuple[str, ...]
    sd: float
    sd_is_length: bool
    interval: float
    start: float
    sd_unit: str = ""
    sd_scale: float = 1.0
    text: str = ""

    @property
    def label(self) -> str:
        """A short name for budget rows and plots: ``"fix noise (north,east)"``."""
        return f"fix noise ({','.join(self.outputs)})"

    def sd_rad(self, output: str, radii) -> float:
        """The noise SD of ``output`` in the output's own unit, rad: ``sd / r`` for a length on a position output
        (``radii``: :func:`measurement_radius`)."""
        return self.sd / measurement_radius(radii, output) if self.sd_is_length else self.sd

    def count(self, until: float) -> int:
        """How many fixes there are up to and including ``until`` (a fix at ``until`` within rounding counts)."""
        if until < self.start:
            return 0
        return int(np.floor((until - self.start) / self.interval * (1.0 + 4.0 * np.finfo(float).eps))) + 1

    def times(self, until: float) -> np.ndarray:
        """The fix times ``start, start + interval, …`` up to and including ``until``, s.

        Raises
        ------
        InputError
            If there would be more than :data:`MAX_FIXES`.
        """
        count = self.count(until)
        if count > MAX_FIXES:
            raise InputError(f"expected at most {MAX_FIXES} fixes, found {count} of {self.text!r} up to {until:g} s; "
                             "take a longer interval", field="fixes.interval")
        return self.start + self.interval * np.arange(count, dtype=float)

    def check_outputs(self, outputs, *, field: str = "fixes") -> None:
        """Raise :class:`ModelError` if the model lacks an output the fix measures."""
        for o in self.outputs:
            if not known_output(outputs, o):
                raise ModelError(f"expected an output of the model ({', '.join(outputs)}), found {excerpt(o)} in "
                                 f"{self.text!r}", field=f"{field}.outputs")

    def as_json(self) -> dict:
        """The fix as the JSON of ``errbudget filter`` shows it (SD in its unit, times in s)."""
        return {"outputs": list(self.outputs), "sd": self.sd / self.sd_scale, "sd_unit": self.sd_unit,
                "interval_s": self.interval, "start_s": self.start}


def make_fix(outputs, sd, interval, start=None, *, text: str | None = None,
             fields: dict[str, str] | None = None) -> Fix:
    """A checked :class:`Fix` from its parts (quantity strings for ``sd``, ``interval`` and ``start``).

    Raises
    ------
    InputError
        For an unknown output, a wrong unit, a length SD on the azimuth, a value out of range.
    """
    names = {k: (fields or {}).get(k, "fix") for k in FIX_KEYS}
    if isinstance(outputs, str) or not isinstance(outputs, (list, tuple)) or not outputs:
        raise ModelError(f"expected a non-empty list of output names, found {excerpt(outputs)}", field=names["outputs"])
    outs = []
    for o in outputs:
        if not isinstance(o, str) or o not in FIX_OUTPUTS:
            raise ModelError(f"expected outputs among {', '.join(FIX_OUTPUTS)}, found {excerpt(o)}", field=names["outputs"])
        if o in outs:
            raise ModelError(f"expected each output once, found {excerpt(o)} twice", field=names["outputs"])
        outs.append(o)
    if "azimuth" in outs and len(outs) > 1:
        raise ModelError("a heading fix measures the azimuth alone; give position outputs in another fix",
                         field=names["outputs"])
    if not isinstance(sd, str):
        raise ModelError(f"expected a quantity with a unit such as '50 m' or '1 arcmin', found {excerpt(sd)}",
                         field=names["sd"])
    value, matched = units.parse(sd, FIX_KEYS["sd"].units, field=names["sd"])
    is_length = matched == "m"
    if is_length and not set(outs) <= set(POSITION_OUTPUTS):
        raise ModelError(f"the azimuth is no position: expected an angle SD (e.g. '1 arcmin'), found {excerpt(sd)}",
                         field=names["sd"])
    check_value(SD_LENGTH if is_length else SD_ANGLE, value, names["sd"], found=sd)
    seconds = {}
    for key, raw in (("interval", interval), ("start", start)):
        if raw is None:
            continue
        if not isinstance(raw, str):
            raise ModelError(f"expected a time with a unit such as '30 min', found {excerpt(raw)}", field=names[key])
        seconds[key] = units.parse_time(raw, field=names[key])
        check_value(FIX_KEYS[key], seconds[key], names[key], found=raw)
    if "interval" not in seconds:
        raise ModelError("missing key; a fix needs an interval (e.g. '30 min')", field=names["interval"])
    m = units.NUMBER_UNIT.match(sd)
    unit_text = m["unit"] if m else matched
    scale = units.parse(f"1 {unit_text}", matched, field=names["sd"])[0] if unit_text else 1.0
    shown = text or (f"{','.join(outs)} {sd} every {interval}" + (f" from {start}" if start is not None else ""))
    return Fix(outputs=tuple(outs), sd=value, sd_is_length=is_length, interval=seconds["interval"],
               start=seconds.get("start", seconds["interval"]), sd_unit=unit_text, sd_scale=scale, text=shown)


def parse_fix(text: str, *, field: str = "--fix") -> Fix:
    """A fix from its text form ``"OUTPUTS SD every INTERVAL [from START]"``.

    Examples
    --------
    >>> f = parse_fix("north,east 50 m every 1 h")
    >>> f.outputs, f.sd, f.interval, f.start
    (('north', 'east'), 50.0, 3600.0, 3600.0)
    >>> parse_fix("azimuth 1 arcmin every 30 min from 0 s").start
    0.0

    Raises
    ------
    InputError
        ``field=field``, for text not of that form or any bad part.
    """
    if isinstance(text, str):   # bounded, one space between words (the lazy groups stay linear: see parse_requirement)
        units.check_text(text, field=field, limit=MAX_TEXT_CHARS, what="a fix")
        text = " ".join(text.split())
    m = _TEXT.match(text) if isinstance(text, str) else None
    if m is None:
        raise InputError(f"expected 'OUTPUTS SD every INTERVAL [from START]', e.g. 'nav_error 100 m every 30 min', "
                         f"found {excerpt(text)}", field=field)
    outputs = [o.strip() for o in m["outputs"].split(",")]
    return make_fix(outputs, m["sd"], m["interval"], m["start"], text=" ".join(text.split()),
                    fields=dict.fromkeys(FIX_KEYS, field))


def parse_fixes_section(raw, *, field_prefix: str = "fixes") -> tuple[Fix, ...]:
    """The ``[[fixes]]`` array of a model file (:data:`errbudget.model.modelfile.SECTION_PARSERS`).

    Raises
    ------
    ModelError
        Naming ``fixes[i].key`` for a missing or unknown key, a wrong unit or a value out of range.
    """
    if not isinstance(raw, list):
        raise ModelError("expected an array of tables [[fixes]]", field=field_prefix)
    out = []
    for i, entry in enumerate(raw):
        where = f"{field_prefix}[{i}]"
        if not isinstance(entry, dict):
            raise ModelError("expected a table [[fixes]]", field=where)
        check_keys(entry, FIX_KEYS, where)
        for key in ("outputs", "sd", "interval"):
            if key not in entry:
                raise ModelError(f"missing key {key!r}; a fix needs outputs, sd and interval",
                                 field=f"{where}.{key}")
        outputs = entry["outputs"]
        fix = make_fix(outputs, entry["sd"], entry["interval"], entry.get("start"),
                       text=f"{','.join(map(str, outputs)) if isinstance(outputs, list) else outputs} {entry['sd']} "
                            f"every {entry['interval']}" + (f" from {entry['start']}" if "start" in entry else ""),
                       fields={k: f"{where}.{k}" for k in FIX_KEYS})
        out.append(fix)
    return tuple(out)


def fixes_toml(fixes) -> str:
    """``fixes`` as ``[[fixes]]`` tables of a model file, SI numbers written with ``repr`` (they load back bit
    for bit: :func:`parse_fixes_section` converts ``m``, ``rad`` and ``s`` with a factor of exactly 1)."""
    out = []
    for f in fixes:
        outputs = ", ".join(f'"{o}"' for o in f.outputs)
        out += ["[[fixes]]", f"outputs = [{outputs}]", f'sd = "{f.sd!r} {"m" if f.sd_is_length else "rad"}"',
                f'interval = "{f.interval!r} s"', f'start = "{f.start!r} s"', ""]
    return "\n".join(out)


def model_fixes(model) -> tuple[Fix, ...]:
    """The model's ``[[fixes]]`` (empty when it has none)."""
    return tuple(model.extra.get("fixes", ()))
