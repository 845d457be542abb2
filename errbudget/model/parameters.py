"""The validated, SI-valued description of a system: what a model file says.

These frozen dataclasses are what :mod:`errbudget.model.modelfile` produces and what
every physics module takes. No units here: every field is an SI float (angles
in rad, times in s), with the unit stated in the field's comment.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

from .. import units
from ..errors import ModelError
from .earth import EARTH_MODELS, WGS84_OMEGA, wgs84_values


#: Outputs whose error times the Earth radius is a position error (ε·r, m); ``azimuth`` is not one (the
#: model's vocabulary, which the model file, the plant and the writers share).
POSITION_OUTPUTS = ("nav_error", "north", "east")

#: Statistical kinds a source may have.
SOURCE_KINDS = ("deterministic", "random_constant", "white", "random_walk", "gauss_markov")
#: Mechanisations.
MECHANISATIONS = ("type1", "type2", "type1-3axis", "type2-3axis")
#: The single-axis (report sections 3-4) and three-axis (section 5) mechanisations.
SINGLE_AXIS = ("type1", "type2")
THREE_AXIS = ("type1-3axis", "type2-3axis")
#: The joint north/east output of a three-axis model (a horizontal statistic: CEP50, CEP95, 2DRMS).
HORIZONTAL = "horizontal"


def outputs(mechanisation: str) -> tuple[str, ...]:
    """Output names of the mechanisation's error model."""
    return ("nav_error",) if mechanisation in SINGLE_AXIS else ("north", "east", "azimuth")


# -- output names: which a model has, the one place that decides (requirements, fixes, metrics, --horizontal)

def has_horizontal(names) -> bool:
    """Whether a model with the outputs ``names`` has the horizontal output (it needs north and east)."""
    return "north" in names and "east" in names


def known_output(names, name: str) -> bool:
    """Whether ``name`` is an output of a model with the outputs ``names`` (:data:`HORIZONTAL` included)."""
    return has_horizontal(names) if name == HORIZONTAL else name in names


def output_choices(names) -> tuple[str, ...]:
    """Every name :func:`known_output` accepts for a model with the outputs ``names``."""
    return (*names, HORIZONTAL) if has_horizontal(names) else tuple(names)


@dataclass(frozen=True)
class Earth:
    """Earth and gravity model (:mod:`errbudget.model.earth`).

    With ``model = "sphere"`` (the report's) ``gravity`` is the gravitation of
    a sphere of ``radius``, pointing to its centre; the centripetal
    acceleration of the rotation is a separate term. With ``model = "wgs84"``
    ``radius`` (a), ``gravity`` (the Somigliana normal gravity at
    ``latitude``, perpendicular to the ellipsoid) and ``ellipticity`` (f) are
    derived whenever the object is made (so ``replace(earth, latitude=...)``
    re-derives the gravity); values passed for them are overwritten.
    """

    radius: float = 6.4e6              # r, m (report 1.12); wgs84: a = 6378137 m
    gravity: float = 9.8               # g, m/s^2 (report 1.12); wgs84: gamma(L), m/s^2
    rotation_rate: float = WGS84_OMEGA  # omega_IE, rad/s (7.292115e-5, WGS84's)
    # L, rad (Stockholm, where the report was written): 59.35 deg through the one conversion helper
    latitude: float = field(default_factory=lambda: 59.35 * units.factor("deg", "rad"))
    ellipticity: float = 0.0           # e, dimensionless; 0 = spherical Earth (report 5.4 uses e ~ 1/298)
    model: str = "sphere"              # "sphere" | "wgs84"

    def __post_init__(self) -> None:
        if self.model not in EARTH_MODELS:
            raise ModelError(f"expected one of {', '.join(repr(m) for m in EARTH_MODELS)}, found {self.model!r}",
                             field="earth.model")
        if self.model == "wgs84":
            for key, value in wgs84_values(self.latitude).items():
                object.__setattr__(self, key, value)

    @property
    def schuler_rate(self) -> float:
        """omega_s = sqrt(g/r), rad/s."""
        return math.sqrt(self.gravity / self.radius)


@dataclass(frozen=True)
class Pendulum:
    """The physical pendulum."""

    unbalance: float = 0.2             # m h, kg*m (report 4.22: 0.2 kg m for 1 N m and 5 m/s^2)
    moment_of_inertia: float = 1e-2    # J_P about the pivot, kg*m^2 (report 5.2)


@dataclass(frozen=True)
class Tuning:
    """How the synthesised inertia A(p) departs from the Schuler condition A = m r h - J_P."""

    mistuning: float = 0.0             # delta, dimensionless: A = (m r h - J_P)(1 - delta)
    lag: float = 0.0                   # T, s: A = (m r h - J_P)/(1 + p T)


