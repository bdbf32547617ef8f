"""The benchmark's figures: ratios to baselines measured in the same run, their targets, and
the distance of the compiled kernel from this CPU's floating-point peak."""

from __future__ import annotations

from typing import Any

import bench.perf.flops as fl

from .workload import THREADS

#: Targets, as ``ratio name -> (comparison, bound)``; recorded with the figures, never
#: asserted (a shared machine's timings are not a test).
TARGETS: dict[str, tuple[str, float]] = {
    "rk4_step_time_vs_mujoco": ("<=", 0.5),
    "sweep_speedup_vs_mujoco_rollout": (">=", 20.0),
    "sweep_own_controller_speedup_vs_mujoco_rollout": (">=", 12.0),
    "ida_time_vs_dop853": ("<=", 2.0),
    "reference_pd_time_vs_mujoco_pd": ("<=", 1.2),
    "rk4_engine_pinocchio_vs_mujoco": ("<=", 8.0),
    # not a ratio: the capacity margin's time for 1e6 poses [s] (8 cables, 64-vertex box)
    "workspace_margin_s_per_1e6_poses": ("<=", 60.0),
    # not ratios: a calibration of 8 cables x 200 poses, 56 parameters, one BLAS thread [s]
    "calibration_external_s_8x200": ("<=", 2.0),
    "calibration_self_s_8x200": ("<=", 2.0),
    # the reference's right-hand side over pulleys against the point model, per call (numpy:
    # the compiled kernels take no pulleys)
    "pulley_rhs_time_vs_point_model": ("<=", 1.5),
}


def ratio_values(
    timings: dict[str, Any], workspace: dict[str, Any] | None = None
) -> dict[str, float]:
    """Every ratio of the benchmark, by name, from the measured medians, and the workspace
    run's speed (:func:`bench.perf.workspace.benchmark_capacity_margin`) when given."""
    ol, sw, mi, cl = (
        timings["open_loop"],
        timings["sweep"],
        timings["micro"],
        timings["closed_loop"],
    )
    rollout = sw["mujoco_rollout"]["median_s"]
    return {
        "rk4_step_time_vs_mujoco": ol["rk4_numba"]["step_s"] / ol["rk4_mujoco"]["step_s"],
        "sweep_speedup_vs_mujoco_rollout": rollout / sw["batch_numba"]["median_s"],
        "sweep_own_controller_speedup_vs_mujoco_rollout": rollout
        / sw["batch_numba_own_controller"]["median_s"],
        "ida_time_vs_dop853": ol["ida"]["median_s"] / ol["dop853"]["median_s"],
        "reference_pd_time_vs_mujoco_pd": cl["reference"]["median_s"] / cl["mujoco"]["median_s"],
        "pinocchio_pd_time_vs_mujoco_pd": cl["pinocchio"]["median_s"] / cl["mujoco"]["median_s"],
        "rk4_engine_pinocchio_vs_mujoco": ol["rk4_engine_pinocchio"]["median_s"]
        / ol["rk4_engine_mujoco"]["median_s"],
        "rk4_engine_reference_vs_mujoco": ol["rk4_engine_reference"]["median_s"]
        / ol["rk4_engine_mujoco"]["median_s"],
        "rk4_numpy_run_vs_mujoco_run": ol["rk4_reference_numpy"]["median_s"]
        / ol["rk4_mujoco"]["median_s"],
        "rk4_numpy_run_vs_mujoco_engine": ol["rk4_reference_numpy"]["median_s"]
        / ol["rk4_engine_mujoco"]["median_s"],
        "residual_time_vs_rhs": mi["reference_residual"]["median_s"]
        / mi["reference_rhs"]["median_s"],
        "pulley_rhs_time_vs_point_model": mi["reference_rhs_pulleys"]["median_s"]
        / mi["reference_rhs_point_model"]["median_s"],
        **(
            {
                "calibration_external_s_8x200": timings["calibration"]["external_one_blas_thread"][
                    "median_s"
                ],
                "calibration_self_s_8x200": timings["calibration"]["self_one_blas_thread"][
                    "median_s"
                ],
            }
            if "calibration" in timings
            else {}
        ),
        **(
            {}
            if workspace is None
            else {
                "workspace_margin_speedup_vs_lp": workspace["speedup_vs_lp"],
                "workspace_margin_s_per_1e6_poses": workspace["seconds_per_million_poses"],
            }
        ),
    }


def verdict(name: str, value: float) -> dict[str, Any]:
    """A ratio with its target (None when it has none) and whether the target is met."""
    if name not in TARGETS:
        return {"value": value, "target": None, "met": None}
    op, bound = TARGETS[name]
    met = value <= bound if op == "<=" else value >= bound
    return {"value": value, "target": f"{op} {bound:g}", "met": bool(met)}


def ratios(
    timings: dict[str, Any], workspace: dict[str, Any] | None = None
) -> dict[str, dict[str, Any]]:
    """Every ratio by name: its value, its target and whether it is met."""
    values = ratio_values(timings, workspace)
    return {name: verdict(name, value) for name, value in values.items()}


def limits(
    timings: dict[str, Any], counts: dict[str, Any], mhz: float | None, flags: set[str]
) -> dict[str, Any]:
    """How far the compiled kernel is from the floating-point bound of this CPU.

    Args:
        timings: the measurements.
        counts: :func:`bench.perf.flops.flop_estimate` of the sweep's robot.
        mhz: the core clock [MHz] (``/proc/cpuinfo``), or None.
        flags: the CPU's feature flags.

    Returns:
        The vector peak and its basis; the flops per cycle the sweep and the single-sample
        kernel achieve and their fraction of that peak; the scalar bounds of one step.
        Only the peak without a clock.
    """
    peak = fl.vector_peak(flags)
    out: dict[str, Any] = {"vector_peak": peak, "clock_mhz": mhz}
    ol, sw, mi = timings["open_loop"], timings["sweep"], timings["micro"]
    batch = sw["batch_numba"]
    sweep_items = sw["samples"] * round(sw["duration_s"] / sw["control_period_s"])
    out["sweep_achieved"] = fl.achieved(
        counts["sweep_sample_step_flops"], sweep_items, batch["median_s"], THREADS, mhz, peak
    )
    out["rk4_numba_achieved"] = fl.achieved(
        counts["rk4_step_flops"], ol["rk4_numba"]["steps"], ol["rk4_numba"]["median_s"], 1, mhz,
        peak,
    )  # fmt: skip
    step = fl.flop_bound_s(counts["rk4_step_flops"], counts["rk4_step_sqrt_div"], mhz)
    sample = fl.flop_bound_s(counts["sweep_sample_step_flops"], counts["rk4_step_sqrt_div"], mhz)
    rhs = fl.flop_bound_s(counts["rhs_flops"], counts["rhs_sqrt_div"], mhz)
    if step is None or sample is None or rhs is None:
        return out
    per_core = batch["sample_step_s"] * THREADS
    out.update(
        {
            "rk4_step_bound_s": step,
            "sweep_sample_step_bound_s": sample,
            "rhs_bound_s": rhs,
            "rk4_numba_step_over_scalar_bound": ol["rk4_numba"]["step_s"]
            / step["scalar_2_per_cycle_s"],
            "sweep_sample_step_per_core_over_scalar_bound": per_core
            / sample["scalar_2_per_cycle_s"],
            "numpy_rhs_over_scalar_bound": mi["reference_rhs"]["median_s"]
            / rhs["scalar_2_per_cycle_s"],
        }
    )
    return out
