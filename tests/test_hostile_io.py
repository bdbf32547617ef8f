"""Hostile names, XML, paths and outputs, through the installed ``cdrpm-bench``: robot names
held to their character set, every XML file written well-formed (checked by expat, which
refuses ``--`` in a comment), robot.toml strings escaped, output folders checked before
anything is written, CASPR files read as regular input files without entities; and the
command cases of the bad-input catalogue (tests/bad_inputs.py, COMMAND_CASES)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
import pytest
from bad_inputs import CASPR_SOURCE, COMMAND_CASES, UNPRIVILEGED, CommandCase, changed
from console import in_process
from test_failures import tree

import bench.robots.mjcf as mjcf
from bench.robots.caspr.convert import Workspace
from bench.robots.caspr.write import preset_robot_toml, robot_file
from bench.robots.names import NAME_MAX, name_problem
from cdrpm_ref import CdrpmError, Robot
from cdrpm_ref.elasticity.law import ElasticCables

ROOT = Path(__file__).resolve().parents[1]
CLI = Path(sys.executable).parent / "cdrpm-bench"
SHIPPED_XML = sorted((ROOT / "bench" / "models").rglob("*.xml"))
#: Names the rule admits that a careless writer would still get wrong.
LEGAL = ["a-b", "KNTU-CDRPM.v2", "_", "x.y-z_0", "0", "a.-b", "r" * NAME_MAX]
#: Names the rule refuses.
ILLEGAL = [
    "",
    "../../x",
    "/abs/x",
    "a-->b",
    "a--b",
    "a\nb",
    'a"b',
    "a'b",
    "a<b",
    "a&b",
    "a b",
    ".hidden",
    "-x",
    "x-",
    "x.",
    "rob\u00f6t",
    "a/b",
    "a\\b",
    "r" * (NAME_MAX + 1),
]
#: Robot names no loader lets through, but which the generator must still write safely.
UNCHECKED = ["a-->b", "x--y-", "<&\"'>", "line\nbreak\x00\x7f", "--"]
NO_DAC = "-dac_override,-dac_read_search"


def cdrpm(
    *args: str, cwd: Path | None = None, unprivileged: bool = False
) -> subprocess.CompletedProcess[str]:
    """``cdrpm-bench ARGS`` through the console script (a hang fails after 300 s)."""
    prefix: list[str] = []
    if unprivileged and os.geteuid() == 0:
        if shutil.which("setpriv") is None:
            pytest.skip("setpriv is needed to drop root's file-access capabilities")
        prefix = ["setpriv", f"--inh-caps={NO_DAC}", f"--bounding-set={NO_DAC}"]
    return subprocess.run(
        [*prefix, str(CLI), *args], capture_output=True, text=True, timeout=300, cwd=cwd
    )


def one_line(proc: subprocess.CompletedProcess[str]) -> str:
    """The single stderr line of a refusal with exit status 2."""
    lines = proc.stderr.splitlines()
    assert proc.returncode == 2, proc.stderr
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("cdrpm-bench: "), lines[0]
    assert "Traceback" not in proc.stderr
    return lines[0]


def strict_xml(text: str) -> ET.Element:
    """Parse with expat (ElementTree), which refuses what is not well-formed XML."""
    return ET.fromstring(text)


# ---------------------------------------------------------------------- the name rule
@pytest.mark.parametrize("name", LEGAL)
def test_legal_names_are_accepted(name: str) -> None:
    assert name_problem(name) is None


@pytest.mark.parametrize("name", ILLEGAL, ids=repr)
def test_illegal_names_are_refused(name: str) -> None:
    problem = name_problem(name)
    assert problem is not None
    assert "\n" not in problem  # a message of one line, whatever the name holds


def test_the_rule_is_documented() -> None:
    text = (ROOT / "docs" / "scenarios.md").read_text()
    assert "### Robot names" in text
    for example in ("../../x", "a--b", "KNTU-CDRPM.v2"):
        assert f"`{example}`" in text
        expected = example == "KNTU-CDRPM.v2"
        assert (name_problem(example) is None) == expected, example


# ------------------------------------------------------------- every XML is well-formed
@pytest.mark.parametrize("path", SHIPPED_XML, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_every_shipped_xml_is_well_formed(path: Path) -> None:
    """The library's MJCF and its CASPR sources (with their external DTD, not loaded)."""
    ET.parse(path)


def test_the_old_scene_header_is_what_expat_refuses() -> None:
    """The check above can fail: a comment with ``--`` in it is not XML."""
    with pytest.raises(ET.ParseError):
        strict_xml("<!-- python -m mujoco.viewer --mjcf=scene.xml -->\n<mujoco/>")


