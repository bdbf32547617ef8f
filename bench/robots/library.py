"""The generated suite of a robot (:func:`suite`, what ``cdrpm-bench validate`` runs), and the
library's scenarios: part of that suite for every robot of the library.

The suite holds the checks of :data:`bench.robots.checks.CHECKS`. For each model folder
``bench/models/<robot>/`` imported from CASPR (its ``robot.toml`` beside a ``caspr/`` folder),
the library ships five of them (:data:`bench.robots.checks.LIBRARY_CHECKS`), written by the
same code, under ``bench/scenarios/library/<robot>/``:

* ``static_balance`` (open loop): the platform at rest at the home pose under gravity, held by
  the tensions the QP force distribution finds within that robot's limits (nearest to a
  pretension of about the platform's weight): it should not move;
* ``free_vibration`` (open loop): the same tensions, released from the home pose lowered by
  0.1 % of the frame's size: it oscillates about the equilibrium; the description gives the
  eigenvalues of ``M^-1 K`` there and the stability verdict under constant tensions;
* ``pd_circle`` (pd): the joint-space PD tracks, over its 0.5 s ramp, a horizontal circle
  about home whose radius is 1 % of the frame's size and whose peak acceleration is
  0.5 m/s^2 (the KNTU's ``pd.circle_xy``: 0.05 m at 0.5 Hz), with the schema's default
  gains for the robot (from its own ``M^-1 J^T J`` at home);
* ``workspace_gravity`` and ``workspace_box`` (workspace): the three workspaces over the
  robot's own box of positions (``[workspace]`` of its ``robot.toml``), at the home
  orientation, under gravity alone and with a wrench box of +-10 % of the platform's weight
  in force and +-10 % of its weight times the largest anchor distance from G in moment (the
  KNTU's +-10 N / +-1 N m, relative to the robot), on a grid of
  :data:`WORKSPACE_POINTS` cubed positions.

The suite adds: ``pd_six_dof`` (pd), every pose component on its own sinusoid about home, the
KNTU's ``pd.six_dof`` relative to the robot (:func:`six_dof_motion`); ``cable_effects``, the
cable effects on the PD circle with cable data by a steel-rope rule
(:func:`cable_effects_text`); ``tolerance``, a short assembly-tolerance study on the six-DOF
loop; ``elastic_free_vibration`` when the robot file gives its cables' EA (a ``[cables]``
table with ``stiffness`` [N], one or one per cable: :func:`elastic_text`); and it names why
a check is not built (no home balance, rigid cables, no pulleys).

Every setting that would depend on the KNTU CDRPM's size is relative to the robot: the PD
gains are the schema's own defaults (:func:`bench.scenario.defaults.pd_gains`, from the
robot's ``M^-1 J^T J`` at home), so the files leave them out; the comparison tolerances are
written, 5e-10 m (open loop) and 2e-9 m (PD) per metre of frame and 1e-9 rad and 4e-9 rad,
because they are tighter than the schema's defaults (1e-8 m for the preset's 4.9 m frame, i.e.
2.04e-9 m per metre, and 1e-8 rad); the compared window scales with the growth rate of an
unstable equilibrium and MuJoCo's step with the fastest mode, which no default knows.
Regenerate with ``python -m bench.robots.library``; ``tests/test_library.py`` fails if the shipped
files drift.
"""

from __future__ import annotations

import argparse
import math
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bench.robots.checks import LIBRARY_CHECKS, NEEDS_BALANCE
from bench.robots.folders import MODELS_ROOT
from bench.scenario.defaults import pd_gains, radii
from bench.scenario.schema import SCENARIO_ROOT
from bench.scenario.sections import read_robot
from bench.scenario.table import Table
from cdrpm_ref import CdrpmError
from cdrpm_ref.rigid.dynamics import Model
from cdrpm_ref.rigid.force_distribution import distribute
from cdrpm_ref.rigid.robot import Robot
from cdrpm_ref.rigid.stiffness import modes
from cdrpm_ref.rotation import Array, matrix_to_quat

