"""The three engines on a robot whose cables run over swivelling pulleys (docs/pulleys.md,
"Pulleys on a robot"): MuJoCo wraps its tendons itself, Pinocchio and the reference take the
reference's wrap, and an open loop agrees."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import bench.robots.mjcf as mjcf
from bench.engines import ENGINES
from cdrpm_ref import Robot
from cdrpm_ref.rigid.pulley import Pulleys
from cdrpm_ref.rotation import quat_to_matrix

GRAVITY = np.array([0.0, 0.0, -9.81])
#: 100 N in every cable and a disturbance wrench at G in A [N; N m], from rest at the centre.
TENSIONS = np.full(8, 100.0)
WRENCH = np.array([3.0, -4.0, 2.0, 0.4, -0.3, 0.5])
START = np.concatenate([np.zeros(3), [1.0, 0.0, 0.0, 0.0], np.zeros(6)])
TIMES = np.arange(1, 201) * 1e-3  # s


def plain_with_pulleys(radius: float = 0.02) -> Robot:
    """The KNTU CDRPM, plain pairing (stable), massless cables, a pulley of ``radius`` [m] at
    each frame anchor with the cable arriving vertically from outside the frame."""
    base = Robot.kntu_cdrpm("plain", cable_density=0.0)
    down = -np.sign(base.frame_anchors[:, 2:3]) * np.array([[0.0, 0.0, 1.0]])
    return base.replace(pulleys=Pulleys(base.frame_anchors, down, radius))


def test_mjcf_holds_a_swivel_body_per_pulley() -> None:
    robot = plain_with_pulleys()
    model = mujoco.MjModel.from_xml_string(mjcf.robot_mjcf(robot, "pulleys"))
    assert (model.nq, model.nv) == (7 + 8, 6 + 8)
    for name in mjcf.pulley_names(robot):
        assert model.joint(name).type[0] == mujoco.mjtJoint.mjJNT_HINGE
        assert model.geom(name).type[0] == mujoco.mjtGeom.mjGEOM_CYLINDER
    alone = mujoco.MjModel.from_xml_string(mjcf.robot_mjcf(robot, "pulleys", pulleys=False))
    assert (alone.nq, alone.nv) == (7, 6)
    straight = Robot.kntu_cdrpm("plain", cable_density=0.0)
    assert mjcf.robot_mjcf(robot, "x", pulleys=False) == mjcf.robot_mjcf(straight, "x")


def test_mujoco_wraps_the_models_length_at_every_sample() -> None:
    # MuJoCo's tendons (ten_length minus the entry segments) against the model's lengths
    # counted from F at MuJoCo's own platform state, and ten_velocity against J [v; omega]
    robot = plain_with_pulleys()
    engine = ENGINES["mujoco"](robot, GRAVITY)
    engine.reset(0.0, START)
    worst_length = worst_rate = 0.0
    for t in TIMES[::4]:
        y = engine.advance(np.array([t]), TENSIONS, WRENCH)[0]
        rot = quat_to_matrix(y[3:7])
        lengths, rates = engine.measure()
        worst_length = max(worst_length, np.max(np.abs(lengths - robot.cable_lengths(y[:3], rot))))
        want = robot.jacobian(y[:3], rot) @ y[7:13]
        worst_rate = max(worst_rate, np.max(np.abs(rates - want)))
    assert worst_length < 1e-9
    assert worst_rate < 1e-9
    # the wraps are not the straight cables': the bound tells them apart
    straight = Robot.kntu_cdrpm("plain", cable_density=0.0)
    assert np.min(np.abs(lengths - straight.cable_lengths(y[:3], rot))) > 1e-4


@pytest.fixture(scope="module")
def runs() -> dict[str, np.ndarray]:
    robot = plain_with_pulleys()
    out = {}
    for name in ("reference", "mujoco", "pinocchio"):
        engine = ENGINES[name](robot, GRAVITY)
        engine.reset(0.0, START)
        out[name] = engine.advance(TIMES, TENSIONS, WRENCH)
        out[f"{name}_lengths"] = engine.cable_lengths()
    straight = ENGINES["reference"](Robot.kntu_cdrpm("plain", cable_density=0.0), GRAVITY)
    straight.reset(0.0, START)
    out["straight"] = straight.advance(TIMES, TENSIONS, WRENCH)
    return out


@pytest.mark.slow
def test_three_engines_agree_over_pulleys(runs: dict[str, np.ndarray]) -> None:
    # the rigid open loop's bounds (bench/scenarios/open_loop/six_dof.toml: 1e-8 m)
    ref = runs["reference"]
    for name in ("mujoco", "pinocchio"):
        assert np.max(np.abs(runs[name][:, :3] - ref[:, :3])) < 1e-8, name
        assert np.max(np.abs(runs[f"{name}_lengths"] - runs["reference_lengths"])) < 1e-9
    # and the pulleys change the motion far beyond that bound
    assert np.max(np.abs(runs["straight"][:, :3] - ref[:, :3])) > 1e-5
