"""Elastic cables: the law, the equilibrium and modes, and independent checks of both.

Checks: the law's cases and counters; the preset's equilibrium and frequencies against figures
from a separate implementation; the stiffness formula against finite differences of the
equations of motion; MuJoCo (its own spring and actuator elements) against the reference model
over 2 s of free vibration, taut and through slack events; frequencies measured from the
trajectories; RK4's stability limit; position-controlled winches as EA grows.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

import mujoco
import numpy as np
import pytest

import bench.robots.mjcf as mjcf
from bench.cases.elastic import modal_frequencies
from bench.engines import conventions as cv
from cdrpm_ref import CdrpmError, Model, Robot, simulate
from cdrpm_ref.elasticity.law import (
    ElasticCables,
    ElasticTensions,
    WinchLengths,
    cable_law,
    slack_events,
    tension_history,
    unstretched_lengths,
)
from cdrpm_ref.elasticity.modal import (
    elastic_state,
    equilibrium,
    modal_analysis,
    pose_deviation,
)
from cdrpm_ref.elasticity.step import (
    ACCURACY,
    RK4_IMAGINARY_LIMIT,
    check_step,
    default_step,
    rk4_amplification,
    rk4_stability_limit,
    rk4_staged,
    sampling_warning,
)
from cdrpm_ref.kernels.compiled_model import CompiledModel
from cdrpm_ref.rigid.analysis import measured_frequency
from cdrpm_ref.rigid.dynamics import make_state
from cdrpm_ref.rigid.force_distribution import distribute_at_pose
from cdrpm_ref.rotation import (
    Array,
    matrix_to_quat,
    orientation_error,
    quat_multiply,
    quat_to_matrix,
    quat_to_rotvec,
    rotvec_to_quat,
)

GRAVITY = np.array([0.0, 0.0, -9.81])
EA = 1e5  # [N], a steel wire of about 1 mm
PRETENSION = 100.0  # [N], the tension the winch lengths carry at the centre


def preset(pairing: str = "crossed", rho: float = 0.0) -> tuple[Model, Array]:
    """The preset and the winch lengths l_i = L_i(centre) / (1 + 100 N / EA) [m]."""
    robot = Robot.kntu_cdrpm(pairing=pairing, cable_density=rho)
    lengths = robot.cable_lengths(np.zeros(3), np.eye(3))
    return Model(robot, GRAVITY), unstretched_lengths(lengths, PRETENSION, EA)


def disturbed(eq_state: Array, amplitude: float) -> Array:
    """The equilibrium moved by ``amplitude`` [m] along a fixed direction of all six pose
    coordinates (rotations of amplitude / 100 rad, i.e. amplitude at the 0.1 m anchors)."""
    d = amplitude * np.array([0.3, -0.2, 0.4, 0.01, -0.005, 0.008])
    q = quat_multiply(rotvec_to_quat(d[3:]), eq_state[3:7])
    return make_state(eq_state[0:3] + d[:3], q, np.zeros(3), np.zeros(3))


def pose_errors(y: Array, ref: Array) -> tuple[float, float]:
    """Largest position difference [m] and orientation angle [rad] between (N, 13) states."""
    rot = max(orientation_error(a, b) for a, b in zip(y[:, 3:7], ref[:, 3:7], strict=True))
    return float(np.abs(y[:, :3] - ref[:, :3]).max()), float(rot)


# ------------------------------------------------------------------------------ the law
def test_law_slack_taut_and_clips_are_told_apart() -> None:
    ea, c = np.full(4, 1e5), np.full(4, 50.0)
    l0 = np.full(4, 2.0)
    lengths = np.array([1.999, 2.001, 2.001, 2.1])
    rates = np.array([5.0, 0.0, -0.9, 0.0])  # [m/s]
    law = cable_law(lengths, rates, l0, np.zeros(4), ea, c, tension_max=4000.0)
    # cable 0: slack (L < l) although it lengthens fast: zero, counted as slack, not a clip
    # cable 1: 1e5 / 2 * 1e-3 = 50 N; cable 2: 50 - 50 * 0.9 = 5 N
    # cable 3: 1e5 / 2 * 0.1 = 5000 N, clipped to 4000 N
    np.testing.assert_allclose(law.tensions, [0.0, 50.0, 5.0, 4000.0], rtol=0, atol=1e-9)
    np.testing.assert_array_equal(law.slack, [True, False, False, False])
    np.testing.assert_array_equal(law.clipped, [False, False, False, True])
    # shortening faster: damping would push, so the tension is clipped to 0 and counted
    push = cable_law(lengths[2:3], np.array([-2.0]), l0[:1], np.zeros(1), ea[:1], c[:1], 4000.0)
    assert push.tensions[0] == 0.0
    assert push.clipped[0]
    assert not push.slack[0]
    # exactly at the unstretched length the cable is slack (L <= l)
    at = cable_law(l0[:1], np.array([1.0]), l0[:1], np.zeros(1), ea[:1], c[:1], 4000.0)
    assert at.tensions[0] == 0.0
    assert at.slack[0]


def test_winch_rate_enters_the_damping_term() -> None:
    """The damping term c (dL/dt - dl/dt): a winch paying out at the cable's own rate adds no
    damping."""
    args = (np.array([2.001]), np.array([0.3]), np.array([2.0]))
    moving = cable_law(*args, np.array([0.3]), np.array([1e5]), np.array([80.0]), 5000.0)
    held = cable_law(*args, np.array([0.0]), np.array([1e5]), np.array([80.0]), 5000.0)
    np.testing.assert_allclose(moving.tensions, [50.0], rtol=1e-12)  # [N], spring only
    np.testing.assert_allclose(held.tensions, [50.0 + 80.0 * 0.3], rtol=1e-12)


def test_counters_count_every_slack_and_clip_evaluation() -> None:
    model, l0 = preset()
    robot = model.robot
    robot = robot.replace(tension_max=150.0)
    law = ElasticTensions(robot, ElasticCables(EA), l0)
    centre = make_state(np.zeros(3), [1.0, 0, 0, 0], np.zeros(3), np.zeros(3))
    np.testing.assert_allclose(law(0.0, centre), PRETENSION, rtol=1e-12)  # [N] by construction
    lifted = make_state([0.0, 0.0, 0.01], [1.0, 0, 0, 0], np.zeros(3), np.zeros(3))
    tau = law(0.0, lifted)  # 1 cm up: the lower cables' stretch (2.4 mm) is gone
    assert law.evaluations == 2
    np.testing.assert_array_equal(law.slack, (tau == 0.0).astype(int))
    assert 0 < law.slack.sum() < robot.n_cables
    stretched = make_state([0.0, 0.0, -0.01], [1.0, 0, 0, 0], np.zeros(3), np.zeros(3))
    law(0.0, stretched)  # 1 cm down: the upper cables would carry > 150 N
    assert law.clipped.sum() > 0
    law.reset_counts()
    assert law.evaluations == 0
    assert not law.slack.any()
    assert not law.clipped.any()


def test_slack_events_count_transitions() -> None:
    mask = np.array([[0, 0], [1, 0], [1, 0], [0, 1], [1, 1]], dtype=bool)
    np.testing.assert_array_equal(slack_events(mask), [2, 1])


def test_winch_lengths_move_linearly_between_commands() -> None:
    winch = WinchLengths([0.0, 0.1, 0.3], [[1.0, 2.0], [1.1, 2.0], [1.1, 1.8]])
    l0, rate = winch(0.05)
    np.testing.assert_allclose(l0, [1.05, 2.0], rtol=1e-14)
    np.testing.assert_allclose(rate, [1.0, 0.0], rtol=1e-12)  # [m/s]
    l0, rate = winch(0.1)  # a command time: the rate of the period that starts there
    np.testing.assert_allclose(rate, [0.0, -1.0], rtol=1e-12)
    l0, rate = winch(1.0)  # held after the last command
    np.testing.assert_array_equal(l0, [1.1, 1.8])
    np.testing.assert_array_equal(rate, [0.0, 0.0])


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(stiffness=0.0), "cable_stiffness"),
        (dict(stiffness=[1e5, -1.0]), "cable_stiffness"),
        (dict(stiffness=float("nan")), "cable_stiffness"),
        (dict(stiffness=1e5, damping=-1.0), "cable_damping"),
        (dict(stiffness="stiff"), "cable_stiffness"),
    ],
)
def test_bad_cables_are_refused(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(CdrpmError, match=match):
        ElasticCables(**kwargs)  # type: ignore[arg-type]


def test_bad_counts_and_lengths_are_refused() -> None:
    model, l0 = preset()
    with pytest.raises(CdrpmError, match="cable_stiffness: 3 values, expected 1 or 8"):
        ElasticCables([1e5] * 3).per_cable(8)
    with pytest.raises(CdrpmError, match="unstretched_lengths: 7 values"):
        ElasticTensions(model.robot, ElasticCables(EA), l0[:7])
    with pytest.raises(CdrpmError, match="unstretched_lengths"):
        WinchLengths.held(np.where(np.arange(8) == 3, 0.0, l0))
    with pytest.raises(CdrpmError, match="unstretched_lengths"):
        WinchLengths([0.0, 0.0], [l0, l0])


def test_winch_readings_invert_the_law() -> None:
    """The encoder of a force-controlled winch reads l = L / (1 + tau / EA): the law at that l
    gives tau back (to roundoff, 1e-9 relative on a stretch of 1e-3), and the PD that servoes
    the encoder length is off by the stretch L - l = L tau / (EA + tau)."""
    rng = np.random.default_rng(7)
    lengths = rng.uniform(1.5, 3.0, 8)  # [m]
    tau = rng.uniform(10.0, 500.0, 8)  # [N]
    ea = rng.uniform(1e4, 1e6, 8)  # [N]
    read = unstretched_lengths(lengths, tau, ea)
    np.testing.assert_allclose(lengths - read, lengths * tau / (ea + tau), rtol=1e-9)
    back = cable_law(lengths, np.zeros(8), read, np.zeros(8), ea, np.zeros(8), 5000.0)
    np.testing.assert_allclose(back.tensions, tau, rtol=1e-9)


def test_law_drives_the_reference_integrator() -> None:
    """The callable plugs into ``simulate``: released at the centre, the platform sinks
    towards the equilibrium (gravity beats the 100 N pretension's zero net force)."""
    model, l0 = preset()
    law = ElasticTensions(model.robot, ElasticCables(EA), l0)
    y0 = make_state(np.zeros(3), [1.0, 0, 0, 0], np.zeros(3), np.zeros(3))
    traj = simulate(model, y0, np.linspace(0.0, 0.01, 3), law)
    assert law.evaluations > 0
    assert traj.y[-1, 2] < 0.0


# ----------------------------------------------------- (a) against independent figures
# Equilibrium z [m], tensions [N] and frequencies [Hz] of the preset at EA = 1e5 N, no damping,
# rho = 0, gravity 9.81 m/s^2, winches at l_i = L_i(centre) / (1 + 100 / EA). These figures
# come from a separate implementation (a finite-difference linearisation of its own equations
# of motion), printed to the digits given here.
INDEPENDENT = {
    "crossed": dict(
        length=2.3727621,
        z=-6.73768e-4,
        z_printed="-6.73768e-4",
        tensions=(113.1805, 86.8258),
        frequencies=(15.7306, 19.2043, 23.1801, 33.1200, 42.8802, 64.5212),
    ),
    "plain": dict(
        length=2.2869193,
        z=-8.99542e-4,
        z_printed="-8.99542e-4",
        tensions=None,
        frequencies=(7.3286, 16.6205, 16.6205, 24.3714, 24.3714, 35.0003),
    ),
}


def _half_unit(printed: str) -> float:
    """Half a unit in the last printed digit of a number as printed, e.g. 5e-10 for
    ``"-6.73768e-4"``."""
    decimals = len(printed.split("e")[0].split(".")[1]) if "." in printed else 0
    exponent = int(printed.split("e")[1]) if "e" in printed else 0
    return 0.5 * 10.0 ** (exponent - decimals)


@pytest.mark.parametrize("pairing", ["crossed", "plain"])
def test_equilibrium_and_frequencies_match_independent_figures(pairing: str) -> None:
    want = INDEPENDENT[pairing]
    model, l0 = preset(pairing)
    lengths = model.robot.cable_lengths(np.zeros(3), np.eye(3))
    np.testing.assert_allclose(lengths, want["length"], rtol=0, atol=0.5e-7)  # [m], 8 digits
    modes = modal_analysis(model, ElasticCables(EA), l0)
    eq = modes.equilibrium
    # the platform sinks straight down, level (the preset's symmetry): x, y, rotation ~ 0
    np.testing.assert_allclose(eq.position[:2], 0.0, atol=1e-15)  # [m]
    np.testing.assert_allclose(eq.rotvec, 0.0, atol=1e-15)  # [rad]
    assert abs(eq.position[2] - want["z"]) <= _half_unit(str(want["z_printed"]))
    if want["tensions"] is not None:
        high, low = want["tensions"]
        alternating = np.where(np.arange(8) % 2 == 0, high, low)
        np.testing.assert_allclose(eq.tensions, alternating, rtol=0, atol=0.5e-4)  # [N], 4 dp
    f = modes.frequencies_hz
    # 4 decimals printed: half a unit, 5e-5 Hz. The printed "(x2)" pairs stand for two
    # frequencies that split by up to 7.6e-5 Hz here (the finite-difference linearisation
    # below confirms the split to 1e-8 relative), so a pair member is allowed that split too.
    tol = np.full(6, 0.5e-4)
    printed = np.array(want["frequencies"])
    pairs = np.flatnonzero(np.diff(printed) == 0.0)
    for k in pairs:
        split = f[k + 1] - f[k]
        assert split < 1e-4, f"{pairing}: modes {k}, {k + 1} split by {split} Hz"
        tol[k : k + 2] += split
    assert np.all(np.abs(f - printed) <= tol), (
        f"{pairing}: frequencies {f} Hz, independent {printed} Hz, diff {f - printed}"
    )
    assert modes.stable
    assert modes.asymmetry < 1e-12


# --------------------------------------------- (b) stiffness against finite differences
def _moved(rotation: Array, dtheta: Array) -> Array:
    return quat_to_matrix(rotvec_to_quat(dtheta)) @ rotation


def test_stiffness_is_minus_the_derivative_of_the_wrench() -> None:
    """K = -d(wrench)/d[dg; dtheta] at a random pose of a random robot with a random mix of
    taut and slack cables; 4th-order central differences, h = 1e-5 (truncation ~h^4 K''''
    ~1e-17, roundoff ~1e-16 |w| / h ~1e-9 of |K|)."""
    rng = np.random.default_rng(11)
    robot = Robot.kntu_cdrpm(cable_density=0.0)
    position = rng.uniform(-0.1, 0.1, 3)
    rotation = quat_to_matrix(rotvec_to_quat(rng.uniform(-0.2, 0.2, 3)))
    lengths = robot.cable_lengths(position, rotation)
    l0 = lengths * (1.0 - rng.uniform(-5e-3, 5e-3, 8))  # some cables slack, some taut
    cables = ElasticCables(rng.uniform(5e4, 2e5, 8), 10.0)
    state = elastic_state(robot, cables, position, rotation, l0)
    assert 0 < state.taut.sum() < 8

    def wrench(x: Array) -> Array:
        return elastic_state(robot, cables, position + x[:3], _moved(rotation, x[3:]), l0).wrench

    h, fd = 1e-5, np.zeros((6, 6))
    for j in range(6):
        e = np.zeros(6)
        e[j] = h
        fd[:, j] = -(-wrench(2 * e) + 8 * wrench(e) - 8 * wrench(-e) + wrench(-2 * e)) / (12 * h)
    err = np.abs(state.stiffness - fd).max() / np.abs(fd).max()
    assert err < 1e-8, f"stiffness vs finite differences: {err:.2e} of max |K|"


@pytest.mark.parametrize("rho", [0.0, 0.007], ids=["massless", "paper_rho"])
@pytest.mark.parametrize("pairing", ["crossed", "plain"])
def test_frequencies_match_a_linearisation_of_the_equations_of_motion(
    pairing: str, rho: float
) -> None:
    """Eigenvalues of -d(accelerations)/d(pose) from ``Model.accelerations`` under the elastic
    tensions (4th-order central differences, h = 1e-5 m or rad: truncation ~h^4 ~1e-20,
    roundoff ~1e-16 / h ~1e-11 relative) against the stiffness formula's, cable inertia
    included when rho > 0; 1e-8 relative covers both with a margin."""
    model, l0 = preset(pairing, rho)
    cables = ElasticCables(EA)
    modes = modal_analysis(model, cables, l0)
    eq = modes.equilibrium
    law = ElasticTensions(model.robot, cables, l0)

    def accel(x: Array) -> Array:
        q = quat_multiply(rotvec_to_quat(x[3:]), eq.quat)
        y = make_state(eq.position + x[:3], q, np.zeros(3), np.zeros(3))
        return model.accelerations(y, law(0.0, y))

    np.testing.assert_allclose(accel(np.zeros(6)), 0.0, atol=1e-9)  # [m/s^2, rad/s^2] at rest
    h, jac = 1e-5, np.zeros((6, 6))
    for j in range(6):
        e = np.zeros(6)
        e[j] = h
        jac[:, j] = (-accel(2 * e) + 8 * accel(e) - 8 * accel(-e) + accel(-2 * e)) / (12 * h)
    omega2 = np.sort(np.linalg.eigvals(-jac).real)
    np.testing.assert_allclose(omega2, modes.eigenvalues, rtol=1e-8)
    # mode shapes: M-orthonormal, and each solves K phi = omega^2 M phi
    phi = modes.mode_shapes
    np.testing.assert_allclose(phi.T @ modes.mass @ phi, np.eye(6), atol=1e-12)
    np.testing.assert_allclose(-jac @ phi, phi * modes.eigenvalues, rtol=0, atol=1e-6 * omega2[-1])


def test_equilibrium_of_a_random_robot_is_a_state_at_rest() -> None:
    """Winch lengths that carry a feasible distribution at a random pose: the equilibrium
    found near it is that pose, with those tensions, and every equilibrium found has zero
    accelerations in the reference model (1e-9 m/s^2: Newton stops at 1e-12 of the weight)."""
    rng = np.random.default_rng(5)
    robot = Robot.kntu_cdrpm(cable_density=0.0)
    model = Model(robot, GRAVITY)
    position = rng.uniform(-0.15, 0.15, 3)
    rotation = quat_to_matrix(rotvec_to_quat(rng.uniform(-0.1, 0.1, 3)))
    weight = np.concatenate([-robot.mass * GRAVITY, np.zeros(3)])
    tau = distribute_at_pose(robot, position, rotation, weight, pretension=150.0).tensions
    ea = rng.uniform(5e4, 2e5, 8)
    l0 = unstretched_lengths(robot.cable_lengths(position, rotation), tau, ea)
    cables = ElasticCables(ea)
    law = ElasticTensions(robot, cables, l0)
    # from 5 mm and 0.02 rad away, Newton finds that pose itself
    guess = position + 5e-3, quat_to_rotvec(matrix_to_quat(rotation)) + 0.02
    eq = equilibrium(model, cables, l0, *guess)
    np.testing.assert_allclose(eq.position, position, atol=1e-12)  # [m]
    np.testing.assert_allclose(eq.rotation, rotation, atol=1e-12)
    np.testing.assert_allclose(eq.tensions, tau, atol=1e-8)  # [N]
    # from the centre it may find another pose, with other cables slack: still at rest
    for found in (eq, equilibrium(model, cables, l0)):
        y = found.state()
        np.testing.assert_allclose(model.accelerations(y, law(0.0, y)), 0.0, atol=1e-9)
    with pytest.raises(CdrpmError, match="unstretched_lengths: no static equilibrium"):
        equilibrium(model, ElasticCables(ea), l0 * 1.2)  # every cable slack


# -------------------------------------------------------------- (c) MuJoCo, second engine
MUJOCO_STEPS = (1e-4, 5e-5, 2.5e-5)  # [s]
SAMPLE_DT = 1e-3  # [s]
DURATION = 2.0  # [s]


@cache
def reference_run(pairing: str, amplitude: float, damping: float) -> tuple[Array, Array, Array]:
    """DOP853 (rtol 1e-12, atol 1e-14) over 2 s from the disturbed equilibrium: times (N,),
    states (N, 13) and slack masks (N, n) at the samples."""
    model, l0 = preset(pairing)
    cables = ElasticCables(EA, damping)
    eq = modal_analysis(model, cables, l0).equilibrium
    y0 = disturbed(eq.state(), amplitude)
    t = np.arange(int(round(DURATION / SAMPLE_DT)) + 1) * SAMPLE_DT
    law = ElasticTensions(model.robot, cables, l0)
    fast = CompiledModel(model.robot, model.gravity)  # Model with its explicit form compiled
    traj = simulate(fast, y0, t, law, rtol=1e-12, atol=1e-14)
    return traj.t, traj.y, tension_history(law, traj.t, traj.y).slack


def mujoco_run(pairing: str, y0: Array, damping: float, timestep: float) -> Array:
    """MuJoCo RK4 at ``timestep`` on the generated elastic model, sampled every 1 ms."""
    model, l0 = preset(pairing)
    xml = mjcf.robot_mjcf(
        model.robot,
        "elastic",
        timestep=timestep,
        elastic=ElasticCables(EA, damping),
        unstretched_lengths=l0,
    )
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:] = cv.reference_to_mujoco_state(y0)
    per = int(round(SAMPLE_DT / timestep))
    out = [y0]
    for _ in range(int(round(DURATION / SAMPLE_DT))):
        mujoco.mj_step(m, d, per)
        out.append(cv.mujoco_to_reference_state(np.array(d.qpos), np.array(d.qvel)))
    assert not any(w.number for w in d.warning)
    return np.array(out)


