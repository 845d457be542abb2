"""Sensitivities: which source or plant parameter moves the error most (``errbudget sensitivity``).

For a *target* T (the total RMS of an output at a time, rad, or the value of a
requirement as the gate computes it, :func:`errbudget.engine.predict.predict`) and a
parameter p the elasticity is

.. math::  E = \\frac{\\partial \\ln T}{\\partial \\ln p} = \\frac{p}{T}\\,\\frac{\\partial T}{\\partial p},

the percentage change of the error per percent of the parameter; where p = 0 the
derivative :math:`\\partial T / \\partial p` itself is given (per display unit of p).

**Source magnitudes** enter exactly: the sources are independent and source i's
variance is proportional to :math:`m_i^2`, so :math:`T^2 = \\sum_i c_i^2` gives
:math:`E_i = c_i^2 / T^2`, its share of the variance. A horizontal error is N(m, C), the
deterministic sources' responses :math:`y_i` adding into the known offset m and the others'
covariances :math:`C_i` into C; for 2DRMS, :math:`2\\sqrt{\\operatorname{tr} C + |m|^2}`,
:math:`E_i = (\\operatorname{tr} C_i + y_i \\cdot m)/(\\operatorname{tr} C + |m|^2)`. A CEP is a
nonlinear function of (m, C); its elasticity is the central difference of
:math:`\\ln \\mathrm{CEP}(C + ((1\\pm h)^2 - 1) C_i,\\; m \\pm h y_i)` in :math:`\\ln(1 \\pm h)`, on
the rows of one budget run (no new propagation).

**A window requirement** ``over T0..T1``: the target is its largest value over the window,
:math:`T = \\max_t v(t, p)` (:func:`errbudget.design.prediction.window_peak`, the gate's). Where that
maximum is unique, at :math:`t^*` inside the window or at one of its ends, the envelope theorem gives
:math:`\\partial T / \\partial p = \\partial v / \\partial p\\,(t^*)` (inside, :math:`\\partial v / \\partial t = 0`
there; at an end the maximum stays at that end for a small change, the one-sided value): the source
elasticities are those above at :math:`t^*`, and a plant parameter's differences are of the window maxima of
the two runs. Where two maxima tie (every half Schuler period of an undamped oscillation) T has a kink and
no derivative; the one at the earliest of them is reported.

**Plant parameters** (``tuning.mistuning``, ``tuning.lag``, inertias, damping,
``earth.latitude``, ``motion.speed`` …, :mod:`errbudget.model.keys`) enter the
loops nonlinearly: central differences of budget runs,
:math:`D(h) = (T(p + h) - T(p - h)) / 2h` with :math:`h = 10^{-3} |p|` (or
:math:`10^{-3}` display units at p = 0), at h and h/2. The two must agree to
:data:`AGREE_RTOL` (relative to the larger, over every target); then the
Richardson extrapolation :math:`(4 D(h/2) - D(h))/3` (error :math:`O(h^4)`) is
reported, else the step is divided by 8 and tried again, up to :data:`STEP_TRIES`
times (``converged`` False after that). Where h/2 is outside a range with a gap
(``tuning.lag`` is 0 or at least 1 ms) the steps are 2h and h. Where p - h leaves the model's valid range
(a negative lag, an unstable loop) the forward differences
:math:`(T(p + h) - T(p))/h` with :math:`2 D(h/2) - D(h)` are used instead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .cost import check_peak_grid
from .floored import floored
from .prediction import window_peak
from ..engine.budget import run_budget
from ..engine.predict import horizontal_rows, predict
from ..engine.horizontal import output_radius, statistic
from ..errors import InputError
from ..model.keys import get_value, parameter_keys, resolve_key, with_value
from ..model.parameters import Model
from ..model.requirements import Requirement
from ..plant.mechanisation import outputs
from ..plant.voyage import legs_of

#: The plant parameters differentiated by default (those the model has).
DEFAULT_PARAMS = ("tuning.mistuning", "tuning.lag", "pendulum.unbalance", "pendulum.moment_of_inertia",
                  "gyro.float_inertia", "gyro.float_damping", "platform.gimbal_inertia", "platform.damping",
                  "platform.bandwidth", "earth.latitude", "motion.speed", "motion.course")
#: Relative step of the first central difference (of |p|; of one display unit at p = 0).
STEP = 1e-3
#: Agreement of D(h) and D(h/2), relative to the largest |D| over the targets, for convergence.
AGREE_RTOL = 1e-3
#: Steps tried (each 8 times smaller) before a derivative is reported as not converged.
STEP_TRIES = 3
#: Relative rounding of a budget run's values, over which a difference quotient is noise.
NOISE_RTOL = 1e-10
#: Relative step of the CEP elasticity of a source (a central difference of the statistic alone).
CEP_STEP = 1e-4


@dataclass(frozen=True)
class Target:
    """What is differentiated: ``requirement``'s value (its SI unit), or the total RMS of ``output`` at ``time`` (rad)."""

    label: str
    unit: str
    time: float
    output: str
    requirement: Requirement | None = None


