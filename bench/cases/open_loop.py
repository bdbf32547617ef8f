"""The open loop: constant tensions and a constant disturbance wrench, from the scenario's
initial state, on every engine; each engine is compared with the reference."""

from __future__ import annotations

from typing import Any

import numpy as np

from bench.cases.comparison import Progress, Simulated, run_engines
from bench.cases.options import RunOptions
from bench.degenerate import warnings_for
from bench.engines.base import Engine
from bench.scenario import Scenario


def simulate(scenario: Scenario, engine: Engine, progress: Progress) -> Simulated:
    """One engine under the scenario's tensions [N] (clipped to the plant's limits, the clips
    counted) and disturbance [N; N m], through every output time in one call."""
    assert scenario.tensions is not None
    t = scenario.time.times()
    tau, clips = engine.robot.clip_tensions(scenario.tensions)
    engine.reset(0.0, scenario.initial_state())
    states = np.vstack([engine.state(), engine.advance(t[1:], tau, scenario.disturbance)])
    progress.update(float(t[-1]))
    return Simulated(states, np.tile(tau, (t.size, 1)), clips)


def run(scenario: Scenario, options: RunOptions) -> dict[str, Any]:
    """The ``open_loop`` kind's entry point (:data:`bench.cases.CASES`); a degenerate robot
    runs, with a warning in the summary."""
    entries = run_engines(scenario, options, simulate)
    entries["warnings"] = warnings_for(scenario)
    return entries
