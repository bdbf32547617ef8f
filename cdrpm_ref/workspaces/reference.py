"""Plain numpy hyperplane shifting at one pose: the compiled kernel's formulas, written the
long way (SVD normals, every vertex of the wrench box enumerated), with the worst hyperplane.

It checks :mod:`cdrpm_ref.workspaces.kernel` (same margins to round-off) and tells which
facet and which side limit a pose, which the finite-difference checks of the margin need.
Units and frames as in :mod:`cdrpm_ref.workspaces.geometric`: scaled wrench space, margins [N].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cdrpm_ref.rotation import Array
from cdrpm_ref.workspaces.geometric import (
    BOX_CRITERIA,
    COMBO_RTOL,
    RANK_RTOL,
    WorkspaceProblem,
    combos_of,
)
from cdrpm_ref.workspaces.kernel import rank_ratio


@dataclass(frozen=True)
class Facet:
    """The hyperplane that limits a margin.

    Attributes:
        margin: the margin [N] (at most 0 at a rank-deficient pose).
        normal: (6,) unit normal in the scaled wrench space, pointing from the wrench box to
            the facet that limits it (for a box criterion) or to the weaker side (closure).
        combo: (5,) the columns that span the hyperplane.
        rank_deficient: the pose has rank < 6 by the convention.
    """

    margin: float
    normal: Array
    combo: tuple[int, ...]
    rank_deficient: bool


def _normals(Ws: Array) -> list[tuple[tuple[int, ...], Array]]:
    """Unit normals of the hyperplanes spanned by 5 columns of ``Ws`` (singular vectors).

    A set is skipped when ``sigma_5 / sigma_1 < COMBO_RTOL``: the kernel's QR test bounds the
    same quantity, and both skip exactly the dependent sets (~1e-16) of symmetric poses."""
    out = []
    combos, _ = combos_of(Ws.shape[1])
    for combo in combos.tolist():
        U, S, _ = np.linalg.svd(Ws[:, combo], full_matrices=True)
        if S[4] >= COMBO_RTOL * S[0]:
            out.append((tuple(combo), U[:, 5]))
    return out


def scaled_structure_matrix(problem: WorkspaceProblem, position: Array, rotation: Array) -> Array:
    """(6, n) ``W~ = diag(1, 1, 1, 1/l, 1/l, 1/l) W`` at a pose (dimensionless)."""
    W = problem.robot.structure_matrix(np.asarray(position), np.asarray(rotation))
    return np.ascontiguousarray(problem.scale[:, None] * W)


def _rank_deficient(Ws: Array) -> bool:
    n = Ws.shape[1]
    return not rank_ratio(Ws, np.empty((6, n)), np.empty((6, 6)), np.empty(6)) >= RANK_RTOL


def box_facet(problem: WorkspaceProblem, criterion: str, position: Array, rotation: Array) -> Facet:
    """Capacity margin [N] of a box criterion at one pose, and its limiting facet.

    ``margin = min over hyperplanes d, vertices v of
    (sum_j half_j |d . w~_j| - |d . (S v - W~ mid)|)``.
    """
    if criterion not in BOX_CRITERIA:
        raise ValueError(f"criterion: {criterion!r} is not a box criterion")
    robot = problem.robot
    Ws = scaled_structure_matrix(problem, position, rotation)
    n = Ws.shape[1]
    mid = np.full(n, 0.5 * (robot.tension_min + robot.tension_max))
    half = np.full(n, 0.5 * (robot.tension_max - robot.tension_min))
    c = Ws @ mid
    vertices = problem.box_vertices(criterion) * problem.scale
    best = Facet(np.inf, np.zeros(6), (), False)
    for combo, d in _normals(Ws):
        support = float(np.sum(half * np.abs(d @ Ws)))
        offsets = (vertices - c) @ d
        k = int(np.argmax(np.abs(offsets)))
        value = support - abs(float(offsets[k]))
        if value < best.margin:
            side = 1.0 if offsets[k] >= 0 else -1.0
            best = Facet(value, side * d, combo, False)
    if _rank_deficient(Ws):
        best = Facet(min(best.margin, 0.0), best.normal, best.combo, True)
    return best


def closure_facet(problem: WorkspaceProblem, position: Array, rotation: Array) -> Facet:
    """Closure margin [N] at one pose and its limiting hyperplane.

    ``margin = min over hyperplanes d of min(max_j d . w~_j top_j, max_j -d . w~_j top_j)``,
    j over the columns not spanning the hyperplane, ``top_j`` = tension_max [N].
    """
    Ws = scaled_structure_matrix(problem, position, rotation)
    n = Ws.shape[1]
    top = problem.robot.tension_max
    best = Facet(np.inf, np.zeros(6), (), False)
    for combo, d in _normals(Ws):
        others = [j for j in range(n) if j not in combo]
        a = (d @ Ws[:, others]) * top[others]
        plus, minus = float(np.max(a)), float(np.max(-a))
        value = min(plus, minus)
        if value < best.margin:
            best = Facet(value, d if plus <= minus else -d, combo, False)
    if _rank_deficient(Ws):
        best = Facet(min(best.margin, 0.0), best.normal, best.combo, True)
    return best
