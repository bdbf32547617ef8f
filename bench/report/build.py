"""Build the report: ``index.html`` (self-contained) and ``report.pdf`` (its print).

:func:`build_report` reads stored results only (see :mod:`bench.report.load`); it never
simulates. Whatever it is given it reports on: a single open-loop scenario makes a short
report, and each missing piece (PD runs, tolerance studies, the demo, the performance table)
is named as missing rather than failing the build.

Sections, in order: the header (robot picture, commit, library versions, CPU, dates, wall
time per engine); the verdict table; one section per scenario (trajectories overlaid,
differences on a log scale, tensions, clips, and snapshots at the extremes of each PD
trajectory); the paper's figures redone beside the paper's claim (Fig. 4, Fig. 6, the
closed-loop tracking errors, Fig. 9, the ATS radii); then IDA against explicit integration,
the cable-mass effect and the performance table.
"""

from __future__ import annotations

import math
import subprocess
import time
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from bench.report import figures as fg
from bench.report.chromium import find_chromium, print_pdf
from bench.report.load import (
    ROOT,
    Inputs,
    ScenarioResults,
    collect,
    differences,
    tracking_errors,
)
from bench.report.render import RenderError, View, render, shipped_model
from bench.results import EngineRun, write_atomic
from cdrpm_ref.rotation import Array, quats_to_rotvecs

TEMPLATES = Path(__file__).resolve().parent / "templates"

#: The paper's figures for the closed loop and the ATS study, for when a file does not say.
PAPER_POSITION_BOUND = 1e-4  # [m] "less than 0.1 mm"
PAPER_ORIENTATION_BOUND = math.radians(0.05)  # [rad] "less than 0.05 degree"
PAPER_ATS_TARGET = (1.5e-5, math.radians(0.005))  # [m], [rad]: 0.015 mm and 0.005 degree
PAPER_ATS = {"fixed": 0.012, "moving": 0.003}  # [m] r_ATS and s_ATS
PAPER_SENSITIVITY = 4.0  # "four times more sensitive" to the platform points
ANCHOR_NAMES = {"fixed": "frame anchors (r_ATS)", "moving": "platform anchors (s_ATS)"}

CLAIMS = {
    "fig4": (
        "with 100 N in every cable the platform, released at rest at the centre, oscillates "
        "along z without damping, like a mass on a spring (eqs. 17-18)."
    ),
    "fig6": (
        "the radial inertial forces of the cables stay below 0.1 % of their tensions while "
        "the platform accelerates at about 0.5 m/s^2, and each attachment point carries about "
        "340 N along its cable."
    ),
    "tracking": (
        "the decentralized joint-space PD keeps the tracking error below 0.1 mm in position "
        "and 0.05 degree in orientation."
    ),
    "fig9": (
        "the tracking error grows with the radius of the allowed tolerance sphere, and grows "
        "faster for the platform's attachment points than for the frame's, most of all "
        "through the orientation about z."
    ),
    "ats": (
        "keeping 0.015 mm and 0.005 degree allows r_ATS = 12 mm at the frame's attachment "
        "points and s_ATS = 3 mm at the platform's: four times more sensitive to the platform."
    ),
    "ida": (
        "the equations of motion are implicit, so Runge-Kutta methods cannot be used and only "
        "an integrator for implicit equations (MATLAB's ode15i) can simulate the robot."
    ),
    "mass": (
        "each cable is a slender bar of mass rho L (rho = 0.007 kg/m) whose inertia enters "
        "the platform's dynamics."
    ),
}


# ============================================================================ formatting
def fmt(x: Any, unit: str = "", sig: int = 2) -> str:
    """A number with its unit: ``1.8e-10 m``, ``0.86327 s``; a dash when absent."""
    if x is None or isinstance(x, bool):
        return "—" if x is None else ("yes" if x else "no")
    try:
        v = float(x)
    except (TypeError, ValueError):
        return str(x)
    if math.isnan(v):
        return "—"
    if math.isinf(v):
        text = "∞" if v > 0 else "−∞"
    elif v == 0:
        text = "0"
    elif 1e-3 <= abs(v) < 1e5:
        text = f"{v:.{max(sig, 1)}g}" if sig > 3 else f"{v:.4g}"
    else:
        mant, exp = f"{v:.{max(sig - 1, 0)}e}".split("e")
        if "." in mant:
            mant = mant.rstrip("0").rstrip(".")
        text = f"{mant}e{int(exp)}"
    text = text.replace("-", "−")
    return f"{text} {unit}".strip()


def cell(text: str, cls: str | None = None) -> dict[str, Any]:
    """One table cell (text, CSS class)."""
    return {"text": text, "cls": cls}


def num(x: Any, unit: str = "", sig: int = 2) -> dict[str, Any]:
    """A numeric cell."""
    return cell(fmt(x, unit, sig), "num")


def verdict(passed: bool | None) -> dict[str, Any]:
    """A PASS / FAIL / info cell."""
    if passed is None:
        return cell("info", "info")
    return cell("PASS", "pass") if passed else cell("FAIL", "fail")


def table(headers: list[str], rows: list[Any], caption: str = "", cls: str = "") -> dict[str, Any]:
    """A table for the template: rows of cells, or ``{"group": title}`` rows that head the
    rows after them."""
    return {"headers": headers, "rows": rows, "caption": caption, "cls": cls}


def anchor(text: str) -> str:
    """An HTML id from a label."""
    return "".join(c if c.isalnum() else "-" for c in text.lower()).strip("-")


def _blocks() -> list[dict[str, Any]]:
    return []


