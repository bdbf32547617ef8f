"""What a ``run`` will do, checked before it starts (the ``--out`` folder, the engines
selected by ``--engine``), and the line it prints when interrupted."""

from __future__ import annotations

import sys
from pathlib import Path

from bench.scenario import Scenario
from cdrpm_ref import CdrpmError


def check_out(out: Path) -> None:
    """Refuse an ``--out`` (or its ``results`` folder) that exists and is not a folder.

    Raises:
        CdrpmError: one line naming the path.
    """
    for path in (out, out / "results"):
        if path.exists() and not path.is_dir():
            raise CdrpmError(f"--out: {path} exists and is not a folder")
        if not path.exists():
            break


def check_jobs(jobs: int) -> None:
    """Refuse a ``--jobs`` below 1 (worker processes), before anything is written.

    Raises:
        CdrpmError: one line naming the flag and the value.
    """
    if jobs < 1:
        raise CdrpmError(f"--jobs: {jobs}, expected at least 1")


def selected(scenarios: list[Scenario], engines: list[str] | None) -> list[Scenario]:
    """The scenarios that run at least one engine selected by ``--engine`` (a tolerance study
    always runs); the others are skipped with a line on stdout.

    Raises:
        CdrpmError: no scenario runs anything (a run that executes nothing is bad input).
    """
    if engines is None:
        return scenarios
    keep = [s for s in scenarios if s.kind == "tolerance" or set(s.engines) & set(engines)]
    if not keep:
        first = scenarios[0]
        raise CdrpmError(
            f"{first.path}: engines: lists {', '.join(first.engines)}; none of the engines "
            f"selected by --engine ({', '.join(engines)}) runs"
            + (f" (nor in the {len(scenarios) - 1} other scenarios)" if len(scenarios) > 1 else "")
        )
    for s in scenarios:
        if s not in keep:
            print(f"SKIP {s.id}  lists {', '.join(s.engines)}, none selected by --engine")
    sys.stdout.flush()
    return keep


def interrupted_line(out: Path, done: list[str]) -> str:
    """What an interrupted run leaves stored, and how to resume it."""
    finished = f"{len(done)} scenario(s) finished" if done else "no scenario finished"
    return (
        f"{finished}; every finished engine run and sweep batch is stored under "
        f"{out / 'results'}; run the same command again to resume (--fresh starts over)"
    )
