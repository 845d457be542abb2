"""Model files written for the window-requirement tests (not shipped models), and an independent dense
evaluation of a requirement's value over its window (import as ``from windowhelpers import ...``)."""

from __future__ import annotations

import numpy as np

from errbudget.engine.budget import run_budget
from errbudget.engine.horizontal import horizontal_values, output_radius

#: A ship's type-1 INS (single axis): a pendulum bias whose Schuler response passes near zero at 24 h,
#: a gyro drift that grows, a small manoeuvre.
SHIP = '''name = "ship52"
mechanisation = "type1"
description = "A test ship's type-1 INS (written for the window-requirement tests)"

[earth]
radius = "6.4e6 m"
gravity = "9.8 m/s^2"

[pendulum]
unbalance = "0.2 kg*m"
moment_of_inertia = "1e-2 kg*m^2"

[tuning]
mistuning = 1e-3
lag = "0 s"

[gyro]
angular_momentum = "1e5 g*cm^2/s"
float_inertia = "1000 g*cm^2"

[platform]
bandwidth = "100 rad/s"
damping = 0.7
gimbal_inertia = "1e-2 kg*m^2"

[[sources]]
name = "pendulum bias"
acts_on = "pendulum_torque"
kind = "random_constant"
value = "20 ug"

[[sources]]
name = "gyro drift"
acts_on = "float_torque"
kind = "random_constant"
value = "0.003 deg/h"

[[sources]]
name = "velocity step"
acts_on = "velocity_step"
kind = "deterministic"
value = "2 m/s"
'''

#: A survey vessel's type-1 three-axis INS at 52 N, at rest: gyro biases, random drift, pendulum biases.
SURVEY = '''name = "survey52"
mechanisation = "type1-3axis"
description = "A test survey INS, three axes at 52 N (written for the window-requirement tests)"

[earth]
radius = "6.4e6 m"
gravity = "9.8 m/s^2"
latitude = "52 deg"
ellipticity = 0.0

[pendulum]
unbalance = "0.2 kg*m"
moment_of_inertia = "1e-2 kg*m^2"

[tuning]
mistuning = 0.0
lag = "0 s"

[gyro]
angular_momentum = "1e5 g*cm^2/s"
float_inertia = "1000 g*cm^2"

[motion]
speed = "0 m/s"
course = "0 deg"

[[sources]]
name = "gyro bias x"
acts_on = "float_torque_inertial"
axis = "x"
kind = "random_constant"
value = "0.004 deg/h"

[[sources]]
name = "gyro bias z"
acts_on = "float_torque"
axis = "z"
kind = "random_constant"
value = "0.006 deg/h"

[[sources]]
name = "gyro noise y"
acts_on = "float_torque"
axis = "y"
kind = "white"
value = "0.002 deg/sqrt(h)"

[[sources]]
name = "pendulum bias x"
acts_on = "pendulum_torque"
axis = "x"
kind = "random_constant"
value = "30 ug"

[[sources]]
name = "pendulum bias y"
acts_on = "pendulum_torque"
axis = "y"
kind = "random_constant"
value = "30 ug"
'''


def requirement_values(model, requirement, times):
    """The requirement's predicted value at each of ``times`` from one budget run on them, in its SI unit:
    k x total RMS (x the output's radius for a length; the horizontal statistic), / t for a rate."""
    times = np.asarray(times, dtype=float)
    budget = run_budget(model, times)
    r = requirement
    if r.horizontal:
        values = horizontal_values(model, budget, r.statistic)
    else:
        values = budget.total_rms[:, budget.output_index(r.output)]
        values = values * (output_radius(model, r.output) if r.limit_is_length else 1.0)
    values = r.sigma * values
    return values / times if r.rate else values


