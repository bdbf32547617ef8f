"""Exit statuses of the ``cdrpm-bench`` command, and the one line printed for each failure.

* 0: every comparison passed.
* 1: a comparison failed, or an error happened while running (never reported as bad input).
* 2: bad input: a scenario file, a folder or an option is refused before anything is written.
* 3: a run conflict: another run holds the lock on a scenario's results folder and the wait
  (``--wait``) ran out.
* 130: interrupted (Ctrl-C); the line says what is stored and how to resume.

No traceback reaches the terminal: an error while running, an engine that fails, or an
unexpected error of any command is one line on stderr that says where its traceback was
written (:func:`write_traceback`: a file in the scenario's results folder when there is one,
else a temporary file). ``CDRPM_TRACEBACK=1`` prints the traceback on stderr as well.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
import traceback
from collections.abc import Callable, Iterator
from pathlib import Path

from bench.store.storage import RunConflict, write_text_atomic
from cdrpm_ref import CdrpmError

OK, FAILED, BAD_INPUT, CONFLICT, INTERRUPTED = 0, 1, 2, 3, 130


#: The file name of the traceback of an error while running a scenario, in its folder.
TRACEBACK_FILE = "traceback.txt"


class RuntimeFailure(Exception):
    """An error raised while running (exit status 1), whatever its type.

    Attributes:
        folder: the results folder of the scenario that was running, where the traceback is
            written, or None.
    """

    def __init__(self, message: str, folder: Path | None = None) -> None:
        super().__init__(message)
        self.folder = folder


def write_traceback(exc: BaseException, folder: Path | None, name: str = TRACEBACK_FILE) -> str:
    """Write the traceback of ``exc`` to ``folder / name``, or to a new temporary file when
    there is no folder or it cannot be written; print it on stderr too when
    ``CDRPM_TRACEBACK`` is set.

    Returns:
        Where it was written, for the one line on stderr (or why it could not be).
    """
    text = "".join(traceback.format_exception(exc))
    if os.environ.get("CDRPM_TRACEBACK"):
        print(text, end="", file=sys.stderr, flush=True)
    if folder is not None:
        with contextlib.suppress(OSError):
            write_text_atomic(folder / name, text)
            return str(folder / name)
    try:
        fd, path = tempfile.mkstemp(prefix="cdrpm-bench-", suffix=".traceback.txt")
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
    except OSError as err:
        return f"nowhere: {err.strerror or err}"
    return path


class Interrupted(Exception):
    """Ctrl-C while running; the message says what is stored and how to resume."""


@contextlib.contextmanager
def running(interrupted: Callable[[], str], folder: Path | None = None) -> Iterator[None]:
    """Mark the running phase: any error inside is a runtime failure, not bad input.

    Args:
        interrupted: gives the line printed on Ctrl-C (what is stored, how to resume).
        folder: the results folder of the scenario running inside, for the traceback.
    """
    try:
        yield
    except KeyboardInterrupt:
        raise Interrupted(interrupted()) from None
    except (RunConflict, RuntimeFailure, Interrupted):
        raise
    except Exception as exc:
        raise RuntimeFailure(f"{type(exc).__name__}: {exc}", folder) from exc


def _say(message: str) -> None:
    lines = f"cdrpm-bench: {message}".splitlines() or ["cdrpm-bench: error"]
    print(lines[0], file=sys.stderr, flush=True)


def exit_status(exc: BaseException) -> int:
    """The exit status of a failure, after printing its one line on stderr. A runtime failure,
    or an exception of no known kind (a bug), is status 1; its line says where its traceback
    was written (:func:`write_traceback`).
    """
    if isinstance(exc, Interrupted):
        _say(f"interrupted: {exc}")
        return INTERRUPTED
    if isinstance(exc, KeyboardInterrupt):
        _say("interrupted before any scenario started running")
        return INTERRUPTED
    if isinstance(exc, RunConflict):
        _say(f"run conflict: {exc}")
        return CONFLICT
    if isinstance(exc, RuntimeFailure):
        where = write_traceback(exc.__cause__ or exc, exc.folder)
        _say(f"error while running: {_first(exc)} (traceback in {where})")
        return FAILED
    if isinstance(exc, CdrpmError):
        _say(str(exc))
        return BAD_INPUT
    where = write_traceback(exc, None)
    _say(f"unexpected error: {type(exc).__name__}: {_first(exc)} (traceback in {where})")
    return FAILED


def _first(exc: BaseException) -> str:
    """The first line of an exception's message."""
    return (str(exc).splitlines() or [""])[0]
