"""Speed of the workspace methods: the capacity margin on a pose grid against the LP method.

:func:`benchmark_capacity_margin` times the compiled geometric method on a regular grid (the
KNTU CDRPM preset, crossed pairing, 8 cables, the wrench_feasible criterion with a +-10 N,
+-1 N m box: 64 vertices) and the LP method on a seeded random subset of the same grid, in
the same run, and compares their answers there. The ratio of the two speeds is the figure
to record: absolute speeds drift on a shared machine, the ratio much less.

Command line (prints the figures as JSON)::

    python -m bench.perf.workspace [poses] [lp_poses]
"""

from __future__ import annotations

import json
import sys
import time
from typing import Any

import numba
import numpy as np

from cdrpm_ref.rigid.robot import Robot
from cdrpm_ref.workspaces.geometric import PoseArrays, PoseGrid, WorkspaceProblem, compute_margins
from cdrpm_ref.workspaces.kernel import warm_up
from cdrpm_ref.workspaces.lp import compare, lp_workspace

#: External wrench box of the benchmark: +-10 N, +-1 N m [N; N m].
BOX = np.r_[np.full(3, 10.0), np.full(3, 1.0)]


def benchmark_capacity_margin(
    n_poses: int = 1_000_000,
    lp_poses: int = 1000,
    seed: int = 0,
    progress: bool | None = False,
) -> dict[str, Any]:
    """Time the capacity margin on about ``n_poses`` poses and the LP on ``lp_poses``.

    The grid is ``k^3`` positions (``k = round(n_poses ** (1/3))``) spanning 90 % of the
    frame, identity orientation.

    Args:
        n_poses: poses of the geometric method (rounded to a cube).
        lp_poses: poses of the LP method, drawn from the same grid (seeded).
        seed: seed of the LP subset.
        progress: show progress bars (None: when stderr is a terminal).

    Returns:
        ``poses``, ``margin_seconds``, ``margin_poses_per_s``, ``lp_poses``, ``lp_seconds``,
        ``lp_poses_per_s``, ``speedup_vs_lp`` (the ratio of the two speeds),
        ``compile_seconds`` (kernel compile or cache load, excluded from the timing),
        ``seconds_per_million_poses`` (the margin's time scaled to 1e6 poses [s], for the
        60 s target), ``threads`` (numba threads of the margin's kernel),
        ``feasible_fraction`` and, on the LP subset, ``disagree`` (outside the tolerance
        band) and ``disagree_in_band``.
    """
    robot = Robot.kntu_cdrpm("crossed")
    problem = WorkspaceProblem(
        robot, wrench_min=-BOX, wrench_max=BOX, criteria=("wrench_feasible",)
    )
    k = max(1, round(n_poses ** (1.0 / 3.0)))
    reach = 0.9 * np.max(np.abs(robot.frame_anchors), axis=0)
    grid = PoseGrid((-reach[0], reach[0], k), (-reach[1], reach[1], k), (-reach[2], reach[2], k))
    compile_s = warm_up()
    start = time.perf_counter()
    table = compute_margins(problem, grid, progress=progress)
    margin_s = time.perf_counter() - start

    rng = np.random.default_rng(seed)
    pick = np.sort(rng.choice(len(grid), size=min(lp_poses, len(grid)), replace=False))
    positions, rotations, index = grid.chunk(0, len(grid))
    positions, rotations = positions[pick], rotations[index[pick]]
    subset = PoseArrays(positions, rotations)
    start = time.perf_counter()
    lp = lp_workspace(problem, subset, progress=progress)
    lp_s = time.perf_counter() - start
    sub_margins = compute_margins(problem, subset, progress=False)
    agreement = compare(problem, sub_margins, lp)["wrench_feasible"]
    margin_rate = len(grid) / margin_s
    lp_rate = len(subset) / lp_s
    return {
        "robot": robot.name,
        "criterion": "wrench_feasible",
        "box_vertices": int(len(problem.box_vertices("wrench_feasible"))),
        "poses": len(grid),
        "margin_seconds": margin_s,
        "margin_poses_per_s": margin_rate,
        "lp_poses": len(subset),
        "lp_seconds": lp_s,
        "lp_poses_per_s": lp_rate,
        "speedup_vs_lp": margin_rate / lp_rate,
        "compile_seconds": compile_s,
        "seconds_per_million_poses": 1e6 / margin_rate,
        "threads": int(numba.get_num_threads()),
        "feasible_fraction": float(np.mean(table.flags("wrench_feasible"))),
        "disagree": agreement.disagree,
        "disagree_in_band": agreement.disagree_in_band,
    }


def main(argv: list[str] | None = None) -> int:
    """Run :func:`benchmark_capacity_margin` and print its figures as JSON."""
    args = sys.argv[1:] if argv is None else argv
    n = int(float(args[0])) if args else 1_000_000
    lp = int(float(args[1])) if len(args) > 1 else 1000
    print(json.dumps(benchmark_capacity_margin(n, lp, progress=None), indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
