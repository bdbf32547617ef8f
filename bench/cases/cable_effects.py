"""Which cable model a robot needs: each cable effect's pose error, against rigid massless cables.

For one robot and its PD scenario (gains, trajectory, pretension), four effects are measured
one at a time, each against the rigid, massless cables the controller assumes:

* ``inertia``: the slender-bar cables of density rho (the reference model), no weight;
* ``weight``: the straight bar's weight (``Robot.cable_weight``), measured against the same
  bar without weight so that the inertia is not counted twice;
* ``elasticity``: straight weightless cables of stiffness EA, the drives imposing the
  tensions (force winches): the platform feels the same forces as with rigid cables, but the
  encoder reads the winch's unstretched length ``l = L / (1 + tau / EA)``, which the PD law
  then takes for the cable length;
* ``sag``: the quasi-static elastic catenary (:func:`cdrpm_ref.sag.statics.forces_at_tensions`,
  the drive's tension at A), the controller converting the winch's unstretched length with
  the straight cable's stretch, ``l (1 + tau / EA)``; measured against the straight bar with
  its weight (whose converted reading is its chord): what the curved shape adds beyond the
  weight and the straight stretch.

Each effect is given as the static offset of the PD loop holding the home pose (the pose and
tensions where the law and the platform's balance agree, solved directly) and as the largest
pose difference along a window of the PD trajectory (simulated, the reference engine's
compiled RK4 at the PD scenario's control rate). The catenary's and the weight's wrenches in
the sag runs are evaluated at each control instant and held over the period, as the
tensions are.

Beside them: the cables' first transverse string modes at home against the platform's modes
(on its elastic cables, winches held; and under the PD law's stiffness ``kp J^T J``) and the
trajectory's highest frequency. Where a string mode is not well above (a factor
:data:`WELL_ABOVE`) the platform's modes, neither the straight bar nor the quasi-static
catenary holds.

Files: ``effects.csv`` (one row per effect), ``frequencies.csv`` (the modes), and
``bead_chain.csv`` (the MuJoCo bead chain's convergence to the elastic catenary,
:func:`bench.cases.bead_chain.convergence_table`) when the study asks for it.
"""

from __future__ import annotations

import csv
import io
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import root

from bench.cases.options import RunOptions
from bench.cases.pd import PdLaw
from bench.engines.reference import ReferenceEngine
from bench.scenario import Scenario
from bench.scenario.desired import desired
from bench.store.results import write_atomic
from cdrpm_ref import CdrpmError, Model, Robot
from cdrpm_ref.rigid.force_distribution import distribute
from cdrpm_ref.rotation import (
    Array,
    orientation_error,
    quat_multiply,
    quat_to_matrix,
    quat_to_rotvec,
    rotvec_to_quat,
)
from cdrpm_ref.sag.statics import (
    SagStatics,
    forces_at_tensions,
    platform_frequencies,
    string_mode_frequencies,
)

#: The effects, in the order of the table.
EFFECTS = ("inertia", "weight", "elasticity", "sag")
#: A string mode is "well above" the platform's modes beyond this factor.
WELL_ABOVE = 3.0
#: The paper's static accuracy targets: 0.015 mm and 0.005 degree.
TARGET_POSITION_M = 1.5e-5
TARGET_ORIENTATION_RAD = float(np.radians(0.005))
#: The paper's PD tracking bound: 0.1 mm and 0.05 degree.
TRACKING_POSITION_M = 1e-4
TRACKING_ORIENTATION_RAD = float(np.radians(0.05))
#: Columns of effects.csv.
EFFECT_COLUMNS = (
    "effect",
    "static_position_m",
    "static_orientation_rad",
    "dynamic_position_m",
    "dynamic_orientation_rad",
)


# ------------------------------------------------------------------ cable force models
@dataclass(frozen=True)
class Cables:
    """How the cables act at one instant: the wrench they put on the platform at G in A
    [N; N m] and the lengths the encoders read [m], given the pose and the drives' tensions.

    Attributes:
        name: a label.
        wrench: ``f(position, rotation, tensions) -> (6,)``.
        measured: ``f(position, rotation, tensions) -> (n,)`` lengths, and the factor the
            rates are read with (l / L).
    """

    name: str
    wrench: Callable[[Array, Array, Array], Array]
    measured: Callable[[Array, Array, Array], tuple[Array, Array]]


