"""Batched closed loops (:mod:`cdrpm_ref.batch`, :mod:`cdrpm_ref.batch_numba`).

1. the batched equations equal :class:`cdrpm_ref.Model` sample by sample (roundoff);
2. the numba kernel agrees with the numpy reference to roundoff on random perturbed
   geometries, cable inertia included;
3. each sample of :func:`run_batch` agrees with a per-sample run through the engine interface
   (reference engine, RK4, ``PdLaw`` with the closed form, ``run_closed_loop``);
4. the nominal loop tracks the six-DOF sinusoid of the tolerance scenarios.

Random cases are seeded. The closed loop is stable (kp = 3.5e4 N/m, kd = 300 N s/m, 1 kHz), so
roundoff differences (the kernel rearranges the algebra, see its docstring) stay at the 1e-16 m
of a position's last bits instead of growing as they would in the open-loop crossed robot.
"""

from __future__ import annotations

import numpy as np
import pytest

from bench.cases.pd import PdLaw, run_closed_loop
from bench.desired import desired
from bench.engines import make_engine
from bench.scenario import load_scenario
from cdrpm_ref import CdrpmError, Model, Robot
from cdrpm_ref import batch_numba as bn
from cdrpm_ref.batch import (
    BatchClosedLoop,
    BatchGeometry,
    control_reference_batch,
    derivative_batch,
    inverse_dynamics_batch,
    run_batch,
)
from cdrpm_ref.integrate import rk4_step
from cdrpm_ref.rotation import quat_to_matrix

GRAVITY = np.array([0.0, 0.0, -9.81])
SCENARIO = load_scenario("bench/scenarios/tolerance/ats_assembly.toml")
ROBOT = SCENARIO.robot  # crossed preset, rho = 0.007 kg/m
PD = SCENARIO.pd
assert PD is not None and SCENARIO.trajectory is not None
TRAJ = SCENARIO.trajectory

#: Backends agree on positions to this [m]: roundoff is ~1e-16 m (see module docstring); the
#: margin covers other CPUs and libm versions.
BACKEND_POSITION_TOL = 1e-12
#: ... and on tensions [N]: kp times the position roundoff, 3.5e4 N/m x 1e-15 m ~ 4e-11 N.
BACKEND_TENSION_TOL = 1e-8
#: A batch sample agrees with the per-sample engine run to this [m], far above what it
#: measures: both are the same RK4 on the same equations, so the difference is roundoff,
#: ~1e-16 m.
ENGINE_POSITION_TOL = 1e-9


def _desired(steps: int, dt: float = 1e-3) -> tuple[np.ndarray, np.ndarray]:
    pairs = [desired(TRAJ, k * dt) for k in range(steps + 1)]
    return np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])


def _perturbed(rng: np.random.Generator, S: int, fixed: float, moving: float) -> BatchGeometry:
    """S copies of the preset with anchors moved uniformly by up to ``fixed`` / ``moving`` [m]
    per coordinate."""
    n = ROBOT.n_cables
    return BatchGeometry(
        ROBOT.frame_anchors + rng.uniform(-fixed, fixed, (S, n, 3)),
        ROBOT.platform_anchors + rng.uniform(-moving, moving, (S, n, 3)),
    )


def _loop(
    force: BatchGeometry,
    measure: BatchGeometry,
    control: BatchGeometry,
    rho: float = 0.007,
    substeps: int = 1,
    feedforward: str = "inverse_dynamics",
    cable_model: str = "stretching",
) -> BatchClosedLoop:
    assert PD is not None
    return BatchClosedLoop.for_robot(
        ROBOT,
        GRAVITY,
        PD,
        force,
        measure,
        control,
        substeps=substeps,
        cable_model=cable_model,
        cable_density=rho,
        controller_cable_density=rho,
        feedforward=feedforward,
    )


def _max_error(a: np.ndarray, b: np.ndarray) -> str:
    err = np.abs(a - b)
    return f"max {err.max():.3g}, mean {err.mean():.3g}"


