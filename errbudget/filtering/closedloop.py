"""The truth model through the design filter's fixed gains: the actual error and its budget.

The truth state ``x`` (model :math:`\\dot x = F_t x + w`) and the onboard
estimate ``x̂`` (design model :math:`F_d`, gains ``K`` from
:mod:`errbudget.filtering.design`) are carried together in the coordinates

.. math::  X = \\begin{bmatrix} x \\\\ \\tilde e \\end{bmatrix}, \\qquad \\tilde e = \\hat x - T x ,

with ``T`` the design state that estimates each truth state
(:func:`errbudget.filtering.system.state_map`; any ``T`` is exact, a matching
one keeps the second block small). Between events

.. math::  X^+ = \\begin{bmatrix} \\Phi_t & 0 \\\\ \\Phi_d T - T \\Phi_t & \\Phi_d \\end{bmatrix} X
           + \\begin{bmatrix} I \\\\ -T \\end{bmatrix} w_k ,

and at a scalar fix ``z = h_t x + v`` (:math:`E v^2 = r`), with the filter's update
:math:`\\hat x^+ = \\hat x^- + K (z - h_d \\hat x^-)`,

.. math::  X^+ = \\begin{bmatrix} I & 0 \\\\ K (h_t - h_d T) & I - K h_d \\end{bmatrix} X
           + \\begin{bmatrix} 0 \\\\ K \\end{bmatrix} v .

The estimation error of the outputs is :math:`y - \\hat y = [C_t - C_d T,\\; -C_d]\\, X`.
The map is linear and the sources independent, so each truth source alone
(its initial covariance and its process noise), and each fix series' noise
alone, gives one row of the filter's budget, and the rows' variances add up to
the variance of everything together; :func:`closed_loop` computes both. As in
:func:`errbudget.analysis.budget.run_budget`, a deterministic source's mean
square adds to the total like a variance. Covariances are carried as factors
(:func:`errbudget.stochastic.propagation.factor_step`): a sum of squares,
never negative.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import NumericalError
from ..stochastic.propagation import discrete_step, factor_step
from .design import DesignRun, Update
from .system import FilterSystem
from .timeline import Timeline


@dataclass(frozen=True)
class Row:
    """One component of the actual error.

    Attributes
    ----------
    name : str
        Source name, or a fix series' label.
    var : numpy.ndarray, shape (R, p)
        Variance of each output's estimation error at each record, rad² (without the mean).
    mean : numpy.ndarray or None, shape (R, p)
        Signed mean error of a deterministic source, rad; None otherwise.
    """

    name: str
    var: np.ndarray
    mean: np.ndarray | None = None

    @property
    def mean_square(self) -> np.ndarray:
        """mean² + variance, rad²."""
        return self.var + (self.mean**2 if self.mean is not None else 0.0)


@dataclass(frozen=True)
class ClosedLoop:
    """The actual estimation error of a filter run.

    Attributes
    ----------
    rows : tuple of Row
        One per truth source (model order), then one per fix series.
    total_var : numpy.ndarray, shape (R, p)
        Mean square of each output's error from everything propagated together, rad².
    """

    rows: tuple[Row, ...]
    total_var: np.ndarray


class _Loop:
    """The closed-loop matrices of one truth/design pair."""

    def __init__(self, truth: FilterSystem, design: FilterSystem, t: np.ndarray, run: DesignRun):
        self.truth, self.design, self.t, self.run = truth, design, t, run
        nt, nd = truth.n, design.n
        self.nt, self.n = nt, nt + nd
        self.e = np.hstack([truth.h - design.h @ t, -design.h])        # y - y_hat = E X
        self.h_truth = {o: truth.output_rows([o])[0] for o in truth.outputs}
        self._m: dict[float, np.ndarray] = {}
        self._a: dict[int, np.ndarray] = {}

    def transition(self, dt: float) -> np.ndarray:
        m = self._m.get(dt)
        if m is None:
            pt = discrete_step(self.truth.f, self.truth.w_total, dt, what="truth model").phi
            pd = discrete_step(self.design.f, self.design.w_total, dt, what="design filter").phi
            m = np.zeros((self.n, self.n))
            nt = self.nt
            m[:nt, :nt] = pt
            m[nt:, :nt] = pd @ self.t - self.t @ pt
            m[nt:, nt:] = pd
            self._m[dt] = m
        return m

    def noise(self, w: np.ndarray, dt: float) -> np.ndarray:
        """[L; -T L], L Lᵀ the truth process noise of intensity ``w`` over ``dt``."""
        if not np.any(w):
            return np.zeros((self.n, 0))
        lq = discrete_step(self.truth.f, w, dt, what="truth model").qd_factor
        return np.vstack([lq, -self.t @ lq])

    def update(self, u: Update) -> np.ndarray:
        a = self._a.get(id(u))
        if a is None:
            nt = self.nt
            a = np.eye(self.n)
            a[nt:, :nt] = np.outer(u.gain, self.h_truth[u.output] - u.h @ self.t)
            a[nt:, nt:] -= np.outer(u.gain, u.h)
            self._a[id(u)] = a
        return a

    def initial(self, columns: np.ndarray) -> np.ndarray:
        """Truth columns -> closed-loop columns (the estimate starts at 0: ẽ0 = -T x0)."""
        return np.vstack([columns, -self.t @ columns])


def _propagate(loop: _Loop, timeline: Timeline, z0: np.ndarray, keep: int, w: np.ndarray | None,
               fix_noise, what: str) -> tuple[np.ndarray, np.ndarray]:
    """Mean (first ``keep`` columns) and variance of the output error at every record."""
    z = z0
    fix_noise = set(fix_noise)
    means, vars_ = [], []

    def record():
        ez = loop.e @ z
        means.append(ez[:, :keep].sum(axis=1) if keep else np.zeros(ez.shape[0]))
        vars_.append(np.einsum("pr,pr->p", ez[:, keep:], ez[:, keep:]))

    last = 0.0
    for event, updates in zip(timeline.events, loop.run.updates):
        if event.time > last:
            dt = event.time - last
            lq = loop.noise(w, dt) if w is not None else np.zeros((loop.n, 0))
            z = factor_step(loop.transition(dt), z, lq, keep=keep)
            last = event.time
        if event.fixes:
            record()
        for u in updates:
            a = loop.update(u)
            if u.fix in fix_noise:
                col = np.zeros((loop.n, 1))
                col[loop.nt:, 0] = u.gain * np.sqrt(u.r)
                z = factor_step(a, z, col, keep=keep)
            else:
                z = a @ z
        record()
        if not np.all(np.isfinite(z)):
            raise NumericalError(f"{what}: the closed-loop covariance is not finite at {event.time:g} s")
    return np.array(means), np.array(vars_)


def closed_loop(truth: FilterSystem, design: FilterSystem, t: np.ndarray, run: DesignRun, timeline: Timeline,
                fixes) -> ClosedLoop:
    """Each truth source and each fix series alone through the closed loop, and everything together.

    Parameters
    ----------
    truth, design : FilterSystem
    t : numpy.ndarray, shape (n_design, n_truth)
        :func:`errbudget.filtering.system.state_map`.
    run : DesignRun
        The design filter's gains (:func:`errbudget.filtering.design.run_design`).
    timeline : Timeline
    fixes : sequence of Fix

    Returns
    -------
    ClosedLoop
    """
    loop = _Loop(truth, design, t, run)
    rows = []
    for j, src in enumerate(truth.sources):
        det = src.kind == "deterministic"
        cols = np.hstack([truth.mean[j].reshape(-1, 1), truth.factor[j]]) if det else truth.factor[j]
        mean, var = _propagate(loop, timeline, loop.initial(cols), 1 if det else 0,
                               truth.w[j] if np.any(truth.w[j]) else None, (), f"source {src.name!r}")
        rows.append(Row(name=src.name, var=np.clip(var, 0.0, None), mean=mean if det else None))
    for k, fix in enumerate(fixes):
        _, var = _propagate(loop, timeline, np.zeros((loop.n, 0)), 0, None, (k,), fix.label)
        rows.append(Row(name=fix.label, var=np.clip(var, 0.0, None)))
    # everything together: a deterministic mean is one more column, so its square adds like a variance
    cols = np.hstack([np.hstack([m.reshape(-1, 1) for m, s in zip(truth.mean, truth.sources)
                                 if s.kind == "deterministic"] or [np.zeros((truth.n, 0))])] + list(truth.factor))
    _, total = _propagate(loop, timeline, loop.initial(cols), 0, truth.w_total, range(len(fixes)), "filter total")
    return ClosedLoop(rows=tuple(rows), total_var=np.clip(total, 0.0, None))
