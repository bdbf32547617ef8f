"""Reading a ``kind = "pulleys"`` scenario file: what ignoring a robot's pulleys costs.

The file holds ``kind``, ``description``, ``gravity`` [m/s^2] (in A), ``[robot]`` (a robot with
pulleys: the three pulley keys, from the table or its robot file), ``[trajectory]`` (the
desired motion, read as the ``pd`` kind reads it), ``[time]`` (``duration`` and ``sample_dt``
[s] of the trajectory's samples), ``[pulleys]`` with ``poses`` (how many of those samples the
controller that ignores the pulleys is solved at) and ``[workspace]`` (the grid and criteria,
read as the ``workspace`` kind reads them). Keys, units and defaults: ``docs/scenarios.md``,
"Pulleys"; the study: ``docs/pulleys.md``. Every problem is a one-line :class:`ScenarioError`
naming the file and the key, raised before anything runs: among them a trajectory sample or
a grid pose where a platform anchor lies on its pulley's swivel axis or inside its circle.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bench.scenario.desired import SinusoidTrajectory, desired_many
from bench.scenario.inputs import file_sha256
from bench.scenario.limits import check_scenario
from cdrpm_ref.errors import CdrpmError
from cdrpm_ref.rigid.robot import Robot
from cdrpm_ref.rotation import Array, quat_to_matrix_many

from .engine_free import engine_free_scenario
from .geometry import geometry_warnings
from .schema import PulleyStudy, Scenario, TimeGrid, WorkspaceStudy
from .sections import read_robot, read_time, read_trajectory, read_workspace, robot_file
from .table import Table, read_description

#: The top-level keys of a pulleys scenario.
KEYS = ("kind", "description", "gravity", "robot", "trajectory", "time", "pulleys", "workspace")
#: Grid poses checked at once.
CHUNK = 4096
#: The most poses the study solves by forward kinematics (each about 0.1 s over pulleys).
MAX_POSES = 1000


def trajectory_poses(trajectory: SinusoidTrajectory, grid: TimeGrid) -> tuple[Array, Array]:
    """The desired poses at the grid's samples: positions (N, 3) of G in A [m] and rotations
    (N, 3, 3) B -> A."""
    states, _ = desired_many(trajectory, grid.times())
    return states[:, :3], quat_to_matrix_many(states[:, 3:7])


def _first_bad(robot: Robot, positions: Array, rotations: Array) -> tuple[int, str] | None:
    """The first pose whose cables do not run over their pulleys, and why; None if none."""
    try:
        robot.geometry(positions, rotations)
    except CdrpmError:
        for k in range(len(positions)):
            try:
                robot.geometry(positions[k], rotations[k])
            except CdrpmError as exc:
                return k, str(exc)
    return None


def _check_poses(
    top: Table, robot: Robot, trajectory: SinusoidTrajectory, grid: TimeGrid, ws: WorkspaceStudy
) -> None:
    """Refuse a trajectory sample or a grid pose where a cable cannot run over its pulley."""
    positions, rotations = trajectory_poses(trajectory, grid)
    bad = _first_bad(robot, positions, rotations)
    if bad is not None:
        k, why = bad
        raise top.error("trajectory", f"at t = {grid.times()[k]:g} s: {why}")
    poses = ws.grid()
    for start in range(0, len(poses), CHUNK):  # a bounded stack of poses at a time
        positions, rotations, index = poses.chunk(start, min(len(poses), start + CHUNK))
        bad = _first_bad(robot, positions, rotations[index])
        if bad is not None:
            k, why = bad
            g = ", ".join(f"{x:g}" for x in positions[k])
            raise top.error("workspace", f"at the grid's pose G = ({g}) m: {why}")


def load_pulleys(path: Path, top: Table, scenario_id: str) -> Scenario:
    """The scenario of a pulleys file: its robot (with pulleys), no engine, the trajectory,
    its samples and the study.

    Args:
        path: this file.
        top: its top-level table.
        scenario_id: its id.

    Raises:
        ScenarioError: a key outside :data:`KEYS`, a bad value, a robot without pulleys, a
            pose where a cable cannot run over its pulley; naming the file and the key.
    """
    for k in top.data:
        if k not in KEYS:
            raise top.error(
                k, 'not part of a kind = "pulleys" scenario (it holds only '
                + ", ".join(KEYS) + ")",
            )  # fmt: skip
    top.string("kind", choices=("pulleys",))
    description = read_description(top)
    gravity = top.vector("gravity", 3, np.array([0.0, 0.0, -9.81]))
    robot = read_robot(top, path.parent)
    if robot.pulleys is None:
        raise top.error(
            "robot.pulley_fixed_locations",
            'missing: kind = "pulleys" studies a robot with pulleys (give '
            "pulley_fixed_locations, pulley_entry_vectors and pulley_radii)",
        )
    for k in ("cable_stiffness", "cable_damping"):
        if k in top.data.get("robot", {}):
            raise top.error(f"robot.{k}", 'not for kind = "pulleys": its cables are rigid')
    trajectory = read_trajectory(top)
    grid = read_time(top)
    table = top.table("pulleys", required=True)
    table.expect("poses")
    poses = table.integer("poses", minimum=1)
    if poses > min(MAX_POSES, grid.n_samples):
        raise table.error(
            "poses",
            f"{poses}, at most {min(MAX_POSES, grid.n_samples)} (the trajectory's "
            f"{grid.n_samples} samples, and {MAX_POSES} solves)",
        )
    table.finish()
    workspace = read_workspace(top, robot, gravity)
    top.finish()
    _check_poses(top, robot, trajectory, grid, workspace)
    named = robot_file(top, path.parent)
    files = (path,) if named is None else (path, named)
    scenario = engine_free_scenario(
        scenario_id,
        path,
        "pulleys",
        description,
        gravity,
        robot,
        grid,
        tuple((f, file_sha256(f)) for f in files),
        trajectory=trajectory,
        pulley_study=PulleyStudy(poses, workspace),
        robot_warnings=geometry_warnings(robot, gravity, None, None),
    )
    check_scenario(scenario, top.file)  # sizes, before anything runs
    return scenario
