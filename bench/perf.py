"""The performance benchmark (issue 6): ``cdrpm-bench perf [--quick] [--json] [--out DIR]``.

Everything is measured in one run, as medians over repeats, and every headline figure is a
ratio to a baseline measured beside it (absolute times drift on a shared machine, ratios
hold):

* one reference residual (``Model.residual``) and one explicit right-hand side
  (``Model.derivative``), numpy;
* a 10 s open loop (``open_loop.six_dof``: plain pairing, rho = 0.007 kg/m, coupled six-DOF
  motion) with IDA and DOP853, each at the loosest tolerance of a half-decade grid whose error
  against a tight DOP853 solution (rtol 1e-13) is at most 1e-8 m, and with fixed-step RK4 at
  1 kHz: numpy reference, the numba single-sample kernel (cable inertia included), MuJoCo
  (``mj_step``) and Pinocchio (``pin.aba``), the last two massless;
* the tolerance sweep: :func:`cdrpm_ref.batch.run_batch` (numba, parallel over samples) on
  1000 perturbed robots, 10 s closed loop at 1 kHz, cable inertia, against ``mujoco.rollout``
  of the same number of samples, steps and time step open loop (2 threads each);
* peak resident memory of the sweep (in a fresh process), numba's compile time (in a fresh
  cache) and an estimate of the floating-point work per step, the limit each figure is
  measured against.

Results go to ``<out>/perf.json`` (the ``ratios`` object holds the targets' figures) and
``<out>/perf.md``, with the CPU, library versions and commit. Targets are recorded, never
asserted: ``--quick`` shrinks the workloads for a fast look, the targets are judged on the
full run.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bench.scenario import SCENARIO_ROOT, load_scenario
from cdrpm_ref import Model, Robot, simulate
from cdrpm_ref.batch import BatchClosedLoop, BatchGeometry, run_batch
from cdrpm_ref.rotation import Array

#: Targets of issue 6, as ``ratio name -> (comparison, bound)``.
TARGETS: dict[str, tuple[str, float]] = {
    "rk4_step_time_vs_mujoco": ("<=", 0.5),
    "sweep_speedup_vs_mujoco_rollout": (">=", 5.0),
    "ida_time_vs_dop853": ("<=", 2.0),
}
#: The sweep's aim beyond its target.
SWEEP_AIM = 10.0
#: Error of the adaptive runs against the tight solution that sets their tolerances [m].
ACCURACY_TARGET = 1e-8
#: rtol grid, loosest first (atol = 1e-2 rtol, in state units: m, m/s, rad/s ~ 0.1-1).
RTOL_GRID: tuple[float, ...] = (1e-4, 3e-5, 1e-5, 3e-6, 1e-6, 3e-7, 1e-7, 3e-8, 1e-8, 3e-9, 1e-9)
ATOL_FACTOR = 1e-2
#: Tight solution: DOP853 at these tolerances is converged to ~1e-14 m on this case.
TIGHT_RTOL, TIGHT_ATOL = 1e-13, 1e-15
#: Open-loop sample spacing [s] (a whole number of RK4 steps).
OPEN_LOOP_DT = 0.01
#: Sweep: perturbation radii of the frame and platform anchors [m] (uniform in balls) and seed.
SWEEP_RADII = (1e-3, 1e-3)
SWEEP_SEED = 2026
#: Control period and RK4 step of the sweep and of the fixed-step runs [s].
STEP = 1e-3
#: The sweep keeps every 10th instant (100 Hz, the tolerance scenarios' sample_dt).
SWEEP_SAMPLE_EVERY = 10
THREADS = 2


@dataclass(frozen=True)
class Workload:
    """Sizes of one benchmark run.

    Attributes:
        repeats: timed repeats of every measurement (the median is reported).
        micro_calls: residual / right-hand-side calls per timed repeat.
        open_loop_duration: length of the open-loop runs [s].
        rtol_grid: tolerances tried for IDA and DOP853, loosest first.
        sweep_samples: robots in the sweep (and rollouts).
        sweep_duration: length of the sweep [s].
        substep_samples: samples of the 1 ms versus 0.5 ms RK4 check.
        memory_points: ``(samples, duration [s])`` of the fresh-process memory runs.
        fresh_compile: whether to time numba's compile in a fresh cache (about a minute).
    """

    repeats: int
    micro_calls: int
    open_loop_duration: float
    rtol_grid: tuple[float, ...]
    sweep_samples: int
    sweep_duration: float
    substep_samples: int
    memory_points: tuple[tuple[int, float], ...]
    fresh_compile: bool


FULL = Workload(
    3, 2000, 10.0, RTOL_GRID, 1000, 10.0, 50, ((1000, 10.0), (500, 10.0), (1000, 5.0)), True
)
QUICK = Workload(2, 200, 1.0, RTOL_GRID[::2], 40, 0.5, 8, ((40, 0.5),), False)


# ================================================================================ tools
def _median_time(fn: Callable[[], object], repeats: int) -> tuple[float, list[float]]:
    """Median and all wall times [s] of ``repeats`` calls."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times), times


