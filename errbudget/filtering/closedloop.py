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

and at a scalar fix ``z = h_t x + v`` (``h_t`` times r_t/r_d for a length fix when the design
has another Earth radius: :func:`reading_scales`) (:math:`E v^2 = r`), with the filter's update
:math:`\\hat x^+ = \\hat x^- + K (z - h_d \\hat x^-)`,

.. math::  X^+ = \\begin{bmatrix} I & 0 \\\\ K (h_t - h_d T) & I - K h_d \\end{bmatrix} X
           + \\begin{bmatrix} 0 \\\\ K \\end{bmatrix} v .

The estimation error of the outputs is :math:`y - \\hat y = [C_t - C_d T,\\; -C_d]\\, X`.
The map is linear and the sources independent, so each truth source alone
(its initial covariance and its process noise), and each fix series' noise
alone, gives one row of the filter's budget, and the rows' variances add up to
the variance of everything together; :func:`closed_loop` computes both. As in
:func:`errbudget.engine.budget.run_budget`, a deterministic source's mean
square adds to the total like a variance. Covariances are carried as factors
(response columns, stepped and QR-compressed by :func:`errbudget.stochastic.propagation.factor_step` and
:func:`~errbudget.stochastic.propagation.compress_factor`): a sum of squares, never negative.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import NumericalError
from ..stochastic.discretize import discretize_many
from ..stochastic.propagation import compress_factor, discrete_step, factor_step
from ..stochastic.psd import psd_factors
from .design import DesignRun, Update
from ..model.fixes import measurement_radius
from .stages import Stage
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
    cov : numpy.ndarray or None, shape (R, p, p)
        Covariance of the outputs' estimation errors with their cross terms (north/east for a
        horizontal statistic), rad², without the mean; its diagonal is ``var``.
    """

    name: str
    var: np.ndarray
    mean: np.ndarray | None = None
    cov: np.ndarray | None = None

    @property
    def mean_square_matrix(self) -> np.ndarray:
        """E[y yᵀ] = mean meanᵀ + covariance, shape (R, p, p), rad²."""
        if self.mean is None:
            return self.cov.copy()
        return self.cov + self.mean[:, :, None] * self.mean[:, None, :]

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


#: The factor is QR-compressed back to ``n`` columns once it is wider than this many times ``n``
#: (the noise of each step adds columns; compressing at every step would cost a QR per step).
COMPRESS_WIDTH = 4


class Loop:
    """The closed-loop matrices of one truth/design pair, per stage (:mod:`errbudget.filtering.stages`: one
    for a time-invariant run): the transition M(dt) and the noise [L; -T L] between events, the update A at
    a fix, the jump at a stage's end, and the output-error rows E (``y - ŷ = E X``)."""

    def __init__(self, stages, t: np.ndarray, run: DesignRun, scales):
        self.stages, self.t, self.run, self.scales = tuple(stages), t, run, scales
        truth, design = self.stages[0].truth, self.stages[0].design
        self.truth, self.design = truth, design           # the first stage's
        nt, nd = truth.n, design.n
        self.nt, self.n = nt, nt + nd
        self._e: dict[int, np.ndarray] = {}
        self._h: dict[int, dict] = {}
        self._m: dict[tuple[int, float], np.ndarray] = {}
        self._a: dict[int, np.ndarray] = {}
        self._noise: dict[tuple, tuple] = {}
        self._jump: dict[int, np.ndarray | None] = {}

    @property
    def h_truth(self) -> dict:
        """The truth's output rows on the first stage (the batched path's one stage)."""
        hit = self._h.get(0)
        if hit is None:
            hit = self._h[0] = {o: self.truth.output_rows([o])[0] for o in self.truth.outputs}
        return hit

    def e(self, k: int) -> np.ndarray:
        """y - y_hat = E X on stage ``k``."""
        hit = self._e.get(k)
        if hit is None:
            truth, design = self.stages[k].truth, self.stages[k].design
            hit = self._e[k] = np.hstack([truth.h - design.h @ self.t, -design.h])
        return hit

    def transition(self, k: int, dt: float) -> np.ndarray:
        m = self._m.get((k, dt))
        if m is None:
            # Φ does not depend on the noise (discretize's increment and its doublings never read Q): the
            # noise-free step gives the same Φ without Van Loan's exponential or a factor of Q
            truth, design = self.stages[k].truth, self.stages[k].design
            pt = discrete_step(truth.f, np.zeros_like(truth.w_total), dt, what="truth model").phi
            pd = discrete_step(design.f, np.zeros_like(design.w_total), dt, what="design filter").phi
            m = self._closed_loop_phi(pt, pd)
            self._m[(k, dt)] = m
        return m

    def _closed_loop_phi(self, pt: np.ndarray, pd: np.ndarray) -> np.ndarray:
        """The closed loop's transition over a step from the truth's Φ_t and the design's Φ_d: the state
        [x; ẽ] maps by [[Φ_t, 0], [Φ_d T − T Φ_t, Φ_d]]."""
        nt = self.nt
        m = np.zeros((self.n, self.n))
        m[:nt, :nt] = pt
        m[nt:, :nt] = pd @ self.t - self.t @ pt
        m[nt:, nt:] = pd
        return m

    def jump(self, k: int) -> np.ndarray | None:
        """The closed-loop map at the end of stage ``k`` (None: none): the truth's ``x⁺ = (I + J_t) x`` and
        the filter's own ``x̂⁺ = (I + J_d) x̂``, so ``ẽ⁺ = (I + J_d) ẽ + (J_d T − T J_t) x``."""
        if k not in self._jump:
            stage = self.stages[k]
            if stage.truth_jump is None and stage.design_jump is None:
                self._jump[k] = None
            else:
                nt = self.nt
                jt = stage.truth_jump if stage.truth_jump is not None else np.zeros((nt, nt))
                jd = stage.design_jump if stage.design_jump is not None else np.zeros((self.n - nt,) * 2)
                m = np.eye(self.n)
                m[:nt, :nt] += jt
                m[nt:, :nt] = jd @ self.t - self.t @ jt
                m[nt:, nt:] += jd
                self._jump[k] = m
        return self._jump[k]

    def settle(self, event, z: np.ndarray) -> np.ndarray:
        """Z after ``event`` once its stage's jump is applied, if the stage ends there (X⁺ = (I + J) X at a
        change of velocity); else Z itself."""
        if event.boundary and self.jump(event.stage) is not None:
            return self.jump(event.stage) @ z
        return z

    def prime(self, dts, sources: tuple[int, ...]) -> None:
        """Fill the caches of :meth:`transition` and :meth:`noise` (for ``sources``) on the one stage of a
        time-invariant run for every step of ``dts``
        in one batched discretisation per matrix (:func:`errbudget.stochastic.discretize.discretize_many`:
        equal to :meth:`transition`'s and :meth:`noise`'s own to rounding)."""
        todo = np.array(sorted({float(d) for d in dts if d > 0 and (0, float(d)) not in self._m}))
        if not todo.size:
            return
        nt = self.nt
        if self.reuse_design(todo, sources):
            return

        # every matrix at every step in one batched pass, padded to the largest (a padded state has no
        # dynamics or noise: its blocks are I and 0, the rest unchanged)
        matrices = [(self.truth.f, None), (self.design.f, None)]
        scales = []
        for j in sources:
            w_unit, scale = self.truth.unit_noise(j)
            if np.any(w_unit) and scale != 0.0:
                matrices.append((self.truth.f, w_unit))
                scales.append(scale)
        size = max(np.asarray(f).shape[0] for f, _ in matrices)
        a = np.zeros((len(matrices), todo.size, size, size))
        w = np.zeros_like(a)
        for i, (f, wu) in enumerate(matrices):
            m = np.asarray(f).shape[0]
            a[i, :, :m, :m] = f
            if wu is not None:
                w[i, :, :m, :m] = wu
        phis, qds = discretize_many(a.reshape(-1, size, size), w.reshape(-1, size, size), np.tile(todo, len(matrices)))
        phis = phis.reshape(len(matrices), todo.size, size, size)
        qds = qds.reshape(len(matrices), todo.size, size, size)
        nd = self.design.n
        pts, pds = phis[0, :, :nt, :nt], phis[1, :, :nd, :nd]
        for dt, pt, pd in zip(todo.tolist(), pts, pds):
            self._m[(0, dt)] = self._closed_loop_phi(pt, pd)
        factors = [[f * scale for f in psd_factors(qds[2 + i][:, :nt, :nt], what="truth model: process noise")]
                   for i, scale in enumerate(scales)]
        for i, dt in enumerate(todo.tolist()):
            lq = np.zeros((nt, 0))
            for per_dt in factors:
                lq = np.hstack([lq, per_dt[i]])
                if lq.shape[1] > 2 * nt:         # as noise(): n columns, memory bounded
                    lq = np.linalg.qr(lq.T, mode="r").T
            self._noise[(0, sources, dt)] = np.vstack([lq, -self.t @ lq])

    def reuse_design(self, todo: np.ndarray, sources: tuple[int, ...]) -> bool:
        """:meth:`prime` (the one stage of a time-invariant run) from the design run's own steps (``run.steps``) when the truth has the design's F
        and, over ``sources``, its W (the same plant and sources): Φ_t = Φ_d (Φ never reads the noise), and
        the noise of ``sources`` together one factor of the design's Q_d (:func:`psd_factors`: L Lᵀ the
        same sum to rounding; the total's noise, not each source's). False (nothing done) otherwise."""
        steps, truth, design = self.run.steps, self.truth, self.design
        if not (steps and all(dt in steps for dt in todo.tolist()) and truth.f.shape == design.f.shape
                and np.array_equal(truth.f, design.f)):
            return False
        w = sum((truth.w[j] for j in sources), np.zeros_like(truth.f))
        if not np.array_equal(w, design.w_total):
            return False
        phis = [steps[dt][0] for dt in todo.tolist()]
        factors = psd_factors(np.array([steps[dt][1] for dt in todo.tolist()]), what="truth model: process noise")
        for dt, phi, lq in zip(todo.tolist(), phis, factors):
            self._m[(0, dt)] = self._closed_loop_phi(phi, phi)
            self._noise[(0, sources, dt)] = np.vstack([lq, -self.t @ lq])
        return True

    def noise(self, k: int, sources: tuple[int, ...], dt: float) -> np.ndarray:
        """[L; -T L] over ``dt`` on stage ``k``, L the truth process noise of ``sources`` (indices) side by side:
        L = [c_j L_j(W_unit_j)] (:meth:`FilterSystem.unit_noise`), so that a source's row is exactly
        homogeneous in its magnitude and the total's noise columns are those of the rows."""
        key = (k, sources, dt)
        hit = self._noise.get(key)
        if hit is None:
            truth = self.stages[k].truth
            nt = truth.n
            lq = np.zeros((nt, 0))
            for j in sources:
                w_unit, scale = truth.unit_noise(j)
                if np.any(w_unit) and scale != 0.0:
                    step = discrete_step(truth.f, w_unit, dt, what="truth model", noise_scale=scale)
                    lq = np.hstack([lq, step.qd_factor])
                    if lq.shape[1] > 2 * nt:     # L Lᵀ kept in n columns: memory bounded
                        lq = compress_factor(lq)
            hit = self._noise[key] = np.vstack([lq, -self.t @ lq])
        return hit

    def update(self, k: int, u: Update) -> np.ndarray:
        a = self._a.get(id(u))
        if a is None:
            nt = self.nt
            h_truth = self._h.get(k)
            if h_truth is None:
                truth = self.stages[k].truth
                h_truth = self._h[k] = {o: truth.output_rows([o])[0] for o in truth.outputs}
            a = np.eye(self.n)
            h_t = h_truth[u.output] * self.scales[u.fix][u.output]  # the truth's output as the filter reads it
            a[nt:, :nt] = np.outer(u.gain, h_t - u.h @ self.t)
            a[nt:, nt:] -= np.outer(u.gain, u.h)
            self._a[id(u)] = a
        return a

    def fix_noise(self, u: Update) -> np.ndarray:
        """[0; K sqrt(r)]: the column of a fix's reading noise v (E v² = r) in the closed loop."""
        col = np.zeros((self.n, 1))
        col[self.nt:, 0] = u.gain * np.sqrt(u.r)
        return col

    def initial(self, columns: np.ndarray) -> np.ndarray:
        """Truth columns -> closed-loop columns (the estimate starts at 0: ẽ0 = -T x0)."""
        return np.vstack([columns, -self.t @ columns])


