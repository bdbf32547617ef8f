"""Which cable model each robot needs: the stored cable-effect studies side by side.

Reads each ``kind = "cable_effects"`` run's ``summary.json`` (the effects, the bounds, the
modes) and, for the bead chain, its ``bead_chain.csv``; computes nothing.
"""

from __future__ import annotations

import csv
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

import bench.report.figures as fg
from bench.report.cells import cell, fmt, num, table
from bench.report.load import ScenarioResults
from bench.report.page import Report, Section

#: The effects, in the order the study stores them.
EFFECTS = ("inertia", "weight", "elasticity", "sag")
#: What each bound means, for the text.
BOUND_TEXT = {
    "target": "the paper's static targets (0.015 mm, 0.005°)",
    "tracking": "its PD tracking bound (0.1 mm, 0.05°)",
}


def _effects(s: ScenarioResults) -> dict[str, dict[str, Any]]:
    effects = s.summary.get("effects")
    return effects if isinstance(effects, dict) else {}


def _figure(items: list[ScenarioResults], bounds: dict[str, float]) -> fg.Uri:
    """Two panels (position, orientation): one row per robot and effect, the static offset
    and the dynamic error on a log axis, the bounds as vertical lines."""
    labels = [f"{s.summary.get('robot', s.id)} · {e}" for s in items for e in EFFECTS]
    fig, axes = plt.subplots(
        1, 2, figsize=(9.0, 0.6 + 0.22 * len(labels)), layout="constrained", sharey=True
    )
    y = np.arange(len(labels))
    for ax, (quantity, unit, target, track) in zip(
        axes,
        [
            ("position", "m", bounds["target_position_m"], bounds["tracking_position_m"]),
            (
                "orientation",
                "rad",
                bounds["target_orientation_rad"],
                bounds["tracking_orientation_rad"],
            ),
        ],
        strict=True,
    ):
        for k, (when, colour) in enumerate((("static", "#1f77b4"), ("dynamic", "#d62728"))):
            vals = np.array(
                [
                    float(_effects(s).get(e, {}).get(f"{when}_{quantity}_{unit}", np.nan))
                    for s in items
                    for e in EFFECTS
                ]
            )
            vals = np.where(vals > 0, vals, np.nan)  # zero (no static inertia): no bar
            ax.barh(y + (k - 0.5) * 0.4, np.nan_to_num(vals), 0.4, color=colour, label=when)
        ax.axvline(target, color="k", ls="--", lw=1, label="paper's target")
        ax.axvline(track, color="k", ls=":", lw=1.2, label="PD tracking bound")
        ax.set_xscale("log")
        ax.set_xlim(1e-9, 1e-1)
        ax.set_xlabel(f"{quantity} error against rigid massless cables [{unit}]")
    axes[0].set_yticks(y, labels, fontsize=7)
    axes[0].invert_yaxis()
    handles, names = axes[1].get_legend_handles_labels()
    fig.legend(handles, names, loc="outside lower center", ncol=4, fontsize=7)
    fig.suptitle("Each cable effect: static offset at home, largest error along the PD window")
    return fg.saved(fig)


def _bead_chain(s: ScenarioResults) -> list[dict[str, str]]:
    path = s.folder / "bead_chain.csv"
    try:
        with path.open() as fh:
            return list(csv.DictReader(fh))
    except OSError:
        return []


