"""The reference model's demo: the paper's open-loop checks on the preset, printed and saved.

Run ``python -m bench.runner.demo [--out DIR]``; writes ``DIR/reference_demo.json``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from cdrpm_ref import Model, Robot, simulate
from cdrpm_ref.rigid.analysis import measured_period
from cdrpm_ref.rigid.dynamics import make_state
from cdrpm_ref.rigid.stiffness import (
    modes,
    vertical_equilibrium,
    vertical_period,
    vertical_stiffness,
)
from cdrpm_ref.rotation import orientation_error
from cdrpm_ref.sag.statics import forces_at_tensions

TAU = np.full(8, 100.0)
REST = make_state(np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3), np.zeros(3))


def pairing_figures(pairing: str) -> dict[str, float | bool | int]:
    """Static and free-vibration figures of one pairing at 100 N per cable."""
    massless = Model(Robot.kntu_cdrpm(pairing, cable_density=0.0))
    heavy = Model(Robot.kntu_cdrpm(pairing))
    z0 = vertical_equilibrium(massless, TAU)
    kzz = vertical_stiffness(massless, z0, TAU)
    exact, z_turn = vertical_period(massless, TAU)
    t = np.arange(0.0, 2.2 * exact, 1e-4)
    measured = measured_period(t, simulate(massless, REST, t, TAU).y[:, 9])
    heavy_period = measured_period(t, simulate(heavy, REST, t, TAU).y[:, 9])
    ev = modes(massless, np.array([0, 0, z0]), np.array([1.0, 0, 0, 0]), TAU).eigenvalues
    rank = int(np.linalg.matrix_rank(massless.robot.jacobian(np.zeros(3), np.eye(3)), tol=1e-9))
    return {
        "jacobian_rank_at_centre": rank,
        "z0_m": z0,
        "kzz_N_per_m": kzz,
        "period_exact_s": exact,
        "period_linear_s": float(2 * np.pi * np.sqrt(massless.robot.mass / kzz)),
        "period_measured_s": measured,
        "period_rho_0.007_s": heavy_period,
        "turning_point_m": z_turn,
        "smallest_eigenvalue_per_s2": float(np.min(ev.real)),
        "stable_under_constant_tensions": bool(np.all(ev.real > 0)),
    }


def integrator_figures() -> dict[str, float]:
    """IDA against DOP853 and RK4 on a 5 s non-symmetric open-loop case (plain, rho=0.007)."""
    model = Model(Robot.kntu_cdrpm("plain"))
    tau = np.array([100, 120, 90, 110, 105, 95, 115, 85.0])
    t = np.linspace(0.0, 5.0, 501)
    runs = {
        "DOP853": simulate(model, REST, t, tau, method="DOP853", rtol=1e-11, atol=1e-13),
        "IDA": simulate(model, REST, t, tau, method="IDA", rtol=1e-10, atol=1e-12),
        "RK4": simulate(model, REST, t, tau, method="RK4", dt=1e-3),
    }
    out: dict[str, float] = {}
    ref = runs["DOP853"]
    for name, run in runs.items():
        out[f"{name}_wall_time_s"] = run.stats["wall_time_s"]
        if name != "DOP853":
            out[f"{name}_position_error_m"] = float(np.max(np.abs(run.y[:, :3] - ref.y[:, :3])))
            out[f"{name}_orientation_error_rad"] = max(
                orientation_error(a, b) for a, b in zip(run.y[:, 3:7], ref.y[:, 3:7], strict=True)
            )
    return out


#: EA of the catenary cables [N] for the cable-weight figures (``docs/catenary.md``).
CATENARY_EA = 1e5


def cable_weight_figures() -> dict[str, float | list[float]]:
    """What the cables' weight, which the paper neglects, adds to the platform's load: the
    preset at the centre with 100 N at every drive, each cable a catenary (rho = 0.007 kg/m,
    EA = 1e5 N, g = 9.81 m/s^2), against the weightless chord forces; forces in N, in A."""
    robot = Robot.kntu_cdrpm()
    wrench, statics = forces_at_tensions(robot, np.zeros(3), np.eye(3), TAU, CATENARY_EA)
    geo = robot.geometry(np.zeros(3), np.eye(3))
    extra = statics.force_b - (-TAU[:, None] * geo.u)
    return {
        "downward_load_per_cable_N": [float(-f) for f in extra[:, 2]],
        "sideways_load_per_cable_N": [float(np.hypot(f[0], f[1])) for f in extra],
        "total_downward_load_N": float(-wrench[2]),
        "cables_weight_N": float(robot.cable_density * 9.81 * statics.unstretched_lengths.sum()),
        "platform_weight_N": float(robot.mass * 9.81),
        "tension_N": float(TAU[0]),
    }


def main(argv: list[str] | None = None) -> int:
    """Print and save the demo figures."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=Path, default=Path("reports"))
    args = parser.parse_args(argv)
    start = time.perf_counter()
    figures: dict[str, object] = {p: pairing_figures(p) for p in ("crossed", "plain")}
    figures["integrators"] = integrator_figures()
    figures["cable_weight"] = cable_weight_figures()
    figures["wall_time_s"] = time.perf_counter() - start
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "reference_demo.json"
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(figures, indent=2) + "\n")
    tmp.replace(path)
    print(json.dumps(figures, indent=2))
    print(f"written {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
