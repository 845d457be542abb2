"""errbudget — stochastic error budgets of inertial navigation systems.

The systems are those of K. J. Åström, *Inertial Navigation Systems with Three
Single Axis Gyros and a Physical Pendulum* (TTN report 600203, KTH, 1960): a
physical pendulum Schuler-tuned by a control torque that synthesises a huge
apparent moment of inertia, with a gyro-stabilised platform as space reference
(type 1) or with the gyros on the pendulum (type 2).

Conventions (package-wide)
--------------------------
* SI units inside, with no exception for angles: rad, rad/s, s, m, kg, N·m.
  Units appear only at the edges — model files and CLI options are parsed by
  :mod:`errbudget.units`; display units appear only in :mod:`errbudget.render.budget`.
* White noise is given by its root power spectral density (two-sided): a
  white drift rate of root PSD Q (rad/√s) gives an angle error of RMS Q·√t —
  the report's quality figure (section 4.31).
* The navigation error ε (``nav_error``) is an angle, rad; ε·r is the position
  error in metres (report 3.24; 1 arcmin ≈ 1 nmi).
* Every error state is zero at t = 0 and every source acts from t = 0 on
  (the report's convention); a Gauss–Markov source starts stationary.
* Axes of three-axis models: x north, y east, z down (report Fig. 5.11).
* Signs: each single-axis path is taken with the sign that makes a positive
  constant input give a positive low-frequency error.

Where to look
-------------
:mod:`errbudget.plant.singleaxis` the Schuler loops of both types ·
:mod:`errbudget.stochastic.sources` shaping filters · :mod:`errbudget.stochastic.discretize` exact
discretisation · :mod:`errbudget.stochastic.propagation` propagation ·
:mod:`errbudget.engine.budget` the budget · :mod:`errbudget.model.modelfile` model files ·
:mod:`errbudget.cli` the command line.
"""

__version__ = "0.1.0"


def version() -> str:
    """The installed errbudget version: the package metadata, else :data:`__version__` (a source tree).

    The one version lookup (``--version``, every JSON provenance block). ``importlib.metadata`` is
    imported here, when asked, not at start-up (it costs some 10 ms).

    >>> version() == __version__
    True
    """
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version as metadata_version

    try:
        return metadata_version("errbudget")
    except PackageNotFoundError:  # pragma: no cover - running from a source tree without metadata
        return __version__
