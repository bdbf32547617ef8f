"""The CASPR importer on hand-made CASPR-format files: each conversion, each refusal, and the
command line (exit 2, one line naming the file and the element, nothing written).

Tolerances: the conversions are a few floating-point operations on numbers of order 1, so the
bound is roundoff, 1e-12 in SI units.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

import bench.robots.caspr.convert as convert
from bench.robots.caspr import CasprError, build, euler_xyz_matrix, import_caspr, read_model
from bench.scenario import ScenarioError, load_scenario
from cdrpm_ref import CdrpmError, Robot

ROOT = Path(__file__).resolve().parents[1]
ROUNDOFF = 1e-12  # [SI units] see the module docstring

#: Eight frame anchors on a 4 x 4 x 3 m box and eight platform points (joint frame) [m]:
#: the crossed pairing of a cube, which holds a platform under gravity.
BASE = [(sx * 2.0, sy * 2.0, 1.5 + sz * 1.5) for sx in (1, -1) for sy in (1, -1) for sz in (1, -1)]
PLATFORM = [(sx * 0.2, sy * 0.2, -sz * 0.1) for sx in (1, -1) for sy in (1, -1) for sz in (1, -1)]


def bodies_xml(
    q_initial: str = "0 0 1 0 0 0",
    com: str = "0 0 0",
    inertia: tuple[str, ...] = ("1.0", "2.0", "2.5", "0", "0", "0"),
    ref: str = "com",
    mass: str = "10",
    link_num: str = "1",
    joint_type: str = "SPATIAL_EULER_XYZ",
    parent_location: str = "0 0 0",
    extra_link: bool = False,
    joint_attrs: str = 'q_min="-1 -1 0.5 -0.5 -0.5 -0.5" q_max="1 1 2 0.5 0.5 0.5"',
) -> str:
    names = ("Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz")
    entries = "".join(f"<{n}>{v}</{n}>" for n, v in zip(names, inertia, strict=True))
    link = f"""
      <link_rigid num="{link_num}" name="test platform">
        <joint type="{joint_type}" q_initial="{q_initial}" {joint_attrs}/>
        <physical>
          <mass>{mass}</mass>
          <com_location>{com}</com_location>
          <end_location>0 0 0</end_location>
          <inertia ref="{ref}">{entries}</inertia>
        </physical>
        <parent><num>0</num><location>{parent_location}</location></parent>
      </link_rigid>"""
    second = link.replace('num="1"', 'num="2"') if extra_link else ""
    return f"""<?xml version="1.0" encoding="utf-8"?>
