"""Inverse kinematics (eq. 2), the Jacobian (eq. 6) and forward kinematics.

Frames: A is fixed, B is attached to the platform at its centre of mass G. ``position`` is the
vector OG in A [m]; ``rotation`` is the 3x3 matrix from B to A. A cable i runs from the frame
anchor a_i (in A) to the platform point B_i = G + E_i, with E_i = R @ e_i and e_i the platform
anchor in B. The unit vector ``u_i`` points from A_i to B_i, so a tension tau_i pulls the
platform along ``-u_i``.

The Jacobian maps the platform twist ``[v_G; omega]`` (both in A, omega the angular velocity
[rad/s]) to the cable rates: ``dL/dt = J @ [v_G; omega]``, rows ``[u_i^T, (E_i x u_i)^T]``.
The wrench [N; N m] the tensions apply at G, in A, is ``-J^T @ tau``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from cdrpm_ref.rotation import Array, cross, quat_to_matrix, rotvec_to_quat


@dataclass(frozen=True)
class CableGeometry:
    """Per-cable vectors at one pose, or at a stack of poses, all in frame A.

    At one pose the shapes are those below; at a stack of N poses each gains a leading axis of
    N ((N, n, 3), (N, n)).

    Attributes:
        E: (n, 3) platform anchors relative to G [m].
        s: (n, 3) cable vectors A_i -> B_i [m]; over a pulley, the free segment P_i -> B_i
            from the exit point (:func:`cdrpm_ref.rigid.pulley.pulley_geometry`).
        length: (n,) cable lengths [m]; over a pulley, counted from F_i, wrap included.
        u: (n, 3) unit vectors along s (A_i -> B_i, or P_i -> B_i).
    """

    E: Array
    s: Array
    length: Array
    u: Array


def cable_geometry(
    frame_anchors: Array, platform_anchors: Array, position: Array, rotation: Array
) -> CableGeometry:
    """Cable vectors at a pose; see the module docstring for frames and units.

    ``position`` (3,) [m] and ``rotation`` (3, 3) give one pose; (N, 3) and (N, 3, 3) give N
    poses at once, and every field of the result gains that leading axis.

    Implements eq. (2): ``L_i = |g + E_i - a_i|``.
    """
    E = np.asarray(platform_anchors) @ np.swapaxes(np.asarray(rotation), -1, -2)
    s = np.asarray(position)[..., None, :] + E - np.asarray(frame_anchors)
    length = np.sqrt(np.einsum("...ij,...ij->...i", s, s))
    return CableGeometry(E=E, s=s, length=length, u=s / length[..., None])


def jacobian_from_geometry(geo: CableGeometry) -> Array:
    """(n, 6) Jacobian ``[u_i^T, (E_i x u_i)^T]``; (N, n, 6) for a stack of N poses.

    Implements eq. (6), as printed: ``dL/dt = J [v_G; omega]``.
    """
    return np.concatenate([geo.u, cross(geo.E, geo.u)], axis=-1)


def forward_kinematics(
    frame_anchors: Array,
    platform_anchors: Array,
    lengths: Array,
    guess_position: Array,
    guess_rotation: Array,
    tol: float = 1e-13,
) -> tuple[Array, Array]:
    """Pose from cable lengths by Levenberg-Marquardt, starting at a guess.

    Args:
        frame_anchors: (n, 3) a_i in A [m].
        platform_anchors: (n, 3) e_i in B [m].
        lengths: (n,) measured cable lengths [m].
        guess_position: (3,) initial position of G in A [m].
        guess_rotation: (3, 3) initial rotation B -> A.
        tol: tolerance on the residual and step [m].

    Returns:
        ``(position [m], rotation B->A)`` minimising the squared length residuals.
    """
    return forward_kinematics_of(
        lambda p, rot: cable_geometry(frame_anchors, platform_anchors, p, rot),
        lengths,
        guess_position,
        guess_rotation,
        tol,
    )


def forward_kinematics_of(
    geometry: Callable[[Array, Array], CableGeometry],
    lengths: Array,
    guess_position: Array,
    guess_rotation: Array,
    tol: float = 1e-13,
) -> tuple[Array, Array]:
    """Pose from cable lengths by Levenberg-Marquardt, for any cable geometry.

    Args:
        geometry: the cables at a pose, ``geometry(position [m], rotation B -> A)``; its
            lengths [m] are matched and :func:`jacobian_from_geometry` of it is their Jacobian.
        lengths: (n,) measured cable lengths [m].
        guess_position: (3,) initial position of G in A [m].
        guess_rotation: (3, 3) initial rotation B -> A.
        tol: tolerance on the residual and step [m].

    Returns:
        ``(position [m], rotation B->A)`` minimising the squared length residuals.
    """
    from scipy.optimize import least_squares

    r0 = np.asarray(guess_rotation, dtype=float)
    lengths = np.asarray(lengths, dtype=float)

    def pose(x: Array) -> tuple[Array, Array]:
        # rotation as a world-frame rotation vector applied to the guess
        return x[:3], quat_to_matrix(rotvec_to_quat(x[3:])) @ r0

    def residual(x: Array) -> Array:
        p, rot = pose(x)
        return geometry(p, rot).length - lengths

    def jac(x: Array) -> Array:
        # dL = J [dp; dtheta] for a small world-frame rotation; exact at x[3:] = 0 and a
        # good approximation nearby, which is all Levenberg-Marquardt needs.
        p, rot = pose(x)
        return jacobian_from_geometry(geometry(p, rot))

    x0 = np.concatenate([np.asarray(guess_position, dtype=float), np.zeros(3)])
    sol = least_squares(residual, x0, jac=jac, method="lm", xtol=tol, ftol=tol, gtol=tol)
    return pose(sol.x)
