"""Bad input on the command line: exit 2 with one line naming file, field and expectation; never exit 0, 1 or 3."""

from __future__ import annotations

import os
import pathlib
import re

import pytest
from click.testing import CliRunner

from errbudget.cli import main

ROOT = pathlib.Path(__file__).resolve().parents[1]
TYPE1 = (ROOT / "models" / "type1-paper.toml").read_text(encoding="utf-8")
TYPE1_3AXIS = (ROOT / "models" / "type1-3axis.toml").read_text(encoding="utf-8")


def run_main(*args) -> tuple[int, str, str]:
    with CliRunner().isolation() as (out, err, _):
        try:
            main(list(args))
            code = 0
        except SystemExit as exc:
            code = exc.code
    return code, out.getvalue().decode(), err.getvalue().decode()


def _set(text: str, key: str, value: str) -> str:
    new, n = re.subn(rf"(?m)^{key}\s*=.*$", f"{key} = {value}", text, count=1)
    assert n == 1, key
    return new


def _no_sources(text: str) -> str:
    head = text.split("[[sources]]")[0].replace('mechanisation = "type1"', 'mechanisation = "type1"\nsources = []', 1)
    tail = text[text.index("[[requirements]]"):] if "[[requirements]]" in text else ""
    return head + tail


BAD_MODELS = {
    "nan ellipticity": (_set(TYPE1_3AXIS, "ellipticity", "nan"), r"earth.ellipticity: expected a finite value"),
    "inf damping": (_set(TYPE1, "damping", "inf"), r"platform.damping: expected a finite value"),
    "huge radius": (_set(TYPE1, "radius", '"1e300 m"'), r"earth.radius: expected 100000 m .. 1e\+08 m"),
    "huge bandwidth": (_set(TYPE1, "bandwidth", '"1e300 rad/s"'), r"platform.bandwidth: expected"),
    "tiny lag": (_set(TYPE1, "lag", '"1e-300 s"'), r"tuning.lag: expected 0 or 0.001 s .. 100 s"),
    "tiny gimbal inertia": (_set(TYPE1, "gimbal_inertia", '"1e-300 kg*m^2"'), r"platform.gimbal_inertia: expected"),
    "huge gravity": (_set(TYPE1, "gravity", '"1e300 m/s^2"'), r"earth.gravity: expected 0.1"),
    "huge drift torque": (TYPE1.replace('value = "0.01 deg/h"', 'value = "1e300 dyn*cm"'),
                          # in the unit written: 1e-4 rad/s times H = 1e5 g cm^2/s is 10 dyn cm
                          r"sources.gyro unbalance.value: expected \|value\| <= 10 dyn\*cm \(20.6 deg/h\)"),
    "huge drift": (TYPE1.replace('value = "0.01 deg/h"', 'value = "1e300 deg/h"'),
                   r"sources.gyro unbalance.value: expected \|value\| <= 20.6 deg/h"),
    "latitude 91": (_set(TYPE1_3AXIS, "latitude", '"91 deg"'), r"earth.latitude: expected -89 deg .. 89 deg"),
    "latitude near the pole": (_set(TYPE1_3AXIS, "latitude", '"89.9999 deg"'), r"earth.latitude: expected -89 deg"),
    "speed of light": (_set((ROOT / "models" / "type2-3axis.toml").read_text(), "speed", '"3e8 m/s"'),
                       r"motion.speed: expected 0 .. 15\d\d m/s \(0.2 sqrt\(r g\)"),
    "no sources": (_no_sources(TYPE1), r"sources: expected at least one"),
}


@pytest.mark.parametrize("name", sorted(BAD_MODELS))
def test_gate_on_a_bad_model_never_exits_0(tmp_path, name):
    text, message = BAD_MODELS[name]
    path = tmp_path / "m.toml"
    path.write_text(text, encoding="utf-8")
    for command in ("validate", "gate"):
        code, out, err = run_main(command, str(path))
        assert code == 2, (command, err)
        assert out == "" and len(err.strip().splitlines()) == 1, err
        assert re.search(rf"^errbudget: {re.escape(str(path))}: {message}", err), err


