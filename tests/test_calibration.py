"""Kinematic calibration (cdrpm_ref/calibration/): noise-free recovery, the reported covariance
against a Monte Carlo over noise seeds, self-calibration up to its gauge, the weak combination
of a small pose range, a rank-deficient design refused, the Jacobians against central
differences, the greedy design and bad input."""

from __future__ import annotations

import re

import numpy as np
import pytest
from calibration_checks import assert_parameter_jacobian

from cdrpm_ref import CdrpmError, Robot
from cdrpm_ref.calibration import (
    GROUPS,
    KinematicParameters,
    box_poses,
    built_parameters,
    calibrate_external,
    calibrate_self,
    gauge_coordinates,
    greedy_poses,
    identifiability,
    measure,
    predicted_readings,
)
from cdrpm_ref.calibration.model import Layout, left_jacobian, pose_geometry, pose_jacobian
from cdrpm_ref.rotation import (
    quat_multiply_many,
    quat_to_matrix_many,
    quat_to_rotvec_many,
    rotvec_to_quat_many,
)

ROBOT = Robot.kntu_cdrpm()
DRAWING = KinematicParameters.drawing(ROBOT.frame_anchors, ROBOT.platform_anchors)
LOW, HIGH = np.array([-0.5, -1.0, -0.5]), np.array([0.5, 1.0, 0.5])


def built(seed: int = 1) -> KinematicParameters:
    """The KNTU robot as built: anchors 5 mm (frame) and 2 mm (platform) off, offsets in
    +-5 cm."""
    return built_parameters(DRAWING, 5e-3, 2e-3, (-0.05, 0.05), seed)


def test_noise_free_external_calibration_recovers_every_parameter() -> None:
    truth = built()
    pos, quat = box_poses(40, LOW, HIGH, 0.5, seed=2)
    data = measure(truth, pos, quat, 0.0, 0.0, 0.0, seed=3)
    cal = calibrate_external(DRAWING, data.positions, data.quaternions, data.readings, GROUPS, 1e-5)
    for group in GROUPS:
        assert np.max(np.abs(cal.parameters.group(group) - truth.group(group))) < 1e-9, group
    assert cal.identifiability.rank == len(cal.names) == 56
    assert cal.residual_rms < 1e-12
    # the drawing is 5 mm off: calibration did move the parameters
    assert np.max(np.abs(DRAWING.frame_anchors - truth.frame_anchors)) > 1e-3


def test_reported_covariance_matches_a_monte_carlo_over_noise_seeds() -> None:
    """200 noise seeds, readings 10 um, measured positions 20 um, orientations 20 urad: the
    empirical standard deviation of each estimated coordinate lies within 20 % of the reported
    one (the mean over seeds), and every error within 5 reported standard deviations. The
    platform anchors are held, so the built robot has them where drawn."""
    truth = built_parameters(DRAWING, 5e-3, 0.0, (-0.05, 0.05), seed=1)
    pos, quat = box_poses(25, LOW, HIGH, 0.5, seed=4)
    groups = ("frame_anchors", "offsets")
    noise = (1e-5, 2e-5, 2e-5)
    errors, stds = [], []
    for seed in range(200):
        data = measure(truth, pos, quat, *noise, seed=100 + seed)
        cal = calibrate_external(
            DRAWING, data.positions, data.quaternions, data.readings, groups, *noise
        )
        errors.append(cal.estimate - Layout.of(groups, 8).vector(truth))
        stds.append(cal.std)
    err, std = np.array(errors), np.array(stds)
    ratio = err.std(axis=0, ddof=1) / std.mean(axis=0)
    print(f"empirical / reported standard deviation: {ratio.min():.3f} to {ratio.max():.3f}")
    assert np.all(np.abs(ratio - 1.0) < 0.2), ratio
    assert np.all(np.abs(err) < 5 * std)
    # the pose noise matters: without it in the weights the reported deviations are smaller
    bare = identifiability(DRAWING, pos, quat, groups, 1e-5)
    assert np.median(np.sqrt(np.diag(bare.covariance())) / std.mean(axis=0)) < 0.8


