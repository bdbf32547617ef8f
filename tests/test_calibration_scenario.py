"""The calibration kind: its measurements file, MuJoCo's readings against the reference
model's, a shipped simulated study through the command line, its report section, and a
user's measured data through the same reader."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from bad_inputs import calibration_rows
from console import in_process

from bench.cases.calibration import drawing_of, engine_readings, simulate
from bench.cases.options import RunOptions
from bench.report.load import collect
from bench.report.page import Report
from bench.report.sections.calibration import calibration
from bench.report.sections.verdicts import verdicts
from bench.scenario import SCENARIO_ROOT, ScenarioError, load_scenario
from bench.scenario.calibration import measurements_csv, read_measurements
from cdrpm_ref import Robot
from cdrpm_ref.calibration import (
    box_poses,
    built_parameters,
    gauge_coordinates,
    in_datum,
    predicted_readings,
)

EXTERNAL = SCENARIO_ROOT / "calibration" / "kntu_external.toml"
SELF = SCENARIO_ROOT / "calibration" / "kntu_self.toml"


def _robot() -> Robot:
    return Robot.kntu_cdrpm(pairing="crossed")


def test_measurements_round_trip_exactly(tmp_path: Path) -> None:
    """What measurements_csv writes, read_measurements reads back bit for bit, with the pose
    columns and without them."""
    robot = _robot()
    built = built_parameters(drawing_of(robot), 5e-3, 2e-3, (-0.05, 0.05), seed=3)
    pos, quat = box_poses(9, np.array([-0.4] * 3), np.array([0.4] * 3), 0.4, seed=4)
    readings = predicted_readings(built, pos, quat)
    path = tmp_path / "m.csv"
    path.write_text(measurements_csv(readings, pos, quat))
    data = read_measurements(path, "m.csv", 8, True)
    assert data.positions is not None
    assert data.quaternions is not None
    assert np.array_equal(data.readings, readings)
    assert np.array_equal(data.positions, pos)
    # renormalised on reading: a division by a norm 1 within roundoff
    assert np.allclose(data.quaternions, quat, rtol=0, atol=1e-15)
    path.write_text(measurements_csv(readings, None, None))
    bare = read_measurements(path, "m.csv", 8, False)
    assert bare.positions is None
    assert np.array_equal(bare.readings, readings)
    with pytest.raises(ScenarioError, match="column 'x': missing"):
        read_measurements(path, "m.csv", 8, True)


def test_mujoco_readings_are_the_reference_models() -> None:
    """MuJoCo's tendon lengths of a built robot (its own site positions) plus the offsets
    equal the core's predicted readings to 1e-9 m at 30 poses over the box."""
    robot = _robot()
    built = built_parameters(drawing_of(robot), 5e-3, 2e-3, (-0.05, 0.05), seed=1)
    pos, quat = box_poses(30, np.array([-0.5, -1.0, -0.5]), np.array([0.5, 1.0, 0.5]), 0.5, 2)
    mj = engine_readings("mujoco", robot, built, pos, quat)
    core = predicted_readings(built, pos, quat)
    assert np.max(np.abs(mj - core)) < 1e-9
    # the offsets are in the readings, not lost: the drawing's lengths differ by centimetres
    assert np.max(np.abs(mj - predicted_readings(drawing_of(robot), pos, quat))) > 1e-2


def test_in_datum_is_a_rigid_motion_onto_the_datum() -> None:
    """The truth in the datum's frame holds the drawing's values at the held coordinates and
    keeps every distance between frame anchors (a rigid motion)."""
    robot = _robot()
    drawing = drawing_of(robot)
    built = built_parameters(drawing, 5e-3, 0.0, (-0.05, 0.05), seed=2)
    groups = ("frame_anchors", "offsets")
    moved, motions = in_datum(built, drawing, groups)
    for g, i, a in gauge_coordinates(drawing, groups):
        assert abs(moved.group(g)[i, a] - drawing.group(g)[i, a]) < 1e-14
    d0 = np.linalg.norm(built.frame_anchors[:, None] - built.frame_anchors[None], axis=-1)
    d1 = np.linalg.norm(moved.frame_anchors[:, None] - moved.frame_anchors[None], axis=-1)
    assert np.max(np.abs(d1 - d0)) < 1e-14
    rot, _ = motions["frame_anchors"]
    assert np.allclose(rot @ rot.T, np.eye(3), atol=1e-14)
    assert np.array_equal(moved.offsets, built.offsets)


