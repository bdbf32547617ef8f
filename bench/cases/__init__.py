"""Runners: they own the time loop, the controller and the seeds, and drive any engine.

Every scenario kind has one case module here with one entry point (:data:`CaseEntry`), and
:data:`CASES` maps each kind to it; :mod:`bench.runner.run` dispatches through it and never on the
kind's name. A new kind adds a module and a line here (and its sections to the schema,
:mod:`bench.scenario`).
"""

from __future__ import annotations

import bench.cases.cable_effects as cable_effects
import bench.cases.open_loop as open_loop
import bench.cases.pd as pd
import bench.cases.readings as readings
import bench.cases.sweep as sweep
import bench.cases.workspace as workspace
from bench.cases.options import CaseEntry, RunOptions

#: Entry point of each scenario kind.
CASES: dict[str, CaseEntry] = {
    "open_loop": open_loop.run,
    "pd": pd.run,
    "tolerance": sweep.run,
    "workspace": workspace.run,
    "tolerance_readings": readings.run,
    "cable_effects": cable_effects.run,
}

__all__ = ["CASES", "CaseEntry", "RunOptions"]
