"""The error budget: each source's contribution to each output, and the total.

The sources are independent, so each is propagated as if alone through the error
model (:func:`errbudget.stochastic.sources.augment`, :func:`errbudget.stochastic.propagation.propagate`;
the noise-free ones together, as columns of one response matrix, :func:`response_rows`)
and the total is the root-sum-square of the contributions. A deterministic
source's contribution is the absolute value of its response; a random
constant's is the absolute value of its response to σ (a response vector,
never a covariance matrix); a random source's is the RMS of its output,
propagated in square-root form so that it cannot lose definiteness. The budget is the answer to the report's question,
read forwards: given the component accuracies, what is the navigation error?
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import ModelError, NumericalError
from ..stochastic.propagation import (check_stable_for_noise, check_times, propagate_responses,
                                      single_thread)
from ..plant.kinematics import position_radii
from ..plant.mechanisation import build_plant
from ..model.parameters import Model, Source
from ..model.output import MAX_GRID_POINTS, uniform_grid  # noqa: F401 - the output grid lives with the output times
from ..stochastic.sources import SourceSystem, augment, initial_condition_system, reachable_states, source_columns
from .voyage import (propagate_responses_voyage, propagate_system_voyage, source_voyage_system,
                                     voyage_system)
from ..plant.voyage import (DEFAULT_LATITUDE_STEP, legs_of, voyage_pieces,
                                    voyage_tilt_states as voyage_tilt)

#: Source kinds without process noise: a response vector each, propagated together (:func:`response_rows`).
NOISE_FREE_KINDS = ("deterministic", "random_constant")

#: The default output grid, s: 10 min, 30 min, 1 h, 2 h, 4 h.
DEFAULT_TIMES = (600.0, 1800.0, 3600.0, 7200.0, 14400.0)


def default_times(model: Model) -> list[float]:
    """The output times of a command given none (``--at``, ``--every/--until``): the model file's
    ``[output]`` times (:class:`errbudget.model.output.OutputTimes`), else :data:`DEFAULT_TIMES`, s."""
    own = model.extra.get("output")
    return own.seconds() if own is not None else list(DEFAULT_TIMES)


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
    mean_square : numpy.ndarray or None, shape (T, p, p)
        The output mean-square matrix E[y yᵀ] = mean meanᵀ + covariance, rad²,
        cross terms between outputs included (north/east for a horizontal
        statistic); its diagonal is ``rms**2``. None when not computed.
    """

    name: str
    acts_on: str
    kind: str
    axis: str | None
    rms: np.ndarray
    response: np.ndarray | None = None
    mean_square: np.ndarray | None = None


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
    radii : dict of str to float, optional
        Metres per radian of each position output (``north``: R_M, ``east``: R_N
        for a WGS84 Earth; ``radius`` for the sphere), from
        :func:`errbudget.plant.kinematics.position_radii`; None means ``radius``
        for every position output.
    """

    model: str
    mechanisation: str
    times: np.ndarray
    outputs: tuple[str, ...]
    radius: float
    contributions: tuple[Contribution, ...] = field(default=())
    radii: dict[str, float] | None = None

    @property
    def total_rms(self) -> np.ndarray:
        """Root-sum-square of the contributions, shape (T, p), rad."""
        if not self.contributions:
            return np.zeros((self.times.size, len(self.outputs)))
        return np.sqrt(sum(c.rms**2 for c in self.contributions))

    @property
    def total_mean_square(self) -> np.ndarray:
        """Sum over the sources of their output mean-square matrices, shape (T, p, p), rad².

        The sources are independent, so the matrices add (its diagonal is
        ``total_rms**2``); the off-diagonal terms are each source's own
        correlation between outputs, e.g. north and east moved by one gyro bias.

        Raises
        ------
        ValueError
            If a row has no ``mean_square`` (made outside :func:`run_budget`).
        """
        p = len(self.outputs)
        total = np.zeros((self.times.size, p, p))
        for c in self.contributions:
            if c.mean_square is None:
                raise ValueError(f"budget row {c.name!r} carries no output mean-square matrix")
            total += c.mean_square
        return total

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


def response_rows(plant, sources, times) -> list[Contribution]:
    """The rows of the noise-free sources (deterministic, random constant) of one plant, propagated together.

    Each such source is a constant input ``u_j = c`` on its channel, i.e. one
    response column of the plant augmented once with every channel used as a
    constant-input state,

    .. math::  \\dot z = \\begin{bmatrix} A & B \\\\ 0 & 0 \\end{bmatrix} z, \\qquad
               y = [C \\; D]\\, z, \\qquad z_0 = c\\, e_{u_j},

    so all of them advance with one product per step, ``Z_{k+1} = Φ Z_k``, by one
    shared discretisation. A deterministic source's row is ``|y|`` (its signed
    response kept), a random constant's the response to σ, ``|y|`` as well
    (its covariance is rank one). Only states reachable from the channels used
    are kept. The result equals :func:`source_contribution` of each source to
    rounding; if the joint propagation overflows (an unstable loop beside a
    stable one), the sources are propagated one by one, so that the error
    names the source.
    """
    sources = list(sources)
    if not sources:
        return []
    t = check_times(times)
    for src in sources:
        if src.kind not in NOISE_FREE_KINDS:
            raise ValueError(f"response_rows: source {src.name!r} of kind {src.kind!r} has process noise; expected "
                             f"one of {NOISE_FREE_KINDS}")
        if src.kind == "random_constant":
            check_stable_for_noise(augment(plant, src).f, what=f"source {src.name!r}",
                                   allowance=plant.growth_allowance)
    channels = sorted({plant.channel(src.channel) for src in sources})
    reached = np.zeros(plant.a.shape[0], dtype=bool)
    for j in channels:
        reached[reachable_states(plant.a, plant.b[:, j])] = True
    keep = np.flatnonzero(reached)
    n, m = keep.size, len(channels)
    f = np.zeros((n + m, n + m))
    f[:n, :n] = plant.a[np.ix_(keep, keep)]
    f[:n, n:] = plant.b[np.ix_(keep, channels)]           # u_j drives its channel, u_j' = 0
    h = np.hstack([plant.c[:, keep], plant.d[:, channels]])
    z0 = np.zeros((n + m, len(sources)))
    for k, src in enumerate(sources):
        z0[n + channels.index(plant.channel(src.channel)), k] = src.value    # c e_u (c = sigma: a response)
    try:
        y = propagate_responses(f, h, z0, t, what="noise-free sources")      # (T, p, sources)
    except NumericalError:
        return [source_contribution(plant, src, t) for src in sources]
    rows = []
    for k, src in enumerate(sources):
        response = y[:, :, k]
        rows.append(Contribution(name=src.name, acts_on=src.acts_on, kind=src.kind, axis=src.axis,
                                 rms=np.abs(response),
                                 response=response.copy() if src.kind == "deterministic" else None,
                                 mean_square=response[:, :, None] * response[:, None, :]))   # y yᵀ
    return rows


def _row(system: SourceSystem, name, acts_on, kind, axis, times) -> Contribution:
    what = f"source {name!r}"
    prop = system.propagate_from(system.x0, system.initial_factor(what=f"{what}: initial covariance"), times,
                                 what=what)
    # E[y yᵀ] = mean meanᵀ + covariance (the covariance with its cross terms, (H S)(H S)ᵀ from the factor,
    # symmetric as computed)
    mean_square = prop.mean[:, :, None] * prop.mean[:, None, :] + prop.cov
    return Contribution(name=name, acts_on=acts_on, kind=kind, axis=axis, rms=prop.rms,
                        response=prop.mean.copy() if system.deterministic else None, mean_square=mean_square)


@dataclass(frozen=True)
class InitialCondition:
    """A random initial state for :func:`run_budget`, optionally correlated with sources.

    Attributes
    ----------
    name : str
        Row name in the budget (e.g. ``"initial misalignment"``).
    states : tuple of str
        Plant states it applies to.
    cov : numpy.ndarray
        Joint covariance of those states and of the correlated sources' values.
    correlated : tuple of str
        Names of model sources whose values are correlated with the initial state;
        they leave their own rows and join this one (propagated jointly).
    scales : tuple of float
        Per correlated source: multiplier from ``cov``'s unit to the source's channel unit.
    """

    name: str
    states: tuple[str, ...]
    cov: np.ndarray
    correlated: tuple[str, ...] = ()
    scales: tuple[float, ...] = ()

    @classmethod
    def coerce(cls, value) -> "InitialCondition":
        """Accept an :class:`InitialCondition` or a ``(name, states, cov)`` tuple."""
        if isinstance(value, cls):
            return value
        name, states, cov = value
        return cls(name=name, states=tuple(states), cov=np.asarray(cov, dtype=float))

    def row_name(self) -> str:
        """The budget row: the name, plus the correlated sources it absorbed."""
        n = len(self.correlated)
        return self.name if not n else f"{self.name} (joint with {n} correlated bias{'es' if n > 1 else ''})"


def run_budget(model: Model, times=DEFAULT_TIMES, *, initial_condition=None, frozen: bool = False) -> BudgetResult:
    """Compute the error budget of ``model``.

    Parameters
    ----------
    model : Model
        A validated model (:func:`errbudget.model.modelfile.load`).
    times : array_like
        Output times, s, strictly increasing and >= 0.
    initial_condition : InitialCondition or tuple, optional
        An extra row for a random initial state (e.g. the alignment covariance),
        listed as its own source. Sources it names as correlated are propagated
        jointly with it in that row instead of in rows of their own, so that the
        total counts their correlation (an aligned system's tilt error cancels
        the pendulum torque bias it was aligned against).
    frozen : bool
        Take the plant of the start point for all time instead of following a ``[motion]``'s track
        (the frozen-coefficient model, docs/three-axis.md); refused with ``[[legs]]``.

    Returns
    -------
    BudgetResult

    Notes
    -----
    A three-axis model with ``[[legs]]``, or a ``[motion]`` whose latitude changes, is a
    voyage: :func:`voyage_budget` propagates it along the track.

    Examples
    --------
    >>> from errbudget.model.modelfile import load_default
    >>> result = run_budget(load_default(), [3600.0])
    >>> result.outputs
    ('nav_error',)
    """
    t = check_times(times)
    if frozen and model.extra.get("legs") and legs_of(model) is not None:
        raise ModelError("a frozen budget takes the plant of the start point for all time; expected a model "
                         "without [[legs]] (a [motion] is taken frozen at the start point)", field="legs")
    if not frozen and legs_of(model) is not None:
        return voyage_budget(model, t, initial_condition=initial_condition)
    plant = build_plant(model)
    ic = InitialCondition.coerce(initial_condition) if initial_condition is not None else None
    joined = set(ic.correlated) if ic else set()
    own = [s for s in model.sources if s.name not in joined]
    with single_thread(t.size):                           # set once for the whole budget, not per source
        free = iter(response_rows(plant, [s for s in own if s.kind in NOISE_FREE_KINDS], t))
        rows = [next(free) if s.kind in NOISE_FREE_KINDS else source_contribution(plant, s, t) for s in own]
        if ic is not None:
            system = initial_condition_system(plant, ic.states, ic.cov,
                                              sources=[model.source(n) for n in ic.correlated], scales=ic.scales)
            rows.append(_row(system, ic.row_name(), "initial_condition", "initial_condition", None, t))
    return BudgetResult(model=model.name, mechanisation=model.mechanisation, times=t,
                        outputs=plant.outputs, radius=model.earth.radius, contributions=tuple(rows),
                        radii=position_radii(model))


def voyage_budget(model: Model, times, *, initial_condition=None,
                  latitude_step: float = DEFAULT_LATITUDE_STEP, view=None) -> BudgetResult:
    """The budget of a three-axis model along its voyage (:mod:`errbudget.plant.voyage`).

    Each leg's coefficients are taken along the track, piecewise constant on segments of at
    most ``latitude_step`` rad of latitude, with the jump of each change of velocity between
    legs (:mod:`errbudget.engine.voyage`). Rows as :func:`run_budget`; the metres of the
    position outputs are those at the start latitude (:func:`position_radii`).

    Parameters
    ----------
    model : Model
        A three-axis model with ``[[legs]]`` or a north ``[motion]``.
    times : array_like
        Output times, s, up to the end of the voyage.
    initial_condition : InitialCondition or tuple, optional
        As :func:`run_budget`.
    latitude_step : float
        Largest latitude change of a segment, rad.
    view : callable, optional
        ``view(plant) -> LinearPlant``: each segment's plant with other outputs (the same states, inputs and
        jumps), e.g. its angle states (:func:`errbudget.engine.validity.angle_state_budget`). Default: the
        model's outputs.

    Returns
    -------
    BudgetResult
    """
    t = check_times(times)
    pieces = voyage_pieces(model, float(t[-1]), latitude_step=latitude_step)
    if view is not None:
        pieces = tuple(replace(p, plant=view(p.plant)) for p in pieces)
    plant = pieces[0].plant
    tilt_x0 = voyage_tilt(model, plant)
    ic = InitialCondition.coerce(initial_condition) if initial_condition is not None else None
    joined = set(ic.correlated) if ic else set()
    own = [s for s in model.sources if s.name not in joined]
    rows = []
    with single_thread(t.size):
        free = [s for s in own if s.kind in NOISE_FREE_KINDS]
        for src in free:
            if src.kind == "random_constant":
                for piece in pieces:
                    check_stable_for_noise(augment(piece.plant, src).f, what=f"source {src.name!r}",
                                           allowance=piece.plant.growth_allowance)
        y = propagate_responses_voyage(pieces, [plant.channel(s.channel) for s in free], [s.value for s in free],
                                       t, tilt_x0=tilt_x0) if free else None
        responses = {s.name: y[:, :, k] for k, s in enumerate(free)}
        for src in own:
            if src.name in responses:
                response = responses[src.name]
                rows.append(Contribution(name=src.name, acts_on=src.acts_on, kind=src.kind, axis=src.axis,
                                         rms=np.abs(response),
                                         response=response.copy() if src.kind == "deterministic" else None,
                                         mean_square=response[:, :, None] * response[:, None, :]))
                continue
            prop = propagate_system_voyage(pieces, lambda p, k, src=src: augment(p, src, keep=k),
                                           source_columns(plant, src), t, what=f"source {src.name!r}")
            rows.append(Contribution(name=src.name, acts_on=src.acts_on, kind=src.kind, axis=src.axis,
                                     rms=prop.rms, response=None,
                                     mean_square=prop.mean[:, :, None] * prop.mean[:, None, :] + prop.cov))
        if ic is not None:
            correlated = [model.source(n) for n in ic.correlated]
            prop = propagate_system_voyage(
                pieces, lambda p, k: initial_condition_system(p, ic.states, ic.cov, sources=correlated,
                                                              scales=ic.scales),
                [], t, what=f"source {ic.row_name()!r}")
            rows.append(Contribution(name=ic.row_name(), acts_on="initial_condition", kind="initial_condition",
                                     axis=None, rms=prop.rms,
                                     mean_square=prop.mean[:, :, None] * prop.mean[:, None, :] + prop.cov))
    return BudgetResult(model=model.name, mechanisation=model.mechanisation, times=t,
                        outputs=plant.outputs, radius=model.earth.radius, contributions=tuple(rows),
                        radii=position_radii(model))


def row_systems(model: Model, until: float, initial_condition=None) -> list:
    """``[(row name, system)]`` of every budget row of ``model``, in the budget's order (the sources but those
    the initial condition absorbs, then its joint row): each source's
    :func:`~errbudget.stochastic.sources.augment` of the plant, or on a voyage
    (:func:`~errbudget.plant.voyage.legs_of`) each row's :class:`~errbudget.engine.voyage.VoyageSystem` over
    the voyage budget's segments up to ``until`` s. What a window's refinement
    (:mod:`errbudget.engine.peaks`) and the Monte Carlo (:mod:`errbudget.engine.montecarlo`) propagate."""
    ic = InitialCondition.coerce(initial_condition) if initial_condition is not None else None
    joined = set(ic.correlated) if ic is not None else set()
    own = [s for s in model.sources if s.name not in joined]
    correlated = [model.source(n) for n in ic.correlated] if ic is not None else []
    if legs_of(model) is None:
        plant = build_plant(model)
        out = [(s.name, augment(plant, s)) for s in own]
        if ic is not None:
            out.append((ic.row_name(), initial_condition_system(plant, ic.states, ic.cov, sources=correlated,
                                                                scales=ic.scales)))
        return out
    pieces = voyage_pieces(model, until)
    tilt_x0 = voyage_tilt(model, pieces[0].plant)
    out = [(s.name, source_voyage_system(pieces, s, tilt_x0)) for s in own]
    if ic is not None:
        out.append((ic.row_name(), voyage_system(
            pieces, lambda p, k: initial_condition_system(p, ic.states, ic.cov, sources=correlated, scales=ic.scales),
            [])))
    return out