def _interleaved(
    fns: dict[str, Callable[[], object]], repeats: int
) -> dict[str, tuple[float, list[float]]]:
    """Median and all wall times [s] of each function, the functions taking turns in every
    repeat, so that a change in the machine's load falls on all of them alike."""
    times: dict[str, list[float]] = {name: [] for name in fns}
    for _ in range(repeats):
        for name, fn in fns.items():
            start = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - start)
    return {name: (statistics.median(ts), ts) for name, ts in times.items()}


def _entry(median: float, times: list[float], **extra: Any) -> dict[str, Any]:
    return {"median_s": median, "repeats_s": times, **extra}


def provenance() -> dict[str, Any]:
    """Commit, CPU, clock, threads and library versions."""
    from bench.run import provenance as base

    out = base(("numba", "llvmlite"))
    out["cpu_mhz"] = _cpu_mhz()
    out["cpus"] = os.cpu_count()
    out["threads"] = THREADS
    return out


def _cpu_mhz() -> float | None:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("cpu MHz"):
                return float(line.split(":", 1)[1])
    except (OSError, ValueError):
        pass
    return None


def _peak_rss_bytes() -> int:
    """Peak resident set of this process [bytes].

    ``VmHWM`` of ``/proc/self/status`` where there is one: the high-water mark of this
    process's own memory map. ``resource.getrusage(...).ru_maxrss`` (the fallback) also keeps,
    across ``exec``, the peak of the process it was forked from, so a child spawned by a large
    parent would report the parent's peak.
    """
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return int(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss) * 1024


# ======================================================================= flop estimate
def flop_estimate(n_cables: int) -> dict[str, Any]:
    """Floating-point work of the numba kernel, counted from its source.

    Per cable and right-hand side: anchor rotation 15, cable vector 6, length 5 + sqrt, unit
    vector 3 + div, velocities and rates 23, centripetal 9, cable-inertia coefficients and
    bias 21, force b_i 15 and its sums 15, Jacobian row 9, mass-matrix accumulation 81: 202.
    Per right-hand side besides: rotation 40, ``R I R^T`` 75, assembly 30, gyroscopic 24,
    right-hand side 18, 6x6 Cholesky and solves 190 + 6 sqrt + 6 div, quaternion rate 20: 397.
    An RK4 step is four of them plus 132 for the combination and renormalisation; a control
    update (measured lengths and rates, PD, clip) about 55 per cable.

    Returns:
        Counts per right-hand side, per RK4 step and per control update.
    """
    rhs = 202 * n_cables + 397
    sqrt_div = 2 * n_cables + 12
    step = 4 * rhs + 132
    control = 55 * n_cables
    return {
        "n_cables": n_cables,
        "rhs_flops": rhs,
        "rhs_sqrt_div": sqrt_div,
        "rk4_step_flops": step,
        "rk4_step_sqrt_div": 4 * sqrt_div + 2,
        "control_update_flops": control,
        "sweep_sample_step_flops": step + control,
    }


def flop_bound_s(flops: int, sqrt_div: int, mhz: float | None) -> dict[str, float] | None:
    """Times [s] the work would take on one core of this CPU at scalar rates: 2 flops a cycle
    (two FP ports, no FMA pairing), or 4 (every op fused into an FMA), plus 5 cycles per sqrt
    or division (their throughput); and with 8-wide AVX-512 vectors across samples."""
    if not mhz:
        return None
    hz = mhz * 1e6
    slow = sqrt_div * 5.0
    return {
        "scalar_2_per_cycle_s": (flops / 2.0 + slow) / hz,
        "scalar_fma_4_per_cycle_s": (flops / 4.0 + slow) / hz,
        "avx512_8_lanes_s": (flops / 2.0 + slow) / hz / 8.0,
    }


