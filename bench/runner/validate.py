"""``cdrpm-bench validate ROBOT``: the standard checks of one robot, generated, run and judged.

``ROBOT`` is a ``robot.toml``, a model folder holding one, a CASPR model folder (one
``*_bodies.xml`` and one ``*_cables.xml``, imported first into ``DIR/robot/`` as
``import-caspr`` does), or the name of a model folder of the package's ``models``.

The suite, written to ``DIR/scenarios/<robot>/`` (``<robot>``: the robot file's name, made
file-safe) by the generator of the robot library
(:func:`bench.robots.library.suite`, relative to the robot's size, weight and limits), holds
the checks of :data:`bench.robots.library.CHECKS`:

* ``static_balance``, ``free_vibration`` (open loop, every engine against the reference);
* ``pd_circle``, ``pd_six_dof`` (the joint-space PD on every engine);
* ``workspace_gravity``, ``workspace_box`` (the capacity margin against the LP);
* ``cable_effects`` (inertia, weight, elasticity and sag of the cables, each against rigid
  massless cables, on the PD circle; cable data by the library's steel-rope rule);
* ``elastic_free_vibration`` (the robot's own elastic cables, when its robot file gives an
  EA: every engine, and the measured frequencies against the modal analysis);
* ``pulleys`` (when the robot has pulleys);
* ``tolerance`` (a short assembly-tolerance study on the six-DOF loop, the compiled sweep
  against MuJoCo on a subset of draws).

It runs like ``cdrpm-bench run`` into ``DIR/results/`` and judges each check in
``DIR/validation.json``: ``{"robot", "quick", "verdicts"}``, each verdict ``{check, status,
figure, bound, unit, reason}`` with ``status`` one of ``pass``, ``fail``, ``not run`` (a check
whose run fails with an error is a ``fail``, its reason the error's line). A check
the suite cannot build for the robot is ``not run``, with the reason: no tensions within its
limits hold the platform at home (the checks of :data:`bench.robots.library.NEEDS_BALANCE`),
rigid cables (the elastic check), no pulleys.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bench.robots.caspr import import_caspr
from bench.robots.checks import CHECKS, ENGINE_FREE
from bench.robots.folders import MODELS_ROOT
from bench.robots.library import FULL, QUICK, load_robot, suite
from bench.robots.mjcf import model_name
from bench.runner.exits import RuntimeFailure
from bench.runner.jobs import run_loaded
from bench.runner.plan import check_jobs
from bench.scenario import load_scenario
from bench.store.results import write_atomic
from cdrpm_ref import CdrpmError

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


def write_suite(
    target: Target, name: str, out: Path, quick: bool
) -> tuple[list[Path], dict[str, str]]:
    """Write the suite's scenario files (:func:`bench.robots.library.suite`) into
    ``out/scenarios/<name>/``.

    Args:
        target: the robot's model folder.
        name: the suite's folder, id prefix and the robot's name in the descriptions.
        out: the output folder.
        quick: the library's quick sizes instead of its full ones.

    Returns:
        The files written and, for each check that could not be built, the reason.
    """
    folder = out / "scenarios" / name
    robot_file = os.path.relpath(target.folder / "robot.toml", folder)
    built = suite(target.folder, robot_file, QUICK if quick else FULL, name)  # bad input first
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for file, text in built.texts.items():
        write_atomic(folder / file, text)
        written.append(folder / file)
    return written, built.reasons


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
    checks: list[str] | None = None,
) -> tuple[int, dict[str, Any]]:
    """Build, run and judge the suite of ``robot`` into ``out`` (module docstring).

    Args:
        robot: ``ROBOT`` as given.
        out: the output folder.
        engines: run only these engines (``--engine``), or None.
        quick: shorter runs and a coarser workspace grid (``--quick``).
        fresh: ignore stored runs.
        jobs: worker processes.
        checks: run only these checks (``--check``, keys of
            :data:`bench.robots.checks.CHECKS`), or None for all; the others read not run.

    Returns:
        The exit status (that of ``run``: 0 every check that ran passed, 1 one failed) and the
        record written to ``out/validation.json`` (:data:`VALIDATION_FILE`).

    Raises:
        CdrpmError: bad input (nothing is written for a robot that cannot be read).
    """
    check_jobs(jobs)  # before the suite is written
    if checks is not None:
        unknown = sorted(set(checks) - set(CHECKS))
        if unknown:
            raise CdrpmError(f"--check: {', '.join(unknown)}: expected one of {', '.join(CHECKS)}")
    target = resolve(robot, out)
    model = load_robot(target.folder)
    name = model_name(model.name)  # the suite's folder and id prefix, file-safe
    files, reasons = write_suite(target, name, out, quick)
    if checks is not None:
        reasons.update({c: "not selected (--check)" for c in CHECKS if c not in checks})
    loaded = {}
    for file in files:  # a check the bench refuses for this robot is not run, with why
        if file.stem in reasons:
            continue
        try:
            loaded[file.stem] = load_scenario(file)
        except CdrpmError as exc:
            reasons[file.stem] = f"the bench cannot run it on this robot: {exc}"
    # --engine selects the engines of the checks that compare engines; the others run as they are
    status, errors = 0, {}
    free = [s for check, s in loaded.items() if check in ENGINE_FREE]
    compared = [s for check, s in loaded.items() if check not in ENGINE_FREE]
    for group, selected in ((compared, engines), (free, None)):
        if not group:
            continue
        try:
            status = max(status, run_loaded(group, out, selected, fresh, jobs)[0])
        except RuntimeFailure:  # which check: each alone (finished ones are reused)
            for scenario in group:
                try:
                    status = max(status, run_loaded([scenario], out, selected)[0])
                except RuntimeFailure as exc:
                    status, errors[scenario.path.stem] = 1, f"error while running: {exc}"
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
