"""Continuous-time linear plants: the error model of a mechanisation.

A :class:`LinearPlant` is the linearised error-state model of one mechanisation,

.. math::  \\dot x = A x + B u, \\qquad y = C x + D u,

with named input channels (where error sources act: ``"float_torque"``,
``"pendulum_torque"``, ``"drift_x"`` …), named outputs (``"nav_error"``, or
``"north"``, ``"east"``, ``"azimuth"``) and named states. All in SI units; each
input's unit is recorded in :attr:`LinearPlant.input_units`.

Single-axis paths are written in the report as transfer functions (eqs. 3.27,
3.38); :func:`from_transfer_function` realises one in state space and
:func:`stack` puts one realisation per input channel side by side (a
block-diagonal, non-minimal realisation whose every block is well conditioned).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import ModelError


#: A pole is unstable when its real part exceeds this times the largest pole magnitude (and 1e-12 rad/s).
UNSTABLE_POLE_TOL = 1e-9


def unstable_pole(a, *, allowance: float = 0.0, tol: float = UNSTABLE_POLE_TOL) -> complex | None:
    """The right-half-plane pole of ``a`` with the largest real part, or None.

    A pole is unstable when its real part exceeds ``tol`` times the largest pole magnitude (and
    1e-12 rad/s), plus ``allowance`` (1/s: a growth rate the model has as an artefact,
    :attr:`LinearPlant.growth_allowance`). Poles on the imaginary axis (an undamped Schuler loop, the
    Earth's rate) are not unstable, whatever their rounding.

    Examples
    --------
    >>> unstable_pole([[0.0, 1.0], [-1.0, 0.0]]) is None
    True
    >>> unstable_pole([[0.0, 1.0], [1e-4, 0.0]])
    (0.01+0j)
    >>> unstable_pole([[0.0, 1.0], [1e-4, 0.0]], allowance=0.01) is None
    True
    """
    a = np.asarray(a, dtype=float)
    return unstable_root(np.linalg.eigvals(a) if a.size else np.zeros(0), allowance=allowance, tol=tol)


def unstable_root(roots, *, allowance: float = 0.0, tol: float = UNSTABLE_POLE_TOL) -> complex | None:
    """The root (pole, rad/s) with the largest real part among ``roots`` that :func:`unstable_pole` calls
    unstable, or None; for poles given as the roots of a characteristic polynomial.

    Examples
    --------
    >>> unstable_root(np.roots([1.0, 0.0, 1e-6])) is None      # s^2 + w^2: on the imaginary axis
    True
    >>> unstable_root(np.roots([1.0, -2e-3, 1e-6]))            # a growing oscillation  # doctest: +ELLIPSIS
    (0.001...
    """
    roots = np.asarray(roots, dtype=complex)
    if roots.size == 0:
        return None
    limit = max(tol * float(np.max(np.abs(roots))), 1e-12) + allowance * (1.0 + 1e-6)
    bad = roots[roots.real > limit]
    return complex(bad[np.argmax(bad.real)]) if bad.size else None


@dataclass(frozen=True)
class LinearPlant:
    """A continuous-time linear error model with labelled axes.

    Attributes
    ----------
    a, b, c, d : numpy.ndarray
        State matrix (n, n), input matrix (n, m), output matrix (p, n) and
        feedthrough (p, m), SI units.
    inputs : tuple of str
        Input channel names, length m.
    outputs : tuple of str
        Output names, length p. Outputs are angles in rad.
    states : tuple of str
        State names, length n.
    input_units : tuple of str
        SI unit of each input channel, e.g. ``"rad/s"`` for a drift rate.
    growth_allowance : float
        Growth rate, 1/s, that the model has as an artefact and not as an instability: a
        right-half-plane pole with a real part up to this is not refused for random sources
        (:func:`errbudget.stochastic.propagation.check_stable_for_noise`). The three-axis plant
        frozen along a track with a north velocity: ``|L' tan L|`` (docs/three-axis.md); 0 otherwise.
    angles : tuple of str
        The plant's angle states besides its outputs (tilts, azimuth, gimbal angles; rad), each a row of
        ``angle_c`` (k, n) and ``angle_d`` (k, m): angle = ``angle_c`` x + ``angle_d`` u (a step input such
        as an initial tilt sets it through ``angle_d``, as ``d`` does for the outputs). What the linear
        validity check (:mod:`errbudget.engine.validity`) bounds beside the outputs; empty for the
        single-axis plants, whose states are a realisation of transfer functions, not physical angles.
    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    states: tuple[str, ...]
    input_units: tuple[str, ...] = field(default=())
    growth_allowance: float = 0.0
    angles: tuple[str, ...] = ()
    angle_c: np.ndarray | None = field(default=None, repr=False)
    angle_d: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self):
        n = self.a.shape[0]
        m, p = len(self.inputs), len(self.outputs)
        shapes = {"a": (n, n), "b": (n, m), "c": (p, n), "d": (p, m)}
        for name, shape in shapes.items():
            found = getattr(self, name).shape
            if found != shape:
                raise ValueError(f"LinearPlant.{name}: expected shape {shape} but found {found}")
        if len(self.states) != n:
            raise ValueError(f"LinearPlant.states: expected {n} names but found {len(self.states)}")
        if self.input_units and len(self.input_units) != m:
            raise ValueError(f"LinearPlant.input_units: expected {m} units but found {len(self.input_units)}")
        if self.angles:
            k = len(self.angles)
            for name, shape in (("angle_c", (k, n)), ("angle_d", (k, m))):
                found = None if getattr(self, name) is None else getattr(self, name).shape
                if found != shape:
                    raise ValueError(f"LinearPlant.{name}: expected shape {shape} but found {found}")

    def angle_plant(self) -> "LinearPlant | None":
        """This plant with its angle states (:attr:`angles`) as its outputs, or None when it marks none."""
        if not self.angles:
            return None
        return replace(self, c=self.angle_c, d=self.angle_d, outputs=self.angles, angles=(), angle_c=None,
                       angle_d=None)

    def channel(self, name: str) -> int:
        """Index of input channel ``name``."""
        try:
            return self.inputs.index(name)
        except ValueError:
            raise ModelError(f"unknown input channel {name!r}; expected one of {', '.join(self.inputs)}") from None

    def with_inputs(self, b_columns, d_columns, names, units, angle_columns=None) -> "LinearPlant":
        """This plant with input channels appended, every other property kept.

        The one way a channel is added to a built plant (e.g. the g-sensitive drifts of
        :mod:`errbudget.plant.gsensitive`): :func:`dataclasses.replace`, so that a property of the
        plant (its :attr:`growth_allowance`, or any added later) cannot be lost on the way.

        Parameters
        ----------
        b_columns, d_columns : sequence of array_like
            Per new channel its column of ``b`` (n,) and of ``d`` (p,).
        names, units : sequence of str
            Per new channel its name and SI unit.
        angle_columns : sequence of array_like, optional
            Per new channel its column of ``angle_d`` (k,) (default zero), when the plant marks angle states.

        Examples
        --------
        >>> g = LinearPlant(a=np.zeros((1, 1)), b=np.ones((1, 1)), c=np.ones((1, 1)), d=np.zeros((1, 1)),
        ...                 inputs=("u",), outputs=("y",), states=("x",), growth_allowance=1e-6)
        >>> h = g.with_inputs([2 * g.b[:, 0]], [g.d[:, 0]], ["u2"], ["rad/s"])
        >>> h.inputs, h.b.tolist(), h.growth_allowance
        (('u', 'u2'), [[1.0, 2.0]], 1e-06)
        """
        names, units = tuple(names), tuple(units)
        if not (len(b_columns) == len(d_columns) == len(names) == len(units)):
            raise ValueError(f"LinearPlant.with_inputs: expected as many b and d columns and units as names "
                             f"({len(names)}), found {len(b_columns)}, {len(d_columns)}, {len(units)}")
        if not names:
            return self
        n, p = self.a.shape[0], self.c.shape[0]
        b_new = np.column_stack([np.asarray(x, dtype=float).reshape(n) for x in b_columns]).reshape(n, len(names))
        d_new = np.column_stack([np.asarray(x, dtype=float).reshape(p) for x in d_columns]).reshape(p, len(names))
        old_units = self.input_units or ("",) * len(self.inputs)
        angles = {}
        if self.angles:
            k = len(self.angles)
            cols = angle_columns if angle_columns is not None else [np.zeros(k)] * len(names)
            angles["angle_d"] = np.hstack([self.angle_d, np.column_stack(
                [np.asarray(x, dtype=float).reshape(k) for x in cols]).reshape(k, len(names))])
        return replace(self, b=np.hstack([self.b, b_new]), d=np.hstack([self.d, d_new]),
                       inputs=self.inputs + names, input_units=tuple(old_units) + units, **angles)

    def poles(self) -> np.ndarray:
        """Eigenvalues of ``a`` (rad/s), sorted by real part."""
        ev = np.linalg.eigvals(self.a)
        return ev[np.argsort(ev.real)]

    def check_stable(self, *, tol: float = UNSTABLE_POLE_TOL, what: str = "the loop") -> None:
        """Raise :class:`ModelError` if any pole lies in the open right half-plane.

        Marginal poles (integrators, the undamped Schuler pair) are allowed, and so is the
        plant's :attr:`growth_allowance` (:func:`unstable_pole`).
        """
        worst = unstable_pole(self.a, allowance=self.growth_allowance, tol=tol)
        if worst is not None:
            raise ModelError(
                f"{what} is unstable: pole at {worst.real:+.6g}{worst.imag:+.6g}j rad/s; "
                "expected every pole in the closed left half-plane"
            )


def from_transfer_function(num, den, *, input_name: str, output_name: str, state_prefix: str,
                           input_unit: str = "") -> LinearPlant:
    """Realise a SISO transfer function ``num(p)/den(p)`` in state space.

    Parameters
    ----------
    num, den : array_like
        Polynomial coefficients, highest power first (the convention of
        :func:`scipy.signal.tf2ss`). ``den`` must not be of lower degree than ``num``.
    input_name, output_name : str
        Channel and output names.
    state_prefix : str
        States are named ``f"{state_prefix}{k}"``.
    input_unit : str
        SI unit of the input.

    Returns
    -------
    LinearPlant
        Controllable canonical form (the realisation of
        :func:`scipy.signal.tf2ss`), diagonally balanced with
        :func:`scipy.linalg.matrix_balance` so that widely spread poles do not
        give badly scaled matrices.

    Raises
    ------
    ValueError
        If ``num`` is of higher degree than ``den`` (an improper transfer function).

    Notes
    -----
    With ``den`` normalised to ``p^n + a_1 p^{n-1} + ... + a_n`` and ``num``
    padded with leading zeros to ``b_0 p^n + ... + b_n``, the direct feedthrough
    is ``d = b_0`` and the strictly proper rest is realised as

    .. math::
        A = \\begin{pmatrix} -a_1 & \\cdots & -a_{n-1} & -a_n \\\\
                              1 & & & 0 \\\\ & \\ddots & & \\vdots \\\\ & & 1 & 0 \\end{pmatrix},\\;
        B = e_1,\\; C_k = b_k - b_0 a_k .

    Examples
    --------
    >>> g = from_transfer_function([1.0, 3.0], [1.0, 2.0], input_name="u", output_name="y", state_prefix="x")
    >>> g.d  # (p + 3)/(p + 2) = 1 + 1/(p + 2)
    array([[1.]])
    >>> g.poles()
    array([-2.])
    """
    num = np.atleast_1d(np.asarray(num, dtype=float))
    den = np.atleast_1d(np.asarray(den, dtype=float))
    num = trim_leading_zeros(num) if np.any(num) else np.zeros(1)
    den = trim_leading_zeros(den)
    if len(num) > len(den):
        raise ValueError(f"transfer function to {output_name} from {input_name} is improper")
    if not np.any(num):  # an identically zero path (e.g. a perfectly tuned manoeuvre error)
        return LinearPlant(a=np.zeros((0, 0)), b=np.zeros((0, 1)), c=np.zeros((1, 0)), d=np.zeros((1, 1)),
                           inputs=(input_name,), outputs=(output_name,), states=(), input_units=(input_unit,))
    a, b, c, d = _controllable_canonical(num / den[0], den / den[0])
    n = a.shape[0]
    if n:
        _, scale = matrix_balance(a)
        if np.all(np.isfinite(scale)) and np.all(scale > 0):
            a = a * scale[None, :] / scale[:, None]
            b = b / scale[:, None]
            c = c * scale[None, :]
    return LinearPlant(a=a, b=b.reshape(n, 1), c=c.reshape(1, n), d=np.atleast_2d(d).reshape(1, 1),
                       inputs=(input_name,), outputs=(output_name,),
                       states=tuple(f"{state_prefix}{k}" for k in range(n)), input_units=(input_unit,))


def trim_leading_zeros(poly: np.ndarray) -> np.ndarray:
    """``poly`` without its leading zero coefficients (:func:`numpy.trim_zeros` with ``"f"``, for 1-D arrays).

    >>> trim_leading_zeros(np.array([0.0, 0.0, 1.0, 0.0])).tolist()
    [1.0, 0.0]
    """
    nonzero = np.flatnonzero(poly)
    return poly[nonzero[0]:] if nonzero.size else poly[:0]


def _controllable_canonical(num: np.ndarray, den: np.ndarray):
    """``(A, B, C, D)`` of ``num(p)/den(p)``, ``den`` monic, ``len(num) <= len(den)``.

    The realisation (and the shapes) of :func:`scipy.signal.tf2ss`, including its
    one dummy state (``A = B = C = 0``) for a constant ``den``.
    """
    k = len(den)
    num = np.concatenate([np.zeros(k - len(num)), num])  # b_0 p^n + ... + b_n, b_0 = 0 when strictly proper
    d = np.array([[num[0]]])                             # y = d u + ...: the direct feedthrough
    if k == 1:
        return np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 1)), d
    a = np.zeros((k - 1, k - 1))
    a[0, :] = -den[1:]                                   # first row: -a_1 ... -a_n
    a[1:, :-1] = np.eye(k - 2)                           # x_{i+1}' = x_i: the chain of integrators
    b = np.zeros((k - 1, 1))
    b[0, 0] = 1.0
    c = (num[1:] - num[0] * den[1:])[None, :]            # C_k = b_k - b_0 a_k
    return a, b, c, d


