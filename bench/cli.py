"""The ``cdrpm-bench`` command: list, run, all.

Exit status: 0 when every comparison passes, 1 when one fails, 2 for bad input (one line on
stderr naming the file and the key; nothing is written).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

from bench.engines import ENGINES
from bench.scenario import SCENARIO_ROOT, Scenario, find_scenarios, load_scenario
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
    report = sub.add_parser(
        "report",
        help="build the HTML and PDF report",
        description="Build the report from stored results.",
    )
    report.add_argument(
        "results", nargs="+", type=Path, help="results folders (scenario folders or their parents)"
    )
    report.add_argument("--out", type=Path, default=Path("reports"), help="output folder")
    perf = sub.add_parser("perf", help="run the performance benchmark", add_help=False)
    perf.add_argument("rest", nargs=argparse.REMAINDER)
    everything = sub.add_parser(
        "all",
        help="run every shipped scenario, the demo and the report",
        description="Run every shipped scenario and the reference demo, build the report, "
        "print the wall time and record it (with each phase's) in OUT/main_job.json.",
    )
    everything.add_argument("--out", type=Path, default=Path("reports"), help="output folder")
    everything.add_argument("--fresh", action="store_true", help="simulate again")
    return parser


def _load(paths: list[Path]) -> list[Scenario]:
    files = find_scenarios(paths)
    return [load_scenario(p) for p in files]


def _run(
    paths: list[Path],
    out: Path,
    engines: list[str] | None,
    fresh: bool,
    samples: int | None = None,
    scheduler: str | None = None,
) -> int:
    from bench.cases.tolerance import with_samples
    from bench.run import run_scenario

    if samples is not None and samples < 1:
        raise CdrpmError(f"--samples: {samples}, expected at least 1")
    scenarios = _load(paths)  # every file is validated before anything runs
    scenarios = [with_samples(s, samples) if s.kind == "tolerance" else s for s in scenarios]
    failed = False
    for scenario in scenarios:
        summary = run_scenario(scenario, out / "results", engines, fresh, scheduler)
        verdict = "PASS" if summary["passed"] else "FAIL"
        failed |= not summary["passed"]
        if scenario.kind == "workspace":
            print(f"{verdict} {scenario.id}  " + _workspace_line(summary))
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
    from bench.report.sections.header import MAIN_JOB_FILE
    from bench.results import write_atomic
    from bench.run import provenance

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
    """Entry point; returns the exit status."""
    args = _parser().parse_args(argv)
    try:
        if args.command == "list":
            for path in find_scenarios([SCENARIO_ROOT]):
                scenario = load_scenario(path)
                print(f"{scenario.id:32s} {scenario.kind:10s} {scenario.description}")
            return 0
        if args.command == "run":
            return _run(args.paths, args.out, args.engine, args.fresh, args.samples, args.scheduler)
        if args.command == "report":
            from bench.report.build import build_report

            html, pdf = build_report(args.results, args.out)
            print(f"written {html}\nwritten {pdf}")
            return 0
        if args.command == "perf":
            from bench.perf import main as perf_main

            return perf_main(args.rest)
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
    except (CdrpmError, FileNotFoundError) as exc:
        print(f"cdrpm-bench: {exc}".splitlines()[0], file=sys.stderr)
        return 2
    return 2


if __name__ == "__main__":
    raise SystemExit(main())
