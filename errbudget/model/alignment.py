"""The ``[alignment]`` section of a model file and the alignment error sources.

Every key of ``[alignment]`` is optional; its unit, meaning and default (as a
model file would write it, e.g. ``duration = "15 min"``) are stated once, in
:data:`ALIGNMENT_KEYS`, which ``docs/alignment.md`` documents (a test keeps the
two in step). :class:`AlignmentConfig` takes its SI defaults from there.

Everything here is SI (rad, s). :func:`alignment_sources` turns the model's
``[[sources]]`` into per-axis gyro drifts (rad/s) and pendulum tilt biases
(rad, ``M / (m g h)``, report eqs. 1.18 and 4.25).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import units
from ..errors import InputError, ModelError, excerpt
from .keytable import Key, check_keys
from ..plant.gsensitive import ACTS_ON as G_DRIFT, force_component, specific_force, without_force
from ..plant.kinematics import polar_axes
from ..units import MAX_TIME

COUPLINGS = ("exact", "report")

#: Every key of the ``[alignment]`` section: unit, meaning and default (the one place they are stated).
ALIGNMENT_KEYS: dict[str, Key] = {
    "duration": Key(("s",), "length of the fine alignment", positive=True, default="15 min"),
    "measurement_interval": Key(("s",), "pendulum pick-off sampling interval", positive=True, default="1 s"),
    "initial_tilt_sd": Key(("rad",), "SD of c_x, c_y at the start", positive=True, default="1 deg"),
    "initial_azimuth_sd": Key(("rad",), "SD of c_z at the start", positive=True, default="5 deg"),
    "gyrocompass_coupling": Key(("",), "S_z of eq. 5.51 (dimensionless)", nonnegative=True, default=30.0),
    "damping_time_constant": Key(("s",), 'tau of F(D) = 1/(1 + tau D); "0 s" is F = 1', nonnegative=True,
                                 default="1500 s"),
    "pickoff_noise_sd": Key(("rad",), "white noise of one pick-off sample (extension)", positive=True,
                            default="1 arcsec"),
    "coarse_window": Key(("s",), "averaging window of the coarse alignment (extension)", positive=True,
                         default="2 min"),
    "couplings": Key((), "which linearisation of 5.41-5.54 the classical loop uses", choices=COUPLINGS,
                     default="exact"),
}
#: Default values of the ``[alignment]`` keys, as a model file would write them (from :data:`ALIGNMENT_KEYS`).


def _parse_key(name: str, raw, field: str):
    """One ``[alignment]`` value in SI (a string choice unchanged)."""
    key = ALIGNMENT_KEYS[name]
    if not key.units:
        if not isinstance(raw, str):
            raise ModelError(f"expected a string, found {excerpt(raw)}", field=field)
        return raw
    if isinstance(raw, bool):
        raise ModelError(f"expected a quantity, found {excerpt(raw)}", field=field)
    if key.units == ("",) and isinstance(raw, (int, float)):
        return units.read_number(raw, field=field)   # a 2**1024-sized integer is refused, not an OverflowError
    try:
        return units.parse(raw, key.units[0], field=field)[0]
    except InputError as exc:
        raise ModelError(exc.message, field=field) from None


def _default(name: str):
    """The SI default of ``name``, parsed from :data:`ALIGNMENT_KEYS`."""
    return _parse_key(name, ALIGNMENT_KEYS[name].default, f"alignment.{name}")


#: Largest initial SD or pick-off noise, rad (20 deg: the alignment equations are linear in small angles).
MAX_ANGLE_SD = 20.0 * units.factor("deg", "rad")
#: Largest S_z of eq. 5.51 (the report uses 30).
MAX_GYROCOMPASS_COUPLING = 1e4
#: Most pick-off samples in one alignment (duration / measurement_interval); 1e6 is 11.6 days at 1 s.
MAX_STEPS = 1e6


@dataclass(frozen=True)
class AlignmentConfig:
    """The validated ``[alignment]`` section, SI units.

    Attributes
    ----------
    duration : float
        Length of the alignment, s (> 0).
    measurement_interval : float
        Sampling interval of the pendulum pick-off, s (> 0, <= duration).
    initial_tilt_sd, initial_azimuth_sd : float
        SD of the initial misalignments c_x, c_y and c_z, rad (> 0).
    gyrocompass_coupling : float
        S_z, the sensitivity from the y-gyro output to the z-axis drive (eq. 5.51), dimensionless (>= 0).
    damping_time_constant : float
        tau of the damping filter F(D) = 1/(1 + tau D) in the levelling loops, s (>= 0; 0 is F = 1).
    pickoff_noise_sd : float
        SD of the white noise on one pendulum tilt sample, rad (> 0).
    coarse_window : float
        Averaging window of the gtsam coarse alignment, s (> 0).
    couplings : str
        ``"exact"`` (every first-order term of eqs. 5.41-5.54) or ``"report"``
        (the report's determinant: c_x = 0, Earth-rate products dropped).
    """

    # defaults: ALIGNMENT_KEYS, parsed once
    duration: float = _default("duration")
    measurement_interval: float = _default("measurement_interval")
    initial_tilt_sd: float = _default("initial_tilt_sd")
    initial_azimuth_sd: float = _default("initial_azimuth_sd")
    gyrocompass_coupling: float = _default("gyrocompass_coupling")
    damping_time_constant: float = _default("damping_time_constant")
    pickoff_noise_sd: float = _default("pickoff_noise_sd")
    coarse_window: float = _default("coarse_window")
    couplings: str = _default("couplings")

    def __post_init__(self):
        for name in ("duration", "measurement_interval", "initial_tilt_sd", "initial_azimuth_sd",
                     "pickoff_noise_sd", "coarse_window"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ModelError(f"expected a positive value, found {excerpt(value)}", field=f"alignment.{name}")
        for name in ("gyrocompass_coupling", "damping_time_constant"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ModelError(f"expected a value >= 0, found {excerpt(value)}", field=f"alignment.{name}")
        for name in ("duration", "measurement_interval", "damping_time_constant", "coarse_window"):
            value = getattr(self, name)
            if value > MAX_TIME:
                raise ModelError(f"expected at most {MAX_TIME:g} s (errbudget.units.MAX_TIME), found {excerpt(value)} s",
                                 field=f"alignment.{name}")
        for name in ("initial_tilt_sd", "initial_azimuth_sd", "pickoff_noise_sd"):
            value = getattr(self, name)
            if value > MAX_ANGLE_SD:
                deg = units.factor("rad", "deg")
                raise ModelError(f"expected at most {MAX_ANGLE_SD * deg:g} deg (the alignment equations are "
                                 f"linear in small angles), found {value * deg!r} deg",
                                 field=f"alignment.{name}")
        if self.gyrocompass_coupling > MAX_GYROCOMPASS_COUPLING:
            raise ModelError(f"expected at most {MAX_GYROCOMPASS_COUPLING:g}, found {self.gyrocompass_coupling!r}",
                             field="alignment.gyrocompass_coupling")
        if self.measurement_interval > self.duration:
            raise ModelError(f"expected measurement_interval <= duration ({self.duration:g} s), found "
                             f"{self.measurement_interval:g} s", field="alignment.measurement_interval")
        if self.duration / self.measurement_interval > MAX_STEPS:
            raise ModelError(f"expected at most {MAX_STEPS:g} pick-off samples (duration / measurement_interval), "
                             f"found {self.duration / self.measurement_interval:.3g}", field="alignment.duration")
        if self.couplings not in COUPLINGS:
            raise ModelError(f"expected one of {', '.join(map(repr, COUPLINGS))}, found {self.couplings!r}",
                             field="alignment.couplings")

    @property
    def steps(self) -> int:
        """Number of pick-off samples in ``duration``."""
        return max(1, int(round(self.duration / self.measurement_interval)))


def parse_alignment(table: dict, *, field_prefix: str = "alignment") -> AlignmentConfig:
    """Parse the ``[alignment]`` table of a model file.

    Parameters
    ----------
    table : dict
        The raw TOML table: quantity strings such as ``"15 min"``; bare numbers
        only for ``gyrocompass_coupling``.
    field_prefix : str
        Dotted prefix of the field names in error messages.

    Returns
    -------
    AlignmentConfig

    Raises
    ------
    ModelError
        For an unknown key, a wrong unit or an out-of-range value, naming the
        field, e.g. ``alignment.duration``.

    Examples
    --------
    >>> cfg = parse_alignment({"duration": "10 min", "damping_time_constant": "0 s"})
    >>> cfg.duration, cfg.damping_time_constant
    (600.0, 0.0)
    """
    if not isinstance(table, dict):
        raise ModelError(f"expected a table, found {excerpt(table)}", field=field_prefix)
    check_keys(table, ALIGNMENT_KEYS, field_prefix)
    values = {key: _parse_key(key, raw, f"{field_prefix}.{key}") for key, raw in table.items()}
    try:
        return AlignmentConfig(**values)
    except ModelError as exc:
        raise ModelError(exc.message, field=exc.field.replace("alignment", field_prefix, 1)) from None


def config_of(model) -> AlignmentConfig:
    """The model's ``[alignment]`` section, or the defaults when it has none."""
    if getattr(model, "extra", {}).get("alignment") is None:
        return AlignmentConfig()
    return model.section("alignment", AlignmentConfig, None)


@dataclass(frozen=True)
class BiasState:
    """One bias that the alignment has to live with.

    Attributes
    ----------
    name : str
        Source name (suffixed with the axis when a single-axis source is applied to every axis).
    channel : str
        ``"drift_x" | "drift_y" | "drift_z"`` (rad/s) or ``"tilt_bias_x" | "tilt_bias_y"`` (rad).
    sd : float
        SD of the constant (or the stationary SD of a Gauss-Markov bias), channel unit.
    correlation_time : float
        s; ``math.inf`` for a random constant.
    walk_root_psd : float
        Root PSD of a random walk on the bias, channel unit per sqrt(s) (0 if none).
    vector : tuple of float
        Geographic direction (x north, y east, z down) of the gyro's input axis
        for a drift; the unit vector of the axis for a tilt bias.
    """

    name: str
    channel: str
    sd: float
    correlation_time: float = math.inf
    walk_root_psd: float = 0.0
    vector: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def is_drift(self) -> bool:
        """True for a gyro drift (rad/s), False for a pendulum tilt bias (rad)."""
        return self.channel.startswith("drift")


@dataclass(frozen=True)
class AlignmentSources:
    """The model's error sources as the alignment sees them.

    Attributes
    ----------
    biases : tuple of BiasState
        Random constants, random walks and Gauss-Markov biases.
    drift_psd : numpy.ndarray, shape (3, 3)
        Intensity of the white gyro drift (angle random walk) in geographic
        axes, rad^2/s.
    tilt_root_psd : tuple of float
        White pendulum torque as a tilt, per axis x, y, rad*sqrt(s).
    ignored : tuple of str
        Names of sources that do not act during a stationary alignment.
    """

    biases: tuple[BiasState, ...]
    drift_psd: np.ndarray
    tilt_root_psd: tuple[float, float]
    ignored: tuple[str, ...] = ()


CHANNELS = ("drift_x", "drift_y", "drift_z", "tilt_bias_x", "tilt_bias_y")


def alignment_sources(model) -> AlignmentSources:
    """Gyro drifts and pendulum torques of ``model`` as alignment biases and noises.

    ``float_torque`` sources are drift rates (rad/s) of the gyro on ``axis``;
    ``pendulum_torque`` sources (N*m) become tilts ``M / (m g h)`` (report eq.
    1.18) on ``axis`` x or y. A source without an axis (a single-axis model file)
    is applied to every axis, independently. ``deterministic`` values are treated
    as biases of unknown sign with SD ``|value|``. Other channels
    (``velocity_step``, ``gimbal_torque``, ``resolver``) do not act on a
    stationary alignment and are listed in ``ignored``. For ``type1-3axis``
    models the gyro axes are those of the polar frame of
    :mod:`errbudget.plant.threeaxis` (x equatorial, y east, z polar), resolved here
    in geographic axes; otherwise x, y, z are north, east, down.
    ``float_torque_inertial`` (type-1 equatorial gyros fixed in inertial space)
    is taken in its start-of-window direction: the Earth turns 3.75 deg in 15 min.
    A three-axis ``gyro_g_drift`` (coefficient k on its gyro, force axis j) is the
    constant drift k f_j it gives at the model's specific force f
    (:func:`errbudget.plant.gsensitive.specific_force`: about g on the vertical), as
    in the budget (on an axis without force at rest it drifts nothing and is ignored); a
    single-axis one acts only through velocity steps and is ignored.

    Raises
    ------
    ModelError
        For a ``pendulum_torque`` on axis z.
    """
    mgh = model.pendulum.unbalance * model.earth.gravity
    axes_g = gyro_axes(model)
    biases: list[BiasState] = []
    drift_psd = np.zeros((3, 3))
    tilt_psd = [0.0, 0.0]
    ignored: list[str] = []
    force = None
    for s in model.sources:
        if s.acts_on == G_DRIFT and s.axis in ("x", "y", "z"):   # k f_j: a constant drift of its gyro
            if force is None:
                force = specific_force(model)
            if without_force(force, s):      # no force on its axis at rest: it drifts nothing, limits nothing
                ignored.append(s.name)
                continue
            axes, prefix, scale = (s.axis,), "drift", abs(force_component(force, s))
        elif s.acts_on in ("float_torque", "float_torque_inertial"):
            axes, prefix, scale = (s.axis,) if s.axis else ("x", "y", "z"), "drift", 1.0
            if s.axis == "xy":   # both equatorial gyros of type 1, each with its own independent drift
                axes = ("x", "y")
        elif s.acts_on == "pendulum_torque":
            if s.axis == "z":
                raise ModelError("expected axis 'x' or 'y' for a pendulum torque (the pendulum has no z "
                                 "pick-off), found 'z'", field=f"sources.{s.name}.axis")
            axes, prefix, scale = (s.axis,) if s.axis else ("x", "y"), "tilt_bias", 1.0 / mgh
        else:
            ignored.append(s.name)
            continue
        for ax in axes:
            name = s.name if s.axis in ("x", "y", "z") else f"{s.name} ({ax})"
            value = abs(s.value) * scale
            k = "xyz".index(ax)
            vec = tuple(float(v) for v in (axes_g[:, k] if prefix == "drift" else np.eye(3)[:, k]))
            if s.kind == "white":
                if prefix == "drift":
                    drift_psd += value**2 * np.outer(vec, vec)
                else:
                    tilt_psd[k] += value**2
            elif s.kind in ("random_constant", "deterministic"):
                biases.append(BiasState(name, f"{prefix}_{ax}", value, vector=vec))
            elif s.kind == "gauss_markov":
                biases.append(BiasState(name, f"{prefix}_{ax}", value, float(s.correlation_time), vector=vec))
            elif s.kind == "random_walk":
                biases.append(BiasState(name, f"{prefix}_{ax}", 0.0, math.inf, value, vector=vec))
            else:  # pragma: no cover - modelfile validates kinds
                raise ModelError(f"unsupported kind {s.kind!r}", field=f"sources.{s.name}.kind")
    return AlignmentSources(tuple(biases), drift_psd, tuple(math.sqrt(v) for v in tilt_psd), tuple(ignored))


def gyro_axes(model) -> np.ndarray:
    """Columns: the geographic directions of the gyro input axes x, y, z of ``model``.

    ``type1-3axis``: the polar frame (x_P = (-sin L, 0, -cos L), y_P = east,
    z_P = (cos L, 0, -sin L), the Earth's axis); otherwise the identity.
    """
    if model.mechanisation == "type1-3axis":
        return polar_axes(model.earth.latitude)     # the plant's polar frame
    return np.eye(3)
