"""The workspace kind: where the platform can be held, by two methods compared pose by pose.

A workspace scenario (``[workspace]``, ``docs/scenarios.md``) names the criteria, a wrench box
and a pose grid. The geometric method (capacity margin and hyperplane test, compiled) and the
LP method (DAQP) both decide every pose of the grid; ``docs/workspace.md`` defines them.

Files in the results folder:

* ``workspace.csv``: one row per pose, in the grid's order (orientation slowest, then x, y,
  z), columns ``x,y,z`` (position of G in A [m]), ``rx,ry,rz`` (rotation vector B -> A
  [rad]), then per criterion ``<criterion>`` (1 when the margin is > 0), ``<criterion>_margin``
  [N] and ``<criterion>_lp`` (1 when the LP finds the pose feasible). Written once both
  methods are complete.
* ``workspace_margins.npz`` and ``workspace_lp.npz``: the two methods' results, stored after
  every chunk of poses, so that an interrupted run resumes where it stopped and gives the
  same CSV. They belong to one problem, one grid and one key of the inputs (a digest in their
  meta): a changed scenario, robot file, library or code starts afresh. Their arrays carry a
  SHA-256 (:func:`bench.store.storage.save_npz_verified`): a truncated, flipped or edited store is
  reported (``damaged, recomputing: <path>``) and computed again.

Both methods run chunk by chunk on this machine, or on a Dask cluster (``--scheduler``),
one task per chunk (:func:`cdrpm_ref.workspaces.geometric.margins_chunk`, :func:`lp_chunk`).
"""

from __future__ import annotations

import dataclasses
import io
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from bench.cases.options import RunOptions
from bench.cases.progress import cluster_client, progress_bar
from bench.scenario import Scenario
from bench.store.results import write_atomic
from bench.store.storage import damaged, load_npz_verified, save_npz_verified
from cdrpm_ref.rotation import Array
from cdrpm_ref.workspaces.geometric import (
    CHUNK_SIZE,
    MarginTable,
    PoseArrays,
    PoseGrid,
    WorkspaceProblem,
    margins_chunk,
)
from cdrpm_ref.workspaces.lp import LpTable, compare, lp_workspace

#: The table of every pose.
CSV_FILE = "workspace.csv"
#: The geometric method's stored (possibly partial) result.
MARGIN_STORE = "workspace_margins.npz"
#: The LP method's stored (possibly partial) result.
LP_STORE = "workspace_lp.npz"
#: Poses per LP chunk: about 2-3 s at 400 poses/s with a 64-vertex box, so that an
#: interruption loses little.
LP_CHUNK = 1024


# ------------------------------------------------------------------------- the LP's store
@dataclasses.dataclass(eq=False)
class LpStore:
    """The LP method's answers over the grid, possibly partial.

    Attributes:
        flags: criterion -> (N,) bool, feasible by LP; False beyond ``done``.
        rank_ratio: (N,) rank ratio of the scaled structure matrix; NaN beyond ``done``.
        trouble: criterion -> LPs DAQP ended with neither "optimal" nor "infeasible", over
            the poses done.
        done: poses decided, from the first.
        digest: hash of the problem and the grid.
    """

    flags: dict[str, Array]
    rank_ratio: Array
    trouble: dict[str, int]
    done: int
    digest: str

    @classmethod
    def empty(cls, criteria: tuple[str, ...], n: int, digest: str) -> LpStore:
        """Nothing decided yet, for ``n`` poses."""
        flags = {c: np.zeros(n, dtype=bool) for c in criteria}
        return cls(flags, np.full(n, np.nan), dict.fromkeys(criteria, 0), 0, digest)

    def add(self, start: int, table: LpTable) -> None:
        """Record the LP's answers for poses ``start : start + len(table)``, the next ones."""
        stop = start + len(table.rank_ratio)
        assert start == self.done
        for c, flag in table.flags.items():
            self.flags[c][start:stop] = flag
            self.trouble[c] += int(table.solver_trouble.get(c, 0))
        self.rank_ratio[start:stop] = table.rank_ratio
        self.done = stop

    def table(self) -> LpTable:
        """The answers as the comparison takes them."""
        return LpTable(tuple(self.flags), self.flags, self.rank_ratio, dict(self.trouble))

    def save(self, path: Path) -> None:
        """Store atomically (``.npz``, verified when read back)."""
        criteria = tuple(self.flags)
        arrays: dict[str, Any] = {f"flag_{c}": f for c, f in self.flags.items()}
        arrays["rank_ratio"] = self.rank_ratio
        arrays["done"] = np.array(self.done, dtype=np.int64)
        arrays["trouble"] = np.array([self.trouble[c] for c in criteria], dtype=np.int64)
        save_npz_verified(path, arrays, {"digest": self.digest, "criteria": list(criteria)})

    @classmethod
    def load(cls, path: Path, criteria: tuple[str, ...], n: int, digest: str) -> LpStore | None:
        """The stored answers of this problem, grid and key, or None (absent, stale, or
        damaged: reported on one line)."""
        names = (*(f"flag_{c}" for c in criteria), "rank_ratio", "done", "trouble")
        arrays = _load_store(path, names, criteria, n, digest)
        if arrays is None:
            return None
        flags = {c: arrays[f"flag_{c}"].astype(bool) for c in criteria}
        trouble = {c: int(t) for c, t in zip(criteria, arrays["trouble"], strict=True)}
        return cls(flags, arrays["rank_ratio"], trouble, int(arrays["done"]), digest)


