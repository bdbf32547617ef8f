"""Inverse kinematics, Jacobian, forward kinematics and the preset's pairings."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from conftest import random_pose, random_robot

from cdrpm_ref import Model, Robot
from cdrpm_ref.rigid.stiffness import modes
from cdrpm_ref.rotation import quat_to_matrix, rotvec_to_quat

CENTRE = (np.zeros(3), np.eye(3))


def test_jacobian_matches_central_differences(rng: np.random.Generator) -> None:
    # 20 geometries x 5 poses; central differences with h = 1e-6 m / rad have truncation
    # error ~h^2 |L'''| ~ 1e-12 m and roundoff ~1e-16 L / h ~ 1e-10 m: 1e-7 relative is wide
    # of both yet catches any wrong term (a sign or lever-arm error is O(1) relative).
    h = 1e-6
    worst = 0.0
    for _ in range(20):
        robot = random_robot(rng)
        for _ in range(5):
            p, rot = random_pose(rng)
            jac = robot.jacobian(p, rot)
            fd = np.empty_like(jac)
            for k in range(6):
                d = np.zeros(6)
                d[k] = h
                plus, minus = [
                    robot.cable_lengths(
                        p + s * d[:3], quat_to_matrix(rotvec_to_quat(s * d[3:])) @ rot
                    )
                    for s in (1.0, -1.0)
                ]
                fd[:, k] = (plus - minus) / (2 * h)
            worst = max(worst, float(np.max(np.abs(fd - jac)) / np.max(np.abs(jac))))
    assert worst < 1e-7, f"max relative Jacobian error {worst:.2e}"


def test_forward_kinematics_recovers_pose(rng: np.random.Generator) -> None:
    # From a guess 2 cm and ~3 degrees off, LM converges to the pose: residual at roundoff,
    # so 1e-10 m / rad leaves a factor ~1e4 above the attainable 1e-14.
    for _ in range(10):
        robot = random_robot(rng)
        p, rot = random_pose(rng, reach=0.2)
        lengths = robot.cable_lengths(p, rot)
        guess_rot = quat_to_matrix(rotvec_to_quat(rng.normal(0, 0.03, 3))) @ rot
        p_fk, rot_fk = robot.forward_kinematics(lengths, p + rng.normal(0, 0.02, 3), guess_rot)
        assert np.max(np.abs(p_fk - p)) < 1e-10
        assert np.max(np.abs(rot_fk - rot)) < 1e-10


def _sign_pairing_robot(signs: tuple[float, float, float]) -> Robot:
    return Robot.kntu_cdrpm(signs, cable_density=0.0)


def test_preset_pairings_as_stated() -> None:
    """The crossed preset: rank 6, zero wrench under equal tensions, gravity moves z alone;
    the plain pairing: rank 5 (no moment about y) but a stable equilibrium."""
    tau = np.full(8, 100.0)
    crossed, plain = Robot.kntu_cdrpm("crossed"), Robot.kntu_cdrpm("plain")
    assert np.linalg.matrix_rank(crossed.jacobian(*CENTRE), tol=1e-9) == 6
    jp = plain.jacobian(*CENTRE)
    assert np.linalg.matrix_rank(jp, tol=1e-9) == 5
    assert np.max(np.abs(jp[:, 4])) < 1e-15  # no cable makes a moment about y
    for robot in (crossed, plain):
        # equal tensions at the centre: exact cancellation by symmetry, roundoff ~1e-14 N
        assert np.max(np.abs(robot.structure_matrix(*CENTRE) @ tau)) < 1e-12
        for z in (-0.3, -0.1, 0.2):
            w = robot.structure_matrix(np.array([0, 0, z]), np.eye(3)) @ tau
            assert np.max(np.abs(np.delete(w, 2))) < 1e-12, "equal tensions move z alone"


def test_all_eight_sign_pairings() -> None:
    """Of the 8 vertex pairings frame (sx, sy, sz) -> platform (fx sx, fy sy, fz sz), four
    crossed ones pass rank 6 + static balance + z-only motion; all four are unstable under
    constant equal tensions, the vertically crossed one least so (tied with its mirror
    image): about -73 s^-2 at the centre against about -2900 s^-2 for two others."""
    tau = np.full(8, 100.0)
    passing: dict[tuple[float, ...], float] = {}
    for signs in itertools.product((1.0, -1.0), repeat=3):
        robot = _sign_pairing_robot(signs)
        if np.linalg.matrix_rank(robot.jacobian(*CENTRE), tol=1e-9) < 6:
            continue
        if np.max(np.abs(robot.structure_matrix(*CENTRE) @ tau)) > 1e-12:
            continue
        w = robot.structure_matrix(np.array([0, 0, -0.1]), np.eye(3)) @ tau
        if np.max(np.abs(np.delete(w, 2))) > 1e-12:
            continue
        ev = modes(Model(robot), np.zeros(3), np.array([1.0, 0, 0, 0]), tau).eigenvalues
        passing[signs] = float(np.min(ev.real))
    assert len(passing) == 4
    assert all(v < 0 for v in passing.values())
    best = max(passing.values())
    # crossing in z ties with crossing in x: the frame's x and z half sizes are both 1 m, so
    # the two are the same robot turned 90 degrees about y
    assert passing[(1.0, 1.0, -1.0)] == pytest.approx(best, rel=1e-12)
    assert passing[(-1.0, 1.0, 1.0)] == pytest.approx(best, rel=1e-12)
    assert best == pytest.approx(-72.6, abs=0.5)
    assert sum(v < -2800 for v in passing.values()) == 2


@pytest.mark.parametrize(
    ("change", "field"),
    [
        (dict(frame_anchors=np.zeros((7, 3)) + np.arange(7)[:, None]), "platform_anchors"),
        (dict(mass=0.0), "mass"),
        (dict(mass=-1.0), "mass"),
        (dict(mass=float("nan")), "mass"),
        (dict(inertia=[[1, 0.5, 0], [0, 1, 0], [0, 0, 1]]), "inertia"),
        (dict(inertia=[1.0, -1.0, 1.0]), "inertia"),
        (dict(inertia=[1.0, 1.0]), "inertia"),
        (dict(inertia=[1.0, 1.0, 3.0]), "triangle inequality"),
        (dict(cable_density=-0.1), "cable_density"),
        (dict(tension_min=-1.0), "tension_min"),
        (dict(tension_max=0.0), "tension_max"),
        (dict(frame_anchors=np.zeros((6, 3))), "frame_anchors"),
    ],
)
def test_bad_robot_names_the_field(change: dict[str, object], field: str) -> None:
    with pytest.raises(ValueError, match=field):
        Robot.kntu_cdrpm().replace(**change)


def test_non_finite_and_coincident_anchors_rejected() -> None:
    robot = Robot.kntu_cdrpm()
    fa = np.array(robot.frame_anchors)
    fa[3, 1] = np.inf
    with pytest.raises(ValueError, match="frame_anchors: contains a non-finite"):
        robot.replace(frame_anchors=fa)
    fa = np.array(robot.frame_anchors)
    pa = np.array(robot.platform_anchors)
    fa[1], pa[1] = fa[0], pa[0]
    with pytest.raises(ValueError, match="cables 0 and 1 coincide"):
        robot.replace(frame_anchors=fa, platform_anchors=pa)
    pa = np.array(robot.platform_anchors)
    pa[2] = robot.frame_anchors[2]
    with pytest.raises(ValueError, match="zero length"):
        robot.replace(platform_anchors=pa)


def test_clip_counts() -> None:
    robot = Robot.kntu_cdrpm(tension_min=10.0, tension_max=200.0)
    clipped, count = robot.clip_tensions(np.array([5, 10, 50, 250, 200, -3, 100, 199.0]))
    assert count == 3
    assert np.array_equal(clipped, [10, 10, 50, 200, 200, 10, 100, 199.0])
