"""Reading a ``kind = "calibration"`` scenario file and its measurements (a CSV file).

The file holds ``kind``, ``description``, ``[robot]`` (the drawing: the nominal robot, a preset
or a file, as in every kind) and ``[calibration]`` with ``method``, ``length_offsets``,
``identify``, ``reading_noise``, ``pose_noise``, ``angle_noise`` and either ``measurements`` (a
CSV file relative to the scenario) or ``[calibration.simulate]`` (a built robot drawn and
measured by the run), with ``[calibration.validation]`` beside a simulated study. Keys,
units and defaults: ``docs/scenarios.md``, "Calibration".

The measurements file is UTF-8 CSV with a header row: ``x, y, z`` (position of G in A [m]),
``qw, qx, qy, qz`` (unit quaternion of B in A), then ``L1 .. Ln`` (encoder readings [m]); the
pose columns may be left out for self-calibration. Every problem is a one-line
:class:`ScenarioError` naming the file and the line or column, raised before anything runs.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import math
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np

from bench.engines import ENGINES as ENGINE_CLASSES
from bench.engines import MEASURING_ENGINE, VALIDATION_ENGINES
from bench.scenario.inputs import decode_text, display_path, file_sha256, read_bytes
from cdrpm_ref.calibration import GROUPS
from cdrpm_ref.calibration.identify import gauge_coordinates
from cdrpm_ref.calibration.model import (
    QUATERNION_TOLERANCE,
    KinematicParameters,
    Layout,
    non_unit_quaternion,
)
from cdrpm_ref.rigid.robot import Robot
from cdrpm_ref.rotation import Array

from .engine_free import engine_free_scenario
from .schema import (
    CalibrationData,
    CalibrationSimulation,
    CalibrationStudy,
    CalibrationValidation,
    Scenario,
    TimeGrid,
)
from .sections import read_robot, robot_file
from .table import ScenarioError, Table, read_description, readonly

#: The top-level keys of a calibration scenario.
KEYS = ("kind", "description", "robot", "calibration")
#: The keys of ``[calibration]``.
CALIBRATION_KEYS = (
    "method",
    "length_offsets",
    "identify",
    "reading_noise",
    "pose_noise",
    "angle_noise",
    "measurements",
    "simulate",
    "validation",
)
#: The pose columns of a measurements file, in their order.
POSE_COLUMNS = ("x", "y", "z", "qw", "qx", "qy", "qz")
#: The default reading noises of the validation's sweep [m].
SWEEP_NOISE = (1e-7, 3e-7, 1e-6, 3e-6, 1e-5)
#: The most poses a simulated study measures: its measurements file (about 300 bytes a pose
#: of 8 cables) is read back under the input limit of 1 MiB.
MAX_SIMULATED_POSES = 2000
#: The most random candidates of a greedy design.
MAX_CANDIDATES = 100_000
#: How a measurements file is named in messages about its type.
CSV_FILE = "a regular .csv file"


def reading_columns(n: int) -> tuple[str, ...]:
    """``L1 .. Ln``: the reading columns of n cables."""
    return tuple(f"L{i + 1}" for i in range(n))


def measurements_csv(readings: Array, positions: Array | None, quaternions: Array | None) -> str:
    """The text of a measurements file: header, then one row per pose, every number written
    with 17 significant digits (read back exactly).

    Args:
        readings: (N, n) encoder readings [m].
        positions: (N, 3) positions of G in A [m], or None to leave the pose columns out.
        quaternions: (N, 4) unit quaternions of B in A, or None.
    """
    n = readings.shape[1]
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    with_poses = positions is not None and quaternions is not None
    writer.writerow([*(POSE_COLUMNS if with_poses else ()), *reading_columns(n)])
    for k in range(readings.shape[0]):
        pose = [*positions[k], *quaternions[k]] if with_poses else []  # type: ignore[index]
        writer.writerow([f"{v:.17g}" for v in (*pose, *readings[k])])
    return out.getvalue()


def read_measurements(path: Path, file: str, n: int, need_poses: bool) -> CalibrationData:
    """The measurements of a CSV file (see the module's docstring).

    Args:
        path: the file.
        file: the file as shown in messages.
        n: number of cables (the columns ``L1 .. Ln``).
        need_poses: whether the pose columns are required (external calibration).

    Raises:
        ScenarioError: the file is not a readable UTF-8 file, a column is missing or
            unexpected, a cell is not a finite number, a row has the wrong number of cells,
            or a quaternion's norm is off 1 by more than :data:`QUATERNION_TOLERANCE`;
            naming the file and the line or column.
    """
    text = decode_text(read_bytes(path, file, CSV_FILE), file, "CSV")
    rows = list(csv.reader(io.StringIO(text)))
    lines = [i + 1 for i, row in enumerate(rows) if any(c.strip() for c in row)]
    rows = [row for row in rows if any(c.strip() for c in row)]
    if not rows:
        raise ScenarioError(file, None, "empty, expected a header row and one row per pose")
    header = [c.strip() for c in rows[0]]
    readings_cols = reading_columns(n)
    expected = (*POSE_COLUMNS, *readings_cols)
    for name in header:
        if header.count(name) > 1:
            raise ScenarioError(file, None, f"column {name!r} appears twice")
        if name not in expected:
            raise ScenarioError(
                file, None, f"column {name!r}: unexpected (the columns are {', '.join(expected)})"
            )
    has_pose = [c in header for c in POSE_COLUMNS]
    if any(has_pose) and not all(has_pose) or (need_poses and not all(has_pose)):
        missing = next(c for c in POSE_COLUMNS if c not in header)
        why = (
            "external calibration needs the measured poses" if need_poses else "a pose needs all 7"
        )
        raise ScenarioError(file, None, f"column {missing!r}: missing ({why})")
    for name in readings_cols:
        if name not in header:
            raise ScenarioError(file, None, f"column {name!r}: missing ({n} cables)")
    values = np.empty((len(rows) - 1, len(header)))
    for k, row in enumerate(rows[1:]):
        line = lines[k + 1]
        if len(row) != len(header):
            raise ScenarioError(
                file, None, f"line {line}: {len(row)} cells, expected {len(header)}"
            )
        for j, cell in enumerate(row):
            try:
                x = float(cell)
            except ValueError:
                raise ScenarioError(
                    file, None, f"line {line}, column {header[j]}: {cell.strip()!r} is not a number"
                ) from None
            if not math.isfinite(x):
                raise ScenarioError(
                    file, None, f"line {line}, column {header[j]}: {x}, expected a finite number"
                )
            values[k, j] = x
    if values.shape[0] == 0:
        raise ScenarioError(file, None, "a header and no rows, expected one row per pose")
    col = {name: values[:, header.index(name)] for name in header}
    readings = np.stack([col[c] for c in readings_cols], axis=1)
    positions = quaternions = None
    if all(has_pose):
        positions = np.stack([col[c] for c in POSE_COLUMNS[:3]], axis=1)
        quaternions = np.stack([col[c] for c in POSE_COLUMNS[3:]], axis=1)
        off = non_unit_quaternion(quaternions)
        if off is not None:
            k, norm = off
            raise ScenarioError(
                file,
                None,
                f"line {lines[k + 1]}: quaternion (qw, qx, qy, qz) has norm {norm:.9g}, "
                f"expected 1 within {QUATERNION_TOLERANCE:g}",
            )
        quaternions = quaternions / np.linalg.norm(quaternions, axis=1)[:, None]
        readonly(positions, quaternions)
    readonly(readings)
    return CalibrationData(path, readings, positions, quaternions)


def count_problem(
    method: str, groups: tuple[str, ...], drawing: KinematicParameters, n_poses: int
) -> str | None:
    """Why ``n_poses`` poses cannot identify the groups (fewer readings than unknowns), or
    None. External calibration needs N n >= p readings; self-calibration N (n - 6) >= p, each
    pose taking six of its n readings, and more than six cables."""
    n = drawing.n_cables
    if method == "self":
        layout = Layout.of(groups, n, gauge_coordinates(drawing, groups))
        if n <= 6:
            return f"{n} cables; self-calibration needs more than 6"
        have = n_poses * (n - 6)
        if have < layout.size:
            return (
                f"{n_poses} poses give {have} readings beyond their poses' 6 unknowns each, "
                f"fewer than the {layout.size} parameters identified"
            )
        return None
    layout = Layout.of(groups, n)
    if n_poses * n < layout.size:
        return (
            f"{n_poses} poses give {n_poses * n} readings, fewer than the {layout.size} "
            "parameters identified"
        )
    return None


def _groups(cal: Table, length_offsets: bool) -> tuple[str, ...]:
    """``identify``: the estimated groups, in the order of GROUPS."""
    default = ("frame_anchors", "platform_anchors", *(("offsets",) if length_offsets else ()))
    chosen = cal.choices("identify", GROUPS, default)
    if "offsets" in chosen and not length_offsets:
        raise cal.error("identify", '"offsets" with length_offsets = false (the offsets are 0)')
    if length_offsets and "offsets" not in chosen:
        raise cal.error(
            "identify", 'leaves out "offsets" while length_offsets = true (readings carry them)'
        )
    return tuple(g for g in GROUPS if g in chosen)


def _simulation(cal: Table, length_offsets: bool) -> CalibrationSimulation:
    """``[calibration.simulate]``: the built robot's draw, the engine, the pose design."""
    sim = cal.table("simulate")
    sim.expect(
        "seed", "engine", "frame_radius", "platform_radius", "offset_range", "poses", "design",
        "candidates", "low", "high", "max_angle",
    )  # fmt: skip
    seed = sim.integer("seed", minimum=0)
    engine = sim.string("engine", MEASURING_ENGINE, choices=tuple(ENGINE_CLASSES))
    frame_radius = sim.number("frame_radius", minimum=0.0, unit="m")
    platform_radius = sim.number("platform_radius", minimum=0.0, unit="m")
    if length_offsets:
        lo, hi = sim.vector("offset_range", 2)
        if hi < lo:
            raise sim.error("offset_range", f"[{lo:g}, {hi:g}], its low above its high")
    else:
        sim.forbid("offset_range", "only with length_offsets = true")
        lo = hi = 0.0
    poses = sim.integer("poses", minimum=1)
    design = sim.string("design", "box", choices=("box", "greedy"))
    if design == "greedy":
        candidates = sim.integer("candidates", 10 * poses, minimum=poses)
    else:
        sim.forbid("candidates", 'only for design = "greedy"')
        candidates = poses
    low = sim.vector("low", 3)
    high = sim.vector("high", 3)
    if np.any(high < low):
        raise sim.error("high", f"{high.tolist()} below low {low.tolist()} on some axis")
    max_angle = sim.number("max_angle", minimum=0.0, unit="rad")
    if poses > MAX_SIMULATED_POSES:
        raise sim.error(
            "poses",
            f"{poses}, above {MAX_SIMULATED_POSES} (the measurements file it writes and reads "
            "back must stay under the 1 MiB input limit)",
        )
    if candidates > MAX_CANDIDATES:
        raise sim.error("candidates", f"{candidates}, above {MAX_CANDIDATES}")
    sim.finish()
    readonly(low, high)
    return CalibrationSimulation(
        seed, engine, frame_radius, platform_radius, (float(lo), float(hi)), poses, design,
        candidates, low, high, max_angle,
    )  # fmt: skip


def _validation(
    path: Path, cal: Table, robot: Robot, load: Callable[[Path, tuple[Path, ...]], Scenario]
) -> CalibrationValidation:
    """``[calibration.validation]``: the PD scenario, its robot replaced by the drawing."""
    val = cal.table("validation", required=True)
    val.expect("pd_scenario", "engines", "duration", "sweep_reading_noise", "sweep_draws")
    name = val.string("pd_scenario")
    pd_path = Path(os.path.normpath(path.parent / name))
    if not pd_path.is_file():
        raise val.error("pd_scenario", f"{name!r}: no such scenario file ({pd_path})")
    try:
        base = load(pd_path, (path,))
    except ScenarioError as exc:
        raise val.error("pd_scenario", f"{name!r}: {exc}") from None
    if base.kind != "pd":
        raise val.error("pd_scenario", f"{name!r} is a {base.kind!r} scenario, expected 'pd'")
    if base.robot.n_cables != robot.n_cables:
        raise val.error(
            "pd_scenario",
            f"{name!r}: its robot has {base.robot.n_cables} cables, the drawing {robot.n_cables}",
        )
    engines = val.choices("engines", VALIDATION_ENGINES, VALIDATION_ENGINES)
    assert base.pd is not None
    duration = val.number("duration", base.time.duration, positive=True, unit="s")
    if duration > base.time.duration:
        raise val.error("duration", f"{duration:g} s, longer than the PD scenario's")
    periods = duration / base.pd.control_period
    samples = duration / base.time.sample_dt
    if (
        abs(periods - round(periods)) > 1e-9 * periods
        or abs(samples - round(samples)) > 1e-9 * samples
    ):
        raise val.error("duration", f"{duration:g} s is not a whole number of samples")
    noise = val.vector("sweep_reading_noise", None, np.array(SWEEP_NOISE))
    if noise.size == 0 or np.any(noise <= 0):
        raise val.error("sweep_reading_noise", "expected a non-empty list of noises > 0 [m]")
    draws = val.integer("sweep_draws", 8, minimum=1)
    if draws * noise.size > 1000:
        raise val.error("sweep_draws", f"{draws} x {noise.size} levels, above 1000 closed loops")
    val.finish()
    readonly(noise)
    scenario = dataclasses.replace(
        base,
        robot=robot.replace(cable_density=base.robot.cable_density),
        time=TimeGrid(duration, base.time.sample_dt),
    )
    return CalibrationValidation(pd_path, scenario, engines, noise, draws)


def load_calibration(
    path: Path,
    top: Table,
    scenario_id: str,
    load: Callable[[Path, tuple[Path, ...]], Scenario],
) -> Scenario:
    """The scenario of a calibration file: the drawing's robot, no engine of its own (the
    validation's engines when simulated), gravity that of the validation's PD scenario.

    Args:
        path: this file.
        top: its top-level table.
        scenario_id: its id.
        load: the scenario loader, for the validation's PD scenario.

    Raises:
        ScenarioError: a key outside the schema, a bad value, a bad measurements file, fewer
            readings than parameters; naming the file and the key, line or column.
    """
    for k in top.data:
        if k not in KEYS:
            raise top.error(
                k, 'not part of a kind = "calibration" scenario (it holds only '
                + ", ".join(KEYS) + ")",
            )  # fmt: skip
    top.string("kind", choices=("calibration",))
    description = read_description(top)
    robot = read_robot(top, path.parent)
    cal = top.table("calibration", required=True)
    cal.expect(*CALIBRATION_KEYS)
    method = cal.string("method", choices=("external", "self"))
    length_offsets = cal.boolean("length_offsets", True)
    groups = _groups(cal, length_offsets)
    reading_noise = cal.number("reading_noise", positive=True, unit="m")
    pose_noise = cal.number("pose_noise", 0.0, minimum=0.0, unit="m")
    angle_noise = cal.number("angle_noise", 0.0, minimum=0.0, unit="rad")
    params = KinematicParameters.of_robot(robot)
    if method == "self" and robot.pulleys is not None:
        raise cal.error(
            "method",
            '"self" over pulleys: their entry vectors tie the frame\'s orientation '
            'that its datum takes as free; use "external"',
        )
    if method == "self" and robot.n_cables <= 6:
        raise cal.error(
            "method", f'"self" needs more than 6 cables, the robot has {robot.n_cables}'
        )
    named = robot_file(top, path.parent)
    inputs = tuple((f, file_sha256(f)) for f in ((path,) if named is None else (path, named)))
    data: CalibrationData | None = None
    simulate: CalibrationSimulation | None = None
    validation: CalibrationValidation | None = None
    if cal.has("simulate"):
        cal.forbid("measurements", "not with [calibration.simulate] (the run writes them)")
        if robot.pulleys is not None:
            raise cal.error(
                "simulate",
                "over pulleys: its validation's closed loop runs compiled kernels, "
                "which take straight cables only; calibrate measured data (measurements)",
            )
        simulate = _simulation(cal, length_offsets)
        if method == "self" and "platform_anchors" in groups:
            raise cal.error(
                "identify",
                "a simulated self-calibration identifies frame_anchors and offsets: the datum "
                "of the platform anchors moves frame B off G, which the validation's closed "
                "loop cannot take",
            )
        problem = count_problem(method, groups, params, simulate.poses)
        if problem is not None:
            raise cal.error("simulate.poses", problem)
        validation = _validation(path, cal, robot, load)
        inputs = (*inputs, *validation.scenario.inputs)
    else:
        cal.forbid("validation", "only with [calibration.simulate]")
        name = cal.string("measurements")
        csv_path = Path(os.path.normpath(path.parent / name))
        shown = display_path(csv_path)
        data = read_measurements(csv_path, shown, robot.n_cables, method == "external")
        problem = count_problem(method, groups, params, data.readings.shape[0])
        if problem is not None:
            raise ScenarioError(shown, None, problem)
        inputs = (*inputs, (csv_path, file_sha256(csv_path)))
    cal.finish()
    top.finish()
    study = CalibrationStudy(
        method, length_offsets, groups, reading_noise, pose_noise, angle_noise, data, simulate,
        validation,
    )  # fmt: skip
    gravity = np.array([0.0, 0.0, -9.81]) if validation is None else validation.scenario.gravity
    return engine_free_scenario(
        scenario_id,
        path,
        "calibration",
        description,
        gravity,
        robot,
        TimeGrid(0.0, 1.0),
        inputs,
        calibration=study,
    )
