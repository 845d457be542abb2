"""Error sources as shaping filters that augment the error model.

Each source drives one input channel ``u`` of a :class:`~errbudget.plant.lti.LinearPlant`.
Its kind fixes how ``u`` is generated (all from t = 0, every error state zero at
t = 0 — the report's convention):

===============  ==============================  =========================================
kind             shaping                         magnitude ``value``
===============  ==============================  =========================================
deterministic    u = c, c constant               the value of c (signed)
random_constant  u = c, c ~ N(0, σ²)             σ
white            u = w, E[w(t)w(s)] = q δ(t-s)   √q, channel unit · √s (the report's Q)
random_walk      u̇ = w                           √q, channel unit / √s
gauss_markov     u̇ = -u/τ + w, q = 2σ²/τ         σ (stationary from t = 0), τ given
===============  ==============================  =========================================

:func:`augment` returns the augmented linear system ``ẋ = F x + G w``,
``y = H x`` with its initial mean and covariance. Only the plant states reachable
from the source's channel are kept, so a source never pays for the others.

Both equatorial gyros of a type-1 three-axis platform (``acts_on =
"float_torque_inertial"``, ``axis = "xy"``: the same kind and magnitude on each,
independent) are one source with a two-state shaping filter ``z`` in the polar
frame Π. The gyros are fixed in inertial space and Π turns at ``w = Omega + l'``,
so an inertially fixed drift obeys ``z' = -w J z`` in Π (``J = [[0, -1], [1, 0]]``,
as the plant's ``rot`` states); rotated isotropic white noise is the same white
noise, hence, exactly and for any τ,

=============  ===============================================  ==============
kind           shaping in Π                                     z(0)
=============  ===============================================  ==============
white          z = ξ, E[ξ ξᵀ] = q I δ                           —
random_walk    z' = -w J z + ξ                                  0
gauss_markov   z' = -(I/τ + w J) z + ξ, q = 2σ²/τ               N(0, σ² I)
=============  ===============================================  ==============

One gyro alone is not such a process: its drift seen in Π has the covariance
σ² R(t) e eᵀ R(t)ᵀ, which turns with the Earth, and no time-invariant model has it
(:func:`errbudget.plant.threeaxis.check_sources` says so).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ModelError
from ..model.parameters import SOURCE_KINDS, Source
from ..plant.channels import EQUATORIAL_PAIR_KINDS
from ..plant.lti import LinearPlant
from .propagation import propagate
from .psd import psd_factor


@dataclass(frozen=True)
class SourceSystem:
    """A plant augmented with one source's shaping filter.

    Attributes
    ----------
    f : numpy.ndarray, shape (n, n)
        State matrix, 1/s.
    w : numpy.ndarray, shape (n, n)
        White-noise intensity G q Gᵀ.
    h : numpy.ndarray, shape (p, n)
        Output matrix to the plant outputs (rad per state unit).
    x0 : numpy.ndarray, shape (n,)
        Initial mean (non-zero only for deterministic sources).
    p0 : numpy.ndarray, shape (n, n)
        Initial covariance.
    states : tuple of str
        State names (plant states kept, then the shaping state if any).
    deterministic : bool
        True when the source is a known signal (mean only, no covariance).
    p0_factor : numpy.ndarray, shape (n, r), optional
        A factor S0 of ``p0`` (P0 = S0 S0ᵀ), the initial response columns that
        :func:`errbudget.stochastic.propagation.propagate` carries: σ e_u for a random
        constant or a Gauss–Markov input, none for white noise or a random walk.
        None: factorise ``p0`` (:func:`errbudget.stochastic.propagation.psd_factor`).
    growth_allowance : float
        The plant's :attr:`~errbudget.plant.lti.LinearPlant.growth_allowance`, 1/s: every system
        built from a plant states it (no default), since propagating without it refuses the slow
        growth of a moving three-axis system's frozen coefficients.
    """

    f: np.ndarray
    w: np.ndarray
    h: np.ndarray
    x0: np.ndarray
    p0: np.ndarray
    states: tuple[str, ...]
    deterministic: bool
    growth_allowance: float
    p0_factor: np.ndarray | None = None

    def initial_factor(self, *, what: str = "initial covariance") -> np.ndarray:
        """S0 with S0 S0ᵀ = ``p0``, shape (n, r): ``p0_factor``, or a factor of ``p0``."""
        if self.p0_factor is not None:
            return self.p0_factor

        return psd_factor(self.p0, what=what)

    def propagate_from(self, x, factor, times, *, what: str):
        """Mean and covariance of this system from the state (``x``, covariance factor ``factor``) at
        t = 0 to ``times`` (s), with its :attr:`growth_allowance`
        (:func:`errbudget.stochastic.propagation.propagate`)."""

        return propagate(self.f, self.w, self.h, x, None, times, what=what, p0_factor=factor,
                         growth_allowance=self.growth_allowance)

    @property
    def noise_free(self) -> bool:
        """True when no white noise drives the system (a response, no process noise)."""
        return not np.any(self.w)


def reachable_states(a: np.ndarray, b_column: np.ndarray) -> np.ndarray:
    """Indices of states structurally reachable from one input column.

    A state is kept when the input drives it directly or through a chain of
    non-zero entries of ``a``; for the block-diagonal plants of
    :func:`errbudget.plant.lti.stack` this is exactly the channel's own block.
    """
    n = a.shape[0]
    reached = np.abs(b_column) > 0
    frontier = reached.copy()
    adjacency = np.abs(a) > 0
    while frontier.any():
        new = adjacency[:, frontier].any(axis=1) & ~reached
        reached |= new
        frontier = new
    return np.flatnonzero(reached) if n else np.zeros(0, dtype=int)


def check_source(plant: LinearPlant, source: Source) -> None:
    """Refuse what :func:`augment` cannot build, without building it (a model's check, each sweep point).

    Raises
    ------
    ModelError
        For an unknown channel or kind, a white source on a channel with
        direct feedthrough (its output variance would be infinite), or a
        constant on both equatorial gyros at once.
    """
    kind = source.kind
    if source.acts_on == "float_torque_inertial" and source.axis == "xy":
        equatorial_rate(plant)
        if kind not in EQUATORIAL_PAIR_KINDS:
            raise ModelError(f"source {source.name!r}: axis 'xy' (both equatorial gyros) takes kind "
                             f"{', '.join(repr(k) for k in EQUATORIAL_PAIR_KINDS)}, found {kind!r}; for constants give one "
                             "float_torque_inertial source per axis", field="sources.kind")
        columns = [plant.channel("float_torque_x"), plant.channel("float_torque_y")]
    else:
        columns = [plant.channel(source.channel)]
    if kind == "white" and np.any(plant.d[:, columns] != 0):
        raise ModelError(f"source {source.name!r}: white noise on {source.channel} reaches the output directly "
                         "and would have infinite variance; expected kind gauss_markov, random_walk or "
                         "random_constant", field="sources.kind")
    if kind not in SOURCE_KINDS:
        raise ModelError(f"source {source.name!r}: unknown kind {kind!r}", field="sources.kind")


def augment(plant: LinearPlant, source: Source) -> SourceSystem:
    """The plant driven by ``source`` (see the module table for each kind).

    Raises
    ------
    ModelError
        What :func:`check_source` refuses.
    """
    check_source(plant, source)
    if source.acts_on == "float_torque_inertial" and source.axis == "xy":
        return _equatorial_pair(plant, source)
    j = plant.channel(source.channel)
    keep = reachable_states(plant.a, plant.b[:, j])
    a = plant.a[np.ix_(keep, keep)]
    b = plant.b[keep, j]
    c = plant.c[:, keep]
    d = plant.d[:, j]
    names = tuple(plant.states[i] for i in keep)
    n = len(keep)
    kind, value = source.kind, source.value
    if kind == "white":
        w = np.outer(b, b) * value**2
        return SourceSystem(f=a, w=w, h=c, x0=np.zeros(n), p0=np.zeros((n, n)), states=names, deterministic=False,
                            growth_allowance=plant.growth_allowance, p0_factor=np.zeros((n, 0)))
    f = np.zeros((n + 1, n + 1))
    f[:n, :n] = a
    f[:n, n] = b
    h = np.hstack([c, d.reshape(-1, 1)])
    x0 = np.zeros(n + 1)
    p0 = np.zeros((n + 1, n + 1))
    w = np.zeros((n + 1, n + 1))
    s0 = np.zeros((n + 1, 0))
    unit = np.zeros((n + 1, 1))
    unit[n, 0] = 1.0
    if kind == "deterministic":
        x0[n] = value
    elif kind == "random_constant":
        p0[n, n] = value**2
        s0 = value * unit                    # a response: x(t) = Phi(t) sigma e_u, P = x x'
    elif kind == "random_walk":
        w[n, n] = value**2
    else:  # gauss_markov: stationary from t = 0
        f[n, n], w[n, n] = gauss_markov(value, source.correlation_time)
        p0[n, n] = value**2
        s0 = value * unit
    return SourceSystem(f=f, w=w, h=h, x0=x0, p0=p0, states=names + (f"{source.name}:u",),
                        deterministic=(kind == "deterministic"), growth_allowance=plant.growth_allowance,
                        p0_factor=s0)


def gauss_markov(sd: float, correlation_time: float) -> tuple[float, float]:
    """The first-order Gauss–Markov shaping filter of a stationary process of SD ``sd`` and correlation time τ.

    .. math:: \\dot u = -u/\\tau + w, \\qquad E[w(t) w(s)] = \\frac{2\\sigma^2}{\\tau}\\,\\delta(t - s)

    so that the stationary variance is σ² (the Lyapunov equation ``2 f σ² + w = 0``) and the
    autocorrelation σ² exp(-|Δt|/τ). Every Gauss–Markov state of the project (budget sources, the
    joint initial-condition system, the alignment filters) is shaped here.

    Parameters
    ----------
    sd : float
        Stationary SD σ, in the unit of the process.
    correlation_time : float
        τ, s (finite, > 0).

    Returns
    -------
    f : float
        The state's own coefficient -1/τ, 1/s.
    w_psd : float
        The driving white noise's PSD 2σ²/τ, (unit)²/s.

    Examples
    --------
    >>> gauss_markov(2.0, 100.0)
    (-0.01, 0.08)
    """
    return -1.0 / correlation_time, 2.0 * sd**2 / correlation_time


def equatorial_rate(plant: LinearPlant) -> float:
    """w = Omega + l', rad/s, of a type-1 three-axis plant, read from its ``rot`` states (``rot_1' = w rot_2 + …``)."""
    try:
        r1, r2 = plant.states.index("rot_1"), plant.states.index("rot_2")
    except ValueError:
        raise ModelError("float_torque_inertial exists for type1-3axis only", field="sources.acts_on") from None
    return float(plant.a[r1, r2])


def _equatorial_pair(plant: LinearPlant, source: Source) -> SourceSystem:
    """Both equatorial gyros of type 1 with the same independent drift: the shaping filter in Π (module table)."""
    kind, value = source.kind, source.value
    w_rate = equatorial_rate(plant)
    cols = [plant.channel("float_torque_x"), plant.channel("float_torque_y")]
    reached = np.zeros(plant.a.shape[0], dtype=bool)
    for j in cols:
        reached[reachable_states(plant.a, plant.b[:, j])] = True
    keep = np.flatnonzero(reached)
    a = plant.a[np.ix_(keep, keep)]
    b = plant.b[np.ix_(keep, cols)]
    c = plant.c[:, keep]
    d = plant.d[:, cols]
    names = tuple(plant.states[i] for i in keep)
    n = len(keep)
    if kind == "white":
        return SourceSystem(f=a, w=b @ b.T * value**2, h=c, x0=np.zeros(n), p0=np.zeros((n, n)), states=names,
                            deterministic=False, growth_allowance=plant.growth_allowance, p0_factor=np.zeros((n, 0)))
    rot = -w_rate * np.array([[0.0, -1.0], [1.0, 0.0]])        # z' = -w J z: fixed in inertial space
    f = np.zeros((n + 2, n + 2))
    f[:n, :n] = a
    f[:n, n:] = b
    f[n:, n:] = rot
    w = np.zeros((n + 2, n + 2))
    s0 = np.zeros((n + 2, 0))
    p0 = np.zeros((n + 2, n + 2))
    if kind == "random_walk":
        w[n:, n:] = value**2 * np.eye(2)
    else:  # gauss_markov, stationary from t = 0
        decay, w_psd = gauss_markov(value, source.correlation_time)
        f[n:, n:] += decay * np.eye(2)
        w[n:, n:] = w_psd * np.eye(2)
        p0[n:, n:] = value**2 * np.eye(2)
        s0 = np.zeros((n + 2, 2))
        s0[n:, :] = value * np.eye(2)
    h = np.hstack([c, d])
    return SourceSystem(f=f, w=w, h=h, x0=np.zeros(n + 2), p0=p0,
                        states=names + (f"{source.name}:u_x", f"{source.name}:u_y"), deterministic=False,
                        growth_allowance=plant.growth_allowance, p0_factor=s0)


def initial_condition_system(plant, states: tuple[str, ...], cov, *, sources=(), scales=()) -> SourceSystem:
    """The plant released from a random initial state, jointly with correlated constant sources.

    Parameters
    ----------
    plant : LinearPlant
    states : tuple of str
        Plant states the initial covariance applies to (e.g. ``c_x, c_y, c_z``).
    cov : array_like, shape (k + m, k + m)
        Covariance of the ``k`` states and then of the ``m`` correlated sources'
        values (each in its ``scales``-multiplied unit, see below).
    sources : sequence of Source
        ``random_constant`` or ``gauss_markov`` sources correlated with the initial
        state (the biases an alignment could not separate from the misalignment).
        Each gets its shaping state here, with the joint covariance as its prior.
    scales : sequence of float
        Multiplies the ``cov`` rows/columns of each source to give the source's
        channel unit (e.g. ``-m g h`` turns a tilt bias into a pendulum torque).
    """
    n = plant.a.shape[0]
    idx = [plant.states.index(s) for s in states]
    k, m = len(idx), len(sources)
    f = np.zeros((n + m, n + m))
    f[:n, :n] = plant.a
    w = np.zeros((n + m, n + m))
    h = np.zeros((plant.c.shape[0], n + m))
    h[:, :n] = plant.c
    for j, src in enumerate(sources):
        col = plant.channel(src.channel)
        f[:n, n + j] = plant.b[:, col]            # u_j drives its channel
        h[:, n + j] = plant.d[:, col]
        if src.kind == "gauss_markov":
            f[n + j, n + j], w[n + j, n + j] = gauss_markov(src.value, src.correlation_time)
        elif src.kind != "random_constant":
            raise ValueError(f"initial_condition_system: source {src.name!r} of kind {src.kind!r} cannot be "
                             "correlated with an initial state; expected random_constant or gauss_markov")
    cov = np.asarray(cov, dtype=float)
    if cov.shape != (k + m, k + m):
        raise ValueError(f"initial_condition_system: expected cov of shape {(k + m, k + m)} but found {cov.shape}")
    scale = np.concatenate([np.ones(k), np.asarray(scales, dtype=float) if m else np.zeros(0)])
    where = idx + list(range(n, n + m))
    p0 = np.zeros((n + m, n + m))
    p0[np.ix_(where, where)] = cov * np.outer(scale, scale)
    # the initial covariance as response columns: P0 = S0 S0' (NumericalError if it is indefinite beyond rounding)
    s0 = np.zeros((n + m, 0))
    if cov.size:
        factor = psd_factor(cov, what="initial condition covariance") * scale[:, None]
        s0 = np.zeros((n + m, factor.shape[1]))
        s0[where] = factor
    return SourceSystem(f=f, w=w, h=h, x0=np.zeros(n + m), p0=0.5 * (p0 + p0.T),
                        states=plant.states + tuple(f"{s.name}:u" for s in sources), deterministic=False,
                        p0_factor=s0, growth_allowance=plant.growth_allowance)
