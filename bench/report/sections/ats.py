"""The ATS radii found by each tolerance study, against the paper's r_ATS = 12 mm and
s_ATS = 3 mm."""

from __future__ import annotations

from bench.report.cells import cell, fmt, num, table
from bench.report.page import Report, Section
from bench.report.paper import ANCHOR_NAMES, CLAIMS, PAPER_SENSITIVITY
from bench.report.tolerance import ats_entries, outside_bracket, paper_ats


def ats_radii(report: Report) -> Section | None:
    """The largest radius per anchor set whose error stays under both targets [m]; ``None``
    without tolerance studies (the Fig. 9 section names them as absent)."""
    items = report.inputs.tolerance
    if not items:
        return None
    radii_sec = Section("ATS radii found", "ats")
    rows = []
    for s in items:
        paper = {k: paper_ats(s, k) for k in ("fixed", "moving")}
        for which, entry in ats_entries(s).items():
            pr = paper.get(which)
            r = entry.get("radius_m")
            limit = outside_bracket(entry)
            shown = num(r, "m", 3) if limit is None else cell(f"{limit} (outside the radii)")
            rows.append(
                [
                    cell(s.id),
                    cell(ANCHOR_NAMES.get(which, which)),
                    shown,
                    num(pr, "m", 3),
                    num(r / pr if pr and r else None, "", 3),
                ]
            )
        ratio = s.summary.get("sensitivity_ratio")
        if ratio is not None:
            rows.append(
                [
                    cell(s.id),
                    cell("sensitivity ratio r_ATS / s_ATS"),
                    num(ratio, "", 3),
                    num(PAPER_SENSITIVITY, "", 3),
                    num(ratio / PAPER_SENSITIVITY, "", 3),
                ]
            )
    ratios = [s.summary.get("sensitivity_ratio") for s in items]
    radii_text = []
    for s in items:
        parts = []
        for which, entry in ats_entries(s).items():
            label = {"fixed": "r_ATS", "moving": "s_ATS"}.get(which, which)
            limit = outside_bracket(entry)
            if limit is None:
                parts.append(f"{label} = {fmt(entry.get('radius_m'), 'm', 3)}")
            else:
                parts.append(f"{label} {limit}")
        if parts:
            radii_text.append(f"{s.id}: " + ", ".join(parts))
    radii_sec.claim(
        CLAIMS["ats"],
        ("; ".join(radii_text) if radii_text else "no radius in the summaries")
        + (
            f"; sensitivity ratio {', '.join(fmt(r, '', 3) for r in ratios if r is not None)}"
            if any(r is not None for r in ratios)
            else ""
        )
        + ".",
    )
    radii_sec.table(
        table(
            ["study", "anchors", "allowed radius (ours)", "paper", "ours / paper"],
            rows,
            "Largest radius whose error percentile stays under both targets",
        )
    )
    if not rows:
        radii_sec.missing("The tolerance summaries give no radius.")
    return radii_sec
