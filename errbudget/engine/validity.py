"""The linear model's range: which predicted angles leave the small-angle approximation.

Every error model here is a small-angle linearisation (report section 2: sin ε ≈ ε, cos ε ≈ 1, products of
errors dropped). At |ε| = :data:`SMALL_ANGLE` = 0.1 rad (5.7°) the relative error of sin ε ≈ ε is
ε²/6 = 0.17 % and of cos ε ≈ 1 is ε²/2 = 0.5 %, and it grows with ε²: beyond it a prediction is
outside the model's range and is reported as such, never as a result.

Two checks, each giving structured findings (row or source, output, times, value, bound); their text is
written by :mod:`errbudget.render.validity`:

* :func:`excursions` — in a result (a budget, an aligned budget, a filter result), every row (source, fix
  noise and the total) whose RMS of an output (every output is an angle: ``nav_error``, ``north``,
  ``east``, ``azimuth``, rad; for a deterministic source its |response|) exceeds the bound, with the first
  output time where it does and the largest value over the output times. Only the outputs are checked:
  the plant's other states (velocities, torques) are not angles, and its angle states are what the outputs
  are made of.
* :func:`source_excursions` — a source whose own steady effect is outside the range before any propagation:
  a pendulum bias b tilts the pendulum by b/g (a torque M by M/(m h g)), an initial tilt or a resolver error
  is its own angle, and a velocity step v swings the platform by v/√(g R) (the Schuler amplitude).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: The bound of the small-angle range, rad (see the module docstring).
SMALL_ANGLE = 0.1


@dataclass(frozen=True)
class Excursion:
    """One row's output outside the small-angle range.

    Attributes
    ----------
    source : str
        The row: a source, a fix series' noise, or ``"total"``.
    output : str
    time : float
        The first output time at which |value| > :data:`SMALL_ANGLE`, s.
    value : float
        The largest RMS (or |response|) over the output times, rad.
    peak_time : float
        Where that largest value is, s.
    bound : float
        The range's bound, rad.
    """

    source: str
    output: str
    time: float
    value: float
    peak_time: float
    bound: float = SMALL_ANGLE


@dataclass(frozen=True)
class SourceExcursion:
    """A source whose own steady effect is outside the small-angle range (:func:`source_excursions`).

    Attributes
    ----------
    source : str
        The source's name.
    acts_on : str
        Its channel, which says what the effect is (``pendulum_torque``: the pendulum's tilt b/g, or M/(m h g);
        ``initial_tilt``, ``resolver``: the angle itself; ``velocity_step``: the Schuler swing v/sqrt(g R)).
    angle : float
        The effect, rad (>= 0).
    bound : float
        The range's bound, rad.
    """

    source: str
    acts_on: str
    angle: float
    bound: float = SMALL_ANGLE


def excursions(result, *, bound: float = SMALL_ANGLE) -> tuple[Excursion, ...]:
    """Every (row, output) of ``result`` whose RMS leaves ``|ε| <= bound`` at one of its times (module docstring).

    Parameters
    ----------
    result : BudgetResult or FilterResult
        Anything with ``times``, ``outputs``, ``contributions`` (each with ``name`` and ``rms``, rad) and
        ``total_rms``.
    bound : float
        rad.

    Returns
    -------
    tuple of Excursion
        In row order (the total last), outputs in their order. Values that are not finite are left to the
        caller's own check (the gate's :func:`errbudget.ci.gate.check_prediction`).
    """
    times = np.asarray(result.times, dtype=float)
    rows = [(c.name, np.asarray(c.rms)) for c in result.contributions] + [("total", np.asarray(result.total_rms))]
    out = []
    for name, rms in rows:
        for j, output in enumerate(result.outputs):
            column = rms[:, j]
            finite = np.isfinite(column)        # a value that is not finite is a failure of its own (not here)
            over = np.flatnonzero(finite & (np.abs(column) > bound))
            if over.size:
                k = int(np.argmax(np.where(finite, np.abs(column), -1.0)))
                out.append(Excursion(source=name, output=output, time=float(times[over[0]]),
                                     value=float(abs(column[k])), peak_time=float(times[k]), bound=bound))
    return tuple(out)


def source_excursions(model, *, bound: float = SMALL_ANGLE) -> tuple[SourceExcursion, ...]:
    """The sources whose own steady effect is outside the small-angle range (module docstring).

    Parameters
    ----------
    model : errbudget.model.parameters.Model
    bound : float
        rad.

    Returns
    -------
    tuple of SourceExcursion
        One per such source, in model order.
    """
    mgh = model.pendulum.unbalance * model.earth.gravity
    schuler = math.sqrt(model.earth.gravity * model.earth.radius)       # √(g R), m/s per rad of swing
    out = []
    for s in model.sources:
        if s.kind not in ("deterministic", "random_constant", "gauss_markov"):
            continue                                                     # white, random walk: no steady value
        value = abs(float(s.value))
        if s.acts_on == "pendulum_torque":
            angle = value / mgh                  # the pendulum's tilt b/g (M/(m h g))
        elif s.acts_on in ("initial_tilt", "resolver"):
            angle = value                        # an angle itself
        elif s.acts_on == "velocity_step":
            angle = value / schuler              # the platform's Schuler swing v/sqrt(g R)
        else:
            continue
        if not angle <= bound:
            out.append(SourceExcursion(source=s.name, acts_on=s.acts_on, angle=angle, bound=bound))
    return tuple(out)