#: Where the generated scenarios go.
LIBRARY_ROOT: Path = SCENARIO_ROOT / "library"
GRAVITY = 9.81  # [m/s^2] along -z of A
DURATION = 1.0  # [s] of every generated run
#: Comparison tolerance per metre of frame size [m/m]: 1e-9 m for the KNTU's ~2.4 m, i.e. the
#: shipped static balance's tolerance, scaled.
TOLERANCE_PER_METRE = 5e-10
#: Roundoff (1e-14) may grow by this factor before comparisons stop (to ~1e-10, 1 % of the
#: smallest tolerance): at rate s the window is acosh(GROWTH) / s.
GROWTH = 1e4
#: MuJoCo RK4 steps per radian of the fastest mode (omega dt <= 0.02: RK4's phase error
#: ~(omega dt)^4 / 120 per step, far below the tolerances over a run).
STEPS_PER_RADIAN = 50.0
CONTROL_RATE = 1000.0  # [Hz]
CIRCLE_RADIUS = 0.01  # [m per m of frame size]
CIRCLE_ACCELERATION = 0.5  # [m/s^2] peak
PD_RAMP = 0.5  # [s] of the septic ramp
#: [s] the ramp to the full circle: kept short, a closed loop on three engines costs about
#: 7 s of CPU per simulated second.
PD_DURATION = 0.5
#: The six-DOF sinusoid: the KNTU's ratios of frequency (x, y, z, then rx, ry, rz), its phases
#: [rad] and its largest rotation [rad] (3 degrees).
SIX_DOF_RATIOS = (0.5, 0.4, 0.6, 0.3, 0.35, 0.25)
SIX_DOF_PHASES = [math.pi / 2, 0.0, math.pi / 4, 0.0, math.pi / 2, math.pi / 4]
SIX_DOF_ANGLE = math.radians(3.0)
#: The pulleys' check releases the platform this far below home [m per m of frame]: ten times
#: the free vibration's drop, so that the pulleys swivel and their wraps change.
PULLEY_DROP = 1e-2
#: PD comparison tolerance per metre of frame [m/m]: the KNTU's 1e-8 m for its ~4.9 m diagonal.
PD_TOLERANCE_PER_METRE = 2e-9
#: Positions per axis of the library's workspace grids (9^3 = 729 poses: about 2 s of LP each).
WORKSPACE_POINTS = 9
#: The library's wrench box, relative to the platform's weight m g [N] (and m g r_max [N m]).
WORKSPACE_BOX = 0.1
_STEPS = (1e-4, 5e-5, 2e-5, 1e-5, 5e-6, 2e-6, 1e-6)  # [s] divide 1e-3 s exactly


def _num(x: float) -> str:
    text = repr(float(x))
    return text if ("." in text or "e" in text) else text + ".0"


def _list(values: object) -> str:
    return "[" + ", ".join(_num(v) for v in np.asarray(values, dtype=float).ravel()) + "]"


def load_robot(folder: Path) -> Robot:
    """The robot of ``folder/robot.toml``."""
    path = folder / "robot.toml"
    data = tomllib.loads(path.read_text())
    return read_robot(Table(str(path), "", data), folder)


def home_tensions(robot: Robot) -> np.ndarray:
    """(n,) QP tensions [N] holding the platform at home, nearest to about its weight.

    Raises:
        CdrpmError: no tensions within the robot's limits hold it there.
    """
    lo, hi = robot.tension_min, robot.tension_max
    pretension = pd_pretension(robot)
    W = robot.structure_matrix(robot.home_position, robot.home_rotation)
    wrench = np.array([0.0, 0.0, robot.mass * GRAVITY, 0.0, 0.0, 0.0])
    found = distribute(W, wrench, lo, hi, method="qp", pretension=pretension)
    if not found.feasible:
        raise CdrpmError(
            f"{robot.name}: no tensions within the limits hold the platform at home "
            f"(|W tau - w| = {float(np.linalg.norm(found.residual)):.3g}; {found.message})"
        )
    return found.tensions


def _sig(x: float, digits: int = 3) -> float:
    return float(f"{x:.{digits}g}")


@dataclass(frozen=True)
class Sizes:
    """Durations [s], workspace grid (points per axis) and tolerance draws per radius of the
    generated scenarios (:data:`FULL`, or :data:`QUICK` for a first look: shorter runs, a
    coarser grid, fewer draws)."""

    duration: float
    pd_duration: float
    workspace_points: int
    tolerance_samples: int


