"""Kinematic calibration as a scenario kind: anchors and offsets identified from readings.

The estimation is :mod:`cdrpm_ref.calibration` (``docs/calibration.md``); this case reads the
measurements, calibrates, and stores the identified robot. A simulated study
(``[calibration.simulate]``) first makes its measurements:

1. a built robot drawn from the drawing (:func:`cdrpm_ref.calibration.built_parameters`);
2. N poses from a design: ``box`` (random in a box, :func:`~cdrpm_ref.calibration.box_poses`)
   or ``greedy`` (chosen from random candidates by the D-optimality of the external
   calibration, :func:`~cdrpm_ref.calibration.greedy_poses`);
3. the readings: the built robot's cable lengths computed by an engine (MuJoCo's tendon
   lengths by default: its own site positions, not the reference model's formula) plus the
   offsets, with the noise of the core's noise model
   (:func:`~cdrpm_ref.calibration.measure`'s draw), and the poses as measured;
4. ``measurements.csv`` written in the results folder (atomically) and read back by the same
   reader as a user's file, then calibrated.

It then compares the estimate with the truth (for self-calibration, the truth written in the
datum's frame, :func:`cdrpm_ref.calibration.in_datum`), and validates it in closed loop: the
PD trajectory of the validation's PD scenario on the built robot (the plant), the controller
given the built robot's anchors (the ideal), the drawing's (nominal) and the identified ones,
on the reference engine (the batched closed loop of the tolerance study) and on MuJoCo. The
induced error of a controller is its motion against the ideal controller's, measured as the
tolerance study measures it (:func:`bench.cases.tolerance.errors`, the largest over the run)
against the paper's targets, 0.015 mm and 0.005 degree. A sweep over reading noises (the pose
and angle noises of an external study scaled with it, their ratios to it kept) draws
parameter errors from the covariance the design predicts at each level and runs them in the
same closed loop: which measurement noise meets the targets (the 95th percentile over the
draws, the tolerance study's statistic).

Pass criterion of a simulated study: every identified coordinate within 5 reported standard
deviations of the truth; the identified controller's induced error below the nominal one's in
position and in orientation on every validation engine; MuJoCo's induced errors equal to the
reference's within :data:`bench.cases.tolerance_check.AGREEMENT`. A study of measured data
has no truth to judge by: it passes when it identifies (a rank-deficient design is an error).

Files: ``measurements.csv`` (simulated studies), ``residuals.csv`` (per pose, readings minus
the identified robot's predicted readings [m]).
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import numpy as np

from bench.cases.cable_effects import TARGET_ORIENTATION_RAD, TARGET_POSITION_M
from bench.cases.options import RunOptions
from bench.cases.tolerance import STAT_KEYS, _desired_table, closed_loop, errors, statistics
from bench.cases.tolerance_check import AGREEMENT, _mujoco_loop
from bench.engines import make_engine
from bench.scenario import Scenario
from bench.scenario.calibration import measurements_csv, read_measurements, reading_columns
from bench.scenario.schema import CalibrationData, CalibrationStudy
from bench.store.results import write_atomic
from cdrpm_ref.calibration import (
    GROUPS,
    Calibration,
    KinematicParameters,
    box_poses,
    built_parameters,
    calibrate_external,
    calibrate_self,
    gauge_coordinates,
    greedy_poses,
    identifiability,
    in_datum,
    measure,
    predicted_readings,
)
from cdrpm_ref.calibration.model import Layout
from cdrpm_ref.rigid.dynamics import make_state
from cdrpm_ref.rigid.robot import Robot
from cdrpm_ref.rotation import Array, matrix_to_quat

#: The statistic over the sweep's draws that is held against the targets: the tolerance
#: study's default, the 95th percentile.
SWEEP_PERCENTILE = 95.0
#: Largest error of an identified coordinate, in its reported standard deviations.
Z_BOUND = 5.0


def drawing_of(robot: Robot) -> KinematicParameters:
    """The drawing's parameters of a robot: its anchors [m] (over pulleys, their fixed
    locations and the pulleys), zero offsets."""
    return KinematicParameters.of_robot(robot)


def engine_readings(
    engine: str, robot: Robot, built: KinematicParameters, positions: Array, quaternions: Array
) -> Array:
    """(N, n) noise-free readings [m] of the built robot at N poses: the engine's cable
    lengths at each pose (the robot's anchors replaced by the built ones) plus the offsets."""
    plant = built.on(robot)
    eng = make_engine(engine, plant, np.zeros(3))
    out = np.empty((positions.shape[0], robot.n_cables))
    zero = np.zeros(3)
    for k in range(positions.shape[0]):
        eng.reset(0.0, make_state(positions[k], quaternions[k], zero, zero))
        out[k] = eng.cable_lengths()
    return np.asarray(out + built.offsets)


@dataclasses.dataclass(frozen=True)
class Simulated:
    """A simulated study's truth.

    Attributes:
        built: the built robot's parameters [m].
        positions: (N, 3) true positions of G in A [m].
        quaternions: (N, 4) true orientations, B in A.
    """

    built: KinematicParameters
    positions: Array
    quaternions: Array


def simulate(scenario: Scenario, options: RunOptions) -> tuple[Simulated, CalibrationData]:
    """Draw the built robot and the poses, measure them on the engine, write
    ``measurements.csv`` and read it back."""
    study = scenario.calibration
    assert study is not None
    assert study.simulate is not None
    sim = study.simulate
    drawing = drawing_of(scenario.robot)
    built = built_parameters(
        drawing, sim.frame_radius, sim.platform_radius, sim.offset_range, seed=sim.seed
    )
    pos, quat = box_poses(sim.candidates, sim.low, sim.high, sim.max_angle, seed=sim.seed + 1)
    if sim.design == "greedy":
        pick = greedy_poses(
            drawing, pos, quat, sim.poses, study.groups, study.reading_noise,
            study.pose_noise, study.angle_noise,
        )  # fmt: skip
        pos, quat = pos[pick], quat[pick]
    # the core's noise model and draw: its readings' errors, its measured poses
    drawn = measure(
        built, pos, quat, study.reading_noise, study.pose_noise, study.angle_noise, sim.seed + 2
    )
    noise = drawn.readings - predicted_readings(built, pos, quat)
    readings = engine_readings(sim.engine, scenario.robot, built, pos, quat) + noise
    path = options.folder / "measurements.csv"
    write_atomic(path, measurements_csv(readings, drawn.positions, drawn.quaternions))
    data = read_measurements(path, str(path), scenario.robot.n_cables, True)
    return Simulated(built, pos, quat), data


def calibrate(study: CalibrationStudy, robot: Robot, data: CalibrationData) -> Calibration:
    """The calibration of the measurements by the study's method. Self-calibration starts
    at the file's poses, or without them at the drawing's forward kinematics of the readings
    (offsets taken as zero: it converges while they are millimetres)."""
    drawing = drawing_of(robot)
    if study.method == "external":
        assert data.positions is not None
        assert data.quaternions is not None
        return calibrate_external(
            drawing, data.positions, data.quaternions, data.readings, study.groups,
            study.reading_noise, study.pose_noise, study.angle_noise,
        )  # fmt: skip
    if data.positions is not None and data.quaternions is not None:
        guess_p, guess_q = data.positions, data.quaternions
    else:
        poses = [robot.forward_kinematics(row) for row in data.readings]
        guess_p = np.array([p for p, _ in poses])
        guess_q = np.array([matrix_to_quat(r) for _, r in poses])
    return calibrate_self(
        drawing, data.readings, guess_p, guess_q, study.groups, study.reading_noise
    )


def layout_of(study: CalibrationStudy, drawing: KinematicParameters) -> Layout:
    """The estimated coordinates of a study, in the order of its calibration's vector (less
    the datum's for self-calibration)."""
    held = gauge_coordinates(drawing, study.groups) if study.method == "self" else ()
    return Layout.of(study.groups, drawing.n_cables, held)


def _table(layout: Layout, values: Array, group: str) -> list[Any]:
    """A group's (n, 3) or (n,) table of one value per estimated coordinate [m] (None where
    the coordinate is not estimated)."""
    width = 1 if group == "offsets" else 3
    out: list[list[float | None]] = [[None] * width for _ in range(layout.n_cables)]
    for g, i, a, v in zip(layout.group_of, layout.cable_of, layout.axis_of, values, strict=True):
        if GROUPS[g] == group:
            out[int(i)][int(a)] = float(v)
    return [row[0] for row in out] if width == 1 else out


def _tables(layout: Layout, values: Array) -> dict[str, list[Any]]:
    return {g: _table(layout, values, g) for g in GROUPS}


def calibration_entry(cal: Calibration, layout: Layout, wall_s: float) -> dict[str, Any]:
    """The summary's ``calibration`` object."""
    ident = cal.identifiability
    return {
        "frame_anchors": cal.parameters.frame_anchors.tolist(),
        "platform_anchors": cal.parameters.platform_anchors.tolist(),
        "length_offsets": cal.parameters.offsets.tolist(),
        "std": _tables(layout, cal.std),
        "names": list(cal.names),
        "estimate": cal.estimate.tolist(),
        "std_m": cal.std.tolist(),
        "covariance_m2": cal.covariance.tolist(),
        "residual_rms_m": cal.residual_rms,
        "variance_factor": cal.variance_factor,
        "parameters": ident.size,
        "rank": ident.rank,
        "condition": ident.condition,
        "singular_values": ident.singular_values.tolist(),
        "o1": ident.o1,
        "o3": ident.o3,
        "weak": list(ident.weak),
        "gauge": list(cal.gauge),
        "evaluations": cal.evaluations,
        "poses": int(cal.positions.shape[0]),
        "readings": int(cal.positions.shape[0] * layout.n_cables),
        "wall_s": wall_s,
    }


def truth_entry(
    study: CalibrationStudy,
    cal: Calibration,
    drawing: KinematicParameters,
    truth: KinematicParameters,
) -> dict[str, Any]:
    """The truth (in the datum's frame for self-calibration), the errors and their size in
    reported standard deviations."""
    layout = layout_of(study, drawing)
    error = cal.estimate - layout.vector(truth)
    z = np.abs(error) / cal.std
    return {
        "frame": "datum" if study.method == "self" else "A",
        "frame_anchors": truth.frame_anchors.tolist(),
        "platform_anchors": truth.platform_anchors.tolist(),
        "length_offsets": truth.offsets.tolist(),
        "errors": _tables(layout, error),
        "error_m": error.tolist(),
        "max_abs_error_m": float(np.max(np.abs(error))),
        "max_error_in_std": float(np.max(z)),
        "z_bound": Z_BOUND,
        "within_bound": bool(np.all(z <= Z_BOUND)),
    }


def _controller_anchors(params: list[KinematicParameters]) -> tuple[Array, Array]:
    return (
        np.stack([p.frame_anchors for p in params]),
        np.stack([p.platform_anchors for p in params]),
    )


def _error_entry(t: Array, states: Array, ideal: Array, want: Array) -> list[dict[str, float]]:
    """Per lane: the induced error (against the ideal controller's run) and the tracking
    error (against the desired poses), each the largest over the run [m, rad]."""
    ip, io, _ = errors(t, states, ideal, 0.0)
    tp, to, _ = errors(t, states, want, 0.0)
    return [
        {
            "induced_position_m": float(ip[k]),
            "induced_orientation_rad": float(io[k]),
            "tracking_position_m": float(tp[k]),
            "tracking_orientation_rad": float(to[k]),
        }
        for k in range(states.shape[0])
    ]


def _meets(entry: dict[str, float]) -> bool:
    return (
        entry["induced_position_m"] <= TARGET_POSITION_M
        and entry["induced_orientation_rad"] <= TARGET_ORIENTATION_RAD
    )


def validate(
    scenario: Scenario, cal: Calibration, plant: KinematicParameters, gravity: Array
) -> dict[str, Any]:
    """The closed-loop validation and the noise sweep (see the module's docstring).

    Args:
        scenario: the calibration scenario (simulated).
        cal: the calibration.
        plant: the built robot's parameters in the frame the controller works in [m].
        gravity: (3,) gravity in that frame [m/s^2].
    """
    study = scenario.calibration
    assert study is not None
    assert study.validation is not None
    assert study.simulate is not None
    val = study.validation
    vs = val.scenario
    plant_robot = plant.on(vs.robot)
    sc = dataclasses.replace(vs, robot=plant_robot, gravity=gravity)
    nominal = drawing_of(scenario.robot)
    controllers = {"ideal": plant, "nominal": nominal, "identified": cal.parameters}

    # the sweep: parameter errors drawn from the covariance each reading noise predicts
    layout = layout_of(study, nominal)
    rng = np.random.default_rng(study.simulate.seed + 3)
    drawn: list[KinematicParameters] = []
    for noise in val.reading_noise:
        scale = float(noise) / study.reading_noise if study.method == "external" else 0.0
        ident = identifiability(
            nominal, cal.positions, cal.quaternions, study.groups, float(noise),
            study.pose_noise * scale, study.angle_noise * scale,
            self_calibration=study.method == "self",
        )  # fmt: skip
        cov = ident.covariance()
        w, v = np.linalg.eigh(cov)
        root = v * np.sqrt(np.clip(w, 0.0, None))
        for _ in range(val.draws):
            x = layout.vector(plant) + root @ rng.normal(size=layout.size)
            drawn.append(layout.parameters(x, plant))

    begin = time.perf_counter()
    fa, pa = _controller_anchors([*controllers.values(), *drawn])
    # mode "model": the plant is sc.robot (built), each lane's controller its own anchors
    t, states, _, _ = closed_loop(sc, fa, pa, "model", "numba", cable_density=0.0)
    assert sc.pd is not None
    every = int(round(sc.time.sample_dt / sc.pd.control_period))
    want = _desired_table(sc)[0][::every]
    lanes = _error_entry(t, states, states[0], want)
    engines: dict[str, Any] = {}
    if "reference" in val.engines:
        engines["reference"] = {name: lanes[k] for k, name in enumerate(controllers)}
    reference_s = time.perf_counter() - begin
    begin = time.perf_counter()
    if "mujoco" in val.engines:
        runs = [
            _mujoco_loop(
                sc,
                plant_robot.replace(cable_density=0.0),
                c.on(vs.robot),
            )
            for c in controllers.values()
        ]
        mj = np.stack(runs)
        rows = _error_entry(t, mj, mj[0], want)
        engines["mujoco"] = {name: rows[k] for k, name in enumerate(controllers)}
        agreement = max(
            abs(rows[k][q] - lanes[k][q]) for k in range(len(controllers)) for q in rows[k]
        )
    else:
        agreement = 0.0
    mujoco_s = time.perf_counter() - begin
    for runs_of in engines.values():
        for entry in runs_of.values():
            entry["meets_targets"] = _meets(entry)

    sweep: list[dict[str, Any]] = []
    first = len(controllers)
    for i, noise in enumerate(val.reading_noise):
        chunk = lanes[first + i * val.draws : first + (i + 1) * val.draws]
        stats = {
            q: statistics(np.array([c[q] for c in chunk]), SWEEP_PERCENTILE)
            for q in ("induced_position_m", "induced_orientation_rad")
        }
        key = STAT_KEYS["percentile"]
        sweep.append(
            {
                "reading_noise_m": float(noise),
                **stats,
                "meets_targets": bool(
                    stats["induced_position_m"][key] <= TARGET_POSITION_M
                    and stats["induced_orientation_rad"][key] <= TARGET_ORIENTATION_RAD
                ),
            }
        )
    meeting = [
        float(noise)
        for noise, s in zip(val.reading_noise, sweep, strict=True)
        if s["meets_targets"]
    ]
    better = all(
        e["identified"][q] < e["nominal"][q]
        for e in engines.values()
        for q in ("induced_position_m", "induced_orientation_rad")
    )
    return {
        "pd_scenario": str(val.pd_scenario),
        "duration_s": sc.time.duration,
        "engines": engines,
        "targets": {
            "target_position_m": TARGET_POSITION_M,
            "target_orientation_rad": TARGET_ORIENTATION_RAD,
        },
        "identified_beats_nominal": better,
        "mujoco_vs_reference": agreement,
        "agreement_tolerance": AGREEMENT,
        "agree": bool(agreement <= AGREEMENT),
        "sweep": {
            "draws": val.draws,
            "statistic": f"percentile {SWEEP_PERCENTILE:g} over the draws",
            "pose_noise_per_reading_noise": (
                study.pose_noise / study.reading_noise if study.method == "external" else 0.0
            ),
            "angle_noise_per_reading_noise": (
                study.angle_noise / study.reading_noise if study.method == "external" else 0.0
            ),
            "levels": sweep,
            "largest_meeting_targets_m": max(meeting) if meeting else None,
        },
        "reference_s": reference_s,
        "mujoco_s": mujoco_s,
    }


def residuals_csv(cal: Calibration, readings: Array) -> str:
    """``residuals.csv``: per pose, each reading minus the identified robot's predicted
    reading at the pose used (measured or estimated) [m]."""
    pred = predicted_readings(cal.parameters, cal.positions, cal.quaternions)
    res = readings - pred
    cols = reading_columns(readings.shape[1])
    lines = ["pose," + ",".join(cols)]
    lines += [f"{k}," + ",".join(f"{v:.6e}" for v in row) for k, row in enumerate(res)]
    return "\n".join(lines) + "\n"


def run(scenario: Scenario, options: RunOptions) -> dict[str, Any]:
    """Run a calibration scenario (see the module's docstring); store its files and return
    the summary's entries."""
    study = scenario.calibration
    assert study is not None
    begin = time.perf_counter()
    robot = scenario.robot
    drawing = drawing_of(robot)
    truth: Simulated | None = None
    if study.simulate is not None:
        truth, data = simulate(scenario, options)
    else:
        assert study.data is not None
        data = study.data
    measured_s = time.perf_counter() - begin
    tick = time.perf_counter()
    cal = calibrate(study, robot, data)
    cal_s = time.perf_counter() - tick
    write_atomic(options.folder / "residuals.csv", residuals_csv(cal, data.readings))
    entries: dict[str, Any] = {
        "robot": robot.name,
        "method": study.method,
        "groups": list(study.groups),
        "noise": {
            "reading_noise_m": study.reading_noise,
            "pose_noise_m": study.pose_noise,
            "angle_noise_rad": study.angle_noise,
        },
        "measurements": str(data.file),
        "calibration": calibration_entry(cal, layout_of(study, drawing), cal_s),
    }
    passed = True
    if truth is not None:
        assert study.simulate is not None
        entries["simulate"] = {
            "engine": study.simulate.engine,
            "design": study.simulate.design,
            "poses": study.simulate.poses,
            "seed": study.simulate.seed,
            "measure_s": measured_s,
        }
        gravity = scenario.gravity
        plant = truth.built
        if study.method == "self":
            plant, motions = in_datum(truth.built, drawing, study.groups)
            gravity = motions["frame_anchors"][0] @ gravity
        judged = truth_entry(study, cal, drawing, plant)
        entries["calibration"]["truth"] = judged
        validation = validate(scenario, cal, plant, gravity)
        entries["validation"] = validation
        passed = bool(
            judged["within_bound"]
            and validation["identified_beats_nominal"]
            and validation["agree"]
        )
    entries["wall_s"] = time.perf_counter() - begin
    entries["passed"] = passed
    return entries
