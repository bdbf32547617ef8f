"""The stored run tables (:mod:`bench.store.results`): the cable columns of every sample are the
anchor distances at that pose and their rates of change, the numbers read back to the bit, and
the CSV text is what :mod:`csv` writes."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from bench.scenario import load_scenario
from bench.scenario.desired import desired_many
from bench.store.results import EngineRun, cable_table, csv_bytes, read_run, write_run
from cdrpm_ref import Robot

SIX_DOF = Path(__file__).resolve().parents[1] / "bench/scenarios/pd/six_dof.toml"


def _states(count: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    states = np.zeros((count, 13))
    states[:, :3] = rng.normal(scale=0.05, size=(count, 3))  # m
    q = rng.normal(size=(count, 4))
    states[:, 3:7] = q / np.linalg.norm(q, axis=1, keepdims=True)
    states[:, 7:] = rng.normal(size=(count, 6))  # m/s, rad/s
    return states


def _lengths(robot: Robot, position: np.ndarray, rotation: Rotation) -> np.ndarray:
    """|g + R e_i - a_i| [m], the rotation applied by scipy."""
    return np.linalg.norm(
        position + rotation.apply(np.array(robot.platform_anchors)) - robot.frame_anchors, axis=1
    )


@pytest.mark.parametrize("source", ["random", "six_dof"])
def test_cable_columns_are_the_robot_kinematics_at_each_sample(source: str) -> None:
    """Lengths are the anchor distances (rotations by scipy), rates their central difference
    along the motion: g + h v, exp(h omega) R (omega in A), h = 1e-6 s."""
    if source == "random":
        robot, states = Robot.kntu_cdrpm(), _states(40, 3)
    else:
        scenario = load_scenario(SIX_DOF)
        assert scenario.trajectory is not None
        robot = scenario.robot
        states = desired_many(scenario.trajectory, scenario.time.times()[::50])[0]
    lengths, rates = cable_table(robot, states)
    h = 1e-6
    for k, y in enumerate(states):
        rot = Rotation.from_quat(y[3:7], scalar_first=True)
        np.testing.assert_allclose(lengths[k], _lengths(robot, y[:3], rot), rtol=0, atol=1e-15)
        ahead = _lengths(robot, y[:3] + h * y[7:10], Rotation.from_rotvec(h * y[10:13]) * rot)
        behind = _lengths(robot, y[:3] - h * y[7:10], Rotation.from_rotvec(-h * y[10:13]) * rot)
        np.testing.assert_allclose(rates[k], (ahead - behind) / (2 * h), rtol=0, atol=1e-8)


def test_csv_text_is_the_csv_module_s_and_reads_back_to_the_bit(tmp_path: Path) -> None:
    rng = np.random.default_rng(5)
    table = rng.normal(size=(30, 5)) * 10.0 ** rng.integers(-300, 300, size=(30, 5))
    table[0, :3] = [0.0, -0.0, 1.0 / 3.0]
    text = io.StringIO(newline="")
    writer = csv.writer(text)
    writer.writerow(list("abcde"))
    writer.writerows([[repr(float(v)) for v in row] for row in table])
    assert csv_bytes(list("abcde"), table) == text.getvalue().encode()
    robot = Robot.kntu_cdrpm()
    run = EngineRun(
        engine="demo", t=np.linspace(0.0, 1.0, 40), states=_states(40, 9),
        tensions=rng.uniform(10.0, 500.0, size=(40, robot.n_cables)), clips=2,
        wall_time_s=0.5, settings={"timestep": 1e-3},
    )  # fmt: skip
    write_run(tmp_path, robot, run)
    back = read_run(tmp_path, "demo")
    assert np.array_equal(back.t, run.t)
    assert np.array_equal(back.states, run.states)
    assert np.array_equal(back.tensions, run.tensions)
    assert back.clips == 2
