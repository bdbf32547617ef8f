"""A check the calibration tests share: the parameter Jacobian against central differences."""

from __future__ import annotations

import numpy as np

from cdrpm_ref.calibration import GROUPS, KinematicParameters, predicted_readings
from cdrpm_ref.calibration.model import Layout, pose_geometry
from cdrpm_ref.rotation import Array, quat_to_matrix_many


def assert_parameter_jacobian(
    truth: KinematicParameters, positions: Array, quaternions: Array, h: float = 1e-6
) -> None:
    """Every column of the readings' Jacobian by all of :data:`GROUPS` at the poses (N, 3)
    [m] and (N, 4) equals central differences of the readings (step ``h`` [m]) to 1e-8."""
    layout = Layout.of(GROUPS, truth.n_cables)
    geo = pose_geometry(truth, positions, quaternions)
    jac = layout.jacobian(geo, quat_to_matrix_many(quaternions))
    x = layout.vector(truth)
    for c in range(layout.size):
        step = np.zeros_like(x)
        step[c] = h
        plus = predicted_readings(layout.parameters(x + step, truth), positions, quaternions)
        minus = predicted_readings(layout.parameters(x - step, truth), positions, quaternions)
        np.testing.assert_allclose(jac[..., c], (plus - minus) / (2 * h), atol=1e-8)
