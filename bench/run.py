"""Run scenarios on engines and store the results: one folder per scenario.

``<out>/<scenario id>/`` holds ``<engine>.csv`` and ``<engine>.json`` per engine run (see
:mod:`bench.results`) and ``summary.json``. A scenario whose file has not changed reuses the
engine runs already stored (verified, :mod:`bench.storage`), so an interrupted ``run`` resumes
where it stopped.
"""

from __future__ import annotations

import hashlib
import json
import platform
import subprocess
import sys
import time
import traceback
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from bench.cases.pd import PdLaw, run_closed_loop
from bench.degenerate import warnings_for
from bench.desired import desired
from bench.engines import ENGINES, make_engine
from bench.results import EngineRun, compare, write_atomic, write_run
from bench.scenario import Scenario
from bench.storage import load_run_verified, note_other_owner
from cdrpm_ref import CdrpmError, Model, Robot
from cdrpm_ref.integrate import Trajectory
from cdrpm_ref.outputs import sample_outputs
from cdrpm_ref.rotation import orientation_error

MASSLESS = "reference_massless"


def _progress(total: float, label: str) -> Any:
    """A tqdm bar over simulated seconds, silent when stderr is not a terminal."""
    from tqdm import tqdm

    return tqdm(
        total=total,
        desc=label,
        unit="s",
        unit_scale=False,
        bar_format=(
            "{desc}: {percentage:3.0f}%|{bar}| {n:.2f}/{total:.2f} s simulated "
            "[{elapsed}<{remaining}]"
        ),
        disable=not sys.stderr.isatty(),
        leave=False,
    )


def simulate_engine(scenario: Scenario, engine_name: str, plant: Robot) -> EngineRun:
    """Run one engine on a scenario's open loop or PD loop with the given plant robot."""
    settings = scenario.engine_settings.get(engine_name.replace(MASSLESS, "reference"))
    base = "reference" if engine_name == MASSLESS else engine_name
    engine = make_engine(base, plant, scenario.gravity, settings)
    t = scenario.time.times()
    start = time.perf_counter()
    with _progress(float(t[-1]), f"{scenario.id} {engine_name}") as bar:
        if scenario.kind == "open_loop":
            assert scenario.tensions is not None
            tau, clips = plant.clip_tensions(scenario.tensions)
            engine.reset(0.0, scenario.initial_state())
            states = np.vstack([engine.state(), engine.advance(t[1:], tau, scenario.disturbance)])
            bar.update(float(t[-1]))
            tensions = np.tile(tau, (t.size, 1))
            extra: dict[str, Any] = {}
        elif scenario.kind == "pd":
            assert scenario.pd is not None and scenario.trajectory is not None
            pd = scenario.pd
            controller = Model(scenario.robot, scenario.gravity, scenario.cable_model)  # type: ignore[arg-type]
            law = PdLaw(
                controller, pd.kp, pd.kd, pd.feedforward, pd.force_distribution, pd.pretension
            )
            engine.reset(0.0, scenario.initial_state())
            run = run_closed_loop(
                engine, law, scenario.trajectory, t, pd.control_period, scenario.disturbance, bar
            )
            states, tensions, clips = run.states, run.tensions, run.clips
            extra = {"infeasible_feedforward": run.infeasible}
        else:
            raise CdrpmError(f"kind: {scenario.kind!r} is not run by this command yet")
    wall = time.perf_counter() - start
    return EngineRun(engine_name, t, states, tensions, clips, wall, dict(engine.settings), extra)


