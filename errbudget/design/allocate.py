"""Allocation: the component accuracy a requirement allows (the report's question, read backwards).

Given a requirement ``OUTPUT <= L @ t, k sigma`` (:mod:`errbudget.model.requirements`)
the predicted error is k times the total RMS of the output at t,

.. math::  k\\,\\sqrt{\\textstyle\\sum_i c_i(t)^2} \\le L ,

where :math:`c_i` is source i's contribution. The error model is linear, so a
contribution is proportional to its source's magnitude, :math:`c_i = s_i\\,|v_i|`
(mean propagation for a deterministic source, covariance for a random one), and
the inverse problem is solved exactly:

* **alone** — the largest magnitude that alone meets the requirement:
  :math:`|v_i|_{max} = L / (k s_i)`;
* **allocated** — magnitudes that together meet it with equality, each source
  taking the share :math:`w_i/\\sum w` of the variance budget :math:`(L/k)^2`
  (equal shares by default): :math:`v_i = (L/k)\\sqrt{w_i/\\sum w}/s_i`.

Both are verified by putting the magnitudes back into the model and running
the budget again; a relative mismatch above :data:`VERIFY_RTOL` raises
:class:`~errbudget.errors.NumericalError`.

A model *parameter* (``--param tuning.mistuning``, ``tuning.lag``,
``pendulum.unbalance`` …, see :mod:`errbudget.model.keys`) does not enter
linearly; :func:`allocate_param` brackets the value where the requirement
becomes active, moving up from the current value by factors of two, and solves
with :func:`scipy.optimize.brentq` (Table 4.21 read backwards). It assumes the
error grows with the parameter from its current value: the answer is the upper
end of the interval of values around the current one that meet the requirement.

A **horizontal** requirement (``horizontal CEP50 <= 1 nmi @ 1 h``,
:mod:`errbudget.model.requirements`) is a statistic g of the summed north/east
covariance, :math:`g(\\sum_i M_i)`, not a root-sum-square; but every such g is
homogeneous, :math:`g(a^2 M) = a\\,g(M)`, so the same exact inversion holds:
source i's contribution is :math:`c_i = g(M_i) = s_i |v_i|` (alone), and the
allocation :math:`v_i = L \\sqrt{w_i/\\sum w}/(s_i\\,\\kappa)` meets the limit with
equality for :math:`\\kappa = g(\\sum_i (w_i/\\sum w)\\, M_i / c_i^2)` (κ = 1 for a
root-sum-square). Its figures are reported as angles: metres divided by the
Earth radius (``Allocation.radius``), so that a table's metres are the statistic's.
A rate limit (``1 nmi/h @ 8 h``) is the limit at its time (``Requirement.limit_at_time``).

A **window** requirement ``OUTPUT <= L over T0..T1`` holds over the whole window: each source's
``alone max`` from its own window peak, the joint allocation from the total's, put on the limit by one
common factor (:mod:`errbudget.design.prediction`).

The prediction is a function ``predict(model, requirement) -> Prediction`` (:class:`Prediction`), by
default :func:`budget_prediction`, the free-inertial budget. A prediction may carry a *floor* f that
no source magnitude changes (the fix noise of a filtered error,
:class:`errbudget.design.filtered_allocation.FilterPrediction`): the sources then share the variance
:math:`(L/k)^2 - f^2` instead of :math:`(L/k)^2`; the verification runs count it. A horizontal CEP
over a floor is no such root-sum-square: each ``alone max`` and the joint allocation's common factor
are then roots of the CEP of the offset Gaussian with the floor's covariance
(:mod:`errbudget.design.floored`), each alone verified by a run with the others at zero.
"""

from __future__ import annotations

import math
from dataclasses import replace

from ..engine.horizontal import output_radius
from ..errors import InputError, NumericalError, RequirementError
from ..model.keys import get_value, resolve_key, with_value_in_range
from ..model.parameters import Model
from ..model.requirements import Requirement
from ..plant.gsensitive import row_drivers
from ..plant.mechanisation import outputs
from .shares import allocated as allocated_shares, driven, split_checks, with_values

