"""Elastic cables: frequencies and mode shapes, engine agreement, slack counts, and what the
stretch does to the pose beside cable mass and the paper's targets.

Everything comes from the stored summaries (``modal``, ``cables``, ``stretch``, the engines'
law counters, ``comparisons``, ``tracking``), written by the runs of the scenarios with
``[robot] cable_stiffness``; nothing is simulated here.
"""

from __future__ import annotations

import math

import numpy as np

import bench.report.figures as fg
from bench.report.cells import cell, fmt, num, table, verdict
from bench.report.load import ScenarioResults
from bench.report.page import Report, Section
from bench.report.paper import PAPER_ATS_TARGET, PAPER_ORIENTATION_BOUND, PAPER_POSITION_BOUND

#: Labels of the six pose coordinates of a mode shape.
COORDINATES = ("x", "y", "z", "θx", "θy", "θz")


def _elastic(report: Report) -> list[ScenarioResults]:
    return [s for s in report.inputs.scenarios if s.summary.get("cables")]


def mode_shapes_figure(frequencies: list[float], shapes: list[list[float]], title: str) -> fg.Uri:
    """Bars of each mode shape's six components, ``[dg [m]; dtheta [rad]]`` with
    ``phi^T M phi = 1``, each mode scaled to its largest component, one panel per mode."""
    plt = fg.plt
    fig, axes = plt.subplots(1, 6, figsize=(7.6, 1.9), sharey=True, layout="constrained")
    for k, ax in enumerate(axes):
        phi = np.asarray(shapes[k], dtype=float)
        phi = phi / max(float(np.abs(phi).max()), 1e-300)
        colours = [fg.COMPONENT_COLOURS[0]] * 3 + [fg.COMPONENT_COLOURS[1]] * 3
        ax.bar(range(6), phi, color=colours)
        ax.set_xticks(range(6), COORDINATES, fontsize=7)
        ax.set_title(f"{frequencies[k]:.2f} Hz", fontsize=8)
        ax.set_ylim(-1.05, 1.05)
    axes[0].set_ylabel("component / largest")
    fig.suptitle(title, fontsize=9)
    return fg.saved(fig)


def _frequencies(sec: Section, items: list[ScenarioResults]) -> None:
    rows = []
    for s in items:
        modal = s.summary.get("modal") or {}
        if not modal:
            continue
        f = modal.get("frequencies_hz", [])
        rows.append([cell(s.id), cell("modal (plant)"), *[num(x, "Hz", 6) for x in f], cell("")])
        for name, m in modal.get("measured", {}).items():
            why = m.get("not_checked_because") or "slack or damping"
            note = "checked" if m.get("checked") else f"not checked: {why}"
            rows.append(
                [
                    cell(""),
                    cell(fg.engine_label(name)),
                    *[num(x, "Hz", 6) for x in m.get("frequencies_hz", [])],
                    cell(f"{fmt(m.get('largest_relative_gap'), '', 2)} ({note})"),
                ]
            )
        for w in modal.get("sample_warning", []):
            sec.missing(f"{s.id}: {w}")
    sec.table(
        table(
            ["scenario", "source", "f1", "f2", "f3", "f4", "f5", "f6", "largest gap to modal"],
            rows,
            "Natural frequencies about the equilibrium the winch lengths hold, and the ones "
            "measured from each engine's trajectory (each modal coordinate fitted by one "
            "sinusoid) against the modes of its own plant (without cable mass for MuJoCo and "
            "Pinocchio). The acceptance is 0.2 % where every cable stays taut and undamped.",
        )
    )
    shaped = [s for s in items if (s.summary.get("modal") or {}).get("mode_shapes")]
    # the undamped, taut free vibration first: its modes are the ones the fits check
    shaped.sort(key=lambda s: "free_vibration" not in s.id)
    first = shaped[0] if shaped else None
    if first is not None:
        modal = first.summary["modal"]
        sec.figure(
            mode_shapes_figure(
                modal["frequencies_hz"], modal["mode_shapes"], f"Mode shapes, {first.id}"
            ),
            "Mode shapes of the platform on elastic cables",
            "The six mode shapes about the equilibrium (M-normalised, each scaled to its "
            "largest component): translations of G [m] in blue, small rotations [rad] in red.",
        )


