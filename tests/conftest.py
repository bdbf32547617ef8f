"""Shared fixtures: seeded random geometries and states."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from numba_cache import warm

from cdrpm_ref import Robot
from cdrpm_ref.rotation import quat_to_matrix, rotvec_to_quat


def pytest_configure(config: pytest.Config) -> None:
    """On a run over several workers (``-n N``), fill numba's cache once before they start
    (:mod:`numba_cache`); the workers themselves, and runs in one process, compile as they go."""
    if hasattr(config, "workerinput") or not config.getoption("numprocesses", None):
        return
    seconds = warm()
    sys.stderr.write(
        f"numba kernels compiled or loaded once, before the workers: {seconds:.1f} s\n"
    )


def random_robot(rng: np.random.Generator, cable_density: float = 0.007) -> Robot:
    """A random 7-12 cable robot: frame anchors on a 1-3 m box, platform anchors within
    0.05-0.25 m of G, a non-diagonal inertia about G (kg m^2)."""
    n = int(rng.integers(7, 13))
    half = rng.uniform(1.0, 3.0, size=3)
    frame = rng.uniform(-1.0, 1.0, size=(n, 3)) * half
    # push every frame anchor onto the box's surface so the centre is inside
    frame /= np.max(np.abs(frame) / half, axis=1, keepdims=True)
    platform = rng.uniform(-0.25, 0.25, size=(n, 3))
    # a solid box of random sides turned by a random rotation: a physical, non-diagonal
    # inertia (its principal moments obey the triangle inequality)
    sides = rng.uniform(0.1, 0.4, size=3)
    box = 5.0 / 12.0 * (np.sum(sides**2) - sides**2)
    turn = quat_to_matrix(rotvec_to_quat(rng.normal(size=3)))
    inertia = turn @ np.diag(box) @ turn.T
    return Robot(
        frame_anchors=frame,
        platform_anchors=platform,
        mass=float(rng.uniform(1.0, 10.0)),
        inertia=inertia,
        cable_density=cable_density,
    )


def random_pose(rng: np.random.Generator, reach: float = 0.3) -> tuple[np.ndarray, np.ndarray]:
    """A position within ``reach`` m of the centre and a rotation of up to 0.5 rad."""
    position = rng.uniform(-reach, reach, size=3)
    rv = rng.normal(size=3)
    rv *= rng.uniform(0.0, 0.5) / np.linalg.norm(rv)
    return position, quat_to_matrix(rotvec_to_quat(rv))


def random_state(rng: np.random.Generator) -> np.ndarray:
    """A state (13,) with a random pose and twist (|v| ~ 0.5 m/s, |omega| ~ 1 rad/s)."""
    from cdrpm_ref.rotation import matrix_to_quat

    position, rot = random_pose(rng)
    return np.concatenate(
        [position, matrix_to_quat(rot), rng.normal(0, 0.5, 3), rng.normal(0, 1.0, 3)]
    )


@pytest.fixture
def rng() -> np.random.Generator:
    """A generator with a fixed seed, new in every test."""
    return np.random.default_rng(20261214)