@pytest.mark.parametrize("name", LEGAL)
@pytest.mark.parametrize("elastic", [None, 0.0, 40.0], ids=["rigid", "undamped", "damped"])
def test_generated_xml_is_well_formed_and_loads(name: str, elastic: float | None) -> None:
    robot = Robot.kntu_cdrpm(name=name)
    cables = None if elastic is None else ElasticCables(1e5, elastic)
    lengths = None if cables is None else 0.999 * robot.cable_lengths(np.zeros(3), np.eye(3))
    text = mjcf.robot_mjcf(robot, name, elastic=cables, unstretched_lengths=lengths)
    scene = mjcf.scene_mjcf(robot, name, elastic=cables)
    assert strict_xml(text).get("model") == name
    include = strict_xml(scene).find("include")
    assert include is not None
    assert include.get("file") == f"{name}.xml"
    model = mujoco.MjModel.from_xml_string(scene, {f"{name}.xml": text.encode()})
    assert model.ntendon == robot.n_cables


@pytest.mark.parametrize("label", UNCHECKED, ids=repr)
def test_the_header_comment_is_safe_whatever_the_robots_label(label: str) -> None:
    """A Robot built in Python bears any label; the header comment that shows it stays XML
    (no ``--``, no control character) and the model is the same as under a plain label."""
    robot = Robot.kntu_cdrpm(name=label)
    text = mjcf.robot_mjcf(robot, "model")
    strict_xml(text)
    header = text.split("-->")[0]
    assert "--" not in header[4:]
    plain = mujoco.MjModel.from_xml_string(mjcf.robot_mjcf(Robot.kntu_cdrpm(), "model"))
    model = mujoco.MjModel.from_xml_string(text)
    np.testing.assert_array_equal(model.site_pos, plain.site_pos)
    np.testing.assert_array_equal(model.body_inertia, plain.body_inertia)


@pytest.mark.parametrize("name", ["../x", "a--b", "a b", "a<b"])
def test_the_generator_refuses_a_model_name_that_is_no_robot_name(
    name: str, tmp_path: Path
) -> None:
    robot = Robot.kntu_cdrpm()
    with pytest.raises(CdrpmError, match="name: "):
        mjcf.robot_mjcf(robot, name)
    with pytest.raises(CdrpmError, match="name: "):
        mjcf.scene_mjcf(robot, name)
    with pytest.raises(CdrpmError, match="name: "):
        mjcf.write_model(robot, tmp_path / "m", name)
    assert list(tmp_path.iterdir()) == []


def test_model_names_are_ascii() -> None:
    assert mjcf.model_name("rob\u00f6t-2.v1") == "rob_t_2_v1"
    assert mjcf.model_name("../../") == "robot"


# ------------------------------------------------------------------- robot.toml strings
@pytest.mark.parametrize("label", UNCHECKED, ids=repr)
def test_robot_file_escapes_every_string(label: str) -> None:
    """``robot_file`` writes any name and any header text as TOML that reads back equal."""
    robot = Robot.kntu_cdrpm(name=label)
    box = Workspace(np.zeros(3), np.ones(3), np.full(3, -1.0), np.full(3, 1.0))
    text = robot_file(robot, box, [f"# from {label} and\n[injected]"])
    data = tomllib.loads(text)
    assert data["robot"]["name"] == label
    assert set(data) == {"robot", "workspace"}
    assert text.splitlines()[0].startswith("# from ")


def test_the_preset_robot_file_is_unchanged_by_the_escaping() -> None:
    assert 'name = "kntu_cdrpm_crossed"' in preset_robot_toml().splitlines()


# ------------------------------------------------------------------- the command line
def _named(tmp: Path, name: str) -> Path:
    path = tmp / "named.toml"
    path.write_text(changed("open_loop", {"robot.name": name}))
    return path


@pytest.mark.parametrize("name", ["../../x", "ABSOLUTE"])
def test_mjcf_without_out_refuses_a_name_that_leaves_the_folder(name: str, tmp_path: Path) -> None:
    work = tmp_path / "work"
    work.mkdir()
    name = str(tmp_path / "elsewhere") if name == "ABSOLUTE" else name
    scenario = _named(tmp_path, name)
    before = tree(tmp_path)
    line = one_line(in_process("mjcf", str(scenario), cwd=work))
    assert "named.toml: robot.name" in line
    assert tree(tmp_path) == before


