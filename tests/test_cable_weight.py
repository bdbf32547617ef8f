"""The cables' weight on the straight bar: potential energy, balances, every integrator."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_robot, random_state

import cdrpm_ref.kernels.closed_loop as bn
from bench.engines import make_engine
from cdrpm_ref import CdrpmError, Model, Robot
from cdrpm_ref.kernels.batch import BatchClosedLoop
from cdrpm_ref.kernels.compiled_model import kernel_inputs
from cdrpm_ref.rigid.dynamics import make_state
from cdrpm_ref.rigid.integrate import rk4_step
from cdrpm_ref.rotation import quat_multiply, rotvec_to_quat

GRAVITY = np.array([0.3, -0.2, -9.81])  # tilted: every component of the weight enters


def _weight_forces(model: Model, y: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """(n, 3) the weight's part of F_Bi [N]: forces with weight minus forces without."""
    bare = Model(model.robot.replace(cable_weight=False), model.gravity, model.cable_model)
    acc = np.zeros(6)
    return model.cable_forces(y, acc, tau).on_platform - bare.cable_forces(y, acc, tau).on_platform


def test_default_is_the_paper_model() -> None:
    robot = Robot.kntu_cdrpm()
    assert robot.cable_weight is False
    with pytest.raises(CdrpmError, match="cable_weight"):
        Robot.kntu_cdrpm(cable_weight=1)


def test_weight_is_minus_the_gradient_of_the_potential(rng: np.random.Generator) -> None:
    """W_i = -dV_i/dB_i with V_i = -(rho/2) L_i g . s_i, the cable's potential energy plus that
    of the mass paid out at A_i's height; summed on the platform, the generalised force is
    minus the gradient of Model.cable_potential over the pose."""
    for _ in range(5):
        robot = random_robot(rng, cable_density=float(rng.uniform(0.05, 0.5))).replace(
            cable_weight=True
        )
        model = Model(robot, GRAVITY, str(rng.choice(["stretching", "inextensible"])))  # type: ignore[arg-type]
        y = random_state(rng)
        tau = rng.uniform(10.0, 100.0, robot.n_cables)
        weight = _weight_forces(model, y, tau)
        cs = model.cable_state(y)
        h = 1e-6
        for i in range(robot.n_cables):

            def potential(
                b: np.ndarray,
                a: np.ndarray = robot.frame_anchors[i],
                rho: float = robot.cable_density,
            ) -> float:
                s = b - a
                return float(-0.5 * rho * np.linalg.norm(s) * (s @ GRAVITY))

            b0 = robot.frame_anchors[i] + cs.s[i]
            grad = np.array(
                [(potential(b0 + h * e) - potential(b0 - h * e)) / (2 * h) for e in np.eye(3)]
            )
            # central differences at h = 1e-6 m: truncation ~h^2 |V'''| ~1e-12 N, roundoff
            # ~eps |V| / h ~1e-10 N on forces of ~1 N
            assert np.allclose(weight[i], -grad, rtol=0, atol=1e-8)
        # the platform's generalised force against the potential over [x; small rotation]
        gen = np.concatenate([weight.sum(axis=0), np.cross(cs.E, weight).sum(axis=0)])
        fd = np.empty(6)
        for k in range(6):
            plus, minus = y.copy(), y.copy()
            if k < 3:
                plus[k] += h
                minus[k] -= h
            else:
                step = np.zeros(3)
                step[k - 3] = h
                plus[3:7] = quat_multiply(rotvec_to_quat(step), y[3:7])
                minus[3:7] = quat_multiply(rotvec_to_quat(-step), y[3:7])
            fd[k] = (model.cable_potential(plus) - model.cable_potential(minus)) / (2 * h)
        assert np.allclose(gen, -fd, rtol=0, atol=1e-8)
        # the axial part is the whole axial weight, the transverse part half of it
        m = robot.cable_density * cs.length
        axial = np.einsum("ij,ij->i", weight, cs.u)
        assert np.allclose(axial, m * (cs.u @ GRAVITY), rtol=1e-12, atol=0)


