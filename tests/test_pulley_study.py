"""The pulleys kind: its lengths on a wrap known in closed form, its forward-kinematics solves,
a short study through the command line, its report section, and its refusals."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from console import assert_run_refused, in_process

from bench.cases import pulleys as ps
from bench.report.load import collect
from bench.report.page import Report
from bench.report.sections.pulleys import pulleys as pulley_section
from bench.scenario import SCENARIO_ROOT, load_scenario
from cdrpm_ref import Robot
from cdrpm_ref.rigid.pulley import Pulleys

KNTU = SCENARIO_ROOT / "pulleys" / "kntu_2cm.toml"
CLI = Path(sys.executable).parent / "cdrpm-bench"


def _quarter_wrap_robot(radius: float) -> tuple[Robot, np.ndarray]:
    """The KNTU preset with, for every cable, a pulley whose cable arrives downwards into F
    and leaves horizontally towards its anchor at home: a quarter turn, ``R pi / 2 + d``
    against the straight ``sqrt((R + d)^2 + R^2)`` (d the free segment). Returns the robot and
    the free segments d [m]."""
    base = Robot.kntu_cdrpm("plain")
    e = base.platform_anchors  # home: G at the origin, B aligned with A
    horizontal = base.frame_anchors - e
    horizontal[:, 2] = 0.0
    reach = np.linalg.norm(horizontal, axis=1)
    w = -horizontal / reach[:, None]  # from F towards the anchor, horizontally
    free = reach - radius
    f = e - (radius + free)[:, None] * w + np.array([0.0, 0.0, radius])
    v = np.tile([0.0, 0.0, -1.0], (8, 1))
    return base.replace(pulleys=Pulleys(f, v, radius)), free


def test_lengths_of_a_quarter_wrap_match_the_closed_form() -> None:
    radius = 0.03
    robot, free = _quarter_wrap_robot(radius)
    home = (robot.home_position[None], robot.home_rotation[None])
    pulley_len, point_len, offset = ps.length_differences(robot, *home)
    expected_pulley = radius * math.pi / 2 + free
    expected_point = np.hypot(radius + free, radius)
    assert np.max(np.abs(pulley_len[0] - expected_pulley)) < 1e-12
    assert np.max(np.abs(point_len[0] - expected_point)) < 1e-12
    assert np.max(np.abs(offset - (expected_pulley - expected_point))) < 1e-12
    # the point model is the same robot on straight cables from F
    point = ps.point_model(robot)
    assert point.pulleys is None
    assert np.array_equal(point.frame_anchors, robot.pulleys.fixed_location)  # type: ignore[union-attr]


def test_carocas_point_model_is_its_straight_cable_set() -> None:
    """The shipped CAROCA study's point model is the library's CAROCA (CASPR's original cable
    set, straight cables from the same frame anchors): its point-model figures are that
    robot's."""
    pulley = load_scenario(SCENARIO_ROOT / "pulleys" / "caroca.toml").robot
    straight = load_scenario(SCENARIO_ROOT / "library" / "caroca" / "static_balance.toml").robot
    point = ps.point_model(pulley)
    for name in ("frame_anchors", "platform_anchors", "inertia", "tension_min", "tension_max"):
        assert np.array_equal(getattr(point, name), getattr(straight, name)), name
    assert (point.mass, point.pulleys, straight.pulleys) == (straight.mass, None, None)


@pytest.fixture(scope="module")
def kntu() -> Robot:
    return load_scenario(KNTU).robot


def test_forward_kinematics_meets_lengths_a_pose_has(kntu: Robot) -> None:
    """Driven to the pulley lengths of another pose, the solve finds that pose: the lengths
    are met to 1e-12 m and the error is the distance between the two poses."""
    start, target = np.zeros(3), np.array([0.02, -0.03, 0.01])
    rot = np.eye(3)
    lengths = kntu.geometry(target, rot).length
    row = ps.solve_pose(kntu, lengths, start, rot)
    assert row["mismatch_m"] < 1e-12
    assert abs(row["position_m"] - float(np.linalg.norm(target - start))) < 1e-12
    assert row["orientation_rad"] < 1e-11
    assert row["round_trip_m"] < 1e-12


