"""The stored run tables (:mod:`bench.store.results`): the cable columns of every sample equal the
robot's own kinematics at that pose, the numbers read back to the bit, and the CSV text is what
:mod:`csv` writes."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from bench.store.results import EngineRun, cable_table, csv_bytes, read_run, write_run
from cdrpm_ref import Robot
from cdrpm_ref.rotation import quat_to_matrix


def _states(count: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    states = np.zeros((count, 13))
    states[:, :3] = rng.normal(scale=0.05, size=(count, 3))  # m
    q = rng.normal(size=(count, 4))
    states[:, 3:7] = q / np.linalg.norm(q, axis=1, keepdims=True)
    states[:, 7:] = rng.normal(size=(count, 6))  # m/s, rad/s
    return states


def test_cable_columns_are_the_robot_kinematics_at_each_sample() -> None:
    robot = Robot.kntu_cdrpm()
    states = _states(40, 3)
    lengths, rates = cable_table(robot, states)
    for k, y in enumerate(states):
        rot = quat_to_matrix(y[3:7])
        np.testing.assert_allclose(lengths[k], robot.cable_lengths(y[:3], rot), rtol=0, atol=1e-15)
        np.testing.assert_allclose(
            rates[k], robot.jacobian(y[:3], rot) @ y[7:13], rtol=0, atol=1e-14
        )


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
