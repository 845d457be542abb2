"""Initial alignment (report section 5.5): three methods side by side.

* :mod:`.classical` — the report's gyrocompass loop (pendulum levelling, S_z
  north-seeking coupling, damping filter F(D)): polynomial, poles, steady-state
  errors, SD against time.
* :mod:`.kalman` — Kalman fine alignment with filterpy (misalignments plus the
  bias states that limit them), Riccati history and simulated runs.
* :mod:`.coarse` — nonlinear coarse alignment with gtsam from the gravity and
  Earth-rate directions, for any azimuth; hands its covariance to the fine filter.

:func:`run_alignment` runs them for a model (:func:`errbudget.render.alignment.alignment_json` gives the
JSON shape of ``errbudget align --format json``);
:func:`initial_misalignment_covariance` is what ``budget --aligned`` starts from.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .. import units
from ..engine.budget import InitialCondition
from ..errors import ModelError
from ..model.parameters import Source
from ..plant.gsensitive import ACTS_ON as G_DRIFT
from ..plant.gsensitive import force_component, specific_force
from ..plant.mechanisation import SINGLE_AXIS, build_plant
from .classical import classical_loop
from .coarse import CoarseMeasurements, coarse_alignment, earth_rate_direction, measurement_sds
from .kalman import covariance_history, filter_model, kalman_alignment, simulate
from ..model.alignment import AlignmentConfig, alignment_sources, config_of, parse_alignment

__all__ = ["AlignmentConfig", "AlignmentResult", "parse_alignment", "run_alignment",
           "initial_misalignment_covariance", "initial_state_covariance", "budget_initial_condition", "METHODS"]

METHODS = ("kalman", "classical", "coarse", "all")
STATE_NAMES = ("tilt_x", "tilt_y", "azimuth")


@dataclass(frozen=True)
class AlignmentResult:
    """All alignment results of one model.

    Attributes
    ----------
    method : str
        What was asked for (``kalman | classical | coarse | all``).
    config : AlignmentConfig
    kalman : KalmanResult
        Always computed (its SD history is the JSON ``std_rad``).
    classical : ClassicalResult
        Always computed (its poles are the JSON ``gyrocompass``).
    coarse : CoarseResult or None
        The predicted coarse alignment at the nominal attitude (``coarse``/``all``).
    kalman_time_to_classical_limit_s : float
        First time the Kalman azimuth SD is within 10 % of the classical loop's
        bias-limited steady azimuth SD, s (nan if not within ``duration``).
    speedup : float
        ``classical.settling_time_s / kalman_time_to_classical_limit_s`` (nan if either is undefined).
    simulation : SimulatedRun or None
        One seeded simulated fine alignment on noisy pick-off data (estimates against truth).
    """

    method: str
    config: AlignmentConfig
    kalman: object
    classical: object
    coarse: object | None
    kalman_time_to_classical_limit_s: float
    speedup: float
    simulation: object | None = None


def run_alignment(model, *, method: str = "all", duration: float | None = None,
                  seed: int | None = 0) -> AlignmentResult:
    """Run the alignment methods of ``model`` (its ``[alignment]`` section, or the defaults).

    Parameters
    ----------
    model : errbudget.model.parameters.Model
    method : {"kalman", "classical", "coarse", "all"}
    duration : float, optional
        Overrides ``[alignment] duration``, s.
    seed : int or None
        Seed (through ``numpy.random.SeedSequence``) of the simulated run for
        ``kalman``/``all``; None skips the simulation.

    Raises
    ------
    ModelError
        For an unknown method or a bad duration.
    """

    if method not in METHODS:
        raise ModelError(f"expected method one of {', '.join(METHODS)}, found {method!r}", field="method")
    cfg = config_of(model)
    if duration is not None:
        if not (math.isfinite(duration) and duration >= cfg.measurement_interval):
            raise ModelError(f"expected a duration >= the measurement interval ({cfg.measurement_interval:g} s), "
                             f"found {duration!r} s", field="duration")
        cfg = replace(cfg, duration=float(duration))
    kal = kalman_alignment(model, cfg)
    cla = classical_loop(model, cfg, times=kal.times_s)
    coarse = None
    if method in ("coarse", "all"):
        g_sd, w_sd = measurement_sds(model, cfg)
        meas = CoarseMeasurements(np.array([0.0, 0.0, 1.0]),
                                  earth_rate_direction(model.earth.latitude) * model.earth.rotation_rate, g_sd, w_sd)
        coarse = coarse_alignment(meas, latitude=model.earth.latitude)
    sim = None
    if seed is not None and method in ("kalman", "all"):

        rng = np.random.default_rng(np.random.SeedSequence(seed))
        sim = simulate(filter_model(model, cfg), cfg.steps, rng)
    t_k = math.nan
    if cla.stable and math.isfinite(cla.steady_sd_rad[2]):
        ok = np.nonzero(kal.std_rad[:, 2] <= 1.1 * cla.steady_sd_rad[2])[0]
        if ok.size:
            t_k = float(kal.times_s[ok[0]])
    speed = cla.settling_time_s / t_k if (math.isfinite(t_k) and t_k > 0 and math.isfinite(cla.settling_time_s)) \
        else math.nan
    return AlignmentResult(method, cfg, kal, cla, coarse, t_k, speed, sim)


def missing_values(result: AlignmentResult) -> dict[str, str]:
    """Why a figure of ``result`` has no value: ``{"settling": …, "kalman_time": …, "speedup": …}``,
    each key only where that figure is nan, its value one clause saying why.

    The settling time is the last time the classical azimuth SD is above 1.1 times its bias-limited
    steady SD; with no bias source that limit is 0, which a white drift's or the initial azimuth's SD
    never comes within 10 % of. The Kalman time is its first time within 1.1 times that limit, and the
    speed-up the ratio of the two.
    """
    c = result.classical
    if not c.stable:
        settle = "none: the classical loop is unstable, it has no steady state"
    elif not math.isfinite(c.steady_sd_rad[2]) or c.steady_sd_rad[2] == 0:
        settle = "none: no bias source sets an azimuth limit (its bias-limited SD is 0)"
    elif not math.isfinite(c.settling_time_s):
        settle = (f"none: the azimuth SD is not within 10 % of its limit by "
                  f"{float(c.long_times_s[-1]) if len(c.long_times_s) else result.config.duration:g} s")
    else:
        settle = ""
    kal = ""
    if not math.isfinite(result.kalman_time_to_classical_limit_s):
        kal = settle or (f"none: the Kalman azimuth SD stays above 1.1 times the classical limit up to "
                         f"{result.config.duration:g} s")
    out = {"settling": settle, "kalman_time": kal}
    if not math.isfinite(result.speedup):
        out["speedup"] = settle or kal or "none: the Kalman filter reaches the limit at once (time 0)"
    return {k: v for k, v in out.items() if v}


def initial_misalignment_covariance(model) -> tuple[tuple[str, ...], np.ndarray]:
    """The final Kalman fine-alignment covariance of ``model``, with its correlations.

    Returns
    -------
    state_names : tuple of str
        ``("tilt_x", "tilt_y", "azimuth")``.
    p : numpy.ndarray, shape (3, 3)
        rad^2.
    """

    res = kalman_alignment(model, config_of(model))
    return STATE_NAMES, res.final_covariance.copy()


def initial_state_covariance(model) -> tuple[tuple[str, ...], tuple[str, ...], np.ndarray]:
    """The final fine-alignment covariance of the misalignments *and* the bias states.

    After a stationary alignment the misalignment errors are strongly
    correlated with the biases that limit them (tilt error = -b, azimuth error
    ~ eps_y / (Omega cos L)); a navigation budget that starts from the 3x3
    misalignment covariance alone treats them as independent and overstates
    the error. This gives the covariance of (residual misalignment, true
    biases) for a budget that can use it: the misalignment block and the cross
    terms are the filter's, the bias block is the biases' prior (the budget's
    sources are the biases themselves, not their estimation errors).

    Signs follow :mod:`errbudget.plant.threeaxis` (a positive drift turns the member
    positively, a positive pendulum torque gives c = -M/(m g h)): the bias rows
    and columns of the filter's covariance are negated.

    Returns
    -------
    state_names : tuple of str
        ``tilt_x, tilt_y, azimuth`` then one name per bias (the source name,
        with `` (x)`` etc. for a source applied to every axis).
    channels : tuple of str
        ``""`` for the misalignments, then ``drift_x`` … / ``tilt_bias_x`` … per bias.
    p : numpy.ndarray
        rad^2, rad^2/s, (rad/s)^2 as the states' units.
    """

    cfg = config_of(model)
    fm = filter_model(model, cfg)
    p = covariance_history(fm, cfg.steps)[-1].copy()
    # Cov(c - c_hat, bias) = P (the error is orthogonal to the estimate), but the budget's
    # sources are the true biases, not their residuals: their block is the prior.
    p[3:, 3:] = fm.p0[3:, 3:]
    sign = np.ones(len(fm.states))
    sign[3:] = -1.0

    channels = ("", "", "") + tuple(b.channel for b in alignment_sources(model).biases)
    return fm.states, channels, p * np.outer(sign, sign)


def _single_axis_initial_condition(model):
    """A single-axis model plus an ``initial misalignment`` row on its ``initial_tilt`` channel.

    The single axis is the north channel (tilt about east, ``tilt_y``): the
    fine-alignment SD of ``tilt_y`` becomes a ``random_constant`` initial tilt.
    It is an independent row — conservative, since it ignores the correlation
    of the residual tilt with a random pendulum-torque bias (the three-axis
    models propagate that jointly).
    """

    if "initial misalignment" in {s.name for s in model.sources}:
        raise ModelError("a source is already called 'initial misalignment'; rename it to use --aligned",
                         field="sources")
    _, p = initial_misalignment_covariance(model)
    sd = float(math.sqrt(p[1, 1]))
    row = Source(name="initial misalignment", acts_on="initial_tilt", kind="random_constant", value=sd,
                 unit="arcsec", unit_scale=units.factor("arcsec", "rad"))
    return replace(model, sources=model.sources + (row,))


def budget_initial_condition(model):
    """``(model, initial_condition)`` for ``run_budget(..., initial_condition=...)``.

    Single-axis models get an ``initial misalignment`` source on their
    ``initial_tilt`` channel instead (and ``initial_condition`` None).

    The covariance is :func:`initial_misalignment_covariance`, placed on the
    plant states ``c_x, c_y, c_z`` of a three-axis mechanisation (the same
    misalignment angles of report 5.41).

    Raises
    ------
    ModelError
        If the model's plant has no misalignment states (a single-axis model).
    """

    if model.mechanisation in SINGLE_AXIS:
        return _single_axis_initial_condition(model), None
    plant_states = build_plant(model).states
    targets = ("c_x", "c_y", "c_z")
    if not all(s in plant_states for s in targets):
        raise ModelError(f"--aligned needs misalignment states c_x, c_y, c_z in the {model.mechanisation!r} plant",
                         field="mechanisation")

    names, channels, p = initial_state_covariance(model)
    # The biases the alignment was limited by are correlated with its residual misalignment
    # (tilt error = tilt bias, azimuth error ~ east drift/(Omega cos L)): those that are model
    # sources of kind random_constant or gauss_markov are propagated jointly with it.

    mgh = model.pendulum.unbalance * model.earth.gravity
    by_name = {s.name: s for s in model.sources}
    keep, correlated, scales = [0, 1, 2], [], []
    force = specific_force(model)
    for i in range(3, len(names)):   # (a g-drift without force at rest is no alignment state: not here)
        src = by_name.get(names[i])
        if src is not None and src.kind in ("random_constant", "gauss_markov"):
            keep.append(i)
            correlated.append(names[i])
            # drift rows are already in the plant's drift convention; a tilt bias becomes the torque
            # M = m g h * bias (the sign that leaves an aligned pendulum at rest in its equilibrium tilt:
            # tests/test_aligned_budget.py checks that the joint row cancels where physics says it must);
            # a g-sensitive drift's row is its drift k f_j, and its channel takes k: divided by f_j
            if channels[i].startswith("tilt_bias"):
                scales.append(mgh)
            elif src.acts_on == G_DRIFT:
                scales.append(1.0 / force_component(force, src))
            else:
                scales.append(1.0)
    cov = p[np.ix_(keep, keep)]
    return model, InitialCondition(name="initial misalignment", states=targets, cov=cov,
                                   correlated=tuple(correlated), scales=tuple(scales))

