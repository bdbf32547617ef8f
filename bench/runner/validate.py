"""``cdrpm-bench validate ROBOT``: the standard checks of one robot, generated, run and judged.

``ROBOT`` is a ``robot.toml``, a model folder holding one, a CASPR model folder (one
``*_bodies.xml`` and one ``*_cables.xml``, imported first into ``DIR/robot/`` as
``import-caspr`` does), or the name of a model folder of the package's ``models``.

The suite, written to ``DIR/scenarios/<robot>/`` (``<robot>``: the robot file's name, made
file-safe) by the generator of the robot library
(:mod:`bench.robots.library`, relative to the robot's size, weight and limits):

* ``static_balance``, ``free_vibration`` (open loop, every engine against the reference);
* ``pd_circle`` (the joint-space PD on every engine);
* ``workspace_gravity``, ``workspace_box`` (the capacity margin against the LP);
* ``cable_effects`` (inertia, weight, elasticity and sag of the cables, each against rigid
  massless cables, on the PD circle; cable data by the library's steel-rope rule).

It runs like ``cdrpm-bench run`` into ``DIR/results/`` and judges each check in
``DIR/validation.json``: ``{"robot", "quick", "verdicts"}``, each verdict ``{check, status,
figure, bound, unit, reason}`` with ``status`` one of ``pass``, ``fail``, ``not run`` (a check
whose run fails with an error is a ``fail``, its reason the error's line). A check
the suite cannot build for the robot (no tensions within its limits hold the platform at home:
the checks of :data:`NEEDS_BALANCE`) is ``not run``, with the reason.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bench.robots.caspr import import_caspr
from bench.robots.folders import MODELS_ROOT
from bench.robots.library import (
    FULL,
    PD_RAMP,
    QUICK,
    load_robot,
    scenarios,
    workspace_scenarios,
)
from bench.robots.mjcf import model_name
from bench.runner.exits import RuntimeFailure
from bench.runner.jobs import run_scenarios
from bench.runner.plan import check_jobs
from bench.store.results import write_atomic
from cdrpm_ref import CdrpmError, Robot

#: The checks of the suite, in order: file stem -> what it checks.
CHECKS = {
    "static_balance": "the platform held at home by the QP tensions stays put, every engine",
    "free_vibration": "released below home under those tensions, every engine agrees",
    "pd_circle": "the joint-space PD tracks a circle about home, every engine agrees",
    "workspace_gravity": "capacity margin and LP agree pose by pose, under gravity",
    "workspace_box": "capacity margin and LP agree pose by pose, under a wrench box",
    "cable_effects": "each cable effect against rigid massless cables, within its bounds",
}
#: Checks that run no engine of the registry (the workspaces' two methods; the cable-effects
#: study's own reference runs): ``--engine`` does not select them.
ENGINE_FREE = ("workspace_gravity", "workspace_box", "cable_effects")
#: Checks that need the home balance: the generator computes the QP tensions at home before
#: it writes any of them (the open loops run on them, the PD circle and the cable-effects
#: study on it start from home).
NEEDS_BALANCE = ("static_balance", "free_vibration", "pd_circle", "cable_effects")
#: The record of the verdicts in the output folder.
VALIDATION_FILE = "validation.json"


@dataclass(frozen=True)
class Target:
    """The robot to validate: its model folder and how it was named."""

    folder: Path
    source: str
    kind: str  # "robot.toml", "CASPR folder" or "library name"


def _caspr_files(folder: Path) -> bool:
    return any(folder.glob("*_bodies.xml")) and any(folder.glob("*_cables.xml"))


def resolve(robot: str, out: Path) -> Target:
    """The model folder of ``ROBOT`` (module docstring); a CASPR folder is imported into
    ``out/robot/`` first.

    Raises:
        CdrpmError: ``robot`` names no robot file, model folder, CASPR folder or library
            robot (one line naming it and the library's names), or its import fails.
    """
    path = Path(robot)
    if path.is_file():
        if path.name != "robot.toml":
            raise CdrpmError(f"ROBOT: {robot} is a file but not a robot.toml")
        return Target(path.resolve().parent, robot, "robot.toml")
    if path.is_dir():
        if (path / "robot.toml").is_file():
            return Target(path.resolve(), robot, "robot.toml")
        if _caspr_files(path):
            dest = out / "robot"
            import_caspr(path, dest, None, force=True)
            return Target(dest.resolve(), robot, "CASPR folder")
        raise CdrpmError(
            f"ROBOT: {robot} is a folder with neither a robot.toml nor CASPR's "
            "*_bodies.xml and *_cables.xml"
        )
    named = MODELS_ROOT / robot
    if os.sep not in robot and "/" not in robot and (named / "robot.toml").is_file():
        return Target(named, robot, "library name")
    known = ", ".join(sorted(p.parent.name for p in MODELS_ROOT.glob("*/robot.toml")))
    raise CdrpmError(f"ROBOT: {robot}: no such file or folder, and no library robot ({known})")


def cable_effects_text(name: str, tension_max: float, pd_file: str, window: float) -> str:
    """The cable-effects study of a robot on its generated PD circle ``pd_file``, compared
    over ``window`` [s] after as much of the PD's ramp (at most its 0.5 s), with the library's
    cable rule: 6x19 steel wire rope breaking at five times ``tension_max`` [N], diameter
    d = sqrt(tension_max / 100 N) mm, 0.004 d^2 kg/m, EA = 4.7e4 d^2 N."""
    d2 = tension_max / 100.0  # d^2 [mm^2]
    return "\n".join(
        [
            f"# Which cable model {name} needs: each cable effect against rigid massless cables.",
            'kind = "cable_effects"',
            'description = """',
            f"Cable inertia, weight, elasticity and sag on {name}, each against rigid massless",
            "cables: the static offset of the PD loop holding home and the largest pose",
            "difference over its generated PD circle; the cables' string modes beside the",
            "platform's modes.",
            '"""',
            f'pd_scenario = "{pd_file}"   # robot, gains, trajectory, pretension',
            "",
            "[cables]",
            f"# 6x19 steel wire rope breaking at 5 x tension_max = {5 * tension_max:g} N: "
            f"d = {math.sqrt(d2):.3g} mm",
            f"density = {0.004 * d2:.3g}                        # kg/m, 0.004 d^2",
            f"stiffness = {4.7e4 * d2:.3g}                       # N, EA = 4.7e4 d^2",
            "",
            "[window]",
            f"start = {min(PD_RAMP, window)!r}                            # s, into the ramp",
            f"duration = {window!r}                         # s",
            "",
        ]
    )


