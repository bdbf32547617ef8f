"""Elastic cables in a scenario file: ``[robot] cable_stiffness`` and ``cable_damping``, the
checks that tie them to the rest of the file, and the fixed steps they ask for.

EA [N] and c [N s/m] are one number or one per cable (``docs/scenarios.md``). The stiffest
mode (:mod:`cdrpm_ref.elasticity.modal`) sets the fixed steps (:mod:`cdrpm_ref.elasticity.step`):
an engine whose ``timestep`` the file leaves unset gets the accuracy default
``omega_max dt <= 0.05`` (shortened to divide the interval it must reach), halved on an open
loop on held winches until the error estimated through its slack events is within half the
comparison's tolerances (:func:`cdrpm_ref.elasticity.step.slack_step`), and a step the file sets
above RK4's stability limit is refused with the bound in the message. The stiffest axial
mode with every cable taut (:func:`axial_omega_max`) bounds the default too (it stays
RK4-stable when a cable clipped at the equilibrium comes off its limit), and cables so stiff
that a stable run would exceed the step limit are refused.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from bench.engines import ENGINES as ENGINE_CLASSES
from bench.scenario.limits import LIMITS, check_stiff_steps
from cdrpm_ref.elasticity.law import ElasticCables, unstretched_lengths
from cdrpm_ref.elasticity.modal import ElasticModes, modal_analysis
from cdrpm_ref.elasticity.step import (
    ACCURACY,
    RK4_IMAGINARY_LIMIT,
    SLACK_FRACTION,
    SlackStep,
    check_step,
    default_step,
    sampling_warning,
    slack_step,
)
from cdrpm_ref.errors import CdrpmError
from cdrpm_ref.rigid.dynamics import Model, make_state
from cdrpm_ref.rigid.kinematics import jacobian_from_geometry
from cdrpm_ref.rigid.robot import Robot
from cdrpm_ref.rotation import Array, quat_to_matrix, rotvec_to_quat

from .schema import Comparison, PdController, TimeGrid
from .table import Table

#: Most accuracy steps a held-winch run may take for its fixed step to be estimated through
#: its slack events when the file loads (:func:`held_step`; the estimate runs the plant at
#: least twice, each halving of the step doubling it): a few seconds of compiled RK4.
ESTIMATE_STEPS = 1e6


def read_cables(top: Table, robot: Robot) -> ElasticCables | None:
    """``[robot] cable_stiffness`` (EA [N], each > 0) and ``cable_damping`` (c [N s/m], each
    >= 0, default 0); None when the cables are rigid (no ``cable_stiffness``)."""
    table = Table(top.file, "robot", top.data.get("robot", {}))
    if not table.has("cable_stiffness"):
        if table.has("cable_damping"):
            raise table.error("cable_damping", "needs robot.cable_stiffness (elastic cables)")
        return None
    n = robot.n_cables
    values = {}
    for key in ("cable_stiffness", "cable_damping"):
        raw = table.data.get(key, 0.0)
        arr = table.numbers(key, raw if isinstance(raw, list) else [raw])
        if arr.size not in (1, n):
            raise table.error(key, f"{arr.size} values, expected 1 or {n} (one per cable)")
        values[key] = arr if arr.size == n else np.full(n, float(arr[0]))
    ea, c = values["cable_stiffness"], values["cable_damping"]
    if np.any(~(ea > 0)) or not np.all(np.isfinite(ea)):
        raise table.error("cable_stiffness", f"{ea.min():g} N, EA must be finite and > 0")
    if np.any(~(c >= 0)) or not np.all(np.isfinite(c)):
        raise table.error("cable_damping", f"{c.min():g} N s/m, must be finite and >= 0")
    try:
        return ElasticCables(ea, c)
    except CdrpmError as exc:
        field, _, problem = str(exc).partition(": ")
        raise table.error(field, problem) from None


def modes_of(
    robot: Robot,
    gravity: Array,
    cables: ElasticCables,
    unstretched: Array,
    pose: Array,
) -> ElasticModes:
    """Equilibrium and modes for winch lengths held at ``unstretched`` (n,) [m], Newton from
    ``pose`` (6,) ``[position [m]; rotation vector [rad]]``; the plant's cable mass included."""
    return modal_analysis(Model(robot, gravity), cables, unstretched, pose[:3], pose[3:])


