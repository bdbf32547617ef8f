"""The open loop: constant tensions and a constant disturbance wrench, from the scenario's
initial state, on every engine; each engine is compared with the reference.

On elastic cables with ``unstretched_lengths`` the winches are held still instead and the
tensions follow the cable law inside each engine (:mod:`bench.cases.elastic`); the summary
then gains the ``modal`` entry.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from bench.cases import elastic
from bench.cases.comparison import Progress, Simulated, run_engines
from bench.cases.elastic import cables_entry
from bench.cases.options import RunOptions
from bench.degenerate import warnings_for
from bench.engines.base import Engine
from bench.scenario import Scenario


def simulate(scenario: Scenario, engine: Engine, progress: Progress) -> Simulated:
    """One engine under the scenario's tensions [N] (clipped to the plant's limits, the clips
    counted) and disturbance [N; N m], through every output time in one call; or on winches
    held at ``unstretched_lengths`` [m], the law's tensions at the samples stored."""
    t = scenario.time.times()
    if scenario.unstretched_lengths is not None:
        states, counts = elastic.held_winches(scenario, engine)
        tensions = elastic.sampled_law(scenario, t, states, scenario.unstretched_lengths)
        progress.update(float(t[-1]))
        return Simulated(states, tensions, int(sum(counts["clipped_instants"])), counts)
    assert scenario.tensions is not None
    tau, clips = engine.robot.clip_tensions(scenario.tensions)
    engine.reset(0.0, scenario.initial_state())
    states = np.vstack([engine.state(), engine.advance(t[1:], tau, scenario.disturbance)])
    progress.update(float(t[-1]))
    return Simulated(states, np.tile(tau, (t.size, 1)), clips)


def run(scenario: Scenario, options: RunOptions) -> dict[str, Any]:
    """The ``open_loop`` kind's entry point (:data:`bench.cases.CASES`); a degenerate robot
    runs, with a warning in the summary."""
    out = run_engines(scenario, options, simulate)
    out["warnings"] = [*warnings_for(scenario), *scenario.warnings]
    if scenario.cables is not None:
        out["cables"] = cables_entry(scenario)
    if scenario.unstretched_lengths is not None:
        out["modal"] = elastic.modal_summary(scenario, options.folder, out["engines"])
        out["passed"] = bool(out["passed"] and out["modal"]["frequencies_passed"])
    if scenario.comparison.step_divisions:
        out["step_study"] = elastic.step_study(scenario, options.folder, out["engines"])
    return out