def save_margins(path: Path, table: MarginTable) -> None:
    """Store the geometric method's table atomically (``.npz``, verified when read)."""
    arrays: dict[str, Any] = {f"margin_{c}": m for c, m in table.margins.items()}
    arrays["rank_ratio"] = table.rank_ratio
    arrays["done"] = np.array(table.done, dtype=np.int64)
    save_npz_verified(path, arrays, {"digest": table.digest, "criteria": list(table.criteria)})


def load_margins(path: Path, criteria: tuple[str, ...], n: int, digest: str) -> MarginTable | None:
    """The geometric method's stored table of this problem, grid and key, or None (absent,
    stale, or damaged: reported on one line)."""
    names = (*(f"margin_{c}" for c in criteria), "rank_ratio", "done")
    arrays = _load_store(path, names, criteria, n, digest)
    if arrays is None:
        return None
    margins = {c: arrays[f"margin_{c}"] for c in criteria}
    return MarginTable(criteria, margins, arrays["rank_ratio"], int(arrays["done"]), digest)


def _load_store(
    path: Path, names: tuple[str, ...], criteria: tuple[str, ...], n: int, digest: str
) -> dict[str, Array] | None:
    """A workspace store's arrays, verified by their digest and checked for ``n`` poses
    (each per-pose array of length n, ``0 <= done <= n``); None when absent, stale (another
    digest or criteria) or damaged (reported)."""
    stored = load_npz_verified(
        path, names, lambda m: m.get("digest") == digest and m.get("criteria") == list(criteria)
    )
    if stored is None:
        return None
    _, arrays = stored
    per_pose = [a for name, a in arrays.items() if name not in ("done", "trouble")]
    done = arrays["done"]
    ok = all(a.shape == (n,) for a in per_pose) and done.shape == () and 0 <= int(done) <= n
    if "trouble" in arrays:
        ok = ok and arrays["trouble"].shape == (len(criteria),)
    if not ok:
        damaged(path)
        return None
    return arrays


def lp_chunk(
    problem: WorkspaceProblem, positions: Array, rotations: Array, rotation_index: Array
) -> LpTable:
    """The LP method on one chunk of poses (a pure function, for Dask).

    Args:
        problem: the workspace problem.
        positions: (m, 3) positions of G in A [m].
        rotations: (K, 3, 3) rotations B -> A.
        rotation_index: (m,) int, the rotation of each pose.
    """
    return lp_workspace(problem, PoseArrays(positions, rotations[rotation_index]), progress=False)


# --------------------------------------------------------------------------- chunk loops
Chunked = Callable[[WorkspaceProblem, Array, Array, Array], Any]


def _chunks(start: int, n: int, size: int) -> list[tuple[int, int]]:
    return [(a, min(n, a + size)) for a in range(start, n, size)]


