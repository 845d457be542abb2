"""Every source system of one plant on a long output grid, fast: the sweep's dense peak grid.

A sweep's plant point needs each source's RMS contribution on a peak search
grid (17 281 times for a day at 5 s) and then at a few times between two grid
points. :func:`errbudget.stochastic.propagation.propagate` does one product per
output time in a Python loop; here the same exact recursion is evaluated with a
handful of products per *run* of equal steps:

* every distinct step of the grid, of every system, is discretised in one
  batched pass per system size (:func:`errbudget.stochastic.discretize.discretize_many`);
* on a run of ``K`` equal steps (one Φ, Q_d), with ``G_i = H Φ^i``,

  .. math::  \\bar y_i = G_i \\bar x_0, \\qquad
             \\operatorname{diag}(H P_i H^T) = \\operatorname{diag}(G_i P_0 G_i^T)
             + \\sum_{l<i} \\operatorname{diag}(G_l Q_d G_l^T),

  and the ``G_i`` come from baby steps ``Φ^j`` (``j < B``, ``B ≈ √K``) and giant
  steps ``H Φ^{mB}`` in one matrix product: about ``2√K`` small products
  instead of ``K``;
* the state at the end of a run (for the irregular points after it) is
  ``(Φ, Q_d)`` composed ``K`` times by binary powering,
  ``(Φ_a, Q_a) ∘ (Φ_b, Q_b) = (Φ_b Φ_a, Φ_b Q_a Φ_b^T + Q_b)``.

The covariance is carried as a matrix here (not a factor): only output
variances are read, each ``G P G^T`` with ``P`` positive semi-definite by
construction, clipped at zero as :attr:`~errbudget.stochastic.propagation.Propagation.var`
is. The values equal :func:`~errbudget.stochastic.propagation.propagate`'s to
rounding (``tests/test_sweep_fast.py``: 1e-9 relative at the peak, over random
plants); the noise is that of the unit source scaled by ``noise_scale²``, as
:func:`~errbudget.stochastic.propagation.discrete_step` does.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import NumericalError
from .blas_threads import single_thread
from .discretize import discretize_many
from .propagation import MIN_UNIFORM_RUN, check_stable_for_noise, check_times


def _unit_noise(system) -> tuple[np.ndarray, float]:
    """The intensity a system's noise is discretised at, and its scale (Q = scale² Q(w))."""
    if system.w_unit is None:
        return np.asarray(system.w, dtype=float), 1.0
    return np.asarray(system.w_unit, dtype=float), float(system.noise_scale)


def _initial(system) -> tuple[np.ndarray, np.ndarray]:
    """Mean and covariance at t = 0 (the covariance from the factor when the system has one)."""
    x = np.asarray(system.x0, dtype=float)
    if system.p0_factor is not None:
        s = np.asarray(system.p0_factor, dtype=float).reshape(x.size, -1)
        return x, s @ s.T
    return x, np.asarray(system.p0, dtype=float)


def _start(system) -> tuple[np.ndarray, np.ndarray]:
    """``[x0, S0]`` (mean and response columns of the initial covariance) and the rest of it, a matrix
    (zero unless the system has no factor of its initial covariance)."""
    x = np.asarray(system.x0, dtype=float).reshape(-1, 1)
    n = x.shape[0]
    if system.p0_factor is not None:
        return np.hstack([x, np.asarray(system.p0_factor, dtype=float).reshape(n, -1)]), np.zeros((n, n))
    return x, np.asarray(system.p0, dtype=float)


def _check_stable(systems, what: str) -> None:
    """The stability check :func:`~errbudget.stochastic.propagation.propagate` makes (random systems only)."""
    for name, sys in systems:
        w, scale = _unit_noise(sys)
        _, p0 = _initial(sys)
        if (np.any(w) and scale != 0.0) or np.any(p0):
            check_stable_for_noise(sys.f, what=f"{what} {name!r}", allowance=sys.growth_allowance)


