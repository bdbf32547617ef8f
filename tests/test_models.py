"""Every shipped MJCF compiles and steps without a MuJoCo warning; the shipped preset is the
generator's output; names, keyframe and the inertia are what the README says."""

from __future__ import annotations

import dataclasses
import tomllib
from collections.abc import Iterator
from pathlib import Path

import mujoco
import numpy as np
import pytest
from engine_helpers import FULL_INERTIA, GRAVITY, random_robot

import bench.robots.mjcf as mjcf
import bench.robots.preset as preset_folder
from bench.engines.mujoco import MujocoEngine, warning_counts
from cdrpm_ref import CdrpmError, Model, Robot
from cdrpm_ref.rigid.dynamics import make_state

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "bench" / "models"
#: The generated MJCF files (a model's ``caspr/`` folder holds its CASPR sources, not MJCF).
SHIPPED = sorted(MODELS.glob("*/*.xml"))
PRESET = MODELS / "kntu_cdrpm"


@pytest.fixture
def mujoco_messages() -> Iterator[list[str]]:
    """Every message MuJoCo's warning handler receives while the test runs."""
    messages: list[str] = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(messages.append)
    try:
        yield messages
    finally:
        mujoco.set_mju_user_warning(previous)


def test_models_are_shipped() -> None:
    names = {p.relative_to(MODELS).as_posix() for p in SHIPPED}
    assert {"kntu_cdrpm/kntu_cdrpm.xml", "kntu_cdrpm/scene.xml"} <= names
    assert (PRESET / "README.md").is_file()


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.relative_to(MODELS).as_posix())
def test_shipped_model_compiles_and_steps_without_warning(
    path: Path, mujoco_messages: list[str]
) -> None:
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    for key in range(model.nkey):
        mujoco.mj_resetDataKeyframe(model, data, key)
        mujoco.mj_step(model, data, 1000)  # 0.1 s at the file's 1e-4 s step
    if model.nkey == 0:
        data.ctrl[:] = 100.0  # the paper's tensions [N]
        mujoco.mj_step(model, data, 1000)
    assert not np.any(warning_counts(data)), f"{path.name}: MuJoCo warnings {warning_counts(data)}"
    assert mujoco_messages == [], f"{path.name}: MuJoCo said {mujoco_messages}"
    assert np.all(np.isfinite(data.qpos))


@pytest.mark.parametrize("seed", range(4))
def test_generated_model_for_random_robots_steps_without_warning(
    seed: int, mujoco_messages: list[str]
) -> None:
    robot = random_robot(np.random.default_rng(seed))
    model = mujoco.MjModel.from_xml_string(mjcf.robot_mjcf(robot, "random"))
    data = mujoco.MjData(model)
    data.ctrl[:] = 50.0  # [N]
    mujoco.mj_step(model, data, 500)
    assert not np.any(warning_counts(data))
    assert mujoco_messages == []


def test_committed_preset_matches_the_generator() -> None:
    robot = Robot.kntu_cdrpm()
    for path, text in [
        (PRESET / "kntu_cdrpm.xml", mjcf.robot_mjcf(robot, "kntu_cdrpm")),
        (PRESET / "scene.xml", mjcf.scene_mjcf(robot, "kntu_cdrpm")),
    ]:
        assert path.read_text() == text, (
            f"{path.relative_to(ROOT)} drifted from bench.robots.mjcf; "
            "regenerate with `python -m bench.robots.preset bench/models/kntu_cdrpm`"
        )


def test_preset_robot_file_is_the_importers_writer_on_the_preset(tmp_path: Path) -> None:
    """``bench/models/kntu_cdrpm/robot.toml`` is what the importer's writer makes of the preset, and
    reading it back (as a scenario's ``[robot] file`` does) gives the preset's robot, every
    field equal, its name included; ``python -m bench.robots.preset`` writes it and the README names
    it."""
    from bench.robots.caspr.write import preset_robot_toml
    from bench.scenario.sections import read_robot
    from bench.scenario.table import Table

    path = PRESET / "robot.toml"
    assert path.read_text() == preset_robot_toml(), (
        "bench/models/kntu_cdrpm/robot.toml drifted from the preset; regenerate with "
        "`python -m bench.robots.preset bench/models/kntu_cdrpm`"
    )
    loaded = read_robot(Table(str(path), "", tomllib.loads(path.read_text())), PRESET)
    preset = Robot.kntu_cdrpm()
    for f in dataclasses.fields(Robot):
        np.testing.assert_array_equal(getattr(loaded, f.name), getattr(preset, f.name), f.name)
    assert loaded.name == preset.name == "kntu_cdrpm_crossed"
    assert preset_folder.main([str(tmp_path / "kntu_cdrpm")]) == 0
    assert (tmp_path / "kntu_cdrpm" / "robot.toml").read_text() == path.read_text()
    assert "`robot.toml`" in (PRESET / "README.md").read_text()