@cache
def mujoco_from_reference(pairing: str, amplitude: float, damping: float, timestep: float) -> Array:
    """:func:`mujoco_run` from the start of ``reference_run(pairing, amplitude, damping)``,
    run once per argument set in the module (the taut runs serve the agreement and the
    frequency checks); read-only, since callers share it."""
    y0 = reference_run(pairing, amplitude, damping)[1][0]
    out = mujoco_run(pairing, y0, damping, timestep)
    out.setflags(write=False)
    return out


@pytest.mark.slow
@pytest.mark.parametrize(
    ("pairing", "damping"), [("crossed", 0.0), ("plain", 0.0), ("crossed", 20.0)]
)
def test_mujoco_agrees_while_taut(pairing: str, damping: float) -> None:
    """1 mm disturbance (every cable stays taut): MuJoCo RK4 at 1e-4 s against DOP853 to
    1e-8 m and 1e-8 rad. RK4's error at omega_max dt = 0.04 over 2 s is ~1e-10 m here, and it
    falls at fourth order as the step halves (checked at 5e-5 s: at least 8x smaller)."""
    t, ref, slack = reference_run(pairing, 1e-3, damping)
    assert not slack.any(), "the 1 mm case is meant to stay taut"
    errors = [
        pose_errors(mujoco_from_reference(pairing, 1e-3, damping, dt), ref)
        for dt in MUJOCO_STEPS[:2]
    ]
    (pos, rot), (pos2, rot2) = errors
    assert pos < 1e-8, f"MuJoCo vs reference: {pos:.2e} m, {rot:.2e} rad"
    assert rot < 1e-8, f"MuJoCo vs reference: {pos:.2e} m, {rot:.2e} rad"
    assert pos2 < pos / 8 or pos2 < 1e-12, f"no 4th-order convergence: {pos:.2e} -> {pos2:.2e}"