# ====================================================================== measurements
def measure_micro(work: Workload) -> dict[str, Any]:
    """One reference residual and one explicit right-hand side (numpy), per call."""
    scenario = load_scenario(SCENARIO_ROOT / "open_loop" / "six_dof.toml")
    model = Model(scenario.robot, scenario.gravity)
    assert scenario.tensions is not None
    y = scenario.initial_state()
    y[7:13] = [0.1, -0.2, 0.05, 0.3, -0.1, 0.2]
    tau = scenario.tensions
    yp = model.derivative(y, tau)
    calls = work.micro_calls

    def residuals() -> None:
        for _ in range(calls):
            model.residual(y, yp, tau)

    def derivatives() -> None:
        for _ in range(calls):
            model.derivative(y, tau)

    res_med, res_all = _median_time(residuals, work.repeats)
    rhs_med, rhs_all = _median_time(derivatives, work.repeats)
    return {
        "reference_residual": _entry(res_med / calls, [t / calls for t in res_all], unit="s/call"),
        "reference_rhs": _entry(rhs_med / calls, [t / calls for t in rhs_all], unit="s/call"),
    }


def _pos_error(a: Array, b: Array) -> float:
    return float(np.max(np.linalg.norm(a[:, :3] - b[:, :3], axis=1)))


