"""A robot whose cables run over swivelling pulleys (cdrpm_ref/rigid/robot.py with
cdrpm_ref/rigid/pulley.py): its geometry, forward kinematics, statics and stiffness, and what
refuses it (docs/pulleys.md, "Pulleys on a robot")."""

from __future__ import annotations

import numpy as np
import pytest

from cdrpm_ref import CdrpmError, Model, Robot
from cdrpm_ref.kernels.compiled_model import kernel_inputs
from cdrpm_ref.rigid.force_distribution import feasibility_margin
from cdrpm_ref.rigid.pairings import screen
from cdrpm_ref.rigid.pulley import Pulleys, pulley_cables, pulley_jacobian
from cdrpm_ref.rigid.stiffness import geometric_stiffness
from cdrpm_ref.rotation import matrix_to_quat, quat_to_matrix, rotvec_to_quat
from cdrpm_ref.sag.quasi_static import QuasiStaticCatenary
from cdrpm_ref.workspaces.geometric import WorkspaceProblem, compute_margins
from cdrpm_ref.workspaces.lp import lp_workspace
from cdrpm_ref.workspaces.poses import PoseArrays
from cdrpm_ref.workspaces.reference import box_facet


def kntu_with_pulleys(radius: float = 0.02) -> Robot:
    """The KNTU CDRPM with a pulley of ``radius`` [m] at each frame anchor, the cable
    arriving vertically from outside the frame (downwards into the top anchors)."""
    base = Robot.kntu_cdrpm(cable_density=0.0)
    down = -np.sign(base.frame_anchors[:, 2:3]) * np.array([[0.0, 0.0, 1.0]])
    return base.replace(pulleys=Pulleys(base.frame_anchors, down, radius))