@pytest.mark.slow
def test_mujoco_agrees_through_slack_events() -> None:
    """5 mm disturbance: cables go slack and re-tension (the stretch at 87-113 N is ~2 mm).
    A slack event falls between MuJoCo's fixed steps, where the force has a kink, so the error
    is no longer fourth order: within 1e-5 m / 1e-5 rad at 1e-4 s, and at least first-order
    convergence (4x smaller at a quarter of the step)."""
    t, ref, slack = reference_run("crossed", 5e-3, 0.0)
    events = slack_events(slack)
    assert events.sum() >= 4, f"slack events per cable {events}"
    assert not slack[-1].all()
    errors = [
        pose_errors(mujoco_from_reference("crossed", 5e-3, 0.0, dt), ref) for dt in MUJOCO_STEPS
    ]
    pos, rot = errors[0]
    assert pos < 1e-5, f"MuJoCo vs reference: {pos:.2e} m, {rot:.2e} rad"
    assert rot < 1e-5, f"MuJoCo vs reference: {pos:.2e} m, {rot:.2e} rad"
    (p0, r0), (p2, r2) = errors[0], errors[-1]
    assert p2 <= p0 / 4, f"errors over steps {MUJOCO_STEPS}: {errors}"
    assert r2 <= r0 / 4, f"errors over steps {MUJOCO_STEPS}: {errors}"


