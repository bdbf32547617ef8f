"""The paper's joint-space decentralized PD controller (Section IV, Fig. 7) and its loop.

``tau = clip(tau_ff + kp (L - L_d) + kd (dL/dt - dL_d/dt))``, where ``L`` and ``dL/dt`` are
the plant's measured cable lengths [m] and rates [m/s] (read from the engine), ``L_d`` and
``dL_d/dt`` come from the desired pose through the controller's own robot model, and
``tau_ff`` distributes over the cables, at the desired pose, the wrench inverse dynamics asks
for the desired motion (the controller's model, cable inertia included, no disturbance).
Tensions are held constant over each control period (zero-order hold); every clip to the
tension limits and every infeasible feedforward is counted.

Everything the law needs that depends on time only (``L_d``, ``dL_d/dt``, ``tau_ff`` and the
feedforward's feasibility at each control instant) is computed once per control grid, before
the loop, by the same functions the per-call law uses, so the tensions are the same to the
bit. The tables are kept in a small cache keyed by the controller's inputs (its model, the
feedforward options, the trajectory and the grid), so that the engines of one scenario share
them.
"""

from __future__ import annotations

import hashlib
import pickle
import time
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bench.cases.comparison import Progress, Simulated, run_engines
from bench.cases.elastic import cables_entry
from bench.cases.options import RunOptions
from bench.cases.winch import Measure, encoder, run_position_winches, stretch, winch_figures
from bench.engines.base import Engine
from bench.scenario import Scenario
from bench.scenario.desired import Trajectory, desired, desired_many
from bench.store.results import EngineRun
from cdrpm_ref import Model, Robot
from cdrpm_ref.elasticity.law import ElasticCables
from cdrpm_ref.kernels.closed_loop import law_table
from cdrpm_ref.rigid.force_distribution import distribute
from cdrpm_ref.rotation import Array, orientation_error_many, quat_to_matrix


@dataclass(frozen=True)
class LawTable:
    """The time-only part of the law on a control grid.

    Attributes:
        t: (K + 1,) control instants [s].
        lengths: (K + 1, n) desired cable lengths ``L_d`` [m].
        rates: (K + 1, n) desired cable rates ``dL_d/dt`` [m/s].
        feedforward: (K + 1, n) feedforward tensions ``tau_ff`` [N].
        feasible: (K + 1,) whether each feedforward wrench was feasible.
        build_s: wall time the table took to compute [s].
    """

    t: Array
    lengths: Array
    rates: Array
    feedforward: Array
    feasible: Array
    build_s: float