def write_suite(
    target: Target, robot: Robot, name: str, out: Path, quick: bool
) -> tuple[list[Path], dict[str, str]]:
    """Write the suite's scenario files into ``out/scenarios/<name>/``.

    Args:
        target: the robot's model folder.
        robot: the robot of its ``robot.toml``.
        name: the suite's folder and id prefix.
        out: the output folder.
        quick: the library's quick sizes instead of its full ones.

    Returns:
        The files written and, for each check that could not be built, the reason.
    """
    folder = out / "scenarios" / name
    folder.mkdir(parents=True, exist_ok=True)
    robot_file = os.path.relpath(target.folder / "robot.toml", folder)
    sizes = QUICK if quick else FULL
    reasons: dict[str, str] = {}
    try:
        texts = scenarios(target.folder, robot_file, sizes)
    except CdrpmError as exc:  # no home balance: the checks that need it are not run
        reasons = dict.fromkeys(NEEDS_BALANCE, str(exc))
        texts = workspace_scenarios(target.folder, robot, robot_file, sizes.workspace_points)
    if "pd_circle.toml" in texts:
        texts["cable_effects.toml"] = cable_effects_text(
            name, float(robot.tension_max.max()), "pd_circle.toml", sizes.pd_duration
        )
    written = []
    for file, text in texts.items():
        write_atomic(folder / file, text)
        written.append(folder / file)
    return written, reasons