def start_lengths(
    robot: Robot, cables: ElasticCables, pose: Array, tension: float | Array
) -> Array:
    """(n,) winch lengths [m] that carry ``tension`` [N] (one number, or one per cable) at
    ``pose`` (6,): ``l = L / (1 + tension / EA)``."""
    from cdrpm_ref.rotation import quat_to_matrix, rotvec_to_quat

    lengths = robot.cable_lengths(pose[:3], quat_to_matrix(rotvec_to_quat(pose[3:])))
    ea, _ = cables.per_cable(robot.n_cables)
    return unstretched_lengths(lengths, np.broadcast_to(tension, (robot.n_cables,)), ea)


def start_matrix(
    robot: Robot, gravity: Array, cables: ElasticCables, lengths: Array, pose: Array
) -> Array:
    """(12, 12) first-order system ``[[0, I], [-M^-1 K, -M^-1 C]]`` of small motions about
    ``pose`` (6,) at rest under winch lengths (n,) [m] (K, C of
    :func:`cdrpm_ref.elasticity.modal.elastic_state`, M with the plant's cable mass)."""
    from cdrpm_ref.elasticity.modal import elastic_state
    from cdrpm_ref.rigid.dynamics import make_state
    from cdrpm_ref.rotation import quat_to_matrix, rotvec_to_quat

    quat = rotvec_to_quat(pose[3:])
    state = elastic_state(robot, cables, pose[:3], quat_to_matrix(quat), lengths)
    mass = Model(robot, gravity).mass_matrix(make_state(pose[:3], quat, np.zeros(3), np.zeros(3)))
    a = np.zeros((12, 12))
    a[:6, 6:] = np.eye(6)
    a[6:, :6] = -np.linalg.solve(mass, state.stiffness)
    a[6:, 6:] = -np.linalg.solve(mass, state.damping)
    return a


def axial_omega_max(
    robot: Robot, gravity: Array, cables: ElasticCables, lengths: Array, pose: Array
) -> float:
    """Angular frequency [rad/s] of the stiffest mode of the cables' axial springs alone, every
    cable taut and inside its limits, about ``pose`` (6,) ``[position [m]; rotation vector
    [rad]]``: the square root of the largest eigenvalue of ``M^-1 J^T diag(EA / l) J``, with
    ``l`` the winch lengths (n,) [m] and M with the plant's cable mass.

    A modal analysis at an equilibrium leaves out the cables clipped at ``tension_max`` (they
    carry no stiffness there); the first motion off the limit brings their EA back. This
    bound holds wherever the platform goes near ``pose``.
    """
    quat = rotvec_to_quat(pose[3:])
    jac = jacobian_from_geometry(robot.geometry(pose[:3], quat_to_matrix(quat)))
    ea, _ = cables.per_cable(robot.n_cables)
    springs = jac.T @ ((ea / np.asarray(lengths))[:, None] * jac)
    mass = Model(robot, gravity).mass_matrix(make_state(pose[:3], quat, np.zeros(3), np.zeros(3)))
    largest = float(np.linalg.eigvals(np.linalg.solve(mass, springs)).real.max())
    return float(np.sqrt(max(0.0, largest)))


