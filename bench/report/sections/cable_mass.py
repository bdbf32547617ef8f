"""The cable-mass effect: the reference at rho against the reference at rho = 0."""

from __future__ import annotations

import bench.report.figures as fg
from bench.report.cells import cell, fmt, num, table
from bench.report.page import Report, Section
from bench.report.paper import CLAIMS


def cable_mass(report: Report) -> Section | None:
    """The cable-mass effect: reference at rho against rho = 0."""
    items = [s for s in report.inputs.scenarios if s.summary.get("cable_mass_effect")]
    demo = report.inputs.demo or {}
    pairings = [k for k, v in demo.items() if isinstance(v, dict) and "period_rho_0.007_s" in v]
    if not items and not pairings:
        report.absent.append("cable-mass effect (no run with a massless reference)")
        return None
    sec = Section("Cable-mass effect", "mass")
    rows = []
    for s in items:
        e = s.summary["cable_mass_effect"]
        rows.append(
            [
                cell(s.id),
                num(s.summary.get("robot", {}).get("cable_density_kg_m"), "kg/m", 3),
                num(e.get("max_position_error_m"), "m"),
                num(e.get("max_orientation_error_rad"), "rad"),
                num(e.get("compared_until_s"), "s", 3),
            ]
        )
    lengthening = []
    for p in pairings:
        d = demo[p]
        if d.get("period_exact_s"):
            rel = d["period_rho_0.007_s"] / d["period_exact_s"] - 1.0
            lengthening.append(f"{p} {fmt(100 * rel, '%', 3)}")
    sec.claim(
        CLAIMS["mass"],
        "massless engines (MuJoCo, Pinocchio) are compared with the reference at ρ = 0, and "
        "the difference the cables' mass makes is reported here, not as an error"
        + (
            f"; it lengthens the free-vibration period by {', '.join(lengthening)}"
            if lengthening
            else ""
        )
        + ". On the crossed pairing the two runs part once the unstable rotation has grown, "
        "so its whole-run figure is large.",
    )
    if items:
        labels = [s.id for s in items]
        sec.figure(
            fg.bars(
                labels,
                {
                    "position [m]": [
                        s.summary["cable_mass_effect"].get("max_position_error_m", float("nan"))
                        for s in items
                    ],
                    "orientation [rad]": [
                        s.summary["cable_mass_effect"].get(
                            "max_orientation_error_rad", float("nan")
                        )
                        for s in items
                    ],
                },
                "largest difference, reference at ρ against ρ = 0 [m or rad]",
                "Cable-mass effect over each whole run",
            ),
            "Cable-mass effect per scenario, log scale",
            "Largest difference over the whole run between the reference with cable mass and "
            "without, position [m] and orientation [rad], log scale.",
        )
    sec.table(
        table(
            [
                "scenario",
                "cable density",
                "max position difference",
                "max orientation difference",
                "over t ≤",
            ],
            rows,
        )
    )
    return sec