<bodies_system><links display_range="0 1 0 1 0 1">{link}{second}</links></bodies_system>"""


def cable_xml(
    i: int,
    fmin: float = 0.0,
    fmax: float = 1000.0,
    ref: str = "joint",
    platform: tuple[float, float, float] | None = None,
    base_link: str = "0",
    extra: str = "",
    tag: str = "cable_ideal",
) -> str:
    a, e = BASE[i], PLATFORM[i] if platform is None else platform
    return f"""
    <{tag} name="cable {i + 1}" attachment_reference="{ref}">
      <properties><force_min>{fmin}</force_min><force_max>{fmax}</force_max></properties>
      <attachments>{extra}
        <attachment><link>{base_link}</link><location>{a[0]} {a[1]} {a[2]}</location></attachment>
        <attachment><link>1</link><location>{e[0]} {e[1]} {e[2]}</location></attachment>
      </attachments>
    </{tag}>"""


def cables_xml(sets: dict[str, str], default: str = "original") -> str:
    body = "".join(f'<cable_set id="{k}">{v}</cable_set>' for k, v in sets.items())
    return f'<?xml version="1.0"?>\n<cables default_cable_set="{default}">{body}</cables>'


def plain_set(**kw: object) -> str:
    return "".join(cable_xml(i, **kw) for i in range(8))  # type: ignore[arg-type]


def model_dir(tmp_path: Path, bodies: str, cables: str, prefix: str = "Test_Bot") -> Path:
    folder = tmp_path / "TEST_BOT"
    folder.mkdir(exist_ok=True)
    (folder / f"{prefix}_bodies.xml").write_text(bodies)
    (folder / f"{prefix}_cables.xml").write_text(cables)
    return folder


def cli(*args: str) -> subprocess.CompletedProcess[str]:
    """The installed console script ``cdrpm-bench`` (``python -m bench.cli`` from the
    repository root where the environment has no script), run as a user runs it."""
    script = Path(sys.executable).parent / "cdrpm-bench"
    command = [str(script)] if script.is_file() else [sys.executable, "-m", "bench.cli"]
    return subprocess.run([*command, *args], capture_output=True, text=True, cwd=ROOT, check=False)


# ---------------------------------------------------------------------------- conversions
def test_attachments_move_from_the_joint_to_the_centre_of_mass(tmp_path: Path) -> None:
    """A COM offset c: e_i = r_PA - c, and the cable lengths at home are CASPR's own
    |a_i - (p_joint + R r_PA)| (joint origin at q_initial[0:3] + parent location)."""
    com = np.array([0.05, -0.03, 0.12])
    q = np.array([0.1, -0.2, 1.1, 0.2, -0.1, 0.3])
    parent = np.array([0.0, 0.1, 0.05])
    folder = model_dir(
        tmp_path,
        bodies_xml(
            q_initial=" ".join(map(str, q)),
            com=" ".join(map(str, com)),
            parent_location=" ".join(map(str, parent)),
        ),
        cables_xml({"original": plain_set()}),
    )
    robot = convert(read_model(folder)).robot
    np.testing.assert_allclose(robot.platform_anchors, np.array(PLATFORM) - com, atol=ROUNDOFF)
    np.testing.assert_array_equal(robot.frame_anchors, np.array(BASE))  # frame A unchanged
    rot = euler_xyz_matrix(q[3:6])
    joint_origin = parent + q[:3]
    caspr_lengths = np.linalg.norm(
        np.array(BASE) - (joint_origin + np.array(PLATFORM) @ rot.T), axis=1
    )
    lengths = robot.cable_lengths(robot.home_position, robot.home_rotation)
    np.testing.assert_allclose(lengths, caspr_lengths, atol=ROUNDOFF)
    np.testing.assert_allclose(robot.home_position, joint_origin + rot @ com, atol=ROUNDOFF)


def test_attachment_reference_com_is_kept(tmp_path: Path) -> None:
    com = "0.05 0.0 0.1"
    folder = model_dir(
        tmp_path, bodies_xml(com=com), cables_xml({"original": plain_set(ref="com")})
    )
    robot = convert(read_model(folder)).robot
    np.testing.assert_array_equal(robot.platform_anchors, np.array(PLATFORM))


def test_euler_angles_are_intrinsic_xyz() -> None:
    """A quarter turn about z takes the link's x axis to the base's y axis; and alpha = beta
    = pi/2 takes z to x (intrinsic Rx Ry: Ry first on the vector), where extrinsic x-then-y
    would give -y."""
    ez, ex, ey = np.eye(3)[2], np.eye(3)[0], np.eye(3)[1]
    np.testing.assert_allclose(euler_xyz_matrix([0, 0, np.pi / 2]) @ ex, ey, atol=ROUNDOFF)
    np.testing.assert_allclose(euler_xyz_matrix([np.pi / 2, np.pi / 2, 0]) @ ez, ex, atol=ROUNDOFF)
    # CASPR's RevoluteX: [1 0 0; 0 c -s; 0 s c], a positive turn about x takes y to z
    np.testing.assert_allclose(euler_xyz_matrix([np.pi / 2, 0, 0]) @ ey, ez, atol=ROUNDOFF)


def test_rotated_q_initial_gives_the_home_orientation(tmp_path: Path) -> None:
    folder = model_dir(
        tmp_path,
        bodies_xml(q_initial=f"0 0 1 {np.pi / 2!r} {np.pi / 2!r} 0"),
        cables_xml({"original": plain_set()}),
    )
    robot = convert(read_model(folder)).robot
    np.testing.assert_allclose(robot.home_rotation @ np.eye(3)[2], np.eye(3)[0], atol=ROUNDOFF)
    out = tmp_path / "out"
    import_caspr(folder, out)
    model = mujoco.MjModel.from_xml_path(str(out / "scene.xml"))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.xmat[1].reshape(3, 3), robot.home_rotation, atol=ROUNDOFF)


def test_products_of_inertia_keep_caspr_sign(tmp_path: Path) -> None:
    """CASPR's Ixy, Ixz, Iyz are tensor entries: they land unchanged off the diagonal, and in
    MuJoCo's ``fullinertia`` (same order convention)."""
    entries = ("2.0", "2.5", "3.0", "-0.3", "0.2", "-0.1")
    folder = model_dir(tmp_path, bodies_xml(inertia=entries), cables_xml({"original": plain_set()}))
    robot = convert(read_model(folder)).robot
    want = np.array([[2.0, -0.3, 0.2], [-0.3, 2.5, -0.1], [0.2, -0.1, 3.0]])
    np.testing.assert_array_equal(robot.inertia, want)
    assert 'fullinertia="2 2.5 3 -0.3 0.2 -0.1"' in build(folder).files["test_bot.xml"]


