"""Desired motion: the trajectories a scenario names, and the platform's desired state.

A trajectory gives ``x(t) = [x, y, z, rx, ry, rz]``: the position of G in A [m] and the
rotation vector theta(t) of B relative to A [rad], with its time derivatives
(:class:`Trajectory`). The shipped one is :class:`SinusoidTrajectory`: sinusoids blended in
from rest by a smoothstep ramp (:data:`RAMPS`).

:func:`desired` turns a trajectory into the state and acceleration the controller tracks. The
angular velocity in A is ``omega = J_l(theta) dtheta/dt``, with ``J_l`` the left Jacobian of
SO(3); the angular acceleration is its time derivative, taken by a fourth-order central
difference of ``omega(t)`` (h = 1e-4 s: truncation ~h^4 |omega^(5)| ~ 1e-14 rad/s^2 for these
slow trajectories, roundoff ~1e-16 / h = 1e-12 rad/s^2).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from cdrpm_ref.errors import CdrpmError
from cdrpm_ref.rotation import Array, rotvec_to_quat_many

#: Trajectory types a scenario may name.
TRAJECTORY_TYPES: tuple[str, ...] = ("sinusoid",)

#: Smoothstep polynomials on u in [0, 1], coefficients lowest power first.
RAMPS: dict[str, np.polynomial.Polynomial] = {
    # 35u^4 - 84u^5 + 70u^6 - 20u^7: first three derivatives vanish at both ends (C3)
    "septic": np.polynomial.Polynomial([0.0, 0.0, 0.0, 0.0, 35.0, -84.0, 70.0, -20.0]),
    # 10u^3 - 15u^4 + 6u^5: first two derivatives vanish at both ends (C2)
    "quintic": np.polynomial.Polynomial([0.0, 0.0, 0.0, 10.0, -15.0, 6.0]),
}

_H = 1e-4
_OFFSETS = np.array([0.0, -2.0, -1.0, 1.0, 2.0]) * _H


class Trajectory(Protocol):
    """Anything that gives ``x = [x, y, z, rx, ry, rz]`` and its time derivatives."""

    def components(self, t: float | Array, order: int = 0) -> Array:
        """The ``order``-th derivative of x at t [m, rad / s^order]."""
        ...


@functools.lru_cache(maxsize=16)
def _ramp_derivative(ramp: str, order: int) -> np.polynomial.Polynomial:
    """The ``order``-th derivative of a ramp polynomial in u = t / ramp_time (cached: the
    controller asks for it at every control instant)."""
    return RAMPS[ramp].deriv(order) if order else RAMPS[ramp]


@dataclass(frozen=True)
class SinusoidTrajectory:
    """Desired pose: each component ``k`` of ``x = [x, y, z, rx, ry, rz]`` a ramped sinusoid.

    ``x_k(t) = centre_k + r(t) * amplitude_k * sin(2 pi frequency_k t + phase_k)``,

    with ``r(t) = S(t / ramp_time)`` for ``t < ramp_time`` and 1 after, ``S`` the septic
    (C3) or quintic (C2) smoothstep. Position components are of G in A [m]; rotation components
    form the rotation vector [rad] of B relative to A (``R_d = exp(skew(x[3:6]))``).

    Attributes:
        type: ``"sinusoid"``.
        centre: (6,) ``[m, m, m, rad, rad, rad]``, the pose at ``t = 0``.
        amplitude: (6,) ``[m, m, m, rad, rad, rad]``.
        frequency: (6,) [Hz], >= 0.
        phase: (6,) [rad].
        ramp: ``"septic"`` or ``"quintic"``.
        ramp_time: length of the blend [s], > 0.
    """

    type: str
    centre: Array
    amplitude: Array
    frequency: Array
    phase: Array
    ramp: str
    ramp_time: float

    def _ramp(self, t: Array, order: int) -> Array:
        poly = _ramp_derivative(self.ramp, order)
        u = np.clip(t / self.ramp_time, 0.0, 1.0)
        inside = poly(u) / self.ramp_time**order
        after = 1.0 if order == 0 else 0.0
        return np.where(t < self.ramp_time, inside, after)

    def components(self, t: float | Array, order: int = 0) -> Array:
        """The ``order``-th time derivative (0 to 3) of ``x(t)``.

        Args:
            t: time [s], a scalar or an (N,) array.
            order: 0 pose, 1 velocity, 2 acceleration, 3 jerk.

        Returns:
            (6,) or (N, 6) array, ``[m, m, m, rad, rad, rad] / s^order``. The rotation part is
            the derivative of the rotation vector, not the angular velocity.
        """
        if order not in (0, 1, 2, 3):
            raise CdrpmError(f"order: {order}, expected 0, 1, 2 or 3")
        tt = np.asarray(t, dtype=float)[..., None]
        w = 2.0 * np.pi * self.frequency
        out = np.zeros(np.broadcast_shapes(tt.shape, (6,)))
        for j in range(order + 1):
            m = order - j
            wave = self.amplitude * w**m * np.sin(w * tt + self.phase + m * np.pi / 2.0)
            out += math.comb(order, j) * self._ramp(tt, j) * wave
        if order == 0:
            out += self.centre
        return out


def angular_velocities(theta: Array, theta_dot: Array) -> Array:
    """``omega_A = J_l(theta) theta_dot`` [rad/s] over the last axis of (..., 3) stacks of
    rotation vectors [rad] and their rates [rad/s], with ``J_l = I + a [theta]x + b
    [theta]x^2`` the left Jacobian of SO(3) (``a = (1 - cos phi) / phi^2``, ``b = (phi -
    sin phi) / phi^3``, ``phi = |theta|``; their series below phi = 1e-4 rad), applied without
    forming the matrix."""
    phi = np.linalg.norm(theta, axis=-1, keepdims=True)
    small = phi < 1e-4
    safe = np.where(small, 1.0, phi)
    a = np.where(small, 0.5 - phi**2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    b = np.where(small, 1.0 / 6.0 - phi**2 / 120.0, (safe - np.sin(safe)) / safe**3)
    k_dot = np.cross(theta, theta_dot)
    return theta_dot + a * k_dot + b * np.cross(theta, k_dot)


def desired_many(traj: Trajectory, times: Array) -> tuple[Array, Array]:
    """Desired states (N, 13) and accelerations ``[a_G; alpha]`` (N, 6) in A at (N,) times
    [s]; the same numbers as :func:`desired` at each time, computed for all at once."""
    t = np.atleast_1d(np.asarray(times, dtype=float))
    around = t[:, None] + _OFFSETS  # (N, 5): the point and its four neighbours
    xs, dxs = traj.components(around, 0), traj.components(around, 1)  # (N, 5, 6)
    ddx = traj.components(t, 2)
    w = angular_velocities(xs[..., 3:], dxs[..., 3:])  # (N, 5, 3)
    alpha = (w[:, 1] - 8.0 * w[:, 2] + 8.0 * w[:, 3] - w[:, 4]) / (12.0 * _H)
    x, dx = xs[:, 0], dxs[:, 0]
    states = np.concatenate([x[:, :3], rotvec_to_quat_many(x[:, 3:]), dx[:, :3], w[:, 0]], axis=1)
    return states, np.concatenate([ddx[:, :3], alpha], axis=1)


def desired(traj: Trajectory, t: float) -> tuple[Array, Array]:
    """Desired state (13,) and acceleration ``[a_G; alpha]`` (6,) in A at time t [s]."""
    states, accels = desired_many(traj, np.array([t]))
    return states[0], accels[0]
