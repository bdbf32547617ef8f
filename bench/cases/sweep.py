"""Tolerance sweeps: units of work run locally or on a Dask cluster, stored as they finish,
resumed after an interruption, then the ATS search and the summary; and the ``tolerance``
kind's entry point (:func:`run`), which runs a study's sweep over the units of
:mod:`bench.cases.tolerance`.

Storage: ``<folder>/sweep/<unit key>.npz`` per finished unit (written atomically, with the
unit's spec digest and a digest of its arrays, :mod:`bench.store.storage`), so that an interrupted
sweep (Ctrl-C, a killed worker) loses at most the units in flight; a damaged file is reported
and simulated again. The MuJoCo cross-check is stored in ``<folder>/mujoco_check.json`` and
reused the same way. A unit whose simulation of some draw failed is stored with the reasons; a
unit that raised is recorded in the summary's ``failed_units`` and run again next time.
"""

from __future__ import annotations

import contextlib
import shutil
import time
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from bench.cases.options import RunOptions
from bench.cases.progress import cluster_client, progress_bar
from bench.cases.tolerance import (
    COMPONENTS,
    STAT_KEYS,
    UnitResult,
    UnitSpec,
    bisect_pair,
    passes,
    radii_of,
    run_unit,
    spec_for,
    summarise,
)
from bench.scenario import Scenario
from bench.scenario.schema import BISECTIONS
from bench.store.provenance import results_key
from bench.store.storage import cached_json, damaged, load_npz_verified, save_npz_verified

_ARRAYS = (
    "tracking_position",
    "tracking_orientation",
    "induced_position",
    "induced_orientation",
    "tracking_components",
    "induced_components",
    "clips",
    "infeasible",
)


# ----------------------------------------------------------------------------- storage
def save_unit(folder: Path, result: UnitResult) -> None:
    """Store a unit's result atomically, with a digest of its arrays (bench/store/storage.py)."""
    meta = {
        "key": result.key,
        "digest": result.digest,
        "failures": {str(k): v for k, v in result.failures.items()},
        "wall_time_s": result.wall_time_s,
    }
    arrays = {name: np.asarray(getattr(result, name)) for name in _ARRAYS}
    save_npz_verified(folder / f"{result.key}.npz", arrays, meta)


def load_unit(folder: Path, spec: UnitSpec) -> UnitResult | None:
    """A stored result of this very spec, or None (a damaged file is reported, then
    simulated again)."""
    path = folder / f"{spec.key}.npz"
    stored = load_npz_verified(path, _ARRAYS, lambda meta: meta.get("digest") == spec.digest())
    if stored is None:
        return None
    meta, arrays = stored
    if any(a.shape[:1] != (spec.samples,) for a in arrays.values()):
        damaged(path)
        return None
    return UnitResult(
        key=meta["key"],
        digest=meta["digest"],
        failures={int(k): v for k, v in meta["failures"].items()},
        wall_time_s=float(meta["wall_time_s"]),
        **arrays,
    )


# --------------------------------------------------------------------------- executors
Executor = Callable[[list[UnitSpec]], Iterator[tuple[UnitSpec, UnitResult | BaseException]]]


def local_executor(specs: list[UnitSpec]) -> Iterator[tuple[UnitSpec, UnitResult | BaseException]]:
    """Run units one after the other in this process (each batch is parallel over its draws
    on all cores through numba)."""
    for spec in specs:
        try:
            yield spec, run_unit(spec)
        except Exception as exc:  # recorded, and the sweep goes on
            yield spec, exc


class DaskExecutor:
    """Run units on a Dask cluster through its client (:func:`bench.cases.progress.cluster_client`);
    a worker that dies has its units rescheduled by Dask."""

    def __init__(self, client: Any) -> None:
        self.client = client

    def __call__(
        self, specs: list[UnitSpec]
    ) -> Iterator[tuple[UnitSpec, UnitResult | BaseException]]:
        """Submit every unit to the cluster; yield each with its result, or the exception it
        raised, in the order they complete."""
        from distributed import as_completed

        futures = {self.client.submit(run_unit, spec, pure=False): spec for spec in specs}
        for future in as_completed(futures):
            spec = futures[future]
            try:
                yield spec, future.result()
            except Exception as exc:
                yield spec, exc


