"""Every engine on one scenario, each compared with the reference: the common part of the
kinds that simulate engine by engine (open loop, PD).

A kind gives its per-engine loop (a :data:`Simulate` function: drive an engine, already
loaded with the plant robot, through the scenario) and, optionally, metrics per run. This
module makes the engines, reuses stored runs of unchanged inputs, adds the
massless reference run where an engine carries no cable mass, stores every run
(:mod:`bench.store.results`), compares each engine with its reference, and measures the effect and
the inertia of the cables.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from bench.cases.cable_inertia import cable_inertia
from bench.cases.options import RunOptions
from bench.cases.progress import progress_bar
from bench.engines import ENGINES, make_engine
from bench.engines.base import Engine
from bench.runner.exits import write_traceback
from bench.scenario import Scenario
from bench.store.results import EngineRun, compare, load_run_verified, write_run
from cdrpm_ref import Robot
from cdrpm_ref.rotation import Array

#: The reference engine with ``cable_density = 0`` in the plant, for the engines without
#: cable mass.
MASSLESS = "reference_massless"


class Progress(Protocol):
    """What a per-engine loop reports to (a tqdm bar): ``update(seconds)`` of simulated time."""

    def update(self, seconds: float) -> object:
        """Add ``seconds`` [s] of simulated time."""
        ...


@dataclass
class Simulated:
    """One engine's samples of a scenario, on the scenario's output grid.

    Attributes:
        states: (N, 13) plant states (reference layout).
        tensions: (N, n) tensions applied from each sample on [N].
        clips: tension clips counted.
        extra: further figures of the kind (e.g. infeasible feedforwards).
    """

    states: Array
    tensions: Array
    clips: int
    extra: dict[str, Any] = field(default_factory=dict)


#: A kind's per-engine loop: the engine (loaded with the plant robot, at time 0) through the
#: scenario, reporting simulated seconds to the progress object.
Simulate = Callable[[Scenario, Engine, Progress], Simulated]
#: A metric of one stored run, e.g. the tracking error of a PD run; a ``passed`` entry in
#: its result counts in the scenario's verdict.
Metric = Callable[[Scenario, EngineRun], dict[str, Any]]


#: The line of an engine's bar over simulated seconds.
SIMULATED_BAR = (
    "{desc}: {percentage:3.0f}%|{bar}| {n:.2f}/{total:.2f} s simulated [{elapsed}<{remaining}]"
)


def simulate_engine(
    scenario: Scenario, engine_name: str, plant: Robot, simulate: Simulate
) -> EngineRun:
    """Run one engine (or :data:`MASSLESS`) on a scenario with the given plant robot."""
    base = "reference" if engine_name == MASSLESS else engine_name
    cables = scenario.cables if scenario.elastic_plant else None
    engine = make_engine(base, plant, scenario.gravity, scenario.engine_settings.get(base), cables)
    t = scenario.time.times()
    start = time.perf_counter()
    with progress_bar(
        float(t[-1]), f"{scenario.id} {engine_name}", "s", bar_format=SIMULATED_BAR
    ) as bar:
        out = simulate(scenario, engine, bar)
    wall = time.perf_counter() - start
    return EngineRun(
        engine_name, t, out.states, out.tensions, out.clips, wall, dict(engine.settings), out.extra
    )


def _failed(scenario: Scenario, name: str, exc: Exception) -> EngineRun:
    """The record of a run that raised: the initial sample and the error."""
    return EngineRun(
        name,
        scenario.time.times()[:1],
        scenario.initial_state()[None],
        np.zeros((1, scenario.robot.n_cables)),
        0,
        0.0,
        {},
        error=f"{type(exc).__name__}: {exc}",
    )


def run_engines(
    scenario: Scenario,
    options: RunOptions,
    simulate: Simulate,
    metrics: Mapping[str, Metric] | None = None,
) -> dict[str, Any]:
    """Run the scenario on its engines, store the runs, compare them; the summary's entries.

    Args:
        scenario: the scenario.
        options: the results folder, the engines, whether stored runs may be reused.
        simulate: the kind's per-engine loop.
        metrics: per-run metrics by summary key (each computed on every successful run).

    Returns:
        ``engines`` (wall time, clips, settings, error per run), ``comparisons`` (each engine
        against its reference), ``cable_mass_effect`` (reference against the massless run),
        each metric's entries, ``cable_inertia`` (with cable mass) and ``passed``.
    """
    folder = options.folder
    names = [e for e in scenario.engines if options.engines is None or e in options.engines]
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
        stored = (
            None
            if options.fresh
            else load_run_verified(folder, name, options.key, n, robot.n_cables)
        )
        if stored is not None:
            runs[name] = stored
            continue
        plant = robot.replace(cable_density=0.0) if name == MASSLESS else robot
        details = folder / f"{name}.traceback.txt"
        try:
            runs[name] = simulate_engine(scenario, name, plant, simulate)
            details.unlink(missing_ok=True)  # of an earlier run that failed
        except Exception as exc:  # a solver failure is recorded, the other engines go on
            runs[name] = _failed(scenario, name, exc)
            where = write_traceback(exc, folder, details.name)
            print(
                f"cdrpm-bench: {scenario.id}: engine {name} failed: {runs[name].error}"
                f" (in summary.json; traceback in {where})".splitlines()[0],
                file=sys.stderr,
                flush=True,
            )
        write_run(folder, plant, runs[name], options.digest, options.key)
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
    out: dict[str, Any] = {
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
    }
    if MASSLESS in runs and "reference" in runs:
        effect = compare(runs["reference"], runs[MASSLESS], np.inf, np.inf, np.inf)
        window = compare(runs["reference"], runs[MASSLESS], np.inf, np.inf, cmp.compare_until)
        for entry in (effect, window):
            for key in ("passed", "position_tolerance_m", "orientation_tolerance_rad"):
                entry.pop(key, None)
        # over the compared window too: on an unstable case the two runs part once roundoff
        # has grown, and the whole-run figure is then the instability, not the cable mass
        effect["over_compared_window"] = window
        out["cable_mass_effect"] = effect
    for key, metric in (metrics or {}).items():
        out[key] = {n: metric(scenario, r) for n, r in runs.items() if not r.error}
    ref = runs.get("reference")
    if ref is not None and ref.error is None and robot.cable_density > 0:
        out["cable_inertia"] = cable_inertia(scenario, ref, folder)
    verdicts = [c["passed"] for c in comparisons.values()]
    for key in metrics or {}:
        verdicts += [m["passed"] for m in out[key].values() if "passed" in m]
    verdicts += [r.error is None for r in runs.values()]
    out["passed"] = bool(all(verdicts))
    return out
