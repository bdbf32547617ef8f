"""Shared helpers of the engine tests: seeded random robots and states, error measures."""

from __future__ import annotations

import re

import numpy as np

from cdrpm_ref import Robot, make_state
from cdrpm_ref.rotation import Array, orientation_error, quat_to_matrix, rotvec_to_quat

#: Gravity of every test [m/s^2], frame A.
GRAVITY = np.array([0.0, 0.0, -9.81])

#: A non-diagonal, physical inertia about G [kg m^2] (principal moments 0.029-0.054).
FULL_INERTIA = np.array(
    [
        [0.033, 0.004, -0.002],
        [0.004, 0.041, 0.003],
        [-0.002, 0.003, 0.05],
    ]
)


def random_rotation(rng: np.random.Generator, max_angle: float = np.pi) -> Array:
    """A random rotation matrix, angle up to ``max_angle`` [rad]."""
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    return quat_to_matrix(rotvec_to_quat(axis * rng.uniform(0.0, max_angle)))


def random_robot(rng: np.random.Generator, n: int | None = None) -> Robot:
    """A random robot: n in 7..10 cables, frame anchors within 0.8-3 m of the centre, platform
    anchors within 0.25 m, mass 1-10 kg and the full inertia of a rotated box (physical, so the
    triangle inequality MuJoCo checks holds)."""
    n = int(rng.integers(7, 11)) if n is None else n
    frame = rng.uniform(0.8, 3.0, size=(n, 3)) * rng.choice([-1.0, 1.0], size=(n, 3))
    platform = rng.uniform(-0.25, 0.25, size=(n, 3))
    mass = float(rng.uniform(1.0, 10.0))
    a, b, c = rng.uniform(0.05, 0.4, size=3)
    principal = mass / 12.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
    rot = random_rotation(rng)
    inertia = rot @ np.diag(principal) @ rot.T
    return Robot(
        frame_anchors=frame,
        platform_anchors=platform,
        mass=mass,
        inertia=0.5 * (inertia + inertia.T),
        cable_density=0.0,
        name="random",
    )


def random_state(rng: np.random.Generator, offset: float = 0.2, speed: float = 1.0) -> Array:
    """A random reference state: G within ``offset`` [m] of the centre, any orientation up to
    1 rad, velocity and angular velocity of order ``speed`` [m/s, rad/s]."""
    axis = rng.normal(size=3)
    quat = rotvec_to_quat(axis / np.linalg.norm(axis) * rng.uniform(0.0, 1.0))
    return make_state(
        rng.uniform(-offset, offset, 3),
        quat,
        speed * rng.normal(size=3),
        speed * rng.normal(size=3),
    )


def centre_state(position: Array | None = None) -> Array:
    """The platform at rest, level, with G at ``position`` [m] (the origin by default)."""
    g = np.zeros(3) if position is None else np.asarray(position, dtype=float)
    return make_state(g, np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(3), np.zeros(3))


def trajectory_errors(y: Array, ref: Array) -> dict[str, float]:
    """Largest differences between two (k, 13) state arrays: position [m], orientation angle
    [rad], velocity [m/s] and angular velocity [rad/s]."""
    rot = max(orientation_error(a, b) for a, b in zip(y[:, 3:7], ref[:, 3:7], strict=True))
    return {
        "position_m": float(np.abs(y[:, 0:3] - ref[:, 0:3]).max()),
        "orientation_rad": float(rot),
        "velocity_m_s": float(np.abs(y[:, 7:10] - ref[:, 7:10]).max()),
        "omega_rad_s": float(np.abs(y[:, 10:13] - ref[:, 10:13]).max()),
    }


def max_error_message(what: str, got: Array, want: Array) -> str:
    """A failure message with the largest and mean absolute differences."""
    diff = np.abs(np.asarray(got) - np.asarray(want))
    return f"{what}: max |diff| {diff.max():.3e}, mean {diff.mean():.3e}"


_NUMBER = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")


def assert_same_text_to_roundoff(got: str, want: str, what: str, rtol: float = 1e-9) -> None:
    """Two generated texts equal but for the last digits of their numbers: every non-number
    piece is the same, and every number agrees to ``rtol`` relative (``rtol`` absolute near
    zero). Numbers from a force distribution differ in their last digits between machines
    whose linear-algebra library picks other kernels."""
    parts_got, parts_want = _NUMBER.split(got), _NUMBER.split(want)
    assert parts_got == parts_want, f"{what}: the text differs, not only its numbers"
    for a, b in zip(_NUMBER.findall(got), _NUMBER.findall(want), strict=True):
        x, y = float(a), float(b)
        assert abs(x - y) <= rtol * max(1.0, abs(x), abs(y)), f"{what}: {a} against {b}"
