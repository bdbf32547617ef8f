"""The desired motion (bench/scenario/desired.py): trajectories and the state the controller tracks.

Random trajectories are seeded: amplitudes up to 0.05 m / 0.05 rad, frequencies up to 1 Hz,
the shipped scale. Finite differences use h = 1e-5 s, central: their truncation is
h^2 / 6 |f'''| <= 1e-10 * (2 pi)^3 * 0.05 ~ 1e-9 in these units and their roundoff
1e-16 / h ~ 1e-11, so the 1e-7 bounds below hold with a margin of 100.
"""

from __future__ import annotations

import numpy as np
import pytest

from bench.scenario.desired import (
    RAMPS,
    SinusoidTrajectory,
    angular_velocities,
    desired,
    desired_many,
)
from cdrpm_ref import CdrpmError
from cdrpm_ref.rotation import quat_multiply, rotvec_to_quat, skew

H = 1e-5  # [s] finite-difference step, see the module docstring
FD_TOL = 1e-7  # [m, rad] / s^order, finite differences at H (module docstring)
RAMP_TIME = 2.0  # [s]
#: The 4-point difference of omega inside desired() uses this step [s].
DESIRED_H = 1e-4


def random_trajectory(seed: int, ramp: str) -> SinusoidTrajectory:
    rng = np.random.default_rng(seed)
    return SinusoidTrajectory(
        type="sinusoid",
        centre=rng.uniform(-0.05, 0.05, 6),
        amplitude=rng.uniform(0.0, 0.05, 6),
        frequency=rng.uniform(0.0, 1.0, 6),
        phase=rng.uniform(-np.pi, np.pi, 6),
        ramp=ramp,
        ramp_time=RAMP_TIME,
    )


CASES = [(seed, ramp) for seed in (1, 2, 3) for ramp in RAMPS]
#: Inside the ramp, just before its end, after it.
TIMES = (0.37, 1.2, 1.999, 2.7)


@pytest.mark.parametrize(("seed", "ramp"), CASES)
def test_component_derivatives_match_central_differences(seed: int, ramp: str) -> None:
    traj = random_trajectory(seed, ramp)
    t = np.array(TIMES)
    for order in (1, 2, 3):
        fd = (traj.components(t + H, order - 1) - traj.components(t - H, order - 1)) / (2 * H)
        np.testing.assert_allclose(traj.components(t, order), fd, rtol=0, atol=FD_TOL)


@pytest.mark.parametrize(("seed", "ramp"), CASES)
def test_desired_state_is_the_derivative_of_the_desired_pose(seed: int, ramp: str) -> None:
    traj = random_trajectory(seed, ramp)
    for t in TIMES:
        y, acc = desired(traj, t)
        before, after = desired(traj, t - H)[0], desired(traj, t + H)[0]
        # unit quaternion, as built from the rotation vector (roundoff only)
        assert abs(np.linalg.norm(y[3:7]) - 1.0) < 1e-15
        np.testing.assert_allclose(y[:3], traj.components(t)[:3], rtol=0, atol=0)
        np.testing.assert_allclose(y[3:7], rotvec_to_quat(traj.components(t)[3:]), atol=0)
        # linear velocity and acceleration are the pose's derivatives
        np.testing.assert_allclose(y[7:10], (after[:3] - before[:3]) / (2 * H), atol=FD_TOL)
        np.testing.assert_allclose(acc[:3], (after[7:10] - before[7:10]) / (2 * H), atol=FD_TOL)
        # angular velocity in A: dq/dt = 1/2 [0, omega] q, so omega = 2 (dq/dt) q^-1
        dq = (after[3:7] - before[3:7]) / (2 * H)
        conj = y[3:7] * np.array([1.0, -1.0, -1.0, -1.0])
        omega = 2.0 * quat_multiply(dq, conj)
        assert abs(omega[0]) < FD_TOL
        np.testing.assert_allclose(y[10:13], omega[1:], rtol=0, atol=FD_TOL)
        # angular acceleration: the derivative of omega
        np.testing.assert_allclose(
            acc[3:], (after[10:13] - before[10:13]) / (2 * H), rtol=0, atol=FD_TOL
        )


