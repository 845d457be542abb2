"""Tests written for the surviving mutants of filtering/ of the seed-32 blind sample (docs/testing.md,
"Mutation testing"), each against an oracle of its own:

* :mod:`filter_oracle`'s independent covariance analysis of a suboptimal filter: the augmented [x, x̂]
  recursion with the design's own Riccati gains (:func:`filter_oracle.augmented`, scipy's expm and
  quadrature), and :func:`_suboptimal_grid`, the same recursion written here on a grid finer than the fixes
  (the records between fixes too), each in metres: the fix measures r_t ε + v, the design reads it as
  r_d ε_d.
"""

from __future__ import annotations

import math
import numpy as np
import pytest
import scipy.linalg

from errbudget.filtering.interval import PEAK_POINTS, peak_error
from errbudget.filtering.run import run_filter
from errbudget.model.fixes import parse_fix
from errbudget.plant.mechanisation import build_plant
from filter_oracle import SOURCES, augmented, discretise, oracle_system
from modelhelpers import make

DT, COUNT = 1800.0, 6


def _suboptimal_grid(truth, design, h_t_meas, h_d_meas, r_var, step, per, count):
    """The actual output-error variance of a filter with the design's own gains on the grid of ``step`` s,
    a fix every ``per`` steps, ``count`` fixes: before and after each fix, once at the other grid times.

    Between grid times P = M P Mᵀ + blockdiag(Q_t, 0), M = blockdiag(Φ_t, Φ_d) (filter_oracle.discretise:
    scipy's expm and quadrature); the design's P⁻ = Φ_d P Φ_dᵀ + Q_d, K = P⁻ hᵀ / (h P⁻ hᵀ + r),
    P⁺ = (I − K h) P⁻; at a fix P = A P Aᵀ + g r gᵀ, A = [[I, 0], [K h_t, I − K h_d]], g = [0; K]; the error
    y − ŷ = [H_t, −H_d] [x; x̂]."""
    ft, wt, ht, p0t = truth
    fd, wd, hd, p0d = design
    phit, qdt = discretise(ft, wt, step)
    phid, qdd = discretise(fd, wd, step)
    nt, nd = len(ft), len(fd)
    m = scipy.linalg.block_diag(phit, phid)
    q = scipy.linalg.block_diag(qdt, np.zeros((nd, nd)))
    pa = scipy.linalg.block_diag(p0t, np.zeros((nd, nd)))       # x̂(0) = 0
    pd = p0d.copy()
    e = np.hstack([ht, -hd])
    out = []
    for k in range(1, per * count + 1):
        pa = m @ pa @ m.T + q
        pd = phid @ pd @ phid.T + qdd
        out.append((e @ pa @ e.T)[0, 0])
        if k % per:
            continue
        gain = pd @ h_d_meas.T / (h_d_meas @ pd @ h_d_meas.T + r_var)
        pd = (np.eye(nd) - gain @ h_d_meas) @ pd
        a = np.eye(nt + nd)
        a[nt:, :nt] = gain @ h_t_meas
        a[nt:, nt:] -= gain @ h_d_meas
        pa = a @ pa @ a.T + r_var * _fix_column(nt, gain) @ _fix_column(nt, gain).T
        out.append((e @ pa @ e.T)[0, 0])
    return np.array(out)


def _fix_column(nt, gain):
    """[0; K]: the fix noise's column in [x; x̂]."""
    return np.vstack([np.zeros((nt, 1)), gain])


# ----------------------------------------------------------------------------- closedloop._propagate_var

def test_the_batched_total_reads_a_length_fix_in_the_designs_own_metres():
    """kills seed-32 closedloop._propagate_var #136 (the truth's output read as h_t / (r_t / r_d) instead of
    h_t · r_t / r_d at a fix of the batched total).

    The design model has another Earth radius (6.0e6 m against the default 6.4e6 m: a scale 1.067): a
    position fix measures r_t ε + v metres, and the filter turns them into its angle with r_d. run_filter's
    batched total (``total_only``, the path a filtered metric takes) is compared with the independent
    augmented recursion worked in metres (truth rows × r_t, design rows × r_d, fix noise 100 m), before and
    after each of the six fixes."""
    model = make(sources=SOURCES[:2])
    design = make(sources=SOURCES[:2], earth={"radius": "6.0e6 m"})
    assert design.earth.radius != model.earth.radius
    result = run_filter(model, DT * np.arange(1, COUNT + 1), fixes=[parse_fix("nav_error 100 m every 30 min")],
                        design=design, total_only=True)
    truth = oracle_system(build_plant(model), model.sources)
    des = oracle_system(build_plant(design), design.sources)
    before, after, *_ = augmented(truth, des, truth[2] * model.earth.radius, des[2] * design.earth.radius,
                                  np.array([[100.0**2]]), DT, COUNT)
    want = np.sqrt(np.ravel([[b.item(), a.item()] for b, a in zip(before, after)]))
    assert result.phases == ("before", "after") * COUNT
    np.testing.assert_allclose(result.total_rms[:, 0], want, rtol=1e-6)


# ----------------------------------------------------------------------------- interval.peak_error

def test_peak_error_runs_the_design_files_filter():
    """kills seed-32 interval.peak_error #34 (the design file dropped: the optimal filter's peak instead).

    The truth has a random-constant (0.01 deg/h) and a white gyro drift; the onboard filter's design file
    believes only a random constant twenty times smaller, so its gains are far from the truth's optimal ones
    (it learns the drift slowly and its actual error grows from fix to fix; the optimal filter's peak is
    below 0.99 of it, checked). peak_error's documented value, the largest actual RMS over
    its grid (PEAK_POINTS times a fix interval, each fix's before and after records), is the maximum of the
    independent recursion of the suboptimal filter on the same grid (:func:`_suboptimal_grid`)."""
    model = make(sources=SOURCES[:2])
    design = make(sources=[dict(SOURCES[0], value="0.0005 deg/h")])
    fix = parse_fix("nav_error 100 m every 30 min")
    until = 3 * DT
    got = peak_error(model, fix, ["nav_error"], until=until, design=design)
    r = model.earth.radius
    truth = oracle_system(build_plant(model), model.sources)
    des = oracle_system(build_plant(design), design.sources)
    var = _suboptimal_grid(truth, des, truth[2] * r, des[2] * r, 100.0**2, DT / PEAK_POINTS, PEAK_POINTS, 3)
    want = math.sqrt(var.max())
    assert peak_error(model, fix, ["nav_error"], until=until) < 0.99 * want      # the premise
    assert got == pytest.approx(want, rel=1e-6)
