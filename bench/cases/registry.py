"""The case module of each scenario kind: :data:`CASES` maps a kind to its entry point.

Importing this module loads every case and, through them, the engines and the compiled
kernels; :mod:`bench.runner.run` imports it when a run starts.
"""

from __future__ import annotations

import bench.cases.cable_effects as cable_effects
import bench.cases.calibration as calibration
import bench.cases.open_loop as open_loop
import bench.cases.pd as pd
import bench.cases.pulleys as pulleys
import bench.cases.readings as readings
import bench.cases.sweep as sweep
import bench.cases.workspace as workspace
from bench.cases.options import CaseEntry

#: Entry point of each scenario kind.
CASES: dict[str, CaseEntry] = {
    "open_loop": open_loop.run,
    "pd": pd.run,
    "tolerance": sweep.run,
    "workspace": workspace.run,
    "tolerance_readings": readings.run,
    "cable_effects": cable_effects.run,
    "calibration": calibration.run,
    "pulleys": pulleys.run,
}
