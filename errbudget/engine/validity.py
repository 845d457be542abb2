"""The linear model's range: which predicted angles leave the small-angle approximation.

Every error model here is a small-angle linearisation (report section 2: sin ε ≈ ε, cos ε ≈ 1, products of
errors dropped). At |ε| = :data:`SMALL_ANGLE` = 0.1 rad (5.7°) the relative error of sin ε ≈ ε is
ε²/6 = 0.17 % and of cos ε ≈ 1 is ε²/2 = 0.5 %, and it grows with ε²: beyond it a prediction is
outside the model's range and is reported as such, never as a result.

Two checks:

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
    """

    source: str
    output: str
    time: float
    value: float
    peak_time: float

    def text(self) -> str:
        """One line: the source, the output, the value and the times."""
        return (f"{self.source!r}: {self.output} reaches {self.value:.3g} rad ({math.degrees(self.value):.3g} deg) "
                f"at {_hours(self.peak_time)}, first above {SMALL_ANGLE:g} rad at {_hours(self.time)}")


def _hours(seconds: float) -> str:
    return f"{seconds / 3600:g} h" if seconds >= 3600 else f"{seconds:g} s"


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
                                     value=float(abs(column[k])), peak_time=float(times[k])))
    return tuple(out)


def excursion_note(found: tuple[Excursion, ...], *, what: str = "") -> str:
    """The one-line note on stderr naming every excursion (empty when there is none)."""
    if not found:
        return ""
    head = f"{what}: " if what else ""
    return (f"{head}outside the small-angle range (|angle| <= {SMALL_ANGLE:g} rad) of the linear model, not to be "
            "trusted: " + "; ".join(e.text() for e in found))


def source_excursions(model, *, bound: float = SMALL_ANGLE) -> tuple[str, ...]:
    """Sentences on the sources whose own steady effect is outside the small-angle range (module docstring).

    Parameters
    ----------
    model : errbudget.model.parameters.Model
    bound : float
        rad.

    Returns
    -------
    tuple of str
        One per such source, naming it, the effect and its size.
    """
    mgh = model.pendulum.unbalance * model.earth.gravity
    schuler = math.sqrt(model.earth.gravity * model.earth.radius)       # √(g R), m/s per rad of swing
    out = []
    for s in model.sources:
        if s.kind not in ("deterministic", "random_constant", "gauss_markov"):
            continue                                                     # white, random walk: no steady value
        value = abs(float(s.value))
        if s.acts_on == "pendulum_torque":
            angle, what = value / mgh, "tilts the pendulum by b/g (M/(m h g))"
        elif s.acts_on in ("initial_tilt", "resolver"):
            angle, what = value, "is an angle"
        elif s.acts_on == "velocity_step":
            angle, what = value / schuler, "swings the platform by v/sqrt(g R)"
        else:
            continue
        if not angle <= bound:
            out.append(f"source {s.name!r} {what} = {angle:.3g} rad ({math.degrees(angle):.3g} deg), outside the "
                       f"small-angle range (|angle| <= {bound:g} rad) of the linear model: its predictions "
                       "cannot be trusted")
    return tuple(out)
