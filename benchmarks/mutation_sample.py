"""Mutation score of the physics core from a random sample of mutants (docs/testing.md, "Mutation testing").

A full mutmut run over the packages of ``[tool.mutmut]`` is thousands of mutants, hours on two cores; a
uniform random sample of each package's mutants gives its score with a binomial confidence interval::

    python benchmarks/mutation_sample.py run            # draw the sample (seed 24), run it, print the table
    python benchmarks/mutation_sample.py run --per-package 80 --seed 7
    python benchmarks/mutation_sample.py report         # the table from the last results, no run
    python benchmarks/mutation_sample.py equivalents    # EQUIVALENT as docs/testing.md lists it
    python benchmarks/mutation_sample.py stamp          # after classifying: stamp new entries with their function
    python benchmarks/mutation_sample.py names          # the sampled mutant names, one a line
    python benchmarks/mutation_sample.py survivors      # run again only the sample's survivors (new tests)
    python benchmarks/mutation_sample.py resume         # the survivors and the sampled mutants not run yet
    python benchmarks/mutation_sample.py full --package plant/ --package stochastic/   # every mutant, no sample
    python benchmarks/mutation_sample.py full --keep-from ../older-clone   # ... its kills of unchanged functions kept

``run`` first makes mutmut generate the mutants (``mutmut run`` of one mutant: the generation and, the
first time, the stats run that records which tests cover each function), then lists every mutant name
of the ``mutants/`` folder, draws ``--per-package`` names per package with ``random.Random(seed)``
from the sorted names, and runs exactly those with one ``mutmut run NAME ...``. The score is
killed / (killed + survived), the mutants listed in :data:`EQUIVALENT` left out; a timeout counts as
killed (the mutant changed the behaviour), "no tests" (no selected test calls the function) as
survived. The interval is Clopper-Pearson's exact 95 % interval of a binomial proportion.

``full`` runs every mutant of the packages named (all of them by default), not a sample: the table is then
the score itself (the interval is printed but says nothing more). ``--keep-from DIR`` first takes the kills
of an earlier run in the clone ``DIR`` (its ``mutants/``), for the functions whose source is the same in
both trees (mutmut's hash of each function): tests only added cannot turn a kill into a survivor, so only
that run's survivors, and what it did not run, are run again.

The verdicts of the sample are kept in ``mutants/sample-results.json``, updated by each run with the
verdicts of the mutants it ran. mutmut itself forgets every verdict of a function whose tests' file
changed (an edited test could be weaker); tests only added cannot turn a kill into a survivor, so
``survivors`` runs only the survivors again and keeps the other verdicts.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import random
import shutil
import subprocess
import sys

from scipy.stats import beta

ROOT = pathlib.Path(__file__).resolve().parent.parent
MUTANTS = ROOT / "mutants"

#: package label -> prefix of its mutant names (the scope of docs/testing.md)
PACKAGES = {
    "plant/": "errbudget.plant.",
    "stochastic/": "errbudget.stochastic.",
    "engine/budget.py": "errbudget.engine.budget.",
    "engine/horizontal.py": "errbudget.engine.horizontal.",
    "filtering/": "errbudget.filtering.",
    "alignment/": "errbudget.alignment.",
}

#: Sampled mutants that no test can kill (the same behaviour), with the reason; docs/testing.md lists them.
_TEXT = "the text of a message only (no number, field or value in it changes)"
EQUIVALENT: dict[str, str] = {
    "errbudget.plant.kinematics.x_model_at__mutmut_18":
        "`>=` for `>` against the pole guard pi/2 - 1e-6: differs only at a latitude equal to that margin",
    "errbudget.plant.voyage.x_segments__mutmut_203":
        "`>=` for `>` against the pole guard pi/2 - 1e-6 of a segment: the same margin as model_at's",
    "errbudget.plant.voyage.x_segments__mutmut_130": _TEXT + " (the field is still named)",
    "errbudget.alignment.x_missing_values__mutmut_16": _TEXT,
    "errbudget.engine.horizontal.x_horizontal_error__mutmut_14": _TEXT,
    "errbudget.plant.voyage.x_parse_legs__mutmut_34": _TEXT + " (the field, legs[i].duration, is still named)",
    "errbudget.engine.horizontal.x__eigenvalues__mutmut_48": _TEXT,
    "errbudget.engine.horizontal.x__eigenvalues__mutmut_5":
        "`dtype=float` dropped: numbers (int or float) give the same results; a non-number is refused either way",
    "errbudget.engine.horizontal.x__eigenvalues__mutmut_68":
        "the symmetry tolerance 64 -> 65 ulps of the matrix's scale: a rounding-sized margin no requirement fixes",
    "errbudget.engine.horizontal.x__mean__mutmut_52": "`reshape(-2, 2)`: numpy infers any negative dimension",
    "errbudget.stochastic.sources.x_initial_condition_system__mutmut_123":
        "`p0_factor` dropped: the propagation then factors `p0` itself (psd_factor), the same S S^T to rounding",
    "errbudget.stochastic.sources.x_augment__mutmut_163":
        "a Gauss-Markov source's factor `p0_factor` = None: the propagation factors `p0`, the same S S^T",
    "errbudget.stochastic.sources.x_augment__mutmut_184":
        "`p0_factor` dropped: the propagation factors `p0` itself, the same S S^T to rounding",
    "errbudget.filtering.system.x_state_map__mutmut_5":
        "the map T of the closed loop's coordinates [x_t, x^ - T x_t] is exact for any T: only rounding changes",
    # the second sample's survivors (seed 25), classified
    "errbudget.plant.voyage.x_segment_plant__mutmut_5":
        "`a.shape[1]` for `a.shape[0]`: LinearPlant requires a square A",
    "errbudget.engine.budget.x_voyage_budget__mutmut_131":
        "`response=None` dropped: it is Contribution.response's default",
    "errbudget.filtering.closedloop.xǁLoopǁprime__mutmut_112":
        "the case of an unreachable message's text (Q_d of a PSD W is PSD): " + _TEXT,
    "errbudget.filtering.stages.x_filter_stages__mutmut_87":
        "the tolerance beside an end of inf: |t - inf| <= tol and NaN <= tol are both False; ends[i] == end decides",
    "errbudget.filtering.window.xǁ_Searchǁlocal_at__mutmut_11":
        "a guard margin of 4 -> 5 eps against a stage end, which the timeline already merges within 4 eps",
    # the third sample's survivors (seed 26), classified
    # seed 26, plant/ and stochastic/
    "errbudget.plant.lti.x_from_transfer_function__mutmut_72":
        "`scale >= 0` for `> 0`: matrix_balance's scales are powers of 2 from 1, kept above SFMIN1 by its guards",
    "errbudget.plant.voyage.x_segments__mutmut_100":
        "an open leg's `pieces` doubled: there it only bounds `count = min(pieces, ceil(reach/step))`, reach = length",
    "errbudget.stochastic.gridded.x__unit_noise__mutmut_10":
        "`dtype=float` dropped on w_unit: only np.any reads it and it is copied into a float64 array (the same numbers)",
    "errbudget.stochastic.propagation.x_factor_step__mutmut_1":
        "default keep 0 -> 1 (only propagate_sd uses it): one column left uncompressed, the same S Sᵀ to rounding",
    # seed 26, engine and filtering/
    "errbudget.engine.budget.x_row_systems__mutmut_61":
        "`[]` -> `None` for the initial condition's input columns: voyage_system only asks `if columns` (both "
        "falsy: every plant state kept)",
    "errbudget.engine.budget.x_voyage_budget__mutmut_141":
        "`[]` -> `None` for the initial condition's input columns: propagate_system_voyage only hands them to "
        "voyage_system, which only asks `if columns` (both falsy: every plant state kept)",
    "errbudget.filtering.closedloop.x__propagate_var__mutmut_130": "uppercase einsum labels: the same contraction",
    "errbudget.filtering.closedloop.xǁLoopǁnoise__mutmut_12":
        "`and` -> `or`: every caller passes only sources with W_j = c^2 W_unit != 0, so both W_unit and c are "
        "non-zero and the two conditions agree",
    # seed 27, engine and alignment/
    "errbudget.engine.budget.x_response_rows__mutmut_28":
        "`dtype=bool` dropped on `reached`: set to True at reachable_states' indices, read only by np.flatnonzero "
        "(the same indices from 1.0 as from True)",
    "errbudget.alignment.classical.x_classical_loop__mutmut_126":
        "`[-1]` -> `[+1]` on propagate_sd over `end = [0.0, cfg.duration]`: two rows, so row 1 is the last",
    # seed 27, filtering/
    "errbudget.filtering.closedloop.x__propagate__mutmut_15":
        "`keep` dropped: only the noise-free sources' call passes one, with no noise its columns never grow, "
        "and they (<= 2 per own shaping state, plus the plant states) never exceed the 4 n that compresses",
    "errbudget.filtering.window.x__source_part__mutmut_27":
        "a deterministic source's `keep` 1 -> 2: it has no initial factor and no noise, so its part is its "
        "one mean column and `z[:, :keep]`, `z[:, keep:]` are the same for 1 and 2",
    # seed 27, plant/ and stochastic/
    "errbudget.plant.lti.x_matrix_balance__mutmut_71":
        "`ca = 2` in the scale-up loop: there ca only enters max(f, c, ca) with c >= ca and f >= 2 (the same max), "
        "and the scale-down loop never runs after it (c < 2 r)",
    "errbudget.stochastic.propagation.x__uniform_runs__mutmut_23":
        "3n - 1 for 3n + 1 in a memory bound: a long run is cut into slightly longer pieces, the same "
        "covariances to rounding",
    "errbudget.stochastic.psd.x_psd_factors__mutmut_136":
        "`lam < 1` for `< 0`: more matrices are handed to psd_factor, which takes the same steps and gives the "
        "same factor",
    # seed 28, engine, filtering/ and alignment/
    "errbudget.filtering.closedloop.x_closed_loop__mutmut_14":
        "the default single stage's `end` inf -> None: closedloop.py reads only a stage's truth, design and "
        "jumps, never its end, and the Loop holding it is local (the same rows and total, bit for bit)",
    # seed 28, plant/ and stochastic/
    "errbudget.plant.lti.x_matrix_balance__mutmut_110":
        "`ra /= 2` for `*= 2` in the scale-down loop: ra <= r (a largest entry within the 2-norm, both scaled by "
        "the same exact powers of 2), so max(r, ra) = r either way, and ra is not read after that loop",
    "errbudget.plant.singleaxis.x_check_scheme_i__mutmut_22":
        "`float(\"INF\")` for `float(\"inf\")`: float() reads inf case-insensitively, the same infinity",
    # seed 29, stochastic/
    "errbudget.stochastic.gridded.x__runs__mutmut_15":
        "the first run starts at index 1, not 0 (shorter by one, none if it had MIN_UNIFORM_RUN steps): those "
        "points take the per-step recursion, the same exact recursion as a run's, and a point states() no longer "
        "keeps is rebuilt by StatesAt from t = 0 in one exact step; GridPass rms and states_at().rms on 6 grids "
        "(runs of 31-99 steps, from t = 0 or not, irregular points) agree to 1.6e-15 relative",
    "errbudget.stochastic.gridded.x__start__mutmut_24":
        "`np.asarray(p0_factor)` without dtype=float: the result is only copied into _Group's float64 z0, so an "
        "int, bool, float32 or Fraction-object factor gives the same float64 entries (checked for each); "
        "SourceSystem documents p0_factor as a numeric ndarray",
    "errbudget.stochastic.gridded.xǁ_Groupǁ__init____mutmut_6":
        "`c.f.shape[1]` for `shape[0]`: every SourceSystem's f is square (all five constructors in sources.py "
        "build it as a[np.ix_(keep, keep)] or np.zeros((n, n)); documented shape (n, n)), so the same n",
    # seed 29, engine and filtering/
    "errbudget.engine.budget.x_voyage_budget__mutmut_100":
        "a random row's columns source_columns(...) -> None: voyage_system then keeps every plant state, not "
        "only those the source reaches; the others start at zero and are driven by no kept state (the closure "
        "of voyage_keep), so they stay zero and add nothing to the outputs. Type 2: every state is reached "
        "(the same keep); type 1: the extra block is the gimbal servos (stable for the validated positive "
        "bandwidth, damping, inertia) and the earth-rate rotation (real part 0), so the stability check's "
        "verdict is the same; mean squares equal to 3.5e-15 relative (white, random-constant, Gauss-Markov rows)",
    # seed 30, plant/
    "errbudget.plant.lti.x_series__mutmut_3":
        "`second.a.shape[1]` for `shape[0]`: LinearPlant.__post_init__ refuses any a not of shape (n, n), "
        "so the same n2 (as voyage.x_segment_plant__mutmut_5)",
    # full run of stochastic/gridded.py (2026-12-25), classified: GridPass, StatesAt, _start, _unit_noise, grid_rms
    "errbudget.stochastic.gridded.x__unit_noise__mutmut_3":
        "`dtype=None` on w (w_unit None): only np.any reads it and it is copied into _Group's float64 w, the same"
        " numbers; bit-identical rms, states(i) at every i, states_at and StatesAt rms on 42 cases (hand-made "
        "systems with int arrays, type1-paper and type2-3axis sources; 7 grids; all outputs and [0])",
    "errbudget.stochastic.gridded.x__unit_noise__mutmut_5":
        "`dtype=float` dropped on w (w_unit None): as _unit_noise__mutmut_3; bit-identical rms, states(i) at "
        "every i, states_at and StatesAt rms on 42 cases (hand-made systems with int arrays, type1-paper and "
        "type2-3axis sources; 7 grids; all outputs and [0])",
    "errbudget.stochastic.gridded.x__unit_noise__mutmut_8":
        "`dtype=None` on w_unit: as _unit_noise__mutmut_10; bit-identical rms, states(i) at every i, states_at "
        "and StatesAt rms on 42 cases (hand-made systems with int arrays, type1-paper and type2-3axis sources; 7 "
        "grids; all outputs and [0])",
    "errbudget.stochastic.gridded.x__start__mutmut_7":
        "`dtype=None` on x0: hstack with the float64 factor, or copied into _Group's float64 z0, gives the same "
        "float64 entries (int x0 checked); bit-identical rms, states(i) at every i, states_at and StatesAt rms on"
        " 42 cases (hand-made systems with int arrays, type1-paper and type2-3axis sources; 7 grids; all outputs "
        "and [0])",
    "errbudget.stochastic.gridded.x__start__mutmut_9":
        "`dtype=float` dropped on x0: as _start__mutmut_7; bit-identical rms, states(i) at every i, states_at and"
        " StatesAt rms on 42 cases (hand-made systems with int arrays, type1-paper and type2-3axis sources; 7 "
        "grids; all outputs and [0])",
    "errbudget.stochastic.gridded.x__start__mutmut_11":
        "`reshape(-2, 1)`: numpy infers any negative dimension (the same (n, 1)); bit-identical rms, states(i) at"
        " every i, states_at and StatesAt rms on 42 cases (hand-made systems with int arrays, type1-paper and "
        "type2-3axis sources; 7 grids; all outputs and [0])",
    "errbudget.stochastic.gridded.x__start__mutmut_22":
        "`dtype=None` on p0_factor: as _start__mutmut_24; bit-identical rms, states(i) at every i, states_at and "
        "StatesAt rms on 42 cases (hand-made systems with int arrays, type1-paper and type2-3axis sources; 7 "
        "grids; all outputs and [0])",
    "errbudget.stochastic.gridded.x__start__mutmut_26":
        "`reshape(n, -2)`: numpy infers any negative dimension; bit-identical rms, states(i) at every i, "
        "states_at and StatesAt rms on 42 cases (hand-made systems with int arrays, type1-paper and type2-3axis "
        "sources; 7 grids; all outputs and [0])",
    "errbudget.stochastic.gridded.x__start__mutmut_29":
        "`dtype=None` on p0: it is only copied into _Group's float64 p0 (int p0 checked); bit-identical rms, "
        "states(i) at every i, states_at and StatesAt rms on 42 cases (hand-made systems with int arrays, "
        "type1-paper and type2-3axis sources; 7 grids; all outputs and [0])",
    "errbudget.stochastic.gridded.x__start__mutmut_31":
        "`dtype=float` dropped on p0: as _start__mutmut_29; bit-identical rms, states(i) at every i, states_at "
        "and StatesAt rms on 42 cases (hand-made systems with int arrays, type1-paper and type2-3axis sources; 7 "
        "grids; all outputs and [0])",
    "errbudget.stochastic.gridded.xǁGridPassǁ__init____mutmut_19":
        "(cost only) `dts >= 0`: a grid from t = 0 adds its zero first step to the distinct steps; "
        "discretize_many gives it I and 0 without arithmetic (not moving), every other item is computed as "
        "before, and where[0.0] is never read (dt > 0 guards it); bit-identical rms, states(i) at every i, "
        "states_at and StatesAt rms on 42 cases (hand-made systems with int arrays, type1-paper and type2-3axis "
        "sources; 7 grids; all outputs and [0])",
    "errbudget.stochastic.gridded.xǁGridPassǁ__init____mutmut_39":
        "(cost only) steps() also on no distinct step (the grid [0] alone): discretize_many returns empty stacks,"
        " never read; bit-identical rms, states(i) at every i, states_at and StatesAt rms on 42 cases (hand-made "
        "systems with int arrays, type1-paper and type2-3axis sources; 7 grids; all outputs and [0]), the grid "
        "[0] among them",
    "errbudget.stochastic.gridded.xǁGridPassǁ__init____mutmut_74":
        "(cost only) `k - m < t.size` (always true): the state after a run is also powered when the run ends the "
        "grid; it is never read (the run's own start state was already kept for states()); bit-identical rms, "
        "states(i) at every i, states_at and StatesAt rms on 42 cases (hand-made systems with int arrays, "
        "type1-paper and type2-3axis sources; 7 grids; all outputs and [0]), 3 grids ending in a run",
    "errbudget.stochastic.gridded.xǁGridPassǁ__init____mutmut_75":
        "(cost only) `k + m <= t.size`: as GridPass.__init__ mutmut_74",
    "errbudget.stochastic.gridded.xǁGridPassǁ__init____mutmut_122":
        "uppercase einsum labels: the same contraction",
    "errbudget.stochastic.gridded.xǁGridPassǁ__init____mutmut_132":
        "uppercase einsum labels: the same contraction",
    "errbudget.stochastic.gridded.xǁStatesAtǁ__init____mutmut_18":
        "(cost only) `t_lo >= 0`: at t_lo = 0 the step is discretize_many's exact I and 0 (no arithmetic), so z "
        "is unchanged and cov only symmetrised (read only in quadratic forms); bit-identical rms, states(i) at "
        "every i, states_at and StatesAt rms on 42 cases (hand-made systems with int arrays, type1-paper and "
        "type2-3axis sources; 7 grids; all outputs and [0])",
    "errbudget.stochastic.gridded.xǁStatesAtǁrms__mutmut_11":
        "`reshape(None)` for `reshape(-1)`: the same shape on a number (0-d, size 1) and on the documented 1-D "
        "array, and steps() flattens again; bit-identical rms, states(i) at every i, states_at and StatesAt rms "
        "on 42 cases (hand-made systems with int arrays, type1-paper and type2-3axis sources; 7 grids; all "
        "outputs and [0])",
    "errbudget.stochastic.gridded.xǁStatesAtǁrms__mutmut_13":
        "`dtype=None` on dt: np.maximum(0.0, .) gives float64 from int dt, and steps() converts to float; "
        "bit-identical rms, states(i) at every i, states_at and StatesAt rms on 42 cases (hand-made systems with "
        "int arrays, type1-paper and type2-3axis sources; 7 grids; all outputs and [0]), int dt among them",
    "errbudget.stochastic.gridded.xǁStatesAtǁrms__mutmut_15":
        "`dtype=float` dropped on dt: as StatesAt.rms mutmut_13",
    "errbudget.stochastic.gridded.xǁStatesAtǁrms__mutmut_17":
        "`reshape(-2)`: numpy infers any negative dimension; bit-identical rms, states(i) at every i, states_at "
        "and StatesAt rms on 42 cases (hand-made systems with int arrays, type1-paper and type2-3axis sources; 7 "
        "grids; all outputs and [0])",
    "errbudget.stochastic.gridded.xǁStatesAtǁrms__mutmut_44":
        "uppercase einsum labels: the same contraction",
    "errbudget.stochastic.gridded.xǁStatesAtǁrms__mutmut_52":
        "uppercase einsum labels: the same contraction",
    "errbudget.stochastic.gridded.xǁStatesAtǁrms__mutmut_60":
        "uppercase einsum labels: the same contraction",
    # full run of stochastic/propagation.py (2026-12-25), classified
    "errbudget.stochastic.propagation.x__uniform_runs__mutmut_2":
        "`dts.size <= MIN_UNIFORM_RUN`: a grid of exactly 32 equal steps is propagated step by step (per-step QR) "
        "instead of as one run (cost only); propagate's means, covariances, final state mean and covariance on 10 "
        "grids (uniform from dt and from 0, exactly 32 and 33 steps, 0.5 s steps, irregular ends, two runs) for 9 "
        "systems (the paper models' noisy sources, random 3- and 60-state ones) agree with the original to 2.1e-15 of "
        "each peak",
    "errbudget.stochastic.propagation.x__uniform_runs__mutmut_13":
        "the first run starts at index 1, not 0: that point takes the per-step QR, the same exact recursion (cost "
        "only); propagate's means, covariances, final state mean and covariance on 10 grids (uniform from dt and from "
        "0, exactly 32 and 33 steps, 0.5 s steps, irregular ends, two runs) for 9 systems (the paper models' noisy "
        "sources, random 3- and 60-state ones) agree to 2.2e-15 of each peak",
    "errbudget.stochastic.propagation.x__uniform_runs__mutmut_25":
        "4n + 1 for 3n + 1 in the memory bound: a long run is cut into shorter pieces, each within MAX_RUN_NUMBERS "
        "(cost only); propagate's means, covariances, final state mean and covariance on 10 grids (uniform from dt "
        "and from 0, exactly 32 and 33 steps, 0.5 s steps, irregular ends, two runs) for 9 systems (the paper models' "
        "noisy sources, random 3- and 60-state ones) agree to 2.7e-15 of each peak (60 states: pieces of 276, not "
        "368)",
    "errbudget.stochastic.propagation.x__uniform_runs__mutmut_26":
        "3n + 2 for 3n + 1 in the memory bound: slightly shorter pieces (cost only); propagate's means, covariances, "
        "final state mean and covariance on 10 grids (uniform from dt and from 0, exactly 32 and 33 steps, 0.5 s "
        "steps, irregular ends, two runs) for 9 systems (the paper models' noisy sources, random 3- and 60-state "
        "ones) agree to 1.7e-15 of each peak",
    "errbudget.stochastic.propagation.x__uniform_runs__mutmut_31":
        "`or` for `and`: the inner test (c = a first, piece >= MIN_UNIFORM_RUN) already refuses a run shorter than "
        "MIN_UNIFORM_RUN, and a run of zero steps is one long (only dts[0] can be 0: propagate's check_times makes "
        "the times strictly increasing); the same dict on every grid checked, outputs bit for bit",
    "errbudget.stochastic.propagation.x__uniform_runs__mutmut_32":
        "`b + a >= MIN_UNIFORM_RUN` for `b - a`: b - a >= 32 implies b + a >= 32, and the inner length test refuses "
        "the rest; the same dict on every grid checked, outputs bit for bit",
    "errbudget.stochastic.propagation.x__uniform_runs__mutmut_33":
        "`b - a > MIN_UNIFORM_RUN`: a run of exactly 32 steps is propagated step by step (cost only); propagate's "
        "means, covariances, final state mean and covariance on 10 grids (uniform from dt and from 0, exactly 32 and "
        "33 steps, 0.5 s steps, irregular ends, two runs) for 9 systems (the paper models' noisy sources, random 3- "
        "and 60-state ones) agree to 2.1e-15 of each peak",
    "errbudget.stochastic.propagation.x__uniform_runs__mutmut_34":
        "`dts[a] >= 0`: a run of zero steps is one long (only dts[0] can be 0), refused by the inner length test; the "
        "same dict on every grid checked, outputs bit for bit",
    "errbudget.stochastic.propagation.x__uniform_runs__mutmut_35":
        "`dts[a] > 1`: runs of steps <= 1 s are propagated step by step (cost only); propagate's means, covariances, "
        "final state mean and covariance on 10 grids (uniform from dt and from 0, exactly 32 and 33 steps, 0.5 s "
        "steps, irregular ends, two runs) for 9 systems (the paper models' noisy sources, random 3- and 60-state "
        "ones) agree to 1.6e-14 of each peak, 2.1e-13 on the 0.5 s grid of type2-paper's gyro drifts up to 150 s, "
        "where the variance (4e-16 rad^2) is itself a cancellation: both paths are 4e-14 to 1e-10 off the 40-digit "
        "mpmath reference of test_propagation_robust, their difference within that",
    "errbudget.stochastic.propagation.x__uniform_runs__mutmut_39":
        "`range(b, piece)`: every c >= b gives a length <= 0, so no runs at all and the whole grid takes the per-step "
        "QR (cost only: the fast path is off); propagate's means, covariances, final state mean and covariance on 10 "
        "grids (uniform from dt and from 0, exactly 32 and 33 steps, 0.5 s steps, irregular ends, two runs) for 9 "
        "systems (the paper models' noisy sources, random 3- and 60-state ones) agree to 1.6e-14 of each peak, "
        "2.1e-13 on the 0.5 s grid of type2-paper's gyro drifts (as for _uniform_runs #35: both paths equally far "
        "from mpmath)",
    "errbudget.stochastic.propagation.x__uniform_runs__mutmut_40":
        "`range(a, piece)`: extra overlapping keys that propagate never lands on (it jumps a run's length), the rest "
        "of a run longer than a piece and runs starting at or after `piece` step by step (cost only, and a loop of up "
        "to `piece` iterations); propagate's means, covariances, final state mean and covariance on 10 grids (uniform "
        "from dt and from 0, exactly 32 and 33 steps, 0.5 s steps, irregular ends, two runs) for 9 systems (the paper "
        "models' noisy sources, random 3- and 60-state ones) agree to 4.8e-15 of each peak",
    "errbudget.stochastic.propagation.x__uniform_runs__mutmut_41":
        "`range(a, b)` (step 1): keys at every index, but propagate lands only on a, a + piece, ... (it jumps a run's "
        "length), whose lengths are the original's; outputs bit for bit on every grid checked",
    "errbudget.stochastic.propagation.x__uniform_runs__mutmut_42":
        "`min(b, c + piece) + c` for `- c`: the remainder (< 32 steps) of a run longer than a piece is propagated as "
        "a short run instead of step by step (cost only); propagate's means, covariances, final state mean and "
        "covariance on 10 grids (uniform from dt and from 0, exactly 32 and 33 steps, 0.5 s steps, irregular ends, "
        "two runs) for 9 systems (the paper models' noisy sources, random 3- and 60-state ones) agree to 1.7e-15 of "
        "each peak",
    "errbudget.stochastic.propagation.x_propagate_uniform__mutmut_58":
        "uppercase einsum labels: the same subscripts",
    "errbudget.stochastic.propagation.x_propagate_uniform__mutmut_68":
        "uppercase einsum labels: the same subscripts",
    "errbudget.stochastic.propagation.x_propagate_uniform__mutmut_104":
        "`np.full((n, 2), nan)` for `(n, 1)`: _check_finite reads that z only through np.all(np.isfinite(z)), False "
        "for either, so the same first bad time and message",
    "errbudget.stochastic.propagation.x_propagate_uniform__mutmut_122":
        "`reshape(n, -2)` for `-1`: numpy (2.4.6 here) takes any negative size as the one unknown dimension, the same "
        "shape also for zero noise columns and zero live steps (checked)",
    # seed 30, stochastic/
    "errbudget.stochastic.propagation.x_propagate__mutmut_2":
        "the default label `what` uppercased: it reaches only the messages of NumericalError/InputError (propagate, "
        "discrete_step's psd_factor, check_stable_for_noise, _check_finite), never a memo key or a number: " + _TEXT,
    "errbudget.stochastic.propagation.x_propagate__mutmut_41":
        "`reshape(n, -2)` for `-1` on p0_factor: numpy (2.4.6 here) takes any negative size as the one unknown "
        "dimension; the same shape and bytes, or the same ValueError and message, on 11 factors checked "
        "((n,), (n, 0), (n, r), flat n r, wrong sizes, n = 0, a scalar, a nested list)",
    "errbudget.stochastic.sources.x_augment__mutmut_91":
        "`d.reshape(-2, 1)` for `(-1, 1)`: numpy takes any negative size as the one unknown dimension, the same "
        "(p, 1) column for p = 0, 1, 3, 5 (checked)",
    "errbudget.stochastic.sources.x_check_source__mutmut_17":
        "the list of accepted kinds in the message of a refused equatorial pair: " + _TEXT + " (the type, "
        "ModelError, and the field, sources.kind, stay)",
    # seed 30, plant/
    "errbudget.plant.voyage.x_check_legs__mutmut_7":
        "the per-leg model's extra keeps only `legs` (not the other sections) before its `motion` is set to the "
        "leg's: that model goes only to build_plant, which reads extra only through motion_of, and motion_of takes "
        "extra['motion'] first (a Motion in both); the same plants, bit for bit, and the same refusals (checked: "
        "96 legs of 2 mechanisations x 4 latitudes x 3 voyages, with and without a g-sensitive source, 24 refused)",
    # seed 30, stochastic/ (discretize.py, expm.py, psd.py)
    "errbudget.stochastic.expm.x_expm_many__mutmut_28":
        "the non-finite refusal's message upper-cased (still naming expm_many, the same ValueError): " + _TEXT,
    "errbudget.stochastic.psd.x_psd_factors__mutmut_72":
        "`easy = None` (np.flatnonzero(None) is empty): every matrix is handed to psd_factor, which takes the same "
        "steps as the batched path (the same eigh, tolerance and kept eigenvalues) and gives the same factor; "
        "psd_factors and [psd_factor(m) for m in stack] bit-identical (factors, shapes, refusal messages) on 3300 "
        "stacks, 14625 matrices (random PSD, ranks 1..n, n <= 12, diagonals 1e-12..1e8, rounding asymmetry and "
        "negatives, Q_d of discretize_many), at least 12936 of them on the batched path",
    "errbudget.stochastic.psd.x_psd_factors__mutmut_155":
        "`out[i] = None` on the batched path: that matrix is handed to psd_factor, the same factor; checked as "
        "psd_factors__mutmut_72 (bit-identical on 14625 matrices)",
    # seed 31, stochastic/
    "errbudget.stochastic.psd.x_psd_factor__mutmut_16":
        "`n = q.shape[1]` for `shape[0]`: the line above refuses (InputError) any q that is not 2-D with "
        "shape[0] == shape[1], so the same n",
    "errbudget.stochastic.psd.x_psd_tolerance__mutmut_12":
        "`m.shape[1]` for `shape[0]`: documented for a symmetric matrix (so square, the same n), and its one "
        "library caller, psd_factor, passes it only a square matrix (it refuses any other shape first); only a "
        "non-square or 1-D argument, outside that contract, would tell them apart",
    "errbudget.stochastic.gridded.xǁ_Groupǁ__init____mutmut_45":
        "`dtype=None` on c.h: the rows are only copied into _Group's float64 h, which casts as asarray(dtype=float) "
        "does; the same bytes (or the same exception) for float64/32/16, longdouble, int64 (2**60 + 1), uint8, bool, "
        "Fraction-object, complex and numeric-string h, rows [0, 1, 2], [2, 0], [1] (checked)",
    "errbudget.stochastic.propagation.x_check_stable_for_noise__mutmut_10":
        "the memo is never read (`STABLE.get(None)`): the verdict is recomputed by unstable_pole on the same bytes "
        "and allowance (the same result; an unstable f is never stored anyway), and put() of a held key moves it "
        "to the end as get() did, so STABLE holds the same keys in the same order; the same verdicts, messages and "
        "STABLE.keys() on 3000 calls (n = 0..8, poles within 1e-10 of the allowance, a 50-item memo that evicts)",
    "errbudget.stochastic.sources.x_check_noise_stability__mutmut_20":
        "the advice in the unstable-source refusal upper-cased: " + _TEXT + " (the type, ModelError, the pole and "
        "the field, sources.NAME, stay)",
    "errbudget.stochastic.sources.xǁSourceSystemǁinitial_factor__mutmut_1":
        "the default label `what` (\"initial covariance\") wrapped in XX: it reaches only psd_factor's messages "
        "(InputError/NumericalError), never a number: " + _TEXT,
    # seed 31, plant/
    "errbudget.plant.singleaxis.x__check_loop__mutmut_15":
        "the unstable Schuler loop's message upper-cased after the pole (the pole's numbers, the ModelError and "
        "its field, tuning, stay): " + _TEXT,
    "errbudget.plant.threeaxis.x__plant__mutmut_250":
        "`a[np.ix_(c_idx, )]` for `a[np.ix_(c_idx, range(n))]`: one index array selects the same three whole "
        "rows (3, n) that the open mesh with every column does, and `-=` writes them back the same; a, b, c, d, "
        "angle_c, angle_d bit-identical on 144 plants (type1-3axis and type2-3axis, sphere and wgs84, 4 "
        "latitudes, 3 motions, lag 0 / 0.5 s, J_P 0 / 0.05, with a g-sensitive source)",
    # seed 31, filtering/
    "errbudget.filtering.window.x__total_part__mutmut_19":
        "`sum(det)` for `sum(det, np.zeros(n))`: every mean is build_system's float64 (n,) array, and 0 + x is "
        "0.0 + x elementwise, as zeros(n) + x (-0.0 -> +0.0 in both, NaN/inf alike), the same dtype and shape; "
        "the same columns and bit-identical FilterWindowPeaks on 48 window searches (6 models with 1-3 "
        "deterministic sources, cancelling, zero and -0 values, a three-axis horizontal CEP50/CEP95/2DRMS; rates, "
        "per-source rows)",
    # seed 31, engine/budget.py, engine/horizontal.py and filtering/
    "errbudget.engine.budget.x_response_rows__mutmut_29":
        "`plant.a.shape[1]` for `shape[0]`: LinearPlant.__post_init__ refuses an `a` not of shape (n, n) and the "
        "dataclass is frozen, so the same n (the budget of test_filter_window.SHIP, its deterministic and "
        "random-constant rows, bit-identical)",
    "errbudget.engine.horizontal.x__ellipse__mutmut_13":
        "`reshape(-2, 2, 2)` for `reshape(-1, 2, 2)`: numpy takes any negative entry as the one unknown dimension "
        "(shape.c _fix_unknown_dimension tests `< 0`), and cov2 is already checked (2, 2) or (T, 2, 2), T >= 0; "
        "error_ellipse bit-identical on 200 stacks of T = 0..17 (rank one, zero) and single (2, 2)s, and "
        "horizontal_statistics of the SHIP budget (test_filter_window)",
    "errbudget.engine.horizontal.x_statistic_bounds__mutmut_21":
        "`reshape(-2, 2, 2)` for `reshape(-1, 2, 2)`, after _decompose checked cov2: as _ellipse__mutmut_13; "
        "statistic_bounds bit-identical for CEP50/CEP95/2DRMS on the same 200 stacks with random offsets",
    "errbudget.filtering.closedloop.x_closed_loop__mutmut_156":
        "a fix series' row propagated with `noisy=None` for `()`: _propagate hands noisy only to walk, which reads "
        "it only as `if noisy` (both falsy: no process noise); closed_loop rows and total bit-identical on 2 setups",
    # seed 31, plant/
    "errbudget.plant.lti.x_matrix_balance__mutmut_129":
        "`scale[i] >= 1` for `> 1` in the overflow guard: differs only at scale[i] = 1, where the guard's last "
        "test 1 >= SFMAX1 / f = 2^970 / f needs f >= 2^970, but the scale-up loop stops once f reaches "
        "SFMAX2 = 2^969 (f is an exact power of 2, at most 2^969); bit-identical results and refusals on 58815 "
        "random matrices (n <= 4, entries 2^-1074..2^1023 and up to 1.6e308, zeros)",
    "errbudget.plant.lti.x_matrix_balance__mutmut_9":
        "the non-finite refusal's message wrapped in XX (still naming matrix_balance, the same ValueError): " + _TEXT,
    # seed 31, filtering/
    "errbudget.filtering.montecarlo.x_simulate_filter__mutmut_132":
        "`what=\"design filter\"` dropped on the design's discrete_step (default \"propagation\"): only its .phi is "
        "read, and `what` only enters the message of psd_factor's refusal of that step's Q_d (a NumericalError, "
        "no field; the memo's key has no `what`): " + _TEXT,
    "errbudget.filtering.run.x_filter_setup__mutmut_126":
        "the truth's stability check's label upper-cased (\"TRUTH MODEL\"): it only enters the NumericalError's "
        "message (no field; the STABLE memo's key is F and the allowance): " + _TEXT,
    "errbudget.filtering.run.x_filter_setup__mutmut_79":
        "`design_model is not None` for `is None` in a voyage's same-plant flag: the flag only decides which "
        "plant states state_map's T matches, and the closed loop in [x_t, x^ - T x_t] is exact for any T (as "
        "system.x_state_map__mutmut_5). Without a design file the flag is the same (the voyage systems keep "
        "every plant state with the truth's F, so _same_system is True; checked with 6 omit sets); with one, "
        "T changes when the plants differ: run_filter's actual RMS agrees to 3.5e-13 relative and the believed "
        "bit for bit on those 12 cases (a design of another voyage, of none, of a frozen [motion], the voyage "
        "itself over a still truth; fixes of 10 m, 1 mm, 1 m; bit-identical on the 12 where T is the same), "
        "rows differ only where a row is ~1e-12 of its own peak: rounding-equivalent, not bit for bit",
    # seed 31, alignment/
    "errbudget.alignment.x_budget_initial_condition__mutmut_16":
        "the field of an unreachable refusal: a single-axis model takes the other branch, an unknown "
        "mechanisation is refused by build_plant first (field mechanisation), and every three-axis plant "
        "(threeaxis.build_plant, its g-drift channels added by with_inputs) has c_x, c_y, c_z among its states",
    "errbudget.alignment.x_missing_values__mutmut_4":
        _TEXT + " (as missing_values__mutmut_16: the markdown keeps the clause, only its 'none: ' prefix stays)",
    "errbudget.stochastic.discretize.x_discretize_many__mutmut_178":
        "`if (ks.size) or True`: the loop is reached only with count > 0 (count == 0 or n == 0 returned before) "
        "and ks = k[order] has count entries (k broadcasts norm, shape (count,), with dt, shape (count,) or (1,); "
        "a dt of another size raises before, in the broadcast or in the assignment into aug: checked with dt of "
        "sizes 0, 1 and 3 for 1 and 2 items), so ks.size is never 0 and the mutant's branch is the original's",
    "errbudget.stochastic.expm.x_expm__mutmut_25":
        "the non-finite refusal's message upper-cased (still naming expm, the same ValueError): " + _TEXT,
    # seed 32, filtering/
    "errbudget.filtering.closedloop.x__propagate_var__mutmut_155":
        "`compress_factor(z, keep=0)` -> `compress_factor(z)`: its signature is `(s, *, keep: int = 0)`, so the "
        "same call",
    "errbudget.filtering.closedloop.xǁLoopǁprime__mutmut_131":
        "the batched noise factor cached as None: its only reader, Loop.noise, takes a None hit as a miss and "
        "builds the factor itself (discrete_step per source, the same Q_d of the same W), so only the rounding "
        "of the factor changes; run_filter(total_only=True) with a design file (the batched discretisation, "
        "not reuse_design) agrees to 3.9e-15 relative on 18 cases (6 truth/design pairs with white, random-walk "
        "and Gauss-Markov noise, 3 fix series and grids), 7 of them bit for bit",
    "errbudget.filtering.interval.x_longest_interval__mutmut_63":
        "`exact and f_a <= 0` for `< 0`: differs only at f_a == 0 (NaN fails both; a NaN covariance is a "
        "NumericalError first), where brentq(excess, a, b) returns a itself (scipy's C brentq returns xpre when "
        "f(xpre) == 0; f(b) > 0, b never took a value with excess <= 0): the same float; longest_interval with "
        "exact=True and the limit set to a trial's own peak (f_a exactly 0.0) bit-identical on 9 cases",
    "errbudget.filtering.run.x_filtered_budget__mutmut_23":
        "`dtype=None` for `dtype=int` on the record indices: empty times are refused by run_filter's check_times "
        "first (InputError, field times), and a non-empty list of Python ints (enumerate's) is int64 either way",
    # seed 32, plant/
    "errbudget.plant.threeaxis.x__plant__mutmut_414":
        "`torque_u[pendulum_torque_k] = 1.0` for `+= 1.0`: the entry is exactly 0.0 before (torque_u = m h r xu[row]; "
        "du's pendulum_torque columns are never written, so eu = -kappa du is 0 there, and xu and wgs84_corrections' "
        "dxu are linear in eu); a, b, c, d, angle_c, angle_d bit-identical (tobytes) on 400 random plants (both "
        "mechanisations, sphere and wgs84, lag 0 and > 0, mistuning, J_P 1e-3..200, Omega 0..2e-4, moving and at rest)",
    # seed 32, alignment/
    "errbudget.alignment.classical.x_propagate_sd__mutmut_37":
        "`np.all(dts[1:] == dts[2])` for `== dts[1]`: reached only with times.size >= MIN_UNIFORM_RUN = 32, so "
        "dts[1] and dts[2] are both members of dts[1:], and all entries equal one member iff all are equal (float "
        "== is transitive but for NaN, and a NaN anywhere in dts[1:] makes both False); the whole condition agrees "
        "on 200000 step arrays with 0, -0, NaN, inf, negative entries, and propagate_sd bit-identical on 11 grids "
        "(uniform from 0 or dt, 31 points, one step off at index 1, 2 or last, jitter, NaN, inf)",
    "errbudget.alignment.kalman.x_kalman_alignment__mutmut_29":
        "`np.diagonal(hist[:, :4, :3])` for `hist[:, :3, :3]`: the diagonal of a (4, 3) block (or of the 3x3 "
        "one when there is no bias state, n = 3) is the same three entries [i, i], i < 3; kalman_alignment "
        "bit-identical on 12 runs (6 models, none to 8 bias states, with and without a given p0)",
    # seed 32, stochastic/ (misc)
    "errbudget.stochastic.discretize.x_discretize__mutmut_12":
        "`n = a.shape[1]` for `shape[0]`: documented for an a of shape (n, n), where the two are the same n "
        "(phi, qd bit-identical on 2000 random square a, n = 0..4, noisy or not, dt -1..30 s, refusals alike), and "
        "every library caller passes a square one (propagation.uncached_step via discrete_step, "
        "filtering.design.design_step and Discretizer with a SourceSystem's or a filter's F, alignment.kalman's "
        "a = zeros((n, n))); only a non-square a, outside that contract and refused by no one, tells them apart "
        "(at dt = 0 the identity of the other size; at dt > 0 the same numpy ValueError of _short_step, which "
        "takes its own n = a.shape[0], except the degenerate (k, 0) / (0, k) shapes)",
    "errbudget.stochastic.propagation.x_uncached_step__mutmut_12":
        "`np.asarray(w)` without dtype=float: discretize casts w to float64 itself, so phi and qd are the same, "
        "and np.any(w) on the uncast array differs from it on the float64 one only for a W nonzero but rounding "
        "to 0.0 (a Decimal or Fraction of 1e-400, a longdouble of 1e-4000), whose qd is then zero, and "
        "psd_factor of a zero matrix is zeros((n, 0)), the other branch's; phi, qd, qd_factor bit-identical "
        "(and the same exceptions) on 6300 cases (n = 1..3, dt 0..7 s, W as float64/32/16, longdouble, int64, "
        "int lists, uint8, bool, 2**70 ints, Fraction, Decimal, tiny Decimal/Fraction/longdouble, sNaN, 10**400, "
        "zeros, -0.0, numeric strings); its one library caller, discrete_step, hands it float64 already; only a "
        "list of Python complex numbers (a TypeError, against a ComplexWarning) tells them apart, outside the "
        "real intensity of the contract",
    # seed 32, filtering/ (lead)
    "errbudget.filtering.closedloop.xǁLoopǁtransition__mutmut_1":
        "the memo read of the closed-loop transition disabled (`m = None`): the same Phi is computed again from "
        "the same stage matrices and dt by the same deterministic code (discrete_step's noise-free phi, "
        "_closed_loop_phi); `filter type2-3axis --fix 'north,east 30 m every 30 min' --every 10min --until 6h "
        "--format csv` byte-identical (1584 rows) with the mutant applied",
    # seed 32, stochastic/ (lead)
    "errbudget.stochastic.sources.x_reachable_states__mutmut_2":
        "`n = a.shape[1]` for `a.shape[0]`: n is read only as `if n` (an empty index for no states), and every "
        "caller passes a square a (LinearPlant refuses a non-square a; voyage_keep sums square a's and jumps), "
        "whose two sizes are equal",
    # seed 32, plant/ (2)
    "errbudget.plant.voyage.x_segment_plant__mutmut_30":
        "a segment's D keeps its own plant's (d not replaced by C x0 of the voyage's x0): C reads only lat, east "
        "and c_z, and x0 = tilt_states differs between segments only in its s (and lag) rows (c0 x omega), its "
        "lat and east rows being 0 and its c rows the unit tilt, so both are cmat @ x0 of the same c rows; "
        "segments, and voyage_pieces' a, b, c, d, angle_d and jumps, bit-identical (tobytes) on 291 random "
        "voyages (1-3 legs, open or not, both mechanisations, sphere and wgs84, lag 0 and 0.5 s, a g-sensitive "
        "source, 3 latitude steps; 3047 segment plants, x0 off the segment's own by up to 7e-6 rad/s)",
    "errbudget.plant.voyage.x_segments__mutmut_95":
        "an open leg's `pieces = max(2, ...)` for `max(1, ...)`: as x_segments__mutmut_100, there pieces only "
        "bounds count = min(pieces, max(1, N)) with the same N = ceil(reach/step (1 - 4 eps)), reach = length "
        "(so min(max(2, N), max(1, N)) = max(1, N)), and the `k + 1 == pieces` test is for a leg with a duration; "
        "the same 291 random voyages' segments and pieces bit-identical",
    # full run, alignment/__init__.py and kalman.py
    "errbudget.alignment.kalman.x_bias_limits__mutmut_29":
        "a drift's east component cubed for squared: the component is a column of gyro_axes, the identity or "
        "polar_axes, whose east row is exactly (0, 1, 0) (kinematics.polar_axes): 0**3 == 0**2, 1**3 == 1**2",
    "errbudget.alignment.kalman.x_filter_model__mutmut_41":
        "`\"xyz\".rindex(c)` for `.index(c)` of one character of \"xyz\": each occurs once, the same index",
    "errbudget.alignment.kalman.x_kalman_alignment__mutmut_30":
        "the SDs from the diagonal of hist[:, :3, :4] for hist[:, :3, :3]: np.diagonal of a 3x4 block has the"
        " same 3 entries (0,0), (1,1), (2,2)",
    "errbudget.alignment.kalman.x_make_filter__mutmut_15":
        "the filter's estimate zeros (n, 2) for (n, 1): filterpy's update reshapes z to a column, y = z - H x"
        " broadcasts to two equal columns and x keeps two equal columns; only kf.x[:, 0] and kf.y[:, 0] are "
        "read (covariance_history, simulate) and P, S do not involve x; simulate's truth, estimate, "
        "covariance, innovations and S bit-identical (tobytes) for type2-3axis and type1-3axis (seed 3) and a"
        " given x0",
    "errbudget.alignment.kalman.x_simulate__mutmut_20":
        "a given x0 as np.asarray(x0) for np.asarray(x0, dtype=float): a real numeric x0 is stored into the "
        "float64 truth row (the same cast) and phi @ x0 promotes it to float64 as the cast would; a run from "
        "an integer-list x0 bit-identical (tobytes)",
    "errbudget.alignment.kalman.x_simulate__mutmut_22":
        "`np.asarray(x0, )` (dtype dropped): the same call as x_simulate__mutmut_20 (dtype None), the same "
        "reason",
    "errbudget.alignment.kalman.x_simulate__mutmut_68":
        "kf.update(z.reshape(2,)) for z.reshape(2, 1): filterpy's update reshapes z with reshape_z(z, dim_z, "
        "x.ndim) to the column (2, 1) before use; runs bit-identical (tobytes) as for "
        "x_make_filter__mutmut_15",
    "errbudget.alignment.kalman.xǁSimulatedRunǁnees__mutmut_12":
        "einsum subscripts \"KI,KIJ,KJ->K\" for \"ki,kij,kj->k\": upper-case letters are labels as lower-case "
        "ones, the same contraction",
    "errbudget.alignment.kalman.xǁSimulatedRunǁnis__mutmut_11":
        "einsum subscripts upper-cased, as xǁSimulatedRunǁnees__mutmut_12",
    "errbudget.alignment.x_initial_misalignment_covariance__mutmut_3":
        "kalman_alignment(model, None) for (model, config_of(model)): kalman_alignment's `cfg or "
        "config_of(model)` makes the same config",
    "errbudget.alignment.x_initial_misalignment_covariance__mutmut_5":
        "kalman_alignment(model) (cfg dropped): its default None, as "
        "x_initial_misalignment_covariance__mutmut_3",
    "errbudget.alignment.x_initial_state_covariance__mutmut_5":
        "filter_model(model, None) for (model, cfg) with cfg = config_of(model): filter_model's `cfg or "
        "config_of(model)` makes the same config",
    "errbudget.alignment.x_initial_state_covariance__mutmut_7":
        "filter_model(model) (cfg dropped): its default None, as x_initial_state_covariance__mutmut_5",
    "errbudget.alignment.x_initial_state_covariance__mutmut_33":
        "p / outer(sign, sign) for p * outer(...): every sign is +-1.0, and x / 1 == x * 1, x / -1 == x * -1 "
        "exactly in IEEE arithmetic",
    "errbudget.alignment.x_missing_values__mutmut_25":
        "settle None for \"\" (a settled loop): it is read only in `settle or ...` and the final `if v` filter,"
        " where None and \"\" are both false",
    "errbudget.alignment.x_missing_values__mutmut_27":
        "kal None for \"\" (a finite Kalman time): read only in `settle or kal or ...` and the `if v` filter, "
        "where None and \"\" are both false",
    "errbudget.alignment.x_run_alignment__mutmut_52":
        "measurement_sds(model, None) for (model, cfg): cfg is config_of(model) with at most its duration "
        "replaced, and measurement_sds reads only coarse_window, measurement_interval and pickoff_noise_sd",
    "errbudget.alignment.x_run_alignment__mutmut_54":
        "measurement_sds(model) (cfg dropped): its default None, as x_run_alignment__mutmut_52",
    "errbudget.alignment.x_run_alignment__mutmut_67":
        "the nominal gravity direction (0, 0, 2) for (0, 0, 1): coarse_alignment uses the measured directions"
        " only through gtsam.Unit3, sign tests (reversed_fit) and triad/direction_covariance, which "
        "normalise; the coarse result (rotation, covariance, yaw) bit-identical (tobytes) for type2-3axis and"
        " type1-3axis",
    "errbudget.alignment.x_run_alignment__mutmut_68":
        "the nominal Earth rate direction / Omega for * Omega: its length only, as x_run_alignment__mutmut_67"
        " (normalised wherever used); the coarse results bit-identical on the same two models",
    "errbudget.alignment.x_run_alignment__mutmut_94":
        "the simulation's filter_model(model, None) for (model, cfg): cfg differs from config_of(model) at "
        "most in duration, which filter_model does not read (measurement_interval, pickoff_noise_sd, the "
        "initial SDs); the steps are passed as cfg.steps",
    "errbudget.alignment.x_run_alignment__mutmut_96":
        "filter_model(model) (cfg dropped): its default None, as x_run_alignment__mutmut_94",
    "errbudget.alignment.x_run_alignment__mutmut_98":
        "`cla.stable or isfinite(steady_az)` for `and`: classical_loop returns steady_sd_rad = (nan, nan, "
        "nan) when not stable and sqrt of a sum of squares of finite responses when stable, so the two are "
        "true together (they could differ only on an overflow to inf of that sum)",
    # full run, alignment/classical.py
    "errbudget.alignment.classical.x_augmented_system__mutmut_66":
        "`W[:5, :5] = ...` for `+=` on the white drift: W is np.zeros and its loop block is written nowhere "
        "before that line (the bias loop writes only W[5 + k, 5 + k]), so the sum adds to exact zeros; "
        "bit-identical (tobytes) with the mutant applied on 3615 outputs: propagate_sd of 40 random systems (1-5 "
        "states, with and without noise, some unstable) on 224 grids (3-100 points, uniform from 0 and from dt, "
        "the third or last step off, 0.4 ns jitter, a repeated time, a longer first step; given as float, float32"
        " and int lists), and classical_loop (two horizons) and augmented_system (four `only`) of 10 models (type"
        " 1 and 2, exact and report, Gauss-Markov and random-walk biases, white noise, an unstable loop)",
    "errbudget.alignment.classical.x_classical_loop__mutmut_169":
        "`[-1]` -> `[+1]` on propagate_sd over `end = [0.0, cfg.duration]` for the white noises: two rows, so row"
        " 1 is the last (as seed-27 x_classical_loop__mutmut_126 for the biases); bit-identical (tobytes) with "
        "the mutant applied on 3615 outputs: propagate_sd of 40 random systems (1-5 states, with and without "
        "noise, some unstable) on 224 grids (3-100 points, uniform from 0 and from dt, the third or last step "
        "off, 0.4 ns jitter, a repeated time, a longer first step; given as float, float32 and int lists), and "
        "classical_loop (two horizons) and augmented_system (four `only`) of 10 models (type 1 and 2, exact and "
        "report, Gauss-Markov and random-walk biases, white noise, an unstable loop)",
    "errbudget.alignment.classical.x_classical_loop__mutmut_214":
        "`* v_probe` for `/ v_probe` with v_probe = 1.0: x * 1.0 and x / 1.0 are x exactly; bit-identical "
        "(tobytes) with the mutant applied on 3615 outputs: propagate_sd of 40 random systems (1-5 states, with "
        "and without noise, some unstable) on 224 grids (3-100 points, uniform from 0 and from dt, the third or "
        "last step off, 0.4 ns jitter, a repeated time, a longer first step; given as float, float32 and int "
        "lists), and classical_loop (two horizons) and augmented_system (four `only`) of 10 models (type 1 and 2,"
        " exact and report, Gauss-Markov and random-walk biases, white noise, an unstable loop)",
    "errbudget.alignment.classical.x_classical_loop__mutmut_223":
        "`or True` on `np.any(np.isfinite(tcs))`: reached only when stable, where every pole has Re p < -1e-9 "
        "scale (scale >= |p| > 0), so every 1/|Re p| is finite and the test is True already; bit-identical "
        "(tobytes) with the mutant applied on 3615 outputs: propagate_sd of 40 random systems (1-5 states, with "
        "and without noise, some unstable) on 224 grids (3-100 points, uniform from 0 and from dt, the third or "
        "last step off, 0.4 ns jitter, a repeated time, a longer first step; given as float, float32 and int "
        "lists), and classical_loop (two horizons) and augmented_system (four `only`) of 10 models (type 1 and 2,"
        " exact and report, Gauss-Markov and random-walk biases, white noise, an unstable loop)",
    "errbudget.alignment.classical.x_propagate_sd__mutmut_31":
        "`dts[2] > 0` for `dts[1] > 0`: times.size >= MIN_UNIFORM_RUN = 32, and the conjunction also needs "
        "np.all(dts[1:] == dts[1]), so dts[2] == dts[1] whenever it can be True (a NaN makes both False); "
        "bit-identical (tobytes) with the mutant applied on 3615 outputs: propagate_sd of 40 random systems (1-5 "
        "states, with and without noise, some unstable) on 224 grids (3-100 points, uniform from 0 and from dt, "
        "the third or last step off, 0.4 ns jitter, a repeated time, a longer first step; given as float, float32"
        " and int lists), and classical_loop (two horizons) and augmented_system (four `only`) of 10 models (type"
        " 1 and 2, exact and report, Gauss-Markov and random-walk biases, white noise, an unstable loop)",
    "errbudget.alignment.classical.x_propagate_sd__mutmut_35":
        "`np.all(dts[2:] == dts[1])` for `dts[1:]`: dts[1:] is dts[1] followed by dts[2:], and dts[1] == dts[1] "
        "unless NaN, which the preceding `dts[1] > 0` has already refused; the same 3615 outputs as "
        "x_augmented_system__mutmut_66 bit-identical with the mutant applied",
    "errbudget.alignment.classical.x_propagate_sd__mutmut_41":
        "`dts[0] in (0.0, dts[2])` for `dts[1]`: evaluated only after np.all(dts[1:] == dts[1]) is True, so "
        "dts[2] == dts[1] (times.size >= 32); bit-identical (tobytes) with the mutant applied on 3615 outputs: "
        "propagate_sd of 40 random systems (1-5 states, with and without noise, some unstable) on 224 grids "
        "(3-100 points, uniform from 0 and from dt, the third or last step off, 0.4 ns jitter, a repeated time, a"
        " longer first step; given as float, float32 and int lists), and classical_loop (two horizons) and "
        "augmented_system (four `only`) of 10 models (type 1 and 2, exact and report, Gauss-Markov and "
        "random-walk biases, white noise, an unstable loop)",
    "errbudget.alignment.classical.x_propagate_sd__mutmut_45":
        "`a.shape[1]` for `a.shape[0]`: a is square (n x n, as discrete_step requires); bit-identical (tobytes) "
        "with the mutant applied on 3615 outputs: propagate_sd of 40 random systems (1-5 states, with and without"
        " noise, some unstable) on 224 grids (3-100 points, uniform from 0 and from dt, the third or last step "
        "off, 0.4 ns jitter, a repeated time, a longer first step; given as float, float32 and int lists), and "
        "classical_loop (two horizons) and augmented_system (four `only`) of 10 models (type 1 and 2, exact and "
        "report, Gauss-Markov and random-walk biases, white noise, an unstable loop)",
    "errbudget.alignment.classical.x_propagate_sd__mutmut_63":
        "`np.eye(a.shape[1])` for `a.shape[0]`: a is square; bit-identical (tobytes) with the mutant applied on "
        "3615 outputs: propagate_sd of 40 random systems (1-5 states, with and without noise, some unstable) on "
        "224 grids (3-100 points, uniform from 0 and from dt, the third or last step off, 0.4 ns jitter, a "
        "repeated time, a longer first step; given as float, float32 and int lists), and classical_loop (two "
        "horizons) and augmented_system (four `only`) of 10 models (type 1 and 2, exact and report, Gauss-Markov "
        "and random-walk biases, white noise, an unstable loop)",
    "errbudget.alignment.classical.x_propagate_sd__mutmut_70":
        "einsum `TII->TI` for `tii->ti`: einsum labels are any letters, upper case included; the same diagonal; "
        "bit-identical (tobytes) with the mutant applied on 3615 outputs: propagate_sd of 40 random systems (1-5 "
        "states, with and without noise, some unstable) on 224 grids (3-100 points, uniform from 0 and from dt, "
        "the third or last step off, 0.4 ns jitter, a repeated time, a longer first step; given as float, float32"
        " and int lists), and classical_loop (two horizons) and augmented_system (four `only`) of 10 models (type"
        " 1 and 2, exact and report, Gauss-Markov and random-walk biases, white noise, an unstable loop)",
    "errbudget.alignment.classical.x_propagate_sd__mutmut_84":
        "`if dt >= 0` for `> 0`: a step of 0 s (the first time 0, a repeated time) is then discretised: "
        "discretize gives Phi = I and Q_d = 0 exactly, whose factor has no column, and factor_step returns "
        "I @ S = S exactly; the same 3615 outputs as x_augmented_system__mutmut_66 (every grid starts at 0, "
        "some repeat a time) bit-identical with the mutant applied",
}

KILLED = {1, 3, 24, -24, 152, 255, 36}        # test failure, pytest internal error, timeouts
SURVIVED = {0, 33, 5}                         # tests pass; no test covers the function


def mutant_names() -> list[str]:
    """Every generated mutant name (the keys of mutmut's ``.meta`` files), sorted."""
    names = []
    for meta in MUTANTS.rglob("*.py.meta"):
        names.extend(json.loads(meta.read_text())["exit_code_by_key"])
    return sorted(names)


RECORD = MUTANTS / "sample-results.json"


def results() -> dict[str, int | None]:
    """Exit code of every mutant run so far (None: not run): mutmut's, the sample's record over them."""
    out: dict[str, int | None] = {}
    for meta in MUTANTS.rglob("*.py.meta"):
        out.update(json.loads(meta.read_text())["exit_code_by_key"])
    if RECORD.exists():
        out.update(json.loads(RECORD.read_text()))
    return out


def record(names: list[str]) -> None:
    """Keep the verdicts of ``names`` as mutmut has them now (after a run of them) in :data:`RECORD`."""
    kept = json.loads(RECORD.read_text()) if RECORD.exists() else {}
    now: dict[str, int | None] = {}
    for meta in MUTANTS.rglob("*.py.meta"):
        now.update(json.loads(meta.read_text())["exit_code_by_key"])
    kept.update({n: now[n] for n in names if now.get(n) is not None})
    RECORD.write_text(json.dumps(kept, indent=0, sort_keys=True))


def package_of(name: str) -> str | None:
    for label, prefix in PACKAGES.items():
        if name.startswith(prefix):
            return label
    return None


def function_hashes(mutants: pathlib.Path) -> dict[str, str]:
    """mutmut's hash of every mutated function's source under ``mutants``, by ``module.function`` (the
    prefix of its mutant names)."""
    out = {}
    for meta in mutants.rglob("*.py.meta"):
        parts = meta.relative_to(mutants).with_suffix("").with_suffix("").parts
        module = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)   # a package's own functions
        for function, digest in json.loads(meta.read_text())["hash_by_function_name"].items():
            out[f"{module}.{function}"] = digest
    return out