#: Law tables kept for reuse (the engines of one scenario, a few scenarios).
TABLE_CACHE_SIZE = 8
_TABLES: OrderedDict[str, LawTable] = OrderedDict()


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
        compiled_table: let :meth:`table` take the compiled closed form where it applies
            (:attr:`compiled`); False tables the readable :meth:`terms` at every instant.
    """

    model: Model
    kp: float
    kd: float
    feedforward: str = "inverse_dynamics"
    distribution: str = "qp"
    pretension: float = 100.0
    compiled_table: bool = True
    clips: int = field(default=0, init=False)
    infeasible: int = field(default=0, init=False)

    def reference_terms(self, t: float, traj: Trajectory) -> tuple[Array, Array, Array, bool]:
        """The time-only terms at t [s]: ``L_d`` [m], ``dL_d/dt`` [m/s], ``tau_ff`` [N]
        (within the limits) and whether the feedforward wrench was feasible."""
        y_d, a_d = desired(traj, t)
        return self.terms(y_d, a_d)

    def terms(self, y_d: Array, a_d: Array) -> tuple[Array, Array, Array, bool]:
        """The time-only terms at a desired state (13,) and acceleration (6,) in A: ``L_d``
        [m], ``dL_d/dt`` [m/s], ``tau_ff`` [N] (within the limits) and whether the feedforward
        wrench was feasible."""
        robot: Robot = self.model.robot
        rot_d = quat_to_matrix(y_d[3:7])
        geo_d = robot.geometry(y_d[:3], rot_d)
        jac_d = np.hstack([geo_d.u, np.cross(geo_d.E, geo_d.u)])
        rates_d = jac_d @ y_d[7:13]
        feasible = True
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
            feasible = bool(dist.feasible)
            tau_ff = dist.tensions
        else:
            tau_ff = np.full(robot.n_cables, self.pretension)
        return geo_d.length, rates_d, tau_ff, feasible

    @property
    def compiled(self) -> bool:
        """Whether :meth:`table` takes the compiled closed form
        (:func:`cdrpm_ref.kernels.closed_loop.law_table`): the closed-form distribution, one tension
        limit pair for every cable, no cable weight."""
        robot = self.model.robot
        return (
            self.compiled_table
            and self.distribution == "closed_form"
            and robot.uniform_limits
            and not robot.cable_weight
        )

    def feedback(
        self,
        tau_ff: Array,
        lengths_d: Array,
        rates_d: Array,
        lengths: Array,
        rates: Array,
        feasible: bool,
    ) -> Array:
        """Tensions [N], clipped, from the time-only terms and the measured lengths [m] and
        rates [m/s]; counts the clip and an infeasible feedforward."""
        self.infeasible += int(not feasible)
        tau = tau_ff + self.kp * (lengths - lengths_d) + self.kd * (rates - rates_d)
        clipped, count = self.model.robot.clip_tensions(tau)
        self.clips += count
        return clipped

    def __call__(self, t: float, traj: Trajectory, lengths: Array, rates: Array) -> Array:
        """Tensions [N] for measured lengths [m] and rates [m/s] at time t [s], clipped."""
        lengths_d, rates_d, tau_ff, feasible = self.reference_terms(t, traj)
        return self.feedback(tau_ff, lengths_d, rates_d, lengths, rates, feasible)

    def _key(self, traj: Trajectory, grid: Array) -> str:
        model = self.model
        parts = (
            model.robot,
            np.asarray(model.gravity).tobytes(),
            model.cable_model,
            self.feedforward,
            self.distribution,
            float(self.pretension),
            self.compiled,
            traj,
            np.asarray(grid, dtype=float).tobytes(),
        )
        try:
            blob = pickle.dumps(parts, protocol=pickle.HIGHEST_PROTOCOL)
        except (pickle.PicklingError, TypeError, AttributeError):
            return ""  # not picklable: no caching
        return hashlib.sha256(blob).hexdigest()

    def table(self, traj: Trajectory, grid: Array) -> LawTable:
        """The time-only terms at every instant of a control grid [s], from the cache when
        the same controller inputs were tabled before (:data:`TABLE_CACHE_SIZE` kept)."""
        key = self._key(traj, grid)
        if key and key in _TABLES:
            _TABLES.move_to_end(key)
            return _TABLES[key]
        start = time.perf_counter()
        n = self.model.robot.n_cables
        states, accels = desired_many(traj, grid)
        if self.compiled:
            lengths, rates, tau_ff, feasible = law_table(
                self.model, self.feedforward, self.pretension, states, accels
            )
        else:
            lengths, rates, tau_ff = (np.empty((grid.size, n)) for _ in range(3))
            feasible = np.empty(grid.size, dtype=bool)
            for k in range(grid.size):
                lengths[k], rates[k], tau_ff[k], feasible[k] = self.terms(states[k], accels[k])
        for a in (lengths, rates, tau_ff, feasible):
            a.setflags(write=False)
        out = LawTable(
            np.array(grid, dtype=float), lengths, rates, tau_ff, feasible,
            time.perf_counter() - start,
        )  # fmt: skip
        if key:
            _TABLES[key] = out
            while len(_TABLES) > TABLE_CACHE_SIZE:
                _TABLES.popitem(last=False)
        return out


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
        law_table_s: wall time to obtain the law's time-only table [s] (its build, or a
            cache look-up when another run tabled the same controller inputs).
        law_feedback_s: wall time in the feedback part of the law over the run [s].
        wall_s: wall time of the whole run, table included [s].
    """

    t: Array
    states: Array
    tensions: Array
    clips: int
    infeasible: int
    law_table_s: float = 0.0
    law_feedback_s: float = 0.0
    wall_s: float = 0.0


