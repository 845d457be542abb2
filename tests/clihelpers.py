"""Run ``errbudget ARGS`` in-process with click's ``CliRunner`` on :data:`errbudget.cli.cli`.

The command group maps errors to exit codes and one stderr line itself, so an in-process run sees
what the console script does, without paying a fresh interpreter's start-up per test. The result
has the attributes of ``subprocess.CompletedProcess`` (``returncode``, ``stdout``, ``stderr``), so a
test converted from a subprocess keeps its assertions word for word. Real-process checks live in
test_script_smoke.py (one per command) and where a process is the point (full device, closed
stdout, signals, fresh start-up).
"""

from __future__ import annotations

import contextlib
import dataclasses

from click.testing import CliRunner

from errbudget.cli import cli


@dataclasses.dataclass(frozen=True)
class Result:
    returncode: int
    stdout: str
    stderr: str


def _runner() -> CliRunner:
    try:
        return CliRunner(mix_stderr=False)  # click < 8.2: keep stderr apart
    except TypeError:
        return CliRunner()  # click >= 8.2 always separates result.stdout and result.stderr


def run(*args, cwd=None, env=None, input=None) -> Result:
    """``errbudget ARGS`` in-process: exit code, stdout and stderr separately.

    ``cwd`` runs it from that folder; ``env`` holds environment variables set (a value of ``None``
    unsets one) for the duration of the call, on top of the test's own environment.
    """
    runner = _runner()
    with contextlib.chdir(cwd) if cwd is not None else contextlib.nullcontext():
        r = runner.invoke(cli, [str(a) for a in args], prog_name="errbudget", env=env,
                          input=input, catch_exceptions=False)
    return Result(r.exit_code, r.stdout, r.stderr)