@pytest.fixture(scope="module")
def external_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, Path]:
    """The shipped external study run by ``cdrpm-bench run`` as ``main`` in this process (no
    process boundary is under test: ``run`` and its flags go through the console script in
    ``test_cli.py`` and ``test_package.py``)."""
    out = tmp_path_factory.mktemp("calibration") / "out"
    proc = in_process("run", str(EXTERNAL), "--out", str(out))
    return proc, out / "results" / "calibration.kntu_external"


@pytest.mark.slow
def test_shipped_external_study_through_the_command_line(external_run: tuple[Any, Path]) -> None:
    """Exit 0; every identified coordinate within 5 reported standard deviations of the
    truth; the identified anchors track better than the nominal ones on both engines, which
    agree; the measurements file is the one the summary names."""
    proc, folder = external_run
    assert proc.returncode == 0, proc.stderr
    assert "PASS calibration.kntu_external" in proc.stdout
    summary = json.loads((folder / "summary.json").read_text())
    cal = summary["calibration"]
    assert cal["rank"] == cal["parameters"] == 56
    truth = cal["truth"]
    z = np.abs(np.array(truth["error_m"])) / np.array(cal["std_m"])
    assert np.all(z <= 5.0), z.max()
    assert truth["within_bound"]
    est = np.array(cal["frame_anchors"]) - np.array(truth["frame_anchors"])
    assert np.allclose(est, np.array(truth["errors"]["frame_anchors"], dtype=float), atol=1e-15)
    assert np.array(cal["covariance_m2"]).shape == (56, 56)
    for engine in ("reference", "mujoco"):
        runs = summary["validation"]["engines"][engine]
        for q in ("induced_position_m", "induced_orientation_rad"):
            assert runs["identified"][q] < runs["nominal"][q]
    assert summary["validation"]["mujoco_vs_reference"] < 1e-9
    assert (folder / "measurements.csv").is_file()
    assert (folder / "residuals.csv").is_file()


@pytest.mark.slow
def test_report_section_from_stored_results(external_run: tuple[Any, Path]) -> None:
    """The section reads the stored run: a table per study, the sweep and one figure; the
    verdicts list the study's checks."""
    _, folder = external_run
    sec = calibration(Report(collect([folder])))
    assert sec is not None
    kinds = [b["kind"] for b in sec.blocks]
    assert kinds.count("table") == 3
    assert kinds.count("figure") == 1
    controllers = {
        row[1]["text"] for b in sec.blocks if b["kind"] == "table" for row in b["table"]["rows"]
    }
    assert {"nominal", "identified", "ideal"} <= controllers
    _, detail, _ = verdicts(Report(collect([folder])))
    checks = [r[0]["text"] for r in detail["rows"] if not isinstance(r, dict)]
    assert checks == [
        "largest error of an identified coordinate, in reported std",
        "induced error, identified anchors, reference",
        "induced error, identified anchors, mujoco",
        "MuJoCo vs reference, induced errors",
    ]


def test_no_calibration_no_section(tmp_path: Path) -> None:
    report = Report(collect([SCENARIO_ROOT.parents[1] / "reports" / "results" / "pd.six_dof"]))
    assert calibration(report) is None
    assert any("calibration" in a for a in report.absent)


