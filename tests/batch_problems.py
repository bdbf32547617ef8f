"""Seeded batched closed-loop problems, and the stored results the kernel must keep.

``tests/data/batch_reference.npz`` holds, for every problem of :func:`problems`, the states,
tensions, clip and infeasibility counts of :func:`cdrpm_ref.kernels.batch.run_batch` as the scalar
kernel (one sample per ``prange`` iteration) computed them before the kernel was laid out
across samples. ``tests/test_batch.py`` checks that the kernel still gives them. Run this file
(``python tests/batch_problems.py``) to write the file again: only do so on purpose, when the
results are meant to change.

The problems cover every path of the kernel: a shared and a per-sample controller, both
feedforwards, both cable models, one and two RK4 substeps, a disturbance wrench, clipped
tensions with an infeasible feedforward, a rank-deficient structure matrix (the
pseudo-inverse fallback of the closed form), and sample counts that do not fill a block.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bench.scenario import load_scenario
from bench.scenario.desired import desired
from cdrpm_ref import Robot
from cdrpm_ref.kernels.batch import BatchClosedLoop, BatchGeometry, run_batch

ROOT = Path(__file__).resolve().parent.parent
REFERENCE = Path(__file__).resolve().parent / "data" / "batch_reference.npz"
GRAVITY = np.array([0.0, 0.0, -9.81])
SCENARIO = load_scenario(ROOT / "bench/scenarios/tolerance/ats_assembly.toml")
ROBOT = SCENARIO.robot  # crossed preset, rho = 0.007 kg/m
PD = SCENARIO.pd
assert PD is not None
assert SCENARIO.trajectory is not None
TRAJ = SCENARIO.trajectory


@dataclass(frozen=True)
class Problem:
    """One batched run: the loops and the inputs of :func:`run_batch`.

    Attributes:
        loop: the S loops.
        desired_states: (K + 1, 13) desired states, frame A.
        desired_accels: (K + 1, 6) desired accelerations in A [m/s^2; rad/s^2].
        y0: (S, 13) initial plant states.
        wrench: (6,) disturbance at G in A [N; N m].
        sample_every: kept instants.
    """

    loop: BatchClosedLoop
    desired_states: np.ndarray
    desired_accels: np.ndarray
    y0: np.ndarray
    wrench: np.ndarray
    sample_every: int


def desired_table(steps: int, dt: float = 1e-3) -> tuple[np.ndarray, np.ndarray]:
    """Desired states (steps + 1, 13) and accelerations (steps + 1, 6) of the tolerance
    scenarios' six-DOF sinusoid at ``k dt`` [s]."""
    pairs = [desired(TRAJ, k * dt) for k in range(steps + 1)]
    return np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])


def perturbed(
    rng: np.random.Generator, S: int, fixed: float, moving: float, robot: Robot = ROBOT
) -> BatchGeometry:
    """S copies of a robot with anchors moved uniformly by up to ``fixed`` (frame) and
    ``moving`` (platform) [m] per coordinate."""
    n = robot.n_cables
    return BatchGeometry(
        robot.frame_anchors + rng.uniform(-fixed, fixed, (S, n, 3)),
        robot.platform_anchors + rng.uniform(-moving, moving, (S, n, 3)),
    )