def _agreement(sec: Section, items: list[ScenarioResults]) -> None:
    rows = []
    for s in items:
        for name, c in s.summary.get("comparisons", {}).items():
            rows.append(
                [
                    cell(s.id),
                    cell(fg.engine_label(name.removesuffix("_vs_reference"))),
                    num(c.get("max_position_error_m"), "m"),
                    num(c.get("position_tolerance_m"), "m"),
                    num(c.get("max_orientation_error_rad"), "rad"),
                    num(c.get("orientation_tolerance_rad"), "rad"),
                    verdict(c.get("passed")),
                ]
            )
    sec.table(
        table(
            ["scenario", "engine", "position", "bound", "orientation", "bound", "verdict"],
            rows,
            "Each engine against the reference (at ρ = 0 for the engines without cable mass), "
            "every engine carrying the cable law with its own elements and kinematics.",
        )
    )


def _slack(sec: Section, items: list[ScenarioResults]) -> None:
    rows = []
    for s in items:
        for name, e in s.summary.get("engines", {}).items():
            if "law_instants" not in e:
                continue
            step = e.get("settings", {}).get("timestep")
            rows.append(
                [
                    cell(s.id),
                    cell(fg.engine_label(name)),
                    cell(str(sum(e.get("slack_events", [])))),
                    num(sum(e.get("slack_time_s", [])), "s", 4),
                    cell(str(sum(e.get("clip_events", [])))),
                    num(sum(e.get("clipped_time_s", [])), "s", 4),
                    cell(str(e.get("law_instants"))),
                    num(step, "s", 4),
                ]
            )
    sec.table(
        table(
            [
                "scenario",
                "engine",
                "slack events",
                "slack time",
                "clip events",
                "clipped time",
                "instants",
                "every",
            ],
            rows,
            "The cable law as every engine counts it, at the end of each of its steps (the "
            "grid of its timestep for the adaptive methods, from their dense output), summed "
            "over the cables: taut-to-slack transitions, the time slack, transitions into a "
            "clip (at 0 or tension_max) and the time clipped, each instant standing for the "
            "step that ends there. MuJoCo and Pinocchio carry no cable mass: their counts are "
            "those of the massless reference run, not of the reference's plant with cable mass.",
        )
    )


def _slack_steps(sec: Section, items: list[ScenarioResults]) -> None:
    """The difference to the reference through slack events against the fixed step, and the
    order of convergence observed (``step_study``)."""
    rows = []
    orders = []
    for s in items:
        study = s.summary.get("step_study") or {}
        for engine, e in study.get("engines", {}).items():
            label = fg.engine_label(engine) + (" (RK4)" if engine == "reference" else "")
            for r in e.get("steps", []):
                rows.append(
                    [
                        cell(s.id),
                        cell(label),
                        cell(f"dt/{r['division']}" if r["division"] > 1 else "dt"),
                        num(r.get("timestep_s"), "s", 4),
                        num(r.get("max_position_error_m"), "m"),
                        num(r.get("max_orientation_error_rad"), "rad"),
                        cell(str(r.get("slack_events"))),
                        num(r.get("slack_time_s"), "s", 4),
                    ]
                )
            pair_p = ", ".join(f"{v:.2f}" for v in e.get("pairwise_order_position", []))
            pair_r = ", ".join(f"{v:.2f}" for v in e.get("pairwise_order_orientation", []))
            orders.append(
                [
                    cell(s.id),
                    cell(label),
                    cell(fg.engine_label(e.get("against", ""))),
                    cell(f"{e.get('order_position', math.nan):.2f}"),
                    cell(f"{e.get('order_orientation', math.nan):.2f}"),
                    cell(pair_p),
                    cell(pair_r),
                ]
            )
    if not rows:
        return
    sec.table(
        table(
            [
                "scenario",
                "engine",
                "step",
                "length",
                "position",
                "orientation",
                "slack events",
                "slack time",
            ],
            rows,
            "Through slack events, each fixed-step engine (the reference by RK4) against the "
            "reference's adaptive run (DOP853; at ρ = 0 for the engines without cable mass), "
            "step by step from the accuracy default dt.",
        )
    )
    sec.table(
        table(
            [
                "scenario",
                "engine",
                "against",
                "order, position",
                "order, orientation",
                "between steps, position",
                "between steps, orientation",
            ],
            orders,
            "Observed order of convergence: the least-squares slope of log(difference) "
            "against log(step), and between consecutive steps. Without damping the law is "
            "continuous and its slope jumps where a cable goes slack or re-tensions: the step "
            "holding that kink has a local error of order dt² instead of dt⁵, and a fixed "
            "number of such steps makes the whole run second order. The slope between two "
            "steps scatters with where the kinks fall inside them, hence the six steps.",
        )
    )


