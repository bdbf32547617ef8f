"""The cable table through the model's kinematics gives the columns the former copy of eqs.
(2) and (6) gave, on the six-DOF PD scenario's desired trajectory."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bench.desired import desired_many
from bench.results import cable_table
from bench.scenario import load_scenario
from cdrpm_ref import Robot
from cdrpm_ref.rotation import Array, quats_to_matrices

SCENARIO = Path(__file__).resolve().parents[1] / "bench/scenarios/pd/six_dof.toml"


def _former(robot: Robot, states: Array) -> tuple[Array, Array]:
    rot = quats_to_matrices(states[:, 3:7])
    arm = np.einsum("nij,kj->nki", rot, robot.platform_anchors)
    s = states[:, None, :3] + arm - robot.frame_anchors
    lengths = np.linalg.norm(s, axis=2)
    u = s / lengths[..., None]
    twist_v, twist_w = states[:, None, 7:10], states[:, None, 10:13]
    rates = np.sum(u * twist_v, axis=2) + np.sum(np.cross(arm, u) * twist_w, axis=2)
    return lengths, rates


def test_cable_table_equals_the_former_copy() -> None:
    scenario = load_scenario(SCENARIO)
    assert scenario.trajectory is not None
    states, _ = desired_many(scenario.trajectory, scenario.time.times())
    want_l, want_r = _former(scenario.robot, states)
    got_l, got_r = cable_table(scenario.robot, states)
    np.testing.assert_allclose(got_l, want_l, rtol=0, atol=1e-15)
    np.testing.assert_allclose(got_r, want_r, rtol=0, atol=1e-15)