# ---------------------------------------------------------------------- equations
def test_batched_equations_equal_the_model(rng: np.random.Generator) -> None:
    S = 4
    geo = _perturbed(rng, S, 0.05, 0.02)
    loop = _loop(geo, geo, geo)
    y = np.concatenate(
        [rng.normal(0, 0.05, (S, 3)), rng.normal(size=(S, 4)), rng.normal(0, 0.5, (S, 6))], 1
    )
    y[:, 3:7] /= np.linalg.norm(y[:, 3:7], axis=1, keepdims=True)
    tau = rng.uniform(50.0, 150.0, (S, ROBOT.n_cables))
    wrench = rng.normal(size=6)
    accel = rng.normal(size=(S, 6))
    dy = derivative_batch(loop, y, tau, wrench)
    wid = inverse_dynamics_batch(loop, y, accel, geo, 0.007)
    for s in range(S):
        robot = ROBOT.replace(
            frame_anchors=geo.frame_anchors[s], platform_anchors=geo.platform_anchors[s]
        )
        model = Model(robot, GRAVITY)
        want = model.derivative(y[s], tau[s], wrench)
        # 1e-12 relative: accelerations of ~100 m/s^2 agree to ~1e-13 (summation order)
        assert np.allclose(dy[s], want, rtol=1e-12, atol=1e-12), _max_error(dy[s], want)
        want_id = model.inverse_dynamics(y[s], accel[s])
        assert np.allclose(wid[s], want_id, rtol=1e-12, atol=1e-12), _max_error(wid[s], want_id)
        # the compiled right-hand side and RK4 step: same equations, rearranged (roundoff)
        got = np.empty(13)
        bn.derivative(
            robot.frame_anchors, robot.platform_anchors, robot.mass, robot.inertia,
            robot.cable_density, 0.5, GRAVITY, y[s], tau[s], wrench, got,
            np.empty((3, 3)), np.empty((3, 3)), np.empty((6, 6)),
        )  # fmt: skip
        assert np.allclose(got, want, rtol=1e-12, atol=1e-12), _max_error(got, want)
        step = bn.rk4_step_numba(
            robot.frame_anchors, robot.platform_anchors, robot.mass, robot.inertia,
            robot.cable_density, 0.5, GRAVITY, y[s], 1e-3, tau[s], wrench,
        )  # fmt: skip
        ref = rk4_step(model, 0.0, y[s], 1e-3, tau[s], wrench)
        ref[3:7] /= np.linalg.norm(ref[3:7])
        assert np.allclose(step, ref, rtol=0, atol=1e-14), _max_error(step, ref)


def test_rank_deficient_feedforward_falls_back_to_the_pseudo_inverse() -> None:
    """The plain pairing has rank 5 at the centre (no cable makes a moment about y): the
    kernel's normal equations are singular there and it must use the truncated SVD."""
    plain = Robot.kntu_cdrpm("plain")
    geo = BatchGeometry.tile(plain.frame_anchors, plain.platform_anchors, 1)
    loop = _loop(geo, geo, geo)
    ys = np.tile(np.r_[0.0, 0.0, 0.0, 1.0, np.zeros(9)], (1, 1))
    ad = np.zeros((1, 6))
    want = control_reference_batch(loop, ys[0], ad[0])
    n = plain.n_cables
    got = np.empty((1, n)), np.empty((1, n)), np.empty((1, n)), np.zeros(1, dtype=np.int64)
    bn._reference_tables(
        plain.frame_anchors, plain.platform_anchors, plain.mass, plain.inertia,
        plain.cable_density, 0.5, GRAVITY, 1, 100.0, *plain.scalar_limits(),
        ys, ad, *got,
    )  # fmt: skip
    for g, w in zip(got[:3], want[:3], strict=True):
        assert np.allclose(g, w, rtol=0, atol=1e-10), _max_error(g, w)  # [m, m/s, N]
    assert bool(got[3][0]) == bool(want[3][0])


