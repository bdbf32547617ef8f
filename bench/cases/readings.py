"""The readings study (kind ``tolerance_readings``): one ATS search per reading of the
paper's unknowns, through the tolerance sweep (:mod:`bench.cases.sweep`).

Each reading (:mod:`bench.scenario.readings`) is the file's tolerance study with some keys
overridden. Its units are stored under ``<folder>/readings/<nn>/sweep/`` as they finish, so an
interrupted study resumes; a bar counts the draws. For each reading the study reports r_ATS,
s_ATS [m], their ratio, which error binds first (position or orientation) and along which
component, the peak tension of the nominal closed loop [N], and the distance to the paper's
point (12 mm, 3 mm) in decades: ``sqrt(log10(r / 12 mm)^2 + log10(s / 3 mm)^2)``, with the
ratio's own distance ``|log10(ratio / 4)|``, and the ratio's 5-95 % band from a bootstrap of
the draws (:func:`ratio_band`). A radius outside the bracket is stored at its bound with its
status; the ratio, its band and the distances are then left empty. Stored: ``readings.csv``
(one row per reading) and the summary's ``readings``.

Pairings: the screen of :func:`cdrpm_ref.rigid.pairings.screen` over the 40 320 pairings is stored
in ``pairings.json``; the sign-flip pairings that hold the platform (rank 6, margin above
:data:`MARGIN_MIN`) and the ``screened_pairings`` best and worst by the first-order estimate
are added as readings with the file's settings.
"""

from __future__ import annotations

import csv
import io
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from bench.cases.options import RunOptions
from bench.cases.progress import progress_bar
from bench.cases.tolerance import (
    UnitResult,
    nominal_tensions,
    radii_of,
    spec_for,
    statistic_over_draws,
    summarise,
)
from bench.scenario import Scenario
from bench.scenario.readings import READING_FIELDS, Reading, apply_reading
from bench.scenario.schema import BISECTIONS
from bench.store.provenance import results_key
from bench.store.results import write_atomic
from bench.store.storage import cached_json
from cdrpm_ref.rigid.pairings import SIGN_FLIPS, permutation_of_signs, platform_anchors, screen

#: Smallest feasibility margin [N] for a pairing to count as holding the platform (a margin
#: of roundoff size, ~1e-14 N, is a boundary case: some tension must be exactly zero).
MARGIN_MIN = 1e-6

#: The paper's r_ATS and s_ATS [m] and their ratio.
PAPER = (0.012, 0.003, 4.0)

#: Bootstrap resamples of each reading's draws for the band of its ratio, and the band's
#: percentiles.
BOOTSTRAP = 2000
BAND = (5.0, 95.0)

COLUMNS = (
    "reading",
    *READING_FIELDS,
    "r_ats_m",
    "r_status",
    "s_ats_m",
    "s_status",
    "ratio",
    "ratio_band_low",
    "ratio_band_high",
    "binding_fixed",
    "binding_moving",
    "direction_fixed",
    "direction_moving",
    "distance_decades",
    "ratio_distance_decades",
    "peak_tension_n",
    "screen_estimate_m",
)


def _pairings(scenario: Scenario, folder: Path) -> dict[str, Any]:
    """The screen's counts and the pairings to study, computed once and stored."""
    tol = scenario.tolerance
    assert tol is not None
    assert scenario.readings is not None
    k = scenario.readings.screened_pairings

    def compute() -> dict[str, Any]:
        print(f"{scenario.id}: screening the pairings", file=sys.stderr)
        flips_only = np.array([permutation_of_signs(f) for f in SIGN_FLIPS])
        out = screen(  # all 40 320 pairings, or only the sign flips when none is screened
            scenario.robot,
            scenario.gravity,
            tol.target_position_error,
            tol.target_orientation_error,
            None if k else flips_only,
        )
        held = (out["rank"] == 6) & (out["margin"] > MARGIN_MIN)
        idx = np.flatnonzero(held)
        order = idx[np.argsort(-out["estimate"][idx], kind="stable")]
        perms = [tuple(int(v) for v in p) for p in out["permutations"]]
        lookup = {p: i for i, p in enumerate(perms)}
        flips = []
        for signs in SIGN_FLIPS:
            p = permutation_of_signs(signs)
            i = lookup[p]
            flips.append(
                {
                    "signs": list(signs),
                    "permutation": list(p),
                    "rank": int(out["rank"][i]),
                    "margin_n": float(out["margin"][i]),
                    "estimate_m": float(out["estimate"][i]),
                    "held": bool(held[i]),
                }
            )

        def entry(i: int) -> dict[str, Any]:
            return {"permutation": list(perms[i]), "estimate_m": float(out["estimate"][i])}

        est = out["estimate"][idx]
        return {
            "count": len(perms),
            "rank_6": int(np.count_nonzero(out["rank"] == 6)),
            "held": int(idx.size),
            "screen": "first-order static ATS estimate at the centre, J^+ with var(dL_i) = r^2/5",
            "estimate_range_m": [float(est.min()), float(est.max())] if idx.size else [],
            "sign_flips": flips,
            "best": [entry(i) for i in order[:k]],
            "worst": [entry(i) for i in order[::-1][:k]],
        }

    key = f"{results_key(scenario.inputs)} {k} {MARGIN_MIN}"
    result: dict[str, Any] = cached_json(folder / "pairings.json", key, compute)
    return result