def measure_open_loop(work: Workload, log: Callable[[str], None]) -> dict[str, Any]:
    """The open-loop runs: IDA, DOP853 and RK4 on the reference, RK4 on the numba kernel,
    MuJoCo and Pinocchio."""
    import mujoco

    from bench.engines import make_engine
    from cdrpm_ref.batch_numba import rk4_run_numba

    scenario = load_scenario(SCENARIO_ROOT / "open_loop" / "six_dof.toml")
    robot, gravity = scenario.robot, scenario.gravity
    assert scenario.tensions is not None
    tau = robot.clip_tensions(scenario.tensions)[0]
    model = Model(robot, gravity)
    y0 = scenario.initial_state()
    duration = work.open_loop_duration
    t = np.arange(int(round(duration / OPEN_LOOP_DT)) + 1) * OPEN_LOOP_DT
    steps = int(round(duration / STEP))
    out: dict[str, Any] = {"duration_s": duration, "scenario": scenario.id}

    start = time.perf_counter()
    tight = simulate(model, y0, t, tau, method="DOP853", rtol=TIGHT_RTOL, atol=TIGHT_ATOL)
    out["tight_reference"] = {
        "method": "DOP853",
        "rtol": TIGHT_RTOL,
        "atol": TIGHT_ATOL,
        "wall_s": time.perf_counter() - start,
        "nfev": tight.stats["nfev"],
    }
    log(f"tight reference {out['tight_reference']['wall_s']:.1f} s")

    chosen: dict[str, tuple[float, float, float, dict[str, float], list[Any]]] = {}
    for method in ("DOP853", "IDA"):
        tried = []
        for rtol in work.rtol_grid:
            atol = rtol * ATOL_FACTOR
            run = simulate(model, y0, t, tau, method=method, rtol=rtol, atol=atol)
            err = _pos_error(run.y, tight.y)
            tried.append(
                {"rtol": rtol, "atol": atol, "error_m": err, "wall_s": run.stats["wall_time_s"]}
            )
            log(f"{method} rtol {rtol:.0e}: {err:.2e} m, {run.stats['wall_time_s']:.2f} s")
            if err <= ACCURACY_TARGET:
                chosen[method] = (rtol, atol, err, run.stats, tried)
                break
        if method not in chosen:
            raise RuntimeError(f"{method}: no tolerance of the grid reached {ACCURACY_TARGET} m")

    def adaptive(method: str) -> Callable[[], object]:
        rtol, atol = chosen[method][0], chosen[method][1]
        return lambda: simulate(model, y0, t, tau, method=method, rtol=rtol, atol=atol)  # type: ignore[arg-type]

    timed = _interleaved({m: adaptive(m) for m in chosen}, work.repeats)
    for method, (rtol, atol, err, stats, tried) in chosen.items():
        med, times = timed[method]
        key = method.lower()
        out[key] = _entry(
            med, times, rtol=rtol, atol=atol, error_m=err, nfev=stats["nfev"], calibration=tried
        )
        if "njev" in stats:
            out[key]["njev"] = stats["njev"]

    runs: list[Any] = []

    def rk4_numpy() -> None:
        runs.append(simulate(model, y0, t, tau, method="RK4", dt=STEP))

    med, times = _median_time(rk4_numpy, work.repeats)
    error = _pos_error(runs[-1].y, tight.y)
    out["rk4_reference_numpy"] = _entry(med, times, steps=steps, error_m=error)
    log(f"reference numpy RK4 {med:.2f} s")

    # numba single sample: the same RK4, compiled, cable inertia included
    kappa = model.kappa
    args = (robot.frame_anchors, robot.platform_anchors, robot.mass, robot.inertia,
            robot.cable_density, kappa, gravity, y0, STEP, tau, np.zeros(6))  # fmt: skip
    final = rk4_run_numba(*args, steps)

    # MuJoCo: its own RK4 at 1 ms, mj_step in C for the whole run (no per-step call)
    engine = make_engine("mujoco", robot, gravity, {"integrator": "RK4", "timestep": STEP})
    mj_model, mj_data = engine.model, engine.data  # type: ignore[attr-defined]

    def mujoco_run() -> None:
        engine.reset(0.0, y0)
        engine._set_inputs(tau, np.zeros(6))  # type: ignore[attr-defined]
        mujoco.mj_step(mj_model, mj_data, steps)

    timed = _interleaved(
        {"numba": lambda: rk4_run_numba(*args, steps), "mujoco": mujoco_run}, work.repeats
    )
    med, times = timed["numba"]
    out["rk4_numba"] = _entry(
        med,
        times,
        steps=steps,
        step_s=med / steps,
        final_error_m=float(np.linalg.norm(final[:3] - tight.y[-1, :3])),
        cable_inertia=True,
    )
    med, times = timed["mujoco"]
    out["rk4_mujoco"] = _entry(med, times, steps=steps, step_s=med / steps, cable_inertia=False)

    # the same RK4 run through the engine interface (samples every 10 ms), MuJoCo and
    # Pinocchio (the reference's is the numpy run above: simulate() is what its engine calls)
    for name, settings in (
        ("mujoco", {"integrator": "RK4", "timestep": STEP}),
        ("pinocchio", {"method": "RK4", "timestep": STEP}),
    ):
        eng = make_engine(name, robot, gravity, settings)

        def engine_run(eng: Any = eng) -> None:
            eng.reset(0.0, y0)
            eng.advance(t[1:], tau)

        med, times = _median_time(engine_run, work.repeats)
        out[f"rk4_engine_{name}"] = _entry(med, times, steps=steps, cable_inertia=eng.cable_mass)
        log(f"engine {name} RK4 {med:.3f} s")
    return out


def _sweep_problem(samples: int, duration: float) -> tuple[BatchClosedLoop, Array, Array, Array]:
    """The assembly sweep: plant anchors perturbed in balls, nominal controller; desired
    trajectory of the tolerance scenarios, computed once (returned)."""
    from bench.desired import desired

    scenario = load_scenario(SCENARIO_ROOT / "tolerance" / "ats_assembly.toml")
    assert scenario.pd is not None and scenario.trajectory is not None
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
    pairs = [desired(scenario.trajectory, k * pd.control_period) for k in range(steps + 1)]
    ys = np.array([p[0] for p in pairs])
    ad = np.array([p[1] for p in pairs])
    return loop, ys, ad, ys[0]


def _batch_loop(
    robot: Robot,
    gravity: Array,
    pd: Any,
    plant: BatchGeometry,
    control: BatchGeometry,
    substeps: int,
) -> BatchClosedLoop:
    from bench.cases.tolerance import batch_plant

    return BatchClosedLoop.for_robot(
        batch_plant(robot),
        gravity,
        pd,
        plant,
        plant,
        control,
        substeps=substeps,
        feedforward="inverse_dynamics",
    )


