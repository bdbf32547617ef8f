"""One section per robot of the library (``bench/models/<robot>/robot.toml``): its picture drawn by
MuJoCo at the home pose, where the model comes from, and its scenarios' results gathered from
their stored summaries, each with its verdict.

The results are read, never recomputed: the static balance's ``statics`` entry (its tensions
against their limits, the net wrench at home), the free vibration's equilibrium with the
eigenvalues of ``M^-1 K`` and their frequencies, the PD circle's tracking errors and the
engines' agreement, the workspaces' volume fractions and the cable-effects study. A scenario
whose summary is absent reads "not run"; a summary written before it stored an entry reads
"not stored". The robot's own facts (cables, mass, sizes) come from its ``robot.toml``.

The picture uses the MJCF the scenario sections generate for the same robot (name
``robot``), so MuJoCo draws it in the same child process as that robot's PD snapshots: it
adds one view, not one process. Robots without any result get no picture.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

import bench.robots.mjcf as mjcf
from bench.report.cells import cell, fmt, table, verdict
from bench.report.load import ScenarioResults
from bench.report.page import Report, Section
from bench.report.paper import PAPER_ORIENTATION_BOUND, PAPER_POSITION_BOUND
from bench.report.render import View
from bench.robots.folders import MODELS_ROOT
from bench.scenario.sections import read_robot
from bench.scenario.table import Table
from cdrpm_ref import CdrpmError, Robot
from cdrpm_ref.rotation import matrix_to_quat

#: The robot library (package data).
MODELS = MODELS_ROOT
#: The preset's folder: its scenarios are the paper's, not generated ones.
PRESET = "kntu_cdrpm"
#: The preset's scenarios that play the library's parts.
PRESET_IDS = {
    "static_balance": "open_loop.static_balance",
    "free_vibration": "open_loop.free_vibration_crossed",
    "pd_circle": "pd.circle_xy",
    "workspace_gravity": "workspace.crossed_gravity",
    "workspace_box": "workspace.crossed_box",
    "cable_effects": "cable_effects.kntu_cdrpm",
}
#: The picture's size [px] and the camera's distance per metre of the robot's extent.
WIDTH, HEIGHT = 640, 360
FRAMING = 1.4
#: Significant digits of the figures.
SIG = 3


def robot_folders(root: Path = MODELS) -> list[Path]:
    """Every model folder with a ``robot.toml``: the preset first, then by name."""
    folders = sorted(p.parent for p in root.glob("*/robot.toml"))
    return sorted(folders, key=lambda p: (p.name != PRESET, p.name))


def scenario_ids(name: str) -> dict[str, str]:
    """Part (``static_balance``, ..., ``cable_effects``) -> scenario id of a robot."""
    if name == PRESET:
        return dict(PRESET_IDS)
    parts = ("static_balance", "free_vibration", "pd_circle", "workspace_gravity")
    ids = {p: f"library.{name}.{p}" for p in (*parts, "workspace_box")}
    return {**ids, "cable_effects": f"cable_effects.{name}"}


def _robot(folder: Path) -> Robot:
    path = folder / "robot.toml"
    return read_robot(Table(str(path), "", tomllib.loads(path.read_text())), folder)


def _source(folder: Path) -> str:
    """Where the model comes from, in one sentence."""
    caspr = folder / "caspr"
    if caspr.is_dir():
        files = sorted(p.name for p in caspr.glob("*_bodies.xml")) + sorted(
            p.name for p in caspr.glob("*_cables.xml")
        )
        return (
            "Imported from CASPR's model library (BSD 3-Clause) by cdrpm-bench import-caspr: "
            f"bench/models/{folder.name}/caspr/ ({', '.join(files) or 'its XML files'}), converted "
            f"into bench/models/{folder.name}/robot.toml and its MJCF."
        )
    return (
        "The paper's robot (Table I), the preset Robot.kntu_cdrpm() with the crossed "
        f"pairing, written as bench/models/{folder.name}/robot.toml by the importer's writer."
    )


def _facts(robot: Robot) -> str:
    """Cables, mass, inertia, frame and platform sizes, limits: one paragraph."""
    extent = np.ptp(robot.frame_anchors, axis=0)
    platform = np.ptp(robot.platform_anchors, axis=0)
    lo, hi = robot.tension_min, robot.tension_max
    limits = (
        f"{fmt(lo[0], '', SIG)} to {fmt(hi[0], 'N', SIG)} for every cable"
        if robot.uniform_limits
        else f"{fmt(lo.min(), '', SIG)} to {fmt(hi.max(), 'N', SIG)} (per cable)"
    )
    moments = np.linalg.eigvalsh(robot.inertia)
    return (
        f"{robot.n_cables} cables; platform mass {fmt(robot.mass, 'kg', SIG)}, principal "
        f"moments of inertia {', '.join(fmt(m, '', SIG) for m in moments)} kg m²; frame "
        f"anchors' extent {' × '.join(fmt(x, '', SIG) for x in extent)} m (diagonal "
        f"{fmt(float(np.linalg.norm(extent)), 'm', SIG)}), platform anchors' extent "
        f"{' × '.join(fmt(x, '', SIG) for x in platform)} m; tension limits {limits}; cable "
        f"density {fmt(robot.cable_density, 'kg/m', SIG)}; home: G at "
        f"({', '.join(fmt(x, '', SIG) for x in robot.home_position)}) m."
    )


def _picture(report: Report, sec: Section, name: str, robot: Robot) -> None:
    """Queue the robot at its home pose, the whole frame in view."""
    rot = robot.home_rotation
    points = np.vstack([robot.frame_anchors, robot.home_position + robot.platform_anchors @ rot.T])
    lo, hi = points.min(axis=0), points.max(axis=0)
    view = View(
        [*robot.home_position.tolist(), *matrix_to_quat(rot).tolist()],
        WIDTH,
        HEIGHT,
        lookat=(0.5 * (lo + hi)).tolist(),
        distance=FRAMING * float(np.linalg.norm(hi - lo)),
        azimuth=135.0,
        elevation=-25.0,
    )
    model = ("robot", mjcf.robot_mjcf(robot, "robot"), mjcf.scene_mjcf(robot, "robot"))
    block = {
        "kind": "figure",
        "alt": f"{name} drawn by MuJoCo at its home pose",
        "caption": f"{name} drawn offscreen by MuJoCo from the MJCF generated for "
        f"bench/models/{name}/robot.toml, at the home pose: the frame's anchors and edges, the "
        "cables, the platform.",
    }
    report.pictures.add(model, view, block)  # fills block["uri"] when drawn
    sec.blocks.append(block)


def _comparison(s: ScenarioResults) -> str:
    """The engines' largest difference from the reference and the tolerance."""
    comps = [c for c in s.summary.get("comparisons", {}).values() if isinstance(c, dict)]
    if not comps:
        return "no engine compared with the reference"
    pos = max(float(c.get("max_position_error_m", math.nan)) for c in comps)
    ang = max(float(c.get("max_orientation_error_rad", math.nan)) for c in comps)
    tol_p = min(float(c.get("position_tolerance_m", math.nan)) for c in comps)
    tol_a = min(float(c.get("orientation_tolerance_rad", math.nan)) for c in comps)
    return (
        f"engines against the reference: largest difference {fmt(pos, 'm', SIG)} and "
        f"{fmt(ang, 'rad', SIG)} (tolerances {fmt(tol_p, 'm', SIG)}, {fmt(tol_a, 'rad', SIG)})"
    )