@dataclass(frozen=True)
class Gyro:
    """A single-degree-of-freedom floated gyro."""

    angular_momentum: float = 0.01     # H, kg*m^2/s (1e5 g cm^2/s)
    float_inertia: float = 1e-4        # aJ about the output axis, kg*m^2
    float_damping: float = 0.1         # c, N*m*s/rad (viscous fluid)
    float_spring: float | None = None  # k, N*m/rad; None = the tuned H^2/(m r h - J_P) (scheme i)
    coupling: str = "iii"              # type 2 scheme of report 3.33: "i" | "ii" | "iii"


@dataclass(frozen=True)
class Platform:
    """The type-1 single-axis inertially stabilised platform (space reference)."""

    bandwidth: float = 100.0           # beta, rad/s (report 4.31)
    damping: float = 0.7               # zeta, dimensionless (report 4.31)
    gimbal_inertia: float = 1e-2       # bJ, kg*m^2


@dataclass(frozen=True)
class Source:
    """One independent error source.

    Attributes
    ----------
    name : str
        Unique within a model.
    acts_on : str
        Input channel of the mechanisation (see :mod:`errbudget.plant.channels`).
    kind : str
        One of :data:`SOURCE_KINDS`.
    value : float
        SI magnitude in the channel's unit: sigma for ``random_constant`` and
        ``gauss_markov``, the root PSD for ``white`` (channel unit * sqrt(s)) and
        ``random_walk`` (channel unit / sqrt(s)), the value itself for
        ``deterministic``.
    correlation_time : float or None
        tau, s (``gauss_markov`` only).
    axis : str or None
        ``"x" | "y" | "z"`` for three-axis models and alignment.
    unit : str
        The display unit the model file used for ``value`` (e.g. ``"deg/h"``).
    unit_scale : float
        SI value of one ``unit``: ``value / unit_scale`` is the magnitude as written.
    force_axis : str or None
        ``"x" | "y" | "z"``: the specific-force component a three-axis g-sensitive
        drift (``acts_on = "gyro_g_drift"``) multiplies (None: ``"z"``; see
        :mod:`errbudget.plant.gsensitive`).
    """

    name: str
    acts_on: str
    kind: str
    value: float
    correlation_time: float | None = None
    axis: str | None = None
    unit: str = ""
    unit_scale: float = 1.0
    force_axis: str | None = None

    @property
    def channel(self) -> str:
        """The plant input channel: ``acts_on``, suffixed ``_x``/``_y``/``_z`` when an axis is given.

        A three-axis g-sensitive drift is suffixed with its gyro axis and its force
        axis: ``gyro_g_drift_x_z``.
        """
        if self.acts_on == "gyro_g_drift" and self.axis:
            return f"{self.acts_on}_{self.axis}_{self.force_axis or 'z'}"
        return f"{self.acts_on}_{self.axis}" if self.axis else self.acts_on

    def scaled(self, factor: float) -> "Source":
        """The same source with its magnitude multiplied by ``factor``."""
        return replace(self, value=self.value * factor)


@dataclass(frozen=True)
class Model:
    """A whole model file, validated, in SI units.

    ``extra`` holds sections owned by other modules (``alignment``,
    ``requirements``, ``course`` …) as already-parsed objects. ``sha256`` is the
    SHA-256 (hex) of the model file's bytes as read ("" for a model built in code).
    ``stated`` holds the ``"section.key"`` names the model file gives (the others are defaults);
    ``file_units`` maps those given with a unit to (the unit as written, the SI value of one of it).
    """

    name: str
    mechanisation: str
    earth: Earth = field(default_factory=Earth)
    pendulum: Pendulum = field(default_factory=Pendulum)
    tuning: Tuning = field(default_factory=Tuning)
    gyro: Gyro = field(default_factory=Gyro)
    platform: Platform = field(default_factory=Platform)
    sources: tuple[Source, ...] = ()
    description: str = ""
    path: str = "<model>"
    extra: dict[str, Any] = field(default_factory=dict)
    sha256: str = ""
    stated: frozenset[str] = frozenset()
    file_units: dict[str, tuple[str, float]] = field(default_factory=dict)

    @property
    def kmr(self) -> float:
        """K = m r h - J_P, the synthesised inertia of perfect tuning, kg*m^2 (eq. 1.25)."""
        return self.pendulum.unbalance * self.earth.radius - self.pendulum.moment_of_inertia

    def section(self, name: str, cls: type, default):
        """The parsed optional section ``name`` of :attr:`extra` (``default`` when absent).

        Raises
        ------
        ModelError
            If it is there but not a ``cls`` (``field=name``).
        """
        value = self.extra.get(name, default)
        if not isinstance(value, cls):
            article = "an" if cls.__name__[0] in "AEIOU" else "a"
            raise ModelError(f"expected {article} {cls.__name__} in model.extra[{name!r}], found "
                             f"{type(value).__name__}", field=name)
        return value

    def source(self, name: str) -> Source:
        """The source called ``name``."""
        for s in self.sources:
            if s.name == name:
                return s
        raise KeyError(name)

    def with_sources(self, sources) -> "Model":
        """A copy with another tuple of sources."""
        return replace(self, sources=tuple(sources))
