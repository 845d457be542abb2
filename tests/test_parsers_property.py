"""Property tests of every text parser: arbitrary text is read or refused in one line, in linear time, and what is
accepted round-trips.

For each parsed field -- a quantity (:func:`errbudget.units.parse`), a time, a ``--at`` list, a plain number
(``--max-work``), a requirement, a fix, a ``--vary`` and a model-file value -- hypothesis draws text: any unicode, text
built from the tokens a quantity is made of (digits, points, commas, exponents, operators, unit words, ``nan``,
``inf``, ``nm`` ...), and 10^5-character repetitions of either. The parser either returns or raises an
:class:`~errbudget.errors.InputError` whose message is one line of bounded length; it never raises anything else
and answers a 10^5-character input within a second (the parsers are linear: every text is bounded before a
pattern sees it). An accepted quantity, requirement or fix read again from its canonical spelling gives the same
value.
"""

from __future__ import annotations

import dataclasses
import math
import time

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from errbudget import numbers, units
from errbudget.errors import InputError
from errbudget.model.fixes import parse_fix
from errbudget.model.keys import parse_vary
from errbudget.model.modelfile import load_default, loads
from errbudget.model.requirements import parse_requirement
from errbudget.model.times import parse_time_list
from hypothesis_profiles import examples

#: The pieces a quantity, a requirement or a fix is written with, and the spellings pint misreads.
TOKENS = ["0", "1", "2", "9", "00", "01", ".", "..", ",", "_", " ", "  ", "\t", "e", "E", "e-", "+", "-", "−", "*",
          "**", "^", "/", "(", ")", "=", "@", "<=", "m", "s", "h", "min", "deg", "nmi", "nm", "NM", "arcmin", "g",
          "g0", "mg", "ug", "dyn*cm", "rad", "Hz", "sqrt(", "√", "rt", "nan", "NaN", "inf", "Infinity", "over",
          "every", "from", "sigma", "north", "nav_error", "horizontal", "CEP50", "°", "µ", "%", "1e400", "1e-400",
          "10**400", "x", "\x00", "…"]
