"""Gate results for CI systems: JUnit XML and the job's step summary.

:func:`write_junit` turns a :class:`~errbudget.ci.gate.GateResult` into
one test case per requirement, :func:`write_junit_error` records a gate that
could not run, and :func:`append_step_summary` appends Markdown to a file such
as ``$GITHUB_STEP_SUMMARY``. The Markdown itself is made in
:mod:`errbudget.render.montecarlo`.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET

from ..errors import ErrbudgetError, InputError
from .gate import BUDGET_BASIS, check_summary, error_summary
from .output import write_bytes


def seconds_text(seconds: float) -> str:
    """A duration as JUnit's ``time`` attribute: seconds with three decimals, no exponent (the
    ``SUREFIRE_TIME`` pattern of Jenkins xunit's ``junit-10.xsd`` allows none).

    Examples
    --------
    >>> seconds_text(0.0123456), seconds_text(2e-7), seconds_text(float("nan"))
    ('0.012', '0.000', '0.000')
    """
    return f"{seconds:.3f}" if seconds == seconds and 0 <= seconds < float("inf") else "0.000"


def _suite(model: str, build_cases, *, tests: int, failures: int, errors: int, skipped: int = 0,
           seconds: float = 0.0) -> ET.Element:
    """One ``<testsuite>`` for ``model``; ``build_cases(suite, classname)`` adds the cases.

    ``seconds`` is the model's evaluation time: the suite's ``time``, shared equally by its cases (one
    budget answers every requirement of a model, so a case has no time of its own).
    """
    suite = ET.Element("testsuite", name=f"errbudget gate: {model}", tests=str(tests), failures=str(failures),
                       errors=str(errors), skipped=str(skipped), time=seconds_text(seconds))
    build_cases(suite, f"errbudget.gate.{model}")
    for case in suite.iter("testcase"):
        case.set("time", seconds_text(seconds / max(tests, 1)))
    return suite


def _basis(result) -> str:
    """`` [the error judged]`` when it is not the free-inertial budget (the filtered or aligned error)."""
    basis = getattr(result, "basis", BUDGET_BASIS)
    return "" if basis == BUDGET_BASIS else f" [{basis}]"


def _write_suites(path, suites) -> None:
    """One ``<testsuites>`` holding ``suites``, written atomically.

    The root carries only what ``junit-10.xsd`` allows it (name, time, tests, failures, errors): the
    skipped count is on each ``<testsuite>``, where the schema has it.
    """
    totals = {k: sum(int(s.get(k)) for s in suites) for k in ("tests", "failures", "errors")}
    root = ET.Element("testsuites", name="errbudget gate", tests=str(totals["tests"]),
                      failures=str(totals["failures"]), errors=str(totals["errors"]),
                      time=seconds_text(sum(float(s.get("time")) for s in suites)))
    root.extend(suites)
    ET.indent(root)
    write_bytes(path, ET.tostring(root, encoding="utf-8", xml_declaration=True) + b"\n")


def _write(path, model: str, build_cases, *, tests: int, failures: int, errors: int, seconds: float = 0.0) -> None:
    """One ``<testsuites>`` with one suite for ``model``."""
    _write_suites(path, [_suite(model, build_cases, tests=tests, failures=failures, errors=errors,
                                seconds=seconds)])


def write_junit(results, path, *, comparison=None, skipped=(), errors=()) -> None:
    """Write gate results as JUnit XML to ``path`` (atomically): one test suite per model, one case per requirement.

    A failing requirement has a ``<failure>`` element whose message gives the
    predicted value, the limit and the largest source; a passing one reports the
    same in ``<system-out>``. Against a baseline each model gets one more case,
    ``baseline (tolerance T)``, failing when one of its values grew by more
    than the tolerance. A skipped model (no requirements) is a suite with one
    ``<skipped>`` case; a model that could not be evaluated is a suite with one
    ``<error>`` case (as :func:`write_junit_error` writes for a run of one), beside
    every other model's suite.

    Parameters
    ----------
    results : GateResult or sequence of errbudget.ci.gate.GateResult
    path : str or os.PathLike
        The XML file to write.
    comparison : errbudget.ci.baseline.BaselineComparison, optional
    skipped : sequence of str
        Names of models without requirements.
    errors : sequence of errbudget.ci.gate.GateError
        Models that could not be evaluated.
    """
    if not isinstance(results, (list, tuple)):
        results = [results]
    suites = []
    for result in results:
        changes = comparison.for_model(result.model) if comparison is not None else ()
        worse = [c for c in changes if c.regressed(comparison.tolerance)] if comparison is not None else []

        def cases(suite, classname, result=result, worse=worse):
            for c in result.checks:
                case = ET.SubElement(suite, "testcase", classname=classname, name=c.requirement.text)
                text = check_summary(c) + _basis(result)
                if not c.passed:
                    ET.SubElement(case, "failure", message=text, type="RequirementNotMet").text = text
                else:
                    ET.SubElement(case, "system-out").text = text
            if comparison is not None:
                name = f"baseline (tolerance {100 * comparison.tolerance:g}%)"
                case = ET.SubElement(suite, "testcase", classname=classname, name=name)
                lines = [f"{c.name}: {c.baseline:.6g} -> {c.new:.6g} {c.unit} "
                         f"({'+inf' if c.change == float('inf') else f'{100 * c.change:+.1f}'}%)" for c in worse]
                if worse:
                    message = f"{len(worse)} value(s) grew by more than {100 * comparison.tolerance:g}% against " \
                              f"{comparison.path}: " + "; ".join(lines)
                    ET.SubElement(case, "failure", message=message, type="BaselineRegression").text = message
                else:
                    ET.SubElement(case, "system-out").text = f"no value grew by more than " \
                                                             f"{100 * comparison.tolerance:g}% against {comparison.path}"

        extra = 1 if comparison is not None else 0
        suites.append(_suite(result.model, cases, tests=len(result.checks) + extra,
                             failures=len(result.failures) + (1 if worse else 0), errors=0,
                             seconds=result.seconds))
    for error in errors:
        suites.append(_suite(error.model, _error_case(error.model, error.message, error.exit_code), tests=1,
                             failures=0, errors=1, seconds=getattr(error, "seconds", 0.0)))
    for name in skipped:
        def skip(suite, classname, name=name):
            case = ET.SubElement(suite, "testcase", classname=classname, name=f"errbudget gate: {name}")
            ET.SubElement(case, "skipped", message="no [[requirements]] in the model file and no --require")

        suites.append(_suite(name, skip, tests=1, failures=0, errors=0, skipped=1))
    _write_suites(path, suites)


def write_junit_error(model: str, message: str, path, *, exit_code: int = 2, seconds: float = 0.0) -> None:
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
    seconds : float
        How long the gate ran before it failed, s (the case's ``time``).
    """
    _write(path, model, _error_case(model, message, exit_code), tests=1, failures=0, errors=1, seconds=seconds)


def _error_case(model: str, message: str, exit_code: int):
    """The case builder of a gate (or one model of it) that could not evaluate: ``errbudget gate: MODEL`` with an
    ``<error>`` element of the one-line message."""
    kind = "InputError" if exit_code == 2 else "NumericalError"

    def cases(suite, classname):
        case = ET.SubElement(suite, "testcase", classname=classname, name=f"errbudget gate: {model}")
        ET.SubElement(case, "error", message=message, type=kind).text = f"{message} (exit {exit_code})"

    return cases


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


def write_gate_error(model: str, message: str, code: int, *, junit=None, summary=None,
                     seconds: float = 0.0) -> list[str]:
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
    seconds : float
        How long the gate ran before it failed, s.

    Returns
    -------
    list of str
        One-line messages of the writes that failed (the gate's own error still
        decides the exit status, so these are only warnings).
    """
    problems = []
    for write, target in ((lambda: write_junit_error(model, message, junit, exit_code=code, seconds=seconds), junit),
                          (lambda: append_step_summary(error_summary(model, message, code), summary), summary)):
        if target:
            try:
                write()
            except ErrbudgetError as exc:
                problems.append(exc.one_line())
    return problems
