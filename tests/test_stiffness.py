"""Geometric stiffness: analytic against finite differences, and the free-vibration figures."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_pose, random_robot

from cdrpm_ref import Model, Robot
from cdrpm_ref.rigid.stiffness import (
    geometric_stiffness,
    modes,
    vertical_equilibrium,
    vertical_period,
    vertical_stiffness,
)
from cdrpm_ref.rotation import quat_to_matrix, rotvec_to_quat

TAU = np.full(8, 100.0)


def test_stiffness_matches_finite_differences(rng: np.random.Generator) -> None:
    # K = -dW(x) tau / dx by central differences, h = 1e-6 m / rad: truncation ~h^2 ~ 1e-12
    # relative, roundoff ~1e-16 / 1e-6 = 1e-10 relative; 1e-7 catches any wrong term.
    h = 1e-6
    for _ in range(10):
        robot = random_robot(rng)
        p, rot = random_pose(rng)
        tau = rng.uniform(10.0, 500.0, robot.n_cables)
        k = geometric_stiffness(robot, p, rot, tau)
        fd = np.empty((6, 6))
        for j in range(6):
            d = np.zeros(6)
            d[j] = h
            w = [
                robot.structure_matrix(
                    p + s * d[:3], quat_to_matrix(rotvec_to_quat(s * d[3:])) @ rot
                )
                @ tau
                for s in (1.0, -1.0)
            ]
            fd[:, j] = -(w[0] - w[1]) / (2 * h)
        err = np.max(np.abs(fd - k)) / np.max(np.abs(k))
        assert err < 1e-7, f"relative stiffness error {err:.1e}"


@pytest.mark.parametrize(
    ("pairing", "z0", "kzz", "period", "linear_period", "smallest"),
    [
        # figures of an independent implementation (not this package's code)
        ("crossed", -0.185266, 264.86, 0.863268, 0.863292, -65.1),
        ("plain", -0.166012, 295.10, 0.8180685, 0.817862, 21.65),
    ],
)
def test_free_vibration_figures(
    pairing: str, z0: float, kzz: float, period: float, linear_period: float, smallest: float
) -> None:
    """Equilibrium, stiffness and periods agree with the independent figures to the digits
    they were given in."""
    model = Model(Robot.kntu_cdrpm(pairing, cable_density=0.0))
    z_eq = vertical_equilibrium(model, TAU)
    assert z_eq == pytest.approx(z0, abs=1e-6)
    k = vertical_stiffness(model, z_eq, TAU)
    assert k == pytest.approx(kzz, abs=0.01)
    assert 2 * np.pi * np.sqrt(model.robot.mass / k) == pytest.approx(linear_period, abs=1e-6)
    exact, _ = vertical_period(model, TAU)
    assert exact == pytest.approx(period, abs=1e-6)
    ev = modes(model, np.array([0, 0, z_eq]), np.array([1.0, 0, 0, 0]), TAU).eigenvalues
    assert float(np.min(ev.real)) == pytest.approx(smallest, abs=0.05)