def make_loop(
    force: BatchGeometry,
    measure: BatchGeometry,
    control: BatchGeometry,
    *,
    robot: Robot = ROBOT,
    rho: float = 0.007,
    substeps: int = 1,
    feedforward: str = "inverse_dynamics",
    cable_model: str = "stretching",
) -> BatchClosedLoop:
    """Loops of ``robot`` under the scenario's PD gains, plant and controller density rho."""
    assert PD is not None
    return BatchClosedLoop.for_robot(
        robot,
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


def problems() -> dict[str, Problem]:
    """The seeded problems, by name."""
    out: dict[str, Problem] = {}
    rng = np.random.default_rng(20261215)
    ys, ad = desired_table(300)
    wrench = np.array([1.0, -2.0, 0.5, 0.1, 0.0, -0.1])

    def start(S: int) -> np.ndarray:
        y0 = np.tile(ys[0], (S, 1))
        y0[:, :3] += rng.uniform(-1e-3, 1e-3, (S, 3))  # start off the trajectory
        return y0

    # 11 samples: a block of 8 and a partial one; distinct plant and measurement anchors
    S = 11
    force, measure = perturbed(rng, S, 2e-3, 1e-3), perturbed(rng, S, 2e-3, 1e-3)
    nominal = BatchGeometry.tile(ROBOT.frame_anchors, ROBOT.platform_anchors, S)
    out["shared_controller"] = Problem(
        make_loop(force, measure, nominal), ys, ad, start(S), wrench, 10
    )
    S = 9
    force, measure = perturbed(rng, S, 2e-3, 1e-3), perturbed(rng, S, 2e-3, 1e-3)
    control = perturbed(rng, S, 2e-3, 1e-3)
    out["own_controller"] = Problem(
        make_loop(force, measure, control), ys, ad, start(S), wrench, 10
    )
    S = 5
    geo = perturbed(rng, S, 1e-3, 1e-3)
    control = perturbed(rng, S, 1e-3, 1e-3)
    out["inextensible_substeps"] = Problem(
        make_loop(geo, geo, control, substeps=2, cable_model="inextensible"),
        ys[:151],
        ad[:151],
        start(S),
        wrench,
        5,
    )
    S = 3
    geo = perturbed(rng, S, 1e-3, 1e-3)
    out["no_feedforward"] = Problem(
        make_loop(geo, geo, geo, feedforward="none"), ys[:101], ad[:101], start(S), wrench, 1
    )
    S = 2
    geo = BatchGeometry.tile(ROBOT.frame_anchors, ROBOT.platform_anchors, S)
    base = make_loop(geo, geo, perturbed(rng, S, 1e-3, 1e-3))
    fields = {f: getattr(base, f) for f in base.__dataclass_fields__}
    fields.update(tension_max=10.0, pretension=5.0)  # far below the ~100 N needed
    out["clipped"] = Problem(BatchClosedLoop(**fields), ys[:21], ad[:21], start(S), np.zeros(6), 5)
    # the plain pairing has rank 5 at the centre: the closed form's pseudo-inverse fallback
    plain = Robot.kntu_cdrpm("plain")
    S = 3
    geo = BatchGeometry.tile(plain.frame_anchors, plain.platform_anchors, S)
    still = np.tile(np.r_[0.0, 0.0, 0.0, 1.0, np.zeros(9)], (31, 1))
    fixed = np.zeros((31, 6))
    control = BatchGeometry(geo.frame_anchors.copy(), geo.platform_anchors.copy())
    control.frame_anchors[1:] += rng.uniform(-1e-3, 1e-3, (S - 1, plain.n_cables, 3))
    out["rank_deficient"] = Problem(
        make_loop(geo, geo, control, robot=plain), still, fixed, still[[0, 0, 0]], np.zeros(6), 3
    )
    return out


def run(problem: Problem) -> dict[str, np.ndarray]:
    """The problem's states, tensions, clips and infeasible counts from :func:`run_batch`."""
    res = run_batch(
        problem.loop,
        problem.desired_states,
        problem.desired_accels,
        problem.y0,
        problem.wrench,
        problem.sample_every,
        backend="numba",
    )
    return {
        "states": res.states,
        "tensions": res.tensions,
        "clips": res.clips,
        "infeasible": res.infeasible,
    }


def write_reference(path: Path = REFERENCE) -> None:
    """Run every problem and store its results in ``path`` (compressed npz)."""
    arrays = {}
    for name, problem in problems().items():
        for key, value in run(problem).items():
            arrays[f"{name}/{key}"] = value
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **arrays)


if __name__ == "__main__":
    write_reference()
