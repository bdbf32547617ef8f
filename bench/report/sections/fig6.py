"""Fig. 6 redone: the cables' radial inertial force against their tension."""

from __future__ import annotations

import bench.report.figures as fg
from bench.report.cells import cell, fmt, num, table
from bench.report.load import ScenarioResults
from bench.report.page import Report, Section
from bench.report.paper import CLAIMS
from cdrpm_ref.rotation import Array


def fig6(report: Report) -> Section | None:
    """Radial inertial force of the cables against their tension."""
    items = [s for s in report.inputs.scenarios if s.summary.get("cable_inertia")]
    if not items:
        report.absent.append("runs with cable mass (Fig. 6)")
        return None
    sec = Section("Fig. 6: cable inertia against tension", "fig6", newpage=True)
    rows = []
    for s in items:
        ci = s.summary["cable_inertia"]
        acc = ci.get("peak_acceleration_m_s2") or []
        rows.append(
            [
                cell(s.id),
                num(ci.get("max_radial_inertial_N"), "N"),
                num(ci.get("max_axial_inertial_N"), "N"),
                num(100 * ci["max_radial_to_tension_ratio"], "%")
                if ci.get("max_radial_to_tension_ratio") is not None
                else cell("—"),
                num(ci.get("peak_tension_N"), "N", 4),
                cell(", ".join(fmt(a, "", 3) for a in acc) + " m/s²" if acc else "—", "num"),
            ]
        )

    def worst(group: list[ScenarioResults], key: str) -> float | None:
        values = [g.summary["cable_inertia"].get(key) for g in group]
        return max((float(v) for v in values if v is not None), default=None)

    def peak_acc(group: list[ScenarioResults]) -> float | None:
        values = [
            max(g.summary["cable_inertia"].get("peak_acceleration_m_s2") or [0.0]) for g in group
        ]
        return max(values, default=None)

    closed = [s for s in items if s.kind == "pd"]
    opened = [s for s in items if s.kind != "pd"]
    parts = []
    for group, what in ((closed, "closed-loop runs"), (opened, "open-loop runs")):
        if not group:
            continue
        ratio = worst(group, "max_radial_to_tension_ratio")
        parts.append(
            f"in the {what} (peak acceleration {fmt(peak_acc(group), 'm/s²', 3)}) the radial "
            f"inertial force reaches {fmt(100 * ratio if ratio is not None else None, '%', 3)}"
            " of the tension"
            + (f", {'under' if ratio < 1e-3 else 'over'} the paper's 0.1 %" if ratio else "")
        )
    moving = closed or items
    best = max(
        moving,
        key=lambda s: s.summary["cable_inertia"].get("max_radial_to_tension_ratio") or 0.0,
    )
    peak = worst(closed or items, "peak_tension_N")
    sec.claim(
        CLAIMS["fig6"],
        "; ".join(parts)
        + f". The peak tension is {fmt(peak, 'N', 4)}"
        + (" in the closed loop" if closed else "")
        + ", far from the paper's 340 N: the inverse-dynamics feedforward and the 100 N "
        "pretension set it here.",
    )
    series = _cable_series(best)
    if series is not None:
        t, tension, radial = series
        sec.figure(
            fg.cable_inertia(
                t,
                tension,
                radial,
                f"{best.id}: reference run, ρ = "
                f"{best.summary.get('robot', {}).get('cable_density_kg_m')} kg/m",
            ),
            "Tension and radial inertial force of each cable against time",
            "Left: tension (solid) and radial inertial force (dashed, the part of the "
            "cable's inertial force normal to it) of each cable [N], log scale. Right: their "
            "ratio [%], with the paper's 0.1 %. Evaluated by the reference model when the "
            "scenario was run, on its states and tensions; read here from the stored series.",
        )
    else:
        sec.missing(
            f"{best.id}: the run stored no cable forces per sample (cable_inertia.csv), so "
            "only the stored maxima are shown below."
        )
    sec.table(
        table(
            [
                "scenario",
                "max radial inertial",
                "max axial inertial",
                "max radial / tension",
                "peak tension",
                "peak |acceleration| x, y, z",
            ],
            rows,
            "Cable inertia over each reference run (summary.json, every sample)",
        )
    )
    return sec


def _cable_series(s: ScenarioResults) -> tuple[Array, Array, Array] | None:
    """Time [s], tension [N] and radial inertial force [N] per cable of the reference run,
    as stored by the run (``cable_inertia.csv``), at most about 1500 samples; ``None``
    without the file."""
    series = s.cable_inertia
    if series is None:
        return None
    stride = max(1, series.t.size // 1500)
    return series.t[::stride], series.tension[::stride], series.radial[::stride]
