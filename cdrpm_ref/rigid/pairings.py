"""Pairings of a box robot: which platform vertex each frame vertex's cable meets.

A pairing is a permutation ``p`` of the eight cube vertices of
:data:`cdrpm_ref.rigid.robot.VERTEX_SIGNS`: cable i runs from frame vertex i to platform vertex
``p[i]``, the platform anchor ``e_i = h * VERTEX_SIGNS[p[i]]`` in B with h the platform's half
sizes [m]. The identity is the ``"plain"`` pairing (rank 5 at the centre), ``(0, 1, 2, ...)``
with z flipped the ``"crossed"`` preset.

:func:`screen` evaluates all 8! = 40 320 of them at the home pose, at once:

* the rank of the Jacobian (eq. 6);
* whether tensions within the limits hold the platform there against gravity: the margin of
  :func:`cdrpm_ref.rigid.force_distribution.feasibility_margin` (the largest ``m`` with
  ``tension_min + m <= tau <= tension_max - m`` and ``W tau = -M g``), computed exactly by
  enumerating the vertices of that three-variable LP (the null space of W is two-dimensional
  for rank 6 and eight cables) instead of one HiGHS call per pairing;
* a first-order static ATS estimate [m]: the PD servoes the cable lengths, so a length error
  ``dL`` moves the pose by ``J^+ dL``; a displacement uniform in a ball of radius r gives
  every cable an independent ``dL_i`` of variance ``r^2 / 5`` (frame or platform anchor
  alike), so the RMS position and orientation errors are ``r sqrt(tr(P_pp) / 5)`` and
  ``r sqrt(tr(P_oo) / 5)`` with ``P = J^+ J^+T``. The estimate is the radius at which the
  first of them reaches its target. It is the same for r_ATS and s_ATS.
"""

from __future__ import annotations

import itertools

import numpy as np

from cdrpm_ref.rigid.robot import VERTEX_SIGNS, Robot
from cdrpm_ref.rotation import Array

#: Relative singular value below which a Jacobian counts as rank-deficient (as
#: :data:`cdrpm_ref.rigid.robot.RANK_TOL`).
RANK_TOL = 1e-9


#: The eight sign-flip pairings: platform vertex signs = frame vertex signs times these.
SIGN_FLIPS: tuple[tuple[float, float, float], ...] = tuple(
    (a, b, c) for a in (1.0, -1.0) for b in (1.0, -1.0) for c in (1.0, -1.0)
)


def all_permutations() -> Array:
    """(40320, 8) every permutation of the eight vertices, in lexicographic order."""
    return np.array(list(itertools.permutations(range(8))), dtype=np.int64)


def permutation_of_signs(factors: tuple[float, float, float]) -> tuple[int, ...]:
    """The permutation of a sign-factor pairing: frame vertex signs times ``factors``."""
    rows = [tuple(v) for v in VERTEX_SIGNS.tolist()]
    return tuple(rows.index(tuple((VERTEX_SIGNS[i] * factors).tolist())) for i in range(8))


def platform_anchors(robot: Robot, permutation: tuple[int, ...] | Array) -> Array:
    """(8, 3) platform anchors [m] in B of a pairing, with the robot's half sizes."""
    half = np.abs(robot.platform_anchors).max(axis=0)
    return np.asarray(VERTEX_SIGNS[np.asarray(permutation)] * half)


