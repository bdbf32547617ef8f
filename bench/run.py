"""Run scenarios on engines and store the results: one folder per scenario.

``<out>/<scenario id>/`` holds what the scenario's kind stores (for the engine-by-engine
kinds, ``<engine>.csv`` and ``<engine>.json`` per engine run, see :mod:`bench.results`) and
``summary.json``. A scenario whose file has not changed reuses the runs already stored, so an
interrupted ``run`` resumes where it stopped. Each kind is run by its case module, looked up
in :data:`bench.cases.CASES`.
"""

from __future__ import annotations

import hashlib
import json
import platform
import subprocess
import time
from importlib import metadata
from pathlib import Path
from typing import Any

from bench.cases import CASES, RunOptions
from bench.results import write_atomic
from bench.scenario import Scenario
from bench.storage import note_other_owner


def _git(*args: str) -> str | None:
    """Output of a git command in this package's checkout, or None outside one."""
    try:
        return subprocess.run(
            ["git", *args],
            capture_output=True,
            text=True,
            check=True,
            timeout=10,
            cwd=Path(__file__).resolve().parent,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError, subprocess.TimeoutExpired):
        return None


def provenance(extra_packages: tuple[str, ...] = ()) -> dict[str, Any]:
    """Commit (and whether tracked files were modified), library versions, CPU and date, for
    every summary and report; ``extra_packages`` adds versions to the list."""
    commit = _git("rev-parse", "--short", "HEAD") or "unknown"
    dirty = _git("status", "--porcelain", "--untracked-files=no")
    versions = {}
    for pkg in ("numpy", "scipy", "mujoco", "pin", "scikit-sundae", "daqp", *extra_packages):
        try:
            versions[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            versions[pkg] = "absent"
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "commit": commit,
        "worktree_modified": None if dirty is None else bool(dirty),
        "python": platform.python_version(),
        "versions": versions,
        "cpu": cpu,
        "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }


def _header(scenario: Scenario, digest: str) -> dict[str, Any]:
    """The summary's first entries: what was run."""
    return {
        "id": scenario.id,
        "kind": scenario.kind,
        "description": scenario.description,
        "path": str(scenario.path),
        "scenario_sha256": digest,
        "robot": {"name": scenario.robot.name, "cable_density_kg_m": scenario.robot.cable_density},
    }


def run_scenario(
    scenario: Scenario,
    out: Path,
    engines: list[str] | None = None,
    fresh: bool = False,
    scheduler: str | None = None,
) -> dict[str, Any]:
    """Run a scenario (on its engines, or the given subset), write and return its summary.

    Args:
        scenario: the scenario.
        out: the results folder; the scenario's folder ``<out>/<id>/`` is made if needed.
        engines: run only these engines, or None for the scenario's.
        fresh: ignore stored runs and simulate again.
        scheduler: a Dask scheduler address for batched studies (tolerance sweeps).

    Returns:
        The summary, as written to ``summary.json``: what was run, the kind's entries, the
        provenance and ``passed``.
    """
    folder = out / scenario.id
    folder.mkdir(parents=True, exist_ok=True)
    digest = hashlib.sha256(scenario.path.read_bytes()).hexdigest()
    note_other_owner(folder, scenario.path, digest)  # two files, one id: the last run owns it
    stamp = folder / "scenario.sha256"
    reuse = not fresh and stamp.exists() and stamp.read_text().strip() == digest
    write_atomic(stamp, digest + "\n")
    options = RunOptions(
        folder=folder,
        engines=None if engines is None else tuple(engines),
        fresh=fresh,
        reuse=reuse,
        scheduler=scheduler,
        digest=digest,
    )
    entries = CASES[scenario.kind](scenario, options)
    passed = bool(entries.pop("passed"))
    summary = {**_header(scenario, digest), **entries, "provenance": provenance()}
    summary["passed"] = passed
    write_atomic(folder / "summary.json", json.dumps(summary, indent=2) + "\n")
    return summary
