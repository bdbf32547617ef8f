"""The tolerance study: draws, error metrics, the ATS search, storage and resuming, failures,
Dask, and the MuJoCo cross-check. Studies here are shrunk (few draws, short runs)."""

from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from bench.cases import tolerance as tolerance_case
from bench.cases.sweep import Sweep, local_executor, run_study
from bench.cases.tolerance import UnitSpec, draws, errors, run_unit, unit_ball, with_samples
from bench.scenario import SCENARIO_ROOT, Scenario, load_scenario
from cdrpm_ref.rotation import orientation_error, quat_multiply, quat_to_rotvec


def _small(tmp_path: Path, mode: str = "assembly", duration: float = 0.3, **tol: str) -> Scenario:
    """A shrunk copy of a shipped tolerance scenario: 0.3 s, 6 draws, a coarse grid."""
    text = (SCENARIO_ROOT / "tolerance" / "ats_assembly.toml").read_text()
    text = re.sub(r"(?m)^duration = .*$", f"duration = {duration}", text)
    text = re.sub(r"(?m)^mode = .*$", f'mode = "{mode}"', text)
    text = re.sub(r"(?m)^samples = .*$", "samples = 6", text)
    text = re.sub(r"(?m)^radii_fixed = .*$", "radii_fixed = [1e-6, 1e-4, 1e-2]", text)
    text = re.sub(r"(?m)^radii_moving = .*$", "radii_moving = [1e-6, 1e-4, 1e-2]", text)
    for key, value in tol.items():
        text = re.sub(rf"(?m)^{key} = .*$", f"{key} = {value}", text)
    path = tmp_path / f"small_{mode}.toml"
    path.write_text(text)
    return load_scenario(path)


def test_unit_ball_is_uniform_in_volume() -> None:
    # seeded: 20000 points; |p|^3 is uniform on [0, 1] for a uniform ball (a surface or a
    # cube would fail the KS test by far), and the directions have zero mean
    pts = unit_ball(np.random.default_rng(5), (20000,))
    r = np.linalg.norm(pts, axis=-1)
    assert np.all(r < 1.0)
    assert stats.kstest(r**3, "uniform").pvalue > 1e-3
    assert np.all(np.abs(pts.mean(axis=0)) < 0.02)  # ~4 sigma of the mean of 20000 points


def test_draws_are_reproducible_and_shared_by_radii(tmp_path: Path) -> None:
    sc = _small(tmp_path)
    a_fixed, a_moving = draws(sc, 6)
    b_fixed, b_moving = draws(sc, 6)
    assert np.array_equal(a_fixed, b_fixed)
    assert np.array_equal(a_moving, b_moving)
    assert not np.allclose(a_fixed, a_moving)  # independent streams for the two sets
    other = replace(sc, tolerance=replace(sc.tolerance, seed=sc.tolerance.seed + 1))
    assert not np.allclose(draws(other, 6)[0], a_fixed)


def test_errors_match_scalar_definitions() -> None:
    rng = np.random.default_rng(11)
    t = np.linspace(0.0, 1.0, 5)
    states = rng.normal(size=(3, 5, 13))
    ref = rng.normal(size=(5, 13))
    states[..., 3:7] /= np.linalg.norm(states[..., 3:7], axis=-1, keepdims=True)
    ref[..., 3:7] /= np.linalg.norm(ref[..., 3:7], axis=-1, keepdims=True)
    pos, ang, comps = errors(t, states, ref, 0.5)
    for i in range(3):
        keep = t >= 0.5
        want_pos = np.linalg.norm(states[i, keep, :3] - ref[keep, :3], axis=1).max()
        want_ang = max(
            orientation_error(a, b)
            for a, b in zip(states[i, keep, 3:7], ref[keep, 3:7], strict=True)
        )
        rv = [
            quat_to_rotvec(quat_multiply(a, b * np.array([1, -1, -1, -1])))
            for a, b in zip(states[i, keep, 3:7], ref[keep, 3:7], strict=True)
        ]
        assert pos[i] == pytest.approx(want_pos, rel=1e-12)
        assert ang[i] == pytest.approx(want_ang, rel=1e-9)
        assert np.allclose(comps[i, 3:], np.abs(rv).max(axis=0), rtol=1e-9)


def test_nominal_draws_induce_no_error(tmp_path: Path) -> None:
    """At a radius of zero every draw is the nominal robot: the induced error is zero to
    roundoff, and the tracking error equals the nominal loop's."""
    sc = _small(tmp_path)
    result = run_unit(UnitSpec(sc, 4, "fixed", 0.0, 0.0))
    assert np.max(result.induced_position) < 1e-15
    assert np.ptp(result.tracking_position) < 1e-15


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["assembly", "model", "directions"])
def test_induced_error_grows_linearly_with_radius(tmp_path: Path, mode: str) -> None:
    """Small displacements give errors first order in the radius: ten times the radius, ten
    times the error (within 2 %), with the same draws (common random numbers)."""
    sc = _small(tmp_path, mode)
    small = run_unit(UnitSpec(sc, 4, "moving", 0.0, 1e-6))
    large = run_unit(UnitSpec(sc, 4, "moving", 0.0, 1e-5))
    ratio = large.induced_position / small.induced_position
    assert np.allclose(ratio, 10.0, rtol=0.02), ratio
    assert np.all(small.induced_position > 0)


