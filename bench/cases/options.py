"""What a case's entry point is given, and what it returns: the contract of the registry of
scenario kinds (:data:`bench.cases.CASES`)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bench.scenario import Scenario


@dataclass(frozen=True)
class RunOptions:
    """How one scenario is run.

    Attributes:
        folder: the scenario's results folder (exists).
        engines: run only these engines (of the scenario's), or None for all of them.
        fresh: ignore stored results and simulate again.
        reuse: stored engine runs may be reused (the inputs are unchanged since).
        scheduler: a Dask scheduler address for batched studies, or None for this machine.
        digest: SHA-256 of the scenario file (recorded beside each stored run).
        key: the key of the resolved inputs (:func:`bench.store.provenance.results_key`): stored
            results are reused only if made under it.
    """

    folder: Path
    engines: tuple[str, ...] | None = None
    fresh: bool = False
    reuse: bool = False
    scheduler: str | None = None
    digest: str = ""
    key: str = ""


#: A case's entry point: run the scenario, store its files in ``options.folder``, and return
#: the summary's entries of this kind (``engines``, ``comparisons``, ... and ``passed``); the
#: runner adds what every summary holds (the header and the provenance).
CaseEntry = Callable[[Scenario, RunOptions], dict[str, Any]]
