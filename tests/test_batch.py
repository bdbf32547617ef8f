"""The compiled batch kernel (:mod:`cdrpm_ref.kernels.closed_loop`) against the readable model.

1. the kernel keeps the results it gave on the seeded problems of ``batch_problems.py``
   (stored in ``tests/data/batch_reference.npz``) to 1e-12 m and 1e-12 rad;
2. its block right-hand side and RK4 step equal :class:`cdrpm_ref.Model` sample by sample
   (roundoff), both cable models, with a block that is not full;
3. each sample of :func:`run_batch` equals a loop written with ``Model`` (the reference engine,
   RK4) and the readable ``PdLaw`` with the closed form: shared and per-sample controllers,
   both feedforwards, both cable models, and a rank-deficient structure matrix;
4. the nominal loop tracks the six-DOF sinusoid of the tolerance scenarios.

Random cases are seeded. The closed loop is stable (kp = 3.5e4 N/m, kd = 300 N s/m, 1 kHz), so
roundoff differences (the kernel rearranges the algebra, see :mod:`cdrpm_ref.kernels.sample`)
stay at the 1e-16 m of a position's last bits instead of growing as they would in an open loop.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from batch_problems import (
    GRAVITY,
    PD,
    REFERENCE,
    ROBOT,
    SCENARIO,
    TRAJ,
    desired_table,
    make_loop,
    perturbed,
    problems,
    run,
)

import cdrpm_ref.kernels.closed_loop as bn
from bench.cases.pd import PdLaw, run_closed_loop
from bench.engines import make_engine
from cdrpm_ref import CdrpmError, Model, Robot
from cdrpm_ref.kernels.batch import BatchClosedLoop, BatchGeometry, run_batch
from cdrpm_ref.kernels.compiled_model import kernel_inputs
from cdrpm_ref.kernels.data import BatchClosedLoop as TypesLoop
from cdrpm_ref.rigid.dynamics import CableModel
from cdrpm_ref.rigid.integrate import rk4_step
from cdrpm_ref.rotation import orientation_error, quat_to_matrix

#: The kernel keeps its stored positions to this [m] and orientations to this [rad]: the same
#: equations and operations in another layout, so roundoff at most (~1e-16 m).
STORED_POSITION_TOL = 1e-12
STORED_ANGLE_TOL = 1e-12
#: ... and its tensions [N]: kp times the position bound, 3.5e4 N/m x 1e-12 m ~ 3.5e-8 N.
STORED_TENSION_TOL = 1e-7
#: A batch sample agrees with the per-sample loop on Model to this [m]: both are the same RK4
#: on the same equations, so the difference is roundoff (~1e-16 m); the bound leaves room for
#: the feedforward's pseudo-inverse, computed by different SVDs (numpy versus numba's LAPACK).
ENGINE_POSITION_TOL = 1e-9


def _max_error(a: np.ndarray, b: np.ndarray) -> str:
    err = np.abs(a - b)
    return f"max {err.max():.3g}, mean {err.mean():.3g}"


# -------------------------------------------------------------------- stored results
@pytest.mark.parametrize("name", sorted(problems()))
def test_kernel_keeps_its_stored_results(name: str) -> None:
    stored = np.load(REFERENCE)
    got = run(problems()[name])
    states = stored[f"{name}/states"]
    assert got["states"].shape == states.shape
    pos = np.abs(got["states"][..., :3] - states[..., :3]).max()
    assert pos <= STORED_POSITION_TOL, _max_error(got["states"][..., :3], states[..., :3])
    angle = max(
        orientation_error(a, b)
        for a, b in zip(
            got["states"][..., 3:7].reshape(-1, 4), states[..., 3:7].reshape(-1, 4), strict=True
        )
    )
    assert angle <= STORED_ANGLE_TOL, f"orientation {angle:.3g} rad"
    tensions = stored[f"{name}/tensions"]
    assert np.abs(got["tensions"] - tensions).max() <= STORED_TENSION_TOL
    assert np.array_equal(got["clips"], stored[f"{name}/clips"])
    assert np.array_equal(got["infeasible"], stored[f"{name}/infeasible"])


def test_the_stored_problems_reach_every_path() -> None:
    """The stored runs clip, count infeasible updates and leave the trajectory: a check that
    the problems exercise the paths they are there for, not only the quiet one."""
    stored = np.load(REFERENCE)
    assert np.all(stored["clipped/clips"] > 0)
    assert np.all(stored["clipped/infeasible"] > 0)
    assert np.any(stored["own_controller/clips"] > 0)
    assert np.any(stored["rank_deficient/infeasible"] > 0)


# --------------------------------------------------------------------- equations
def _random_inputs(rng: np.random.Generator, S: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """S random plant states (unit quaternions), (S, n) tensions in [50, 150] N and a random
    (6,) disturbance wrench."""
    y = np.concatenate(
        [rng.normal(0, 0.05, (S, 3)), rng.normal(size=(S, 4)), rng.normal(0, 0.5, (S, 6))], 1
    )
    y[:, 3:7] /= np.linalg.norm(y[:, 3:7], axis=1, keepdims=True)
    tau = rng.uniform(50.0, 150.0, (S, ROBOT.n_cables))
    wrench = rng.normal(size=6)
    return y, tau, wrench


@pytest.mark.parametrize("cable_model", ["stretching", "inextensible"])
def test_block_equations_equal_the_model(rng: np.random.Generator, cable_model: CableModel) -> None:
    """11 samples (a full block and a partial one), random states, tensions and wrench."""
    S = 2 * bn.LANES - 5
    geo = perturbed(rng, S, 0.05, 0.02)
    loop = make_loop(geo, geo, geo, cable_model=cable_model)
    y, tau, wrench = _random_inputs(rng, S)
    dy = bn.block_derivatives(loop, y, tau, wrench)
    step = bn.block_derivatives(loop, y, tau, wrench, h=1e-3)
    kappa = loop.kappa
    for s in range(S):
        robot = ROBOT.replace(
            frame_anchors=geo.frame_anchors[s], platform_anchors=geo.platform_anchors[s]
        )
        model = Model(robot, GRAVITY, cable_model)
        want = model.derivative(y[s], tau[s], wrench)
        # 1e-12 relative: accelerations of ~100 m/s^2 agree to ~1e-13 (summation order)
        assert np.allclose(dy[s], want, rtol=1e-12, atol=1e-12), _max_error(dy[s], want)
        ref = rk4_step(model, 0.0, y[s], 1e-3, tau[s], wrench)
        ref[3:7] /= np.linalg.norm(ref[3:7])
        # one 1 ms step: h times the derivative's roundoff, ~1e-16
        assert np.allclose(step[s], ref, rtol=0, atol=1e-14), _max_error(step[s], ref)
        # the single-sample compiled right-hand side and integrator, same equations
        got = np.empty(13)
        inputs = kernel_inputs(model)  # the kernels' writable copies (cdrpm_ref.kernels.sample)
        assert inputs[5] == kappa
        bn.derivative(
            *inputs, y[s], tau[s], wrench, got, np.empty((3, 3)), np.empty((3, 3)),
            np.empty((6, 6)), 0.0,
        )  # fmt: skip
        assert np.allclose(got, want, rtol=1e-12, atol=1e-12), _max_error(got, want)
        one = bn.rk4_step_numba(*inputs, y[s], 1e-3, tau[s], wrench, 0.0)
        assert np.allclose(one, ref, rtol=0, atol=1e-14), _max_error(one, ref)


@pytest.mark.parametrize("cable_model", ["stretching", "inextensible"])
def test_block_and_scalar_kernels_share_their_arithmetic(
    rng: np.random.Generator, cable_model: CableModel
) -> None:
    """The block right-hand side and RK4 step equal the scalar kernel's bit for bit: both call
    the same inlined per-cable and per-sample functions of ``cdrpm_ref.kernels.sample``, in the
    same order, lane by lane (heavy cables, 0.05 kg/m, so the cable terms count)."""
    S = bn.LANES + 3
    geo = perturbed(rng, S, 0.05, 0.02)
    loop = make_loop(geo, geo, geo, rho=0.05, cable_model=cable_model)
    y, tau, wrench = _random_inputs(rng, S)
    dy = bn.block_derivatives(loop, y, tau, wrench)
    step = bn.block_derivatives(loop, y, tau, wrench, h=1e-3)
    for s in range(S):
        args = (
            geo.frame_anchors[s], geo.platform_anchors[s], ROBOT.mass,
            bn.kernel_array(ROBOT.inertia), 0.05, loop.kappa, bn.kernel_array(GRAVITY),
        )  # fmt: skip
        got = np.empty(13)
        bn.derivative(
            *args, y[s], tau[s], wrench, got, np.empty((3, 3)), np.empty((3, 3)),
            np.empty((6, 6)), 0.0,
        )  # fmt: skip
        assert np.array_equal(dy[s], got), _max_error(dy[s], got)
        one = bn.rk4_step_numba(*args, y[s], 1e-3, tau[s], wrench, 0.0)
        assert np.array_equal(step[s], one), _max_error(step[s], one)


def test_rk4_run_holds_the_tensions_over_its_steps(rng: np.random.Generator) -> None:
    """``rk4_run_numba`` over 5 steps equals 5 ``Model`` RK4 steps, each renormalised."""
    y = np.r_[0.01, -0.02, 0.0, 1.0, 0.02, 0.0, -0.01, 0.1, 0.0, -0.05, 0.2, -0.1, 0.3]
    y[3:7] /= np.linalg.norm(y[3:7])
    tau = rng.uniform(50.0, 150.0, ROBOT.n_cables)
    wrench = rng.normal(size=6)
    model = Model(ROBOT, GRAVITY)
    want = y.copy()
    for _ in range(5):
        want = rk4_step(model, 0.0, want, 1e-3, tau, wrench)
        want[3:7] /= np.linalg.norm(want[3:7])
    got = bn.rk4_run_numba(*kernel_inputs(model), y, 1e-3, tau, wrench, 5, 0.0)
    # five 1 ms steps: roundoff, ~1e-16 per step
    assert np.allclose(got, want, rtol=0, atol=1e-13), _max_error(got, want)


# ------------------------------------------------------------ against Model + PdLaw
@dataclass(frozen=True)
class LoopCase:
    """A per-sample loop comparison: plant density [kg/m], cable model, feedforward, robot,
    and whether each sample's controller has its own (perturbed) anchors."""

    rho: float
    cable_model: CableModel = "stretching"
    feedforward: str = "inverse_dynamics"
    plain: bool = False
    own: bool = False


