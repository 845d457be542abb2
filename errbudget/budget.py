"""The error budget: each source's contribution to each output, and the total.

The sources are independent, so each is propagated alone through the error
model (:func:`errbudget.sources.augment`, :func:`errbudget.covariance.propagate`)
and the total is the root-sum-square of the contributions. A deterministic
source's contribution is the absolute value of its response; a random source's
is the RMS of its output. The budget is the answer to the report's question,
read forwards: given the component accuracies, what is the navigation error?
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .covariance import check_times, propagate
from .mechanisation import build_plant
from .parameters import Model, Source
from .sources import SourceSystem, augment

#: The default output grid, s: 10 min, 30 min, 1 h, 2 h, 4 h.
DEFAULT_TIMES = (600.0, 1800.0, 3600.0, 7200.0, 14400.0)


@dataclass(frozen=True)
class Contribution:
    """One row of the budget.

    Attributes
    ----------
    name, acts_on, kind : str
        As in the model file (``kind`` is ``"initial_condition"`` for an
        initial covariance row).
    axis : str or None
        Axis of a three-axis source.
    rms : numpy.ndarray, shape (T, p)
        Contribution to each output at each time, rad (>= 0).
    response : numpy.ndarray or None, shape (T, p)
        Signed response of a deterministic source, rad; None for random sources.
    """

    name: str
    acts_on: str
    kind: str
    axis: str | None
    rms: np.ndarray
    response: np.ndarray | None = None


@dataclass(frozen=True)
class BudgetResult:
    """The budget of one model on one time grid.

    Attributes
    ----------
    model, mechanisation : str
        Model name and mechanisation.
    times : numpy.ndarray, shape (T,)
        Output times, s.
    outputs : tuple of str
        Output names (``nav_error``; or ``north``, ``east``, ``azimuth``).
    radius : float
        Earth radius r, m: an angular error ε is a position error ε·r.
    contributions : tuple of Contribution
    """

    model: str
    mechanisation: str
    times: np.ndarray
    outputs: tuple[str, ...]
    radius: float
    contributions: tuple[Contribution, ...] = field(default=())

    @property
    def total_rms(self) -> np.ndarray:
        """Root-sum-square of the contributions, shape (T, p), rad."""
        if not self.contributions:
            return np.zeros((self.times.size, len(self.outputs)))
        return np.sqrt(sum(c.rms**2 for c in self.contributions))

    def contribution(self, name: str) -> Contribution:
        """The row called ``name``."""
        for c in self.contributions:
            if c.name == name:
                return c
        raise KeyError(name)

    def output_index(self, output: str) -> int:
        """Column index of ``output``."""
        return self.outputs.index(output)


def source_contribution(plant, source: Source, times) -> Contribution:
    """Propagate one source alone through ``plant``."""
    system = augment(plant, source)
    return _row(system, source.name, source.acts_on, source.kind, source.axis, times)


def _row(system: SourceSystem, name, acts_on, kind, axis, times) -> Contribution:
    prop = propagate(system.f, system.w, system.h, system.x0, system.p0, times, what=f"source {name!r}")
    return Contribution(name=name, acts_on=acts_on, kind=kind, axis=axis, rms=prop.rms,
                        response=prop.mean.copy() if system.deterministic else None)


def initial_condition_system(plant, states: tuple[str, ...], cov) -> SourceSystem:
    """The plant released from a random initial state with covariance ``cov`` on ``states``."""
    n = plant.a.shape[0]
    idx = [plant.states.index(s) for s in states]
    p0 = np.zeros((n, n))
    p0[np.ix_(idx, idx)] = np.asarray(cov, dtype=float)
    return SourceSystem(f=plant.a, w=np.zeros((n, n)), h=plant.c, x0=np.zeros(n), p0=p0,
                        states=plant.states, deterministic=False)


def run_budget(model: Model, times=DEFAULT_TIMES, *, initial_condition=None) -> BudgetResult:
    """Compute the error budget of ``model``.

    Parameters
    ----------
    model : Model
        A validated model (:func:`errbudget.modelfile.load`).
    times : array_like
        Output times, s, strictly increasing and >= 0.
    initial_condition : tuple, optional
        ``(name, states, cov)``: an extra row for a random initial state with
        covariance ``cov`` (rad²) on the plant states named ``states`` (e.g. the
        alignment covariance), listed as its own source.

    Returns
    -------
    BudgetResult

    Examples
    --------
    >>> from errbudget.modelfile import load_default
    >>> result = run_budget(load_default(), [3600.0])
    >>> result.outputs
    ('nav_error',)
    """
    t = check_times(times)
    plant = build_plant(model)
    rows = [source_contribution(plant, s, t) for s in model.sources]
    if initial_condition is not None:
        name, states, cov = initial_condition
        system = initial_condition_system(plant, tuple(states), cov)
        rows.append(_row(system, name, "initial_condition", "initial_condition", None, t))
    return BudgetResult(model=model.name, mechanisation=model.mechanisation, times=t,
                        outputs=plant.outputs, radius=model.earth.radius, contributions=tuple(rows))
