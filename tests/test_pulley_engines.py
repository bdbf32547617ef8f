"""The three engines on a robot whose cables run over swivelling pulleys (docs/pulleys.md,
"Pulleys on a robot"): MuJoCo wraps its tendons itself, Pinocchio and the reference take the
reference's wrap, and an open loop agrees."""

from __future__ import annotations

import json
import re
from pathlib import Path

import mujoco
import numpy as np
import pytest
from console import script

import bench.robots.mjcf as mjcf
from bench.engines import ENGINES
from bench.scenario import SCENARIO_ROOT, load_scenario
from cdrpm_ref import Robot
from cdrpm_ref.rigid.pulley import Pulleys
from cdrpm_ref.rotation import quat_to_matrix

GRAVITY = np.array([0.0, 0.0, -9.81])
#: 100 N in every cable and a disturbance wrench at G in A [N; N m], from rest at the centre.
TENSIONS = np.full(8, 100.0)
WRENCH = np.array([3.0, -4.0, 2.0, 0.4, -0.3, 0.5])
START = np.concatenate([np.zeros(3), [1.0, 0.0, 0.0, 0.0], np.zeros(6)])
TIMES = np.arange(1, 201) * 1e-3  # s
SCENARIO = SCENARIO_ROOT / "open_loop" / "pulleys.toml"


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


def _shortened(tmp_path: Path, duration: float) -> Path:
    """The shipped pulley scenario cut to ``duration`` [s]."""
    text = re.sub(r"(?m)^duration = .*$", f"duration = {duration}", SCENARIO.read_text())
    path = tmp_path / "scenarios" / "open_loop" / "pulleys.toml"
    path.parent.mkdir(parents=True)
    path.write_text(text)
    return path


@pytest.mark.slow
def test_the_shipped_pulley_scenario_passes_on_the_three_engines(tmp_path: Path) -> None:
    # the shipped open loop over pulleys, cut to 0.2 s, through the console script: the three
    # engines agree to the rigid open loop's bounds (1e-8 m, 1e-8 rad) and the stored L columns
    # are the robot's lengths counted from F at each engine's states
    path = _shortened(tmp_path, 0.2)
    proc = script("run", str(path), "--out", str(tmp_path / "out"))
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("PASS open_loop.pulleys"), proc.stdout
    folder = tmp_path / "out" / "results" / "open_loop.pulleys"
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["passed"]
    assert set(summary["engines"]) == {"reference", "mujoco", "pinocchio"}
    assert summary["robot"]["pulleys"]["radii_m"] == [0.02] * 8
    robot = load_scenario(path).robot
    straight = Robot.kntu_cdrpm("plain", cable_density=0.0)
    runs = {}
    for name in ("reference", "mujoco", "pinocchio"):
        table = np.loadtxt(folder / f"{name}.csv", delimiter=",", skiprows=1)
        runs[name] = table
        for row in table[::50]:
            rot = quat_to_matrix(row[4:8])
            assert np.array_equal(row[14:22], robot.cable_lengths(row[1:4], rot))
            assert np.min(row[14:22] - straight.cable_lengths(row[1:4], rot)) > 1e-3
    # the pulleys change the motion far beyond the engines' differences
    plain = ENGINES["reference"](straight, GRAVITY)
    plain.reset(0.0, START)
    moved = plain.advance(runs["reference"][1:, 0], TENSIONS, WRENCH)
    assert np.max(np.abs(moved[:, :3] - runs["reference"][1:, 1:4])) > 1e-5


def test_mjcf_command_writes_the_pulley_model(tmp_path: Path) -> None:
    proc = script("mjcf", str(SCENARIO), "--out", str(tmp_path / "model"))
    assert proc.returncode == 0, proc.stderr
    model = mujoco.MjModel.from_xml_path(str(tmp_path / "model" / "scene.xml"))
    assert (model.nq, model.ntendon) == (7 + 8, 8)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    robot = load_scenario(SCENARIO).robot
    want = robot.cable_lengths(robot.home_position, robot.home_rotation)
    assert np.max(np.abs(data.ten_length - mjcf.entry_lengths(robot) - want)) < 1e-9


def test_pinocchio_measures_over_the_reference_wrap() -> None:
    # Pinocchio's lengths, rates and Jacobian from its own frames and the reference's wrap,
    # against the robot's, at random moving states (G within 0.2 m of the centre, any orientation)
    robot = plain_with_pulleys()
    engine = ENGINES["pinocchio"](robot, GRAVITY)
    rng = np.random.default_rng(11)
    for _ in range(5):
        q = rng.normal(size=4)
        y = np.concatenate([rng.uniform(-0.2, 0.2, 3), q / np.linalg.norm(q), rng.normal(size=6)])
        engine.reset(0.0, y)
        rot = quat_to_matrix(y[3:7])
        lengths, rates = engine.measure()
        jac = robot.jacobian(y[:3], rot)
        np.testing.assert_allclose(lengths, robot.cable_lengths(y[:3], rot), rtol=0, atol=1e-12)
        np.testing.assert_allclose(rates, jac @ y[7:13], rtol=0, atol=1e-12)
        np.testing.assert_allclose(engine.jacobian(), jac, rtol=0, atol=1e-12)
        np.testing.assert_allclose(engine.cable_lengths(), lengths, rtol=0, atol=0)
