"""Geometric stiffness of the cable wrench under given tensions, and what it predicts.

The pose perturbation is ``[dg; dtheta]``: a displacement of G in A [m] and a small rotation
about axes of A [rad] (``R -> exp(skew(dtheta)) R``). The stiffness is
``K = -d(wrench)/d(pose)`` with the tensions held constant [N/m, N, N m/rad]; gravity adds
nothing to it (its moment about G is zero).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy  # its submodules load on first use: scipy.optimize takes about 1 s

from cdrpm_ref.rigid.dynamics import Model, make_state
from cdrpm_ref.rigid.robot import Robot
from cdrpm_ref.rotation import Array, skew


def geometric_stiffness(robot: Robot, position: Array, rotation: Array, tensions: Array) -> Array:
    """(6, 6) stiffness ``K = -d(-J^T tau)/d[g; theta]`` at a pose, tensions [N] constant;
    over pulleys the exit points and swivels follow the anchors
    (:meth:`cdrpm_ref.rigid.robot.Robot.direction_gradients`)."""
    geo = robot.geometry(position, rotation)
    gradients = robot.direction_gradients(position, rotation)
    tau = np.asarray(tensions, dtype=float)
    k = np.zeros((6, 6))
    for i in range(robot.n_cables):
        u, e = geo.u[i], geo.E[i]
        p_perp = gradients[i]  # du/dB_i: (I - u u^T) / L for a straight cable
        se, su = skew(e), skew(u)
        k[:3, :3] += tau[i] * p_perp
        k[:3, 3:] -= tau[i] * p_perp @ se
        k[3:, :3] += tau[i] * se @ p_perp
        k[3:, 3:] += tau[i] * (su @ se - se @ p_perp @ se)
    return k


@dataclass(frozen=True)
class Modes:
    """Eigen-analysis of ``M^-1 K`` at an equilibrium.

    Attributes:
        eigenvalues: (6,) eigenvalues [s^-2], sorted by real part; a negative real part is an
            unstable direction under constant tensions.
        eigenvectors: (6, 6) columns matching ``eigenvalues``.
        stable: True when every eigenvalue has a positive real part.
    """

    eigenvalues: Array
    eigenvectors: Array
    stable: bool


def modes(model: Model, position: Array, rotation_quat: Array, tensions: Array) -> Modes:
    """Eigen-analysis of ``M^-1 K`` at a pose at rest, M with the cables' inertia."""
    from cdrpm_ref.rotation import quat_to_matrix

    y = make_state(position, rotation_quat, np.zeros(3), np.zeros(3))
    k = geometric_stiffness(model.robot, position, quat_to_matrix(rotation_quat), tensions)
    vals, vecs = np.linalg.eig(np.linalg.solve(model.mass_matrix(y), k))
    order = np.argsort(vals.real)
    vals, vecs = vals[order], vecs[:, order]
    if np.allclose(vals.imag, 0.0, atol=1e-9 * max(1.0, float(np.abs(vals).max()))):
        vals, vecs = vals.real, vecs.real
    return Modes(vals, vecs, bool(np.all(vals.real > 0)))


# ------------------------------------------------------------- free vibration in z
def vertical_force(model: Model, z: float, tensions: Array) -> float:
    """Net vertical force on the platform at (0, 0, z), level, at rest [N]."""
    w = model.robot.structure_matrix(np.array([0.0, 0.0, z]), np.eye(3)) @ tensions
    return float(w[2] + model.robot.mass * model.gravity[2])


def vertical_equilibrium(model: Model, tensions: Array, bracket: float = 0.9) -> float:
    """z0 [m] where the net vertical force vanishes, platform level on the z axis.

    Args:
        model: the robot (anchors, mass [kg]) and gravity in A [m/s^2].
        tensions: (n,) constant cable tensions [N].
        bracket: search z in [-bracket, bracket] x the smallest |z| of a frame anchor [m].
    """
    zmax = bracket * float(np.min(np.abs(model.robot.frame_anchors[:, 2])))
    return float(
        scipy.optimize.brentq(
            lambda z: vertical_force(model, z, tensions), -zmax, zmax, xtol=1e-15, rtol=1e-15
        )
    )


def vertical_stiffness(model: Model, z: float, tensions: Array) -> float:
    """k_zz = K[2, 2] at (0, 0, z), level [N/m]."""
    return float(
        geometric_stiffness(model.robot, np.array([0.0, 0.0, z]), np.eye(3), tensions)[2, 2]
    )


def vertical_potential(model: Model, z: float, tensions: Array) -> float:
    """Potential energy along z under constant tensions [J]: ``-M g_z z + sum tau_i L_i``."""
    lengths = model.robot.cable_lengths(np.array([0.0, 0.0, z]), np.eye(3))
    return float(-model.robot.mass * model.gravity[2] * z + np.dot(tensions, lengths))


def vertical_period(model: Model, tensions: Array, z_start: float = 0.0) -> tuple[float, float]:
    """Exact period [s] of the one-degree vertical oscillation released at rest from
    ``z_start`` [m], by quadrature of the energy, and the other turning point [m].

    Uses ``T = 2 int dz / sqrt(2 (V(z_start) - V(z)) / M)`` with Gauss-Chebyshev
    quadrature for the inverse-square-root ends. The rigid platform only: valid for rho = 0.
    """
    z0 = vertical_equilibrium(model, tensions)
    v_start = vertical_potential(model, z_start, tensions)
    other_side = z0 - (z_start - z0)
    lo, hi = sorted((z0, other_side + 1.5 * (other_side - z0)))

    def gap(z: float) -> float:
        return vertical_potential(model, z, tensions) - v_start

    if other_side < z0:
        z_turn = scipy.optimize.brentq(gap, lo, z0 - 1e-12, xtol=1e-15)
    else:
        z_turn = scipy.optimize.brentq(gap, z0 + 1e-12, hi, xtol=1e-15)
    a, b = sorted((z_start, z_turn))
    mass = model.robot.mass
    mid, half = 0.5 * (a + b), 0.5 * (b - a)

    def chebyshev(nodes: int) -> float:
        # int_a^b f(z) / sqrt((z - a)(b - z)) dz = pi / N sum f(z_k), Gauss-Chebyshev nodes,
        # with f = sqrt((z - a)(b - z)) / sqrt(2 (V0 - V(z)) / M) smooth on [a, b]
        theta = (2.0 * np.arange(1, nodes + 1) - 1.0) * np.pi / (2.0 * nodes)
        z = mid + half * np.cos(theta)
        drop = np.array([v_start - vertical_potential(model, zk, tensions) for zk in z])
        f = half * np.sin(theta) / np.sqrt(2.0 * drop / mass)
        return float(np.pi / nodes * f.sum())

    coarse, fine = chebyshev(200), chebyshev(400)
    if not abs(fine - coarse) <= 1e-9 * fine:
        raise ArithmeticError(f"vertical_period: quadrature did not converge ({coarse}, {fine})")
    return 2.0 * fine, float(z_turn)