def _straight_wrench(robot: Robot, p: Array, rot: Array, tau: Array) -> Array:
    geo = robot.geometry(p, rot)
    force = -tau[:, None] * geo.u
    return np.concatenate([force.sum(axis=0), np.cross(geo.E, force).sum(axis=0)])


def _weight_wrench(robot: Robot, gravity: Array, p: Array, rot: Array) -> Array:
    """The straight bars' weight on the platform, ``(rho L / 2)(g + (g . u) u)`` per cable."""
    geo = robot.geometry(p, rot)
    m = robot.cable_density * geo.length
    force = 0.5 * m[:, None] * (gravity[None, :] + (geo.u @ gravity)[:, None] * geo.u)
    return np.concatenate([force.sum(axis=0), np.cross(geo.E, force).sum(axis=0)])


def cable_models(robot: Robot, gravity: Array, ea: float) -> dict[str, Cables]:
    """The static cable models of the study (``robot`` carries the cables' density)."""
    g = float(-gravity[2])

    def chord(p: Array, rot: Array, tau: Array) -> tuple[Array, Array]:
        length = robot.cable_lengths(p, rot)
        return length, np.ones_like(length)

    def stretched(p: Array, rot: Array, tau: Array) -> tuple[Array, Array]:
        length = robot.cable_lengths(p, rot)
        factor = 1.0 / (1.0 + tau / ea)
        return length * factor, factor

    # the last statics each function solved: a closed loop calls them once a control period
    # at a nearby pose and tensions, so every catenary solve starts there (same answers)
    last: dict[str, SagStatics] = {}

    def sag(key: str, p: Array, rot: Array, tau: Array) -> tuple[Array, SagStatics]:
        wrench, statics = forces_at_tensions(robot, p, rot, tau, ea, g, last.get(key))
        last[key] = statics
        return wrench, statics

    def catenary_wrench(p: Array, rot: Array, tau: Array) -> Array:
        return sag("wrench", p, rot, tau)[0]

    def catenary_lengths(p: Array, rot: Array, tau: Array) -> tuple[Array, Array]:
        # the winch's unstretched length, converted by the straight elastic cable's stretch
        l0 = sag("lengths", p, rot, tau)[1].unstretched_lengths
        read = l0 * (1.0 + tau / ea)
        return read, read / robot.cable_lengths(p, rot)

    def rigid(p: Array, rot: Array, tau: Array) -> Array:
        return _straight_wrench(robot, p, rot, tau)

    def weighted(p: Array, rot: Array, tau: Array) -> Array:
        return _straight_wrench(robot, p, rot, tau) + _weight_wrench(robot, gravity, p, rot)

    return {
        "rigid": Cables("rigid", rigid, chord),
        "weight": Cables("weight", weighted, chord),
        "elasticity": Cables("elasticity", rigid, stretched),
        "sag": Cables("sag", catenary_wrench, catenary_lengths),
    }


# ----------------------------------------------------------------------------- statics
def _pose(x: Array) -> tuple[Array, Array]:
    return x[:3], quat_to_matrix(rotvec_to_quat(x[3:6]))


def static_pose(
    robot: Robot,
    gravity: Array,
    cables: Cables,
    home: Array,
    tau_ff: Array,
    kp: float,
) -> tuple[Array, Array]:
    """The pose ``[position [m]; rotation vector [rad]]`` and tensions [N] at which the PD law
    holding ``home`` (rates zero) and the platform's balance agree, for one cable model.

    Unknowns: the pose and the tensions; equations: the platform's balance (cables' wrench
    plus weight) and ``tau = tau_ff + kp (l - L_d)``, l the encoders' reading.
    """
    p0, r0 = _pose(home)
    lengths_d = robot.cable_lengths(p0, r0)
    n = robot.n_cables
    weight = np.concatenate([robot.mass * gravity, np.zeros(3)])
    scale = max(1.0, float(np.max(tau_ff)))

    def residual(z: Array) -> Array:
        x, tau = home + z[:6], tau_ff + scale * z[6:]
        p, rot = _pose(x)
        balance = cables.wrench(p, rot, tau) + weight
        lengths, _ = cables.measured(p, rot, tau)
        law = tau - (tau_ff + kp * (lengths - lengths_d))
        return np.concatenate([balance, law]) / scale

    sol = root(residual, np.zeros(6 + n), method="hybr", options={"xtol": 1e-13})
    final = residual(sol.x)
    if not np.all(np.isfinite(final)) or np.max(np.abs(final)) > 1e-9:
        raise CdrpmError(
            f"cable_effects: the {cables.name} statics did not converge ({sol.message})"
        )
    return home + sol.x[:6], tau_ff + scale * sol.x[6:]