def walk(loop: Loop, events, updates, z: np.ndarray, *, keep: int = 0, noisy: tuple[int, ...] = (),
         fix_noise=()):
    """The closed-loop columns Z through ``events``: yields ``(event, before, after)`` at each event.

    ``before`` is Z propagated to the event (None at an event without fixes: it is ``after``), ``after``
    Z once its updates are applied; ``updates`` holds each event's :class:`~errbudget.filtering.design.Update`
    tuple. Between events X⁺ = M X plus the step's noise [L; -T L] of the sources ``noisy``; at a fix
    X⁺ = A X plus [0; K] √r for the fix series in ``fix_noise``. The first ``keep`` columns are propagated
    as plain vectors (means, responses); the rest are a covariance factor: each step's noise factor is
    appended as columns (:func:`~errbudget.stochastic.propagation.factor_step` with ``defer``), and the
    factor is QR-compressed (:func:`~errbudget.stochastic.propagation.compress_factor`) when it grows wider
    than :data:`COMPRESS_WIDTH` ``n``. Only products of squares: the variances stay sums of squares.
    """
    fix_noise = set(fix_noise)
    last = 0.0
    limit = keep + COMPRESS_WIDTH * loop.n
    quiet = np.zeros((loop.n, 0))
    for event, ups in zip(events, updates):
        k = event.stage
        if event.time > last:
            dt = event.time - last
            lq = loop.noise(k, noisy, dt) if noisy else quiet
            z = factor_step(loop.transition(k, dt), z, lq, keep=keep, defer=True)   # X+ = M X + [L; -T L]
            last = event.time
        before = z if event.fixes else None
        for u in ups:
            v = loop.fix_noise(u) if u.fix in fix_noise else quiet
            z = factor_step(loop.update(k, u), z, v, keep=keep, defer=True)       # X+ = A X + [0; K] v
        if z.shape[1] > limit:
            z = compress_factor(z, keep=keep)
        yield event, before, z
        z = loop.settle(event, z)


