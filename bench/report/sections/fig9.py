"""Fig. 9 redone: the tracking error against the radius of the allowed tolerance sphere (ATS),
frame anchors against platform anchors."""

from __future__ import annotations

from typing import Any

import numpy as np

import bench.report.figures as fg
from bench.report.cells import cell, fmt, num, table
from bench.report.page import Report, Section
from bench.report.paper import ANCHOR_NAMES, CLAIMS
from bench.report.tolerance import (
    ats_entries,
    normalise_curves,
    outside_bracket,
    paper_ats,
    targets,
)
from cdrpm_ref.rotation import Array


def fig9(report: Report) -> Section | None:
    """Error against the ATS radius (Fig. 9), per tolerance study."""
    items = report.inputs.tolerance
    if not items:
        report.absent.append("tolerance studies (Fig. 9, ATS radii)")
        return None
    sec = Section("Fig. 9: error against the ATS radius", "fig9", newpage=True)
    ours = []
    for s in items:
        curves = normalise_curves(s.summary.get("curves"))
        precision = targets(s)
        found = {
            k: v.get("radius_m") for k, v in ats_entries(s).items() if outside_bracket(v) is None
        }
        paper = {k: paper_ats(s, k) for k in ("fixed", "moving")}
        sec.heading(s.id)
        if s.summary.get("description"):
            sec.text(str(s.summary["description"]))
        if curves:
            sec.figure(
                fg.ats(curves, precision, found, paper, f"{s.id}: error against ATS radius"),
                f"Tracking error against ATS radius for {s.id}",
                "Percentile over the random draws of each run's largest position error [m] "
                "and orientation error [rad] against the radius of the tolerance sphere "
                "[m], log-log: frame anchors (fixed, blue) against platform anchors "
                "(moving, orange). Dashed red: the precision to retain; dashed verticals: "
                "the allowed radii found here; dotted: the paper's.",
            )
            if any(c.get("components") for c in curves.values()):
                sec.figure(
                    fg.ats_components(curves, f"{s.id}: error by component"),
                    f"Tracking error by component against ATS radius for {s.id}",
                    "The same errors split into components of position (x, y, z of G in A "
                    "[m]) and orientation (rotation vector components [rad]), per anchor "
                    "set, log-log.",
                )
            ours.append(_fig9_sentence(s.id, curves))
        else:
            sec.missing(f"{s.id}: no curves in its summary.")
        sensitive = s.summary.get("most_sensitive")
        if isinstance(sensitive, dict) and sensitive:
            srows = [
                [
                    cell(ANCHOR_NAMES.get(str(k), str(k))),
                    num(v.get("at_radius_m"), "m", 3),
                    cell(str(v.get("position_component", "—"))),
                    cell(str(v.get("rotation_component", "—"))),
                    cell(str(v.get("binding", "—")), "nowrap"),
                    num(v.get("position_over_target"), "", 3),
                    num(v.get("orientation_over_target"), "", 3),
                ]
                for k, v in sensitive.items()
                if isinstance(v, dict)
            ]
            sec.table(
                table(
                    [
                        "anchors",
                        "at radius",
                        "largest position component",
                        "largest rotation component",
                        "binds first",
                        "position / target",
                        "orientation / target",
                    ],
                    srows,
                    f"{s.id}: which component of the error the tolerances add most, near "
                    "the allowed radius",
                )
            )
            binds = sorted(
                {str(v.get("binding")) for v in sensitive.values() if isinstance(v, dict)}
            )
            rots = sorted(
                {
                    str(v.get("rotation_component"))
                    for v in sensitive.values()
                    if isinstance(v, dict)
                }
            )
            ours.append(
                f"{s.id}: near the allowed radius the {' and '.join(binds)} error binds "
                f"first, through {', '.join(rots)} the most"
            )
    sec.claim(CLAIMS["fig9"], "; ".join(o for o in ours if o) or "no curves to compare.")
    return sec


def _fig9_sentence(sid: str, curves: dict[str, dict[str, Any]]) -> str:
    """How many times the platform anchors' position error is the frame anchors', at the
    middle (in log radius) of the radii both sets share."""
    f, m = curves.get("fixed"), curves.get("moving")
    if not f or not m or "position" not in f or "position" not in m:
        return f"{sid}: curves for {', '.join(curves)}"

    def loglog(curve: dict[str, Any]) -> tuple[Array, Array]:
        r = np.asarray(curve["radius_m"], dtype=float)
        y = np.asarray(curve["position"], dtype=float)
        keep = (r > 0) & (y > 0)
        order = np.argsort(r[keep])
        return np.log(r[keep][order]), np.log(y[keep][order])

    (rf, yf), (rm, ym) = loglog(f), loglog(m)
    if rf.size < 2 or rm.size < 2:
        return f"{sid}: curves for {', '.join(curves)}"
    lo, hi = max(rf[0], rm[0]), min(rf[-1], rm[-1])
    if lo >= hi:
        return f"{sid}: the two anchor sets were swept over disjoint radii"
    mid = 0.5 * (lo + hi)
    ratio = float(np.exp(np.interp(mid, rm, ym) - np.interp(mid, rf, yf)))
    return (
        f"{sid}: at a radius of {fmt(float(np.exp(mid)), 'm', 3)} the platform anchors give "
        f"{fmt(ratio, '', 3)} times the position error of the frame anchors"
    )
