"""The tolerance study's cross-check: a subset of draws rerun on MuJoCo, one closed loop per
draw through the engine interface, against the batched reference on the same draws.

MuJoCo carries no cable mass, so the batch is rerun for the subset with a massless plant (the
controller keeps the scenario's model); the difference that the cable mass makes to the same
draws' errors is reported beside it.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from bench.cases.pd import PdLaw, run_closed_loop
from bench.cases.tolerance import draws, errors, radii_of, run_unit, spec_for
from bench.engines import make_engine
from bench.scenario import Scenario
from bench.scenario.desired import desired_many
from cdrpm_ref import Model, Robot
from cdrpm_ref.rotation import Array

#: Draws rerun on MuJoCo against the batch, shared out over the anchor sets (five each for
#: fixed and moving): each draw is compared with its batch twin to :data:`AGREEMENT`, draw by
#: draw (not as a statistic), so each shows the two closed loops equal on one more plant or
#: controller.
CHECK_DRAWS = 10

#: Agreement asked of MuJoCo and the batch on each draw's errors [m, rad]: both integrate RK4
#: at the same step with the same controller, so they differ at roundoff, ~1e-13 m.
AGREEMENT = 1e-9


def _mujoco_loop(scenario: Scenario, plant: Robot, controller: Robot) -> Array:
    """One closed loop on MuJoCo: states (N, 13) at the sample times."""
    assert scenario.pd is not None
    assert scenario.trajectory is not None
    pd = scenario.pd
    law = PdLaw(
        Model(controller, scenario.gravity, scenario.cable_model),
        pd.kp,
        pd.kd,
        pd.feedforward,
        "closed_form",  # what the batch distributes with
        pd.pretension,
    )
    engine = make_engine("mujoco", plant, scenario.gravity, scenario.engine_settings["mujoco"])
    engine.reset(0.0, scenario.initial_state())
    t = scenario.time.times()
    run = run_closed_loop(
        engine, law, scenario.trajectory, t, pd.control_period, scenario.disturbance
    )
    return run.states


def mujoco_subset_check(
    scenario: Scenario, found: dict[str, dict[str, Any]], subset: int, backend: str
) -> dict[str, Any]:
    """Rerun ``subset`` draws of each anchor set at its ATS radius (or bracket end) on MuJoCo.

    Returns:
        Per anchor set: the radius, the largest per-draw difference of the induced and the
        tracking errors between MuJoCo and the massless batch [m, rad], the same between the
        massless and the heavy batch (the cable mass's share), and ``passed``.
    """
    tol = scenario.tolerance
    assert tol is not None
    assert scenario.trajectory is not None
    out: dict[str, Any] = {}
    robot = scenario.robot
    want, _ = desired_many(scenario.trajectory, scenario.time.times())
    unit_fixed, unit_moving = draws(scenario, subset)
    for anchor_set in tol.which:
        pair = (
            found[anchor_set]["radius"]
            if anchor_set in found
            else radii_of(scenario, anchor_set)[0]
        )
        spec = spec_for(scenario, subset, anchor_set, pair, backend)
        massless = run_unit(replace(spec, cable_density=0.0))
        heavy = run_unit(spec)
        nominal_plant = robot.replace(cable_density=0.0)
        nominal = _mujoco_loop(scenario, nominal_plant, robot)
        diffs = {
            "induced_position": 0.0,
            "induced_orientation": 0.0,
            "tracking_position": 0.0,
            "tracking_orientation": 0.0,
        }
        for i in range(subset):
            displaced = robot.replace(
                frame_anchors=robot.frame_anchors + pair[0] * unit_fixed[i],
                platform_anchors=robot.platform_anchors + pair[1] * unit_moving[i],
                cable_density=0.0,
            )
            if tol.mode == "assembly":
                plant, controller = displaced, robot
            else:  # model
                plant, controller = (
                    nominal_plant,
                    displaced.replace(cable_density=robot.cable_density),
                )
            states = _mujoco_loop(scenario, plant, controller)[None]
            t = scenario.time.times()
            ip, io, _ = errors(t, states, nominal, tol.error_window_start)
            tp, to, _ = errors(t, states, want, tol.error_window_start)
            for name, value in (
                ("induced_position", ip),
                ("induced_orientation", io),
                ("tracking_position", tp),
                ("tracking_orientation", to),
            ):
                d = abs(float(value[0]) - float(getattr(massless, name)[i]))
                diffs[name] = max(diffs[name], d)
        cable_mass = {
            name: float(np.max(np.abs(getattr(heavy, name) - getattr(massless, name))))
            for name in diffs
        }
        out[anchor_set] = {
            "radius_fixed_m": pair[0],
            "radius_moving_m": pair[1],
            "draws": subset,
            "max_difference_mujoco_vs_batch": diffs,
            "max_difference_cable_mass": cable_mass,
            "induced_position_p_m": float(np.percentile(massless.induced_position, tol.percentile)),
            "tolerance": AGREEMENT,
            "passed": bool(max(diffs.values()) <= AGREEMENT),
        }
    return out