@dataclass(frozen=True)
class Sensitivity:
    """One source magnitude or plant parameter against every target.

    Attributes
    ----------
    name : str
        The key (``tuning.mistuning``, ``sources.gyro unbalance.value``).
    kind : str
        ``"source"`` or ``"parameter"``.
    value : float
        Its value, SI; ``unit`` and ``unit_scale`` its display unit and the SI value of one.
    elasticity : numpy.ndarray, shape (targets,)
        ∂ln T / ∂ln p (nan where p = 0).
    derivative : numpy.ndarray, shape (targets,)
        ∂T / ∂p per display unit of p, in each target's unit.
    method : str
        ``"exact"``, ``"central"`` or ``"forward"``.
    step : float
        The last step used, SI (0 for exact).
    converged : bool
        Whether two step sizes agreed (always True for exact).
    """

    name: str
    kind: str
    value: float
    unit: str
    unit_scale: float
    elasticity: np.ndarray
    derivative: np.ndarray
    method: str
    step: float
    converged: bool


@dataclass(frozen=True)
class SensitivityResult:
    """Every row against every target.

    Attributes
    ----------
    model : str
    targets : tuple of Target
    rows : tuple of Sensitivity
        The sources, then the parameters.
    totals : numpy.ndarray, shape (targets,)
        Each target's value, in its unit.
    peak_times : tuple of (float or None)
        Per target, for a window requirement the time of its largest value, s (where the derivatives are
        taken); None for the others (empty when not computed).
    """

    model: str
    targets: tuple[Target, ...]
    rows: tuple[Sensitivity, ...]
    totals: np.ndarray
    peak_times: tuple = ()


def targets_of(model: Model, *, times=(), requirements=()) -> tuple[Target, ...]:
    """The targets: every output at each of ``times`` (s), then each of ``requirements`` (a window
    requirement's target is its largest value over the window).

    Raises
    ------
    InputError
        With neither times nor requirements.
    RequirementError
        For a requirement on an output the model lacks.
    """
    names = outputs(model.mechanisation)
    out = [Target(f"{o} @ {t:g} s", "rad", float(t), o) for t in times for o in names]
    for r in requirements:
        r.check_outputs(names)
        if r.window:   # before any work: a window's search grid is held in memory
            check_peak_grid(model, r.start, r.time, text=r.text, field="requirements")
        out.append(Target(r.text, r.si_unit, r.time, r.output, r))
    if not out:
        raise InputError("expected output times or requirements", field="at")
    return tuple(out)


def _budget(model: Model, targets):
    """One budget run at every target's time (a window's: the time of its largest value), those times, and
    each window target's largest value (:func:`errbudget.design.prediction.window_peak`; None for the others)."""
    peaks = [window_peak(model, t.requirement) if t.requirement is not None and t.requirement.window else None
             for t in targets]
    times = sorted({t.time if p is None else p.time for t, p in zip(targets, peaks)})
    return run_budget(model, times), times, peaks


def target_values(model: Model, targets, predict=None) -> np.ndarray:
    """Every target's value for ``model``: from one budget run (a window's: its largest value), or
    (``predict``, e.g. the filtered error of :func:`errbudget.design.filtered_allocation.filter_prediction`)
    one prediction per requirement."""
    if predict is not None:
        return np.array([_predicted(model, t.requirement, predict(model, t.requirement)) for t in targets])
    if all(t.requirement is not None and t.requirement.window for t in targets):   # no budget run needed
        return np.array([window_peak(model, t.requirement).value for t in targets])
    budget, times, peaks = _budget(model, targets)
    return _values(budget, times, model, targets, peaks)