@dataclass
class Section:
    """A section of the page: a title and a list of blocks (claim, text, figure, table...)."""

    title: str
    anchor: str
    blocks: list[dict[str, Any]] = field(default_factory=_blocks)
    id: str = ""
    description: str = ""
    verdict: str = ""
    verdict_class: str = ""
    newpage: bool = False

    def claim(self, paper: str, ours: str) -> None:
        """The paper's claim in one sentence, and what our results say."""
        block = {"kind": "claim", "paper": paper[0].upper() + paper[1:], "ours": ours}
        self.blocks.insert(0, block)

    def text(self, text: str) -> None:
        """A paragraph."""
        self.blocks.append({"kind": "text", "text": text})

    def missing(self, text: str) -> None:
        """A note on what the results lack."""
        self.blocks.append({"kind": "missing", "text": text})

    def heading(self, text: str) -> None:
        """A sub-heading."""
        self.blocks.append({"kind": "heading", "text": text})

    def figure(self, uri: str, alt: str, caption: str) -> None:
        """A figure (an SVG or PNG data URI)."""
        self.blocks.append({"kind": "figure", "uri": uri, "alt": alt, "caption": caption})

    def table(self, t: dict[str, Any]) -> None:
        """A table."""
        if t["rows"]:
            self.blocks.append({"kind": "table", "table": t})

    def gallery(self, items: list[dict[str, Any]], caption: str) -> None:
        """Pictures side by side."""
        self.blocks.append({"kind": "gallery", "pictures": items, "caption": caption})


# ============================================================================= pictures
class Pictures:
    """Views to draw with MuJoCo, batched per model into one child process."""

    def __init__(self) -> None:
        self._jobs: dict[tuple[str, str, str], list[tuple[View, dict[str, Any]]]] = {}
        self.failure: str | None = None

    def add(self, model: tuple[str, str, str], view: View, item: dict[str, Any]) -> None:
        """Queue a view; ``item['uri']`` is filled in by :meth:`draw`."""
        item.update(width=view.width, height=view.height, uri="")
        self._jobs.setdefault(model, []).append((view, item))

    def draw(self) -> None:
        """Draw every queued view; on failure, leave the URIs empty and keep the reason."""
        for model, jobs in self._jobs.items():
            try:
                pngs = render(*model, [view for view, _ in jobs])
            except (RenderError, OSError) as exc:
                self.failure = str(exc)
                continue
            for (_, item), png in zip(jobs, pngs, strict=True):
                item["uri"] = fg.png_uri(png)


def _model_for(s: ScenarioResults) -> tuple[str, str, str]:
    """The MJCF of a scenario's robot (generated as the engines do), else the shipped one."""
    scenario = s.scenario
    if scenario is None:
        return shipped_model()
    from bench import mjcf

    name = "robot"
    return name, mjcf.robot_mjcf(scenario.robot, name), mjcf.scene_mjcf(scenario.robot, name)


def _extremes(pose: Array, t: Array, limit: int = 6) -> list[tuple[int, str]]:
    """Samples at the extremes of a trajectory: min and max of each position component whose
    range is at least a tenth of the largest one, and the largest rotation if above 1e-3 rad."""
    picks: dict[int, list[str]] = {}
    ranges = np.ptp(pose[:, :3], axis=0)
    for k, name in enumerate("xyz"):
        col = pose[:, k]
        if ranges.max() > 0 and ranges[k] >= 0.1 * ranges.max():
            for idx, word in ((int(np.argmin(col)), "min"), (int(np.argmax(col)), "max")):
                picks.setdefault(idx, []).append(f"{name} {word} ({fmt(col[idx], 'm', 3)})")
    angle = np.linalg.norm(pose[:, 3:], axis=1)
    if np.max(angle) > 1e-3:
        idx = int(np.argmax(angle))
        picks.setdefault(idx, []).append(f"largest rotation ({fmt(angle[idx], 'rad', 3)})")
    chosen = sorted(picks.items(), key=lambda kv: kv[0])[:limit]
    return [(idx, f"t = {t[idx]:.2f} s: " + ", ".join(words)) for idx, words in chosen]


