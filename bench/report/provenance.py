"""The report's own provenance: the commit it is built from and the tools that build it.

The results' provenance is read from their summaries (written by
:func:`bench.store.provenance.provenance`); this is the report's side: its commit with the state of
the work tree (clean or modified), and the drawing and printing tools rather than the simulation
libraries.
"""

from __future__ import annotations

import subprocess
from importlib import metadata

from bench.report.cells import commit_text
from bench.report.chromium import find_chromium
from bench.store.provenance import git_state, package_version


def git_commit() -> str:
    """The checkout's commit and the state of its work tree, e.g. ``4ea0dca (clean work
    tree)``; "clean" only when git says no tracked file has changed. Outside a checkout, no
    commit and the installed version: ``no git commit (installed cdrpm-bench 0.1.0)``."""
    commit, modified = git_state()
    if commit is None:
        version = package_version()
        where = f"installed cdrpm-bench {version}" if version else "not a git checkout"
        return f"no git commit ({where})"
    return commit_text(commit, modified)


def tool_versions() -> str:
    """Versions of matplotlib, Jinja2, MuJoCo and Chromium, in one line."""
    parts = []
    for pkg in ("matplotlib", "jinja2", "mujoco"):
        try:
            parts.append(f"{pkg} {metadata.version(pkg)}")
        except metadata.PackageNotFoundError:
            parts.append(f"{pkg} absent")
    exe = find_chromium()
    if exe is not None:
        try:
            version = subprocess.run(
                [str(exe), "--version"], capture_output=True, text=True, timeout=30
            ).stdout.strip()
            parts.append(version or "chromium")
        except (OSError, subprocess.SubprocessError):
            parts.append("chromium")
    return ", ".join(parts)
