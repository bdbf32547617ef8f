"""The verdict table: a verdict per scenario, then every comparison with its tolerance."""

from __future__ import annotations

from typing import Any

import bench.report.figures as fg
from bench.report.cells import cell, fmt, num, table, verdict
from bench.report.page import Report
from bench.report.paper import ANCHOR_NAMES
from bench.report.tolerance import ats_entries, outside_bracket, paper_ats


def _calibration_rows(summary: dict[str, Any]) -> list[Any]:
    """A simulated calibration's checks: the errors against the truth in reported standard
    deviations, the identified controller's induced error against the nominal one's on each
    engine, and MuJoCo against the reference."""
    truth = summary.get("calibration", {}).get("truth")
    validation = summary.get("validation")
    if not truth or not validation:
        return []
    rows: list[Any] = [
        [
            cell("largest error of an identified coordinate, in reported std"),
            num(truth.get("max_error_in_std"), "", 3),
            cell("—"),
            cell(f"≤ {fmt(truth.get('z_bound'), '', 2)}", "num"),
            cell("all", "nowrap"),
            verdict(truth.get("within_bound")),
        ]
    ]
    for engine, runs in validation.get("engines", {}).items():
        ident, nominal = runs.get("identified", {}), runs.get("nominal", {})
        rows.append(
            [
                cell(f"induced error, identified anchors, {fg.engine_label(engine)}"),
                num(ident.get("induced_position_m"), "m"),
                num(ident.get("induced_orientation_rad"), "rad"),
                cell(
                    f"< nominal's {fmt(nominal.get('induced_position_m'), 'm')}, "
                    f"{fmt(nominal.get('induced_orientation_rad'), 'rad')}",
                    "num",
                ),
                cell("all", "nowrap"),
                verdict(
                    ident.get("induced_position_m", 1.0) < nominal.get("induced_position_m", 0.0)
                    and ident.get("induced_orientation_rad", 1.0)
                    < nominal.get("induced_orientation_rad", 0.0)
                ),
            ]
        )
    if len(validation.get("engines", {})) > 1:
        rows.append(
            [
                cell("MuJoCo vs reference, induced errors"),
                num(validation.get("mujoco_vs_reference"), "m"),
                cell("—"),
                cell(fmt(validation.get("agreement_tolerance"), "m", 1), "num"),
                cell("all", "nowrap"),
                verdict(validation.get("agree")),
            ]
        )
    return rows


def verdicts(report: Report) -> tuple[dict[str, Any], dict[str, Any], str]:
    """Per-scenario verdicts, then every comparison with its tolerance, by scenario."""
    overall: list[Any] = []
    rows: list[Any] = []
    for s in report.all_results():
        overall.append([cell(s.id, "nowrap"), cell(s.kind), verdict(s.passed)])
        rows.append({"group": f"{s.id} ({s.kind})"})
        for name, c in s.summary.get("comparisons", {}).items():
            check = name.replace("_vs_", " vs ").replace("_", " ")
            if c.get("what"):
                check += f": {c['what']}"
            if c.get("against") == "reference_massless":
                check += " (ρ = 0)"
            elif c.get("against") not in (None, "reference"):
                check += f" ({c['against']})"
            if "error" in c and "max_position_error_m" not in c:
                rows.append(
                    [
                        cell(check),
                        cell(f"not compared: {c['error']}"),
                        cell("—"),
                        cell("—"),
                        cell("—"),
                        verdict(c.get("passed")),
                    ]
                )
                continue
            until = c.get("compared_until_s")
            rows.append(
                [
                    cell(check),
                    num(c.get("max_position_error_m"), "m"),
                    num(c.get("max_orientation_error_rad"), "rad"),
                    cell(
                        f"{fmt(c.get('position_tolerance_m'), 'm', 1)}, "
                        f"{fmt(c.get('orientation_tolerance_rad'), 'rad', 1)}",
                        "num",
                    ),
                    cell(f"t ≤ {fmt(until, 's', 3)}" if until is not None else "all", "nowrap"),
                    verdict(c.get("passed")),
                ]
            )
        for engine, m in s.summary.get("tracking", {}).items():
            if "passed" not in m:
                continue
            rows.append(
                [
                    cell(f"tracking, {fg.engine_label(engine)}"),
                    num(m.get("max_tracking_position_error_m"), "m"),
                    num(m.get("max_tracking_orientation_error_rad"), "rad"),
                    cell(
                        f"{fmt(m.get('position_error_bound_m'), 'm')}, "
                        f"{fmt(m.get('orientation_error_bound_rad'), 'rad')}",
                        "num",
                    ),
                    cell("all", "nowrap"),
                    verdict(m["passed"]),
                ]
            )
        for engine, info in s.summary.get("engines", {}).items():
            if info.get("error"):
                rows.append(
                    [
                        cell(f"engine run, {fg.engine_label(engine)}"),
                        cell(str(info["error"])),
                        cell("—"),
                        cell("runs to the end"),
                        cell("—"),
                        verdict(False),
                    ]
                )
        if s.kind == "tolerance":
            for which, entry in ats_entries(s).items():
                limit = outside_bracket(entry)
                shown = num(entry.get("radius_m"), "m", 3) if limit is None else cell(limit, "num")
                rows.append(
                    [
                        cell(f"ATS radius, {ANCHOR_NAMES.get(which, which)}"),
                        shown,
                        cell("—"),
                        cell(f"paper: {fmt(paper_ats(s, which), 'm')}", "num"),
                        cell("—"),
                        verdict(None),
                    ]
                )
        if s.kind == "calibration":
            rows += _calibration_rows(s.summary)
        for criterion, a in s.summary.get("agreement", {}).items():
            rows.append(
                [
                    cell(f"capacity margin vs LP, {criterion}"),
                    cell(f"{a.get('disagree')} of {a.get('poses')} poses differ", "num"),
                    cell("—"),
                    cell(f"outside ±{fmt(a.get('band'), 'N')}", "num"),
                    cell("all poses", "nowrap"),
                    verdict(a.get("disagree") == 0),
                ]
            )
        if isinstance(rows[-1], dict):
            rows.pop()
    total = len(overall)
    failed = sum(1 for row in overall if row[2]["text"] == "FAIL")
    line = (
        f"{total} scenario{'s' * (total != 1)}, {failed} failing."
        if total
        else "No scenario results were given."
    )
    return (
        table(["scenario", "kind", "verdict"], overall, "Scenarios"),
        table(
            ["check", "position", "orientation", "tolerance", "samples", "verdict"],
            rows,
            "Every comparison: the largest difference from the reference over the compared "
            "samples (massless engines against the reference at ρ = 0), and the closed "
            "loop's largest tracking errors against their bounds",
        ),
        line,
    )