def file_pairing(scenario: Scenario) -> tuple[int, ...] | None:
    """The file's own pairing as a permutation, when its robot is one of the vertex pairings
    (its readings already run it)."""
    for perm in (permutation_of_signs(f) for f in SIGN_FLIPS):
        if np.array_equal(platform_anchors(scenario.robot, perm), scenario.robot.platform_anchors):
            return perm
    return None


def readings_of(scenario: Scenario, pairings: dict[str, Any]) -> list[tuple[Reading, float | None]]:
    """The file's readings, then the pairing readings (with their screen estimate [m])."""
    assert scenario.readings is not None
    out: list[tuple[Reading, float | None]] = [(r, None) for r in scenario.readings.readings]
    # a pairing the table already runs with the file's settings is not added again
    known = {r.pairing for r, _ in out if not r.tolerance and not r.pd and r.trajectory == "file"}
    known.add(file_pairing(scenario))
    for flip in pairings["sign_flips"]:
        perm = tuple(flip["permutation"])
        if flip["held"] and perm not in known:
            signs = "".join("+" if s > 0 else "-" for s in flip["signs"])
            out.append(
                (Reading(f"pairing signs {signs}", {}, {}, "file", perm), flip["estimate_m"])
            )
            known.add(perm)
    for label in ("best", "worst"):
        for i, item in enumerate(pairings[label]):
            perm = tuple(item["permutation"])
            name = f"pairing {label} {i + 1} ({''.join(map(str, perm))})"
            out.append((Reading(name, {}, {}, "file", perm), item["estimate_m"]))
    return out


def _radius(entry: dict[str, Any] | None) -> tuple[float | None, str]:
    if not entry:
        return None, "missing"
    return entry.get("radius_m", entry.get("bound_m")), entry["status"]


def row_of(
    reading: Reading,
    sc: Scenario,
    study: dict[str, Any],
    peak: float,
    estimate: float | None,
) -> dict[str, Any]:
    """One reading's row of ``readings.csv`` (SI units)."""
    tol, pd = sc.tolerance, sc.pd
    assert tol is not None
    assert pd is not None
    r, r_status = _radius(study["ats"].get("fixed"))
    s, s_status = _radius(study["ats"].get("moving"))
    both = r_status == s_status == "found"
    # a radius outside the bracket is a bound: ratio and distance are defined only when both
    # radii were found
    ratio = r / s if both and r and s else None
    band = study.get("ratio_band") or (None, None)
    ms = study["most_sensitive"]

    def binding(which: str) -> tuple[str, str]:
        m = ms.get(which)
        if not m:
            return "", ""
        comp = m["rotation_component"] if m["binding"] == "orientation" else m["position_component"]
        return m["binding"], comp

    bf, df = binding("fixed")
    bm, dm = binding("moving")
    distance = (
        math.hypot(math.log10(r / PAPER[0]), math.log10(s / PAPER[1]))
        if ratio is not None and r and s
        else None
    )
    return {
        "reading": reading.name,
        "mode": tol.mode,
        "displacement": tol.displacement,
        "error_metric": tol.error_metric,
        "error_window_start_s": tol.error_window_start,
        "statistic": tol.statistic,
        "error_reference": tol.error_reference,
        "start": tol.start,
        "samples": tol.samples,
        "kp_n_m": pd.kp,
        "pretension_n": pd.pretension,
        "feedforward": pd.feedforward,
        "trajectory": reading.trajectory,
        "pairing": "".join(map(str, reading.pairing)) if reading.pairing else "file",
        "r_ats_m": r,
        "r_status": r_status,
        "s_ats_m": s,
        "s_status": s_status,
        "ratio": ratio,
        "ratio_band_low": band[0],
        "ratio_band_high": band[1],
        "binding_fixed": bf,
        "binding_moving": bm,
        "direction_fixed": df,
        "direction_moving": dm,
        "distance_decades": distance,
        "ratio_distance_decades": abs(math.log10(ratio / PAPER[2])) if ratio else None,
        "peak_tension_n": peak,
        "screen_estimate_m": estimate,
    }


