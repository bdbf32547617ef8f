"""The cables' inertial forces along a stored run (the paper's Fig. 6), evaluated once, at
run time, by the reference model: the maxima go to the summary, the series per sample to
``cable_inertia.csv`` (:func:`bench.store.results.write_cable_inertia`), so that the report reads
them and never evaluates the dynamics itself."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from bench.scenario import Scenario
from bench.store.results import CableInertia, EngineRun, write_cable_inertia
from cdrpm_ref import Model, Trajectory
from cdrpm_ref.rigid.outputs import sample_outputs


def cable_inertia(scenario: Scenario, run: EngineRun, folder: Path) -> dict[str, Any]:
    """Each cable's radial and axial inertial force against its tension, on a reference run.

    Args:
        scenario: the scenario (its robot, gravity, cable model and disturbance).
        run: the reference engine's stored run (cable mass included).
        folder: the results folder; ``cable_inertia.csv`` is written there.

    Returns:
        The summary's ``cable_inertia`` entry: largest radial and axial inertial forces [N],
        largest radial force over tension [1], peak tension [N] and the peak |acceleration|
        of G along x, y, z of A [m/s^2], all over every sample.
    """
    model = Model(scenario.robot, scenario.gravity, scenario.cable_model)
    out = sample_outputs(
        model, Trajectory(run.t, run.states, "stored"), run.tensions, scenario.disturbance
    )
    radial, tension, axial = out["radial_inertial"], out["tension"], out["axial_inertial"]
    write_cable_inertia(folder, CableInertia(out["t"], tension, radial, axial))
    ratio = radial / np.maximum(tension, 1e-9)
    return {
        "max_radial_inertial_N": float(np.max(radial)),
        "max_axial_inertial_N": float(np.max(np.abs(axial))),
        "max_radial_to_tension_ratio": float(np.max(ratio)),
        "peak_tension_N": float(np.max(tension)),
        "peak_acceleration_m_s2": np.max(np.abs(out["acceleration"][:, :3]), axis=0).tolist(),
    }
