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

from errbudget.engine.budget import run_budget
from errbudget.engine.horizontal import output_radius
from errbudget.engine.predict import horizontal_rows
from errbudget.errors import InputError, NumericalError, RequirementError
from errbudget.model.catalog import Catalog
# the result types, re-exported here where callers look for them
from errbudget.design.curves import CURVE_SLACK, MAX_COMBINATIONS, solve_curves  # noqa: F401
from errbudget.design.optimization import (CHECK_RTOL, CepRow, Design, LinearBudget,  # noqa: F401
                                           OptimizeResult, PartChoice, Pick, RequirementValue, curve_pick,
                                           grade_picks)
from errbudget.model.parameters import Model
from errbudget.model.requirements import Requirement
from errbudget.plant.mechanisation import outputs
from errbudget.provenance import resolved_model, resolved_toml

#: Re-solves with a cut before giving up (each cuts off a combination that fails exactly, and all no better).
MAX_CUTS = 2000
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


def linear_budget(model: Model, catalog: Catalog, requirements) -> LinearBudget:
    """The requirements as linear functions of the parts' squared magnitudes, from one budget run.

    Raises
    ------
    RequirementError
        For a requirement on an output the model lacks, a window (``over T0..T1``), or a CEP.
    """
    reqs = tuple(requirements)
    if not reqs:
        raise InputError("expected at least one requirement", field="requirements")
    names = outputs(model.mechanisation)
    for r in reqs:
        r.check_outputs(names)
        if r.window:   # the window's largest value is no linear function of the squared magnitudes
            raise RequirementError(f"expected requirements at one time ('@ TIME') for optimize, found the window "
                                   f"{r.text!r}; give it at the times that matter", field="requirements")
        if catalog.continuous:
            check_linear(r)
    ref = _reference(model, catalog)
    probe = model.with_sources(replace(s, value=ref[s.name]) if s.name in ref else s for s in model.sources)
    times = sorted({r.time for r in reqs})
    budget = run_budget(probe, times)
    rows = [c.name for c in budget.contributions]
    horizontal = any(r.horizontal for r in reqs)
    # the horizontal error is N(m, C): the deterministic rows' responses add into the offset m, the others'
    # covariances into C
    offsets, covs = horizontal_rows(budget, probe) if horizontal else (None, None)   # (S, T, 2) m, (S, T, 2, 2) m²
    traces = np.trace(covs, axis1=2, axis2=3) if horizontal else None     # (S, T), m²
    part_of = {s: p for p, part in enumerate(catalog.parts) for s in part.sources}
    a = np.zeros((len(reqs), len(catalog.parts)))
    f = np.zeros(len(reqs))
    cep = []
    for j, r in enumerate(reqs):
        t = times.index(r.time)
        offset = _offset(r, rows, offsets[:, t], traces[:, t], part_of) if r.horizontal else np.zeros(2)
        if r.horizontal and r.statistic != "2DRMS":     # exact in CepRow; here (CEP/L)^2 >= q tr C / L^2
            var = _cep_bound(r.statistic) * traces[:, t] / r.limit_at_time ** 2
            fixed_cov, part_cov = np.zeros((2, 2)), np.zeros((len(catalog.parts), 2, 2))
            for i, name in enumerate(rows):
                if name in part_of:
                    part_cov[part_of[name]] += covs[i, t] / ref[name] ** 2
                else:
                    fixed_cov += covs[i, t]
            cep.append(CepRow(j, r.statistic, fixed_cov, part_cov, r.limit_at_time))
        elif r.horizontal:                    # (2DRMS / L)^2 = 4 (tr C + |m|^2) / L^2, L in m; m outside the catalog
            var = 4.0 * traces[:, t] / r.limit_at_time ** 2
            f[j] += 4.0 * float(offset @ offset) / r.limit_at_time ** 2
        else:                                 # (k sigma / L)^2, L as an angle
            o = budget.output_index(r.output)
            lim = r.limit_rad(output_radius(model, r.output))
            var = np.array([(r.sigma * c.rms[t, o] / lim) ** 2 for c in budget.contributions])
        for i, name in enumerate(rows):
            if name in part_of:
                a[j, part_of[name]] += var[i] / ref[name] ** 2
            else:
                f[j] += var[i]
    return LinearBudget(requirements=reqs, coefficients=a, fixed=f, cep=tuple(cep))