def _margins(W: Array, wrench: Array, lo: float, hi: float) -> Array:
    """Feasibility margins [N] of (P, 6, 8) rank-6 structure matrices for one wrench."""
    _, _, vt = np.linalg.svd(W)
    null = np.swapaxes(vt[:, 6:, :], 1, 2)  # (P, 8, 2)
    tau_p = np.einsum("pij,j->pi", np.linalg.pinv(W), wrench)  # (P, 8)
    P = W.shape[0]
    ones = np.ones((P, 8, 1))
    G = np.concatenate([np.concatenate([-null, ones], 2), np.concatenate([null, ones], 2)], 1)
    h = np.concatenate([tau_p - lo, hi - tau_p], 1)  # G x <= h, x = (lambda1, lambda2, m)
    triples = np.array(list(itertools.combinations(range(16), 3)))
    A = G[:, triples]  # (P, T, 3, 3)
    b = h[:, triples]  # (P, T, 3)
    det = np.linalg.det(A)
    ok = np.abs(det) > 1e-12
    A = np.where(ok[..., None, None], A, np.eye(3))
    x = np.linalg.solve(A, b[..., None])[..., 0]  # (P, T, 3)
    slack = h[:, None, :] - np.einsum("pkj,ptj->ptk", G, x)
    feasible = ok & np.all(slack >= -1e-9 * max(1.0, hi), axis=2)
    return np.asarray(np.where(feasible, x[..., 2], -np.inf).max(axis=1))


def screen(
    robot: Robot,
    gravity: Array,
    target_position: float,
    target_orientation: float,
    permutations: Array | None = None,
    chunk: int = 500,
) -> dict[str, Array]:
    """Rank, holding margin and first-order ATS estimate of pairings at the home pose.

    Args:
        robot: a box robot whose cable i leaves frame vertex i (the KNTU CDRPM preset).
        gravity: (3,) gravitational acceleration in A [m/s^2].
        target_position: the position precision to retain [m].
        target_orientation: the orientation precision to retain [rad].
        permutations: (P, 8) pairings, all 40 320 by default.
        chunk: pairings per vectorised block (memory: about chunk x 560 x 30 floats).

    Returns:
        ``permutations`` (P, 8), ``rank`` (P,), ``margin`` [N] (P,; -inf where rank < 6 or
        no tensions within the limits hold the platform), ``estimate`` [m] (P,; 0 where rank
        < 6), ``condition`` (P,) the Jacobian's condition number (mixed units m and m/rad).
    """
    robot.refuse_pulleys("the pairing screen")
    perms = all_permutations() if permutations is None else np.asarray(permutations)
    half = np.abs(robot.platform_anchors).max(axis=0)
    E = VERTEX_SIGNS[perms] * half @ robot.home_rotation.T  # (P, 8, 3) in A
    s = robot.home_position + E - robot.frame_anchors
    u = s / np.linalg.norm(s, axis=2, keepdims=True)
    J = np.concatenate([u, np.cross(E, u)], axis=2)  # (P, 8, 6)
    sv = np.linalg.svd(J, compute_uv=False)
    rank = np.count_nonzero(sv > RANK_TOL * sv[:, :1], axis=1)
    full = rank == 6
    lo, hi = robot.scalar_limits()
    wrench = -robot.mass * np.asarray(gravity, dtype=float)
    wrench6 = np.r_[wrench, 0.0, 0.0, 0.0]
    margin = np.full(len(perms), -np.inf)
    estimate = np.zeros(len(perms))
    idx = np.flatnonzero(full)
    for start in range(0, idx.size, chunk):
        part = idx[start : start + chunk]
        Jp = J[part]
        margin[part] = _margins(-np.swapaxes(Jp, 1, 2), wrench6, lo, hi)
        pinv = np.linalg.pinv(Jp)  # (p, 6, 8)
        rms_p = np.sqrt(np.einsum("pij,pij->p", pinv[:, :3], pinv[:, :3]) / 5.0)
        rms_o = np.sqrt(np.einsum("pij,pij->p", pinv[:, 3:], pinv[:, 3:]) / 5.0)
        estimate[part] = np.minimum(target_position / rms_p, target_orientation / rms_o)
    condition = np.where(full, sv[:, 0] / np.maximum(sv[:, -1], 1e-300), np.inf)
    return {
        "permutations": perms,
        "rank": rank,
        "margin": margin,
        "estimate": estimate,
        "condition": condition,
    }