FULL = Sizes(DURATION, PD_DURATION, WORKSPACE_POINTS, 16)
QUICK = Sizes(0.2, 0.2, 5, 6)


def _robot_path(folder: Path, robot_file: str | None) -> str:
    """The ``robot.file`` of the generated scenarios: ``robot_file``, or the library's path
    from :data:`LIBRARY_ROOT` to ``folder``'s robot file."""
    return f"../../../models/{folder.name}/robot.toml" if robot_file is None else robot_file


def pd_pretension(robot: Robot) -> float:
    """The pretension [N] of the home balance and the closed loops: about the platform's
    weight, kept 1 % of the narrowest tension range inside every cable's limits."""
    lo, hi = robot.tension_min, robot.tension_max
    span = float(np.min(hi - lo))
    return float(np.clip(robot.mass * GRAVITY, lo.max() + 0.01 * span, hi.min() - 0.01 * span))


def six_dof_motion(robot: Robot, size: float) -> tuple[list[float], list[float]]:
    """The six-DOF sinusoid's amplitudes (x, y, z [m], then rx, ry, rz [rad]) and frequencies
    [Hz] about home, the KNTU's ``pd.six_dof`` made relative to the robot: each translation
    :data:`CIRCLE_RADIUS` of the frame's size ``size`` [m], the fastest at
    :data:`CIRCLE_ACCELERATION` peak and the others at the KNTU's ratios of frequency; each
    rotation the angle that moves the farthest platform anchor by that amplitude, at most
    :data:`SIX_DOF_ANGLE`, at the KNTU's ratios of the rotations' frequencies."""
    a = CIRCLE_RADIUS * size
    fastest = math.sqrt(CIRCLE_ACCELERATION / a) / (2.0 * math.pi)
    reach = float(np.max(np.linalg.norm(robot.platform_anchors, axis=1)))
    angle = min(SIX_DOF_ANGLE, a / reach)
    frequency = [fastest * r / max(SIX_DOF_RATIOS) for r in SIX_DOF_RATIOS]
    return [a, a, a, angle, angle, angle], [_sig(f, 4) for f in frequency]