def check_elastic(
    top: Table,
    robot: Robot,
    gravity: Array,
    cables: ElasticCables | None,
    unstretched: Array | None,
    pd: PdController | None,
    grid: TimeGrid,
    pose: Array,
    state: Array,
    wrench: Array,
    comparison: Comparison,
    engines: tuple[str, ...],
    settings: dict[str, dict[str, Any]],
    step_study: bool = False,
    allow_large: bool = False,
) -> tuple[tuple[str, ...], SlackStep | None]:
    """The checks of elastic cables against the rest of the file, and their fixed steps.

    Fills in the default of every unset ``timestep`` (in ``settings``, in place): the fixed
    step of an engine that steps at a fixed rate, and the counting grid of the cable law of
    an adaptive one (:class:`cdrpm_ref.elasticity.law.LawCounts`), so that every engine counts at
    the same instants. The default is the accuracy step, and on held winches the step
    :func:`held_step` estimates through slack events. Refuses a set step above RK4's
    stability limit for the stiffest mode where RK4 takes it (a fixed-step engine; the
    reference of a step study, ``step_study``).

    Args:
        top: the file's top-level table, for messages.
        robot: the plant.
        gravity: (3,) [m/s^2] in A.
        cables: EA and c, or None for rigid cables.
        unstretched: (n,) winch lengths held still [m], or None.
        pd: the PD section, or None for an open loop.
        grid: the output times.
        pose: (6,) initial ``[position [m]; rotation vector [rad]]`` in A.
        state: (13,) initial state (reference layout, frame A).
        wrench: (6,) constant disturbance at G in A [N; N m].
        comparison: the tolerances the engines are held to.
        engines: the engines that run.
        settings: their resolved settings, by name (defaults filled in place).
        step_study: whether the file has ``comparison.step_divisions``.
        allow_large: whether the file allows large runs (the step limit in force).

    Returns:
        The warnings for the summary (a ``sample_dt`` coarser than ``1 / (4 f_max)``), and
        the estimate behind the default step on held winches (None where none was made).

    Raises:
        ScenarioError: ``unstretched_lengths`` or ``winch = "position"`` with rigid cables,
            winch lengths that hold no equilibrium, a step above the stability limit, or a
            ``cable_stiffness`` so high that a stable fixed-step run over ``time.duration``
            would need more steps than the limit in force (:func:`axial_omega_max`,
            ``bench/scenario/limits.py``).
    """
    if cables is None:
        if unstretched is not None:
            raise top.error(
                "open_loop.unstretched_lengths", "needs elastic cables (robot.cable_stiffness)"
            )
        if pd is not None and pd.winch == "position":
            raise top.error("pd.winch", '"position" needs elastic cables (robot.cable_stiffness)')
        return (), None
    if unstretched is None and (pd is None or pd.winch != "position"):
        return (), None  # force-controlled winches: the plant moves as on rigid cables
    if unstretched is None:
        tension = pd.pretension if pd is not None else 0.5 * robot.tension_max
        lengths = start_lengths(robot, cables, pose, tension)
    else:
        lengths = np.asarray(unstretched)
    # the plant with and without cable mass (the engines that carry none are stiffer per unit
    # mass): the step must suit both
    plants = [robot] if robot.cable_density == 0 else [robot, robot.replace(cable_density=0.0)]
    if unstretched is not None:
        try:
            all_modes = [modes_of(p, gravity, cables, lengths, pose) for p in plants]
        except CdrpmError as exc:
            raise top.error(
                "open_loop.unstretched_lengths", str(exc).partition(": ")[2] or str(exc)
            ) from None
        matrices = [m.state_matrix() for m in all_modes]
    else:  # moving winches: the linearisation at the start pose (at rest) is enough here
        matrices = [start_matrix(p, gravity, cables, lengths, pose) for p in plants]
    eigenvalues = np.concatenate([np.linalg.eigvals(a) for a in matrices])
    omega_max = float(np.abs(eigenvalues).max())
    axial = max(axial_omega_max(p, gravity, cables, lengths, pose) for p in plants)
    check_stiff_steps(
        top.file,
        "robot.cable_stiffness",
        grid.duration * axial / RK4_IMAGINARY_LIMIT,
        allow_large,
        f"{float(np.max(cables.per_cable(robot.n_cables)[0])):g} N: the stiffest axial mode "
        f"({axial:.3g} rad/s, every cable taut) needs a step below "
        f"{RK4_IMAGINARY_LIMIT / axial:.3g} s for RK4's stability; over time.duration = "
        f"{grid.duration:g} s that",
    )
    interval = grid.sample_dt if pd is None else min(grid.sample_dt, pd.control_period)
    # the accuracy default (omega dt <= 0.05) for this omega is RK4-stable for the axial bound
    resolved = axial * ACCURACY / RK4_IMAGINARY_LIMIT
    given = top.data.get("engines")
    rk4: dict[str, bool] = {}
    unset: list[str] = []
    for name in engines:
        if "timestep" not in settings[name]:
            continue
        rk4[name] = ENGINE_CLASSES[name].fixed_step(settings[name]) is not None or (
            step_study and name == "reference"
        )
        if not (isinstance(given, dict) and "timestep" in given.get(name, {})):
            unset.append(name)
            continue
        if not rk4[name]:
            continue
        try:
            check_step(float(settings[name]["timestep"]), eigenvalues, "timestep")
        except CdrpmError as exc:
            raise top.error(f"engines.{name}.timestep", str(exc).partition(": ")[2]) from None
    # accurate for the modes, and stable for the axial springs
    step = default_step(max(omega_max, resolved), interval)
    estimate = None
    fixed = [name for name in unset if rk4[name]]
    # the estimate runs the whole plant at least twice while the file loads: a run longer
    # than ESTIMATE_STEPS accuracy steps keeps the accuracy step, with a warning (and a run
    # over the step limit is refused by the size checks that follow, bench/scenario/limits.py)
    steps = grid.duration / step
    within = steps <= min(ESTIMATE_STEPS, LIMITS["steps"].of(allow_large))
    if unstretched is not None and fixed and within:
        # the plant of each fixed-step engine: with cable mass for the reference only
        models = {
            ENGINE_CLASSES[name].cable_mass and robot.cable_density > 0: Model(
                robot if ENGINE_CLASSES[name].cable_mass else plants[-1],
                gravity,
                settings[name].get("cable_model", "stretching"),
            )
            for name in fixed
        }
        estimates = [
            held_step(m, cables, lengths, state, wrench, grid, comparison, step)
            for m in models.values()
        ]
        estimate = min(estimates, key=lambda e: e.step)
        step = estimate.step
    for name in unset:
        settings[name] = {**settings[name], "timestep": step}
    warnings = []
    if unstretched is not None and fixed and not within:
        warnings.append(
            f"{steps:.3g} steps of {step:.6g} s: too long a run for the error estimate "
            f"through slack events (at most {ESTIMATE_STEPS:.0e} steps); the accuracy step is used"
        )
    if estimate is not None and not estimate.met:
        warnings.append(
            f"no fixed step down to {estimate.step:.6g} s has an estimated error within "
            f"{SLACK_FRACTION:g} of the comparison's tolerances through slack events"
        )
    f_max = float(np.abs(eigenvalues.imag).max()) / (2.0 * np.pi)
    warning = sampling_warning(grid.sample_dt, f_max) if np.isfinite(f_max) else None
    if warning is not None:
        warnings.append(warning)
    return tuple(warnings), estimate