SMALL = st.one_of(st.text(max_size=40), st.lists(st.sampled_from(TOKENS), max_size=16).map("".join))
#: A 10^5-character text: a drawn piece repeated (with the prefix of a valid form, so the parser gets past it).
LONG = st.tuples(st.sampled_from(["", "1 ", "1 h", "nav_error <= 1 nmi @ 1 h", "north 50 m every 1 h",
                                  "tuning.mistuning=", "nav_error <= ", "0."]),
                 st.lists(st.sampled_from(TOKENS), min_size=1, max_size=6).map("".join)) \
    .map(lambda t: (t[0] + t[1] * (100_000 // max(len(t[1]), 1) + 1))[:100_000])
#: The same cut to the bounds of a quantity and a requirement (199, 499 characters): the patterns see all of it.
BOUNDED = st.tuples(LONG, st.sampled_from([199, 499])).map(lambda t: t[0][:t[1]])
TEXT = st.one_of(SMALL, LONG, BOUNDED)
SECOND = 1.0
MODEL = load_default()
TOML = """name = "p"
mechanisation = "type1"
[tuning]
mistuning = 1e-3
lag = "{}"
[[sources]]
name = "gyro"
acts_on = "float_torque"
kind = "random_constant"
value = "{}"
"""

#: Each parsed field: a name and a function of one text.
FIELDS = {
    "quantity": lambda t: units.parse(t, ("rad/s", "N*m"), field="sources.x.value"),
    "plain number": lambda t: units.parse(t, "", field="tuning.mistuning"),
    "time": lambda t: units.parse_time(t, field="tuning.lag"),
    "--at": lambda t: parse_time_list([t]),
    "--max-work": lambda t: numbers.read_number(t, field="--max-work"),
    "--require": lambda t: parse_requirement(t, field="--require"),
    "--fix": lambda t: parse_fix(t),
    "--vary": lambda t: parse_vary(MODEL, t),
    "model-file value": lambda t: loads(TOML.format(t.replace("\\", "\\\\").replace('"', '\\"'), "0.01 deg/h")),
    "model-file source": lambda t: loads(TOML.format("0 s", t.replace("\\", "\\\\").replace('"', '\\"'))),
}


def _answers(parse, text: str):
    """``parse(text)``: its value, or None for a refusal that is one bounded line; anything else fails the test."""
    started = time.perf_counter()
    try:
        value = parse(text)
    except InputError as exc:
        line = str(exc)
        assert "\n" not in line and len(line) <= 2500, (len(line), line[:200])
        assert text[:1000] not in line or len(text) < 200 or not text.strip(), "the whole input echoed"
        value = None
    elapsed = time.perf_counter() - started
    assert elapsed < SECOND, (elapsed, len(text), text[:80])
    return value


@pytest.mark.parametrize("field", FIELDS)
@settings(max_examples=examples(30), suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(text=TEXT)
def test_arbitrary_text_is_read_or_refused_in_one_line_and_linear_time(field, text):
    _answers(FIELDS[field], text)


@settings(max_examples=examples(80))
@given(text=SMALL)
def test_an_accepted_quantity_round_trips(text):
    """What is read is read again, equal, from its canonical spelling: the float's repr and the unit as found."""
    value = _answers(lambda t: units.parse(t, ("m", "s", "rad", "rad/s", "")), text)
    if value is None:
        return
    number, unit = numbers.split_quantity(text)
    assert units.parse(f"{number!r} {unit}".strip(), ("m", "s", "rad", "rad/s", "")) == value
    assert math.isfinite(value[0])


@settings(max_examples=examples(100))
@given(x=st.floats(allow_nan=False, allow_infinity=False, allow_subnormal=False),
       unit=st.sampled_from(["m", "nmi", "deg/h", "arcsec", "h", "dyn*cm", ""]))
def test_every_float_written_out_is_read_as_written(x, unit):
    """repr(x) (what a program writes) is read back as x times pint's own value of one unit."""
    expected = {"m": "m", "nmi": "m", "deg/h": "rad/s", "arcsec": "rad", "h": "s", "dyn*cm": "N*m", "": ""}[unit]
    one = units.registry().Quantity(1.0, unit).to(expected).magnitude if unit else 1.0
    if not math.isfinite(x * one):
        with pytest.raises(InputError):
            units.parse(f"{x!r} {unit}".strip(), expected)
        return
    assert units.parse(f"{x!r} {unit}".strip(), expected)[0] == x * one
    for spelling in (f"{x:.17e}", f"0{abs(x)!r}" if x >= 0 else f"-0{abs(x)!r}"):   # e-notation, a leading zero
        assert units.parse(f"{spelling} {unit}".strip(), expected)[0] == float(spelling) * one


@settings(max_examples=examples(40))
@given(limit=st.floats(1e-2, 1e3), at=st.floats(1.0, 1e5), unit=st.sampled_from(["nmi", "m", "arcmin", "nmi/h"]),
       pad=st.sampled_from(["", " ", "   "]))
def test_an_accepted_requirement_and_fix_round_trip(limit, at, unit, pad):
    text = f"nav_error{pad} <= {limit!r} {unit} @ {at!r} s"
    req = _answers(parse_requirement, text)
    if req is not None:
        assert parse_requirement(req.text) == req
        assert req.limit_as_written == limit and req.time == at
    fix = _answers(parse_fix, f"nav_error {limit!r} m every{pad} {at!r} s")
    if fix is not None:
        assert parse_fix(fix.text) == fix
        assert dataclasses.replace(fix, text="") == dataclasses.replace(
            parse_fix(f"nav_error {limit:.17g} m every {at:.17g} s"), text="")