# ============================================================================ the report
class Report:
    """Assembles the page's context from the inputs."""

    def __init__(self, inputs: Inputs) -> None:
        self.inputs = inputs
        self.pictures = Pictures()
        self.absent: list[str] = []

    # ------------------------------------------------------------------ header
    def header(self) -> dict[str, Any]:
        """Robot picture, provenance and wall times."""
        robot: dict[str, Any] = {
            "alt": "The KNTU CDRPM rendered by MuJoCo: a cubic platform held by eight cables "
            "inside a 2 x 4 x 2 m frame",
            "caption": "The robot as the engines see it: models/kntu_cdrpm/scene.xml, drawn "
            "offscreen by MuJoCo (software OpenGL) at the home pose, G at the centre of the "
            "frame.",
        }
        self.pictures.add(shipped_model(), View([0, 0, 0, 1, 0, 0, 0], 960, 600), robot)
        prov = [s.summary.get("provenance", {}) for s in self._all()]
        prov = [p for p in prov if p]

        def values(key: str) -> list[str]:
            return sorted({str(p.get(key)) for p in prov if p.get(key) is not None})

        versions: dict[str, set[str]] = {}
        for p in prov:
            for pkg, ver in p.get("versions", {}).items():
                versions.setdefault(pkg, set()).add(str(ver))
        dates = values("date")
        rows = [
            [cell("results: git commit", "key"), cell(", ".join(values("commit")) or "—")],
            [
                cell("results: date", "key"),
                cell(dates[0] if len(dates) == 1 else f"{dates[0]} to {dates[-1]}")
                if dates
                else cell("—"),
            ],
            [cell("results: CPU", "key"), cell("; ".join(values("cpu")) or "—")],
            [cell("results: Python", "key"), cell(", ".join(values("python")) or "—")],
            [
                cell("results: libraries", "key"),
                cell(", ".join(f"{k} {'/'.join(sorted(v))}" for k, v in sorted(versions.items())))
                if versions
                else cell("—"),
            ],
            [cell("report: built", "key"), cell(time.strftime("%Y-%m-%dT%H:%M:%S%z"))],
            [cell("report: git commit", "key"), cell(_git_commit())],
            [cell("report: tools", "key"), cell(_tool_versions())],
            [
                cell("report: read from", "key"),
                cell(", ".join(str(p) for p in self.inputs.sources)),
            ],
        ]
        self.header_rows = rows
        return {
            "robot": robot,
            "provenance": table(["", ""], rows, cls="keyvalue"),
            "wall_times": self.walls(),
        }

    def walls(self) -> dict[str, Any] | None:
        """Wall time per engine: total over the scenarios and the slowest scenario."""
        per: dict[str, list[tuple[float, str]]] = {}
        for s in self.inputs.scenarios:
            for name, info in s.summary.get("engines", {}).items():
                wall = info.get("wall_time_s")
                if wall is not None:
                    per.setdefault(name, []).append((float(wall), s.id))
        rows = []
        for name, items in per.items():
            slow = max(items)
            rows.append(
                [
                    cell(fg.engine_label(name)),
                    num(len(items)),
                    num(sum(w for w, _ in items), "s", 3),
                    cell(f"{slow[1]}: {fmt(slow[0], 's', 3)}"),
                ]
            )
        demo = self.inputs.demo
        if demo and demo.get("wall_time_s") is not None:
            rows.append(
                [cell("reference demo"), num(1), num(demo["wall_time_s"], "s", 3), cell("—")]
            )
        if not rows:
            return None
        return table(["engine", "scenarios", "total wall time", "slowest"], rows)

    def _all(self) -> list[ScenarioResults]:
        return self.inputs.scenarios + self.inputs.tolerance

    # ------------------------------------------------------------------ verdicts
    def verdicts(self) -> tuple[dict[str, Any], dict[str, Any], str]:
        """Per-scenario verdicts, then every comparison with its tolerance, by scenario."""
        overall: list[Any] = []
        rows: list[Any] = []
        for s in self._all():
            overall.append([cell(s.id, "nowrap"), cell(s.kind), verdict(s.passed)])
            rows.append({"group": f"{s.id} ({s.kind})"})
            for name, c in s.summary.get("comparisons", {}).items():
                check = name.replace("_vs_", " vs ").replace("_", " ")
                if c.get("what"):
                    check += f": {c['what']}"
                if c.get("against") == "reference_massless":
                    check += " (ρ = 0)"
                elif c.get("against") not in (None, "reference"):
                    check += f" ({c['against']})"
                if "error" in c and "max_position_error_m" not in c:
                    rows.append(
                        [
                            cell(check),
                            cell(f"not compared: {c['error']}"),
                            cell("—"),
                            cell("—"),
                            cell("—"),
                            verdict(c.get("passed")),
                        ]
                    )
                    continue
                until = c.get("compared_until_s")
                rows.append(
                    [
                        cell(check),
                        num(c.get("max_position_error_m"), "m"),
                        num(c.get("max_orientation_error_rad"), "rad"),
                        cell(
                            f"{fmt(c.get('position_tolerance_m'), 'm', 1)}, "
                            f"{fmt(c.get('orientation_tolerance_rad'), 'rad', 1)}",
                            "num",
                        ),
                        cell(f"t ≤ {fmt(until, 's', 3)}" if until is not None else "all", "nowrap"),
                        verdict(c.get("passed")),
                    ]
                )
            for engine, m in s.summary.get("tracking", {}).items():
                if "passed" not in m:
                    continue
                rows.append(
                    [
                        cell(f"tracking, {fg.engine_label(engine)}"),
                        num(m.get("max_tracking_position_error_m"), "m"),
                        num(m.get("max_tracking_orientation_error_rad"), "rad"),
                        cell(
                            f"{fmt(m.get('position_error_bound_m'), 'm')}, "
                            f"{fmt(m.get('orientation_error_bound_rad'), 'rad')}",
                            "num",
                        ),
                        cell("all", "nowrap"),
                        verdict(m["passed"]),
                    ]
                )
            for engine, info in s.summary.get("engines", {}).items():
                if info.get("error"):
                    rows.append(
                        [
                            cell(f"engine run, {fg.engine_label(engine)}"),
                            cell(str(info["error"])),
                            cell("—"),
                            cell("runs to the end"),
                            cell("—"),
                            verdict(False),
                        ]
                    )
            if s.kind == "tolerance":
                for which, entry in self._ats_entries(s).items():
                    if entry.get("status", "found") == "found":
                        shown = num(entry.get("radius_m"), "m", 3)
                    else:
                        side = "<" if entry["status"] == "below_bracket" else ">"
                        shown = cell(f"{side} {fmt(entry.get('bound_m'), 'm', 3)}", "num")
                    rows.append(
                        [
                            cell(f"ATS radius, {ANCHOR_NAMES.get(which, which)}"),
                            shown,
                            cell("—"),
                            cell(f"paper: {fmt(self._paper_ats(s, which), 'm')}", "num"),
                            cell("—"),
                            verdict(None),
                        ]
                    )
            if isinstance(rows[-1], dict):
                rows.pop()
        total = len(overall)
        failed = sum(1 for row in overall if row[2]["text"] == "FAIL")
        line = (
            f"{total} scenario{'s' * (total != 1)}, {failed} failing."
            if total
            else "No scenario results were given."
        )
        return (
            table(["scenario", "kind", "verdict"], overall, "Scenarios"),
            table(
                ["check", "position", "orientation", "tolerance", "samples", "verdict"],
                rows,
                "Every comparison: the largest difference from the reference over the compared "
                "samples (massless engines against the reference at ρ = 0), and the closed "
                "loop's largest tracking errors against their bounds",
            ),
            line,
        )

    # ------------------------------------------------------------------ per scenario
    def scenario_section(self, s: ScenarioResults) -> Section:
        """Trajectories, differences, tensions, clips (and snapshots for PD)."""
        sec = Section(s.id, "s-" + anchor(s.id), id=s.id)
        sec.description = str(s.summary.get("description", ""))
        v = verdict(s.passed)
        sec.verdict, sec.verdict_class = v["text"], v["cls"] or ""
        runs = s.runs()
        engines = s.summary.get("engines", {})
        rows = []
        for name, info in engines.items():
            settings = ", ".join(f"{k} {val}" for k, val in info.get("settings", {}).items())
            rows.append(
                [
                    cell(fg.engine_label(name)),
                    cell(settings or "—"),
                    num(info.get("wall_time_s"), "s", 3),
                    num(info.get("clips")),
                    cell(f"failed: {info['error']}", "fail")
                    if info.get("error")
                    else cell("ran", "nowrap"),
                ]
            )
        sec.table(
            table(
                ["engine", "settings", "wall time", "tension clips", "run"],
                rows,
                "Engine runs; a clip is a requested tension outside [tension_min, tension_max] "
                "that the engine was given at the limit",
            )
        )
        if not runs:
            sec.missing("No engine table (<engine>.csv) in this folder: only the summary is shown.")
            return sec
        poses = {
            name: (r.t, np.column_stack([r.states[:, :3], quats_to_rotvecs(r.states[:, 3:7])]))
            for name, r in runs.items()
        }
        sec.figure(
            fg.trajectories(poses, f"{s.id}: pose of the platform, every engine"),
            f"Position and rotation vector against time for {', '.join(runs)}",
            "Position of G in frame A [m] and rotation vector of B relative to A [rad] against "
            "time [s]. Lines of different engines lie on top of one another where they agree.",
        )
        self._difference_figure(sec, s, runs)
        self._tension_figure(sec, s, runs)
        if s.kind == "pd":
            self._snapshots(sec, s, runs)
        return sec

    def _difference_figure(
        self, sec: Section, s: ScenarioResults, runs: dict[str, EngineRun]
    ) -> None:
        curves = []
        tolerances: tuple[float | None, float | None] = (None, None)
        until = None
        for name, c in s.summary.get("comparisons", {}).items():
            engine = name.removesuffix("_vs_reference")
            against = c.get("against", "reference")
            if engine in runs and against in runs:
                d = differences(runs[engine], runs[against])
                if d is not None:
                    label = f"{engine} − {fg.engine_label(against)}"
                    curves.append((label, engine, *d))
                    tolerances = (c.get("position_tolerance_m"), c.get("orientation_tolerance_rad"))
                    until = c.get("compared_until_s", until)
        if "reference" in runs and "reference_massless" in runs:
            d = differences(runs["reference"], runs["reference_massless"])
            if d is not None:
                curves.append(("cable-mass effect: reference − reference, ρ = 0", "reference", *d))
        if not curves:
            sec.missing("No second engine run to compare with the reference.")
            return
        sec.figure(
            fg.differences(curves, tolerances, until, f"{s.id}: differences from the reference"),
            "Position and orientation differences between engines on a log scale",
            "Largest-in-bin difference of each engine from the reference run it is compared "
            "with (massless engines: the reference at ρ = 0), log scale; the dashed red line is "
            f"the tolerance. Exact agreement is drawn at {fg.LOG_FLOOR:g}. The cable-mass "
            "effect (reference at ρ against ρ = 0) is physics, not an error, and has no "
            "tolerance.",
        )

    def _tension_figure(self, sec: Section, s: ScenarioResults, runs: dict[str, EngineRun]) -> None:
        tau = {name: (r.t, r.tensions) for name, r in runs.items() if r.tensions.size}
        if not tau:
            return
        if all(np.ptp(t, axis=0).max() == 0 for _, t in tau.values()):
            first = next(iter(tau.values()))[1][0]
            sec.text(
                "Tensions held constant over the run (open loop): "
                + ", ".join(fmt(x, "", 4) for x in first)
                + " N, cables 1 to "
                + f"{first.size}."
            )
            return
        sec.figure(
            fg.tensions(tau, f"{s.id}: cable tensions"),
            "Cable tensions against time, every engine",
            "Tension applied to each cable [N] against time [s]; colours are cables, line "
            "styles engines (zero-order hold at the control rate).",
        )

    def _snapshots(self, sec: Section, s: ScenarioResults, runs: dict[str, EngineRun]) -> None:
        name = "reference" if "reference" in runs else next(iter(runs))
        run = runs[name]
        pose = np.column_stack([run.states[:, :3], quats_to_rotvecs(run.states[:, 3:7])])
        picks = _extremes(pose, run.t)
        if not picks:
            return
        scenario = s.scenario
        centre = (
            scenario.trajectory.centre
            if scenario is not None and scenario.trajectory is not None
            else pose[0]
        )
        from bench.report.load import rotvecs_to_quats

        ghost = np.r_[centre[:3], rotvecs_to_quats(np.asarray(centre[3:])[None])[0]].tolist()
        stride = max(1, run.t.size // 200)
        trail = run.states[::stride, :3].tolist()
        lookat = (0.5 * (run.states[:, :3].min(axis=0) + run.states[:, :3].max(axis=0))).tolist()
        half = (
            np.abs(scenario.robot.platform_anchors).max(axis=0).tolist()
            if scenario is not None
            else [0.1, 0.1, 0.1]
        )
        model = _model_for(s)
        items = []
        for idx, label in picks:
            item = {"alt": f"{s.id} at {label}", "caption": label}
            view = View(
                run.states[idx, :7].tolist(),
                420,
                320,
                lookat=lookat,
                distance=1.3,
                azimuth=120.0,
                elevation=-35.0,
                ghost=ghost,
                trail=trail,
                ghost_half=half,
            )
            self.pictures.add(model, view, item)
            items.append(item)
        sec.heading("Snapshots at the extremes of the trajectory")
        sec.gallery(
            items,
            f"The platform ({name} run) drawn by MuJoCo at the samples where a component of the "
            "pose is extreme; the translucent orange box is the trajectory's centre pose and the "
            "orange line the path of G.",
        )

    # ------------------------------------------------------------------ paper figures
    def fig4(self) -> Section | None:
        """Free vibration per pairing, with the predicted period and stability."""
        demo = self.inputs.demo or {}
        pairings = [k for k, v in demo.items() if isinstance(v, dict) and "period_exact_s" in v]
        cases = [
            s for s in self.inputs.scenarios if s.kind == "open_loop" and "free_vibration" in s.id
        ]
        if not pairings and not cases:
            self.absent.append("free-vibration runs and reference_demo.json (Fig. 4)")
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
            from cdrpm_ref.analysis import measured_period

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
                rows.append(
                    [cell(label, "key")] + [num(demo[p].get(key), unit, sig) for p in pairings]
                )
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

    def fig6(self) -> Section | None:
        """Radial inertial force of the cables against their tension."""
        items = [s for s in self.inputs.scenarios if s.summary.get("cable_inertia")]
        if not items:
            self.absent.append("runs with cable mass (Fig. 6)")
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
                max(g.summary["cable_inertia"].get("peak_acceleration_m_s2") or [0.0])
                for g in group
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
        series = self._cable_series(best)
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
                "ratio [%], with the paper's 0.1 %. Evaluated by the reference model on the "
                "stored states and tensions (no simulation).",
            )
        else:
            sec.missing(
                f"{best.id}: the scenario file is missing or has changed since the run, so the "
                "forces per sample are not evaluated; the stored maxima are below."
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

    def _cable_series(self, s: ScenarioResults) -> tuple[Array, Array, Array] | None:
        scenario, run = s.scenario, s.run("reference")
        if scenario is None or run is None:
            return None
        from cdrpm_ref import Model
        from cdrpm_ref.integrate import Trajectory
        from cdrpm_ref.outputs import sample_outputs

        stride = max(1, run.t.size // 1500)
        model = Model(scenario.robot, scenario.gravity, scenario.cable_model)  # type: ignore[arg-type]
        out = sample_outputs(
            model,
            Trajectory(run.t[::stride], run.states[::stride], "stored"),
            run.tensions[::stride],
            scenario.disturbance,
        )
        return out["t"], out["tension"], out["radial_inertial"]

    def tracking(self) -> Section | None:
        """Closed-loop tracking errors of every PD scenario."""
        items = [s for s in self.inputs.scenarios if s.summary.get("tracking")]
        if not items:
            self.absent.append("closed-loop (PD) runs: tracking errors and snapshots")
            return None
        sec = Section("Closed-loop tracking errors", "tracking", newpage=True)
        worst_p = max(
            m.get("max_tracking_position_error_m", 0.0)
            for s in items
            for m in s.summary["tracking"].values()
        )
        worst_a = max(
            m.get("max_tracking_orientation_error_rad", 0.0)
            for s in items
            for m in s.summary["tracking"].values()
        )
        sec.claim(
            CLAIMS["tracking"],
            f"the largest error over every PD scenario and engine is {fmt(worst_p, 'm')} and "
            f"{fmt(worst_a, 'rad')} ({fmt(math.degrees(worst_a), 'degree')}): "
            + (
                "inside both bounds"
                if worst_p < PAPER_POSITION_BOUND and worst_a < PAPER_ORIENTATION_BOUND
                else "outside a bound"
            )
            + ".",
        )
        for s in items:
            rows = []
            bounds: tuple[float | None, float | None] = (
                PAPER_POSITION_BOUND,
                PAPER_ORIENTATION_BOUND,
            )
            for engine, m in s.summary["tracking"].items():
                if m.get("position_error_bound_m") is not None:
                    bounds = (m["position_error_bound_m"], m.get("orientation_error_bound_rad"))
                rows.append(
                    [
                        cell(fg.engine_label(engine)),
                        num(m.get("max_tracking_position_error_m"), "m"),
                        num(m.get("max_tracking_orientation_error_rad"), "rad"),
                        num(m.get("peak_tension_N"), "N", 4),
                        num(s.summary.get("engines", {}).get(engine, {}).get("clips")),
                        verdict(m.get("passed")),
                    ]
                )
            sec.heading(s.id)
            scenario = s.scenario
            errors = {}
            if scenario is not None:
                for name, run in s.runs().items():
                    e = tracking_errors(scenario, run)
                    if e is not None:
                        errors[name] = e
            if errors:
                sec.figure(
                    fg.tracking(errors, bounds, f"{s.id}: tracking error, every engine"),
                    f"Tracking errors of {s.id} against time, log scale",
                    "Distance of G from its desired position [m] and angle between the "
                    "platform's orientation and the desired one [rad] against time [s], log "
                    "scale; dashed red: the bounds (the paper's 0.1 mm and 0.05 degree).",
                )
            else:
                sec.missing(
                    f"{s.id}: the engine tables or the unchanged scenario file are missing; "
                    "only the stored maxima are shown."
                )
            sec.table(
                table(
                    [
                        "engine",
                        "max position error",
                        "max orientation error",
                        "peak tension",
                        "clips",
                        "verdict",
                    ],
                    rows,
                )
            )
        return sec

    def _paper_ats(self, s: ScenarioResults, which: str) -> float | None:
        value = s.summary.get(f"paper_ats_{which}_m")
        if value is None and s.scenario is not None and s.scenario.tolerance is not None:
            value = getattr(s.scenario.tolerance, f"paper_ats_{which}")
        return float(value) if value is not None else PAPER_ATS.get(which)

    def _targets(self, s: ScenarioResults) -> tuple[float | None, float | None]:
        p = s.summary.get("target_position_error_m")
        a = s.summary.get("target_orientation_error_rad")
        tol = s.scenario.tolerance if s.scenario is not None else None
        if p is None and tol is not None:
            p, a = tol.target_position_error, tol.target_orientation_error
        return (
            p if p is not None else PAPER_ATS_TARGET[0],
            a if a is not None else PAPER_ATS_TARGET[1],
        )

    @staticmethod
    def _ats_entries(s: ScenarioResults) -> dict[str, dict[str, Any]]:
        """Allowed radius per anchor set: the sweep's ``ats`` entries (``status`` found,
        below_bracket or above_bracket), else the flat ``ats_radius_<set>_m`` keys."""
        ats = s.summary.get("ats")
        if isinstance(ats, dict) and ats:
            return {str(k): v for k, v in ats.items() if isinstance(v, dict)}
        out = {}
        for which in ("fixed", "moving", "both"):
            r = s.summary.get(f"ats_radius_{which}_m")
            if r is not None:
                out[which] = {"status": "found", "radius_m": r}
        return out

    def fig9(self) -> tuple[Section | None, Section | None]:
        """Error against the ATS radius (Fig. 9) and the radii found."""
        items = self.inputs.tolerance
        if not items:
            self.absent.append("tolerance studies (Fig. 9, ATS radii)")
            return None, None
        sec = Section("Fig. 9: error against the ATS radius", "fig9", newpage=True)
        radii_sec = Section("ATS radii found", "ats")
        ours = []
        rows = []
        for s in items:
            curves = normalise_curves(s.summary.get("curves"))
            targets = self._targets(s)
            found = {
                k: v.get("radius_m")
                for k, v in self._ats_entries(s).items()
                if v.get("status", "found") == "found"
            }
            paper = {k: self._paper_ats(s, k) for k in ("fixed", "moving")}
            sec.heading(s.id)
            if s.summary.get("description"):
                sec.text(str(s.summary["description"]))
            if curves:
                sec.figure(
                    fg.ats(curves, targets, found, paper, f"{s.id}: error against ATS radius"),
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
                ours.append(self._fig9_sentence(s.id, curves))
            else:
                sec.missing(f"{s.id}: no curves in its summary.")
            for which, entry in self._ats_entries(s).items():
                pr = paper.get(which)
                r = entry.get("radius_m")
                if entry.get("status", "found") == "found":
                    shown = num(r, "m", 3)
                else:
                    side = "<" if entry["status"] == "below_bracket" else ">"
                    shown = cell(f"{side} {fmt(entry.get('bound_m'), 'm', 3)} (outside the radii)")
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
        ratios = [s.summary.get("sensitivity_ratio") for s in items]
        radii_text = []
        for s in items:
            parts = []
            for which, entry in self._ats_entries(s).items():
                label = {"fixed": "r_ATS", "moving": "s_ATS"}.get(which, which)
                if entry.get("status", "found") == "found":
                    parts.append(f"{label} = {fmt(entry.get('radius_m'), 'm', 3)}")
                else:
                    side = "<" if entry["status"] == "below_bracket" else ">"
                    parts.append(f"{label} {side} {fmt(entry.get('bound_m'), 'm', 3)}")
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
        return sec, radii_sec

    @staticmethod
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

    # ------------------------------------------------------------------ extras
    def integrators(self) -> Section | None:
        """IDA against the explicit integrators: accuracy and time."""
        demo = (self.inputs.demo or {}).get("integrators")
        ida_runs = [
            s
            for s in self.inputs.scenarios
            if s.summary.get("engines", {}).get("reference", {}).get("settings", {}).get("method")
            == "IDA"
        ]
        if not demo and not ida_runs:
            self.absent.append("IDA against explicit integration (reference_demo.json)")
            return None
        sec = Section("Implicit (IDA) against explicit integration", "ida", newpage=True)
        rows = []
        if demo:
            methods = sorted({k.split("_", 1)[0] for k in demo})
            for m in methods:
                rows.append(
                    [
                        cell(m),
                        cell(
                            {
                                "IDA": "implicit form, eq. (13), SUNDIALS IDA (BDF)",
                                "DOP853": "explicit form, adaptive Runge-Kutta 8(5,3)",
                                "RK4": "explicit form, fixed-step RK4 at 1 kHz",
                            }.get(m, m)
                        ),
                        num(demo.get(f"{m}_position_error_m"), "m")
                        if m != "DOP853"
                        else cell("baseline"),
                        num(demo.get(f"{m}_orientation_error_rad"), "rad")
                        if m != "DOP853"
                        else cell("baseline"),
                        num(demo.get(f"{m}_wall_time_s"), "s", 3),
                    ]
                )
            sec.claim(
                CLAIMS["ida"],
                f"over 5 s of non-symmetric open-loop motion IDA agrees with DOP853 to "
                f"{fmt(demo.get('IDA_position_error_m'), 'm')} and RK4 at 1 kHz to "
                f"{fmt(demo.get('RK4_position_error_m'), 'm')}: the accelerations enter "
                "linearly, so the model has an explicit form and Runge-Kutta integrates it "
                "(docs/cable_dynamics.md).",
            )
            sec.figure(
                fg.integrators(
                    methods,
                    [demo.get(f"{m}_wall_time_s") for m in methods],
                    [demo.get(f"{m}_position_error_m") for m in methods],
                    [demo.get(f"{m}_orientation_error_rad") for m in methods],
                ),
                "Accuracy and wall time per integrator",
                "Left: largest difference from DOP853 (rtol 1e-11) over the run, position [m] "
                "and orientation [rad], log scale. Right: wall-clock time [s] of each "
                "integrator on the same 5 s run, one core (reference_demo.json).",
            )
        else:
            sec.missing("reference_demo.json absent: no IDA-against-explicit comparison.")
        sec.table(
            table(
                [
                    "method",
                    "form",
                    "position difference from DOP853",
                    "orientation difference",
                    "wall time",
                ],
                rows,
                "Same 5 s open-loop run (plain pairing, ρ = 0.007 kg/m, unequal tensions)",
            )
        )
        for s in ida_runs:
            sec.text(f"{s.id} ran the reference engine with IDA.")
        return sec

    def cable_mass(self) -> Section | None:
        """The cable-mass effect: reference at rho against rho = 0."""
        items = [s for s in self.inputs.scenarios if s.summary.get("cable_mass_effect")]
        demo = self.inputs.demo or {}
        pairings = [k for k, v in demo.items() if isinstance(v, dict) and "period_rho_0.007_s" in v]
        if not items and not pairings:
            self.absent.append("cable-mass effect (no run with a massless reference)")
            return None
        sec = Section("Cable-mass effect", "mass")
        rows = []
        for s in items:
            e = s.summary["cable_mass_effect"]
            rows.append(
                [
                    cell(s.id),
                    num(s.summary.get("robot", {}).get("cable_density_kg_m"), "kg/m", 3),
                    num(e.get("max_position_error_m"), "m"),
                    num(e.get("max_orientation_error_rad"), "rad"),
                    num(e.get("compared_until_s"), "s", 3),
                ]
            )
        lengthening = []
        for p in pairings:
            d = demo[p]
            if d.get("period_exact_s"):
                rel = d["period_rho_0.007_s"] / d["period_exact_s"] - 1.0
                lengthening.append(f"{p} {fmt(100 * rel, '%', 3)}")
        sec.claim(
            CLAIMS["mass"],
            "massless engines (MuJoCo, Pinocchio) are compared with the reference at ρ = 0, and "
            "the difference the cables' mass makes is reported here, not as an error"
            + (
                f"; it lengthens the free-vibration period by {', '.join(lengthening)}"
                if lengthening
                else ""
            )
            + ". On the crossed pairing the two runs part once the unstable rotation has grown, "
            "so its whole-run figure is large.",
        )
        if items:
            labels = [s.id for s in items]
            sec.figure(
                fg.bars(
                    labels,
                    {
                        "position [m]": [
                            s.summary["cable_mass_effect"].get("max_position_error_m", float("nan"))
                            for s in items
                        ],
                        "orientation [rad]": [
                            s.summary["cable_mass_effect"].get(
                                "max_orientation_error_rad", float("nan")
                            )
                            for s in items
                        ],
                    },
                    "largest difference, reference at ρ against ρ = 0 [m or rad]",
                    "Cable-mass effect over each whole run",
                ),
                "Cable-mass effect per scenario, log scale",
                "Largest difference over the whole run between the reference with cable mass and "
                "without, position [m] and orientation [rad], log scale.",
            )
        sec.table(
            table(
                [
                    "scenario",
                    "cable density",
                    "max position difference",
                    "max orientation difference",
                    "over t ≤",
                ],
                rows,
            )
        )
        return sec

    def perf(self) -> Section:
        """The performance table, when perf.json exists."""
        sec = Section("Performance", "perf")
        perf = self.inputs.perf
        if perf is None:
            sec.missing("Not measured yet: no perf/perf.json beside these results.")
            self.absent.append("performance (perf/perf.json)")
            return sec
        sec.text(f"From {self.inputs.perf_path}.")
        for caption, t in perf_tables(perf):
            t["caption"] = caption
            sec.table(t)
        return sec


def num_pair(pos: Any, ang: Any) -> dict[str, Any]:
    """``<position> m, <angle> rad`` in one numeric cell."""
    return cell(f"{fmt(pos, 'm')}, {fmt(ang, 'rad')}", "num")


def _unit_of(component: str) -> str:
    return "rad" if component.startswith("r") else "m"


def _block_curves(block: Any, n: int) -> dict[str, Any]:
    """Percentile curves of one error block of ``bench.cases.tolerance.summarise``."""
    out: dict[str, Any] = {}
    if not isinstance(block, dict):
        return out
    for key, name in (("position_m", "position"), ("orientation_rad", "orientation")):
        stats = block.get(key)
        if isinstance(stats, dict) and isinstance(stats.get("p"), list) and len(stats["p"]) == n:
            out[name] = stats["p"]
    comps = block.get("components_p")
    if isinstance(comps, dict):
        out["components"] = {
            f"{c}_{_unit_of(c)}": v for c, v in comps.items() if isinstance(v, list) and len(v) == n
        }
    return out


def normalise_curves(raw: Any) -> dict[str, dict[str, Any]]:
    """Fig. 9 curves from a tolerance summary, keyed by anchor set.

    Two layouts are read. The sweep's (``bench.cases.tolerance.summarise``)::

        {set: {"radius_m": [...], "failed": [...],
               "tracking": {"position_m": {"p": [...]}, "orientation_rad": {"p": [...]},
                            "components_p": {"x": [...], ..., "rz": [...]}},
               "induced": {...same...}}}

    gives ``position`` / ``orientation`` from ``tracking`` (the error against the desired
    trajectory, as in the paper), ``position_induced`` / ``orientation_induced`` from
    ``induced`` (the error the tolerances add to the nominal closed loop) and the components
    from ``induced`` (else ``tracking``). A flat one::

        {set: {"radius_m": [...], "position_p95_m": [...], "orientation_p95_rad": [...],
               "components": {"x_m": [...], ..., "rz_rad": [...]}}}

    is read as is (any percentile). Lists whose length is not that of ``radius_m`` are
    dropped, and so are sets without radii.
    """
    if not isinstance(raw, dict):
        return {}
    out: dict[str, dict[str, Any]] = {}
    for name, curve in raw.items():
        if not isinstance(curve, dict) or not curve.get("radius_m"):
            continue
        n = len(curve["radius_m"])
        item: dict[str, Any] = {"radius_m": list(curve["radius_m"])}
        if "tracking" in curve or "induced" in curve:
            tracking = _block_curves(curve.get("tracking"), n)
            induced = _block_curves(curve.get("induced"), n)
            item.update({k: v for k, v in tracking.items() if k != "components"})
            for key in ("position", "orientation"):
                if key in induced:
                    item[f"{key}_induced"] = induced[key]
            comps = induced.get("components") or tracking.get("components")
            if comps:
                item["components"] = comps
            if isinstance(curve.get("failed"), list) and len(curve["failed"]) == n:
                item["failed"] = curve["failed"]
        else:
            for key, value in curve.items():
                if not isinstance(value, list) or len(value) != n:
                    continue
                if key.startswith("position") and key.endswith("_m"):
                    item.setdefault("position", value)
                elif key.startswith("orientation") and key.endswith("_rad"):
                    item.setdefault("orientation", value)
            comps = curve.get("components")
            if isinstance(comps, dict):
                item["components"] = {
                    k: v for k, v in comps.items() if isinstance(v, list) and len(v) == n
                }
        order = sorted(range(n), key=lambda k: float(item["radius_m"][k]))
        for key, value in list(item.items()):
            if isinstance(value, list):
                item[key] = [value[k] for k in order]
        if "components" in item:
            item["components"] = {k: [v[i] for i in order] for k, v in item["components"].items()}
        out[str(name)] = item
    return out


def perf_tables(perf: Any) -> list[tuple[str, dict[str, Any]]]:
    """Tables from perf.json: ``{"rows": [{...}, ...]}``, a list of flat dicts, or a dict of
    them; any other shape becomes a key/value table."""
    if isinstance(perf, dict) and isinstance(perf.get("rows"), list):
        records, rest = perf["rows"], {k: v for k, v in perf.items() if k != "rows"}
    elif isinstance(perf, list):
        records, rest = perf, {}
    elif isinstance(perf, dict) and perf and all(isinstance(v, dict) for v in perf.values()):
        records, rest = [{"case": k, **v} for k, v in perf.items()], {}
    else:
        records, rest = [], perf if isinstance(perf, dict) else {"value": perf}
    out = []
    records = [r for r in records if isinstance(r, dict)]
    if records:
        headers: list[str] = []
        for r in records:
            headers += [k for k in r if k not in headers and not isinstance(r[k], dict | list)]
        rows = [[_perf_cell(r.get(h), h) for h in headers] for r in records]
        out.append(("Performance", table(headers, rows)))
    flat = [
        [cell(str(k)), _perf_cell(v, str(k))] for k, v in rest.items() if not isinstance(v, list)
    ]
    if flat:
        out.append(("Settings and machine", table(["key", "value"], flat)))
    return out


def _perf_cell(value: Any, key: str) -> dict[str, Any]:
    if isinstance(value, bool) or value is None:
        return cell(fmt(value))
    if isinstance(value, int | float):
        unit = key.rsplit("_", 1)[-1] if "_" in key else ""
        unit = unit if unit in ("s", "ms", "us", "Hz", "m", "rad", "N") else ""
        return num(value, unit, 4)
    if isinstance(value, dict):
        return cell(", ".join(f"{k} {v}" for k, v in value.items()))
    return cell(str(value))


def _git_commit() -> str:
    try:
        out = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            check=True,
            cwd=ROOT,
            timeout=10,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            cwd=ROOT,
            timeout=10,
        ).stdout.strip()
        return out + (" (with uncommitted changes)" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def _tool_versions() -> str:
    parts = []
    for pkg in ("matplotlib", "jinja2", "mujoco"):
        try:
            parts.append(f"{pkg} {metadata.version(pkg)}")
        except metadata.PackageNotFoundError:
            parts.append(f"{pkg} absent")
    exe = find_chromium()
    if exe is not None:
        try:
            version = subprocess.run(
                [str(exe), "--version"], capture_output=True, text=True, timeout=30
            ).stdout.strip()
            parts.append(version or "chromium")
        except (OSError, subprocess.SubprocessError):
            parts.append("chromium")
    return ", ".join(parts)


def _count(n: int, noun: str) -> str:
    plural = noun[:-1] + "ies" if noun.endswith("y") else noun + "s"
    return f"{n} {noun if n == 1 else plural}"


def render_html(context: dict[str, Any]) -> str:
    """The page from the template and its context."""
    import jinja2

    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(TEMPLATES),
        autoescape=jinja2.select_autoescape(["html", "j2"]),
        trim_blocks=True,
        lstrip_blocks=True,
        undefined=jinja2.StrictUndefined,
    )
    context = dict(context, css=(TEMPLATES / "report.css").read_text())
    return env.get_template("report.html.j2").render(**context).lstrip()


def build_context(inputs: Inputs) -> dict[str, Any]:
    """Every section of the page, pictures drawn."""
    start = time.perf_counter()
    report = Report(inputs)
    head = report.header()
    overall, detail, line = report.verdicts()
    scenarios = [report.scenario_section(s) for s in inputs.scenarios]
    paper = [report.fig4(), report.fig6(), report.tracking(), *report.fig9()]
    extras = [report.integrators(), report.cable_mass(), report.perf()]
    report.pictures.draw()
    robot = head["robot"]
    if not robot.get("uri"):
        robot["reason"] = report.pictures.failure or "not rendered"
    for sec in scenarios:
        for block in sec.blocks:
            if block["kind"] == "gallery" and not all(i.get("uri") for i in block["pictures"]):
                block.update(kind="missing", text=f"Snapshots not drawn: {report.pictures.failure}")
    n = len(inputs.scenarios)
    return {
        "title": "cdrpm-bench: KNTU CDRPM dynamics, three engines",
        "lede": (
            "Validation of the cable-driven parallel robot of Aref, Gholami and Taghirad (KNTU "
            "CDRPM) on three engines: the reference Newton-Euler model with cable mass, MuJoCo "
            f"and Pinocchio. Built from stored results ({_count(n, 'scenario')}"
            + (f", {_count(len(inputs.tolerance), 'tolerance study')}" if inputs.tolerance else "")
            + "); nothing is simulated. SI units, angles in radians."
        ),
        "robot": robot,
        "provenance": head["provenance"],
        "wall_times": head["wall_times"],
        "verdict_line": line,
        "verdicts_overall": overall,
        "verdicts": detail,
        "absent": report.absent,
        "scenarios": scenarios,
        "paper": [p for p in paper if p is not None],
        "extras": [e for e in extras if e is not None],
        "footer": (
            f"Made by `cdrpm-bench report` in {time.perf_counter() - start:.1f} s (before "
            "printing). The PDF is Chromium's print of this page."
        ),
    }


def build_report(results: list[Path], out: Path) -> tuple[Path, Path]:
    """Build ``index.html`` and ``report.pdf`` from stored results.

    Args:
        results: scenario folders (``<id>/summary.json``), folders holding them (e.g.
            ``reports/results``), or side files (``reference_demo.json``, ``perf.json``).
            ``reference_demo.json`` and ``perf/perf.json`` are also looked for beside and above
            each folder.
        out: output folder, created if needed.

    Returns:
        The paths of ``index.html`` and ``report.pdf``.

    Raises:
        ReportError: no results under the paths, or a path that does not exist.
        ChromiumError: Chromium is missing or fails to print (``index.html`` is written).
    """
    inputs = collect([Path(p) for p in results])
    out.mkdir(parents=True, exist_ok=True)
    html = render_html(build_context(inputs))
    index = out / "index.html"
    write_atomic(index, html)
    pdf = print_pdf(index, out / "report.pdf")
    return index, pdf
