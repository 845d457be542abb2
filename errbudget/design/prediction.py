"""The free-inertial budget as the prediction an allocation is checked against (:func:`budget_prediction`).

:func:`errbudget.design.allocate.allocate` takes a prediction function ``predict(model, requirement) ->
Prediction``; this is its default (the filtered error, :mod:`errbudget.design.filtered_allocation`, is the
other). At one time it is the budget there; over a window it is the window's largest values.
:func:`window_peak` is the gate's value of a window requirement, in its own SI unit.

A **window** requirement ``OUTPUT <= L over T0..T1`` holds when the largest value over the window
does (:func:`errbudget.engine.peaks.window_peaks`). Each source alone scales its own curve
:math:`c_i(t) = s_i(t)|v_i|`, so its ``alone max`` is exact with :math:`s_i = \\max_t s_i(t)` (the
source's own window peak, at its own time). The joint total's peak is not a root-sum-square of the
sources' peaks (they fall at different times); the shares are taken of the peaks, and one common
factor α (every curve is homogeneous of degree one in it) puts the total's window peak on the limit:
:math:`v_i = \\alpha\\,(L/k)\\sqrt{w_i/\\sum w}/s_i`, :math:`\\alpha = L / \\max_t k\\,\\mathrm{total}(t)`
of the unscaled allocation (α ≥ 1, since the sum of the peaks bounds the total's). A rate
(``1 nmi/h over 1..24 h``) compares value(t) / t with the limit: its figures are value(t) · T1 / t
against the limit at T1.
"""

from __future__ import annotations

from .allocation_results import Prediction
from ..engine.budget import run_budget
from ..engine.horizontal import horizontal_error, output_radius, statistic
from ..engine.peaks import MetricValue, source_statistic, window_peaks
from ..engine.predict import horizontal_rows
from ..errors import RequirementError
from ..model.parameters import Model
from ..model.requirements import Requirement


def budget_prediction(model: Model, req: Requirement) -> Prediction:
    """The free-inertial budget's prediction: k times the total at the requirement time, each contribution
    (rad), and (horizontal) each source's north/east covariance about its known offset (m², else None)
    and that offset (m; None for a random source).

    A horizontal statistic is the gate's (:func:`errbudget.engine.predict.predict`): of the offset Gaussian
    N(m, C), m the deterministic sources' summed response, C the random ones' covariance; a source alone
    is its own N(m_i, C_i) (a deterministic source: the statistic of its known error vector, |m_i| for a
    CEP). So a model that allocate says meets a requirement is one the gate passes.

    For a window requirement ``over T0..T1``: k times the total's largest value over the window and each
    source's own largest contribution (:func:`errbudget.engine.peaks.window_peaks`), with their times
    (a rate's values times T1 / t: compared with the limit at T1); no matrices.
    """
    if req.window:
        return _window_prediction(model, req)
    result = run_budget(model, [req.time])
    if req.horizontal:
        # the gate's statistic of the gate's distribution: N(m, C), m the deterministic rows' known offset
        # (engine.predict), each source alone its own (a deterministic one: its known error vector)
        radius = model.earth.radius           # horizontal figures as angles: m / radius
        offsets, covs = horizontal_rows(result, model)
        mean, cov = horizontal_error(result, model)
        total = float(statistic(req.statistic, cov[0], mean[0])) / radius
        known = [c.response is not None for c in result.contributions]
        contributions = [float(source_statistic(req.statistic, covs[i][:1], offsets[i][:1] if known[i] else None)[0])
                         / radius for i in range(len(known))]
        return Prediction(total, contributions, [c[0] for c in covs],
                          offsets=[o[0] if k else None for o, k in zip(offsets, known)])
    o = result.output_index(req.output)
    contributions = [float(c.rms[0, o]) for c in result.contributions]
    return Prediction(req.sigma * float(result.total_rms[0, o]), contributions)


def _window_prediction(model: Model, req: Requirement) -> Prediction:
    """:func:`budget_prediction` for a window requirement (rad, as an angle of the output's radius)."""
    found = window_peaks(model, req.output, req.start, req.time, statistic=req.statistic, per_time=req.rate,
                         sources=True)
    scale = (req.time if req.rate else 1.0) / (model.earth.radius if req.horizontal else 1.0)
    return Prediction(req.sigma * found.total.value * scale, [v.value * scale for v in found.sources],
                      time=found.total.time, times=tuple(v.time for v in found.sources))


def window_peak(model: Model, requirement: Requirement, *, initial_condition=None, budget=None) -> MetricValue:
    """The largest value of a window requirement's predicted value over its window, and when it occurs.

    The value is the one :func:`errbudget.ci.gate.predict` gives at each time t of ``[T0, T1]``
    (k · total RMS × the output's radius for a length, or the horizontal
    statistic; ÷ t for a rate), maximised by
    :func:`errbudget.engine.peaks.window_peaks` (a grid of
    :data:`~errbudget.engine.peaks.DEFAULT_STEP` s, then a search around every local maximum).

    ``initial_condition``: the aligned budget's (``model`` then the aligned model), see
    :func:`errbudget.engine.peaks.window_peaks`; ``budget``: the budget on the window's search grid
    (:func:`errbudget.engine.peaks.window_grid`) if the caller has it, as there.

    Returns
    -------
    MetricValue
        The value in ``requirement.si_unit`` and its time, s.

    Raises
    ------
    RequirementError
        For a requirement at one time (``@ TIME``).
    """
    r = requirement
    if not r.window:
        raise RequirementError(f"expected a window requirement ('over T0..T1'), found {r.text!r}",
                               field="requirements")
    found = window_peaks(model, r.output, r.start, r.time, statistic=r.statistic, per_time=r.rate,
                         initial_condition=initial_condition, budget=budget).total
    scale = r.sigma * (output_radius(model, r.output) if r.limit_is_length and not r.horizontal else 1.0)
    return MetricValue(found.value * scale, found.time)