@dataclass(frozen=True)
class _ClosedLoop:
    """What the generated PD scenarios of one robot share: its name, robot file, MuJoCo step
    [s], gains kp [N/m] and kd [N s/m], pretension [N], duration [s] and frame size [m]."""

    name: str
    rel: str
    step: float
    kp: float
    kd: float
    pretension: float
    duration: float
    size: float

    def sections(
        self,
        centre: np.ndarray,
        amplitude: list[float],
        frequency: list[float],
        phase: list[float],
        amplitude_unit: str = "m",
    ) -> list[str]:
        """The ``[robot]``, ``[trajectory]``, ``[pd]`` and ``[time]`` lines of a closed loop on
        the sinusoid ``centre + r(t) amplitude sin(2 pi frequency t + phase)`` per pose
        component (m, rad; Hz; rad) after the septic ramp; the amplitude's comment names
        ``amplitude_unit``."""
        return [
            "[robot]",
            f'file = "{self.rel}"',
            "",
            "[trajectory]",
            'type = "sinusoid"',
            'ramp = "septic"',
            f"ramp_time = {_num(PD_RAMP)}                            # s",
            f"centre = {_list(centre)}   # m, rad: home",
            f"amplitude = {_list(amplitude)}   # {amplitude_unit}",
            f"frequency = {_list(frequency)}   # Hz",
            f"phase = {_list(phase)}   # rad",
            "",
            "[pd]",
            "# kp, kd: the schema's defaults for this robot (docs/scenarios.md, defaults",
            f"# relative to the robot): kp = {self.kp:.6g} N/m, kd = {self.kd:.6g} N s/m",
            f"control_rate = {_num(CONTROL_RATE)}                   # Hz",
            'feedforward = "inverse_dynamics"',
            'force_distribution = "closed_form"',
            f"pretension = {_num(self.pretension)}   # N",
            "",
            "[time]",
            f"duration = {_num(self.duration)}                           # s",
            "sample_dt = 0.001                          # s",
            "",
        ]

    def text(self, description: list[str], motion: list[str]) -> str:
        """A ``pd`` scenario on every engine: its description lines and the :meth:`sections`
        of its motion, compared to :data:`PD_TOLERANCE_PER_METRE` of the frame's size."""
        return "\n".join(
            [
                f"# {self.name}: generated by bench.robots.library; do not edit (python -m "
                f"bench.robots.library).",
                'kind = "pd"',
                'description = """',
                *description[:-1],
                description[-1] + '"""',
                "gravity = [0.0, 0.0, -9.81]                # m/s^2, fixed frame",
                "",
                "[engines.reference]                        # the defaults but MuJoCo's step",
                "[engines.mujoco]",
                f"timestep = {_num(self.step)}                     # s",
                "[engines.pinocchio]",
                "",
                *motion,
                "[comparison]",
                f"# {PD_TOLERANCE_PER_METRE:g} m per metre of frame ({self.size:.3g} m)",
                f"position_tolerance = {PD_TOLERANCE_PER_METRE * self.size:.3g}            # m",
                f"orientation_tolerance = {PD_TOLERANCE_PER_METRE * 2:.3g}        # rad",
                "",
            ]
        )

    def tolerance(self, motion: list[str], samples: int, fixed: Array, moving: Array) -> str:
        """A short assembly-tolerance study on the closed loop of ``motion`` (its
        :meth:`sections`): ``samples`` draws per radius, the radii ``fixed`` and ``moving``
        [m], the paper's targets (0.015 mm, 0.005 degree, the schema's defaults); the compiled
        sweep and MuJoCo's subset of draws by RK4 at this loop's MuJoCo step."""
        return "\n".join(
            [
                f"# {self.name}: generated by bench.robots.library; do not edit (python -m "
                f"bench.robots.library).",
                'kind = "tolerance"',
                'description = """',
                f"A short assembly-tolerance study of {self.name}: the robot built with every",
                "frame anchor (then every platform anchor) displaced uniformly in a ball, the",
                f"controller nominal, on the six-DOF closed loop; {samples} draws per radius,",
                'the paper\'s targets (0.015 mm, 0.005 degree)."""',
                "gravity = [0.0, 0.0, -9.81]                # m/s^2, fixed frame",
                "",
                "[engines.reference]",
                'method = "RK4"',
                f"timestep = {_num(self.step)}                     # s",
                "[engines.mujoco]",
                'integrator = "RK4"',
                f"timestep = {_num(self.step)}                     # s",
                "",
                *motion,
                "[tolerance]",
                'mode = "assembly"',
                f"samples = {samples}",
                "seed = 1",
                f"radii_fixed = {_list(fixed)}   # m",
                f"radii_moving = {_list(moving)}   # m",
                'which = ["fixed", "moving"]',
                "",
            ]
        )