LOOP_CASES = {
    "massless": LoopCase(0.0),
    "shared": LoopCase(0.007),
    "own_inextensible": LoopCase(0.007, cable_model="inextensible", own=True),
    "own_no_feedforward": LoopCase(0.007, feedforward="none", own=True),
    "rank_deficient": LoopCase(0.007, plain=True, own=True),
    "rank_deficient_shared": LoopCase(0.007, plain=True),
}


@pytest.mark.parametrize("name", sorted(LOOP_CASES))
def test_each_sample_matches_the_model_pd_loop(name: str) -> None:
    """Each sample equals ``run_closed_loop`` on the reference engine (``Model``, RK4 at
    control_period / substeps) with ``PdLaw`` (closed form) and the sample's anchors as the
    plant, the nominal robot or the sample's own controller anchors as the law's model."""
    assert PD is not None
    case = LOOP_CASES[name]
    rho, cable_model, feedforward = case.rho, case.cable_model, case.feedforward
    base = Robot.kntu_cdrpm("plain") if case.plain else ROBOT
    rng = np.random.default_rng(8)
    S, steps, substeps, every = 3, 200, 2, 10
    plant = perturbed(rng, S, 1e-3, 1e-3, base)
    if case.own:
        control = perturbed(rng, S, 1e-3, 1e-3, base)
        control.frame_anchors[0] = base.frame_anchors  # the plain pairing's rank-5 centre
        control.platform_anchors[0] = base.platform_anchors
    else:
        control = BatchGeometry.tile(base.frame_anchors, base.platform_anchors, S)
    loop = make_loop(
        plant, plant, control, robot=base, rho=rho, substeps=substeps,
        feedforward=feedforward, cable_model=cable_model,
    )  # fmt: skip
    ys, ad = desired_table(steps)
    got = run_batch(loop, ys, ad, ys[0], np.zeros(6), every)
    t = np.arange(0, steps + 1, every) * PD.control_period
    for s in range(S):
        robot = base.replace(
            frame_anchors=plant.frame_anchors[s],
            platform_anchors=plant.platform_anchors[s],
            cable_density=rho,
        )
        engine = make_engine(
            "reference",
            robot,
            GRAVITY,
            {
                "method": "RK4",
                "timestep": PD.control_period / substeps,
                "cable_model": cable_model,
            },
        )
        controller = base.replace(
            frame_anchors=control.frame_anchors[s],
            platform_anchors=control.platform_anchors[s],
            cable_density=rho,
        )
        law = PdLaw(
            Model(controller, GRAVITY, cable_model),
            PD.kp,
            PD.kd,
            feedforward,
            "closed_form",
            PD.pretension,
        )
        engine.reset(0.0, ys[0])
        run_ = run_closed_loop(engine, law, TRAJ, t, PD.control_period, np.zeros(6))
        err = np.abs(run_.states[:, :3] - got.states[s, :, :3]).max()
        assert err <= ENGINE_POSITION_TOL, _max_error(run_.states[:, :3], got.states[s, :, :3])
        # tensions: kp x 1e-9 m would be 3.5e-5 N; they agree to ~1e-10 N
        assert np.abs(run_.tensions - got.tensions[s]).max() <= 1e-6
        assert run_.clips == got.clips[s]
        assert run_.infeasible == got.infeasible[s]