def stack(plants: list[LinearPlant]) -> LinearPlant:
    """Put plants with the same outputs and distinct inputs side by side.

    The states are concatenated (block-diagonal ``a``), the inputs concatenated
    and the outputs summed: ``y = sum_k (C_k x_k + D_k u_k)``. The poles are those of the
    parts, so the growth allowance is the largest of theirs.
    """
    outputs = plants[0].outputs
    for p in plants:
        if p.outputs != outputs:
            raise ValueError(f"stack: expected outputs {outputs} but found {p.outputs}")
    a = block_diag(*[p.a for p in plants]) if plants else np.zeros((0, 0))
    b = block_diag(*[p.b for p in plants])
    c = np.hstack([p.c for p in plants])
    d = np.hstack([p.d for p in plants])
    return LinearPlant(a=np.atleast_2d(a), b=np.atleast_2d(b), c=c, d=d,
                       inputs=tuple(i for p in plants for i in p.inputs),
                       outputs=outputs,
                       states=tuple(s for p in plants for s in p.states),
                       input_units=tuple(u for p in plants for u in (p.input_units or ("",) * len(p.inputs))),
                       growth_allowance=max((p.growth_allowance for p in plants), default=0.0))


def series(first: LinearPlant, second: LinearPlant) -> LinearPlant:
    """``second`` driven by the output of ``first`` (both SISO): ``y = G2(p) G1(p) u``.

    .. math::
        A = \\begin{pmatrix} A_1 & 0 \\\\ B_2 C_1 & A_2 \\end{pmatrix},\\;
        B = \\begin{pmatrix} B_1 \\\\ B_2 D_1 \\end{pmatrix},\\;
        C = (D_2 C_1 \\;\\; C_2),\\; D = D_2 D_1

    The poles are those of the two, so the growth allowance is the larger of theirs.
    """
    n1, n2 = first.a.shape[0], second.a.shape[0]
    a = np.zeros((n1 + n2, n1 + n2))
    a[:n1, :n1] = first.a
    a[n1:, :n1] = second.b @ first.c
    a[n1:, n1:] = second.a
    b = np.vstack([first.b, second.b @ first.d])
    c = np.hstack([second.d @ first.c, second.c])
    d = second.d @ first.d
    return LinearPlant(a=a, b=b, c=c, d=d, inputs=first.inputs, outputs=second.outputs,
                       states=first.states + second.states, input_units=first.input_units,
                       growth_allowance=max(first.growth_allowance, second.growth_allowance))


