"""Continuous mode of ``optimize``: magnitudes on the parts' cost curves (:mod:`errbudget.design.optimize`).

A part with a cost curve (:class:`errbudget.model.catalog.CostCurve`) takes any magnitude from
its ``min`` to its ``max`` at the cost :math:`a (m/u)^{-b}`. In :math:`z = \\ln m` the problem is
convex: the log of the cost and, per requirement, the log of :math:`\\sum_p a_{jp} e^{2 z_p}` are
log-sum-exps of affine functions, so SLSQP (:func:`scipy.optimize.minimize`) from the best
magnitudes finds the minimum, once per combination of the other parts' grades (at most
:data:`MAX_COMBINATIONS`).
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from .optimization import CHECK_RTOL, LinearBudget, Pick, curve_pick, grade_picks
from ..errors import InputError
from ..model.catalog import Catalog
from ..model.parameters import Model

#: Relative share of a limit's variance left unused by a magnitude on a cost curve (a gate run's rounding).
CURVE_SLACK = 1e-9
#: Combinations of grades solved one by one when a catalog also has cost curves.
MAX_COMBINATIONS = 4096


def solve_curves(model: Model, catalog: Catalog, lin: LinearBudget, scale: float) -> list[Pick] | None:
    """The cheapest magnitudes on the parts' cost curves, for every combination of the other parts' grades.

    For one combination the problem is convex in z = ln m: the cost Σ a (m/u)^-b = Σ a e^{-b (z - ln u)} is
    convex and each requirement Σ_p a_jp e^{2 z_p} <= s² - rest_j a convex set; SLSQP from the best
    magnitudes (feasible whenever any point is) finds its minimum, checked against the exact inequalities.
    """
    from scipy.optimize import minimize

    parts = catalog.parts
    cont = [p for p, part in enumerate(parts) if part.curve is not None]
    disc = [p for p, part in enumerate(parts) if part.curve is None]
    combos = math.prod(len(parts[p].grades) for p in disc)
    if combos > MAX_COMBINATIONS:
        raise InputError(f"a catalog with cost curves is solved for every combination of the other parts' grades: "
                         f"expected at most {MAX_COMBINATIONS}, found {combos}", field="catalog")
    curves = [parts[p].curve for p in cont]
    lo = np.log([c.min for c in curves])
    hi = np.log([c.max for c in curves])
    a = np.array([c.a for c in curves])
    b = np.array([c.b for c in curves])
    lnu = np.log([c.unit for c in curves])
    coef = lin.coefficients[:, cont]                              # (R, C)
    best, best_cost = None, math.inf
    for combo in itertools.product(*(range(len(parts[p].grades)) for p in disc)):
        md = np.array([parts[p].grades[g].value for p, g in zip(disc, combo)])
        rest = lin.fixed + (lin.coefficients[:, disc] @ (md * md) if disc else 0.0)
        room = scale ** 2 - rest
        if np.any(coef @ np.exp(2 * lo) > room * (1 + CHECK_RTOL)):
            continue                                              # even the best magnitudes fail
        rows = np.flatnonzero(np.any(coef > 0, axis=1))
        # in log form, both convex and well scaled: ln cost = lse(ln a - b (z - ln u)), and per requirement
        # lse_p(ln a_jp + 2 z_p) <= ln room_j (log-sum-exp of affine functions)
        lnc = np.log(a) + b * lnu
        with np.errstate(divide="ignore"):
            lncoef = np.log(coef[rows])                           # -inf where a part does not enter

        def objective(z):
            e = lnc - b * z
            top = e.max()
            w = np.exp(e - top)
            return float(top + math.log(w.sum())), -b * w / w.sum()

        def margin(z):
            e = lncoef + 2 * z
            top = e.max(axis=1, keepdims=True)
            return np.log(room[rows]) - (top[:, 0] + np.log(np.exp(e - top).sum(axis=1)))

        def margin_jac(z):
            e = lncoef + 2 * z
            w = np.exp(e - e.max(axis=1, keepdims=True))
            return -2 * w / w.sum(axis=1, keepdims=True)

        cons = [{"type": "ineq", "fun": margin, "jac": margin_jac}] if rows.size else []
        res = minimize(objective, lo.copy(), jac=True, method="SLSQP", bounds=list(zip(lo, hi)), constraints=cons,
                       options={"ftol": 1e-15, "maxiter": 1000})
        z = np.clip(res.x, lo, hi)
        used = coef @ np.exp(2 * z)
        over = float(np.max(np.where(room > 0, used / np.where(room > 0, room, 1.0), 0.0))) if rows.size else 0.0
        if over > 1.0 - CURVE_SLACK:     # on (or within SLSQP's tolerance past) a limit: just inside, so that a
            z = np.maximum(z - 0.5 * math.log(over / (1.0 - CURVE_SLACK)), lo)   # gate run's rounding passes
        total = float(np.sum(a * np.exp(-b * (z - lnu)))) + sum(parts[p].grades[g].cost for p, g in zip(disc, combo))
        if total < best_cost:
            best_cost, best = total, (combo, np.exp(z))
    if best is None:
        return None
    combo, mc = best
    picks: list[Pick | None] = [None] * len(parts)
    for p, g in zip(disc, combo):
        picks[p] = grade_picks(Catalog(parts=(parts[p],)), [g])[0]
    for p, m in zip(cont, mc):
        picks[p] = curve_pick(model, parts[p], float(m))
    return picks