def keep_kills_from(other: pathlib.Path) -> int:
    """Record the kills of the clone ``other`` for the functions whose source is the same here; returns how many."""
    ours, theirs = function_hashes(MUTANTS), function_hashes(other / "mutants")
    codes: dict[str, int | None] = {}
    for meta in (other / "mutants").rglob("*.py.meta"):
        codes.update(json.loads(meta.read_text())["exit_code_by_key"])
    recorded = other / "mutants" / RECORD.name
    if recorded.exists():
        codes.update(json.loads(recorded.read_text()))
    kept = json.loads(RECORD.read_text()) if RECORD.exists() else {}
    count = 0
    for name, code in codes.items():
        function = name.rsplit("__mutmut_", 1)[0]
        if code in KILLED and function in ours and ours[function] == theirs.get(function):
            kept[name] = code
            count += 1
    RECORD.write_text(json.dumps(kept, indent=0, sort_keys=True))
    return count


#: mutmut's hash of each equivalent's function when it was classified (``stamp`` writes it): mutmut numbers a
#: function's mutants in order, so an edit of the function can give an entry's name to another edit
STAMPS = ROOT / "benchmarks" / "equivalent_stamps.json"


def stamps() -> dict[str, str]:
    """The function hash each entry of :data:`EQUIVALENT` was classified on, by mutant name."""
    return json.loads(STAMPS.read_text()) if STAMPS.exists() else {}