def run_closed_loop(
    engine: Engine,
    law: PdLaw,
    traj: Trajectory,
    t_samples: Array,
    control_period: float,
    wrench: Array,
    progress: object | None = None,
    measure: Measure | None = None,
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
        measure: what the sensor reads from the plant's lengths [m], rates [m/s] and the
            tension held [N] (:func:`bench.cases.winch.encoder` on elastic cables); None for
            the true lengths and rates.
    """
    start = time.perf_counter()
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
    table = law.table(traj, grid)
    table_s = time.perf_counter() - start
    feedback_s = 0.0
    clock = time.perf_counter
    y = engine.state()
    held = np.asarray(table.feedforward[0])
    for k in range(steps + 1):
        lengths, rates = engine.measure()
        if measure is not None:
            lengths, rates = measure(lengths, rates, held)
        tick = clock()
        tau = law.feedback(
            table.feedforward[k], table.lengths[k], table.rates[k], lengths, rates,
            bool(table.feasible[k]),
        )  # fmt: skip
        feedback_s += clock() - tick
        if k in sample_at:
            states[sample_at[k]] = y
            tensions[sample_at[k]] = tau
        if k == steps:
            break
        held = tau
        y = engine.advance(grid[k + 1 : k + 2], tau, wrench)[0]
        if progress is not None:
            progress.update(control_period)  # type: ignore[attr-defined]
    return ClosedLoopRun(
        t_samples.copy(), states, tensions, law.clips, law.infeasible, table_s, feedback_s,
        time.perf_counter() - start,
    )  # fmt: skip


# ------------------------------------------------------------------- the pd kind's entry
def simulate(scenario: Scenario, engine: Engine, progress: Progress) -> Simulated:
    """One engine in the PD loop of the scenario, the controller holding the scenario's robot
    model (cable model of the reference engine's settings)."""
    assert scenario.pd is not None
    assert scenario.trajectory is not None
    pd = scenario.pd
    controller = Model(scenario.robot, scenario.gravity, scenario.cable_model)
    law = PdLaw(controller, pd.kp, pd.kd, pd.feedforward, pd.force_distribution, pd.pretension)
    engine.reset(0.0, scenario.initial_state())
    t = scenario.time.times()
    if scenario.cables is not None and pd.winch == "position":
        return _position_winches(scenario, engine, law, progress)
    measure = None if scenario.cables is None else encoder(scenario.cables, scenario.robot.n_cables)
    run = run_closed_loop(
        engine, law, scenario.trajectory, t, pd.control_period, scenario.disturbance, progress,
        measure,
    )  # fmt: skip
    extra = {
        "infeasible_feedforward": run.infeasible,
        "law_table_s": run.law_table_s,
        "law_feedback_s": run.law_feedback_s,
    }
    return Simulated(run.states, run.tensions, run.clips, extra)


def _position_winches(
    scenario: Scenario, engine: Engine, law: PdLaw, progress: Progress
) -> Simulated:
    """One engine on position-controlled winches (:mod:`bench.cases.winch`); the tensions
    stored are the law's at the samples, and the clips the engine's count (clipped instants).

    With ``tension_gain > 0`` the same engine also runs once without the correction (a fresh
    engine, the same commands otherwise), and its figures go beside the corrected run's in
    the ``winch`` entry: tension error ``max |tau_meas - tau_ff|`` [N] and pose error against
    the desired pose [m, rad], over the run and over its second half."""
    from bench.cases.elastic import law_counts, sampled_law
    from bench.engines import make_engine

    assert scenario.pd is not None
    assert scenario.trajectory is not None
    assert scenario.cables is not None
    pd = scenario.pd
    t = scenario.time.times()
    steps = int(round(t[-1] / pd.control_period))
    grid = pd.control_period * np.arange(steps + 1)
    table = law.table(scenario.trajectory, grid)
    believed = controller_cables(scenario)
    want, _ = desired_many(scenario.trajectory, t)
    runs: dict[float, tuple[Any, Engine]] = {}
    for gain in (pd.tension_gain, 0.0) if pd.tension_gain > 0 else (0.0,):
        if runs:  # the run without the correction, on a fresh engine of the same kind
            engine_0 = engine
            engine = make_engine(
                engine_0.name, engine_0.robot, engine_0.gravity, engine_0.settings,
                engine_0.cables,
            )  # fmt: skip
            engine.reset(0.0, scenario.initial_state())
        run = run_position_winches(
            engine, table, believed, t, pd.control_period, scenario.disturbance,
            progress if not runs else None, gain,
        )  # fmt: skip
        runs[gain] = (run, engine)
    run, engine = runs[pd.tension_gain]
    tensions = sampled_law(scenario, t, run.states, run.winch)
    figures = winch_figures(grid, run.tension_errors, t, run.states, want)
    ea_c, _ = believed.per_cable(scenario.robot.n_cables)
    winch: dict[str, Any] = {
        "tension_gain": pd.tension_gain,
        "controller_stiffness_N": ea_c.tolist(),
        **figures,
    }
    if pd.tension_gain > 0:
        plain, plain_engine = runs[0.0]
        winch["without_correction"] = {
            **winch_figures(grid, plain.tension_errors, t, plain.states, want),
            **{k: law_counts(plain_engine)[k] for k in ("slack_events", "clip_events")},
        }
    extra = {**law_counts(engine), "winch": winch}
    extra["infeasible_feedforward"] = run.infeasible_feedforward
    return Simulated(run.states, tensions, int(engine.law_counts.counts[2].sum()), extra)


def controller_cables(scenario: Scenario) -> ElasticCables:
    """The cables as the controller of position winches believes them: EA_c [N] from
    ``[pd] controller_cable_stiffness``, else the plant's (and the plant's damping)."""
    assert scenario.cables is not None
    assert scenario.pd is not None
    believed = scenario.pd.controller_cable_stiffness
    if believed is None:
        return scenario.cables
    return ElasticCables(np.asarray(believed, dtype=float), scenario.cables.damping)


def tracking(scenario: Scenario, run: EngineRun) -> dict[str, Any]:
    """Tracking error of a stored run against the desired trajectory (largest position [m] and
    orientation [rad] errors over every sample), the peak tension [N], and the verdict against
    the scenario's error bounds when it sets both."""
    assert scenario.trajectory is not None
    assert scenario.pd is not None
    want, _ = desired_many(scenario.trajectory, run.t)
    pos = float(np.max(np.linalg.norm(run.states[:, :3] - want[:, :3], axis=1)))
    ang = float(np.max(orientation_error_many(run.states[:, 3:7], want[:, 3:7])))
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
    metrics: dict[str, Any] = {"tracking": tracking}
    if scenario.cables is not None:
        metrics["stretch"] = stretch
    out = run_engines(scenario, options, simulate, metrics)
    if scenario.cables is not None:
        out["cables"] = cables_entry(scenario)
    if scenario.warnings:
        out["warnings"] = list(scenario.warnings)
    return out
