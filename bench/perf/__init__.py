"""The performance benchmark: ``cdrpm-bench perf [--quick] [--json] [--out DIR]``.

Everything is measured in one run, as medians over repeats, and every headline figure is a
ratio to a baseline measured beside it (absolute times drift on a shared machine, ratios
hold):

* one reference residual and one right-hand side, and a 10 s open loop with IDA, DOP853 and
  fixed-step RK4 on the reference, the numba kernel, MuJoCo and Pinocchio
  (:mod:`bench.perf.open_loop`);
* the PD scenario's closed loop on every engine through the engine interface, and the control
  law's share of it (:mod:`bench.perf.closed_loop`);
* the tolerance sweep against ``mujoco.rollout``, peak memory and numba's compile time
  (:mod:`bench.perf.sweep`);
* kinematic calibration of 8 cables x 200 poses, external and self
  (:mod:`bench.perf.calibration`);
* the floating-point work per step and this CPU's vector peak (:mod:`bench.perf.flops`), the
  limit the kernel is measured against.

Results go to ``<out>/perf.json`` (its ``ratios`` object holds every ratio by name with its
target) and ``<out>/perf.md`` (:mod:`bench.perf.markdown`), with the CPU, library versions
and commit. Targets are recorded, never asserted: ``--quick`` shrinks the workloads for a fast
look, the targets are judged on the full run. With ``--json`` the standard output holds the
JSON document alone; progress always goes to the standard error.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import sys
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import Any

from bench.store.outputs import check_out_folder

from .workload import FULL, QUICK, Workload

DEFAULT_OUT = Path("reports/perf")
#: The files the benchmark writes into its ``--out`` folder.
OUT_FILES = ("perf.json", "perf.md")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The benchmark's options, on a parser (its own, or the ``perf`` subcommand's)."""
    parser.add_argument("--quick", action="store_true", help="small workloads, for a fast look")
    parser.add_argument(
        "--json", action="store_true", help="print the JSON document instead of the table"
    )
    parser.add_argument(
        "--out", type=Path, default=DEFAULT_OUT, help="folder for perf.json and perf.md"
    )


def run(work: Workload, mode: str, log: Callable[[str], None]) -> dict[str, Any]:
    """Every measurement of the benchmark; returns the result document."""
    from bench.perf.calibration import measure_calibration
    from bench.perf.workspace import benchmark_capacity_margin

    from .closed_loop import measure_closed_loop
    from .flops import flop_estimate
    from .markdown import NOTES
    from .open_loop import measure_micro, measure_open_loop
    from .results import limits, ratios
    from .sweep import measure_compile, measure_memory, measure_sweep
    from .timing import cpu_info, peak_rss_bytes, provenance

    prov = provenance()  # the code as it starts: what every measurement below runs
    compile_info = measure_compile(work)
    log(f"numba warm-up {compile_info}")
    micro = measure_micro(work)
    log("micro done")
    open_loop = measure_open_loop(work, log)
    closed_loop = measure_closed_loop(work, log)
    sweep, problem = measure_sweep(work, log)
    memory = measure_memory(work, problem)
    workspace = benchmark_capacity_margin(work.workspace_poses, work.workspace_lp_poses)
    log(f"workspace: {workspace['poses']} poses in {workspace['margin_seconds']:.2f} s")
    calibration = measure_calibration(work.repeats)
    log(
        "calibration, 8 cables x 200 poses, one BLAS thread: external "
        f"{calibration['external_one_blas_thread']['median_s']:.3f} s, self "
        f"{calibration['self_one_blas_thread']['median_s']:.3f} s"
    )
    timings = {
        "micro": micro,
        "open_loop": open_loop,
        "closed_loop": closed_loop,
        "sweep": sweep,
        "calibration": calibration,
    }
    counts = flop_estimate(problem[0].n_cables)
    mhz, flags = cpu_info()
    rat = ratios(timings, workspace)
    return {
        "mode": mode,
        "provenance": prov,
        "workload": asdict(work),
        "ratios": rat,
        "targets": {k: v for k, v in rat.items() if v["target"] is not None},
        "timings": timings,
        "compile": compile_info,
        "memory": memory,
        "peak_rss_bytes": peak_rss_bytes(),
        "flops": counts,
        "limits": limits(timings, counts, mhz, flags),
        "workspace": workspace,
        "notes": NOTES,
    }


def clean(value: Any) -> Any:
    """JSON-safe copy: numpy scalars to Python, tuples to lists, non-finite floats to None."""
    import numpy as np

    if isinstance(value, dict):
        return {str(k): clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [clean(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def execute(args: argparse.Namespace) -> int:
    """Run the benchmark with parsed options, write perf.json and perf.md; returns 0.

    Raises:
        OutputError: ``--out`` cannot take the two files (:func:`check_out_folder`), found
            before any measurement.
    """
    from .markdown import markdown

    out: Path = args.out
    check_out_folder(out, OUT_FILES)
    work, mode = (QUICK, "quick") if args.quick else (FULL, "full")

    def log(message: str) -> None:
        print(f"perf: {message}", file=sys.stderr, flush=True)

    with contextlib.redirect_stdout(sys.stderr):  # stdout holds the result alone
        doc = clean(run(work, mode, log))
    out.mkdir(parents=True, exist_ok=True)
    text = json.dumps(doc, indent=2)
    (out / "perf.json").write_text(text + "\n")
    table = markdown(doc)
    (out / "perf.md").write_text(table)
    log(f"written {out / 'perf.json'} and {out / 'perf.md'}")
    sys.stdout.write((text + "\n") if args.json else table)
    sys.stdout.flush()
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point of the benchmark alone; returns the exit status (0)."""
    parser = argparse.ArgumentParser(
        prog="cdrpm-bench perf", description=(__doc__ or "").splitlines()[0]
    )
    add_arguments(parser)
    return execute(parser.parse_args(argv))
