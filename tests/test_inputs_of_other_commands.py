"""Inputs read by diff, gate --baseline and optimize --catalog: each refused in one line (exit 2), never a
traceback; a window requirement is judged by optimize at its largest value."""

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


def test_a_window_requirement_is_judged_at_its_largest_value_not_at_its_end(tmp_path):
    # optimize once judged a window at T1 (its largest value can be earlier): now it reports the gate's value
    import json

    req = "nav_error <= 20 nmi over 0..24 h"
    parts = tmp_path / "parts.toml"
    parts.write_text('[[parts]]\nname = "gyro unbalance"\ngrades = [{ value = "0.01 deg/h", cost = 1 }]\n')
    r = run("optimize", "type1-paper", "--catalog", parts, "--require", req, "--format", "json",
            "--write-model", tmp_path / "chosen.toml")
    gate = run("gate", tmp_path / "chosen.toml", "--format", "json")
    assert r.returncode == 0 and gate.returncode == 0, r.stderr + gate.stderr
    (mine,), (theirs,) = json.loads(r.stdout)["design"]["requirements"], json.loads(gate.stdout)["requirements"]
    assert mine["predicted"] == theirs["predicted_si"]
