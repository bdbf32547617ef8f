"""Kinematic calibration over swivelling pulleys: the pulley points are the frame-anchor group
(cdrpm_ref/calibration/model.py), checked against central differences, an exact recovery and
MuJoCo's own wrap of the built robot's tendons."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from calibration_checks import assert_parameter_jacobian
from console import assert_run_refused, in_process

from bench.engines import ENGINES
from cdrpm_ref import CdrpmError, Robot
from cdrpm_ref.calibration import (
    GROUPS,
    KinematicParameters,
    box_poses,
    built_parameters,
    calibrate_external,
    calibrate_self,
    measure,
    predicted_readings,
)
from cdrpm_ref.rigid.pulley import Pulleys

BASE = Robot.kntu_cdrpm("plain", cable_density=0.0)
#: 2 cm pulleys at the frame anchors, each cable arriving vertically from outside the frame.
PULLEYS = Pulleys(
    BASE.frame_anchors, -np.sign(BASE.frame_anchors[:, 2:3]) * np.array([[0.0, 0.0, 1.0]]), 0.02
)
DRAWING = KinematicParameters.drawing(BASE.frame_anchors, BASE.platform_anchors, PULLEYS)
LOW, HIGH = np.array([-0.3, -0.6, -0.3]), np.array([0.3, 0.6, 0.3])


def built(seed: int = 1) -> KinematicParameters:
    """The pulley robot as built: pulley points 5 mm and platform anchors 2 mm off, offsets
    in +-5 cm."""
    return built_parameters(DRAWING, 5e-3, 2e-3, (-0.05, 0.05), seed)


def test_readings_wrap_the_pulleys_and_their_jacobian_matches_central_differences() -> None:
    """The readings are the lengths counted from F, wrap included (not the straight cables'),
    and every column of the parameter Jacobian (-u by F, R^T u by b, 1 by an offset, u along
    the free segment) matches central differences (step 1e-6 m)."""
    truth = built()
    pos, quat = box_poses(5, LOW, HIGH, 0.5, seed=12)
    straight = KinematicParameters(truth.frame_anchors, truth.platform_anchors, truth.offsets)
    wrapped = predicted_readings(truth, pos, quat)
    assert np.min(np.abs(wrapped - predicted_readings(straight, pos, quat))) > 1e-4
    assert_parameter_jacobian(truth, pos, quat)


def test_mujoco_wraps_the_built_robots_readings() -> None:
    """MuJoCo's own tendons over the built robot's swivelling cylinders, at five poses, read
    the model's lengths to 1e-9 m (the readings less their offsets)."""
    truth = built()
    robot = BASE.replace(
        frame_anchors=truth.frame_anchors,
        platform_anchors=truth.platform_anchors,
        pulleys=truth.pulleys,
    )
    engine = ENGINES["mujoco"](robot, np.array([0.0, 0.0, -9.81]))
    pos, quat = box_poses(5, LOW, HIGH, 0.5, seed=4)
    want = predicted_readings(truth, pos, quat) - truth.offsets
    for k in range(pos.shape[0]):
        engine.reset(0.0, np.concatenate([pos[k], quat[k], np.zeros(6)]))
        got, _ = engine.measure()
        np.testing.assert_allclose(got, want[k], rtol=0, atol=1e-9)


def test_noise_free_external_calibration_recovers_the_pulley_points() -> None:
    truth = built()
    pos, quat = box_poses(40, LOW, HIGH, 0.5, seed=2)
    data = measure(truth, pos, quat, 0.0, 0.0, 0.0, seed=3)
    cal = calibrate_external(DRAWING, data.positions, data.quaternions, data.readings, GROUPS, 1e-5)
    for group in GROUPS:
        assert np.max(np.abs(cal.parameters.group(group) - truth.group(group))) < 1e-9, group
    assert cal.parameters.pulleys is not None
    np.testing.assert_array_equal(
        cal.parameters.pulleys.fixed_location, cal.parameters.frame_anchors
    )
    assert cal.identifiability.rank == 56
    assert np.max(np.abs(DRAWING.frame_anchors - truth.frame_anchors)) > 1e-3


def test_self_calibration_over_pulleys_is_refused() -> None:
    pos, quat = box_poses(40, LOW, HIGH, 0.5, seed=2)
    readings = predicted_readings(built(), pos, quat)
    with pytest.raises(CdrpmError, match="self-calibration over pulleys"):
        calibrate_self(DRAWING, readings, pos, quat, ("frame_anchors", "offsets"), 1e-5)


PULLEY_ROBOT = """[robot]
preset = "kntu_cdrpm"
pairing = "plain"
cable_density = 0.0
pulley_fixed_locations = {f}
pulley_entry_vectors = {v}
pulley_radii = 0.02
"""


def _scenario(folder: Path, calibration: str) -> Path:
    robot = PULLEY_ROBOT.format(
        f=PULLEYS.fixed_location.tolist(), v=PULLEYS.cable_entry_vector.tolist()
    )
    path = folder / "cal.toml"
    path.write_text(
        f'kind = "calibration"\ndescription = "over pulleys"\n{robot}[calibration]\n{calibration}'
    )
    return path


def test_a_measured_file_over_pulleys_identifies_the_pulley_points(tmp_path: Path) -> None:
    """A scenario file of a robot with pulleys and a measurements file (the built robot's
    noise-free readings): the summary's frame anchors are the built pulley points to 1e-9 m."""
    truth = built()
    pos, quat = box_poses(40, LOW, HIGH, 0.5, seed=2)
    readings = predicted_readings(truth, pos, quat)
    header = ["x", "y", "z", "qw", "qx", "qy", "qz"] + [f"L{i + 1}" for i in range(8)]
    rows = [",".join(header)] + [
        ",".join(repr(float(v)) for v in np.concatenate([p, q, r]))
        for p, q, r in zip(pos, quat, readings, strict=True)
    ]
    (tmp_path / "data.csv").write_text("\n".join(rows) + "\n")
    path = _scenario(
        tmp_path, 'method = "external"\nreading_noise = 1e-5\nmeasurements = "data.csv"\n'
    )
    proc = in_process("run", str(path), "--out", str(tmp_path / "out"))
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "out" / "results" / "cal" / "summary.json").read_text())
    got = np.array(summary["calibration"]["frame_anchors"])
    assert np.max(np.abs(got - truth.frame_anchors)) < 1e-9
    assert np.max(np.abs(np.array(summary["calibration"]["length_offsets"]) - truth.offsets)) < 1e-9


@pytest.mark.parametrize(
    ("calibration", "field"),
    [
        ('method = "self"\nreading_noise = 1e-5\nmeasurements = "data.csv"\n', "method"),
        ('method = "external"\nreading_noise = 1e-5\n[calibration.simulate]\nposes = 20\n',
         "simulate"),
    ],
)  # fmt: skip
def test_what_cannot_run_over_pulleys_is_refused_naming_the_field(
    tmp_path: Path, calibration: str, field: str
) -> None:
    (tmp_path / "data.csv").write_text("x\n")
    assert_run_refused(_scenario(tmp_path, calibration), tmp_path / "o", f"calibration.{field}",
                       "pulleys")  # fmt: skip
