"""The page's header: the robot drawn by MuJoCo, who made the results and the report, and
the wall time per engine."""

from __future__ import annotations

import time
from typing import Any

from bench.report import figures as fg
from bench.report.cells import cell, fmt, num, table
from bench.report.page import Report
from bench.report.provenance import git_commit, tool_versions
from bench.report.render import View, shipped_model


def header(report: Report) -> dict[str, Any]:
    """Robot picture, provenance and wall times."""
    robot: dict[str, Any] = {
        "alt": "The KNTU CDRPM rendered by MuJoCo: a cubic platform held by eight cables "
        "inside a 2 x 4 x 2 m frame",
        "caption": "The robot as the engines see it: models/kntu_cdrpm/scene.xml, drawn "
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
        [cell("report: git commit", "key"), cell(git_commit())],
        [cell("report: tools", "key"), cell(tool_versions())],
        [
            cell("report: read from", "key"),
            cell(", ".join(str(p) for p in report.inputs.sources)),
        ],
    ]
    return {
        "robot": robot,
        "provenance": table(["", ""], rows, cls="keyvalue"),
        "wall_times": wall_times(report),
    }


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