def balanced_scenarios(
    robot: Robot, tau: Array, rel: str, sizes: Sizes, name: str
) -> dict[str, str]:
    """File name -> text of the generated scenarios that start from the home balance
    (:data:`bench.robots.checks.NEEDS_BALANCE` but the elastic one).

    Args:
        robot: the robot of the model folder.
        tau: (n,) its home balance's tensions [N] (:func:`home_tensions`).
        rel: the ``robot.file`` the scenarios name, relative to where they are written.
        sizes: the runs' durations and the tolerance draws.
        name: the robot's name in the descriptions.
    """
    model = Model(robot.replace(cable_density=0.0), np.array([0.0, 0.0, -GRAVITY]))
    m = modes(model, robot.home_position, matrix_to_quat(robot.home_rotation), tau)
    vals = np.asarray(m.eigenvalues)
    size = float(np.linalg.norm(np.ptp(robot.frame_anchors, axis=0)))
    tol = TOLERANCE_PER_METRE * size
    growth = math.sqrt(max(0.0, -float(np.min(vals.real))))
    window = sizes.duration if growth == 0.0 else min(sizes.duration, math.acosh(GROWTH) / growth)
    window = max(round(window, 3), 0.001)
    fastest = math.sqrt(float(np.max(np.abs(vals))))
    step = next((s for s in _STEPS if fastest * s <= 1.0 / STEPS_PER_RADIAN), _STEPS[-1])
    verdict = "stable" if m.stable else "unstable"
    eig = ", ".join(f"{v.real:.4g}" for v in vals)
    duration = sizes.duration
    common = [
        "gravity = [0.0, 0.0, -9.81]                # m/s^2, fixed frame",
        "",
        "[engines.reference]                        # every engine, the defaults but MuJoCo's step",
        "[engines.mujoco]",
        f"timestep = {_num(step)}                     # s: {STEPS_PER_RADIAN:g} steps per radian"
        " of the fastest mode",
        "[engines.pinocchio]",
        "",
        "[robot]",
        f'file = "{rel}"',
        "",
        "[open_loop]",
        f"tensions = {_list(tau)}   # N: QP force distribution at home",
        "",
        "[time]",
        f"duration = {_num(duration)}                           # s",
        "sample_dt = 0.001                          # s",
        "",
        "[comparison]",
        f"# {TOLERANCE_PER_METRE:g} m per metre of frame ({size:.3g} m); the window stops where",
        f"# roundoff has grown {GROWTH:g} times (rate {growth:.3g} 1/s) or at the end.",
        f"position_tolerance = {tol:.3g}            # m",
        f"orientation_tolerance = {TOLERANCE_PER_METRE * 2:.3g}        # rad",
        f"compare_until = {_num(window)}                     # s",
        "",
    ]
    dz = 1e-3 * size
    start = robot.home_position - np.array([0.0, 0.0, dz])
    texts = {}
    texts["static_balance.toml"] = "\n".join(
        [
            f"# {name}: generated by bench.robots.library; do not edit (python -m "
            f"bench.robots.library).",
            'kind = "open_loop"',
            'description = """',
            f"Static balance of {name} at its home pose under gravity, held by the QP force",
            "distribution's tensions within its limits: the platform should not move. Under these",
            f"constant tensions the equilibrium is {verdict} (eigenvalues of M^-1 K: {eig} s^-2).",
            '"""',
            *common,
        ]
    )
    texts["free_vibration.toml"] = "\n".join(
        [
            f"# {name}: generated by bench.robots.library; do not edit (python -m "
            f"bench.robots.library).",
            'kind = "open_loop"',
            'description = """',
            f"Free vibration of {name}: the static-balance tensions held constant, released",
            f"at rest {dz:.3g} m below home. The equilibrium is {verdict}",
            f'(eigenvalues of M^-1 K: {eig} s^-2)."""',
            *common,
            "[initial]",
            f"position = {_list(start)}   # m",
            f"rotation_vector = {_list(robot.home_rotation_vector)}   # rad",
            "",
        ]
    )
    if robot.pulleys is not None:
        drop = PULLEY_DROP * size
        texts["pulleys.toml"] = "\n".join(
            [
                f"# {name}: generated by bench.robots.library; do not edit (python -m "
                f"bench.robots.library).",
                'kind = "open_loop"',
                'description = """',
                f"The pulleys of {name}: the static-balance tensions held constant, released at",
                f"rest {drop:.3g} m below home, so that every pulley swivels and its wrap and exit",
                "point move with the pose; MuJoCo wraps its own tendons over swivelling",
                'cylinders, the other engines take the pulley model."""',
                *common,
                "[initial]",
                f"position = {_list(robot.home_position - np.array([0.0, 0.0, drop]))}   # m",
                f"rotation_vector = {_list(robot.home_rotation_vector)}   # rad",
                "",
            ]
        )
    kp, kd = pd_gains(robot)
    assert kp is not None  # the robot's Jacobian has rank 6 at home (Robot and the importer)
    radius = CIRCLE_RADIUS * size
    freq = math.sqrt(CIRCLE_ACCELERATION / radius) / (2.0 * math.pi)
    pretension = pd_pretension(robot)
    centre = np.concatenate([robot.home_position, robot.home_rotation_vector])
    loop = _ClosedLoop(name, rel, step, kp, kd, pretension, sizes.pd_duration, size)
    circle = loop.sections(
        centre,
        [radius, radius, 0, 0, 0, 0],
        [freq, freq, 0, 0, 0, 0],
        [math.pi / 2, 0, 0, 0, 0, 0],
    )
    texts["pd_circle.toml"] = loop.text(
        [
            f"Closed loop on {name}: G tracks a horizontal circle of radius {radius:.3g} m about",
            f"home at {freq:.3g} Hz (peak acceleration {CIRCLE_ACCELERATION:g} m/s^2), PD at",
            f"{CONTROL_RATE:g} Hz with inverse-dynamics feedforward; gains kp = {kp:.3g} N/m,",
            f"kd = {kd:.3g} N s/m, the schema's defaults for this robot (from its M^-1 J^T J",
            "at home).",
        ],
        circle,
    )
    amplitude, frequency = six_dof_motion(robot, size)
    six_dof = loop.sections(centre, amplitude, frequency, SIX_DOF_PHASES, "m, rad")
    texts["pd_six_dof.toml"] = loop.text(
        [
            f"Closed loop on {name}, six DOF: every component of the pose follows its own",
            f"sinusoid about home ({amplitude[0]:.3g} m at {frequency[0]:.3g} to "
            f"{frequency[2]:.3g} Hz, at most {CIRCLE_ACCELERATION:g} m/s^2",
            f"peak acceleration per axis; {amplitude[3]:.3g} rad about each axis at "
            f"{frequency[5]:.3g} to {frequency[4]:.3g} Hz),",
            f"as the KNTU's pd.six_dof relative to this robot's size; PD at {CONTROL_RATE:g} Hz",
            "with inverse-dynamics feedforward and the schema's default gains.",
        ],
        six_dof,
    )
    texts["tolerance.toml"] = loop.tolerance(
        six_dof,
        sizes.tolerance_samples,
        radii(robot, "fixed")[TOLERANCE_RADII],
        radii(robot, "moving")[TOLERANCE_RADII],
    )
    texts["cable_effects.toml"] = cable_effects_text(
        name, float(robot.tension_max.max()), "pd_circle.toml", sizes.pd_duration
    )
    return texts


