"""Scenario files: one TOML file under ``bench/scenarios/`` drives every engine.

:func:`load_scenario` reads a file, checks every key (unknown keys are errors, at any level),
applies the defaults and returns a frozen :class:`Scenario` with the robot already built. The
keys, their units and their defaults are documented once, in ``docs/scenarios.md``.

The package holds one idea per module: :mod:`~bench.scenario.schema` (what a scenario is: the
dataclasses and constants), :mod:`~bench.scenario.table` (reading a TOML table with messages),
:mod:`~bench.scenario.sections` (one reader per section), :mod:`~bench.scenario.inputs`
(reading an input file), :mod:`~bench.scenario.limits` (the size limits),
:mod:`~bench.scenario.degenerate` (a rank-deficient robot refused) and this module (finding and
loading files). Every public name is importable from ``bench.scenario``. The trajectories live
in :mod:`bench.scenario.desired`, each engine's settings in the engine (:mod:`bench.engines`).

A scenario's id comes from its path relative to :data:`SCENARIO_ROOT`: ``pd/figure8.toml`` ->
``pd.figure8``; a shipped study's (:data:`STUDIES_ROOT`) is its file's stem. The shipped
scenarios and studies are package data, so :func:`find_scenarios` takes an id
(:func:`shipped_path`) wherever it takes a path, from any working folder. Every problem is
raised as a :class:`ScenarioError` whose one-line message names the file and the dotted key,
e.g.
``bench/scenarios/pd/x.toml: open_loop.tensions: 7 values, expected 8``.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import numpy as np

from bench.scenario.degenerate import refuse_degenerate
from bench.scenario.desired import SinusoidTrajectory
from bench.scenario.inputs import display_path, file_sha256, read_toml
from bench.scenario.limits import check_scenario
from cdrpm_ref.rigid.dynamics import make_state
from cdrpm_ref.rotation import Array, rotvec_to_quat

from .cable_effects import load_cable_effects
from .calibration import load_calibration
from .elastic import check_elastic, check_step_study, read_cables
from .engine_free import engine_free_scenario
from .geometry import geometry_warnings, refuse_pulleys, refuse_zero_cables
from .pulleys import load_pulleys
from .schema import (
    DEFAULT_RADII,
    ENGINES,
    KINDS,
    PAPER_ORIENTATION_TARGET,
    SCENARIO_ROOT,
    STUDIES_ROOT,
    Comparison,
    PdController,
    Scenario,
    TimeGrid,
    ToleranceStudy,
    WorkspaceStudy,
)
from .sections import (
    check_steps,
    read_comparison,
    read_disturbance,
    read_engines,
    read_initial,
    read_open_loop,
    read_pd,
    read_robot,
    read_time,
    read_tolerance,
    read_trajectory,
    read_workspace,
    robot_file,
)
from .table import ScenarioError, Table, read_description, readonly

__all__ = [
    "DEFAULT_RADII",
    "ENGINES",
    "KINDS",
    "PAPER_ORIENTATION_TARGET",
    "SCENARIO_ROOT",
    "STUDIES_ROOT",
    "Comparison",
    "PdController",
    "Scenario",
    "ScenarioError",
    "SinusoidTrajectory",
    "TimeGrid",
    "ToleranceStudy",
    "WorkspaceStudy",
    "describe_scenario",
    "find_scenarios",
    "shipped_path",
    "load_scenario",
    "load_scenarios",
    "scenario_id",
]

_TOP_KEYS = (
    "kind",
    "description",
    "engines",
    "gravity",
    "robot",
    "initial",
    "disturbance",
    "open_loop",
    "time",
    "comparison",
    "pd",
    "trajectory",
    "tolerance",
    "allow_large",
    "workspace",
    "readings",
)
#: The top-level keys of a workspace scenario (it runs no engine and has no time).
_WORKSPACE_KEYS = ("kind", "description", "gravity", "robot", "workspace")
#: Kinds with a controller and a desired trajectory (``[pd]``, ``[trajectory]``).
_CLOSED_LOOP = ("pd", "tolerance", "tolerance_readings")
#: Kinds with a ``[tolerance]`` study.
_STUDIES = ("tolerance", "tolerance_readings")


def scenario_id(path: str | Path) -> str:
    """Dotted id of a scenario file: its path relative to :data:`SCENARIO_ROOT` (or to the
    nearest folder named ``scenarios``) without the suffix, ``/`` replaced by ``.``; the bare
    file stem for a file elsewhere."""
    p = Path(path).resolve()
    try:
        rel = p.relative_to(SCENARIO_ROOT)
    except ValueError:
        parents = [q for q in p.parents if q.name == "scenarios"]
        rel = p.relative_to(parents[0]) if parents else Path(p.name)
    return ".".join(rel.with_suffix("").parts)


def _inputs(path: Path, top: Table) -> tuple[tuple[Path, str], ...]:
    """The scenario file and the robot file it names, each with its digest (both already
    read and checked)."""
    named = robot_file(top, path.parent)
    files = (path,) if named is None else (path, named)
    return tuple((f, file_sha256(f)) for f in files)


def describe_scenario(path: str | Path) -> tuple[str, str, str]:
    """The id, kind and description of a scenario file, read without building it: what
    ``cdrpm-bench list`` shows. No robot is built, no engine loaded and no step estimated;
    :func:`load_scenario` checks the rest of the file.

    Raises:
        ScenarioError: the file is missing or not TOML, or its ``kind`` or ``description`` is
            missing or wrong.
    """
    p = Path(path)
    file = display_path(p)
    top = Table(file, "", read_toml(p, file))
    kind = top.string("kind", choices=KINDS)
    return scenario_id(p), kind, read_description(top)


def load_scenario(path: str | Path, within: tuple[Path, ...] = ()) -> Scenario:
    """Read, validate and build one scenario file.

    Args:
        path: a ``.toml`` file following ``docs/scenarios.md``.
        within: the cable_effects files whose ``pd_scenario`` led here, outermost first
            (empty for a file named by the user); a file that leads back to one of them is
            refused.

    Returns:
        The frozen scenario, with the robot built and every default applied.

    Raises:
        ScenarioError: the file is missing, is not TOML, or breaks the schema; the message
            names the file and the dotted key.
    """
    p = Path(path)
    file = display_path(p)
    data = read_toml(p, file)  # UTF-8 TOML from a regular file, refused on one line otherwise
    top = Table(file, "", data)
    if data.get("kind") == "cable_effects":
        return load_cable_effects(p, top, scenario_id(p), load_scenario, within)
    if data.get("kind") == "calibration":
        return load_calibration(p, top, scenario_id(p), load_scenario)
    if data.get("kind") == "pulleys":
        return load_pulleys(p, top, scenario_id(p))
    top.expect(*_TOP_KEYS)

    kind = top.string("kind", choices=KINDS)
    allow_large = top.boolean("allow_large", False)
    description = read_description(top)
    if kind == "workspace":
        return _load_workspace(p, top, description)
    top.forbid("workspace", 'only for kind = "workspace"')
    engines, engine_settings = read_engines(top)
    gravity = top.vector("gravity", 3, np.array([0.0, 0.0, -9.81]))
    robot = read_robot(top, p.parent)
    grid = read_time(top)
    check_steps(
        top, engines, engine_settings, grid.sample_dt, f"time.sample_dt = {grid.sample_dt:g} s"
    )

    pd: PdController | None = None
    trajectory: SinusoidTrajectory | None = None
    tolerance: ToleranceStudy | None = None
    tensions: Array | None = None
    unstretched: Array | None = None
    cables = read_cables(top, robot)
    refuse_pulleys(top, robot, kind, cables is not None, engine_settings)
    catenary = "reference" in engines and engine_settings["reference"]["cable_model"] == "catenary"
    if catenary and cables is None:  # the catenary needs the cables' EA
        raise top.error(
            "engines.reference.cable_model",
            '"catenary" needs elastic cables (robot.cable_stiffness): the cables are rigid',
        )
    if kind in _CLOSED_LOOP:
        top.forbid("open_loop", f'only for kind = "open_loop", not "{kind}"')
        trajectory = read_trajectory(top)
        pd = read_pd(top, robot, grid)
        check_steps(
            top,
            engines,
            engine_settings,
            pd.control_period,
            f"the control period {pd.control_period:g} s (pd.control_rate)",
        )
    else:
        for k in ("pd", "trajectory"):
            top.forbid(k, 'only for kind = "pd" or "tolerance"')
        tensions, unstretched = read_open_loop(top, robot)
    winch_driven = unstretched is not None or (pd is not None and pd.winch == "position")
    if catenary and winch_driven:  # the quasi-static catenary takes the drives' tensions
        raise top.error(
            "engines.reference.cable_model",
            '"catenary" takes drive tensions: not with unstretched_lengths or pd.winch = '
            '"position"',
        )
    if kind in _STUDIES:
        tolerance = read_tolerance(top, grid, robot)
        if not robot.uniform_limits:
            raise top.error(
                "robot.tension_min",
                "per-cable tension limits: the batched tolerance study takes one tension_min "
                "and one tension_max for every cable",
            )
        if robot.cable_weight:
            raise top.error(
                "robot.cable_weight", "true: the batched tolerance study models no cable weight"
            )
    else:
        top.forbid("tolerance", 'only for kind = "tolerance"')
    readings = None
    if kind == "tolerance_readings":
        from .readings import read_readings

        readings = read_readings(top, read_trajectory)
    else:
        top.forbid("readings", 'only for kind = "tolerance_readings"')

    start = (
        np.concatenate([robot.home_position, robot.home_rotation_vector])
        if trajectory is None
        else trajectory.components(0.0)
    )
    position, rotation_vector, velocity, angular_velocity = read_initial(top, start)
    refuse_zero_cables(top, robot, position, rotation_vector, "initial.position")
    disturbance = read_disturbance(top)
    comparison = read_comparison(top, grid, robot)
    top.finish()
    if cables is not None and kind in _STUDIES:
        raise top.error("robot.cable_stiffness", f'not for kind = "{kind}" (rigid cables only)')
    check_step_study(top, comparison, kind, unstretched, engines, engine_settings)
    warnings, fixed_step = check_elastic(
        top, robot, gravity, cables, unstretched, pd, grid,
        np.concatenate([position, rotation_vector]),
        make_state(position, rotvec_to_quat(rotation_vector), velocity, angular_velocity),
        disturbance, comparison, engines, engine_settings, bool(comparison.step_divisions),
        allow_large,
    )  # fmt: skip

    readonly(gravity, position, rotation_vector, velocity, angular_velocity, disturbance)
    scenario = Scenario(
        id=scenario_id(p),
        path=p,
        kind=kind,
        description=description,
        engines=engines,
        gravity=gravity,
        robot=robot,
        position=position,
        rotation_vector=rotation_vector,
        velocity=velocity,
        angular_velocity=angular_velocity,
        disturbance=disturbance,
        tensions=tensions,
        time=grid,
        engine_settings=engine_settings,
        comparison=comparison,
        pd=pd,
        trajectory=trajectory,
        tolerance=tolerance,
        allow_large=allow_large,
        cables=cables,
        unstretched_lengths=unstretched,
        warnings=warnings,
        readings=readings,
        fixed_step=fixed_step,
        inputs=_inputs(p, top),
        robot_warnings=geometry_warnings(robot, gravity, position, rotation_vector),
    )
    if readings is not None:  # every reading's overrides are checked before anything runs
        from .readings import apply_reading

        for i, reading in enumerate(readings.readings):
            apply_reading(scenario, reading, i)
    check_scenario(scenario, file)  # sizes, before anything runs (bench/scenario/limits.py)
    refuse_degenerate(scenario, file)  # rank-deficient closed loops (bench/scenario/degenerate.py)
    return scenario


def _load_workspace(path: Path, top: Table, description: str) -> Scenario:
    """The rest of a workspace scenario: gravity, ``[robot]`` and ``[workspace]`` only."""
    for k in top.data:
        if k not in _WORKSPACE_KEYS:
            raise top.error(
                k,
                'not part of a kind = "workspace" scenario (it holds only '
                + ", ".join(_WORKSPACE_KEYS)
                + ")",
            )
    gravity = top.vector("gravity", 3, np.array([0.0, 0.0, -9.81]))
    robot = read_robot(top, path.parent)
    refuse_pulleys(top, robot, "workspace", False, {})
    for k in ("cable_stiffness", "cable_damping"):
        if k in top.data.get("robot", {}):
            raise top.error(
                f"robot.{k}", 'not for kind = "workspace": its workspaces are of rigid cables'
            )
    study = read_workspace(top, robot, gravity)
    top.finish()
    return engine_free_scenario(
        scenario_id(path),
        path,
        "workspace",
        description,
        gravity,
        robot,
        TimeGrid(0.0, 1.0),
        _inputs(path, top),
        workspace=study,
        robot_warnings=geometry_warnings(robot, gravity, None, None),
    )


def shipped_path(name: str | Path) -> Path | None:
    """The shipped scenario file or folder a dotted id names, or None when it names none.

    ``open_loop.six_dof`` is ``open_loop/six_dof.toml`` under :data:`SCENARIO_ROOT`,
    ``open_loop`` that folder (every scenario in it), ``tolerance_readings`` the study
    ``tolerance_readings.toml`` under :data:`STUDIES_ROOT`. A name holding a path separator, an
    empty part or a ``.toml`` suffix is a path, never an id.
    """
    text = str(name)
    parts = text.split(".")
    if "/" in text or "\\" in text or text.endswith(".toml") or not all(parts):
        return None
    for root in (SCENARIO_ROOT, STUDIES_ROOT):
        base = root.joinpath(*parts)
        file = base.with_name(base.name + ".toml")
        if file.is_file():
            return file
        if root == SCENARIO_ROOT and base.is_dir():
            return base
    return None


def find_scenarios(paths: str | Path | Iterable[str | Path] = (SCENARIO_ROOT,)) -> list[Path]:
    """Scenario files named by ``paths``: a file is taken as is, a folder gives its ``*.toml``
    files at any depth, sorted; a name that is no existing path but a shipped scenario's id
    (:func:`shipped_path`) gives that scenario, or that folder's. Duplicates are dropped,
    first occurrence kept.

    Raises:
        ScenarioError: a path does not exist and names no shipped scenario.
    """
    items = [paths] if isinstance(paths, str | Path) else list(paths)
    found: list[Path] = []
    seen: set[Path] = set()
    for item in items:
        p = Path(item)
        if not p.exists():
            p = shipped_path(item) or p
        if p.is_dir():
            files = sorted(p.rglob("*.toml"))
        elif p.exists():  # a FIFO or a device is refused by load_scenario, never opened here
            files = [p]
        else:
            raise ScenarioError(
                display_path(p), None, "no such file or folder, nor a shipped scenario's id"
            )
        for f in files:
            key = f.resolve()
            if key not in seen:
                seen.add(key)
                found.append(f)
    return found


def load_scenarios(paths: str | Path | Iterable[str | Path] = (SCENARIO_ROOT,)) -> list[Scenario]:
    """:func:`load_scenario` on every file of :func:`find_scenarios`."""
    return [load_scenario(p) for p in find_scenarios(paths)]
