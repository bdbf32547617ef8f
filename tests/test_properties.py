"""Property tests (hypothesis) on random robots, for the invariants the bench relies on: the
Jacobian against finite differences, the wrench of the tensions against the structure matrix,
force distribution never leaving the tension limits, and every bad scalar in a scenario file
giving a one-line CdrpmError naming its field.

Examples are drawn deterministically (``derandomize=True``): a failure is reproduced by
running the test again. Random robots come from ``conftest.random_robot`` with a drawn seed.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from bad_inputs import changed
from conftest import random_pose, random_robot
from hypothesis import given, settings
from hypothesis import strategies as st

from bench.scenario import load_scenario
from cdrpm_ref import CdrpmError, Robot
from cdrpm_ref.rigid.force_distribution import DEFAULT_TOL, METHODS, distribute
from cdrpm_ref.rotation import quat_to_matrix, rotvec_to_quat

PROPERTY = settings(derandomize=True, max_examples=60, deadline=None)
seeds = st.integers(min_value=0, max_value=2**32 - 1)
unit = st.floats(min_value=-1.0, max_value=1.0, allow_nan=False)


@PROPERTY
@given(seed=seeds, twist=st.lists(unit, min_size=6, max_size=6))
def test_jacobian_matches_finite_differences(seed: int, twist: list[float]) -> None:
    """dL/dt = J [v; omega] against central differences of the lengths along the twist.

    Step h = 1e-5 (s of a unit twist): the truncation error is ~h^2 |L'''| ~ 1e-10 m/s and the
    roundoff ~eps L / h ~ 1e-10 m/s for lengths of a few metres, so 1e-8 m/s bounds both with
    margin."""
    rng = np.random.default_rng(seed)
    robot = random_robot(rng)
    position, rotation = random_pose(rng)
    v, w = np.array(twist[:3]), np.array(twist[3:])
    h = 1e-5

    def lengths(sign: float) -> np.ndarray:
        turn = quat_to_matrix(rotvec_to_quat(sign * h * w))  # omega is in A: turn on the left
        return robot.cable_lengths(position + sign * h * v, turn @ rotation)

    fd = (lengths(1.0) - lengths(-1.0)) / (2 * h)
    assert np.max(np.abs(robot.jacobian(position, rotation) @ np.array(twist) - fd)) < 1e-8


@PROPERTY
@given(seed=seeds, scale=st.floats(min_value=0.0, max_value=5000.0))
def test_wrench_of_tensions_matches_the_structure_matrix(seed: int, scale: float) -> None:
    """W tau against the sum of the cable forces -tau_i u_i and their moments E_i x f_i about
    G, from the anchors directly. Both sum eight to twelve terms of up to 5000 N with unit
    vectors: roundoff ~1e-12 N; 1e-9 N (N m) allows for it."""
    rng = np.random.default_rng(seed)
    robot = random_robot(rng)
    position, rotation = random_pose(rng)
    tau = rng.uniform(0.0, 1.0, robot.n_cables) * scale
    E = robot.platform_anchors @ rotation.T
    cables = position + E - robot.frame_anchors
    forces = -tau[:, None] * cables / np.linalg.norm(cables, axis=1, keepdims=True)
    direct = np.concatenate([forces.sum(axis=0), np.cross(E, forces).sum(axis=0)])
    assert np.max(np.abs(robot.structure_matrix(position, rotation) @ tau - direct)) < 1e-9


@PROPERTY
@given(
    seed=seeds,
    method=st.sampled_from(METHODS),
    wrench_scale=st.floats(min_value=0.0, max_value=1e5),
    limits=st.tuples(
        st.floats(min_value=0.0, max_value=500.0), st.floats(min_value=1.0, max_value=5000.0)
    ),
)
def test_force_distribution_stays_within_the_limits(
    seed: int, method: str, wrench_scale: float, limits: tuple[float, float]
) -> None:
    """Feasible or not, every method returns tensions inside [tension_min, tension_max]: the
    limits are exact (a clip), so no tolerance."""
    rng = np.random.default_rng(seed)
    robot = random_robot(rng)
    position, rotation = random_pose(rng)
    lo, hi = limits[0], limits[0] + limits[1]
    wrench = rng.normal(size=6) * wrench_scale
    W = robot.structure_matrix(position, rotation)
    result = distribute(W, wrench, lo, hi, method)  # type: ignore[arg-type]
    assert np.all(np.isfinite(result.tensions))
    assert np.all(result.tensions >= lo)
    assert np.all(result.tensions <= hi)
    if result.feasible:  # a feasible answer gives the wrench to the accepted DEFAULT_TOL
        assert np.all(np.abs(W @ result.tensions - wrench) <= DEFAULT_TOL)


# ------------------------------------------------------------------------ bad scalars
_NOT_NUMBERS: list[Any] = ["text", True, [1.0], {"a": 1.0}]
_NON_FINITE: list[Any] = [math.nan, math.inf, -math.inf]
#: Scalar keys of a scenario file and what each must be.
_FIELDS: list[tuple[str, str, str]] = [
    ("open_loop", "time.duration", "positive"),
    ("open_loop", "time.sample_dt", "positive"),
    ("open_loop", "robot.mass", "positive"),
    ("open_loop", "robot.cable_density", "non-negative"),
    ("open_loop", "robot.tension_min", "non-negative"),
    ("open_loop", "comparison.position_tolerance", "positive"),
    ("open_loop", "comparison.orientation_tolerance", "positive"),
    ("pd", "pd.kp", "positive"),
    ("pd", "pd.kd", "non-negative"),
    ("pd", "pd.control_rate", "positive"),
    ("pd", "trajectory.ramp_time", "positive"),
    ("tolerance", "tolerance.samples", "positive integer"),
    ("tolerance", "tolerance.seed", "non-negative integer"),
    ("tolerance", "tolerance.percentile", "positive"),
    ("tolerance", "tolerance.target_position_error", "positive"),
]


def _bad_values(kind: str) -> list[Any]:
    bad = _NOT_NUMBERS + _NON_FINITE + [-1.0, -1e300]
    if kind.startswith("positive"):
        bad += [0.0]
    if kind.endswith("integer"):
        bad += [1.5, -3]
    return bad


_CASES = [(base, key, value) for base, key, kind in _FIELDS for value in _bad_values(kind)]


@settings(derandomize=True, max_examples=4 * len(_CASES), deadline=None)
@given(case=st.sampled_from(_CASES))
def test_every_bad_scalar_is_a_cdrpm_error_naming_its_field(case: tuple[str, str, Any]) -> None:
    base, key, value = case
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bad.toml"
        path.write_text(changed(base, {key: value}))
        with pytest.raises(CdrpmError) as err:
            load_scenario(path)
    message = str(err.value)
    assert len(message.splitlines()) == 1
    assert "bad.toml" in message
    assert key in message, message


@settings(derandomize=True, max_examples=60, deadline=None)
@given(
    field=st.sampled_from(["mass", "cable_density", "tension_min", "tension_max"]),
    value=st.sampled_from([*_NON_FINITE, -1.0, "text", None, [1.0, 2.0], object()]),
)
def test_every_bad_robot_scalar_is_a_cdrpm_error_naming_its_field(field: str, value: Any) -> None:
    with pytest.raises(CdrpmError) as err:
        Robot.kntu_cdrpm("crossed", **{field: value})
    assert str(err.value).startswith(field), str(err.value)