def test_gate_on_a_nan_model_through_the_console_entry_point(tmp_path):
    """In-process through ``cli.main``; the installed script runs ``gate`` in test_script_smoke.py."""
    path = tmp_path / "nan.toml"
    path.write_text(BAD_MODELS["nan ellipticity"][0], encoding="utf-8")
    returncode, stdout, stderr = run_main("gate", str(path))
    assert returncode == 2 and stdout == ""
    assert stderr.strip() == f"errbudget: {path}: earth.ellipticity: expected a finite value, found nan"


def test_tiny_ellipticity_is_valid_and_runs(tmp_path):
    path = tmp_path / "e.toml"
    path.write_text(_set(TYPE1_3AXIS, "ellipticity", "1e-300"), encoding="utf-8")
    code, _, err = run_main("budget", str(path), "--at", "1 h")
    assert code == 0, err


def test_files_that_are_not_regular_text(tmp_path):
    code, _, err = run_main("validate", "/dev/zero")
    assert code == 2 and err.strip() == "errbudget: /dev/zero: expected a regular file, found a device"
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    code, _, err = run_main("validate", str(fifo))          # refused before open(): no hang
    assert code == 2 and err.strip().endswith("expected a regular file, found a FIFO")
    big = tmp_path / "big.toml"
    big.write_text("# " + "x" * (1 << 20) + "\n")
    code, _, err = run_main("validate", str(big))
    assert code == 2 and "expected a model file of at most 1048576 bytes" in err
    latin = tmp_path / "latin.toml"
    latin.write_bytes(TYPE1.replace("Åström", "\xc5str\xf6m").encode("latin-1"))
    code, _, err = run_main("validate", str(latin))
    assert code == 2 and re.search(r"latin.toml: expected UTF-8 text, found the byte 0xc5 at offset \d+$", err.strip())


def test_bom_is_accepted_and_single_axis_latitude_noted(tmp_path):
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + TYPE1.encode())
    code, _, err = run_main("validate", str(path))
    assert code == 0, err
    assert "note: single-axis model: the budget does not use earth.latitude" in err


@pytest.mark.parametrize("args, message", [
    (("budget", "--at", ""), "expected at least one time"),
    (("budget", "--at", "1e300 s"), "expected a time from 0 s to 1e+07 s"),
    (("align", "--duration", "1e12 s"), "expected a time from 0 s to 1e+07 s"),
    (("sweep", "--vary", "tuning.mistuning=1e-3", "--metric", "peak nav_error over 0..1e300 s"),
     "metric: expected a time from 0 s to 1e+07 s"),
    (("sweep", "--vary", "tuning.mistuning=1e-3", "--metric", "peak nav_error over 0..1e12 s"),
     "metric: expected a time from 0 s to 1e+07 s"),
    (("sweep", "--vary", "tuning.mistuning=1", "--metric", "nav_error @ 1 h"),
     "tuning.mistuning: expected -1 < value < 1, found '1'"),
    (("gate", "--require", "nav_error <= 1 nmi @ 1 h, 1.2.3 sigma"), "expected a number before 'sigma'"),
    (("gate", "--require", "nav_error <= 1 nmi @ 1 h, e sigma"), "expected a number before 'sigma'"),
    (("gate", "--require", "nav_error <= 1 nmi @ 1 h, - sigma"), "expected a number before 'sigma'"),
    (("gate", "--require", "nav_error <= 1e-300 nmi @ 1 h"), "expected a limit from 0.001 m to 2e+07 m"),
    (("gate", "--require", "nav_error <= 1 nmi @ 1 h, 1e308 sigma"), "expected k sigma with k from 0.1 to 10"),
    (("gate", "--require", "nav_error <= 1 nmi @ 1 h, 1e999 sigma"), "expected k sigma with k from 0.1 to 10"),
])
def test_bad_options_exit_2(args, message):
    code, out, err = run_main(*args)
    assert code == 2, err
    assert message in err and "Traceback" not in err and out == ""


def test_swept_pendulum_torque_means_what_the_model_file_means(tmp_path):
    out = tmp_path / "s.csv"
    code, _, err = run_main("sweep", "--vary", "sources.pendulum friction.value=5 dyn*cm", "--metric",
                            "nav_error @ 1 h", "--format", "csv", "-o", str(out))
    assert code == 0, err
    header, row = out.read_text().splitlines()[:2]
    assert header.startswith("sources_pendulum_friction_value [dyn*cm],")
    assert float(row.split(",")[0]) == 5.0