def _offset(r: Requirement, rows, offsets: np.ndarray, traces: np.ndarray, part_of: dict) -> np.ndarray:
    """The known horizontal offset of requirement ``r`` (m), which no catalog part may move.

    Raises
    ------
    RequirementError
        For a catalog source with a horizontal offset (a deterministic source: its response adds as a
        vector, so the statistic is not linear in its magnitude squared), or a CEP with an offset (its
        growth with the variances is not guaranteed then).
    """
    size = math.sqrt(float(traces.sum() + (offsets.sum(axis=0) ** 2).sum()))
    moving = [n for i, n in enumerate(rows) if n in part_of and np.hypot(*offsets[i]) > 1e-12 * size]
    if moving:
        raise RequirementError(f"optimize: {r.text!r}: the deterministic source{'s' if len(moving) > 1 else ''} "
                               f"{', '.join(map(repr, moving))} add{'' if len(moving) > 1 else 's'} a known offset "
                               "to the horizontal error, not a variance; leave it out of the catalog or give the "
                               "requirement per output (north, east)", field="requirement")
    offset = offsets.sum(axis=0)
    if r.statistic != "2DRMS" and np.hypot(*offset) > 1e-12 * size:
        raise RequirementError(f"optimize: {r.text!r}: a {r.statistic} with a known offset (the model's "
                               "deterministic sources) need not grow with every variance; give it as 2DRMS or per "
                               "output", field="requirement")
    return offset


def _column(catalog: Catalog, name: str) -> np.ndarray:
    """Every grade's value of column ``name`` (``cost``, ``mass``, ``power``), in the program's variable order."""
    return np.array([g.cost if name == "cost" else dict(g.extra)[name] for p in catalog.parts for g in p.grades])


def _solve(lin: LinearBudget, catalog: Catalog, scale: float, *, minimize: str = "cost",
           caps=None) -> list[int] | None:
    """The grade indices of least total ``minimize`` meeting ``ratios <= scale**2`` and each column's total
    at most its cap (``caps``: column -> cap), or None if none does."""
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
    cuts = []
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
        # this combination fails (a CEP, or a linear row within HiGHS's tolerance); every requirement grows with
        # each magnitude (a CEP too: Anderson's inequality), so so does every combination no better in any part:
        # cut them all off, sum over the strictly better grades >= 1
        mags = np.abs(np.array([g.value for p in parts for g in p.grades]))
        cut = np.zeros(n)
        for p, g in enumerate(choice):
            here = slice(offset[p], offset[p + 1])
            cut[here] = mags[here] < abs(parts[p].grades[g].value)
        if not cut.any():
            return None
        cuts.append(LinearConstraint(cut[None, :], 1.0, np.inf))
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


def _design(model: Model, catalog: Catalog, lin: LinearBudget, picks: list[Pick], scale: float,
            feasible: bool) -> Design:
    parts = catalog.parts
    m = np.array([k.value for k in picks])
    best = np.array([k.value for k in _best(model, catalog)])
    ratios = lin.ratios(m)
    rows = []
    for p, (part, pick) in enumerate(zip(parts, picks)):
        own = lin.coefficients[:, p] * m[p] ** 2
        room = scale ** 2 - (ratios - own)                         # what this part may take of each requirement
        margin, max_value, binding = math.inf, math.inf, ""
        if feasible:
            for j in range(len(lin.requirements)):
                a = lin.coefficients[j, p]
                if a <= 0:
                    continue
                top = math.sqrt(max(room[j], 0.0) / a)             # a m^2 <= room
                if not lin.is_linear(j):       # a CEP: its linear row is a lower bound, so the root is below top
                    top = _cep_margin(lin, j, m, p, scale, top)
                if top < max_value:
                    max_value, binding = top, lin.requirements[j].text
            margin = max_value / abs(m[p]) if m[p] != 0 else math.inf
        else:
            margin = max_value = math.nan
        src = model.source(part.sources[0])
        rows.append(PartChoice(part=part.name, sources=part.sources, grade=pick.name, index=pick.index,
                               value=pick.value, text=pick.text, cost=pick.cost, extra=pick.extra, margin=margin,
                               max_value=max_value, binding=binding, unit=src.unit, unit_scale=src.unit_scale))
    values, best_values = lin.values(m), lin.values(best)
    checks = tuple(RequirementValue(r, float(v), float(b), r.limit * scale)
                   for r, v, b in zip(lin.requirements, values, best_values))
    totals = tuple((c, math.fsum(dict(k.extra)[c] for k in picks)) for c in catalog.columns)
    cost = math.fsum(k.cost for k in picks) if feasible else math.nan
    return Design(model=model.name, feasible=feasible, cost=float(cost), totals=totals, parts=tuple(rows),
                  checks=checks, factor=scale)


def _cep_margin(lin: LinearBudget, j: int, m: np.ndarray, p: int, scale: float, top: float) -> float:
    """The largest magnitude of part p (SI) meeting CEP requirement j exactly, the others fixed, below ``top``."""
    from scipy.optimize import brentq

    def excess(x: float) -> float:
        trial = m.copy()
        trial[p] = x
        return lin.ratios(trial)[j] - scale ** 2

    lo = abs(float(m[p]))
    if excess(top) <= 0:
        return top
    if excess(lo) > 0:
        return lo
    return brentq(excess, lo, top, xtol=1e-14 * top, rtol=1e-13)