def test_mujoco_elements_carry_the_law() -> None:
    """At states of the preset, MuJoCo's tendon spring (no damping) and elastic actuator
    (damping) give the law's tension on every cable: 1e-9 N on ~100 N (the bias form
    EA - (EA / l) L of the actuator differs from EA / l (L - l) by roundoff of EA ~1e-11 N),
    slack cables included for the spring; moved winches take effect through
    ``set_unstretched_lengths``."""
    model, l0 = preset()
    robot = model.robot
    rng = np.random.default_rng(3)
    seen: set[bool] = set()
    for damping in (0.0, 30.0):
        cables = ElasticCables(EA, damping)
        xml = mjcf.robot_mjcf(robot, "e", elastic=cables, unstretched_lengths=l0)
        m = mujoco.MjModel.from_xml_string(xml)
        d = mujoco.MjData(m)
        lengths = l0 * (1.0 + rng.uniform(-2e-3, 2e-3, 8))  # the stretch is ~1e-3
        rates = rng.uniform(-0.05, 0.05, 8)  # [m/s]
        mjcf.set_unstretched_lengths(m, robot, cables, lengths, rates)
        law = ElasticTensions(robot, cables, WinchLengths([0.0, 1.0], [lengths, lengths + rates]))
        for _ in range(5):
            y = make_state(
                rng.uniform(-2e-3, 2e-3, 3),
                rotvec_to_quat(rng.uniform(-0.01, 0.01, 3)),
                rng.normal(0.0, 0.02, 3),
                rng.normal(0.0, 0.1, 3),
            )
            d.qpos[:], d.qvel[:] = cv.reference_to_mujoco_state(y)
            mujoco.mj_forward(m, d)
            want = law.law(0.0, y)
            if damping == 0.0:
                stiff = m.tendon_stiffness
                upper = m.tendon_lengthspring[:, 1]
                got = np.where(d.ten_length > upper, stiff * (d.ten_length - upper), 0.0)
            else:
                got = -np.array([d.actuator(f"cable_{i}_elastic").force[0] for i in range(8)])
                taut = ~want.slack
                want = cable_law(
                    d.ten_length, d.ten_velocity, lengths, rates, EA, damping, 5000.0
                )  # MuJoCo's own length and rate
                got, want_t = got[taut], want.tensions[taut]
                np.testing.assert_allclose(got, want_t, rtol=0, atol=1e-9)
                continue
            seen |= {bool(v) for v in want.slack}
            np.testing.assert_allclose(got, want.tensions, rtol=0, atol=1e-9)
    assert seen == {True, False}, "the states should mix slack and taut cables"


