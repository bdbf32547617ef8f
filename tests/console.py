"""The ``cdrpm-bench`` command as the tests call it: through the installed console script, or
as its ``main`` in this process.

The console script is the user's command: every flag and every process-level behaviour (exit
statuses as the shell sees them, signals, pipes, file-access rights) is tested through it.
Checks that only need what the command prints and returns, such as the bad-input catalogue's
hundreds of cases, call :func:`in_process`, which runs the same ``main`` without paying for a
new interpreter and its imports each time; both give a :class:`subprocess.CompletedProcess`,
so one assertion serves either.
"""

from __future__ import annotations

import contextlib
import io
import subprocess
import sys
from pathlib import Path

from bench.cli import main

#: The installed console script, beside the interpreter running the tests.
CLI = Path(sys.executable).parent / "cdrpm-bench"


def script(
    *args: str, prefix: tuple[str, ...] = (), cwd: Path | None = None, timeout: float = 300.0
) -> subprocess.CompletedProcess[str]:
    """``cdrpm-bench ARGS`` through the console script (``prefix`` runs before it, e.g.
    ``setpriv``); a hang fails after ``timeout`` seconds."""
    return subprocess.run(
        [*prefix, str(CLI), *args], capture_output=True, text=True, timeout=timeout, cwd=cwd
    )


def in_process(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    """``main(ARGS)`` in this process, its standard output and error captured; an argument
    error (``SystemExit``) gives its status as the console script would."""
    out, err = io.StringIO(), io.StringIO()
    folder = contextlib.chdir(cwd) if cwd is not None else contextlib.nullcontext()
    with folder, contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status = main(list(args))
        except SystemExit as stop:
            code = stop.code
            status = code if isinstance(code, int) else (0 if code is None else 1)
    return subprocess.CompletedProcess(
        ["cdrpm-bench", *args], status, out.getvalue(), err.getvalue()
    )


def assert_run_refused(scenario: Path, out: Path, *words: str) -> str:
    """``run SCENARIO --out OUT`` in this process is refused as bad input: exit status 2, one
    line on standard error naming the file and holding each of ``words`` (the field, the
    reason), no traceback, and nothing written to ``out``. Returns the line."""
    proc = in_process("run", str(scenario), "--out", str(out))
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2, proc.stderr
    assert len(lines) == 1, proc.stderr
    assert scenario.name in lines[0], lines[0]
    for word in words:
        assert word in lines[0], lines[0]
    assert "Traceback" not in proc.stderr
    assert not out.exists(), "nothing is written for bad input"
    return lines[0]
