"""The filter's state: the plant's error states plus the shaping states of the sources it models.

For a set of sources acting on one :class:`~errbudget.plant.lti.LinearPlant`,

.. math::  \\dot x = F x + w, \\qquad E[w(t) w(s)^T] = W \\delta(t - s), \\qquad y = H x,

with ``x`` the plant states reachable from the sources' channels, then one
shaping state per random constant, Gauss–Markov, random-walk (or, in the truth
model, deterministic) source, and white sources as process noise only. Each
source's shaping filter is the one of :func:`errbudget.stochastic.sources.augment`
(the table of kinds is stated there once); this module only places the
per-source systems side by side on the shared plant states:
``W = Σ_j W_j``, ``P_0 = Σ_j S_j S_jᵀ``, the mean ``x̄_0`` of the deterministic ones.

A deterministic source is a known error signal of the truth; the onboard
filter does not know its value, so in a *design* model (``as_design=True``) it
is a random constant of σ = |value|.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..errors import InputError, excerpt
from ..model.schema import MAX_SPEED_FRACTION
from ..model.parameters import Source
from ..plant.kinematics import position_radii
from ..plant.lti import LinearPlant
from ..plant.mechanisation import THREE_AXIS
from ..stochastic.sources import augment


@dataclass(frozen=True)
class FilterSystem:
    """A plant with the shaping filters of several sources, each source's share kept apart.

    Attributes
    ----------
    f : numpy.ndarray, shape (n, n)
        State matrix, 1/s.
    h : numpy.ndarray, shape (p, n)
        Output matrix (rad per state unit), rows in ``outputs`` order.
    states : tuple of str
        State names: plant states, then ``"<source>:u"`` shaping states.
    outputs : tuple of str
        Output names.
    sources : tuple of Source
        The sources, in model order.
    w : tuple of numpy.ndarray, shape (n, n) each
        Per source, its white-noise intensity W_j.
    factor : tuple of numpy.ndarray, shape (n, r_j) each
        Per source, a factor S_j of its initial covariance (P_0 = Σ S_j S_jᵀ).
    mean : tuple of numpy.ndarray, shape (n,) each
        Per source, its initial mean (non-zero for a deterministic source of a truth model).
    noise : tuple of (numpy.ndarray, float)
        Per source, ``(W_unit, c)`` with W_j = c² W_unit (:class:`~errbudget.stochastic.sources.SourceSystem`):
        what the closed loop discretises, so that each row is homogeneous in its source's magnitude
        and the total's noise is the rows' noise columns together. Empty: ``(W_j, 1)``.
    """

    f: np.ndarray
    h: np.ndarray
    states: tuple[str, ...]
    outputs: tuple[str, ...]
    sources: tuple[Source, ...]
    w: tuple[np.ndarray, ...]
    factor: tuple[np.ndarray, ...]
    mean: tuple[np.ndarray, ...]
    noise: tuple = ()

    def unit_noise(self, j: int) -> tuple[np.ndarray, float]:
        """``(W_unit, c)`` of source ``j``: W_j = c² W_unit."""
        return self.noise[j] if self.noise else (self.w[j], 1.0)

    @property
    def n(self) -> int:
        """Number of states."""
        return self.f.shape[0]

    @property
    def w_total(self) -> np.ndarray:
        """W = Σ_j W_j."""
        return sum(self.w, np.zeros((self.n, self.n)))

    @property
    def p0(self) -> np.ndarray:
        """P_0 = Σ_j S_j S_jᵀ (the means are not in it)."""
        return sum((s @ s.T for s in self.factor), np.zeros((self.n, self.n)))

    def output_rows(self, outputs) -> np.ndarray:
        """The rows of ``h`` of ``outputs``, shape (len(outputs), n)."""
        return self.h[[self.outputs.index(o) for o in outputs]]


def design_source(source: Source) -> Source:
    """How the onboard filter models ``source``: a deterministic signal becomes a random constant of σ = |value|."""
    if source.kind == "deterministic":
        return replace(source, kind="random_constant", value=abs(source.value))
    return source


#: Name of the row of a random initial plant state (``initial_sd`` of :func:`build_system`).
INITIAL_STATE = "initial state"


def build_system(plant: LinearPlant, sources, *, as_design: bool = False, initial_sd=None, keep=None) -> FilterSystem:
    """The joint state of ``plant`` driven by ``sources`` (see the module docstring).

    Parameters
    ----------
    plant : LinearPlant
    sources : sequence of Source
        At least one.
    as_design : bool
        Model deterministic sources as random constants (:func:`design_source`).
    initial_sd : dict of str to float, optional
        SD of plant states at t = 0 (state unit, e.g. ``{"s_x": v / r}`` rad/s for an initial
        velocity error v), independent of each other; one more component, the last, named
        :data:`INITIAL_STATE` (kind ``"initial_condition"``). The states must be reachable
        from the sources' channels.
    keep : numpy.ndarray, optional
        Indices of the plant states to keep (increasing) instead of those the sources reach, so that the
        systems of several plants (the segments of a voyage) share one state layout.

    Raises
    ------
    InputError
        For no sources; :class:`~errbudget.errors.ModelError` from
        :func:`~errbudget.stochastic.sources.augment` for a source its channel cannot take.
    """
    sources = tuple(design_source(s) if as_design else s for s in sources)
    if not sources:
        raise InputError("expected at least one source for the filter's state", field="sources")
    parts = [augment(plant, s, keep=keep) for s in sources]
    plant_names = [name for name in plant.states if any(name in p.states for p in parts)]
    names = list(plant_names)
    where = []                                       # per source: the joint index of each of its states
    for src, part in zip(sources, parts):
        idx = []
        for name in part.states:
            if name in plant.states:
                idx.append(plant_names.index(name))
            else:                                    # its shaping state
                idx.append(len(names))
                names.append(name)
        where.append(np.array(idx, dtype=int))
    n = len(names)
    f = np.zeros((n, n))
    h = np.zeros((plant.c.shape[0], n))
    keep = [plant.states.index(name) for name in plant_names]
    f[:len(keep), :len(keep)] = plant.a[np.ix_(keep, keep)]
    h[:, :len(keep)] = plant.c[:, keep]
    ws, factors, means, noise = [], [], [], []
    for part, idx in zip(parts, where):
        f[np.ix_(idx, idx)] = part.f                 # the plant block again (identical) and the shaping column
        h[:, idx] = part.h
        w = np.zeros((n, n))
        w[np.ix_(idx, idx)] = part.w
        s = part.initial_factor()
        factor = np.zeros((n, s.shape[1]))
        factor[idx] = s
        mean = np.zeros(n)
        mean[idx] = part.x0
        ws.append(w)
        if part.w_unit is not None:
            w_unit = np.zeros((n, n))
            w_unit[np.ix_(idx, idx)] = part.w_unit
            noise.append((w_unit, part.noise_scale))
        else:
            noise.append((w, 1.0))
        factors.append(factor)
        means.append(mean)
    if initial_sd:
        factor = np.zeros((n, len(initial_sd)))
        for k, (state, sd) in enumerate(initial_sd.items()):
            if state not in plant_names:
                raise InputError(f"expected a plant state the sources reach ({', '.join(plant_names)}), found "
                                 f"{state!r}", field="initial_sd")
            if not (np.isfinite(sd) and sd >= 0):
                raise InputError(f"expected an SD >= 0, found {sd!r}", field=f"initial_sd.{state}")
            factor[plant_names.index(state), k] = sd
        sources += (Source(name=INITIAL_STATE, acts_on="initial_condition", kind="initial_condition", value=0.0),)
        ws.append(np.zeros((n, n)))
        noise.append((ws[-1], 1.0))
        factors.append(factor)
        means.append(np.zeros(n))
    return FilterSystem(f=f, h=h, states=tuple(names), outputs=plant.outputs, sources=sources, w=tuple(ws),
                        factor=tuple(factors), mean=tuple(means), noise=tuple(noise))


#: Plant states of the pendulum's angular-rate error about north and east (three-axis models), rad/s.
RATE_STATES = ("s_x", "s_y")


def initial_velocity_sd(model, speed_sd: float) -> dict[str, float]:
    """``initial_sd`` for an initial velocity error of SD ``speed_sd`` m/s on each horizontal axis.

    The three-axis models' states ``s_x, s_y`` are the pendulum's angular-rate errors, rad/s: a
    velocity error v is the rate error v / r (:mod:`errbudget.plant.threeaxis`).

    Raises
    ------
    InputError
        For a single-axis model (its realisation has no velocity state), a negative speed, or one beyond
        the linear model's speeds (:data:`errbudget.model.schema.MAX_SPEED_FRACTION` of sqrt(r g), as a
        ``[motion]`` speed).
    """
    if model.mechanisation not in THREE_AXIS:
        raise InputError(f"an initial velocity error needs a three-axis model, found {model.mechanisation!r}",
                         field="--initial-velocity-sd")
    vmax = MAX_SPEED_FRACTION * math.sqrt(model.earth.radius * model.earth.gravity)
    if not (np.isfinite(speed_sd) and 0 <= speed_sd <= vmax):
        raise InputError(f"expected a speed SD from 0 to {vmax:.4g} m/s ({MAX_SPEED_FRACTION:g} sqrt(r g): the "
                         f"error model is linear in small velocities), found {excerpt(speed_sd)} m/s",
                         field="--initial-velocity-sd")

    radii = position_radii(model)   # a rate about north is an east velocity over R_N, about east a north one over R_M
    return dict(zip(RATE_STATES, (float(speed_sd) / radii["east"], float(speed_sd) / radii["north"])))


def state_map(truth: FilterSystem, design: FilterSystem, *, same_plant: bool) -> np.ndarray:
    """T, shape (n_design, n_truth): the design state that estimates each truth state, by name.

    The closed loop is carried in the coordinates ``[x_t, x̂ - T x_t]``, exact for
    any T; with T matching equal states the second block is the estimation
    error itself, so nothing large cancels. Plant states are matched only when
    both systems have the same plant (``same_plant``), shaping states by source name.
    """
    t = np.zeros((design.n, truth.n))
    shaping = {name for name in design.states if name.endswith(":u")}
    for i, name in enumerate(design.states):
        if name in truth.states and (same_plant or name in shaping):
            t[i, truth.states.index(name)] = 1.0
    return t