def cable_effects(report: Report) -> Section | None:
    """The cable-effect studies: one table, one figure, the verdicts per robot, and the bead
    chain's convergence table."""
    items = [s for s in report.inputs.cable_effects if _effects(s)]
    if not items:
        report.absent.append("cable effects (no cable_effects run)")
        return None
    sec = Section("Which cable model do I need", "cable-effects")
    bounds = items[0].summary.get("bounds", {})
    sec.text(
        "Each cable effect alone against the rigid, massless cables the controller assumes: "
        "the cables' inertia (slender bar), their weight on the straight bar, their "
        "elasticity (force winches; the PD law takes the winch's unstretched length for the "
        "cable length) and their sag (quasi-static elastic catenary against the straight bar "
        "with its weight, the winch reading converted by the straight stretch). Static: the "
        "offset of the PD loop holding home; dynamic: the largest pose difference along a "
        "window of the robot's PD trajectory. Cable density and EA are the study files' "
        "inputs, with their sources or assumptions."
    )
    rows = []
    for s in items:
        freq = s.summary.get("frequencies", {})
        for e in EFFECTS:
            d = _effects(s).get(e, {})
            rows.append(
                [
                    cell(str(s.summary.get("robot", s.id))),
                    cell(e),
                    num(d.get("static_position_m"), "m"),
                    num(d.get("static_orientation_rad"), "rad"),
                    num(d.get("dynamic_position_m"), "m"),
                    num(d.get("dynamic_orientation_rad"), "rad"),
                    cell(", ".join(d.get("exceeds", [])) or "none"),
                    cell(
                        f"{fmt(freq.get('lowest_string_mode_hz'), 'Hz', 3)} / "
                        f"{fmt(freq.get('highest_platform_mode_hz'), 'Hz', 3)}: "
                        f"{freq.get('validity', '?')}"
                        if e == "sag"
                        else ""
                    ),
                ]
            )
    sec.table(
        table(
            [
                "robot",
                "effect",
                "static position",
                "static orientation",
                "dynamic position",
                "dynamic orientation",
                "exceeds",
                "lowest string mode / highest platform mode",
            ],
            rows,
            "Static offset at home and largest error along the PD window, each effect against "
            "rigid massless cables; 'target' = above 0.015 mm or 0.005°, 'tracking' = above "
            "0.1 mm or 0.05°.",
        )
    )
    if bounds:
        sec.figure(
            _figure(items, bounds),
            "Cable effects per robot on a log axis with the paper's bounds",
            "Static offset (blue) and largest dynamic error (red) of each effect, position "
            "[m] and orientation [rad], log scale; dashed: the paper's targets 0.015 mm and "
            "0.005°; dotted: its PD tracking bound 0.1 mm and 0.05°.",
        )
    for s in items:
        name = str(s.summary.get("robot", s.id))
        over = {
            b: [e for e in EFFECTS if b in _effects(s).get(e, {}).get("exceeds", [])]
            for b in BOUND_TEXT
        }
        parts = [
            f"{', '.join(v)} exceed{'s' if len(v) == 1 else ''} {BOUND_TEXT[b]}"
            for b, v in over.items()
            if v
        ]
        freq = s.summary.get("frequencies", {})
        validity = freq.get("validity")
        modes = (
            f"lowest string mode {fmt(freq.get('lowest_string_mode_hz'), 'Hz', 3)} against "
            f"platform modes up to {fmt(freq.get('highest_platform_mode_hz'), 'Hz', 3)} "
            f"(trajectory up to {fmt(freq.get('trajectory_max_hz'), 'Hz', 3)})"
        )
        if validity == "overlap":
            modes += (
                ": the bands overlap, so neither the straight bar nor the quasi-static catenary "
                "holds for the platform's vibration (only for motions well below the lowest "
                "string mode, as the trajectory's)"
            )
        elif validity == "close":
            modes += ": within a factor 3, at the edge of both models' validity"
        else:
            modes += ": well separated, the quasi-static models hold"
        gain = s.summary.get("sag_loop_gain")
        if isinstance(gain, float) and gain > 1.0:
            modes += (
                f"; with sag the PD law's tension update has gain kp |dl/dτ| = {fmt(gain, '', 3)}"
                " > 1 through the winch reading, so its quasi-static sag run diverges and its "
                "dynamic figure measures that, not a tracking error"
            )
        sec.text(
            f"{name}: "
            + ("; ".join(parts) if parts else "no effect exceeds a bound")
            + f"; {modes}."
        )
    chains = [r for s in items for r in _bead_chain(s)]
    if chains:
        sec.heading("The elastic catenary against a MuJoCo bead chain")
        sec.table(
            table(
                ["case", "N", "error", "Richardson error", "relative", "order"],
                [
                    [
                        cell(r["case"]),
                        cell(r["segments"]),
                        num(float(r["error_N"]), "N"),
                        num(float(r["richardson_error_N"]), "N"),
                        num(float(r["richardson_relative"])),
                        num(float(r["order"]), "", 3),
                    ]
                    for r in chains
                ],
                "Force at B of a chain of N segments settled in MuJoCo against "
                "cdrpm_ref.sag.catenary.end_forces: largest component error, after Richardson "
                "extrapolation (4 F(N) − F(N/2)) / 3, its relative size, and the observed order.",
            )
        )
    return sec
