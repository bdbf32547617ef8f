"""One section per scenario: trajectories overlaid, differences from the reference on a log
scale, tensions, clips, and for PD runs snapshots at the extremes of the trajectory."""

from __future__ import annotations

import pickle
from collections.abc import Callable
from typing import Any

import numpy as np

import bench.report.figures as fg
from bench.report.cells import anchor, cell, fmt, num, table, verdict
from bench.report.load import Inputs, ScenarioResults, differences
from bench.report.page import Report, Section
from bench.report.render import View, shipped_model
from bench.store.results import EngineRun
from cdrpm_ref.rotation import Array, quat_to_rotvec_many, rotvec_to_quat_many


def _pose(run: EngineRun) -> Array:
    """Position of G in frame A [m] and rotation vector of B relative to A [rad], one row of
    six per sample."""
    return np.column_stack([run.states[:, :3], quat_to_rotvec_many(run.states[:, 3:7])])


def _model_for(s: ScenarioResults) -> tuple[str, str, str]:
    """The MJCF of a scenario's robot (generated as the engines do), else the shipped one."""
    scenario = s.scenario
    if scenario is None:
        return shipped_model()
    import bench.robots.mjcf as mjcf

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


def scenario_section(report: Report, s: ScenarioResults) -> Section:
    """Trajectories, differences, tensions, clips (and snapshots for PD)."""
    sec = Section(s.id, "s-" + anchor(s.id), id=s.id)
    sec.description = str(s.summary.get("description", ""))
    for warning in s.summary.get("warnings", []):  # e.g. a rank-deficient start (open loop)
        sec.missing(f"Warning: {warning}")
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
    poses = {name: (r.t, _pose(r)) for name, r in runs.items()}
    sec.figure(
        fg.trajectories(poses, f"{s.id}: pose of the platform, every engine"),
        f"Position and rotation vector against time for {', '.join(runs)}",
        "Position of G in frame A [m] and rotation vector of B relative to A [rad] against "
        "time [s]. Lines of different engines lie on top of one another where they agree.",
    )
    _difference_figure(sec, s, runs)
    _tension_figure(sec, s, runs)
    if s.kind == "pd":
        _snapshots(report, sec, s, runs)
    return sec


def scenario_sections(
    report: Report, scenarios: list[ScenarioResults]
) -> Callable[[], list[Section]]:
    """Start :func:`scenario_section` for every scenario, on the workers of the open
    :func:`fg.deferred` block when there is one (each loads its tables, draws and saves its
    figures there); returns the function that waits for the sections, in order, their
    pictures queued on ``report``."""
    pool = fg.current_pool()
    if pool is None or not scenarios:
        built = [scenario_section(report, s) for s in scenarios]
        return lambda: built
    # each scenario pickled here, at once, as its folder and summary: the pool's feeder thread
    # would pickle the objects themselves later, while other sections fill their caches
    futures = [
        pool.submit(section_apart, pickle.dumps(ScenarioResults(s.folder, s.summary)))
        for s in scenarios
    ]

    def wait() -> list[Section]:
        out = []
        for future in futures:
            sec, queued = future.result()
            report.pictures.take(queued)
            out.append(sec)
        return out

    return wait


def section_apart(blob: bytes) -> tuple[Section, list[Any]]:
    """:func:`scenario_section` in a worker process, for a pickled :class:`ScenarioResults`:
    the section, its figures saved, and the pictures it queued
    (:meth:`bench.report.page.Pictures.queued`)."""
    s = pickle.loads(blob)
    report = Report(Inputs([s], [], None, None, []))
    sec = scenario_section(report, s)
    return sec, report.pictures.queued()


def _difference_figure(sec: Section, s: ScenarioResults, runs: dict[str, EngineRun]) -> None:
    """Differences from the reference [m], [rad] on a log scale, with the tolerance."""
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


def _tension_figure(sec: Section, s: ScenarioResults, runs: dict[str, EngineRun]) -> None:
    """Cable tensions [N] against time [s], or one line when they are held constant."""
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


def _snapshots(
    report: Report, sec: Section, s: ScenarioResults, runs: dict[str, EngineRun]
) -> None:
    """Queue MuJoCo pictures of the platform at the extremes of its trajectory."""
    name = "reference" if "reference" in runs else next(iter(runs))
    run = runs[name]
    pose = _pose(run)
    picks = _extremes(pose, run.t)
    if not picks:
        return
    scenario = s.scenario
    centre = (
        scenario.trajectory.centre
        if scenario is not None and scenario.trajectory is not None
        else pose[0]
    )
    ghost = np.r_[centre[:3], rotvec_to_quat_many(np.asarray(centre[3:])[None])[0]].tolist()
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
        report.pictures.add(model, view, item)
        items.append(item)
    sec.heading("Snapshots at the extremes of the trajectory")
    sec.gallery(
        items,
        f"The platform ({name} run) drawn by MuJoCo at the samples where a component of the "
        "pose is extreme; the translucent orange box is the trajectory's centre pose and the "
        "orange line the path of G.",
    )