# The result types, re-exported here where callers have always found them.
from .allocation_results import Allocation, ParamAllocation, Prediction, RequirementCheck, SourceAllocation  # noqa: F401
from .cost import check_peak_grid
from .floored import FlooredTarget, floored
from .prediction import budget_prediction

#: Relative tolerance of the verification runs.
VERIFY_RTOL = 1e-6
#: Largest factor over the starting value searched before a parameter is declared unbounded.
MAX_GROWTH = 1e12
#: Growth per step from the current value; from a default start (current value 0) it is 10.
GROWTH = 2.0
#: Starting values for a parameter whose current value is 0 (SI).
DEFAULT_START = {"tuning.mistuning": 1e-9, "tuning.lag": 1e-3, "gyro.float_damping": 1e-9,
                 "earth.ellipticity": 1e-9, "earth.rotation_rate": 1e-12, "earth.latitude": 1e-6}


def parse_weights(text: str | None, names) -> dict[str, float]:
    """``"name=w,name2=w2"`` → weights for every source (unlisted sources weigh 1).

    Raises
    ------
    InputError
        For an unknown source, a weight that is not a number >= 0, or all weights zero.
    """
    names = list(names)
    weights = {n: 1.0 for n in names}
    if not text:
        return weights
    for part in str(text).split(","):
        if not part.strip():
            continue
        name, eq, w = part.rpartition("=")
        name = " ".join(name.split())
        if not eq or not name:
            raise InputError(f"expected name=weight, found {part.strip()!r}", field="weights")
        if name not in weights:
            raise InputError(f"no source {name!r}; expected one of {', '.join(repr(n) for n in names)}",
                             field="weights")
        try:
            value = float(w)
        except ValueError:
            raise InputError(f"expected a number >= 0 as the weight of {name!r}, found {w.strip()!r}",
                             field="weights") from None
        if not (math.isfinite(value) and value >= 0):
            raise InputError(f"expected a number >= 0 as the weight of {name!r}, found {w.strip()!r}",
                             field="weights")
        weights[name] = value
    if names and not any(weights.values()):
        raise InputError("expected at least one positive weight", field="weights")
    return weights


def _alone(req: Requirement, c: float, floor: float) -> float:
    """k times the total with one source's contribution ``c`` and the floor, rad (a root-sum-square: not for a
    CEP over a floor, :func:`_alone_values`)."""
    return req.sigma * math.hypot(c, floor)


def _alone_values(model: Model, req: Requirement, predict, values: dict, floor: float,
                  target: FlooredTarget | None = None) -> dict[str, float]:
    """What each source alone at its magnitude in ``values`` gives with the floor, rad (k times the total).

    A root-sum-square with the floor from one run of all of them (:func:`split_checks`); a CEP over a floor
    (:func:`errbudget.design.floored.floored`) from one run per source with the others at zero (``target``'s,
    if given: a window's runs of its root searches)."""
    if floored(req, floor):
        target = FlooredTarget(model, req, predict) if target is None else target
        return {n: target.peak({n: v})[0] for n, v in values.items()}
    got = {}
    for put, checked in split_checks(model, values, row_drivers(model)):
        check = predict(with_values(model, put), req)
        got.update({s.name: _alone(req, c, check.floor) for s, c in zip(model.sources, check.contributions)
                    if s.name in checked})
    return got


#: The window's common factor with a floor is solved to this relative distance of the total from the limit.
FACTOR_RTOL = 1e-12


