"""The value of a requirement on a budget: what ``gate`` compares with the limit.

One home for that policy, below the gate (:mod:`errbudget.ci.gate`) and the design studies
(:mod:`errbudget.design.sensitivity`) that both use it.
"""

from __future__ import annotations

import math

import numpy as np

from .horizontal import horizontal_error, output_radius, source_covariances, statistic
from ..model.parameters import Model
from ..model.requirements import Requirement


def predict(budget, model: Model, requirement: Requirement, index: int, *,
            time: float | None = None) -> tuple[float, float, list[float]]:
    """The value of ``requirement`` on ``budget`` at time ``budget.times[index]``.

    Parameters
    ----------
    budget : BudgetResult
        A budget of ``model`` whose times include the requirement's.
    model : Model
    requirement : Requirement
    index : int
        Index of the requirement's time in ``budget.times``.
    time : float, optional
        The time a rate is divided by, s (default: the requirement's time; for a window, the time of ``index``).

    Returns
    -------
    predicted : float
        In ``requirement.si_unit``: k · total RMS (× the output's radius for a
        length; ÷ t for a rate), or the horizontal statistic of the summed 2×2
        covariance (÷ t for a rate).
    total_rms : float
        Total RMS of the output, rad (horizontal: distance RMS, m).
    shares : list of float
        Per budget row, its share of the total variance (horizontal: of σ_N² + σ_E²).
    """
    r, k = requirement, index
    per_time = (r.time if time is None else time) if r.rate else 1.0
    if r.horizontal:
        # the deterministic rows are a known offset m, the others a covariance C: N(m, C), m and m²
        mean, cov = (a[k] for a in horizontal_error(budget, model))
        traces = [float(np.trace(c[k])) for c in source_covariances(budget, model)]
        square = float(np.trace(cov) + mean @ mean)           # E|e|² = trace C + |m|²
        total = sum(traces)
        shares = [t / total if total > 0 else 0.0 for t in traces]
        return float(statistic(r.statistic, cov, mean)) / per_time, math.sqrt(max(square, 0.0)), shares
    o = budget.output_index(r.output)
    rms = float(budget.total_rms[k, o])
    scale = output_radius(model, r.output) if r.limit_is_length else 1.0
    shares = [(float(c.rms[k, o]) / rms) ** 2 if rms > 0 else 0.0 for c in budget.contributions]
    return r.sigma * rms * scale / per_time, rms, shares


def horizontal_rows(budget, model: Model) -> tuple[np.ndarray, np.ndarray]:
    """Each row's share of :func:`errbudget.engine.horizontal.horizontal_error`: its known offset and its covariance.

    Returns
    -------
    offsets : numpy.ndarray, shape (rows, T, 2)
        A deterministic row's north/east response, m (zero for a random row); their sum is the offset.
    covs : numpy.ndarray, shape (rows, T, 2, 2)
        Each row's covariance about its offset, m² (zero for a deterministic row); their sum is C.
    """
    squares = source_covariances(budget, model)                  # mean squares, m²
    idx = [budget.output_index("north"), budget.output_index("east")]
    radii = np.array([output_radius(model, "north"), output_radius(model, "east")])
    offsets = np.zeros(squares.shape[:3])
    for i, c in enumerate(budget.contributions):
        if c.response is not None:
            offsets[i] = c.response[:, idx] * radii
    covs = squares - offsets[..., :, None] * offsets[..., None, :]
    return offsets, covs
