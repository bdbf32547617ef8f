"""Rotations (:mod:`cdrpm_ref.rotation`): each stacked ``f_many`` is ``f`` at every entry of a
stack, and the matrices (numpy and compiled) are scipy's."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cdrpm_ref.kernels.sample import quat_rows
from cdrpm_ref.rotation import (
    orientation_error,
    orientation_error_many,
    quat_multiply,
    quat_multiply_many,
    quat_to_matrix,
    quat_to_matrix_many,
    quat_to_rotvec,
    quat_to_rotvec_many,
    rotvec_to_quat,
    rotvec_to_quat_many,
)


def _quats(count: int, seed: int) -> np.ndarray:
    """(count, 4) quaternions, not normalised: random ones, both signs of w, and near the
    identity (rotations of 1e-9 to 1e-3 rad)."""
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(count, 4)) * rng.uniform(0.5, 2.0, size=(count, 1))
    small = rng.normal(size=(count // 4, 3)) * np.logspace(-9, -3, count // 4)[:, None]
    q[: count // 4] = np.column_stack([np.ones(count // 4), small / 2])
    return q


def test_matrices_are_scipy_s_on_one_quaternion_and_on_stacks() -> None:
    q = _quats(400, 2)
    want = Rotation.from_quat(q, scalar_first=True).as_matrix()
    many = quat_to_matrix_many(q.reshape(20, 20, 4)).reshape(400, 3, 3)
    np.testing.assert_allclose(many, want, rtol=0, atol=1e-15)
    for k in range(400):
        np.testing.assert_allclose(quat_to_matrix(q[k]), want[k], rtol=0, atol=1e-15)


@pytest.mark.parametrize("seed", [3, 4])
def test_each_stacked_function_is_the_single_one_at_every_entry(seed: int) -> None:
    p, q = _quats(200, seed), _quats(200, seed + 10)
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    rv = quat_to_rotvec_many(q)
    each = list(zip(p, q, strict=True))
    pairs = [
        (quat_multiply_many(p, q), [quat_multiply(a, b) for a, b in each]),
        (
            orientation_error_many(p, q),
            [orientation_error(a, b) for a, b in each],
        ),
        (rv, [quat_to_rotvec(a) for a in q]),
        (rotvec_to_quat_many(rv), [rotvec_to_quat(r) for r in rv]),
    ]
    for many, single in pairs:
        np.testing.assert_allclose(many, np.array(single), rtol=0, atol=2e-15)
    # and they invert each other: rotvec_to_quat_many(quat_to_rotvec_many(q)) = +-q
    back = rotvec_to_quat_many(rv)
    np.testing.assert_allclose(np.abs(np.sum(back * q, axis=1)), 1.0, rtol=0, atol=1e-15)


def test_the_kernels_compiled_rows_are_scipy_s() -> None:
    """The rows the numba kernels inline (:data:`cdrpm_ref.kernels.sample.quat_rows`, compiled
    from :func:`cdrpm_ref.rotation.unit_quat_rows`) give scipy's matrices."""
    q = _quats(200, 5)
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    want = Rotation.from_quat(q, scalar_first=True).as_matrix()
    for k in range(200):
        got = np.array(quat_rows(*q[k]))
        np.testing.assert_allclose(got, want[k], rtol=0, atol=1e-15)
