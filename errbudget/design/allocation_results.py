"""The results of an allocation: component-accuracy rows, parameter limits, the table.

Frozen dataclasses filled by :mod:`errbudget.design.allocate` and read by the
renderers; SI unless an attribute says display.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from ..model.keys import shown as _shown
from ..model.requirements import Requirement


@dataclass(frozen=True)
class Prediction:
    """What an allocation's prediction function returns for one model and requirement.

    The default is the free-inertial budget (:mod:`errbudget.design.allocate`); the filtered
    error (:class:`errbudget.design.filtered_allocation.FilterPrediction`) is the other.

    Attributes
    ----------
    total : float
        k times the total RMS (or the horizontal statistic) at the requirement time, rad.
    contributions : list of float
        Each source's contribution, in ``model.sources`` order, rad; proportional to the source's magnitude.
    matrices : list or None
        Horizontal requirements: each source's north/east covariance about its known offset, m² (else None).
    offsets : list or None
        Horizontal requirements: each deterministic source's known north/east error vector, m (None for a
        random source; the list None when no source has one).
    floor : float
        RMS of what no source magnitude changes (the noise of fixes), rad: the total is
        ``k * sqrt(sum c_i**2 + floor**2)``; 0 for the budget.
    basis : str
        One sentence naming the error the requirement is checked against (empty: the budget's total).
    time : float or None
        When ``total`` occurs, s: the requirement's time, or for a window where its largest value is.
    times : tuple of float
        For a window, when each source's own largest value (its contribution) occurs, s; else empty.
    floor_matrix : numpy.ndarray or None
        A horizontal CEP at one time over a floor: the floor's north/east covariance (zero-mean), m², shape
        (2, 2); with ``matrices`` and ``offsets`` the allocation solves the CEP over it exactly
        (:mod:`errbudget.design.floored`). None otherwise.

    For a window requirement ``over T0..T1`` every value is the largest over the window (the total's
    and each source's own, each at its own time); a rate's values are the value at t times T1 / t, so
    that they compare with the limit at T1 (``Requirement.limit_at_time``).
    """

    total: float
    contributions: list
    matrices: list | None = None
    floor: float = 0.0
    basis: str = ""
    time: float | None = None
    times: tuple = ()
    offsets: list | None = None
    floor_matrix: Any = None


@dataclass(frozen=True)
class SourceAllocation:
    """One source's row of the component-accuracy table (SI unless the attribute says display).

    Attributes
    ----------
    name, kind, acts_on : str
    unit : str
        Display unit (the model file's), ``unit_scale`` SI per display unit.
    value : float
        Current magnitude, SI.
    sensitivity : float
        Contribution per unit magnitude at the requirement time, rad per SI unit.
    contribution : float
        Current contribution, rad.
    alone_max : float
        Largest magnitude that alone meets the requirement, SI (``inf`` if the source cannot reach the output).
    weight : float
        Share weight of the joint allocation.
    allocated : float
        Magnitude in the joint allocation, SI (``inf`` if unlimited).
    peak_time : float or None
        A window requirement: when this source's own contribution is largest in the window, s (where its
        ``alone_max`` binds); None for ``@ TIME``.
    """

    name: str
    kind: str
    acts_on: str
    unit: str
    unit_scale: float
    value: float
    sensitivity: float
    contribution: float
    alone_max: float
    weight: float
    allocated: float
    peak_time: float | None = None

    def shown(self, si: float) -> float:
        """``si`` in the display unit (15 significant digits)."""
        return _shown(si, self.unit_scale)


@dataclass(frozen=True)
class ParamAllocation:
    """The largest value of a model parameter that meets the requirement.

    Attributes
    ----------
    name, unit : str
        Dotted key and display unit (``unit_scale`` SI per display unit).
    value, max : float
        Current and largest value, SI (``max`` is ``inf`` when unbounded).
    limited_by : str
        ``"requirement"`` (met with equality), ``"validity"`` (the model stops being valid, e.g. an unstable
        loop, before the requirement binds), ``"discontinuity"`` (the error jumps past the limit there, so
        ``max`` is the largest value found that meets it, without equality), ``"unbounded"`` (``max`` is
        ``inf``) or ``"infeasible"`` (no value down to 1e-12 of the start meets it: the other sources
        alone exceed the limit; ``max`` is ``nan``).
    predicted_at_max : float
        k times the total RMS at ``max``, rad.
    """

    name: str
    unit: str
    unit_scale: float
    value: float
    max: float
    limited_by: str
    predicted_at_max: float


@dataclass(frozen=True)
class Allocation:
    """A component-accuracy table.

    Attributes
    ----------
    model : str
    requirement : Requirement
    limit : float
        The limit as an angle, rad.
    predicted : float
        k times the current total RMS at the requirement time, rad.
    predicted_allocated : float
        The same with the joint allocation (equals ``limit`` to :data:`VERIFY_RTOL`).
    sources : tuple of SourceAllocation
    params : tuple of ParamAllocation
    radius : float
        Earth radius, m (for positions).
    checks : tuple of RequirementCheck
        With several requirements (:func:`allocate_all`): every requirement with
        its prediction now and with the allocation; ``requirement`` and the
        fields above are then those of the binding one (the smallest margin with
        the allocation). Empty for a single requirement.
    driven : dict
        Sources whose row is bilinear (a single-axis g-sensitive drift, ``k V``) -> the velocity steps it
        multiplies (:func:`errbudget.plant.gsensitive.row_drivers`): its ``alone_max`` holds with those
        steps as the model has them, its ``allocated`` with the allocated ones. Empty otherwise.
    time, allocated_time : float or None
        A window requirement: where in the window the total is largest with the model as it is, and with the
        joint allocation, s (None for ``@ TIME``).
    """

    model: str
    requirement: Requirement
    limit: float
    predicted: float
    predicted_allocated: float
    sources: tuple[SourceAllocation, ...]
    params: tuple[ParamAllocation, ...] = ()
    radius: float = 6.4e6
    checks: tuple["RequirementCheck", ...] = ()
    floor: float = 0.0
    basis: str = ""
    driven: dict = field(default_factory=dict)
    time: float | None = None
    allocated_time: float | None = None

    @property
    def met(self) -> bool:
        """Whether the model as it is meets the requirement (every requirement, with several)."""
        if self.checks:
            return all(c.predicted <= c.limit for c in self.checks)
        return self.predicted <= self.limit


@dataclass(frozen=True)
class RequirementCheck:
    """One of several requirements of a joint allocation (:func:`allocate_all`).

    Attributes
    ----------
    requirement : Requirement
    limit : float
        The limit as an angle, rad.
    predicted, predicted_allocated : float
        k times the total RMS now and with the joint allocation, rad
        (``predicted_allocated <= limit``; equality for the binding requirement).
    time, allocated_time : float or None
        A window requirement: where in the window those occur, s (None for ``@ TIME``).
    """

    requirement: Requirement
    limit: float
    predicted: float
    predicted_allocated: float
    time: float | None = None
    allocated_time: float | None = None