def test_mujoco_cannot_carry_damping_while_slack() -> None:
    """The documented limit: a slack cable (L < l) shortening its slack fast,
    c dL/dt > EA (l - L) / l, gets a tension in MuJoCo's actuator and none in the law."""
    model, l0 = preset()
    robot = model.robot
    c = 50.0  # [N s/m]
    cables = ElasticCables(EA, c)
    m = mujoco.MjModel.from_xml_string(
        mjcf.robot_mjcf(robot, "e", elastic=cables, unstretched_lengths=l0)
    )
    d = mujoco.MjData(m)
    # 5.5 mm up, the even cables (stretch 2.4 mm at the centre, shortening 0.46 mm per mm
    # of lift) are slack by ~0.14 mm, EA (l - L) / l ~ 6 N; moving down at 0.5 m/s they
    # lengthen at ~0.23 m/s, c dL/dt ~ 12 N
    y = make_state([0.0, 0.0, 5.5e-3], [1.0, 0, 0, 0], [0.0, 0.0, -0.5], np.zeros(3))
    d.qpos[:], d.qvel[:] = cv.reference_to_mujoco_state(y)
    mujoco.mj_forward(m, d)
    law = ElasticTensions(robot, cables, l0).law(0.0, y)
    mj = -np.array([d.actuator(f"cable_{i}_elastic").force[0] for i in range(8)])
    wrong = law.slack & (mj > 0.0)
    assert wrong.any(), "expected a slack cable that MuJoCo still pulls"
    excess = c * d.ten_velocity - EA * (l0 - d.ten_length) / l0
    np.testing.assert_allclose(mj[wrong], excess[wrong], rtol=1e-9)
    assert np.all(law.tensions[wrong] == 0.0)


