"""The onboard (design) filter: its covariance recursion and its gains.

Between events the design model is discretised exactly
(:func:`errbudget.stochastic.propagation.discrete_step`, the package's one
discretisation) and at each fix the update is filterpy's Joseph form:

.. math::

    P^- = \\Phi P^+ \\Phi^T + Q_d, \\qquad
    K = P^- h^T (h P^- h^T + r)^{-1}, \\qquad
    P^+ = (I - K h) P^- (I - K h)^T + K r K^T .

A fix of several outputs is processed as one scalar update per output, in
order: with independent noise on each output that is the same as the vector
update. The gains ``K`` are what the closed loop
(:mod:`errbudget.filtering.closedloop`) applies to the truth; ``P`` is what the
filter *believes* its error covariance to be.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import NumericalError
from ..memo import Memo
from ..stochastic.discretize import discretize, discretize_many
from .system import FilterSystem
from .timeline import Timeline


@dataclass(frozen=True)
class _Step:
    """Φ and Q_d over one step (the filter needs no factor of Q_d: :func:`discretize` alone, the same numbers
    as :func:`errbudget.stochastic.propagation.discrete_step`'s)."""

    phi: np.ndarray
    qd: np.ndarray


#: Most bytes (keys and arrays) the memo of the design filter's steps holds (:func:`design_step`).
STEP_CACHE_BYTES = 32 * 2**20
#: The design filter's steps by (F, W, dt): an allocation or a sensitivity runs the same design along the
#: same voyage once per magnitude it tries (a voyage's few hundred segments, each with its own F).
STEPS = Memo(max_bytes=STEP_CACHE_BYTES)


def design_step(f: np.ndarray, w: np.ndarray, dt: float) -> _Step:
    """:func:`~errbudget.stochastic.discretize.discretize` of ``(f, w)`` over ``dt`` s, kept in :data:`STEPS`
    (keyed on the bytes of ``f`` and ``w``: a kept step is the computed one bit for bit; read-only arrays)."""
    f = np.ascontiguousarray(f, dtype=float)
    w = np.ascontiguousarray(w, dtype=float)
    key = (f.shape, f.tobytes(), w.tobytes(), float(dt))
    hit = STEPS.get(key)
    if hit is None:
        phi, qd = discretize(f, w, float(dt))
        phi.setflags(write=False)
        qd.setflags(write=False)
        hit = STEPS.put(key, _Step(phi, qd), nbytes=len(key[1]) + len(key[2]) + phi.nbytes + qd.nbytes)
    return hit


@dataclass(frozen=True)
class Update:
    """One scalar measurement update of the design filter.

    Attributes
    ----------
    fix : int
        Index of the fix series.
    output : str
        The output measured.
    h : numpy.ndarray, shape (n_design,)
        Measurement row of the design model (rad per state unit).
    r : float
        Noise variance, rad².
    gain : numpy.ndarray, shape (n_design,)
        Kalman gain K of the design filter (state unit per rad).
    """

    fix: int
    output: str
    h: np.ndarray
    r: float
    gain: np.ndarray


@dataclass(frozen=True)
class DesignRun:
    """The design filter over a time line.

    Attributes
    ----------
    updates : tuple of tuple of Update
        Per event of the time line, its updates in order (empty between fixes).
    believed_var : numpy.ndarray, shape (R, p)
        Per record of the time line, the variance of each output the filter believes, rad².
    final_cov : numpy.ndarray, shape (n, n)
        The design covariance at the last event.
    steps : dict of float to (numpy.ndarray, numpy.ndarray)
        Φ and Q_d of the design model at each step it took, by step length, s (the batched run's, which the
        batched closed loop reuses when the truth has the same F and W; empty otherwise).
    """

    updates: tuple[tuple[Update, ...], ...]
    believed_var: np.ndarray
    final_cov: np.ndarray
    steps: dict = field(default_factory=dict, repr=False, compare=False)


def run_design(design, timeline: Timeline, fixes, radii, *, batched: bool = False) -> DesignRun:
    """The design filter's covariance and gains over ``timeline`` (the recursion of filterpy's ``KalmanFilter``).

    Parameters
    ----------
    design : FilterSystem or sequence of Stage
        The filter's model (:func:`errbudget.filtering.system.build_system` with ``as_design=True``); on a
        voyage its system on each stage (:func:`errbudget.filtering.stages.filter_stages`), the covariance
        going through the stage's jump at its end, ``P⁺ = (I + J) P (I + J)ᵀ`` (the filter knows its own
        manoeuvre).
    timeline : Timeline
    fixes : sequence of Fix
    radii : mapping of str to float
        The design model's metres per radian of each position output, m
        (:func:`errbudget.plant.kinematics.position_radii`; a length SD is ``sd / r`` rad).
    batched : bool
        Take each run of equal steps between fixes (:func:`errbudget.filtering.timeline.quiet_runs`) in one
        batch: the believed variances after j steps as ``diag(H Φ^j P Φ^jᵀ Hᵀ) + diag(H Q_j Hᵀ)`` by one
        product, P after the run by ``Φ^count`` and ``Q_count``, every step as
        :attr:`~errbudget.filtering.timeline.Timeline.steps` (equal steps but for rounding made one). The same
        recursion grouped otherwise: equal to rounding (a filtered metric's path).

    Raises
    ------
    NumericalError
        If the covariance stops being finite or an innovation variance is not positive.
    """
    systems = [design] if isinstance(design, FilterSystem) else [stage.design for stage in design]
    jumps = [None] if isinstance(design, FilterSystem) else [stage.design_jump for stage in design]
    design = systems[0]
    batched = batched and len(systems) == 1          # a voyage's stages: event by event
    n = design.n
    p_cov = design.p0.copy()
    eye = np.eye(n)
    w = design.w_total
    h_stage: list[dict | None] = [None] * len(systems)
    h_stage[0] = h_all = {o: design.output_rows([o])[0] for o in design.outputs}
    believed, updates = [], []
    last = 0.0

    def record():
        if batched:                                       # every output's h P h' by one product
            believed.append(np.einsum("pn,pn->p", h_rows @ p_cov, h_rows))
        else:
            believed.append(np.array([h @ p_cov @ h for h in (h_all[o] for o in design.outputs)]))

    # filterpy's KalmanFilter.predict and .update (Joseph form), operation for operation, so the same
    # numbers (tests/test_sweep_fast.py compares with filterpy itself) without its per-call bookkeeping
    steps: dict[tuple, object] = {}                 # the run's own steps (the shared cache hashes f each time)
    runs = timeline.quiet if batched else {}
    if batched:                                          # every step of the run in one batched discretisation
        todo = np.unique(timeline.steps)
        todo = todo[todo > 0]
        if todo.size:
            stack = np.broadcast_to(design.f, (todo.size,) + design.f.shape)
            phis, qds = discretize_many(stack, np.broadcast_to(w, stack.shape), todo)
            steps.update({(0, dt): _Step(phi, qd) for dt, phi, qd in zip(todo.tolist(), phis, qds)})
    batches: dict[tuple, tuple] = {}
    h_rows = np.array([h_all[o] for o in design.outputs])
    events = timeline.events
    at = -1
    while at + 1 < len(events):
        at += 1
        event = events[at]
        st = event.stage
        system = systems[st]
        if h_stage[st] is None:
            h_stage[st] = {o: system.output_rows([o])[0] for o in design.outputs}
        h_all = h_stage[st]
        if at in runs:
            count = runs[at]
            dt = float(timeline.steps[at])
            hit = batches.get((dt, count))
            if hit is None:
                step = steps.get((0, dt))
                if step is None:
                    step = steps[(0, dt)] = design_step(design.f, w, dt)
                g, hqh, power, q = np.empty((count, h_rows.shape[0], n)), np.empty((count, h_rows.shape[0])), \
                    np.eye(n), np.zeros((n, n))
                for j in range(count):
                    power = step.phi @ power                                   # Phi^{j+1}
                    q = step.phi @ q @ step.phi.T + step.qd                    # Q_{j+1} = Phi Q_j Phi' + Qd
                    q = 0.5 * (q + q.T)
                    g[j] = h_rows @ power
                    hqh[j] = np.einsum("pn,pn->p", h_rows @ q, h_rows)
                hit = batches[(dt, count)] = (g, hqh, power, q)
            g, hqh, power, q = hit
            believed.extend(np.einsum("jpn,jpn->jp", g @ p_cov, g) + hqh)       # diag(H P_j H')
            p_cov = power @ p_cov @ power.T + q
            p_cov = 0.5 * (p_cov + p_cov.T)
            updates.extend([()] * count)
            last = events[at + count - 1].time
            at += count - 1
            if not np.all(np.isfinite(p_cov)):
                raise NumericalError(f"design filter: the covariance is not finite at {last:g} s")
            continue
        dt = float(timeline.steps[at]) if batched else event.time - last
        if dt > 0:
            step = steps.get((st, dt))
            if step is None:
                step = steps[(st, dt)] = design_step(system.f, system.w_total, dt)
            p_cov = 1.0 * np.dot(np.dot(step.phi, p_cov), step.phi.T) + step.qd      # P = Phi P Phi' + Qd
            p_cov = 0.5 * (p_cov + p_cov.T)
            last = event.time
        done = []
        if event.fixes:
            record()                                      # just before the fixes
            for k in event.fixes:
                fix = fixes[k]
                for o in fix.outputs:
                    h = h_all[o]
                    r = fix.sd_rad(o, radii) ** 2
                    s = float(h @ p_cov @ h) + r
                    if not (np.isfinite(s) and s > 0):
                        raise NumericalError(f"design filter: innovation variance {s!r} rad^2 of {fix.text!r} at "
                                             f"{event.time:g} s is not positive")
                    if batched:                           # the same update with vectors and a scalar
                        pht1 = p_cov @ h
                        gain1 = pht1 / (h @ pht1 + r)
                        i_kh = eye - np.outer(gain1, h)
                        p_cov = i_kh @ p_cov @ i_kh.T + r * np.outer(gain1, gain1)
                        p_cov = 0.5 * (p_cov + p_cov.T)
                        done.append(Update(fix=k, output=o, h=h, r=r, gain=gain1))
                        continue
                    hh, rr = h.reshape(1, n), np.array([[r]])
                    pht = np.dot(p_cov, hh.T)
                    gain = np.dot(pht, np.linalg.inv(np.dot(hh, pht) + rr))      # K = P h' (h P h' + r)^-1
                    i_kh = eye - np.dot(gain, hh)
                    p_cov = np.dot(np.dot(i_kh, p_cov), i_kh.T) + np.dot(np.dot(gain, rr), gain.T)   # Joseph
                    p_cov = 0.5 * (p_cov + p_cov.T)
                    done.append(Update(fix=k, output=o, h=h, r=r, gain=gain[:, 0].copy()))
        if event.records:
            record()
        updates.append(tuple(done))
        if event.boundary and jumps[st] is not None:
            jump = eye + jumps[st]
            p_cov = jump @ p_cov @ jump.T                  # P+ = (I + J) P (I + J)'
            p_cov = 0.5 * (p_cov + p_cov.T)
        if not np.all(np.isfinite(p_cov)):
            raise NumericalError(f"design filter: the covariance is not finite at {event.time:g} s")
    return DesignRun(updates=tuple(updates), believed_var=np.clip(np.array(believed), 0.0, None),
                     final_cov=p_cov.copy(),
                     steps={dt: (s.phi, s.qd) for (_, dt), s in steps.items()} if batched else {})