def pose(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A pose within 0.2 m and 0.2 rad of the centre."""
    return rng.uniform(-0.2, 0.2, 3), quat_to_matrix(rotvec_to_quat(rng.uniform(-0.2, 0.2, 3)))


def test_geometry_is_the_pulley_models() -> None:
    robot = kntu_with_pulleys()
    rng = np.random.default_rng(3)
    for _ in range(5):
        p, rot = pose(rng)
        cables = pulley_cables(robot.pulleys, robot.platform_anchors, p, rot)
        geo = robot.geometry(p, rot)
        assert np.array_equal(geo.length, cables.wrap.length)
        assert np.array_equal(geo.u, cables.wrap.u)
        assert np.allclose(geo.s, cables.wrap.anchor - cables.wrap.exit, rtol=0, atol=1e-15)
        assert np.array_equal(robot.jacobian(p, rot), pulley_jacobian(cables))
        assert np.array_equal(robot.structure_matrix(p, rot), -pulley_jacobian(cables).T)
    straight = Robot.kntu_cdrpm(cable_density=0.0)
    gain = robot.cable_lengths(np.zeros(3), np.eye(3)) - straight.cable_lengths(
        np.zeros(3), np.eye(3)
    )
    # the wrap adds R (theta - tan(theta / 2)) > 0 and the exit point moves off F
    assert np.all(gain > 0.0)
    assert np.all(gain < 0.02)


def test_forward_kinematics_inverts_the_lengths_over_pulleys() -> None:
    robot = kntu_with_pulleys()
    rng = np.random.default_rng(4)
    for _ in range(3):
        p, rot = pose(rng)
        got_p, got_rot = robot.forward_kinematics(robot.cable_lengths(p, rot))
        assert np.max(np.abs(got_p - p)) < 1e-10
        assert np.max(np.abs(got_rot - rot)) < 1e-10


def _wrench(robot: Robot, x: np.ndarray, rot0: np.ndarray, tau: np.ndarray) -> np.ndarray:
    rot = quat_to_matrix(rotvec_to_quat(x[3:])) @ rot0
    return robot.structure_matrix(x[:3], rot) @ tau


def test_geometric_stiffness_matches_central_differences_over_pulleys() -> None:
    # K = -d(W tau)/d[g; theta], the exit points and swivels following the platform; the
    # point model's (I - u u^T) / L in place of the pulley's gradient is off by a relative
    # O(R / L) = 1e-2 here
    rng = np.random.default_rng(5)
    for radius in (0.02, 0.3):
        robot = kntu_with_pulleys(radius)
        p, rot = pose(rng)
        tau = rng.uniform(50.0, 500.0, robot.n_cables)
        k = geometric_stiffness(robot, p, rot, tau)
        h = 1e-6
        numeric = np.empty((6, 6))
        x0 = np.concatenate([p, np.zeros(3)])
        for j in range(6):
            dx = np.zeros(6)
            dx[j] = h
            plus, minus = _wrench(robot, x0 + dx, rot, tau), _wrench(robot, x0 - dx, rot, tau)
            numeric[:, j] = -(plus - minus) / (2 * h)
        assert np.max(np.abs(k - numeric)) < 1e-6 * np.max(np.abs(k))


def test_statics_and_workspace_take_the_pulleys() -> None:
    # the force distribution balances gravity through the pulleys' structure matrix, and the
    # workspace's plain capacity margin and its LP agree pose by pose over pulleys
    robot = kntu_with_pulleys(0.3)
    straight = Robot.kntu_cdrpm(cable_density=0.0)
    rng = np.random.default_rng(7)
    positions = rng.uniform(-0.6, 0.6, (12, 3)) * np.array([1.0, 2.0, 1.0])
    rot = np.eye(3)
    wanted = np.array([0.0, 0.0, robot.mass * 9.81, 0.0, 0.0, 0.0])
    margins = [feasibility_margin(robot.structure_matrix(p, rot), wanted, 0.0, 5000.0)
               for p in positions]  # fmt: skip
    plain = [feasibility_margin(straight.structure_matrix(p, rot), wanted, 0.0, 5000.0)
             for p in positions]  # fmt: skip
    assert all(m > 0 for m in margins)
    assert margins != plain
    problem = WorkspaceProblem(robot, criteria=("static",))
    assert problem.digest() != WorkspaceProblem(straight, criteria=("static",)).digest()
    lp = lp_workspace(problem, PoseArrays(positions, rot), progress=False)
    capacity = np.array([box_facet(problem, "static", p, rot).margin for p in positions])
    assert np.array_equal(lp.flags["static"], capacity > 0.0)
    with pytest.raises(CdrpmError, match=r"^robot\.pulleys: the compiled capacity-margin"):
        compute_margins(problem, PoseArrays(positions, rot), progress=False)


def test_model_refuses_cable_mass_over_pulleys() -> None:
    with pytest.raises(CdrpmError, match=r"^cable_density: 0\.007 kg/m on cables over pulleys"):
        Model(kntu_with_pulleys().replace(cable_density=0.007))


def test_model_pulls_along_the_free_segments() -> None:
    robot = kntu_with_pulleys(0.3)
    model = Model(robot)
    rng = np.random.default_rng(6)
    p, rot = pose(rng)
    y = np.concatenate([p, matrix_to_quat(rot), np.zeros(6)])
    tau = rng.uniform(50.0, 500.0, robot.n_cables)
    wrench = robot.structure_matrix(p, rot) @ tau
    wrench[:3] += robot.mass * model.gravity
    mm = model.mass_matrix(y)
    assert np.allclose(mm @ model.accelerations(y, tau), wrench, rtol=1e-12, atol=1e-9)


def test_compiled_kernels_and_catenaries_refuse_pulleys() -> None:
    robot = kntu_with_pulleys()
    with pytest.raises(CdrpmError, match=r"^robot\.pulleys: the compiled model takes straight"):
        kernel_inputs(Model(robot))
    with pytest.raises(CdrpmError, match=r"^robot\.pulleys: the quasi-static catenary takes"):
        QuasiStaticCatenary(robot, stiffness=1e5)
    with pytest.raises(CdrpmError, match=r"^robot\.pulleys: the pairing screen takes"):
        screen(robot, np.array([0.0, 0.0, -9.81]), 1e-3, 1e-3)


def test_robot_refuses_pulleys_that_do_not_fit() -> None:
    base = Robot.kntu_cdrpm(cable_density=0.0)
    with pytest.raises(CdrpmError, match=r"^pulleys: 2 pulleys for 8 cables"):
        base.replace(pulleys=Pulleys(base.frame_anchors[:2], [[0, 0, 1.0]] * 2, 0.02))
    # cable 0's swivel axis through its platform anchor at home
    toward = base.platform_anchors - base.frame_anchors
    with pytest.raises(CdrpmError, match=r"^pulleys: at the home pose, cable 0 .*swivel axis"):
        base.replace(pulleys=Pulleys(base.frame_anchors, toward, 0.02))
