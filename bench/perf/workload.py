"""Sizes and fixed settings of the performance benchmark."""

from __future__ import annotations

from dataclasses import dataclass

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
#: Threads of the sweep and of ``mujoco.rollout``.
THREADS = 2
#: The closed-loop scenario timed on every engine.
PD_SCENARIO = ("pd", "six_dof.toml")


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
        pd_duration: length of the closed-loop runs through the engine interface [s]
            (at most the scenario's duration).
        workspace_poses: poses of the capacity-margin workspace run (a cube of positions).
        workspace_lp_poses: poses of the LP method measured beside it.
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
    pd_duration: float
    workspace_poses: int = 1_000_000
    workspace_lp_poses: int = 1000


FULL = Workload(
    3, 2000, 10.0, RTOL_GRID, 1000, 10.0, 50, ((1000, 10.0), (500, 10.0), (1000, 5.0)), True, 6.0
)
QUICK = Workload(2, 200, 0.3, RTOL_GRID[::2], 40, 0.5, 8, ((40, 0.5),), False, 0.5, 10_000, 100)
