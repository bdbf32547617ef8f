"""Numba's on-disk cache filled once, before the test workers start.

Every compiled kernel of the project is cached on disk (``cache=True``). On a fresh clone the
cache is empty, and each test worker would compile every kernel it meets for itself: the same
minute of LLVM work once per worker, each in the middle of some test. :func:`warm` compiles
them once instead, in child processes that share the kernels out between the CPUs, by running
what the bench runs: the batch kernels' and the workspace kernel's own warm-ups, and a few
samples of shipped scenarios on every engine (the reference's compiled explicit form and
elastic RK4, the slack-step estimate, Pinocchio's compiled stages). The workers then load the
compiled code from the cache. Nothing is skipped: a kernel this misses is compiled by the
first test that calls it, as before. ``make test`` runs this module beside the linters, so that
the compile shares the cores with mypy; the run from ``conftest.py`` then only loads (about 2 s).
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: Shipped scenarios run for a few samples on every engine: rigid and elastic open loops, the
#: PD loop, and a workspace, which between them call every engine's compiled kernels.
SCENARIOS = (
    "open_loop/six_dof.toml",
    "open_loop/elastic_slack.toml",
    "pd/six_dof.toml",
    "pd/elastic_six_dof_position.toml",
)

_SHORT_RUNS = f"""
import re, sys, tempfile
from pathlib import Path
from bench.cli import main
root = Path(sys.argv[1]) / "bench" / "scenarios"
with tempfile.TemporaryDirectory() as tmp:
    files = []
    for name in {SCENARIOS!r}:
        text = (root / name).read_text(encoding="utf-8")
        dest = Path(tmp) / "scenarios" / name
        dest.parent.mkdir(parents=True, exist_ok=True)
        dest.write_text(re.sub(r"(?m)^duration = .*$", "duration = 0.01", text))
        files.append(str(dest))
    status = main(["run", *files, "--out", str(Path(tmp) / "out")])
    sys.exit(0 if status in (0, 1) else status)
"""

#: The work of each child process, balanced so that both finish about together and sharing no
#: kernel (two processes compiling one kernel at once both pay for it): the batch kernels (the
#: sweep's lane and block layouts) take about as long as the workspace kernel and the engines'
#: kernels that the short runs compile (the PD runs come last, when the batch process has
#: stored the control-table kernel they share).
GROUPS = (
    "from cdrpm_ref.kernels.closed_loop import warm_up; warm_up(scalar=False)",
    "from cdrpm_ref.workspaces.kernel import warm_up; warm_up()\n" + _SHORT_RUNS,
)


def warm() -> float:
    """Compile (or load) every kernel in one child process per group, all at once; returns
    the wall time [s]. A child that fails raises, with its standard error."""
    start = time.perf_counter()
    env = dict(
        os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])
    )
    children = [
        subprocess.Popen(
            [sys.executable, "-c", code, str(ROOT)],
            cwd=ROOT,
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        for code in GROUPS
    ]
    failed = []
    for child, code in zip(children, GROUPS, strict=True):
        _, err = child.communicate()
        if child.returncode != 0:
            failed.append(f"{code.splitlines()[0]} ...: exit {child.returncode}\n{err[-3000:]}")
    if failed:
        raise RuntimeError("numba warm-up failed:\n" + "\n".join(failed))
    return time.perf_counter() - start


if __name__ == "__main__":  # ``make kernels``: the same warm-up, before pytest starts
    print(f"numba kernels compiled or loaded: {warm():.1f} s")