def source_values(model, requirement, times):
    """Per source its own contribution in the requirement's unit at ``times`` (one budget run), shape (sources, T)."""
    from errbudget.engine.horizontal import source_covariances, statistic

    times = np.asarray(times, dtype=float)
    budget = run_budget(model, times)
    r = requirement
    if r.horizontal:
        # a deterministic source alone is a known error vector: its statistic is that of a point, its
        # distance for a CEP and twice it for 2DRMS
        idx = [budget.output_index("north"), budget.output_index("east")]
        radii = np.array([output_radius(model, "north"), output_radius(model, "east")])
        rows = np.array([_statistic(r.statistic, m, statistic) if c.response is None else
                         np.hypot(*(c.response[:, idx] * radii).T) * (2.0 if r.statistic == "2DRMS" else 1.0)
                         for m, c in zip(source_covariances(budget, model), budget.contributions)])
    else:
        o = budget.output_index(r.output)
        rows = np.array([c.rms[:, o] for c in budget.contributions])
        rows = rows * (output_radius(model, r.output) if r.limit_is_length else 1.0)
    rows = r.sigma * rows
    return rows / times if r.rate else rows


def _statistic(name, cov, statistic):
    """A source's horizontal statistic; a rank-one matrix (a random constant's or deterministic source's
    m m', its second eigenvalue below 1e-12 of the first) in closed form: the error lies on a line, a normal
    variable of SD sqrt(trace), so CEP_p = Phi^-1((1 + p) / 2) sqrt(trace), 2DRMS = 2 sqrt(trace)."""
    from scipy.stats import norm

    trace = cov[:, 0, 0] + cov[:, 1, 1]
    lam2 = trace / 2 - np.sqrt(np.maximum((cov[:, 0, 0] - cov[:, 1, 1]) ** 2 / 4 + cov[:, 0, 1] ** 2, 0.0))
    if np.all(lam2 <= 1e-12 * trace):
        factor = {"CEP50": norm.ppf(0.75), "CEP95": norm.ppf(0.975), "2DRMS": 2.0}[name]
        return factor * np.sqrt(trace)
    return np.atleast_1d(statistic(name, cov))


def one_second_grid(t0: float, t1: float) -> np.ndarray:
    """Every whole second from ``t0`` (a rate's window starts after 0) to ``t1``, with both ends."""
    return np.unique(np.concatenate([[t0], np.arange(np.ceil(t0), t1, 1.0), [t1]]))


def dense_maximum(model, requirement, *, fine: float = 5e-3, band: float = 1e-6, candidates: int = 4):
    """The independent dense evaluation of a window requirement: its value on every second of the window
    (:func:`one_second_grid`), and that maximum refined by evaluating again every ``fine`` s within one
    second either side of each 1-s local maximum within ``band`` of the largest (a peak between two
    seconds, e.g. a Schuler hump, is then known to (omega * fine / 2)^2 / 2 ~ 5e-12 of its value). A window
    from t = 0 is also searched in its first second, where the loops' fast poles put transients microseconds
    after a step at t = 0: on 8 times a decade from 1e-9 s to 1 s, then four times on 201 uniform times
    between the neighbours of the largest (a bracket of 1e-8 of the peak's own time).

    Returns
    -------
    (float, float)
        The 1-s maximum and the refined maximum.
    """
    t0, t1 = requirement.span
    grid = one_second_grid(t0, t1)
    values = requirement_values(model, requirement, grid)
    coarse = float(values.max())
    left = np.r_[-np.inf, values[:-1]]
    right = np.r_[values[1:], -np.inf]
    local = np.flatnonzero((values >= left) & (values >= right) & (values >= (1 - band) * coarse))
    local = local[np.argsort(values[local])[::-1][:candidates]]
    best = coarse
    if t0 == 0:
        times = np.logspace(-9, 0, 73)
        for _ in range(5):
            values = requirement_values(model, requirement, times)
            k = int(np.argmax(values))
            best = max(best, float(values[k]))
            lo, hi = times[max(k - 1, 0)], times[min(k + 1, times.size - 1)]
            times = np.linspace(lo, hi, 201)
    for i in local:
        lo, hi = max(t0, grid[i] - 1.0), min(t1, grid[i] + 1.0)
        around = np.linspace(lo, hi, int(round((hi - lo) / fine)) + 1)
        best = max(best, float(requirement_values(model, requirement, around).max()))
    return coarse, best
