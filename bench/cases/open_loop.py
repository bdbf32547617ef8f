"""The open loop: constant tensions and a constant disturbance wrench, from the scenario's
initial state, on every engine; each engine is compared with the reference.

On elastic cables with ``unstretched_lengths`` the winches are held still instead and the
tensions follow the cable law inside each engine (:mod:`bench.cases.elastic`); the summary
then gains the ``modal`` entry. Under constant tensions it gains the ``statics`` entry
(:func:`statics`): the tensions against their limits, the net wrench at the start, and the
equilibrium those tensions hold with the eigenvalues of ``M^-1 K`` there.
"""

from __future__ import annotations

from typing import Any

import numpy as np

import bench.cases.elastic as elastic
from bench.cases.comparison import Progress, Simulated, run_engines
from bench.cases.elastic import cables_entry
from bench.cases.options import RunOptions
from bench.engines.base import Engine
from bench.scenario import Scenario
from bench.scenario.degenerate import warnings_for
from cdrpm_ref.rigid.dynamics import Model, make_state
from cdrpm_ref.rigid.stiffness import geometric_stiffness, modes
from cdrpm_ref.rotation import quat_multiply_many, quat_to_matrix, quat_to_rotvec, rotvec_to_quat

#: The start holds the platform when its net force at rest is below this fraction of the force
#: scale ``m |g| + sum |tau| + |F_D|`` [N] (and the moment below it times the platform's reach
#: [N m]): far above the roundoff of a sum of tensions (1e-16), far below any motion.
HELD = 1e-9
#: The equilibrium search stops at a net wrench of this fraction of the same scales ...
CONVERGED = 1e-12
#: ... or after this many Newton steps (on the stiffness K; three suffice from 0.2 m away).
NEWTON_STEPS = 30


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
    if scenario.tensions is not None:
        out["statics"] = statics(scenario)
    if scenario.unstretched_lengths is not None:
        out["modal"] = elastic.modal_summary(scenario, options.folder, out["engines"])
        out["passed"] = bool(out["passed"] and out["modal"]["frequencies_passed"])
    if scenario.comparison.step_divisions:
        out["step_study"] = elastic.step_study(scenario, options.folder, out["engines"])
    return out


def statics(scenario: Scenario) -> dict[str, Any]:
    """The constant tensions' statics, for the summary's ``statics`` entry.

    The tensions [N] against the robot's limits (``limit_margin_N``, the smallest distance of
    a tension inside its limits, negative outside); the net wrench on the platform at rest at
    the start (``start_force_N`` [N], ``start_moment_N_m`` [N m], and ``held_at_start`` within
    :data:`HELD`); and ``equilibrium``, the pose near the start where the tensions, gravity
    and the disturbance balance (Newton's method on the stiffness K, rotations about axes of
    A), with the eigenvalues of ``M^-1 K`` there [s^-2] (M the platform's, without the cables'
    inertia: the rigid engines' M), the frequencies ``sqrt(lambda) / 2 pi`` [Hz] of the
    positive ones (null for the others) and ``stable`` (every eigenvalue positive). Where the
    search does not converge, ``equilibrium`` is ``{"found": false, "iterations": k}``.
    """
    assert scenario.tensions is not None
    robot = scenario.robot
    tau = np.asarray(scenario.tensions, dtype=float)
    lo, hi = robot.tension_min, robot.tension_max
    margin = float(np.min(np.minimum(tau - lo, hi - tau)))
    model = Model(robot, scenario.gravity, scenario.cable_model)
    rigid = Model(robot.replace(cable_density=0.0), scenario.gravity)
    force_scale = (
        robot.mass * float(np.linalg.norm(scenario.gravity))
        + float(np.abs(tau).sum())
        + float(np.linalg.norm(scenario.disturbance[:3]))
    )
    # moments over force times the platform's size (the frame's for a point platform) [m]
    arm = float(np.max(np.linalg.norm(robot.platform_anchors, axis=1)))
    arm = arm if arm > 0.0 else float(np.max(np.linalg.norm(robot.frame_anchors, axis=1)))
    moment_scale = force_scale * arm

    def net(position: Any, quat: Any) -> Any:
        """Net wrench [N; N m] at G in A on the platform at rest at a pose."""
        y = make_state(position, quat, np.zeros(3), np.zeros(3))
        return model.mass_matrix(y) @ model.accelerations(y, tau, scenario.disturbance)

    def error(wrench: Any) -> float:
        return max(
            float(np.linalg.norm(wrench[:3])) / force_scale,
            float(np.linalg.norm(wrench[3:])) / moment_scale,
        )

    start_p = np.asarray(scenario.position, dtype=float)
    start_q = rotvec_to_quat(scenario.rotation_vector)
    start = net(start_p, start_q)
    out: dict[str, Any] = {
        "tensions_N": tau.tolist(),
        "tension_min_N": lo.tolist(),
        "tension_max_N": hi.tolist(),
        "limit_margin_N": margin,
        "within_limits": bool(margin >= 0.0),
        "start_force_N": float(np.linalg.norm(start[:3])),
        "start_moment_N_m": float(np.linalg.norm(start[3:])),
        "held_at_start": bool(error(start) <= HELD),
    }
    p, q, wrench = start_p.copy(), start_q.copy(), start
    steps = 0
    while error(wrench) > CONVERGED and steps < NEWTON_STEPS:
        k = geometric_stiffness(robot, p, quat_to_matrix(q), tau)
        step = np.linalg.lstsq(k, wrench, rcond=None)[0]  # wrench(x + d) ~ wrench - K d
        p = p + step[:3]
        q = quat_multiply_many(rotvec_to_quat(step[3:]), q)
        q = q / np.linalg.norm(q)
        wrench = net(p, q)
        steps += 1
    if error(wrench) > CONVERGED or not np.all(np.isfinite(wrench)):
        out["equilibrium"] = {"found": False, "iterations": steps}
        return out
    m = modes(rigid, p, q, tau)
    vals = np.asarray(m.eigenvalues)
    real = np.real(vals)
    turn = quat_multiply_many(q, start_q * np.array([1.0, -1.0, -1.0, -1.0]))
    out["equilibrium"] = {
        "found": True,
        "iterations": steps,
        "position_m": p.tolist(),
        "rotation_vector_rad": quat_to_rotvec(q).tolist(),
        "distance_from_start_m": float(np.linalg.norm(p - start_p)),
        "rotation_from_start_rad": float(np.linalg.norm(quat_to_rotvec(turn))),
        "eigenvalues_per_s2": real.tolist(),
        "eigenvalues_imag_max_per_s2": float(np.max(np.abs(np.imag(vals)))),
        "frequencies_hz": [
            float(np.sqrt(v) / (2.0 * np.pi)) if v > 0 else None for v in real.tolist()
        ],
        "stable": bool(m.stable),
    }
    return out