@pytest.mark.parametrize(("seed", "ramp"), CASES)
def test_ramp_starts_at_rest(seed: int, ramp: str) -> None:
    traj = random_trajectory(seed, ramp)
    y, acc = desired(traj, 0.0)
    np.testing.assert_array_equal(y[:3], traj.centre[:3])
    np.testing.assert_array_equal(y[7:13], 0.0)  # the ramp's first derivative vanishes at 0
    np.testing.assert_array_equal(acc[:3], 0.0)  # and so does its second (both ramps)
    # The angular acceleration is a 4-point difference of omega across t = 0, where omega is
    # 0 before and J_l(theta_0) c t^(k-1) / (k-1)! after, k the order of the ramp's first
    # nonzero derivative at 0 (septic: 4, quintic: 3) and c the rotation vector's k-th
    # derivative just after 0. The stencil is exact for t^3 (septic: only an O(h^3)
    # remainder, ~1e-12 rad/s^2 here) and gives J_l c h / 6 for t^2 (quintic), with
    # c = S^(3)(0) / T^3 * amplitude * sin(phase); the next term is O(h) smaller (1e-4).
    if ramp == "septic":
        assert np.max(np.abs(acc[3:])) < 1e-11
    else:
        jerk = RAMPS[ramp].deriv(3)(0.0) / RAMP_TIME**3 * traj.amplitude[3:]
        jerk = jerk * np.sin(traj.phase[3:])
        predicted = DESIRED_H / 6.0 * angular_velocities(traj.centre[3:], jerk)
        np.testing.assert_allclose(acc[3:], predicted, rtol=1e-3, atol=1e-12)


def test_components_before_the_start_hold_the_centre() -> None:
    traj = random_trajectory(4, "septic")
    np.testing.assert_allclose(traj.components(-0.5), traj.centre, rtol=0, atol=0)
    for order in (1, 2, 3):
        np.testing.assert_array_equal(traj.components(-0.5, order), 0.0)


def test_components_shapes_and_order_check() -> None:
    traj = random_trajectory(5, "quintic")
    assert traj.components(0.3).shape == (6,)
    assert traj.components(np.linspace(0.0, 1.0, 7), 2).shape == (7, 6)
    with pytest.raises(CdrpmError, match="order: 4"):
        traj.components(0.3, 4)


@pytest.mark.parametrize("angle", [0.0, 5e-5, 9.99e-5, 1.001e-4, 0.3, 2.5])
def test_the_left_jacobian_maps_rotation_vector_rates_to_angular_velocity(angle: float) -> None:
    """``exp(skew(theta + d)) = exp(skew(J_l d)) exp(skew(theta)) + O(|d|^2)``, on both sides
    of the series branch at |theta| = 1e-4 rad."""
    rng = np.random.default_rng(11)
    axis = rng.normal(size=3)
    theta = angle * axis / np.linalg.norm(axis)
    d = 1e-7 * rng.normal(size=3)  # [rad]; the O(|d|^2) remainder is ~1e-14
    q_theta, q_moved = rotvec_to_quat(theta), rotvec_to_quat(theta + d)
    # rotation from theta to theta + d, expressed in A: q_moved q_theta^-1 = exp(J_l d / 2)
    step = quat_multiply(q_moved, q_theta * np.array([1.0, -1.0, -1.0, -1.0]))
    np.testing.assert_allclose(
        2.0 * step[1:] * np.sign(step[0]), angular_velocities(theta, d), rtol=0, atol=1e-13
    )
    np.testing.assert_array_equal(angular_velocities(np.zeros(3), d), d)  # J_l(0) = I


def _left_jacobian(theta: np.ndarray) -> np.ndarray:
    """``J_l(theta)`` as a matrix, ``I + a K + b K^2`` with K the skew matrix of theta, the
    coefficients by their series below 1e-4 rad."""
    phi = float(np.linalg.norm(theta))
    k = skew(theta)
    if phi < 1e-4:
        a, b = 0.5 - phi**2 / 24.0, 1.0 / 6.0 - phi**2 / 120.0
    else:
        a, b = (1.0 - np.cos(phi)) / phi**2, (phi - np.sin(phi)) / phi**3
    return np.eye(3) + a * k + b * (k @ k)


def test_desired_many_equals_desired_at_each_time() -> None:
    traj = SinusoidTrajectory(
        "sinusoid",
        np.array([0.0, 0.0, 0.0, 1e-6, 0.0, 0.0]),  # through the small-angle branch near 0
        np.array([0.05, 0.08, 0.035, 0.05, 0.05, 0.05]),
        np.array([0.5, 0.4, 0.6, 0.3, 0.35, 0.25]),
        np.array([1.57, 0.0, 0.785, 0.0, 1.57, 0.785]),
        "septic",
        2.0,
    )
    times = np.linspace(0.0, 3.0, 61)
    states, accels = desired_many(traj, times)
    assert states.shape == (61, 13)
    assert accels.shape == (61, 6)
    for k, t in enumerate(times):
        y, a = desired(traj, float(t))
        np.testing.assert_array_equal(states[k], y)
        np.testing.assert_array_equal(accels[k], a)
        theta, theta_dot = traj.components(t, 0)[3:], traj.components(t, 1)[3:]
        np.testing.assert_allclose(y[10:13], _left_jacobian(theta) @ theta_dot, atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(states[:, 3:7], axis=1), 1.0, rtol=0, atol=1e-15)