def block_diag(*arrays) -> np.ndarray:
    """Block-diagonal matrix of 2-D blocks (as :func:`scipy.linalg.block_diag` for 2-D inputs).

    >>> block_diag(np.ones((1, 2)), 2 * np.ones((2, 1))).tolist()
    [[1.0, 1.0, 0.0], [0.0, 0.0, 2.0], [0.0, 0.0, 2.0]]
    """
    blocks = [np.atleast_2d(np.asarray(x, dtype=float)) for x in arrays]
    if not blocks:
        return np.zeros((1, 0))
    out = np.zeros((sum(x.shape[0] for x in blocks), sum(x.shape[1] for x in blocks)))
    r = c = 0
    for x in blocks:
        out[r:r + x.shape[0], c:c + x.shape[1]] = x
        r += x.shape[0]
        c += x.shape[1]
    return out


_RADIX = 2.0
_SFMIN1 = np.finfo(float).tiny / np.finfo(float).eps
_SFMAX1 = 1.0 / _SFMIN1
_SFMIN2 = _SFMIN1 * _RADIX
_SFMAX2 = 1.0 / _SFMIN2


def matrix_balance(a) -> tuple[np.ndarray, np.ndarray]:
    """Diagonal balancing by powers of 2, without permutations: ``(D^-1 A D, d)`` with ``D = diag(d)``.

    The scaling of LAPACK's xGEBAL with job 'S' (Parlett and Reinsch, 1969, in
    the form of LAPACK 3.5 and later: 2-norms of whole rows and columns), i.e.
    what :func:`scipy.linalg.matrix_balance` returns with ``permute=False``:
    each column i is multiplied by, and row i divided by, the power of 2 that
    brings their norms closest, until no step reduces ``c + r`` by 5 %.

    Written on Python floats: the matrices balanced here are a few states wide,
    where one numpy call per row and column costs more than the arithmetic.
    :func:`math.hypot` is the 2-norm without overflow or underflow of the squares
    (as LAPACK's dnrm2).

    >>> b, d = matrix_balance(np.array([[1.0, 4096.0], [1.0, 1.0]]))
    >>> d.tolist(), b.tolist()
    ([64.0, 1.0], [[1.0, 64.0], [64.0, 1.0]])
    """
    b = np.array(a, dtype=float)
    if not np.isfinite(b).all():
        raise ValueError("matrix_balance: the matrix has non-finite entries")
    n = b.shape[0]
    rows = b.tolist()
    scale = [1.0] * n
    noconv = True
    while noconv:
        noconv = False
        for i in range(n):
            col = [row[i] for row in rows]
            ca = max(map(abs, col))
            ra = max(map(abs, rows[i]))
            c = math.hypot(*col)
            r = math.hypot(*rows[i])
            if c == 0.0 or r == 0.0:
                continue
            g = r / _RADIX
            f = 1.0
            s = c + r
            while not (c >= g or max(f, c, ca) >= _SFMAX2 or min(r, g, ra) <= _SFMIN2):
                f *= _RADIX
                c *= _RADIX
                ca *= _RADIX
                r /= _RADIX
                g /= _RADIX
                ra /= _RADIX
            g = c / _RADIX
            while not (g < r or max(r, ra) >= _SFMAX2 or min(f, c, g, ca) <= _SFMIN2):
                f /= _RADIX
                c /= _RADIX
                g /= _RADIX
                ca /= _RADIX
                r *= _RADIX
                ra *= _RADIX
            if c + r >= 0.95 * s:
                continue
            if f < 1.0 and scale[i] < 1.0 and f * scale[i] <= _SFMIN1:
                continue
            if f > 1.0 and scale[i] > 1.0 and scale[i] >= _SFMAX1 / f:
                continue
            scale[i] *= f
            noconv = True
            rows[i] = [x / f for x in rows[i]]
            for row in rows:
                row[i] *= f
    return np.array(rows, dtype=float).reshape(n, n), np.array(scale)
