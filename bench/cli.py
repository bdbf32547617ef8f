"""The ``cdrpm-bench`` command: list, run, all, import-caspr, mjcf.

Exit status: 0 when every comparison passes, 1 when one fails or an error happens while
running, 2 for bad input (one line on stderr naming the file and the key; nothing is written),
3 for a run conflict (another run holds a scenario's results folder), 130 when interrupted.
See docs/failures.md.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

from bench.exits import exit_status, running
from bench.limits import check_scenario
from bench.plan import check_out, interrupted_line, selected
from bench.scenario import ENGINES, SCENARIO_ROOT, Scenario, find_scenarios, load_scenario
from bench.storage import DEFAULT_WAIT_S, scenario_lock
from cdrpm_ref import CdrpmError


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="cdrpm-bench", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser(
        "list", help="list the shipped scenarios", description="List the shipped scenarios."
    )
    run = sub.add_parser("run", help="run scenarios", description="Run scenario files or folders.")
    run.add_argument("paths", nargs="+", type=Path, help="scenario files or folders")
    run.add_argument(
        "--engine", action="append", choices=sorted(ENGINES), help="run only these engines"
    )
    run.add_argument("--out", type=Path, default=Path("results"), help="results folder")
    run.add_argument("--fresh", action="store_true", help="ignore stored runs, simulate again")
    run.add_argument("--samples", type=int, help="override a tolerance scenario's sample count")
    run.add_argument(
        "--scheduler",
        help="Dask scheduler address tcp://HOST:PORT for tolerance sweeps and workspaces",
    )
    run.add_argument(
        "--wait",
        type=float,
        default=DEFAULT_WAIT_S,
        help="seconds to wait for another run writing the same scenario (exit 3 after)",
    )
    report = sub.add_parser(
        "report",
        help="build the HTML and PDF report",
        description="Build the report from stored results.",
    )
    report.add_argument(
        "results", nargs="+", type=Path, help="results folders (scenario folders or their parents)"
    )
    report.add_argument("--out", type=Path, default=Path("reports"), help="output folder")
    perf = sub.add_parser(
        "perf",
        help="run the performance benchmark",
        description="Time the engines, the closed loop and the sweep against their baselines; "
        "write perf.json and perf.md.",
    )
    from bench.perf import add_arguments as perf_arguments

    perf_arguments(perf)
    everything = sub.add_parser(
        "all",
        help="run every shipped scenario, the demo and the report",
        description="Run every shipped scenario and the reference demo, build the report, "
        "print the wall time and record it (with each phase's) in OUT/main_job.json.",
    )
    everything.add_argument("--out", type=Path, default=Path("reports"), help="output folder")
    everything.add_argument("--fresh", action="store_true", help="simulate again")
    caspr = sub.add_parser(
        "import-caspr",
        help="import a CASPR robot model into a model folder",
        description="Read a CASPR model folder (one *_bodies.xml, one *_cables.xml) and write "
        "robot.toml, the robot MJCF, scene.xml, README.md and LICENSE into --out.",
    )
    caspr.add_argument("model_dir", type=Path, help="the CASPR model folder")
    caspr.add_argument("--out", type=Path, required=True, help="the model folder to write")
    caspr.add_argument("--cable-set", help="cable set id (default: the file's default)")
    model = sub.add_parser(
        "mjcf",
        help="write the MJCF of a scenario's robot",
        description="Write <name>.xml (the robot) and scene.xml of a scenario's robot.",
    )
    model.add_argument("scenario", type=Path, help="a scenario file")
    model.add_argument("--out", type=Path, help="output folder (default: mjcf/<robot name>)")
    return parser


def _load(paths: list[Path]) -> list[Scenario]:
    files = find_scenarios(paths)
    if not files:
        raise CdrpmError(f"{', '.join(map(str, paths))}: no scenario found (no .toml file)")
    return [load_scenario(p) for p in files]


def _run(
    paths: list[Path],
    out: Path,
    engines: list[str] | None,
    fresh: bool,
    samples: int | None = None,
    scheduler: str | None = None,
    wait: float = DEFAULT_WAIT_S,
) -> int:
    from bench.cases.tolerance import with_samples
    from bench.run import run_scenario

    if samples is not None and samples < 1:
        raise CdrpmError(f"--samples: {samples}, expected at least 1")
    if not wait >= 0:
        raise CdrpmError(f"--wait: {wait:g} s, expected >= 0")
    check_out(out)
    scenarios = _load(paths)  # every file is validated before anything runs
    scenarios = [with_samples(s, samples) if s.tolerance is not None else s for s in scenarios]
    for s in scenarios:
        check_scenario(s, str(s.path))  # --samples may have raised the size
    scenarios = selected(scenarios, engines)
    failed, done = False, list[str]()
    for scenario in scenarios:
        folder = out / "results" / scenario.id
        with running(lambda: interrupted_line(out, done)), scenario_lock(folder, wait):
            summary = run_scenario(scenario, out / "results", engines, fresh, scheduler)
        done.append(scenario.id)
        verdict = "PASS" if summary["passed"] else "FAIL"
        failed |= not summary["passed"]
        if scenario.kind == "workspace":
            print(f"{verdict} {scenario.id}  " + _workspace_line(summary))
            continue
        if scenario.kind == "cable_effects":
            effects = summary["effects"]
            print(
                f"{verdict} {scenario.id}  static / dynamic position: "
                + "; ".join(
                    f"{e} {v['static_position_m']:.1e} / {v['dynamic_position_m']:.1e} m"
                    for e, v in effects.items()
                )
            )
            continue
        parts = [
            f"{name}: {c.get('max_position_error_m', float('nan')):.1e} m "
            f"{c.get('max_orientation_error_rad', float('nan')):.1e} rad"
            for name, c in summary["comparisons"].items()
        ]
        if scenario.kind == "tolerance":
            parts.insert(0, _ats_line(summary))
        print(f"{verdict} {scenario.id}  " + "; ".join(parts))
    return 1 if failed else 0


def _workspace_line(summary: dict[str, Any]) -> str:
    """One line of a workspace run: poses, each criterion's volume fraction per orientation,
    the disagreements between the two methods."""
    fractions = summary["volume_fraction"]
    shown = ", ".join(f"{c} " + "/".join(f"{f:.3f}" for f in fractions[c]) for c in fractions)
    return (
        f"{summary['workspace']['poses']} poses; volume fraction {shown}; "
        f"{summary['disagreements']} disagreements, {summary['in_band']} in the band, "
        f"{summary['rank_deficient']} rank-deficient"
    )


def _ats_line(summary: dict[str, object]) -> str:
    """One line of a tolerance study's radii."""
    ats = summary.get("ats", {})
    assert isinstance(ats, dict)
    bits = []
    for name, entry in ats.items():
        if entry["status"] == "found":
            bits.append(f"ATS {name} {entry['radius_m']:.3g} m")
        else:
            side = "<" if entry["status"] == "below_bracket" else ">"
            bits.append(f"ATS {name} {side} {entry['bound_m']:.3g} m (outside the bracket)")
    ratio = summary.get("sensitivity_ratio")
    if isinstance(ratio, float):
        bits.append(f"ratio {ratio:.3g}")
    return ", ".join(bits)