def test_measured_data_through_the_reader(tmp_path: Path) -> None:
    """A user's file (the drawing's own readings, offsets 0) calibrates to the drawing: the
    identified anchors within 1e-9 m, the residuals at roundoff."""
    rows = calibration_rows(12)
    (tmp_path / "data.csv").write_text("\n".join(",".join(r) for r in rows) + "\n")
    (tmp_path / "cal.toml").write_text(
        'kind = "calibration"\ndescription = "measured"\n[robot]\npreset = "kntu_cdrpm"\n'
        'pairing = "crossed"\n[calibration]\nmethod = "external"\nreading_noise = 1e-5\n'
        'pose_noise = 2e-5\nangle_noise = 2e-5\nmeasurements = "data.csv"\n'
    )
    sc = load_scenario(tmp_path / "cal.toml")
    assert sc.calibration is not None
    assert sc.calibration.data is not None
    assert sc.calibration.groups == ("frame_anchors", "platform_anchors", "offsets")
    assert any(p.name == "data.csv" for p, _ in sc.inputs)
    proc = in_process("run", str(tmp_path / "cal.toml"), "--out", str(tmp_path / "out"))
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "out" / "results" / "cal" / "summary.json").read_text())
    robot = _robot()
    assert (
        np.max(np.abs(np.array(summary["calibration"]["frame_anchors"]) - robot.frame_anchors))
        < 1e-9
    )
    assert summary["calibration"]["residual_rms_m"] < 1e-12
    assert "validation" not in summary


def test_self_study_loads_with_its_datum(tmp_path: Path) -> None:
    """The shipped self-calibration study: frame anchors and offsets, enough poses, and a
    refused simulated self-calibration of the platform anchors."""
    sc = load_scenario(SELF)
    assert sc.calibration is not None
    assert sc.calibration.method == "self"
    assert sc.calibration.groups == ("frame_anchors", "offsets")
    assert sc.calibration.validation is not None
    assert sc.calibration.validation.scenario.time.duration == 4.0
    text = SELF.read_text().replace(
        'identify = ["frame_anchors", "offsets"]',
        'identify = ["frame_anchors", "platform_anchors", "offsets"]',
    )
    (tmp_path / "pd").mkdir()
    (tmp_path / "pd" / "six_dof.toml").write_text(
        (SCENARIO_ROOT / "pd" / "six_dof.toml").read_text()
    )
    (tmp_path / "calibration").mkdir()
    (tmp_path / "calibration" / "self.toml").write_text(text)
    with pytest.raises(ScenarioError, match="calibration.identify: a simulated self-calibration"):
        load_scenario(tmp_path / "calibration" / "self.toml")


def test_greedy_design_is_measured_written_and_read_back(tmp_path: Path) -> None:
    """A greedy design of 12 of 60 candidates: the poses chosen are candidates, the file in
    the results folder holds them, and its readings are the built robot's at the true poses
    within the stated noise (10 um: below 6 sigma over 96 readings)."""
    sc = load_scenario(EXTERNAL)
    study = sc.calibration
    assert study is not None
    assert study.simulate is not None
    sim = dataclasses.replace(study.simulate, design="greedy", poses=12, candidates=60)
    sc = dataclasses.replace(sc, calibration=dataclasses.replace(study, simulate=sim))
    truth, data = simulate(sc, RunOptions(folder=tmp_path))
    assert data.file == tmp_path / "measurements.csv"
    cand, _ = box_poses(60, sim.low, sim.high, sim.max_angle, seed=sim.seed + 1)
    assert all(np.any(np.all(cand == p, axis=1)) for p in truth.positions)
    assert len({tuple(p) for p in truth.positions}) == 12
    noise = data.readings - predicted_readings(truth.built, truth.positions, truth.quaternions)
    assert 1e-6 < np.std(noise) < 3e-5
    assert np.max(np.abs(noise)) < 6e-5
    assert data.positions is not None
    assert 0.0 < np.max(np.abs(data.positions - truth.positions)) < 1.2e-4  # 20 um per axis


