"""Every number is read as written or refused: the spellings pint misreads, on every surface that reads one.

pint reads a quantity as a Python expression after deleting its commas: ``"0,01 deg/h"`` was 001, ``"1 000 m"``
1 x 0 m, ``"2..3 h"`` 2 x .3 h, ``"1e-3=2"`` 0.002, ``"10**400"`` an OverflowError. Each spelling below is either
read as written -- and then the command's output equals the output with the canonical spelling, the oracle -- or
refused: exit 2, one line on stderr naming the field, within a second. The surfaces: a model-file value, ``--at``,
``--require``, ``--fix``, ``--vary`` and ``--max-work``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import pathlib
import re
import time

import pytest

from clihelpers import run
from errbudget import numbers, units
from errbudget.errors import UnitError
from errbudget.model.fixes import parse_fix

ROOT = pathlib.Path(__file__).resolve().parents[1]
TYPE1 = (ROOT / "models" / "type1-paper.toml").read_text(encoding="utf-8")
#: The answer to a refusal is immediate; a second leaves room for a loaded machine.
SECOND = 1.0

#: NaN and infinity in every spelling pint (and Python's float) takes.
NONFINITE = ["nan", "NaN", "NAN", "-nan", "inf", "Inf", "INF", "+inf", "-inf", "infinity", "Infinity", "-Infinity",
             "1e999", "-1e400"]
#: Number spellings refused wherever a number is read ({} is the canonical number 1 of the surface).
REFUSED = ["0,01", "1,5", "2,0", "1 000", "1,000", "1,000,000", "1_000", "1e-3=2", "2..3", "0..1", "10**400",
           "2**1024", str(2 ** 1024), "1" * 100_001, "0." + "0" * 100_000 + "1", "1e-400", "0." + "0" * 400 + "1",
           *NONFINITE]
#: Spellings read as written, with the canonical spelling they equal.
ACCEPTED = [("01", "1"), ("001", "1"), ("1.", "1"), ("1.0", "1"), ("+1", "1"), ("1e0", "1"), ("10e-1", "1")]


def _refused(result, field: str, started: float) -> None:
    elapsed = time.perf_counter() - started
    assert result.returncode == 2, (result.returncode, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("errbudget: "), result.stderr
    assert field in lines[0], lines[0]
    assert len(lines[0]) < 800, len(lines[0])                  # never the whole input echoed
    assert "Traceback" not in result.stderr
    assert elapsed < SECOND, elapsed


# ----------------------------------------------------------------------------- the tokenizer itself


@pytest.mark.parametrize("number", REFUSED, ids=lambda s: s[:12] + (f"..{len(s)}" if len(s) > 12 else ""))
@pytest.mark.parametrize("unit", ["deg/h", ""])
def test_refused_spellings_are_one_line(number, unit):
    text = f"{number} {unit}".strip()
    started = time.perf_counter()
    with pytest.raises(UnitError) as exc:
        units.parse(text, (unit and {"m": "m", "deg/h": "rad/s", "s": "s"}[unit]) or "", field="f")
    assert time.perf_counter() - started < SECOND
    line = str(exc.value)
    assert "\n" not in line and line.startswith("f: ") and len(line) < 400, line


@pytest.mark.parametrize("text, hint", [
    ("0,01 deg/h", "write '0.01 deg/h'"), ("1,5 m", "write '1.5 m'"), ("2,0 h", "write '2.0 h'"),
    ("1 000 m", "write '1000 m'"), ("1,000 m", "'1000 m' without separators, or '1.000 m'"),
    ("1_000 arcmin", "write '1000 arcmin'"), ("2..3 h", "'..' is no number"), ("10**400 m", "e-notation"),
    ("2 nm", "write 'nmi' for nautical miles"), ("1 NM", "write 'nmi' for nautical miles"),
    ("1 h**9**9**9", "a power of a number"), ("1 h**(9)**(9)", "a power of a number"),
    # pint's tokenizer dropped these and read 1 h
    ("1 h @@@@", "'@' is no part of a unit"), ("1 h #c", "'#' is no part of a unit"), ("1 h;", "';' is no part"),
    ("1 h!", "'!' is no part"), ("1 h'", "is no part of a unit"),
])
def test_refusals_say_what_to_write(text, hint):
    with pytest.raises(UnitError) as exc:
        units.parse(text, ("m", "rad", "rad/s", "s"))
    assert hint in str(exc.value)


def test_a_unit_whose_size_overflows_is_refused():
    """Found by the property test: pint's factor of the Stefan-Boltzmann constant to the 28th power overflowed."""
    for expected in ("s", ("m", "s")):
        with pytest.raises(UnitError, match=r"^f: expected .*\(169 characters\)"):
            units.parse("1" + " sigma" * 28, expected, field="f")
    with pytest.raises(UnitError, match="the size of its unit overflows"):
        units.parse_time("1" + " sigma" * 28)