def workspace_scenarios(
    folder: Path, robot: Robot, rel: str, points: int = WORKSPACE_POINTS
) -> dict[str, str]:
    """File name -> text of the two workspace scenarios of one model folder (module
    docstring): its ``[workspace]`` box of positions [m], the home orientation [rad]."""
    box = tomllib.loads((folder / "robot.toml").read_text()).get("workspace", {})
    lo = np.asarray(box.get("position_min", robot.frame_anchors.min(axis=0)), dtype=float)
    hi = np.asarray(box.get("position_max", robot.frame_anchors.max(axis=0)), dtype=float)
    weight = robot.mass * GRAVITY
    reach = float(np.max(np.linalg.norm(robot.platform_anchors, axis=1)))
    force, moment = _sig(WORKSPACE_BOX * weight), _sig(WORKSPACE_BOX * weight * reach)
    k = points
    grid = [
        f"{axis} = [{_num(a)}, {_num(b)}, {k}]" for axis, a, b in zip("xyz", lo, hi, strict=True)
    ]
    orientation = _list(robot.home_rotation_vector)
    texts = {}
    for fname, with_box in (("workspace_gravity.toml", False), ("workspace_box.toml", True)):
        what = (
            f"a wrench box of +-{force:g} N and +-{moment:g} N m ({WORKSPACE_BOX:.0%} of the "
            "platform's weight, and of it times the largest anchor distance from G)"
            if with_box
            else "gravity alone"
        )
        lines = [
            "# Generated by python -m bench.robots.library from the robot's model folder; do "
            "not edit.",
            'kind = "workspace"',
            'description = """',
            f"Workspaces of {folder.name} with {what},",
            f"on a {k} x {k} x {k} grid over its own box of positions, home orientation; both",
            "methods compared pose by pose.",
            '"""',
            "gravity = [0.0, 0.0, -9.81]                # m/s^2, fixed frame",
            "",
            "[robot]",
            f'file = "{rel}"',
            "",
            "[workspace]",
        ]
        if with_box:
            f, m = _num(force), _num(moment)
            lines += [
                f"wrench_min = [-{f}, -{f}, -{f}, -{m}, -{m}, -{m}]   # N, N m at G in A",
                f"wrench_max = [{f}, {f}, {f}, {m}, {m}, {m}]         # N, N m",
            ]
        lines += [
            f"orientations = [{orientation}]          # rad, rotation vectors B -> A",
            *(f"{g}   # m" for g in grid),
            'criteria = ["wrench_feasible", "wrench_closure", "static"]',
            "",
        ]
        texts[fname] = "\n".join(lines)
    return texts


#: The radii of the suite's tolerance study: every third of the schema's defaults relative to
#: the robot (:func:`bench.scenario.defaults.radii`).
TOLERANCE_RADII = slice(0, None, 3)