def test_self_calibration_of_readings_alone(tmp_path: Path) -> None:
    """Self-calibration of a file without pose columns starts at the drawing's forward
    kinematics of the readings; readings that are the drawing's lengths give back the
    drawing (frame anchors and offsets within 1e-9 m), the residuals at roundoff."""
    rows = calibration_rows(20)
    (tmp_path / "data.csv").write_text("\n".join(",".join(r[7:]) for r in rows) + "\n")
    (tmp_path / "cal.toml").write_text(
        'kind = "calibration"\ndescription = "readings alone"\n[robot]\npreset = "kntu_cdrpm"\n'
        'pairing = "crossed"\n[calibration]\nmethod = "self"\nidentify = ["frame_anchors", '
        '"offsets"]\nreading_noise = 1e-5\nmeasurements = "data.csv"\n'
    )
    sc = load_scenario(tmp_path / "cal.toml")
    assert sc.calibration is not None
    assert sc.calibration.data is not None
    assert sc.calibration.data.positions is None
    proc = in_process("run", str(tmp_path / "cal.toml"), "--out", str(tmp_path / "out"))
    assert proc.returncode == 0, proc.stderr
    cal = json.loads((tmp_path / "out" / "results" / "cal" / "summary.json").read_text())
    cal = cal["calibration"]
    assert cal["gauge"][:3] == ["frame anchor 0 x", "frame anchor 0 y", "frame anchor 0 z"]
    assert np.max(np.abs(np.array(cal["frame_anchors"]) - _robot().frame_anchors)) < 1e-9
    assert np.max(np.abs(cal["length_offsets"])) < 1e-9
    residuals = np.loadtxt(
        tmp_path / "out" / "results" / "cal" / "residuals.csv", delimiter=",", skiprows=1
    )
    assert residuals.shape == (20, 9)
    assert np.max(np.abs(residuals[:, 1:])) < 1e-9


def test_length_offsets_false_measures_geometric_lengths(tmp_path: Path) -> None:
    """With length_offsets = false the offsets are neither drawn nor identified: the built
    robot's offsets are 0 and the readings its lengths; offset_range is then refused."""
    text = EXTERNAL.read_text()
    text = text.replace("length_offsets = true", "length_offsets = false")
    text = text.replace('identify = ["frame_anchors", "platform_anchors", "offsets"]', "")
    (tmp_path / "pd").mkdir()
    (tmp_path / "pd" / "six_dof.toml").write_text(
        (SCENARIO_ROOT / "pd" / "six_dof.toml").read_text()
    )
    (tmp_path / "calibration").mkdir()
    path = tmp_path / "calibration" / "x.toml"
    path.write_text(text)
    with pytest.raises(ScenarioError, match="simulate.offset_range: only with length_offsets"):
        load_scenario(path)
    path.write_text("\n".join(ln for ln in text.splitlines() if not ln.startswith("offset_range")))
    sc = load_scenario(path)
    assert sc.calibration is not None
    assert sc.calibration.groups == ("frame_anchors", "platform_anchors")
    truth, data = simulate(sc, RunOptions(folder=tmp_path))
    assert np.array_equal(truth.built.offsets, np.zeros(8))
    noise = data.readings - predicted_readings(truth.built, truth.positions, truth.quaternions)
    assert np.max(np.abs(noise)) < 6e-5  # the 10 um reading noise alone


def test_a_robot_built_as_drawn_fails_the_criterion(tmp_path: Path) -> None:
    """Built exactly as drawn, the nominal anchors are the truth: the identified ones cannot
    beat them, so the study fails (exit status 1) while its errors stay within 5 std."""
    text = EXTERNAL.read_text()
    for old, new in (
        ("frame_radius = 5e-3", "frame_radius = 0.0"),
        ("platform_radius = 2e-3", "platform_radius = 0.0"),
        ('engines = ["reference", "mujoco"]', 'engines = ["reference"]'),
        ("duration = 4.0", "duration = 0.5"),
        ("sweep_reading_noise = [1e-7, 3e-7, 1e-6, 3e-6, 1e-5]", "sweep_reading_noise = [1e-6]"),
        ("sweep_draws = 8", "sweep_draws = 1"),
    ):
        assert old in text, old
        text = text.replace(old, new)
    (tmp_path / "pd").mkdir()
    (tmp_path / "pd" / "six_dof.toml").write_text(
        (SCENARIO_ROOT / "pd" / "six_dof.toml").read_text()
    )
    (tmp_path / "calibration").mkdir()
    (tmp_path / "calibration" / "as_drawn.toml").write_text(text)
    out = tmp_path / "out"
    proc = in_process("run", str(tmp_path / "calibration" / "as_drawn.toml"), "--out", str(out))
    assert proc.returncode == 1, proc.stderr
    assert proc.stdout.startswith("FAIL as_drawn")
    summary = json.loads((out / "results" / "as_drawn" / "summary.json").read_text())
    assert summary["calibration"]["truth"]["within_bound"]
    nominal = summary["validation"]["engines"]["reference"]["nominal"]
    assert nominal["induced_position_m"] == 0.0
    assert not summary["validation"]["identified_beats_nominal"]
