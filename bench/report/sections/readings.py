"""The readings of the tolerance study (kind ``tolerance_readings``): r_ATS, s_ATS and their
ratio per reading of the paper's unknowns, against the paper's 12 mm, 3 mm and 4.

Reads the stored summary only (its ``readings`` rows, as in ``readings.csv``)."""

from __future__ import annotations

import math
from typing import Any

from bench.report import figures as fg
from bench.report.cells import cell, fmt, num, table
from bench.report.page import Report, Section

#: A ratio that differs from its mode's first reading by more than this factor "moves" it.
MOVES = 1.5


def _radii_figure(rows: list[dict[str, Any]], paper: dict[str, float]) -> str:
    """Log-log r_ATS against s_ATS for every reading, the paper's point marked."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    modes = sorted({str(r["mode"]) for r in rows})
    for mode, marker in zip(modes, "osd^v", strict=False):
        pts = [(r["s_ats_m"], r["r_ats_m"]) for r in rows if r["mode"] == mode]
        pts = [p for p in pts if p[0] and p[1]]
        if pts:
            ax.scatter([p[0] for p in pts], [p[1] for p in pts], marker=marker, label=mode, s=22)
    ax.scatter([paper["s_ats_m"]], [paper["r_ats_m"]], marker="*", s=160, color="#b22222",
               label="paper (3 mm, 12 mm)")  # fmt: skip
    lo = min([paper["s_ats_m"]] + [r["s_ats_m"] for r in rows if r["s_ats_m"]]) / 2
    hi = max([paper["r_ats_m"]] + [r["r_ats_m"] for r in rows if r["r_ats_m"]]) * 2
    for ratio, style in ((1.0, ":"), (paper["ratio"], "--")):
        ax.plot([lo, hi], [lo * ratio, hi * ratio], color="0.5", lw=0.8, ls=style,
                label=f"r / s = {ratio:g}")  # fmt: skip
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlim(lo, hi)
    ax.set_ylim(lo, hi)
    ax.set_xlabel("s_ATS, platform anchors [m]")
    ax.set_ylabel("r_ATS, frame anchors [m]")
    ax.legend(fontsize=8)
    ax.grid(True, which="major", lw=0.3)
    return fg.to_uri(fig)


def conclusion(rows: list[dict[str, Any]]) -> str:
    """A sentence from the numbers: the readings nearest the paper, and which move the ratio
    against the first reading of their mode by more than :data:`MOVES`."""
    done = [r for r in rows if r["distance_decades"] is not None]
    if not done:
        return "No reading gave both radii."
    near = sorted(done, key=lambda r: r["distance_decades"])[:3]
    first: dict[str, dict[str, Any]] = {}
    for r in done:
        first.setdefault(str(r["mode"]), r)
    moved = []
    for r in done:
        base = first[str(r["mode"])]
        if r is base or not r["ratio"] or not base["ratio"]:
            continue
        if abs(math.log(r["ratio"] / base["ratio"])) > math.log(MOVES):
            moved.append(f"{r['reading']} ({fmt(r['ratio'], '', 3)})")
    text = (
        "Nearest the paper: "
        + "; ".join(
            f"{r['reading']} (r {fmt(r['r_ats_m'], 'm', 2)}, s {fmt(r['s_ats_m'], 'm', 2)}, "
            f"ratio {fmt(r['ratio'], '', 2)}, {r['distance_decades']:.2f} decades)"
            for r in near
        )
        + ". "
    )
    reproduced = [r for r in done if r["distance_decades"] < math.log10(1.5)]
    text += (
        "No reading reproduces both radii to within a factor 1.5. "
        if not reproduced
        else f"{len(reproduced)} reading(s) give both radii within a factor 1.5 of the paper. "
    )
    text += (
        f"Readings that move the ratio by more than a factor {MOVES:g} from their mode's first "
        "reading: " + ("; ".join(moved) if moved else "none") + "."
    )
    return text


def readings_section(report: Report) -> Section | None:
    """The readings table and figure; None without a readings study."""
    items = [s for s in report.all_results() if s.kind == "tolerance_readings"]
    if not items:
        return None
    s = items[0]
    summary = s.summary
    rows: list[dict[str, Any]] = summary.get("readings", [])
    sec = Section("Readings of the tolerance study", "readings")
    paper = summary.get("paper", {"r_ats_m": 0.012, "s_ats_m": 0.003, "ratio": 4.0})
    pairings = summary.get("pairings", {})
    sec.claim(
        "r_ATS = 12 mm and s_ATS = 3 mm: four times more sensitive to the platform points",
        conclusion(rows),
    )
    sec.text(
        f"{len(rows)} readings, {summary.get('samples')} draws per radius, radii "
        f"{fmt(min(summary.get('radii_fixed_m', [0])), 'm')} to "
        f"{fmt(max(summary.get('radii_fixed_m', [0])), 'm')} by decades and "
        f"{summary.get('bisections')} bisections, {fmt(summary.get('duration_s'), 's')} runs; "
        f"study wall time {fmt(summary.get('study_wall_time_s'), 's', 3)}. Distance: "
        f"{summary.get('distance')}. Pairings: of {pairings.get('count')} assignments, "
        f"{pairings.get('rank_6')} have rank 6 at the centre and {pairings.get('held')} also "
        f"hold the platform with tensions within the limits; screen: {pairings.get('screen')}."
    )
    out = []
    for r in rows:

        def bind(which: str, row: dict[str, Any] = r) -> str:
            b = row.get(f"binding_{which}") or "-"
            return f"{b[:3]} {row.get(f'direction_{which}') or ''}".strip()

        def radius(key: str, row: dict[str, Any] = r) -> dict[str, Any]:
            status = row.get(key.replace("ats_m", "status"))
            if status in ("below_bracket", "above_bracket"):
                side = "<" if status == "below_bracket" else ">"
                return cell(f"{side} {fmt(row[key], 'm', 2)}")
            return num(row[key], "m", 3)

        out.append(
            [
                cell(r["reading"]),
                radius("r_ats_m"),
                radius("s_ats_m"),
                num(r["ratio"], "", 3),
                cell(f"{bind('fixed')} / {bind('moving')}"),
                num(r["distance_decades"], "", 2),
                num(r["peak_tension_n"], "N", 3),
            ]
        )
    sec.table(
        table(
            [
                "reading",
                "r_ATS",
                "s_ATS",
                "ratio",
                "binding, direction (r / s)",
                "distance",
                "peak tension",
            ],  # fmt: skip
            out,
            "Each reading: the ATS of the frame (r) and platform (s) anchors, the error that "
            "binds first and its component, the distance to the paper's point in decades, and "
            "the peak cable tension of the nominal closed loop",
        )
    )
    if rows:
        sec.figure(
            _radii_figure(rows, paper),
            "r_ATS against s_ATS for every reading",
            "r_ATS against s_ATS per reading (log-log), by mode; the star is the paper's point, "
            "the dashed line its ratio 4, the dotted line ratio 1.",
        )
    return sec
