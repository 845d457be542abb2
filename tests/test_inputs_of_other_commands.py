"""Inputs read by diff, gate --baseline and optimize --catalog, and requirements optimize and sensitivity
cannot judge: each refused in one line (exit 2), never a traceback."""

from __future__ import annotations

import pytest

from clihelpers import run

BIG = "9" * 5000     # an integer Python refuses to read (over 4300 digits): a ValueError, not a JSON error


def _one_line(r) -> str:
    assert r.returncode == 2 and r.stdout == "" and "Traceback" not in r.stderr, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1
    return lines[0]


@pytest.mark.parametrize("command", ["diff", "baseline", "catalog"])
def test_a_huge_integer_in_a_json_or_toml_input_is_one_line(tmp_path, command):
    if command == "catalog":
        path = tmp_path / "parts.toml"
        path.write_text(f'[[parts]]\nname = "gyro unbalance"\ncost = {BIG}\n')
        line = _one_line(run("optimize", "type1-paper", "--catalog", path))
        assert "parts.toml" in line and "not valid TOML" in line
        return
    path = tmp_path / "big.json"
    path.write_text('{"times_s": [' + BIG + "]}")
    r = run("diff", path, path) if command == "diff" else run("gate", "type1-paper", "--baseline", path)
    assert "not JSON" in _one_line(r)


@pytest.mark.parametrize("command", ["optimize", "sensitivity"])
def test_a_window_requirement_is_refused_where_it_would_be_judged_at_its_end(tmp_path, command):
    # optimize's linear program and sensitivity's targets are values at one time: a window judged at T1
    # (its largest value can be earlier) would be a wrong answer, so it is refused
    req = "nav_error <= 2 nmi over 0..24 h"
    if command == "optimize":
        parts = tmp_path / "parts.toml"
        parts.write_text('[[parts]]\nname = "gyro unbalance"\ngrades = [{ value = "0.01 deg/h", cost = 1 }]\n')
        r = run("optimize", "type1-paper", "--catalog", parts, "--require", req)
    else:
        r = run("sensitivity", "type1-paper", "--require", req)
    line = _one_line(r)
    assert "expected" in line and "one time ('@ TIME')" in line and "over 0..24 h" in line