def _coords(values: list[float]) -> str:
    """Coordinates [m] for a reader: roundoff below 1e-12 of the largest shown as 0."""
    scale = max([1.0, *(abs(float(v)) for v in values)])
    return ", ".join(fmt(v if abs(float(v)) > 1e-12 * scale else 0.0, "", SIG) for v in values)


def _row(what: str, sid: str, text: str, v: dict[str, Any]) -> list[dict[str, Any]]:
    return [cell(what), cell(sid, "nowrap"), cell(text), v]


def _not_run(what: str, sid: str) -> list[dict[str, Any]]:
    return _row(what, sid, "not run: no summary of this scenario in these results", _info("—"))


def _not_stored(what: str, sid: str) -> list[dict[str, Any]]:
    return _row(what, sid, "not stored in this summary (run before it kept them)", _info("—"))


def _info(text: str) -> dict[str, Any]:
    return cell(text, "info")


def _statics_rows(s: ScenarioResults | None, sid: str) -> list[list[dict[str, Any]]]:
    what = "tensions at home (force distribution)"
    if s is None:
        return [_not_run(what, sid), _not_run("static balance: engines", sid)]
    st = s.summary.get("statics")
    if isinstance(st, dict) and st.get("tensions_N"):
        tau = np.asarray(st["tensions_N"], dtype=float)
        lo, hi = st.get("tension_min_N", []), st.get("tension_max_N", [])
        within, held = st.get("within_limits"), st.get("held_at_start")
        text = (
            f"{tau.size} tensions {fmt(tau.min(), '', SIG)} to {fmt(tau.max(), 'N', SIG)}, "
            + ("within" if within else "outside")
            + f" their limits {fmt(min(lo, default=None), '', SIG)} to "
            f"{fmt(max(hi, default=None), 'N', SIG)} (margin "
            f"{fmt(st.get('limit_margin_N'), 'N', SIG)}); net force at rest at the start "
            f"{fmt(st.get('start_force_N'), 'N', SIG)}, moment "
            f"{fmt(st.get('start_moment_N_m'), 'N m', SIG)}: " + ("held" if held else "not held")
        )
        first = _row(what, sid, text, verdict(bool(within and held)))
    else:
        first = _not_stored(what, sid)
    return [first, _row("static balance: engines", sid, _comparison(s), verdict(s.passed))]