def _pd_metrics(scenario: Scenario, run: EngineRun) -> dict[str, Any]:
    """Tracking error against the desired trajectory and the peak tension."""
    assert scenario.trajectory is not None and scenario.pd is not None
    want = np.array([desired(scenario.trajectory, tk)[0] for tk in run.t])
    pos = float(np.max(np.linalg.norm(run.states[:, :3] - want[:, :3], axis=1)))
    ang = max(
        orientation_error(a, b) for a, b in zip(run.states[:, 3:7], want[:, 3:7], strict=True)
    )
    out: dict[str, Any] = {
        "max_tracking_position_error_m": pos,
        "max_tracking_orientation_error_rad": ang,
        "peak_tension_N": float(np.max(run.tensions)),
    }
    bounds = scenario.pd.position_error_bound, scenario.pd.orientation_error_bound
    if bounds[0] is not None and bounds[1] is not None:
        out["position_error_bound_m"], out["orientation_error_bound_rad"] = bounds
        out["passed"] = bool(pos <= bounds[0] and ang <= bounds[1])
    return out


def _cable_inertia(scenario: Scenario, run: EngineRun) -> dict[str, Any]:
    """Fig. 6: each cable's radial inertial force against its tension, on the reference run."""
    model = Model(scenario.robot, scenario.gravity, scenario.cable_model)  # type: ignore[arg-type]
    out = sample_outputs(
        model, Trajectory(run.t, run.states, "stored"), run.tensions, scenario.disturbance
    )
    radial, tension = out["radial_inertial"], out["tension"]
    ratio = radial / np.maximum(tension, 1e-9)
    return {
        "max_radial_inertial_N": float(np.max(radial)),
        "max_axial_inertial_N": float(np.max(np.abs(out["axial_inertial"]))),
        "max_radial_to_tension_ratio": float(np.max(ratio)),
        "peak_tension_N": float(np.max(tension)),
        "peak_acceleration_m_s2": np.max(np.abs(out["acceleration"][:, :3]), axis=0).tolist(),
    }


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


def run_tolerance(
    scenario: Scenario, folder: Path, scheduler: str | None, mujoco_subset: int = 20
) -> dict[str, Any]:
    """Run (or resume) a tolerance study and write its summary."""
    from bench.sweep import run_study

    digest = hashlib.sha256(scenario.path.read_bytes()).hexdigest()
    study = run_study(scenario, folder, scheduler, mujoco_subset=mujoco_subset)
    checks = study.get("mujoco_check", {})
    summary: dict[str, Any] = {
        **_header(scenario, digest),
        "engines": {"reference": {"wall_time_s": study["sweep_wall_time_s"], "batched": True}},
        "comparisons": {
            f"mujoco_vs_reference_{s}": {
                "max_position_error_m": max(
                    c["max_difference_mujoco_vs_batch"]["induced_position"],
                    c["max_difference_mujoco_vs_batch"]["tracking_position"],
                ),
                "max_orientation_error_rad": max(
                    c["max_difference_mujoco_vs_batch"]["induced_orientation"],
                    c["max_difference_mujoco_vs_batch"]["tracking_orientation"],
                ),
                "position_tolerance_m": c["tolerance"],
                "orientation_tolerance_rad": c["tolerance"],
                "what": f"per-draw errors of {c['draws']} draws, MuJoCo against the batch",
                "passed": c["passed"],
            }
            for s, c in checks.items()
        },
        **study,
        "provenance": provenance(),
    }
    summary["passed"] = bool(
        not study["failed_units"] and all(c["passed"] for c in checks.values())
    )
    write_atomic(folder / "summary.json", json.dumps(summary, indent=2) + "\n")
    return summary


