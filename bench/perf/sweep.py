"""The tolerance sweep: :func:`cdrpm_ref.kernels.batch.run_batch` (numba, parallel over samples) on
1000 perturbed robots, 10 s closed loop at 1 kHz, cable inertia, against ``mujoco.rollout`` of
the same number of samples, steps and time step open loop (2 threads each); the 1 ms against
0.5 ms step check; peak resident memory of the sweep (each size in a fresh process) and numba's
compile time (in a fresh cache)."""

from __future__ import annotations

import multiprocessing
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from bench.scenario import SCENARIO_ROOT, load_scenario
from cdrpm_ref import Robot
from cdrpm_ref.kernels.batch import BatchClosedLoop, BatchGeometry, run_batch
from cdrpm_ref.rotation import Array

from .timing import entry, interleaved, peak_rss_bytes
from .workload import STEP, SWEEP_RADII, SWEEP_SAMPLE_EVERY, SWEEP_SEED, THREADS, Workload


def _sweep_problem(samples: int, duration: float) -> tuple[BatchClosedLoop, Array, Array, Array]:
    """The assembly sweep: plant anchors perturbed in balls, nominal controller; desired
    trajectory of the tolerance scenarios, computed once (returned)."""
    from bench.scenario.desired import desired_many

    scenario = load_scenario(SCENARIO_ROOT / "tolerance" / "ats_assembly.toml")
    assert scenario.pd is not None
    assert scenario.trajectory is not None
    robot, pd = scenario.robot, scenario.pd
    rng = np.random.default_rng(SWEEP_SEED)
    n = robot.n_cables

    def ball(radius: float) -> Array:
        d = rng.normal(size=(samples, n, 3))
        d /= np.linalg.norm(d, axis=-1, keepdims=True)
        return d * radius * rng.uniform(size=(samples, n, 1)) ** (1.0 / 3.0)

    plant = BatchGeometry(
        robot.frame_anchors + ball(SWEEP_RADII[0]), robot.platform_anchors + ball(SWEEP_RADII[1])
    )
    nominal = BatchGeometry.tile(robot.frame_anchors, robot.platform_anchors, samples)
    loop = _batch_loop(robot, scenario.gravity, pd, plant, nominal, 1)
    steps = int(round(duration / pd.control_period))
    ys, ad = desired_many(scenario.trajectory, pd.control_period * np.arange(steps + 1))
    return loop, ys, ad, ys[0]


def _batch_loop(
    robot: Robot,
    gravity: Array,
    pd: Any,
    plant: BatchGeometry,
    control: BatchGeometry,
    substeps: int,
) -> BatchClosedLoop:
    return BatchClosedLoop.for_robot(
        robot, gravity, pd, plant, plant, control, substeps=substeps, feedforward="inverse_dynamics"
    )