def offset(pose: Array, home: Array) -> Array:
    """``[position [m]; rotation vector [rad]]`` taking ``home`` to ``pose`` (rotation in A)."""
    q = quat_multiply(rotvec_to_quat(pose[3:6]), rotvec_to_quat(home[3:6]) * [1, -1, -1, -1])
    return np.concatenate([pose[:3] - home[:3], quat_to_rotvec(q)])


def pose_difference(a: Array, b: Array) -> tuple[float, float]:
    """Position [m] and orientation [rad] difference of two ``[position; rotation vector]``."""
    qa, qb = rotvec_to_quat(a[3:6]), rotvec_to_quat(b[3:6])
    return float(np.linalg.norm(a[:3] - b[:3])), float(orientation_error(qa, qb))


# ---------------------------------------------------------------------------- dynamics
def closed_loop(
    scenario: Scenario,
    plant: Robot,
    cables: Cables | None,
    start: float,
    duration: float,
    law: PdLaw,
    offset: Array | None = None,
) -> Array:
    """Plant states (K + 1, 13) at the control instants of ``[start, start + duration]`` [s]
    under the scenario's PD law, from the desired state at ``start`` displaced by ``offset``
    (``[position [m]; rotation vector [rad]]`` in A, e.g. the static offset of the same
    cables at home, so that a run starts near its own equilibrium rather than settling to it).

    ``cables`` None: the plant's own cables (:class:`cdrpm_ref.Model`, its density and
    weight), the encoders reading the chord. Otherwise the plant is massless and the model's
    wrench, less the straight cables', is held over each period as a disturbance wrench; the
    encoders read its lengths.
    """
    assert scenario.pd is not None
    assert scenario.trajectory is not None
    pd = scenario.pd
    period = pd.control_period
    steps = int(round(duration / period))
    grid = start + period * np.arange(steps + 1)
    table = law.table(scenario.trajectory, grid)
    settings = {"method": "RK4", "timestep": min(1e-4, period)}
    engine = ReferenceEngine(plant, scenario.gravity, settings)
    y0, _ = desired(scenario.trajectory, start)
    if offset is not None:
        y0 = y0.copy()
        y0[:3] += offset[:3]
        q = quat_multiply(rotvec_to_quat(offset[3:6]), y0[3:7])
        y0[3:7] = q / np.linalg.norm(q)
    engine.reset(start, y0)
    y = engine.state()
    states = np.empty((steps + 1, 13))
    tau = table.feedforward[0].copy()
    for k in range(steps + 1):
        p, rot = y[:3], quat_to_matrix(y[3:7])
        lengths = plant.cable_lengths(p, rot)
        rates = plant.jacobian(p, rot) @ y[7:13]
        extra = np.zeros(6)
        if cables is not None:
            lengths, factor = cables.measured(p, rot, tau)
            rates = rates * factor
        tau = law.feedback(
            table.feedforward[k], table.lengths[k], table.rates[k], lengths, rates,
            bool(table.feasible[k]),
        )  # fmt: skip
        if cables is not None:
            extra = cables.wrench(p, rot, tau) - _straight_wrench(plant, p, rot, tau)
        states[k] = y
        if k == steps:
            break
        y = engine.advance(grid[k + 1 : k + 2], tau, scenario.disturbance + extra)[0]
    return states


def largest_difference(a: Array, b: Array) -> tuple[float, float]:
    """Largest position [m] and orientation [rad] difference of two state series."""
    pos = float(np.max(np.linalg.norm(a[:, :3] - b[:, :3], axis=1)))
    ang = max(orientation_error(qa, qb) for qa, qb in zip(a[:, 3:7], b[:, 3:7], strict=True))
    return pos, float(ang)