def _predicted(model: Model, req: Requirement, prediction) -> float:
    """A prediction's k times total (rad at the time) in the requirement's SI unit."""
    return req.from_angle(prediction.total, output_radius(model, req.output))


def _filtered_sources(model: Model, targets, predict) -> tuple[np.ndarray, np.ndarray]:
    """Source elasticities on a prediction with a floor: E_i = c_i² / (Σ c² + floor²), and the values; for a
    horizontal CEP over the floor the central differences of the budget's CEP rule on the prediction's
    covariances, the floor's in the total (:func:`_cep_elasticities`)."""
    e = np.zeros((len(model.sources), len(targets)))
    values = []
    for j, t in enumerate(targets):
        pr = predict(model, t.requirement)
        values.append(_predicted(model, t.requirement, pr))
        if t.requirement.window:   # the envelope theorem: the shares at the time of the window's largest value
            pr = predict(model, replace(t.requirement, start=None, time=pr.time))
        if floored(t.requirement, pr.floor):   # a CEP over the fix noise: no shares, the central differences
            if pr.floor_matrix is None:
                raise InputError(f"the elasticities of {t.requirement.text!r} need the prediction's north/east "
                                 "covariances", field="requirements")
            covs = np.asarray(pr.matrices, dtype=float)
            offsets = np.array([np.zeros(2) if o is None else o for o in (pr.offsets or [None] * len(covs))])
            e[:, j] = _cep_elasticities(t.requirement.statistic, covs.sum(axis=0) + pr.floor_matrix,
                                        offsets.sum(axis=0), covs, offsets)
            continue
        c = np.asarray(pr.contributions, dtype=float)
        var = float(c @ c) + pr.floor ** 2
        e[:, j] = c * c / var if var > 0 else 0.0
    return e, np.array(values)


def _values(budget, times, model, targets, peaks) -> np.ndarray:
    out = []
    for t, peak in zip(targets, peaks):
        if peak is not None:
            out.append(peak.value)
        elif t.requirement is not None:
            out.append(predict(budget, model, t.requirement, times.index(t.time))[0])
        else:
            out.append(float(budget.total_rms[times.index(t.time), budget.output_index(t.output)]))
    return np.array(out)


def source_sensitivities(model: Model, targets, predict=None) -> tuple[tuple[Sensitivity, ...], np.ndarray]:
    """The exact elasticities of every source magnitude, and the targets' values (``predict``: as
    :func:`target_values`; the filtered error is linear in each truth source with the design fixed)."""
    if predict is not None:
        e, totals = _filtered_sources(model, targets, predict)
        return _source_rows(model, targets, e, totals), totals
    budget, times, peaks = _budget(model, targets)
    totals = _values(budget, times, model, targets, peaks)
    n = len(model.sources)
    e = np.zeros((n, len(targets)))
    horizontal = any(t.requirement is not None and t.requirement.horizontal for t in targets)
    # each row's known offset y_i (deterministic) and covariance C_i (random): the error is N(Σ y_i, Σ C_i)
    offsets, covs = horizontal_rows(budget, model) if horizontal else (None, None)
    for j, (t, peak) in enumerate(zip(targets, peaks)):
        k = times.index(t.time if peak is None else peak.time)    # a window: at the time of its largest value
        r = t.requirement
        if r is not None and r.horizontal:
            mean, cov = offsets[:, k].sum(axis=0), covs[:, k].sum(axis=0)
            if r.statistic == "2DRMS":                    # 2 sqrt(tr C + |m|²): E_i = (tr C_i + y_i·m) / (tr C + |m|²)
                square = float(np.trace(cov) + mean @ mean)
                part = np.trace(covs[:, k], axis1=1, axis2=2) + offsets[:, k] @ mean
                e[:, j] = part / square if square > 0 else 0.0
            else:                                         # central difference of ln CEP(C ± ..., m ± h y_i)
                e[:, j] = _cep_elasticities(r.statistic, cov, mean, covs[:n, k], offsets[:n, k])
        else:                                             # T^2 = sum c_i^2: E_i = c_i^2 / T^2
            o = budget.output_index(t.output)
            var = np.array([c.rms[k, o] ** 2 for c in budget.contributions])
            e[:, j] = var / var.sum() if var.sum() > 0 else 0.0
    return _source_rows(model, targets, e, totals), totals