def measure_sweep(
    work: Workload, log: Callable[[str], None]
) -> tuple[dict[str, Any], tuple[BatchClosedLoop, Array, Array, Array]]:
    """The batched closed-loop sweep against ``mujoco.rollout``, and the 1 ms step check."""
    import mujoco
    import numba
    from mujoco import rollout

    import bench.robots.mjcf as mjcf

    numba.set_num_threads(THREADS)
    S, duration = work.sweep_samples, work.sweep_duration
    start = time.perf_counter()
    problem = _sweep_problem(S, duration)
    loop, ys, ad, y0 = problem
    out: dict[str, Any] = {
        "samples": S,
        "duration_s": duration,
        "control_period_s": STEP,
        "substeps": 1,
        "sample_every": SWEEP_SAMPLE_EVERY,
        "cable_density_kg_m": loop.cable_density,
        "radii_m": list(SWEEP_RADII),
        "threads": THREADS,
        "desired_trajectory_s": time.perf_counter() - start,
    }
    steps = ys.shape[0] - 1
    # mujoco.rollout: same samples, steps and time step, open loop, 100 N in every cable
    scenario = load_scenario(SCENARIO_ROOT / "tolerance" / "ats_assembly.toml")
    assert scenario.pd is not None
    robot = scenario.robot
    xml = mjcf.robot_mjcf(robot, "cdrpm", gravity=scenario.gravity, timestep=STEP, integrator="RK4")
    model = mujoco.MjModel.from_xml_string(xml)
    datas = [mujoco.MjData(model) for _ in range(THREADS)]
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    state0 = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, state0, spec)
    init = np.tile(state0, (S, 1))
    init[:, 1:4] += np.random.default_rng(SWEEP_SEED).uniform(-1e-3, 1e-3, (S, 3))  # qpos of G
    control = np.full((1, 1, model.nu), 100.0)
    state_out = np.empty((S, steps, init.shape[1]))
    sensor_out = np.empty((S, steps, model.nsensordata))

    def roll() -> None:
        rollout.rollout(
            model, datas, init, control, nstep=steps, state=state_out, sensordata=sensor_out
        )

    # the model-error variant: each sample has its own controller model (per-sample
    # feedforward, inverse dynamics and closed form at every update)
    own = _batch_loop(
        scenario.robot, scenario.gravity, scenario.pd, loop.force_geometry, loop.force_geometry, 1
    )
    kept: list[Any] = [None]

    def sweep() -> None:
        kept[0] = None  # free the previous result first
        kept[0] = run_batch(loop, ys, ad, y0, np.zeros(6), SWEEP_SAMPLE_EVERY, backend="numba")

    def sweep_own() -> None:
        run_batch(own, ys, ad, y0, np.zeros(6), SWEEP_SAMPLE_EVERY, backend="numba")

    timed = interleaved({"batch": sweep, "rollout": roll, "batch_own": sweep_own}, work.repeats)
    med, times = timed["batch"]
    result = kept[0]
    err = np.linalg.norm(result.states[..., :3] - ys[::SWEEP_SAMPLE_EVERY, :3], axis=-1)
    out["batch_numba"] = entry(
        med,
        times,
        sample_step_s=med / (S * steps),
        controller="nominal (shared feedforward)",
        max_tracking_error_m=float(err.max()),
        clips=int(result.clips.sum()),
        infeasible=int(result.infeasible.sum()),
        finite=bool(np.all(np.isfinite(result.states))),
    )
    log(f"sweep batch {med:.2f} s")
    med, times = timed["batch_own"]
    out["batch_numba_own_controller"] = entry(
        med, times, sample_step_s=med / (S * steps), controller="per sample"
    )
    log(f"sweep batch, per-sample controller {med:.2f} s")
    med, times = timed["rollout"]
    warnings = [int(w.number) for d in datas for w in d.warning]
    out["mujoco_rollout"] = entry(
        med,
        times,
        sample_step_s=med / (S * steps),
        nstep=steps,
        nthread=THREADS,
        integrator="RK4",
        controls="constant 100 N (open loop)",
        finite=bool(np.all(np.isfinite(state_out))),
        warnings=int(sum(warnings)),
        output_bytes=int(state_out.nbytes + sensor_out.nbytes),
    )
    log(f"rollout {med:.2f} s")

    # 1 ms RK4 against 0.5 ms on a subset
    sub = min(work.substep_samples, S)
    geo = BatchGeometry(
        loop.force_geometry.frame_anchors[:sub], loop.force_geometry.platform_anchors[:sub]
    )
    nominal = BatchGeometry(
        loop.control_geometry.frame_anchors[:sub], loop.control_geometry.platform_anchors[:sub]
    )
    one = _batch_loop(scenario.robot, scenario.gravity, scenario.pd, geo, nominal, 1)
    two = _batch_loop(scenario.robot, scenario.gravity, scenario.pd, geo, nominal, 2)
    r1 = run_batch(one, ys, ad, y0, np.zeros(6), SWEEP_SAMPLE_EVERY, backend="numba")
    r2 = run_batch(two, ys, ad, y0, np.zeros(6), SWEEP_SAMPLE_EVERY, backend="numba")
    from cdrpm_ref.rotation import orientation_error

    ang = max(
        orientation_error(a, b)
        for a, b in zip(
            r1.states[..., 3:7].reshape(-1, 4), r2.states[..., 3:7].reshape(-1, 4), strict=True
        )
    )
    err2 = np.linalg.norm(r2.states[..., :3] - ys[::SWEEP_SAMPLE_EVERY, :3], axis=-1)
    out["step_check"] = {
        "samples": sub,
        "max_position_difference_m": float(
            np.max(np.linalg.norm(r1.states[..., :3] - r2.states[..., :3], axis=-1))
        ),
        "max_orientation_difference_rad": float(ang),
        "max_tracking_error_1ms_m": float(err[:sub].max()),
        "max_tracking_error_0p5ms_m": float(err2.max()),
        "finite": bool(np.all(np.isfinite(r1.states))),
    }

    return out, problem