def test_ignoring_the_pulleys_is_a_least_squares_pose(kntu: Robot) -> None:
    """The point model's lengths fit no pose of the eight cables over pulleys: the solve ends
    at a stationary point of the squared mismatch (normal equations), and the round trip of
    the pulley model's own lengths returns the desired pose."""
    pos, rot = np.array([0.03, 0.05, 0.02]), np.eye(3)
    point_len = ps.point_model(kntu).geometry(pos, rot).length
    row = ps.solve_pose(kntu, point_len, pos, rot)
    assert row["mismatch_m"] > 1e-3  # the wraps' ~5 mm, not absorbed by any pose
    assert row["gradient"] < 1e-5
    assert row["position_m"] > ps.TARGET_POSITION_M
    assert row["round_trip_m"] < 1e-12
    assert row["round_trip_rad"] < 1e-11


def _short(tmp_path: Path, text: str | None = None) -> Path:
    """The shipped KNTU study cut to 1 s, two solves and a 2 x 2 x 2 grid."""
    text = KNTU.read_text() if text is None else text
    text = re.sub(r"(?m)^duration = .*$", "duration = 1.0", text)
    text = re.sub(r"(?m)^sample_dt = .*$", "sample_dt = 0.05", text)
    text = re.sub(r"(?m)^poses = .*$", "poses = 2", text)
    text = re.sub(r"(?m)^orientations = .*$", "orientations = [[0.2, 0.0, 0.0]]", text)
    for axis, span in (("x", "-0.4, 0.4"), ("y", "-0.8, 0.8"), ("z", "-0.4, 0.4")):
        text = re.sub(rf"(?m)^{axis} = .*$", f"{axis} = [{span}, 2]", text)
    path = tmp_path / "study.toml"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def run_out(
    tmp_path_factory: pytest.TempPathFactory,
) -> tuple[subprocess.CompletedProcess[str], Path]:
    tmp = tmp_path_factory.mktemp("pulleys")
    scenario = _short(tmp)
    out = tmp / "out"
    proc = subprocess.run(
        [str(CLI), "run", str(scenario), "--out", str(out)], capture_output=True, text=True
    )
    return proc, out


def test_a_short_study_through_the_command_line(
    run_out: tuple[subprocess.CompletedProcess[str], Path], kntu: Robot
) -> None:
    proc, out = run_out
    assert proc.returncode == 0, proc.stderr
    assert "PASS study" in proc.stdout
    folder = out / "results" / "study"
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["kind"] == "pulleys"
    lengths = summary["lengths"]
    assert lengths["samples"] == 21
    # the stored differences are the models' at the stored samples
    rows = (folder / "lengths.csv").read_text().splitlines()
    assert len(rows) == 22
    diff = np.loadtxt(folder / "lengths.csv", delimiter=",", skiprows=1)[:, 1:]
    assert np.allclose(np.max(np.abs(diff), axis=0), lengths["max_m"], rtol=0, atol=1e-15)
    home = kntu.geometry(kntu.home_position, kntu.home_rotation).length
    point_home = ps.point_model(kntu).geometry(kntu.home_position, kntu.home_rotation).length
    assert np.allclose(lengths["home_offset_m"], home - point_home, rtol=0, atol=1e-15)
    pose = summary["pose_error"]
    assert pose["poses"] == 2
    for variant in ps.VARIANTS:
        assert pose[variant]["round_trip_m"] < 1e-12
        assert pose[variant]["gradient"] < 1e-5
    ws = summary["workspace"]
    assert ws["poses"] == 8
    grid = (folder / "workspace.csv").read_text().splitlines()
    assert len(grid) == 9
    flags = np.loadtxt(folder / "workspace.csv", delimiter=",", skiprows=1)
    header = grid[0].split(",")
    for name, c in ws["criteria"].items():
        pulley = flags[:, header.index(f"pulley_{name}")].astype(bool)
        point = flags[:, header.index(f"point_{name}")].astype(bool)
        assert c["pulley_fraction"] == np.mean(pulley)
        assert c["point_fraction"] == np.mean(point)
        assert (c["only_pulley"], c["only_point"]) == (
            int(np.sum(pulley & ~point)),
            int(np.sum(point & ~pulley)),
        )
        assert len(c["disagreeing"]) == c["only_pulley"] + c["only_point"]
        assert [o["pulley_fraction"] for o in c["by_orientation"]] == [c["pulley_fraction"]]