def _propagate(loop: Loop, timeline: Timeline, z0: np.ndarray, keep: int, noisy: tuple[int, ...],
               fix_noise, what: str) -> np.ndarray:
    """The output-error columns E Z at every record (:func:`walk`), shape (R, p, columns)."""
    records = []
    z, last = z0, 0.0
    for event, before, z in walk(loop, timeline.events, loop.run.updates, z0, keep=keep, noisy=noisy,
                                 fix_noise=fix_noise):
        if before is not None:
            records.append(loop.e(event.stage) @ before)
        if event.records:
            records.append(loop.e(event.stage) @ z)
        last = event.time
    if not np.all(np.isfinite(z)):
        raise NumericalError(f"{what}: the closed-loop covariance is not finite at {last:g} s")
    width = max(r.shape[1] for r in records) if records else 0
    out = np.zeros((len(records), loop.e(0).shape[0], width))
    for k, r in enumerate(records):                 # the factor's width changes as noise enters
        out[k, :, :r.shape[1]] = r
    return out


class _Batch:
    """What a run of ``count`` equal steps ``dt`` does to the closed loop, for :func:`_propagate_var`:
    ``e M^j`` (j = 1 … count), the noise's output variance after j steps, M^count, and a factor of the
    noise over the run."""

    def __init__(self, loop: Loop, noisy, dt: float, count: int):
        m = loop.transition(0, dt)
        lq = loop.noise(0, noisy, dt) if noisy else np.zeros((loop.n, 0))
        n, p = loop.n, loop.e(0).shape[0]
        self.em = np.empty((count, p, n))
        noise_var = np.zeros((count, p))
        power = np.eye(n)
        cols = []
        acc = np.zeros(p)
        for j in range(count):
            if lq.shape[1]:
                cols.append(power @ lq)                       # M^j L: the noise of step count - j
                acc = acc + np.einsum("pc,pc->p", loop.e(0) @ cols[-1], loop.e(0) @ cols[-1])
            power = m @ power
            self.em[j] = loop.e(0) @ power                        # e M^{j+1}
            noise_var[j] = acc                                 # sum_{i<=j} ||e M^i L||^2
        self.noise_var = noise_var
        self.power = power                                     # M^count
        if cols:
            f = np.hstack(cols)
            self.factor = np.linalg.qr(f.T, mode="r").T if f.shape[1] > n else f   # [..]' = Q R => R' R
        else:
            self.factor = np.zeros((n, 0))