def _vibration_rows(s: ScenarioResults | None, sid: str) -> list[list[dict[str, Any]]]:
    what = "equilibrium under constant tensions (M⁻¹K)"
    if s is None:
        return [_not_run(what, sid), _not_run("free vibration: engines", sid)]
    st = s.summary.get("statics")
    eq = st.get("equilibrium") if isinstance(st, dict) else None
    if isinstance(eq, dict) and eq.get("found"):
        vals = [float(v) for v in eq.get("eigenvalues_per_s2", [])]
        freqs = [f for f in eq.get("frequencies_hz", []) if f is not None]
        stable = bool(eq.get("stable"))
        text = (
            f"equilibrium at G = ({_coords(eq.get('position_m', []))}) m, "
            f"{fmt(eq.get('distance_from_start_m'), 'm', SIG)} from the start; "
            + ("stable" if stable else "unstable")
            + f": eigenvalues of M⁻¹K {', '.join(fmt(v, '', SIG) for v in vals)} s⁻²; "
            + (
                f"frequencies {', '.join(fmt(f, '', SIG) for f in freqs)} Hz"
                if freqs
                else "no positive eigenvalue"
            )
        )
        first = _row(what, sid, text, _info("stable" if stable else "unstable"))
    elif isinstance(eq, dict):
        text = f"no equilibrium found near the start ({eq.get('iterations')} Newton steps)"
        first = _row(what, sid, text, _info("—"))
    else:
        first = _not_stored(what, sid)
    return [first, _row("free vibration: engines", sid, _comparison(s), verdict(s.passed))]


def _pd_rows(s: ScenarioResults | None, sid: str) -> list[list[dict[str, Any]]]:
    what = "PD circle: tracking error"
    if s is None:
        return [_not_run(what, sid), _not_run("PD circle: engines", sid)]
    track = {k: v for k, v in s.summary.get("tracking", {}).items() if isinstance(v, dict)}
    if track:
        parts, ok = [], True
        for engine, t in track.items():
            pos = t.get("max_tracking_position_error_m")
            ang = t.get("max_tracking_orientation_error_rad")
            parts.append(f"{engine} {fmt(pos, 'm', SIG)}, {fmt(ang, 'rad', SIG)}")
            bound = t.get("passed")
            if bound is None:
                bound = (
                    pos is not None
                    and ang is not None
                    and pos < PAPER_POSITION_BOUND
                    and ang < PAPER_ORIENTATION_BOUND
                )
            ok = ok and bool(bound)
        text = (
            "largest error along the run: "
            + "; ".join(parts)
            + " (against the scenario's bounds, else the paper's 0.1 mm and 0.05°)"
        )
        first = _row(what, sid, text, verdict(ok))
    else:
        first = _row(what, sid, "no tracking error in this summary", _info("—"))
    return [first, _row("PD circle: engines", sid, _comparison(s), verdict(s.passed))]


