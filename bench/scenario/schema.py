"""What a scenario is: the frozen dataclasses a scenario file becomes, and the constants of
the schema.

Frames and units follow :mod:`cdrpm_ref`: A is the fixed frame, B the platform frame at the
centre of mass G; SI units and radians throughout. The keys, their units and their defaults are
documented once, in ``docs/scenarios.md``; the field docstrings below repeat the units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib.resources import files
from pathlib import Path
from typing import Any, cast, get_args

import numpy as np

from bench.engines import ENGINES as _ENGINE_CLASSES
from bench.scenario.desired import SinusoidTrajectory
from cdrpm_ref.elasticity.law import ElasticCables
from cdrpm_ref.elasticity.step import SlackStep
from cdrpm_ref.errors import CdrpmError
from cdrpm_ref.rigid.dynamics import CableModel, make_state
from cdrpm_ref.rigid.robot import Robot
from cdrpm_ref.rotation import Array, rotvec_to_quat
from cdrpm_ref.workspaces.geometric import PoseGrid, WorkspaceProblem

from .defaults import RADII_PRESET

#: The folder of the shipped scenarios (package data, ``bench/scenarios/``); ids are paths
#: relative to it.
SCENARIO_ROOT: Path = Path(str(files("bench").joinpath("scenarios")))
#: The folder of the shipped studies (package data, ``bench/studies/``), run like scenarios;
#: the id of one is its file's stem.
STUDIES_ROOT: Path = Path(str(files("bench").joinpath("studies")))

#: Scenario kinds (each is run by its case module in ``bench/cases/``).
KINDS: tuple[str, ...] = (
    "open_loop",
    "pd",
    "tolerance",
    "tolerance_readings",
    "workspace",
    "cable_effects",
    "calibration",
    "pulleys",
)

#: Engines a scenario may name, in the default order (the engine registry's).
ENGINES: tuple[str, ...] = tuple(_ENGINE_CLASSES)

#: The 1-2-5 series from 1e-6 m to 5e-2 m: the default tolerance-sphere radii [m] of the KNTU
#: preset; a scenario's default scales them with its robot (:mod:`bench.scenario.defaults`).
DEFAULT_RADII: tuple[float, ...] = RADII_PRESET

#: 0.005 degree [rad], the paper's orientation precision target.
PAPER_ORIENTATION_TARGET = math.radians(0.005)

#: The ``[robot]`` keys of swivelling pulleys (CASPR's ``base_rotating_pulley``), all three
#: or none: F (n, 3) in A [m], the cable's direction of travel into F (n, 3), R [m] (one or n).
PULLEY_KEYS: tuple[str, ...] = ("pulley_fixed_locations", "pulley_entry_vectors", "pulley_radii")

#: Bisection steps of the ATS search between the last passing and first failing radius: the
#: radius is then known within (r_hi / r_lo)^(1 / 2^6), 1.5 % for a 1-2-5 grid.
BISECTIONS = 6


@dataclass(frozen=True)
class TimeGrid:
    """The output grid ``t = 0, sample_dt, ..., duration`` (inclusive).

    Attributes:
        duration: length of the run [s], a whole number of ``sample_dt``.
        sample_dt: spacing of the output samples [s].
    """

    duration: float
    sample_dt: float

    @property
    def n_samples(self) -> int:
        """Number of output samples, both ends included."""
        return int(round(self.duration / self.sample_dt)) + 1

    def times(self) -> Array:
        """(n_samples,) sample times [s], exactly ``k * sample_dt``, the last one ``duration``."""
        t = np.arange(self.n_samples, dtype=float) * self.sample_dt
        t[-1] = self.duration
        return t


@dataclass(frozen=True)
class Comparison:
    """How an engine's trajectory is compared with the reference's.

    Attributes:
        position_tolerance: largest allowed ``|g_engine - g_reference|`` [m] over the compared
            samples.
        orientation_tolerance: largest allowed rotation angle between the two orientations
            [rad] over the compared samples.
        compare_until: only samples with ``t <= compare_until`` [s] are compared (for unstable
            equilibria, where roundoff grows exponentially); the run itself lasts ``duration``.
        massless_reference: when the robot's cable density is > 0, engines that carry no cable
            mass are compared with a reference run of the same scenario with
            ``robot.cable_density = 0`` for the plant (the controller keeps its model).
        step_divisions: the step study of an open loop on held winches, or ``()``: every
            fixed-step engine again at ``timestep / d`` for each d (increasing, from 1), and the
            reference by RK4 at its ``timestep / d``, each against the reference's adaptive
            run; the observed order of convergence goes into the summary.
    """

    position_tolerance: float
    orientation_tolerance: float
    compare_until: float
    massless_reference: bool
    step_divisions: tuple[int, ...] = ()


@dataclass(frozen=True)
class PdController:
    """The paper's joint-space decentralized PD, one loop per cable, zero-order hold.

    ``tau = clip(tau_ff + kp (L - L_d) + kd (dL/dt - dL_d/dt), tension_min, tension_max)``,
    with ``L, dL/dt`` the plant's cable lengths [m] and rates [m/s] at the control instant and
    ``L_d, dL_d/dt`` those of the desired pose from the controller's robot model.

    Attributes:
        kp: proportional gain [N/m], the same for every cable.
        kd: derivative gain [N s/m].
        control_rate: rate of the zero-order hold [Hz]; tensions are constant in between.
        feedforward: ``"inverse_dynamics"`` (tau_ff distributes, at the desired pose, the
            wrench the cables must give for the desired motion: inertia and gravity, not the
            disturbance) or ``"none"`` (tau_ff = ``pretension`` in every cable).
        force_distribution: ``"qp"``, ``"closed_form"`` or ``"improved_closed_form"``.
        pretension: tension the distribution stays nearest to [N] (tau_m of the closed form).
        position_error_bound: largest allowed tracking error ``|g - g_d|`` [m], or None.
        orientation_error_bound: largest allowed orientation tracking error [rad], or None.
        winch: ``"force"`` (the drive imposes the tensions; the encoder reads the unstretched
            length ``l = L / (1 + tau / EA)`` of elastic cables) or ``"position"`` (an ideal
            servo pays out ``l_cmd = L_d / (1 + tau_ff / EA)``; tensions follow the cable law).
        tension_gain: position winches only: the integral gain g [-] per control period of the
            correction on measured tensions, ``e_{k+1} = e_k + g (tau_meas,k - tau_ff,k) l_k /
            EA_c`` [m] added to ``l_cmd``; 0 (the default) turns it off, at most 1.
        controller_cable_stiffness: position winches only: the EA_c [N] per cable the
            controller believes in (for ``l_cmd`` and the correction), or None for the
            plant's.
    """

    kp: float
    kd: float
    control_rate: float
    feedforward: str
    force_distribution: str
    pretension: float
    position_error_bound: float | None
    orientation_error_bound: float | None
    winch: str = "force"
    tension_gain: float = 0.0
    controller_cable_stiffness: Array | None = None

    @property
    def control_period(self) -> float:
        """Zero-order-hold period ``1 / control_rate`` [s]."""
        return 1.0 / self.control_rate


@dataclass(frozen=True)
class ToleranceStudy:
    """The assembly-tolerance study of the paper's section IV (allowed tolerance sphere).

    Attributes:
        mode: ``"assembly"`` (plant anchors displaced, controller nominal), ``"model"``
            (plant nominal, controller's model displaced) or ``"directions"`` (the plant's
            tensions act along the displaced cable directions while its lengths, measured
            by the controller, stay the nominal geometry's; controller nominal).
        samples: random draws per radius.
        seed: seed of ``np.random.default_rng``.
        radii_fixed: (k,) increasing radii r_ATS of the frame anchors' ball [m].
        radii_moving: (m,) increasing radii s_ATS of the platform anchors' ball [m].
        which: anchor sets studied, from ``"fixed"``, ``"moving"``, ``"both"``.
        target_position_error: precision to retain [m] (paper: 0.015 mm).
        target_orientation_error: precision to retain [rad] (paper: 0.005 degree).
        percentile: statistic over the samples, a percentile in (0, 100].
        error_reference: which error the ATS search bounds: ``"nominal"`` (the induced
            error, against the closed loop with unperturbed anchors; the default) or
            ``"desired"`` (the tracking error, against the desired pose). Both are reported.
        error_window_start: the error is the max over ``t >= error_window_start`` [s].
        paper_ats_fixed: the paper's r_ATS [m] for the report to compare with, or None.
        paper_ats_moving: the paper's s_ATS [m], or None.
        displacement: ``"independent"`` (one vector per anchor, the default) or ``"common"``
            (one vector r for every frame anchor and one s for every platform anchor, eq. (19)
            as printed).
        error_metric: the reduction over the window of each draw's error: ``"max"`` (the
            default), ``"rms"`` (root mean square over the samples) or ``"final"`` (the last
            sample).
        statistic: the statistic over draws the search bounds: ``"percentile"`` (the
            default, ``percentile``), ``"mean"`` or ``"max"``.
        start: where every closed loop starts: ``"nominal"`` (the default: at the scenario's
            initial state, the nominal robot's equilibrium, so that a displaced robot first
            settles) or ``"equilibrium"`` (each loop at its own equilibrium holding the
            desired state at t = 0, reached by the same closed loop held there first).
    """

    mode: str
    samples: int
    seed: int
    radii_fixed: Array
    radii_moving: Array
    which: tuple[str, ...]
    target_position_error: float
    target_orientation_error: float
    percentile: float
    error_reference: str
    error_window_start: float
    paper_ats_fixed: float | None
    paper_ats_moving: float | None
    displacement: str = "independent"
    error_metric: str = "max"
    statistic: str = "percentile"
    start: str = "nominal"


@dataclass(frozen=True)
class CableEffectsStudy:
    """Which cable model a robot needs (``docs/cable_effects.md``): each cable effect's pose
    error against rigid massless cables, on a PD scenario's robot, gains and trajectory.

    Attributes:
        pd_scenario: the PD scenario file it reads (robot, gains, trajectory, pretension).
        density: rho of the cables [kg/m], > 0.
        stiffness: EA of every cable [N], > 0.
        start: start of the simulated window of the PD trajectory [s], >= 0.
        duration: length of that window [s], > 0.
        bead_chain: also store the MuJoCo bead chain's convergence table.
    """

    pd_scenario: Path
    density: float
    stiffness: float
    start: float
    duration: float
    bead_chain: bool = False


@dataclass(frozen=True)
class CalibrationData:
    """The measurements a calibration reads (``docs/scenarios.md``, "Calibration").

    Attributes:
        file: the CSV file they were read from.
        readings: (N, n) encoder readings [m], geometric length plus offset.
        positions: (N, 3) measured positions of G in A [m] (the starting guesses for
            self-calibration), or None when the file has no pose columns.
        quaternions: (N, 4) unit quaternions ``[w, x, y, z]`` of B in A, or None.
    """

    file: Path
    readings: Array
    positions: Array | None
    quaternions: Array | None


@dataclass(frozen=True)
class CalibrationSimulation:
    """A simulated calibration study: a built robot drawn from the drawing and measured.

    Attributes:
        seed: seed of every draw (the built robot, the poses, the noise).
        engine: the engine whose cable lengths give the readings.
        frame_radius: radius of each frame anchor's ball, in A [m].
        platform_radius: radius of each platform anchor's ball, in B [m].
        offset_range: (low, high) of the built robot's offsets [m].
        poses: how many poses are measured.
        design: ``"box"`` (random in the box) or ``"greedy"`` (chosen from ``candidates``
            random ones by the observability index).
        candidates: how many random poses the greedy design chooses from.
        low: (3,) lower corner of the box of positions of G in A [m].
        high: (3,) upper corner [m].
        max_angle: largest rotation angle of an orientation [rad].
    """

    seed: int
    engine: str
    frame_radius: float
    platform_radius: float
    offset_range: tuple[float, float]
    poses: int
    design: str
    candidates: int
    low: Array
    high: Array
    max_angle: float


@dataclass(frozen=True)
class CalibrationValidation:
    """The closed loop a simulated calibration is judged by.

    Attributes:
        pd_scenario: the ``kind = "pd"`` file (gains, trajectory, engine settings).
        scenario: that scenario, its robot replaced by the drawing and its time grid cut
            to ``duration``.
        engines: the engines the closed loop runs on.
        reading_noise: (k,) the reading noises [m] of the predicted-error sweep.
        draws: parameter errors drawn per sweep level.
    """

    pd_scenario: Path
    scenario: Scenario
    engines: tuple[str, ...]
    reading_noise: Array
    draws: int


@dataclass(frozen=True)
class CalibrationStudy:
    """A kinematic calibration (``docs/calibration.md``): anchors and offsets identified from
    encoder readings, with the poses measured (external) or not (self).

    Attributes:
        method: ``"external"`` or ``"self"``.
        length_offsets: whether the readings carry length offsets (then estimated).
        groups: the estimated parameter groups, in the order of
            :data:`cdrpm_ref.calibration.GROUPS`.
        reading_noise: standard deviation of a reading [m].
        pose_noise: of a measured position, per axis of A [m] (self: of the guesses).
        angle_noise: of a measured orientation, per axis of its rotation vector in A [rad]
            (self: of the guesses).
        data: the measurements read from ``measurements``, or None for a simulated study
            (its measurements are written by the run, then read the same way).
        simulate: the simulated study, or None.
        validation: the closed-loop validation of a simulated study, or None.
    """

    method: str
    length_offsets: bool
    groups: tuple[str, ...]
    reading_noise: float
    pose_noise: float
    angle_noise: float
    data: CalibrationData | None
    simulate: CalibrationSimulation | None
    validation: CalibrationValidation | None


@dataclass(frozen=True)
class WorkspaceStudy:
    """A workspace computation (``docs/workspace.md``): criteria over a pose grid.

    Attributes:
        wrench_min: (6,) lower corner of the external wrench box at G in A [N; N m], or None
            (with ``wrench_max``) for gravity alone.
        wrench_max: (6,) upper corner [N; N m], or None.
        orientations: (K, 3) rotation vectors B -> A [rad], one position grid each.
        x: [start, stop, count] of the x positions of G in A [m].
        y: the same for y [m].
        z: the same for z [m].
        criteria: the workspaces computed, in ``cdrpm_ref.workspaces.geometric.CRITERIA`` order.
        moment_length: length [m] that turns a moment into a force in the metric, or None for
            the largest distance of a platform anchor from G.
        allow_large: allow a grid of more than ``cdrpm_ref.workspaces.geometric.MAX_POSES`` poses.
    """

    wrench_min: Array | None
    wrench_max: Array | None
    orientations: Array
    x: tuple[float, float, int]
    y: tuple[float, float, int]
    z: tuple[float, float, int]
    criteria: tuple[str, ...]
    moment_length: float | None
    allow_large: bool

    def problem(self, robot: Robot, gravity: Array) -> WorkspaceProblem:
        """The problem this study computes for a robot under gravity (3,) [m/s^2] in A."""
        return WorkspaceProblem(
            robot,
            gravity=np.array(gravity, dtype=float),
            wrench_min=self.wrench_min,
            wrench_max=self.wrench_max,
            criteria=self.criteria,
            moment_length=self.moment_length,
        )

    def grid(self) -> PoseGrid:
        """The pose grid: orientation slowest, then x, y, z (z fastest)."""
        return PoseGrid(self.x, self.y, self.z, self.orientations, self.allow_large)


@dataclass(frozen=True)
class PulleyStudy:
    """What ignoring a robot's pulleys costs (``docs/pulleys.md``, "The pulley study"): the
    pulley model (lengths counted from F, wrap included) against the point model (straight
    cables from F), along a trajectory and over a workspace grid.

    Attributes:
        poses: how many of the trajectory's samples, evenly spaced from t = 0 to the end, the
            controller that ignores the pulleys is solved at (forward kinematics over the
            pulleys), >= 1.
        workspace: the workspace grid and criteria the LP method decides for both models.
    """

    poses: int
    workspace: WorkspaceStudy


@dataclass(frozen=True)
class Scenario:
    """One validated scenario file.

    Attributes:
        id: dotted id from the path (``pd/circle_xy.toml`` -> ``"pd.circle_xy"``).
        path: the file.
        kind: ``"open_loop"``, ``"pd"``, ``"tolerance"`` or ``"workspace"``. A workspace
            scenario runs no engine and has no time: its ``engines`` and
            ``engine_settings`` are empty, ``time`` is the single sample t = 0 s, the initial
            state is the centre at rest and ``comparison`` holds the defaults, none of them
            used.
        description: one or two sentences for the report.
        engines: engines that run it, in order.
        gravity: (3,) gravitational acceleration in A [m/s^2].
        robot: the robot, built and validated (nominal geometry for tolerance studies).
        position: (3,) initial position of G in A [m].
        rotation_vector: (3,) initial orientation, axis times angle [rad], B relative to A.
        velocity: (3,) initial velocity of G in A [m/s].
        angular_velocity: (3,) initial angular velocity in A [rad/s].
        disturbance: (6,) constant disturbance wrench ``[F_D; tau_D]`` at G in A [N; N m].
        tensions: (n,) constant open-loop tensions [N]; None unless kind is open_loop, and None
            when the open loop hangs on ``unstretched_lengths`` instead.
        time: the output grid.
        engine_settings: settings of every known engine (defaults filled in), by name.
        comparison: tolerances of the engine-versus-reference comparison.
        pd: the controller (pd and tolerance kinds), else None.
        trajectory: the desired trajectory (pd and tolerance kinds), else None.
        tolerance: the tolerance study (tolerance kind), else None.
        allow_large: raise the size limits of :mod:`bench.scenario.limits` to their large values.
        workspace: the workspace study (workspace kind), else None.
        cables: EA [N] and c [N s/m] of elastic cables (``[robot] cable_stiffness``), or None
            for rigid cables.
        unstretched_lengths: (n,) winch lengths held still [m] of an elastic open loop, else
            None.
        warnings: messages for the summary that do not stop the run (e.g. a coarse
            ``sample_dt`` for the fastest elastic mode).
        readings: the readings of a ``tolerance_readings`` study
            (:class:`bench.scenario.readings.ReadingsTable`), else None.
        cable_effects: the cable-effects study (cable_effects kind), else None.
        calibration: the calibration study (calibration kind), else None.
        pulley_study: the pulley study (pulleys kind), else None.
        fixed_step: on held winches, the error estimate behind the default fixed step
            through slack events (:func:`cdrpm_ref.elasticity.step.slack_step`), else None.
        inputs: every file read to make the scenario, each with the SHA-256 of its bytes
            when read: the scenario file first, then the robot file it names, and for a
            cable_effects study its PD scenario's inputs. Stored results are reused only for
            the same inputs (:func:`bench.store.provenance.results_key`).
        robot_warnings: what is odd about the robot's geometry (coincident anchors, anchors
            on one line, a platform outside the frame's box at the start;
            :mod:`bench.scenario.geometry`), for the summary's ``warnings``.
    """

    id: str
    path: Path
    kind: str
    description: str
    engines: tuple[str, ...]
    gravity: Array
    robot: Robot
    position: Array
    rotation_vector: Array
    velocity: Array
    angular_velocity: Array
    disturbance: Array
    tensions: Array | None
    time: TimeGrid
    engine_settings: dict[str, dict[str, Any]]
    comparison: Comparison
    pd: PdController | None = None
    trajectory: SinusoidTrajectory | None = None
    tolerance: ToleranceStudy | None = None
    allow_large: bool = False
    workspace: WorkspaceStudy | None = None
    cables: ElasticCables | None = None
    unstretched_lengths: Array | None = None
    warnings: tuple[str, ...] = ()

    @property
    def elastic_plant(self) -> bool:
        """True when the engines carry the elastic law (winches drive them): an open loop on
        held winch lengths, or position-controlled winches. Force-controlled winches impose
        the tensions, so the plant's motion is the rigid one."""
        if self.cables is None:
            return False
        return self.unstretched_lengths is not None or (
            self.pd is not None and self.pd.winch == "position"
        )

    readings: Any = None
    cable_effects: CableEffectsStudy | None = None
    calibration: CalibrationStudy | None = None
    pulley_study: PulleyStudy | None = None
    fixed_step: SlackStep | None = None
    inputs: tuple[tuple[Path, str], ...] = ()
    robot_warnings: tuple[str, ...] = ()

    def initial_state(self) -> Array:
        """(13,) state ``[g [m], q wxyz (B -> A), v [m/s], omega [rad/s]]``, all in A."""
        return make_state(
            self.position,
            rotvec_to_quat(self.rotation_vector),
            self.velocity,
            self.angular_velocity,
        )

    @property
    def cable_model(self) -> CableModel:
        """The reference engine's cable velocity field, ``"stretching"`` or
        ``"inextensible"`` (``"stretching"`` under the quasi-static catenary, whose cables
        have no inertia): the controller's model takes it."""
        value = self.engine_settings["reference"]["cable_model"]
        if value == "catenary":
            return "stretching"
        if value not in get_args(CableModel):  # checked by the engine's settings already
            raise CdrpmError(f"engines.reference.cable_model: {value!r}")
        return cast(CableModel, value)