def _propagate_var(loop: Loop, timeline: Timeline, z0: np.ndarray, noisy: tuple[int, ...], fix_noise,
                   what: str) -> np.ndarray:
    """The output-error variances at every record, shape (R, p): :func:`_var` of :func:`_propagate`, with each
    run of equal steps between fixes (:func:`quiet_runs`) taken in one batch (:class:`_Batch`: the records
    ``||e M^j Z||² + Σ_{i<j} ||e M^i L||²`` by one product, the state after it by ``M^count`` and the run's
    noise factor). The same sums of squares, grouped otherwise: equal to rounding. A run of one stage
    (a time-invariant one); a voyage's stages go through :func:`walk`."""
    z = z0
    fix_noise = set(fix_noise)
    records = []
    last = 0.0
    limit = COMPRESS_WIDTH * loop.n
    runs = timeline.quiet
    batches: dict[tuple, _Batch] = {}
    reads: dict[tuple, np.ndarray] = {}               # h_t - h_d T per fix series and output
    nt = loop.nt
    events = timeline.events
    steps = timeline.steps                          # equal steps but for rounding made one
    loop.prime(np.unique(steps), tuple(noisy))
    k = 0
    while k < len(events):
        if k in runs:
            count = runs[k]
            dt = float(steps[k])
            batch = batches.get((dt, count))
            if batch is None:
                batch = batches[(dt, count)] = _Batch(loop, noisy, dt, count)
            y = batch.em.reshape(-1, loop.n) @ z                       # e M^j Z, j = 1 … count
            records.extend(np.einsum("jpc,jpc->jp", y.reshape(count, -1, z.shape[1]),
                                     y.reshape(count, -1, z.shape[1])) + batch.noise_var)
            z = np.hstack([batch.power @ z, batch.factor])
            if z.shape[1] > limit:
                z = compress_factor(z, keep=0)
            last = events[k + count - 1].time
            k += count
            continue
        event, updates = events[k], loop.run.updates[k]
        dt = float(steps[k])
        if dt > 0:
            lq = loop.noise(0, noisy, dt) if noisy else None
            z = loop.transition(0, dt) @ z                     # X+ = M X
            if lq is not None and lq.shape[1]:
                z = np.hstack([z, lq])                      # + the step's noise, [L; -T L]
            last = event.time
        if event.fixes:
            ez = loop.e(0) @ z
            records.append(np.einsum("pc,pc->p", ez, ez))
        for u in updates:
            # X+ = A X as its rank-one change: e~ += K ((h_t - h_d T) x - h_d e~)
            row = reads.get((u.fix, u.output))
            if row is None:
                row = reads[(u.fix, u.output)] = loop.h_truth[u.output] * loop.scales[u.fix][u.output] - u.h @ loop.t
            z = z.copy()
            z[nt:] += np.outer(u.gain, row @ z[:nt] - u.h @ z[nt:])
            if u.fix in fix_noise:
                z = np.hstack([z, loop.fix_noise(u)])       # + [0; K] v
        if z.shape[1] > limit:
            z = compress_factor(z, keep=0)
        ez = loop.e(0) @ z
        records.append(np.einsum("pc,pc->p", ez, ez))
        k += 1
    if not np.all(np.isfinite(z)):
        raise NumericalError(f"{what}: the closed-loop covariance is not finite at {last:g} s")
    return np.array(records).reshape(len(records), loop.e(0).shape[0])


