"""The page's header: the robot drawn by MuJoCo, who made the results and the report (each
commit with the state of its work tree), the last recorded main job's wall time, and the wall
time per engine."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import bench.report.figures as fg
from bench.report.cells import cell, commit_text, fmt, num, seconds, table
from bench.report.page import Report
from bench.report.provenance import git_commit, tool_versions
from bench.report.render import View, shipped_model
from bench.store.results import MAIN_JOB_FILE


def header(report: Report) -> dict[str, Any]:
    """Robot picture, provenance and wall times."""
    robot: dict[str, Any] = {
        "alt": "The KNTU CDRPM rendered by MuJoCo: a cubic platform held by eight cables "
        "inside a 2 x 4 x 2 m frame",
        "caption": "The robot as the engines see it: bench/models/kntu_cdrpm/scene.xml, drawn "
        "offscreen by MuJoCo (software OpenGL) at the home pose, G at the centre of the "
        "frame.",
    }
    report.pictures.add(shipped_model(), View([0, 0, 0, 1, 0, 0, 0], 960, 600), robot)
    prov = [s.summary.get("provenance", {}) for s in report.all_results()]
    prov = [p for p in prov if p]

    def values(key: str) -> list[str]:
        return sorted({str(p.get(key)) for p in prov if p.get(key) is not None})

    versions: dict[str, set[str]] = {}
    for p in prov:
        for pkg, ver in p.get("versions", {}).items():
            versions.setdefault(pkg, set()).add(str(ver))
    dates = values("date")
    rows = [
        [cell("results: git commit", "key"), cell(result_commits(prov))],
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
        [cell("report: git commit", "key"), cell(git_commit())],
        [cell("report: tools", "key"), cell(tool_versions())],
        [
            cell("report: read from", "key"),
            cell(", ".join(str(p) for p in report.inputs.sources)),
        ],
        [cell("main job: last recorded", "key"), cell(main_job_text(report.inputs.sources))],
    ]
    return {
        "robot": robot,
        "provenance": table(["", ""], rows, cls="keyvalue"),
        "wall_times": wall_times(report),
    }


def result_commits(prov: list[dict[str, Any]]) -> str:
    """The commits the results were made from, each with its work-tree state and, when they
    differ, how many summaries each made: ``2e67d71 (clean work tree)``."""
    groups: dict[str, int] = {}
    for p in prov:
        text = commit_text(p.get("commit"), p.get("worktree_modified"))
        groups[text] = groups.get(text, 0) + 1
    if len(groups) <= 1:
        return next(iter(groups), "—")
    return "; ".join(
        f"{text}: {n} {'summary' if n == 1 else 'summaries'}" for text, n in sorted(groups.items())
    )


def find_main_job(sources: list[Path]) -> Path | None:
    """The main job's record for these results: in a source folder, beside it or above it
    (``reports/main_job.json`` for ``reports/results``), as the loader finds the demo."""
    for source in sources:
        folder = source if source.is_dir() else source.parent
        for place in (folder, folder.parent, folder.parent.parent):
            if (place / MAIN_JOB_FILE).is_file():
                return place / MAIN_JOB_FILE
    return None


def main_job_text(sources: list[Path]) -> str:
    """The last recorded main job: wall time, its phases, when and from which commit.

    The record is the one found beside the results when the report is built; ``cdrpm-bench
    all`` writes its own record once its report is printed, so a report built by the main job
    shows the run before it.
    """
    path = find_main_job(sources)
    if path is None:
        return f"not recorded beside these results (`cdrpm-bench all` writes {MAIN_JOB_FILE})"
    try:
        record = json.loads(path.read_text())
        wall = float(record["wall_time_s"])
    except (OSError, ValueError, KeyError, TypeError):
        return f"{path}: unreadable (no wall_time_s)"
    phases = record.get("phases_s") if isinstance(record.get("phases_s"), dict) else {}
    parts = [f"{name} {seconds(v)}" for name, v in phases.items() if isinstance(v, int | float)]
    prov = record.get("provenance") if isinstance(record.get("provenance"), dict) else {}
    when = prov.get("date", "date not recorded")
    commit = commit_text(prov.get("commit"), prov.get("worktree_modified"))
    minutes = f" ({wall / 60:.1f} min)" if wall >= 60 else ""
    detail = f" ({', '.join(parts)})" if parts else ""
    return f"{seconds(wall)}{minutes} wall{detail}; {when}, commit {commit}; from {path}"


def wall_times(report: Report) -> dict[str, Any] | None:
    """Wall time per engine: total over the scenarios and the slowest scenario."""
    per: dict[str, list[tuple[float, str]]] = {}
    for s in report.inputs.scenarios:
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
    demo = report.inputs.demo
    if demo and demo.get("wall_time_s") is not None:
        rows.append([cell("reference demo"), num(1), num(demo["wall_time_s"], "s", 3), cell("—")])
    if not rows:
        return None
    return table(["engine", "scenarios", "total wall time", "slowest"], rows)