def _window_factor(model: Model, req: Requirement, predict, values: dict, limit: float, trial: float) -> float:
    """The common factor α with which ``values`` put the total's window peak on ``limit``, when a floor (the
    fix noise) does not scale: the total's square, k² max_t (α² S(t) + F(t)), is a maximum of functions
    affine in α², so convex and increasing in α²; the secant on it from α = 1 (``trial``) and the
    homogeneous guess α = limit / trial converges (exactly once on the last affine piece).

    Raises
    ------
    NumericalError
        If it does not converge in 30 steps.
    """
    x0, y0 = 1.0, trial ** 2                           # (alpha^2, total^2)
    x1 = (limit / trial) ** 2
    for _ in range(30):
        total = predict(with_values(model, {n: v * math.sqrt(x1) for n, v in values.items()}), req).total
        y1 = total ** 2
        if abs(total / limit - 1.0) <= FACTOR_RTOL or y1 == y0:
            return math.sqrt(x1)
        x0, x1, y0 = x1, max(x1 + (limit ** 2 - y1) * (x1 - x0) / (y1 - y0), 0.25 * x1), y1
    raise NumericalError(f"the joint allocation of {req.text!r}: the common factor that puts the window's peak on "
                         "the limit did not converge")


def _limit(model: Model, req: Requirement) -> float:
    """The limit at the requirement time as an angle, rad (a length over its output's radius)."""

    return req.limit_rad(output_radius(model, req.output))


def _radius(model: Model, req: Requirement) -> float:
    """The radius that turns the allocation's angles back into metres: the output's (the Earth's for horizontal)."""

    return output_radius(model, req.output)


def _verify(what: str, got: float, want: float) -> None:
    if not math.isclose(got, want, rel_tol=VERIFY_RTOL, abs_tol=0.0):
        raise NumericalError(f"{what}: the budget with the allocated magnitudes gives {got:.9g} rad against the "
                             f"limit {want:.9g} rad (relative tolerance {VERIFY_RTOL:g})")


def _check(model: Model, req: Requirement) -> None:

    req.check_outputs(outputs(model.mechanisation))
    if req.window:   # before any work: a window's search grid is held in memory
        check_peak_grid(model, req.start, req.time, text=req.text, field="requirements")
    if not model.sources:
        raise InputError("the model has no sources to allocate", field="sources")