def _workspace_row(what: str, s: ScenarioResults | None, sid: str) -> list[dict[str, Any]]:
    if s is None:
        return _not_run(what, sid)
    fractions = s.summary.get("volume_fraction", {})
    if not isinstance(fractions, dict) or not fractions:
        return _row(what, sid, "no volume fraction in this summary", verdict(s.passed))
    shown = []
    for criterion, values in fractions.items():
        vals = values if isinstance(values, list) else [values]
        shown.append(
            f"{criterion} " + ", ".join(fmt(100.0 * float(v), "", SIG) + "%" for v in vals)
        )
    text = (
        "volume fractions of the grid (capacity margin): "
        + "; ".join(shown)
        + f"; {s.summary.get('disagreements', '?')} poses where the LP disagrees"
    )
    return _row(what, sid, text, verdict(s.passed))


def _effects_row(s: ScenarioResults | None, sid: str) -> list[dict[str, Any]]:
    what = "cable effects against rigid massless cables"
    if s is None:
        return _not_run(what, sid)
    effects = s.summary.get("effects", {})
    if not isinstance(effects, dict) or not effects:
        return _row(what, sid, "no effect in this summary", verdict(s.passed))
    parts, over = [], []
    for effect, d in effects.items():
        if not isinstance(d, dict):
            continue
        parts.append(
            f"{effect} {fmt(d.get('dynamic_position_m'), 'm', SIG)}, "
            f"{fmt(d.get('dynamic_orientation_rad'), 'rad', SIG)}"
        )
        if d.get("exceeds"):
            over.append(f"{effect} ({', '.join(str(b) for b in d['exceeds'])})")
    text = (
        "largest pose error along the PD window: "
        + "; ".join(parts)
        + "; above a bound: "
        + (", ".join(over) if over else "none")
    )
    return _row(what, sid, text, verdict(s.passed))


def robot_section(report: Report, folder: Path, found: dict[str, ScenarioResults]) -> Section:
    """The section of one robot: picture, source, facts and its results' table."""
    name = folder.name
    sec = Section(f"Robot {name}", f"robot-{name}")
    ids = scenario_ids(name)
    mine = {part: found.get(sid) for part, sid in ids.items()}
    try:
        robot = _robot(folder)
    except (OSError, ValueError, CdrpmError) as exc:
        sec.missing(f"bench/models/{name}/robot.toml cannot be read: {exc}")
        robot = None
    if robot is not None and any(s is not None for s in mine.values()):
        _picture(report, sec, name, robot)
    sec.text(_source(folder))
    if robot is not None:
        sec.text(_facts(robot))
    if not any(s is not None for s in mine.values()):
        sec.missing(
            f"Not run: none of {name}'s scenarios ({', '.join(ids.values())}) is in these "
            "results, so nothing is shown and no picture is drawn."
        )
        return sec
    rows = [
        *_statics_rows(mine["static_balance"], ids["static_balance"]),
        *_vibration_rows(mine["free_vibration"], ids["free_vibration"]),
        *_pd_rows(mine["pd_circle"], ids["pd_circle"]),
        _workspace_row(
            "workspace, gravity alone", mine["workspace_gravity"], ids["workspace_gravity"]
        ),
        _workspace_row("workspace, wrench box", mine["workspace_box"], ids["workspace_box"]),
        _effects_row(mine["cable_effects"], ids["cable_effects"]),
    ]
    sec.table(
        table(
            ["what", "scenario", "stored result", "verdict"],
            rows,
            f"{name}: each figure as its scenario's summary stores it. PASS / FAIL is the "
            "scenario's verdict (the engines against the reference within its tolerances, "
            "the workspace methods agreeing, the cable study's own); the tensions pass when "
            "every one lies within its limits and they hold the platform at rest at the "
            "start; the equilibrium's stability under constant tensions is a property of the "
            "robot, not a check.",
        )
    )
    return sec


def robot_sections(report: Report) -> list[Section]:
    """One section per library robot, when any of them has a result (else none, and the
    robots are named as absent)."""
    found = {s.id: s for s in report.all_results()}
    folders = robot_folders()
    if not any(sid in found for f in folders for sid in scenario_ids(f.name).values()):
        report.absent.append("the robot library's scenarios (no result of any robot)")
        return []
    return [robot_section(report, folder, found) for folder in folders]
