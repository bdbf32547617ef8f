"""The robot library: every model imported from CASPR (``bench/models/<robot>/caspr/``) is what the
importer makes of its sources, loads in MuJoCo and Pinocchio, and gives the same cable lengths
and Jacobian on the three engines at home and at ten seeded random poses in its workspace box.

Tolerances: lengths and Jacobians are a few floating-point operations on coordinates up to
15 m (the largest frames), so the bound is roundoff, 1e-12 m (and 1e-12 for the unitless and
metre entries of the Jacobian): a few hundred ulps of 15.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import mujoco
import numpy as np
import pytest
from engine_helpers import assert_same_text_to_roundoff
from scipy.spatial.transform import Rotation

import bench.robots.mjcf as mjcf
from bench.engines import MujocoEngine, PinocchioEngine
from bench.engines.mujoco import warning_counts
from bench.engines.pinocchio import build_model
from bench.robots.caspr import build
from bench.scenario.sections import read_robot
from bench.scenario.table import Table
from cdrpm_ref import Robot, make_state
from cdrpm_ref.rotation import matrix_to_quat

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "bench" / "models"
IMPORTED = sorted(p.parent for p in MODELS.glob("*/caspr"))
#: CAROCA's cable set over swivelling pulleys, beside its original set (docs/pulleys.md).
PULLEY_SET = MODELS / "caroca" / "with_rotating_pulleys"
GRAVITY = np.array([0.0, 0.0, -9.81])
ROUNDOFF = 1e-12  # [m] see the module docstring
POSES = 10
ZERO = np.zeros(3)  # at rest


def _robot(folder: Path) -> tuple[Robot, dict[str, list[float]]]:
    path = folder / "robot.toml"
    data = tomllib.loads(path.read_text())
    robot = read_robot(Table(str(path), "", data), folder)
    return robot, data["workspace"]


def test_the_six_caspr_models_are_in_the_library() -> None:
    names = {p.name for p in IMPORTED}
    assert {"acrobot", "caroca", "cogiro", "ipanema_1", "ipanema_2", "segesta"} <= names
    for folder in IMPORTED:
        assert (folder / "LICENSE").is_file()
        assert (folder / "caspr" / "LICENSE").is_file()


@pytest.mark.parametrize("folder", IMPORTED, ids=lambda p: p.name)
def test_model_folder_is_the_importers_output(folder: Path) -> None:
    imported = build(folder / "caspr")
    for name, text in imported.files.items():
        assert_same_text_to_roundoff(
            (folder / name).read_text(),
            text,
            f"bench/models/{folder.name}/{name} drifted from the importer; regenerate with "
            f"`cdrpm-bench import-caspr bench/models/{folder.name}/caspr "
            f"--out bench/models/{folder.name} --force`",
        )


@pytest.mark.parametrize("folder", IMPORTED, ids=lambda p: p.name)
def test_model_loads_in_mujoco_and_pinocchio(folder: Path) -> None:
    robot, _ = _robot(folder)
    xml = folder / f"{folder.name}.xml"
    messages: list[str] = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(messages.append)
    try:
        model = mujoco.MjModel.from_xml_path(str(folder / "scene.xml"))
        data = mujoco.MjData(model)
        mujoco.mj_resetDataKeyframe(model, data, 0)
        mujoco.mj_step(model, data, 1000)  # 0.1 s at the file's 1e-4 s step
    finally:
        mujoco.set_mju_user_warning(previous)
    assert not np.any(warning_counts(data))
    assert messages == []
    assert np.all(np.isfinite(data.qpos))
    pmodel = build_model(xml.read_text())
    assert pmodel.nq == 7
    assert pmodel.nv == 6
    assert pmodel.inertias[1].mass == robot.mass
    np.testing.assert_array_equal(pmodel.inertias[1].inertia, robot.inertia)


def _poses(robot: Robot, workspace: dict[str, list[float]], seed: int) -> list[np.ndarray]:
    """Home and ten seeded poses uniform in the workspace box (positions of G, XYZ Euler)."""
    rng = np.random.default_rng(seed)
    lo, hi = np.array(workspace["position_min"]), np.array(workspace["position_max"])
    elo, ehi = np.array(workspace["euler_min"]), np.array(workspace["euler_max"])
    states = [make_state(robot.home_position, matrix_to_quat(robot.home_rotation), ZERO, ZERO)]
    for _ in range(POSES):
        rot = Rotation.from_euler("XYZ", rng.uniform(elo, ehi)).as_matrix()
        states.append(make_state(rng.uniform(lo, hi), matrix_to_quat(rot), ZERO, ZERO))
    return states


@pytest.mark.parametrize(
    "folder", [*IMPORTED, PULLEY_SET], ids=lambda p: p.relative_to(MODELS).as_posix()
)
def test_three_engines_agree_on_lengths_and_jacobian(folder: Path) -> None:
    robot, workspace = _robot(folder)
    mj, pn = MujocoEngine(robot, GRAVITY), PinocchioEngine(robot, GRAVITY)
    for k, y in enumerate(_poses(robot, workspace, seed=len(folder.name))):
        rot = Rotation.from_quat(np.r_[y[4:7], y[3]]).as_matrix()
        want_l, want_j = robot.cable_lengths(y[:3], rot), robot.jacobian(y[:3], rot)
        for engine in (mj, pn):
            engine.reset(0.0, y)
            np.testing.assert_allclose(
                engine.cable_lengths(), want_l, rtol=0, atol=ROUNDOFF, err_msg=f"pose {k}"
            )
            np.testing.assert_allclose(
                engine.jacobian(), want_j, rtol=0, atol=ROUNDOFF, err_msg=f"pose {k}"
            )


def test_library_scenarios_are_the_generators_output() -> None:
    """Every model folder with a robot.toml has its generated scenarios, unchanged, and
    nothing else (the library holds its suite's checks of LIBRARY_CHECKS)."""
    from bench.robots.library import LIBRARY_ROOT, library_folders, library_scenarios

    folders = library_folders()
    assert {p.name for p in IMPORTED} <= {p.name for p in folders}
    for folder in folders:
        texts = library_scenarios(folder)
        assert sorted(texts) == sorted(p.name for p in (LIBRARY_ROOT / folder.name).iterdir())
        for name, text in texts.items():
            path = LIBRARY_ROOT / folder.name / name
            assert_same_text_to_roundoff(
                path.read_text(), text, f"{path} drifted; run `python -m bench.robots.library`"
            )


@pytest.mark.slow
@pytest.mark.parametrize("folder", IMPORTED, ids=lambda p: p.name)
def test_library_scenarios_pass_on_three_engines(folder: Path, tmp_path: Path) -> None:
    """Static balance, free vibration and the PD circle of each robot pass their comparisons
    on the three engines, and its two workspaces find no disagreement between the capacity
    margin and the LP (about 8 s of CPU per robot)."""
    from bench.robots.library import LIBRARY_ROOT
    from bench.runner.run import run_scenario
    from bench.scenario import load_scenario

    paths = sorted((LIBRARY_ROOT / folder.name).glob("*.toml"))
    assert len(paths) == 5
    for path in paths:
        scenario = load_scenario(path)
        summary = run_scenario(scenario, tmp_path)
        if scenario.kind == "workspace":  # no engine: the two methods, pose by pose
            assert summary["disagreements"] == 0, (scenario.id, summary["agreement"])
        else:
            assert scenario.engines == ("reference", "mujoco", "pinocchio")
        assert summary["passed"], (scenario.id, summary.get("comparisons"))


def test_carocas_pulley_set_imports_with_its_pulleys_and_its_other_sets_too() -> None:
    """CAROCA ships three cable sets: ``with_rotating_pulleys`` (a swivelling pulley per cable,
    R = 45 mm) imports into ``bench/models/caroca/with_rotating_pulleys/`` with the robot's
    pulleys CASPR's own, and MuJoCo's tendons wrap them to the model's lengths at home;
    ``gazebo_sim`` (two cables per frame anchor) imports."""
    from bench.robots.caspr import read_model

    source = MODELS / "caroca" / "caspr"
    folder = PULLEY_SET
    model = read_model(source, "with_rotating_pulleys")
    imported = build(source, "with_rotating_pulleys")
    for name, text in imported.files.items():
        assert_same_text_to_roundoff(
            (folder / name).read_text(),
            text,
            f"{folder.relative_to(ROOT)}/{name} drifted from the importer; regenerate with "
            "`cdrpm-bench import-caspr bench/models/caroca/caspr --out "
            "bench/models/caroca/with_rotating_pulleys --cable-set with_rotating_pulleys --force`",
        )
    robot, _ = _robot(folder)
    assert robot.pulleys is not None
    for i, cable in enumerate(model.cables):
        assert cable.pulley is not None
        assert np.array_equal(robot.pulleys.fixed_location[i], cable.pulley.fixed_location)
        assert np.array_equal(robot.pulleys.cable_entry_vector[i], [0.0, 0.0, 1.0])
        assert robot.pulleys.pulley_radius[i] == cable.pulley.radius == 0.045
    mj = mujoco.MjModel.from_xml_path(str(folder / "scene.xml"))
    data = mujoco.MjData(mj)
    mujoco.mj_resetDataKeyframe(mj, data, 0)
    mujoco.mj_forward(mj, data)
    lengths = robot.cable_lengths(robot.home_position, robot.home_rotation)
    got = data.ten_length - mjcf.entry_lengths(robot)
    assert np.max(np.abs(got - lengths)) < 1e-9
    # over the pulleys the cables are longer than from the fixed points: wraps of ~0.7 pi
    straight = np.linalg.norm(
        robot.home_position + robot.platform_anchors - robot.frame_anchors, axis=1
    )
    assert np.all(lengths - straight > 0.01)
    gazebo = build(source, "gazebo_sim")
    assert gazebo.warnings == ()
    assert mujoco.MjModel.from_xml_string(gazebo.files["caroca.xml"]).ntendon == 8
