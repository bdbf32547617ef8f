"""Run many scenarios: one after another, or in worker processes (``--jobs``).

Every file is loaded and validated before anything runs (bad input writes nothing). Each
scenario then runs under the lock of its results folder (:func:`bench.store.storage.scenario_lock`),
so two workers, or two commands, never write one folder at once. With ``jobs > 1`` the
scenarios are handed to a pool of that many processes, the longest first (the wall times of
the last ``cdrpm-bench all`` in ``OUT/main_job.json`` when there are some, else an estimate by
kind), and the parent shows one bar over the scenarios while the workers keep theirs silent.
One line per scenario is printed as it finishes: its verdict, its figures and its wall time.
"""

from __future__ import annotations

import json
import multiprocessing
import sys
import time
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bench.cases.progress import progress_bar
from bench.runner.exits import running
from bench.runner.plan import check_jobs, check_out, interrupted_line, selected
from bench.scenario import Scenario, find_scenarios, load_scenario
from bench.scenario.limits import check_scenario
from bench.store.storage import DEFAULT_WAIT_S, scenario_lock
from cdrpm_ref import CdrpmError

#: Rough wall time of a scenario by kind [s], to order the first run of a pool (longest first).
KIND_COST_S = {
    "tolerance": 60.0,
    "tolerance_readings": 120.0,
    "pd": 10.0,
    "cable_effects": 8.0,
    "calibration": 6.0,
    "pulleys": 3.0,
    "open_loop": 5.0,
    "workspace": 2.0,
}


@dataclass(frozen=True)
class Finished:
    """One scenario's run, as reported back by a worker.

    Attributes:
        id: the scenario's id.
        line: its verdict line (verdict, id, figures).
        passed: whether every comparison passed.
        wall_s: the wall time of its run [s].
    """

    id: str
    line: str
    passed: bool
    wall_s: float


def load_all(paths: list[Path]) -> list[Scenario]:
    """Every scenario under the paths, each file validated (bad input raises, naming it)."""
    files = find_scenarios(paths)
    if not files:
        raise CdrpmError(f"{', '.join(map(str, paths))}: no scenario found (no .toml file)")
    return [load_scenario(p) for p in files]


def _prepared(scenario: Scenario, samples: int | None) -> Scenario:
    """The scenario with ``--samples`` applied to a tolerance study."""
    from bench.cases.tolerance import with_samples

    return with_samples(scenario, samples) if scenario.tolerance is not None else scenario


def run_one(
    scenario: Scenario,
    out: Path,
    engines: list[str] | None,
    fresh: bool,
    scheduler: str | None,
    wait_s: float,
) -> Finished:
    """Run one scenario into ``out/results`` under its folder's lock.

    Args:
        scenario: the scenario, validated and with ``--samples`` applied by the caller
            (handed to a worker process pickled).
        out: the output folder.
        engines: run only these engines, or None for the scenario's.
        fresh: ignore stored runs.
        scheduler: a Dask scheduler address for batched studies, or None.
        wait_s: seconds to wait for another run holding the folder's lock.

    Returns:
        Its verdict line, verdict and wall time.
    """
    from bench.runner.run import run_scenario

    start = time.perf_counter()
    folder = out / "results" / scenario.id
    with scenario_lock(folder, wait_s):
        summary = run_scenario(scenario, out / "results", engines, fresh, scheduler)
    return Finished(scenario.id, verdict_line(scenario, summary), bool(summary["passed"]),
                    time.perf_counter() - start)  # fmt: skip


def _calibration_line(summary: dict[str, Any]) -> str:
    """A calibration's figures: residual, rank, and the validation's induced errors."""
    cal = summary["calibration"]
    text = f"residual {cal['residual_rms_m']:.1e} m, rank {cal['rank']} of {cal['parameters']}"
    if "truth" in cal:
        text += f", largest error {cal['truth']['max_error_in_std']:.1f} std"
    for name, runs in summary.get("validation", {}).get("engines", {}).items():
        text += (
            f"; {name} induced {runs['nominal']['induced_position_m']:.1e} -> "
            f"{runs['identified']['induced_position_m']:.1e} m"
        )
    return text


