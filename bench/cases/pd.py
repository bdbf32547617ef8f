"""The paper's joint-space decentralized PD controller (Section IV, Fig. 7) and its loop.

``tau = clip(tau_ff + kp (L - L_d) + kd (dL/dt - dL_d/dt))``, where ``L`` and ``dL/dt`` are
the plant's measured cable lengths [m] and rates [m/s] (read from the engine), ``L_d`` and
``dL_d/dt`` come from the desired pose through the controller's own robot model, and
``tau_ff`` distributes over the cables, at the desired pose, the wrench inverse dynamics asks
for the desired motion (the controller's model, cable inertia included, no disturbance).
Tensions are held constant over each control period (zero-order hold); every clip to the
tension limits and every infeasible feedforward is counted.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bench.cases.comparison import Progress, Simulated, run_engines
from bench.cases.options import RunOptions
from bench.desired import Trajectory, desired
from bench.engines.base import Engine
from bench.results import EngineRun
from bench.scenario import Scenario
from cdrpm_ref import Model, Robot
from cdrpm_ref.force_distribution import distribute
from cdrpm_ref.rotation import Array, orientation_error, quat_to_matrix


@dataclass
class PdLaw:
    """The control law with its model of the robot.

    Args:
        model: the controller's model (its robot may differ from the plant's).
        kp: proportional gain [N/m].
        kd: derivative gain [N s/m].
        feedforward: ``"inverse_dynamics"`` or ``"none"``.
        distribution: force-distribution method for the feedforward.
        pretension: tension the distribution stays near, and the feedforward of ``"none"`` [N].
    """

    model: Model
    kp: float
    kd: float
    feedforward: str = "inverse_dynamics"
    distribution: str = "qp"
    pretension: float = 100.0
    clips: int = field(default=0, init=False)
    infeasible: int = field(default=0, init=False)

    def __call__(self, t: float, traj: Trajectory, lengths: Array, rates: Array) -> Array:
        """Tensions [N] for measured lengths [m] and rates [m/s] at time t [s], clipped."""
        robot: Robot = self.model.robot
        y_d, a_d = desired(traj, t)
        rot_d = quat_to_matrix(y_d[3:7])
        geo_d = robot.geometry(y_d[:3], rot_d)
        jac_d = np.hstack([geo_d.u, np.cross(geo_d.E, geo_d.u)])
        rates_d = jac_d @ y_d[7:13]
        if self.feedforward == "inverse_dynamics":
            wrench = self.model.inverse_dynamics(y_d, a_d)
            dist = distribute(
                -jac_d.T,
                wrench,
                robot.tension_min,
                robot.tension_max,
                method=self.distribution,  # type: ignore[arg-type]
                pretension=self.pretension,
            )
            self.infeasible += int(not dist.feasible)
            tau_ff = dist.tensions
        else:
            tau_ff = np.full(robot.n_cables, self.pretension)
        tau = tau_ff + self.kp * (lengths - geo_d.length) + self.kd * (rates - rates_d)
        clipped, count = robot.clip_tensions(tau)
        self.clips += count
        return clipped


@dataclass
class ClosedLoopRun:
    """Samples of a closed-loop run.

    Attributes:
        t: (N,) sample times [s].
        states: (N, 13) plant states (reference layout).
        tensions: (N, n) tensions applied over the control period that starts at or before
            each sample [N].
        clips: tension clips counted over the run (one per cable per control update).
        infeasible: control updates whose feedforward wrench was infeasible.
    """

    t: Array
    states: Array
    tensions: Array
    clips: int
    infeasible: int


def run_closed_loop(
    engine: Engine,
    law: PdLaw,
    traj: Trajectory,
    t_samples: Array,
    control_period: float,
    wrench: Array,
    progress: object | None = None,
) -> ClosedLoopRun:
    """Run the PD loop on an engine from its current state at ``t_samples[0]``.

    Args:
        engine: the plant, already reset at ``t_samples[0]``.
        law: the controller.
        traj: the desired trajectory.
        t_samples: (N,) output times [s]; each must fall on a control instant.
        control_period: zero-order-hold period [s].
        wrench: (6,) constant disturbance at G in A [N; N m].
        progress: an object with ``update(seconds)`` (a tqdm bar), or None.
    """
    t0, t_end = float(t_samples[0]), float(t_samples[-1])
    steps = int(round((t_end - t0) / control_period))
    grid = t0 + control_period * np.arange(steps + 1)
    on_grid = np.rint((t_samples - t0) / control_period).astype(int)
    if np.any(np.abs(grid[on_grid] - t_samples) > 1e-9 * max(1.0, t_end)):
        raise ValueError("sample times must fall on control instants")
    sample_at = dict(zip(on_grid.tolist(), range(t_samples.size), strict=True))
    n = engine.robot.n_cables
    states = np.empty((t_samples.size, 13))
    tensions = np.empty((t_samples.size, n))
    y = engine.state()
    for k in range(steps + 1):
        lengths = engine.cable_lengths()
        rates = engine.jacobian() @ y[7:13]
        tau = law(grid[k], traj, lengths, rates)
        if k in sample_at:
            states[sample_at[k]] = y
            tensions[sample_at[k]] = tau
        if k == steps:
            break
        y = engine.advance(np.array([grid[k + 1]]), tau, wrench)[0]
        if progress is not None:
            progress.update(control_period)  # type: ignore[attr-defined]
    return ClosedLoopRun(t_samples.copy(), states, tensions, law.clips, law.infeasible)


# ------------------------------------------------------------------- the pd kind's entry
def simulate(scenario: Scenario, engine: Engine, progress: Progress) -> Simulated:
    """One engine in the PD loop of the scenario, the controller holding the scenario's robot
    model (cable model of the reference engine's settings)."""
    assert scenario.pd is not None and scenario.trajectory is not None
    pd = scenario.pd
    controller = Model(scenario.robot, scenario.gravity, scenario.cable_model)  # type: ignore[arg-type]
    law = PdLaw(controller, pd.kp, pd.kd, pd.feedforward, pd.force_distribution, pd.pretension)
    engine.reset(0.0, scenario.initial_state())
    t = scenario.time.times()
    run = run_closed_loop(
        engine, law, scenario.trajectory, t, pd.control_period, scenario.disturbance, progress
    )
    extra = {"infeasible_feedforward": run.infeasible}
    return Simulated(run.states, run.tensions, run.clips, extra)


def tracking(scenario: Scenario, run: EngineRun) -> dict[str, Any]:
    """Tracking error of a stored run against the desired trajectory (largest position [m] and
    orientation [rad] errors over every sample), the peak tension [N], and the verdict against
    the scenario's error bounds when it sets both."""
    assert scenario.trajectory is not None and scenario.pd is not None
    want = np.array([desired(scenario.trajectory, tk)[0] for tk in run.t])
    pos = float(np.max(np.linalg.norm(run.states[:, :3] - want[:, :3], axis=1)))
    ang = max(
        orientation_error(a, b) for a, b in zip(run.states[:, 3:7], want[:, 3:7], strict=True)
    )
    out: dict[str, Any] = {
        "max_tracking_position_error_m": pos,
        "max_tracking_orientation_error_rad": ang,
        "peak_tension_N": float(np.max(run.tensions)),
    }
    bounds = scenario.pd.position_error_bound, scenario.pd.orientation_error_bound
    if bounds[0] is not None and bounds[1] is not None:
        out["position_error_bound_m"], out["orientation_error_bound_rad"] = bounds
        out["passed"] = bool(pos <= bounds[0] and ang <= bounds[1])
    return out


def run(scenario: Scenario, options: RunOptions) -> dict[str, Any]:
    """The ``pd`` kind's entry point (:data:`bench.cases.CASES`): every engine in the loop,
    compared with the reference, and each run's tracking error."""
    return run_engines(scenario, options, simulate, {"tracking": tracking})
