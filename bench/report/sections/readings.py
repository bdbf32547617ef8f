"""The readings of the tolerance study (kind ``tolerance_readings``): r_ATS, s_ATS and their
ratio per reading of the paper's unknowns, against the paper's 12 mm, 3 mm and 4.

Reads the stored summary only (its ``readings`` rows, as in ``readings.csv``)."""

from __future__ import annotations

import math
from typing import Any

import bench.report.figures as fg
from bench.report.cells import cell, fmt, num, table
from bench.report.claim_rules import startup_transient
from bench.report.page import Report, Section

#: Marker colours, one per mode.
COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b")


def _bounded(row: dict[str, Any]) -> bool:
    """Whether a reading's r or s lies outside the bracket (shown at its bound)."""
    return row.get("r_status") != "found" or row.get("s_status") != "found"


#: A ratio that differs from its mode's first reading by more than this factor "moves" it.
MOVES = 1.5


def _radii_figure(rows: list[dict[str, Any]], paper: dict[str, float]) -> str:
    """Log-log r_ATS against s_ATS for every reading, the paper's point marked."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    modes = sorted({str(r["mode"]) for r in rows})
    for (mode, marker), colour in zip(zip(modes, "osd^v", strict=False), COLOURS, strict=False):
        for bounded in (False, True):
            pts = [
                (r["s_ats_m"], r["r_ats_m"])
                for r in rows
                if r["mode"] == mode and r["s_ats_m"] and r["r_ats_m"] and _bounded(r) == bounded
            ]
            if pts:
                ax.scatter(
                    [p[0] for p in pts],
                    [p[1] for p in pts],
                    marker=marker,
                    s=22,
                    label=mode + (" (a radius outside the bracket)" if bounded else ""),
                    facecolors="none" if bounded else colour,
                    edgecolors=colour,
                )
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


def _mm(x: float) -> str:
    return f"{x * 1e3:.3g} mm"


def conclusion(rows: list[dict[str, Any]]) -> str:
    """Sentences from the numbers: the readings nearest the paper; those that move the ratio
    against the first reading of their mode by more than :data:`MOVES`; and those that move
    both radii by more than :data:`MOVES` while keeping the ratio (scaling unknowns)."""
    done = [
        r
        for r in rows
        if r["distance_decades"] is not None
        and r.get("r_status", "found") == r.get("s_status", "found") == "found"
    ]
    if not done:
        return "No reading gave both radii."
    near = sorted(done, key=lambda r: r["distance_decades"])[:3]
    first: dict[str, dict[str, Any]] = {}
    for r in done:
        first.setdefault(str(r["mode"]), r)
    moved, scaled = [], []
    for r in done:
        base = first[str(r["mode"])]
        if r is base or not r["ratio"] or not base["ratio"]:
            continue
        if abs(math.log(r["ratio"] / base["ratio"])) > math.log(MOVES):
            moved.append(f"{r['reading']} ({r['ratio']:.3g})")
        elif abs(math.log(r["r_ats_m"] / base["r_ats_m"])) > math.log(MOVES):
            scaled.append(f"{r['reading']} (r x{r['r_ats_m'] / base['r_ats_m']:.2g})")
    text = (
        "Nearest the paper: "
        + "; ".join(
            f"{r['reading']} (r {_mm(r['r_ats_m'])}, s {_mm(r['s_ats_m'])}, "
            f"ratio {r['ratio']:.2g}, {r['distance_decades']:.2f} decades away)"
            for r in near
        )
        + ". "
    )
    reproduced = [r for r in done if r["distance_decades"] < math.log10(MOVES)]
    text += (
        f"No reading gives both radii within a factor {MOVES:g} of the paper's. "
        if not reproduced
        else f"{len(reproduced)} reading(s) give both radii within a factor {MOVES:g} of the "
        "paper's: " + ", ".join(r["reading"] for r in reproduced) + ". "
    )
    bases = ", ".join(f"{mode}: {base['reading']}" for mode, base in first.items())
    text += (
        f"The ratio moves by more than a factor {MOVES:g} from its mode's first reading "
        f"({bases}) in: "
        + ("; ".join(moved) if moved else "no reading")
        + ". Both radii move together, the ratio kept, in: "
        + ("; ".join(scaled) if scaled else "no reading")
        + "."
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
    outside = len(rows) - sum(
        1 for r in rows if r.get("r_status", "found") == r.get("s_status", "found") == "found"
    )
    sec.claim(
        "r_ATS = 12 mm and s_ATS = 3 mm: four times more sensitive to the platform points",
        conclusion(rows)
        + (
            f" {outside} reading(s) with a radius outside the searched range are left out."
            if outside
            else ""
        ),
    )
    transient = startup_transient(report.inputs)
    if transient:
        sec.text(transient)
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

        def undefined(row: dict[str, Any] = r) -> dict[str, Any] | None:
            """The cell for a ratio or distance that a radius outside the range leaves
            undefined, or None when both radii were found."""
            states = {row.get("r_status"), row.get("s_status")}
            if states == {"found"}:
                return None
            return cell("below range" if "below_bracket" in states else "outside range")

        def ratio(row: dict[str, Any] = r) -> dict[str, Any]:
            lo, hi = row.get("ratio_band_low"), row.get("ratio_band_high")
            if lo is None or hi is None:
                return num(row["ratio"], "", 3)
            return cell(f"{fmt(row['ratio'], '', 3)} ({fmt(lo, '', 2)}–{fmt(hi, '', 2)})", "num")

        out.append(
            [
                cell(r["reading"]),
                radius("r_ats_m"),
                radius("s_ats_m"),
                undefined() or ratio(),
                cell(f"{bind('fixed')} / {bind('moving')}"),
                undefined() or num(r["distance_decades"], "", 2),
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
            "Each reading: the ATS of the frame (r) and platform (s) anchors, their ratio with "
            "its 5–95 % bootstrap band over the draws, the error that binds first and its "
            "component, the distance to the paper's point in decades, and the peak cable "
            "tension of the nominal closed loop. A radius outside the searched range leaves "
            "the ratio and the distance undefined: the cell says below range or outside range",
        )
    )
    if rows:
        sec.figure(
            _radii_figure(rows, paper),
            "r_ATS against s_ATS for every reading",
            "r_ATS against s_ATS per reading (log-log), by mode; the star is the paper's point, "
            "the dashed line its ratio 4, the dotted line ratio 1; hollow markers have a radius "
            "outside the bracket, drawn at the bracket's end.",
        )
    return sec
