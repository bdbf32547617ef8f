"""The reference model with its compiled explicit form (:class:`cdrpm_ref.kernels.compiled_model.
CompiledModel`): the same right-hand side as :class:`cdrpm_ref.Model` to round-off, for both
cable models, with and without the cables' weight, and the same DOP853 trajectory; the implicit
form is ``Model``'s own."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from conftest import random_robot, random_state

from cdrpm_ref import Model, Robot, simulate
from cdrpm_ref.kernels.compiled_model import CompiledModel

GRAVITY = np.array([0.0, 0.0, -9.81])  # m/s^2 in A


@pytest.mark.parametrize("cable_model", ["stretching", "inextensible"])
@pytest.mark.parametrize("weight", [False, True])
def test_the_compiled_right_hand_side_is_the_model_s(cable_model: str, weight: bool) -> None:
    rng = np.random.default_rng(11)
    for _ in range(20):
        robot = replace(random_robot(rng, cable_density=0.05), cable_weight=weight)
        readable = Model(robot, GRAVITY, cable_model)  # type: ignore[arg-type]
        compiled = CompiledModel(robot, GRAVITY, cable_model)  # type: ignore[arg-type]
        y = random_state(rng)
        tau = rng.uniform(10.0, 500.0, robot.n_cables)  # N
        wrench = rng.normal(size=6)  # N, N m
        for w in (wrench, None):
            want = readable.derivative(y, tau, w)
            got = compiled.derivative(y, tau, w)
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * np.max(np.abs(want)))
        yp = rng.normal(size=13)
        assert np.array_equal(compiled.residual(y, yp, tau), readable.residual(y, yp, tau))


def test_dop853_runs_give_the_same_trajectory() -> None:
    robot = Robot.kntu_cdrpm()
    y0 = np.r_[0.0, 0.0, 0.01, 1.0, 0.0, 0.0, 0.0, np.zeros(6)]  # 1 cm up, at rest
    t = np.linspace(0.0, 0.5, 51)
    tau = np.full(robot.n_cables, 100.0)  # N
    a = simulate(Model(robot, GRAVITY), y0, t, tau, rtol=1e-10, atol=1e-12)
    b = simulate(CompiledModel(robot, GRAVITY), y0, t, tau, rtol=1e-10, atol=1e-12)
    # the step sizes follow derivatives that differ at round-off, so the runs differ at the
    # integrator's own error scale, rtol |y| (the platform falls 0.37 m: ~4e-11 m)
    scale = 1e-10 * np.max(np.abs(a.y[:, :3]))
    assert np.max(np.abs(a.y[:, :3] - b.y[:, :3])) < 3.0 * scale  # m
    assert np.max(np.abs(a.y[:, 3:7] - b.y[:, 3:7])) < 1e-10
    assert np.ptp(a.y[:, 2]) > 0.1  # it moves: the check is not of a state at rest
