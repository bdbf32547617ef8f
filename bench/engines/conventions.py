"""Conversions between the reference layout and MuJoCo's and Pinocchio's, in one place.

Reference (:mod:`cdrpm_ref.rigid.dynamics`): ``y = [g (3), q (4) wxyz B->A, v (3), omega (3)]``, all
in the fixed frame A; accelerations ``[a_G; alpha]`` in A; wrenches ``[F; torque]`` at G in A;
Jacobian rows act on ``[v; omega]`` in A.

MuJoCo free joint (body origin at G): ``qpos = [g, q wxyz]``, ``qvel = [v in A, omega in B]``,
``qacc = d(qvel)/dt``; ``xfrc_applied`` is ``[F; torque]`` in A at the body's centre of mass.

Pinocchio free flyer (joint frame at G, aligned with B): ``q = [g, q xyzw]``,
``v = [R^T v, R^T omega]`` (both in B), ``dv = d(v)/dt``, so ``dv[:3] = R^T a_G - w_B x v_B``
is not the world acceleration; external forces are ``[f; n]`` in B about G.

``R`` is the rotation B -> A of the state's quaternion throughout. Every function takes and
returns plain arrays [SI units, rad]; none changes its inputs.
"""

from __future__ import annotations

import math

import numpy as np

from cdrpm_ref.rotation import Array, quat_to_matrix, unit_quat_rows

# ------------------------------------------------------------------------ quaternions


def wxyz_to_xyzw(q: Array) -> Array:
    """Quaternion ``[w, x, y, z]`` (reference, MuJoCo) to ``[x, y, z, w]`` (Pinocchio)."""
    q = np.asarray(q, dtype=float)
    return np.concatenate([q[1:4], q[:1]])


def xyzw_to_wxyz(q: Array) -> Array:
    """Quaternion ``[x, y, z, w]`` (Pinocchio) to ``[w, x, y, z]`` (reference, MuJoCo)."""
    q = np.asarray(q, dtype=float)
    return np.concatenate([q[3:4], q[:3]])


def _blockdiag(a: Array, b: Array) -> Array:
    out = np.zeros((6, 6))
    out[:3, :3] = a
    out[3:, 3:] = b
    return out


# ----------------------------------------------------------------------------- MuJoCo


def reference_to_mujoco_state(y: Array) -> tuple[Array, Array]:
    """Reference state (13,) to MuJoCo ``(qpos (7,), qvel (6,))`` of the free joint.

    Args:
        y: ``[g [m], q wxyz, v [m/s], omega [rad/s]]``, all in A.

    Returns:
        ``qpos = [g [m], q wxyz]`` and ``qvel = [v [m/s] in A, omega [rad/s] in B]``.
    """
    y = np.asarray(y, dtype=float)
    rot = quat_to_matrix(y[3:7])
    return y[0:7].copy(), np.concatenate([y[7:10], rot.T @ y[10:13]])


def mujoco_to_reference_state(qpos: Array, qvel: Array) -> Array:
    """MuJoCo free-joint ``(qpos (7,), qvel (6,))`` to the reference state (13,).

    Args:
        qpos: ``[g [m], q wxyz]``; the quaternion is normalised here.
        qvel: ``[v [m/s] in A, omega [rad/s] in B]``.

    Returns:
        ``[g [m], q wxyz, v [m/s], omega [rad/s]]``, all in A (omega rotated by ``R``). In
        Python floats: the engine calls this at every step, where numpy's per-call cost on
        13 numbers is several MuJoCo steps'.
    """
    gx, gy, gz, w, x, y, z = np.asarray(qpos, dtype=float).tolist()
    vx, vy, vz, a, b, c = np.asarray(qvel, dtype=float).tolist()
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    if not 0.0 < norm < math.inf:  # no rotation to read: NaN quaternion and rates
        return np.array([gx, gy, gz, *[math.nan] * 4, vx, vy, vz, *[math.nan] * 3])
    w, x, y, z = w / norm, x / norm, y / norm, z / norm
    omega = [r0 * a + r1 * b + r2 * c for r0, r1, r2 in unit_quat_rows(w, x, y, z)]
    return np.array([gx, gy, gz, w, x, y, z, vx, vy, vz, *omega])