@dataclass(frozen=True)
class Suite:
    """A robot's generated suite: file name -> scenario text, and for each check (a key of
    :data:`CHECKS`) that could not be built, why."""

    texts: dict[str, str]
    reasons: dict[str, str]


def suite(
    folder: Path, robot_file: str | None = None, sizes: Sizes = FULL, name: str | None = None
) -> Suite:
    """The suite of :data:`bench.robots.checks.CHECKS` for the robot of ``folder/robot.toml``.

    Args:
        folder: the model folder.
        robot_file: the ``robot.file`` the scenarios name, relative to where they are written
            (the library's own path under :data:`LIBRARY_ROOT` when None).
        sizes: the runs' durations and the workspace grid.
        name: the robot's name in the descriptions (the folder's name when None).

    Raises:
        CdrpmError: the robot file is bad.
    """
    robot = load_robot(folder)
    name = folder.name if name is None else name
    rel = _robot_path(folder, robot_file)
    cables = tomllib.loads((folder / "robot.toml").read_text()).get("cables", {})
    reasons: dict[str, str] = {}
    texts: dict[str, str] = {}
    try:
        tau = home_tensions(robot)
    except CdrpmError as exc:  # no home balance: the checks that need it are not built
        reasons = dict.fromkeys(NEEDS_BALANCE, str(exc))
    else:
        texts.update(balanced_scenarios(robot, tau, rel, sizes, name))
        if "stiffness" in cables:
            ea = _stiffness(folder / "robot.toml", cables["stiffness"], robot.n_cables)
            texts["elastic_free_vibration.toml"] = elastic_text(robot, tau, ea, rel, sizes)
        else:
            reasons["elastic_free_vibration"] = (
                "the robot's cables are rigid: its robot.toml gives no [cables] stiffness (EA)"
            )
    texts.update(workspace_scenarios(folder, robot, rel, sizes.workspace_points))
    if robot.pulleys is None:
        reasons["pulleys"] = "the robot has no pulleys: its cables leave fixed anchors"
    return Suite(texts, reasons)


def cable_effects_text(name: str, tension_max: float, pd_file: str, window: float) -> str:
    """The cable-effects study of a robot on its generated PD circle ``pd_file``, compared
    over ``window`` [s] after as much of the PD's ramp (at most its 0.5 s), with the library's
    cable rule: 6x19 steel wire rope breaking at five times ``tension_max`` [N], diameter
    d = sqrt(tension_max / 100 N) mm, 0.004 d^2 kg/m, EA = 4.7e4 d^2 N."""
    d2 = tension_max / 100.0  # d^2 [mm^2]
    return "\n".join(
        [
            f"# Which cable model {name} needs: each cable effect against rigid massless cables.",
            'kind = "cable_effects"',
            'description = """',
            f"Cable inertia, weight, elasticity and sag on {name}, each against rigid massless",
            "cables: the static offset of the PD loop holding home and the largest pose",
            "difference over its generated PD circle; the cables' string modes beside the",
            "platform's modes.",
            '"""',
            f'pd_scenario = "{pd_file}"   # robot, gains, trajectory, pretension',
            "",
            "[cables]",
            f"# 6x19 steel wire rope breaking at 5 x tension_max = {5 * tension_max:g} N: "
            f"d = {math.sqrt(d2):.3g} mm",
            f"density = {0.004 * d2:.3g}                        # kg/m, 0.004 d^2",
            f"stiffness = {4.7e4 * d2:.3g}                       # N, EA = 4.7e4 d^2",
            "",
            "[window]",
            f"start = {min(PD_RAMP, window)!r}                            # s, into the ramp",
            f"duration = {window!r}                         # s",
            "",
        ]
    )


def _stiffness(path: Path, value: object, n: int) -> Array:
    """(n,) EA [N] of ``[cables] stiffness`` in the robot file ``path``: one number for every
    cable or one per cable, each finite and > 0.

    Raises:
        CdrpmError: naming the file and the field.
    """
    try:
        ea = np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
    except (TypeError, ValueError):
        raise CdrpmError(
            f"{path}: cables.stiffness: expected a number or {n} numbers [N], got {value!r}"
        ) from None
    if not np.all(np.isfinite(ea) & (ea > 0)):
        raise CdrpmError(f"{path}: cables.stiffness: {value!r}, each EA must be finite and > 0 N")
    return ea