# ------------------------------------------------------------------------- the study
def _home_feedforward(robot: Robot, gravity: Array, home: Array, pretension: float) -> Array:
    """Tensions [N] the rigid massless model gives at rest at home (the law's feedforward)."""
    p, rot = _pose(home)
    weight = np.concatenate([-robot.mass * gravity, np.zeros(3)])
    dist = distribute(
        robot.structure_matrix(p, rot),
        weight,
        robot.tension_min,
        robot.tension_max,
        method="closed_form",
        pretension=pretension,
    )
    dist.raise_if_infeasible()
    return np.asarray(dist.tensions, dtype=float)


def frequencies(
    robot: Robot, gravity: Array, home: Array, tau: Array, ea: float, kp: float, traj_hz: float
) -> dict[str, Any]:
    """The cables' string modes, the platform's modes and the trajectory's frequency [Hz]."""
    p, rot = _pose(home)
    _, statics = forces_at_tensions(robot, p, rot, tau, ea, float(-gravity[2]))
    strings = string_mode_frequencies(robot, statics)
    elastic = platform_frequencies(robot, statics, ea, float(-gravity[2]))
    jac = robot.jacobian(p, rot)
    mass = np.zeros((6, 6))
    mass[:3, :3] = robot.mass * np.eye(3)
    mass[3:, 3:] = rot @ robot.inertia @ rot.T
    lam = np.linalg.eigvals(np.linalg.solve(mass, kp * jac.T @ jac)).real
    pd_modes = np.sort(np.sqrt(np.abs(lam)) / (2.0 * np.pi))
    platform_max = float(max(np.max(elastic), np.max(pd_modes)))
    lowest = float(np.min(strings))
    if lowest <= platform_max:
        validity = "overlap"
    elif lowest < WELL_ABOVE * platform_max:
        validity = "close"
    else:
        validity = "separate"
    return {
        "string_modes_hz": strings.tolist(),
        "lowest_string_mode_hz": lowest,
        "platform_elastic_modes_hz": elastic.tolist(),
        "platform_pd_modes_hz": pd_modes.tolist(),
        "highest_platform_mode_hz": platform_max,
        "trajectory_max_hz": traj_hz,
        "validity": validity,
    }


def _csv(rows: list[dict[str, Any]], columns: tuple[str, ...]) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(columns), lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: (f"{v:.6e}" if isinstance(v, float) else v) for k, v in row.items()})
    return buf.getvalue()


def exceeded(row: dict[str, Any]) -> list[str]:
    """The bounds an effect's row exceeds: ``"target"`` (0.015 mm / 0.005 deg, static) and
    ``"tracking"`` (0.1 mm / 0.05 deg, dynamic)."""
    out = []
    if (
        row["static_position_m"] > TARGET_POSITION_M
        or row["static_orientation_rad"] > TARGET_ORIENTATION_RAD
    ):
        out.append("target")
    if (
        row["dynamic_position_m"] > TRACKING_POSITION_M
        or row["dynamic_orientation_rad"] > TRACKING_ORIENTATION_RAD
    ):
        out.append("tracking")
    return out