def mujoco_to_reference_acceleration(qpos: Array, qacc: Array) -> Array:
    """MuJoCo ``qacc`` (6,) to ``[a_G [m/s^2]; alpha [rad/s^2]]`` in A.

    ``qacc[:3]`` is already the world acceleration of G (the body origin); ``qacc[3:]`` is the
    derivative of the body-frame angular velocity, ``R^T alpha``.
    """
    rot = quat_to_matrix(np.asarray(qpos, dtype=float)[3:7])
    qacc = np.asarray(qacc, dtype=float)
    return np.concatenate([qacc[0:3], rot @ qacc[3:6]])


def reference_to_mujoco_acceleration(qpos: Array, accel: Array) -> Array:
    """``[a_G [m/s^2]; alpha [rad/s^2]]`` in A to MuJoCo ``qacc`` (6,); inverse of
    :func:`mujoco_to_reference_acceleration`."""
    rot = quat_to_matrix(np.asarray(qpos, dtype=float)[3:7])
    accel = np.asarray(accel, dtype=float)
    return np.concatenate([accel[0:3], rot.T @ accel[3:6]])


def reference_to_mujoco_wrench(wrench: Array) -> Array:
    """Disturbance wrench ``[F [N]; torque [N m]]`` at G in A to the platform's
    ``xfrc_applied`` row, which MuJoCo applies at the body's centre of mass (= G) in world
    coordinates: the identity, kept as a function so the convention is written and tested."""
    return np.array(wrench, dtype=float).reshape(6)


def mujoco_to_reference_wrench(xfrc: Array) -> Array:
    """``xfrc_applied`` row (6,) to ``[F [N]; torque [N m]]`` at G in A (the identity)."""
    return np.array(xfrc, dtype=float).reshape(6)


def mujoco_to_reference_jacobian(qpos: Array, jac: Array) -> Array:
    """Tendon Jacobian ``dL/dt = J_mj @ qvel`` (n, 6) to the reference ``J`` acting on
    ``[v; omega]`` in A: ``J = [J_mj[:, :3], J_mj[:, 3:] @ R^T]``."""
    rot = quat_to_matrix(np.asarray(qpos, dtype=float)[3:7])
    jac = np.asarray(jac, dtype=float)
    return np.hstack([jac[:, 0:3], jac[:, 3:6] @ rot.T])


def reference_to_mujoco_jacobian(qpos: Array, jac: Array) -> Array:
    """Reference Jacobian (n, 6) on ``[v; omega]`` in A to MuJoCo's, acting on ``qvel``."""
    rot = quat_to_matrix(np.asarray(qpos, dtype=float)[3:7])
    jac = np.asarray(jac, dtype=float)
    return np.hstack([jac[:, 0:3], jac[:, 3:6] @ rot])


def mujoco_to_reference_mass_matrix(qpos: Array, mass: Array) -> Array:
    """MuJoCo's joint-space mass matrix (6, 6) on ``qvel`` to the reference one on
    ``[a_G; alpha]`` in A: ``T^T M T`` with ``qvel = T [v; omega]``, ``T = diag(I, R^T)``."""
    rot = quat_to_matrix(np.asarray(qpos, dtype=float)[3:7])
    t = _blockdiag(np.eye(3), rot.T)
    return t.T @ np.asarray(mass, dtype=float) @ t


def reference_to_mujoco_mass_matrix(qpos: Array, mass: Array) -> Array:
    """Reference mass matrix (6, 6) on ``[a_G; alpha]`` in A to MuJoCo's on ``qvel``:
    ``T M T^T`` (``T`` orthogonal); inverse of :func:`mujoco_to_reference_mass_matrix`."""
    rot = quat_to_matrix(np.asarray(qpos, dtype=float)[3:7])
    t = _blockdiag(np.eye(3), rot.T)
    return t @ np.asarray(mass, dtype=float) @ t.T


# -------------------------------------------------------------------------- Pinocchio


def reference_to_pinocchio_state(y: Array) -> tuple[Array, Array]:
    """Reference state (13,) to the Pinocchio free flyer's ``(q (7,), v (6,))``.

    Args:
        y: ``[g [m], q wxyz, v [m/s], omega [rad/s]]``, all in A.

    Returns:
        ``q = [g [m], q xyzw]`` and ``v = [R^T v [m/s], R^T omega [rad/s]]`` (both in B).
    """
    y = np.asarray(y, dtype=float)
    rot = quat_to_matrix(y[3:7])
    q = np.concatenate([y[0:3], wxyz_to_xyzw(y[3:7])])
    return q, np.concatenate([rot.T @ y[7:10], rot.T @ y[10:13]])


