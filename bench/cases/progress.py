"""Progress of the runners' long loops, and the Dask client of a run on a cluster.

Every long loop of a runner (an engine's simulated seconds, a tolerance study's draws, a
workspace's poses, the scenarios of a batch on worker processes) shows its progress with
:func:`progress_bar`; a loop spread over a Dask cluster (``--scheduler``) connects to it with
:func:`cluster_client`.
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Iterator
from typing import Any

from tqdm import tqdm

#: Seconds to wait for a Dask scheduler to answer before the run fails.
CONNECT_TIMEOUT_S = 30


def progress_bar(
    total: float,
    desc: str,
    unit: str,
    *,
    initial: float = 0,
    unit_scale: bool = False,
    bar_format: str | None = None,
) -> tqdm[Any]:
    """A tqdm bar from ``initial`` to ``total`` ``unit`` (a unit of the loop: simulated
    seconds, draws, poses, scenarios), drawn on stderr only when stderr is a terminal and
    cleared when it closes; use it as a context manager or close it.

    Args:
        total: the loop's whole count.
        desc: the label before the bar.
        unit: the name of one count.
        initial: the count already done (a resumed loop).
        unit_scale: counts shown with SI prefixes (k, M).
        bar_format: tqdm's format of the line, or None for tqdm's own.
    """
    return tqdm(
        total=total,
        initial=initial,
        desc=desc,
        unit=unit,
        unit_scale=unit_scale,
        bar_format=bar_format,
        disable=not sys.stderr.isatty(),
        leave=False,
    )


@contextlib.contextmanager
def cluster_client(scheduler: str | None) -> Iterator[Any]:
    """The Dask client of the scheduler at ``scheduler`` (``tcp://HOST:PORT``), closed on
    leaving (the cluster keeps running); None when ``scheduler`` is None, the run staying on
    this machine."""
    if scheduler is None:
        yield None
        return
    from distributed import Client  # Dask loads only for a run on a cluster (about 1 s)

    client = Client(scheduler, timeout=CONNECT_TIMEOUT_S)
    try:
        yield client
    finally:
        client.close()
