"""Reading stored results for the report: scenario folders, the demo, perf and tolerance files.

Nothing here simulates or evaluates the dynamics. A scenario's ``summary.json`` is the only
file a scenario folder must have; engine tables (``<engine>.csv``) and the cable forces
(``cable_inertia.csv``) are read when present. Where a figure needs the scenario itself (the
desired trajectory of a PD run, the robot's geometry for a picture), the
scenario file named in the summary is loaded only if its SHA-256 still matches the one stored,
so a report never mixes results with a scenario that has since changed.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from functools import cached_property
from importlib.resources import files
from pathlib import Path
from typing import Any

import numpy as np

from bench.scenario import Scenario, load_scenario
from bench.store.results import CableInertia, EngineRun, read_cable_inertia, read_run_for_report
from bench.store.storage import read_summary
from cdrpm_ref import CdrpmError
from cdrpm_ref.rotation import Array, orientation_error_many, rotvec_to_quat_many

#: The folder holding the ``bench`` package (a checkout's root, or an installation's
#: ``site-packages``), against which a summary's relative scenario path is also tried: a
#: shipped scenario's stored path, ``bench/scenarios/...``, names the package's own copy.
ROOT = Path(str(files("bench"))).parent

DEMO_FILE = "reference_demo.json"
PERF_FILE = "perf.json"


class ReportError(CdrpmError):
    """The report's input is unusable (no results at all, a path that does not exist)."""


@dataclass
class ScenarioResults:
    """One scenario folder: its summary and, read on demand, its engine runs.

    Attributes:
        folder: the folder holding ``summary.json``.
        summary: the parsed ``summary.json``.
    """

    folder: Path
    summary: dict[str, Any]
    _runs: dict[str, EngineRun | None] = field(default_factory=dict, repr=False)

    @property
    def id(self) -> str:
        """Scenario id, e.g. ``pd.circle_xy``."""
        return str(self.summary.get("id", self.folder.name))

    @property
    def kind(self) -> str:
        """``open_loop``, ``pd``, ``tolerance`` or ``workspace``."""
        return str(self.summary.get("kind", "unknown"))

    @property
    def passed(self) -> bool | None:
        """The scenario's verdict, None when the summary has none."""
        value = self.summary.get("passed")
        return None if value is None else bool(value)

    @property
    def engines(self) -> list[str]:
        """Engine runs named in the summary, in its order."""
        return list(self.summary.get("engines", {}))

    def run(self, engine: str) -> EngineRun | None:
        """The stored run of one engine, or None if absent, unreadable or failed."""
        if engine not in self._runs:
            run: EngineRun | None = None
            if (self.folder / f"{engine}.csv").exists() and (
                self.folder / f"{engine}.json"
            ).exists():
                run = read_run_for_report(self.folder, engine)  # None when damaged
            if run is not None and (run.error or run.t.size < 2):
                run = None
            self._runs[engine] = run
        return self._runs[engine]

    @cached_property
    def cable_inertia(self) -> CableInertia | None:
        """The reference run's cable forces per sample (``cable_inertia.csv``), or None if
        absent or unreadable."""
        try:
            return read_cable_inertia(self.folder)
        except (OSError, ValueError):
            return None

    def runs(self) -> dict[str, EngineRun]:
        """Every readable engine run, in the summary's order."""
        found = {name: self.run(name) for name in self.engines}
        return {name: r for name, r in found.items() if r is not None}

    @cached_property
    def scenario(self) -> Scenario | None:
        """The scenario file, if it is still there and unchanged since the run, else None."""
        path_text = self.summary.get("path")
        digest = self.summary.get("scenario_sha256")
        if not path_text or not digest:
            return None
        for path in (Path(path_text), ROOT / path_text):
            try:
                if hashlib.sha256(path.read_bytes()).hexdigest() != digest:
                    continue
                return load_scenario(path)
            except (OSError, CdrpmError):
                continue
        return None


@dataclass
class Inputs:
    """Everything the report is built from.

    Attributes:
        scenarios: scenario folders (open loop, PD), sorted by id.
        tolerance: tolerance-study summaries (kind ``tolerance``), sorted by id.
        workspace: workspace analyses (kind ``workspace``), sorted by id.
        cable_effects: cable-effect studies (kind ``cable_effects``), sorted by id.
        calibration: calibration studies (kind ``calibration``), sorted by id.
        pulleys: pulley studies (kind ``pulleys``), sorted by id.
        demo: the reference model's demo figures (``reference_demo.json``), or None.
        perf: the performance results (``perf/perf.json``), or None.
        sources: the paths the report was asked to read.
    """

    scenarios: list[ScenarioResults]
    tolerance: list[ScenarioResults]
    demo: dict[str, Any] | None
    perf: dict[str, Any] | list[Any] | None
    sources: list[Path]
    demo_path: Path | None = None
    perf_path: Path | None = None
    workspace: list[ScenarioResults] = field(default_factory=list)
    cable_effects: list[ScenarioResults] = field(default_factory=list)
    calibration: list[ScenarioResults] = field(default_factory=list)
    pulleys: list[ScenarioResults] = field(default_factory=list)


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def _side_files(path: Path, name: str) -> list[Path]:
    """Where a side file (the demo, perf) may sit for a results path: in it, beside it, in
    the folder above (``reports/`` for ``reports/results``), and in their ``perf/``."""
    places = [path, path.parent, path.parent.parent]
    out = []
    for place in places:
        out += [place / name, place / "perf" / name]
    return out