@contextlib.contextmanager
def executor_for(scheduler: str | None) -> Iterator[Executor]:
    """Where the units run: this process (:func:`local_executor`) when ``scheduler`` is None,
    else the Dask cluster at that address (``tcp://HOST:PORT``), disconnected on leaving."""
    with cluster_client(scheduler) as client:
        yield local_executor if client is None else DaskExecutor(client)


# ------------------------------------------------------------------------------- study
class Sweep:
    """One tolerance study: runs what is missing, keeps what is stored.

    Args:
        scenario: a tolerance scenario (``--samples`` already applied).
        folder: the scenario's results folder.
        executor: where units run.
        backend: batch backend, ``"numba"`` (the only one).
    """

    def __init__(
        self, scenario: Scenario, folder: Path, executor: Executor, backend: str = "numba"
    ) -> None:
        assert scenario.tolerance is not None
        self.scenario = scenario
        self.store = folder / "sweep"
        self.executor = executor
        self.backend = backend
        self.results: dict[str, UnitResult] = {}
        self.failed_units: dict[str, str] = {}
        self.samples = scenario.tolerance.samples

    def _spec(self, anchor_set: str, pair: tuple[float, float]) -> UnitSpec:
        return spec_for(self.scenario, self.samples, anchor_set, pair, self.backend)

    def run(self, specs: Iterable[UnitSpec], bar: Any) -> None:
        """Results for the specs, from the store or simulated; stored as they finish."""
        todo = []
        for spec in specs:
            stored = load_unit(self.store, spec)
            if stored is not None:
                self.results[spec.key] = stored
                bar.update(spec.samples)
            else:
                todo.append(spec)
        for spec, outcome in self.executor(todo):
            if isinstance(outcome, BaseException):
                self.failed_units[spec.key] = f"{type(outcome).__name__}: {outcome}"
            else:
                save_unit(self.store, outcome)
                self.results[spec.key] = outcome
                self.failed_units.pop(spec.key, None)
            bar.update(spec.samples)

    def search(self, bar: Any) -> dict[str, dict[str, Any]]:
        """The grid for every anchor set, then bisection between the last passing and the
        first failing radius of each."""
        tol = self.scenario.tolerance
        assert tol is not None
        grids = {s: radii_of(self.scenario, s) for s in tol.which}
        self.run([self._spec(s, p) for s in tol.which for p in grids[s]], bar)
        found: dict[str, dict[str, Any]] = {}
        brackets: dict[str, tuple[tuple[float, float], tuple[float, float]]] = {}
        for anchor_set, grid in grids.items():
            verdicts = [self._passes(anchor_set, p) for p in grid]
            if all(verdicts):
                found[anchor_set] = {"status": "above_bracket", "radius": grid[-1]}
            elif not verdicts[0]:
                found[anchor_set] = {"status": "below_bracket", "radius": grid[0]}
            else:
                first_fail = verdicts.index(False)
                brackets[anchor_set] = (grid[first_fail - 1], grid[first_fail])
        for _ in range(BISECTIONS):
            mids = {s: bisect_pair(*b) for s, b in brackets.items()}
            self.run([self._spec(s, m) for s, m in mids.items()], bar)
            for anchor_set, mid in mids.items():
                lo, hi = brackets[anchor_set]
                brackets[anchor_set] = (mid, hi) if self._passes(anchor_set, mid) else (lo, mid)
        for anchor_set, (lo, hi) in brackets.items():
            found[anchor_set] = {"status": "found", "radius": lo, "first_failing": hi}
        return found

    def _passes(self, anchor_set: str, pair: tuple[float, float]) -> bool:
        result = self.results.get(self._spec(anchor_set, pair).key)
        return result is not None and passes(result, self.scenario)