def held_step(
    model: Model,
    cables: ElasticCables,
    lengths: Array,
    state: Array,
    wrench: Array,
    grid: TimeGrid,
    comparison: Comparison,
    accuracy_step: float,
) -> SlackStep:
    """The default fixed step [s] on winches held at ``lengths`` (n,) [m] from ``state``
    (13,) under the constant ``wrench`` (6,) [N; N m]: :func:`cdrpm_ref.elasticity.step.slack_step`
    over the samples the comparison reads (``t <= compare_until``), against its position [m]
    and orientation [rad] tolerances, from ``accuracy_step`` [s]."""
    times = grid.times()
    times = times[times <= comparison.compare_until + 1e-12]
    if times.size < 2:
        times = grid.times()[:2]
    return slack_step(
        model, cables, lengths, state, times, wrench, accuracy_step,
        comparison.position_tolerance, comparison.orientation_tolerance,
    )  # fmt: skip


def check_step_study(
    top: Table,
    comparison: Comparison,
    kind: str,
    unstretched: Array | None,
    engines: tuple[str, ...],
    settings: dict[str, dict[str, Any]],
) -> None:
    """``comparison.step_divisions`` only on an open loop on held winches, with the reference
    by an adaptive method (the run every step is measured against) and at least one other
    engine or the reference's RK4 to study.

    Raises:
        ScenarioError: the study where it does not apply.
    """
    if not comparison.step_divisions:
        return
    key = "comparison.step_divisions"
    if kind != "open_loop" or unstretched is None:
        raise top.error(
            key, "only for an open loop on held winches (open_loop.unstretched_lengths)"
        )
    if "reference" not in engines:
        raise top.error(key, "needs the reference engine (the run every step is measured against)")
    if ENGINE_CLASSES["reference"].fixed_step(settings["reference"]) is not None:
        raise top.error(
            key,
            'needs engines.reference.method = "DOP853" or "IDA": the adaptive run every step '
            "is measured against (the study runs the reference by RK4 itself)",
        )