def test_rigid_mjcf_is_unchanged_and_bad_elastic_input_refused() -> None:
    robot = Robot.kntu_cdrpm()
    assert mjcf.robot_mjcf(robot, "k", elastic=None) == mjcf.robot_mjcf(robot, "k")
    l0 = robot.cable_lengths(np.zeros(3), np.eye(3))
    with pytest.raises(CdrpmError, match="unstretched_lengths: required"):
        mjcf.robot_mjcf(robot, elastic=ElasticCables(EA))
    with pytest.raises(CdrpmError, match="unstretched_lengths: 7 values"):
        mjcf.robot_mjcf(robot, elastic=ElasticCables(EA), unstretched_lengths=l0[:7])
    with pytest.raises(CdrpmError, match="unstretched_lengths: given without"):
        mjcf.robot_mjcf(robot, unstretched_lengths=l0)
    spring = mjcf.robot_mjcf(robot, elastic=ElasticCables(EA), unstretched_lengths=l0)
    assert spring.count("springlength=") == 8
    assert "_elastic" not in spring
    damped = mjcf.robot_mjcf(robot, elastic=ElasticCables(EA, 5.0), unstretched_lengths=l0)
    assert damped.count('biastype="affine"') == 8
    assert "springlength" not in damped


# --------------------------------------------- (d) frequencies measured from trajectories
@pytest.mark.slow
@pytest.mark.parametrize("pairing", ["crossed", "plain"])
def test_frequencies_measured_from_trajectories(pairing: str) -> None:
    """Projected on the mode shapes, each modal coordinate of the 1 mm free vibration is one
    sinusoid; its fitted frequency, in the reference trajectory and in MuJoCo's, is the modal
    one within 0.2 % (the nonlinearity at 1 mm on 2.3 m cables shifts it by ~1e-6)."""
    model, l0 = preset(pairing)
    modes = modal_analysis(model, ElasticCables(EA), l0)
    t, ref, _ = reference_run(pairing, 1e-3, 0.0)
    mj = mujoco_from_reference(pairing, 1e-3, 0.0, 1e-4)
    for name, y in [("reference", ref), ("mujoco", mj)]:
        got = modal_frequencies(modes, t, y)
        rel = np.abs(got / modes.frequencies_hz - 1.0)
        assert rel.max() < 2e-3, f"{name}: measured {got} Hz, modal {modes.frequencies_hz} Hz"


def test_frequency_measurement_can_fail() -> None:
    """The fit finds a known 31.4 Hz tone in 2 s at 1 kHz to 1e-6 and tells 31.4 from 31.5."""
    t = np.arange(2001) * 1e-3
    got = measured_frequency(t, 1e-4 * np.cos(2 * np.pi * 31.4 * t + 0.3) + 2e-5)
    assert abs(got / 31.4 - 1.0) < 1e-6
    assert abs(got / 31.5 - 1.0) > 2e-3


# ------------------------------------------------------------------- (e) the fixed step
def test_rk4_limit_and_the_default_step() -> None:
    # the imaginary-axis limit: |R(i y)|^2 = 1 - y^6/72 + y^8/576 is 1 at y^2 = 8
    assert abs(abs(rk4_amplification(1j * RK4_IMAGINARY_LIMIT)) - 1.0) < 1e-14
    assert rk4_stability_limit([400j, -400j]) == pytest.approx(RK4_IMAGINARY_LIMIT / 400, 1e-15)
    assert rk4_stability_limit([-1.0]) == pytest.approx(2.785293563405, rel=1e-12)
    assert rk4_stability_limit([0.5, 0.0]) == float("inf")
    damped = rk4_stability_limit([-40.0 + 400j])
    assert abs(abs(rk4_amplification(damped * (-40.0 + 400j))) - 1.0) < 1e-12
    model, l0 = preset()
    modes = modal_analysis(model, ElasticCables(EA), l0)
    omega_max = float(modes.angular_frequencies[-1])
    dt = default_step(omega_max, sample_dt=1e-3)
    assert omega_max * dt <= ACCURACY
    assert (1e-3 / dt) == pytest.approx(round(1e-3 / dt), 1e-9)
    limit = rk4_stability_limit(np.linalg.eigvals(modes.state_matrix()))
    assert limit == pytest.approx(RK4_IMAGINARY_LIMIT / omega_max, rel=1e-9)
    check_step(0.99 * limit, [1j * omega_max])
    with pytest.raises(CdrpmError, match=r"scenario.toml: dt: .* exceeds RK4's stability limit"):
        check_step(1.01 * limit, [1j * omega_max], field="scenario.toml: dt")
    assert sampling_warning(1e-3, 64.5) is None
    message = sampling_warning(5e-3, 64.5)
    assert message is not None
    assert "0.00387597" in message


@pytest.mark.parametrize(("factor", "grows"), [(0.98, False), (1.02, True)])
def test_rk4_is_stable_just_below_the_limit_and_not_above(factor: float, grows: bool) -> None:
    """The preset on elastic cables, started on its stiffest mode (1e-7 m at the anchors, far
    from slack):
    RK4 with the law at every stage stays bounded at 0.98 of the predicted limit and grows
    e-fold in a few steps at 1.02 (|R| = 1.15 a step), 300 steps each."""
    model, l0 = preset()
    cables = ElasticCables(EA)
    modes = modal_analysis(model, cables, l0)
    eq = modes.equilibrium
    phi = modes.mode_shapes[:, -1]
    lever = np.array([1.0, 1.0, 1.0, 0.1, 0.1, 0.1])  # [m, m/rad]: rotations at 0.1 m anchors
    start = 1e-7 * phi / np.abs(lever * phi).max()
    y0 = make_state(
        eq.position + start[:3], quat_multiply(rotvec_to_quat(start[3:]), eq.quat), [0] * 3, [0] * 3
    )
    dt = factor * RK4_IMAGINARY_LIMIT / modes.angular_frequencies[-1]
    law = ElasticTensions(model.robot, cables, l0)
    y = rk4_staged(model, law, y0, 0.0, float(dt), 300)
    size = np.abs(lever * pose_deviation(y, eq)).max(axis=1)
    if grows:
        assert size[-1] > 1e3 * size[0], f"{size[0]:.2e} -> {size[-1]:.2e} m"
    else:
        assert size.max() < 1.5 * size[0], f"{size[0]:.2e} -> {size.max():.2e} m"


