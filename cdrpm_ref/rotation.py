"""Rotations: quaternions (scalar first, ``[w, x, y, z]``), rotation vectors, skew matrices.

Every quaternion in this package is unit, scalar first, and maps platform frame B to fixed
frame A: ``v_A = R(q) @ v_B``. Angular velocities are in the fixed frame A unless a name says
otherwise.

Names: a function ``f`` takes one rotation (a (4,) quaternion, a (3,) rotation vector, a
(3, 3) matrix); ``f_many`` is the same map over stacks, on the last axis (or the last two for
matrices) of (..., 4), (..., 3) or (..., 3, 3) arrays, e.g. :func:`quat_to_matrix` and
:func:`quat_to_matrix_many`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

#: Arrays of floats; kept loose (NDArray[Any]) so that lists and float arrays type-check alike.
Array = NDArray[Any]


def skew(v: Array) -> Array:
    """Cross-product matrix: ``skew(a) @ b == np.cross(a, b)``; works on (..., 3) stacks."""
    v = np.asarray(v, dtype=float)
    out = np.zeros((*v.shape[:-1], 3, 3))
    out[..., 0, 1] = -v[..., 2]
    out[..., 0, 2] = v[..., 1]
    out[..., 1, 0] = v[..., 2]
    out[..., 1, 2] = -v[..., 0]
    out[..., 2, 0] = -v[..., 1]
    out[..., 2, 1] = v[..., 0]
    return out


def cross(a: Array, b: Array) -> Array:
    """Cross product over the last axis, broadcasting like ``np.cross`` but several times
    faster for the small (n, 3) stacks of this package. Two single vectors of doubles are
    multiplied in Python floats (the same IEEE operations, without an array per entry); the
    components of a stack are written into one array, not stacked."""
    a = np.asarray(a)
    b = np.asarray(b)
    if a.shape == (3,) == b.shape and a.dtype == np.float64 == b.dtype:
        x0, x1, x2 = a.tolist()
        y0, y1, y2 = b.tolist()
        return np.array([x1 * y2 - x2 * y1, x2 * y0 - x0 * y2, x0 * y1 - x1 * y0])
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    c0 = a1 * b2 - a2 * b1
    out = np.empty((*np.shape(c0), 3), dtype=c0.dtype)
    out[..., 0] = c0
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out


def quat_to_matrix(q: Array) -> Array:
    """Rotation matrix of a quaternion ``[w, x, y, z]`` (normalised here), B to A."""
    w, x, y, z = np.asarray(q, dtype=float).tolist()  # Python floats: no array per entry
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    if not 0.0 < norm < math.inf:  # a zero or non-finite quaternion: no rotation (NaNs)
        return np.full((3, 3), np.nan)
    return np.array(unit_quat_rows(w / norm, x / norm, y / norm, z / norm))


def unit_quat_rows(w: Any, x: Any, y: Any, z: Any) -> tuple[tuple[Any, ...], ...]:
    """The rows of the rotation matrix (B to A) of a unit quaternion ``[w, x, y, z]``: in
    Python floats from Python floats (for callers that work on one state at a time), entry by
    entry over stacks from numpy arrays of one shape, and compiled into the numba kernels
    (:data:`cdrpm_ref.kernels.sample.quat_rows`). The one place the formula is written."""
    return (
        (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)),
    )


def matrix_to_quat(rot: Array) -> Array:
    """Unit quaternion ``[w, x, y, z]`` with ``w >= 0`` of a rotation matrix."""
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(np.asarray(rot, dtype=float)).as_quat()
    q = np.array([w, x, y, z])
    return q if w >= 0 else -q


def rotvec_to_quat(rv: Array) -> Array:
    """Quaternion ``[w, x, y, z]`` of a rotation vector (axis times angle [rad])."""
    rv = np.asarray(rv, dtype=float)
    angle = float(np.linalg.norm(rv))
    if angle < 1e-300:
        return np.array([1.0, 0.0, 0.0, 0.0])
    axis = rv / angle
    return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * axis])


def quat_to_rotvec(q: Array) -> Array:
    """Rotation vector [rad] of a quaternion ``[w, x, y, z]``, angle in [0, pi]."""
    q = np.asarray(q, dtype=float) / np.linalg.norm(q)
    if q[0] < 0:
        q = -q
    s = float(np.linalg.norm(q[1:]))
    if s < 1e-300:
        return np.zeros(3)
    angle = 2.0 * np.arctan2(s, q[0])
    return np.asarray(angle * q[1:] / s)


def quat_multiply(p: Array, q: Array) -> Array:
    """Hamilton product ``p * q`` of quaternions ``[w, x, y, z]``."""
    pw, pv = p[0], np.asarray(p[1:])
    qw, qv = q[0], np.asarray(q[1:])
    return np.concatenate([[pw * qw - pv @ qv], pw * qv + qw * pv + cross(pv, qv)])


def quat_derivative(q: Array, omega_world: Array) -> Array:
    """Time derivative of ``q`` under an angular velocity in the fixed frame [rad/s]:
    ``dq/dt = 1/2 [0, omega] * q``."""
    return 0.5 * quat_multiply(np.concatenate([[0.0], omega_world]), q)


def orientation_error(q_a: Array, q_b: Array) -> float:
    """Angle [rad] of the rotation between two orientations, in [0, pi].

    Computed as ``2 atan2(|vec(conj(q_a) q_b)|, |w|)``, accurate to roundoff for small angles
    (an ``arccos`` of the dot product would lose half the digits).
    """
    qa = np.asarray(q_a, dtype=float) / np.linalg.norm(q_a)
    qb = np.asarray(q_b, dtype=float) / np.linalg.norm(q_b)
    conj = np.concatenate([[qa[0]], -qa[1:]])
    d = quat_multiply(conj, qb)
    return 2.0 * float(np.arctan2(np.linalg.norm(d[1:]), abs(d[0])))


def quat_multiply_many(p: Array, q: Array) -> Array:
    """Hamilton product ``p * q`` over the last axis of (..., 4) stacks, scalar first."""
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    w = p[..., :1] * q[..., :1] - np.sum(p[..., 1:] * q[..., 1:], axis=-1, keepdims=True)
    v = p[..., :1] * q[..., 1:] + q[..., :1] * p[..., 1:] + cross(p[..., 1:], q[..., 1:])
    return np.concatenate([w, v], axis=-1)


def quat_to_rotvec_many(q: Array) -> Array:
    """Rotation vectors [rad] of (..., 4) quaternion stacks, angles in [0, pi]."""
    q = np.asarray(q, dtype=float)
    q = q * np.where(q[..., :1] < 0, -1.0, 1.0)
    s = np.linalg.norm(q[..., 1:], axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(s, q[..., :1])
    # angle / s -> 2 as s -> 0 (q = [1, 0, 0, 0] + small)
    scale = np.where(s > 1e-300, angle / np.maximum(s, 1e-300), 2.0)
    return q[..., 1:] * scale


def rotvec_to_quat_many(rv: Array) -> Array:
    """Unit quaternions ``[w, x, y, z]`` of (..., 3) stacks of rotation vectors [rad]."""
    rv = np.asarray(rv, dtype=float)
    angle = np.linalg.norm(rv, axis=-1, keepdims=True)
    # sin(angle / 2) / angle -> 1/2 as angle -> 0
    scale = np.where(angle > 1e-300, np.sin(0.5 * angle) / np.maximum(angle, 1e-300), 0.5)
    return np.concatenate([np.cos(0.5 * angle), scale * rv], axis=-1)


def orientation_error_many(q_a: Array, q_b: Array) -> Array:
    """(...,) angles [rad] of the rotations between two (..., 4) stacks of quaternions
    ``[w, x, y, z]``, in [0, pi]: :func:`orientation_error` over a stack."""
    qa = np.asarray(q_a, dtype=float)
    qb = np.asarray(q_b, dtype=float)
    qa = qa / np.linalg.norm(qa, axis=-1, keepdims=True)
    qb = qb / np.linalg.norm(qb, axis=-1, keepdims=True)
    d = quat_multiply_many(qa * np.array([1.0, -1.0, -1.0, -1.0]), qb)
    return np.asarray(2.0 * np.arctan2(np.linalg.norm(d[..., 1:], axis=-1), np.abs(d[..., 0])))


def quat_to_matrix_many(q: Array) -> Array:
    """(..., 3, 3) rotation matrices (B to A) of (..., 4) quaternions ``[w, x, y, z]``
    (normalised here): :func:`quat_to_matrix` over a stack."""
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    rows = unit_quat_rows(q[..., 0], q[..., 1], q[..., 2], q[..., 3])
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)