def _correction(sec: Section, items: list[ScenarioResults]) -> None:
    """Position winches with the correction on measured tensions, beside the same without."""
    rows = []
    for s in items:
        for name, e in s.summary.get("engines", {}).items():
            winch = e.get("winch") or {}
            plain = winch.get("without_correction")
            if not plain:
                continue
            for what, w in ((f"gain {winch.get('tension_gain')}", winch), ("off", plain)):
                rows.append(
                    [
                        cell(s.id),
                        cell(fg.engine_label(name)),
                        cell(what),
                        num(w.get("tension_error_N"), "N"),
                        num(w.get("tension_error_second_half_N"), "N"),
                        num(w.get("position_error_m"), "m"),
                        num(w.get("position_error_second_half_m"), "m"),
                        num(w.get("orientation_error_rad"), "rad"),
                        num(w.get("orientation_error_second_half_rad"), "rad"),
                    ]
                )
    if not rows:
        return
    sec.heading("Correction on measured tensions")
    sec.table(
        table(
            [
                "scenario",
                "engine",
                "correction",
                "tension error",
                "second half",
                "position",
                "second half",
                "orientation",
                "second half",
            ],
            rows,
            "Position winches whose controller believes a wrong EA, with the integral "
            "correction on the tensions a force sensor at each winch measures (each engine's "
            "own) and without it: the tension error max |τ − τ_ff| over the control instants, "
            "and the pose error against the desired pose, over the run and over its second "
            "half (after the start's transient). The correction has no pose feedback: what "
            "the start's transient moved stays, and the rotation, which tension sources hold "
            "only by the geometric stiffness, drifts. The engines' agreement on the corrected "
            "run is in the table above.",
        )
    )


