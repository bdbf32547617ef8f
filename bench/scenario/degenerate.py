"""Degenerate robots: a Jacobian that is rank-deficient at the scenario's initial pose.

Such a robot cannot produce every wrench at that pose (``W = -J^T`` has rank < 6), so a
closed loop's feedforward is infeasible there and its tracking is meaningless: pd and tolerance
scenarios are refused at load time (bad input) with the rank and the pose. Open loop runs it,
since its motion is still well defined, and its summary carries a warning (``warnings``).
Workspace scenarios map rank-deficient poses by their own convention and are not checked here.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from bench.scenario.table import ScenarioError
from cdrpm_ref.rotation import quat_to_matrix, rotvec_to_quat

if TYPE_CHECKING:
    from bench.scenario.schema import Scenario

#: Singular values of the (n, 6) Jacobian below this fraction of the largest count as zero.
#: The Jacobian is dimensionless in its force rows and in metres in its moment rows; with
#: anchors of order 0.1-1 m the smallest singular value of a sound robot is above 1e-3 of the
#: largest, and a degenerate one falls to roundoff, ~1e-16.
RANK_TOLERANCE = 1e-9


def initial_rank(scenario: Scenario) -> int:
    """Rank of the robot's Jacobian at the scenario's initial pose (6 when full)."""
    rotation = quat_to_matrix(rotvec_to_quat(scenario.rotation_vector))
    jac = scenario.robot.jacobian(scenario.position, rotation)
    sv = np.linalg.svd(jac, compute_uv=False)
    return int(np.count_nonzero(sv > RANK_TOLERANCE * sv[0])) if sv[0] > 0 else 0


def _pose(scenario: Scenario) -> str:
    p = ", ".join(f"{v:g}" for v in scenario.position)
    r = ", ".join(f"{v:g}" for v in scenario.rotation_vector)
    return f"initial position [{p}] m, rotation vector [{r}] rad"


def refuse_degenerate(scenario: Scenario, file: str) -> None:
    """Refuse a pd or tolerance scenario whose Jacobian is rank-deficient at its initial pose.

    Raises:
        ScenarioError: naming the file, ``robot``, the rank and the pose.
    """
    if scenario.kind not in ("pd", "tolerance"):
        return
    rank = initial_rank(scenario)
    if rank < 6:
        raise ScenarioError(
            file,
            "robot",
            f"the Jacobian has rank {rank} < 6 at the {_pose(scenario)}: the cables cannot "
            "produce every wrench there, so a closed loop is not run",
        )


def warnings_for(scenario: Scenario) -> list[str]:
    """Warnings for a run's summary (``warnings``): a rank-deficient Jacobian at the start."""
    rank = initial_rank(scenario)
    if rank >= 6:
        return []
    return [
        f"robot: the Jacobian has rank {rank} < 6 at the {_pose(scenario)}; the cables cannot "
        "produce every wrench there"
    ]