def test_inertia_about_the_joint_moves_to_the_com(tmp_path: Path) -> None:
    """``ref="joint"``: I_G = I_O - m (|c|^2 1 - c c^T) (CASPR's BodyModelRigid)."""
    com = np.array([0.1, 0.0, 0.2])
    folder = model_dir(
        tmp_path,
        bodies_xml(com="0.1 0 0.2", ref="joint", inertia=("3", "3.5", "3.2", "0", "-0.2", "0")),
        cables_xml({"original": plain_set()}),
    )
    robot = convert(read_model(folder)).robot
    i_o = np.array([[3.0, 0.0, -0.2], [0.0, 3.5, 0.0], [-0.2, 0.0, 3.2]])
    want = i_o - 10.0 * (com @ com * np.eye(3) - np.outer(com, com))
    np.testing.assert_allclose(robot.inertia, want, atol=ROUNDOFF)


def test_per_cable_limits_reach_the_robot_and_mujoco(tmp_path: Path) -> None:
    sets = "".join(cable_xml(i, fmin=5.0 * i, fmax=500.0 + 100 * i) for i in range(8))
    folder = model_dir(tmp_path, bodies_xml(), cables_xml({"original": sets}))
    robot = convert(read_model(folder)).robot
    np.testing.assert_array_equal(robot.tension_min, 5.0 * np.arange(8))
    np.testing.assert_array_equal(robot.tension_max, 500.0 + 100 * np.arange(8))
    assert not robot.tension_min.flags.writeable
    model = mujoco.MjModel.from_xml_string(build(folder).files["test_bot.xml"])
    np.testing.assert_array_equal(
        model.actuator_ctrlrange, np.column_stack([robot.tension_min, robot.tension_max])
    )
    assert np.all(model.actuator_ctrllimited)


def test_two_cable_sets_default_and_chosen(tmp_path: Path) -> None:
    other = "".join(cable_xml(i, fmax=700.0, platform=(0.3, 0.0, 0.0)) for i in range(4))
    other += "".join(cable_xml(i, fmax=700.0) for i in range(4, 8))
    folder = model_dir(
        tmp_path, bodies_xml(), cables_xml({"first": plain_set(), "second": other}, "first")
    )
    default = read_model(folder)
    assert default.cable_set == "first"
    assert default.cable_sets == ("first", "second")
    chosen = read_model(folder, "second")
    assert chosen.cable_set == "second"
    assert chosen.cables[0].platform.tolist() == [0.3, 0.0, 0.0]
    assert convert(chosen).robot.tension_max[0] == 700.0


def test_home_balance_is_reported_not_refused(tmp_path: Path) -> None:
    """Limits too low for the weight: imported, with a warning and a README that says so."""
    weak = plain_set(fmax=1.0)  # 8 N in all for 98 N of weight
    folder = model_dir(tmp_path, bodies_xml(), cables_xml({"original": weak}))
    imported = build(folder)
    assert any("cannot hold" in w for w in imported.warnings)
    assert "not held" in imported.files["README.md"]
    assert build(model_dir(tmp_path, bodies_xml(), cables_xml({"original": plain_set()})))


def test_six_cables_accepted_at_rank_six_refused_below() -> None:
    """A suspended six-cable robot (a Stewart-like crane) has rank 6 at home and is built;
    six cables meeting at one platform point have rank 3 and are refused."""
    angles = np.arange(6) * np.pi / 3
    top = np.column_stack([2 * np.cos(angles), 2 * np.sin(angles), np.full(6, 3.0)])
    turned = angles + np.pi / 3 * np.array([1, -1, 1, -1, 1, -1]) * 0.5
    plat = np.column_stack([0.3 * np.cos(turned), 0.3 * np.sin(turned), np.zeros(6)])
    robot = Robot(top, plat, 10.0, np.array([1.0, 1.0, 1.5]), tension_max=1000.0)
    assert robot.n_cables == 6
    with pytest.raises(CdrpmError, match="rank < 6"):
        Robot(top, np.zeros((6, 3)), 10.0, np.array([1.0, 1.0, 1.5]))
    with pytest.raises(CdrpmError, match="at least 6"):
        Robot(top[:5], plat[:5], 10.0, np.array([1.0, 1.0, 1.5]))


