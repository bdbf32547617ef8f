"""The readings study of the tolerance unknowns: its table, the common displacement model, the
pairing screen, and a small run through the console script."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from console import in_process

from bench.cases.tolerance import draws
from bench.scenario import load_scenario
from cdrpm_ref.rigid.force_distribution import feasibility_margin
from cdrpm_ref.rigid.pairings import permutation_of_signs, platform_anchors, screen
from cdrpm_ref.rigid.robot import PAIRINGS, Robot

ROOT = Path(__file__).resolve().parents[1]
STUDY = ROOT / "bench" / "studies" / "tolerance_readings.toml"
CLI = Path(sys.executable).parent / "cdrpm-bench"
GRAVITY = np.array([0.0, 0.0, -9.81])


def _small(tmp_path: Path, readings: str) -> Path:
    """The shipped study cut to a 0.2 s run, 2 draws, 2 radii and the given readings."""
    text = STUDY.read_text()
    head, _, _ = text.partition("[readings]")
    head = head.replace("samples = 32 ", "samples = 2 ").replace(
        "duration = 4.0 ", "duration = 0.2 "
    )
    head = head.replace("[1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1]", "[1e-5, 1e-1]")
    path = tmp_path / "small.toml"
    path.write_text(head + "[readings]\nscreened_pairings = 0\nlist = [\n" + readings + "\n]\n")
    return path


def test_shipped_table_loads_with_at_least_40_readings() -> None:
    sc = load_scenario(STUDY)
    assert sc.readings is not None
    assert len(sc.readings.readings) >= 40


@pytest.mark.parametrize(
    ("row", "key"),
    [
        ('{ name = "a", mode = "sideways" }', "readings.list[0].mode"),
        ('{ name = "a", kp = -1.0 }', "readings.list[0].kp"),
        ('{ name = "a", trajectory = "nowhere" }', "readings.list[0].trajectory"),
        ('{ name = "a", pairing = [0, 0, 1, 2, 3, 4, 5, 6] }', "readings.list[0].pairing"),
        ('{ name = "a", colour = "red" }', "readings.list[0].colour"),
        ('{ name = "a", start = "sideways" }', "readings.list[0].start"),
        ('{ name = "a", samples = 0 }', "readings.list[0].samples"),
    ],
)
def test_bad_reading_exits_2_naming_file_and_key(tmp_path: Path, row: str, key: str) -> None:
    path = _small(tmp_path, row)
    out = tmp_path / "out"
    proc = in_process("run", str(path), "--out", str(out))
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1
    assert "small.toml" in lines[0]
    assert key in lines[0]
    assert not (out / "results").exists()


def test_common_displacement_moves_every_anchor_by_one_vector() -> None:
    sc = load_scenario(ROOT / "bench" / "scenarios" / "tolerance" / "ats_assembly.toml")
    assert sc.tolerance is not None
    common = replace(sc, tolerance=replace(sc.tolerance, displacement="common"))
    fixed, moving = draws(common, 5)
    for arr in (fixed, moving):
        assert np.array_equal(arr, np.broadcast_to(arr[:, :1], arr.shape))
        assert np.all(np.linalg.norm(arr[:, 0], axis=1) <= 1.0)
    independent, _ = draws(sc, 5)
    assert np.ptp(independent, axis=1).min() > 0.0  # seeded: the anchors differ


def test_pairing_screen_ranks_and_margins() -> None:
    robot = Robot.kntu_cdrpm()
    flips = np.array([permutation_of_signs(PAIRINGS[n]) for n in ("plain", "crossed")])
    assert flips[0].tolist() == list(range(8))  # the identity is the plain pairing
    out = screen(robot, GRAVITY, 1.5e-5, 8.7e-5, flips)
    assert out["rank"].tolist() == [5, 6]
    assert out["margin"][0] == -np.inf
    assert out["margin"][1] > 0
    # the vertex enumeration against HiGHS on seeded pairings (LP tolerance 1e-7 relative
    # to the 5000 N limit: 1e-6 N)
    perms = np.random.default_rng(7).permuted(np.tile(np.arange(8), (6, 1)), axis=1)
    got = screen(robot, GRAVITY, 1.5e-5, 8.7e-5, perms)
    for perm, rank, margin in zip(perms, got["rank"], got["margin"], strict=True):
        if rank < 6:
            continue
        r = robot.replace(platform_anchors=platform_anchors(robot, perm))
        W = r.structure_matrix(np.zeros(3), np.eye(3))
        want = feasibility_margin(W, -robot.mass * np.r_[GRAVITY, 0, 0, 0], 0.0, 5000.0)
        assert margin == pytest.approx(want, abs=1e-6)


@pytest.mark.slow
def test_small_study_through_the_console_script(tmp_path: Path) -> None:
    path = _small(
        tmp_path,
        '{ name = "assembly, common", displacement = "common" },\n'
        '{ name = "directions, kp 1e5", mode = "directions", kp = 1e5 },',
    )
    out = tmp_path / "out"
    proc = subprocess.run(
        [str(CLI), "run", str(path), "--out", str(out)], capture_output=True, text=True
    )
    assert proc.returncode == 0, proc.stderr
    folder = out / "results" / "small"
    summary = json.loads((folder / "summary.json").read_text())
    with (folder / "readings.csv").open() as f:
        rows = list(csv.DictReader(f))
    # two readings of the table, then the sign-flip pairings that hold the platform
    assert [r["reading"] for r in rows[:2]] == ["assembly, common", "directions, kp 1e5"]
    assert len(rows) == len(summary["readings"]) >= 2
    assert rows[1]["mode"] == "directions"
    assert float(rows[1]["kp_n_m"]) == 1e5
    assert all(float(r["peak_tension_n"]) > 0 for r in rows)
    # a ratio, its band and the distance exist exactly when both radii were found
    for r in rows:
        found = r["r_status"] == r["s_status"] == "found"
        for key in ("ratio", "ratio_band_low", "ratio_band_high", "distance_decades"):
            assert (r[key] != "") == found, (r["reading"], key)
        if found:
            assert float(r["ratio_band_low"]) <= float(r["ratio_band_high"])
    # stored per reading: a second run simulates nothing and writes the same table (``main``
    # in this process: the first run went through the console script)
    units = sorted((folder / "readings").rglob("*.npz"))
    stamps = [u.stat().st_mtime_ns for u in units]
    table = (folder / "readings.csv").read_text()
    again = in_process("run", str(path), "--out", str(out))
    assert again.returncode == 0, again.stderr
    assert units
    assert [u.stat().st_mtime_ns for u in units] == stamps
    assert (folder / "readings.csv").read_text() == table


def test_conclusion_names_the_nearest_reading_and_what_moves_the_ratio() -> None:
    from bench.report.sections.readings import conclusion

    def row(name: str, r: float, s: float) -> dict[str, object]:
        d = np.hypot(np.log10(r / 0.012), np.log10(s / 0.003))
        return {"reading": name, "mode": "assembly", "r_ats_m": r, "s_ats_m": s,
                "ratio": r / s, "distance_decades": float(d)}  # fmt: skip

    text = conclusion([row("base", 1e-5, 1e-5), row("near", 0.011, 0.003), row("big", 1e-4, 1e-4)])
    assert text.startswith("Nearest the paper: near")
    assert "1 reading(s) give both radii within a factor 1.5" in text
    assert "in: near (3.67)" in text  # the ratio moved from 1 to 3.67
    assert "ratio kept, in: big (r x10)" in text  # both radii scaled by 10


def test_common_frame_displacement_translates_the_closed_loop() -> None:
    """One vector r for every frame anchor translates the whole frame: the closed loop, which
    servoes lengths, ends on the nominal motion shifted by r itself, the orientation untouched.
    Exact but for roundoff and the decay of the start's offset (4 s of PD settling, time
    constants below 0.1 s): 1e-9 relative, 1e-12 rad."""
    from bench.cases.tolerance import UnitSpec, run_unit

    sc = load_scenario(ROOT / "bench" / "scenarios" / "tolerance" / "ats_assembly.toml")
    assert sc.tolerance is not None
    sc = replace(sc, tolerance=replace(sc.tolerance, displacement="common", error_metric="final"))
    radius = 1e-4  # m
    result = run_unit(UnitSpec(sc, 4, "fixed", radius, 0.0))
    fixed, _ = draws(sc, 4)
    shift = radius * np.linalg.norm(fixed[:, 0], axis=1)
    np.testing.assert_allclose(result.induced_position, shift, rtol=1e-9)
    assert np.all(result.induced_orientation < 1e-12)


def test_equilibrium_start_removes_the_start_up_transient() -> None:
    """One vector r for every frame anchor: the displaced robot's own equilibrium is the
    nominal pose shifted by r. Started there, the induced error is |r| at every sample, so its
    maximum over the run is |r| (1e-9 relative) and the orientation stays at roundoff. Started
    at the nominal pose it first settles, and the maximum over the run overshoots |r| by more
    than 5 % on every draw."""
    from bench.cases.tolerance import UnitSpec, run_unit

    sc = load_scenario(ROOT / "bench" / "scenarios" / "tolerance" / "ats_assembly.toml")
    assert sc.tolerance is not None
    radius = 1e-4  # m
    results = {}
    for start in ("nominal", "equilibrium"):
        tol = replace(sc.tolerance, displacement="common", error_metric="max", start=start)
        results[start] = run_unit(UnitSpec(replace(sc, tolerance=tol), 4, "fixed", radius, 0.0))
    fixed, _ = draws(replace(sc, tolerance=tol), 4)
    shift = radius * np.linalg.norm(fixed[:, 0], axis=1)
    np.testing.assert_allclose(results["equilibrium"].induced_position, shift, rtol=1e-9)
    assert np.all(results["equilibrium"].induced_orientation < 1e-12)
    assert np.all(results["nominal"].induced_position > 1.05 * shift)


def _unit(key: str, position: np.ndarray, orientation: np.ndarray) -> object:
    from bench.cases.tolerance import UnitResult

    n = position.size
    return UnitResult(
        key, "", position, orientation, position, orientation,
        np.zeros((n, 6)), np.zeros((n, 6)), np.zeros(n), np.zeros(n),
    )  # fmt: skip


def test_ratio_band_follows_the_draws() -> None:
    """The bootstrap band of r_ATS / s_ATS: draws that all carry the same error give a band of
    one point, the ratio itself; spread draws give a band around it; a radius outside the
    bracket gives none."""
    from bench.cases.readings import ratio_band
    from bench.cases.tolerance import spec_for

    sc = load_scenario(STUDY)
    assert sc.tolerance is not None
    sc = replace(sc, tolerance=replace(sc.tolerance, samples=32))
    tol = sc.tolerance
    assert tol is not None
    found = {
        "fixed": {"status": "found", "radius": (2e-5, 0.0)},
        "moving": {"status": "found", "radius": (0.0, 1e-5)},
    }

    def results(pos_f: np.ndarray, pos_m: np.ndarray) -> dict[str, object]:
        small = np.full(32, 1e-9)  # rad: orientation far inside its target
        keys = {k: spec_for(sc, 32, k, found[k]["radius"], "numba").key for k in found}
        return {
            keys["fixed"]: _unit(keys["fixed"], pos_f, small),
            keys["moving"]: _unit(keys["moving"], pos_m, small),
        }

    # both at 0.9 of the position target: each radius moves to rho / 0.9, the ratio stays 2
    same = np.full(32, 0.9 * tol.target_position_error)
    band = ratio_band(sc, results(same, same), found, 1)  # type: ignore[arg-type]
    assert band == pytest.approx((2.0, 2.0), rel=1e-12)
    spread = same * np.linspace(0.5, 1.5, 32)
    low, high = ratio_band(sc, results(spread, spread), found, 1)  # type: ignore[arg-type,misc]
    assert low < 2.0 < high
    outside = {**found, "moving": {"status": "below_bracket", "radius": (0.0, 1e-6)}}
    assert ratio_band(sc, results(same, same), outside, 1) is None  # type: ignore[arg-type]
