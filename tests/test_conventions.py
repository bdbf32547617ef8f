"""One test per conversion at the engine boundary, both directions, each checked against the
engine's own reading of the same quantity (not only a round trip).

Tolerances: every quantity here is computed in a few floating-point operations from the same
inputs, so the bound is roundoff: 1e-12 in SI units for magnitudes of order 1-1000 (accelerations
reach ~1e3 m/s^2 under the random tensions used), i.e. a few hundred ulps.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from engine_helpers import FULL_INERTIA, GRAVITY, random_state

from bench.engines import MujocoEngine, PinocchioEngine
from bench.engines import conventions as cv
from bench.engines.mujoco import dense_tendon_jacobian
from cdrpm_ref import Model, Robot
from cdrpm_ref.rotation import quat_to_matrix

ROUNDOFF = 1e-12  # [SI units] see the module docstring
SEEDS = range(5)


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.kntu_cdrpm(inertia=FULL_INERTIA, cable_density=0.0)


@pytest.fixture(scope="module")
def mj(robot: Robot) -> MujocoEngine:
    return MujocoEngine(robot, GRAVITY)


@pytest.fixture(scope="module")
def pn(robot: Robot) -> PinocchioEngine:
    return PinocchioEngine(robot, GRAVITY)


def _mj_load(engine: MujocoEngine, qpos: np.ndarray, qvel: np.ndarray) -> None:
    mujoco.mj_resetData(engine.model, engine.data)
    engine.data.qpos[:] = qpos
    engine.data.qvel[:] = qvel
    mujoco.mj_forward(engine.model, engine.data)


def _mj_body_velocity(engine: MujocoEngine) -> np.ndarray:
    """MuJoCo's own ``[omega; v]`` of the platform at its origin, world orientation."""
    res = np.zeros(6)
    mujoco.mj_objectVelocity(engine.model, engine.data, mujoco.mjtObj.mjOBJ_BODY, 1, res, 0)
    return res


# ----------------------------------------------------------------------------- quaternions
@pytest.mark.parametrize("seed", SEEDS)
def test_quaternion_order(seed: int) -> None:
    y = random_state(np.random.default_rng(seed))
    xyzw = cv.wxyz_to_xyzw(y[3:7])
    pin_q = pin.Quaternion(quat_to_matrix(y[3:7])).coeffs()  # Pinocchio's own xyzw
    assert np.allclose(xyzw, pin_q, atol=ROUNDOFF) or np.allclose(xyzw, -pin_q, atol=ROUNDOFF)
    np.testing.assert_array_equal(cv.xyzw_to_wxyz(xyzw), y[3:7])


# ---------------------------------------------------------------------------------- MuJoCo
@pytest.mark.parametrize("seed", SEEDS)
def test_mujoco_state_from_reference(mj: MujocoEngine, robot: Robot, seed: int) -> None:
    y = random_state(np.random.default_rng(seed))
    qpos, qvel = cv.reference_to_mujoco_state(y)
    _mj_load(mj, qpos, qvel)
    np.testing.assert_allclose(mj.data.xpos[1], y[0:3], atol=ROUNDOFF)
    np.testing.assert_allclose(mj.data.xmat[1].reshape(3, 3), quat_to_matrix(y[3:7]), atol=ROUNDOFF)
    vel = _mj_body_velocity(mj)
    np.testing.assert_allclose(vel[3:6], y[7:10], atol=ROUNDOFF)  # v of G in A
    np.testing.assert_allclose(vel[0:3], y[10:13], atol=ROUNDOFF)  # omega in A