# ---------------------------------------------------------------------------------- refusals
@pytest.mark.parametrize(
    ("bodies", "cables", "file", "element"),
    [
        (
            bodies_xml(),
            cables_xml({"original": plain_set(extra="<base_rotating_pulley/>")}),
            "cables",
            "<base_rotating_pulley>",
        ),
        (
            bodies_xml(),
            cables_xml({"original": plain_set(tag="cable_vsd")}),
            "cables",
            "<cable_vsd>",
        ),
        (
            bodies_xml(joint_type="SPATIAL_QUATERNION"),
            cables_xml({"original": plain_set()}),
            "bodies",
            "<joint> type",
        ),
        (
            bodies_xml(extra_link=True),
            cables_xml({"original": plain_set()}),
            "bodies",
            "2 moving links",
        ),
        (bodies_xml(joint_attrs=""), cables_xml({"original": plain_set()}), "bodies", None),
    ],
    ids=[
        "pulley without its fields",
        "cable type",
        "joint type",
        "two links",
        "no bounds (accepted)",
    ],
)
def test_unsupported_elements_are_refused_by_name(
    tmp_path: Path, bodies: str, cables: str, file: str, element: str | None
) -> None:
    folder = model_dir(tmp_path, bodies, cables)
    if element is None:
        assert read_model(folder).link.q_min is None  # optional in CASPR: the anchor box
        return
    with pytest.raises(CasprError) as info:
        read_model(folder)
    message = str(info.value)
    assert f"Test_Bot_{file}.xml" in message
    assert element in message
    assert "\n" not in message


MALFORMED = {
    "missing files": (None, None, "_bodies.xml"),
    "missing attribute": (
        bodies_xml().replace('q_initial="0 0 1 0 0 0" ', ""),
        cables_xml({"original": plain_set()}),
        "q_initial",
    ),
    "non-number": (bodies_xml(mass="heavy"), cables_xml({"original": plain_set()}), "<mass>"),
    "link number": (bodies_xml(), cables_xml({"original": plain_set(base_link="2")}), "<link>"),
    "two moving links": (
        bodies_xml(extra_link=True),
        cables_xml({"original": plain_set()}),
        "<link_rigid>",
    ),
    "no such cable set": (bodies_xml(), cables_xml({"original": plain_set()}, "other"), "other"),
}


@pytest.mark.parametrize("case", list(MALFORMED))
def test_malformed_files_exit_2_and_write_nothing(tmp_path: Path, case: str) -> None:
    bodies, cables, needle = MALFORMED[case]
    if bodies is None:
        folder = tmp_path / "EMPTY"
        folder.mkdir()
    else:
        assert cables is not None
        folder = model_dir(tmp_path, bodies, cables)
    out = tmp_path / "out"
    done = cli("import-caspr", str(folder), "--out", str(out))
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert needle in lines[0], done.stderr
    assert str(folder.name) in lines[0]
    assert not out.exists()