def run_scenario(
    scenario: Scenario,
    out: Path,
    engines: list[str] | None = None,
    fresh: bool = False,
    scheduler: str | None = None,
) -> dict[str, Any]:
    """Run a scenario on its engines (or the given subset), write and return its summary.

    Tolerance scenarios run their sweep (on a Dask cluster when ``scheduler`` is given)."""
    folder = out / scenario.id
    folder.mkdir(parents=True, exist_ok=True)
    digest = hashlib.sha256(scenario.path.read_bytes()).hexdigest()
    note_other_owner(folder, scenario.path, digest)  # two files, one id: the last run owns it
    stamp = folder / "scenario.sha256"
    write_atomic(stamp, digest + "\n")
    if scenario.kind == "tolerance":
        if fresh and (folder / "sweep").exists():
            import shutil

            shutil.rmtree(folder / "sweep")
        if fresh:
            (folder / "mujoco_check.json").unlink(missing_ok=True)
        return run_tolerance(scenario, folder, scheduler)
    names = [e for e in scenario.engines if engines is None or e in engines]
    robot = scenario.robot
    need_massless = (
        robot.cable_density > 0
        and scenario.comparison.massless_reference
        and any(not ENGINES[e].cable_mass for e in names if e != "reference")
    )
    todo = [*names, MASSLESS] if need_massless and "reference" in names else names
    runs: dict[str, EngineRun] = {}
    for name in todo:
        # a stored run of this very file, verified (a damaged one is reported and rerun)
        n = scenario.time.n_samples
        stored = None if fresh else load_run_verified(folder, name, digest, n, robot.n_cables)
        if stored is not None:
            runs[name] = stored
            continue
        plant = robot.replace(cable_density=0.0) if name == MASSLESS else robot
        try:
            runs[name] = simulate_engine(scenario, name, plant)
        except Exception as exc:  # a solver failure is recorded, the other engines go on
            t = scenario.time.times()[:1]
            runs[name] = EngineRun(
                name,
                t,
                scenario.initial_state()[None],
                np.zeros((1, robot.n_cables)),
                0,
                0.0,
                {},
                error=f"{type(exc).__name__}: {exc}",
            )
            traceback.print_exc(file=sys.stderr)
        write_run(folder, plant, runs[name], digest)
    comparisons: dict[str, Any] = {}
    cmp = scenario.comparison
    for name in names:
        if name == "reference" or "reference" not in runs:
            continue
        against = MASSLESS if (MASSLESS in runs and not ENGINES[name].cable_mass) else "reference"
        comparisons[f"{name}_vs_reference"] = compare(
            runs[name],
            runs[against],
            cmp.position_tolerance,
            cmp.orientation_tolerance,
            cmp.compare_until,
        )
    summary: dict[str, Any] = {
        **_header(scenario, digest),
        "engines": {
            name: {
                "wall_time_s": r.wall_time_s,
                "clips": r.clips,
                "settings": r.settings,
                "error": r.error,
                **r.extra,
            }
            for name, r in runs.items()
        },
        "comparisons": comparisons,
        "provenance": provenance(),
    }
    if scenario.kind == "open_loop":  # a degenerate robot runs, with a warning
        summary["warnings"] = warnings_for(scenario)
    if MASSLESS in runs and "reference" in runs:
        effect = compare(runs["reference"], runs[MASSLESS], np.inf, np.inf, np.inf)
        window = compare(runs["reference"], runs[MASSLESS], np.inf, np.inf, cmp.compare_until)
        for entry in (effect, window):
            for key in ("passed", "position_tolerance_m", "orientation_tolerance_rad"):
                entry.pop(key, None)
        # over the compared window too: on an unstable case the two runs part once roundoff
        # has grown, and the whole-run figure is then the instability, not the cable mass
        effect["over_compared_window"] = window
        summary["cable_mass_effect"] = effect
    if scenario.kind == "pd":
        summary["tracking"] = {n: _pd_metrics(scenario, r) for n, r in runs.items() if not r.error}
    ref = runs.get("reference")
    if ref is not None and ref.error is None and robot.cable_density > 0:
        summary["cable_inertia"] = _cable_inertia(scenario, ref)
    verdicts = [c["passed"] for c in comparisons.values()]
    verdicts += [m["passed"] for m in summary.get("tracking", {}).values() if "passed" in m]
    verdicts += [r.error is None for r in runs.values()]
    summary["passed"] = bool(all(verdicts))
    write_atomic(folder / "summary.json", json.dumps(summary, indent=2) + "\n")
    return summary