@pytest.mark.parametrize("number, canonical", ACCEPTED + [("007.5", "7.5"), (".5", "0.5"), ("5e-324", "5e-324")])
@pytest.mark.parametrize("unit, si", [("m", "m"), ("deg/h", "rad/s"), ("nmi", "m"), ("", "")])
def test_accepted_spellings_are_the_canonical_number(number, canonical, unit, si):
    # the oracle: Python's float of the canonical text times pint's own value of one unit
    one = units.registry().Quantity(1.0, unit).to(si).magnitude if unit else 1.0
    value, _ = units.parse(f"{number} {unit}".strip(), si)
    assert value == float(canonical) * one


def test_huge_integers_from_toml_are_refused_not_overflowed():
    for value in (2 ** 1024, -(2 ** 1100), 10 ** 400):
        with pytest.raises(UnitError, match=r"^x: expected a number within the float range .*\(\d+ digits\)$"):
            units.parse(value, "", field="x")
    assert units.parse(2 ** 1023, "")[0] == float(2 ** 1023)


def test_read_number():
    assert numbers.read_number("3e10") == 3e10 and numbers.read_number("01") == 1.0
    for text in ["1 m", "nan", "1,000", "", " "]:
        with pytest.raises(UnitError):
            numbers.read_number(text, field="--max-work")


# ----------------------------------------------------------------------------- model-file values


def _model(tmp_path, text: str, name: str) -> pathlib.Path:
    path = tmp_path / f"{name}.toml"
    path.write_text(text, encoding="utf-8")
    return path


#: (model-file line, its value with {} for the number, the field named in a refusal).
MODEL_FIELDS = [
    ('value = "0.01 deg/h"', 'value = "{} deg/h"', "sources.gyro unbalance.value"),
    ('damping = 0.7', 'damping = "{}"', "platform.damping"),
    ('duration = "15 min"', 'duration = "{} min"', "alignment.duration"),
]


@pytest.mark.parametrize("line, template, field", MODEL_FIELDS, ids=[f for *_, f in MODEL_FIELDS])
@pytest.mark.parametrize("number", REFUSED, ids=lambda s: s[:12] + (f"..{len(s)}" if len(s) > 12 else ""))
def test_model_file_value_refused(tmp_path, line, template, field, number):
    assert line in TYPE1
    path = _model(tmp_path, TYPE1.replace(line, template.format(number)), "m")
    started = time.perf_counter()
    _refused(run("validate", path), field, started)


def test_model_file_value_read_as_written(tmp_path):
    canonical = run("budget", _model(tmp_path, TYPE1, "a"), "--at", "1 h").stdout
    assert "43.82" in canonical                          # the gyro row of the canonical model
    for line, new in [('value = "0.01 deg/h"', 'value = "00.01 deg/h"'),
                      ('value = "0.01 deg/h"', 'value = "1e-2 deg/h"'),
                      ('damping = 0.7', 'damping = "0.70"'),
                      ('lag = "0 s"', 'lag = "00 s"')]:
        result = run("budget", _model(tmp_path, TYPE1.replace(line, new), "b"), "--at", "1 h")
        assert result.returncode == 0 and result.stdout == canonical, (new, result.stderr)


# ----------------------------------------------------------------------------- --at, --require, --fix, --vary, --max-work


@pytest.mark.parametrize("number", REFUSED, ids=lambda s: s[:12] + (f"..{len(s)}" if len(s) > 12 else ""))
def test_at_refused(number):
    started = time.perf_counter()
    _refused(run("budget", "type1-paper", "--at", f"{number} h"), "--at", started)


@pytest.mark.parametrize("number", REFUSED, ids=lambda s: s[:12] + (f"..{len(s)}" if len(s) > 12 else ""))
@pytest.mark.parametrize("where", ["limit", "time"])
def test_require_refused(number, where):
    limit, at = (f"{number} nmi", "1 h") if where == "limit" else ("1 nmi", f"{number} h")
    started = time.perf_counter()
    _refused(run("gate", "type1-paper", "--require", f"nav_error <= {limit} @ {at}"), "--require", started)


