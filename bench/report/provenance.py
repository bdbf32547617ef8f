"""The report's own provenance: the commit it is built from and the tools that build it.

The results' provenance is read from their summaries (written by
:func:`bench.run.provenance`); this is the report's side, which also marks a dirty working
tree and names the drawing and printing tools rather than the simulation libraries.
"""

from __future__ import annotations

import subprocess
from importlib import metadata

from bench.report.chromium import find_chromium
from bench.report.load import ROOT


def git_commit() -> str:
    """The short commit of the checkout, marked when tracked files have changed."""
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
            cwd=ROOT,
            timeout=10,
        ).stdout.strip()
        return out + (" (with uncommitted changes)" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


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
