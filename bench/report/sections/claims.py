"""The report's first section: every checkable claim of the paper with its status and evidence.

The claims and their status rules are data (:data:`bench.report.claims_table.CLAIMS`); this
module applies the rules to the stored results, lays the verdicts out as one table, counts
them, and draws the two cable pairings the bench compares (the paper names none), from the
preset's geometry (``cdrpm_ref.rigid.robot``: anchors only, no dynamics).
"""

from __future__ import annotations

from collections import Counter

import numpy as np

import bench.report.figures as fg
from bench.report.cells import cell, table
from bench.report.claim_rules import startup_transient
from bench.report.claims_table import (
    CLAIMS,
    NOT_REPRODUCED,
    NOT_TESTABLE,
    NOT_TESTED,
    PARTLY,
    REFUTED,
    REPRODUCED,
    STATUSES,
    Verdict,
)
from bench.report.page import Report, Section
from cdrpm_ref.rigid.robot import PAIRINGS, Robot

#: CSS class of each status cell.
STATUS_CLASS = {
    REPRODUCED: "pass",
    REFUTED: "fail",
    PARTLY: "info",
    NOT_REPRODUCED: "info",
    NOT_TESTABLE: "info",
    NOT_TESTED: "info",
}


def pairing_figure() -> str:
    """Both pairings of the preset, each in a full view and a view of the platform's
    neighbourhood: frame and platform vertices and the eight cables (the platform at the
    centre, level), as an SVG data URI. Axes in m, in the fixed frame A."""
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    fig = fg.plt.figure(figsize=(7.6, 7.0))
    names = list(PAIRINGS)
    for row, name in enumerate(names):
        robot = Robot.kntu_cdrpm(name)
        a = np.asarray(robot.frame_anchors)
        b = np.asarray(robot.platform_anchors)
        for col, half in enumerate((2.1, 0.35)):
            ax = fig.add_subplot(len(names), 2, 2 * row + col + 1, projection="3d")
            if col == 0:
                edges = _cube_edges(a)
                ax.add_collection3d(Line3DCollection(edges, colors="#9aa3ad", linewidths=0.6))
                ax.scatter(*a.T, s=8, color="#5b6570")
            ax.add_collection3d(Line3DCollection(_cube_edges(b), colors="#1d232b", linewidths=1))
            ax.scatter(*b.T, s=8, color="#1d232b")
            for i in range(a.shape[0]):
                colour = "#d62728" if a[i, 2] > 0 else "#1f77b4"
                segment = _clipped(a[i], b[i], half)
                if segment is not None:
                    ax.plot(*segment.T, color=colour, linewidth=1.1)
                if col == 1:
                    ax.text(*b[i], f"B{i + 1}", fontsize=6)
                else:
                    ax.text(*a[i], f"A{i + 1}", fontsize=6)
            ax.set_xlim(-half, half)
            ax.set_ylim(-half, half)
            ax.set_zlim(-half, half)
            ax.set_box_aspect((1, 1, 1))
            ax.set_xlabel("x [m]", labelpad=-4)
            ax.set_ylabel("y [m]", labelpad=-4)
            ax.set_zlabel("z [m]", labelpad=-4)
            ax.tick_params(labelsize=6, pad=-2)
            sign = PAIRINGS[name]
            rule = "(sx, sy, sz) → (" + ", ".join(
                f"{'' if f > 0 else '−'}s{c}" for f, c in zip(sign, "xyz", strict=True)
            )
            view = "whole frame" if col == 0 else "near the platform"
            ax.set_title(f"{name}: {rule}), {view}", fontsize=8)
            ax.view_init(elev=14, azim=-58)
    fig.tight_layout()
    return fg.to_uri(fig)


def _clipped(p: np.ndarray, q: np.ndarray, half: float) -> np.ndarray | None:
    """The part of the segment p -> q [m] inside the cube of half size ``half`` about the
    origin, as a (2, 3) array, or None (matplotlib's 3-D axes do not clip lines)."""
    lo, hi = 0.0, 1.0
    d = q - p
    for k in range(3):
        if abs(d[k]) < 1e-15:
            if abs(p[k]) > half:
                return None
            continue
        t0, t1 = sorted(((-half - p[k]) / d[k], (half - p[k]) / d[k]))
        lo, hi = max(lo, t0), min(hi, t1)
    if lo >= hi:
        return None
    return np.stack([p + lo * d, p + hi * d])


def _cube_edges(vertices: np.ndarray) -> list[np.ndarray]:
    """The 12 edges of a box given its 8 vertices: pairs differing in one coordinate's sign."""
    signs = np.sign(vertices)
    return [
        np.stack([vertices[i], vertices[j]])
        for i in range(len(vertices))
        for j in range(i + 1, len(vertices))
        if int(np.sum(signs[i] != signs[j])) == 1
    ]


def verdicts(report: Report) -> list[tuple[str, Verdict]]:
    """Each claim's key and verdict, in the table's order."""
    return [(c.key, c.decide(report.inputs)) for c in CLAIMS]


def claims(report: Report) -> Section:
    """The "Paper claims" section: one row per claim, then the drawing of the pairings."""
    sec = Section("Paper claims", "claims", newpage=True)
    rows = []
    counts: Counter[str] = Counter()
    for k, (claim, (_, v)) in enumerate(zip(CLAIMS, verdicts(report), strict=True), start=1):
        assert v.status in STATUSES, (claim.key, v.status)
        counts[v.status] += 1
        rows.append(
            [
                cell(f"C{k}", "key"),
                cell(v.status, STATUS_CLASS[v.status]),
                cell(f"{claim.where}: {claim.paper}"),
                cell(v.evidence),
                cell(f"{claim.rule}. Read from: {claim.evidence}"),
            ]
        )
    tally = ", ".join(f"{counts[s]} {s}" for s in STATUSES if counts[s])
    sec.text(
        f"{len(rows)} claims of the paper, each with its status ({tally}) and the evidence "
        "that decides it: a figure read from the stored results named in the last column "
        "(a scenario's summary.json, reference_demo.json), or the test that decides it, by "
        "its pytest id. The rule that turns the figure into the status is printed beside it. "
        "'not testable' means the paper lacks what a check needs, or these results lack the "
        "figure; 'not tested' that a check is possible but no stored run makes it (the reason "
        "is given); 'not reproduced' that the bench misses the paper's figure while unknowns "
        "the paper leaves open scale it. The equations' implementations are indexed in "
        "docs/equations.md."
    )
    sec.table(
        table(
            ["#", "status", "the paper says", "this bench measures", "rule; read from"],
            rows,
            "The paper's claims and the bench's verdicts",
            cls="claims",
        )
    )
    transient = startup_transient(report.inputs)
    if transient:
        sec.text(transient)
    sec.figure(
        pairing_figure(),
        "The two cable pairings of the preset: frame and platform vertices and the cables",
        "Cable i runs from frame vertex A_i at signs (sx, sy, sz) times the half sizes (1, 2, "
        "1) m to platform vertex B_i. Crossed (the preset, top): B_i at (sx, sy, −sz) times "
        "0.1 m, so cables from the top of the frame (red) reach the platform's bottom and "
        "those from its bottom (blue) its top, rank 6 at the centre. Plain (bottom): B_i at "
        "(sx, sy, sz) times 0.1 m, rank 5. Left: the whole frame; right: the platform's "
        "neighbourhood, 0.35 m about the centre.",
    )
    return sec
