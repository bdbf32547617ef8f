"""Open-loop measurements: one reference residual and right-hand side (numpy), and a 10 s
open loop (``open_loop.six_dof``: plain pairing, rho = 0.007 kg/m, coupled six-DOF motion)
with IDA and DOP853, each at the loosest tolerance of a half-decade grid whose error against a
tight DOP853 solution (rtol 1e-13) is at most 1e-8 m, and with fixed-step RK4 at 1 kHz: numpy
reference, the numba single-sample kernel (cable inertia included), MuJoCo (``mj_step``) and,
through the engine interface, MuJoCo and Pinocchio (the last two massless)."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from bench.scenario import SCENARIO_ROOT, load_scenario
from cdrpm_ref import Model, simulate
from cdrpm_ref.rotation import Array

from .timing import entry, interleaved, median_time
from .workload import (
    ACCURACY_TARGET,
    ATOL_FACTOR,
    OPEN_LOOP_DT,
    STEP,
    TIGHT_ATOL,
    TIGHT_RTOL,
    Workload,
)


def measure_micro(work: Workload) -> dict[str, Any]:
    """One reference residual and one explicit right-hand side (numpy), per call; and the
    right-hand side of the shipped robot with pulleys (``open_loop.pulleys``: the KNTU with
    2 cm pulleys, its cables massless) against the same robot's point model at the same state,
    the two taking turns."""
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

    res_med, res_all = median_time(residuals, work.repeats)
    rhs_med, rhs_all = median_time(derivatives, work.repeats)
    pulleys = load_scenario(SCENARIO_ROOT / "open_loop" / "pulleys.toml")
    robot = pulleys.robot.replace(cable_density=0.0)
    over = Model(robot, pulleys.gravity)
    point = Model(robot.replace(pulleys=None), pulleys.gravity)
    assert pulleys.tensions is not None
    yq, tq = pulleys.initial_state(), pulleys.tensions

    def calls_of(m: Model) -> Callable[[], None]:
        def run() -> None:
            for _ in range(calls):
                m.derivative(yq, tq)

        return run

    turns = interleaved({"pulleys": calls_of(over), "point": calls_of(point)}, work.repeats)
    per_call = {k: entry(med / calls, [t / calls for t in ts], unit="s/call")
                for k, (med, ts) in turns.items()}  # fmt: skip
    return {
        "reference_residual": entry(res_med / calls, [t / calls for t in res_all], unit="s/call"),
        "reference_rhs": entry(rhs_med / calls, [t / calls for t in rhs_all], unit="s/call"),
        "reference_rhs_pulleys": per_call["pulleys"],
        "reference_rhs_point_model": per_call["point"],
    }


def _pos_error(a: Array, b: Array) -> float:
    return float(np.max(np.linalg.norm(a[:, :3] - b[:, :3], axis=1)))


def measure_open_loop(work: Workload, log: Callable[[str], None]) -> dict[str, Any]:
    """The open-loop runs: IDA, DOP853 and RK4 on the reference, RK4 on the numba kernel,
    MuJoCo and Pinocchio."""
    import mujoco

    from bench.engines import make_engine
    from cdrpm_ref.kernels.closed_loop import rk4_run_numba
    from cdrpm_ref.kernels.compiled_model import kernel_inputs
    from cdrpm_ref.kernels.data import kernel_array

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

    timed = interleaved({m: adaptive(m) for m in chosen}, work.repeats)
    for method, (rtol, atol, err, stats, tried) in chosen.items():
        med, times = timed[method]
        key = method.lower()
        out[key] = entry(
            med, times, rtol=rtol, atol=atol, error_m=err, nfev=stats["nfev"], calibration=tried
        )
        if "njev" in stats:
            out[key]["njev"] = stats["njev"]

    runs: list[Any] = []

    def rk4_numpy() -> None:
        runs.append(simulate(model, y0, t, tau, method="RK4", dt=STEP))

    med, times = median_time(rk4_numpy, work.repeats)
    error = _pos_error(runs[-1].y, tight.y)
    out["rk4_reference_numpy"] = entry(med, times, steps=steps, error_m=error)
    log(f"reference numpy RK4 {med:.2f} s")

    # numba single sample: the same RK4, compiled, cable inertia included
    fa, pa, mass, inertia, rho, kappa, g = kernel_inputs(model)
    y_in, tau_in = kernel_array(y0), kernel_array(tau)
    args = (fa, pa, mass, inertia, rho, kappa, g, y_in, STEP, tau_in, np.zeros(6))
    final = rk4_run_numba(*args, steps, 0.0)

    # MuJoCo: its own RK4 at 1 ms, mj_step in C for the whole run (no per-step call)
    engine = make_engine("mujoco", robot, gravity, {"integrator": "RK4", "timestep": STEP})
    mj_model, mj_data = engine.model, engine.data  # type: ignore[attr-defined]

    def mujoco_run() -> None:
        engine.reset(0.0, y0)
        engine.accelerations(tau)  # leaves ctrl and xfrc_applied set to these inputs
        mujoco.mj_step(mj_model, mj_data, steps)

    timed = interleaved(
        {"numba": lambda: rk4_run_numba(*args, steps, 0.0), "mujoco": mujoco_run}, work.repeats
    )
    med, times = timed["numba"]
    out["rk4_numba"] = entry(
        med,
        times,
        steps=steps,
        step_s=med / steps,
        final_error_m=float(np.linalg.norm(final[:3] - tight.y[-1, :3])),
        cable_inertia=True,
    )
    med, times = timed["mujoco"]
    out["rk4_mujoco"] = entry(med, times, steps=steps, step_s=med / steps, cable_inertia=False)

    # the same RK4 run through the engine interface (samples every 10 ms): the reference
    # (its compiled kernel, cable inertia), MuJoCo and Pinocchio, taking turns
    engines = {
        name: make_engine(name, robot, gravity, settings)
        for name, settings in (
            ("reference", {"method": "RK4", "timestep": STEP}),
            ("mujoco", {"integrator": "RK4", "timestep": STEP}),
            ("pinocchio", {"method": "RK4", "timestep": STEP}),
        )
    }

    def engine_run(name: str) -> Callable[[], object]:
        def go() -> None:
            engines[name].reset(0.0, y0)
            engines[name].advance(t[1:], tau)

        return go

    for eng in engines.values():  # warm-up: compiled kernels load (or compile) untimed
        eng.reset(0.0, y0)
        eng.advance(t[1:2], tau)
    timed = interleaved({name: engine_run(name) for name in engines}, work.repeats)
    for name, (med, times) in timed.items():
        eng = engines[name]
        out[f"rk4_engine_{name}"] = entry(med, times, steps=steps, cable_inertia=eng.cable_mass)
        log(f"engine {name} RK4 {med:.3f} s")
    return out
