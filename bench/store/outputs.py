"""Output folders checked before anything is written, and generated text kept on its lines.

The commands that write a few files into a folder (``report``, ``mjcf``, ``import-caspr``,
``perf``) check the folder with :func:`check_out_folder` before they write anything and,
where the work is long, before it starts: a folder that cannot take the files is bad input
(exit status 2), one line naming the folder or the file, and nothing is written.

Whether a folder can be written into is tried, not read from its permission bits: root may
write into a folder whose bits say read-only, unless its capabilities were dropped, and a
read-only file system refuses everyone. The try creates and removes one temporary file in
the nearest folder that exists.
"""

from __future__ import annotations

import errno
import os
import stat
import tempfile
import unicodedata
from collections.abc import Iterable
from pathlib import Path

from cdrpm_ref.errors import CdrpmError


class OutputError(CdrpmError):
    """An output folder or file that cannot be written: bad input, refused before writing."""


def one_line(text: str) -> str:
    r"""``text`` with every control character (line breaks among them) written as
    ``\uXXXX``, so that it stays on one line of a comment, a heading or a table."""
    return "".join(f"\\u{ord(c):04x}" if unicodedata.category(c) == "Cc" else c for c in text)


def _existing_parent(out: Path, flag: str) -> Path:
    """The nearest of ``out`` and its parents that exists, refused unless it is a folder."""
    for path in [out, *out.parents]:
        try:
            mode = os.stat(path).st_mode
        except FileNotFoundError:
            continue
        except NotADirectoryError:
            continue  # a parent further up is a file: found on a later turn
        except OSError as exc:
            raise OutputError(f"{flag}: {out}: cannot be read ({exc.strerror or exc})") from None
        if not stat.S_ISDIR(mode):
            what = "exists and is not a folder" if path == out else f"{path} is not a folder"
            raise OutputError(f"{flag}: {out}: {what}")
        return path
    return Path(".")


def _try_write(folder: Path, out: Path, flag: str) -> None:
    """Create and remove a temporary file in ``folder``; refuse ``out`` if it cannot."""
    try:
        fd, name = tempfile.mkstemp(prefix=".write-check-", dir=folder)
    except OSError as exc:
        why = {
            errno.EACCES: "permission denied",
            errno.EPERM: "permission denied",
            errno.EROFS: "read-only file system",
        }.get(exc.errno or 0, exc.strerror or str(exc))
        where = "" if folder == out else f" (in {folder})"
        raise OutputError(f"{flag}: {out}: cannot write into the folder{where}: {why}") from None
    os.close(fd)
    os.unlink(name)


def check_out_folder(
    out: Path, files: Iterable[str], flag: str = "--out", replace: bool = True
) -> None:
    """Refuse an output folder that cannot take ``files``, before anything is written.

    Args:
        out: the output folder (it need not exist; it is created later).
        files: the names of the files to be written into it.
        flag: the option that named the folder, for messages.
        replace: whether files already there may be replaced; when False an existing one is
            refused (the command's ``--force`` replaces them).

    Raises:
        OutputError: ``out`` or a parent exists and is not a folder; one of ``files`` exists
            in it as anything but a regular file (a folder, a link, a FIFO), or exists at all
            when ``replace`` is False; or the nearest existing folder cannot be written into.
    """
    folder = _existing_parent(out, flag)
    if folder == out:
        for name in files:
            path = out / name
            try:
                mode = os.lstat(path).st_mode
            except FileNotFoundError:
                continue
            if stat.S_ISDIR(mode):
                raise OutputError(f"{flag}: {path} is a folder, expected a file to write")
            if not stat.S_ISREG(mode):
                raise OutputError(f"{flag}: {path} exists and is not a regular file")
            if not replace:
                raise OutputError(f"{flag}: {path} exists; --force replaces it")
    _try_write(folder, out, flag)