def write_main_job(
    out: Path, wall: float, phases: dict[str, float], status: int, fresh: bool
) -> Path:
    """Record the main job (``cdrpm-bench all``) in ``<out>/main_job.json``.

    Args:
        out: the output folder of the run.
        wall: the whole run's wall time [s].
        phases: wall time of each phase [s], in order (scenarios, demo, report).
        status: the run's exit status (0: every comparison passed).
        fresh: whether stored runs were ignored (``--fresh``).

    Returns:
        The record's path. The record holds the command, these figures and the provenance
        (commit, work-tree state, libraries, CPU, date) of the run.
    """
    from bench.provenance import provenance
    from bench.report.sections.header import MAIN_JOB_FILE
    from bench.results import write_atomic

    record = {
        "command": "cdrpm-bench all" + (" --fresh" if fresh else ""),
        "out": str(out),
        "exit_status": status,
        "wall_time_s": wall,
        "phases_s": phases,
        "provenance": provenance(("numba", "matplotlib", "jinja2")),
    }
    out.mkdir(parents=True, exist_ok=True)
    path = out / MAIN_JOB_FILE
    write_atomic(path, json.dumps(record, indent=2) + "\n")
    return path


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status (see :mod:`bench.exits`)."""
    args = _parser().parse_args(argv)
    try:
        if args.command == "list":
            for path in find_scenarios([SCENARIO_ROOT]):
                scenario = load_scenario(path)
                print(f"{scenario.id:32s} {scenario.kind:10s} {scenario.description}")
            return 0
        if args.command == "run":
            a = args
            return _run(a.paths, a.out, a.engine, a.fresh, a.samples, a.scheduler, a.wait)
        if args.command == "report":
            from bench.report.build import build_report

            html, pdf = build_report(args.results, args.out)
            print(f"written {html}\nwritten {pdf}")
            return 0
        if args.command == "perf":
            from bench.perf import execute as perf_execute

            return perf_execute(args)
        if args.command == "all":
            from bench.report.build import build_report
            from cdrpm_ref.demo import main as demo

            start = time.perf_counter()
            status = _run([SCENARIO_ROOT], args.out, None, args.fresh)
            phases = {"scenarios": time.perf_counter() - start}
            demo(["--out", str(args.out)])
            phases["demo"] = time.perf_counter() - start - sum(phases.values())
            html, pdf = build_report([args.out / "results"], args.out)
            phases["report"] = time.perf_counter() - start - sum(phases.values())
            print(f"written {html}\nwritten {pdf}")
            wall = time.perf_counter() - start
            record = write_main_job(args.out, wall, phases, status, args.fresh)
            shown = ", ".join(f"{name} {t:.1f} s" for name, t in phases.items())
            print(f"main job: {wall:.1f} s wall ({shown}); recorded in {record}")
            return status
        if args.command == "import-caspr":
            from bench.caspr import import_caspr

            paths, warnings = import_caspr(args.model_dir, args.out, args.cable_set)
            for line in warnings:
                print(f"cdrpm-bench: warning: {line}", file=sys.stderr)
            for path in paths:
                print(f"written {path}")
            return 0
        if args.command == "mjcf":
            from bench import mjcf

            scenario = load_scenario(args.scenario)
            robot = scenario.robot
            out = args.out if args.out is not None else Path("mjcf") / robot.name
            for path in mjcf.write_model(robot, out, mjcf.model_name(robot.name)):
                print(f"written {path}")
            return 0
    except (Exception, KeyboardInterrupt) as exc:  # one line and a status (bench/exits.py)
        return exit_status(exc)
    return 2


if __name__ == "__main__":
    raise SystemExit(main())
