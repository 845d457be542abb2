"""Fuzzing the shipped model files: every mutation is accepted (exit 0) or refused with one line (exit 2;
validate: a line per independent mistake).

Mutations are drawn deterministically (``numpy.random.default_rng`` from a
``SeedSequence``): deleted keys, wrong types and units, NaN, inf, huge and tiny
values, invalid TOML, bytes that are not UTF-8, UTF-16, a BOM, deep nesting.
Each is run in-process through the console entry point ``errbudget.cli.main``
inside click's ``CliRunner`` isolation (fast; the installed script runs in
test_script_smoke.py). Never a traceback, never exit 3 (a numerical failure is not what
bad input should produce), and an output file given with ``-o`` is untouched
when the command fails.
"""

from __future__ import annotations

import pathlib
import re

import numpy as np
import pytest
from click.testing import CliRunner

from errbudget.cli import main

ROOT = pathlib.Path(__file__).resolve().parents[1]
MODELS = {p.stem: p.read_text(encoding="utf-8") for p in sorted((ROOT / "models").glob("*.toml"))}
SEED = 20260916
PER_MODEL = 50
#: Costly commands on *accepted* mutants (each runs a real budget); refused ones are cheap and all run.
MAX_ACCEPTED_BUDGETS = 6
MAX_ACCEPTED_GATES = 4
SENTINEL = "previous output\n"

_ASSIGN = re.compile(r'^(?P<key>[a-z_]+)\s*=\s*(?P<value>.+?)\s*(?:#.*)?$')
_UNITS = ["m", "s", "deg/h", "dyn*cm", "rad/s", "kg*m^2", "m/s^2", "Hz", "arcsec", "nmi", "kg", "furlong"]
_VALUES = ["nan", "inf", "-inf", "-1", "0", "1e308", "1e-308", "true", "[1, 2]", "{}", '""', '"abc"', '"nan m"',
           '"inf deg/h"', '"1e300 m"', '"1e-300 s"', '"-5 m"', '"1 1 m"', '"sqrt(h"', '"1e999 s"', "[[[[1]]]]",
           '"1e300 deg/h"', '"1e300 dyn*cm"', '"3e8 m/s"', '"91 deg"', '"89.9999 deg"', '"1e12 s"']


def _assignments(text: str) -> list[int]:
    return [i for i, line in enumerate(text.splitlines()) if _ASSIGN.match(line)]


def mutate(text: str, rng: np.random.Generator) -> tuple[str, bytes]:
    """One mutation of a model file: (what was done, the file's bytes)."""
    lines = text.splitlines()
    where = _assignments(text)
    op = int(rng.integers(12))
    i = int(where[int(rng.integers(len(where)))])
    key = _ASSIGN.match(lines[i])["key"]
    if op == 0:                                   # delete a key
        del lines[i]
        what = f"delete {key}"
    elif op in (1, 2, 3):                         # a bad or extreme value
        value = _VALUES[int(rng.integers(len(_VALUES)))]
        lines[i] = f"{key} = {value}"
        what = f"{key} = {value}"
    elif op in (4, 5):                            # a number with a random (often wrong) unit
        number = f"{'-' if rng.random() < 0.2 else ''}{rng.uniform(1, 10):.3f}e{int(rng.integers(-330, 330))}"
        unit = _UNITS[int(rng.integers(len(_UNITS)))]
        lines[i] = f'{key} = "{number} {unit}"'
        what = lines[i]
    elif op == 6:                                 # scale the existing magnitude hugely
        m = re.search(r"([-+]?\d+\.?\d*(?:[eE][-+]?\d+)?)", lines[i].split("=", 1)[1])
        factor = 10.0 ** float(rng.choice([-300, -30, -8, 8, 30, 300]))
        if m:
            new = repr(float(m[1]) * factor)
            head, tail = lines[i].split("=", 1)
            lines[i] = head + "=" + tail.replace(m[1], new, 1)
        what = f"scale {key} by {factor:g}"
    elif op == 7:                                 # invalid TOML: truncated, or a stray character
        cut = int(rng.integers(1, len(text)))
        return f"truncate at {cut}", (text[:cut] + ("=" if rng.random() < 0.5 else "")).encode()
    elif op == 8:                                 # bytes that are not UTF-8, or UTF-16
        if rng.random() < 0.5:
            data = bytearray(text.encode())
            data[int(rng.integers(len(data)))] = int(rng.choice([0x80, 0xC3, 0xE9, 0xFF, 0x00]))
            return "bad byte", bytes(data)
        return "utf-16", text.encode("utf-16")
    elif op == 9:                                 # a BOM (accepted) or an empty file
        if rng.random() < 0.7:
            return "bom", b"\xef\xbb\xbf" + text.encode()
        return "empty", b""
    elif op == 10:                                # deep nesting
        depth = int(rng.choice([50, 600, 5000]))
        lines[i] = f"{key} = " + "[" * depth + "1" + "]" * depth
        what = f"{key} nested {depth}"
    else:                                         # drop every source, or duplicate one line
        if rng.random() < 0.5:
            kept, skip = [], False
            for line in lines:
                if line.strip().startswith("["):
                    skip = line.strip() == "[[sources]]"
                if not skip:
                    kept.append(line)
            lines = kept + ([] if rng.random() < 0.5 else ["sources = []"])
            what = "no sources"
        else:
            lines.insert(i, lines[i])
            what = f"duplicate {key}"
    return what, ("\n".join(lines) + "\n").encode()


