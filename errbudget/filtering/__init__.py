"""Kalman analysis beyond alignment: position and heading fixes, optimal and suboptimal filters, and the
filter's own error budget (Gelb, *Applied Optimal Estimation*, ch. 7; Maybeck vol. 1, ch. 6). The fixes
themselves, the ``[[fixes]]`` model-file section and the ``--fix`` text form, are the model file's:
:mod:`errbudget.model.fixes` (and their sweep keys ``fixes.interval``, ``fixes.sd``: :mod:`errbudget.model.keys`).

=================  ======================================================================
module             concept
=================  ======================================================================
``system``         the filter's state: plant error states + shaping states of the sources
``timeline``       output times, fix times, and the before/after records of each fix
``design``         the design (onboard) filter: Riccati recursion, Joseph form, gains
``closedloop``     the truth model through the fixed gains: actual covariance, per-source rows
``run``            :func:`run_filter`, the one call the command line makes
``interval``       the peak of the sawtooth and the longest fix interval inside a limit
``metrics``        ``filtered …`` sweep and allocation metrics (what :mod:`errbudget.design.metrics` calls)
``allocation``     the filtered error as ``allocate``'s prediction (design fixed as given)
``montecarlo``     simulated truth and fixes through filterpy's gains, against the prediction
=================  ======================================================================

SI inside: angles in rad, times in s; a fix on a position output measures ε·r, m
(:func:`errbudget.model.fixes.measurement_radius`). filterpy is imported only inside
:func:`errbudget.filtering.design.run_design`. Equations: ``docs/kalman.md``.
"""