def _pulleys_line(summary: dict[str, Any]) -> str:
    """A pulley study's figures: the length difference, the pose errors, the workspace."""
    pose = summary["pose_error"]
    text = (
        f"lengths differ up to {max(summary['lengths']['max_m']):.1e} m; ignoring the pulleys "
        f"{pose['raw']['position_m']:.1e} m {pose['raw']['orientation_rad']:.1e} rad, homed "
        f"{pose['homed']['position_m']:.1e} m {pose['homed']['orientation_rad']:.1e} rad"
    )
    for name, c in summary["workspace"]["criteria"].items():
        text += f"; {name} {c['pulley_fraction']:.3f} vs {c['point_fraction']:.3f}"
    return text


def verdict_line(scenario: Scenario, summary: dict[str, Any]) -> str:
    """The line printed when a scenario has run: verdict, id and its main figures."""
    verdict = "PASS" if summary["passed"] else "FAIL"
    if scenario.kind == "workspace":
        return f"{verdict} {scenario.id}  " + _workspace_line(summary)
    if scenario.kind == "cable_effects":
        return f"{verdict} {scenario.id}  static / dynamic position: " + "; ".join(
            f"{e} {v['static_position_m']:.1e} / {v['dynamic_position_m']:.1e} m"
            for e, v in summary["effects"].items()
        )
    if scenario.kind == "calibration":
        return f"{verdict} {scenario.id}  " + _calibration_line(summary)
    if scenario.kind == "pulleys":
        return f"{verdict} {scenario.id}  " + _pulleys_line(summary)
    parts = [
        f"{name}: {c.get('max_position_error_m', float('nan')):.1e} m "
        f"{c.get('max_orientation_error_rad', float('nan')):.1e} rad"
        for name, c in summary["comparisons"].items()
    ]
    if scenario.kind == "tolerance":
        parts.insert(0, _ats_line(summary))
    return f"{verdict} {scenario.id}  " + "; ".join(parts)


def _workspace_line(summary: dict[str, Any]) -> str:
    """One line of a workspace run: poses, each criterion's volume fraction per orientation,
    the disagreements between the two methods."""
    fractions = summary["volume_fraction"]
    shown = ", ".join(f"{c} " + "/".join(f"{f:.3f}" for f in fractions[c]) for c in fractions)
    return (
        f"{summary['workspace']['poses']} poses; volume fraction {shown}; "
        f"{summary['disagreements']} disagreements, {summary['in_band']} in the band, "
        f"{summary['rank_deficient']} rank-deficient"
    )


def _ats_line(summary: dict[str, object]) -> str:
    """One line of a tolerance study's radii."""
    ats = summary.get("ats", {})
    assert isinstance(ats, dict)
    bits = []
    for name, entry in ats.items():
        if entry["status"] == "found":
            bits.append(f"ATS {name} {entry['radius_m']:.3g} m")
        else:
            side = "<" if entry["status"] == "below_bracket" else ">"
            bits.append(f"ATS {name} {side} {entry['bound_m']:.3g} m (outside the bracket)")
    ratio = summary.get("sensitivity_ratio")
    if isinstance(ratio, float):
        bits.append(f"ratio {ratio:.3g}")
    return ", ".join(bits)


def _expected_costs(out: Path, scenarios: list[Scenario]) -> dict[str, float]:
    """Wall time expected of each scenario [s]: the last main job's, else by kind."""
    from bench.store.results import MAIN_JOB_FILE

    last: dict[str, float] = {}
    try:
        record = json.loads((out / MAIN_JOB_FILE).read_text())
        last = {str(k): float(v) for k, v in record.get("scenarios_s", {}).items()}
    except (OSError, ValueError, AttributeError, TypeError):
        pass
    return {s.id: last.get(s.id, KIND_COST_S.get(s.kind, 5.0)) for s in scenarios}


class _NotATerminal:
    """A worker's stderr: the same stream, but not a terminal, so that its bars stay off."""

    def __init__(self, stream: Any) -> None:
        self._stream = stream

    def isatty(self) -> bool:
        """Never a terminal."""
        return False

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


def _quiet_worker() -> None:
    """Worker initialiser: progress bars off (the parent shows one over the scenarios)."""
    sys.stderr = _NotATerminal(sys.stderr)


