"""IDA against the explicit integrators (DOP853, RK4): accuracy and wall time."""

from __future__ import annotations

import bench.report.figures as fg
from bench.report.cells import cell, fmt, num, table
from bench.report.page import Report, Section
from bench.report.paper import CLAIMS


def integrators(report: Report) -> Section | None:
    """IDA against the explicit integrators: accuracy and time."""
    demo = (report.inputs.demo or {}).get("integrators")
    ida_runs = [
        s
        for s in report.inputs.scenarios
        if s.summary.get("engines", {}).get("reference", {}).get("settings", {}).get("method")
        == "IDA"
    ]
    if not demo and not ida_runs:
        report.absent.append("IDA against explicit integration (reference_demo.json)")
        return None
    sec = Section("Implicit (IDA) against explicit integration", "ida", newpage=True)
    rows = []
    if demo:
        methods = sorted({k.split("_", 1)[0] for k in demo})
        for m in methods:
            rows.append(
                [
                    cell(m),
                    cell(
                        {
                            "IDA": "implicit form, eq. (13), SUNDIALS IDA (BDF)",
                            "DOP853": "explicit form, adaptive Runge-Kutta 8(5,3)",
                            "RK4": "explicit form, fixed-step RK4 at 1 kHz",
                        }.get(m, m)
                    ),
                    num(demo.get(f"{m}_position_error_m"), "m")
                    if m != "DOP853"
                    else cell("baseline"),
                    num(demo.get(f"{m}_orientation_error_rad"), "rad")
                    if m != "DOP853"
                    else cell("baseline"),
                    num(demo.get(f"{m}_wall_time_s"), "s", 3),
                ]
            )
        sec.claim(
            CLAIMS["ida"],
            f"over 5 s of non-symmetric open-loop motion IDA agrees with DOP853 to "
            f"{fmt(demo.get('IDA_position_error_m'), 'm')} and RK4 at 1 kHz to "
            f"{fmt(demo.get('RK4_position_error_m'), 'm')}: the accelerations enter "
            "linearly, so the model has an explicit form and Runge-Kutta integrates it "
            "(docs/cable_dynamics.md).",
        )
        sec.figure(
            fg.integrators(
                methods,
                [demo.get(f"{m}_wall_time_s") for m in methods],
                [demo.get(f"{m}_position_error_m") for m in methods],
                [demo.get(f"{m}_orientation_error_rad") for m in methods],
            ),
            "Accuracy and wall time per integrator",
            "Left: largest difference from DOP853 (rtol 1e-11) over the run, position [m] "
            "and orientation [rad], log scale. Right: wall-clock time [s] of each "
            "integrator on the same 5 s run, one core (reference_demo.json).",
        )
    else:
        sec.missing("reference_demo.json absent: no IDA-against-explicit comparison.")
    sec.table(
        table(
            [
                "method",
                "form",
                "position difference from DOP853",
                "orientation difference",
                "wall time",
            ],
            rows,
            "Same 5 s open-loop run (plain pairing, ρ = 0.007 kg/m, unequal tensions)",
        )
    )
    for s in ida_runs:
        sec.text(f"{s.id} ran the reference engine with IDA.")
    return sec