def _memory_child(
    args: tuple[BatchClosedLoop, Array, Array, Array, int, int, float],
) -> dict[str, int]:
    """In a fresh process: the sweep of the given size, and its peak RSS [bytes]."""
    import numba

    from cdrpm_ref.kernels.closed_loop import warm_up

    loop, ys, ad, y0, samples, every, duration = args
    numba.set_num_threads(THREADS)
    warm_up()
    steps = int(round(duration / loop.control_period))
    geo = loop.force_geometry
    cut = BatchGeometry(geo.frame_anchors[:samples], geo.platform_anchors[:samples])
    ctl = BatchGeometry(
        loop.control_geometry.frame_anchors[:samples],
        loop.control_geometry.platform_anchors[:samples],
    )
    fields = {f: getattr(loop, f) for f in loop.__dataclass_fields__}
    fields.update(force_geometry=cut, measure_geometry=cut, control_geometry=ctl)
    small = BatchClosedLoop(**fields)
    before = peak_rss_bytes()
    result = run_batch(
        small, ys[: steps + 1], ad[: steps + 1], y0, np.zeros(6), every, backend="numba"
    )
    return {
        "baseline_peak_rss_bytes": before,
        "peak_rss_bytes": peak_rss_bytes(),
        "result_bytes": int(result.states.nbytes + result.tensions.nbytes),
    }


def measure_memory(
    work: Workload, problem: tuple[BatchClosedLoop, Array, Array, Array]
) -> dict[str, Any]:
    """Peak RSS of the sweep at a few sizes, each in a fresh process."""
    loop, ys, ad, y0 = problem
    points = []
    ctx = multiprocessing.get_context("spawn")
    for samples, duration in work.memory_points:
        samples = min(samples, loop.n_samples)
        duration = min(duration, (ys.shape[0] - 1) * loop.control_period)
        with ctx.Pool(1) as pool:
            got = pool.map(
                _memory_child, [(loop, ys, ad, y0, samples, SWEEP_SAMPLE_EVERY, duration)]
            )[0]
        points.append({"samples": samples, "duration_s": duration, **got})
    n = loop.n_cables
    return {
        "points": points,
        "growth": (
            "outputs S x (K / sample_every + 1) x (13 + n) x 8 bytes "
            f"({(13 + n) * 8} bytes per kept instant per sample), plus the shared desired "
            "trajectory (K + 1) x 19 x 8 bytes and the feedforward tables (K + 1) x (3 n + 1) "
            "x 8 bytes; the kernel's per-sample scratch is a few hundred bytes, so resident "
            "memory is the interpreter and libraries plus a part linear in S x duration / "
            "sample_every"
        ),
        "limit_bytes": 2 * 1024**3,
    }


def _warm_up_child(cache: str) -> float:
    """Seconds a fresh Python process takes in :func:`warm_up` with the given numba cache."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    code = "from cdrpm_ref.kernels.closed_loop import warm_up; print(warm_up())"
    proc = subprocess.run(
        [sys.executable, "-c", code],
        env=env,
        capture_output=True,
        text=True,
        check=True,
        cwd=Path(__file__).resolve().parents[2],
    )
    return float(proc.stdout.strip().splitlines()[-1])


def measure_compile(work: Workload) -> dict[str, Any]:
    """Numba's compile time in a fresh cache folder and its cache load time from it (each in
    a child process), and the warm-up of this process (compile or load, by its own cache)."""
    from cdrpm_ref.kernels.closed_loop import warm_up

    out: dict[str, Any] = {}
    if work.fresh_compile:
        with tempfile.TemporaryDirectory() as cache:
            out["fresh_compile_s"] = _warm_up_child(cache)
            out["cache_load_s"] = _warm_up_child(cache)
    out["this_process_warm_up_s"] = warm_up()
    return out