def test_study_search_store_and_resume(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A small study finds its radii inside the bracket, stores every unit, and a second run
    loads them all without simulating anything."""
    sc = _small(tmp_path)
    folder = tmp_path / "out"
    first = run_study(sc, folder, mujoco_subset=0)
    for name in ("fixed", "moving"):
        entry = first["ats"][name]
        assert entry["status"] in ("found", "below_bracket", "above_bracket")
        if entry["status"] == "found":
            assert 1e-6 <= entry["radius_m"] < entry["first_failing_radius_m"] <= 1e-2
        else:
            assert entry["bound_m"] > 0  # never zero
    stored = sorted(p.name for p in (folder / "sweep").glob("*.npz"))
    assert len(stored) >= 6

    def fail(spec: UnitSpec) -> None:
        raise AssertionError("a stored unit was simulated again")

    monkeypatch.setattr("bench.cases.sweep.run_unit", fail)
    second = run_study(sc, folder, mujoco_subset=0)
    assert second["curves"] == first["curves"]
    assert second["ats"] == first["ats"]


def test_interrupted_sweep_resumes_without_losing_units(tmp_path: Path) -> None:
    sc = _small(tmp_path)
    folder = tmp_path / "out"
    done: list[str] = []

    def interrupted(specs: list[UnitSpec]):  # type: ignore[no-untyped-def]
        for k, pair in enumerate(local_executor(specs)):
            if k == 2:
                raise KeyboardInterrupt
            done.append(pair[0].key)
            yield pair

    sweep = Sweep(sc, folder, interrupted, backend="numba")

    class Bar:
        def update(self, n: int) -> None:
            pass

    with pytest.raises(KeyboardInterrupt):
        sweep.search(Bar())
    kept = {p.stem for p in (folder / "sweep").glob("*.npz")}
    assert kept == set(done)
    assert len(kept) == 2
    resumed = run_study(sc, folder, mujoco_subset=0)
    fresh = run_study(sc, tmp_path / "fresh", mujoco_subset=0)
    assert resumed["curves"] == fresh["curves"]


def test_failed_draws_are_recorded_not_dropped(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    sc = _small(tmp_path)
    real = tolerance_case.closed_loop

    def with_a_blow_up(*args, **kwargs):  # type: ignore[no-untyped-def]
        t, states, clips, infeasible = real(*args, **kwargs)
        if states.shape[0] > 1:
            states = states.copy()
            states[1, 10:, :] = np.nan
        return t, states, clips, infeasible

    monkeypatch.setattr(tolerance_case, "closed_loop", with_a_blow_up)
    result = run_unit(UnitSpec(sc, 4, "fixed", 0.0, 0.0))
    assert list(result.failures) == [1]
    assert "non-finite state at t =" in result.failures[1]
    assert np.isinf(result.induced_position[1])
    assert result.induced_position.size == 4


def test_bracket_ends_are_reported_as_such(tmp_path: Path) -> None:
    loose = _small(tmp_path, target_position_error="1.0", target_orientation_error="1.0")
    out = run_study(loose, tmp_path / "loose", mujoco_subset=0)
    assert out["ats"]["fixed"] == {"status": "above_bracket", "bound_m": 1e-2}
    assert out["ats_radius_fixed_m"] is None
    assert out["sensitivity_ratio"] is None
    tight = _small(tmp_path, target_position_error="1e-30")
    out = run_study(tight, tmp_path / "tight", mujoco_subset=0)
    assert out["ats"]["moving"] == {"status": "below_bracket", "bound_m": 1e-6}


def test_samples_override(tmp_path: Path) -> None:
    sc = with_samples(_small(tmp_path), 3)
    assert sc.tolerance is not None
    assert sc.tolerance.samples == 3
    result = run_unit(UnitSpec(sc, sc.tolerance.samples, "both", 1e-4, 1e-4))
    assert result.induced_position.shape == (3,)


@pytest.mark.slow
def test_dask_cluster_gives_identical_results(tmp_path: Path) -> None:
    """A distributed.LocalCluster on loopback runs the same units to the same numbers, bit
    for bit (each unit is a pure function of its spec)."""
    from distributed import LocalCluster

    sc = _small(tmp_path)
    local = run_study(sc, tmp_path / "local", mujoco_subset=0)
    with LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        host="127.0.0.1",
        dashboard_address=None,
        processes=True,
    ) as cluster:
        remote = run_study(
            sc, tmp_path / "dask", scheduler=cluster.scheduler_address, mujoco_subset=0
        )
    assert remote["curves"] == local["curves"]
    assert remote["ats"] == local["ats"]


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["assembly", "model"])
def test_mujoco_subset_agrees_with_batch(tmp_path: Path, mode: str) -> None:
    """Draws rerun one by one on MuJoCo (engine interface, RK4 at the same 1 ms step) give
    the batched reference's per-draw errors to 1e-9 m / rad."""
    sc = _small(tmp_path, mode)
    out = run_study(sc, tmp_path / "out", mujoco_subset=4)  # 2 draws per anchor set
    for check in out["mujoco_check"].values():
        assert check["passed"], check
        # the cable mass's share of the errors is measured apart, and is not zero
        assert check["max_difference_cable_mass"]["tracking_position"] > 0


@pytest.mark.parametrize("name", ["percentile", "mean", "max"])
def test_statistic_over_resamples_is_the_statistic_of_each(name: str) -> None:
    """The statistic over draws along the last axis (the readings' bootstrap) is, bit for bit,
    the statistic of each row alone, failed (inf) draws included."""
    sc = load_scenario(SCENARIO_ROOT / "tolerance" / "ats_model.toml")
    assert sc.tolerance is not None
    sc = replace(sc, tolerance=replace(sc.tolerance, statistic=name))
    rng = np.random.default_rng(3)
    errors_m = rng.lognormal(size=9) * 1e-5
    errors_m[4] = np.inf
    rows = errors_m[rng.integers(0, 9, size=(500, 9))]
    each = [tolerance_case.statistic(row, sc) for row in rows]
    assert np.array_equal(tolerance_case.statistic_over_draws(rows, sc), each, equal_nan=True)
