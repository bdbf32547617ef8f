"""Fig. 4 redone: free vibration per cable pairing, against the predicted period and
stability (``reference_demo.json``)."""

from __future__ import annotations

import math
from typing import Any

import bench.report.figures as fg
from bench.report.cells import cell, fmt, num, table
from bench.report.page import Report, Section
from bench.report.paper import CLAIMS


def fig4(report: Report) -> Section | None:
    """Free vibration per pairing, with the predicted period and stability."""
    demo = report.inputs.demo or {}
    pairings = [k for k, v in demo.items() if isinstance(v, dict) and "period_exact_s" in v]
    cases = [
        s for s in report.inputs.scenarios if s.kind == "open_loop" and "free_vibration" in s.id
    ]
    if not pairings and not cases:
        report.absent.append("free-vibration runs and reference_demo.json (Fig. 4)")
        return None
    sec = Section("Fig. 4: free vibration", "fig4", newpage=True)
    panels = []
    measured_rows = []
    for s in cases:
        pairing = str(s.summary.get("robot", {}).get("name", "")).rsplit("_", 1)[-1]
        pred = demo.get(pairing, {}) if isinstance(demo.get(pairing), dict) else {}
        runs = s.runs()
        if not runs:
            continue
        until = min(
            (
                c.get("compared_until_s")
                for c in s.summary.get("comparisons", {}).values()
                if c.get("compared_until_s") is not None
            ),
            default=None,
        )
        stab = pred.get("stable_under_constant_tensions")
        state = "" if stab is None else ("stable" if stab else "unstable")
        lam = pred.get("smallest_eigenvalue_per_s2")
        title = f"{pairing} pairing" + (
            f", {state} (smallest eigenvalue of M⁻¹K {fmt(lam, 's⁻²', 4)})" if state else ""
        )
        panels.append(
            {
                "title": title,
                "runs": {n: (r.t, r.states[:, 2]) for n, r in runs.items()},
                "period_s": pred.get("period_exact_s"),
                "z0_m": pred.get("z0_m"),
                "turning_m": pred.get("turning_point_m"),
                "compare_until_s": until,
            }
        )
        from cdrpm_ref.rigid.analysis import measured_period

        for n, r in runs.items():
            keep = r.t <= (until if until is not None else r.t[-1]) + 1e-12
            try:
                period = measured_period(r.t[keep], r.states[keep, 9])
            except ValueError:
                period = float("nan")
            heavy = (
                n == "reference"
                and float(s.summary.get("robot", {}).get("cable_density_kg_m", 0.0)) > 0
            )
            want = pred.get("period_rho_0.007_s" if heavy else "period_exact_s")
            rel = (period - want) / want if want and math.isfinite(period) else None
            measured_rows.append(
                [
                    cell(s.id),
                    cell(fg.engine_label(n) + (" (with cable mass)" if heavy else "")),
                    num(period, "s", 6),
                    num(want, "s", 6),
                    num(rel),
                ]
            )
    quantities: list[tuple[str, str, str, int]] = [
        ("Jacobian rank at the centre", "jacobian_rank_at_centre", "", 2),
        ("smallest eigenvalue of M⁻¹K", "smallest_eigenvalue_per_s2", "s⁻²", 4),
        ("equilibrium z0", "z0_m", "m", 5),
        ("lower turning point", "turning_point_m", "m", 5),
        ("vertical stiffness", "kzz_N_per_m", "N/m", 5),
        ("period, exact", "period_exact_s", "s", 6),
        ("period, linearised", "period_linear_s", "s", 6),
        ("period, ρ = 0.007 kg/m", "period_rho_0.007_s", "s", 6),
    ]
    rows: list[Any] = []
    if pairings:
        rows.append(
            [cell("under constant tensions", "key")]
            + [
                cell("stable", "pass")
                if demo[p].get("stable_under_constant_tensions")
                else cell("unstable", "fail")
                for p in pairings
            ]
        )
        for label, key, unit, sig in quantities:
            rows.append([cell(label, "key")] + [num(demo[p].get(key), unit, sig) for p in pairings])
    ours = []
    for p in pairings:
        d = demo[p]
        state = "stable" if d.get("stable_under_constant_tensions") else "unstable"
        ours.append(
            f"{p}: period {fmt(d.get('period_exact_s'), 's', 5)} predicted, equilibrium "
            f"z0 = {fmt(d.get('z0_m'), 'm', 4)}, {state} under constant tensions"
        )
    if measured_rows:
        worst = max(
            (
                abs(float(r[4]["text"].replace("−", "-")))
                for r in measured_rows
                if r[4]["text"] not in ("—",)
            ),
            default=None,
        )
        if worst is not None:
            ours.append(f"measured periods within {fmt(worst)} (relative) of the predictions")
    sec.claim(
        CLAIMS["fig4"],
        (
            "; ".join(ours) + ". The motion is undamped, as the paper says; but only the "
            "plain pairing stays a pure vertical oscillation: the crossed one tips over once "
            "roundoff has grown."
        )
        if ours
        else "no prediction available (reference_demo.json absent).",
    )
    if panels:
        sec.figure(
            fg.free_vibration(panels),
            "Vertical position of G after release, every engine, per pairing",
            "z of G [m] against time [s] after release at rest at the centre with 100 N per "
            "cable. Red verticals: multiples of the period predicted from the exact "
            "vertical oscillation (no cable mass); dotted: the equilibrium z0; dashed: the "
            "lower turning point; shaded: after the compared window.",
        )
    else:
        sec.missing("No free-vibration scenario in these results: predictions only.")
    sec.table(
        table(
            ["pairing", *pairings],
            rows,
            "Predictions of the reference model (reference_demo.json), 100 N per cable",
        )
    )
    sec.table(
        table(
            ["scenario", "engine", "measured period", "predicted", "relative difference"],
            measured_rows,
            "Period measured from the stored runs (upward zero crossings of v_z, within the "
            "compared window)",
        )
    )
    if not pairings:
        sec.missing("reference_demo.json absent: no predicted period or stability.")
    return sec