def _remote_chunk(
    fn: Chunked, problem: WorkspaceProblem, grid: PoseGrid, start: int, stop: int
) -> Any:
    """One chunk on a Dask worker: ``fn(problem, *grid.chunk(start, stop))``."""
    return fn(problem, *grid.chunk(start, stop))


def _run_chunks(
    fn: Chunked,
    problem: WorkspaceProblem,
    grid: PoseGrid,
    start: int,
    size: int,
    apply: Callable[[int, int, Any], None],
    bar: Any,
    client: Any,
) -> None:
    """Run ``fn`` on every chunk of poses from ``start``, and ``apply`` the results in pose
    order (a chunk that finishes early on a cluster waits for those before it)."""
    chunks = _chunks(start, len(grid), size)
    if client is None:
        for a, b in chunks:
            apply(a, b, fn(problem, *grid.chunk(a, b)))
            bar.update(b - a)
        return
    from distributed import as_completed

    # the problem (a few kB) travels with each task; the poses are made on the worker
    futures = {
        client.submit(_remote_chunk, fn, problem, grid, a, b, pure=False): (a, b) for a, b in chunks
    }
    waiting: dict[int, tuple[int, Any]] = {}
    nxt = start
    for future in as_completed(futures):
        a, b = futures[future]
        waiting[a] = (b, future.result())
        bar.update(b - a)
        while nxt in waiting:
            stop, result = waiting.pop(nxt)
            apply(nxt, stop, result)
            nxt = stop


# ------------------------------------------------------------------------------ the case
def _margins(
    problem: WorkspaceProblem,
    grid: PoseGrid,
    path: Path,
    chunk_size: int,
    client: Any,
    digest: str,
) -> MarginTable:
    """The geometric method, resumed from ``path`` (if stored under ``digest``) and stored
    there after every chunk."""
    n = len(grid)
    stored = load_margins(path, problem.criteria, n, digest)
    table = stored if stored is not None else MarginTable.empty(problem.criteria, n, digest)

    def apply(a: int, b: int, result: tuple[dict[str, Array], Array]) -> None:
        margins, ratio = result
        for c in table.criteria:
            table.margins[c][a:b] = margins[c]
        table.rank_ratio[a:b] = ratio
        table.done = b
        save_margins(path, table)

    with progress_bar(n, "workspace margins", "pose", initial=table.done, unit_scale=True) as bar:
        _run_chunks(margins_chunk, problem, grid, table.done, chunk_size, apply, bar, client)
    return table


def _lp(
    problem: WorkspaceProblem,
    grid: PoseGrid,
    path: Path,
    chunk_size: int,
    client: Any,
    digest: str,
) -> LpStore:
    """The LP method, resumed from ``path`` (if stored under ``digest``) and stored there
    after every chunk."""
    n = len(grid)
    store = LpStore.load(path, problem.criteria, n, digest) or LpStore.empty(
        problem.criteria, n, digest
    )

    def apply(a: int, b: int, result: LpTable) -> None:
        store.add(a, result)
        store.save(path)

    with progress_bar(n, "workspace LP", "pose", initial=store.done, unit_scale=True) as bar:
        _run_chunks(lp_chunk, problem, grid, store.done, chunk_size, apply, bar, client)
    return store


def write_csv(path: Path, grid: PoseGrid, margins: MarginTable, lp: LpStore) -> None:
    """``workspace.csv`` (see the module's docstring), written atomically; floats to 17
    significant digits, so that a resumed run writes the same bytes as a fresh one."""
    n = len(grid)
    positions, _, _ = grid.chunk(0, n)
    columns = [positions, grid.rotation_vectors(0, n)]
    header = ["x", "y", "z", "rx", "ry", "rz"]
    formats = ["%.17g"] * 6
    for c in margins.criteria:
        m = margins.margins[c]
        columns += [(m > 0.0)[:, None], m[:, None], lp.flags[c][:, None]]
        header += [c, f"{c}_margin", f"{c}_lp"]
        formats += ["%d", "%.17g", "%d"]
    buffer = io.StringIO()
    np.savetxt(
        buffer,
        np.column_stack([np.asarray(col, dtype=float) for col in columns]),
        fmt=formats,
        delimiter=",",
        header=",".join(header),
        comments="",
    )
    write_atomic(path, buffer.getvalue())