@pytest.mark.parametrize("text", ["nav_error <= 2 nm @ 1 h", "nav_error <= 1 NM @ 1 h", "nav_error <= 1_000 arcmin @ 1 h",
                                  "nav_error <= 1 nmi @ 1 h " + "x" * 300, "nav_error <= 1 nmi @ 1 h" + " " * 400 + "x,",
                                  # cubic before its words were joined by one space: 9 s for 492 characters
                                  "nav_error <= " + "1 m " * 10 + "@" + " " * 440 + ",",
                                  "nav_error <= 1 nmi @ 1 h " + " " * 100_000, "nav_error <= 1 nmi @ 0..1 h"])
def test_require_texts_refused(text):
    started = time.perf_counter()
    _refused(run("gate", "type1-paper", "--require", text), "--require", started)


def test_require_limit_in_a_model_file_names_file_and_key(tmp_path):
    text = TYPE1 + '\n[[requirements]]\noutput = "azimuth"\nlimit = "1_000 arcmin"\ntime = "1 h"\n'
    path = _model(tmp_path, text.replace('output = "azimuth"', 'output = "nav_error"'), "r")
    started = time.perf_counter()
    result = run("gate", path)
    _refused(result, "requirements[", started)
    assert f"{path}: requirements[" in result.stderr and ".limit: " in result.stderr and "1000 arcmin" in result.stderr


@pytest.mark.parametrize("number", REFUSED[:12] + NONFINITE[:3], ids=lambda s: s[:12])
@pytest.mark.parametrize("where", ["sd", "interval", "start"])
def test_fix_refused(number, where):
    sd, interval, start = {"sd": (f"{number} m", "1 h", "1 h"), "interval": ("100 m", f"{number} h", "1 h"),
                           "start": ("100 m", "1 h", f"{number} h")}[where]
    started = time.perf_counter()
    _refused(run("filter", "type1-paper", "--at", "1 h", "--fix", f"nav_error {sd} every {interval} from {start}"),
             "--fix", started)


@pytest.mark.parametrize("text", ["north" + " " * 490 + "x", "north 1 m every" + " every" * 80 + " x",
                                  "north " + "x" * 100_000, "north 1 m every 1 h from " + " " * 100_000 + "1 h"])
def test_fix_texts_refused(text):
    """A run of spaces made the fix pattern cubic (490 spaces: seconds); now a fix is bounded and its words joined."""
    started = time.perf_counter()
    _refused(run("filter", "type1-paper", "--at", "1 h", "--fix", text), "--fix", started)


def test_require_and_fix_read_as_written():
    def verdicts(text):
        result = run("gate", "type1-paper", "--require", text, "--format", "json")
        rows = json.loads(result.stdout)["requirements"]
        return result.returncode, [{k: v for k, v in row.items() if k != "text"} for row in rows]

    canonical = verdicts("nav_error <= 1 nmi @ 1 h")
    assert canonical[0] == 0 and canonical[1][-1]["limit_si"] == 1852.0 and canonical[1][-1]["time_s"] == 3600.0
    for text in ["nav_error <= 01 nmi @ 01 h", "nav_error <= 1.0 nmi @ 1e0 h", "nav_error  <=  001 nmi  @  1. h"]:
        assert verdicts(text) == canonical, text
    # a fix: the parsed Fix is the canonical one but for its text (a filter run costs seconds; the refusals above
    # run the CLI)
    canonical_fix = dataclasses.replace(parse_fix("nav_error 100 m every 30 min from 1 h"), text="")
    for text in ["nav_error 0100 m every 030 min from 01 h", "nav_error 1e2 m every 30.0 min from 60 min",
                 "nav_error  100. m  every  0.5 h  from  3600 s"]:
        assert dataclasses.replace(parse_fix(text), text="") == canonical_fix, text


@pytest.mark.parametrize("value", ["1e-3=2", "0,01", "1 000", "1_000", "10**400", "nan", "inf", "1e400", "2..3",
                                   "1" * 100_001], ids=lambda s: s[:12])
def test_vary_refused(value):
    started = time.perf_counter()
    result = run("sweep", "type1-paper", "--vary", f"tuning.mistuning={value}", "--metric", "nav_error @ 1 h")
    _refused(result, "tuning.mistuning" if value != "1e-3=2" else "vary", started)


def test_vary_read_as_written():
    canonical = run("sweep", "type1-paper", "--vary", "tuning.mistuning=1e-3", "--metric", "nav_error @ 1 h")
    again = run("sweep", "type1-paper", "--vary", "tuning.mistuning=001e-3", "--metric", "nav_error @ 1 h")
    assert canonical.returncode == again.returncode == 0 and again.stdout == canonical.stdout


