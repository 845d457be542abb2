"""The filtered error as an allocation target: the prediction function ``allocate`` uses with fixes.

:func:`errbudget.design.allocate.allocate` takes a prediction function; :class:`FilterPrediction`
is the one that checks a requirement against the *actual* (closed-loop) estimation-error RMS of the
onboard filter at the requirement time, instead of the free-inertial budget.

The onboard filter is the filter **as designed**: its gains come from the design model given when
the prediction is made (the truth model as it was, less ``omit``, or ``--design MODEL2``), and that
design stays fixed while the allocation scales the truth's source magnitudes (and while a parameter
search moves a truth parameter). With the design fixed the closed loop is linear in each truth
source, so each row of the filter's error budget is proportional to its source's magnitude — the
property the allocation's exact inversion needs. The fix-noise rows do not scale: they are the
prediction's *floor*, which the sources' variance budget leaves out (a horizontal CEP, which is no
root-sum-square, gets the floor's covariance with each source's: :meth:`FilterPrediction.cep`). The fixes themselves (their
interval and SD) belong to the aiding sensor: the filter knows them, so ``fixes.interval`` and
``fixes.sd`` change truth and design together.

At a fix time the requirement is checked just before the fix (the top of the sawtooth); a window
requirement ``over T0..T1`` against the sawtooth's largest values over the window
(:meth:`FilterPrediction.window`). A fix
interval is allocated against the peak of the sawtooth over ``(0, t]`` for the requirement time t
(:func:`errbudget.filtering.interval.longest_interval`): at t alone, a longer interval could win
by putting a fix just before t.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..engine.horizontal import CEP_PROBABILITY, horizontal_error, output_radius, position_radii, statistic
from ..engine.peaks import source_statistic
from ..engine.predict import horizontal_rows
from ..errors import InputError, RequirementError
from ..filtering.interval import longest_interval, peak_error
from ..filtering.run import filtered_budget, run_filter
from ..filtering.window import filter_window_peaks
from ..model.fixes import model_fixes
from ..model.parameters import Model
from .allocation_results import ParamAllocation, Prediction


def refuse_window(req, *, field: str = "--param") -> None:
    """Refuse a window requirement (``over T0..T1``) for a fix interval's allocation, which is made against
    the sawtooth's peak up to one time.

    Raises
    ------
    RequirementError
        Naming ``field``.
    """
    if req.window:
        raise RequirementError("expected a requirement at one time (OUTPUT <= VALUE @ TIME) for fixes.interval: the "
                               f"fix interval is allocated against the sawtooth up to that time, found {req.text!r}",
                               field=field)


@dataclass(frozen=True)
class FilterPrediction:
    """``predict(model, requirement)`` on the filtered error (see the module docstring).

    Attributes
    ----------
    design : Model
        The onboard filter's model, fixed.
    omit : tuple of str
        Sources of ``design`` the filter does not model.
    label : str
        How the design was given, for the allocation's ``basis`` sentence.
    """

    design: Model
    omit: tuple[str, ...] = ()
    label: str = ""

    def __call__(self, model: Model, req) -> Prediction:
        """The actual RMS of ``req.output`` at ``req.time`` (just before a fix there) with ``model``'s fixes;
        over a window ``over T0..T1`` the largest values (:meth:`window`); a horizontal CEP :meth:`cep`."""
        fixes = model_fixes(model)
        if req.window:
            return self.window(model, req, fixes)
        if req.horizontal and req.statistic in CEP_PROBABILITY:
            return self.cep(model, req, fixes)
        result = run_filter(model, [req.time], fixes=fixes, design=self.design, omit=self.omit)
        k = [j for j, t in enumerate(result.times) if t == req.time][0]     # the first: before a fix there
        if req.horizontal:       # 2DRMS: 2 √(trace of each row's north/east mean square), over the Earth radius
            radius = model.earth.radius
            traces = dict(zip((c.name for c in result.contributions), source_traces(result, model, k)))
            by_name = {n: 2.0 * math.sqrt(max(t, 0.0)) / radius for n, t in traces.items()}
            total = 2.0 * math.sqrt(max(sum(traces.values()), 0.0)) / radius
        else:
            o = result.output_index(req.output)
            by_name = {c.name: float(c.rms[k, o]) for c in result.contributions}
            total = req.sigma * float(result.total_rms[k, o])
        contributions = [by_name[s.name] for s in model.sources]
        names = {s.name for s in model.sources}
        floor = math.sqrt(sum(v**2 for n, v in by_name.items() if n not in names))
        return Prediction(total, contributions, floor=floor, basis=self.basis(fixes))

    def cep(self, model: Model, req, fixes) -> Prediction:
        """The prediction of a horizontal CEP at one time, rad: the gate's statistic of N(m, C) on the filter's
        rows just before a fix there (:func:`errbudget.filtering.run.filtered_budget`; m the deterministic
        sources' summed response, C every row's covariance), each source's own (its row alone), each source's
        covariance about its known offset (zero for a deterministic one) and that offset (``matrices``, ``offsets``, m² and m) and the fix
        noise's: its CEP the floor, its covariance ``floor_matrix``. With the design fixed each source's
        offset is linear in its magnitude and its covariance quadratic: the allocation solves the CEP over
        the floor from these exactly (:func:`errbudget.design.allocate.allocate`)."""
        budget = filtered_budget(model, [req.time], fixes=fixes, design=self.design, omit=self.omit)
        radius = model.earth.radius
        mean, cov = horizontal_error(budget, model)
        total = float(statistic(req.statistic, cov[0], mean[0])) / radius
        offsets, covs = horizontal_rows(budget, model)
        rows = {c.name: i for i, c in enumerate(budget.contributions)}
        names = {s.name for s in model.sources}
        floor_matrix = sum((covs[i, 0] for n, i in rows.items() if n not in names), np.zeros((2, 2)))
        floor_matrix = 0.5 * (floor_matrix + floor_matrix.T)
        known = {c.name: c.response is not None for c in budget.contributions}
        for i, c in enumerate(budget.contributions):     # a deterministic row is its known offset alone (its mean
            if known[c.name]:                              # square less its mean's square is rounding, whose
                covs[i] = 0.0                              # square root a CEP would feel), as the window's search
        contributions = [float(source_statistic(req.statistic, covs[rows[s.name]][:1],
                                                offsets[rows[s.name]][:1] if known[s.name] else None)[0]) / radius
                         for s in model.sources]
        floor = float(statistic(req.statistic, floor_matrix)) / radius
        source_offsets = [offsets[rows[s.name], 0] if known[s.name] else None for s in model.sources]
        return Prediction(total, contributions, [covs[rows[s.name], 0] for s in model.sources], floor=floor,
                          basis=self.basis(fixes), floor_matrix=floor_matrix,
                          offsets=source_offsets if any(o is not None for o in source_offsets) else None)

    def peak(self, model: Model, req) -> tuple[float, float]:
        """``self(model, req)``'s total and its time alone, rad and s: over a window the total's search without
        each source's own and the floor's (what a root search on the total evaluates)."""
        if not req.window:
            return self(model, req).total, req.time
        found = filter_window_peaks(model, req.output, req.start, req.time, fixes=model_fixes(model),
                                    design=self.design, omit=self.omit, statistic=req.statistic, per_time=req.rate)
        scale = (req.time if req.rate else 1.0) / (model.earth.radius if req.horizontal else 1.0)
        return (1.0 if req.horizontal else req.sigma) * found.total.value * scale, found.total.time

    def window(self, model: Model, req, fixes) -> Prediction:
        """The prediction of a window requirement: the largest values over ``[T0, T1]`` of the filtered error
        (:func:`errbudget.filtering.window.filter_window_peaks`), rad: k times the total's, each source's own
        (its row alone, at its own time) and the fix noise's own as the floor. A source's ``alone max`` is
        then set against the floor's peak wherever that falls (conservative: the two need not peak
        together; exact for a horizontal CEP, whose magnitudes are solved on :meth:`peak` instead,
        :mod:`errbudget.design.floored`); the joint allocation against the total's exact window peak. A rate's values are
        value(t) · T1 / t, compared with the limit at T1."""
        found = filter_window_peaks(model, req.output, req.start, req.time, fixes=fixes, design=self.design,
                                    omit=self.omit, statistic=req.statistic, per_time=req.rate, sources=True)
        scale = (req.time if req.rate else 1.0) / (model.earth.radius if req.horizontal else 1.0)
        k = 1.0 if req.horizontal else req.sigma
        return Prediction(k * found.total.value * scale, [v.value * scale for v in found.sources],
                          floor=found.floor.value * scale, basis=self.basis(fixes), time=found.total.time,
                          times=tuple(v.time for v in found.sources))

    def basis(self, fixes) -> str:
        """The sentence naming the error the requirement is checked against."""
        fixes_text = "; ".join(f.text or f.label for f in fixes)
        return (f"the actual estimation error of the onboard filter ({self.label}; fixes: {fixes_text}), "
                "its design fixed as given while the truth's magnitudes change")

    def allocate_param(self, model: Model, req, pk) -> ParamAllocation | None:
        """A fix interval's allocation (the longest interval whose sawtooth stays inside the limit up to the
        requirement time); None for every other key (the allocator's own search)."""
        if pk.section != "fixes" or pk.field != "interval":
            return None
        refuse_window(req)
        if req.horizontal:
            raise RequirementError(f"expected an output requirement for {pk.key}: the fix interval is allocated "
                                   f"against one output's sawtooth, found {req.text!r}", field="--param")

        fixes = list(model_fixes(model))
        fix = fixes.pop(int(pk.name))
        limit = req.limit_rad(output_radius(model, req.output)) / req.sigma
        common = dict(outputs=[req.output], until=req.time, design=self.design, omit=self.omit, fixes=fixes)
        try:
            best = longest_interval(model, fix, limit, tol=1e-3, exact=True, **common)
        except InputError:
            peak = peak_error(model, replace(fix, interval=60.0, start=60.0), **common)
            return ParamAllocation(pk.key, pk.unit, pk.unit_scale, fix.interval, math.nan, "infeasible",
                                   req.sigma * peak)
        if best >= req.time:     # no fix is needed before the requirement time
            peak = peak_error(model, replace(fix, interval=req.time, start=req.time), **common)
            return ParamAllocation(pk.key, pk.unit, pk.unit_scale, fix.interval, math.inf, "unbounded",
                                   req.sigma * peak)
        peak = peak_error(model, replace(fix, interval=best, start=best), **common)
        return ParamAllocation(pk.key, pk.unit, pk.unit_scale, fix.interval, best, "requirement", req.sigma * peak)


def source_traces(result, model: Model, k: int) -> list[float]:
    """Per row of a filter result, the trace of its north/east mean-square matrix at record ``k``, m²."""
    idx = [result.output_index("north"), result.output_index("east")]
    r_n, r_e = position_radii(model)
    return [float(c.mean_square[k, idx[0], idx[0]] * r_n**2 + c.mean_square[k, idx[1], idx[1]] * r_e**2)
            for c in result.contributions]


def filter_prediction(model: Model, *, design: Model | None = None, omit=()) -> FilterPrediction:
    """The prediction of ``model``'s onboard filter: ``design`` (default the truth model as it is now) less
    ``omit``, fixed from now on."""
    if design is None:
        label = "design = truth" if not omit else f"design = truth without {', '.join(omit)}"
    else:
        label = f"design model {design.path or design.name}" + (f" without {', '.join(omit)}" if omit else "")
    return FilterPrediction(design=model if design is None else design, omit=tuple(omit), label=label)
