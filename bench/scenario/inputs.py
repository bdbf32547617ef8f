"""Reading input files: UTF-8 TOML from a regular, readable file, refused on one line otherwise.

The file type is checked with ``stat`` before the file is opened, and the open is
non-blocking, so a FIFO or a device named ``*.toml`` (or ``*_bodies.xml``, for the CASPR
importer) is refused at once instead of blocking the run. Every refusal is a
:class:`bench.scenario.ScenarioError` naming the file: the command reports it as bad input
(exit status 2) before anything is written.
"""

from __future__ import annotations

import hashlib
import os
import stat
import tomllib
from pathlib import Path
from typing import Any

from bench.scenario.table import ScenarioError
from cdrpm_ref.errors import CdrpmError

#: Largest input file read [bytes]: a scenario file is a few kilobytes.
MAX_INPUT_BYTES = 1 << 20
#: What a regular scenario or robot file is called in messages.
TOML_FILE = "a regular .toml file"

_TYPES = (
    (stat.S_ISDIR, "a folder"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def _refuse(file: str, problem: str) -> CdrpmError:
    return ScenarioError(file, None, problem)


def display_path(path: Path) -> str:
    """The path as shown in messages: relative to the working folder when inside it."""
    if path.is_absolute():
        try:
            return str(path.relative_to(Path.cwd()))
        except ValueError:
            return str(path)
    return str(path)


def file_type_problem(path: Path, kind: str = TOML_FILE) -> str | None:
    """Why ``path`` cannot be read as an input file (it is missing, or not a regular file),
    or None when it is a regular file. Follows symbolic links; never opens the file.

    Args:
        path: the file.
        kind: what the file should be, for the message (``"a regular .toml file"``).
    """
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        return "no such file"
    except NotADirectoryError:
        return "no such file (a parent is not a folder)"
    except PermissionError:
        return "cannot be read (permission denied)"
    except OSError as exc:
        return f"cannot be read ({exc.strerror or exc})"
    for test, name in _TYPES:
        if test(mode):
            return f"{name}, expected {kind}"
    if not stat.S_ISREG(mode):
        return f"not a regular file, expected {kind}"
    return None


def read_bytes(path: Path, file: str, kind: str = TOML_FILE) -> bytes:
    """The whole content of a regular input file.

    Args:
        path: the file.
        file: the file's name as shown in messages.
        kind: what the file should be, for messages (``"a regular .toml file"``).

    Raises:
        ScenarioError: missing, not a regular file, unreadable, or larger than
            :data:`MAX_INPUT_BYTES`.
    """
    problem = file_type_problem(path, kind)
    if problem is not None:
        raise _refuse(file, problem)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOCTTY", 0))
    except PermissionError:
        raise _refuse(file, "cannot be read (permission denied)") from None
    except OSError as exc:
        raise _refuse(file, f"cannot be read ({exc.strerror or exc})") from None
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):  # replaced between stat and open
            raise _refuse(file, f"not a regular file, expected {kind}")
        with os.fdopen(fd, "rb", closefd=False) as fh:
            data = fh.read(MAX_INPUT_BYTES + 1)
    except OSError as exc:
        raise _refuse(file, f"cannot be read ({exc.strerror or exc})") from None
    finally:
        os.close(fd)
    if len(data) > MAX_INPUT_BYTES:
        raise _refuse(file, f"larger than {MAX_INPUT_BYTES} bytes, too large for an input file")
    return data


def decode_text(data: bytes, file: str, kind: str = "TOML") -> str:
    """UTF-8 text of an input file: no byte-order mark, no NUL bytes.

    Args:
        data: the file's content.
        file: the file's name as shown in messages.
        kind: what the text should be, for the message about NUL bytes (``"TOML"``).


    Raises:
        ScenarioError: a BOM, a binary file, or bytes that are not UTF-8 (with the line).
    """
    if data.startswith(b"\xef\xbb\xbf"):
        raise _refuse(file, "starts with a UTF-8 byte-order mark; save it as UTF-8 without BOM")
    if data.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise _refuse(file, "UTF-16 text, expected UTF-8 (save it as UTF-8)")
    if b"\x00" in data:
        raise _refuse(file, f"a binary file (it holds NUL bytes), expected UTF-8 {kind} text")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise _refuse(
            file, f"not UTF-8 text (byte 0x{data[exc.start]:02x} on line {line}); save it as UTF-8"
        ) from None


def read_toml(path: Path, file: str) -> dict[str, Any]:
    """Parse a UTF-8 TOML input file.

    Args:
        path: the file.
        file: the file's name as shown in messages.

    Returns:
        The parsed table.

    Raises:
        ScenarioError: the file cannot be read (see :func:`read_bytes`), is not UTF-8 (see
            :func:`decode_text`) or is not valid TOML; the message is one line naming the file.
    """
    text = decode_text(read_bytes(path, file), file)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise _refuse(file, f"not valid TOML: {exc}".splitlines()[0]) from None


def file_sha256(path: Path) -> str:
    """Hex SHA-256 of a file's bytes, for the inputs a scenario was made from (read once the
    file has been read and checked by :func:`read_toml`)."""
    return hashlib.sha256(path.read_bytes()).hexdigest()