def _ats_entry(found: dict[str, Any], anchor_set: str) -> dict[str, Any]:
    """An anchor set's search result: ``status`` ``"found"`` with ``radius_m`` (the largest
    passing radius) and ``first_failing_radius_m``; or ``"below_bracket"`` / ``"above_bracket"``
    with ``bound_m``, the bracket's end the ATS lies beyond (never reported as zero)."""
    status = found["status"]
    index = 0 if anchor_set == "fixed" else 1

    def pick(pair: tuple[float, float]) -> float:
        return max(pair) if anchor_set == "both" else pair[index]

    if status != "found":
        return {"status": status, "bound_m": pick(found["radius"])}
    return {
        "status": status,
        "radius_m": pick(found["radius"]),
        "first_failing_radius_m": pick(found["first_failing"]),
    }


def most_sensitive(
    curves: dict[str, Any], scenario: Scenario, ats: dict[str, dict[str, Any]]
) -> dict[str, Any]:
    """Which component and which kind of error binds first: per anchor set, at the radius of
    the curve nearest (in log radius) to the ATS or the bracket end, the largest position
    component and rotation component of the induced error, and whether position or
    orientation is nearer its target."""
    tol = scenario.tolerance
    assert tol is not None
    out: dict[str, Any] = {}
    for anchor_set, entry in curves.items():
        block = entry["induced"]
        ok = [i for i, f in enumerate(entry["failed"]) if f == 0 and entry["radius_m"][i] > 0]
        if not ok or anchor_set not in ats:
            continue
        aim = ats[anchor_set].get("radius_m", ats[anchor_set].get("bound_m"))
        i = min(ok, key=lambda k: abs(np.log(entry["radius_m"][k] / aim)))
        comps = {c: block["components_p"][c][i] for c in COMPONENTS}
        stat = STAT_KEYS[tol.statistic]  # the statistic the search bounds
        pos_ratio = block["position_m"][stat][i] / tol.target_position_error
        ang_ratio = block["orientation_rad"][stat][i] / tol.target_orientation_error
        out[anchor_set] = {
            "at_radius_m": entry["radius_m"][i],
            "position_component": max(("x", "y", "z"), key=lambda c: comps[c]),
            "rotation_component": max(("rx", "ry", "rz"), key=lambda c: comps[c]),
            "binding": "orientation" if ang_ratio > pos_ratio else "position",
            "position_over_target": pos_ratio,
            "orientation_over_target": ang_ratio,
        }
    return out


