"""What ignoring a robot's pulleys costs: the pulley model against the point model.

The *pulley model* is the robot as given: each cable runs along its entry vector into F,
wraps its swivelling pulley and leaves it along the tangent to the platform anchor B; its
length is counted from F, wrap included (:func:`cdrpm_ref.rigid.pulley.wrap`). The *point
model* is the same robot without pulleys, its cables straight from F to B
(:func:`point_model`: frame anchors at F). Three measurements, every one in frame A:

* **Lengths**: along the desired trajectory's samples, the pulley model's lengths minus the
  point model's, per cable: the largest absolute difference and the RMS [m]; raw, and homed
  (less the difference at the robot's home pose, the offset an encoder zeroed at home
  absorbs).
* **Pose error of a controller that ignores the pulleys**, kinematically: at ``poses`` of
  the samples, the robot with pulleys is driven to the point model's lengths of the desired
  pose (raw, and homed: plus the home offset) and its pose found by forward kinematics over
  the pulleys (:meth:`cdrpm_ref.Robot.forward_kinematics`, Levenberg-Marquardt on
  ``Robot.geometry``). With more cables than six the commanded lengths are in general not
  the lengths of any pose: the solve returns the least-squares pose (to first order the rest
  of elastic cables of equal stiffness, the pretension aside), and the length mismatch the
  cables then take by stretching is stored beside it. Two checks of each solve: the
  least-squares optimum's normal equations ``J^T r = 0`` at the pose found, and the round
  trip (forward kinematics of the pulley model's own lengths at the desired pose, started
  from the pose found, returns the desired pose).
* **Workspace**: the LP method (:func:`cdrpm_ref.workspaces.lp.lp_workspace`) decides each
  criterion at every pose of the grid for both models; the fractions of the grid inside (in
  all, and per orientation of the grid), the poses of rank < 6 and the poses where the
  models disagree.

Files: ``lengths.csv`` (per sample, the pulley model's length minus the point model's per
cable [m]), ``poses.csv`` (per solved pose, the errors), ``workspace.csv`` (per grid pose,
both models' answers).
"""

from __future__ import annotations

import csv
import io
import time
from typing import Any

import numpy as np

from bench.cases.options import RunOptions
from bench.scenario import Scenario
from bench.scenario.pulleys import trajectory_poses
from bench.store.results import write_atomic
from cdrpm_ref import Robot
from cdrpm_ref.rigid.kinematics import jacobian_from_geometry
from cdrpm_ref.rotation import Array, matrix_to_quat, orientation_error
from cdrpm_ref.workspaces.lp import lp_workspace

#: The paper's static accuracy targets: 0.015 mm and 0.005 degree.
TARGET_POSITION_M = 1.5e-5
TARGET_ORIENTATION_RAD = float(np.radians(0.005))
#: The controllers that ignore the pulleys: their lengths as given, or homed.
VARIANTS = ("raw", "homed")
#: The most disagreeing grid poses listed in the summary (``workspace.csv`` holds them all).
LISTED = 20


def point_model(robot: Robot) -> Robot:
    """The robot without its pulleys: straight cables from each pulley's F (frame anchors at F)."""
    assert robot.pulleys is not None
    return robot.replace(frame_anchors=robot.pulleys.fixed_location, pulleys=None)


def length_differences(
    robot: Robot, positions: Array, rotations: Array
) -> tuple[Array, Array, Array]:
    """The pulley model's and the point model's lengths at poses, and the home offset.

    Args:
        robot: the robot with pulleys.
        positions: (N, 3) positions of G in A [m].
        rotations: (N, 3, 3) rotations B -> A.

    Returns:
        ``(pulley, point, home)``: (N, n) lengths of each model [m] (the pulley model's from
        F, wrap included) and (n,) the pulley model's minus the point model's at the robot's
        home pose [m].
    """
    point = point_model(robot)
    pulley_len = robot.geometry(positions, rotations).length
    point_len = point.geometry(positions, rotations).length
    hp, hr = robot.home_position, robot.home_rotation
    home = robot.geometry(hp, hr).length - point.geometry(hp, hr).length
    return pulley_len, point_len, home


