"""The ``cdrpm-bench`` command: list, run, all.

Exit status: 0 when every comparison passes, 1 when one fails or an error happens while
running, 2 for bad input (one line on stderr naming the file and the key; nothing is written),
3 for a run conflict (another run holds a scenario's results folder), 130 when interrupted.
See docs/failures.md.
"""

from __future__ import annotations

import argparse
from pathlib import Path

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
        "--scheduler", help="Dask scheduler address tcp://HOST:PORT for tolerance sweeps"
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
    perf = sub.add_parser("perf", help="run the performance benchmark", add_help=False)
    perf.add_argument("rest", nargs=argparse.REMAINDER)
    everything = sub.add_parser(
        "all", help="run every shipped scenario", description="Run every shipped scenario."
    )
    everything.add_argument("--out", type=Path, default=Path("reports"), help="output folder")
    everything.add_argument("--fresh", action="store_true", help="simulate again")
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
    scenarios = [with_samples(s, samples) if s.kind == "tolerance" else s for s in scenarios]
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
        parts = [
            f"{name}: {c.get('max_position_error_m', float('nan')):.1e} m "
            f"{c.get('max_orientation_error_rad', float('nan')):.1e} rad"
            for name, c in summary["comparisons"].items()
        ]
        if scenario.kind == "tolerance":
            parts.insert(0, _ats_line(summary))
        print(f"{verdict} {scenario.id}  " + "; ".join(parts))
    return 1 if failed else 0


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
            from bench.perf import main as perf_main

            return perf_main(args.rest)
        if args.command == "all":
            status = _run([SCENARIO_ROOT], args.out, None, args.fresh)
            from cdrpm_ref.demo import main as demo

            demo(["--out", str(args.out)])
            from bench.report.build import build_report

            html, pdf = build_report([args.out / "results"], args.out)
            print(f"written {html}\nwritten {pdf}")
            return status
    except (Exception, KeyboardInterrupt) as exc:  # one line and a status (bench/exits.py)
        return exit_status(exc)
    return 2


if __name__ == "__main__":
    raise SystemExit(main())