def allocate(model: Model, requirement: Requirement, *, weights: dict[str, float] | None = None,
             params=(), progress=None, predict=None) -> Allocation:
    """The component-accuracy table of ``model`` for ``requirement``.

    Parameters
    ----------
    model : Model
    requirement : Requirement
        From :func:`errbudget.model.requirements.parse_requirement`.
    weights : dict, optional
        Source name -> share weight of the joint allocation (default: all 1).
    params : sequence of str
        Dotted parameter keys to allocate as well (:func:`allocate_param`).
    progress : callable, optional
        ``progress(done, len(params))`` after each parameter's search.
    predict : callable, optional
        ``predict(model, requirement) -> Prediction``; default :func:`budget_prediction`.

    Returns
    -------
    Allocation

    Raises
    ------
    RequirementError
        If the model has no such output, or the prediction's floor alone exceeds the limit.
    NumericalError
        If a verification run does not meet the requirement with equality.

    Examples
    --------
    >>> from errbudget.model.modelfile import load_default
    >>> from errbudget.model.requirements import parse_requirement
    >>> a = allocate(load_default(), parse_requirement("nav_error <= 1 nmi @ 1 h"))
    >>> round(a.predicted_allocated / a.limit, 6)
    1.0
    """
    _check(model, requirement)
    req = requirement
    predict = budget_prediction if predict is None else predict
    limit = _limit(model, req)
    weights = parse_weights(None, [s.name for s in model.sources]) if weights is None else dict(weights)
    now = predict(model, req)
    predicted, contributions, mats, floor = now.total, now.contributions, now.matrices, now.floor
    if req.sigma * floor >= limit:
        radius, unit = _radius(model, req), req.si_unit
        raise RequirementError(f"{req.from_angle(floor * req.sigma, radius):.6g} {unit} ({now.basis or 'the floor'}: "
                               f"what no source changes) already reaches the limit "
                               f"{req.from_angle(limit, radius):.6g} {unit}", field=req.text)
    budget = math.sqrt((limit / req.sigma) ** 2 - floor ** 2)     # the sources' RMS allowed, rad

    # sensitivities s_i = c_i / |v_i|; a source of magnitude 0 is run at one display unit
    zero = {s.name: s.unit_scale for s in model.sources if s.value == 0}
    names = [s.name for s in model.sources]
    probe = dict(zip(names, contributions))
    matrices = dict(zip(names, mats)) if mats is not None else {}
    offsets = dict(zip(names, now.offsets)) if now.offsets is not None else {}
    if zero:
        zp = predict(with_values(model, zero), req)
        probe_c, probe_m = zp.contributions, zp.matrices
        probe.update({s.name: c for s, c in zip(model.sources, probe_c) if s.name in zero})
        if probe_m is not None:
            matrices.update({s.name: m for s, m in zip(model.sources, probe_m) if s.name in zero})
        if zp.offsets is not None:
            offsets.update({s.name: o for s, o in zip(model.sources, zp.offsets) if s.name in zero})
    sens = {s.name: probe[s.name] / (abs(s.value) if s.value != 0 else s.unit_scale) for s in model.sources}
    peak_times = dict(zip(names, now.times))            # a window: where each source's own peak is
    if zero and now.times:
        peak_times.update({s.name: t for s, t in zip(model.sources, zp.times) if s.name in zero})

    alone = {n: (budget / s if s > 0 else math.inf) for n, s in sens.items()}       # |v|max = L / (k s)
    allocated, active, w_total = allocated_shares(model, req, sens, weights, budget, matrices, probe, offsets)
    exact = floored(req, floor)
    if exact:       # a CEP over the floor: each magnitude the root of an increasing function (design.floored)
        target = FlooredTarget(model, req, predict)
        alone = {n: (target.solve({n: 1.0}, limit, floor, alone[n], ceiling=limit / s, hint=peak_times.get(n),
                                  what=f"source {n!r} alone") if s > 0 else math.inf) for n, s in sens.items()}

    # verification: each alone_max alone gives the limit; the allocation together gives the limit
    finite_alone = {n: v for n, v in alone.items() if math.isfinite(v)}
    for n, got in _alone_values(model, req, predict, finite_alone, floor, target if exact else None).items():
        _verify(f"source {n!r} alone", got, limit)
    finite = {n: v for n, v in allocated.items() if math.isfinite(v)}
    if exact and active and w_total > 0 and finite:
        # the shares' magnitudes times the one common factor that puts the CEP over the floor on the limit
        alpha = target.solve(finite, limit, floor, 1.0, hint=now.time if req.window else None,
                             what="the joint allocation")
        allocated = {n: v * alpha if math.isfinite(v) else v for n, v in allocated.items()}
        finite = {n: v for n, v in allocated.items() if math.isfinite(v)}
    elif req.window and active and w_total > 0 and finite:
        # each share was of the source's own peak, which need not fall where the total's does: the sum of
        # the peaks bounds the total's peak, so one common factor (every contribution and the total are
        # homogeneous of degree one in it) brings the total's window peak onto the limit
        trial = predict(with_values(model, finite), req).total
        if trial > 0:
            alpha = limit / trial if floor == 0 else _window_factor(model, req, predict, finite, limit, trial)
            allocated = {n: v * alpha if math.isfinite(v) else v for n, v in allocated.items()}
            finite = {n: v for n, v in allocated.items() if math.isfinite(v)}
    allocated_time = None
    if active and w_total > 0 and exact:     # the root search's own last run (a window's is costly)
        predicted_allocated, allocated_time = target.peak(finite)
        allocated_time = allocated_time if req.window else None
        _verify("the joint allocation", predicted_allocated, limit)
    elif active and w_total > 0:
        joint = predict(with_values(model, finite), req)
        predicted_allocated, allocated_time = joint.total, joint.time
        _verify("the joint allocation", predicted_allocated, limit)
    else:
        predicted_allocated = 0.0

    rows = tuple(SourceAllocation(
        name=s.name, kind=s.kind, acts_on=s.acts_on, unit=s.unit, unit_scale=s.unit_scale, value=s.value,
        sensitivity=sens[s.name], contribution=contributions[i], alone_max=alone[s.name],
        weight=weights.get(s.name, 1.0), allocated=allocated[s.name], peak_time=peak_times.get(s.name))
        for i, s in enumerate(model.sources))
    param_rows = []
    for key in params:   # the costly part: a root search per parameter
        param_rows.append(allocate_param(model, req, key, predict=predict))
        if progress is not None:
            progress(len(param_rows), len(params))
    param_rows = tuple(param_rows)
    return Allocation(model=model.name, requirement=req, limit=limit, predicted=predicted,
                      predicted_allocated=predicted_allocated, sources=rows, params=param_rows,
                      radius=_radius(model, req), floor=floor, basis=now.basis, driven=row_drivers(model),
                      time=now.time if req.window else None, allocated_time=allocated_time if req.window else None)


