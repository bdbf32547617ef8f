"""Pulleys: what ignoring a robot's swivelling pulleys costs, from the stored studies.

Reads each ``kind = "pulleys"`` run's ``summary.json`` (the length differences, the pose
errors of a controller that ignores the pulleys, the workspace fractions of both models);
computes nothing but maxima over the cables. Tables only.
"""

from __future__ import annotations

from typing import Any

from bench.report.cells import cell, fmt, num, table
from bench.report.load import ScenarioResults
from bench.report.page import Report, Section


def _complete(s: ScenarioResults) -> bool:
    """A pulleys summary holding the three measurements."""
    return all(isinstance(s.summary.get(k), dict) for k in ("lengths", "pose_error", "workspace"))


def _radius(summary: dict[str, Any]) -> str:
    """The pulley radius, or the range of the radii [m]."""
    low, high = summary.get("pulley_radius_m", [None, None])
    return fmt(low, "m", 3) if low == high else f"{fmt(low, 'm', 3)} – {fmt(high, 'm', 3)}"


def _workspace(summary: dict[str, Any]) -> str:
    """Per criterion: the grid's fraction inside with the pulleys, without, and the changes."""
    parts = []
    for name, c in summary["workspace"].get("criteria", {}).items():
        parts.append(
            f"{name} {fmt(c.get('pulley_fraction'), '', 3)} vs "
            f"{fmt(c.get('point_fraction'), '', 3)} (+{c.get('only_pulley')} / "
            f"−{c.get('only_point')})"
        )
    return "; ".join(parts)


def pulleys(report: Report) -> Section | None:
    """The pulley studies: one row per study (robot, radius, length difference, pose errors
    against the paper's targets, workspace change) and what the checks measured."""
    items = [s for s in report.inputs.pulleys if _complete(s)]
    if not items:
        report.absent.append("pulleys (no pulley study run)")
        return None
    targets = items[0].summary.get("targets", {})
    sec = Section("Pulleys", "pulleys")
    sec.text(
        "What ignoring the pulleys costs. The pulley model counts each cable from its "
        "pulley's fixed location F, wrap included; the point model is the same robot on "
        "straight cables from F. Lengths: pulley minus point model along the trajectory, "
        "largest over the cables and samples, raw and homed (less the difference at the home "
        "pose, which an encoder zeroed there absorbs). Pose error: the robot with pulleys "
        "driven to the point model's lengths of each desired pose (homed: plus the home "
        "offset), its pose by forward kinematics over the pulleys (least squares: the "
        "mismatch is the length the cables must stretch by), set beside the paper's targets "
        f"{fmt(targets.get('position_m'), 'm')} and {fmt(targets.get('orientation_rad'), 'rad')}"
        " (0.015 mm and 0.005°). Workspace: the fraction of the grid inside by the LP method, "
        "with the pulleys against without (+ poses only the pulley model holds, − only the "
        "point model)."
    )
    rows = []
    for s in items:
        summary = s.summary
        lengths, pose = summary["lengths"], summary["pose_error"]
        raw, homed = pose.get("raw", {}), pose.get("homed", {})
        rows.append(
            [
                cell(f"{summary.get('robot', s.id)} ({s.id})"),
                cell(_radius(summary)),
                num(max(lengths.get("max_m", [float("nan")])), "m"),
                num(max(lengths.get("homed_max_m", [float("nan")])), "m"),
                num(raw.get("position_m"), "m"),
                num(raw.get("orientation_rad"), "rad"),
                num(homed.get("position_m"), "m"),
                num(homed.get("orientation_rad"), "rad"),
                cell("yes" if homed.get("meets_targets") else "no"),
                cell(_workspace(summary)),
            ]
        )
    sec.table(
        table(
            [
                "study",
                "pulley radius",
                "ΔL max",
                "ΔL homed",
                "raw position",
                "raw angle",
                "homed position",
                "homed angle",
                "homed within targets",
                "workspace: pulleys vs point (fractions)",
            ],
            rows,
            "Per study: the largest length difference, the pose error of a controller that "
            "ignores the pulleys (raw and homed), and the workspace fractions of the grid.",
        )
    )
    checks = []
    for s in items:
        pose = s.summary["pose_error"]
        checks.append(
            [
                cell(s.id),
                cell(str(pose.get("poses"))),
                num(pose.get("raw", {}).get("mismatch_m"), "m"),
                num(pose.get("homed", {}).get("mismatch_m"), "m"),
                num(max(pose[v].get("gradient", float("nan")) for v in ("raw", "homed"))),
                num(max(pose[v].get("round_trip_m", float("nan")) for v in ("raw", "homed")), "m"),
            ]
        )
    sec.table(
        table(
            ["study", "poses", "mismatch raw", "mismatch homed", "|Jᵀr| relative", "round trip"],
            checks,
            "The solves: the largest length mismatch at the pose found (the commanded lengths "
            "of more than six cables fit no pose exactly), the normal equations' residual "
            "|Jᵀr|max / (|J|max |r|) at it, and the round trip (forward kinematics of the "
            "pulley model's own lengths at the desired pose, from the pose found, against the "
            "desired pose).",
        )
    )
    orientation_rows = []
    for s in items:
        ws = s.summary["workspace"]
        criteria = ws.get("criteria", {})
        names = list(criteria)
        first = criteria[names[0]].get("by_orientation", []) if names else []
        for k, entry in enumerate(first):
            rv = ", ".join(fmt(x, "", 3) for x in entry.get("rotation_vector_rad", []))
            cells = [cell(s.id), cell(f"({rv}) rad")]
            for name in names:
                o = criteria[name]["by_orientation"][k]
                cells.append(
                    cell(
                        f"{name} {fmt(o.get('pulley_fraction'), '', 3)} vs "
                        f"{fmt(o.get('point_fraction'), '', 3)}"
                    )
                )
            orientation_rows.append(cells)
    if orientation_rows:
        width = max(len(r) for r in orientation_rows)
        sec.table(
            table(
                ["study", "orientation", *["pulleys vs point"] * (width - 2)],
                [r + [cell("")] * (width - len(r)) for r in orientation_rows],
                "The workspace fractions per orientation of the grid (rotation vector B → A). "
                "Poses of rank < 6 (out of every workspace) per study, pulley / point model: "
                + "; ".join(
                    f"{s.id} {s.summary['workspace'].get('rank_deficient', {}).get('pulley')}"
                    f" / {s.summary['workspace'].get('rank_deficient', {}).get('point')}"
                    for s in items
                )
                + ".",
            )
        )
    return sec