def test_console_script_imports_and_a_scenario_uses_the_robot(tmp_path: Path) -> None:
    folder = model_dir(tmp_path, bodies_xml(com="0 0 0.1"), cables_xml({"original": plain_set()}))
    (folder / "LICENSE").write_text("a licence\n")
    out = tmp_path / "models" / "test_bot"
    done = cli("import-caspr", str(folder), "--out", str(out), "--cable-set", "original")
    assert done.returncode == 0, done.stderr
    names = sorted(p.name for p in out.iterdir())
    assert names == ["LICENSE", "README.md", "robot.toml", "scene.xml", "test_bot.xml"]
    assert (out / "LICENSE").read_text() == "a licence\n"
    assert mujoco.MjModel.from_xml_path(str(out / "scene.xml")).nkey == 1
    # the files equal the importer's in-memory output (deterministic)
    for name, text in build(folder).files.items():
        assert (out / name).read_text() == text
    scenario = tmp_path / "scenarios" / "hold.toml"
    scenario.parent.mkdir()
    scenario.write_text(
        'kind = "open_loop"\ndescription = "hold"\n[robot]\nfile = "../models/test_bot/'
        'robot.toml"\ncable_density = 0.002\n[time]\nduration = 0.01\n[open_loop]\n'
        "tensions = [50.0, 50.0, 50.0, 50.0, 50.0, 50.0, 50.0, 50.0]\n"
    )
    s = load_scenario(scenario)
    robot = convert(read_model(folder)).robot
    assert s.robot.cable_density == 0.002  # the override
    np.testing.assert_array_equal(s.robot.platform_anchors, robot.platform_anchors)
    np.testing.assert_array_equal(s.position, robot.home_position)  # the default start
    # an absolute path works too; a missing one names the key
    text = scenario.read_text().replace("../models", str(tmp_path / "models"))
    scenario.write_text(text)
    assert load_scenario(scenario).robot.mass == robot.mass
    scenario.write_text(text.replace("test_bot/robot.toml", "nope/robot.toml"))
    with pytest.raises(ScenarioError, match="robot.file"):
        load_scenario(scenario)
    # an override that breaks the robot names the scenario file and the key
    scenario.write_text(text.replace("cable_density = 0.002", "tension_max = 0.0"))
    with pytest.raises(ScenarioError, match=r"hold.toml: robot.tension_max"):
        load_scenario(scenario)


def test_import_caspr_function_returns_paths(tmp_path: Path) -> None:
    folder = model_dir(tmp_path, bodies_xml(), cables_xml({"original": plain_set()}))
    paths, warnings = import_caspr(folder, tmp_path / "o")
    assert {p.name for p in paths} >= {"robot.toml", "README.md"}
    assert any("LICENSE" in w for w in warnings)


def test_mjcf_command_writes_a_scenarios_robot(tmp_path: Path) -> None:
    scenario = ROOT / "bench" / "scenarios" / "open_loop" / "six_dof.toml"
    done = cli("mjcf", str(scenario), "--out", str(tmp_path / "m"))
    assert done.returncode == 0, done.stderr
    s = load_scenario(scenario)
    xml = tmp_path / "m" / f"{s.robot.name}.xml"
    model = mujoco.MjModel.from_xml_path(str(tmp_path / "m" / "scene.xml"))
    assert model.ntendon == s.robot.n_cables
    assert xml.is_file()
    bad = cli("mjcf", str(tmp_path / "none.toml"))
    assert bad.returncode == 2
    assert len(bad.stderr.strip().splitlines()) == 1


def test_a_suspended_six_cable_model_imports_with_its_balance(tmp_path: Path) -> None:
    """Six cables from above (a crane): rank 6 at home, imported; the balance under gravity
    is computed, and with these limits the platform hangs held."""
    angles = np.arange(6) * np.pi / 3
    turned = angles + np.pi / 6 * np.array([1, -1, 1, -1, 1, -1])
    top = np.column_stack([2 * np.cos(angles), 2 * np.sin(angles), np.full(6, 3.0)])
    plat = np.column_stack([0.3 * np.cos(turned), 0.3 * np.sin(turned), np.zeros(6)])
    cables = ""
    for i in range(6):
        a, e = (" ".join(map(repr, v.tolist())) for v in (top[i], plat[i]))
        cables += f"""
    <cable_ideal name="{i}" attachment_reference="com">
      <properties><force_min>1</force_min><force_max>500</force_max></properties>
      <attachments>
        <attachment><link>0</link><location>{a}</location></attachment>
        <attachment><link>1</link><location>{e}</location></attachment>
      </attachments>
    </cable_ideal>"""
    folder = model_dir(
        tmp_path, bodies_xml(q_initial="0 0 1.5 0 0 0"), cables_xml({"s": cables}, "s")
    )
    conv = convert(read_model(folder))
    assert conv.robot.n_cables == 6
    assert conv.balance.held
    assert conv.balance.margin > 0
    tau = conv.balance.tensions
    W = conv.robot.structure_matrix(conv.robot.home_position, conv.robot.home_rotation)
    # six cables, rank 6: the tensions are the unique solution of W tau = [0, 0, m g, 0, 0, 0]
    # (98.1 N of weight; roundoff of the solve, 1e-9 N)
    np.testing.assert_allclose(W @ tau, [0, 0, 10 * 9.81, 0, 0, 0], atol=1e-9)
    assert "Held" in build(folder).files["README.md"]
