"""Desired motion from a trajectory: pose, twist and acceleration of the platform in A.

A trajectory gives the rotation as a rotation vector theta(t) (B relative to A). The angular
velocity in A is ``omega = J_l(theta) dtheta/dt``, with ``J_l`` the left Jacobian of SO(3);
the angular acceleration is its time derivative, taken by a fourth-order central difference
of ``omega(t)`` (h = 1e-4 s: truncation ~h^4 |omega^(5)| ~ 1e-14 rad/s^2 for these slow
trajectories, roundoff ~1e-16 / h = 1e-12 rad/s^2).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from cdrpm_ref.dynamics import make_state
from cdrpm_ref.rotation import Array, rotvec_to_quat, skew

_H = 1e-4


class Trajectory(Protocol):
    """Anything that gives ``x = [x, y, z, rx, ry, rz]`` and its time derivatives."""

    def components(self, t: float | Array, order: int = 0) -> Array:
        """The ``order``-th derivative of x at t [m, rad / s^order]."""
        ...


def left_jacobian(theta: Array) -> Array:
    """Left Jacobian of SO(3) at a rotation vector [rad]: ``omega_A = J_l(theta) theta_dot``."""
    phi = float(np.linalg.norm(theta))
    k = skew(theta)
    if phi < 1e-4:
        a, b = 0.5 - phi**2 / 24.0, 1.0 / 6.0 - phi**2 / 120.0
    else:
        a, b = (1.0 - np.cos(phi)) / phi**2, (phi - np.sin(phi)) / phi**3
    return np.eye(3) + a * k + b * (k @ k)


_OFFSETS = np.array([0.0, -2.0, -1.0, 1.0, 2.0]) * _H


def desired(traj: Trajectory, t: float) -> tuple[Array, Array]:
    """Desired state (13,) and acceleration ``[a_G; alpha]`` (6,) in A at time t [s]."""
    times = t + _OFFSETS
    xs, dxs = traj.components(times, 0), traj.components(times, 1)
    ddx = traj.components(t, 2)
    w = [left_jacobian(xs[k, 3:]) @ dxs[k, 3:] for k in range(5)]
    x, dx, omega = xs[0], dxs[0], w[0]
    alpha = (w[1] - 8.0 * w[2] + 8.0 * w[3] - w[4]) / (12.0 * _H)
    y = make_state(x[:3], rotvec_to_quat(x[3:]), dx[:3], omega)
    return y, np.concatenate([ddx[:3], alpha])