@pytest.mark.parametrize("value", ["nan", "NaN", "inf", "-inf", "Infinity", "1e400", "0", "-1", "1,000", "1 000",
                                   "1_000", "1e-400", "3e10 s", "1" * 100_001], ids=lambda s: s[:12])
@pytest.mark.parametrize("command", ["sweep", "montecarlo"])
def test_max_work_refused(value, command):
    args = (["sweep", "type1-paper", "--vary", "tuning.mistuning=1e-3", "--metric", "nav_error @ 1 h"]
            if command == "sweep" else ["montecarlo", "type1-paper", "--runs", "10", "--at", "1 h"])
    started = time.perf_counter()
    _refused(run(*args, "--max-work", value), "--max-work", started)


def test_max_work_read_as_written():
    args = ["montecarlo", "type1-paper", "--runs", "10", "--at", "1 h", "--max-work"]
    canonical = run(*args, "1e10")
    assert canonical.returncode == 0
    assert run(*args, "010000000000").stdout == run(*args, "1.0e10").stdout == canonical.stdout
    assert run(*args, "1").returncode == 2              # the limit still limits


def test_decimal_comma_in_at_says_times_are_comma_separated():
    result = run("budget", "type1-paper", "--at", "1,5 h")
    assert result.returncode == 2 and "write a point ('1.5 h'" in result.stderr


@pytest.mark.parametrize("at, hint", [("1,5e3 s", "write a point ('1.5e3 s'"), ("0,7.3 h,25 h", "e.g. '0 h'"),
                                      ("2,30 min", "write a point ('2.30 min'")])
def test_a_unitless_number_before_a_comma_gets_the_hint_that_fits(at, hint):
    """'0,7.3 h' is not a decimal comma (7.3 h is a time of its own): the hint is the missing unit, never
    the nonsense '0.7.3 h' it once was."""
    result = run("budget", "type1-paper", "--at", at)
    assert result.returncode == 2 and hint in result.stderr and ".7.3" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and result.stdout == ""


def test_no_silent_zero():
    """The misreadings of the issue, each of which gave a budget of 0 or a wrong time without a word."""
    for text, expected in [("0,01 deg/h", "rad/s"), ("1 000 m", "m"), ("001", ""), ("0..1 h", "s"), ("2..3 h", "s")]:
        try:
            value, _ = units.parse(text, expected)
        except UnitError:
            continue
        assert value == float(text)                     # only "001" is read: as 1
    assert math.isclose(units.parse("001", "")[0], 1.0)


# ----------------------------------------------------------------------------- hints (issue 28)


@pytest.mark.parametrize("line, new, message", [
    # 1 N m limit / (m h = 0.2 kg m x 9.80665e-3 m/s^2 per mg) = 509.9 mg
    ('value = "50 dyn*cm"', 'value = "600 mg"', r"pendulum friction.value: expected \|value\| <= 510 mg \(1e\+07 dyn\*cm\)"),
    # 1e5 m / 1000 = 100 km, 1e8 m = 1e5 km
    ('radius = "6.4e6 m"', 'radius = "1e300 km"', r"earth.radius: expected 100 km .. 100000 km \(100000 m .. 1e\+08 m\)"),
    # a drift per g on a float torque: the g-sensitive drift is its own source
    ('value = "0.01 deg/h"', 'value = "0.02 deg/h/g"',
     r"gyro unbalance.value: .*'0.02 deg/h/g0' is a drift per standard gravity: give it as a source with acts_on = "
     r"'gyro_g_drift'"),
    ('value = "0.01 deg/h"', 'value = "0.02 deg/h/g0"', r"acts_on = 'gyro_g_drift'"),
])
def test_range_errors_in_the_unit_written_and_drift_per_g_hints(tmp_path, line, new, message):
    assert line in TYPE1
    result = run("validate", _model(tmp_path, TYPE1.replace(line, new), "h"))
    assert result.returncode == 2 and len(result.stderr.strip().splitlines()) == 1
    assert re.search(message, result.stderr), result.stderr


@pytest.mark.parametrize("text", ["nav_error <= 2 nm @ 1 h", "nav_error <= 1 NM @ 1 h", "nav_error <= 1 nm/h @ 8 h"])
def test_nm_is_refused_with_the_hint_nmi(text):
    result = run("gate", "type1-paper", "--require", text)
    assert result.returncode == 2 and "write 'nmi' for nautical miles" in result.stderr
    assert "UndefinedUnitError" not in result.stderr
