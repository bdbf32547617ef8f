"""Simulated calibration studies: a built robot drawn from the drawing, pose designs, noisy
measurements, and the time a calibration takes (:func:`timing`).

Units and frames as in :mod:`cdrpm_ref.calibration.model`: lengths [m] with frame anchors in
A and platform anchors in B, poses of B in A as positions [m] and unit quaternions
``[w, x, y, z]``, rotation noise as a rotation vector in A [rad]. Every draw takes a seed.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from cdrpm_ref.calibration.identify import (
    _noise,
    calibrate_external,
    calibrate_self,
    gauge_coordinates,
    whitening,
)
from cdrpm_ref.calibration.model import (
    GROUPS,
    KinematicParameters,
    Layout,
    _finite,
    check_poses,
    pose_geometry,
    pose_jacobian,
    predicted_readings,
)
from cdrpm_ref.errors import CdrpmError
from cdrpm_ref.rigid.robot import Robot
from cdrpm_ref.rotation import (
    Array,
    quat_multiply_many,
    quat_to_matrix_many,
    rotvec_to_quat_many,
    skew,
)


def in_ball(rng: np.random.Generator, count: int, radius: float) -> Array:
    """(count, 3) points uniform in a ball of ``radius`` about the origin."""
    direction = rng.normal(size=(count, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    return np.asarray(direction * radius * rng.uniform(size=(count, 1)) ** (1.0 / 3.0))


def built_parameters(
    drawing: KinematicParameters,
    frame_radius: float,
    platform_radius: float,
    offset_range: tuple[float, float],
    seed: int,
) -> KinematicParameters:
    """A robot as built: each anchor displaced uniformly in a ball, each offset uniform.

    Args:
        drawing: the drawing's parameters [m].
        frame_radius: radius of each frame anchor's ball, in A [m].
        platform_radius: radius of each platform anchor's ball, in B [m].
        offset_range: (low, high) of the offsets [m].
        seed: the random generator's seed.
    """
    lo, hi = (float(v) for v in _finite("offset_range", offset_range, (2,)))
    if hi < lo:
        raise CdrpmError(f"offset_range: ({lo:g}, {hi:g}), its low above its high")
    fr = _noise("frame_radius", frame_radius, False)
    pr = _noise("platform_radius", platform_radius, False)
    rng = np.random.default_rng(seed)
    n = drawing.n_cables
    return drawing.with_values(
        drawing.frame_anchors + in_ball(rng, n, fr),
        drawing.platform_anchors + in_ball(rng, n, pr),
        rng.uniform(lo, hi, n),
    )


def box_poses(
    count: int, low: Array, high: Array, max_angle: float, seed: int
) -> tuple[Array, Array]:
    """``count`` poses: positions uniform in the box [low, high] of A [m], orientations
    rotation vectors uniform in the ball of radius ``max_angle`` [rad].

    Returns:
        (count, 3) positions [m] and (count, 4) unit quaternions of B in A.
    """
    lo = _finite("low", low, (3,))
    hi = _finite("high", high, (3,))
    if np.any(hi < lo):
        raise CdrpmError(f"high: {hi.tolist()} below low {lo.tolist()} on some axis")
    rng = np.random.default_rng(seed)
    positions = rng.uniform(lo, hi, size=(count, 3))
    angle = _noise("max_angle", max_angle, False)
    return positions, rotvec_to_quat_many(in_ball(rng, count, angle))


def greedy_poses(
    drawing: KinematicParameters,
    positions: Array,
    quaternions: Array,
    count: int,
    groups: tuple[str, ...] | list[str],
    reading_noise: float,
    pose_noise: float = 0.0,
    angle_noise: float = 0.0,
) -> Array:
    """Indices of ``count`` candidate poses chosen greedily for external calibration.

    Each step adds the candidate that most increases ``log det(J^T W J)`` of the poses chosen
    so far (D-optimality: the product of the weighted Jacobian's singular values, Sun and
    Hollerbach's O1 before column scaling; every parameter is a length, so the unscaled
    product weighs them alike), by the matrix determinant lemma: the gain of pose k is
    ``log det(I + G_k M^-1 G_k^T)``, G_k its (n, p) weighted Jacobian and M the information so
    far. M starts at 1e-9 times the mean candidate information's trace over p, times the
    identity, so that the first poses fill the directions none has covered.

    Args:
        drawing: the drawing's parameters [m].
        positions: (K, 3) candidate positions [m].
        quaternions: (K, 4) candidate unit quaternions, B in A.
        count: how many to choose, at most K.
        groups: the estimated groups.
        reading_noise: standard deviation of a reading [m].
        pose_noise: of a measured position, per axis [m].
        angle_noise: of a measured orientation, per axis [rad].

    Returns:
        (count,) indices into the candidates, in the order chosen.
    """
    positions, quaternions = check_poses(positions, quaternions, "candidates")
    if not 0 < count <= positions.shape[0]:
        raise CdrpmError(f"count: {count}, expected 1 to {positions.shape[0]} candidates")
    layout = Layout.of(groups, drawing.n_cables)
    geo = pose_geometry(drawing, positions, quaternions)
    w = whitening(
        pose_jacobian(geo),
        _noise("reading_noise", reading_noise, True),
        _noise("pose_noise", pose_noise, False),
        _noise("angle_noise", angle_noise, False),
    )
    g = np.einsum("kij,kjp->kip", w, layout.jacobian(geo, quat_to_matrix_many(quaternions)))
    p = layout.size
    info = 1e-9 * float(np.einsum("kip,kip->", g, g)) / positions.shape[0] / p * np.eye(p)
    free = np.ones(positions.shape[0], dtype=bool)
    chosen = []
    eye = np.eye(drawing.n_cables)
    for _ in range(count):
        inv = np.linalg.inv(info)
        lemma = eye + np.einsum("kip,pq,kjq->kij", g, inv, g)
        gain = np.where(free, np.linalg.slogdet(lemma)[1], -np.inf)
        k = int(np.argmax(gain))
        chosen.append(k)
        free[k] = False
        info = info + g[k].T @ g[k]
    return np.array(chosen, dtype=int)


@dataclass(frozen=True)
class Measurements:
    """What a calibration run records.

    Attributes:
        readings: (N, n) encoder readings [m] at the true poses, with noise.
        positions: (N, 3) measured positions of G in A [m].
        quaternions: (N, 4) measured unit quaternions of B in A.
    """

    readings: Array
    positions: Array
    quaternions: Array


def measure(
    built: KinematicParameters,
    positions: Array,
    quaternions: Array,
    reading_noise: float,
    pose_noise: float,
    angle_noise: float,
    seed: int,
) -> Measurements:
    """Readings of the built robot at the true poses and the poses as measured, with noise.

    A reading is the built robot's (:func:`cdrpm_ref.calibration.model.predicted_readings`)
    plus a normal error of ``reading_noise`` [m]; a measured position is the true one plus a
    normal error of ``pose_noise`` [m] per axis of A; a measured orientation is the true one
    turned by a rotation vector in A with a normal error of ``angle_noise`` [rad] per axis:
    the noise model of :func:`cdrpm_ref.calibration.identify.whitening`.
    """
    positions, quaternions = check_poses(positions, quaternions)
    sl = _noise("reading_noise", reading_noise, False)
    sp = _noise("pose_noise", pose_noise, False)
    sa = _noise("angle_noise", angle_noise, False)
    rng = np.random.default_rng(seed)
    readings = predicted_readings(built, positions, quaternions)
    readings = readings + sl * rng.normal(size=readings.shape)
    measured_p = positions + sp * rng.normal(size=positions.shape)
    turn = rotvec_to_quat_many(sa * rng.normal(size=positions.shape))
    return Measurements(readings, measured_p, quat_multiply_many(turn, quaternions))


def in_datum(
    truth: KinematicParameters, drawing: KinematicParameters, groups: tuple[str, ...] | list[str]
) -> tuple[KinematicParameters, dict[str, tuple[Array, Array]]]:
    """The truth written in the frames of self-calibration's datum, where its estimate lies.

    For each estimated anchor set, the rigid motion ``x -> R x + t`` (of A for the frame
    anchors, of B for the platform anchors) that puts the truth's held coordinates
    (:func:`cdrpm_ref.calibration.identify.gauge_coordinates`) at the drawing's values, by
    Newton's method on those six equations (``R -> exp(skew(dtheta)) R``). Offsets are
    unchanged. Poses move with the frames; they are not returned.

    Args:
        truth: the built robot's parameters [m].
        drawing: the drawing's parameters, the datum's values [m].
        groups: the estimated groups.

    Returns:
        The truth in the datum's frames, and per moved set its ``(R (3, 3), t (3,) [m])``.
    """
    held = gauge_coordinates(drawing, groups)
    out = {"frame_anchors": truth.frame_anchors, "platform_anchors": truth.platform_anchors}
    motions: dict[str, tuple[Array, Array]] = {}
    for group in ("frame_anchors", "platform_anchors"):
        rows = [(i, a) for g, i, a in held if g == group]
        if not rows:
            continue
        pts = truth.group(group)
        want = np.array([drawing.group(group)[i, a] for i, a in rows])
        rot, shift = np.eye(3), np.zeros(3)
        for _ in range(20):
            turned = pts @ rot.T
            f = np.array([turned[i, a] + shift[a] for i, a in rows]) - want
            if np.max(np.abs(f)) < 1e-14:
                break
            # d(R x + t) = -skew(R x) dtheta + dt, for R -> exp(skew(dtheta)) R, t -> t + dt
            jac = np.array([np.concatenate([-skew(turned[i])[a], np.eye(3)[a]]) for i, a in rows])
            step = np.linalg.solve(jac, -f)
            rot = quat_to_matrix_many(rotvec_to_quat_many(step[None, :3]))[0] @ rot
            shift = shift + step[3:]
        out[group] = pts @ rot.T + shift
        motions[group] = (rot, shift)
    return truth.with_values(out["frame_anchors"], out["platform_anchors"], truth.offsets), motions


def timing(runs: int = 5, n_poses: int = 200) -> dict[str, float]:
    """Median wall times [s] of :func:`timed_runs`: calibrating the KNTU preset from
    ``n_poses`` poses, all three groups, external and self-calibration."""
    return {name: float(np.median(times)) for name, times in timed_runs(runs, n_poses).items()}


def timed_runs(runs: int = 5, n_poses: int = 200) -> dict[str, list[float]]:
    """Wall times [s] of calibrating the KNTU preset from ``n_poses`` poses, all three
    groups: external (readings 10 um, positions 20 um, orientations 20 urad) and
    self-calibration (readings 10 um, guesses 2 mm and 2 mrad off), ``runs`` runs each
    after one warm-up."""
    drawing = KinematicParameters.drawing(
        Robot.kntu_cdrpm().frame_anchors, Robot.kntu_cdrpm().platform_anchors
    )
    built = built_parameters(drawing, 5e-3, 2e-3, (-0.05, 0.05), seed=1)
    pos, quat = box_poses(
        n_poses, np.array([-0.5, -1.0, -0.5]), np.array([0.5, 1.0, 0.5]), 0.5, seed=2
    )
    data = measure(built, pos, quat, 1e-5, 2e-5, 2e-5, seed=3)
    exact = measure(built, pos, quat, 1e-5, 0.0, 0.0, seed=3)
    rng = np.random.default_rng(4)
    guess_p = pos + rng.normal(0.0, 2e-3, pos.shape)
    guess_q = quat_multiply_many(rotvec_to_quat_many(rng.normal(0.0, 2e-3, pos.shape)), quat)

    def external() -> object:
        return calibrate_external(
            drawing, data.positions, data.quaternions, data.readings, GROUPS, 1e-5, 2e-5, 2e-5
        )

    def self_calibration() -> object:
        return calibrate_self(drawing, exact.readings, guess_p, guess_q, GROUPS, 1e-5)

    out = {}
    for name, run in (("external", external), ("self", self_calibration)):
        run()
        times = []
        for _ in range(runs):
            start = time.perf_counter()
            run()
            times.append(time.perf_counter() - start)
        out[name] = times
    return out