def mutants():
    children = np.random.SeedSequence(SEED).spawn(len(MODELS))
    for (name, text), seq in zip(MODELS.items(), children):
        rng = np.random.default_rng(seq)
        for k in range(PER_MODEL):
            what, data = mutate(text, rng)
            yield name, k, what, data


def run_main(args) -> tuple[int, str, str]:
    """``errbudget ARGS`` through the console entry point, in CliRunner's isolation."""
    runner = CliRunner()
    with runner.isolation() as (out, err, _):
        try:
            main(list(args))
            code = 0
        except SystemExit as exc:
            code = exc.code
    return code, out.getvalue().decode("utf-8", "replace"), err.getvalue().decode("utf-8", "replace")


def check(code: int, err: str, label: str, *, every_mistake: bool = False) -> None:
    """Exit 0, or exit 2 with one ``errbudget: `` line (``every_mistake``, validate: one such line per
    independent mistake of the file, at least one)."""
    assert code in (0, 2), f"{label}: exit {code}\n{err}"
    assert "Traceback" not in err, f"{label}: traceback\n{err}"
    if code == 2:
        lines = err.strip().splitlines()
        if every_mistake:
            assert lines, f"{label}: exit 2 without a message"
        else:
            assert len(lines) == 1, f"{label}: expected one line on stderr, found {len(lines)}\n{err}"
        for line in lines:
            assert line.startswith("errbudget: "), f"{label}: {line}"


def test_fuzz_shipped_models(tmp_path):
    accepted_budgets = accepted_gates = refused = accepted = 0
    for name, k, what, data in mutants():
        label = f"{name} #{k} ({what})"
        path = tmp_path / f"{name}-{k}.toml"
        path.write_bytes(data)
        code, _, err = run_main(["validate", str(path)])
        check(code, err, f"validate {label}", every_mistake=True)
        if code == 2:
            assert str(path) in err, f"{label}: the message does not name the file\n{err}"
        refused += code == 2
        accepted += code == 0
        # budget and gate: on every other refused mutant (cheap), a few times on accepted ones (a real budget)
        if (code == 2 and k % 2 == 0) or (code == 0 and accepted_budgets < MAX_ACCEPTED_BUDGETS):
            accepted_budgets += code == 0
            out = tmp_path / "budget.md"
            out.write_text(SENTINEL)
            bcode, _, berr = run_main(["budget", str(path), "--at", "1 h", "-o", str(out)])
            check(bcode, berr, f"budget {label}")
            assert bcode == code, f"{label}: validate exit {code} but budget exit {bcode}\n{berr}"
            if bcode != 0:
                assert out.read_text() == SENTINEL, f"{label}: -o file changed on failure"
        if "requirements" in MODELS[name] and ((code == 2 and k % 4 == 1)
                                               or (code == 0 and accepted_gates < MAX_ACCEPTED_GATES)):
            accepted_gates += code == 0
            gcode, _, gerr = run_main(["gate", str(path)])
            if code == 2:
                check(gcode, gerr, f"gate {label}")
                assert gcode == 2, f"gate {label}: exit {gcode} on a refused model"
            else:
                assert gcode in (0, 1), f"gate {label}: exit {gcode}\n{gerr}"
    # the mutations exercise both outcomes
    assert refused >= len(MODELS) * PER_MODEL // 2 and accepted >= 10, (refused, accepted)


@pytest.mark.parametrize("what, data", ids=["nan", "utf-16"], argvalues=[
    ("nan ellipticity", MODELS["type1-3axis"].replace("ellipticity = 0.0", "ellipticity = nan").encode()),
    ("utf-16", MODELS["type1-paper"].encode("utf-16")),
])
def test_fuzz_cases_through_the_console_entry_point(tmp_path, what, data):
    """In-process through ``cli.main`` (the installed script runs in test_script_smoke.py)."""
    path = tmp_path / "m.toml"
    path.write_bytes(data)
    out = tmp_path / "out.md"
    out.write_text(SENTINEL)
    returncode, stdout, stderr = run_main(["budget", str(path), "--at", "1 h", "-o", str(out)])
    assert returncode == 2, stderr
    assert stdout == ""
    assert len(stderr.strip().splitlines()) == 1 and str(path) in stderr, stderr
    assert out.read_text() == SENTINEL


def test_mutations_are_deterministic():
    first = [(n, k, w, d) for n, k, w, d in mutants()][:20]
    again = [(n, k, w, d) for n, k, w, d in mutants()][:20]
    assert first == again