def _cep_elasticities(name: str, cov, mean, covs, offsets) -> np.ndarray:
    """Each row's elasticity of the CEP of N(``mean``, ``cov``): the central difference of
    ln CEP(C + ((1 ± h)² − 1) C_i, m ± h y_i) in ln(1 ± h), h = :data:`CEP_STEP` (``covs``, ``offsets``: each
    row's covariance and known offset, m² and m; a floor in ``cov`` stays)."""
    h = CEP_STEP
    out = np.zeros(len(covs))
    for i in range(len(covs)):
        up = statistic(name, cov + ((1 + h) ** 2 - 1) * covs[i], mean + h * offsets[i])
        down = statistic(name, cov + ((1 - h) ** 2 - 1) * covs[i], mean - h * offsets[i])
        out[i] = (math.log(up) - math.log(down)) / (math.log1p(h) - math.log1p(-h)) if up > 0 and down > 0 else 0.0
    return out


def _source_rows(model: Model, targets, e: np.ndarray, totals: np.ndarray) -> tuple[Sensitivity, ...]:
    rows = []
    for i, s in enumerate(model.sources):
        with np.errstate(divide="ignore", invalid="ignore"):
            deriv = np.where(s.value != 0, e[i] * totals / (s.value if s.value else 1.0), 0.0) * s.unit_scale
        rows.append(Sensitivity(name=f"sources.{s.name}.value", kind="source", value=s.value, unit=s.unit,
                                unit_scale=s.unit_scale, elasticity=e[i] if s.value != 0 else np.full(len(targets), np.nan),
                                derivative=deriv, method="exact", step=0.0, converged=True))
    return tuple(rows)


def default_params(model: Model, *, fixes: bool = False) -> tuple[str, ...]:
    """:data:`DEFAULT_PARAMS` the model has (set; a voyage of ``[[legs]]`` has no ``motion.*``), its sources'
    correlation times and (``fixes``) its fix keys."""
    keys = parameter_keys(model)
    voyage = legs_of(model) is not None and "motion" not in model.extra   # [[legs]]: no one speed or course
    out = []
    for k in DEFAULT_PARAMS:
        if voyage and k.startswith("motion."):
            continue
        if k in keys and math.isfinite(get_value(model, resolve_key(model, k))):
            out.append(k)
    out += [k for k in keys if k.endswith(".correlation_time")]
    if fixes:
        out += [k for k in keys if k.startswith("fixes")]
    return tuple(out)


def _at(model: Model, pk, value: float, targets, predict=None):
    """The targets at parameter value ``value`` (SI), or None if the model is not valid there."""
    try:
        return target_values(with_value(model, pk, value), targets, predict)
    except InputError:
        return None


def _diff(model, pk, v, step, targets, base, predict=None):
    """The difference quotient with ``step`` and its kind (central; forward or backward at a range's edge)."""
    up, down = _at(model, pk, v + step, targets, predict), _at(model, pk, v - step, targets, predict)
    if up is not None and down is not None:
        return (up - down) / (2 * step), "central"
    if up is not None:
        return (up - base) / step, "forward"
    if down is not None:
        return (base - down) / step, "backward"
    raise InputError(f"the model is not valid at {pk.key} = {v:g} ± {step:g} (SI)", field=pk.key)


def _pair(model, pk, v, h, targets, base, predict=None):
    """D(h), D(h/2) and the smaller step."""
    return (_diff(model, pk, v, h, targets, base, predict), _diff(model, pk, v, h / 2, targets, base, predict),
            h / 2)