def solve_pose(robot: Robot, lengths: Array, position: Array, rotation: Array) -> dict[str, float]:
    """The pose of the robot with pulleys driven to given lengths, against the desired pose.

    Args:
        robot: the robot with pulleys.
        lengths: (n,) commanded lengths from F [m].
        position: (3,) desired position of G in A [m] (the solve's start).
        rotation: (3, 3) desired rotation B -> A.

    Returns:
        ``position_m`` and ``orientation_rad``: the distance and the angle from the desired
        pose; ``mismatch_m``: the largest |length at the pose found - commanded| [m];
        ``gradient``: ``|J^T r|_max / (|J|_max |r|_2)``, the normal equations' residual
        relative to their scale (0 when the lengths are met); ``round_trip_m`` and
        ``round_trip_rad``: forward kinematics of the pulley model's lengths at the desired
        pose, started from the pose found, against the desired pose.
    """
    p, r = robot.forward_kinematics(lengths, position, rotation)
    geo = robot.geometry(p, r)
    residual = geo.length - lengths
    jac = jacobian_from_geometry(geo)
    scale = float(np.max(np.abs(jac))) * float(np.linalg.norm(residual))
    gradient = float(np.max(np.abs(jac.T @ residual))) / scale if scale > 0 else 0.0
    own = robot.geometry(position, rotation).length
    p0, r0 = robot.forward_kinematics(own, p, r)  # from the pose found
    return {
        "position_m": float(np.linalg.norm(p - position)),
        "orientation_rad": orientation_error(matrix_to_quat(r), matrix_to_quat(rotation)),
        "mismatch_m": float(np.max(np.abs(residual))),
        "gradient": gradient,
        "round_trip_m": float(np.linalg.norm(p0 - position)),
        "round_trip_rad": orientation_error(matrix_to_quat(r0), matrix_to_quat(rotation)),
    }


def _csv(rows: list[dict[str, Any]]) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return buf.getvalue()


def _lengths(
    scenario: Scenario, options: RunOptions
) -> tuple[dict[str, Any], Array, Array, Array, Array]:
    """The length comparison along the trajectory; writes ``lengths.csv``. Returns the
    summary's entries, the desired positions (N, 3) [m] and rotations (N, 3, 3), the point
    model's lengths (N, n) [m] and the home offset (n,) [m]."""
    assert scenario.trajectory is not None
    positions, rotations = trajectory_poses(scenario.trajectory, scenario.time)
    pulley_len, point_len, home = length_differences(scenario.robot, positions, rotations)
    diff = pulley_len - point_len
    homed = diff - home
    times = scenario.time.times()
    n = scenario.robot.n_cables
    rows = [
        {"t_s": float(t), **{f"dL{i + 1}_m": float(d[i]) for i in range(n)}}
        for t, d in zip(times, diff, strict=True)
    ]
    write_atomic(options.folder / "lengths.csv", _csv(rows))
    entries = {
        "samples": int(len(times)),
        "max_m": np.max(np.abs(diff), axis=0).tolist(),
        "rms_m": np.sqrt(np.mean(diff**2, axis=0)).tolist(),
        "home_offset_m": home.tolist(),
        "homed_max_m": np.max(np.abs(homed), axis=0).tolist(),
        "homed_rms_m": np.sqrt(np.mean(homed**2, axis=0)).tolist(),
    }
    return entries, positions, rotations, point_len, home


