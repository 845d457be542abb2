"""The results of ``optimize`` (:mod:`errbudget.design.optimize`): the linear form of the requirements,
the choice per part with its margin, the requirements' values, the design and the Pareto front.

Frozen dataclasses filled by the solver and read by :mod:`errbudget.render.design`; SI unless an
attribute says display.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..engine.horizontal import statistic
from ..model.requirements import Requirement

#: Relative slack by which the exact check of a solution may exceed a limit (rounding of the sums).
CHECK_RTOL = 1e-12


@dataclass(frozen=True)
class CepRow:
    """A CEP requirement at one time, exactly: the statistic of the north/east covariance, linear in the variances.

    Attributes
    ----------
    index : int
        Its row in :attr:`LinearBudget.coefficients` (the row's linear form is a necessary condition only).
    statistic : str
        ``"CEP50"`` or ``"CEP95"``.
    fixed : numpy.ndarray, shape (2, 2)
        The covariance of the sources outside the catalog, m².
    parts : numpy.ndarray, shape (P, 2, 2)
        Each part's covariance per SI magnitude squared, m².
    limit : float
        The limit at the row's time, m (a rate: its limit times that time).
    """

    index: int
    statistic: str
    fixed: np.ndarray
    parts: np.ndarray
    limit: float

    def ratio(self, m: np.ndarray) -> float:
        """``(CEP / limit)**2`` for the parts' magnitudes ``m`` (SI)."""
        cov = self.fixed + np.tensordot(m * m, self.parts, axes=1)
        return (float(statistic(self.statistic, cov)) / self.limit) ** 2


@dataclass(frozen=True)
class LinearBudget:
    """The requirements as linear functions of the parts' squared magnitudes, one row per requirement and time.

    A requirement at one time has one row; a window requirement (``over T0..T1``) one row per time of its
    search grid and per time added by the cutting planes of :func:`errbudget.design.optimize.solve` (the
    window's value is the largest of its rows, exact at those times only: the solver checks each design by
    the window's exact maximum).

    Attributes
    ----------
    requirements : tuple of Requirement
    coefficients : numpy.ndarray, shape (K, P)
        :math:`a_{kp}`, per SI magnitude squared, of row k (for a CEP a linear lower bound, see ``cep``).
    fixed : numpy.ndarray, shape (K,)
        :math:`f_k`, the share of the sources outside the catalog.
    cep : tuple of CepRow
        The CEP rows evaluated exactly by :meth:`ratios`; their linear rows are only a necessary condition
        (:func:`errbudget.design.optimize.linear_budget`).
    row_of : numpy.ndarray of int, shape (K,), optional
        The requirement of each row (default: row j is requirement j).
    times : numpy.ndarray, shape (K,), optional
        Each row's time, s.
    exact : numpy.ndarray of bool, shape (K,), optional
        Whether the linear row is the requirement's value at its time (False for a CEP's bound; default:
        every row without a :class:`CepRow`).
    """

    requirements: tuple[Requirement, ...]
    coefficients: np.ndarray
    fixed: np.ndarray
    cep: tuple[CepRow, ...] = ()
    row_of: np.ndarray | None = None
    times: np.ndarray | None = None
    exact: np.ndarray | None = None

    @property
    def rows(self) -> np.ndarray:
        """The requirement index of every row, shape (K,)."""
        return np.arange(len(self.requirements)) if self.row_of is None else self.row_of

    def is_linear(self, k: int) -> bool:
        """Whether row ``k`` is exactly its requirement's value at its time (not a CEP's bound)."""
        if self.exact is not None:
            return bool(self.exact[k])
        return all(c.index != k for c in self.cep)

    def row_ratios(self, magnitudes) -> np.ndarray:
        """``(value / limit)**2`` of every row for the parts' magnitudes (SI), shape (K,): a CEP row's exact
        value where it has a :class:`CepRow`."""
        m = np.asarray(magnitudes, dtype=float)
        out = self.fixed + self.coefficients @ (m * m)
        for c in self.cep:
            out[c.index] = c.ratio(m)
        return out

    def ratios(self, magnitudes) -> np.ndarray:
        """``(value / limit)**2`` of every requirement, the largest of its rows, shape (R,)."""
        out = np.full(len(self.requirements), -np.inf)
        np.maximum.at(out, self.rows, self.row_ratios(magnitudes))
        return out

    def values(self, magnitudes) -> np.ndarray:
        """The predicted value of every requirement, in its SI unit (as ``gate`` reports it; a window's
        the largest over its rows)."""
        limits = np.array([r.limit for r in self.requirements])
        return limits * np.sqrt(np.maximum(self.ratios(magnitudes), 0.0))

    def extended(self, more: "LinearBudget") -> "LinearBudget":
        """These rows followed by ``more``'s (rows of the same requirements, their row indices shifted)."""
        k = self.coefficients.shape[0]
        cep = self.cep + tuple(CepRow(c.index + k, c.statistic, c.fixed, c.parts, c.limit) for c in more.cep)
        return LinearBudget(self.requirements, np.vstack([self.coefficients, more.coefficients]),
                            np.concatenate([self.fixed, more.fixed]), cep,
                            np.concatenate([self.rows, more.rows]), np.concatenate([self.row_times, more.row_times]),
                            np.concatenate([self.row_exact, more.row_exact]))

    @property
    def row_times(self) -> np.ndarray:
        """Each row's time, s (a requirement's time where not given)."""
        if self.times is not None:
            return self.times
        return np.array([self.requirements[j].time for j in self.rows], dtype=float)

    @property
    def row_exact(self) -> np.ndarray:
        """:meth:`is_linear` of every row."""
        return np.array([self.is_linear(k) for k in range(self.coefficients.shape[0])], dtype=bool)


@dataclass(frozen=True)
class PartChoice:
    """The grade chosen for one part, with its margin.

    Attributes
    ----------
    part : str
    sources : tuple of str
    grade : str
        The chosen grade's name.
    index : int
        Its index in the part's grades.
    value : float
        Its magnitude, SI; ``text`` as written in the catalog.
    text : str
    cost : float
    extra : tuple of (str, float)
    margin : float
        Largest factor on ``value`` that meets every requirement, the others fixed (inf: no requirement sees it).
    max_value : float
        ``margin * value``, SI (for a magnitude 0, the largest magnitude itself).
    binding : str
        The requirement that limits it (empty when unlimited).
    unit, unit_scale : str, float
        The display unit of the part's first source in the model file, and its SI value.
    """

    part: str
    sources: tuple[str, ...]
    grade: str
    index: int
    value: float
    text: str
    cost: float
    extra: tuple[tuple[str, float], ...]
    margin: float
    max_value: float
    binding: str
    unit: str
    unit_scale: float


@dataclass(frozen=True)
class RequirementValue:
    """One requirement with the chosen design and with every part at its best grade.

    ``predicted``, ``best`` and ``limit`` are in the requirement's SI unit (:attr:`Requirement.si_unit`);
    ``time``: for a window requirement, when in it the chosen design's largest value occurs, s (else None).
    """

    requirement: Requirement
    predicted: float
    best: float
    limit: float
    time: float | None = None

    @property
    def passed(self) -> bool:
        return self.predicted <= self.limit * (1 + CHECK_RTOL)


@dataclass(frozen=True)
class Design:
    """The optimum (or, when ``feasible`` is False, the all-best-grades design that still fails).

    Attributes
    ----------
    model : str
    feasible : bool
    cost : float
        Total cost of the choice (nan when infeasible).
    totals : tuple of (str, float)
        Sums of the optional columns (mass, power).
    parts : tuple of PartChoice
        The choice (infeasible: the best grades, margins nan).
    checks : tuple of RequirementValue
    factor : float
        The factor every limit was scaled by (1 for the requirements as given).
    caps_note : str
        When infeasible only because of the caps on column totals: those caps, and the least total of each
        that meets the requirements.
    """

    model: str
    feasible: bool
    cost: float
    totals: tuple[tuple[str, float], ...]
    parts: tuple[PartChoice, ...]
    checks: tuple[RequirementValue, ...]
    factor: float = 1.0
    caps_note: str = ""

    @property
    def failing(self) -> tuple[RequirementValue, ...]:
        """The requirements that cannot be met (those the best grades fail)."""
        return tuple(c for c in self.checks if c.best > c.limit * (1 + CHECK_RTOL))


@dataclass(frozen=True)
class OptimizeResult:
    """``optimize``'s answer: the design, and the Pareto front when asked for."""

    design: Design
    pareto: tuple[Design, ...] = ()
    columns: tuple[str, ...] = ()
    catalog_path: str = ""
    minimize: str = "cost"
    caps: tuple[tuple[str, float], ...] = ()


@dataclass(frozen=True)
class Pick:
    """What one part takes: a grade (its index) or, on a cost curve, a magnitude (index -1)."""

    name: str
    index: int
    value: float
    text: str
    cost: float
    extra: tuple = ()


def grade_picks(catalog, indices) -> list[Pick]:
    """The grades of ``indices`` (one per part of ``catalog``) as picks."""
    return [Pick(g.name, i, g.value, g.text, g.cost, g.extra)
            for g, i in ((p.grades[i], i) for p, i in zip(catalog.parts, indices))]


def curve_pick(model, part, m: float) -> Pick:
    """Magnitude ``m`` (SI) on ``part``'s cost curve as a pick."""
    src = model.source(part.sources[0])
    return Pick("continuous", -1, m, f"{m / src.unit_scale:.6g} {src.unit}".strip(), part.curve.cost(m))