def run_scenarios(
    paths: list[Path],
    out: Path,
    engines: list[str] | None = None,
    fresh: bool = False,
    samples: int | None = None,
    scheduler: str | None = None,
    wait_s: float = DEFAULT_WAIT_S,
    jobs: int = 1,
) -> tuple[int, dict[str, float]]:
    """Run every scenario under the paths, validated first, and print a line for each.

    Args:
        paths: scenario files or folders.
        out: the output folder (results go to ``out/results/<id>/``).
        engines: run only these engines, or None.
        fresh: ignore stored runs.
        samples: ``--samples`` for tolerance studies, or None.
        scheduler: a Dask scheduler address for batched studies, or None.
        wait_s: seconds to wait for another run holding a folder's lock.
        jobs: worker processes (1: in this process, one after another).

    Returns:
        The exit status (0 every comparison passed, 1 one failed) and the wall time of each
        scenario [s], by id.

    Raises:
        CdrpmError: bad input (nothing is written).
        Interrupted: Ctrl-C; what is stored stays stored.
    """
    if samples is not None and samples < 1:
        raise CdrpmError(f"--samples: {samples}, expected at least 1")
    if not wait_s >= 0:
        raise CdrpmError(f"--wait: {wait_s:g} s, expected >= 0")
    check_jobs(jobs)
    check_out(out)
    scenarios = [_prepared(s, samples) for s in load_all(paths)]
    for s in scenarios:
        check_scenario(s, str(s.path))  # --samples may have raised the size
    return _run(scenarios, out, engines, fresh, scheduler, wait_s, jobs)


def run_loaded(
    scenarios: list[Scenario],
    out: Path,
    engines: list[str] | None = None,
    fresh: bool = False,
    jobs: int = 1,
) -> tuple[int, dict[str, float]]:
    """:func:`run_scenarios` of scenarios already loaded (each validated by its loader), a
    line printed for each; the same exit status and wall times [s].

    Raises:
        CdrpmError: bad ``jobs`` or ``out`` (nothing is written).
        Interrupted: Ctrl-C; what is stored stays stored.
    """
    check_jobs(jobs)
    check_out(out)
    return _run(scenarios, out, engines, fresh, None, DEFAULT_WAIT_S, jobs)


def _run(
    scenarios: list[Scenario],
    out: Path,
    engines: list[str] | None,
    fresh: bool,
    scheduler: str | None,
    wait_s: float,
    jobs: int,
) -> tuple[int, dict[str, float]]:
    """The loaded scenarios run (on ``jobs`` processes), a line printed for each: the exit
    status and the wall time [s] of each, by id."""
    scenarios = selected(scenarios, engines)
    args = (out, engines, fresh, scheduler, wait_s)
    done: list[Finished] = []
    if jobs == 1 or len(scenarios) == 1:
        for scenario in scenarios:
            folder = out / "results" / scenario.id
            with running(lambda: interrupted_line(out, [d.id for d in done]), folder):
                finished = run_one(scenario, *args)
            done.append(finished)
            print(f"{finished.line}  [{finished.wall_s:.1f} s]", flush=True)
    else:
        done = _pool(scenarios, args, jobs)
    status = 1 if any(not d.passed for d in done) else 0
    return status, {d.id: d.wall_s for d in done}


def _pool(scenarios: list[Scenario], args: tuple[Any, ...], jobs: int) -> list[Finished]:
    """The scenarios on a pool of ``jobs`` processes, longest expected first."""
    out = args[0]
    cost = _expected_costs(out, scenarios)
    order = sorted(scenarios, key=lambda s: -cost[s.id])
    done: list[Finished] = []
    context = multiprocessing.get_context("spawn")  # no fork of a process with threads
    pool = ProcessPoolExecutor(min(jobs, len(order)), context, initializer=_quiet_worker)
    bar = progress_bar(len(order), "scenarios", "scenario")
    try:
        with running(lambda: interrupted_line(out, [d.id for d in done])):
            of = {pool.submit(run_one, s, *args): s for s in order}
            pending: set[Future[Finished]] = set(of)
            while pending:
                finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in finished:
                    folder = out / "results" / of[future].id
                    with running(lambda: interrupted_line(out, [d.id for d in done]), folder):
                        item = future.result()  # a worker's failure is raised here
                    done.append(item)
                    bar.update(1)
                    bar.write(f"{item.line}  [{item.wall_s:.1f} s]", file=sys.stdout)
    finally:
        bar.close()
        pool.shutdown(wait=True, cancel_futures=True)
    return done