def test_the_report_section_reads_the_stored_study(
    run_out: tuple[subprocess.CompletedProcess[str], Path],
) -> None:
    _, out = run_out
    summary = json.loads((out / "results" / "study" / "summary.json").read_text())
    section = pulley_section(Report(collect([out])))
    assert section is not None
    tables = [b["table"] if "table" in b else b for b in section.blocks if b["kind"] == "table"]
    assert len(tables) == 3  # the studies, the solves' checks, the workspace per orientation
    row = tables[0]["rows"][0]
    assert row[0]["text"].endswith("(study)")
    assert row[1]["text"] == "0.02 m"
    assert row[8]["text"] == ("yes" if summary["pose_error"]["homed"]["meets_targets"] else "no")
    assert [r[0]["text"] for r in tables[2]["rows"]] == ["study"]  # one orientation
    shown = float(row[6]["text"].replace("−", "-").removesuffix(" m"))
    assert shown == pytest.approx(summary["pose_error"]["homed"]["position_m"], rel=0.01)


#: Anchor 0 of the plain preset (0.1 m from G on each axis) half a metre straight below its
#: pulley's F = (1, 2, 1) m, on the swivel axis: G at (0.9, 1.9, 0.4) m.
ON_AXIS = ("0.9", "1.9", "0.4")


@pytest.mark.parametrize(
    ("edits", "key"),
    [
        ((("poses = 2", "poses = 0"),), "pulleys.poses"),
        ((("pulley_radii = 0.02", "pulley_radii = -0.02"),), "robot.pulley_radii"),
        ((("[pulleys]", "bogus = 1\n[pulleys]"),), "bogus"),
        ((("centre    = [0.0,   0.0,    0.0,", f"centre = [{', '.join(ON_AXIS)},"),), "trajectory"),
        (
            (
                ("orientations = [[0.2, 0.0, 0.0]]", "orientations = [[0.0, 0.0, 0.0]]"),
                ("x = [-0.4, 0.4, 2]", f"x = [{ON_AXIS[0]}, {ON_AXIS[0]}, 1]"),
                ("y = [-0.8, 0.8, 2]", f"y = [{ON_AXIS[1]}, {ON_AXIS[1]}, 1]"),
                ("z = [-0.4, 0.4, 2]", f"z = [{ON_AXIS[2]}, {ON_AXIS[2]}, 1]"),
            ),
            "workspace",
        ),
    ],
)
def test_bad_input_exits_2_naming_file_and_key(
    tmp_path: Path, edits: tuple[tuple[str, str], ...], key: str
) -> None:
    text = _short(tmp_path).read_text()
    for old, new in edits:
        assert old in text
        text = text.replace(old, new)
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    assert_run_refused(bad, tmp_path / "out", key)


def test_a_robot_without_pulleys_is_refused(tmp_path: Path) -> None:
    text = _short(tmp_path).read_text()
    text = re.sub(r"(?ms)^pulley_fixed_locations = \[.*?^\]\n", "", text)
    text = re.sub(r"(?ms)^pulley_entry_vectors = \[.*?^\]\n", "", text)
    text = re.sub(r"(?m)^pulley_radii = .*\n", "", text)
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    proc = in_process("run", str(bad), "--out", str(tmp_path / "out"))
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert "bad.toml" in proc.stderr
    assert "robot.pulley_fixed_locations" in proc.stderr
    assert not (tmp_path / "out").exists()


def test_no_pulley_study_no_section() -> None:
    report = Report(collect([SCENARIO_ROOT.parents[1] / "reports" / "results" / "pd.six_dof"]))
    assert pulley_section(report) is None
    assert any("pulleys" in a for a in report.absent)