@pytest.mark.parametrize("cable_model", ["stretching", "inextensible"])
def test_explicit_solves_implicit_with_weight(rng: np.random.Generator, cable_model: str) -> None:
    # the mass matrix and right-hand side against the residual (13), the weight included:
    # roundoff, ~1e-13 of the force scale (hundreds of N)
    for _ in range(10):
        robot = random_robot(rng, cable_density=float(rng.uniform(0.05, 0.5))).replace(
            cable_weight=True
        )
        model = Model(robot, GRAVITY, cable_model)  # type: ignore[arg-type]
        y = random_state(rng)
        tau = rng.uniform(0.0, 300.0, robot.n_cables)
        acc = model.accelerations(y, tau)
        assert np.max(np.abs(model.platform_residual(y, acc, tau))) < 1e-11 * 300.0
        # and the weight changes them: the test is not vacuous (rho L g ~ 0.1 N and more)
        bare = Model(robot.replace(cable_weight=False), GRAVITY, cable_model)  # type: ignore[arg-type]
        assert np.max(np.abs(acc - bare.accelerations(y, tau))) > 1e-3


def test_compiled_kernels_carry_the_weight(rng: np.random.Generator) -> None:
    robot = Robot.kntu_cdrpm(cable_density=0.3, cable_weight=True)
    model = Model(robot, GRAVITY)
    y = make_state([0.02, -0.03, 0.01], [1, 0.02, -0.01, 0.03], [0.3, -0.2, 0.4], [1, -2, 0.5])
    tau = rng.uniform(50.0, 150.0, robot.n_cables)
    wrench = rng.normal(size=6)
    want = model.derivative(y, tau, wrench)
    got = np.empty(13)
    inputs = kernel_inputs(model)  # the kernels' writable copies (cdrpm_ref.kernels.sample)
    assert inputs[5] == 0.5
    bn.derivative(
        *inputs, y, tau, wrench, got, np.empty((3, 3)), np.empty((3, 3)), np.empty((6, 6)), 1.0
    )
    # 1e-12 relative: the same equations, summed in another order
    assert np.allclose(got, want, rtol=1e-12, atol=1e-12)
    ref = y.copy()
    for _ in range(5):
        ref = rk4_step(model, 0.0, ref, 1e-3, tau, wrench)
        ref[3:7] /= np.linalg.norm(ref[3:7])
    run = bn.rk4_run_numba(*inputs, y, 1e-3, tau, wrench, 5, 1.0)
    # five 1 ms steps: roundoff, ~1e-16 per step
    assert np.allclose(run, ref, rtol=0, atol=1e-13)


def test_reference_engine_integrators_agree_with_weight() -> None:
    """RK4 (compiled), DOP853 and IDA of the reference engine over 0.1 s with heavy cables
    and their weight: RK4 at 1e-4 s has a global error ~1e-12 m here, DOP853 and IDA run at
    their validation tolerances (IDA, order <= 5 at rtol 1e-10, ~1e-9 m)."""
    robot = Robot.kntu_cdrpm(cable_density=0.3, cable_weight=True)
    y0 = make_state([0.01, 0.0, 0.02], [1, 0, 0, 0], [0.1, 0.0, 0.0], [0, 0, 0.5])
    tau = np.full(robot.n_cables, 80.0)
    t = np.array([0.05, 0.1])
    finals = {}
    for method in ("RK4", "DOP853", "IDA"):
        engine = make_engine("reference", robot, GRAVITY, {"method": method})
        engine.reset(0.0, y0)
        finals[method] = engine.advance(t, tau, np.zeros(6))[-1]
    bare = make_engine("reference", robot.replace(cable_weight=False), GRAVITY, {})
    bare.reset(0.0, y0)
    without = bare.advance(t, tau, np.zeros(6))[-1]
    assert np.max(np.abs(finals["RK4"][:3] - finals["DOP853"][:3])) < 1e-9
    assert np.max(np.abs(finals["IDA"][:3] - finals["DOP853"][:3])) < 1e-7
    # the weight (rho L g ~ 3 N per cable) moves the platform far more than those errors
    assert np.max(np.abs(without[:3] - finals["DOP853"][:3])) > 1e-5


def test_batched_loops_refuse_the_weight() -> None:
    robot = Robot.kntu_cdrpm(cable_weight=True)
    with pytest.raises(CdrpmError, match="cable_weight"):
        BatchClosedLoop.for_robot(robot, GRAVITY, None, None, None, None)  # type: ignore[arg-type]