# -------------------------------------------------- (f) position-controlled winches
class _Motion:
    """A smooth 0.5 s excursion from the centre and back: ``s(t) = (1 - cos w t)^2 / 4``, 5 cm
    at most in position, 0.05 rad about a fixed axis; at rest with zero acceleration at 0."""

    period = 0.5  # [s]
    position = np.array([0.05, -0.03, 0.04])  # [m]
    rotation = 0.05 * np.ones(3) / np.sqrt(3.0)  # [rad], a fixed axis: omega = d(theta)/dt

    def s(self, t: float) -> tuple[float, float, float]:
        w = 2.0 * np.pi / self.period
        c, sn = np.cos(w * t), np.sin(w * t)
        return (1 - c) ** 2 / 4, (1 - c) * w * sn / 2, w * w * (sn * sn + (1 - c) * c) / 2

    def state(self, t: float, with_motion: bool = True) -> tuple[Array, Array]:
        s0, s1, s2 = self.s(t)
        k = 1.0 if with_motion else 0.0
        y = make_state(
            self.position * s0,
            rotvec_to_quat(self.rotation * s0),
            k * self.position * s1,
            k * self.rotation * s1,
        )
        return y, k * np.concatenate([self.position * s2, self.rotation * s2])


@cache
def _position_run(
    ea: float, dynamic: bool, command_dt: float = 2e-3
) -> tuple[WinchLengths, Array, Array]:
    """Position-controlled winches commanded every ``command_dt`` [s] to l = L_d / (1 + tau_ff
    / EA), tau_ff the force distribution (QP, 100 N pretension) of the static wrench (gravity
    only) or of the full inverse dynamics; integrated period by period (DOP853, rtol 1e-11)
    so that the kinks of l(t) fall on step ends. Returns the winch schedule, the states
    (N, 13) at the command times and the desired states there (the rigid kinematics)."""
    robot = Robot.kntu_cdrpm(cable_density=0.0)
    model = CompiledModel(robot, GRAVITY)  # Model with its explicit form compiled
    motion = _Motion()
    times = np.arange(int(round(motion.period / command_dt)) + 1) * command_dt
    commands = []
    for t in times:
        y, accel = motion.state(t, with_motion=dynamic)
        pos, rot = y[:3], quat_to_matrix(y[3:7])
        wrench = model.inverse_dynamics(y, accel)
        tau = distribute_at_pose(robot, pos, rot, wrench, pretension=PRETENSION)
        commands.append(unstretched_lengths(robot.cable_lengths(pos, rot), tau.tensions, ea))
    winch = WinchLengths(times, np.array(commands))
    law = ElasticTensions(robot, ElasticCables(ea), winch)
    y = motion.state(0.0)[0]
    out = [y]
    for k in range(times.size - 1):
        y = simulate(model, y, times[k : k + 2], law, rtol=1e-11, atol=1e-14).y[-1]
        out.append(y)
    assert not law.slack.any()
    return winch, np.array(out), np.array([motion.state(t)[0] for t in times])


def _follow(ea: float, dynamic: bool) -> tuple[float, float]:
    """Largest position [m] and orientation [rad] error of :func:`_position_run` against the
    rigid kinematics (the desired pose)."""
    _, states, desired = _position_run(ea, dynamic)
    return pose_errors(states, desired)


@pytest.mark.slow
def test_position_controlled_winches_converge_to_the_rigid_kinematics() -> None:
    """Winch lengths from the static feedforward: the pose error against the rigid kinematics
    is first order in 1/EA (the inertial wrench M a is met by a stretch ~ M a / K, K ~ EA):
    log-log slope -1 within 0.1 over EA = 1e5 ... 1e6 N. Below, the lowest mode (5 Hz at
    1e4 N) nears the motion's 2 and 4 Hz harmonics and the error grows faster than 1/EA
    (dynamic amplification: 20x from 1e5 to 1e4 N). With the full inverse dynamics in the
    feedforward the desired
    motion solves the elastic equations exactly, and what is left is the linear interpolation
    of l between 2 ms commands, h^2/8 |L_d''| <= 3.1e-6 m (|a| <= 6.2 m/s^2 here), the same
    at every EA (within 10 %)."""
    eas = np.array([1e5, 3e5, 1e6])
    static = np.array([_follow(ea, dynamic=False) for ea in eas])
    for column, what in [(0, "position"), (1, "orientation")]:
        slope = np.polyfit(np.log(eas), np.log(static[:, column]), 1)[0]
        assert -1.1 < slope < -0.9, f"{what} error {static[:, column]}: slope {slope:.3f}"
    dynamic = np.array([_follow(ea, dynamic=True) for ea in eas[:2]])
    assert np.all(dynamic[:, 0] < 4e-6), f"dynamic feedforward position error {dynamic[:, 0]}"
    assert np.all(dynamic[:, 0] < static[:2, 0] / 25)
    assert abs(dynamic[1, 0] / dynamic[0, 0] - 1.0) < 0.1


