"""The cheapest choice of one grade per part that meets every requirement (``errbudget optimize``).

The sources are independent and each one's variance is its magnitude squared
times its response to a unit magnitude, so the squared value of a requirement at
its time is linear in the squared magnitudes:

.. math::  \\frac{k_j^2\\,\\sigma_j^2}{L_j^2} = f_j + \\sum_p a_{jp}\\, m_p^2 \\le 1, \\qquad
           a_{jp} = \\frac{k_j^2}{L_j^2} \\sum_{i \\in p} \\frac{\\sigma_{ij}^2}{\\mathrm{ref}_i^2},

with :math:`f_j` the share of the sources outside the catalog (at their model
magnitude), :math:`\\sigma_{ij}` source i's RMS contribution at requirement j's
time from one budget run with source i at a reference magnitude :math:`\\mathrm{ref}_i`
(:func:`errbudget.engine.budget.run_budget`), :math:`L_j` the limit as an
angle and :math:`k_j` its sigma factor. A ``horizontal 2DRMS`` requirement is
:math:`2\\sqrt{\\operatorname{tr} C}` with the north/east covariance C linear in
the variances, so it is the same form with :math:`k^2\\sigma^2` replaced by
:math:`4 \\operatorname{tr} C_i`. A CEP is not linear in the variances; its row is the
necessary condition :math:`\\mathrm{CEP}_p^2 \\ge \\tfrac12 \\chi^2_{1}{}^{-1}(p)\\,\\operatorname{tr} C`
(the radius is at least the major axis's rank-one radius, and :math:`\\lambda_1 \\ge \\operatorname{tr} C/2`),
and the CEP itself is checked exactly on each solution (:class:`errbudget.design.optimization.CepRow`).

With binary :math:`x_{pg}` (part p takes grade g, :math:`\\sum_g x_{pg} = 1`) the
choice is the exact multiple-choice integer program

.. math::  \\min \\sum_{pg} c_{pg} x_{pg} \\quad\\text{s.t.}\\quad
           \\sum_{pg} a_{jp}\\, m_{pg}^2\\, x_{pg} \\le 1 - f_j \\;\\; \\forall j,

solved by :func:`scipy.optimize.milp` (HiGHS, relative gap 0). The solution is
checked against the exact requirements (HiGHS accepts a constraint violated within
its feasibility tolerance; a CEP row is only necessary). Should one fail, every
requirement grows with each magnitude (a CEP too: Anderson's inequality, the
probability of a centred circle falls as the covariance grows), so every combination
no better than it in any part fails as well and is cut off,
:math:`\\sum_p \\sum_{g:\\,|m_{pg}| < |m_{p,\\mathrm{chosen}}|} x_{pg} \\ge 1`, and the program solved
again. The relaxation and the tolerance only enlarge the feasible set, so the first
exactly feasible answer is optimal.

**Windows.** A requirement ``OUTPUT <= L over T0..T1`` holds when its largest value over the window does.
At each time t the squared ratio is linear in the squared magnitudes as above (a rate: the limit times
t), so the window is a family of rows, one per time of the search grid the gate uses
(:func:`window_grid`: :func:`errbudget.engine.peaks.peak_grid`, 5 s and the first instants); these are
necessary conditions only, for the largest value may fall between grid times. Each solution is therefore
checked by the window's exact maximum, the gate's own :func:`errbudget.design.prediction.window_peak`
(the grid refined around every local maximum) on the model with the chosen magnitudes; where it exceeds
the limit a row at the time of that maximum is added and the program solved again (a cutting plane: the
new row cuts off the solution it came from, the rows stay necessary, so the first solution that passes
is optimal; the refinement finds the true maximum, so the loop ends). A margin is found the same way: the
rows' root, then a row at the exact maximum of the grown design, until that maximum holds.

**Filtered error.** With ``filtered`` (``--filter``, the onboard filter's design fixed: the model as given
or ``--design``), the rows are the actual estimation error of the filter aided by the model's fixes
(:func:`errbudget.filtering.run.filtered_budget`, just before a fix at a fix time, as ``gate --filter``
judges it): with fixed gains each truth source's row is still its magnitude squared times its unit
response, and the fix noise's rows are fixed (:math:`f_j`). A window's rows are then also at every fix
time inside it (the top of the sawtooth), and its exact maximum is the gate's
:func:`errbudget.filtering.window.filter_window_peak`.

The *margin* of a part is the largest factor its chosen magnitude could grow by,
every other part fixed, before a requirement fails: :math:`\\min_j
\\sqrt{(1 - f_j - \\sum_{q\\ne p} a_{jq} m_q^2)/(a_{jp} m_p^2)}` (for a CEP the root of the exact
statistic, :func:`scipy.optimize.brentq`, below the bound its row gives).

The Pareto front scales every limit by a factor s (constraints :math:`\\le s^2`)
and solves again for each s.

**Continuous mode.** A part with a cost curve (:class:`errbudget.model.catalog.CostCurve`)
takes any magnitude from its ``min`` to its ``max`` at the cost :math:`a (m/u)^{-b}`. In
:math:`z = \\ln m` the problem is convex: :math:`\\ln \\sum_p a_p e^{-b_p (z_p - \\ln u_p)}` and each
:math:`\\ln \\sum_p a_{jp} e^{2 z_p} \\le \\ln(1 - f_j - \\ldots)` are log-sum-exps of affine
functions, so SLSQP (:func:`scipy.optimize.minimize`) from the best magnitudes finds the
minimum; it is solved once for every combination of the other parts' grades (at most
:data:`errbudget.design.curves.MAX_COMBINATIONS`) and the cheapest kept. A magnitude that ends on a limit is moved
inside it by :data:`errbudget.design.curves.CURVE_SLACK` of that limit's variance, so that the gate's own run passes.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from .cost import check_peak_grid
from .prediction import window_peak
from ..engine.budget import run_budget
from ..engine.horizontal import output_radius
from ..engine.peaks import DEFAULT_STEP, MetricValue, peak_grid, voyage_knots
from ..engine.predict import horizontal_rows
from ..errors import InputError, NumericalError, RequirementError
from ..filtering.run import filtered_budget
from ..filtering.window import filter_window_peak
from ..model.catalog import Catalog
from ..model.fixes import fixes_toml, model_fixes
# the result types, re-exported here where callers look for them
from .curves import CURVE_SLACK, MAX_COMBINATIONS, solve_curves  # noqa: F401
from .optimization import (CHECK_RTOL, CepRow, Design, LinearBudget,  # noqa: F401
                                           OptimizeResult, PartChoice, Pick, RequirementValue, curve_pick,
                                           grade_picks)
from ..model.parameters import Model
from ..model.requirements import Requirement
from ..plant.mechanisation import outputs
from ..provenance import resolved_model, resolved_toml

#: Re-solves with a cut before giving up (each cuts off a combination that fails exactly, and all no better).
MAX_CUTS = 2000
#: Rows added at a window's exact maxima (cutting planes) before giving up, per solve and per margin.
MAX_WINDOW_CUTS = 200
#: χ²₁⁻¹(p), the squared half-width of a unit normal's central interval of probability p (scipy.stats.chi2.ppf(p, 1)).
CHI2_1 = {"CEP50": 0.454936423119572, "CEP95": 3.841458820694124}
#: Default limit factors of the Pareto front: 0.5 to 2, 13 points, geometric.
DEFAULT_PARETO = tuple(float(f"{x:.4g}") for x in np.geomspace(0.5, 2.0, 13))


def check_linear(requirement: Requirement) -> None:
    """Refuse a requirement that is not linear in the source variances (a CEP) for cost curves.

    Raises
    ------
    RequirementError
    """
    if requirement.horizontal and requirement.statistic != "2DRMS":
        raise RequirementError(f"optimize: {requirement.text!r}: a {requirement.statistic} is not linear in the source "
                               "variances, which cost curves need; give it as 'horizontal 2DRMS' (2 sqrt(trace C), "
                               "linear) or as north and east requirements, or give the parts grades",
                               field="requirement")


def _cep_bound(statistic: str) -> float:
    """q with CEP_p >= sqrt(q tr C) for every 2x2 covariance C: the radius is at least the rank-one radius of
    the major axis, sqrt(χ²₁⁻¹(p) λ1), and λ1 >= tr C / 2, so q = χ²₁⁻¹(p) / 2."""
    return CHI2_1[statistic] / 2.0


def _reference(model: Model, catalog: Catalog) -> dict[str, float]:
    """A nonzero magnitude per catalog source to take its unit response at (SI)."""
    ref = {}
    for part in catalog.parts:
        nonzero = [abs(g.value) for g in part.grades if g.value != 0] + ([part.curve.unit] if part.curve else [])
        for name in part.sources:
            s = model.source(name)
            ref[name] = abs(s.value) if s.value != 0 else (nonzero[0] if nonzero else s.unit_scale)
    return ref


def _probe(model: Model, catalog: Catalog, ref: dict[str, float]) -> Model:
    """``model`` with every catalog source at its reference magnitude."""
    return model.with_sources(replace(s, value=ref[s.name]) if s.name in ref else s for s in model.sources)


def check_requirements(model: Model, catalog: Catalog, reqs, *, filtered=None) -> None:
    """Refuse what the program cannot take: an output the model lacks, a CEP with cost curves, or a window's
    search grid too large to hold.

    Raises
    ------
    RequirementError, InputError
    """
    if not reqs:
        raise InputError("expected at least one requirement", field="requirements")
    names = outputs(model.mechanisation)
    for r in reqs:
        r.check_outputs(names)
        if r.window:   # before any work: a window's search grid is held in memory
            check_peak_grid(model, r.start, r.time, text=r.text, field="requirements")
        if catalog.continuous:
            check_linear(r)


def window_grid(model: Model, requirement: Requirement, *, filtered=None) -> np.ndarray:
    """The times of a window requirement's rows: the grid its exact maximum is searched on (the gate's,
    :func:`errbudget.engine.peaks.peak_grid`, a voyage's leg ends among its points); on the
    filtered error also every fix time inside the window (the top of the sawtooth, its value before the
    update: :func:`errbudget.filtering.window.filter_window_peaks`)."""
    r = requirement
    if filtered is None:
        return peak_grid(r.start, r.time, DEFAULT_STEP, knots=voyage_knots(model))
    fix_times = [t for f in model_fixes(model) for t in f.times(r.time) if r.start <= t <= r.time]
    return np.union1d(peak_grid(r.start, r.time, DEFAULT_STEP), fix_times)


def linear_budget(model: Model, catalog: Catalog, requirements, *, filtered=None) -> LinearBudget:
    """The requirements as linear functions of the parts' squared magnitudes: a requirement at one time one
    row, a window one row per time of its search grid (:func:`window_grid`).

    ``filtered`` (a :class:`~errbudget.design.filtered_allocation.FilterPrediction`): the rows are the
    actual error of the onboard filter, its design fixed (the model's ``[[fixes]]``), instead of the
    free-inertial budget.

    Raises
    ------
    RequirementError
        For a requirement on an output the model lacks, a CEP with cost curves, or a window on the filtered
        error.
    """
    reqs = tuple(requirements)
    check_requirements(model, catalog, reqs, filtered=filtered)
    items = [(j, window_grid(model, r, filtered=filtered) if r.window else np.array([r.time]), not r.window)
             for j, r in enumerate(reqs)]
    return rows_at(model, catalog, reqs, items, filtered=filtered)


def _errors(model: Model, probe: Model, times, filtered):
    """The per-source errors of ``probe`` at ``times``: its budget, or its filter's (design fixed)."""
    if filtered is None:
        return run_budget(probe, times)
    return filtered_budget(probe, times, fixes=model_fixes(model), design=filtered.design, omit=filtered.omit)


def rows_at(model: Model, catalog: Catalog, reqs, items, *, filtered=None) -> LinearBudget:
    """The rows of requirements at times, from one run: ``items`` is ``[(j, times, with_cep)]`` (requirement
    index, its row times, s, and whether a CEP row also gets its exact :class:`CepRow`)."""
    ref = _reference(model, catalog)
    probe = _probe(model, catalog, ref)
    times = np.unique(np.concatenate([np.asarray(t, dtype=float) for _, t, _ in items]))
    budget = _errors(model, probe, times, filtered)
    rows = [c.name for c in budget.contributions]
    part_of = {s: p for p, part in enumerate(catalog.parts) for s in part.sources}
    column = np.array([part_of.get(n, -1) for n in rows])                 # each budget row's part (-1: none)
    ref2 = np.array([ref[n] ** 2 if n in part_of else 1.0 for n in rows])     # the reference magnitudes squared
    horizontal = any(reqs[j].horizontal for j, _, _ in items)
    # the horizontal error is N(m, C): the deterministic rows' responses add into the offset m, the others'
    # covariances into C
    offsets, covs = horizontal_rows(budget, probe) if horizontal else (None, None)   # (S, T, 2) m, (S, T, 2, 2) m²
    traces = np.trace(covs, axis1=2, axis2=3) if horizontal else None     # (S, T), m²
    P = len(catalog.parts)
    a_all, f_all, of_all, t_all, exact_all, cep = [], [], [], [], [], []
    k0 = 0
    for j, tj, with_cep in items:
        r = reqs[j]
        idx = np.searchsorted(times, np.asarray(tj, dtype=float))
        tt = times[idx]
        n = tt.size
        f = np.zeros(n)
        exact = True
        if r.horizontal:
            lim = r.limit * tt if r.rate else np.full(n, r.limit)          # m, at each row's time
            offset = _offset(r, rows, offsets[:, idx], traces[:, idx], part_of)      # (n, 2), m
            if r.statistic != "2DRMS":     # exact in CepRow; here (CEP/L)^2 >= q tr C / L^2
                var = _cep_bound(r.statistic) * traces[:, idx] / lim ** 2
                exact = False
                if with_cep:
                    for q in range(n):
                        fixed_cov, part_cov = np.zeros((2, 2)), np.zeros((P, 2, 2))
                        for i in range(len(rows)):
                            if column[i] >= 0:
                                part_cov[column[i]] += covs[i, idx[q]] / ref2[i]
                            else:
                                fixed_cov += covs[i, idx[q]]
                        cep.append(CepRow(k0 + q, r.statistic, fixed_cov, part_cov, float(lim[q])))
            else:                          # (2DRMS / L)^2 = 4 (tr C + |m|^2) / L^2, L in m; m outside the catalog
                var = 4.0 * traces[:, idx] / lim ** 2
                f += 4.0 * np.einsum("ti,ti->t", offset, offset) / lim ** 2
        else:                              # (k sigma / L)^2, L as an angle
            o = budget.output_index(r.output)
            radius = output_radius(model, r.output) if r.limit_is_length else 1.0
            lim = (r.limit * tt if r.rate else np.full(n, r.limit)) / radius
            var = np.array([(r.sigma * c.rms[idx, o] / lim) ** 2 for c in budget.contributions])   # (S, n)
        a = np.zeros((n, P))
        inside = column >= 0
        np.add.at(a.T, column[inside], var[inside] / ref2[inside, None])     # in row order, as f below
        for i in np.flatnonzero(~inside):
            f += var[i]
        a_all.append(a)
        f_all.append(f)
        of_all.append(np.full(n, j))
        t_all.append(tt)
        exact_all.append(np.full(n, exact))
        k0 += n
    return LinearBudget(requirements=tuple(reqs), coefficients=np.vstack(a_all), fixed=np.concatenate(f_all),
                        cep=tuple(cep), row_of=np.concatenate(of_all), times=np.concatenate(t_all),
                        exact=np.concatenate(exact_all))


def _offset(r: Requirement, rows, offsets: np.ndarray, traces: np.ndarray, part_of: dict) -> np.ndarray:
    """The known horizontal offset of requirement ``r`` at each of its times (n, 2), m, which no catalog part
    may move (``offsets`` (S, n, 2) and ``traces`` (S, n) of the budget's rows).

    Raises
    ------
    RequirementError
        For a catalog source with a horizontal offset (a deterministic source: its response adds as a
        vector, so the statistic is not linear in its magnitude squared), or a CEP with an offset (its
        growth with the variances is not guaranteed then).
    """
    offset = offsets.sum(axis=0)                                                   # (n, 2)
    size = np.sqrt(traces.sum(axis=0) + (offset ** 2).sum(axis=1))                 # (n,)
    moving = [n for i, n in enumerate(rows)
              if n in part_of and np.any(np.hypot(offsets[i, :, 0], offsets[i, :, 1]) > 1e-12 * size)]
    if moving:
        raise RequirementError(f"optimize: {r.text!r}: the deterministic source{'s' if len(moving) > 1 else ''} "
                               f"{', '.join(map(repr, moving))} add{'' if len(moving) > 1 else 's'} a known offset "
                               "to the horizontal error, not a variance; leave it out of the catalog or give the "
                               "requirement per output (north, east)", field="requirement")
    if r.statistic != "2DRMS" and np.any(np.hypot(offset[:, 0], offset[:, 1]) > 1e-12 * size):
        raise RequirementError(f"optimize: {r.text!r}: a {r.statistic} with a known offset (the model's "
                               "deterministic sources) need not grow with every variance; give it as 2DRMS or per "
                               "output", field="requirement")
    return offset


def _column(catalog: Catalog, name: str) -> np.ndarray:
    """Every grade's value of column ``name`` (``cost``, ``mass``, ``power``), in the program's variable order."""
    return np.array([g.cost if name == "cost" else dict(g.extra)[name] for p in catalog.parts for g in p.grades])


def _solve(lin: LinearBudget, catalog: Catalog, scale: float, *, minimize: str = "cost",
           caps=None, banned=()) -> list[int] | None:
    """The grade indices of least total ``minimize`` meeting ``ratios <= scale**2`` and each column's total
    at most its cap (``caps``: column -> cap), none of them ``banned`` or no better than a banned choice in
    every part (choices known to fail a requirement exactly), or None if none does."""
    from scipy.optimize import Bounds, LinearConstraint, milp

    parts = catalog.parts
    sizes = [len(p.grades) for p in parts]
    offset = np.concatenate([[0], np.cumsum(sizes)])
    n = int(offset[-1])
    cost = _column(catalog, minimize)
    eq = np.zeros((len(parts), n))
    for p in range(len(parts)):
        eq[p, offset[p]:offset[p + 1]] = 1.0
    squares = np.array([g.value ** 2 for p in parts for g in p.grades])
    column_part = np.repeat(np.arange(len(parts)), sizes)
    ub = lin.coefficients[:, column_part] * squares        # a_jp m_pg^2
    rhs = scale ** 2 - lin.fixed
    if np.any(rhs < 0):
        return None
    # rows scaled to a right-hand side of 1 where possible, so that HiGHS's absolute tolerance is relative
    norm = np.where(rhs > 0, rhs, 1.0)
    constraints = [LinearConstraint(eq, 1.0, 1.0), LinearConstraint(ub / norm[:, None], -np.inf, rhs / norm)]
    for name, cap in (caps or {}).items():               # sum_pg column_pg x_pg <= cap
        constraints.append(LinearConstraint(_column(catalog, name)[None, :], -np.inf, cap))
    mags = np.abs(np.array([g.value for p in parts for g in p.grades]))

    def no_better(choice) -> LinearConstraint:
        # every requirement grows with each magnitude (a CEP too: Anderson's inequality; a window's largest
        # value too), so a failing choice fails with every one no better in any part: sum over the strictly
        # better grades >= 1
        cut = np.zeros(n)
        for p, g in enumerate(choice):
            here = slice(offset[p], offset[p + 1])
            cut[here] = mags[here] < abs(parts[p].grades[g].value)
        return LinearConstraint(cut[None, :], 1.0, np.inf) if cut.any() else None

    cuts = [no_better(c) for c in banned]
    if any(c is None for c in cuts):          # the best grades themselves fail
        return None
    for _ in range(MAX_CUTS):
        res = milp(cost, constraints=constraints + cuts, integrality=np.ones(n), bounds=Bounds(0.0, 1.0),
                   options={"mip_rel_gap": 0.0})
        if res.status == 2 or res.x is None:     # infeasible
            return None
        if res.status != 0:
            raise NumericalError(f"optimize: HiGHS stopped without an optimum ({res.message})")
        choice = [int(np.argmax(res.x[offset[p]:offset[p + 1]])) for p in range(len(parts))]
        m = np.array([parts[p].grades[g].value for p, g in enumerate(choice)])
        within = all(math.fsum(_column(catalog, k)[offset[p] + g] for p, g in enumerate(choice))
                     <= cap * (1 + CHECK_RTOL) + 1e-12 for k, cap in (caps or {}).items())
        if not within:                            # a cap met only within HiGHS's tolerance: this one only
            cut = np.zeros(n)
            cut[[offset[p] + g for p, g in enumerate(choice)]] = 1.0
            cuts.append(LinearConstraint(cut[None, :], -np.inf, len(parts) - 1))
            continue
        if np.all(lin.ratios(m) <= scale ** 2 * (1 + CHECK_RTOL)):
            return choice
        # this combination fails (a CEP, or a linear row within HiGHS's tolerance): so does every one no
        # better in any part; cut them all off
        cut = no_better(choice)
        if cut is None:
            return None
        cuts.append(cut)
    raise NumericalError(f"optimize: no exactly feasible choice after {MAX_CUTS} cuts")


def _best(model: Model, catalog: Catalog) -> list[Pick]:
    """Per part its smallest magnitude (the best grade, the cheapest of equals; a curve's min)."""
    out = []
    for p in catalog.parts:
        if p.curve is not None:
            out.append(curve_pick(model, p, p.curve.min))
        else:
            i = min(range(len(p.grades)), key=lambda g: (abs(p.grades[g].value), p.grades[g].cost))
            out.append(grade_picks(Catalog(parts=(p,)), [i])[0])
    return out


class Program:
    """The linear budget of a catalog and what the solver learns about it: the rows added at the times where a
    design's exact window maximum exceeded its rows (cutting planes), and the choices known to fail.

    Attributes
    ----------
    model, catalog, filtered
        As :func:`optimize` takes them.
    lin : LinearBudget
        The rows so far (grows).
    banned : list of list of int
        Grade choices that fail a window exactly although the rows pass them (rounding): cut off with every
        choice no better in any part.
    """

    def __init__(self, model: Model, catalog: Catalog, lin: LinearBudget, *, filtered=None):
        self.model, self.catalog, self.filtered, self.lin = model, catalog, filtered, lin
        self.banned: list[list[int]] = []
        self.windows = [j for j, r in enumerate(lin.requirements) if r.window]
        self._exact: dict[bytes, dict[int, MetricValue]] = {}    # by magnitudes: the Pareto front asks again

    def exact(self, m) -> dict[int, MetricValue]:
        """The exact maximum of every window requirement for the parts' magnitudes ``m`` (SI): the gate's own
        :func:`errbudget.design.prediction.window_peak` on the model with those magnitudes (on the filtered
        error :func:`errbudget.filtering.window.filter_window_peak`, the design fixed), value in the
        requirement's SI unit, and its time."""
        if not self.windows:
            return {}
        key = np.asarray(m, dtype=float).tobytes()
        if key not in self._exact:
            trial = _with_magnitudes(self.model, self.catalog, m)
            self._exact[key] = {j: self._peak(trial, self.lin.requirements[j]) for j in self.windows}
        return self._exact[key]

    def _peak(self, trial: Model, r: Requirement) -> MetricValue:
        if self.filtered is None:
            return window_peak(trial, r)
        return filter_window_peak(trial, r, fixes=model_fixes(self.model), design=self.filtered.design,
                                  omit=self.filtered.omit)

    def failures(self, m, scale: float) -> dict[int, MetricValue]:
        """The window requirements whose exact maximum exceeds the limit (times ``scale``) for ``m``."""
        return {j: v for j, v in self.exact(m).items()
                if v.value > self.lin.requirements[j].limit * scale * (1 + CHECK_RTOL)}

    def cut(self, failed: dict[int, MetricValue]) -> None:
        """Add a row (and a CEP's exact row) at the time of each failed window's maximum."""
        items = [(j, np.array([v.time]), True) for j, v in failed.items()]
        self.lin = self.lin.extended(rows_at(self.model, self.catalog, self.lin.requirements, items,
                                             filtered=self.filtered))

    def values(self, m) -> tuple[np.ndarray, list]:
        """Every requirement's value for ``m`` (SI unit): a window's exact maximum, the others' from their row;
        and when a window's maximum occurs, s (None for the others)."""
        out, when = self.lin.values(m), [None] * len(self.lin.requirements)
        for j, v in self.exact(m).items():
            out[j], when[j] = v.value, v.time
        return out, when


def _with_magnitudes(model: Model, catalog: Catalog, m) -> Model:
    """``model`` with each catalog part's sources at magnitude ``m[p]`` (SI)."""
    values = {s: float(v) for part, v in zip(catalog.parts, m) for s in part.sources}
    return model.with_sources(replace(s, value=values[s.name]) if s.name in values else s for s in model.sources)


def _design(program: Program, picks: list[Pick], scale: float, feasible: bool) -> Design:
    model, catalog = program.model, program.catalog
    parts = catalog.parts
    m = np.array([k.value for k in picks])
    best = np.array([k.value for k in _best(model, catalog)])
    rows = []
    for p, (part, pick) in enumerate(zip(parts, picks)):
        margin, max_value, binding = math.inf, math.inf, ""
        if feasible:
            for _ in range(MAX_WINDOW_CUTS):
                max_value, binding = _margin(program.lin, m, p, scale)
                if not program.windows or not math.isfinite(max_value):
                    break
                grown = m.copy()
                grown[p] = max_value
                failed = program.failures(grown, scale)
                if not failed:       # the window's exact maximum holds at the margin's magnitude
                    break
                program.cut(failed)  # its maximum falls between the rows' times: a row there, and again
            margin = max_value / abs(m[p]) if m[p] != 0 else math.inf
        else:
            margin = max_value = math.nan
        src = model.source(part.sources[0])
        rows.append(PartChoice(part=part.name, sources=part.sources, grade=pick.name, index=pick.index,
                               value=pick.value, text=pick.text, cost=pick.cost, extra=pick.extra, margin=margin,
                               max_value=max_value, binding=binding, unit=src.unit, unit_scale=src.unit_scale))
    (values, when), (best_values, _) = program.values(m), program.values(best)
    checks = tuple(RequirementValue(r, float(v), float(b), r.limit * scale, t)
                   for r, v, b, t in zip(program.lin.requirements, values, best_values, when))
    totals = tuple((c, math.fsum(dict(k.extra)[c] for k in picks)) for c in catalog.columns)
    cost = math.fsum(k.cost for k in picks) if feasible else math.nan
    return Design(model=model.name, feasible=feasible, cost=float(cost), totals=totals, parts=tuple(rows),
                  checks=checks, factor=scale)


def _margin(lin: LinearBudget, m: np.ndarray, p: int, scale: float) -> tuple[float, str]:
    """The largest magnitude of part p (SI) meeting every row, the others fixed, and the requirement that
    binds (inf and "" when no row sees the part)."""
    ratios = lin.row_ratios(m)
    own = lin.coefficients[:, p] * m[p] ** 2
    room = scale ** 2 - (ratios - own)                         # what this part may take of each row
    a = lin.coefficients[:, p]
    seen = np.flatnonzero(a > 0)
    if seen.size == 0:
        return math.inf, ""
    top = np.sqrt(np.maximum(room[seen], 0.0) / a[seen])       # a m^2 <= room
    exact_cep = {c.index for c in lin.cep}
    for q, k in enumerate(seen):
        if k in exact_cep:            # a CEP: its linear row is a lower bound, so the root is below top
            top[q] = _cep_margin(lin, int(k), m, p, scale, float(top[q]))
    q = int(np.argmin(top))
    return float(top[q]), lin.requirements[int(lin.rows[seen[q]])].text


def _cep_margin(lin: LinearBudget, k: int, m: np.ndarray, p: int, scale: float, top: float) -> float:
    """The largest magnitude of part p (SI) meeting CEP row k exactly, the others fixed, below ``top``."""
    from scipy.optimize import brentq

    def excess(x: float) -> float:
        trial = m.copy()
        trial[p] = x
        return lin.row_ratios(trial)[k] - scale ** 2

    lo = abs(float(m[p]))
    if excess(top) <= 0:
        return top
    if excess(lo) > 0:
        return lo
    return brentq(excess, lo, top, xtol=1e-14 * top, rtol=1e-13)


def _choose(program: Program, scale: float, minimize: str, caps):
    """The picks of least total ``minimize`` meeting the program's rows, or (None, note) without one."""
    catalog, lin = program.catalog, program.lin
    if catalog.continuous:
        return solve_curves(program.model, catalog, lin, scale), ""
    choice = _solve(lin, catalog, scale, minimize=minimize, caps=caps, banned=program.banned)
    if choice is None and caps:               # the requirements can be met, not within the caps
        least = []
        for name, cap in caps.items():
            alone = _solve(lin, catalog, scale, minimize=name, banned=program.banned)
            if alone is None:
                return None, ""
            total = math.fsum(_column(catalog, name)[i] for i in _flat(catalog, alone))
            least.append(f"{name} <= {cap:g} (the least {name} that meets them is {total:g})")
        return None, "within " + ", ".join(least)
    if choice is not None and minimize != "cost":     # then the cheapest of those with that least total
        least = math.fsum(_column(catalog, minimize)[i] for i in _flat(catalog, choice))
        cheapest = _solve(lin, catalog, scale, caps={**(caps or {}), minimize: least * (1 + 1e-12)},
                          banned=program.banned)
        choice = cheapest if cheapest is not None else choice
    return (None if choice is None else grade_picks(catalog, choice)), ""


def solve(program: Program, *, scale: float = 1.0, minimize: str = "cost", caps=None) -> Design:
    """The design of least total ``minimize`` (default the cost; the cheapest of those with the least other
    total) for every limit scaled by ``scale``, each column of ``caps`` within its cap; infeasible: the best
    grades and what they give (``caps_note``: what the caps leave out).

    A window requirement is checked on each solution by its exact maximum (:meth:`Program.failures`); where
    that exceeds the limit between the rows' times, a row at that time is added and the program solved again
    (a cutting plane: each one cuts off the solution it came from, so the loop ends, at the optimum, since the
    rows are only necessary conditions).
    """
    catalog = program.catalog
    best = _best(program.model, catalog)
    mb = np.array([k.value for k in best])
    if np.any(program.lin.ratios(mb) > scale ** 2 * (1 + CHECK_RTOL)) or program.failures(mb, scale):
        return _design(program, best, scale, feasible=False)
    for _ in range(MAX_WINDOW_CUTS):
        picks, note = _choose(program, scale, minimize, caps)
        if picks is None and note:
            return replace(_design(program, best, scale, feasible=False), caps_note=note)
        if picks is None:     # the best grades meet it, so a choice exists: never silently infeasible
            raise NumericalError("optimize: the solver found no choice although the best grades meet every "
                                 "requirement")
        m = np.array([k.value for k in picks])
        failed = program.failures(m, scale)
        if not failed:
            return _design(program, picks, scale, feasible=True)
        program.cut(failed)
        if not catalog.continuous and np.all(program.lin.ratios(m) <= scale ** 2 * (1 + CHECK_RTOL)):
            program.banned.append([k.index for k in picks])     # its new rows pass it by rounding: cut it off
    raise NumericalError(f"optimize: a window requirement still fails after {MAX_WINDOW_CUTS} rows added at its "
                         "maxima")


def _flat(catalog: Catalog, choice) -> list[int]:
    """The program's variable index of each part's chosen grade."""
    offset = np.concatenate([[0], np.cumsum([len(p.grades) for p in catalog.parts])])
    return [int(offset[p]) + g for p, g in enumerate(choice)]


def optimize(model: Model, catalog: Catalog, requirements, *, pareto=(), minimize: str = "cost",
             caps=None, filtered=None) -> OptimizeResult:
    """The cheapest choice of one grade per part of ``catalog`` that meets every one of ``requirements``.

    Parameters
    ----------
    model : Model
        Sources outside the catalog keep their magnitude.
    catalog : Catalog
        From :func:`errbudget.model.catalog.load_catalog`.
    requirements : sequence of Requirement
        Single outputs (any k sigma, rate or not) and horizontal statistics, at one time (``@ T``) or over a
        window (``over T0..T1``: every time of it).
    pareto : sequence of float
        Factors on every limit to solve for as well (the Pareto front of cost against the limit).
    minimize : str
        The column whose total is minimised: ``cost`` (default), or one the catalog gives (``mass``, ``power``).
    caps : dict, optional
        Column -> the largest total allowed (``{"mass": 2.0}``, ``{"cost": 50}``).
    filtered : FilterPrediction, optional
        Judge the requirements on the actual error of the onboard filter aided by the model's ``[[fixes]]``,
        its design fixed (:func:`errbudget.design.filtered_allocation.filter_prediction`: the model as given,
        or its own design model), instead of the free-inertial budget.

    Returns
    -------
    OptimizeResult
        ``design.feasible`` False when even the best grades fail a requirement (``design.failing``).

    Raises
    ------
    RequirementError
        For a CEP requirement or an output the model lacks.
    NumericalError
        If HiGHS fails.

    Examples
    --------
    >>> from errbudget.model.catalog import parse_catalog
    >>> from errbudget.model.modelfile import load_default
    >>> from errbudget.model.requirements import parse_requirement
    >>> m = load_default()
    >>> c = parse_catalog({"parts": [{"name": "gyro unbalance", "grades": [
    ...     {"name": "cheap", "value": "0.05 deg/h", "cost": 1}, {"name": "good", "value": "0.005 deg/h", "cost": 5}]}]}, m)
    >>> r = optimize(m, c, [parse_requirement("nav_error <= 1 nmi @ 1 h")])
    >>> r.design.parts[0].grade, r.design.cost
    ('good', 5.0)
    """
    for f in pareto:
        if not (math.isfinite(f) and f > 0):
            raise InputError(f"expected limit factors > 0, found {f!r}", field="pareto")
    known = ("cost",) + catalog.columns
    for name in (minimize, *(caps or {})):
        if name not in known:
            raise InputError(f"expected a column of the catalog ({', '.join(known)}), found {name!r}",
                             field="minimize" if name == minimize else "max-total")
    if catalog.continuous and (minimize != "cost" or caps):
        raise InputError("cost curves are minimised for their cost, without caps; give the parts grades",
                         field="minimize")
    program = Program(model, catalog, linear_budget(model, catalog, requirements, filtered=filtered),
                      filtered=filtered)
    design = solve(program, minimize=minimize, caps=caps)
    front = tuple(solve(program, scale=float(f), minimize=minimize, caps=caps) for f in pareto)
    return OptimizeResult(design=design, pareto=front, columns=catalog.columns, catalog_path=catalog.path,
                          minimize=minimize, caps=tuple((caps or {}).items()))


def design_model(model: Model, catalog: Catalog, design: Design, requirements=None) -> Model:
    """``model`` with the design's magnitudes (and, if given, ``requirements`` as its [[requirements]])."""
    values = {s: c.value for part, c in zip(catalog.parts, design.parts) for s in part.sources}
    out = model.with_sources(replace(s, value=values[s.name]) if s.name in values else s for s in model.sources)
    if requirements is not None:
        out = replace(out, extra={**out.extra, "requirements": tuple(requirements)})
    return out


def design_toml(model: Model, catalog: Catalog, design: Design, requirements=None, *, fixes=None) -> str:
    """A model file (TOML) of the design: :func:`design_model` written by
    :func:`errbudget.provenance.resolved_toml` (SI numbers, which load back bit for bit), and its
    ``[[fixes]]``: ``fixes`` (``optimize --filter``: the fixes its filtered error was judged with), else the
    model's own, so that the written file is the whole model (``gate --filter`` on it judges the same fixes).
    """
    fixes = model_fixes(model) if fixes is None else fixes
    head = (f"# {model.name} with the grades chosen by errbudget optimize (cost {design.cost:g})\n"
            "# numbers in SI (they load back bit for bit); the choice as the catalog writes it:\n"
            + "".join(f"#   {c.part}: grade {c.grade} = {c.text} (cost {c.cost:g})\n" for c in design.parts))
    text = head + resolved_toml(resolved_model(design_model(model, catalog, design, requirements)))
    return text + ("\n" + fixes_toml(fixes) if fixes else "")
