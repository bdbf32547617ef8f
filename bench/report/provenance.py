"""The report's own provenance: the commit it is built from and the tools that build it.

The results' provenance is read from their summaries (written by
:func:`bench.run.provenance`); this is the report's side: its commit with the state of the
work tree (clean or modified), and the drawing and printing tools rather than the simulation
libraries.
"""

from __future__ import annotations

import subprocess
from importlib import metadata

from bench.report.cells import commit_text
from bench.report.chromium import find_chromium
from bench.report.load import ROOT


def git_state() -> tuple[str, bool | None]:
    """The short commit of the checkout, and whether tracked files have changed since it
    (None when git cannot tell)."""
    try:
        out = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            check=True,
            cwd=ROOT,
            timeout=10,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            check=True,
            cwd=ROOT,
            timeout=10,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown", None
    return out, bool(dirty)


def git_commit() -> str:
    """The checkout's commit and the state of its work tree, e.g. ``4ea0dca (clean work
    tree)``; "clean" only when git says no tracked file has changed."""
    return commit_text(*git_state())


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
