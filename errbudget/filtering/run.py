"""``run_filter``: a model, its fixes and a design → the filter's error budget.

The result has the shape of :class:`errbudget.engine.budget.BudgetResult`
(model, mechanisation, times, outputs, radius, contributions, total_rms), so
:mod:`errbudget.render.budget` prints it as it prints a budget, plus what the
filter believes and the phase of each record (before/after a fix).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..engine.budget import BudgetResult, Contribution
from ..errors import InputError
from ..model.parameters import Model
from ..plant.kinematics import position_radii
from ..plant.mechanisation import build_plant
from errbudget.plant.voyage import refuse_legs
from ..stochastic.propagation import check_stable_for_noise, single_thread
from .closedloop import ClosedLoop, closed_loop, propagations, reading_scales
from .design import run_design
from ..model.fixes import Fix, model_fixes
from .system import build_system, state_map
from .timeline import build_timeline


@dataclass(frozen=True)
class FilterResult:
    """The filtered error of one model: the filter's own error budget.

    Attributes
    ----------
    model, mechanisation : str
    times : numpy.ndarray, shape (R,)
        Record times, s; a fix time appears twice (``phases``: before, after).
    phases : tuple of str
        Per record: ``""``, ``"before"`` or ``"after"`` (the fixes at that time).
    outputs : tuple of str
    radius : float
        Earth radius r, m.
    contributions : tuple of Contribution
        One row per truth source, then one per fix series (``kind = "fix_noise"``): the
        RMS of each output's actual estimation error from it alone, rad.
    actual_rms : numpy.ndarray, shape (R, p)
        RMS of the actual estimation error from everything together, rad (the RSS of the rows).
    believed_rms : numpy.ndarray, shape (R, p)
        RMS the design filter believes, rad (equal to ``actual_rms`` for the optimal filter).
    fixes : tuple of Fix
    omitted : tuple of str
        Truth sources the design filter does not model.
    design_model : str or None
        The design model's path when it came from its own file.
    radii : dict of str to float, optional
        Metres per radian of each position output (an angular error ε is a position error ε·r),
        :func:`errbudget.plant.kinematics.position_radii`, as in the budget; None means ``radius``.
    """

    model: str
    mechanisation: str
    times: np.ndarray
    phases: tuple[str, ...]
    outputs: tuple[str, ...]
    radius: float
    contributions: tuple[Contribution, ...]
    actual_rms: np.ndarray
    believed_rms: np.ndarray
    fixes: tuple[Fix, ...] = ()
    omitted: tuple[str, ...] = ()
    design_model: str | None = None
    loop: ClosedLoop | None = field(default=None, repr=False, compare=False)
    radii: dict[str, float] | None = None

    @property
    def total_rms(self) -> np.ndarray:
        """The actual estimation-error RMS, shape (R, p), rad."""
        return self.actual_rms

    @property
    def optimal(self) -> bool:
        """Whether the design model is the truth model (no omission, no design file)."""
        return not self.omitted and self.design_model is None

    def output_index(self, output: str) -> int:
        """Column index of ``output``."""
        return self.outputs.index(output)

    def contribution(self, name: str) -> Contribution:
        """The row called ``name``."""
        for c in self.contributions:
            if c.name == name:
                return c
        raise KeyError(name)


#: The plot grid's step: at most this (a 40th of the 84.6-min Schuler period, so the ripple between
#: fixes is drawn), with at least :data:`PLOT_MIN_POINTS` and at most :data:`PLOT_MAX_POINTS` times.
PLOT_MAX_STEP = 120.0
PLOT_MIN_POINTS = 400
PLOT_MAX_POINTS = 4000


def plot_times(times) -> list[float]:
    """The times ``filter --plot`` draws the sawtooth on: its own uniform grid up to the last of ``times``,
    whatever times the tables were asked for (three times would join the fixes by straight ramps).

    The step is ``end / n`` with ``n`` the smallest count for which it is at most :data:`PLOT_MAX_STEP` s,
    kept within [:data:`PLOT_MIN_POINTS`, :data:`PLOT_MAX_POINTS`]; every fix up to the end is drawn
    before and after it (:func:`run_filter` adds them).

    Examples
    --------
    >>> grid = plot_times([3600.0, 14400.0])
    >>> len(grid), grid[0], grid[-1]
    (400, 36.0, 14400.0)
    """
    end = float(np.max(np.asarray(times, dtype=float)))
    if not end > 0:
        raise InputError(f"expected a last output time > 0 to plot up to, found {end!r} s", field="--plot")
    n = min(max(int(np.ceil(end / PLOT_MAX_STEP)), PLOT_MIN_POINTS), PLOT_MAX_POINTS)
    return [end * k / n for k in range(1, n + 1)]


def _same_plant(a, b) -> bool:
    return all(np.array_equal(getattr(a, k), getattr(b, k)) for k in ("a", "b", "c", "d")) and a.states == b.states


@dataclass(frozen=True)
class FilterSetup:
    """What every propagation of one truth model through one onboard design needs (:func:`filter_setup`).

    Attributes
    ----------
    fixes : tuple of Fix
    plant : LinearPlant
        The truth's plant.
    truth, design : FilterSystem
        The truth's system and the design filter's (``as_design``).
    t_map : numpy.ndarray
        :func:`errbudget.filtering.system.state_map`.
    scales : list of dict
        :func:`errbudget.filtering.closedloop.reading_scales`.
    design_radii : dict of str to float
        The design model's metres per radian of its position outputs, m.
    """

    fixes: tuple
    plant: object
    truth: object
    design: object
    t_map: np.ndarray
    scales: list
    design_radii: dict


def filter_setup(model: Model, *, fixes=None, design: Model | None = None, omit=(), initial_sd=None) -> FilterSetup:
    """The truth and design systems of :func:`run_filter` (arguments as there), checked.

    Raises
    ------
    InputError, NumericalError
        As :func:`run_filter`.
    """
    refuse_legs(model, "the aided filter")
    fixes = tuple(model_fixes(model) if fixes is None else fixes)
    design_model = design
    design = model if design is None else design
    if design.mechanisation != model.mechanisation:
        raise InputError(f"expected a design model of the truth's mechanisation {model.mechanisation!r}, found "
                         f"{design.mechanisation!r}", field="--design")
    names = [s.name for s in design.sources]
    for name in omit:
        if name not in names:
            raise InputError(f"expected a source of the design model ({', '.join(names)}), found {name!r}",
                             field="--design-omit")
    plant = build_plant(model)
    for i, fix in enumerate(fixes):
        fix.check_outputs(plant.outputs, field=f"fixes[{i}]")
    modelled = [s for s in design.sources if s.name not in set(omit)]
    if not modelled:
        raise InputError("expected the design filter to model at least one source, found all omitted",
                         field="--design-omit")
    design_plant = plant if design_model is None else build_plant(design)
    truth_sys = build_system(plant, model.sources, initial_sd=initial_sd)
    design_sys = build_system(design_plant, modelled, as_design=True, initial_sd=initial_sd)
    if any(np.any(w) for w in truth_sys.w) or any(s.shape[1] for s in truth_sys.factor):
        check_stable_for_noise(truth_sys.f, what="truth model", allowance=plant.growth_allowance)
    t_map = state_map(truth_sys, design_sys, same_plant=_same_plant(plant, design_plant))
    return FilterSetup(fixes=fixes, plant=plant, truth=truth_sys, design=design_sys, t_map=t_map,
                       scales=reading_scales(fixes, position_radii(model), position_radii(design)),
                       design_radii=position_radii(design))


def run_filter(model: Model, times, *, fixes=None, design: Model | None = None, omit=(),
               initial_sd=None, progress=None, total_only: bool = False) -> FilterResult:
    """The actual and believed estimation error of a filter aided by ``fixes``, and its budget.

    Parameters
    ----------
    model : Model
        The truth model.
    times : array_like
        Output times, s, strictly increasing, >= 0; the records also hold each fix time
        up to the last one, before and after the update.
    fixes : sequence of Fix, optional
        Default: the model's ``[[fixes]]``. None at all gives the free-inertial budget.
    design : Model, optional
        The onboard filter's own model (same mechanisation); default the truth model.
    omit : sequence of str
        Sources of the design model the onboard filter does not model.
    initial_sd : dict of str to float, optional
        SD of plant states at t = 0, known to the truth and the design
        (:func:`errbudget.filtering.system.build_system`); one more row, ``"initial state"``.
    progress : callable, optional
        ``progress(done, total)`` after the design filter's run and after each closed-loop propagation.
    total_only : bool
        Only the actual total (``actual_rms``; no per-source or per-fix rows, ``contributions`` empty),
        what a filtered metric reads, with the steps between fixes batched (``run_design(batched=True)``,
        ``closed_loop(total_only=True)``): the same numbers to rounding in a fraction of the time.

    Returns
    -------
    FilterResult

    Raises
    ------
    InputError
        For an omitted source the model does not have, a design of another mechanisation, a fix
        of an output the model lacks, or a design that models no source.
    NumericalError
        For an unstable truth loop driven by a random source, or a covariance that is not finite.

    Examples
    --------
    >>> from errbudget.model.modelfile import load_default
    >>> from errbudget.model.fixes import parse_fix
    >>> r = run_filter(load_default(), [3600.0], fixes=[parse_fix("nav_error 100 m every 30 min")])
    >>> r.phases
    ('before', 'after', 'before', 'after')
    """
    setup = filter_setup(model, fixes=fixes, design=design, omit=omit, initial_sd=initial_sd)
    fixes, plant, truth_sys, design_sys = setup.fixes, setup.plant, setup.truth, setup.design
    timeline = build_timeline(times, fixes)
    total = 1 + propagations(truth_sys, fixes)
    with single_thread(len(timeline.events)):
        run = run_design(design_sys, timeline, fixes, setup.design_radii, batched=total_only)
        if progress is not None:
            progress(1, total)
        loop = closed_loop(truth_sys, design_sys, setup.t_map, run, timeline, fixes, scales=setup.scales,
                           progress=None if progress is None else (lambda done, _: progress(1 + done, total)),
                           total_only=total_only)
    rows = []
    for src, row in zip(truth_sys.sources, loop.rows):
        rows.append(Contribution(name=src.name, acts_on=src.acts_on, kind=src.kind, axis=src.axis,
                                 rms=np.sqrt(row.mean_square),
                                 response=row.mean.copy() if row.mean is not None else None,
                                 mean_square=row.mean_square_matrix))
    for fix, row in zip(fixes, loop.rows[len(truth_sys.sources):]):
        rows.append(Contribution(name=fix.label, acts_on="fix", kind="fix_noise", axis=None,
                                 rms=np.sqrt(row.var), mean_square=row.mean_square_matrix))
    return FilterResult(model=model.name, mechanisation=model.mechanisation, times=timeline.times,
                        phases=timeline.phases, outputs=plant.outputs, radius=model.earth.radius,
                        radii=position_radii(model),
                        contributions=tuple(rows), actual_rms=np.sqrt(loop.total_var),
                        believed_rms=np.sqrt(run.believed_var), fixes=fixes, omitted=tuple(omit),
                        design_model=None if design is None else design.path, loop=loop)


def filtered_budget(model: Model, times, *, fixes=None, design: Model | None = None, omit=()) -> BudgetResult:
    """The filter's error budget at exactly ``times``, as a :class:`~errbudget.engine.budget.BudgetResult`.

    The rows of :func:`run_filter` (truth sources, then each fix series' noise) at each of ``times``, just
    before a fix at a fix time (the top of the sawtooth): the record the gate judges a requirement on and
    ``optimize`` puts into its program (with the design fixed each truth row is linear in its source's
    magnitude). Arguments as :func:`run_filter`.
    """
    times = [float(t) for t in times]
    result = run_filter(model, times, fixes=fixes, design=design, omit=omit)
    first = {}
    for j, t in enumerate(result.times):       # the first record at a time: before a fix there
        first.setdefault(float(t), j)
    k = np.array([first[t] for t in times], dtype=int)
    rows = tuple(Contribution(name=c.name, acts_on=c.acts_on, kind=c.kind, axis=c.axis, rms=c.rms[k],
                              response=None if c.response is None else c.response[k],
                              mean_square=None if c.mean_square is None else c.mean_square[k])
                 for c in result.contributions)
    return BudgetResult(model=result.model, mechanisation=result.mechanisation, times=np.asarray(times),
                        outputs=result.outputs, radius=result.radius, contributions=rows, radii=result.radii)