def test_write_model_round_trips(tmp_path: Path) -> None:
    paths = mjcf.write_model(Robot.kntu_cdrpm(), tmp_path / "kntu_cdrpm")
    assert [p.name for p in paths] == ["kntu_cdrpm.xml", "scene.xml"]
    for p in paths:
        assert p.read_text() == (PRESET / p.name).read_text()
    assert preset_folder.main([str(tmp_path / "cli")]) == 0
    assert (tmp_path / "cli" / "cli.xml").is_file()


def test_names_and_counts() -> None:
    model = mujoco.MjModel.from_xml_path(str(PRESET / "kntu_cdrpm.xml"))
    obj = mujoco.mjtObj
    n = 8
    assert (model.nsite, model.ntendon, model.nu, model.nq, model.nv) == (2 * n, n, n, 7, 6)
    assert mujoco.mj_name2id(model, obj.mjOBJ_BODY, "platform") == 1
    assert model.jnt_type[mujoco.mj_name2id(model, obj.mjOBJ_JOINT, "platform")] == (
        mujoco.mjtJoint.mjJNT_FREE
    )
    for i in range(n):
        for kind, name in [
            (obj.mjOBJ_SITE, f"frame_anchor_{i}"),
            (obj.mjOBJ_SITE, f"platform_anchor_{i}"),
            (obj.mjOBJ_TENDON, f"cable_{i}"),
            (obj.mjOBJ_ACTUATOR, f"cable_{i}"),
            (obj.mjOBJ_SENSOR, f"cable_{i}_length"),
            (obj.mjOBJ_SENSOR, f"cable_{i}_force"),
        ]:
            assert mujoco.mj_name2id(model, kind, name) >= 0, name
    robot = Robot.kntu_cdrpm()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    frame = [mujoco.mj_name2id(model, obj.mjOBJ_SITE, f"frame_anchor_{i}") for i in range(n)]
    plat = [mujoco.mj_name2id(model, obj.mjOBJ_SITE, f"platform_anchor_{i}") for i in range(n)]
    np.testing.assert_array_equal(data.site_xpos[frame], robot.frame_anchors)
    np.testing.assert_array_equal(model.site_pos[plat], robot.platform_anchors)
    assert np.all(model.site_bodyid[frame] == 0)
    assert np.all(model.site_bodyid[plat] == 1)


def test_home_keyframe() -> None:
    model = mujoco.MjModel.from_xml_path(str(PRESET / "scene.xml"))
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
    assert key >= 0
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, key)
    np.testing.assert_array_equal(data.qpos, [0, 0, 0, 1, 0, 0, 0])
    np.testing.assert_array_equal(data.qvel, np.zeros(6))
    np.testing.assert_array_equal(data.ctrl, np.full(8, 100.0))
    # the scene adds only visual geometry: 1 platform box + 12 frame edges, none colliding
    assert model.ngeom == 13
    assert np.all(model.geom_contype == 0)
    assert np.all(model.geom_conaffinity == 0)
    assert model.nlight >= 1


def test_no_hidden_physics() -> None:
    """MuJoCo adds nothing of its own: no damping, armature, friction, tendon spring or limit,
    no contact; the tendon actuators are plain gain -1 with a clamped ctrl."""
    model = mujoco.MjModel.from_xml_path(str(PRESET / "kntu_cdrpm.xml"))
    for field in ("dof_damping", "dof_armature", "dof_frictionloss"):
        assert np.all(getattr(model, field) == 0.0), field
    for field in ("tendon_stiffness", "tendon_damping", "tendon_frictionloss", "tendon_armature"):
        if hasattr(model, field):
            assert np.all(getattr(model, field) == 0.0), field
    assert not np.any(model.tendon_limited)
    assert model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    assert model.opt.timestep == 1e-4
    np.testing.assert_array_equal(model.opt.gravity, GRAVITY)
    np.testing.assert_array_equal(model.actuator_gainprm[:, 0], -1.0)
    np.testing.assert_array_equal(model.actuator_gainprm[:, 1:], 0.0)
    np.testing.assert_array_equal(model.actuator_biasprm, 0.0)
    np.testing.assert_array_equal(model.actuator_gear[:, 0], 1.0)
    assert np.all(model.actuator_ctrllimited)
    np.testing.assert_array_equal(model.actuator_ctrlrange, np.tile([0.0, 5000.0], (8, 1)))
    assert not np.any(model.actuator_forcelimited)


