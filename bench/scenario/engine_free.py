"""The scenario of a kind that runs no engine of the registry (a workspace, a calibration, a
pulley study): no initial state, no tensions, no engine settings, and the comparison's defaults,
which nothing compares against."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from cdrpm_ref.rigid.robot import Robot
from cdrpm_ref.rotation import Array

from .defaults import ORIENTATION_TOLERANCE, position_tolerance
from .schema import Comparison, Scenario, TimeGrid
from .table import readonly


def engine_free_scenario(
    scenario_id: str,
    path: Path,
    kind: str,
    description: str,
    gravity: Array,
    robot: Robot,
    time: TimeGrid,
    inputs: tuple[tuple[Path, str], ...],
    **study: Any,
) -> Scenario:
    """A :class:`Scenario` of ``kind`` with no engines, its platform at rest at the origin of
    A (position [m], rotation vector [rad], velocities 0), no disturbance, gravity ``gravity``
    [m/s^2] in A (made read-only), and ``study`` its kind's fields (e.g. ``workspace=...``,
    ``robot_warnings=...``)."""
    zero = np.zeros(3)
    readonly(gravity, zero)
    return Scenario(
        id=scenario_id,
        path=path,
        kind=kind,
        description=description,
        engines=(),
        gravity=gravity,
        robot=robot,
        position=zero,
        rotation_vector=zero,
        velocity=zero,
        angular_velocity=zero,
        disturbance=np.zeros(6),
        tensions=None,
        time=time,
        engine_settings={},
        comparison=Comparison(
            position_tolerance(robot), ORIENTATION_TOLERANCE, time.duration, True
        ),
        inputs=inputs,
        **study,
    )
