"""Run scenarios on engines and store the results: one folder per scenario.

``<out>/<scenario id>/`` holds what the scenario's kind stores (for the engine-by-engine
kinds, ``<engine>.csv`` and ``<engine>.json`` per engine run, see :mod:`bench.store.results`) and
``summary.json``. A scenario whose inputs have not changed (its file, the files it names, the
code and the libraries: :func:`bench.store.provenance.results_key`) reuses the runs already stored,
so an interrupted ``run`` resumes where it stopped. Each kind is run by its case module, looked up
in :data:`bench.cases.registry.CASES`.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from bench.cases import RunOptions
from bench.cases.registry import CASES
from bench.scenario import Scenario
from bench.scenario.inputs import file_sha256
from bench.store.provenance import provenance, results_key
from bench.store.results import write_atomic
from bench.store.storage import note_other_owner


def _header(scenario: Scenario, digest: str, key: str) -> dict[str, Any]:
    """The summary's first entries: what was run."""
    return {
        "id": scenario.id,
        "kind": scenario.kind,
        "description": scenario.description,
        "path": str(scenario.path),
        "scenario_sha256": digest,
        "inputs_sha256": key,
        "robot": {
            "name": scenario.robot.name,
            "cable_density_kg_m": scenario.robot.cable_density,
            **_pulleys(scenario),
        },
    }


def _pulleys(scenario: Scenario) -> dict[str, Any]:
    """The robot's pulleys for the summary (none: an empty record): F in A [m], the unit
    entry vectors and the radii [m]."""
    pulleys = scenario.robot.pulleys
    if pulleys is None:
        return {}
    return {
        "pulleys": {
            "fixed_locations_m": pulleys.fixed_location.tolist(),
            "entry_vectors": pulleys.cable_entry_vector.tolist(),
            "radii_m": pulleys.pulley_radius.tolist(),
        }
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
    digest = scenario.inputs[0][1] if scenario.inputs else file_sha256(scenario.path)
    key = results_key(scenario.inputs or ((scenario.path, digest),))
    note_other_owner(folder, scenario.path, digest)  # two files, one id: the last run owns it
    stamp = folder / "scenario.sha256"
    reuse = not fresh and stamp.exists() and stamp.read_text().split()[-1:] == [key]
    write_atomic(stamp, f"{digest}\n{key}\n")
    options = RunOptions(
        folder=folder,
        engines=None if engines is None else tuple(engines),
        fresh=fresh,
        reuse=reuse,
        scheduler=scheduler,
        digest=digest,
        key=key,
    )
    entries = CASES[scenario.kind](scenario, options)
    passed = bool(entries.pop("passed"))
    warnings = [*entries.pop("warnings", scenario.warnings), *scenario.robot_warnings]
    summary = {**_header(scenario, digest, key), **entries, "warnings": warnings}
    summary["provenance"] = provenance()
    summary["passed"] = passed
    write_atomic(folder / "summary.json", json.dumps(summary, indent=2) + "\n")
    for line in scenario.robot_warnings:  # the others are the summary's and the report's
        print(f"cdrpm-bench: warning: {scenario.id}: {line}", file=sys.stderr, flush=True)
    return summary