def run(scenario: Scenario, options: RunOptions) -> dict[str, Any]:
    """The ``pulleys`` kind's entry point (:data:`bench.cases.CASES`): writes
    ``lengths.csv``, ``poses.csv`` and ``workspace.csv`` and returns the summary's entries."""
    study = scenario.pulley_study
    assert study is not None
    robot = scenario.robot
    assert robot.pulleys is not None
    begin = time.perf_counter()
    lengths, positions, rotations, point_len, home = _lengths(scenario, options)
    lengths_s = time.perf_counter() - begin

    tick = time.perf_counter()
    picked = np.unique(np.round(np.linspace(0, len(positions) - 1, study.poses)).astype(int))
    times = scenario.time.times()
    rows: list[dict[str, Any]] = []
    for k in picked:
        for variant in VARIANTS:
            commanded = point_len[k] + (home if variant == "homed" else 0.0)
            row = solve_pose(robot, commanded, positions[k], rotations[k])
            rows.append({"t_s": float(times[k]), "variant": variant, **row})
    write_atomic(options.folder / "poses.csv", _csv(rows))
    pose_error: dict[str, Any] = {}
    for variant in VARIANTS:
        mine = [r for r in rows if r["variant"] == variant]
        worst = {k: max(r[k] for r in mine) for k in mine[0] if k not in ("t_s", "variant")}
        worst["meets_targets"] = bool(
            worst["position_m"] <= TARGET_POSITION_M
            and worst["orientation_rad"] <= TARGET_ORIENTATION_RAD
        )
        pose_error[variant] = worst
    poses_s = time.perf_counter() - tick

    tick = time.perf_counter()
    ws = study.workspace
    grid = ws.grid()
    tables = {
        name: lp_workspace(ws.problem(model, scenario.gravity), grid, progress=False)
        for name, model in (("pulley", robot), ("point", point_model(robot)))
    }
    positions_g, _, _ = grid.chunk(0, len(grid))
    rotvecs = grid.rotation_vectors(0, len(grid))
    ws_rows = []
    for i in range(len(grid)):
        grid_row: dict[str, Any] = {
            "x_m": float(positions_g[i, 0]),
            "y_m": float(positions_g[i, 1]),
            "z_m": float(positions_g[i, 2]),
            "rx_rad": float(rotvecs[i, 0]),
            "ry_rad": float(rotvecs[i, 1]),
            "rz_rad": float(rotvecs[i, 2]),
        }
        for name, table in tables.items():
            for c in ws.criteria:
                grid_row[f"{name}_{c}"] = int(table.flags[c][i])
        ws_rows.append(grid_row)
    write_atomic(options.folder / "workspace.csv", _csv(ws_rows))
    criteria: dict[str, Any] = {}
    per = len(grid) // len(ws.orientations)  # poses of one orientation, consecutive
    for c in ws.criteria:
        pulley, point = tables["pulley"].flags[c], tables["point"].flags[c]
        differ = np.flatnonzero(pulley != point)
        criteria[c] = {
            "pulley_fraction": float(np.mean(pulley)),
            "point_fraction": float(np.mean(point)),
            "by_orientation": [
                {
                    "rotation_vector_rad": rv.tolist(),
                    "pulley_fraction": float(np.mean(pulley[k * per : (k + 1) * per])),
                    "point_fraction": float(np.mean(point[k * per : (k + 1) * per])),
                }
                for k, rv in enumerate(ws.orientations)
            ],
            "only_pulley": int(np.sum(pulley & ~point)),
            "only_point": int(np.sum(point & ~pulley)),
            "disagreeing": [
                {
                    "position_m": positions_g[i].tolist(),
                    "rotation_vector_rad": rotvecs[i].tolist(),
                    "pulley": bool(pulley[i]),
                }
                for i in differ[:LISTED]
            ],
            "solver_trouble": {
                name: int(table.solver_trouble.get(c, 0)) for name, table in tables.items()
            },
        }
    workspace_s = time.perf_counter() - tick
    radii = robot.pulleys.pulley_radius
    return {
        "robot": robot.name,
        "pulley_radius_m": [float(np.min(radii)), float(np.max(radii))],
        "point_model": "straight cables from each pulley's fixed location F",
        "lengths": lengths,
        "pose_error": {"poses": len(picked), **pose_error},
        "workspace": {
            "poses": len(grid),
            "rank_deficient": {
                name: int(np.sum(table.rank_deficient())) for name, table in tables.items()
            },
            "criteria": criteria,
        },
        "targets": {
            "position_m": TARGET_POSITION_M,
            "orientation_rad": TARGET_ORIENTATION_RAD,
        },
        "lengths_s": lengths_s,
        "poses_s": poses_s,
        "workspace_s": workspace_s,
        "wall_s": time.perf_counter() - begin,
        "passed": True,  # a measurement: no verdict of its own
    }