def _fractions(flags: Array, grid: PoseGrid) -> list[float]:
    """Fraction of each orientation's position grid in a workspace."""
    per = np.asarray(flags, dtype=float).reshape(len(grid.orientations), -1)
    return [float(f) for f in per.mean(axis=1)]


def run(
    scenario: Scenario,
    options: RunOptions,
    chunk_size: int = CHUNK_SIZE,
    lp_chunk_size: int = LP_CHUNK,
) -> dict[str, Any]:
    """The ``workspace`` kind's entry point (:data:`bench.cases.CASES`).

    Args:
        scenario: a workspace scenario.
        options: the results folder, ``fresh`` (drop the stored partial results first) and
            the Dask scheduler.
        chunk_size: poses per chunk of the geometric method.
        lp_chunk_size: poses per chunk of the LP method.

    Returns:
        The summary's entries: ``workspace`` (the grid and the problem), ``volume_fraction``
        and ``volume_fraction_lp`` (criterion -> one fraction of the grid box per
        orientation), ``agreement`` (criterion -> the comparison's counts), the totals
        ``disagreements`` (outside the tolerance band), ``in_band``, ``disagree_in_band``,
        ``rank_deficient`` (also per orientation), ``rank_mismatch`` and
        ``solver_trouble``, the wall times, and ``passed`` (no disagreement).
    """
    study = scenario.workspace
    assert study is not None
    problem = study.problem(scenario.robot, scenario.gravity)
    grid = study.grid()
    folder = options.folder
    stores = (folder / MARGIN_STORE, folder / LP_STORE)
    if options.fresh:
        for path in stores:
            path.unlink(missing_ok=True)
    digest = problem.digest() + grid.digest() + options.key  # what the stores belong to
    with cluster_client(options.scheduler) as client:
        start = time.perf_counter()
        margins = _margins(problem, grid, stores[0], chunk_size, client, digest)
        margin_s = time.perf_counter() - start
        start = time.perf_counter()
        lp = _lp(problem, grid, stores[1], lp_chunk_size, client, digest)
        lp_s = time.perf_counter() - start
    write_csv(folder / CSV_FILE, grid, margins, lp)
    agreement = compare(problem, margins, lp.table())
    counts = {c: dataclasses.asdict(a) for c, a in agreement.items()}
    disagreements = sum(a.disagree for a in agreement.values())
    first = next(iter(agreement.values()))
    return {
        "workspace": {
            "poses": len(grid),
            "shape": list(grid.shape),
            "x_m": list(grid.x),
            "y_m": list(grid.y),
            "z_m": list(grid.z),
            "orientations_rad": grid.orientations.tolist(),
            "criteria": list(problem.criteria),
            "moment_length_m": problem.length,
            "wrench_min": None if study.wrench_min is None else study.wrench_min.tolist(),
            "wrench_max": None if study.wrench_max is None else study.wrench_max.tolist(),
            "tension_min_N": scenario.robot.tension_min.tolist(),  # (n,): per-cable limits
            "tension_max_N": scenario.robot.tension_max.tolist(),
            "gravity_m_s2": scenario.gravity.tolist(),
        },
        "volume_fraction": {c: _fractions(margins.flags(c), grid) for c in problem.criteria},
        "volume_fraction_lp": {c: _fractions(lp.flags[c], grid) for c in problem.criteria},
        "agreement": counts,
        "disagreements": disagreements,
        "in_band": sum(a.in_band for a in agreement.values()),
        "disagree_in_band": sum(a.disagree_in_band for a in agreement.values()),
        "rank_deficient": first.rank_deficient,
        "rank_deficient_by_orientation": [
            int(n) for n in margins.rank_deficient().reshape(len(grid.orientations), -1).sum(axis=1)
        ],
        "rank_mismatch": first.rank_mismatch,
        "solver_trouble": sum(lp.trouble.values()),
        "solver_trouble_by_criterion": dict(lp.trouble),
        "wall_time_s": {"margins": margin_s, "lp": lp_s},
        "passed": disagreements == 0,
    }
