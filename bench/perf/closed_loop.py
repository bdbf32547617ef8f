"""Closed-loop measurement: the PD scenario on every engine through the engine interface,
with the same law, and the law's share of each run.

The law's time-only table (desired lengths, rates and feedforward on the control grid) is
built once, timed, and shared by the engines' runs (:meth:`bench.cases.pd.PdLaw.table`); each
run reports the time it spent in the law's feedback part.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from bench.cases.pd import ClosedLoopRun, PdLaw, run_closed_loop
from bench.engines import make_engine
from bench.scenario import SCENARIO_ROOT, load_scenario
from cdrpm_ref import Model

from .timing import entry, interleaved
from .workload import PD_SCENARIO, Workload

#: Engines timed on the closed loop, in turn.
PD_ENGINES = ("reference", "mujoco", "pinocchio")


def measure_closed_loop(work: Workload, log: Callable[[str], None]) -> dict[str, Any]:
    """The PD scenario's closed loop on each engine with its scenario settings.

    Returns:
        The scenario and duration, the law table's build time [s], and per engine the median
        wall time, its repeats, the settings, the feedback time of the law and the law's
        share of the run (feedback alone, and with the table build counted in).
    """
    scenario = load_scenario(SCENARIO_ROOT.joinpath(*PD_SCENARIO))
    assert scenario.pd is not None
    assert scenario.trajectory is not None
    pd, traj = scenario.pd, scenario.trajectory
    times = scenario.time.times()
    t = times[times <= work.pd_duration + 1e-12]
    controller = Model(scenario.robot, scenario.gravity, scenario.cable_model)

    def law() -> PdLaw:
        return PdLaw(controller, pd.kp, pd.kd, pd.feedforward, pd.force_distribution, pd.pretension)

    steps = int(round((t[-1] - t[0]) / pd.control_period))
    grid = t[0] + pd.control_period * np.arange(steps + 1)
    table = law().table(traj, grid)
    log(f"closed loop: law table {table.build_s:.2f} s for {grid.size} control instants")
    engines = {
        name: make_engine(name, scenario.robot, scenario.gravity, scenario.engine_settings[name])
        for name in PD_ENGINES
    }
    runs: dict[str, list[ClosedLoopRun]] = {name: [] for name in PD_ENGINES}

    def closed_loop(name: str) -> Callable[[], object]:
        def go() -> None:
            engine = engines[name]
            engine.reset(0.0, scenario.initial_state())
            runs[name].append(
                run_closed_loop(engine, law(), traj, t, pd.control_period, scenario.disturbance)
            )

        return go

    for name in PD_ENGINES:  # warm-up (compiled kernels load their cache), untimed
        engine = engines[name]
        engine.reset(0.0, scenario.initial_state())
        run_closed_loop(engine, law(), traj, t[:3], pd.control_period, scenario.disturbance)
    timed = interleaved({name: closed_loop(name) for name in PD_ENGINES}, work.repeats)
    out: dict[str, Any] = {
        "scenario": scenario.id,
        "duration_s": float(t[-1] - t[0]),
        "control_instants": int(grid.size),
        "law_table_s": table.build_s,
    }
    reference = runs["reference"][-1].states
    for name, (med, reps) in timed.items():
        feedback = float(np.median([r.law_feedback_s for r in runs[name]]))
        error = float(
            np.max(np.linalg.norm(runs[name][-1].states[:, :3] - reference[:, :3], axis=1))
        )
        out[name] = entry(
            med,
            reps,
            settings=dict(engines[name].settings),
            law_feedback_s=feedback,
            law_share=feedback / med,
            law_share_with_table=(feedback + table.build_s) / (med + table.build_s),
            position_difference_to_reference_m=error,
            cable_inertia=engines[name].cable_mass,
        )
        log(f"closed loop {name} {med:.2f} s (law feedback {feedback:.3f} s)")
    return out