# ------------------------------------------------------------------------ counters
def test_clipping_and_infeasibility_are_counted() -> None:
    """A 10 N upper limit is far below the ~100 N the platform needs: every feedforward is
    infeasible and cables are clipped at every update."""
    geo = BatchGeometry.tile(ROBOT.frame_anchors, ROBOT.platform_anchors, 2)
    base = make_loop(geo, geo, geo)
    args = {f: getattr(base, f) for f in base.__dataclass_fields__}
    args.update(tension_max=10.0, pretension=5.0)
    loop = BatchClosedLoop(**args)
    ys, ad = desired_table(20)
    out = run_batch(loop, ys, ad, ys[0], np.zeros(6), 5)
    assert out.states.shape == (2, 5, 13)
    assert np.all(out.infeasible == 21)
    assert np.all(out.clips > 0)
    assert np.all(out.tensions <= 10.0)


def test_bad_inputs_raise() -> None:
    geo = BatchGeometry.tile(ROBOT.frame_anchors, ROBOT.platform_anchors, 2)
    loop = make_loop(geo, geo, geo)
    ys, ad = desired_table(3)
    with pytest.raises(CdrpmError, match="backend"):
        run_batch(loop, ys, ad, ys[0], np.zeros(6), 1, backend="numpy")
    with pytest.raises(CdrpmError, match="desired_accels"):
        run_batch(loop, ys, ad[:2], ys[0], np.zeros(6), 1)
    with pytest.raises(CdrpmError, match="sample_every"):
        run_batch(loop, ys, ad, ys[0], np.zeros(6), 0)
    with pytest.raises(CdrpmError, match="platform_anchors"):
        BatchGeometry(geo.frame_anchors, geo.platform_anchors[:, :3])
    other = BatchGeometry.tile(ROBOT.frame_anchors, ROBOT.platform_anchors, 3)
    with pytest.raises(CdrpmError, match="geometry"):
        make_loop(geo, other, geo)