def solve(model: Model, catalog: Catalog, lin: LinearBudget, *, scale: float = 1.0, minimize: str = "cost",
          caps=None) -> Design:
    """The design of least total ``minimize`` (default the cost; the cheapest of those with the least other
    total) for every limit scaled by ``scale``, each column of ``caps`` within its cap; infeasible: the best
    grades and what they give (``caps_note``: what the caps leave out)."""
    best = _best(model, catalog)
    mb = np.array([k.value for k in best])
    if np.any(lin.ratios(mb) > scale ** 2 * (1 + CHECK_RTOL)):
        return _design(model, catalog, lin, best, scale, feasible=False)
    if catalog.continuous:
        picks = solve_curves(model, catalog, lin, scale)
    else:
        choice = _solve(lin, catalog, scale, minimize=minimize, caps=caps)
        if choice is None and caps:               # the requirements can be met, not within the caps
            least = []
            for name, cap in caps.items():
                alone = _solve(lin, catalog, scale, minimize=name)
                total = math.fsum(_column(catalog, name)[i] for i in _flat(catalog, alone))
                least.append(f"{name} <= {cap:g} (the least {name} that meets them is {total:g})")
            return replace(_design(model, catalog, lin, best, scale, feasible=False),
                           caps_note="within " + ", ".join(least))
        if choice is not None and minimize != "cost":     # then the cheapest of those with that least total
            least = math.fsum(_column(catalog, minimize)[i] for i in _flat(catalog, choice))
            cheapest = _solve(lin, catalog, scale, caps={**(caps or {}), minimize: least * (1 + 1e-12)})
            choice = cheapest if cheapest is not None else choice
        picks = None if choice is None else grade_picks(catalog, choice)
    if picks is None:     # the best grades meet it, so a choice exists: never silently infeasible
        raise NumericalError("optimize: the solver found no choice although the best grades meet every requirement")
    return _design(model, catalog, lin, picks, scale, feasible=True)


def _flat(catalog: Catalog, choice) -> list[int]:
    """The program's variable index of each part's chosen grade."""
    offset = np.concatenate([[0], np.cumsum([len(p.grades) for p in catalog.parts])])
    return [int(offset[p]) + g for p, g in enumerate(choice)]


def optimize(model: Model, catalog: Catalog, requirements, *, pareto=(), minimize: str = "cost",
             caps=None) -> OptimizeResult:
    """The cheapest choice of one grade per part of ``catalog`` that meets every one of ``requirements``.

    Parameters
    ----------
    model : Model
        Sources outside the catalog keep their magnitude.
    catalog : Catalog
        From :func:`errbudget.model.catalog.load_catalog`.
    requirements : sequence of Requirement
        Single outputs (any k sigma, rate or not) and ``horizontal 2DRMS``.
    pareto : sequence of float
        Factors on every limit to solve for as well (the Pareto front of cost against the limit).
    minimize : str
        The column whose total is minimised: ``cost`` (default), or one the catalog gives (``mass``, ``power``).
    caps : dict, optional
        Column -> the largest total allowed (``{"mass": 2.0}``, ``{"cost": 50}``).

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
    lin = linear_budget(model, catalog, requirements)
    design = solve(model, catalog, lin, minimize=minimize, caps=caps)
    front = tuple(solve(model, catalog, lin, scale=float(f), minimize=minimize, caps=caps) for f in pareto)
    return OptimizeResult(design=design, pareto=front, columns=catalog.columns, catalog_path=catalog.path,
                          minimize=minimize, caps=tuple((caps or {}).items()))


def design_model(model: Model, catalog: Catalog, design: Design, requirements=None) -> Model:
    """``model`` with the design's magnitudes (and, if given, ``requirements`` as its [[requirements]])."""
    values = {s: c.value for part, c in zip(catalog.parts, design.parts) for s in part.sources}
    out = model.with_sources(replace(s, value=values[s.name]) if s.name in values else s for s in model.sources)
    if requirements is not None:
        out = replace(out, extra={**out.extra, "requirements": tuple(requirements)})
    return out


def design_toml(model: Model, catalog: Catalog, design: Design, requirements=None) -> str:
    """A model file (TOML) of the design: :func:`design_model` written by
    :func:`errbudget.provenance.resolved_toml` (SI numbers, which load back bit for bit).

    Raises
    ------
    InputError
        For a model with ``[[fixes]]`` (not written back by the resolved model; the budget ignores them).
    """
    if model.extra.get("fixes"):
        raise InputError("--write-model writes the budget's sections; this model's [[fixes]] would be lost: "
                         "remove them or copy the magnitudes by hand", field="write-model")
    head = f"# {model.name} with the grades chosen by errbudget optimize (cost {design.cost:g})\n"
    return head + resolved_toml(resolved_model(design_model(model, catalog, design, requirements)))