def collect(paths: list[Path]) -> Inputs:
    """Find every result under the given paths.

    Args:
        paths: scenario folders, folders holding them (searched recursively), or the side
            files themselves (``reference_demo.json``, ``perf.json``).

    Returns:
        The inputs, each scenario once (the first folder found for an id wins).

    Raises:
        ReportError: a path does not exist, or nothing usable is found under any of them.
    """
    summaries: list[Path] = []
    demo_path = perf_path = None
    for path in paths:
        if not path.exists():
            raise ReportError(f"{path}: no such file or folder")
        if path.is_file():
            if path.name == "summary.json":
                summaries.append(path)
            elif path.name == DEMO_FILE:
                demo_path = demo_path or path
            elif path.name.startswith("perf") and path.suffix == ".json":
                perf_path = perf_path or path
            else:
                raise ReportError(
                    f"{path}: not a results folder, summary.json, {DEMO_FILE} or perf"
                )
            continue
        summaries += sorted(path.rglob("summary.json"))
        for side in _side_files(path, DEMO_FILE):
            if demo_path is None and side.is_file():
                demo_path = side
        for side in _side_files(path, PERF_FILE):
            if perf_path is None and side.is_file():
                perf_path = side
    seen: set[str] = set()
    scenarios: list[ScenarioResults] = []
    tolerance: list[ScenarioResults] = []
    workspace: list[ScenarioResults] = []
    effects: list[ScenarioResults] = []
    calibration: list[ScenarioResults] = []
    pulleys: list[ScenarioResults] = []
    for file in summaries:
        summary = read_summary(file)  # verified; a damaged one is reported and skipped
        if summary is None:
            continue
        item = ScenarioResults(file.parent, summary)
        if item.id in seen:
            continue
        seen.add(item.id)
        groups = {
            "tolerance": tolerance,
            "workspace": workspace,
            "cable_effects": effects,
            "calibration": calibration,
            "pulleys": pulleys,
        }
        groups.get(item.kind, scenarios).append(item)
    demo = _read_json(demo_path) if demo_path else None
    perf = _read_json(perf_path) if perf_path else None
    if (
        not (scenarios or tolerance or workspace or effects or calibration or pulleys)
        and demo is None
        and perf is None
    ):
        shown = ", ".join(str(p) for p in paths)
        raise ReportError(f"no results under {shown} (no summary.json, {DEMO_FILE} or perf.json)")
    return Inputs(
        scenarios=sorted(scenarios, key=lambda s: s.id),
        tolerance=sorted(tolerance, key=lambda s: s.id),
        demo=demo if isinstance(demo, dict) else None,
        perf=perf if isinstance(perf, dict | list) else None,
        sources=list(paths),
        demo_path=demo_path if isinstance(demo, dict) else None,
        perf_path=perf_path if isinstance(perf, dict | list) else None,
        workspace=sorted(workspace, key=lambda s: s.id),
        cable_effects=sorted(effects, key=lambda s: s.id),
        calibration=sorted(calibration, key=lambda s: s.id),
        pulleys=sorted(pulleys, key=lambda s: s.id),
    )


def differences(run: EngineRun, against: EngineRun) -> tuple[Array, Array, Array] | None:
    """Per-sample |position difference| [m] and orientation angle [rad] of two runs on the
    same time grid, or None if their grids differ."""
    count = min(run.t.size, against.t.size)
    if count < 2 or not np.allclose(run.t[:count], against.t[:count], rtol=0, atol=1e-9):
        return None
    pos = np.linalg.norm(run.states[:count, :3] - against.states[:count, :3], axis=1)
    ang = orientation_error_many(run.states[:count, 3:7], against.states[:count, 3:7])
    return run.t[:count], pos, ang


def tracking_errors(scenario: Scenario, run: EngineRun) -> tuple[Array, Array, Array] | None:
    """Per-sample tracking error of a PD run: |g - g_d| [m] and the angle between B and the
    desired orientation [rad], against the scenario's desired trajectory."""
    if scenario.trajectory is None:
        return None
    want = scenario.trajectory.components(run.t, 0)
    pos = np.linalg.norm(run.states[:, :3] - want[:, :3], axis=1)
    ang = orientation_error_many(run.states[:, 3:7], rotvec_to_quat_many(want[:, 3:]))
    return run.t, pos, ang