def param_sensitivity(model: Model, key: str, targets, totals=None, *, predict=None) -> Sensitivity:
    """The elasticity (or derivative at 0) of every target in parameter ``key`` by Richardson-checked differences
    (``predict``: as :func:`target_values`).

    Raises
    ------
    InputError
        For an unknown key, a fix parameter without ``predict`` (the budget does not depend on it), or a
        model not valid on either side of the value.
    """
    pk = resolve_key(model, key)
    if pk.section == "fixes" and predict is None:
        raise InputError("the free-inertial budget does not depend on the fixes; fixes.interval and fixes.sd "
                         "act on the filtered error (errbudget filter)", field=pk.key)
    if pk.section == "sources" and pk.field == "value":
        raise InputError("source magnitudes are differentiated exactly (they are always listed); give a plant "
                         "parameter", field=pk.key)
    v = get_value(model, pk)
    if not math.isfinite(v):
        raise InputError(f"{pk.key} is not set in model {model.name!r} (its value is computed)", field=pk.key)
    base = target_values(model, targets, predict) if totals is None else np.asarray(totals)
    h = STEP * (abs(v) if v != 0 else pk.unit_scale)
    method, converged, d, used = "central", False, None, h
    for attempt in range(STEP_TRIES):
        try:
            try:
                (d1, m1), (d2, m2), used = _pair(model, pk, v, h, targets, base, predict)
            except InputError:  # a range with a gap (tuning.lag: 0 or >= 1 ms): the steps 2h and h instead
                (d1, m1), (d2, m2), used = _pair(model, pk, v, 2 * h, targets, base, predict)
        except InputError:
            if attempt == 0:
                raise
            break               # a smaller step leaves the valid range: keep the last estimate (not converged)
        method = m2 if m1 == m2 else "forward"
        d = (4 * d2 - d1) / 3 if m1 == m2 == "central" else (2 * d2 - d1 if m1 == m2 else d2)
        scale = float(np.max(np.abs(np.concatenate([d1, d2]))))
        noise = NOISE_RTOL * float(np.max(np.abs(base))) / used     # rounding of the budget runs over the step
        if m1 == m2 and float(np.max(np.abs(d1 - d2))) <= AGREE_RTOL * scale + noise:
            converged = True
            break
        h /= 8
    with np.errstate(divide="ignore", invalid="ignore"):
        elasticity = d * v / base if v != 0 else np.full(len(base), np.nan)
    return Sensitivity(name=pk.key, kind="parameter", value=v, unit=pk.unit, unit_scale=pk.unit_scale,
                       elasticity=np.asarray(elasticity, dtype=float), derivative=d * pk.unit_scale, method=method,
                       step=used, converged=converged)


def sensitivities(model: Model, *, times=(), requirements=(), params=None, progress=None,
                  predict=None) -> SensitivityResult:
    """Every source's exact elasticity and every plant parameter's (``params``, default :func:`default_params`).

    Parameters
    ----------
    model : Model
    times : sequence of float
        Output times, s: every output's total RMS at each is a target.
    requirements : sequence of Requirement
        Each requirement's value is a target.
    params : sequence of str, optional
        Parameter keys (:mod:`errbudget.model.keys`).
    progress : callable, optional
        ``progress(done, total)`` after each parameter.
    predict : callable, optional
        ``predict(model, requirement) -> Prediction``: the targets are then the requirements' values on
        it (e.g. the filtered error, :func:`errbudget.design.filtered_allocation.filter_prediction`, its
        design fixed), and the fix keys are differentiated too; ``times`` must be empty.

    Returns
    -------
    SensitivityResult
        Rows: the sources, then the parameters.

    Examples
    --------
    >>> from errbudget.model.modelfile import load_default
    >>> r = sensitivities(load_default(), times=[3600.0], params=["tuning.mistuning"])
    >>> round(float(sum(s.elasticity[0] for s in r.rows if s.kind == "source")), 12)
    1.0
    """
    if predict is not None and len(times):
        raise InputError("the filtered error is evaluated at requirements: give them instead of output times",
                         field="at")
    targets = targets_of(model, times=times, requirements=requirements)
    rows, totals = source_sensitivities(model, targets, predict)
    keys = default_params(model, fixes=predict is not None) if params is None else tuple(params)
    out = list(rows)
    for i, key in enumerate(keys):
        out.append(param_sensitivity(model, key, targets, totals, predict=predict))
        if progress is not None:
            progress(i + 1, len(keys))
    when = tuple(None if t.requirement is None or not t.requirement.window else
                 window_peak(model, t.requirement).time if predict is None else predict(model, t.requirement).time
                 for t in targets)
    return SensitivityResult(model=model.name, targets=targets, rows=tuple(out), totals=totals, peak_times=when)
