"""Gate results for CI systems: JUnit XML and the job's step summary.

:func:`write_junit` turns a :class:`~errbudget.analysis.gate.GateResult` into
one test case per requirement, :func:`write_junit_error` records a gate that
could not run, and :func:`append_step_summary` appends Markdown to a file such
as ``$GITHUB_STEP_SUMMARY``. The Markdown itself is made in
:mod:`errbudget.render.checks`.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET

from ..errors import ErrbudgetError, InputError
from .checks import check_summary, error_summary
from .output import write_bytes


def _write(path, model: str, build_cases, *, tests: int, failures: int, errors: int) -> None:
    """One ``<testsuites>`` with one suite for ``model``; ``build_cases(suite, classname)`` adds the cases."""
    suite = ET.Element("testsuite", name=f"errbudget gate: {model}", tests=str(tests), failures=str(failures),
                       errors=str(errors), skipped="0", time="0")
    build_cases(suite, f"errbudget.gate.{model}")
    root = ET.Element("testsuites", name="errbudget gate", tests=str(tests), failures=str(failures),
                      errors=str(errors), time="0")
    root.append(suite)
    ET.indent(root)
    write_bytes(path, ET.tostring(root, encoding="utf-8", xml_declaration=True) + b"\n")


def write_junit(result, path) -> None:
    """Write ``result`` as JUnit XML to ``path`` (atomically): one test case per requirement.

    A failing requirement has a ``<failure>`` element whose message gives the
    predicted value, the limit and the largest source; a passing one reports the
    same in ``<system-out>``.

    Parameters
    ----------
    result : errbudget.analysis.gate.GateResult
    path : str or os.PathLike
        The XML file to write.
    """
    def cases(suite, classname):
        for c in result.checks:
            case = ET.SubElement(suite, "testcase", classname=classname, name=c.requirement.text, time="0")
            text = check_summary(c, result.radius)
            if not c.passed:
                ET.SubElement(case, "failure", message=text, type="RequirementNotMet").text = text
            else:
                ET.SubElement(case, "system-out").text = text

    _write(path, result.model, cases, tests=len(result.checks), failures=len(result.failures), errors=0)


def write_junit_error(model: str, message: str, path, *, exit_code: int = 2) -> None:
    """JUnit XML for a gate that could not evaluate its requirements (exit 2 or 3).

    One test case, ``errbudget gate: MODEL``, with an ``<error>`` element
    holding the one-line message, so that CI shows an error rather than "no
    test results". Written atomically, like :func:`write_junit`.

    Parameters
    ----------
    model : str
        The model's name.
    message : str
        The one-line error message.
    path : str or os.PathLike
        The XML file to write.
    exit_code : int
        2 (an input error) or 3 (a numerical error).
    """
    kind = "InputError" if exit_code == 2 else "NumericalError"

    def cases(suite, classname):
        case = ET.SubElement(suite, "testcase", classname=classname, name=f"errbudget gate: {model}", time="0")
        ET.SubElement(case, "error", message=message, type=kind).text = f"{message} (exit {exit_code})"

    _write(path, model, cases, tests=1, failures=0, errors=1)


def append_step_summary(text: str, path: str | os.PathLike) -> None:
    """Append ``text`` (Markdown) to a CI job summary file such as ``$GITHUB_STEP_SUMMARY``.

    Raises
    ------
    InputError
        If the file cannot be opened for appending.
    """
    try:
        with open(path, "a", encoding="utf-8") as fh:
            fh.write(text if text.endswith("\n") else text + "\n")
    except OSError as exc:
        raise InputError(f"cannot append to {str(path)!r} ({exc.strerror})", field="GITHUB_STEP_SUMMARY") from None


def write_gate_error(model: str, message: str, code: int, *, junit=None, summary=None) -> list[str]:
    """Record a gate that ends in exit 2 or 3: the JUnit ``<error>`` case and the summary's ERROR line.

    Parameters
    ----------
    model : str
        The model's name.
    message : str
        The gate's one-line error message.
    code : int
        Its exit status (2 or 3).
    junit, summary : str or os.PathLike, optional
        The JUnit file and the step-summary file; each skipped when None.

    Returns
    -------
    list of str
        One-line messages of the writes that failed (the gate's own error still
        decides the exit status, so these are only warnings).
    """
    problems = []
    for write, target in ((lambda: write_junit_error(model, message, junit, exit_code=code), junit),
                          (lambda: append_step_summary(error_summary(model, message, code), summary), summary)):
        if target:
            try:
                write()
            except ErrbudgetError as exc:
                problems.append(exc.one_line())
    return problems
