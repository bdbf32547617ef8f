"""Storage of results: atomic writes, one lock per scenario results folder, verified reads.

* Writes go to a temporary file with a unique name in the same folder, then replace the
  target with ``os.replace``: a reader sees the old file or the new one, never half of one,
  and two writers never share a temporary file.
* :func:`scenario_lock` holds an exclusive file lock (``filelock``, an ``flock``) on
  ``<folder>/.lock`` while a run writes a scenario's folder. A second run on the same folder
  waits for it (up to ``wait`` seconds) and then fails with :class:`RunConflict` (exit
  status 3).
* Every stored artefact is verified when read back: a SHA-256 digest of its content stored
  beside it, and a format check. A damaged one is reported on one line on stderr,
  ``damaged, recomputing: <path>``, and recomputed; it is never used. A stale one (stored for
  another scenario file or another spec) is recomputed without a word.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import sys
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
from filelock import FileLock, Timeout

#: Seconds a run waits for another run holding a scenario folder's lock, by default.
DEFAULT_WAIT_S = 3600.0

LOCK_NAME = ".lock"


class RunConflict(Exception):
    """Another run holds the lock on a scenario's results folder (exit status 3)."""


# ------------------------------------------------------------------------------ writing
@contextlib.contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """A unique temporary path beside ``path``; on success it replaces ``path``, on failure it
    is removed. Write the content to the yielded path inside the ``with`` block."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        os.chmod(tmp, 0o644)  # mkstemp makes it private; results are shared like any file
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_bytes_atomic(path: Path, data: bytes) -> None:
    """Write bytes so that no reader ever sees them half written."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def write_text_atomic(path: Path, text: str) -> None:
    """Write UTF-8 text so that no reader ever sees it half written."""
    write_bytes_atomic(path, text.encode())


def sha256(data: bytes) -> str:
    """Hex SHA-256 of bytes."""
    return hashlib.sha256(data).hexdigest()


def damaged(path: Path) -> None:
    """Report a damaged stored artefact on one line (it is then recomputed)."""
    print(f"damaged, recomputing: {path}", file=sys.stderr, flush=True)


# ------------------------------------------------------------------------------ locking
@contextlib.contextmanager
def scenario_lock(folder: Path, wait: float = DEFAULT_WAIT_S) -> Iterator[None]:
    """Hold the exclusive lock of a scenario's results folder: a :class:`filelock.FileLock`
    (``flock``) on ``<folder>/.lock``, which holds the owner's pid while it runs.

    Args:
        folder: the scenario's results folder (made if missing).
        wait: seconds to wait for another run holding it (0 to fail at once).

    Raises:
        RunConflict: the lock is still held by another run after ``wait`` seconds.
    """
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / LOCK_NAME
    # flock only (no soft fallback), the file kept between runs, the pid written once held
    lock = FileLock(path, mode=0o644, preserve_lock_file=True, on_acquired=_write_owner)
    try:
        lock.acquire(blocking=False)
    except Timeout:
        if wait <= 0:
            raise _conflict(folder, wait) from None
        print(
            f"waiting for another run writing {folder}{_holder(path)}", file=sys.stderr, flush=True
        )
        try:
            lock.acquire(timeout=wait, poll_interval=0.2)
        except Timeout:
            raise _conflict(folder, wait) from None
    try:
        for stale in [*folder.glob(".*.tmp"), *folder.glob("sweep/.*.tmp")]:
            stale.unlink(missing_ok=True)  # left by a killed writer; none can be writing now
        yield
    finally:
        lock.release()


def _write_owner(fd: int) -> None:
    """Write this process's pid into the lock file just locked (descriptor ``fd``)."""
    os.ftruncate(fd, 0)
    os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)


def _conflict(folder: Path, wait: float) -> RunConflict:
    """The run conflict on ``folder`` after ``wait`` seconds, naming the lock's holder."""
    path = folder / LOCK_NAME
    return RunConflict(
        f"{folder}: another run is writing this scenario's results (lock {path} held"
        f"{_holder(path)}); waited {wait:g} s. Run again when it has finished, or use another --out"
    )


def _holder(path: Path) -> str:
    """`` by pid N`` from the lock file, or nothing."""
    try:
        pid = path.read_bytes()[:32].decode().strip()
    except (OSError, UnicodeDecodeError):
        return ""
    return f" by pid {pid}" if pid.isdigit() else ""