def _pose(sec: Section, report: Report, items: list[ScenarioResults]) -> None:
    rows = []
    sags = []
    for s in items:
        modal = s.summary.get("modal") or {}
        if modal.get("equilibrium"):
            sag = float(np.linalg.norm(modal["equilibrium"]["position_m"]))
            sags.append((sag, s.summary["cables"].get("stiffness_N", [math.nan])[0]))
            rows.append([cell(s.id), cell("static sag under its own weight"), num(sag, "m", 3)])
    masses = [
        s.summary["cable_mass_effect"].get("max_position_error_m", math.nan)
        for s in report.inputs.scenarios
        if s.summary.get("cable_mass_effect") and not s.summary.get("cables")
    ]
    if masses:
        rows.append(
            [cell("rigid scenarios"), cell("largest cable-mass effect"), num(max(masses), "m")]
        )
    rigid = next((s for s in report.inputs.scenarios if s.id == "pd.six_dof"), None)
    for s in [*items, *([rigid] if rigid is not None else [])]:
        track = (s.summary.get("tracking") or {}).get("reference")
        if not track:
            continue
        winch = (s.summary.get("cables") or {}).get("winch", "rigid cables")
        ea = (s.summary.get("cables") or {}).get("stiffness_N", [None])[0]
        what = f"tracking, {winch} winch" + (f", EA {fmt(ea, 'N', 2)}" if ea else "")
        rows.append(
            [
                cell(s.id),
                cell(what),
                num(track.get("max_tracking_position_error_m"), "m"),
                num(track.get("max_tracking_orientation_error_rad"), "rad"),
            ]
        )
    sec.table(
        table(
            ["scenario", "what", "position", "orientation"],
            [r + [cell("")] * (4 - len(r)) for r in rows],
            f"Against the paper's targets: tracking below {fmt(PAPER_POSITION_BOUND, 'm')} "
            f"and {fmt(PAPER_ORIENTATION_BOUND, 'rad')} (0.05°), tolerance "
            f"{fmt(PAPER_ATS_TARGET[0], 'm')} and 0.005°. Force-controlled winches move the "
            "platform as on rigid cables, but the encoder reads the unstretched length, so "
            "the PD's error is the stretch's; pd.six_dof is the same trajectory on rigid "
            "cables (over its whole 6 s).",
        )
    )
    if sags:
        sag, ea = max(sags)
        sec.text(
            f"Elasticity alone (EA = {fmt(ea, 'N', 2)}) lets the platform sink "
            f"{fmt(sag, 'm', 3)} under its own weight: {sag / PAPER_ATS_TARGET[0]:.0f} times "
            f"the paper's tolerance target and {sag / PAPER_POSITION_BOUND:.1f} times its "
            "tracking bound"
            + (
                f", and {sag / max(masses):.2g} times the largest effect of the cables' mass "
                "on a rigid-cable run"
                if masses and max(masses) > 0
                else ""
            )
            + "."
        )


def _convergence(sec: Section, items: list[ScenarioResults]) -> None:
    points = []
    for s in items:
        if not s.id.startswith("pd.elastic_convergence"):
            continue
        track = (s.summary.get("tracking") or {}).get("reference")
        ea = (s.summary.get("cables") or {}).get("stiffness_N", [None])[0]
        if track and ea:
            points.append(
                (
                    float(ea),
                    track["max_tracking_position_error_m"],
                    track["max_tracking_orientation_error_rad"],
                )
            )
    if len(points) < 2:
        return
    points.sort()
    ea, pos, rot = (np.array(v, dtype=float) for v in zip(*points, strict=True))
    slope_p = float(np.polyfit(np.log(ea), np.log(pos), 1)[0])
    slope_r = float(np.polyfit(np.log(ea), np.log(rot), 1)[0])
    sec.table(
        table(
            ["EA", "position error", "orientation error"],
            [[num(a, "N", 2), num(p, "m"), num(r, "rad")] for a, p, r in points],
            "Position-controlled winches paying out the desired lengths less a uniform 100 N "
            "stretch, against the rigid kinematics (the desired pose), reference engine: "
            f"log-log slope {slope_p:.2f} in position and {slope_r:.2f} in orientation "
            "(first order in 1 / EA).",
        )
    )


def elastic(report: Report) -> Section | None:
    """The "Elastic cables" section, or None (and a note) without elastic runs."""
    items = _elastic(report)
    if not items:
        report.absent.append("elastic cables (no run with robot.cable_stiffness)")
        return None
    sec = Section("Elastic cables", "elastic")
    sec.text(
        "Cables of axial stiffness EA and damping c carry the unilateral law τ = EA/ℓ (L − ℓ) "
        "+ c (L̇ − ℓ̇) while taut and nothing while slack (docs/elastic_cables.md). Winches "
        "held still or position-controlled drive the engines by their unstretched lengths ℓ; "
        "each engine evaluates the law from its own kinematics."
    )
    sec.heading("Frequencies and mode shapes")
    _frequencies(sec, items)
    sec.heading("Engine agreement")
    _agreement(sec, items)
    sec.heading("Slack and clips")
    _slack(sec, items)
    _slack_steps(sec, items)
    sec.heading("What the stretch does to the pose")
    _pose(sec, report, items)
    _convergence(sec, items)
    _correction(sec, items)
    return sec