def _var(ez: np.ndarray) -> np.ndarray:
    return np.einsum("tpr,tpr->tp", ez, ez)


def _cov(ez: np.ndarray) -> np.ndarray:
    """(E Z)(E Z)ᵀ per record, shape (R, p, p): the outputs' covariance with its cross terms."""
    return np.einsum("tpr,tqr->tpq", ez, ez)


def _row(name: str, ez: np.ndarray, mean=None) -> Row:
    return Row(name=name, var=_var(ez), mean=mean, cov=_cov(ez))


def reading_scales(fixes, truth_radii, design_radii) -> list[dict[str, float]]:
    """Per fix series and output, the factor by which the filter reads the truth's output: r_t / r_d for a
    length fix (``radii``: each model's metres per radian of its position outputs, m).

    A position fix measures ε·r_t metres; the filter turns metres into its angle with its own
    radius r_d. An angle fix (heading, or a position fix stated as an angle) is read as it is.
    """
    return [{o: measurement_radius(truth_radii, o) / measurement_radius(design_radii, o) if f.sd_is_length else 1.0
             for o in f.outputs} for f in fixes]


def closed_loop(truth: FilterSystem, design: FilterSystem, t: np.ndarray, run: DesignRun, timeline: Timeline,
                fixes, *, scales=None, progress=None, stages=None, total_only: bool = False) -> ClosedLoop:
    """Each truth source and each fix series alone through the closed loop, and everything together.

    Noise-free sources (random constants, deterministic signals, initial states) are response
    columns of one propagation, each with its own columns; a source with process noise, and each
    fix series' noise, is a propagation of its own.

    Parameters
    ----------
    truth, design : FilterSystem
    t : numpy.ndarray, shape (n_design, n_truth)
        :func:`errbudget.filtering.system.state_map`.
    run : DesignRun
        The design filter's gains (:func:`errbudget.filtering.design.run_design`).
    timeline : Timeline
    fixes : sequence of Fix
    scales : sequence of dict, optional
        :func:`reading_scales` (default 1: truth and design share their radii).
    progress : callable, optional
        ``progress(done, total)`` after each propagation (:func:`propagations` of them).
    stages : sequence of Stage, optional
        On a voyage, the truth's and the design's systems on each stage and the jumps between
        (:func:`errbudget.filtering.stages.filter_stages`; ``truth`` and ``design`` are then the first
        stage's); the timeline's events name their stage.
    total_only : bool
        Only everything together (``rows`` empty), what a filtered metric reads, with the runs of equal
        steps between fixes taken in one batch each (:func:`_propagate_var`; the steps as
        :attr:`~errbudget.filtering.timeline.Timeline.steps`, the design run's discretisation reused when the
        truth has its F and W: :meth:`Loop.reuse_design`; on a voyage, of more than one stage, :func:`walk`):
        equal to rounding.

    Returns
    -------
    ClosedLoop
    """
    loop = Loop(stages if stages is not None else [Stage(end=math.inf, truth=truth, design=design)], t, run,
                list(scales) if scales is not None else [dict.fromkeys(f.outputs, 1.0) for f in fixes])
    rows: list[Row | None] = [None] * len(truth.sources)
    free = [j for j in range(len(truth.sources)) if not np.any(truth.w[j])]
    count = propagations(truth, fixes)
    done = [0]

    def tick():
        done[0] += 1
        if progress is not None:
            progress(done[0], count)
    if free and not total_only:
        blocks, slices, start = [], [], 0
        for j in free:
            det = truth.sources[j].kind == "deterministic"
            cols = np.hstack([truth.mean[j].reshape(-1, 1), truth.factor[j]]) if det else truth.factor[j]
            blocks.append(cols)
            slices.append((start, start + cols.shape[1], det))
            start += cols.shape[1]
        ez = _propagate(loop, timeline, loop.initial(np.hstack(blocks)), start, (), (), "noise-free sources")
        for j, (a, b, det) in zip(free, slices):
            part = ez[:, :, a:b]
            if det:
                rows[j] = _row(truth.sources[j].name, part[:, :, 1:], mean=part[:, :, 0].copy())
            else:
                rows[j] = _row(truth.sources[j].name, part)
        tick()
    for j, src in enumerate(truth.sources):
        if rows[j] is None and not total_only:
            ez = _propagate(loop, timeline, loop.initial(truth.factor[j]), 0, (j,), (), f"source {src.name!r}")
            rows[j] = _row(src.name, ez)
            tick()
    out = list(rows) if not total_only else []
    for k, fix in enumerate(fixes if not total_only else ()):
        ez = _propagate(loop, timeline, np.zeros((loop.n, 0)), 0, (), (k,), fix.label)
        out.append(_row(fix.label, ez))
        tick()
    # everything together: a deterministic mean is one more column, so its square adds like a variance
    cols = np.hstack([m.reshape(-1, 1) for m, s in zip(truth.mean, truth.sources) if s.kind == "deterministic"]
                     + list(truth.factor) + [np.zeros((truth.n, 0))])
    noisy = tuple(j for j in range(len(truth.sources)) if np.any(truth.w[j]))
    if total_only and len(loop.stages) == 1:    # runs between fixes in one batch (the same sums, to rounding)
        total = _propagate_var(loop, timeline, loop.initial(cols), noisy, range(len(fixes)), "filter total")
    else:
        total = _var(_propagate(loop, timeline, loop.initial(cols), 0, noisy, range(len(fixes)), "filter total"))
    tick()
    return ClosedLoop(rows=tuple(out), total_var=total)


def propagations(truth: FilterSystem, fixes) -> int:
    """How many closed-loop propagations :func:`closed_loop` makes: one for the noise-free sources together,
    one per source with process noise, one per fix series, one for the total."""
    noisy = sum(1 for w in truth.w if np.any(w))
    return (1 if noisy < len(truth.sources) else 0) + noisy + len(fixes) + 1