# ------------------------------------------------------------------------- JSON artefacts
def write_json_verified(path: Path, key: str, result: Any) -> None:
    """Store a JSON-serialisable result with the key it was computed for and its digest."""
    body = json.dumps(result, sort_keys=True)
    record = {"key": key, "sha256": sha256(body.encode()), "result": json.loads(body)}
    write_text_atomic(path, json.dumps(record, indent=1) + "\n")


def read_json_verified(path: Path, key: str) -> Any | None:
    """A result stored by :func:`write_json_verified` for ``key``; None if absent, stale (another
    key) or damaged (reported)."""
    if not path.exists():
        return None
    try:
        record = json.loads(path.read_bytes().decode())
        body = json.dumps(record["result"], sort_keys=True)
        ok = isinstance(record["key"], str) and record["sha256"] == sha256(body.encode())
    except Exception:  # any failure to parse is damage
        ok = False
    if not ok:
        damaged(path)
        return None
    return record["result"] if record["key"] == key else None


def cached_json(path: Path, key: str, compute: Callable[[], Any]) -> Any:
    """The result stored at ``path`` for ``key``, or ``compute()`` stored there."""
    stored = read_json_verified(path, key)
    if stored is not None:
        return stored
    result = compute()
    write_json_verified(path, key, result)
    return result


# -------------------------------------------------------------------------- array files
def arrays_digest(arrays: dict[str, np.ndarray]) -> str:
    """SHA-256 over the names, dtypes, shapes and bytes of arrays, in name order."""
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(f"{name}:{a.dtype.str}:{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def save_npz_verified(path: Path, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
    """Store arrays and a JSON ``meta`` (given a ``content_sha256`` of the arrays) atomically."""
    meta = {**meta, "content_sha256": arrays_digest(arrays)}
    buffer = io.BytesIO()
    np.savez(buffer, **arrays, meta=np.array(json.dumps(meta)))  # type: ignore[arg-type]
    write_bytes_atomic(path, buffer.getvalue())


def load_npz_verified(
    path: Path, names: tuple[str, ...], accept: Callable[[dict[str, Any]], bool]
) -> tuple[dict[str, Any], dict[str, np.ndarray]] | None:
    """Arrays stored by :func:`save_npz_verified`.

    Args:
        path: the file.
        names: the arrays it must hold.
        accept: whether its meta is for the wanted spec (False: stale, recomputed silently).

    Returns:
        ``(meta, arrays)``, or None when absent, stale or damaged (damage is reported). A file
        whose meta is for another spec is stale, whatever its arrays hold (they are not read).
    """
    if not path.exists():
        return None
    try:
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            if isinstance(meta, dict) and not accept(meta):
                return None
            arrays = {name: np.array(data[name]) for name in names}
        # files stored before the digest was added are checked by their format alone
        legacy = isinstance(meta, dict) and "content_sha256" not in meta
        ok = legacy or (isinstance(meta, dict) and meta["content_sha256"] == arrays_digest(arrays))
    except Exception:  # a truncated zip, flipped bytes, a missing member: all damage
        ok = False
    if not ok:
        damaged(path)
        return None
    return (meta, arrays) if accept(meta) else None


# ----------------------------------------------------------------------------- summaries
def read_summary(path: Path) -> dict[str, Any] | None:
    """A ``summary.json`` that passes the format check (a JSON table with a string ``id`` and
    ``kind``, and a boolean ``passed`` when present); else None, reported on one line (a
    summary is recomputed by running its scenario again, never by the report). Summaries carry
    no digest: they are the results' readable record, and tests and users may write them."""
    try:
        summary = json.loads(path.read_bytes().decode())
        ok = (
            isinstance(summary, dict)
            and isinstance(summary.get("id", ""), str)
            and isinstance(summary.get("kind", ""), str)
            and isinstance(summary.get("passed", False), bool | None)
        )
    except Exception:
        ok = False
    if not ok:
        print(
            f"damaged, skipped: {path} (run its scenario again to recompute it)",
            file=sys.stderr,
            flush=True,
        )
        return None
    return summary


def note_other_owner(folder: Path, path: Path, digest: str) -> None:
    """Say on one line when a scenario folder holds the results of another file with the same
    id (another path and content): this run's results replace them."""
    try:
        summary = json.loads((folder / "summary.json").read_bytes().decode())
        other, other_digest = str(summary["path"]), str(summary["scenario_sha256"])
    except Exception:  # no summary, or one that cannot tell: nothing to say
        return
    if other != str(path) and other_digest != digest:
        print(
            f"replacing the results of {other} (another file with the id {folder.name}) "
            f"in {folder}",
            file=sys.stderr,
            flush=True,
        )
