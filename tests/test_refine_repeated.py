"""refine_peak on a grid with a repeated time (the filter's records before and after a fix at one time).

A window that starts at a fix time has its largest value there, before the update, and the record after it
at the same time: nothing lies between the two, so that candidate is its own maximum (it was an
AttributeError once). Oracle: the values as given, the function is never evaluated there.
"""

import numpy as np

from errbudget.engine.peaks import refine_peak


def test_a_candidate_between_equal_times_is_its_own_maximum():
    grid = np.array([3600.0, 3600.0, 4000.0, 4400.0])      # before and after the fix at T0, then the grid
    values = np.array([5.0, 1.0, 2.0, 3.0])

    def local_at(lo):
        def f(t):
            assert t > 3600.0, "evaluated at the fix time"
            return 2.0 + (t - 4000.0) / 400.0                # the straight line through the later records
        return f

    found = refine_peak(grid, values, local_at)
    assert (found.value, found.time) == (5.0, 3600.0)