def ratio_band(
    sc: Scenario,
    results: dict[str, UnitResult],
    found: dict[str, dict[str, Any]],
    seed: int,
) -> tuple[float, float] | None:
    """The :data:`BAND` percentiles of r_ATS / s_ATS over :data:`BOOTSTRAP` resamples of the
    draws, or None unless both anchor sets' radii were found.

    Each resample redraws, with replacement, the per-draw errors of the unit at each set's
    found radius rho (the frame's and the platform's draws are independent and resampled
    independently), takes the study's statistic over them, and moves the radius to where that
    statistic meets the tighter target, to first order in the radius (the errors grow
    linearly there, ``tests/test_tolerance.py``): ``rho min(T_p / e_p, T_o / e_o)`` [m].
    """
    tol = sc.tolerance
    assert tol is not None
    if any(found.get(k, {}).get("status") != "found" for k in ("fixed", "moving")):
        return None
    prefix = "induced" if tol.error_reference == "nominal" else "tracking"
    rng = np.random.default_rng(seed)
    radii = {}
    for k in ("fixed", "moving"):
        pair = found[k]["radius"]
        unit = results[spec_for(sc, tol.samples, k, pair, "numba").key]
        pos = np.asarray(getattr(unit, f"{prefix}_position"))
        ang = np.asarray(getattr(unit, f"{prefix}_orientation"))
        picks = rng.integers(0, pos.size, size=(BOOTSTRAP, pos.size))
        scale = np.minimum(
            tol.target_position_error / statistic_over_draws(pos[picks], sc),
            tol.target_orientation_error / statistic_over_draws(ang[picks], sc),
        )
        radii[k] = max(pair) * scale
    low, high = np.percentile(radii["fixed"] / radii["moving"], BAND)
    return float(low), float(high)


def _csv(rows: list[dict[str, Any]]) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: ("" if v is None else v) for k, v in row.items()})
    return buf.getvalue()


def run(scenario: Scenario, options: RunOptions) -> dict[str, Any]:
    """The ``tolerance_readings`` kind's entry point (:data:`bench.cases.CASES`): every
    reading's ATS search, stored per reading and resumed; ``readings.csv``; the summary."""
    import shutil

    from bench.cases.sweep import Sweep, _ats_entry, executor_for, most_sensitive

    tol = scenario.tolerance
    assert tol is not None
    store = options.folder / "readings"
    if options.fresh and store.exists():
        shutil.rmtree(store)
    start = time.perf_counter()
    pairings = _pairings(scenario, options.folder)
    items = readings_of(scenario, pairings)
    studies = [apply_reading(scenario, r, i) for i, (r, _) in enumerate(items)]
    total = sum(
        (sum(len(radii_of(sc, s)) for s in tol.which) + BISECTIONS * len(tol.which))
        * sc.tolerance.samples
        for sc in studies
        if sc.tolerance is not None
    )
    rows: list[dict[str, Any]] = []
    failed: dict[str, dict[str, str]] = {}
    with (
        executor_for(options.scheduler) as executor,
        progress_bar(total, f"{scenario.id}: {len(items)} readings", "draw") as bar,
    ):
        for i, ((reading, estimate), sc) in enumerate(zip(items, studies, strict=True)):
            sweep = Sweep(sc, store / f"{i:03d}", executor)
            found = sweep.search(bar)
            curves = summarise(sc, sweep.results)
            ats = {s: _ats_entry(found[s], s) for s in found}
            study = {
                "ats": ats,
                "most_sensitive": most_sensitive(curves, sc, ats),
                "ratio_band": ratio_band(sc, sweep.results, found, tol.seed + i),
            }
            peak = float(np.max(nominal_tensions(sc)))
            rows.append(row_of(reading, sc, study, peak, estimate))
            if sweep.failed_units:
                failed[reading.name] = sweep.failed_units
            if not sys.stderr.isatty():
                print(f"reading {i + 1}/{len(items)}: {reading.name}", file=sys.stderr)
    write_atomic(options.folder / "readings.csv", _csv(rows))
    wall = time.perf_counter() - start
    return {
        "engines": {"reference": {"wall_time_s": wall, "batched": True}},
        "comparisons": {},
        "samples": tol.samples,
        "seed": tol.seed,
        "radii_fixed_m": tol.radii_fixed.tolist(),
        "radii_moving_m": tol.radii_moving.tolist(),
        "bisections": BISECTIONS,
        "duration_s": scenario.time.duration,
        "target_position_error_m": tol.target_position_error,
        "target_orientation_error_rad": tol.target_orientation_error,
        "paper": {"r_ats_m": PAPER[0], "s_ats_m": PAPER[1], "ratio": PAPER[2]},
        "distance": "sqrt(log10(r/12 mm)^2 + log10(s/3 mm)^2) [decades]",
        "ratio_band": {
            "percentiles": list(BAND),
            "resamples": BOOTSTRAP,
            "method": "bootstrap of the draws at each found radius, the radius moved to first "
            "order to where the resampled statistic meets the tighter target",
        },
        "pairings": pairings,
        "readings": rows,
        "failed_units": failed,
        "study_wall_time_s": wall,
        "passed": not failed,
    }