def run_study(
    scenario: Scenario,
    folder: Path,
    scheduler: str | None = None,
    backend: str = "numba",
    mujoco_subset: int | None = None,
) -> dict[str, Any]:
    """Run (or resume) a tolerance study and return its summary entries.

    Args:
        scenario: the tolerance scenario, sample count already overridden if asked.
        folder: the scenario's results folder.
        scheduler: a Dask scheduler address, or None for this machine.
        backend: the batch backend.
        mujoco_subset: draws rerun on MuJoCo to check the reference's per-draw errors, shared
            out over the anchor sets (0 to skip; None for
            :data:`bench.cases.tolerance_check.CHECK_DRAWS`; ``directions`` mode has no MuJoCo
            counterpart and skips it).
    """
    tol = scenario.tolerance
    assert tol is not None
    grid_units = sum(len(radii_of(scenario, s)) for s in tol.which)
    total = (grid_units + BISECTIONS * len(tol.which)) * tol.samples
    with (
        executor_for(scheduler) as executor,
        progress_bar(total, f"{scenario.id} draws", "draw") as bar,
    ):
        sweep = Sweep(scenario, folder, executor, backend)
        start = time.perf_counter()
        found = sweep.search(bar)
    curves = summarise(scenario, sweep.results)
    ats = {s: _ats_entry(found[s], s) for s in found}
    out: dict[str, Any] = {
        "mode": tol.mode,
        "samples": tol.samples,
        "seed": tol.seed,
        "percentile": tol.percentile,
        "error_reference": tol.error_reference,
        "target_position_error_m": tol.target_position_error,
        "target_orientation_error_rad": tol.target_orientation_error,
        "ats": ats,
        "ats_radius_fixed_m": ats.get("fixed", {}).get("radius_m"),
        "ats_radius_moving_m": ats.get("moving", {}).get("radius_m"),
        "curves": curves,
        "most_sensitive": most_sensitive(curves, scenario, ats),
        "failed_draws": {k: r.failures for k, r in sweep.results.items() if r.failures},
        "failed_units": sweep.failed_units,
        "sweep_wall_time_s": time.perf_counter() - start,
        "paper_ats_fixed_m": tol.paper_ats_fixed,
        "paper_ats_moving_m": tol.paper_ats_moving,
    }
    fixed, moving = out["ats_radius_fixed_m"], out["ats_radius_moving_m"]
    both_found = (
        ats.get("fixed", {}).get("status") == "found"
        and ats.get("moving", {}).get("status") == "found"
    )
    out["sensitivity_ratio"] = fixed / moving if both_found and moving else None
    if mujoco_subset is None:
        from bench.cases.tolerance_check import CHECK_DRAWS

        mujoco_subset = CHECK_DRAWS
    if mujoco_subset and tol.mode != "directions":
        from bench.cases.tolerance_check import mujoco_subset_check

        per_set = max(1, mujoco_subset // len(tol.which))
        key = f"{results_key(scenario.inputs)} {found!r} {per_set} {backend}"
        out["mujoco_check"] = cached_json(  # stored and reused like the sweep's units
            folder / "mujoco_check.json",
            key,
            lambda: mujoco_subset_check(scenario, found, per_set, backend),
        )
    return out


# -------------------------------------------------------------- the tolerance kind's entry
def run(
    scenario: Scenario, options: RunOptions, mujoco_subset: int | None = None
) -> dict[str, Any]:
    """The ``tolerance`` kind's entry point (:data:`bench.cases.CASES`): run (or resume) the
    study's sweep, stored under ``<folder>/sweep/``, and check a subset of draws on MuJoCo.

    Args:
        scenario: the tolerance scenario, sample count already overridden if asked.
        options: the results folder, ``fresh`` (drop the stored sweep first) and the Dask
            scheduler.
        mujoco_subset: draws rerun on MuJoCo against the batch (0 to skip; None for
            :data:`bench.cases.tolerance_check.CHECK_DRAWS`).
    """
    sweep = options.folder / "sweep"
    if options.fresh and sweep.exists():
        shutil.rmtree(sweep)
    if options.fresh:
        (options.folder / "mujoco_check.json").unlink(missing_ok=True)
    study = run_study(scenario, options.folder, options.scheduler, mujoco_subset=mujoco_subset)
    checks = study.get("mujoco_check", {})
    return {
        "engines": {"reference": {"wall_time_s": study["sweep_wall_time_s"], "batched": True}},
        "comparisons": {
            f"mujoco_vs_reference_{s}": {
                "max_position_error_m": max(
                    c["max_difference_mujoco_vs_batch"]["induced_position"],
                    c["max_difference_mujoco_vs_batch"]["tracking_position"],
                ),
                "max_orientation_error_rad": max(
                    c["max_difference_mujoco_vs_batch"]["induced_orientation"],
                    c["max_difference_mujoco_vs_batch"]["tracking_orientation"],
                ),
                "position_tolerance_m": c["tolerance"],
                "orientation_tolerance_rad": c["tolerance"],
                "what": f"per-draw errors of {c['draws']} draws, MuJoCo against the batch",
                "passed": c["passed"],
            }
            for s, c in checks.items()
        },
        **study,
        "passed": bool(not study["failed_units"] and all(c["passed"] for c in checks.values())),
    }