@pytest.mark.parametrize("inertia", [np.diag([0.033] * 3), FULL_INERTIA], ids=["diag", "full"])
def test_body_inertia_is_exactly_the_robots(inertia: np.ndarray) -> None:
    """MuJoCo diagonalises ``fullinertia``; recomposed, and in ``mj_fullM``, it is the robot's
    to roundoff (1e-15 kg m^2 on entries of 0.03: a few ulps of the eigen-decomposition)."""
    robot = Robot.kntu_cdrpm(inertia=inertia, cable_density=0.0)
    engine = MujocoEngine(robot, GRAVITY)
    body = engine.model.body(1)
    assert body.mass[0] == robot.mass
    np.testing.assert_array_equal(body.ipos, 0.0)
    flat = np.zeros(9)
    mujoco.mju_quat2Mat(flat, body.iquat)
    rot = flat.reshape(3, 3)
    np.testing.assert_allclose(rot @ np.diag(body.inertia) @ rot.T, inertia, rtol=0, atol=1e-15)
    rng = np.random.default_rng(3)
    y = make_state(rng.uniform(-0.2, 0.2, 3), rng.normal(size=4), np.zeros(3), np.zeros(3))
    engine.reset(0.0, y)
    want = Model(robot, GRAVITY).mass_matrix(y)
    np.testing.assert_allclose(engine.mass_matrix(), want, rtol=0, atol=1e-15)


def test_generator_rejects_what_mujoco_cannot_hold() -> None:
    robot = Robot.kntu_cdrpm()
    with pytest.raises(CdrpmError, match="integrator"):
        mjcf.robot_mjcf(robot, integrator="Verlet")
    with pytest.raises(CdrpmError, match="timestep"):
        mjcf.robot_mjcf(robot, timestep=0.0)
    # an inertia no rigid body has (0.01 + 0.01 < 0.05), which MuJoCo would refuse, is
    # rejected earlier, when the robot is built
    with pytest.raises(CdrpmError, match="triangle"):
        Robot.kntu_cdrpm(inertia=np.array([0.01, 0.01, 0.05]))


def test_pinocchio_and_mujoco_read_the_shipped_file_alike() -> None:
    """Pinocchio's MJCF parser and MuJoCo's agree on the shipped robot file: mass, inertia and
    the platform anchors, exactly (both parse the same decimal strings)."""
    pin = pytest.importorskip("pinocchio")
    path = PRESET / "kntu_cdrpm.xml"
    pmodel = pin.buildModelFromMJCF(str(path))
    mmodel = mujoco.MjModel.from_xml_path(str(path))
    robot = Robot.kntu_cdrpm()
    assert pmodel.nq == mmodel.nq == 7
    assert pmodel.nv == mmodel.nv == 6
    assert pmodel.inertias[1].mass == mmodel.body_mass[1] == robot.mass
    np.testing.assert_array_equal(pmodel.inertias[1].inertia, robot.inertia)
    for i, e in enumerate(robot.platform_anchors):
        frame = pmodel.frames[pmodel.getFrameId(f"platform_anchor_{i}")]
        np.testing.assert_array_equal(frame.placement.translation, e)
        site = mujoco.mj_name2id(mmodel, mujoco.mjtObj.mjOBJ_SITE, f"platform_anchor_{i}")
        np.testing.assert_array_equal(mmodel.site_pos[site], e)


def test_the_warning_checks_can_fail(mujoco_messages: list[str]) -> None:
    """The two checks above see a warning when there is one (a NaN position)."""
    model = mujoco.MjModel.from_xml_path(str(PRESET / "kntu_cdrpm.xml"))
    data = mujoco.MjData(model)
    data.qpos[0] = np.nan
    mujoco.mj_step(model, data)
    assert warning_counts(data)[mujoco.mjtWarning.mjWARN_BADQPOS] == 1
    assert any("QPOS" in m for m in mujoco_messages)