@pytest.mark.parametrize("damping", [0.0, 20.0], ids=["spring", "actuator"])
def test_elastic_scene_compiles_and_hangs_without_warning(tmp_path: Path, damping: float) -> None:
    """The written elastic model and its scene compile; from ``home`` (the centre, every ctrl
    0) the platform settles towards the equilibrium with no MuJoCo warning: after 0.1 s it is
    within the 2.4 mm stretch of it (the free vibration has not died out)."""
    model, l0 = preset()
    cables = ElasticCables(EA, damping)
    mjcf.write_model(model.robot, tmp_path / "elastic", elastic=cables, unstretched_lengths=l0)
    m = mujoco.MjModel.from_xml_path(str(tmp_path / "elastic" / "scene.xml"))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    mujoco.mj_step(m, d, 1000)  # 0.1 s at 1e-4 s
    assert not any(w.number for w in d.warning)
    z_eq = modal_analysis(model, cables, l0).equilibrium.position[2]
    assert abs(d.qpos[2] - z_eq) < 2.4e-3


def _mujoco_follow(timestep: float, midstep: bool) -> Array:
    """MuJoCo RK4 on the spring model with the winch lengths of ``_position_run(1e5, static)``
    written before every step, taken at the step's start or at its middle."""
    winch, ref, _ = _position_run(1e5, False)
    robot = Robot.kntu_cdrpm(cable_density=0.0)
    cables = ElasticCables(1e5)
    xml = mjcf.robot_mjcf(
        robot, "e", timestep=timestep, elastic=cables, unstretched_lengths=winch.lengths[0]
    )
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:] = cv.reference_to_mujoco_state(ref[0])
    times = winch.times
    per = int(round((times[1] - times[0]) / timestep))
    out = [ref[0]]
    for k in range(times.size - 1):
        for j in range(per):
            lengths, rates = winch(times[k] + (j + (0.5 if midstep else 0.0)) * timestep)
            mjcf.set_unstretched_lengths(m, robot, cables, lengths, rates)
            mujoco.mj_step(m, d)
        out.append(cv.mujoco_to_reference_state(np.array(d.qpos), np.array(d.qvel)))
    assert not any(w.number for w in d.warning)
    return np.array(out)


@pytest.mark.slow
def test_mujoco_follows_moving_winches() -> None:
    """Position-controlled winches in MuJoCo, lengths rewritten every step (MuJoCo holds them
    over the step, the reference moves them linearly). Written at the step's middle they agree
    with the reference to 1e-8 m and rad at 1e-4 s, at second order (3.5x smaller at half the
    step); written at its start they lag by half a step, an error of first order (2e-5 m)."""
    _, ref, _ = _position_run(1e5, False)
    mid = [pose_errors(_mujoco_follow(dt, True), ref) for dt in (1e-4, 5e-5)]
    assert max(mid[0]) < 1e-8, f"mid-step lengths: {mid}"
    assert max(mid[1]) < max(mid[0]) / 3.5, f"not second order: {mid}"
    start = pose_errors(_mujoco_follow(1e-4, False), ref)
    assert max(start) > 100 * max(mid[0]), f"start-of-step lengths {start}, mid-step {mid[0]}"


@pytest.mark.slow
def test_rk4_with_the_law_at_every_stage_is_fourth_order() -> None:
    """``rk4_staged`` (the law at every stage) against DOP853 over 0.2 s of the 1 mm free
    vibration: 1e-10 m and rad at 1e-4 s (omega_max dt = 0.04; measured 1.2e-11 m), and at
    least 8x smaller at half the step (fourth order gives 16x)."""
    model, l0 = preset()
    cables = ElasticCables(EA)
    eq = modal_analysis(model, cables, l0).equilibrium
    y0 = disturbed(eq.state(), 1e-3)
    t = np.arange(201) * SAMPLE_DT
    law = ElasticTensions(model.robot, cables, l0)
    fast = CompiledModel(model.robot, model.gravity)  # Model with its explicit form compiled
    ref = simulate(fast, y0, t, law, rtol=1e-12, atol=1e-14).y
    errors = []
    for dt in (1e-4, 5e-5):
        per = int(round(SAMPLE_DT / dt))
        y = rk4_staged(fast, law, y0, 0.0, dt, per * (t.size - 1))[::per]
        errors.append(max(pose_errors(y, ref)))
    assert errors[0] < 1e-10, f"errors {errors}"
    assert errors[1] < errors[0] / 8, f"errors {errors}"


def test_the_history_is_the_law_at_each_sample() -> None:
    """``tension_history`` (every sample at once) gives, bit for bit, the tensions and the
    slack and clip masks of the law called at each sample, on moving winches with slack,
    clipped and linear cables among 400 random states."""
    robot = Robot.kntu_cdrpm(tension_max=400.0)
    rng = np.random.default_rng(7)
    n_states = 400
    y = np.zeros((n_states, 13))
    y[:, :3] = rng.normal(0.0, 0.02, (n_states, 3))
    q = rng.normal(size=(n_states, 4)) * [20.0, 1.0, 1.0, 1.0]
    y[:, 3:7] = q / np.linalg.norm(q, axis=1, keepdims=True)
    y[:, 7:] = rng.normal(0.0, 0.3, (n_states, 6))
    home = robot.cable_lengths(np.zeros(3), np.eye(3))
    winch = WinchLengths(np.array([0.0, 0.4, 1.0]), np.stack([home, home * 0.998, home * 1.001]))
    law = ElasticTensions(robot, ElasticCables(2e5, 15.0), winch)
    t = np.linspace(-0.1, 1.1, n_states)  # before, across and after the winch's table
    history = tension_history(law, t, y)
    each = [law.law(float(tk), yk) for tk, yk in zip(t, y, strict=True)]
    assert np.array_equal(history.tensions, np.array([r.tensions for r in each]))
    assert np.array_equal(history.slack, np.array([r.slack for r in each]))
    assert np.array_equal(history.clipped, np.array([r.clipped for r in each]))
    assert history.slack.any()
    assert history.clipped.any()
    assert (~history.slack).any()
