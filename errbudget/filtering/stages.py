"""The stages of a filter run: intervals on which the truth and the design model are each time-invariant.

A model without a voyage has one plant for all time (one stage). On a voyage
(:func:`errbudget.plant.voyage.legs_of`) the plant is piecewise constant along the
track: the voyage budget's segments (:func:`errbudget.plant.voyage.voyage_pieces`),
each with its plant and the jump ``x⁺ = (I + J) x`` of a change of velocity at its end
(the ΔV × φ manoeuvre coupling, :func:`errbudget.plant.voyage.manoeuvre_jump`). The
truth's and the design's segments are merged (the design may be another voyage, or
none), so that on each stage both are one :class:`~errbudget.filtering.system.FilterSystem`,
built on one state layout for the whole run (the plant states reachable on any
segment, :func:`errbudget.engine.voyage.voyage_keep`), and the jump is lifted to that
layout (:func:`errbudget.engine.voyage.lift_jump`, the initial-tilt channels' input
states included, as the voyage budget does). The onboard filter knows the manoeuvre it
made: its estimate and covariance go through its own model's jump too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..engine.voyage import lift_jump, voyage_keep
from ..model.parameters import Model
from ..plant.mechanisation import build_plant
from ..plant.voyage import DEFAULT_LATITUDE_STEP, VoyagePiece, legs_of, voyage_pieces, voyage_tilt_states
from ..stochastic.propagation import check_stable_for_noise
from ..stochastic.sources import source_columns
from .system import FilterSystem, build_system

_EPS = float(np.finfo(float).eps)


@dataclass(frozen=True)
class Stage:
    """One interval of the run, ending at ``end`` s (the last: ``inf``).

    Attributes
    ----------
    end : float
        s.
    truth, design : FilterSystem
        The truth's and the design's system on the stage.
    truth_jump, design_jump : numpy.ndarray or None
        ``J`` of each system's state at ``end`` (``x⁺ = (I + J) x``); None: none there.
    """

    end: float
    truth: FilterSystem
    design: FilterSystem
    truth_jump: np.ndarray | None = None
    design_jump: np.ndarray | None = None


@dataclass(frozen=True)
class _Side:
    """One model's systems along the run: per piece its end, system and jump."""

    ends: tuple[float, ...]
    systems: tuple[FilterSystem, ...]
    jumps: tuple[np.ndarray | None, ...]
    plants: tuple


def _side(model: Model, sources, until: float, *, as_design: bool, initial_sd, latitude_step: float) -> _Side:
    if legs_of(model) is None:
        plant = build_plant(model)
        system = build_system(plant, sources, as_design=as_design, initial_sd=initial_sd)
        return _Side(ends=(math.inf,), systems=(system,), jumps=(None,), plants=(plant,))
    pieces: tuple[VoyagePiece, ...] = voyage_pieces(model, until, latitude_step=latitude_step)
    plant0 = pieces[0].plant
    columns = sorted({c for s in sources for c in source_columns(plant0, s)})
    keep = voyage_keep(pieces, columns)
    tilt_x0 = voyage_tilt_states(model, plant0)
    systems, jumps = [], []
    for piece in pieces:
        system = build_system(piece.plant, sources, as_design=as_design, initial_sd=initial_sd, keep=keep)
        systems.append(system)
        if piece.jump is None:
            jumps.append(None)
            continue
        pairs = []
        for name in system.states[keep.size:]:
            source = name[:-2] if name.endswith(":u") else None
            channel = next((s.channel for s in sources if s.name == source), "")
            if channel.startswith("initial_tilt_"):   # x = x~ + x0 u: x~+ = x~ + J x~ + J x0 u
                x0 = np.zeros(plant0.a.shape[0])
                x0[:tilt_x0.shape[0]] = tilt_x0[:, "xyz".index(channel[-1])]
                pairs.append((system.states.index(name), piece.jump @ x0))
        jumps.append(lift_jump(piece.jump, keep, system.n, pairs))
    ends = tuple(p.segment.end for p in pieces[:-1]) + (math.inf,)
    return _Side(ends=ends, systems=tuple(systems), jumps=tuple(jumps), plants=tuple(p.plant for p in pieces))


def filter_stages(model: Model, truth_sources, design: Model, design_sources, until: float, *, initial_sd=None,
                  latitude_step: float = DEFAULT_LATITUDE_STEP) -> tuple[Stage, ...]:
    """The stages of a run to ``until`` s: truth ``model`` driven by ``truth_sources``, the onboard filter's
    ``design`` model (``model`` itself for the optimal filter) by ``design_sources`` (built ``as_design``).

    Raises
    ------
    NumericalError
        For an unstable truth loop driven by a random source, on any stage.
    InputError, ModelError
        As :func:`~errbudget.filtering.system.build_system` and :func:`~errbudget.plant.voyage.voyage_pieces`.
    """
    truth = _side(model, truth_sources, until, as_design=False, initial_sd=initial_sd, latitude_step=latitude_step)
    for system, plant in zip(truth.systems, truth.plants):
        if any(np.any(w) for w in system.w) or any(s.shape[1] for s in system.factor):
            check_stable_for_noise(system.f, what="truth model", allowance=plant.growth_allowance)
    dside = _side(design, design_sources, until, as_design=True, initial_sd=initial_sd, latitude_step=latitude_step)
    bounds = sorted(set(truth.ends[:-1]) | set(dside.ends[:-1]))
    merged: list[float] = []
    for b in bounds:                  # the two models' ends to 4 eps are one boundary
        if merged and b - merged[-1] <= 4.0 * _EPS * max(b, 1.0):
            continue
        merged.append(b)
    merged.append(math.inf)
    stages, i, j = [], 0, 0
    for end in merged:
        tol = 4.0 * _EPS * max(end, 1.0) if math.isfinite(end) else 0.0
        t_end = abs(truth.ends[i] - end) <= tol or truth.ends[i] == end
        d_end = abs(dside.ends[j] - end) <= tol or dside.ends[j] == end
        stages.append(Stage(end=end, truth=truth.systems[i], design=dside.systems[j],
                            truth_jump=truth.jumps[i] if t_end and math.isfinite(end) else None,
                            design_jump=dside.jumps[j] if d_end and math.isfinite(end) else None))
        i += t_end and i + 1 < len(truth.ends)
        j += d_end and j + 1 < len(dside.ends)
    return tuple(stages)