@pytest.mark.parametrize("seed", SEEDS)
def test_reference_state_from_mujoco(mj: MujocoEngine, seed: int) -> None:
    rng = np.random.default_rng(seed)
    quat = rng.normal(size=4)
    qpos = np.concatenate([rng.uniform(-0.2, 0.2, 3), quat / np.linalg.norm(quat)])
    qvel = rng.normal(size=6)
    _mj_load(mj, qpos, qvel)
    y = cv.mujoco_to_reference_state(qpos, qvel)
    vel = _mj_body_velocity(mj)
    np.testing.assert_allclose(y[0:3], mj.data.xpos[1], atol=ROUNDOFF)
    np.testing.assert_allclose(quat_to_matrix(y[3:7]), mj.data.xmat[1].reshape(3, 3), atol=ROUNDOFF)
    np.testing.assert_allclose(y[7:10], vel[3:6], atol=ROUNDOFF)
    np.testing.assert_allclose(y[10:13], vel[0:3], atol=ROUNDOFF)
    back = cv.reference_to_mujoco_state(y)
    np.testing.assert_allclose(np.concatenate(back), np.concatenate([qpos, qvel]), atol=ROUNDOFF)
    # an unnormalised quaternion (as integration leaves it) is normalised first
    scaled = qpos.copy()
    scaled[3:7] *= 1.7
    np.testing.assert_allclose(cv.mujoco_to_reference_state(scaled, qvel), y, atol=ROUNDOFF)
    # a zero quaternion gives no rotation to read: NaN there, the rest as it is
    scaled[3:7] = 0.0
    bad = cv.mujoco_to_reference_state(scaled, qvel)
    assert np.isnan(bad[3:7]).all()
    assert np.isnan(bad[10:13]).all()
    np.testing.assert_array_equal(bad[[0, 1, 2, 7, 8, 9]], [*qpos[:3], *qvel[:3]])


@pytest.mark.parametrize("seed", SEEDS)
def test_mujoco_acceleration_both_ways(mj: MujocoEngine, robot: Robot, seed: int) -> None:
    rng = np.random.default_rng(seed)
    y = random_state(rng)
    tau = rng.uniform(10.0, 500.0, robot.n_cables)
    want = Model(robot, GRAVITY).accelerations(y, tau)
    mj.reset(0.0, y)
    mj.data.ctrl[:] = tau
    mujoco.mj_forward(mj.model, mj.data)
    qpos = mj.data.qpos.copy()
    np.testing.assert_allclose(
        cv.mujoco_to_reference_acceleration(qpos, mj.data.qacc), want, rtol=1e-12, atol=ROUNDOFF
    )
    np.testing.assert_allclose(
        cv.reference_to_mujoco_acceleration(qpos, want), mj.data.qacc, rtol=1e-12, atol=ROUNDOFF
    )