def elastic_text(robot: Robot, tau: Array, ea: Array, rel: str, sizes: Sizes) -> str:
    """The free vibration on the robot's elastic cables of EA ``ea`` (n,) [N] (its robot
    file's ``[cables] stiffness``): the winches held at the lengths that carry the home
    balance's tensions ``tau`` (n,) [N] at home, ``l0 = L / (1 + tau / EA)`` [m], released at rest
    below home by a tenth of the smallest stretch (every cable stays taut); the reference by
    DOP853, MuJoCo and Pinocchio by RK4 at the default step; compared to
    :data:`PD_TOLERANCE_PER_METRE` of the frame's size, the measured frequencies to the modal
    ones."""
    lengths = robot.cable_lengths(robot.home_position, robot.home_rotation)
    l0 = lengths / (1.0 + tau / ea)
    drop = 0.1 * float(np.min(lengths - l0))
    size = float(np.linalg.norm(np.ptp(robot.frame_anchors, axis=0)))
    start = robot.home_position - np.array([0.0, 0.0, drop])
    return "\n".join(
        [
            "# Elastic cables, generated by bench.robots.library.",
            'kind = "open_loop"',
            'description = """',
            "Free vibration on the robot's elastic cables: the winches held at the lengths that",
            "carry the home balance's tensions at home, released at rest "
            f"{drop:.3g} m below home (a",
            "tenth of the smallest stretch: every cable stays taut); the frequencies measured",
            "from each trajectory against the modal analysis.",
            '"""',
            'engines = { reference = { method = "DOP853", rtol = 1e-12, atol = 1e-14 }, '
            'mujoco = {}, pinocchio = { method = "RK4" } }',
            "gravity = [0.0, 0.0, -9.81]                # m/s^2, fixed frame",
            "",
            "[robot]",
            f'file = "{rel}"',
            f"cable_stiffness = {_list(ea)}   # N, EA: the robot file's [cables] stiffness",
            "",
            "[initial]",
            f"position = {_list(start)}   # m",
            f"rotation_vector = {_list(robot.home_rotation_vector)}   # rad",
            "",
            "[open_loop]",
            f"unstretched_lengths = {_list(l0)}   # m: L / (1 + tau / EA) at home",
            "",
            "[time]",
            f"duration = {_num(sizes.duration)}                           # s",
            "sample_dt = 0.001                          # s",
            "",
            "[comparison]",
            f"# {PD_TOLERANCE_PER_METRE:g} m per metre of frame ({size:.3g} m), every cable taut",
            f"position_tolerance = {PD_TOLERANCE_PER_METRE * size:.3g}            # m",
            f"orientation_tolerance = {PD_TOLERANCE_PER_METRE * 2:.3g}        # rad",
            "",
        ]
    )


def library_folders(root: Path = MODELS_ROOT) -> list[Path]:
    """Model folders imported from CASPR (a ``robot.toml`` beside a ``caspr/`` folder of
    sources), sorted. The preset's folder (``kntu_cdrpm``) has a ``robot.toml`` too, but its
    scenarios are the paper's (``open_loop``, ``pd``, ``workspace``, ``tolerance``)."""
    return sorted(p.parent for p in root.glob("*/robot.toml") if (p.parent / "caspr").is_dir())


def library_scenarios(folder: Path) -> dict[str, str]:
    """File name -> text of the library's own scenarios of one model folder: its suite's
    checks of :data:`bench.robots.checks.LIBRARY_CHECKS`, with the library's robot path."""
    texts = suite(folder).texts
    return {f: t for f, t in texts.items() if f.removesuffix(".toml") in LIBRARY_CHECKS}


def main(argv: list[str] | None = None) -> int:
    """Write every library scenario under :data:`LIBRARY_ROOT`."""
    parser = argparse.ArgumentParser(prog="python -m bench.robots.library", description=__doc__)
    parser.parse_args(argv)
    for folder in library_folders():
        out = LIBRARY_ROOT / folder.name
        out.mkdir(parents=True, exist_ok=True)
        for fname, text in library_scenarios(folder).items():
            (out / fname).write_text(text)
            print(out / fname)
    return 0


if __name__ == "__main__":
    sys.exit(main())
