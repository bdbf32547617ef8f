"""Wall-clock and memory measurement helpers, and the run's provenance."""

from __future__ import annotations

import os
import resource
import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from .workload import THREADS


def median_time(fn: Callable[[], object], repeats: int) -> tuple[float, list[float]]:
    """Median and all wall times [s] of ``repeats`` calls."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times), times


def interleaved(
    fns: dict[str, Callable[[], object]], repeats: int
) -> dict[str, tuple[float, list[float]]]:
    """Median and all wall times [s] of each function, the functions taking turns in every
    repeat, so that a change in the machine's load falls on all of them alike."""
    times: dict[str, list[float]] = {name: [] for name in fns}
    for _ in range(repeats):
        for name, fn in fns.items():
            start = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - start)
    return {name: (statistics.median(ts), ts) for name, ts in times.items()}


def entry(median: float, times: list[float], **extra: Any) -> dict[str, Any]:
    """A timing record: the median and every repeat [s], with details."""
    return {"median_s": median, "repeats_s": times, **extra}


def cpu_info() -> tuple[float | None, set[str]]:
    """This CPU's clock [MHz] and feature flags, from ``/proc/cpuinfo`` (None and an empty
    set where there is none)."""
    mhz: float | None = None
    flags: set[str] = set()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            key, _, value = line.partition(":")
            key = key.strip()
            if key == "cpu MHz" and mhz is None:
                mhz = float(value)
            elif key in ("flags", "Features") and not flags:
                flags = set(value.split())
    except (OSError, ValueError):
        pass
    return mhz, flags


def provenance() -> dict[str, Any]:
    """Commit, CPU, clock, threads and library versions."""
    from bench.store.provenance import provenance as base

    out = base(("numba", "llvmlite"))
    out["cpu_mhz"] = cpu_info()[0]
    out["cpus"] = os.cpu_count()
    out["threads"] = THREADS
    return out


def peak_rss_bytes() -> int:
    """Peak resident set of this process [bytes].

    ``VmHWM`` of ``/proc/self/status`` where there is one: the high-water mark of this
    process's own memory map. ``resource.getrusage(...).ru_maxrss`` (the fallback) also keeps,
    across ``exec``, the peak of the process it was forked from, so a child spawned by a large
    parent would report the parent's peak.
    """
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return int(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss) * 1024
