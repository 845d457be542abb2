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
  output time where it does and the largest value over the output times.
* :func:`state_excursions` — the same for the plant's angle states (those the plant marks as angles,
  :attr:`errbudget.plant.lti.LinearPlant.angles`: a three-axis plant's tilts ``c_x``, ``c_y``, its heading
  ``c_z`` and type 1's gimbal angles), each row's RMS from the free-inertial propagation of the truth. A
  tilt can leave the range while every output is still small: an initial tilt φ0 is φ0 at once, the
  position error it causes grows as φ0 (1 − cos ω_s t). For the filtered error these are the truth's
  states (the onboard filter estimates, it does not reset the platform). The single-axis plants mark no
  angle state (their states realise transfer functions). A voyage (``[[legs]]``) is checked along its track:
  the voyage budget's propagation (segment by segment, the state handed on at each segment end through the
  ΔV × φ jump of a change of velocity) with each segment's angle states as the outputs.
* :func:`source_excursions` — a source whose own steady effect is outside the range before any propagation:
  a pendulum bias b tilts the pendulum by b/g (a torque M by M/(m h g)), an initial tilt or a resolver error
  is its own angle, and a velocity step v swings the platform by v/√(g R) (the Schuler amplitude).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .budget import (NOISE_FREE_KINDS, BudgetResult, Contribution, InitialCondition, response_rows,
                                     source_contribution, voyage_budget)
from ..plant.mechanisation import build_plant
from ..plant.voyage import legs_of
from ..stochastic.sources import initial_condition_system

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
        The output, or the angle state (``kind = "state"``).
    time : float
        The first output time at which |value| > :data:`SMALL_ANGLE`, s.
    value : float
        The largest RMS (or |response|) over the output times, rad.
    peak_time : float
        Where that largest value is, s.
    bound : float
        The range's bound, rad.
    kind : {"output", "state"}
        Whether ``output`` names an output or one of the plant's angle states.
    """

    source: str
    output: str
    time: float
    value: float
    peak_time: float
    bound: float = SMALL_ANGLE
    kind: str = "output"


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


def _angle_view(plant, distinct: bool, names=None):
    """``plant``'s angle states as its outputs (:meth:`~errbudget.plant.lti.LinearPlant.angle_plant`),
    ``distinct``: without those that are an output, ``names``: those named (one layout on every segment of a
    voyage); None when none is left."""
    probe = plant.angle_plant()
    if probe is None or (not distinct and names is None):
        return probe
    if names is None:
        rows = np.hstack([plant.c, plant.d])
        keep = [i for i, row in enumerate(np.hstack([probe.c, probe.d]))
                if not any(np.array_equal(row, out) for out in rows)]
    else:
        keep = [probe.outputs.index(name) for name in names]
    if not keep:
        return None
    return replace(probe, c=probe.c[keep], d=probe.d[keep], outputs=tuple(probe.outputs[i] for i in keep))


def angle_state_budget(model, times, *, initial_condition=None, distinct: bool = False) -> BudgetResult | None:
    """The free-inertial budget of the plant's angle states (:attr:`~errbudget.plant.lti.LinearPlant.angles`)
    as its outputs, at ``times`` (rad), rows as :func:`errbudget.engine.budget.run_budget`'s; None for a plant
    that marks none. ``distinct``: without the angle states that are an output (``c_z`` is the azimuth), for a
    check beside the outputs of the same budget. A voyage (:func:`~errbudget.plant.voyage.legs_of`): the voyage
    budget (:func:`errbudget.engine.budget.voyage_budget`, its segments and jumps) of every segment's plant
    with its angle states as the outputs."""
    t = np.asarray(times, dtype=float)
    if legs_of(model) is not None:
        first = _angle_view(build_plant(model), distinct)
        if first is None:
            return None
        return voyage_budget(model, t, initial_condition=initial_condition,
                             view=lambda plant: _angle_view(plant, distinct, first.outputs))
    probe = _angle_view(build_plant(model), distinct)
    if probe is None:
        return None
    ic = InitialCondition.coerce(initial_condition) if initial_condition is not None else None
    joined = set(ic.correlated) if ic else set()
    own = [s for s in model.sources if s.name not in joined]
    free = iter(response_rows(probe, [s for s in own if s.kind in NOISE_FREE_KINDS], t))
    rows = [next(free) if s.kind in NOISE_FREE_KINDS else source_contribution(probe, s, t) for s in own]
    if ic is not None:
        system = initial_condition_system(probe, ic.states, ic.cov, sources=[model.source(n) for n in ic.correlated],
                                          scales=ic.scales)
        prop = system.propagate_from(system.x0, system.initial_factor(), t, what=ic.row_name())
        rows.append(Contribution(name=ic.row_name(), acts_on="initial_condition", kind="initial_condition",
                                 axis=None, rms=prop.rms))
    return BudgetResult(model=model.name, mechanisation=model.mechanisation, times=t, outputs=probe.outputs,
                        radius=model.earth.radius, contributions=tuple(rows))


def state_excursions(model, times, *, initial_condition=None, distinct: bool = False,
                     bound: float = SMALL_ANGLE) -> tuple[Excursion, ...]:
    """Every (row, angle state) of ``model``'s free-inertial propagation at ``times`` outside ``|ε| <= bound``
    (:func:`angle_state_budget`, ``distinct`` as there; rows as :func:`excursions`, ``kind = "state"``); empty
    when the plant marks no angle state."""
    states = angle_state_budget(model, times, initial_condition=initial_condition, distinct=distinct)
    if states is None or not states.contributions:
        return ()
    return tuple(replace(e, kind="state") for e in excursions(states, bound=bound))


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