def verdict(check: str, summary: dict[str, Any] | None, reason: str | None) -> dict[str, Any]:
    """One check's verdict from its stored summary (None: not run, for ``reason``).

    The figure and its bound: the largest position error of any engine against the
    reference and its tolerance [m] (open loop, PD); the poses where the two workspace
    methods disagree, bound 0 (workspaces); none for the cable effects (their summary holds
    each effect against its own bounds)."""
    entry: dict[str, Any] = {"check": check, "what": CHECKS[check]}
    if summary is None:
        return entry | {"status": "not run", "figure": None, "bound": None, "unit": None,
                        "reason": reason or "not run"}  # fmt: skip
    figure: float | None = None
    bound: float | None = None
    unit: str | None = None
    comparisons = summary.get("comparisons") or {}
    if comparisons:
        worst = max(comparisons.values(), key=lambda c: c["max_position_error_m"])
        figure, bound, unit = worst["max_position_error_m"], worst["position_tolerance_m"], "m"
    elif "disagreements" in summary:
        figure, bound, unit = float(summary["disagreements"]), 0.0, "poses"
    status = "pass" if summary.get("passed") else "fail"
    return entry | {"status": status, "figure": figure, "bound": bound, "unit": unit,
                    "reason": None}  # fmt: skip


def validate(
    robot: str,
    out: Path,
    engines: list[str] | None = None,
    quick: bool = False,
    fresh: bool = False,
    jobs: int = 1,
) -> tuple[int, dict[str, Any]]:
    """Build, run and judge the suite of ``robot`` into ``out`` (module docstring).

    Args:
        robot: ``ROBOT`` as given.
        out: the output folder.
        engines: run only these engines (``--engine``), or None.
        quick: shorter runs and a coarser workspace grid (``--quick``).
        fresh: ignore stored runs.
        jobs: worker processes.

    Returns:
        The exit status (that of ``run``: 0 every check that ran passed, 1 one failed) and the
        record written to ``out/validation.json`` (:data:`VALIDATION_FILE`).

    Raises:
        CdrpmError: bad input (nothing is written for a robot that cannot be read).
    """
    check_jobs(jobs)  # before the suite is written
    target = resolve(robot, out)
    model = load_robot(target.folder)
    name = model_name(model.name)  # the suite's folder and id prefix, file-safe
    files, reasons = write_suite(target, model, name, out, quick)
    # --engine selects the engines of the checks that compare engines; the others run as they are
    status, errors = 0, {}
    free = [f for f in files if f.stem in ENGINE_FREE]
    for group, selected in (([f for f in files if f not in free], engines), (free, None)):
        if not group:
            continue
        try:
            status = max(status, run_scenarios(group, out, selected, fresh, jobs=jobs)[0])
        except RuntimeFailure:  # which check: each alone (finished ones are reused)
            for file in group:
                try:
                    status = max(status, run_scenarios([file], out, selected, jobs=1)[0])
                except RuntimeFailure as exc:
                    status, errors[file.stem] = 1, f"error while running: {exc}"
    verdicts = []
    for check in CHECKS:
        if check in errors:
            verdicts.append(verdict(check, None, errors[check]) | {"status": "fail"})
            continue
        path = out / "results" / f"{name}.{check}" / "summary.json"
        summary = json.loads(path.read_text()) if path.is_file() else None
        why = reasons.get(check) or (None if summary else "skipped (--engine)")
        verdicts.append(verdict(check, summary, why))
    record = {
        "robot": {
            "name": name,
            "given": target.source,
            "as": target.kind,
            "folder": str(target.folder),
        },  # fmt: skip
        "quick": quick,
        "engines": engines,
        "exit_status": status,
        "verdicts": verdicts,
    }
    write_atomic(out / VALIDATION_FILE, json.dumps(record, indent=2) + "\n")
    return status, record


__all__ = ["CHECKS", "VALIDATION_FILE", "Target", "resolve", "validate", "verdict"]