def allocate_all(model: Model, requirements, *, weights: dict[str, float] | None = None,
                 params=(), progress=None, predict=None) -> Allocation:
    """The component-accuracy table of ``model`` meeting *every* one of ``requirements``.

    ``progress(done, total)``, if given, is called after each parameter's search
    (``total`` = requirements x ``params``), as by :func:`allocate`; ``predict`` as there.

    Each requirement j alone gives magnitudes :math:`v_i^j` (:func:`allocate`).
    The allocation that meets them all takes, per source, the smallest:
    :math:`v_i = \\min_j v_i^j` for both ``alone_max`` and ``allocated``, and per
    parameter the smallest ``max``. Since a contribution grows with its source's
    magnitude, requirement j then sees at most its own allocation:
    :math:`k_j \\sqrt{\\sum_i (s_{ij} v_i)^2} \\le k_j \\sqrt{\\sum_i (s_{ij} v_i^j)^2} = L_j`.
    The result is verified by running the budget once per requirement.

    Returns
    -------
    Allocation
        ``requirement``, ``limit``, ``predicted`` and ``predicted_allocated``
        are those of the binding requirement (largest ``predicted_allocated /
        limit``); ``checks`` lists every requirement. One requirement gives
        exactly :func:`allocate`'s result.

    Raises
    ------
    InputError
        For an empty list of requirements.
    NumericalError
        If a verification run exceeds a limit.

    Examples
    --------
    >>> from errbudget.model.modelfile import load_default
    >>> from errbudget.model.requirements import parse_requirement
    >>> a = allocate_all(load_default(), [parse_requirement("nav_error <= 1 nmi @ 1 h"),
    ...                                   parse_requirement("nav_error <= 2 nmi @ 4 h")])
    >>> all(c.predicted_allocated <= c.limit * (1 + VERIFY_RTOL) for c in a.checks)
    True
    """
    reqs = tuple(requirements)
    if not reqs:
        raise InputError("expected at least one requirement", field="requirements")
    def tick(j):
        return None if progress is None else (lambda done, _: progress(j * len(params) + done, len(reqs) * len(params)))

    predict = budget_prediction if predict is None else predict
    singles = [allocate(model, r, weights=weights, params=params, progress=tick(j), predict=predict)
               for j, r in enumerate(reqs)]
    if len(singles) == 1:
        return singles[0]
    alone = {s.name: min(a.sources[i].alone_max for a in singles) for i, s in enumerate(singles[0].sources)}
    allocated = {s.name: min(a.sources[i].allocated for a in singles) for i, s in enumerate(singles[0].sources)}
    drivers = row_drivers(model)
    if drivers:
        # a bilinear row (k V) of requirement j met k_j V_j; with the smallest steps V it may take k_j V_j / V
        def steps(values, n):
            return driven(model, drivers[n], {m: v for m, v in values.items() if m in drivers[n] and math.isfinite(v)})
        for n in drivers:
            v_final = steps(allocated, n)
            per_req = []
            for a in singles:
                own = {r.name: r.allocated for r in a.sources}
                per_req.append(math.inf if v_final == 0 else own[n] * steps(own, n) / v_final)
            allocated[n] = min(per_req)
    checks = []
    finite_alone = {n: v for n, v in alone.items() if math.isfinite(v)}
    finite = {n: v for n, v in allocated.items() if math.isfinite(v)}
    for a in singles:
        req = a.requirement
        for name, got in _alone_values(model, req, predict, finite_alone, a.floor).items():
            if got > a.limit * (1 + VERIFY_RTOL):
                raise NumericalError(f"source {name!r} alone at {finite_alone[name]:.9g}: the budget gives "
                                     f"{got:.9g} rad against the limit {a.limit:.9g} rad of {req.text!r}")
        joint_prediction = predict(with_values(model, finite), req) if finite else None
        joint = joint_prediction.total if finite else _alone(req, 0.0, a.floor)
        if joint > a.limit * (1 + VERIFY_RTOL):
            raise NumericalError(f"the joint allocation gives {joint:.9g} rad against the limit {a.limit:.9g} rad "
                                 f"of {req.text!r} (relative tolerance {VERIFY_RTOL:g})")
        checks.append(RequirementCheck(requirement=req, limit=a.limit, predicted=a.predicted,
                                       predicted_allocated=joint, time=a.time,
                                       allocated_time=joint_prediction.time if req.window and finite else None))
    b = max(range(len(checks)), key=lambda j: checks[j].predicted_allocated / checks[j].limit)
    rows = tuple(replace(s, alone_max=alone[s.name], allocated=allocated[s.name]) for s in singles[b].sources)
    param_rows = []
    for i in range(len(params)):
        options = [a.params[i] for a in singles]
        infeasible = [p for p in options if math.isnan(p.max)]
        param_rows.append(infeasible[0] if infeasible else min(options, key=lambda p: p.max))
    return replace(singles[b], predicted_allocated=checks[b].predicted_allocated, sources=rows,
                   params=tuple(param_rows), checks=tuple(checks), allocated_time=checks[b].allocated_time)


