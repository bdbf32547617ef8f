"""The ``cdrpm-bench`` command: list, run, report, perf, all, validate, import-caspr, mjcf.

Exit status: 0 when every comparison passes, 1 when one fails or an error happens while
running, 2 for bad input (one line on stderr naming the file and the key; nothing is written),
3 for a run conflict (another run holds a scenario's results folder), 130 when interrupted.
See docs/failures.md.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

from bench.robots.checks import CHECKS
from bench.runner.exits import RuntimeFailure, exit_status, running
from bench.runner.jobs import run_scenarios
from bench.runner.plan import check_out
from bench.scenario import (
    ENGINES,
    SCENARIO_ROOT,
    describe_scenario,
    find_scenarios,
    load_scenario,
)
from bench.store.outputs import check_out_folder
from bench.store.provenance import available_cpus
from bench.store.storage import DEFAULT_WAIT_S

#: The files ``report`` writes into its ``--out`` folder.
REPORT_FILES = ("index.html", "report.pdf")


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="cdrpm-bench", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser(
        "list", help="list the shipped scenarios", description="List the shipped scenarios."
    )
    run = sub.add_parser(
        "run",
        help="run scenarios",
        description="Run scenario files or folders, or shipped scenarios by id (see list).",
    )
    run.add_argument(
        "paths",
        nargs="+",
        type=Path,
        help="scenario files or folders, or ids of shipped scenarios (open_loop.six_dof)",
    )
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
    run.add_argument(
        "--jobs", type=int, default=1, help="worker processes running scenarios (default 1)"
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
    report.add_argument(
        "--jobs",
        type=int,
        default=available_cpus(),
        help="worker processes saving the figures (default: the CPUs this process may use)",
    )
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
    everything.add_argument(
        "--jobs",
        type=int,
        default=available_cpus(),
        help="worker processes running scenarios (default: the CPUs this process may use)",
    )
    check = sub.add_parser(
        "validate",
        help="the standard checks of one robot: generated, run on every engine, reported",
        description="Build the standard suite of ROBOT (static balance, free vibration, a PD "
        "circle and a six-DOF PD, two workspaces, the cable effects, the elastic cables and "
        "pulleys it has, a short tolerance study), run it, write DIR/validation.json with a "
        "verdict per check, and DIR/index.html and DIR/report.pdf.",
    )
    check.add_argument(
        "robot",
        help="a robot.toml, a model folder, a CASPR model folder, or a library robot's name",
    )
    check.add_argument("--out", type=Path, default=Path("validation"), help="output folder")
    check.add_argument(
        "--engine", action="append", choices=sorted(ENGINES), help="run only these engines"
    )
    check.add_argument(
        "--quick", action="store_true", help="shorter runs and a coarser workspace grid"
    )
    check.add_argument("--fresh", action="store_true", help="ignore stored runs, simulate again")
    check.add_argument(
        "--jobs", type=int, default=1, help="worker processes running scenarios (default 1)"
    )
    check.add_argument(
        "--check",
        action="append",
        choices=list(CHECKS),
        help="run only these checks (the others read not run)",
    )
    caspr = sub.add_parser(
        "import-caspr",
        help="import a CASPR robot model into a model folder",
        description="Read a CASPR model folder (one *_bodies.xml, one *_cables.xml) and write "
        "robot.toml, the robot MJCF, scene.xml, README.md and LICENSE into --out.",
    )
    caspr.add_argument("model_dir", type=Path, help="the CASPR model folder")
    caspr.add_argument("--out", type=Path, required=True, help="the model folder to write")
    caspr.add_argument("--cable-set", help="cable set id (default: the file's default)")
    caspr.add_argument(
        "--force",
        action="store_true",
        help="replace the files of an earlier import in --out (refused without it)",
    )
    model = sub.add_parser(
        "mjcf",
        help="write the MJCF of a scenario's robot",
        description="Write <name>.xml (the robot) and scene.xml of a scenario's robot.",
    )
    model.add_argument("scenario", type=Path, help="a scenario file")
    model.add_argument(
        "--out",
        type=Path,
        help="output folder (default: mjcf/<model name>, the robot's name with every character "
        "but letters, digits and _ made _)",
    )
    return parser


def _start_demo(out: Path, alongside: bool) -> subprocess.Popen[str] | None:
    """Start the reference demo (``python -m bench.runner.demo``) in a child process, or None
    when it is to run after the scenarios."""
    if not alongside:
        return None
    command = [sys.executable, "-m", "bench.runner.demo", "--out", str(out)]
    return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _finish_demo(child: subprocess.Popen[str] | None, out: Path) -> None:
    """Wait for the demo started by :func:`_start_demo` and print what it printed, or run it
    here; a failed demo is a runtime failure (exit 1) with its last line."""
    from bench.runner.demo import main as demo

    if child is None:
        with running(lambda: "the demo was interrupted; run the same command again"):
            demo(["--out", str(out)])
        return
    stdout, stderr = child.communicate()
    print(stdout, end="")
    if child.returncode != 0:
        lines = [ln for ln in stderr.splitlines() if ln.strip()]
        raise RuntimeFailure(f"the demo failed: {lines[-1] if lines else child.returncode}")


def write_main_job(
    out: Path,
    wall: float,
    phases: dict[str, float],
    status: int,
    fresh: bool,
    scenarios: dict[str, float],
    jobs: int,
) -> Path:
    """Record the main job (``cdrpm-bench all``) in ``<out>/main_job.json``.

    Args:
        out: the output folder of the run.
        wall: the whole run's wall time [s].
        phases: wall time of each phase [s], in order (scenarios, demo, report).
        status: the run's exit status (0: every comparison passed).
        fresh: whether stored runs were ignored (``--fresh``).
        scenarios: each scenario's wall time [s], by id (the next run's order).
        jobs: the worker processes that ran the scenarios.

    Returns:
        The record's path. The record holds the command, these figures and the provenance
        (commit, work-tree state, libraries, CPU, date) of the run.
    """
    from bench.store.provenance import provenance
    from bench.store.results import MAIN_JOB_FILE, write_atomic

    record = {
        "command": "cdrpm-bench all" + (" --fresh" if fresh else "") + f" --jobs {jobs}",
        "out": str(out),
        "exit_status": status,
        "wall_time_s": wall,
        "phases_s": phases,
        "jobs": jobs,
        "scenarios_s": dict(sorted(scenarios.items(), key=lambda item: -item[1])),
        "provenance": provenance(("numba", "matplotlib", "jinja2")),
    }
    out.mkdir(parents=True, exist_ok=True)
    path = out / MAIN_JOB_FILE
    write_atomic(path, json.dumps(record, indent=2) + "\n")
    return path


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status (see :mod:`bench.runner.exits`)."""
    args = _parser().parse_args(argv)
    try:
        if args.command == "list":
            for path in find_scenarios([SCENARIO_ROOT]):
                sid, kind, description = describe_scenario(path)
                print(f"{sid:32s} {kind:10s} {description}")
            return 0
        if args.command == "run":
            a = args
            status, _ = run_scenarios(
                a.paths, a.out, a.engine, a.fresh, a.samples, a.scheduler, a.wait, a.jobs
            )
            return status
        if args.command == "report":
            from bench.report.build import build_report

            check_out_folder(args.out, REPORT_FILES)  # before the results are read
            html, pdf = build_report(args.results, args.out, args.jobs)
            print(f"written {html}\nwritten {pdf}")
            return 0
        if args.command == "perf":
            from bench.perf import execute as perf_execute

            return perf_execute(args)
        if args.command == "all":
            from bench.report.build import build_report

            start = time.perf_counter()
            check_out(args.out)
            # the demo alongside the scenarios on a spare process when there are several CPUs
            demo = _start_demo(args.out, alongside=args.jobs > 1)
            try:
                status, each = run_scenarios(
                    [SCENARIO_ROOT], args.out, None, args.fresh, jobs=args.jobs
                )
            except BaseException:  # bad input or Ctrl-C: the demo writes nothing either
                if demo is not None:
                    demo.kill()
                    demo.wait()
                raise
            phases = {"scenarios": time.perf_counter() - start}
            _finish_demo(demo, args.out)
            phases["demo"] = time.perf_counter() - start - sum(phases.values())
            html, pdf = build_report([args.out / "results"], args.out, args.jobs)
            phases["report"] = time.perf_counter() - start - sum(phases.values())
            print(f"written {html}\nwritten {pdf}")
            wall = time.perf_counter() - start
            record = write_main_job(args.out, wall, phases, status, args.fresh, each, args.jobs)
            shown = ", ".join(f"{name} {t:.1f} s" for name, t in phases.items())
            print(f"main job: {wall:.1f} s wall ({shown}); recorded in {record}")
            return status
        if args.command == "validate":
            from bench.report.build import build_report
            from bench.runner.validate import VALIDATION_FILE, validate

            check_out_folder(args.out, (*REPORT_FILES, VALIDATION_FILE))
            status, data = validate(
                args.robot, args.out, args.engine, args.quick, args.fresh, args.jobs, args.check
            )
            name = data["robot"]["name"]
            lede = (
                f"The standard checks of {name} ({data['robot']['as']} {data['robot']['given']})"
                " on the bench's engines, generated relative to the robot's size, weight and "
                "limits; the verdict of each check is in validation.json."
                + (" Quick: shorter runs and a coarser workspace grid." if args.quick else "")
            )
            html, pdf = build_report(
                [args.out / "results"], args.out, args.jobs, (f"cdrpm-bench: {name}", lede)
            )
            for v in data["verdicts"]:
                print(
                    f"{v['status']:8s} {v['check']}" + (f": {v['reason']}" if v["reason"] else "")
                )
            print(f"written {args.out / VALIDATION_FILE}\nwritten {html}\nwritten {pdf}")
            return status
        if args.command == "import-caspr":
            from bench.robots.caspr import import_caspr

            paths, warnings = import_caspr(args.model_dir, args.out, args.cable_set, args.force)
            for line in warnings:
                print(f"cdrpm-bench: warning: {line}", file=sys.stderr)
            for path in paths:
                print(f"written {path}")
            return 0
        if args.command == "mjcf":
            import bench.robots.mjcf as mjcf

            scenario = load_scenario(args.scenario)
            robot = scenario.robot
            stem = mjcf.model_name(robot.name)
            out = args.out if args.out is not None else Path("mjcf") / stem
            for path in mjcf.write_model(robot, out, stem):
                print(f"written {path}")
            return 0
    except BrokenPipeError:  # the reader of standard output left (``list | head``)
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # nothing left to flush at exit
        if args.command == "list":  # a listing the reader had enough of: done
            return 0
        print(
            f"cdrpm-bench {args.command}: standard output closed; stopped before the end",
            file=sys.stderr,
        )
        return 1
    except (Exception, KeyboardInterrupt) as exc:  # one line and a status (bench/runner/exits.py)
        return exit_status(exc)
    return 2


if __name__ == "__main__":
    raise SystemExit(main())
