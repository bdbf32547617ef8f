"""The engine interface, and what each engine must equal.

1. MuJoCo's tendon lengths and Jacobian equal the reference IK and Jacobian (1e-10);
2. Pinocchio's CRBA mass matrix, nonlinear effects, RNEA and ABA equal the reference platform
   dynamics at rho = 0 (1e-10), with a non-diagonal inertia;
3. a MuJoCo ctrl of +T pulls, and a ctrl outside the tension limits is clamped to them.

Random cases are seeded. The 1e-10 bound is the validation grade; the values agree to
roundoff (~1e-13 relative), so it has a margin of about 1000.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from engine_helpers import (
    FULL_INERTIA,
    GRAVITY,
    centre_state,
    max_error_message,
    random_robot,
    random_state,
)

from bench.engines import ENGINES, Engine, MujocoEngine, PinocchioEngine, make_engine
from cdrpm_ref import CdrpmError, Model, Robot
from cdrpm_ref.rotation import quat_to_matrix

TOL = 1e-10  # [m] lengths, [1] Jacobian entries (validation grade; see module docstring)
NAMES = sorted(ENGINES)


def _robots() -> list[tuple[str, Robot]]:
    out = [
        ("preset", Robot.kntu_cdrpm(cable_density=0.0)),
        ("preset_full_inertia", Robot.kntu_cdrpm(inertia=FULL_INERTIA, cable_density=0.0)),
        ("plain", Robot.kntu_cdrpm("plain", cable_density=0.0)),
    ]
    out += [(f"random{s}", random_robot(np.random.default_rng(100 + s))) for s in range(3)]
    return out


ROBOTS = _robots()
ROBOT_IDS = [name for name, _ in ROBOTS]


# ----------------------------------------------------------------------------- interface
def test_registry() -> None:
    assert set(ENGINES) == {"reference", "mujoco", "pinocchio"}
    robot = Robot.kntu_cdrpm()
    for name in NAMES:
        engine = make_engine(name, robot, GRAVITY)
        assert isinstance(engine, Engine)
        assert engine.name == name
        assert set(engine.settings) == set(ENGINES[name].SETTINGS)
    with pytest.raises(CdrpmError, match="bullet"):
        make_engine("bullet", robot, GRAVITY)


def test_default_settings_are_validation_grade() -> None:
    robot = Robot.kntu_cdrpm()
    assert make_engine("reference", robot, GRAVITY).settings == {
        "method": "DOP853",
        "rtol": 1e-10,
        "atol": 1e-12,
        "timestep": 1e-4,
        "cable_model": "stretching",
    }
    assert make_engine("mujoco", robot, GRAVITY).settings == {"integrator": "RK4", "timestep": 1e-4}
    assert make_engine("pinocchio", robot, GRAVITY).settings == {
        "method": "DOP853",
        "rtol": 1e-10,
        "atol": 1e-12,
        "timestep": 1e-4,
    }
    assert [ENGINES[n].cable_mass for n in ("reference", "mujoco", "pinocchio")] == [
        True,
        False,
        False,
    ]


@pytest.mark.parametrize("name", NAMES)
def test_bad_settings_name_the_key(name: str) -> None:
    robot = Robot.kntu_cdrpm()
    with pytest.raises(CdrpmError, match="substeps"):
        make_engine(name, robot, GRAVITY, {"substeps": 4})
    with pytest.raises(CdrpmError, match="timestep"):
        make_engine(name, robot, GRAVITY, {"timestep": -1e-3})
    with pytest.raises(CdrpmError, match="timestep"):
        make_engine(name, robot, GRAVITY, {"timestep": "fast"})
    key = "integrator" if name == "mujoco" else "method"
    with pytest.raises(CdrpmError, match=key):
        make_engine(name, robot, GRAVITY, {key: "leapfrog"})
    with pytest.raises(CdrpmError, match="gravity"):
        make_engine(name, robot, np.array([0.0, -9.81]))


@pytest.mark.parametrize("name", NAMES)
def test_reset_state_and_advance_contract(name: str) -> None:
    robot = Robot.kntu_cdrpm(cable_density=0.0)
    engine = make_engine(name, robot, GRAVITY)
    y = random_state(np.random.default_rng(0), speed=0.1)
    engine.reset(0.5, y)
    assert engine.time == 0.5
    np.testing.assert_allclose(engine.state(), y, atol=1e-15)
    tau = np.full(8, 100.0)
    out = engine.advance(np.array([0.51, 0.52]), tau)
    assert out.shape == (2, 13)
    assert engine.time == 0.52
    np.testing.assert_allclose(engine.state(), out[-1], atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(out[:, 3:7], axis=1), 1.0, atol=1e-14)
    for bad_times in ([0.52], [0.53, 0.53], []):
        with pytest.raises(CdrpmError, match="t_out"):
            engine.advance(np.array(bad_times), tau)
    with pytest.raises(CdrpmError, match="tensions"):
        engine.advance(np.array([0.53]), np.full(7, 100.0))
    with pytest.raises(CdrpmError, match="wrench"):
        engine.advance(np.array([0.53]), tau, np.zeros(3))
    with pytest.raises(CdrpmError, match="state"):
        engine.reset(0.0, np.zeros(12))


@pytest.mark.parametrize("name", NAMES)
def test_measure_is_the_lengths_and_the_jacobian_rates_after_reset_and_advance(name: str) -> None:
    robot = Robot.kntu_cdrpm(cable_density=0.0)
    engine = make_engine(name, robot, GRAVITY)
    y = random_state(np.random.default_rng(4), speed=0.3)
    engine.reset(0.0, y)
    for k in range(2):  # after the reset, then after an advance
        lengths, rates = engine.measure()
        np.testing.assert_allclose(lengths, engine.cable_lengths(), rtol=0, atol=1e-15)
        want = engine.jacobian() @ engine.state()[7:13]
        np.testing.assert_allclose(rates, want, rtol=0, atol=1e-14)
        assert np.ptp(rates) > 1e-3  # a moving state: the rates are not all equal
        engine.advance(np.array([0.01 * (k + 1)]), np.full(8, 100.0))


@pytest.mark.parametrize("name", NAMES)
def test_fixed_step_engines_refuse_a_grid_they_cannot_hit(name: str) -> None:
    key = "integrator" if name == "mujoco" else "method"
    engine = make_engine(name, Robot.kntu_cdrpm(), GRAVITY, {key: "RK4", "timestep": 1e-3})
    engine.reset(0.0, centre_state())
    with pytest.raises(CdrpmError, match="timestep"):
        engine.advance(np.array([0.0015]), np.full(8, 100.0))


def test_mujoco_advance_in_pieces_equals_one_call() -> None:
    """A fixed-step engine gives the same states whether the grid comes in one call or one
    sample per call (closed loop) with the same inputs: to the last bit."""
    robot = Robot.kntu_cdrpm(cable_density=0.0)
    tau = 100.0 + np.random.default_rng(4).uniform(-10.0, 10.0, 8)
    grid = np.arange(1, 21) * 0.01
    one = MujocoEngine(robot, GRAVITY)
    one.reset(0.0, centre_state())
    whole = one.advance(grid, tau)
    two = MujocoEngine(robot, GRAVITY)
    two.reset(0.0, centre_state())
    pieces = np.array([two.advance(np.array([t]), tau)[0] for t in grid])
    np.testing.assert_array_equal(pieces, whole)


# ------------------------------------------------------- 1. MuJoCo's lengths and Jacobian
@pytest.mark.parametrize(("label", "robot"), ROBOTS, ids=ROBOT_IDS)
def test_mujoco_lengths_and_jacobian_equal_the_reference(label: str, robot: Robot) -> None:
    """``ten_length`` and ``ten_J`` (after the velocity conversion) are the reference IK and
    Jacobian at random poses, to 1e-10 m and 1e-10."""
    engine = MujocoEngine(robot, GRAVITY)
    rng = np.random.default_rng(7)
    for _ in range(20):
        y = random_state(rng)
        engine.reset(0.0, y)
        rot = quat_to_matrix(y[3:7])
        lengths, jac = robot.cable_lengths(y[0:3], rot), robot.jacobian(y[0:3], rot)
        got_l, got_j = engine.cable_lengths(), engine.jacobian()
        assert np.abs(got_l - lengths).max() < TOL, max_error_message("lengths", got_l, lengths)
        assert np.abs(got_j - jac).max() < TOL, max_error_message("Jacobian", got_j, jac)
        # MuJoCo's own cable rates, ten_velocity = ten_J qvel, are the reference dL/dt
        np.testing.assert_allclose(engine.data.ten_velocity, jac @ y[7:13], rtol=0, atol=TOL)


@pytest.mark.parametrize(("label", "robot"), ROBOTS[:3], ids=ROBOT_IDS[:3])
def test_pinocchio_lengths_and_jacobian_equal_the_reference(label: str, robot: Robot) -> None:
    engine = PinocchioEngine(robot, GRAVITY)
    rng = np.random.default_rng(8)
    for _ in range(10):
        y = random_state(rng)
        engine.reset(0.0, y)
        rot = quat_to_matrix(y[3:7])
        np.testing.assert_allclose(
            engine.cable_lengths(), robot.cable_lengths(y[0:3], rot), rtol=0, atol=TOL
        )
        np.testing.assert_allclose(engine.jacobian(), robot.jacobian(y[0:3], rot), rtol=0, atol=TOL)


# ----------------------------------------------------------- 2. Pinocchio's rigid dynamics
def _scaled_error(got: np.ndarray, want: np.ndarray) -> float:
    """Largest difference relative to the largest entry (at least 1 in SI units)."""
    return float(np.abs(got - want).max() / max(1.0, float(np.abs(want).max())))


@pytest.mark.parametrize(
    ("label", "robot"), [ROBOTS[1], ROBOTS[3], ROBOTS[4]], ids=[ROBOT_IDS[i] for i in (1, 3, 4)]
)
def test_pinocchio_dynamics_equal_the_reference(label: str, robot: Robot) -> None:
    """CRBA, nonlinear effects, RNEA and ABA (converted to the reference frames) equal the
    reference platform dynamics at rho = 0, at random states, tensions and wrenches, to 1e-10
    of the largest entry (entries reach ~1e3 in SI units, e.g. m/s^2)."""
    assert not np.allclose(robot.inertia, np.diag(np.diag(robot.inertia)))  # non-diagonal
    engine = PinocchioEngine(robot, GRAVITY)
    model = Model(robot, GRAVITY)
    rng = np.random.default_rng(9)
    for _ in range(20):
        y = random_state(rng, speed=2.0)
        tau = rng.uniform(0.0, 1000.0, robot.n_cables)
        wrench = rng.normal(size=6) * [10, 10, 10, 1, 1, 1]
        accel = rng.normal(size=6) * 10.0
        engine.reset(0.0, y)
        checks = [
            ("CRBA", engine.mass_matrix(), model.mass_matrix(y)),
            ("NLE", engine.nonlinear_effects(), model.inverse_dynamics(y, np.zeros(6))),
            (
                "RNEA",
                engine.inverse_dynamics(accel, wrench),
                model.inverse_dynamics(y, accel, wrench),
            ),
            ("ABA", engine.accelerations(tau, wrench), model.accelerations(y, tau, wrench)),
        ]
        for what, got, want in checks:
            assert _scaled_error(got, want) < TOL, max_error_message(what, got, want)


@pytest.mark.parametrize("name", NAMES)
def test_every_engine_has_the_reference_dynamics(name: str) -> None:
    """Through the common interface, every engine's mass matrix and accelerations equal the
    reference ones at rho = 0 (MuJoCo solves through its diagonalised inertia and an LDL
    factorisation: 1e-13 relative)."""
    robot = Robot.kntu_cdrpm(inertia=FULL_INERTIA, cable_density=0.0)
    engine = make_engine(name, robot, GRAVITY)
    model = Model(robot, GRAVITY)
    rng = np.random.default_rng(10)
    for _ in range(10):
        y = random_state(rng, speed=2.0)
        tau = rng.uniform(0.0, 1000.0, 8)
        wrench = rng.normal(size=6)
        engine.reset(0.0, y)
        assert _scaled_error(engine.mass_matrix(), model.mass_matrix(y)) < TOL
        got = engine.accelerations(tau, wrench)
        want = model.accelerations(y, tau, wrench)
        assert _scaled_error(got, want) < TOL, max_error_message("accelerations", got, want)


# ------------------------------------------------------------- 3. MuJoCo's tension sign
def _mj_qacc(engine: MujocoEngine, ctrl: np.ndarray) -> np.ndarray:
    engine.data.ctrl[:] = ctrl
    mujoco.mj_forward(engine.model, engine.data)
    return np.array(engine.data.qacc)


def test_mujoco_positive_ctrl_pulls_toward_the_frame_anchor() -> None:
    """With gravity off and the platform level at the centre, ctrl = +T on cable i alone gives
    ``a_G = -T u_i / M``: toward A_i. The actuator force and the ``cable_i_force`` sensor read
    ``-T`` (MuJoCo's sign: negative shortens the tendon)."""
    robot = Robot.kntu_cdrpm(cable_density=0.0)
    engine = MujocoEngine(robot, np.zeros(3))
    engine.reset(0.0, centre_state())
    geo = robot.geometry(np.zeros(3), np.eye(3))
    tension = 250.0  # [N]
    for i in range(8):
        ctrl = np.zeros(8)
        ctrl[i] = tension
        qacc = _mj_qacc(engine, ctrl)
        np.testing.assert_allclose(qacc[0:3], -tension * geo.u[i] / robot.mass, atol=1e-12)
        toward = robot.frame_anchors[i] - (geo.E[i])  # from B_i to A_i at the centre pose
        assert qacc[0:3] @ toward > 0.0
        assert engine.data.actuator_force[i] == -tension
        sensor = engine.model.sensor(f"cable_{i}_force")
        assert engine.data.sensordata[sensor.adr[0]] == -tension
        length = engine.model.sensor(f"cable_{i}_length")
        assert engine.data.sensordata[length.adr[0]] == engine.data.ten_length[i]


@pytest.mark.parametrize(("tmin", "tmax"), [(0.0, 5000.0), (10.0, 200.0)])
def test_mujoco_clamps_ctrl_to_the_tension_limits(tmin: float, tmax: float) -> None:
    """A request below tension_min gives tension_min, one above tension_max gives tension_max
    (MuJoCo's ctrlrange): same accelerations and actuator forces as the limits themselves."""
    robot = Robot.kntu_cdrpm(cable_density=0.0, tension_min=tmin, tension_max=tmax)
    engine = MujocoEngine(robot, GRAVITY)
    engine.reset(0.0, random_state(np.random.default_rng(11)))
    ctrl = np.array([-50.0, tmin - 1.0, 0.5 * (tmin + tmax), tmax + 1.0, 1e6, tmin, tmax, 100.0])
    clamped = np.clip(ctrl, tmin, tmax)
    qacc = _mj_qacc(engine, ctrl)
    np.testing.assert_array_equal(engine.data.actuator_force, -clamped)
    np.testing.assert_array_equal(qacc, _mj_qacc(engine, clamped))
    want = Model(robot, GRAVITY).accelerations(engine.state(), clamped)
    np.testing.assert_allclose(engine.accelerations(clamped), want, rtol=1e-12, atol=1e-10)


# ------------------------------------------------------------------ settings owned by engines
def test_registry_names_match_the_classes() -> None:
    for name in ENGINES:
        assert ENGINES[name].name == name


@pytest.mark.parametrize("name", NAMES)
def test_resolve_fills_the_defaults_and_names_a_bad_key(name: str) -> None:
    cls = ENGINES[name]
    assert cls.resolve() == {k: spec.default for k, spec in cls.SETTINGS.items()}
    assert cls.resolve({"timestep": 5e-4})["timestep"] == 5e-4
    with pytest.raises(CdrpmError, match=rf"^{name}\.substeps: unknown setting"):
        cls.resolve({"substeps": 2})
    with pytest.raises(CdrpmError, match=rf"^{name}\.timestep: -1 s, must be finite and > 0"):
        cls.resolve({"timestep": -1.0})


def test_fixed_step_is_the_engines_answer() -> None:
    reference, mujoco_engine, pinocchio = (ENGINES[n] for n in ("reference", "mujoco", "pinocchio"))
    assert mujoco_engine.fixed_step() == 1e-4
    assert mujoco_engine.fixed_step({"integrator": "implicitfast", "timestep": 2e-4}) == 2e-4
    for cls in (reference, pinocchio):
        assert cls.fixed_step() is None  # DOP853 adapts its step
        assert cls.fixed_step({"method": "RK4", "timestep": 5e-4}) == 5e-4
    assert reference.fixed_step({"method": "IDA"}) is None
    with pytest.raises(CdrpmError, match="method"):
        pinocchio.fixed_step({"method": "IDA"})