def _kabsch(src: np.ndarray, dst: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation and translation that take ``src`` (k, 3) nearest to ``dst`` in least squares."""
    cs, cd = src.mean(axis=0), dst.mean(axis=0)
    u, _, vt = np.linalg.svd((src - cs).T @ (dst - cd))
    d = np.sign(np.linalg.det(vt.T @ u.T))
    rot = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    return rot, cd - rot @ cs


def test_self_calibration_recovers_the_robot_up_to_the_gauge() -> None:
    """Noise-free readings at 40 poses, guesses 2 mm and 2 mrad off: after one rigid motion of
    frame A and one of frame B the estimate is the built robot to 1e-9 m, and the datum's
    coordinates are the drawing's."""
    truth = built()
    pos, quat = box_poses(40, LOW, HIGH, 0.5, seed=5)
    data = measure(truth, pos, quat, 0.0, 0.0, 0.0, seed=6)
    rng = np.random.default_rng(7)
    guess_p = pos + rng.normal(0.0, 2e-3, pos.shape)
    guess_q = quat_multiply_many(rotvec_to_quat_many(rng.normal(0.0, 2e-3, pos.shape)), quat)
    cal = calibrate_self(DRAWING, data.readings, guess_p, guess_q, GROUPS, 1e-5)
    assert cal.gauge == (
        "frame anchor 0 x",
        "frame anchor 0 y",
        "frame anchor 0 z",
        "frame anchor 1 x",
        "frame anchor 1 y",
        "frame anchor 2 x",
        "platform anchor 0 x",
        "platform anchor 0 y",
        "platform anchor 0 z",
        "platform anchor 1 x",
        "platform anchor 1 y",
        "platform anchor 2 x",
    )
    est = cal.parameters
    assert np.array_equal(est.frame_anchors[0], DRAWING.frame_anchors[0])
    assert est.frame_anchors[2, 0] == DRAWING.frame_anchors[2, 0]
    # the estimate is the truth seen from other frames A' and B'
    ra, ta = _kabsch(truth.frame_anchors, est.frame_anchors)
    rb, tb = _kabsch(truth.platform_anchors, est.platform_anchors)
    assert np.max(np.abs(truth.frame_anchors @ ra.T + ta - est.frame_anchors)) < 1e-9
    assert np.max(np.abs(truth.platform_anchors @ rb.T + tb - est.platform_anchors)) < 1e-9
    assert np.max(np.abs(est.offsets - truth.offsets)) < 1e-9
    # pose k maps B' to A': R' = Ra R Rb^T, p' = Ra p + ta - R' tb
    rot = quat_to_matrix_many(quat)
    rot_est = ra @ rot @ rb.T
    assert np.max(np.abs(quat_to_matrix_many(cal.quaternions) - rot_est)) < 1e-9
    p_est = pos @ ra.T + ta - rot_est @ tb
    assert np.max(np.abs(cal.positions - p_est)) < 1e-9
    # the rigid motions are not the identity: the gauge was needed
    assert np.max(np.abs(ta)) > 1e-4


def test_self_calibration_covariance_matches_a_monte_carlo_over_noise_seeds() -> None:
    """100 noise seeds of readings at 10 um, frame anchors and offsets estimated from the
    readings alone at 40 poses (guesses at the true poses): the empirical standard deviation of
    each coordinate lies within 20 % of the reported one (the poses projected out of the
    normal equations), every error within 5 of them. The built robot has the datum's
    coordinates where drawn, so that its frame is the gauge's and no alignment is needed."""
    groups = ("frame_anchors", "offsets")
    held = gauge_coordinates(DRAWING, groups)
    anchors = built_parameters(DRAWING, 5e-3, 0.0, (-0.05, 0.05), seed=1)
    fa = anchors.frame_anchors.copy()
    for _, i, a in held:
        fa[i, a] = DRAWING.frame_anchors[i, a]
    truth = KinematicParameters(fa, anchors.platform_anchors, anchors.offsets)
    pos, quat = box_poses(40, LOW, HIGH, 0.5, seed=5)
    layout = Layout.of(groups, 8, held)
    errors, stds = [], []
    for seed in range(100):
        data = measure(truth, pos, quat, 1e-5, 0.0, 0.0, seed=200 + seed)
        cal = calibrate_self(DRAWING, data.readings, pos, quat, groups, 1e-5)
        errors.append(cal.estimate - layout.vector(truth))
        stds.append(cal.std)
    err, std = np.array(errors), np.array(stds)
    ratio = err.std(axis=0, ddof=1) / std.mean(axis=0)
    assert np.all(np.abs(ratio - 1.0) < 0.2), ratio
    assert np.all(np.abs(err) < 5 * std)


def test_a_small_pose_range_leaves_an_anchor_along_its_cable_against_its_offset() -> None:
    """Poses within 5 cm and 0.02 rad of home: each cable keeps nearly one direction, so moving
    its frame anchor along it and lengthening its offset by as much leaves every reading
    nearly unchanged. The weakest combination is that one, for some cable."""
    groups = ("frame_anchors", "offsets")
    pos, quat = box_poses(30, -0.05 * np.ones(3), 0.05 * np.ones(3), 0.02, seed=8)
    small = identifiability(DRAWING, pos, quat, groups, 1e-5)
    v = small.weak_directions[0]
    layout = Layout.of(groups, 8)
    cable = int(layout.cable_of[np.argmax(np.abs(v))])
    mine = layout.cable_of == cable
    assert np.sum(v[mine] ** 2) > 0.99
    anchor = v[mine][:3]
    u = pose_geometry(DRAWING, pos, quat).u[:, cable].mean(axis=0)
    cos = abs(anchor @ u) / np.linalg.norm(anchor) / np.linalg.norm(u)
    assert cos > np.cos(np.radians(1.0))
    # along the cable (A -> B) the anchor shortens the cable: the offset grows as much
    assert np.sign(anchor @ u) == np.sign(v[mine][3])
    assert re.fullmatch(
        rf"[+-]0\.\d\d frame anchor {cable} along its cable [+-]0\.\d\d offset {cable}",
        small.weak[0],
    ), small.weak[0]
    wide_p, wide_q = box_poses(30, LOW, HIGH, 0.5, seed=8)
    wide = identifiability(DRAWING, wide_p, wide_q, groups, 1e-5)
    assert small.condition > 10 * wide.condition
    assert small.o3 < wide.o3 / 10


def test_a_rank_deficient_design_is_refused_naming_what_it_cannot_observe() -> None:
    """Translations only: a cable's length depends on its frame anchor and platform anchor
    through their difference alone, so moving both alike is unobservable: 24 combinations."""
    truth = built()
    pos, quat = box_poses(30, LOW, HIGH, 0.0, seed=9)
    data = measure(truth, pos, quat, 0.0, 0.0, 0.0, seed=10)
    groups = ("frame_anchors", "platform_anchors")
    with pytest.raises(CdrpmError) as err:
        calibrate_external(DRAWING, pos, quat, data.readings, groups, 1e-5)
    msg = str(err.value)
    assert "\n" not in msg
    assert msg.startswith("calibration design: rank 24 of 48, cannot observe ")
    assert "(and 21 more)" in msg
    pairs = re.findall(
        r"\+0\.71 (frame|platform) anchor (\d) ([xyz]) "
        r"\+0\.71 (frame|platform) anchor (\d) ([xyz])",
        msg,
    )
    assert len(pairs) == 3, msg
    for first, i, a, second, j, b in pairs:
        assert {first, second} == {"frame", "platform"}
        assert (i, a) == (j, b)
    # the same poses with rotations are of full rank
    pos, quat = box_poses(30, LOW, HIGH, 0.5, seed=9)
    assert identifiability(DRAWING, pos, quat, groups, 1e-5).rank == 48


def test_self_calibration_refuses_too_few_cables_or_poses() -> None:
    pos, quat = box_poses(10, LOW, HIGH, 0.5, seed=11)
    readings = predicted_readings(DRAWING, pos, quat)
    with pytest.raises(
        CdrpmError, match=r"^poses: 10 poses give 20 readings .* at least 22 poses$"
    ):
        calibrate_self(DRAWING, readings, pos, quat, GROUPS, 1e-5)
    six = KinematicParameters.drawing(DRAWING.frame_anchors[:6], DRAWING.platform_anchors[:6])
    with pytest.raises(CdrpmError, match=r"^readings: 6 cables; self-calibration needs more"):
        calibrate_self(six, readings[:, :6], pos, quat, ("offsets",), 1e-5)


def test_jacobians_match_central_differences() -> None:
    """The parameter Jacobian, the pose Jacobian and the left Jacobian of SO(3), each against
    central differences of the readings (step 1e-6 m, 1e-6 rad)."""
    truth = built()
    pos, quat = box_poses(5, LOW, HIGH, 0.8, seed=12)
    assert_parameter_jacobian(truth, pos, quat)
    geo = pose_geometry(truth, pos, quat)
    h = 1e-6
    jp = pose_jacobian(geo)
    for a in range(6):
        d = np.zeros((5, 6))
        d[:, a] = h
        readings = []
        for s in (1.0, -1.0):
            turn = rotvec_to_quat_many(s * d[:, 3:])
            readings.append(
                predicted_readings(truth, pos + s * d[:, :3], quat_multiply_many(turn, quat))
            )
        np.testing.assert_allclose(jp[..., a], (readings[0] - readings[1]) / (2 * h), atol=1e-8)
    theta = np.array([[0.3, -1.1, 0.7], [1e-6, 2e-6, -1e-6], [0.0, 0.0, 2.5]])
    jl = left_jacobian(theta)
    base = rotvec_to_quat_many(theta)
    inverse = base * np.array([1.0, -1.0, -1.0, -1.0])
    for j in range(3):
        step = np.zeros(3)
        step[j] = h
        up = quat_multiply_many(rotvec_to_quat_many(theta + step), inverse)
        down = quat_multiply_many(rotvec_to_quat_many(theta - step), inverse)
        diff = (quat_to_rotvec_many(up) - quat_to_rotvec_many(down)) / (2 * h)
        np.testing.assert_allclose(jl[:, :, j], diff, atol=1e-8)


def test_greedy_design_observes_better_than_random_poses() -> None:
    """From 400 random candidates, 20 poses chosen greedily for det(J^T W J) have a larger
    O1, a larger O3 and a smaller condition number than the first 20 candidates."""
    pos, quat = box_poses(400, LOW, HIGH, 0.5, seed=13)
    pick = greedy_poses(DRAWING, pos, quat, 20, GROUPS, 1e-5, 1e-5, 1e-5)
    assert len(set(pick.tolist())) == 20
    greedy = identifiability(DRAWING, pos[pick], quat[pick], GROUPS, 1e-5, 1e-5, 1e-5)
    first = identifiability(DRAWING, pos[:20], quat[:20], GROUPS, 1e-5, 1e-5, 1e-5)
    assert greedy.o1 > first.o1
    assert greedy.o3 > first.o3
    assert greedy.condition < first.condition


def test_bad_input_is_refused_naming_the_field() -> None:
    pos, quat = box_poses(20, LOW, HIGH, 0.5, seed=14)
    readings = predicted_readings(DRAWING, pos, quat)
    cases = [
        (
            (pos, quat, readings[:, :7], GROUPS, 1e-5),
            r"^readings: shape \(20, 7\), expected \(20, 8\)$",
        ),
        ((pos, quat, readings, GROUPS, 0.0), r"^reading_noise: 0, must be > 0$"),
        ((pos, quat, readings, ("anchors",), 1e-5), r"^groups: \['anchors'\], expected"),
        ((pos, 2 * quat, readings, GROUPS, 1e-5), r"^poses quaternions: row 0 has norm 2,"),
        ((pos[:, :2], quat, readings, GROUPS, 1e-5), r"^poses positions: shape \(20, 2\)"),
    ]
    for args, message in cases:
        with pytest.raises(CdrpmError, match=message):
            calibrate_external(DRAWING, *args)  # type: ignore[arg-type]
    with pytest.raises(CdrpmError, match=r"^pose_noise: -1, must be >= 0$"):
        calibrate_external(DRAWING, pos, quat, readings, GROUPS, 1e-5, pose_noise=-1.0)