def test_mjcf_without_out_writes_into_mjcf_model_name(tmp_path: Path) -> None:
    scenario = _named(tmp_path, "KNTU-CDRPM.v2")
    done = in_process("mjcf", str(scenario), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    folder = tmp_path / "mjcf" / "KNTU_CDRPM_v2"
    assert sorted(p.name for p in folder.iterdir()) == ["KNTU_CDRPM_v2.xml", "scene.xml"]
    for path in folder.iterdir():
        strict_xml(path.read_text())
    assert mujoco.MjModel.from_xml_path(str(folder / "scene.xml")).nkey == 1


def _caspr_copy(tmp: Path, prefix: str) -> Path:
    folder = tmp / "caspr"
    folder.mkdir()
    for path in sorted(CASPR_SOURCE.iterdir()):
        (folder / path.name.replace("ACROBOT_", f"{prefix}_")).write_bytes(path.read_bytes())
    return folder


def test_a_newline_in_caspr_file_names_injects_no_line(tmp_path: Path) -> None:
    """File names with a line break and TOML syntax import; robot.toml parses back to the
    robot (the header comments stay comments) and the README keeps its heading on one line."""
    prefix = 'ACRO\nname = "evil"\n[x]\nBOT'
    folder = _caspr_copy(tmp_path, prefix)
    out = tmp_path / "out"
    done = in_process("import-caspr", str(folder), "--out", str(out))
    assert done.returncode == 0, done.stderr
    data = tomllib.loads((out / "robot.toml").read_text())
    assert set(data) == {"robot", "workspace"}
    name = data["robot"]["name"]
    assert name == "acro_name____evil___x__bot"
    assert name_problem(name) is None
    lines = (out / "robot.toml").read_text().splitlines()
    assert all(ln.startswith("#") for ln in lines[: lines.index("[robot]")])
    readme = (out / "README.md").read_text().splitlines()
    assert readme[0].startswith("# ACRO")
    assert readme[0].endswith("BOT (MJCF, from CASPR)")
    for path in (out / f"{name}.xml", out / "scene.xml"):
        strict_xml(path.read_text())


def test_import_caspr_replaces_an_earlier_import_only_with_force(tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert in_process("import-caspr", str(CASPR_SOURCE), "--out", str(out)).returncode == 0
    (out / "robot.toml").write_text("# edited by hand\n")
    (out / "notes.txt").write_text("mine\n")
    before = tree(tmp_path)
    line = one_line(in_process("import-caspr", str(CASPR_SOURCE), "--out", str(out)))
    assert f"{out / 'robot.toml'} exists; --force replaces it" in line
    assert tree(tmp_path) == before
    done = cdrpm("import-caspr", str(CASPR_SOURCE), "--out", str(out), "--force")
    assert done.returncode == 0, done.stderr
    shipped = (ROOT / "bench" / "models" / "acrobot" / "robot.toml").read_text()
    assert (out / "robot.toml").read_text() == shipped
    assert (out / "notes.txt").read_text() == "mine\n"  # files it does not write stay
    assert "`--force`" in (ROOT / "README.md").read_text()


def test_perf_refuses_its_out_before_any_measurement(tmp_path: Path) -> None:
    """The benchmark's progress lines (``perf: ...``) would come first: there are none."""
    (tmp_path / "file").write_text("x\n")
    proc = in_process("perf", "--quick", "--out", str(tmp_path / "file"))
    line = one_line(proc)
    assert "file: exists and is not a folder" in line
    assert "perf: " not in proc.stderr


# ------------------------------------------------------------- the catalogue's commands
def test_the_catalogue_has_the_command_cases() -> None:
    assert len(COMMAND_CASES) >= 25
    assert len({c[0] for c in COMMAND_CASES}) == len(COMMAND_CASES), "case ids are unique"
    assert len(UNPRIVILEGED) == 3


def _command_refused(case: CommandCase, tmp_path: Path, through_script: bool) -> None:
    """A command case gives exit 2, one stderr line holding its text, and writes nothing."""
    name, make, expected = case
    args = make(tmp_path)
    before = tree(tmp_path)
    if through_script or name in UNPRIVILEGED:  # dropping root's rights takes a process
        proc = cdrpm(*args, cwd=tmp_path, unprivileged=name in UNPRIVILEGED)
    else:
        proc = in_process(*args, cwd=tmp_path)
    line = one_line(proc)
    assert expected in line, line
    assert tree(tmp_path) == before, "nothing is written for bad input"


@pytest.mark.parametrize("case", COMMAND_CASES, ids=[c[0] for c in COMMAND_CASES])
def test_command_bad_input_exits_2_with_one_line_and_writes_nothing(
    case: CommandCase, tmp_path: Path
) -> None:
    _command_refused(case, tmp_path, through_script=False)


def _command(case: CommandCase, tmp_path: Path) -> str:
    """The command a case runs (``mjcf``, ``report``, ``import-caspr``, ``perf``)."""
    tmp_path.mkdir(parents=True)
    return case[1](tmp_path)[0]


@pytest.mark.parametrize("command", ["mjcf", "report", "import-caspr", "perf"])
def test_each_command_refuses_through_the_console_script(command: str, tmp_path: Path) -> None:
    """The first catalogue case of each command, again through the installed console script."""
    cases = [c for c in COMMAND_CASES if _command(c, tmp_path / "probe" / c[0]) == command]
    assert cases, f"no catalogue case for {command}"
    (tmp_path / "run").mkdir()
    _command_refused(cases[0], tmp_path / "run", through_script=True)
