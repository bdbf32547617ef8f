"""Readers of a scenario file's sections: one function per table, each checking its keys
against the schema (:mod:`bench.scenario.schema`) through :class:`Table`.

Each reader takes the top-level table and returns the section's dataclass (or arrays), or
raises :class:`ScenarioError` naming the file and the dotted key. Engine settings are the
engines' own: :func:`read_engines` asks each engine class (:data:`bench.engines.ENGINES`) to
resolve its table, and :func:`check_steps` asks it for its fixed step.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any

import numpy as np

import bench.scenario.defaults as defaults
from bench.engines import ENGINES as ENGINE_CLASSES
from bench.engines.base import SettingError
from bench.robots.names import name_problem
from bench.scenario.desired import RAMPS, TRAJECTORY_TYPES, SinusoidTrajectory
from bench.scenario.inputs import read_toml
from bench.scenario.limits import check_grid_points
from cdrpm_ref.errors import CdrpmError
from cdrpm_ref.rigid.pulley import Pulleys
from cdrpm_ref.rigid.robot import PAIRINGS, Robot
from cdrpm_ref.rotation import Array
from cdrpm_ref.workspaces.geometric import CRITERIA

from .schema import (
    ENGINES,
    PAPER_ORIENTATION_TARGET,
    PULLEY_KEYS,
    Comparison,
    PdController,
    TimeGrid,
    ToleranceStudy,
    WorkspaceStudy,
)
from .table import ScenarioError, Table, kind_of, readonly, whole_multiple

_ROBOT_KEYS = (
    "preset",
    "pairing",
    "frame_anchors",
    "platform_anchors",
    "mass",
    "inertia",
    "cable_density",
    "cable_weight",
    "tension_min",
    "tension_max",
    "home_position",
    "home_rotation_vector",
    "name",
    "cable_stiffness",
    "cable_damping",
    *PULLEY_KEYS,
)


def read_engines(top: Table) -> tuple[tuple[str, ...], dict[str, dict[str, Any]]]:
    """``engines``: a list of names, or a table of ``name -> settings table``.

    Returns:
        The engines that run the scenario, in the file's order, and the settings of every
        known engine (each engine's defaults overridden by its table).
    """
    value = top.get("engines", list(ENGINES))
    given: dict[str, dict[str, Any]] = {}
    if isinstance(value, list):
        names = top.choices("engines", ENGINES, ENGINES)
        given = {name: {} for name in names}
    elif isinstance(value, dict):
        if not value:
            raise top.error("engines", "an empty table, expected at least one engine")
        for name, settings in value.items():
            if name not in ENGINES:
                raise top.error(f"engines.{name}", f"unknown engine, expected one of {ENGINES}")
            if not isinstance(settings, dict):
                raise top.error(f"engines.{name}", f"{kind_of(settings)}, expected a table")
            given[name] = settings
        names = tuple(value)
    else:
        raise top.error("engines", f"{kind_of(value)}, expected a list of engine names")
    settings_out: dict[str, dict[str, Any]] = {}
    for name in ENGINES:
        engine = ENGINE_CLASSES[name]
        table = Table(top.file, f"engines.{name}", given.get(name, {}))
        table.expect(*engine.SETTINGS)
        try:
            settings_out[name] = engine.resolve(table.data)
        except SettingError as exc:
            raise table.error(exc.key, exc.problem) from None
        table.used.update(engine.SETTINGS)
        table.finish()
    return names, settings_out


def check_steps(
    top: Table,
    engines: tuple[str, ...],
    settings: dict[str, dict[str, Any]],
    interval: float,
    what: str,
) -> None:
    """Every fixed-step engine that runs must reach ``interval`` [s] in whole steps.

    Args:
        top: the top-level table, for messages.
        engines: the engines that run the scenario.
        settings: their resolved settings, by name.
        interval: the interval to reach [s] (the output spacing, the control period).
        what: how the interval reads in a message, e.g. ``"time.sample_dt = 0.001 s"``.
    """
    for name in engines:
        step = ENGINE_CLASSES[name].fixed_step(settings[name])
        if step is not None and not whole_multiple(interval, step):
            raise top.error(
                f"engines.{name}.timestep", f"{step:g} s: {what} is not a whole number of steps"
            )


def read_robot(top: Table, folder: Path | None = None) -> Robot:
    """``[robot]``: a preset with overrides, every field given, or ``file`` (a robot file's
    ``[robot]`` table, relative to ``folder``, the scenario's folder) with overrides beside it;
    built and validated."""
    table = top.table("robot", required=True)
    if table.has("file"):
        base_file, base = _robot_file(table, folder)
        _build_robot(Table(base_file, "robot", dict(base)))  # the file alone must be valid
        merged = {**base, **{k: v for k, v in table.data.items() if k != "file"}}
        table = Table(top.file, "robot", merged)
    return _build_robot(table)


def robot_file(top: Table, folder: Path | None = None) -> Path | None:
    """The robot file named by ``robot.file`` (relative to ``folder``, the scenario's
    folder), or None when the ``[robot]`` table names none."""
    table = top.table("robot", required=True)
    return _named_file(table, folder) if table.has("file") else None


def _named_file(table: Table, folder: Path | None) -> Path:
    """The path of ``robot.file``, relative to ``folder`` unless absolute."""
    path = Path(table.string("file"))
    if not path.is_absolute() and folder is not None:
        path = Path(os.path.normpath(folder / path))  # shown in messages: no "a/../"
    return path


def _robot_file(table: Table, folder: Path | None) -> tuple[str, dict[str, Any]]:
    """The file named by ``robot.file`` and its ``[robot]`` table."""
    name = table.string("file")
    path = _named_file(table, folder)
    if not path.exists():
        raise table.error("file", f"{name!r}: no such robot file ({path})")
    data = read_toml(path, str(path))  # UTF-8 TOML from a regular file, as scenario files
    base = data.get("robot")
    if not isinstance(base, dict):
        raise ScenarioError(str(path), "robot", "missing, expected a [robot] table")
    if "file" in base:
        raise ScenarioError(str(path), "robot.file", "a robot file cannot name another one")
    for k in ("cable_stiffness", "cable_damping"):  # read from the scenario's table only
        if k in base:
            raise ScenarioError(
                str(path),
                f"robot.{k}",
                "not in a robot file (the robot's rigid description): give it in the "
                "scenario's [robot] table, beside file",
            )
    return str(path), base


#: The pulley model's field names (:class:`cdrpm_ref.rigid.pulley.Pulleys`) -> the ``[robot]``
#: keys that give them; the robot's own ``pulleys`` field is their placement.
_PULLEY_FIELDS = {
    "fixed_location": "pulley_fixed_locations",
    "cable_entry_vector": "pulley_entry_vectors",
    "pulley_radius": "pulley_radii",
    "pulleys": "pulley_fixed_locations",
}


def _pulley_key(message: str) -> tuple[str, str]:
    """The ``[robot]`` key a pulley model's message is about, and the message."""
    for name, key in _PULLEY_FIELDS.items():
        for head in (name + ": ", name + " of "):
            if message.startswith(head):
                return key, message.removeprefix(head)
    return "", message


def _read_pulleys(table: Table) -> Pulleys | None:
    """The pulleys of a ``[robot]`` table (all three keys, or none), or None."""
    given = [k for k in PULLEY_KEYS if table.has(k)]
    if not given:
        return None
    for k in PULLEY_KEYS:
        if not table.has(k):
            raise table.error(k, f"missing: {given[0]} is given, and a pulley needs all of "
                              f"{', '.join(PULLEY_KEYS)}")  # fmt: skip
    locations = table.rows("pulley_fixed_locations", 3)
    vectors = table.rows("pulley_entry_vectors", 3)
    raw = table.data["pulley_radii"]
    radii = (
        table.vector("pulley_radii")
        if isinstance(raw, list)
        else table.number("pulley_radii", unit="m")
    )
    try:
        return Pulleys(locations, vectors, radii)
    except CdrpmError as exc:
        key, problem = _pulley_key(str(exc))
        raise table.error(key or "pulley_fixed_locations", problem) from None


def _build_robot(table: Table) -> Robot:
    """The robot of a ``[robot]`` table (no ``file`` key), built and validated."""
    table.expect(*_ROBOT_KEYS)
    preset = table.string("preset", choices=("kntu_cdrpm",)) if table.has("preset") else None
    args: dict[str, Any] = {}
    pairing: str | tuple[float, float, float] = "crossed"
    if preset is None:
        table.forbid("pairing", 'only with preset = "kntu_cdrpm"')
    elif table.has("pairing"):
        raw = table.data["pairing"]
        if isinstance(raw, list):
            signs = table.vector("pairing", 3)
            pairing = (float(signs[0]), float(signs[1]), float(signs[2]))
        else:
            pairing = table.string("pairing", choices=tuple(PAIRINGS))
    required = preset is None
    for k in ("frame_anchors", "platform_anchors"):
        if required or table.has(k):
            args[k] = table.rows(k, 3)
    if required or table.has("mass"):
        args["mass"] = table.number("mass", unit="kg")
    if required or table.has("inertia"):
        raw = table.data.get("inertia")
        if isinstance(raw, list) and raw and isinstance(raw[0], list):
            args["inertia"] = table.rows("inertia", 3)
        else:
            args["inertia"] = table.vector("inertia", 3)
    if table.has("cable_density"):
        args["cable_density"] = table.number("cable_density", unit="kg/m")
    if table.has("cable_weight"):
        args["cable_weight"] = table.boolean("cable_weight", False)
    for k in ("tension_min", "tension_max"):
        if table.has(k):
            raw = table.data[k]
            args[k] = table.vector(k) if isinstance(raw, list) else table.number(k, unit="N")
    for k in ("home_position", "home_rotation_vector"):
        if table.has(k):
            args[k] = table.vector(k, 3)
    table.used.update({"cable_density", "tension_min", "tension_max"})
    table.used.update({"home_position", "home_rotation_vector"})
    if table.has("name"):
        args["name"] = table.string("name")
        problem = name_problem(args["name"])
        if problem is not None:
            raise table.error("name", problem)
    table.used.update({"name", "cable_stiffness", "cable_damping"})  # read by read_cables
    pulleys = _read_pulleys(table)
    if pulleys is not None:
        args["pulleys"] = pulleys
    table.finish()
    try:
        if preset == "kntu_cdrpm":
            return Robot.kntu_cdrpm(pairing, **args)
        return Robot(**args)
    except CdrpmError as exc:
        field, _, problem = str(exc).partition(": ")
        if field == "pulleys":
            field = _PULLEY_FIELDS[field]
        raise ScenarioError(table.file, f"robot.{field}", problem or str(exc)) from None


def read_time(top: Table) -> TimeGrid:
    """``[time]``: the output grid [s]."""
    table = top.table("time", required=True)
    table.expect("duration", "sample_dt")
    duration = table.number("duration", positive=True, unit="s")
    sample_dt = table.number("sample_dt", 1e-3, positive=True, unit="s")
    table.finish()
    if not whole_multiple(duration, sample_dt):
        raise table.error(
            "duration", f"{duration:g} s is not a whole number of sample_dt = {sample_dt:g} s"
        )
    return TimeGrid(duration, sample_dt)


def read_comparison(top: Table, grid: TimeGrid, robot: Robot) -> Comparison:
    """``[comparison]``: the engine-versus-reference tolerances [m, rad] and window [s]; the
    position tolerance's default scales with the robot's frame
    (:func:`bench.scenario.defaults.position_tolerance`)."""
    table = top.table("comparison")
    table.expect(*(f.name for f in dataclasses.fields(Comparison)))
    comparison = Comparison(
        position_tolerance=table.number(
            "position_tolerance", defaults.position_tolerance(robot), positive=True, unit="m"
        ),
        orientation_tolerance=table.number(
            "orientation_tolerance", defaults.ORIENTATION_TOLERANCE, positive=True, unit="rad"
        ),
        compare_until=table.number("compare_until", grid.duration, positive=True, unit="s"),
        massless_reference=table.boolean("massless_reference", True),
        step_divisions=read_divisions(table),
    )
    table.finish()
    if comparison.compare_until > grid.duration * (1 + 1e-12):
        raise table.error(
            "compare_until",
            f"{comparison.compare_until:g} s, beyond time.duration = {grid.duration:g} s",
        )
    return comparison


#: Highest step division of a step study (``comparison.step_divisions``).
MAX_DIVISION = 64
#: Highest tension correction gain per control period (``pd.tension_gain``).
MAX_TENSION_GAIN = 1.0


def read_divisions(table: Table) -> tuple[int, ...]:
    """``comparison.step_divisions``: at least three integers, 1 first, strictly increasing,
    each at most :data:`MAX_DIVISION`; ``()`` when absent."""
    value = table.get("step_divisions", None)
    if value is None:
        return ()
    key = "step_divisions"
    if not isinstance(value, list) or len(value) < 3:
        raise table.error(key, f"{kind_of(value)}, expected a list of at least 3 integers")
    for i, d in enumerate(value):
        if not isinstance(d, int) or isinstance(d, bool) or not 1 <= d <= MAX_DIVISION:
            raise table.error(f"{key}[{i}]", f"{d!r}, expected an integer from 1 to {MAX_DIVISION}")
    if value[0] != 1 or any(b <= a for a, b in zip(value, value[1:], strict=False)):
        raise table.error(key, f"{value}, must start at 1 and increase strictly")
    return tuple(value)


def read_controller_stiffness(table: Table, robot: Robot) -> Array | None:
    """``pd.controller_cable_stiffness``: one EA [N] or one per cable, each finite and > 0;
    None when absent."""
    key = "controller_cable_stiffness"
    if not table.has(key):
        return None
    raw = table.get(key, None)
    n = robot.n_cables
    arr = table.numbers(key, raw if isinstance(raw, list) else [raw])
    if arr.size not in (1, n):
        raise table.error(key, f"{arr.size} values, expected 1 or {n} (one per cable)")
    if np.any(~(arr > 0)):
        raise table.error(key, f"{arr.min():g} N, EA must be > 0")
    out = arr if arr.size == n else np.full(n, float(arr[0]))
    readonly(out)
    return out


def read_pd(top: Table, robot: Robot, grid: TimeGrid) -> PdController:
    """``[pd]``: the controller, its gains [N/m, N s/m] and rate [Hz]; the gains' defaults
    are relative to the robot (:func:`bench.scenario.defaults.pd_gains`)."""
    table = top.table("pd", required=True)
    table.expect(*(f.name for f in dataclasses.fields(PdController)))
    kp0, kd0 = defaults.pd_gains(robot)
    if kp0 is None and not table.has("kp"):
        raise table.error(
            "kp",
            "missing, and no default for this robot: M^-1 J^T J is singular at its home pose "
            "(Jacobian of rank < 6), so give pd.kp",
        )
    pd = PdController(
        kp=table.number("kp", kp0, positive=True, unit="N/m"),
        kd=table.number("kd", kd0, minimum=0.0, unit="N s/m"),
        control_rate=table.number("control_rate", 1000.0, positive=True, unit="Hz"),
        feedforward=table.string("feedforward", "inverse_dynamics", ("inverse_dynamics", "none")),
        force_distribution=table.string(
            "force_distribution", "closed_form", ("qp", "closed_form", "improved_closed_form")
        ),
        pretension=table.number("pretension", 100.0, positive=True, unit="N"),
        position_error_bound=table.number("position_error_bound", None, positive=True, unit="m"),
        orientation_error_bound=table.number(
            "orientation_error_bound", None, positive=True, unit="rad"
        ),
        winch=table.string("winch", "force", ("force", "position")),
        tension_gain=table.number("tension_gain", 0.0, minimum=0.0),
        controller_cable_stiffness=read_controller_stiffness(table, robot),
    )
    table.finish()
    if pd.tension_gain > MAX_TENSION_GAIN:
        raise table.error(
            "tension_gain",
            f"{pd.tension_gain:g}, must lie in [0, {MAX_TENSION_GAIN:g}] (a gain per control "
            "period; above 2 EA_c / EA the correction diverges)",
        )
    if pd.winch != "position":
        if pd.tension_gain > 0:
            raise table.error(
                "tension_gain", 'corrects position winches: needs pd.winch = "position"'
            )
        if pd.controller_cable_stiffness is not None:
            raise table.error(
                "controller_cable_stiffness", 'is for position winches: needs pd.winch = "position"'
            )
    outside = np.flatnonzero(
        ~((robot.tension_min < pd.pretension) & (pd.pretension < robot.tension_max))
    )
    if outside.size:
        i = int(outside[0])
        raise table.error(
            "pretension",
            f"{pd.pretension:g} N, must lie strictly between robot.tension_min "
            f"{robot.tension_min[i]:g} N and robot.tension_max {robot.tension_max[i]:g} N"
            + (f" (cable {i})" if not robot.uniform_limits else ""),
        )
    if not whole_multiple(grid.sample_dt, pd.control_period):
        raise table.error(
            "control_rate",
            f"{pd.control_rate:g} Hz: time.sample_dt = {grid.sample_dt:g} s is not a whole "
            f"number of control periods ({pd.control_period:g} s)",
        )
    return pd


def read_trajectory(top: Table) -> SinusoidTrajectory:
    """``[trajectory]``: the desired motion [m, rad, Hz, s]."""
    table = top.table("trajectory", required=True)
    table.expect(*(f.name for f in dataclasses.fields(SinusoidTrajectory)))
    traj = SinusoidTrajectory(
        type=table.string("type", "sinusoid", TRAJECTORY_TYPES),
        centre=table.vector("centre", 6, np.zeros(6)),
        amplitude=table.vector("amplitude", 6, np.zeros(6)),
        frequency=table.vector("frequency", 6, np.zeros(6)),
        phase=table.vector("phase", 6, np.zeros(6)),
        ramp=table.string("ramp", "septic", tuple(RAMPS)),
        ramp_time=table.number("ramp_time", 2.0, positive=True, unit="s"),
    )
    table.finish()
    negative = np.flatnonzero(traj.frequency < 0)
    if negative.size:
        i = int(negative[0])
        raise table.error(f"frequency[{i}]", f"{traj.frequency[i]:g} Hz, must be >= 0")
    readonly(traj.centre, traj.amplitude, traj.frequency, traj.phase)
    return traj


def _radii(table: Table, k: str, default: Array) -> Array:
    """A strictly increasing, non-empty list of radii > 0 [m], ``default`` if absent."""
    radii = table.vector(k, None, default)
    if radii.size == 0:
        raise table.error(k, "empty, expected at least one radius")
    if np.any(radii <= 0):
        raise table.error(k, "radii must be > 0 m")
    if np.any(np.diff(radii) <= 0):
        raise table.error(k, "radii must be strictly increasing")
    return radii


def read_tolerance(top: Table, grid: TimeGrid, robot: Robot) -> ToleranceStudy:
    """``[tolerance]``: the assembly-tolerance study; the radii's defaults scale with the
    robot's frame and platform (:func:`bench.scenario.defaults.radii`)."""
    table = top.table("tolerance", required=True)
    table.expect(*(f.name for f in dataclasses.fields(ToleranceStudy)))
    mode = table.string("mode", "assembly", ("assembly", "model", "directions"))
    study = ToleranceStudy(
        mode=mode,
        samples=table.integer("samples", 200, minimum=1),
        seed=table.integer("seed", 0, minimum=0),
        radii_fixed=_radii(table, "radii_fixed", defaults.radii(robot, "fixed")),
        radii_moving=_radii(table, "radii_moving", defaults.radii(robot, "moving")),
        which=table.choices("which", ("fixed", "moving", "both"), ("fixed", "moving")),
        target_position_error=table.number("target_position_error", 1.5e-5, positive=True),
        target_orientation_error=table.number(
            "target_orientation_error", PAPER_ORIENTATION_TARGET, positive=True
        ),
        percentile=table.number("percentile", 95.0, positive=True),
        error_reference=table.string("error_reference", "nominal", ("desired", "nominal")),
        error_window_start=table.number("error_window_start", 0.0, minimum=0.0, unit="s"),
        paper_ats_fixed=table.number("paper_ats_fixed", None, positive=True, unit="m"),
        paper_ats_moving=table.number("paper_ats_moving", None, positive=True, unit="m"),
        displacement=table.string("displacement", "independent", ("independent", "common")),
        error_metric=table.string("error_metric", "max", ("max", "rms", "final")),
        statistic=table.string("statistic", "percentile", ("percentile", "mean", "max")),
        start=table.string("start", "nominal", ("nominal", "equilibrium")),
    )
    table.finish()
    if study.percentile > 100:
        raise table.error("percentile", f"{study.percentile:g}, must be <= 100")
    if study.error_window_start >= grid.duration:
        raise table.error(
            "error_window_start",
            f"{study.error_window_start:g} s, must be < time.duration = {grid.duration:g} s",
        )
    if "both" in study.which and study.radii_fixed.size != study.radii_moving.size:
        raise table.error(
            "radii_moving",
            f"{study.radii_moving.size} values, expected {study.radii_fixed.size} like "
            'tolerance.radii_fixed (which includes "both": the radii go in pairs)',
        )
    readonly(study.radii_fixed, study.radii_moving)
    return study


def read_open_loop(top: Table, robot: Robot) -> tuple[Array | None, Array | None]:
    """``[open_loop]``: the constant tensions (n,) [N], each within the robot's limits, or the
    winch lengths held still (n,) [m], each > 0 (exactly one of the two)."""
    table = top.table("open_loop", required=True)
    table.expect("tensions", "unstretched_lengths")
    if table.has("tensions") == table.has("unstretched_lengths"):
        raise table.error(
            "tensions", "give exactly one of open_loop.tensions and open_loop.unstretched_lengths"
        )
    if table.has("unstretched_lengths"):
        lengths = table.vector("unstretched_lengths", robot.n_cables)
        table.finish()
        bad = np.flatnonzero(~(lengths > 0))
        if bad.size:
            i = int(bad[0])
            raise table.error(f"unstretched_lengths[{i}]", f"{lengths[i]:g} m, must be > 0")
        readonly(lengths)
        return None, lengths
    tensions = table.vector("tensions", robot.n_cables)
    table.finish()
    for i, tau in enumerate(tensions):
        lo, hi = robot.tension_min[i], robot.tension_max[i]
        if not lo <= tau <= hi:
            raise table.error(
                f"tensions[{i}]",
                f"{tau:g} N, outside [robot.tension_min, robot.tension_max] = [{lo:g}, {hi:g}] N",
            )
    readonly(tensions)
    return tensions, None


def read_initial(top: Table, start: Array) -> tuple[Array, Array, Array, Array]:
    """``[initial]``: position [m], rotation vector [rad], velocity [m/s] and angular velocity
    [rad/s] in A; the pose defaults to ``start`` (6,), the twist to rest."""
    initial = top.table("initial")
    initial.expect("position", "rotation_vector", "velocity", "angular_velocity")
    position = initial.vector("position", 3, start[:3])
    rotation_vector = initial.vector("rotation_vector", 3, start[3:])
    velocity = initial.vector("velocity", 3, np.zeros(3))
    angular_velocity = initial.vector("angular_velocity", 3, np.zeros(3))
    initial.finish()
    return position, rotation_vector, velocity, angular_velocity


def read_disturbance(top: Table) -> Array:
    """``[disturbance]``: the constant wrench ``[force [N]; torque [N m]]`` (6,) at G in A."""
    dist = top.table("disturbance")
    dist.expect("force", "torque")
    disturbance = np.concatenate(
        [dist.vector("force", 3, np.zeros(3)), dist.vector("torque", 3, np.zeros(3))]
    )
    dist.finish()
    return disturbance


def _grid_axis(table: Table, k: str) -> tuple[float, float, int]:
    """``[start, stop, count]`` of one grid axis [m]: count >= 1, stop >= start."""
    value = table.get(k, None)
    if value is None:
        raise table.error(k, "missing, expected [start, stop, count] in m")
    if not isinstance(value, list) or len(value) != 3:
        raise table.error(k, f"{kind_of(value)}, expected [start, stop, count] in m")
    start, stop = table.numbers(k, value[:2], 2)
    count = value[2]
    if not isinstance(count, int) or isinstance(count, bool):
        raise table.error(k, f"count {kind_of(count)}, expected an integer")
    if count < 1:
        raise table.error(k, f"count {count}, must be >= 1")
    if stop < start:
        raise table.error(k, f"stop {stop:g} m is below start {start:g} m")
    if count == 1 and stop != start:
        raise table.error(k, f"count 1 needs stop == start (got {start:g} m, {stop:g} m)")
    return float(start), float(stop), int(count)


def read_workspace(top: Table, robot: Robot, gravity: Array) -> WorkspaceStudy:
    """``[workspace]``: the wrench box [N, N m], orientations [rad], the grid [m], the
    criteria, the metric's moment length [m]; checked by building the problem and the grid."""
    table = top.table("workspace", required=True)
    table.expect(*(f.name for f in dataclasses.fields(WorkspaceStudy)))
    has_min, has_max = table.has("wrench_min"), table.has("wrench_max")
    if has_min != has_max:
        missing = "wrench_max" if has_min else "wrench_min"
        raise table.error(missing, "missing (give both wrench_min and wrench_max, or neither)")
    lo = table.vector("wrench_min", 6) if has_min else None
    hi = table.vector("wrench_max", 6) if has_max else None
    table.used.update({"wrench_min", "wrench_max"})
    if lo is not None and hi is not None:
        bad = np.flatnonzero(lo > hi)
        if bad.size:
            i = int(bad[0])
            raise table.error(
                f"wrench_min[{i}]", f"{lo[i]:g} exceeds wrench_max[{i}] = {hi[i]:g} (N or N m)"
            )
    raw = table.get("orientations", [[0.0, 0.0, 0.0]])
    if not isinstance(raw, list) or not raw:
        raise table.error("orientations", f"{kind_of(raw)}, expected a list of rotation vectors")
    orientations = np.array(
        [table.numbers(f"orientations[{i}]", v, 3) for i, v in enumerate(raw)], dtype=float
    )
    x, y, z = (_grid_axis(table, k) for k in ("x", "y", "z"))
    criteria = table.choices("criteria", CRITERIA, CRITERIA)
    moment_length = table.number("moment_length", None, positive=True, unit="m")
    allow_large = table.boolean("allow_large", False)
    table.finish()
    poses = len(orientations) * x[2] * y[2] * z[2]  # Python ints: no overflow, no allocation
    shape = f"{len(orientations)} orientations x {x[2]} x {y[2]} x {z[2]} positions"
    check_grid_points(top.file, "workspace", poses, allow_large, shape)
    study = WorkspaceStudy(
        wrench_min=lo,
        wrench_max=hi,
        orientations=orientations,
        x=x,
        y=y,
        z=z,
        criteria=tuple(c for c in CRITERIA if c in criteria),
        moment_length=moment_length,
        allow_large=allow_large,
    )
    try:
        study.problem(robot, gravity)
        study.grid()
    except CdrpmError as exc:
        field, _, problem = str(exc).partition(": ")
        raise table.error(field, problem or str(exc)) from None
    for a in (lo, hi):
        if a is not None:
            readonly(a)
    readonly(orientations)
    return study