class _Group:
    """Systems stacked, padded to the largest state size n: ``f`` (S, n, n), unit noise ``w`` and its scale, ``h`` (S, p, n),
    ``z0 = [x0, S0]`` (S, n, C; response columns padded with zeros) and the rest of P0 (S, n, n)."""

    def __init__(self, members, systems, outputs=None):
        self.members = members
        chosen = [systems[i][1] for i in members]
        n = max(c.f.shape[0] for c in chosen)
        count = len(chosen)
        # padded to n states: a padded state has no dynamics, noise or initial value, so it adds exactly 0
        self.f = np.zeros((count, n, n))
        self.w = np.zeros((count, n, n))
        rows = list(range(chosen[0].h.shape[0])) if outputs is None else list(outputs)
        self.h = np.zeros((count, len(rows), n))
        self.p0 = np.zeros((count, n, n))
        starts = [_start(c) for c in chosen]
        self.z0 = np.zeros((count, n, max(z.shape[1] for z, _ in starts)))
        scales = []
        for k, (c, (z, p0)) in enumerate(zip(chosen, starts)):
            m = c.f.shape[0]
            w, scale = _unit_noise(c)
            self.f[k, :m, :m] = c.f
            self.w[k, :m, :m] = w
            self.h[k, :, :m] = np.asarray(c.h, dtype=float)[rows]
            self.p0[k, :m, :m] = p0
            self.z0[k, :m, :z.shape[1]] = z
            scales.append(scale**2)
        self.scale2 = np.array(scales)[:, None, None]

    def steps(self, dts) -> tuple[np.ndarray, np.ndarray]:
        """Φ and Q_d of every member over every step of ``dts``: arrays (D, S, n, n)."""
        dts = np.asarray(dts, dtype=float).reshape(-1)
        count, n = self.f.shape[0], self.f.shape[1]
        a = np.broadcast_to(self.f, (dts.size, count, n, n)).reshape(-1, n, n)
        w = np.broadcast_to(self.w, (dts.size, count, n, n)).reshape(-1, n, n)
        phi, qd = discretize_many(a, w, np.repeat(dts, count))
        return phi.reshape(dts.size, count, n, n), qd.reshape(dts.size, count, n, n) * self.scale2


def _groups(systems, *, outputs=None) -> list[_Group]:
    """The systems as one stack padded to the largest state size: one batched pass for all, where the
    Python of a step, not its arithmetic, is what costs (a single evaluation)."""
    return [_Group(list(range(len(systems))), systems, outputs)] if systems else []


def _sym(m: np.ndarray) -> np.ndarray:
    return 0.5 * (m + m.swapaxes(-1, -2))


def _runs(dts: np.ndarray) -> dict[int, int]:
    """``{first index: length}`` of the runs of at least :data:`MIN_UNIFORM_RUN` equal positive steps."""
    runs: dict[int, int] = {}
    if dts.size < MIN_UNIFORM_RUN:
        return runs
    cut = np.flatnonzero(dts[1:] != dts[:-1]) + 1
    for a, b in zip(np.r_[0, cut].tolist(), np.r_[cut, dts.size].tolist()):
        if b - a >= MIN_UNIFORM_RUN and dts[a] > 0:
            runs[a] = b - a
    return runs