def allocate_param(model: Model, requirement: Requirement, key: str, *, start: float | None = None,
                   predict=None) -> ParamAllocation:
    """The largest value of parameter ``key`` at which ``model`` meets ``requirement``.

    Every source keeps its magnitude. From the current value (or ``start``) the
    value is doubled until the requirement fails (or halved until it holds, if it
    fails at the current value); from :data:`DEFAULT_START` (current value 0) it
    grows tenfold per step. The crossing is solved with
    :func:`scipy.optimize.brentq` and verified; a factor :data:`MAX_GROWTH` without
    failure is reported as unbounded. ``predict`` as in :func:`allocate`; one with a method
    ``allocate_param(model, requirement, key)`` answers the keys it knows itself (a fix interval).

    Raises
    ------
    InputError
        For an unknown key, or a model that is not valid at the starting value.
    """
    from scipy.optimize import brentq

    _check(model, requirement)
    req = requirement
    pk = resolve_key(model, key)
    own = getattr(predict, "allocate_param", None)
    answer = own(model, req, pk) if own is not None else None
    if answer is not None:
        return answer
    if pk.section == "motion":   # an operating condition, and its effect need not grow with it (course!)
        raise InputError(f"{pk.key} is the vehicle's motion, not a component accuracy, and the error need not "
                         f"grow with it; sweep it instead (errbudget sweep --vary '{pk.key}=...')", field=pk.key)
    if pk.section == "fixes" and predict in (None, budget_prediction):
        raise InputError("a fix parameter needs the filtered error: add --filter (or --fix)", field=pk.key)
    predict = budget_prediction if predict is None else predict
    limit = _limit(model, req)
    current = get_value(model, pk)

    def excess(v: float) -> float | None:
        """k * total(v) - L, or None if the model is not valid at v (e.g. an unstable loop)."""
        try:
            m = with_value_in_range(model, pk, v)   # the key's range; the budget below rejects an unstable loop
            if not m.kmr > 0:
                return None
            return predict(m, req).total - _limit(m, req)   # a length limit follows r
        except InputError:
            return None

    growth = GROWTH
    if start is None:
        if math.isfinite(current) and current > 0:
            start = current
        else:
            start = DEFAULT_START.get(pk.key, 1e-9 * pk.unit_scale)
            growth = 10.0
    steps = math.ceil(math.log(MAX_GROWTH) / math.log(growth)) + (9 if growth == 10.0 else 0)
    f0 = excess(start)
    if f0 is None:
        raise InputError(f"the model is not valid at the starting value {start!r} {pk.unit}".strip(), field=pk.key)
    lo, f_lo = start, f0
    if f0 > 0:      # fails already: halve until it holds
        hi, f_hi = start, f0
        for _ in range(steps):
            lo = lo / growth
            f_lo = excess(lo)
            if f_lo is None:
                break
            if f_lo <= 0:
                break
            hi, f_hi = lo, f_lo
        if f_lo is None or f_lo > 0:   # the other sources alone exceed the limit
            return ParamAllocation(pk.key, pk.unit, pk.unit_scale, current, math.nan, "infeasible",
                                   (f_hi if f_lo is None else f_lo) + limit)
    else:           # holds: double until it fails or the model stops being valid
        hi, f_hi = None, None
        for _ in range(steps):
            trial = lo * growth
            f_t = excess(trial)
            if f_t is None:
                hi, f_hi = trial, None
                break
            if f_t > 0:
                hi, f_hi = trial, f_t
                break
            lo, f_lo = trial, f_t
        if hi is None:
            return ParamAllocation(pk.key, pk.unit, pk.unit_scale, current, math.inf, "unbounded", f_lo + limit)
        if f_hi is None:   # the model becomes invalid between lo and hi: find that edge first
            a, b = lo, hi
            for _ in range(200):
                mid = 0.5 * (a + b)
                f_mid = excess(mid)
                if f_mid is None:
                    b = mid
                elif f_mid > 0:
                    hi, f_hi = mid, f_mid
                    break
                else:
                    a, lo, f_lo = mid, mid, f_mid
                if b - a <= 1e-12 * b:
                    break
            if f_hi is None:
                return ParamAllocation(pk.key, pk.unit, pk.unit_scale, current, lo, "validity", f_lo + limit)
    if f_lo == 0:
        root = lo
    else:
        root = brentq(_finite(excess, limit), lo, hi, xtol=1e-15 * hi, rtol=1e-13, maxiter=200)
    f_root = excess(root)
    got = math.inf if f_root is None else f_root + limit
    if not math.isclose(got, limit, rel_tol=VERIFY_RTOL, abs_tol=0.0):
        # no crossing with equality: the error jumps past the limit (e.g. a loop losing its stiffness);
        # report the largest value found that still meets the requirement
        a, b = lo, hi
        for _ in range(200):
            mid = 0.5 * (a + b)
            f_mid = excess(mid)
            if f_mid is not None and f_mid <= 0:
                a = mid
            else:
                b = mid
            if b - a <= 1e-13 * b:
                break
        return ParamAllocation(pk.key, pk.unit, pk.unit_scale, current, a, "discontinuity", excess(a) + limit)
    return ParamAllocation(pk.key, pk.unit, pk.unit_scale, current, root, "requirement", got)


def _finite(excess, limit: float):
    """``excess`` with an invalid model counted as failing the requirement (for the root finder)."""
    def f(v: float) -> float:
        value = excess(v)
        return limit if value is None else value

    return f