def run(scenario: Scenario, options: RunOptions) -> dict[str, Any]:
    """The ``cable_effects`` kind's entry point (:data:`bench.cases.CASES`): writes
    ``effects.csv``, ``frequencies.csv`` (and ``bead_chain.csv``) and returns the summary's
    entries."""
    study = scenario.cable_effects
    assert study is not None
    assert scenario.pd is not None
    assert scenario.trajectory is not None
    begin = time.perf_counter()
    pd, gravity = scenario.pd, scenario.gravity
    heavy = scenario.robot.replace(cable_density=study.density, cable_weight=False)
    massless = heavy.replace(cable_density=0.0)
    home, _ = desired(scenario.trajectory, 0.0)
    home6 = np.concatenate([home[:3], scenario.trajectory.centre[3:6]])
    tau_ff = _home_feedforward(massless, gravity, home6, pd.pretension)
    models = cable_models(heavy, gravity, study.stiffness)

    # statics
    statics = {
        name: static_pose(heavy, gravity, models[name], home6, tau_ff, pd.kp)
        for name in ("rigid", "weight", "elasticity", "sag")
    }
    static = {
        "inertia": (0.0, 0.0),  # at rest the cables' inertia exerts no force
        "weight": pose_difference(statics["weight"][0], statics["rigid"][0]),
        "elasticity": pose_difference(statics["elasticity"][0], statics["rigid"][0]),
        "sag": pose_difference(statics["sag"][0], statics["weight"][0]),
    }
    static_s = time.perf_counter() - begin

    # dynamics, the controller's model rigid and massless
    tick = time.perf_counter()
    controller = Model(massless, gravity, scenario.cable_model)
    law = PdLaw(controller, pd.kp, pd.kd, pd.feedforward, pd.force_distribution, pd.pretension)
    args = (study.start, study.duration, law)
    shift = {name: offset(statics[name][0], home6) for name in statics}
    rigid = closed_loop(scenario, massless, None, *args)
    inertia = closed_loop(scenario, heavy, None, *args)
    weighted_bar = closed_loop(
        scenario, heavy.replace(cable_weight=True), None, *args, shift["weight"]
    )
    elastic = closed_loop(scenario, massless, models["elasticity"], *args, shift["elasticity"])
    straight = closed_loop(scenario, massless, models["weight"], *args, shift["weight"])
    sag = closed_loop(scenario, massless, models["sag"], *args, shift["sag"])
    dynamic = {
        "inertia": largest_difference(inertia, rigid),
        "weight": largest_difference(weighted_bar, inertia),
        "elasticity": largest_difference(elastic, rigid),
        "sag": largest_difference(sag, straight),
    }
    dynamic_s = time.perf_counter() - tick

    rows = []
    for name in EFFECTS:
        row: dict[str, Any] = {
            "effect": name,
            "static_position_m": static[name][0],
            "static_orientation_rad": static[name][1],
            "dynamic_position_m": dynamic[name][0],
            "dynamic_orientation_rad": dynamic[name][1],
        }
        rows.append(row)
    write_atomic(options.folder / "effects.csv", _csv(rows, EFFECT_COLUMNS))
    # the sag's reading depends on the held tension: kp |dl/dtau| > 1 makes the law's update
    # of the tensions from one period to the next diverge (a period-2 oscillation)
    p_home, r_home = _pose(home6)
    step = 1e-3 * tau_ff
    up = models["sag"].measured(p_home, r_home, tau_ff + step)[0]
    down = models["sag"].measured(p_home, r_home, tau_ff - step)[0]
    sag_gain = float(np.max(np.abs(pd.kp * (up - down) / (2 * step))))
    modes = frequencies(
        heavy, gravity, home6, tau_ff, study.stiffness, pd.kp,
        float(np.max(scenario.trajectory.frequency)),
    )  # fmt: skip
    entries: dict[str, Any] = {
        "robot": scenario.robot.name,
        "cables": {
            "density_kg_per_m": study.density,
            "stiffness_N": study.stiffness,
            "home_tensions_N": tau_ff.tolist(),
        },
        "window_s": [study.start, study.start + study.duration],
        "effects": {
            r["effect"]: {**{k: v for k, v in r.items() if k != "effect"}, "exceeds": exceeded(r)}
            for r in rows
        },
        "bounds": {
            "target_position_m": TARGET_POSITION_M,
            "target_orientation_rad": TARGET_ORIENTATION_RAD,
            "tracking_position_m": TRACKING_POSITION_M,
            "tracking_orientation_rad": TRACKING_ORIENTATION_RAD,
        },
        "frequencies": modes,
        "sag_loop_gain": sag_gain,
        "statics_s": static_s,
        "dynamics_s": dynamic_s,
    }
    if study.bead_chain:
        entries["bead_chain"] = _bead_chain(options)
    entries["wall_s"] = time.perf_counter() - begin
    entries["passed"] = True  # a measurement: no verdict of its own
    return entries


def _bead_chain(options: RunOptions) -> dict[str, Any]:
    """The bead chain's convergence table, stored as ``bead_chain.csv``."""
    from bench.cases.bead_chain import convergence_table

    tick = time.perf_counter()
    table = convergence_table()
    rows = [
        {
            "case": r.case,
            "segments": r.segments,
            "error_N": r.error,
            "richardson_error_N": r.richardson_error,
            "richardson_relative": r.relative_richardson,
            "order": r.order,
            "seconds": r.seconds,
        }
        for r in table
    ]
    columns = tuple(rows[0]) if rows else ("case",)
    write_atomic(options.folder / "bead_chain.csv", _csv(rows, columns))
    finite = [r.relative_richardson for r in table if np.isfinite(r.relative_richardson)]
    worst = max(finite, default=float("nan"))
    return {
        "rows": len(rows),
        "worst_richardson_relative": worst,
        "seconds": time.perf_counter() - tick,
    }
