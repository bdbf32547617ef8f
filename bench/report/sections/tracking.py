"""The closed loop's tracking errors, every PD scenario and engine, against the paper's
bounds (0.1 mm, 0.05 degree)."""

from __future__ import annotations

import math

import bench.report.figures as fg
from bench.report.cells import cell, fmt, num, table, verdict
from bench.report.load import tracking_errors
from bench.report.page import Report, Section
from bench.report.paper import CLAIMS, PAPER_ORIENTATION_BOUND, PAPER_POSITION_BOUND


def tracking(report: Report) -> Section | None:
    """Closed-loop tracking errors of every PD scenario."""
    items = [s for s in report.inputs.scenarios if s.summary.get("tracking")]
    if not items:
        report.absent.append("closed-loop (PD) runs: tracking errors and snapshots")
        return None
    sec = Section("Closed-loop tracking errors", "tracking", newpage=True)
    worst_p = max(
        m.get("max_tracking_position_error_m", 0.0)
        for s in items
        for m in s.summary["tracking"].values()
    )
    worst_a = max(
        m.get("max_tracking_orientation_error_rad", 0.0)
        for s in items
        for m in s.summary["tracking"].values()
    )
    sec.claim(
        CLAIMS["tracking"],
        f"the largest error over every PD scenario and engine is {fmt(worst_p, 'm')} and "
        f"{fmt(worst_a, 'rad')} ({fmt(math.degrees(worst_a), 'degree')}): "
        + (
            "inside both bounds"
            if worst_p < PAPER_POSITION_BOUND and worst_a < PAPER_ORIENTATION_BOUND
            else "outside a bound"
        )
        + ".",
    )
    for s in items:
        rows = []
        bounds: tuple[float | None, float | None] = (
            PAPER_POSITION_BOUND,
            PAPER_ORIENTATION_BOUND,
        )
        for engine, m in s.summary["tracking"].items():
            if m.get("position_error_bound_m") is not None:
                bounds = (m["position_error_bound_m"], m.get("orientation_error_bound_rad"))
            rows.append(
                [
                    cell(fg.engine_label(engine)),
                    num(m.get("max_tracking_position_error_m"), "m"),
                    num(m.get("max_tracking_orientation_error_rad"), "rad"),
                    num(m.get("peak_tension_N"), "N", 4),
                    num(s.summary.get("engines", {}).get(engine, {}).get("clips")),
                    verdict(m.get("passed")),
                ]
            )
        sec.heading(s.id)
        scenario = s.scenario
        errors = {}
        if scenario is not None:
            for name, run in s.runs().items():
                e = tracking_errors(scenario, run)
                if e is not None:
                    errors[name] = e
        if errors:
            sec.figure(
                fg.tracking(errors, bounds, f"{s.id}: tracking error, every engine"),
                f"Tracking errors of {s.id} against time, log scale",
                "Distance of G from its desired position [m] and angle between the "
                "platform's orientation and the desired one [rad] against time [s], log "
                "scale; dashed red: the bounds (the paper's 0.1 mm and 0.05 degree).",
            )
        else:
            sec.missing(
                f"{s.id}: the engine tables or the unchanged scenario file are missing; "
                "only the stored maxima are shown."
            )
        sec.table(
            table(
                [
                    "engine",
                    "max position error",
                    "max orientation error",
                    "peak tension",
                    "clips",
                    "verdict",
                ],
                rows,
            )
        )
    return sec