# ----------------------------------------------------------------------- backends
@pytest.mark.parametrize("controller", ["nominal", "perturbed"])
def test_numba_agrees_with_numpy(controller: str) -> None:
    """S = 5 random geometries, distinct plant, measurement and controller anchors, rho =
    0.007 kg/m, 0.5 s at 1 kHz: the two backends agree to roundoff."""
    rng = np.random.default_rng(5 if controller == "nominal" else 6)
    S = 5
    force = _perturbed(rng, S, 2e-3, 1e-3)
    measure = _perturbed(rng, S, 2e-3, 1e-3)
    control = (
        BatchGeometry.tile(ROBOT.frame_anchors, ROBOT.platform_anchors, S)
        if controller == "nominal"
        else _perturbed(rng, S, 2e-3, 1e-3)
    )
    loop = _loop(force, measure, control)
    ys, ad = _desired(500)
    y0 = np.tile(ys[0], (S, 1))
    y0[:, :3] += rng.uniform(-1e-3, 1e-3, (S, 3))  # start off the trajectory
    wrench = np.array([1.0, -2.0, 0.5, 0.1, 0.0, -0.1])
    ref = run_batch(loop, ys, ad, y0, wrench, 10, backend="numpy")
    got = run_batch(loop, ys, ad, y0, wrench, 10, backend="numba")
    assert got.states.shape == ref.states.shape == (S, 51, 13)
    assert got.tensions.shape == (S, 51, ROBOT.n_cables)
    pos = np.abs(got.states[..., :3] - ref.states[..., :3])
    assert pos.max() <= BACKEND_POSITION_TOL, _max_error(got.states[..., :3], ref.states[..., :3])
    assert np.abs(got.tensions - ref.tensions).max() <= BACKEND_TENSION_TOL, _max_error(
        got.tensions, ref.tensions
    )
    assert np.array_equal(got.clips, ref.clips) and np.array_equal(got.infeasible, ref.infeasible)


@pytest.mark.parametrize(
    ("feedforward", "cable_model"), [("none", "stretching"), ("inverse_dynamics", "inextensible")]
)
def test_numba_agrees_with_numpy_other_modes(feedforward: str, cable_model: str) -> None:
    rng = np.random.default_rng(7)
    S = 3
    geo = _perturbed(rng, S, 1e-3, 1e-3)
    loop = _loop(geo, geo, geo, substeps=2, feedforward=feedforward, cable_model=cable_model)
    ys, ad = _desired(100)
    ref = run_batch(loop, ys, ad, ys[0], np.zeros(6), 1, backend="numpy")
    got = run_batch(loop, ys, ad, ys[0], np.zeros(6), 1, backend="numba")
    assert np.abs(got.states[..., :3] - ref.states[..., :3]).max() <= BACKEND_POSITION_TOL
    assert np.abs(got.tensions - ref.tensions).max() <= BACKEND_TENSION_TOL
    assert np.array_equal(got.clips, ref.clips)


def test_clipping_and_infeasibility_are_counted() -> None:
    """A 10 N upper limit is far below the ~100 N the platform needs: every cable is clipped
    at every update and every feedforward is infeasible, on both backends alike."""
    geo = BatchGeometry.tile(ROBOT.frame_anchors, ROBOT.platform_anchors, 2)
    base = _loop(geo, geo, geo)
    args = {f: getattr(base, f) for f in base.__dataclass_fields__}
    args.update(tension_max=10.0, pretension=5.0)
    loop = BatchClosedLoop(**args)
    ys, ad = _desired(20)
    for backend in ("numpy", "numba"):
        out = run_batch(loop, ys, ad, ys[0], np.zeros(6), 5, backend=backend)
        assert out.states.shape == (2, 5, 13)
        assert np.all(out.infeasible == 21)
        assert np.all(out.clips > 0) and np.all(out.tensions <= 10.0)