def test_xfrc_applied_acts_at_the_centre_of_mass_in_world_frame() -> None:
    """On a body whose centre of mass is off its origin, a pure xfrc force gives no angular
    acceleration and ``a = F / m``; a pure torque gives ``alpha = I_A^-1 torque``: so
    ``xfrc_applied`` is ``[F; torque]`` at the centre of mass, world frame."""
    xml = """<mujoco><option gravity="0 0 0"/><worldbody><body quat="0.9 0.3 0.2 0.1">
      <freejoint/><inertial pos="0.3 -0.2 0.1" mass="2" diaginertia="0.1 0.2 0.25"/>
      <geom type="sphere" size="0.1" contype="0" conaffinity="0"/></body></worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    force = np.array([1.0, -2.0, 0.5])
    data.xfrc_applied[1] = cv.reference_to_mujoco_wrench(np.concatenate([force, np.zeros(3)]))
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.qacc[3:6], 0.0, atol=ROUNDOFF)
    np.testing.assert_allclose(data.qacc[0:3], force / 2.0, atol=ROUNDOFF)
    torque = np.array([0.3, 0.1, -0.2])
    data.xfrc_applied[1] = cv.reference_to_mujoco_wrench(np.concatenate([np.zeros(3), torque]))
    mujoco.mj_forward(model, data)
    rot = data.ximat[1].reshape(3, 3)
    inertia_a = rot @ np.diag(model.body_inertia[1]) @ rot.T
    alpha = cv.mujoco_to_reference_acceleration(data.qpos, data.qacc)[3:6]
    np.testing.assert_allclose(alpha, np.linalg.solve(inertia_a, torque), atol=ROUNDOFF)
    np.testing.assert_array_equal(
        cv.mujoco_to_reference_wrench(data.xfrc_applied[1]), data.xfrc_applied[1]
    )


@pytest.mark.parametrize("seed", SEEDS)
def test_mujoco_wrench_both_ways(mj: MujocoEngine, robot: Robot, seed: int) -> None:
    rng = np.random.default_rng(seed)
    y = random_state(rng)
    wrench = rng.normal(size=6) * [5, 5, 5, 0.5, 0.5, 0.5]
    tau = np.zeros(robot.n_cables)
    mj.reset(0.0, y)
    mj.data.ctrl[:] = tau
    mj.data.xfrc_applied[1] = cv.reference_to_mujoco_wrench(wrench)
    mujoco.mj_forward(mj.model, mj.data)
    got = cv.mujoco_to_reference_acceleration(mj.data.qpos, mj.data.qacc)
    want = Model(robot, GRAVITY).accelerations(y, tau, wrench)
    np.testing.assert_allclose(got, want, atol=ROUNDOFF)
    np.testing.assert_array_equal(cv.mujoco_to_reference_wrench(mj.data.xfrc_applied[1]), wrench)
    mj.data.xfrc_applied[1] = 0.0


@pytest.mark.parametrize("seed", SEEDS)
def test_mujoco_jacobian_both_ways(mj: MujocoEngine, robot: Robot, seed: int) -> None:
    y = random_state(np.random.default_rng(seed))
    mj.reset(0.0, y)
    ten_j = dense_tendon_jacobian(mj.model, mj.data)
    qpos, qvel = cv.reference_to_mujoco_state(y)
    want = robot.jacobian(y[0:3], quat_to_matrix(y[3:7]))
    np.testing.assert_allclose(cv.mujoco_to_reference_jacobian(qpos, ten_j), want, atol=ROUNDOFF)
    np.testing.assert_allclose(cv.reference_to_mujoco_jacobian(qpos, want), ten_j, atol=ROUNDOFF)
    # and the meaning: MuJoCo's tendon velocity is the reference dL/dt = J [v; omega]
    np.testing.assert_allclose(mj.data.ten_velocity, want @ y[7:13], atol=ROUNDOFF)


@pytest.mark.parametrize("seed", SEEDS)
def test_mujoco_mass_matrix_both_ways(mj: MujocoEngine, robot: Robot, seed: int) -> None:
    y = random_state(np.random.default_rng(seed))
    mj.reset(0.0, y)
    full = np.zeros((6, 6))
    mujoco.mj_fullM(mj.model, mj.data, full)
    want = Model(robot, GRAVITY).mass_matrix(y)
    qpos = mj.data.qpos.copy()
    np.testing.assert_allclose(cv.mujoco_to_reference_mass_matrix(qpos, full), want, atol=1e-15)
    np.testing.assert_allclose(cv.reference_to_mujoco_mass_matrix(qpos, want), full, atol=1e-15)


# ------------------------------------------------------------------------------- Pinocchio
def _pin_kinematics(
    engine: PinocchioEngine, q: np.ndarray, v: np.ndarray, dv: np.ndarray | None = None
) -> tuple[pin.SE3, pin.Motion]:
    a = np.zeros(6) if dv is None else dv
    pin.forwardKinematics(engine.model, engine.data, q, v, a)
    frame = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    return engine.data.oMi[1], pin.getVelocity(engine.model, engine.data, 1, frame)


@pytest.mark.parametrize("seed", SEEDS)
def test_pinocchio_state_from_reference(pn: PinocchioEngine, seed: int) -> None:
    y = random_state(np.random.default_rng(seed))
    q, v = cv.reference_to_pinocchio_state(y)
    placement, velocity = _pin_kinematics(pn, q, v)
    np.testing.assert_allclose(placement.translation, y[0:3], atol=ROUNDOFF)
    np.testing.assert_allclose(placement.rotation, quat_to_matrix(y[3:7]), atol=ROUNDOFF)
    np.testing.assert_allclose(velocity.linear, y[7:10], atol=ROUNDOFF)  # v of G in A
    np.testing.assert_allclose(velocity.angular, y[10:13], atol=ROUNDOFF)  # omega in A


@pytest.mark.parametrize("seed", SEEDS)
def test_reference_state_from_pinocchio(pn: PinocchioEngine, seed: int) -> None:
    rng = np.random.default_rng(seed)
    q = pin.randomConfiguration(pn.model, -np.ones(7), np.ones(7))
    v = rng.normal(size=6)
    y = cv.pinocchio_to_reference_state(q, v)
    placement, velocity = _pin_kinematics(pn, q, v)
    np.testing.assert_allclose(y[0:3], placement.translation, atol=ROUNDOFF)
    np.testing.assert_allclose(quat_to_matrix(y[3:7]), placement.rotation, atol=ROUNDOFF)
    np.testing.assert_allclose(y[7:10], velocity.linear, atol=ROUNDOFF)
    np.testing.assert_allclose(y[10:13], velocity.angular, atol=ROUNDOFF)
    q2, v2 = cv.reference_to_pinocchio_state(y)
    assert np.allclose(q2, q, atol=ROUNDOFF) or np.allclose(q2[3:], -q[3:], atol=ROUNDOFF)
    np.testing.assert_allclose(v2, v, atol=ROUNDOFF)


@pytest.mark.parametrize("seed", SEEDS)
def test_pinocchio_acceleration_both_ways(pn: PinocchioEngine, seed: int) -> None:
    """``dv`` is not the world acceleration: Pinocchio's classical acceleration of the joint
    frame (world-aligned) is, and it matches the conversion."""
    rng = np.random.default_rng(seed)
    y = random_state(rng, speed=3.0)
    q, v = cv.reference_to_pinocchio_state(y)
    dv = rng.normal(size=6) * 10.0
    _pin_kinematics(pn, q, v, dv)
    frame = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    classical = pin.getClassicalAcceleration(pn.model, pn.data, 1, frame)
    accel = cv.pinocchio_to_reference_acceleration(q, v, dv)
    np.testing.assert_allclose(accel[0:3], classical.linear, atol=ROUNDOFF)
    np.testing.assert_allclose(accel[3:6], classical.angular, atol=ROUNDOFF)
    assert np.abs(dv[0:3] - accel[0:3]).max() > 1e-3  # the two differ: the test means something
    np.testing.assert_allclose(
        cv.reference_to_pinocchio_acceleration(q, v, accel), dv, atol=ROUNDOFF
    )


@pytest.mark.parametrize("seed", SEEDS)
def test_pinocchio_wrench_both_ways(pn: PinocchioEngine, seed: int) -> None:
    """A local force ``[f; n]`` about G, moved to the world frame by Pinocchio's own ``act``,
    is ``[F; torque + g x F]`` about the world origin."""
    rng = np.random.default_rng(seed)
    y = random_state(rng)
    q, _ = cv.reference_to_pinocchio_state(y)
    wrench = rng.normal(size=6)
    local = cv.reference_to_pinocchio_wrench(q, wrench)
    placement, _ = _pin_kinematics(pn, q, np.zeros(6))
    world = placement.act(pin.Force(local[0:3], local[3:6]))
    np.testing.assert_allclose(world.linear, wrench[0:3], atol=ROUNDOFF)
    np.testing.assert_allclose(
        world.angular, wrench[3:6] + np.cross(y[0:3], wrench[0:3]), atol=ROUNDOFF
    )
    np.testing.assert_allclose(cv.pinocchio_to_reference_wrench(q, local), wrench, atol=ROUNDOFF)


@pytest.mark.parametrize("seed", SEEDS)
def test_pinocchio_mass_matrix_both_ways(pn: PinocchioEngine, robot: Robot, seed: int) -> None:
    y = random_state(np.random.default_rng(seed))
    q, _ = cv.reference_to_pinocchio_state(y)
    upper = np.triu(pin.crba(pn.model, pn.data, q))
    m_pin = upper + np.triu(upper, 1).T
    want = Model(robot, GRAVITY).mass_matrix(y)
    np.testing.assert_allclose(cv.pinocchio_to_reference_mass_matrix(q, m_pin), want, atol=1e-15)
    np.testing.assert_allclose(cv.reference_to_pinocchio_mass_matrix(q, want), m_pin, atol=1e-15)
