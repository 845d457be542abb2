"""The joint allocation's arithmetic: source magnitudes put into a model, and each source's share.

Used by :mod:`errbudget.design.allocate`: :func:`allocated` solves v_i = (L/k) sqrt(w_i / sum w) /
(s_i kappa) for every source, the bilinear rows of a single-axis g-sensitive drift (k V,
:func:`errbudget.plant.gsensitive.row_drivers`) after the velocity steps they ride on;
:func:`with_values` puts magnitudes into a model with their sources' signs; :func:`split_checks`
groups the verification runs of the ``alone`` magnitudes so that each is judged with the others as the
model has them.
"""

from __future__ import annotations

import math

import numpy as np
from dataclasses import replace

from ..engine.horizontal import statistic
from ..model.parameters import Model
from ..model.requirements import Requirement
from ..plant.gsensitive import row_drivers


def kappa(req: Requirement, model: Model, matrices: dict, contributions: dict, shares: dict,
          offsets: dict | None = None) -> float:
    """κ for a horizontal statistic g of the offset Gaussian N(m, C), homogeneous as g(a m, a² C) = a g(m, C):
    κ = g(Σ_i √share_i m_i / (c_i r), Σ_i share_i C_i / (c_i r)²), with C_i source i's covariance about its
    known offset m_i (``offsets``: deterministic sources) and c_i its contribution, rad; then
    v_i = (L/k) √share_i / (s_i κ) puts the total on the limit. 1 for a root-sum-square, and for a prediction
    without matrices (its contributions add in quadrature, as the filtered 2DRMS's do)."""
    if not req.horizontal or not shares or not matrices:
        return 1.0
    radius = model.earth.radius
    total = sum(shares[n] * matrices[n] / (contributions[n] * radius) ** 2 for n in shares)
    offsets = offsets or {}
    known = [n for n in shares if offsets.get(n) is not None]
    mean = sum((math.sqrt(shares[n]) * np.asarray(offsets[n]) / (contributions[n] * radius) for n in known), np.zeros(2))
    return float(statistic(req.statistic, total, mean if known else None))


def with_values(model: Model, values: dict[str, float]) -> Model:
    """``model`` with the magnitudes ``values`` (name -> |v|), each keeping its source's sign (a deterministic
    velocity step of -400 m/s allocated 100 m/s is -100 m/s: the sum a g-sensitive drift multiplies keeps its
    meaning)."""
    return model.with_sources(replace(s, value=math.copysign(values[s.name], s.value)) if s.name in values else s
                              for s in model.sources)


def driven(model: Model, drivers: tuple[str, ...], values: dict[str, float]) -> float:
    """|V| of a bilinear row's drivers (the signed sum of their values) with ``values`` put in; a driver not
    in ``values`` keeps its own value (:func:`errbudget.plant.gsensitive.row_drivers`)."""
    return abs(sum(math.copysign(values[s.name], s.value) if s.name in values else s.value
                   for s in model.sources if s.name in drivers))


def split_checks(model: Model, values: dict[str, float], drivers: dict[str, tuple[str, ...]]):
    """The verification runs of ``alone`` magnitudes: ``[(values put in, names whose rows are checked)]``.

    Each source alone is judged with the others as the model has them. One run checks every row that
    depends on its own magnitude only; a bilinear row (a single-axis g-drift, which multiplies the velocity
    steps) is checked in a second run where its drivers keep the model's values.
    """
    coupled = {n for n in values if n in drivers}
    plain = {n: v for n, v in values.items() if n not in coupled}
    runs = [(plain, set(plain))] if plain else []
    if coupled:
        runs.append(({n: values[n] for n in coupled}, coupled))
    return runs


def allocated(model: Model, req: Requirement, sens: dict, weights: dict, budget: float, matrices: dict,
               probe: dict, offsets: dict | None = None):
    """The joint allocation ``(allocated, active, w_total)``: v_i = (L/k) sqrt(w_i / sum w) / (s_i kappa).

    A bilinear row (a single-axis g-drift, :func:`errbudget.plant.gsensitive.row_drivers`) has the
    sensitivity ``s_i`` at the model's velocity steps; at the allocated ones it is ``s_i |V_alloc| / |V|``,
    so its magnitude is solved after theirs (they do not depend on it). A driver that is not allocated
    (its row is zero: any magnitude) keeps the model's value. If the allocated steps cancel (V_alloc = 0)
    the drift has no effect there and leaves the shares: the active set is solved again until it holds.
    """
    drivers = row_drivers(model)
    current = {n: driven(model, d, {}) for n, d in drivers.items()}
    active = [n for n in sens if sens[n] > 0]
    for _ in range(len(sens) + 1):
        w_total = sum(weights.get(n, 1.0) for n in active)
        shares = {n: weights.get(n, 1.0) / w_total for n in active} if w_total > 0 else {}
        k = kappa(req, model, matrices, probe, shares, offsets) if w_total > 0 else 1.0
        allocated, effective = {}, dict(sens)
        for n in sorted(sens, key=lambda n: n in drivers):      # the drivers before the rows they drive
            if n in drivers and sens[n] > 0:
                steps = {m: v for m, v in allocated.items() if m in drivers[n] and math.isfinite(v)}
                effective[n] = sens[n] * driven(model, drivers[n], steps) / current[n]
            if n not in active or effective[n] == 0:
                allocated[n] = math.inf
            elif w_total == 0:
                allocated[n] = 0.0
            else:                                               # v_i = (L/k) sqrt(w_i / sum w) / (s_i kappa)
                allocated[n] = budget * math.sqrt(weights.get(n, 1.0) / w_total) / effective[n] / k
        now_active = [n for n in sens if effective[n] > 0]
        if now_active == active:
            break
        active = now_active
    return allocated, active, w_total