def pinocchio_to_reference_state(q: Array, v: Array) -> Array:
    """Pinocchio free-flyer ``(q (7,), v (6,))`` to the reference state (13,).

    Args:
        q: ``[g [m], q xyzw]``; the quaternion is normalised here.
        v: ``[v [m/s], omega [rad/s]]``, both in the local frame B.

    Returns:
        ``[g [m], q wxyz, v [m/s], omega [rad/s]]``, all in A.
    """
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    quat = xyzw_to_wxyz(q[3:7])
    quat /= np.linalg.norm(quat)
    rot = quat_to_matrix(quat)
    return np.concatenate([q[0:3], quat, rot @ v[0:3], rot @ v[3:6]])


def pinocchio_to_reference_acceleration(q: Array, v: Array, dv: Array) -> Array:
    """Pinocchio ``dv = d(v)/dt`` (6,) to ``[a_G [m/s^2]; alpha [rad/s^2]]`` in A.

    ``v_B = R^T v`` gives ``d(v_B)/dt = R^T a_G - w_B x v_B``, so ``a_G = R (dv[:3] + w_B x
    v_B)``; ``d(w_B)/dt = R^T alpha`` since ``w_B x w_B = 0``.
    """
    rot = quat_to_matrix(xyzw_to_wxyz(np.asarray(q, dtype=float)[3:7]))
    v = np.asarray(v, dtype=float)
    dv = np.asarray(dv, dtype=float)
    return np.concatenate([rot @ (dv[0:3] + np.cross(v[3:6], v[0:3])), rot @ dv[3:6]])


def reference_to_pinocchio_acceleration(q: Array, v: Array, accel: Array) -> Array:
    """``[a_G [m/s^2]; alpha [rad/s^2]]`` in A to Pinocchio's ``dv`` (6,) at ``(q, v)``;
    inverse of :func:`pinocchio_to_reference_acceleration`."""
    rot = quat_to_matrix(xyzw_to_wxyz(np.asarray(q, dtype=float)[3:7]))
    v = np.asarray(v, dtype=float)
    accel = np.asarray(accel, dtype=float)
    return np.concatenate([rot.T @ accel[0:3] - np.cross(v[3:6], v[0:3]), rot.T @ accel[3:6]])


def reference_to_pinocchio_wrench(q: Array, wrench: Array) -> Array:
    """``[F [N]; torque [N m]]`` at G in A to a Pinocchio force ``[f; n]`` (6,) in the joint's
    local frame B about G (the joint origin): ``[R^T F; R^T torque]``."""
    rot = quat_to_matrix(xyzw_to_wxyz(np.asarray(q, dtype=float)[3:7]))
    wrench = np.asarray(wrench, dtype=float)
    return np.concatenate([rot.T @ wrench[0:3], rot.T @ wrench[3:6]])


def pinocchio_to_reference_wrench(q: Array, force: Array) -> Array:
    """Pinocchio force ``[f; n]`` (6,) in B about G to ``[F [N]; torque [N m]]`` in A."""
    rot = quat_to_matrix(xyzw_to_wxyz(np.asarray(q, dtype=float)[3:7]))
    force = np.asarray(force, dtype=float)
    return np.concatenate([rot @ force[0:3], rot @ force[3:6]])


def pinocchio_to_reference_mass_matrix(q: Array, mass: Array) -> Array:
    """Pinocchio's mass matrix (6, 6) on ``v`` (local) to the reference one on
    ``[a_G; alpha]`` in A: ``S^T M S`` with ``v = S [v; omega]``, ``S = diag(R^T, R^T)``."""
    rot = quat_to_matrix(xyzw_to_wxyz(np.asarray(q, dtype=float)[3:7]))
    s = _blockdiag(rot.T, rot.T)
    return s.T @ np.asarray(mass, dtype=float) @ s


def reference_to_pinocchio_mass_matrix(q: Array, mass: Array) -> Array:
    """Reference mass matrix (6, 6) on ``[a_G; alpha]`` in A to Pinocchio's on ``v``:
    ``S M S^T`` (``S`` orthogonal); inverse of :func:`pinocchio_to_reference_mass_matrix`."""
    rot = quat_to_matrix(xyzw_to_wxyz(np.asarray(q, dtype=float)[3:7]))
    s = _blockdiag(rot.T, rot.T)
    return s @ np.asarray(mass, dtype=float) @ s.T
