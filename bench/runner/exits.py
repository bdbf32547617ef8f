"""Exit statuses of the ``cdrpm-bench`` command, and the one line printed for each failure.

* 0: every comparison passed.
* 1: a comparison failed, or an error happened while running (never reported as bad input).
* 2: bad input: a scenario file, a folder or an option is refused before anything is written.
* 3: a run conflict: another run holds the lock on a scenario's results folder and the wait
  (``--wait``) ran out.
* 130: interrupted (Ctrl-C); the line says what is stored and how to resume.
"""

from __future__ import annotations

import contextlib
import os
import sys
import traceback
from collections.abc import Callable, Iterator

from bench.store.storage import RunConflict
from cdrpm_ref import CdrpmError

OK, FAILED, BAD_INPUT, CONFLICT, INTERRUPTED = 0, 1, 2, 3, 130


class RuntimeFailure(Exception):
    """An error raised while running (exit status 1), whatever its type."""


class Interrupted(Exception):
    """Ctrl-C while running; the message says what is stored and how to resume."""


@contextlib.contextmanager
def running(interrupted: Callable[[], str]) -> Iterator[None]:
    """Mark the running phase: any error inside is a runtime failure, not bad input.

    Args:
        interrupted: gives the line printed on Ctrl-C (what is stored, how to resume).
    """
    try:
        yield
    except KeyboardInterrupt:
        raise Interrupted(interrupted()) from None
    except (RunConflict, RuntimeFailure, Interrupted):
        raise
    except Exception as exc:
        raise RuntimeFailure(f"{type(exc).__name__}: {exc}") from exc


def _say(message: str) -> None:
    lines = f"cdrpm-bench: {message}".splitlines() or ["cdrpm-bench: error"]
    print(lines[0], file=sys.stderr, flush=True)


def exit_status(exc: BaseException) -> int:
    """The exit status of a failure, after printing its one line on stderr; an exception of
    no known kind is raised again (a bug: its traceback is wanted).

    Set ``CDRPM_TRACEBACK=1`` to see the traceback of a runtime failure as well.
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
        if os.environ.get("CDRPM_TRACEBACK"):
            traceback.print_exception(exc.__cause__ or exc, file=sys.stderr)
        _say(f"error while running: {exc}")
        return FAILED
    if isinstance(exc, CdrpmError):
        _say(str(exc))
        return BAD_INPUT
    raise exc
