"""Headless Chromium: the report's PDF printer and, in the tests, its reader.

The PDF is Chromium's print of the very ``index.html`` the report writes, so the two carry the
same content by construction. Chromium runs with a fresh, empty profile and with every
background service off (no updater, sync, field trials or QUIC), so a closed network refuses
nothing and the page makes no request but for its own file.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from cdrpm_ref import CdrpmError

#: Where Debian puts the browser itself; ``/usr/bin/chromium`` is a shell wrapper around it.
_DEBIAN_BINARY = Path("/usr/lib/chromium/chromium")

#: Chromium's flags for a headless run as root on a machine without display, GPU or network.
BASE_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--no-default-browser-check",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-extensions",
    "--disable-default-apps",
    "--disable-domain-reliability",
    "--disable-breakpad",
    "--disable-crash-reporter",
    "--disable-features=Translate,MediaRouter,OptimizationHints,DialMediaRouteProvider",
    "--metrics-recording-only",
    "--mute-audio",
    "--hide-scrollbars",
)


class ChromiumError(CdrpmError):
    """Chromium is missing, or failed to print or to capture."""


def find_chromium() -> Path | None:
    """The Chromium executable: ``$CHROMIUM`` if set, Debian's binary, else one on PATH."""
    env = os.environ.get("CHROMIUM")
    if env:
        return Path(env)
    if _DEBIAN_BINARY.exists():
        return _DEBIAN_BINARY
    for name in ("chromium", "chromium-browser", "google-chrome", "chrome"):
        found = shutil.which(name)
        if found:
            return Path(found)
    return None


def require_chromium() -> Path:
    """The Chromium executable, or a :class:`ChromiumError` that says how to install it."""
    exe = find_chromium()
    if exe is None:
        raise ChromiumError(
            "chromium not found: install Debian's chromium (`make system-deps`) "
            "or point $CHROMIUM at a Chromium binary"
        )
    return exe


def command(profile: Path, *extra: str) -> list[str]:
    """The command line for one headless run with the empty profile folder ``profile``."""
    return [str(require_chromium()), *BASE_FLAGS, f"--user-data-dir={profile}", *extra]


def _run(extra: list[str], target: Path, timeout: float) -> None:
    # chromium's helper processes may still be writing the profile as it is removed
    temporary = tempfile.TemporaryDirectory(prefix="cdrpm-chromium-", ignore_cleanup_errors=True)
    with temporary as profile:
        cmd = command(Path(profile), *extra, target.resolve().as_uri())
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        except subprocess.TimeoutExpired as exc:
            raise ChromiumError(f"chromium: no answer within {timeout:.0f} s") from exc
    if proc.returncode != 0:
        tail = " ".join(proc.stderr.strip().splitlines()[-3:])
        raise ChromiumError(f"chromium exited {proc.returncode}: {tail}")


def print_pdf(html: Path, pdf: Path, timeout: float = 120.0) -> Path:
    """Print a local HTML file to PDF with the page size and margins of its ``@page`` rule.

    Args:
        html: the page to print.
        pdf: the PDF to write (replaced atomically).
        timeout: longest wait for Chromium [s].

    Returns:
        ``pdf``.

    Raises:
        ChromiumError: Chromium is missing, fails, or writes nothing.
    """
    tmp = pdf.with_name(pdf.name + ".tmp")
    tmp.unlink(missing_ok=True)
    _run(
        [f"--print-to-pdf={tmp.resolve()}", "--no-pdf-header-footer", "--virtual-time-budget=5000"],
        html,
        timeout,
    )
    if not tmp.exists() or tmp.stat().st_size == 0:
        raise ChromiumError(f"chromium wrote no PDF for {html}")
    os.replace(tmp, pdf)
    return pdf


def screenshot(html: Path, png: Path, width: int = 1200, height: int = 1600) -> Path:
    """A PNG of the top of a page at a window size [px], for looking at while developing."""
    _run(
        [f"--screenshot={png.resolve()}", f"--window-size={width},{height}"],
        html,
        timeout=120.0,
    )
    return png
