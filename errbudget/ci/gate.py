"""The accuracy gate: do the model's predicted errors meet its requirements?

A requirement ``OUTPUT <= LIMIT @ TIME[, k sigma]``
(:mod:`errbudget.model.requirements`) holds when the predicted value — k times the
total RMS of ``OUTPUT`` at ``TIME`` from :func:`errbudget.engine.budget.run_budget`,
times the output's radius for a length limit, divided by ``TIME`` for a rate —
does not exceed ``LIMIT``. A ``horizontal CEP50|CEP95|2DRMS`` requirement is the
statistic of the joint north/east position error, exact for the offset Gaussian
N(m, C): the deterministic sources' responses add into the known offset m, the
random ones' 2×2 covariances with their cross terms into C
(:func:`errbudget.engine.horizontal.horizontal_error`). The gate
evaluates every requirement on one budget run, with the margin (limit −
predicted) and the source that contributes the largest share of the variance
(of the horizontal mean square, σ_N² + σ_E², for a horizontal statistic), so
that a failing build says what to fix. Every value is in the requirement's SI
unit (:attr:`~errbudget.model.requirements.Requirement.si_unit`).

Requirements come from ``--require`` options and from the model file::

    [[requirements]]
    output = "nav_error"
    limit = "1 nmi"        # an angle, or a length (divided by the Earth radius)
    time = "1 h"
    sigma = 1              # optional multiplier k of the RMS, default 1

    [[requirements]]
    output = "horizontal"  # three-axis models: the joint north/east error
    statistic = "CEP50"    # or CEP95, 2DRMS
    limit = "1 nmi/h"      # a length, or a length per time (the value at t divided by t)
    time = "8 h"

:func:`parse_requirements_section` reads that array (registered in
:data:`errbudget.model.modelfile.SECTION_PARSERS`). This module only computes;
:mod:`errbudget.render.junit` writes the result for CI systems.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Sequence


from ..alignment import budget_initial_condition
from ..design.cost import check_peak_grid
from ..design.prediction import window_peak
from ..engine.budget import run_budget
from ..engine.peaks import peak_grid, window_grid
from ..engine.validity import excursions, state_excursions
from ..errors import ErrbudgetError, InputError, LinearRangeError, NumericalError, RequirementError
from ..filtering.run import filtered_budget
from ..filtering.window import filter_window_peak
from ..model.fixes import model_fixes
from ..model.parameters import Model
# the value of a requirement on a budget lives with the engine (design studies use it too); re-exported here
from ..engine.predict import predict  # noqa: F401

# the [[requirements]] table and --require strings share one parser, in errbudget.model.requirements
from ..model.requirements import (  # noqa: F401
    REQUIREMENT_KEYS,
    Requirement,
    parse_requirement,
    parse_requirements_section,
)
from ..plant.mechanisation import outputs


@dataclass(frozen=True)
class RequirementCheck:
    """One requirement evaluated against the budget.

    Attributes
    ----------
    requirement : Requirement
    total_rms : float
        Total RMS of the output at the requirement's time, rad; for a
        horizontal statistic the distance RMS √(σ_N² + σ_E²), m.
    predicted : float
        The value compared with the limit, in ``requirement.si_unit`` (m, rad,
        m/s, rad/s): k times the total RMS (times the output's radius for a
        length, divided by the time for a rate), or the horizontal statistic.
    limit : float
        The limit, in ``requirement.si_unit``.
    largest_source : str
        The source with the largest contribution at that time.
    largest_share : float
        Its share of the total variance (horizontal: of σ_N² + σ_E²), 0…1.
    time : float or None
        When the predicted value occurs, s: the requirement's time, or for a
        window ``over T0..T1`` where in it the largest value is (``total_rms``,
        ``largest_source`` and ``largest_share`` are then those at that time).
    """

    requirement: Requirement
    total_rms: float
    predicted: float
    limit: float
    largest_source: str
    largest_share: float
    time: float | None = None

    @property
    def unit(self) -> str:
        """The SI unit of ``predicted``, ``limit`` and ``margin``."""
        return self.requirement.si_unit

    @property
    def passed(self) -> bool:
        """True when the predicted value is finite and does not exceed the limit (fails closed)."""
        return math.isfinite(self.predicted) and math.isfinite(self.limit) and self.predicted <= self.limit

    @property
    def margin(self) -> float:
        """Limit − predicted, in :attr:`unit` (negative when the requirement fails)."""
        return self.limit - self.predicted

    @property
    def margin_fraction(self) -> float:
        """Margin as a fraction of the limit."""
        return self.margin / self.limit


@dataclass(frozen=True)
class GateResult:
    """Every requirement of one model, evaluated.

    Attributes
    ----------
    model, mechanisation : str
    radius : float
        Earth radius, m.
    checks : tuple of RequirementCheck
    times : tuple of float
        The requirement times, s (sorted, unique).
    outputs : tuple of str
        The model's outputs.
    total_rms : numpy.ndarray or None, shape (len(times), len(outputs))
        Total RMS of every output at every requirement time, rad (what a
        baseline comparison checks beside the requirements).
    model_path : str or None
        The model file, when loaded from one.
    basis : str
        Which error was gated (:attr:`ErrorSource.basis`): the free-inertial budget, the filtered
        or the aligned error.
    seconds : float
        Wall-clock time the evaluation took, s (the budget and every check; the JUnit ``time``).
    """

    model: str
    mechanisation: str
    radius: float
    checks: tuple[RequirementCheck, ...]
    times: tuple[float, ...] = ()
    outputs: tuple[str, ...] = ()
    total_rms: object = None
    model_path: str | None = None
    basis: str = "free-inertial budget"
    seconds: float = 0.0

    @property
    def passed(self) -> bool:
        """True when every requirement holds."""
        return all(c.passed for c in self.checks)

    @property
    def failures(self) -> tuple[RequirementCheck, ...]:
        """The requirements that fail."""
        return tuple(c for c in self.checks if not c.passed)


@dataclass(frozen=True)
class GateError:
    """A model of a gate run that could not be evaluated (bad input or a numerical failure).

    A gate over several models evaluates every model it can; each one that cannot is recorded like
    this beside the others' :class:`GateResult`, and the run's exit status is the worst of them.

    Attributes
    ----------
    model : str
        The model's name (its argument, when it could not be loaded).
    message : str
        The one-line error message.
    exit_code : int
        2 (bad input) or 3 (numerical failure or internal error).
    """

    model: str
    message: str
    exit_code: int

    @property
    def kind(self) -> str:
        """``"InputError"`` (exit 2) or ``"NumericalError"`` (exit 3): the JUnit error type."""
        return "InputError" if self.exit_code == 2 else "NumericalError"


#: The errors a gate can judge (:class:`ErrorSource`).
ERROR_KINDS = ("budget", "filter", "aligned")


@dataclass(frozen=True)
class ErrorSource:
    """Which of the tool's predicted errors a requirement is judged on.

    Attributes
    ----------
    kind : {"budget", "filter", "aligned"}
        ``budget``: the free-inertial budget (:func:`errbudget.engine.budget.run_budget`);
        ``filter``: the actual estimation error of the onboard filter aided by fixes
        (:func:`errbudget.filtering.run.run_filter`), just before a fix at a fix time (the top of
        the sawtooth, as ``allocate --filter``); ``aligned``: the budget started from the alignment
        covariance (:func:`errbudget.alignment.budget_initial_condition`, as ``budget --aligned``).
    fixes : tuple of Fix or None
        The filter's fixes; None takes each model's ``[[fixes]]``.
    design : Model or None
        The onboard filter's own model (None: the truth model).
    omit : tuple of str
        Sources the onboard filter does not model.
    """

    kind: str = "budget"
    fixes: tuple | None = None
    design: Model | None = None
    omit: tuple[str, ...] = ()

    def __post_init__(self):
        if self.kind not in ERROR_KINDS:
            raise InputError(f"expected an error source in {', '.join(ERROR_KINDS)}, found {self.kind!r}",
                             field="source")
        if self.kind != "filter" and (self.fixes is not None or self.design is not None or self.omit):
            raise InputError(f"fixes, a design and omitted sources belong to the filtered error, found them "
                             f"with {self.kind!r}", field="source")

    def model_fixes(self, model: Model) -> tuple:
        """The fixes of ``model``'s filter: :attr:`fixes`, else its ``[[fixes]]``.

        Raises
        ------
        InputError
            When there are none.
        """

        fixes = tuple(self.fixes) if self.fixes is not None else tuple(model_fixes(model))
        if not fixes:
            raise InputError(f"the filtered error needs fixes: model {model.name!r} has no [[fixes]]; give "
                             "--fix, e.g. --fix 'north,east 50 m every 1 h'", field="fixes")
        return fixes

    def basis(self, model: Model) -> str:
        """A sentence on what was gated, for the verdict and the JSON."""
        if self.kind == "aligned":
            return "aligned budget (from the alignment covariance)"
        if self.kind == "budget":
            return "free-inertial budget"
        fixes = "; ".join(f.text or f.label for f in self.model_fixes(model))
        if self.design is None:
            design = "design = truth" + (f" without {', '.join(self.omit)}" if self.omit else "")
        else:
            design = f"design model {self.design.path or self.design.name}" + \
                (f" without {', '.join(self.omit)}" if self.omit else "")
        return f"actual error of the onboard filter ({design}; fixes: {fixes})"


def predicted_errors(model: Model, times: Sequence[float], source: ErrorSource | None = None):
    """The per-source errors of ``model`` at exactly ``times`` from which every requirement's value is computed.

    The one interface behind the gate for every error it judges: whichever ``source``, the result has the
    shape of :class:`errbudget.engine.budget.BudgetResult` at ``times`` (rows with their RMS, output
    mean-square matrices and, for deterministic sources, signed responses), so that :func:`predict`
    computes a requirement's statistic the same way on each.

    Parameters
    ----------
    model : Model
    times : sequence of float
        s, sorted, unique, ≥ 0.
    source : ErrorSource, optional
        Default: the free-inertial budget.

    Returns
    -------
    errbudget.engine.budget.BudgetResult
        For the filter, its rows (truth sources, then each fix series' noise) just before a fix at a fix
        time; for ``aligned``, the budget with its ``initial misalignment`` row.

    Raises
    ------
    InputError
        For a filter without fixes or with a bad design (see :func:`errbudget.filtering.run.run_filter`).
    NumericalError
        For an unstable loop or a covariance that is not finite.
    """

    source = source or ErrorSource()
    times = [float(t) for t in times]
    if source.kind == "budget":
        return run_budget(model, times)
    if source.kind == "aligned":

        aligned, initial = budget_initial_condition(model)
        return run_budget(aligned, times, initial_condition=initial)

    return filtered_budget(model, times, fixes=source.model_fixes(model), design=source.design, omit=source.omit)


def describe_error(exc: BaseException) -> tuple[str, int]:
    """The one-line message and exit status a gate records for a model that raised ``exc``: an errbudget
    error's own (2 or 3); anything else is an internal error (3)."""
    if isinstance(exc, ErrbudgetError):
        line = exc.one_line() if hasattr(exc, "one_line") else str(exc)
        return " ".join(line.split()), exc.exit_code
    return " ".join(f"internal error: {type(exc).__name__}: {exc}".split()), 3


@dataclass(frozen=True)
class GateRun:
    """The outcome of a gate over several models: who passed, who failed, who could not be evaluated.

    Attributes
    ----------
    results : tuple of GateResult
        One per model evaluated, in argument order.
    skipped : tuple of str
        Models without requirements (only with several models), by name.
    errors : tuple of GateError
        One per model that could not be evaluated, in argument order.
    raised : tuple of BaseException
        The exception behind each of ``errors``.
    models : dict of str to Model
        The evaluated models by name.
    """

    results: tuple[GateResult, ...]
    skipped: tuple[str, ...]
    errors: tuple[GateError, ...]
    raised: tuple[BaseException, ...]
    models: dict

    @property
    def worst(self) -> int | None:
        """Index of the error whose exit status is the run's (the highest, 3 over 2; the first of equals),
        or None when every model was evaluated."""
        if not self.errors:
            return None
        return max(range(len(self.errors)), key=lambda i: (self.errors[i].exit_code, -i))

    def check_any(self) -> None:
        """Raise :class:`RequirementError` when no model was evaluated because none states requirements."""
        if not self.results and not self.errors:
            raise RequirementError(f"none of the {len(self.skipped)} models states requirements: give --require "
                                   "'OUTPUT <= VALUE @ TIME' or a [[requirements]] array in a model file",
                                   field="requirements")


def gate_models(names: Sequence[str | None], load, *, extra: Sequence[Requirement] = (),
                source: ErrorSource | None = None, describe=describe_error) -> GateRun:
    """Evaluate every model of ``names``: one that cannot be evaluated is recorded, and the others still run.

    Parameters
    ----------
    names : sequence of str or None
        Model arguments (a path or a shipped name; None for the default, ``type1-paper``).
    load : callable
        ``load(name) -> Model``.
    extra : sequence of Requirement
        Added to every model's ``[[requirements]]``.
    source : ErrorSource, optional
        What is judged (default: the free-inertial budget).
    describe : callable
        ``describe(exception) -> (one-line message, exit status)`` of a model that raised
        (default :func:`describe_error`).

    Returns
    -------
    GateRun
        With several models, one without requirements is skipped; with one, that is its error. A model
        given twice (by name) is an error of its own.
    """
    results, skipped, errors, raised, used, seen = [], [], [], [], {}, {}
    for arg in names:
        name = arg or "type1-paper"
        try:
            m = load(arg)
            name = m.name
            if m.name in seen:
                raise InputError(f"model {m.name!r} is given twice ({seen[m.name]} and {arg}); each model once",
                                 field="MODEL")
            seen[m.name] = arg
            reqs = model_requirements(m) + tuple(extra)
            if not reqs and len(names) > 1:
                skipped.append(m.name)
                continue
            if not reqs:
                collect_requirements(m, ())          # the "no requirements" error
            results.append(evaluate(m, reqs, source=source))
            used[m.name] = m
        except Exception as exc:
            line, code = describe(exc)
            errors.append(GateError(name, line, code))
            raised.append(exc)
    return GateRun(results=tuple(results), skipped=tuple(skipped), errors=tuple(errors), raised=tuple(raised),
                   models=used)


def model_requirements(model: Model) -> tuple[Requirement, ...]:
    """The requirements in the model file's ``[[requirements]]`` array (empty if none)."""
    return tuple(model.extra.get("requirements", ()))


def collect_requirements(model: Model, texts: Sequence[str] = ()) -> tuple[Requirement, ...]:
    """The model file's requirements followed by those given as text (``--require``).

    Raises
    ------
    RequirementError
        For a text that does not parse, or when there is no requirement at all.
    """
    reqs = model_requirements(model) + tuple(parse_requirement(t, field="--require") for t in texts)
    if not reqs:
        raise RequirementError("no requirements: give --require 'OUTPUT <= VALUE @ TIME' or a [[requirements]] "
                               "array in the model file", field="requirements")
    return reqs


def evaluate(model: Model, requirements: Sequence[Requirement], *, source: ErrorSource | None = None) -> GateResult:
    """Evaluate ``requirements`` against the predicted error of ``model`` (:func:`predicted_errors`).

    Parameters
    ----------
    model : Model
        A validated model.
    requirements : sequence of Requirement
        At least one.
    source : ErrorSource, optional
        Which error: the free-inertial budget (default), the filtered or the aligned one.

    Returns
    -------
    GateResult

    Raises
    ------
    RequirementError
        For an empty list, a requirement on an output the model does not have
        (``horizontal`` on a single-axis model), a length limit on an output
        that is not a position (``azimuth``), or a limit that is not a finite
        positive number.
    NumericalError
        The gate fails closed (:func:`check_prediction`): a predicted value
        that is not finite, or exactly zero at t > 0 from a model whose sources
        are all nonzero, is never a pass; nor is one outside the small-angle
        range (:func:`check_linear`).

    Examples
    --------
    >>> from errbudget.model.modelfile import load_default
    >>> result = evaluate(load_default(), [parse_requirement("nav_error <= 1 nmi @ 1 h")])
    >>> result.passed, result.checks[0].largest_source, result.checks[0].unit
    (True, 'gyro unbalance', 'm')
    """

    started = time.perf_counter()
    reqs = tuple(requirements)
    if not reqs:
        raise RequirementError("expected at least one requirement", field="requirements")
    for r in reqs:
        if not (math.isfinite(r.limit) and r.limit > 0 and math.isfinite(r.time) and math.isfinite(r.sigma)):
            raise RequirementError(f"expected a finite positive limit, a finite time and a finite sigma in "
                                   f"{r.text!r}", field="requirements")
    names = outputs(model.mechanisation)
    for r in reqs:
        r.check_outputs(names)
        if r.window:   # before any work: a window's search grid is held in memory
            check_peak_grid(model, r.start, r.time, text=r.text, field="requirements")
    times = sorted({r.time for r in reqs})
    source = source or ErrorSource()
    budget = predicted_errors(model, times, source)
    windowed, initial = model, None       # the model a window is searched on (aligned: with its initial state)
    if source.kind == "aligned":
        windowed, initial = budget_initial_condition(model)
    # the plant's angle states (the truth's, for the filter) at every requirement time and over every window
    state_times = sorted(set(times).union(*(peak_grid(r.start, r.time).tolist() for r in reqs if r.window)))
    check_linear(budget, model, states=state_excursions(windowed, state_times, initial_condition=initial,
                                                        distinct=source.kind != "filter"))
    checks = []
    grids: dict = {}      # (T0, T1) -> the budget on that window's search grid, shared by its requirements
    for r in reqs:
        if r.window and source.kind == "filter":   # the sawtooth's largest value, and the shares there
            found = filter_window_peak(model, r, fixes=source.model_fixes(model), design=source.design,
                                       omit=source.omit)
            at = predicted_errors(model, [found.time], source)
            check_linear(at, model)
            _, rms, shares = predict(at, model, r, 0, time=found.time)
            predicted, when, names = found.value, found.time, [c.name for c in at.contributions]
        elif r.window:   # the largest value over the window, and where it is; the shares there
            if (r.start, r.time) not in grids:
                grids[r.start, r.time] = run_budget(windowed, window_grid(windowed, r.start, r.time),
                                                    initial_condition=initial)
            found = window_peak(windowed, r, initial_condition=initial, budget=grids[r.start, r.time])
            at = run_budget(windowed, [found.time], initial_condition=initial)
            check_linear(at, model)
            _, rms, shares = predict(at, model, r, 0, time=found.time)
            predicted, when, names = found.value, found.time, [c.name for c in at.contributions]
        else:
            predicted, rms, shares = predict(budget, model, r, times.index(r.time))
            when, names = r.time, [c.name for c in budget.contributions]
        check_prediction(model, r, predicted)
        top_share, top_name = max(zip(shares, names), key=lambda s: s[0]) if shares else (0.0, "")
        checks.append(RequirementCheck(requirement=r, total_rms=rms, predicted=predicted, limit=r.limit,
                                       largest_source=top_name, largest_share=top_share, time=when))
    return GateResult(model=model.name, mechanisation=model.mechanisation, radius=budget.radius,
                      checks=tuple(checks), times=tuple(times), outputs=tuple(budget.outputs),
                      total_rms=budget.total_rms, model_path=getattr(model, "path", None),
                      basis=source.basis(model), seconds=time.perf_counter() - started)


def check_linear(budget, model: Model, *, states=()) -> None:
    """Refuse predictions outside the small-angle range of the linear model (:mod:`errbudget.engine.validity`):
    an output of ``budget``, or an angle state among ``states`` (:func:`~errbudget.engine.validity.state_excursions`).

    Raises
    ------
    LinearRangeError
        With every row (source, or the total), output or angle state and time outside it: such a prediction
        cannot be trusted, so the gate neither passes nor fails it (exit 3).
    """

    found = excursions(budget) + tuple(states)
    if found:
        raise LinearRangeError(f"gate: model {model.name!r}", found, consequence="a gate never passes on it")


def check_prediction(model: Model, requirement: Requirement, predicted: float) -> None:
    """Fail closed: refuse a predicted value (in the requirement's SI unit) that cannot be a real prediction of ``model``.

    The second line of defence behind the model file's validation: a value that
    is not finite (nan or inf from an absurd input or an overflow), or exactly
    zero at t > 0 when every source of the model has a nonzero magnitude (such a
    model cannot predict an exact zero: its contributions add in quadrature), is
    a numerical failure (exit 3), never a pass.

    Raises
    ------
    NumericalError
        With the requirement, the value found and what to check.
    """
    r = requirement
    if not math.isfinite(predicted):
        raise NumericalError(f"gate: the predicted value of {r.text!r} is {predicted!r}, not a finite number; check "
                             "the model's source magnitudes and parameters for nan, inf or absurd values "
                             "(a gate never passes on it)")
    if predicted == 0 and r.time > 0 and model.sources and all(s.value != 0 for s in model.sources):
        raise NumericalError(f"gate: the predicted value of {r.text!r} is exactly 0, which a model whose "
                             f"{len(model.sources)} sources are all nonzero cannot give at t > 0; check the "
                             "model's parameters and that its sources act on channels that reach "
                             f"{r.output!r} (a gate never passes on it)")
