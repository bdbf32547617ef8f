"""Engines behind one interface (:class:`bench.engines.base.Engine`), and their registry.

Runners look an engine up by name here and never branch on the name themselves; the scenario
loader asks the engine classes for their settings (:meth:`Engine.resolve`,
:meth:`Engine.fixed_step`). Each engine's module (and so MuJoCo or Pinocchio) is imported on
the first look-up of its name, so that reading the registry's names or a scenario's schema
does not load every simulator.
"""

from __future__ import annotations

import importlib
from collections.abc import Iterator, Mapping
from typing import TYPE_CHECKING

from cdrpm_ref import CdrpmError, Robot
from cdrpm_ref.elasticity.law import ElasticCables
from cdrpm_ref.rotation import Array

from .base import Engine

if TYPE_CHECKING:
    from .mujoco import MujocoEngine
    from .pinocchio import PinocchioEngine
    from .reference import ReferenceEngine


class _Registry(Mapping[str, type[Engine]]):
    """Engine classes by name, in a fixed order; a class's module is imported when the class
    is first asked for.

    Args:
        classes: ``name -> (module, class name)``, the module relative to this package.
    """

    def __init__(self, classes: Mapping[str, tuple[str, str]]) -> None:
        self._where = dict(classes)
        self._loaded: dict[str, type[Engine]] = {}

    def __getitem__(self, name: str) -> type[Engine]:
        if name not in self._loaded:
            module, cls = self._where[name]  # KeyError for an unknown name, as a dict
            self._loaded[name] = getattr(importlib.import_module(module, __name__), cls)
        return self._loaded[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._where)

    def __len__(self) -> int:
        return len(self._where)


#: Engine classes by name (each class's ``name`` is its key).
ENGINES: Mapping[str, type[Engine]] = _Registry(
    {
        "reference": (".reference", "ReferenceEngine"),
        "mujoco": (".mujoco", "MujocoEngine"),
        "pinocchio": (".pinocchio", "PinocchioEngine"),
    }
)

#: The engine a simulated calibration measures its built robot on unless its file names
#: another: MuJoCo's tendon lengths come from its own site positions, a computation
#: independent of the reference model's.
MEASURING_ENGINE = "mujoco"
#: The engines a calibration's closed-loop validation may run on: the reference (the batched
#: closed loop) and MuJoCo (one loop per controller at the same fixed step, so that the two
#: agree to roundoff).
VALIDATION_ENGINES = ("reference", "mujoco")

_CLASS_NAMES = {
    "ReferenceEngine": "reference",
    "MujocoEngine": "mujoco",
    "PinocchioEngine": "pinocchio",
}


def __getattr__(attr: str) -> type[Engine]:
    """``from bench.engines import MujocoEngine`` imports the engine's module then."""
    if attr in _CLASS_NAMES:
        return ENGINES[_CLASS_NAMES[attr]]
    raise AttributeError(f"module {__name__!r} has no attribute {attr!r}")


def make_engine(
    name: str,
    robot: Robot,
    gravity: Array,
    settings: Mapping[str, object] | None = None,
    cables: ElasticCables | None = None,
) -> Engine:
    """An engine by name, loaded with a robot.

    Args:
        name: a key of :data:`ENGINES`.
        robot: the robot to load.
        gravity: (3,) gravitational acceleration in A [m/s^2].
        settings: the engine's settings (see its ``SETTINGS``); None for the defaults.
        cables: elastic cables for :meth:`Engine.advance_winches`, or None (rigid).

    Raises:
        CdrpmError: an unknown engine name, or an unknown or bad setting.
    """
    if name not in ENGINES:
        raise CdrpmError(f"engine: {name!r}, expected one of {sorted(ENGINES)}")
    return ENGINES[name](robot, gravity, settings, cables)


__all__ = [
    "ENGINES",
    "MEASURING_ENGINE",
    "VALIDATION_ENGINES",
    "Engine",
    "MujocoEngine",
    "PinocchioEngine",
    "ReferenceEngine",
    "make_engine",
]
