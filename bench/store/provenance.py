"""What made a result: the package's version, the commit and the state of its work tree,
library versions, CPU, date; and the key stored results are reused under
(:func:`results_key`).

One helper for the summaries, the benchmark and the report. The state of the work tree counts
tracked files outside ``reports/`` only: the main job writes its results and report there, so
a run of committed code into ``reports/`` is still a run of a clean tree.

The commit is the checkout's only when this package is the checkout's own code: the folder
above the package must be the top of a git work tree. An installed package (in a
``site-packages`` folder, even one inside some other checkout) has no commit; its provenance
then says so (``commit`` None) and names the installed version (``package_version``).
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import platform
import subprocess
import time
from importlib import metadata
from pathlib import Path
from typing import Any

#: The folder above this package: a checkout's root when the package runs from one.
ROOT = Path(__file__).resolve().parents[2]

#: The distribution whose version the provenance names.
DISTRIBUTION = "cdrpm-bench"

#: Tracked paths whose changes do not make the work tree "modified": generated output.
GENERATED = ("reports",)

#: The libraries whose versions shape the results (recorded in every summary, and part of
#: the key stored results are reused under, :func:`results_key`).
LIBRARIES = ("numpy", "scipy", "mujoco", "pin", "scikit-sundae", "daqp", "numba")

#: The packages whose code computes the results ...
CODE = ("cdrpm_ref", "bench")
#: ... except the report, a view of stored results.
VIEW = ("bench/report",)


def _git(*args: str, root: Path = ROOT) -> str | None:
    """Output of a git command in the checkout at ``root``, or None outside one."""
    try:
        return subprocess.run(
            ["git", *args],
            capture_output=True,
            text=True,
            check=True,
            timeout=10,
            cwd=root,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError, subprocess.TimeoutExpired):
        return None


def git_state(root: Path = ROOT) -> tuple[str | None, bool | None]:
    """The short commit of the checkout whose top is ``root`` (this package's by default), and
    whether tracked files outside the generated folders have changed since it.

    ``(None, None)`` when ``root`` is not the top of a git work tree (an installed package, or
    no git at all): a folder inside another checkout is not that checkout's code.
    """
    top = _git("rev-parse", "--show-toplevel", root=root)
    if top is None or Path(top).resolve() != Path(root).resolve():
        return None, None
    commit = _git("rev-parse", "--short", "HEAD", root=root)
    excluded = [f":(exclude){path}" for path in GENERATED]
    dirty = _git("status", "--porcelain", "--untracked-files=no", "--", ".", *excluded, root=root)
    if commit is None or dirty is None:
        return commit, None
    return commit, bool(dirty)


def package_version() -> str | None:
    """The installed version of this package (``cdrpm-bench``), None when it is not installed
    (its code run from a checkout through ``PYTHONPATH`` alone)."""
    try:
        return metadata.version(DISTRIBUTION)
    except metadata.PackageNotFoundError:
        return None


def available_cpus() -> int:
    """The CPUs this process may run on (its affinity; all of them where that is unknown)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def _cpu() -> str:
    """The CPU's model name, from /proc/cpuinfo where there is one."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return cpu


def versions(packages: tuple[str, ...] = LIBRARIES) -> dict[str, str]:
    """The installed version of each package (``"absent"`` when it is not installed), as the
    installed distribution's metadata gives it."""
    found = {}
    for pkg in packages:
        try:
            found[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            found[pkg] = "absent"
    return found


@functools.cache
def code_sha256(root: Path = ROOT) -> str:
    """SHA-256 over the path and bytes of every ``.py`` file of the packages that compute
    results (:data:`CODE`), outside the report (:data:`VIEW`), in path order: an edit to the
    code, committed or not, changes it; a commit of documents or results alone does not."""
    h = hashlib.sha256()
    for package in CODE:
        for path in sorted((root / package).rglob("*.py")):
            rel = path.relative_to(root).as_posix()
            if any(rel.startswith(view + "/") for view in VIEW):
                continue
            h.update(f"{rel}\n".encode())
            h.update(hashlib.sha256(path.read_bytes()).digest())
    return h.hexdigest()


def results_key(inputs: tuple[tuple[Path, str], ...]) -> str:
    """The key stored results are reused under: a SHA-256 of everything that shapes them.

    Args:
        inputs: every file a scenario was made from with its SHA-256
            (``Scenario.inputs``: the scenario file, the robot file it names, a cable_effects
            study's PD scenario and its robot file).

    Returns:
        Hex SHA-256 over those files' digests (not their paths: a checkout moved elsewhere
        keeps its results), this package's version, the Python version, the versions of the
        libraries of :data:`LIBRARIES` and the digest of the code (:func:`code_sha256`).
    """
    record = {"inputs": [digest for _, digest in inputs], **_making()}
    return hashlib.sha256(json.dumps(record, sort_keys=True).encode()).hexdigest()


@functools.cache
def _making() -> dict[str, Any]:
    """The package's, Python's and the libraries' versions and the code's digest: what makes
    the results besides their inputs (read once per process)."""
    return {
        "package": versions(("cdrpm-bench",))["cdrpm-bench"],
        "python": platform.python_version(),
        "libraries": versions(),
        "code": code_sha256(),
    }


def provenance(extra_packages: tuple[str, ...] = ()) -> dict[str, Any]:
    """The package's version, commit and work-tree state (both None outside a checkout),
    library versions, CPU and date, for every summary and report; ``extra_packages`` adds
    versions to the list."""
    commit, modified = git_state()
    return {
        "package_version": package_version(),
        "commit": commit,
        "worktree_modified": modified,
        "python": platform.python_version(),
        "versions": versions((*LIBRARIES, *extra_packages)),
        "cpu": _cpu(),
        "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