def stale_equivalents(hashes: dict[str, str], stamped: dict[str, str]) -> list[str]:
    """The entries of :data:`EQUIVALENT` whose function is gone or has changed since it was stamped (or that
    have no stamp): their names may denote other edits now, so they are not left out of the score."""
    out = []
    for name in EQUIVALENT:
        function = name.rsplit("__mutmut_", 1)[0]
        if stamped.get(name) is None or hashes.get(function) != stamped[name]:
            out.append(name)
    return sorted(out)


def stamp(hashes: dict[str, str]) -> list[str]:
    """Stamp the entries of :data:`EQUIVALENT` that have no stamp with their function's hash now (after they
    were classified on this tree); drop the stamps of names no longer listed. Returns the names stamped."""
    stamped = {n: h for n, h in stamps().items() if n in EQUIVALENT}
    new = [n for n in EQUIVALENT if n not in stamped and n.rsplit("__mutmut_", 1)[0] in hashes]
    stamped.update({n: hashes[n.rsplit("__mutmut_", 1)[0]] for n in new})
    STAMPS.write_text(json.dumps(stamped, indent=0, sort_keys=True) + "\n")
    return sorted(new)


def equivalents_markdown() -> str:
    """:data:`EQUIVALENT` as the list of docs/testing.md ("Equivalent mutants of the samples"): by package,
    each name (without ``errbudget.``) and its reason, sorted."""
    lines = []
    for label in PACKAGES:
        names = sorted(n for n in EQUIVALENT if package_of(n) == label)
        if names:
            lines.append(f"* `{label}`:")
            lines += [f"  * `{n.removeprefix('errbudget.')}`: {EQUIVALENT[n]}" for n in names]
    return "\n".join(lines) + "\n"


