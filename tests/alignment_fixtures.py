"""Shared models for the alignment tests (not a test module)."""

from __future__ import annotations

import math

import numpy as np

from filter_oracle import van_loan
from errbudget.model.alignment import AlignmentConfig
from errbudget.model.parameters import Model, Source

DEG_H = math.radians(1.0) / 3600.0          # 1 deg/h in rad/s
DEG_RT_H = math.radians(1.0) / 60.0         # 1 deg/sqrt(h) in rad/sqrt(s)
DYN_CM = 1e-7                               # N m


def ypr_rotation(yaw, pitch, roll):
    """The instrumented-to-geographic rotation Rz(yaw) Ry(pitch) Rx(roll), angles in degrees (written here,
    the coarse-alignment tests' oracle of a true attitude)."""
    y, p, r = np.radians([yaw, pitch, roll])
    rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    return rz @ ry @ rx


def three_axis_model(*, coupling=30.0, tau=1500.0, duration=600.0, couplings="exact", white=True) -> Model:
    """Per-axis gyro drifts and pendulum torques, like a three-axis model file."""
    sources = [Source(f"{ax} gyro drift", "float_torque", "random_constant", 0.01 * DEG_H, axis=ax) for ax in "xyz"]
    sources += [Source(f"{ax} pendulum torque", "pendulum_torque", "random_constant", 50 * DYN_CM, axis=ax)
                for ax in "xy"]
    if white:
        sources += [Source(f"{ax} gyro noise", "float_torque", "white", 0.001 * DEG_RT_H, axis=ax) for ax in "xyz"]
    cfg = AlignmentConfig(duration=duration, gyrocompass_coupling=coupling, damping_time_constant=tau,
                          couplings=couplings)
    return Model(name="three-axis test", mechanisation="type2", sources=tuple(sources), extra={"alignment": cfg})


def riccati_history(a, q, h, r, p0, dt, steps):
    """The fine filter's covariances, written for the tests: Phi and Q_d of (A, Q) over ``dt`` by Van Loan's
    block exponential (filter_oracle.van_loan, scipy's expm), then P- = Phi P Phi' + Q_d,
    K = P- H' (H P- H' + R)^-1 and P = (I - K H) P- (symmetrised) from P(0) = ``p0``.

    Returns phi, qd and the history, shape (steps + 1, n, n), index 0 = p0.
    """
    phi, qd = van_loan(a, q, dt)
    n = len(a)
    p = p0
    out = [p]
    for _ in range(steps):
        pm = phi @ p @ phi.T + qd
        k = pm @ h.T @ np.linalg.inv(h @ pm @ h.T + r)
        p = (np.eye(n) - k @ h) @ pm
        p = 0.5 * (p + p.T)
        out.append(p)
    return phi, qd, np.array(out)
