"""Build the report: ``index.html`` (self-contained) and ``report.pdf`` (its print).

:func:`build_report` reads stored results only (see :mod:`bench.report.load`); it never
simulates. Whatever it is given it reports on: a single open-loop scenario makes a short
report, and each missing piece (PD runs, tolerance studies, the demo, the performance table)
is named as missing rather than failing the build.

Sections, in order (one module each in :mod:`bench.report.sections`): the header (robot
picture, commit, library versions, CPU, dates, wall time per engine); the verdict table; one
section per scenario (trajectories overlaid, differences on a log scale, tensions, clips, and
snapshots at the extremes of each PD trajectory), then one per workspace analysis (margin
slices with the boundary, volumes, the methods' agreement, the paper's paths, the boundary
drawn around the robot); the paper's figures redone beside the
paper's claim (Fig. 4, Fig. 6, the closed-loop tracking errors, Fig. 9, the ATS radii); then
IDA against explicit integration, the cable-mass effect, elastic cables, the cable effects,
one section per library robot and the performance table.
"""

from __future__ import annotations

import time
from importlib.resources import files
from pathlib import Path
from typing import Any

import bench.report.figures as fg
from bench.report.chromium import print_pdf
from bench.report.load import Inputs, ReportError, collect
from bench.report.page import Report
from bench.report.sections.ats import ats_radii
from bench.report.sections.cable_effects import cable_effects
from bench.report.sections.cable_mass import cable_mass
from bench.report.sections.calibration import calibration
from bench.report.sections.claims import claims
from bench.report.sections.elastic import elastic
from bench.report.sections.fig4 import fig4
from bench.report.sections.fig6 import fig6
from bench.report.sections.fig9 import fig9
from bench.report.sections.header import header
from bench.report.sections.integrators import integrators
from bench.report.sections.perf import perf
from bench.report.sections.pulleys import pulleys
from bench.report.sections.readings import readings_section
from bench.report.sections.robots import robot_sections
from bench.report.sections.scenario import scenario_sections
from bench.report.sections.tracking import tracking
from bench.report.sections.verdicts import verdicts
from bench.report.sections.workspace import workspace_section
from bench.store.provenance import available_cpus
from bench.store.results import write_atomic

#: The page's template and style sheet: package data of ``bench.report``.
TEMPLATES = Path(str(files("bench.report").joinpath("templates")))


def _count(n: int, noun: str) -> str:
    """``1 scenario``, ``2 scenarios``, ``2 tolerance studies``."""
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
        finalize=fg.resolved,  # a figure a worker saved is printed as its data URI
    )
    context = dict(context, css=(TEMPLATES / "report.css").read_text())
    return env.get_template("report.html.j2").render(**context).lstrip()


def build_context(
    inputs: Inputs, jobs: int = 1, heading: tuple[str, str] | None = None
) -> dict[str, Any]:
    """Every section of the page, pictures drawn and figures saved (on ``jobs`` worker
    processes, while MuJoCo's children draw the pictures); ``heading`` replaces the page's
    title and lede (the bench's own report by default)."""
    start = time.perf_counter()
    with fg.deferred(jobs):  # ends when the workers have saved every figure
        context = _sections(inputs)
        if heading is not None:
            context["title"], context["lede"] = heading
        shots = context.pop("_pictures")
        shots.draw()
    robot = context["robot"]
    if not robot.get("uri"):
        robot["reason"] = shots.failure or "not rendered"
    for sec in [*context["scenarios"], *context["extras"]]:
        for block in sec.blocks:
            if block["kind"] == "gallery" and not all(i.get("uri") for i in block["pictures"]):
                block.update(kind="missing", text=f"Snapshots not drawn: {shots.failure}")
            if block["kind"] == "figure" and block.get("uri") == "":  # a queued picture
                block.update(kind="missing", text=f"Picture not drawn: {shots.failure}")
    context["footer"] = (
        f"Made by `cdrpm-bench report` in {time.perf_counter() - start:.1f} s (before "
        "printing). The PDF is Chromium's print of this page."
    )
    return context


def _sections(inputs: Inputs) -> dict[str, Any]:
    """Every section of the page; its pictures queued (``_pictures``), not yet drawn."""
    report = Report(inputs)
    head = header(report)
    overall, detail, line = verdicts(report)
    scenario_sections_done = scenario_sections(report, inputs.scenarios)  # on the workers
    workspaces = [workspace_section(report, s) for s in inputs.workspace]
    paper = [
        fig4(report),
        fig6(report),
        tracking(report),
        fig9(report),
        ats_radii(report),
        readings_section(report),
    ]
    extras = [
        integrators(report),
        cable_mass(report),
        elastic(report),
        cable_effects(report),
        calibration(report),
        pulleys(report),
        *robot_sections(report),
        perf(report),
    ]
    scenarios = scenario_sections_done() + workspaces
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
        "front": [claims(report)],
        "robot": head["robot"],
        "provenance": head["provenance"],
        "wall_times": head["wall_times"],
        "verdict_line": line,
        "verdicts_overall": overall,
        "verdicts": detail,
        "absent": report.absent,
        "scenarios": scenarios,
        "paper": [p for p in paper if p is not None],
        "extras": [e for e in extras if e is not None],
        "_pictures": report.pictures,
    }


def build_report(
    results: list[Path],
    out: Path,
    jobs: int | None = None,
    heading: tuple[str, str] | None = None,
) -> tuple[Path, Path]:
    """Build ``index.html`` and ``report.pdf`` from stored results.

    Args:
        results: scenario folders (``<id>/summary.json``), folders holding them (e.g.
            ``reports/results``), or side files (``reference_demo.json``, ``perf.json``).
            ``reference_demo.json`` and ``perf/perf.json`` are also looked for beside and above
            each folder.
        out: output folder, created if needed.
        jobs: worker processes saving the figures; None for the CPUs this process may use.
        heading: the page's title and lede, or None for the bench's own report.

    Returns:
        The paths of ``index.html`` and ``report.pdf``.

    Raises:
        ReportError: no results under the paths, a path that does not exist, or ``jobs`` < 1
            (nothing is written then).
        ChromiumError: Chromium is missing or fails to print (``index.html`` is written).
    """
    if jobs is not None and jobs < 1:
        raise ReportError(f"--jobs: {jobs}, expected at least 1")
    inputs = collect([Path(p) for p in results])
    out.mkdir(parents=True, exist_ok=True)
    html = render_html(build_context(inputs, available_cpus() if jobs is None else jobs, heading))
    index = out / "index.html"
    write_atomic(index, html)
    pdf = print_pdf(index, out / "report.pdf")
    return index, pdf