def test_bad_inputs_raise() -> None:
    geo = BatchGeometry.tile(ROBOT.frame_anchors, ROBOT.platform_anchors, 2)
    loop = _loop(geo, geo, geo)
    ys, ad = _desired(3)
    with pytest.raises(CdrpmError, match="backend"):
        run_batch(loop, ys, ad, ys[0], np.zeros(6), 1, backend="fortran")
    with pytest.raises(CdrpmError, match="desired_accels"):
        run_batch(loop, ys, ad[:2], ys[0], np.zeros(6), 1)
    with pytest.raises(CdrpmError, match="sample_every"):
        run_batch(loop, ys, ad, ys[0], np.zeros(6), 0)
    with pytest.raises(CdrpmError, match="platform_anchors"):
        BatchGeometry(geo.frame_anchors, geo.platform_anchors[:, :3])
    other = BatchGeometry.tile(ROBOT.frame_anchors, ROBOT.platform_anchors, 3)
    with pytest.raises(CdrpmError, match="geometry"):
        _loop(geo, other, geo)


# ------------------------------------------------------------ against the engines
@pytest.mark.parametrize("rho", [0.0, 0.007])
def test_each_sample_matches_the_engine_pd_loop(rho: float) -> None:
    """Each sample equals ``run_closed_loop`` on the reference engine (RK4 at
    control_period / substeps) with ``PdLaw`` (closed form, nominal controller model) and the
    sample's anchors as the plant, to 1e-9 m."""
    assert PD is not None
    rng = np.random.default_rng(8)
    S, steps, substeps, every = 2, 200, 2, 10
    plant = _perturbed(rng, S, 1e-3, 1e-3)
    nominal = BatchGeometry.tile(ROBOT.frame_anchors, ROBOT.platform_anchors, S)
    loop = _loop(plant, plant, nominal, rho=rho, substeps=substeps)
    ys, ad = _desired(steps)
    got = run_batch(loop, ys, ad, ys[0], np.zeros(6), every, backend="numba")
    t = np.arange(0, steps + 1, every) * PD.control_period
    for s in range(S):
        robot = ROBOT.replace(
            frame_anchors=plant.frame_anchors[s],
            platform_anchors=plant.platform_anchors[s],
            cable_density=rho,
        )
        engine = make_engine(
            "reference",
            robot,
            GRAVITY,
            {"method": "RK4", "timestep": PD.control_period / substeps},
        )
        law = PdLaw(
            Model(ROBOT.replace(cable_density=rho), GRAVITY),
            PD.kp,
            PD.kd,
            "inverse_dynamics",
            "closed_form",
            PD.pretension,
        )
        engine.reset(0.0, ys[0])
        run = run_closed_loop(engine, law, TRAJ, t, PD.control_period, np.zeros(6))
        err = np.abs(run.states[:, :3] - got.states[s, :, :3]).max()
        assert err <= ENGINE_POSITION_TOL, _max_error(run.states[:, :3], got.states[s, :, :3])
        # tensions: kp x 1e-9 m would be 3.5e-5 N; they agree to ~1e-10 N
        assert np.abs(run.tensions - got.tensions[s]).max() <= 1e-6
        assert run.clips == got.clips[s] and run.infeasible == got.infeasible[s]


@pytest.mark.slow
def test_nominal_loop_tracks_the_sinusoid() -> None:
    """The tolerance scenarios' 4 s six-DOF sinusoid with the nominal robot: the batch keeps
    every sample within the paper's 0.1 mm (the scenario's bound) with no clip."""
    assert PD is not None and PD.position_error_bound is not None
    S = 4
    geo = BatchGeometry.tile(ROBOT.frame_anchors, ROBOT.platform_anchors, S)
    loop = _loop(geo, geo, geo)
    steps = int(round(SCENARIO.time.duration / PD.control_period))
    ys, ad = _desired(steps)
    every = int(round(SCENARIO.time.sample_dt / PD.control_period))
    out = run_batch(loop, ys, ad, ys[0], np.zeros(6), every, backend="numba")
    err = np.linalg.norm(out.states[..., :3] - ys[::every, :3], axis=-1)
    assert err.max() <= PD.position_error_bound, f"tracking error {err.max():.3g} m"
    assert np.all(out.clips == 0) and np.all(out.infeasible == 0)
    # identical samples give identical loops (no cross-talk between prange iterations)
    assert np.all(out.states == out.states[:1])
    rot = quat_to_matrix(out.states[0, -1, 3:7])
    assert np.allclose(rot @ rot.T, np.eye(3), atol=1e-12)
