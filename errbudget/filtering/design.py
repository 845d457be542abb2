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

from dataclasses import dataclass

import numpy as np

from ..errors import NumericalError
from ..stochastic.propagation import discrete_step
from .system import FilterSystem
from .timeline import Timeline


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
    """

    updates: tuple[tuple[Update, ...], ...]
    believed_var: np.ndarray
    final_cov: np.ndarray


def run_design(design, timeline: Timeline, fixes, radii) -> DesignRun:
    """The design filter's covariance and gains over ``timeline`` (filterpy's ``KalmanFilter``).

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

    Raises
    ------
    NumericalError
        If the covariance stops being finite or an innovation variance is not positive.
    """
    from filterpy.kalman import KalmanFilter

    systems = [design] if isinstance(design, FilterSystem) else [stage.design for stage in design]
    jumps = [None] if isinstance(design, FilterSystem) else [stage.design_jump for stage in design]
    design = systems[0]
    n = design.n
    kf = KalmanFilter(dim_x=n, dim_z=1)
    kf.x = np.zeros((n, 1))
    kf.P = design.p0.copy()
    w = [None] * len(systems)
    h_all = [None] * len(systems)
    believed, updates = [], []
    last = 0.0

    def record():
        p = kf.P
        believed.append(np.array([h @ p @ h for h in (h_all[at][o] for o in design.outputs)]))

    for event in timeline.events:
        at = event.stage
        if h_all[at] is None:
            w[at] = systems[at].w_total
            h_all[at] = {o: systems[at].output_rows([o])[0] for o in design.outputs}
        if event.time > last:
            step = discrete_step(systems[at].f, w[at], event.time - last, what="design filter")
            kf.predict(F=step.phi, Q=step.qd)             # P = Phi P Phi' + Qd
            kf.P = 0.5 * (kf.P + kf.P.T)
            last = event.time
        done = []
        if event.fixes:
            record()                                      # just before the fixes
            for k in event.fixes:
                fix = fixes[k]
                for o in fix.outputs:
                    h = h_all[at][o]
                    r = fix.sd_rad(o, radii) ** 2
                    s = float(h @ kf.P @ h) + r
                    if not (np.isfinite(s) and s > 0):
                        raise NumericalError(f"design filter: innovation variance {s!r} rad^2 of {fix.text!r} at "
                                             f"{event.time:g} s is not positive")
                    kf.update(np.zeros(1), R=np.array([[r]]), H=h.reshape(1, n))   # Joseph form
                    kf.P = 0.5 * (kf.P + kf.P.T)
                    done.append(Update(fix=k, output=o, h=h, r=r, gain=kf.K[:, 0].copy()))
        if event.records:
            record()
        updates.append(tuple(done))
        if event.boundary and jumps[at] is not None:
            step = np.eye(n) + jumps[at]
            kf.P = step @ kf.P @ step.T                   # P+ = (I + J) P (I + J)'
            kf.P = 0.5 * (kf.P + kf.P.T)
        if not np.all(np.isfinite(kf.P)):
            raise NumericalError(f"design filter: the covariance is not finite at {event.time:g} s")
    return DesignRun(updates=tuple(updates), believed_var=np.clip(np.array(believed), 0.0, None),
                     final_cov=kf.P.copy())
