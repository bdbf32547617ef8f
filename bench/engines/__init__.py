"""Engines behind one interface (:class:`bench.engines.base.Engine`), and their registry.

Runners look an engine up by name here and never branch on the name themselves.
"""

from __future__ import annotations

from collections.abc import Mapping

from cdrpm_ref import CdrpmError, Robot
from cdrpm_ref.rotation import Array

from .base import Engine
from .mujoco import MujocoEngine
from .pinocchio import PinocchioEngine
from .reference import ReferenceEngine

#: Engine classes by name.
ENGINES: dict[str, type[Engine]] = {
    ReferenceEngine.name: ReferenceEngine,
    MujocoEngine.name: MujocoEngine,
    PinocchioEngine.name: PinocchioEngine,
}


def make_engine(
    name: str, robot: Robot, gravity: Array, settings: Mapping[str, object] | None = None
) -> Engine:
    """An engine by name, loaded with a robot.

    Args:
        name: a key of :data:`ENGINES`.
        robot: the robot to load.
        gravity: (3,) gravitational acceleration in A [m/s^2].
        settings: the engine's settings (see its ``SETTINGS``); None for the defaults.

    Raises:
        CdrpmError: an unknown engine name, or an unknown or bad setting.
    """
    if name not in ENGINES:
        raise CdrpmError(f"engine: {name!r}, expected one of {sorted(ENGINES)}")
    return ENGINES[name](robot, gravity, settings)


__all__ = [
    "ENGINES",
    "Engine",
    "MujocoEngine",
    "PinocchioEngine",
    "ReferenceEngine",
    "make_engine",
]