def measure_sweep(
    work: Workload, log: Callable[[str], None]
) -> tuple[dict[str, Any], tuple[BatchClosedLoop, Array, Array, Array]]:
    """The batched closed-loop sweep against ``mujoco.rollout``, and the 1 ms step check."""
    import mujoco
    import numba
    from mujoco import rollout

    from bench import mjcf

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

    timed = _interleaved({"batch": sweep, "rollout": roll, "batch_own": sweep_own}, work.repeats)
    med, times = timed["batch"]
    result = kept[0]
    err = np.linalg.norm(result.states[..., :3] - ys[::SWEEP_SAMPLE_EVERY, :3], axis=-1)
    out["batch_numba"] = _entry(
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
    out["batch_numba_own_controller"] = _entry(
        med, times, sample_step_s=med / (S * steps), controller="per sample"
    )
    log(f"sweep batch, per-sample controller {med:.2f} s")
    med, times = timed["rollout"]
    warnings = [int(w.number) for d in datas for w in d.warning]
    out["mujoco_rollout"] = _entry(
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

    from cdrpm_ref.batch_numba import warm_up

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
    before = _peak_rss_bytes()
    result = run_batch(
        small, ys[: steps + 1], ad[: steps + 1], y0, np.zeros(6), every, backend="numba"
    )
    return {
        "baseline_peak_rss_bytes": before,
        "peak_rss_bytes": _peak_rss_bytes(),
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
    code = "from cdrpm_ref.batch_numba import warm_up; print(warm_up())"
    proc = subprocess.run(
        [sys.executable, "-c", code],
        env=env,
        capture_output=True,
        text=True,
        check=True,
        cwd=Path(__file__).resolve().parent.parent,
    )
    return float(proc.stdout.strip().splitlines()[-1])


def measure_compile(work: Workload) -> dict[str, Any]:
    """numba's compile time in a fresh cache folder and its cache load time from it (each in
    a child process), and the warm-up of this process (compile or load, by its own cache)."""
    from cdrpm_ref.batch_numba import warm_up

    out: dict[str, Any] = {}
    if work.fresh_compile:
        with tempfile.TemporaryDirectory() as cache:
            out["fresh_compile_s"] = _warm_up_child(cache)
            out["cache_load_s"] = _warm_up_child(cache)
    out["this_process_warm_up_s"] = warm_up()
    return out


# ============================================================================ results
def ratios(timings: dict[str, Any]) -> dict[str, float]:
    """The figures of the issue, from the measured medians."""
    ol, sw, mi = timings["open_loop"], timings["sweep"], timings["micro"]
    return {
        "rk4_step_time_vs_mujoco": ol["rk4_numba"]["step_s"] / ol["rk4_mujoco"]["step_s"],
        "sweep_speedup_vs_mujoco_rollout": sw["mujoco_rollout"]["median_s"]
        / sw["batch_numba"]["median_s"],
        "ida_time_vs_dop853": ol["ida"]["median_s"] / ol["dop853"]["median_s"],
        "sweep_own_controller_speedup_vs_mujoco_rollout": sw["mujoco_rollout"]["median_s"]
        / sw["batch_numba_own_controller"]["median_s"],
        "rk4_numpy_run_vs_mujoco_run": ol["rk4_reference_numpy"]["median_s"]
        / ol["rk4_mujoco"]["median_s"],
        "rk4_numpy_run_vs_mujoco_engine": ol["rk4_reference_numpy"]["median_s"]
        / ol["rk4_engine_mujoco"]["median_s"],
        "rk4_engine_pinocchio_vs_mujoco": ol["rk4_engine_pinocchio"]["median_s"]
        / ol["rk4_engine_mujoco"]["median_s"],
        "residual_time_vs_rhs": mi["reference_residual"]["median_s"]
        / mi["reference_rhs"]["median_s"],
    }


def verdicts(rat: dict[str, float]) -> dict[str, dict[str, Any]]:
    """Each target with its measured figure and whether it is met."""
    out = {}
    for name, (op, bound) in TARGETS.items():
        value = rat[name]
        met = value <= bound if op == "<=" else value >= bound
        out[name] = {"target": f"{op} {bound:g}", "value": value, "met": bool(met)}
    return out


def limits(timings: dict[str, Any], flops: dict[str, Any], mhz: float | None) -> dict[str, Any]:
    """How far the measured figures are from the floating-point bound."""
    step = flop_bound_s(flops["rk4_step_flops"], flops["rk4_step_sqrt_div"], mhz)
    sample = flop_bound_s(flops["sweep_sample_step_flops"], flops["rk4_step_sqrt_div"], mhz)
    rhs = flop_bound_s(flops["rhs_flops"], flops["rhs_sqrt_div"], mhz)
    if step is None or sample is None or rhs is None:
        return {}
    ol, sw, mi = timings["open_loop"], timings["sweep"], timings["micro"]
    numba_step = ol["rk4_numba"]["step_s"]
    per_core = sw["batch_numba"]["sample_step_s"] * THREADS
    return {
        "rk4_step_bound_s": step,
        "sweep_sample_step_bound_s": sample,
        "rhs_bound_s": rhs,
        "rk4_numba_step_over_scalar_bound": numba_step / step["scalar_2_per_cycle_s"],
        "sweep_sample_step_per_core_over_scalar_bound": per_core / sample["scalar_2_per_cycle_s"],
        "sweep_sample_step_per_core_over_avx512_bound": per_core / sample["avx512_8_lanes_s"],
        "numpy_rhs_over_scalar_bound": mi["reference_rhs"]["median_s"]
        / rhs["scalar_2_per_cycle_s"],
    }


def _fmt_s(x: float) -> str:
    if x >= 1.0:
        return f"{x:.2f} s"
    if x >= 1e-3:
        return f"{x * 1e3:.2f} ms"
    return f"{x * 1e6:.2f} us"


def _row(*cells: str) -> str:
    return "| " + " | ".join(cells) + " |"


def markdown(doc: dict[str, Any]) -> str:
    """The report table of a result document."""
    p, t, r = doc["provenance"], doc["timings"], doc["ratios"]
    ol, sw, mi = t["open_loop"], t["sweep"], t["micro"]
    dirty = " (modified work tree)" if p.get("worktree_modified") else ""
    versions = ", ".join(f"{k} {v}" for k, v in sorted(p["versions"].items()))
    lines = [
        f"# Performance benchmark ({doc['mode']})",
        "",
        f"Commit {p['commit']}{dirty}, {p['date']}; {p['cpu']} at {p.get('cpu_mhz')} MHz, "
        f"{p['cpus']} CPUs, {THREADS} threads; Python {p['python']}; {versions}.",
        "",
        "Medians over repeats; every figure is a ratio to a baseline measured in the same run.",
        "",
        "## Targets",
        "",
        _row("figure", "target", "measured", "met"),
        _row("---", "---", "---", "---"),
    ]
    for name, v in doc["targets"].items():
        met = "yes" if v["met"] else "no"
        lines.append(_row(f"`{name}`", v["target"], f"{v['value']:.3g}", met))
    lines += ["", "## Ratios", "", _row("ratio", "value"), _row("---", "---")]
    lines += [_row(f"`{k}`", f"{v:.3g}") for k, v in r.items()]
    lines += ["", "## Absolute medians", "", _row("what", "median", "detail")]
    lines.append(_row("---", "---", "---"))
    lines.append(
        _row("reference residual (numpy)", _fmt_s(mi["reference_residual"]["median_s"]), "a call")
    )
    lines.append(
        _row("reference right-hand side (numpy)", _fmt_s(mi["reference_rhs"]["median_s"]), "a call")
    )
    span = f"{ol['duration_s']:g} s open loop"
    for key, label in (("ida", "IDA"), ("dop853", "DOP853")):
        e = ol[key]
        detail = (
            f"rtol {e['rtol']:.0e}, atol {e['atol']:.0e}: error {e['error_m']:.2e} m, "
            f"{e['nfev']:.0f} evaluations"
        )
        lines.append(_row(f"{span}, {label}", _fmt_s(e["median_s"]), detail))
    rk, nb, mj = ol["rk4_reference_numpy"], ol["rk4_numba"], ol["rk4_mujoco"]
    lines += [
        _row(f"{span}, RK4 1 kHz, numpy", _fmt_s(rk["median_s"]), f"error {rk['error_m']:.2e} m"),
        _row(
            "same, numba kernel (cable inertia)",
            _fmt_s(nb["median_s"]),
            f"{_fmt_s(nb['step_s'])} a step",
        ),
        _row(
            "same, MuJoCo `mj_step` (massless)",
            _fmt_s(mj["median_s"]),
            f"{_fmt_s(mj['step_s'])} a step",
        ),
    ]
    for name in ("mujoco", "pinocchio"):
        e = ol[f"rk4_engine_{name}"]
        detail = f"samples every {OPEN_LOOP_DT} s"
        lines.append(_row(f"same, engine interface, {name}", _fmt_s(e["median_s"]), detail))
    b, bo, ro = sw["batch_numba"], sw["batch_numba_own_controller"], sw["mujoco_rollout"]
    size = f"{sw['samples']} x {sw['duration_s']:g} s"
    lines += [
        _row(
            f"sweep, {size} closed loop, batch numba",
            _fmt_s(b["median_s"]),
            f"{_fmt_s(b['sample_step_s'])} a sample-step, {THREADS} threads",
        ),
        _row(
            "same, each sample its own controller model",
            _fmt_s(bo["median_s"]),
            f"{_fmt_s(bo['sample_step_s'])} a sample-step",
        ),
        _row(
            "`mujoco.rollout`, same samples and steps, open loop",
            _fmt_s(ro["median_s"]),
            f"{_fmt_s(ro['sample_step_s'])} a sample-step, nthread {ro['nthread']}",
        ),
        _row(
            "desired trajectory of the sweep (once; not in its time)",
            _fmt_s(sw["desired_trajectory_s"]),
            "`bench.desired.desired` per instant",
        ),
    ]
    c = doc["compile"]
    lines += ["", "## Compile, memory, accuracy", ""]
    if "fresh_compile_s" in c:
        lines.append(
            f"- numba compile in a fresh cache (new process): {c['fresh_compile_s']:.1f} s; "
            f"loading that cache (new process): {c['cache_load_s']:.2f} s; excluded from the "
            "timings."
        )
    lines.append(
        f"- numba warm-up of this process (cache load, or compile if its cache is stale): "
        f"{c['this_process_warm_up_s']:.2f} s (excluded from the timings)."
    )
    mib = 2.0**20
    for pt in doc["memory"]["points"]:
        lines.append(
            f"- sweep of {pt['samples']} samples x {pt['duration_s']:g} s in a fresh process: "
            f"peak RSS {pt['peak_rss_bytes'] / mib:.0f} MiB (before the sweep "
            f"{pt['baseline_peak_rss_bytes'] / mib:.0f} MiB; results "
            f"{pt['result_bytes'] / mib:.0f} MiB); limit 2048 MiB."
        )
    lines.append(f"- growth: {doc['memory']['growth']}.")
    lines.append(
        f"- this benchmark process: peak RSS {doc['peak_rss_bytes'] / mib:.0f} MiB (with "
        f"MuJoCo's rollout outputs, {ro['output_bytes'] / mib:.0f} MiB)."
    )
    sc = sw["step_check"]
    lines.append(
        f"- RK4 at 1 ms against 0.5 ms ({sc['samples']} samples): positions differ by at most "
        f"{sc['max_position_difference_m']:.2e} m, orientations by "
        f"{sc['max_orientation_difference_rad']:.2e} rad; tracking errors "
        f"{sc['max_tracking_error_1ms_m']:.2e} m (1 ms) and {sc['max_tracking_error_0p5ms_m']:.2e}"
        f" m (0.5 ms); finite: {sc['finite']}."
    )
    lines.append(
        f"- numba RK4 final-state error against the tight solution: {nb['final_error_m']:.2e} m."
    )
    f = doc["flops"]
    lines += [
        "",
        "## Floating-point work and the limit",
        "",
        f"- per right-hand side {f['rhs_flops']} flops + {f['rhs_sqrt_div']} sqrt/div "
        f"({f['n_cables']} cables); per RK4 step {f['rk4_step_flops']} + "
        f"{f['rk4_step_sqrt_div']}; per sweep sample-step (with the control update) "
        f"{f['sweep_sample_step_flops']}.",
    ]
    lim = doc.get("limits") or {}
    if lim:
        sb = lim["rk4_step_bound_s"]
        lines += [
            f"- one core at {p.get('cpu_mhz')} MHz: an RK4 step takes at least "
            f"{_fmt_s(sb['scalar_2_per_cycle_s'])} at 2 scalar flops a cycle "
            f"({_fmt_s(sb['scalar_fma_4_per_cycle_s'])} if every op were an FMA, "
            f"{_fmt_s(sb['avx512_8_lanes_s'])} with 8 samples per AVX-512 vector).",
            f"- numba RK4 step: {lim['rk4_numba_step_over_scalar_bound']:.2f} x the scalar "
            "bound; sweep sample-step per core: "
            f"{lim['sweep_sample_step_per_core_over_scalar_bound']:.2f} x the scalar bound, "
            f"{lim['sweep_sample_step_per_core_over_avx512_bound']:.1f} x the AVX-512 bound; "
            f"numpy right-hand side: {lim['numpy_rhs_over_scalar_bound']:.0f} x its bound "
            "(interpreter and small-array overhead).",
        ]
    lines += ["", "## Notes", ""] + [f"- {note}" for note in doc.get("notes", [])]
    return "\n".join(lines) + "\n"


NOTES = [
    "The kernel is scalar per sample and parallel over samples (numba prange); it is within "
    "about 1-2x of the scalar floating-point bound, so the remaining factor is SIMD across "
    "samples (8 lanes of AVX-512), which numba's auto-vectoriser does not produce for this "
    "loop (checked: no packed sqrt in its assembly, aliasing between the lane arrays).",
    "MuJoCo is massless (tendons carry no mass), the reference kernel includes the cables' "
    "inertia; MuJoCo's rollout is open loop (what rollout runs), the sweep closed loop.",
    "The sweep's controller is nominal (the assembly study): its desired lengths, rates and "
    "feedforward are shared by every sample and computed once per instant in parallel; the "
    "per-sample-controller line is the model-error study, which recomputes them per sample.",
    "IDA uses SUNDIALS' difference-quotient Jacobian (13 residuals per Jacobian); both "
    "adaptive methods call the same numpy model, so their ratio is the ratio of their "
    "evaluation counts and per-step overheads.",
]


def run(work: Workload, mode: str, log: Callable[[str], None]) -> dict[str, Any]:
    """Every measurement of the benchmark; returns the result document."""
    compile_info = measure_compile(work)
    log(f"numba warm-up {compile_info}")
    micro = measure_micro(work)
    log("micro done")
    open_loop = measure_open_loop(work, log)
    sweep, problem = measure_sweep(work, log)
    memory = measure_memory(work, problem)
    timings = {"micro": micro, "open_loop": open_loop, "sweep": sweep}
    rat = ratios(timings)
    flops = flop_estimate(problem[0].n_cables)
    prov = provenance()
    return {
        "mode": mode,
        "provenance": prov,
        "workload": asdict(work),
        "ratios": rat,
        "targets": verdicts(rat),
        "sweep_aim": SWEEP_AIM,
        "timings": timings,
        "compile": compile_info,
        "memory": memory,
        "peak_rss_bytes": _peak_rss_bytes(),
        "flops": flops,
        "limits": limits(timings, flops, prov.get("cpu_mhz")),
        "notes": NOTES,
    }


def _clean(value: Any) -> Any:
    """JSON-safe copy: numpy scalars to Python, non-finite floats to None."""
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def main(argv: list[str]) -> int:
    """Entry point of ``cdrpm-bench perf``; returns the exit status (0)."""
    parser = argparse.ArgumentParser(prog="cdrpm-bench perf", description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="small workloads, for a fast look")
    parser.add_argument("--json", action="store_true", help="print the JSON instead of the table")
    parser.add_argument("--out", type=Path, default=Path("reports/perf"), help="output folder")
    args = parser.parse_args(argv)
    work, mode = (QUICK, "quick") if args.quick else (FULL, "full")

    def log(message: str) -> None:
        print(f"perf: {message}", file=sys.stderr, flush=True)

    doc = _clean(run(work, mode, log))
    args.out.mkdir(parents=True, exist_ok=True)
    text = json.dumps(doc, indent=2)
    (args.out / "perf.json").write_text(text + "\n")
    table = markdown(doc)
    (args.out / "perf.md").write_text(table)
    print(text if args.json else table)
    return 0