def _power(phi: np.ndarray, qd: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """(Φ, Q_d) (stacks, (S, n, n)) composed ``k`` times: the exact step over k·dt, by binary powering."""
    acc_phi, acc_q = np.broadcast_to(np.eye(phi.shape[-1]), phi.shape).copy(), np.zeros_like(qd)
    base_phi, base_q = phi, qd
    while k:
        if k & 1:      # acc then base: (Phi_b Phi_a, Phi_b Q_a Phi_b' + Q_b)
            acc_phi, acc_q = base_phi @ acc_phi, _sym(base_phi @ acc_q @ base_phi.swapaxes(1, 2) + base_q)
        k >>= 1
        if k:
            base_q = _sym(base_phi @ base_q @ base_phi.swapaxes(1, 2) + base_q)
            base_phi = base_phi @ base_phi
    return acc_phi, acc_q


def _run(h, z, p, phi, qd, count: int, mean_out, var_out) -> None:
    """Outputs after 1 … ``count`` equal steps into ``mean_out``, ``var_out`` (count, S, p), from the states
    ``z = [x, S]`` (S, n, C: mean and response columns, a covariance S Sᵀ) and covariances ``p`` (S, n, n:
    the noise so far), for a stack of systems with outputs ``h`` (S, p, n) and steps ``phi``, ``qd``.

    Step ``i = m B + j`` (``j < B``, B a power of two) is ``j`` baby steps after giant step ``m``: with
    ``A_j = H Φ^j``, ``Q_j`` the noise over ``j`` steps and (``z_m``, ``P_m``) the state
    after ``m B`` steps, ``ȳ_i = A_j x_m`` and ``diag(H P_i Hᵀ) = Σ (A_j s_m)² + diag(A_j P_m A_jᵀ) +
    diag(H Q_j Hᵀ)``, with ``diag(H Q_j Hᵀ) = Σ_{l<j} diag(A_l Q A_lᵀ)``. The baby and giant stacks are
    built by doubling (``A_{j+L} = A_j Φ^L``; ``z_{m+L} = Φ^{BL} z_m``, ``P_{m+L} = Φ^{BL} P_m Φ^{BL}ᵀ + Q_{BL}``),
    so a run costs some ten batched products per doubling level, whatever its length.
    """
    count_s, n, cols = z.shape
    outs = h.shape[1]
    noisy = bool(np.any(qd)) or bool(np.any(p))
    total = count + 1                            # steps 0 … count
    b = 1 << max(0, (math.isqrt(total) - 1).bit_length())     # a power of two near sqrt(total)
    giants = -(-total // b)
    baby_h = np.empty((b, count_s, outs, n))     # A_j = H Phi^j
    baby_h[0] = h
    step_phi, step_q = phi, qd                   # (Phi^L, Q_L)
    filled = 1
    while filled < b:
        baby_h[filled:2 * filled] = baby_h[:filled] @ step_phi[None]
        step_q = _sym(step_phi @ step_q @ step_phi.swapaxes(1, 2) + step_q)   # Q_2L = Phi^L Q_L Phi^L' + Q_L
        step_phi = step_phi @ step_phi
        filled *= 2
    if noisy:                                    # diag(H Q_j H') = sum_{l<j} diag(A_l Q A_l')
        term = np.einsum("jspn,jspn->jsp", baby_h @ qd[None], baby_h)
        baby_q = np.concatenate([np.zeros((1, count_s, outs)), np.cumsum(term, axis=0)[:-1]])
    # giants: (Phi^B, Q_B) = (step_phi, step_q)
    zs = np.empty((giants, count_s, n, cols))
    zs[0] = z
    ps = np.empty((giants, count_s, n, n)) if noisy else None
    if noisy:
        ps[0] = p
    big_phi, big_q = step_phi, step_q            # (Phi^{BL}, Q_{BL})
    filled = 1
    while filled < giants:
        upto = min(giants, 2 * filled) - filled
        zs[filled:filled + upto] = big_phi[None] @ zs[:upto]
        if noisy:
            ps[filled:filled + upto] = _sym(big_phi[None] @ ps[:upto] @ big_phi.swapaxes(1, 2)[None] + big_q[None])
        if 2 * filled < giants:
            big_q = _sym(big_phi @ big_q @ big_phi.swapaxes(1, 2) + big_q)
            big_phi = big_phi @ big_phi
        filled *= 2
    mean = np.empty((b, giants, count_s, outs))
    var = np.empty((b, giants, count_s, outs))
    for k in range(count_s):
        flat_h = baby_h[:, k].reshape(b * outs, n)
        y = (flat_h @ zs[:, k].transpose(1, 0, 2).reshape(n, giants * cols)).reshape(b, outs, giants, cols)
        mean[:, :, k] = y[..., 0].transpose(0, 2, 1)
        v = np.einsum("jpmc,jpmc->jmp", y[..., 1:], y[..., 1:])
        if noisy:
            outer = (baby_h[:, k, :, :, None] * baby_h[:, k, :, None, :]).reshape(b * outs, n * n)
            v = v + (outer @ ps[:, k].reshape(giants, n * n).T).reshape(b, outs, giants).transpose(0, 2, 1)
            v = v + baby_q[:, k, None, :]
        var[:, :, k] = v
    # step i = m B + j: order (m, j)
    mean_out[...] = mean.transpose(1, 0, 2, 3).reshape(giants * b, count_s, outs)[1:total]
    var_out[...] = var.transpose(1, 0, 2, 3).reshape(giants * b, count_s, outs)[1:total]


def grid_rms(systems, times, *, outputs=None, what: str = "source") -> np.ndarray:
    """Each system's output RMS, sqrt(mean² + variance), on ``times``: shape (T, p, S), rad.

    Parameters
    ----------
    systems : sequence of (str, SourceSystem)
        Names (for messages) and systems, all with the same outputs.
    times : array_like
        Output times, s, strictly increasing, >= 0.
    outputs : sequence of int, optional
        The output rows wanted (default all): p is their number.
    what : str
        Label for error messages.

    Returns
    -------
    numpy.ndarray, shape (T, p, S)

    Raises
    ------
    NumericalError
        If a random system is unstable, or the propagation overflows.
    """
    return GridPass(systems, times, outputs=outputs, what=what).rms


#: Irregular grid points whose states a :class:`GridPass` keeps (beyond, :meth:`GridPass.states` refuses).
KEEP_POINTS = 4096


class GridPass:
    """:func:`grid_rms`, keeping what is needed to give every system's state at any grid time cheaply.

    Attributes
    ----------
    rms : numpy.ndarray, shape (T, p, S)
        As :func:`grid_rms`.
    """

    def __init__(self, systems, times, *, outputs=None, what: str = "source"):
        t = check_times(times)
        _check_stable(systems, what)
        self.systems, self.outputs, self.times = list(systems), outputs, t
        dts = np.diff(t, prepend=0.0)
        distinct = np.unique(dts[dts > 0])
        where = {float(d): i for i, d in enumerate(distinct.tolist())}
        runs = _runs(dts)
        group = self.group = _groups(self.systems, outputs=outputs)[0]
        p = group.h.shape[1]
        self._points: dict[int, tuple] = {}
        self._runs: list[tuple] = []
        with single_thread(t.size):
            phis, qds = group.steps(distinct) if distinct.size else (None, None)   # one batched pass
            h, z, cov = group.h, group.z0, group.p0
            count = len(group.members)
            mean = np.empty((t.size, count, p))
            var = np.empty((t.size, count, p))
            k = 0
            while k < t.size:
                dt = float(dts[k])
                if k in runs:
                    m = runs[k]
                    phi, qd = phis[where[dt]], qds[where[dt]]
                    self._runs.append((k, m, z, cov, phi, qd))
                    _run(h, z, cov, phi, qd, m, mean[k:k + m], var[k:k + m])
                    if k + m < t.size:
                        big_phi, big_q = _power(phi, qd, m)
                        z, cov = big_phi @ z, _sym(big_phi @ cov @ big_phi.swapaxes(1, 2) + big_q)
                    k += m
                    continue
                if dt > 0:
                    phi, qd = phis[where[dt]], qds[where[dt]]
                    z = phi @ z                                              # [x, S] -> Phi [x, S]
                    cov = _sym(phi @ cov @ phi.swapaxes(1, 2) + qd)          # P = Phi P Phi' + Q
                if len(self._points) < KEEP_POINTS:
                    self._points[k] = (z, cov)
                hz = h @ z
                mean[k] = hz[:, :, 0]
                var[k] = np.einsum("spc,spc->sp", hz[:, :, 1:], hz[:, :, 1:]) + np.einsum("spn,spn->sp", h @ cov, h)
                k += 1
            self.rms = np.sqrt(mean**2 + np.clip(var, 0.0, None)).transpose(0, 2, 1)
        if not np.all(np.isfinite(self.rms)):
            raise NumericalError(f"{what}: propagation overflowed; expected a stable loop (check [tuning], "
                                 "[pendulum], [gyro], [platform])")

    def states(self, index: int) -> tuple[np.ndarray, np.ndarray] | None:
        """Every system's ``[x, S]`` and noise covariance at grid time ``index`` (padded stacks), or None
        if not kept: in a run, the run's first state carried ``j`` steps by binary powering."""
        if index in self._points:
            return self._points[index]
        for k, m, z, cov, phi, qd in self._runs:
            if k <= index < k + m:
                big_phi, big_q = _power(phi, qd, index - k + 1)
                return big_phi @ z, _sym(big_phi @ cov @ big_phi.swapaxes(1, 2) + big_q)
        return None

    def states_at(self, index: int, *, outputs=None) -> "StatesAt":
        """:class:`StatesAt` at grid time ``index``, from this pass's states (no discretisation over t)."""
        return StatesAt(self.systems, float(self.times[index]), outputs=outputs, start=self.states(index))


class StatesAt:
    """Every system's exact state at ``t_lo`` (mean and covariance), to evaluate their RMS at ``t_lo + dt``.

    Parameters
    ----------
    systems : sequence of (str, SourceSystem)
    t_lo : float
        s, >= 0.
    outputs : sequence of int, optional
        The output rows wanted (default all).
    """

    def __init__(self, systems, t_lo: float, *, outputs=None, start=None):
        self.count = len(systems)
        self.t_lo = float(t_lo)
        self.groups = _groups(list(systems), outputs=outputs)
        g = self.groups[0] if self.groups else None
        if start is not None:                         # the state at t_lo, from a GridPass of these systems
            z, cov = start
        elif g is not None:
            z, cov = g.z0, g.p0
            if self.t_lo > 0:
                phi, qd = g.steps([self.t_lo])
                z, cov = phi[0] @ z, _sym(phi[0] @ cov @ phi[0].swapaxes(1, 2) + qd[0])
        self.states = [(z, cov)] if g is not None else []

    def rms(self, dt) -> np.ndarray:
        """Each system's output RMS at ``t_lo + dt`` (``dt`` >= 0 s, a number or an array of D):
        shape (p, S), or (D, p, S) for an array, rad."""
        many = np.ndim(dt) > 0
        dts = np.maximum(0.0, np.asarray(dt, dtype=float).reshape(-1))
        p = self.groups[0].h.shape[1] if self.groups else 0
        out = np.empty((dts.size, p, self.count))
        for g, (z, cov) in zip(self.groups, self.states):
            phi, qd = g.steps(dts)                                  # (D, S, n, n); dt = 0: I and 0
            hp = g.h[None] @ phi
            hz = hp @ z[None]
            var = (np.einsum("dspn,dspn->dsp", hp @ cov[None], hp) + np.einsum("dspn,dspn->dsp", g.h[None] @ qd,
                                                                               g.h[None])
                   + np.einsum("dspc,dspc->dsp", hz[..., 1:], hz[..., 1:]))
            out[:, :, g.members] = np.sqrt(hz[..., 0] ** 2 + np.clip(var, 0.0, None)).transpose(0, 2, 1)
        if not np.all(np.isfinite(out)):
            raise NumericalError(f"propagation overflowed after t = {self.t_lo:g} s; expected a stable loop")
        return out if many else out[0]