def test_the_data_classes_are_one() -> None:
    """``cdrpm_ref.kernels.batch`` re-exports the classes of ``cdrpm_ref.kernels.data``."""
    assert BatchClosedLoop is TypesLoop


# ------------------------------------------------------------------------ tracking
@pytest.mark.slow
def test_nominal_loop_tracks_the_sinusoid() -> None:
    """The tolerance scenarios' 4 s six-DOF sinusoid with the nominal robot: the batch keeps
    every sample within the paper's 0.1 mm (the scenario's bound) with no clip."""
    assert PD is not None
    assert PD.position_error_bound is not None
    S = bn.LANES + 3
    geo = BatchGeometry.tile(ROBOT.frame_anchors, ROBOT.platform_anchors, S)
    loop = make_loop(geo, geo, geo)
    steps = int(round(SCENARIO.time.duration / PD.control_period))
    ys, ad = desired_table(steps)
    every = int(round(SCENARIO.time.sample_dt / PD.control_period))
    out = run_batch(loop, ys, ad, ys[0], np.zeros(6), every)
    err = np.linalg.norm(out.states[..., :3] - ys[::every, :3], axis=-1)
    assert err.max() <= PD.position_error_bound, f"tracking error {err.max():.3g} m"
    assert np.all(out.clips == 0)
    assert np.all(out.infeasible == 0)
    # identical samples give identical loops (no cross-talk between lanes or blocks)
    assert np.all(out.states == out.states[:1])
    rot = quat_to_matrix(out.states[0, -1, 3:7])
    assert np.allclose(rot @ rot.T, np.eye(3), atol=1e-12)
