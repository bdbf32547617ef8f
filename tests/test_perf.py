"""The performance benchmark's plumbing (:mod:`bench.perf`), on its quick workloads.

Timing targets are benchmarks recorded in ``reports/perf/``, never timed tests: this checks only
that a run completes and writes a well-formed result (every ratio a positive finite number).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from bench import perf

REQUIRED_RATIOS = (
    "sweep_speedup_vs_mujoco_rollout",
    "rk4_step_time_vs_mujoco",
    "ida_time_vs_dop853",
)


def test_flop_estimate_counts() -> None:
    f = perf.flop_estimate(8)
    assert f["rhs_flops"] == 202 * 8 + 397
    assert f["rk4_step_flops"] == 4 * f["rhs_flops"] + 132
    bound = perf.flop_bound_s(f["rk4_step_flops"], f["rk4_step_sqrt_div"], 2000.0)
    assert bound is not None
    assert bound["avx512_8_lanes_s"] < bound["scalar_fma_4_per_cycle_s"]
    assert bound["scalar_fma_4_per_cycle_s"] < bound["scalar_2_per_cycle_s"]
    assert perf.flop_bound_s(1, 1, None) is None


@pytest.mark.slow
def test_quick_run_writes_json_and_table(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    status = perf.main(["--quick", "--json", "--out", str(tmp_path)])
    assert status == 0
    printed = json.loads(capsys.readouterr().out)
    doc = json.loads((tmp_path / "perf.json").read_text())
    assert printed == doc
    assert doc["mode"] == "quick"
    for key in ("provenance", "ratios", "targets", "timings", "compile", "memory", "flops"):
        assert key in doc, key
    prov = doc["provenance"]
    assert prov["commit"] and prov["cpu"] and "mujoco" in prov["versions"]
    assert "numba" in prov["versions"]
    ratios = doc["ratios"]
    for name in REQUIRED_RATIOS:
        assert name in ratios, name
    for name, value in ratios.items():
        assert isinstance(value, float) and math.isfinite(value) and value > 0, (name, value)
    assert set(doc["targets"]) == set(perf.TARGETS)
    for entry in doc["targets"].values():
        assert isinstance(entry["met"], bool)
    for point in doc["memory"]["points"]:
        assert point["peak_rss_bytes"] >= point["baseline_peak_rss_bytes"] > 0
    assert doc["timings"]["sweep"]["batch_numba"]["finite"]
    assert doc["timings"]["sweep"]["mujoco_rollout"]["finite"]
    table = (tmp_path / "perf.md").read_text()
    assert "sweep_speedup_vs_mujoco_rollout" in table and table.startswith("# Performance")
