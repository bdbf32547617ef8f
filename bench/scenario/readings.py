"""The ``[readings]`` table of a ``tolerance_readings`` scenario: one tolerance study per
reading of the paper's unknowns, each a set of overrides of the file's own study.

Every reading is a table with a ``name`` and any of the keys below; what it does not name is
the file's (``[tolerance]``, ``[pd]``, ``[trajectory]``, ``[robot]``):

* ``[tolerance]`` keys: ``mode``, ``samples``, ``start``, ``displacement``,
  ``error_metric``, ``error_window_start`` [s], ``statistic``, ``error_reference``;
* ``[pd]`` keys: ``kp`` [N/m], ``kd`` [N s/m], ``pretension`` [N], ``feedforward``;
* ``trajectory``: the name of a table of ``readings.trajectories`` (keys of
  ``[trajectory]``), or ``"file"`` for the file's own;
* ``pairing``: a preset name (``"crossed"``, ``"plain"``), three sign factors, or a
  permutation of the eight vertices (:mod:`cdrpm_ref.rigid.pairings`).

``screened_pairings = k`` adds, at run time, the k best and the k worst pairings by the
first-order screen of :func:`cdrpm_ref.rigid.pairings.screen`, each with the file's settings.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

import bench.scenario.sections as sections
from cdrpm_ref.errors import CdrpmError
from cdrpm_ref.rigid.pairings import permutation_of_signs, platform_anchors
from cdrpm_ref.rigid.robot import PAIRINGS

from .schema import Scenario
from .table import ScenarioError, Table

#: The fields that make a reading (the columns of ``readings.csv`` before its results): two
#: readings that differ in one of them alone isolate it.
READING_FIELDS = (
    "mode",
    "displacement",
    "error_metric",
    "error_window_start_s",
    "statistic",
    "error_reference",
    "start",
    "samples",
    "kp_n_m",
    "pretension_n",
    "feedforward",
    "trajectory",
    "pairing",
)

_TOLERANCE_KEYS = (
    "mode",
    "samples",
    "start",
    "displacement",
    "error_metric",
    "error_window_start",
    "statistic",
    "error_reference",
)
_PD_KEYS = ("kp", "kd", "pretension", "feedforward")
_KEYS = ("name", *_TOLERANCE_KEYS, *_PD_KEYS, "trajectory", "pairing")


@dataclass(frozen=True)
class Reading:
    """One reading of the paper's unknowns.

    Attributes:
        name: a label, unique in the table.
        tolerance: overrides of the ``[tolerance]`` study, by key (SI units).
        pd: overrides of the ``[pd]`` controller, by key (N/m, N s/m, N).
        trajectory: a name of ``readings.trajectories``, or ``"file"``.
        pairing: the permutation of the platform vertices (:mod:`cdrpm_ref.rigid.pairings`), or
            None for the file's robot.
    """

    name: str
    tolerance: dict[str, Any]
    pd: dict[str, Any]
    trajectory: str = "file"
    pairing: tuple[int, ...] | None = None


@dataclass(frozen=True)
class ReadingsTable:
    """The readings of a study.

    Attributes:
        readings: in the file's order.
        trajectories: named trajectories the readings may use (SinusoidTrajectory).
        screened_pairings: k best and k worst pairings by the screen added at run time.
    """

    readings: tuple[Reading, ...]
    trajectories: dict[str, Any]
    screened_pairings: int


def _pairing(table: Table) -> tuple[int, ...]:
    raw = table.data["pairing"]
    if isinstance(raw, str):
        name = table.string("pairing", choices=tuple(PAIRINGS))
        return permutation_of_signs(PAIRINGS[name])
    if isinstance(raw, list) and len(raw) == 3:
        signs = table.vector("pairing", 3)
        if not np.all(np.abs(signs) == 1.0):
            raise table.error("pairing", "sign factors must be +1 or -1")
        return permutation_of_signs((float(signs[0]), float(signs[1]), float(signs[2])))
    values = table.vector("pairing", 8)
    perm = tuple(int(v) for v in values)
    if not np.all(values == np.array(perm)) or sorted(perm) != list(range(8)):
        raise table.error("pairing", "expected a name, 3 sign factors or a permutation of 0..7")
    return perm


def read_readings(top: Table, read_trajectory: Any) -> ReadingsTable:
    """``[readings]``: the readings (each checked against the schema); ``read_trajectory``
    reads a ``[trajectory]``-like table (:func:`bench.scenario.sections.read_trajectory`)."""
    table = top.table("readings", required=True)
    table.expect("list", "trajectories", "screened_pairings")
    screened = table.integer("screened_pairings", 0, minimum=0)
    named: dict[str, Any] = {}
    trajs = table.table("trajectories")
    for name in trajs.data:
        named[name] = read_trajectory(Table(top.file, "", {"trajectory": trajs.data[name]}))
    trajs.used.update(trajs.data)
    trajs.finish()
    raw = table.get("list", None)
    if not isinstance(raw, list) or not raw:
        raise table.error("list", "missing or empty, expected a list of reading tables")
    readings: list[Reading] = []
    for i, item in enumerate(raw):
        if not isinstance(item, dict):
            raise table.error(f"list[{i}]", "expected a table")
        row = Table(top.file, f"readings.list[{i}]", item)
        row.expect(*_KEYS)
        name = row.string("name")
        if any(r.name == name for r in readings):
            raise row.error("name", f"{name!r} appears twice")
        tol = {k: row.data[k] for k in _TOLERANCE_KEYS if row.has(k)}
        pd = {k: row.data[k] for k in _PD_KEYS if row.has(k)}
        row.used.update(tol)
        row.used.update(pd)
        traj = row.string("trajectory", "file")
        if traj != "file" and traj not in named:
            raise row.error("trajectory", f'{traj!r}, expected "file" or one of {sorted(named)}')
        pairing = _pairing(row) if row.has("pairing") else None
        row.finish()
        readings.append(Reading(name, tol, pd, traj, pairing))
    table.finish()
    return ReadingsTable(tuple(readings), named, screened)


def apply_reading(scenario: Scenario, reading: Reading, index: int) -> Scenario:
    """The tolerance study of one reading: the file's scenario with the reading's overrides,
    each value checked by the file's own section readers (:mod:`bench.scenario.sections`)."""
    assert scenario.readings is not None
    assert scenario.tolerance is not None
    file = str(scenario.path)
    where = f"readings.list[{index}]"

    def merged(section: str, base: Any, over: dict[str, Any]) -> dict[str, Any]:
        data = {f.name: getattr(base, f.name) for f in dataclasses.fields(base)}
        data = {
            k: (v.tolist() if isinstance(v, np.ndarray) else list(v) if isinstance(v, tuple) else v)
            for k, v in data.items()
        }
        data = {k: v for k, v in data.items() if v is not None}
        return {section: {**data, **over}}

    try:
        top = Table(file, "", merged("tolerance", scenario.tolerance, reading.tolerance))
        tolerance = sections.read_tolerance(top, scenario.time, scenario.robot)
        trajectory = (
            scenario.trajectory
            if reading.trajectory == "file"
            else scenario.readings.trajectories[reading.trajectory]
        )
        robot = scenario.robot
        if reading.pairing is not None:
            robot = robot.replace(
                platform_anchors=platform_anchors(robot, reading.pairing),
                name="kntu_cdrpm_" + "".join(map(str, reading.pairing)),
            )
        assert scenario.pd is not None
        pd_data = merged("pd", scenario.pd, reading.pd)
        pd_data["pd"].pop("control_period", None)
        pd = sections.read_pd(Table(file, "", pd_data), robot, scenario.time)
    except ScenarioError as exc:
        # name the reading's own key: "<file>: readings.list[i].<key>: problem"
        text = str(exc).removeprefix(f"{file}: ")
        key, _, problem = text.partition(": ")
        leaf = key.split(".")[-1]
        raise ScenarioError(file, f"{where}.{leaf}", problem) from None
    except CdrpmError as exc:
        raise ScenarioError(file, f"{where}.pairing", str(exc)) from None
    assert trajectory is not None
    start = trajectory.components(0.0)
    return replace(
        scenario,
        robot=robot,
        pd=pd,
        trajectory=trajectory,
        tolerance=tolerance,
        position=start[:3],
        rotation_vector=start[3:],
    )