def draw(names: list[str], seed: int, per_package: int, labels=None) -> dict[str, list[str]]:
    """``per_package`` names drawn uniformly without replacement from each package's sorted mutants (of
    ``labels``, in the order of :data:`PACKAGES`; all of them by default)."""
    rng = random.Random(seed)
    sample = {}
    for label in PACKAGES if labels is None else [p for p in PACKAGES if p in labels]:
        population = [n for n in names if package_of(n) == label]
        sample[label] = sorted(rng.sample(population, min(per_package, len(population))))
    return sample


def clopper_pearson(k: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Exact (Clopper-Pearson) interval of a binomial proportion k/n."""
    a = (1.0 - level) / 2.0
    lo = 0.0 if k == 0 else float(beta.ppf(a, k, n - k + 1))
    hi = 1.0 if k == n else float(beta.ppf(1.0 - a, k + 1, n - k))
    return lo, hi


def mutmut() -> list[str]:
    exe = shutil.which("mutmut")
    if exe is None:
        sys.exit("mutmut is not installed: pip install '.[mutation]'")
    return [exe]


def table(sample: dict[str, list[str]], codes: dict[str, int | None], equivalent_names=None) -> str:
    rows = ["| scope | mutants | sampled | killed | survived | equivalent | not run | score | 95 % interval |",
            "|---|--:|--:|--:|--:|--:|--:|--:|--:|"]
    population = mutant_names()
    survivors = []
    for label, names in sample.items():
        killed = survived = equivalent = not_run = 0
        for name in names:
            code = codes.get(name)
            if name in (EQUIVALENT if equivalent_names is None else equivalent_names):
                equivalent += 1
            elif code in KILLED:
                killed += 1
            elif code in SURVIVED:
                survived += 1
                survivors.append(name)
            else:
                not_run += 1
        n = killed + survived
        total = sum(1 for p in population if package_of(p) == label)
        score = f"{100.0 * killed / n:.0f} %" if n else "-"
        lo, hi = clopper_pearson(killed, n) if n else (0.0, 1.0)
        rows.append(f"| `{label}` | {total} | {len(names)} | {killed} | {survived} | {equivalent} | {not_run} "
                    f"| {score} | {100 * lo:.0f}-{100 * hi:.0f} % |")
    if survivors:
        rows.append("")
        rows.append("survived: " + " ".join(survivors))
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("action", choices=("run", "survivors", "resume", "report", "names", "equivalents", "full",
                                           "stamp"))
    parser.add_argument("--package", action="append", choices=tuple(PACKAGES),
                        help="a package to sample, or with full to run whole (repeat; all by default)")
    parser.add_argument("--keep-from", type=pathlib.Path, help="full: an earlier clone whose kills are kept")
    parser.add_argument("--seed", type=int, default=24)
    parser.add_argument("--per-package", type=int, default=60)
    parser.add_argument("--max-children", type=int, default=2)
    args = parser.parse_args(argv)
    if args.action == "equivalents":
        print(equivalents_markdown(), end="")
        return 0

    if not any(MUTANTS.rglob("*.py.meta")):
        # generate the mutants and make the stats run (once); one cheap mutant runs
        subprocess.run(mutmut() + ["run", "--max-children", "1", "errbudget.plant.channels.x_acts_on_axes__mutmut_1"],
                       cwd=ROOT, check=True, stdout=subprocess.DEVNULL)
    names = mutant_names()
    hashes = function_hashes(MUTANTS)
    if args.action == "stamp":
        for name in stamp(hashes):
            print(f"stamped {name}")
        return 0
    stale = stale_equivalents(hashes, stamps())
    if stale:
        print(f"{len(stale)} entries of EQUIVALENT are stale (their function changed since they were stamped, "
              f"or no stamp): counted as mutants, check each and `stamp` it: " + " ".join(stale), file=sys.stderr)
    equivalent = set(EQUIVALENT) - set(stale)
    if args.action == "full":
        labels = args.package or list(PACKAGES)
        whole = {label: [n for n in names if package_of(n) == label] for label in labels}
        if args.keep_from is not None:
            print(f"kept {keep_kills_from(args.keep_from)} kills of {args.keep_from}", file=sys.stderr)
        codes = results()
        to_run = [n for group in whole.values() for n in group
                  if n not in equivalent and codes.get(n) not in KILLED]
        if to_run:
            print(f"running {len(to_run)} mutants", file=sys.stderr)
            try:
                subprocess.run(mutmut() + ["run", "--max-children", str(args.max_children)] + to_run, cwd=ROOT)
            finally:
                record(to_run)
        print(table(whole, results(), equivalent))
        return 0
    sample = draw(names, args.seed, args.per_package, args.package)
    print(f"seed {args.seed}, {args.per_package} mutants drawn per package from {len(names)}", file=sys.stderr)
    chosen = [n for group in sample.values() for n in group]
    if args.action == "names":
        print("\n".join(chosen))
        return 0
    if not RECORD.exists():
        record(chosen)
    if args.action == "run":
        to_run = [n for n in chosen if n not in equivalent]
        RECORD.unlink(missing_ok=True)
    elif args.action in ("survivors", "resume"):
        codes = results()
        again = SURVIVED | ({None} if args.action == "resume" else set())
        to_run = [n for n in chosen if n not in equivalent and codes.get(n) in again]
    else:
        to_run = []
    if to_run:
        print(f"running {len(to_run)} mutants", file=sys.stderr)
        try:       # an interrupted run (Ctrl-C) keeps the verdicts it reached
            subprocess.run(mutmut() + ["run", "--max-children", str(args.max_children)] + to_run, cwd=ROOT)
        finally:
            record(to_run)
    print(table(sample, results(), equivalent))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
